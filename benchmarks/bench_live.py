"""Cost of the live view (``towline simulate --connect URL``) beside the files, on the real
simulator, and the frames the viewer gets.

    .venv/bin/python benchmarks/bench_live.py [--seconds 1500] [--repeats 3] [--full]

The viewer's side is a Rerun process started here, ``rerun --port P --bind 127.0.0.1 --save
FILE``: the gRPC server the viewer runs, writing what it receives to a file instead of drawing
it (no display needed; only loopback).  Cases, on the Fig. 5 preset (turn entry, 40 segments,
RK4 at the default 1 s output; ``--full``: the whole default run, entry until settled then the
exit):

  files         the MCAP and .rrd sinks (the ``towline simulate`` default)
  files + live  the same and the live sink streaming to the Rerun process
  viewer gone   files + live, the Rerun process killed after the first frame (the run must
                not slow down: the sink says so once and drops the rest)

Runs are interleaved (files, files + live, viewer gone, repeated) so a slow spell of the shared
machine hits all alike; the overhead is the median over repeats of the ratio of a run's wall
time to the files-only run of the same repeat, minus 1, with the smallest and largest ratio
(the spread).  The machine this was written on is shared (2 cores, other people's runs): a
run's wall time there can be 2-3 times its CPU time and moves by tens of % from one run to the
next, so the CPU figures (all threads; the live sink's own writer thread alone) are printed
beside the wall ones.  The Rerun process's own CPU time (receiving, writing) is not counted;
on a 2-core machine it competes with the run, as a viewer on the same machine would.  Frames: frames sent per second of wall time, and the longest wall time between
two frames (the limit: the newest state at >= 10 frames a second).  The live sink's setup
(connecting, the static entities) is inside the timed run, as in ``towline simulate``.
"""

from __future__ import annotations

import argparse
import gc
import os
import signal
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np

os.environ.setdefault("CI", "1")  # Rerun 0.41: no analytics

import pyarrow, rerun_bindings  # noqa: E402,F401  (imported outside the timing: the .rrd
# sink logs through them, logs/_rrd_native.py)

from towline.logs.cli import open_sinks, rerun_exe  # noqa: E402
from towline.logs.live_sink import LiveSink, free_port, grpc_url, reachable  # noqa: E402
from towline.lumped.model import LumpedOptions  # noqa: E402
from towline.lumped.simulate import Simulation  # noqa: E402
from towline.scenario import build_system  # noqa: E402

CONFIGS = ("files", "files + live", "viewer gone")


class Receiver:
    """A Rerun gRPC server process on 127.0.0.1 saving what it receives (its own group)."""

    def __init__(self, path: Path):
        self.port = free_port()
        self.proc = subprocess.Popen(
            rerun_exe() + ["--port", str(self.port), "--bind", "127.0.0.1", "--save", str(path)],
            stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
            start_new_session=True)
        t_end = time.monotonic() + 30
        while not reachable("127.0.0.1", self.port, 0.2):
            if self.proc.poll() is not None or time.monotonic() > t_end:
                raise SystemExit("the Rerun server did not start")
            time.sleep(0.05)
        self.url = grpc_url("127.0.0.1", self.port)

    def stop(self, sig=signal.SIGINT):
        if self.proc.poll() is None:
            os.killpg(self.proc.pid, sig)
            try:
                self.proc.wait(timeout=20)
            except subprocess.TimeoutExpired:
                os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait()


class _KillAfterFirstFrame:
    """A sink after the live one: once the live sink has sent a frame, kill the receiver."""

    def __init__(self, live: LiveSink, rx: Receiver):
        self.live, self.rx, self.done = live, rx, False

    def open(self, meta):
        pass

    def write(self, block):
        if not self.done and self.live.frames > 0:
            self.rx.stop(signal.SIGKILL)
            self.done = True

    def close(self, status):
        pass


def run_case(name: str, *, max_time: float | None, repeats: int, stepper: str = "rk4",
             limit: float = 10.0) -> None:
    sc = build_system({"preset": "fig5"})

    def make():
        kw = dict(stepper=stepper)
        if max_time is not None:
            kw["max_time"] = max_time
        return Simulation(sc.system, options=LumpedOptions(**kw), compare=False)

    make().run(keep_samples=False)  # compile / load the numba cache
    wall = {c: [] for c in CONFIGS}
    cpu = {c: [] for c in CONFIGS}
    fps, gaps, said, rows, sink_cpu = [], [], [], [], []
    n = 0
    with tempfile.TemporaryDirectory() as d:
        d = Path(d)
        for rep in range(repeats):
            for cfg in CONFIGS[rep % 3:] + CONFIGS[:rep % 3]:  # the order rotates
                sinks = open_sinks(d / f"run{rep}", flush_interval_s=2.0)
                rx = live = None
                if cfg != "files":
                    rx = Receiver(d / f"received{rep}-{len(wall[cfg])}.rrd")
                    live = LiveSink(rx.url, say=said.append)
                    sinks.append(live)
                    if cfg == "viewer gone":
                        sinks.append(_KillAfterFirstFrame(live, rx))
                sim = make()
                gc.collect()
                time.sleep(0.3)
                c0, t0 = time.process_time(), time.perf_counter()
                res = sim.run(sinks, keep_samples=False)
                w = time.perf_counter() - t0
                wall[cfg].append(w)
                cpu[cfg].append(time.process_time() - c0)
                n = res.status.n_samples
                if cfg == "files + live":
                    ft = np.array([t0] + live.frame_times)
                    fps.append(live.frames / w)
                    gaps.append(float(np.max(np.diff(ft))) if len(ft) > 1 else w)
                    rows.append(live.n_sent)
                    sink_cpu.append(live.cpu_seconds)
                if rx is not None:
                    rx.stop()
    base = np.array(wall["files"])
    print(f"\n== {name}: {n} samples, stepper {stepper}, {repeats} repeats")
    print(f"   files only:     {np.min(base):7.3f} s wall (best), cpu {np.min(cpu['files']):.3f} s "
          f"(all threads)")
    for cfg in CONFIGS[1:]:
        ratio = np.array(wall[cfg]) / base
        over = 100 * (float(np.median(ratio)) - 1)
        lo, hi = 100 * (ratio.min() - 1), 100 * (ratio.max() - 1)
        cov = 100 * (float(np.median(np.array(cpu[cfg]) / np.array(cpu["files"]))) - 1)
        print(f"   {cfg:<14}: {np.min(wall[cfg]):7.3f} s wall (best)  overhead {over:+6.1f} % "
              f"(median; spread {lo:+.1f} .. {hi:+.1f} %; cpu {cov:+.1f} %) -> "
              f"{'meets' if over <= limit else 'MISSES'} the {limit:g} % limit")
    sc_ = np.array(sink_cpu) / base
    print(f"   the live sink's own thread: {1e3 * np.median(sink_cpu):.0f} ms cpu a run = "
          f"{100 * np.median(sc_):.1f} % of the files-only wall time (median; "
          f"{100 * sc_.min():.1f} .. {100 * sc_.max():.1f} %)")
    print(f"   live frames: {np.median(fps):.1f} per second of wall time (median; "
          f"{min(fps):.1f} .. {max(fps):.1f}), longest gap {max(gaps) * 1e3:.0f} ms; plot rows "
          f"sent {min(rows)} of {n} samples")
    print(f"   viewer gone: said {len([s for s in said if 'went away' in s])} time(s) in "
          f"{repeats} run(s)")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seconds", type=float, default=1500.0,
                    help="simulated seconds of the turn entry")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--full", action="store_true",
                    help="also the whole default run (entry until settled, then the exit)")
    a = ap.parse_args()
    print("Live view beside the files (Fig. 5 turn entry, RK4, default 1 s output).  Overhead = "
          "wall time with the live view / files only, minus 1; limit 10 %.")
    run_case(f"turn entry, {a.seconds:g} s", max_time=a.seconds, repeats=a.repeats)
    if a.full:
        run_case("whole default run (towline simulate --stepper rk4)", max_time=None,
                 repeats=a.repeats)


if __name__ == "__main__":
    main()
