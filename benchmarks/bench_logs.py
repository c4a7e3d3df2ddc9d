"""Cost of logging (MCAP + Rerun sinks) and bytes per sample of each file.

    .venv/bin/python benchmarks/bench_logs.py [--nodes 101] [--seconds 200]

Two cases, as the issue asks: the default output interval (1 sample per 0.1 s of simulated
time) and every step logged (dt = 0.01 s, so 10 samples per 0.1 s).  ``produce`` is any callable
``produce(n_samples, block_size, n_nodes, dt_out) -> iterable of SampleBlock``; by default the
synthetic stream of logs/synthetic.py, whose own cost is measured and subtracted.  Hook the real
simulator in with ``run_case(produce=..., ...)``: then 'without logging' is the simulator alone
and the overhead ratio is the issue's figure (limits: 10% default interval, 25% every step).
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
os.environ.setdefault("CI", "1")  # Rerun 0.41: no analytics

from logs.mcap_sink import McapSink  # noqa: E402
from logs.rerun_sink import RerunSink  # noqa: E402
from logs.synthetic import synthetic_blocks, synthetic_meta  # noqa: E402
from lumped.stream import RunStatus  # noqa: E402


def _synthetic(n_samples, block_size, n_nodes, dt_out):
    return synthetic_blocks(n_samples=n_samples, block_size=block_size, n_nodes=n_nodes,
                            dt_out=dt_out)


def _time(produce, args, sinks, meta) -> float:
    t0 = time.perf_counter()
    for s in sinks:
        s.open(meta)
    n = 0
    for b in produce(*args):
        for s in sinks:
            s.write(b)
        n += len(b)
    for s in sinks:
        s.close(RunStatus(reason="finished", n_samples=n))
    return time.perf_counter() - t0


def run_case(name, *, produce=_synthetic, sim_seconds=200.0, dt_out=0.1, block_size=100,
             n_nodes=101, repeats=3, sim_wall_per_sim_s=None):
    n_samples = int(round(sim_seconds / dt_out))
    args = (n_samples, block_size, n_nodes, dt_out)
    meta = synthetic_meta(n_nodes)
    with tempfile.TemporaryDirectory() as d:
        d = Path(d)
        base = min(_time(produce, args, [], meta) for _ in range(repeats))
        res = {}
        for label, make in [("mcap", lambda: [McapSink(d / "r.mcap")]),
                            ("rrd", lambda: [RerunSink(d / "r.rrd")]),
                            ("both", lambda: [McapSink(d / "r.mcap"), RerunSink(d / "r.rrd")])]:
            res[label] = min(_time(produce, args, make(), meta) for _ in range(repeats)) - base
        size = {s: (d / f"r.{s}").stat().st_size for s in ("mcap", "rrd")}
    print(f"\n== {name}: {n_samples} samples ({sim_seconds:g} s simulated, one per "
          f"{dt_out:g} s), {n_nodes} nodes, blocks of {block_size}")
    print(f"   producer alone (without logging): {base:8.3f} s wall")
    for label, t in res.items():
        print(f"   + {label:<5} sink(s):  {t:8.3f} s  = {1e6 * t / n_samples:7.1f} us/sample"
              f"  = {t / sim_seconds * 100:6.2f} % of simulated time"
              + (f"  ratio to run: {t / base * 100:5.1f} %" if produce is not _synthetic else ""))
    for s, b in size.items():
        print(f"   {s:<4} file: {b / n_samples:9.0f} bytes/sample ({b / 1e6:.1f} MB)")
    if sim_wall_per_sim_s:
        wall = sim_wall_per_sim_s * sim_seconds
        print(f"   for a simulator taking {sim_wall_per_sim_s:g} s wall per simulated s: "
              f"both sinks add {res['both'] / wall * 100:.1f} %")
    return base, res, size


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--nodes", type=int, default=101)
    ap.add_argument("--seconds", type=float, default=200.0, help="simulated seconds")
    ap.add_argument("--repeats", type=int, default=3)
    a = ap.parse_args()
    print("Logging cost (synthetic producer; its own time is subtracted).  '% of simulated "
          "time' is the logging wall time per simulated second: the simulator must take at "
          "least 10x (default interval) / 4x (every step) that for the issue's 10% / 25% "
          "limits.")
    run_case("default output interval", sim_seconds=a.seconds, dt_out=0.1, n_nodes=a.nodes,
             repeats=a.repeats)
    run_case("every step logged (dt = 0.01 s)", sim_seconds=a.seconds / 10, dt_out=0.01,
             n_nodes=a.nodes, repeats=a.repeats)


if __name__ == "__main__":
    main()
