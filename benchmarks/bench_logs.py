"""Cost of logging (MCAP + Rerun sinks) on the real simulator, and bytes per sample of each file.

    .venv/bin/python benchmarks/bench_logs.py [--seconds 1500] [--step-seconds 300] [--repeats 3]
                                              [--display-interval 0.1] [--only-every-step]
                                              [--full] [--rrd-reference]

The issue's limits: logging at the default output interval costs at most 10 % of the run's wall
time, and at most 25 % when every step is logged.  Cases, all on the Fig. 5 preset (default
legs: the turn entry) at the default 40 segments (41 nodes), each timed as ``Simulation.run``
(numba compiled beforehand, sinks imported beforehand, the steady solutions of ``compare`` not
part of the run):

  default interval, RK4       output every 1 s (the default), the default stepper
  default interval, implicit  the same with ``stepper = "implicit"`` (a few times faster, so
                              the same logging is a larger share)
  every step, RK4             output interval = the RK4 step (every step is a sample)

For each: the run without logs, with the MCAP sink, with the .rrd sink, with both (the
``towline simulate`` default; the display channels, the MCAP point cloud and the .rrd cable,
decimated to ``--display-interval``, 0.1 s by default as in ``towline simulate``, 0 = every
sample as before that default), the overhead of each as a % of the run without logs against the
limit, the same for CPU time (all threads: Rerun encodes and writes on its own threads), and
bytes per sample of each file.  Wall times shown are the best of ``--repeats`` runs; the
overhead is the median over repeats of the ratio to the run without logs of the same repeat,
with the smallest and largest of those ratios in brackets (the spread; the machine is shared:
pairing cancels slow spells; on the 2-core virtual machine this was written on, the same case
still moved by +-10 % and more from one invocation to the next, so read one verdict with that
in mind and run it twice).
"On the run's thread" is the CPU time the simulator's thread spends inside the sinks' own calls
(open, write, close; median over repeats) as a % of the run without logs.  The sinks encode
and write on their writer threads (and Rerun on its own), which the CPU figure (all threads)
shows; on 2 cores that work overlaps the simulation.  The verdict takes the wall overhead.

"I/O floor": the MCAP writer times its own file writes (the kernel copying the bytes into the
page cache); the files' bytes per sample at that rate is what writing these bytes costs at the
least, whoever writes them: where it exceeds the simulator's time per sample, no logger of
these files can stay within a limit below that ratio, even on a core of its own.  "MCAP
writer": the wall time its thread spends preparing and encoding messages, compressing,
checksumming and writing, per sample, beside the simulator's time per sample.

``--full`` adds the whole default ``towline simulate`` run (turn entry until settled, then the
exit) for both steppers.  ``--rrd-reference`` adds "rrd-old", the .rrd sink without the
``towline:history`` component `towline export`/`plot` read from an .rrd alone (the recording
as it was before it; logs/rerun_sink.py), interleaved with the others: the .rrd's cost of that
history is "rrd" against "rrd-old" in the same run.
"""

from __future__ import annotations

import argparse
import gc
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

os.environ.setdefault("CI", "1")  # Rerun 0.41: no analytics

import pyarrow, rerun_bindings  # noqa: E402,F401  (imported outside the timing: the .rrd
# sink logs through them, logs/_rrd_native.py)

from towline.logs._decimate import DEFAULT_DISPLAY_INTERVAL_S  # noqa: E402
from towline.logs.mcap_sink import McapSink  # noqa: E402
from towline.logs.rerun_sink import RerunSink  # noqa: E402
from towline.lumped.model import LumpedOptions  # noqa: E402
from towline.lumped.simulate import Simulation  # noqa: E402
from towline.scenario import build_system  # noqa: E402

CONFIGS = ("none", "mcap", "rrd", "both")
RRD_OLD = "rrd-old"  # --rrd-reference: the .rrd sink without towline:history


class _Clock:
    """CPU time of the run's thread spent inside a sink's own calls (open, write, close).
    Thread CPU time, not wall.  The sinks' writer threads and Rerun's internal threads are not
    counted here; they show in the CPU figures (all threads)."""

    def __init__(self, sink):
        self.sink, self.seconds = sink, 0.0
        for name in ("open", "write", "close"):
            setattr(sink, name, self._timed(getattr(sink, name)))

    def _timed(self, f):
        def g(*a):
            t0 = time.thread_time()
            try:
                return f(*a)
            finally:
                self.seconds += time.thread_time() - t0
        return g


def _sinks(cfg: str, d: Path, display_interval_s: float) -> list:
    """The sinks as ``towline simulate`` opens them (logs.cli.open_sinks: the display channels
    decimated to ``display_interval_s``)."""
    out = []
    if cfg in ("mcap", "both"):
        out.append(McapSink(d / "r.mcap", display_interval_s=display_interval_s,
                            scene_interval_s=max(10.0, display_interval_s)))
    if cfg in ("rrd", "both"):
        out.append(RerunSink(d / "r.rrd", cable_interval_s=display_interval_s))
    if cfg == RRD_OLD:
        out.append(RerunSink(d / "old.rrd", cable_interval_s=display_interval_s, history=False))
    return out


def run_case(name: str, *, stepper: str = "rk4", max_time: float | None = 1500.0,
             output_interval: float | None = 1.0, every_step: bool = False, repeats: int = 3,
             n_segments: int = 40, limit: float = 10.0,
             display_interval_s: float = DEFAULT_DISPLAY_INTERVAL_S,
             rrd_reference: bool = False) -> dict:
    sc = build_system({"preset": "fig5"})
    configs = CONFIGS + ((RRD_OLD,) if rrd_reference else ())

    def make(oi):
        kw = dict(stepper=stepper, n_segments=n_segments)
        if max_time is not None:
            kw["max_time"] = max_time
        if oi is not None:
            kw["output_interval"] = oi
        return Simulation(sc.system, options=LumpedOptions(**kw), compare=False)

    oi = output_interval
    if every_step:  # output interval = the step the default settings choose
        probe = make(output_interval)
        oi = probe.dt
    make(oi).run(keep_samples=False)  # compile / load the numba cache
    wall: dict[str, list[float]] = {c: [] for c in configs}
    cpu: dict[str, list[float]] = {c: [] for c in configs}
    inside: dict[str, list[float]] = {c: [] for c in configs}
    size: dict[str, int] = {}
    io_s: list[tuple[float, int]] = []  # (seconds in the .mcap's file writes, bytes), per run
    parts: list[dict[str, float]] = []  # the MCAP writer thread's seconds by task, per run
    n_samples = 0
    with tempfile.TemporaryDirectory() as d:
        d = Path(d)
        for _ in range(repeats):
            for cfg in configs:  # interleaved, so a slow spell of the machine hits all alike
                sim = make(oi)
                sinks = _sinks(cfg, d, display_interval_s)
                clocks = [_Clock(x) for x in sinks]
                gc.collect()
                time.sleep(0.3)  # let the previous run's file writes and Rerun threads settle
                c0, t0 = time.process_time(), time.perf_counter()
                res = sim.run(sinks)
                wall[cfg].append(time.perf_counter() - t0)
                cpu[cfg].append(time.process_time() - c0)
                inside[cfg].append(sum(c.seconds for c in clocks))
                n_samples = res.status.n_samples
                for s in sinks:
                    size[RRD_OLD if cfg == RRD_OLD else s.path.suffix[1:]] = \
                        s.path.stat().st_size
                    w = getattr(s, "_writer", None)
                    if w is not None:
                        io_s.append((w.seconds["write"], w.tell))
                        parts.append({"encode": s.encode_seconds, **w.seconds})
        dt_s, k_out = sim.dt, sim.k_out
    base = min(wall["none"])
    span = f"{res.status.t_end:g} s simulated, ended: {res.status.reason}"
    print(f"\n== {name}: {n_samples} samples ({span}, one per "
          f"{dt_s * k_out:.4g} s; step {dt_s:.4g} s), {n_segments + 1} nodes, stepper {stepper}, "
          f"display interval {display_interval_s:g} s")
    print(f"   without logs:      {base:8.3f} s wall  ({1e6 * base / n_samples:7.1f} us/sample)"
          f"  cpu {min(cpu['none']):7.3f} s (all threads)")
    out = {"base": base, "n": n_samples, "size": size}
    for cfg in configs[1:]:
        t = min(wall[cfg])
        # overhead: the median over repeats of the ratio to the run without logs of the same
        # repeat (paired, so a slow spell of the shared machine cancels out)
        ratio = np.array(wall[cfg]) / np.array(wall["none"])
        over = 100 * (float(np.median(ratio)) - 1)
        spread = f"{100 * (ratio.min() - 1):+.0f}..{100 * (ratio.max() - 1):+.0f}"
        cov = 100 * (float(np.median(np.array(cpu[cfg]) / np.array(cpu["none"]))) - 1)
        ins = float(np.median(inside[cfg]))
        ins_p = 100 * ins / base
        verdict = (f"   -> {'meets' if over <= limit else 'MISSES'} the "
                   f"{limit:g} % limit" if cfg == "both" else "")
        print(f"   with {cfg:<7}:     {t:8.3f} s wall  overhead {over:6.1f} % [{spread}] "
              f"(cpu {cov:+6.1f} %);  on the run's thread {ins:6.3f} s = {ins_p:5.1f} % "
              f"= {1e6 * ins / n_samples:5.1f} us/sample{verdict}")
        out[cfg] = t
        out[cfg + "_overhead_percent"] = over
        out[cfg + "_inside_percent"] = ins_p
    for s, b in sorted(size.items()):
        print(f"   {s:<7} file: {b / n_samples:7.0f} bytes/sample ({b / 1e6:.1f} MB)")
    if io_s:
        # the file writes themselves (the kernel copying into new page-cache memory), as timed
        # inside the MCAP writer during these runs: median rate over the runs
        bw = float(np.median([b / max(t, 1e-9) for t, b in io_s]))
        per = (size.get("mcap", 0) + size.get("rrd", 0)) / n_samples
        floor = per / bw * 1e6
        print(f"   I/O floor: in these runs the .mcap's file writes ran at {bw / 1e6:.0f} MB/s "
              f"(a new file: the kernel fills new page-cache memory); at that rate the "
              f"{per:.0f} bytes/sample of both files cost {floor:.1f} us/sample = "
              f"{100 * floor * n_samples / 1e6 / base:.1f} % of the run without logs, "
              f"whoever writes them")
        out["io_floor_percent"] = 100 * floor * n_samples / 1e6 / base
    if rrd_reference:
        r = np.array(wall["rrd"]) / np.array(wall[RRD_OLD])
        c = np.array(cpu["rrd"]) / np.array(cpu[RRD_OLD])
        print(f"   .rrd with towline:history / without (paired by repeat, median): wall "
              f"{np.median(r):.3f} [{r.min():.3f}..{r.max():.3f}], cpu {np.median(c):.3f} "
              f"[{c.min():.3f}..{c.max():.3f}], bytes {size['rrd'] / size[RRD_OLD]:.3f}")
    if parts:
        med = {k: float(np.median([p[k] for p in parts])) for k in parts[0]}
        print("   MCAP writer (wall time on its thread, median over runs): " + ", ".join(
            f"{k} {1e6 * v / n_samples:.1f}" for k, v in med.items())
            + f" us/sample (the simulator: {1e6 * base / n_samples:.1f})")
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seconds", type=float, default=1500.0,
                    help="simulated seconds of the default-interval cases (turn entry)")
    ap.add_argument("--step-seconds", type=float, default=300.0,
                    help="simulated seconds of the every-step case")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--segments", type=int, default=40)
    ap.add_argument("--display-interval", type=float, default=DEFAULT_DISPLAY_INTERVAL_S,
                    help="s of simulated time between drawings of the cable (the display "
                         "channels; towline simulate's default; 0 = every sample)")
    ap.add_argument("--only-every-step", action="store_true",
                    help="only the every-step case")
    ap.add_argument("--rrd-reference", action="store_true",
                    help="also the .rrd sink without towline:history, and the ratio")
    ap.add_argument("--full", action="store_true",
                    help="also the whole default run (turn entry until settled, then the exit; "
                         "~10 s a run with RK4), both steppers")
    a = ap.parse_args()
    print("Logging cost on the real simulator (Fig. 5 turn entry).  Overhead = wall time with "
          "the sink(s) / wall time without, minus 1; limits: 10 % at the default output "
          "interval, 25 % with every step logged.")
    kw = dict(repeats=a.repeats, n_segments=a.segments, display_interval_s=a.display_interval,
              rrd_reference=a.rrd_reference)
    if not a.only_every_step:
        run_case("default output interval, RK4", stepper="rk4", max_time=a.seconds,
                 limit=10.0, **kw)
        run_case("default output interval, implicit", stepper="implicit", max_time=a.seconds,
                 limit=10.0, **kw)
    run_case("every step logged, RK4", stepper="rk4", max_time=a.step_seconds,
             every_step=True, limit=25.0, **kw)
    if a.full:
        for st in ("rk4", "implicit"):
            run_case(f"whole default run (towline simulate), {st}", stepper=st, max_time=None,
                     limit=10.0, **{**kw, "repeats": max(1, a.repeats - 1)})


if __name__ == "__main__":
    main()
