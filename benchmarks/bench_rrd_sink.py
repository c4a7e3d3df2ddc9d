"""Cost per sample of the Rerun (.rrd) sink alone, on synthetic blocks at dense output.

    .venv/bin/python benchmarks/bench_rrd_sink.py [--nodes 41] [--samples 20000] [--block 2000]
                                                  [--dt-out 0.00885] [--repeats 5]
                                                  [--intervals 0,0.05,0.1] [--sim-us 8.9]
                                                  [--history both|on|off]

Every simulator step a sample (the issue's hardest case): at the Fig. 5 default (41 nodes) an
RK4 step costs about ``--sim-us`` us, so logging may add 25 % of that per sample.  For each
``cable_interval_s`` the sink writes ``--samples`` samples (in blocks of ``--block``) and is
closed; shown per sample:

  wall       write() calls + close(), on the calling thread
  sink CPU   CPU time of the calling thread (Python, numpy, the numba kernel, Rerun's chunk
             building; close() waits for Rerun's threads without using CPU)
  all CPU    CPU time of the whole process over the same span: adds Rerun's batcher and file
             writer threads (Arrow IPC encoding, LZ4, the writes)
  B/sample   size of the .rrd

and "all CPU / budget", the ratio of all-thread CPU to 25 % of ``--sim-us``.  Figures are the
best and the median of ``--repeats`` runs after one warm-up run (numba's cache load, first
allocations); the machine's noise between runs is large, read the medians with it in mind.

``--history both`` (the default) runs each interval with the sink's ``towline:history``
component (what `towline export` and `towline plot` read from an .rrd alone; ``on``) and
without it (``off``, the recording as it was before, but for the body tension plot), their
repeats interleaved, and prints the ratios on/off of the median all-thread CPU and of the
bytes per sample.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

os.environ.setdefault("CI", "1")  # Rerun 0.41: no analytics

from towline.logs.rerun_sink import RerunSink  # noqa: E402
from towline.logs.synthetic import synthetic_blocks, synthetic_meta  # noqa: E402
from towline.lumped.stream import RunStatus  # noqa: E402


def one_run(path, meta, blocks, n, cable_interval_s, history=True):
    sink = RerunSink(path, flush_interval_s=1e9, cable_interval_s=cable_interval_s,
                     history=history)
    sink.open(meta)
    w0, c0, t0 = time.perf_counter(), time.process_time(), time.thread_time()
    for b in blocks:
        sink.write(b)
    sink.close(RunStatus(reason="finished", n_samples=n))
    f = 1e6 / n
    return ((time.perf_counter() - w0) * f, (time.thread_time() - t0) * f,
            (time.process_time() - c0) * f, os.path.getsize(path) / n)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--nodes", type=int, default=41)
    ap.add_argument("--samples", type=int, default=20000)
    ap.add_argument("--block", type=int, default=2000)
    ap.add_argument("--dt-out", type=float, default=0.00885, help="s between samples")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--intervals", default="0,0.05,0.1", help="cable_interval_s values (s)")
    ap.add_argument("--sim-us", type=float, default=8.9,
                    help="simulator cost per step (us) the 25 %% budget is taken of")
    ap.add_argument("--history", choices=("both", "on", "off"), default="both",
                    help="with the towline:history component, without, or both side by side")
    a = ap.parse_args(argv)
    modes = {"both": (True, False), "on": (True,), "off": (False,)}[a.history]
    meta = synthetic_meta(a.nodes)
    blocks = list(synthetic_blocks(a.samples, a.block, n_nodes=a.nodes, dt_out=a.dt_out))
    budget = 0.25 * a.sim_us
    print(f"{a.nodes} nodes, {a.samples} samples every {a.dt_out:g} s in blocks of {a.block}; "
          f"budget 25 % of {a.sim_us:g} us = {budget:.2f} us/sample")
    print(f"{'cable_interval_s':>16} {'history':>7} | {'wall us':>13} | {'sink CPU us':>13} | "
          f"{'all CPU us':>13} | {'B/sample':>8} | all CPU / budget")
    print(f"{'':>24} | {'best  median':>13} | {'best  median':>13} | {'best  median':>13} |")
    with tempfile.TemporaryDirectory() as d:
        for iv in (float(x) for x in a.intervals.split(",")):
            for h in modes:
                one_run(Path(d) / "warm.rrd", meta, blocks, a.samples, iv, h)
            runs = {h: [] for h in modes}
            for i in range(a.repeats):  # interleaved: the machine's drift hits both alike
                for h in modes:
                    runs[h].append(one_run(Path(d) / f"r{i}{h}.rrd", meta, blocks, a.samples,
                                           iv, h))
            med = {}
            for h in modes:
                r = np.array(runs[h])
                best, med[h] = r.min(axis=0), np.median(r, axis=0)
                m = med[h]
                print(f"{iv:>16g} {'on' if h else 'off':>7} | {best[0]:5.2f} {m[0]:6.2f} | "
                      f"{best[1]:5.2f} {m[1]:6.2f} | {best[2]:5.2f} {m[2]:6.2f} | {m[3]:8.0f} | "
                      f"{best[2] / budget:.2f} (median {m[2] / budget:.2f})")
            if len(modes) == 2:
                on, off = med[True], med[False]
                print(f"{'':>16} {'on/off':>7} | {'':>13} | {'':>13} | {on[2] / off[2]:13.2f} | "
                      f"{on[3] / off[3]:8.2f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
