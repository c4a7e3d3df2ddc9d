"""Cost per step of both steppers, this install beside another one (the code before a change),
in one run: CPU seconds, not wall time (the machine is shared).

    .venv/bin/python benchmarks/bench_step_cost.py --reference OTHER/bin/python
    .venv/bin/python benchmarks/bench_step_cost.py --reference OTHER/bin/python --quick

OTHER is a virtual environment with the other code installed (for example a wheel of an older
commit: `git archive COMMIT | tar -x -C DIR && make -C DIR .venv/.installed`).  Without
--reference only this install is measured.  With --drag-point arc, this install with
lumped.drag_point = 'arc' is measured against itself with the default 'chord' as the
reference (the option's cost per step):

    .venv/bin/python benchmarks/bench_step_cost.py --drag-point arc --quick

The case: the default turn entry (Fig. 5, 6 kn into the 1000 ft port turn from the steady
straight tow, 30 s rudder ramp) at N = 20, 50, 100, 200 segments, compare off, no sinks, a
sample every 1 s: the implicit stepper (TR-BDF2, default step tolerance) over the first
IMPLICIT_SPAN s, RK4 at its automatic step over the first RK4_SPAN s.  In a process of its
install whose kernels are compiled (a first, identical run compiles or loads them and is not
counted), the CPU time (time.process_time) of the stepper's calls (its ``advance``: the
stepping alone) and of the whole Simulation.run, each divided by the steps taken (the
implicit stepper: its accepted steps, stepper_stats['steps']; RK4: its fixed steps); the
least of --repeats runs, the installs' processes alternating.  Printed per N: us per step,
ns per step per node, the whole run's us per step, and this install's against the
reference's (step, run).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys

IMPLICIT_SPAN = 600.0  # s of the turn entry (a revolution is 620 s)
RK4_SPAN = 20.0
NS = (20, 50, 100, 200)


class _Timed:
    """The run's stepper, with the CPU seconds of its advance calls (the stepping alone)."""

    def __init__(self, stepper):
        self._s = stepper
        self.cpu = 0.0

    def advance(self, *a):
        import time

        c0 = time.process_time()
        try:
            return self._s.advance(*a)
        finally:
            self.cpu += time.process_time() - c0

    def __getattr__(self, name):
        return getattr(self._s, name)


def _child(ns: list[int], implicit_span: float, rk4_span: float, drag_point: str) -> None:
    """In the install under test: print one JSON line per (stepper, N)."""
    import time

    from towline.lumped.model import LumpedOptions
    from towline.lumped.simulate import Simulation
    from towline.scenario import build_system

    system = build_system({"preset": "fig5"}).system
    for stepper, span in (("implicit", implicit_span), ("rk4", rk4_span)):
        for n in ns:
            kw = {} if drag_point == "chord" else {"drag_point": drag_point}  # an older install
            opts = LumpedOptions(n_segments=n, stepper=stepper, max_time=span,
                                 output_interval=1.0, **kw)
            # a first run compiles or loads every kernel the measured one calls
            Simulation(system, None, opts, compare=False).run(keep_samples=False)
            sim = Simulation(system, None, opts, compare=False)
            sim.stepper = timed = _Timed(sim.stepper)
            c0 = time.process_time()
            res = sim.run(keep_samples=False)
            cpu = time.process_time() - c0
            steps = (res.stepper_stats or {}).get("steps", res.steps)
            print(json.dumps({"stepper": stepper, "n": n, "cpu": cpu, "step_cpu": timed.cpu,
                              "steps": int(steps), "t": float(res.t)}), flush=True)


def _measure(python: str, ns, a, drag_point: str) -> dict[tuple[str, int], dict]:
    p = subprocess.run([python, __file__, "--child", ",".join(map(str, ns)),
                        "--implicit-span", str(a.implicit_span), "--rk4-span", str(a.rk4_span),
                        "--drag-point", drag_point], capture_output=True, text=True)
    if p.returncode != 0:
        raise SystemExit(f"{python}: the child failed:\n{p.stderr[-3000:]}")
    out = {}
    for line in p.stdout.splitlines():
        if line.startswith("{"):
            d = json.loads(line)
            out[(d["stepper"], d["n"])] = d
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reference", metavar="PYTHON", help="the python of the other install")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--quick", action="store_true", help="N = 20, 50; shorter spans")
    ap.add_argument("--drag-point", default="chord", choices=("chord", "arc"),
                    help="arc: this install with lumped.drag_point = 'arc' against itself "
                         "with 'chord' (instead of --reference)")
    ap.add_argument("--child", help=argparse.SUPPRESS)
    ap.add_argument("--implicit-span", type=float, default=IMPLICIT_SPAN, help=argparse.SUPPRESS)
    ap.add_argument("--rk4-span", type=float, default=RK4_SPAN, help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.child:
        _child([int(x) for x in a.child.split(",")], a.implicit_span, a.rk4_span,
               a.drag_point)
        return
    ns = NS[:2] if a.quick else NS
    if a.quick:
        a.implicit_span, a.rk4_span = 300.0, 10.0
    installs = {"this": (sys.executable, a.drag_point)}
    if a.drag_point != "chord":
        a.reference = sys.executable
        installs["ref"] = (sys.executable, "chord")
    elif a.reference:
        installs["ref"] = (a.reference, "chord")
    best: dict[tuple[str, str, int], dict] = {}
    for _ in range(a.repeats):
        for who, (py, dp) in installs.items():  # alternating: the same load for both
            for key, d in _measure(py, ns, a, dp).items():
                k = (who,) + key
                if k not in best or d["step_cpu"] < best[k]["step_cpu"]:
                    best[k] = d
    print(f"bench_step_cost: CPU per step, the least of {a.repeats} runs; fig5 turn entry, "
          f"implicit over {a.implicit_span:g} s, RK4 over {a.rk4_span:g} s")
    for who, (py, dp) in installs.items():
        print(f"  {who}: {py}, lumped.drag_point = '{dp}'")
    hdr = (f"{'stepper':>8} {'N':>4} {'steps':>7} {'us/step':>9} {'ns/step/node':>12} "
           f"{'run us/step':>11}")
    if a.reference:
        hdr += (f" | {'ref steps':>9} {'us/step':>9} {'ns/step/node':>12} {'run us/step':>11}"
                f" | {'this/ref step':>13} {'run':>6}")
    print(hdr)
    for stepper in ("implicit", "rk4"):
        for n in ns:
            d = best[("this", stepper, n)]
            us, run = d["step_cpu"] / d["steps"] * 1e6, d["cpu"] / d["steps"] * 1e6
            line = (f"{stepper:>8} {n:>4} {d['steps']:>7} {us:>9.1f} {us * 1e3 / (n + 1):>12.0f} "
                    f"{run:>11.1f}")
            if a.reference:
                r = best[("ref", stepper, n)]
                ur, rr = r["step_cpu"] / r["steps"] * 1e6, r["cpu"] / r["steps"] * 1e6
                line += (f" | {r['steps']:>9} {ur:>9.1f} {ur * 1e3 / (n + 1):>12.0f} "
                         f"{rr:>11.1f} | {us / ur:>12.3f}x {run / rr:>5.3f}x")
            print(line, flush=True)

if __name__ == "__main__":
    main()
