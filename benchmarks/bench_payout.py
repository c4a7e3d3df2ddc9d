"""Payout during a turn against the same turn at fixed length, side by side in one run, with
each stepper (issue 16: a payout turn costs at most 1.5x the fixed-length turn).

    .venv/bin/python benchmarks/bench_payout.py            # ~1-2 min on 2 shared cores
    .venv/bin/python benchmarks/bench_payout.py --repeat 9 # best of 9 per case (default 5)

The case is examples/payout-turn.toml (a towfish on 150 m of cable at 3 m/s; a minute
straight, then a 240 s starboard turn on a 300 m radius during which the winch pays out to
250 m at 1 m/s), at N = 15, over the straight leg and the turn (300 s, samples every 1 s).
Two twins run the same legs without the winch: at the starting length (150 m, N = 15) and at
the final one (250 m, N = 25: the 10 m segments the payout line ends with; its 25 nodes).
The target is judged against the final-length twin: the payout line grows into that line,
so a run that costs no more than it pays nothing for the winch itself, while the ratio to
the starting length also counts the cable paid out (a 150 -> 500 m payout could never meet
a bound on it); both are printed.  For each stepper and case: the CPU seconds of
Simulation.run (the best of --repeat, the cases run in turn, kernels compiled beforehand),
the steps taken (the
implicit stepper's internal steps, with its rejected steps), the nodes at the end, and the
payout run's CPU time over each twin's.  CPU time drifts by tens of percent on a shared
machine: the ratios, measured back to back, are the figures.

    .venv/bin/python benchmarks/bench_payout.py --breakdown   # where the implicit CPU goes
    .venv/bin/python benchmarks/bench_payout.py --accuracy    # the implicit payout's error

--breakdown: for the implicit stepper's three cases and the 250 m twin stepped in the payout's
blocks (3 s: lumped.window = 60 s, the straight leg's window at 150 m; its own are 4 s), in
the best run of --repeat of each, the CPU seconds of the stepper's calls (the kernels: one
call per block) by phase of the payout turn (the straight minute; the winch's ramp up,
60-65 s, and the 7 s after; the constant payout; the ramp down, 160-165 s, and the 3 s
after; the settling after the winch stops, to 186 s; the rest) with their calls, steps,
rejected steps and Newton failures, the CPU of the node changes (WinchRun.resize when it
puts a node in or takes one out) and the rest of Simulation.run (the Python around the
blocks: their samples, history and decisions, the winch's bookkeeping); the parts add up to
the run's CPU.

--accuracy: the implicit payout run against the same run at step_tol = 1e-9: the distance of
the body, at the end and the largest over the samples, as a fraction of the final length.
"""

from __future__ import annotations

import argparse
import dataclasses
import time
import tomllib
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
#: the cases: (label, deployed length for the twin (m) and its segments, or None: the payout)
CASES = (("fixed 150 m", ("150m", 15)), ("fixed 250 m", ("250m", 25)), ("payout", None))
#: --breakdown's cases: also the 250 m twin in the payout's blocks (its straight-leg window
#: lumped.window = 60 s, the 150 m line's: blocks of 3 s, not 4 s)
BREAKDOWN_CASES = CASES[:2] + (("250 m, 3 s blocks", ("250m", 25, 60.0)),) + CASES[2:]


def _case(twin):
    from towline.lumped.path import path_from_section
    from towline.scenario import build_system

    raw = tomllib.loads((ROOT / "examples" / "payout-turn.toml").read_text())
    if twin is not None:
        raw["cable"]["length"], raw["lumped"]["segments"] = twin[:2]
        if len(twin) > 2:
            raw["lumped"]["window"] = twin[2]
    sc = build_system(raw)
    legs, _ = path_from_section(raw["path"], sc.system.tow)
    legs = legs[:2]  # the straight leg and the turn: 300 s
    if twin is not None:
        legs = [dataclasses.replace(lg, length=None, winch_speed=None, winch_accel=None)
                for lg in legs]
    return sc.system, legs, raw["lumped"]


def run(stepper: str, twin):
    """One run: (CPU seconds of Simulation.run, steps, rejected steps or None, nodes at the
    end, how the run ended)."""
    from towline.lumped.model import options_from_section
    from towline.lumped.simulate import Simulation

    system, legs, lsec = _case(twin)
    opts = options_from_section(lsec, stepper=stepper, output_interval=1.0)
    sim = Simulation(system, legs, opts, compare=False)
    t0 = time.process_time()
    res = sim.run()
    cpu = time.process_time() - t0
    st = res.stepper_stats
    steps = st["steps"] if st else res.steps
    return cpu, steps, (st["rejected"] if st else None), sim.r.shape[0], res.status.reason


#: the payout turn's phases for --breakdown: (label, from, to) in s
PHASES = (("straight", 0.0, 60.0), ("ramp up + 7 s", 60.0, 72.0),
          ("constant payout", 72.0, 159.0), ("ramp down + 3 s", 159.0, 168.0),
          ("settling", 168.0, 186.0), ("after", 186.0, 1e9))


def breakdown(repeat: int) -> None:
    """--breakdown (module docstring)."""
    from towline.lumped import steppers
    from towline.lumped import implicit as I
    from towline.lumped import winch as WI

    stepper = steppers.get("implicit")
    advance, resize = stepper.advance, WI.WinchRun.resize
    log, changes = [], []

    def timed_advance(*a, **k):
        ist = a[15]
        s0 = ist[[I.S_STEPS, I.S_REJECT, I.S_NFAIL]].copy()
        t0 = time.process_time()
        out = advance(*a, **k)
        log.append((a[2] + a[3] * a[5], time.process_time() - t0,
                    *(ist[[I.S_STEPS, I.S_REJECT, I.S_NFAIL]] - s0)))
        return out

    def timed_resize(self, *a, **k):
        t0 = time.process_time()
        out = resize(self, *a, **k)
        if out[0]:
            changes.append(time.process_time() - t0)
        return out

    stepper.advance, WI.WinchRun.resize = timed_advance, timed_resize
    try:
        print("implicit stepper, CPU ms (the best run of each case): the stepper's calls by "
              "phase [calls, steps, rejected, Newton failures], node changes, the rest")
        for label, twin in BREAKDOWN_CASES:
            run("implicit", twin)
            best = None
            for _ in range(max(1, repeat)):
                log.clear()
                changes.clear()
                out = run("implicit", twin)
                if best is None or out[0] < best[0]:
                    best = (out[0], list(log), list(changes))
            cpu, lg, ch = best
            kern = sum(x[1] for x in lg)
            print(f"{label:17s} run {cpu * 1e3:6.2f} = stepper {kern * 1e3:6.2f} "
                  f"({len(lg)} calls) + node changes {sum(ch) * 1e3:5.2f} ({len(ch)}) + rest "
                  f"{(cpu - kern - sum(ch)) * 1e3:5.2f}")
            for name, t0, t1 in PHASES:
                sel = [x for x in lg if t0 <= x[0] < t1]
                print(f"    {name:16s} {sum(x[1] for x in sel) * 1e3:6.2f}  "
                      f"[{len(sel)}, {int(sum(x[2] for x in sel))}, "
                      f"{int(sum(x[3] for x in sel))}, {int(sum(x[4] for x in sel))}]")
    finally:
        stepper.advance, WI.WinchRun.resize = advance, resize


def accuracy() -> None:
    """--accuracy (module docstring)."""
    from towline.lumped.model import options_from_section
    from towline.lumped.simulate import Simulation

    system, legs, lsec = _case(None)
    body, steps = {}, {}
    for tol in (None, 1e-9):
        opts = options_from_section(lsec, stepper="implicit", output_interval=1.0)
        if tol is not None:
            opts = dataclasses.replace(opts, step_tol=tol)
        res = Simulation(system, legs, opts, compare=False).run()
        body[tol], steps[tol] = res.samples.r[:, 0], res.stepper_stats["steps"]
    d = np.linalg.norm(body[None] - body[1e-9], axis=1) / 250.0
    print(f"implicit payout ({steps[None]} steps) against step_tol = 1e-9 ({steps[1e-9]} "
          f"steps): body {d[-1]:.2g} of 250 m at the end, {d.max():.2g} over the samples")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5, help="runs per case, the best is kept")
    ap.add_argument("--breakdown", action="store_true",
                    help="where the implicit stepper's CPU goes (module docstring)")
    ap.add_argument("--accuracy", action="store_true",
                    help="the implicit payout against step_tol = 1e-9 (module docstring)")
    a = ap.parse_args()
    if a.breakdown:
        breakdown(a.repeat)
        return
    if a.accuracy:
        accuracy()
        return
    print("payout turn (examples/payout-turn.toml, N = 15, 300 s: straight 60 s, turn 240 s "
          "paying out 150 -> 250 m) vs the same turn at fixed length, 150 m (N = 15) and "
          "250 m (N = 25)")
    print(f"{'stepper':9s} {'case':12s} {'CPU (s)':>8s} {'steps':>7s} {'rejected':>9s} "
          f"{'nodes end':>10s} {'payout / this':>14s}")
    for stepper in ("rk4", "implicit"):
        for _, twin in CASES:
            run(stepper, twin)  # compile (or load the cache)
        best = {}
        for _ in range(max(1, a.repeat)):  # the cases in turn: a burst of load hits them all
            for label, twin in CASES:
                out = run(stepper, twin)
                assert out[4] == "finished", (stepper, label, out[4])
                if label not in best or out[0] < best[label][0]:
                    best[label] = out
        pay = best["payout"][0]
        for label, _ in CASES:
            cpu, steps, rej, nodes, _ = best[label]
            ratio = f"{pay / cpu:14.2f}" if label != "payout" else f"{'':14s}"
            print(f"{stepper:9s} {label:12s} {cpu:8.3f} {steps:7d} "
                  f"{'-' if rej is None else rej:>9} {nodes:10d} {ratio}")


if __name__ == "__main__":
    main()
