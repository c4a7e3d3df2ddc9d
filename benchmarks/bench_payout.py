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
Simulation.run (the best of --repeat, kernels compiled beforehand), the steps taken (the
implicit stepper's internal steps, with its rejected steps), the nodes at the end, and the
payout run's CPU time over each twin's.  CPU time drifts by tens of percent on a shared
machine: the ratios, measured back to back, are the figures.
"""

from __future__ import annotations

import argparse
import dataclasses
import time
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
#: the cases: (label, deployed length for the twin (m) and its segments, or None: the payout)
CASES = (("fixed 150 m", ("150m", 15)), ("fixed 250 m", ("250m", 25)), ("payout", None))


def _case(twin):
    from towline.lumped.path import path_from_section
    from towline.scenario import build_system

    raw = tomllib.loads((ROOT / "examples" / "payout-turn.toml").read_text())
    if twin is not None:
        raw["cable"]["length"], raw["lumped"]["segments"] = twin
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


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5, help="runs per case, the best is kept")
    a = ap.parse_args()
    print("payout turn (examples/payout-turn.toml, N = 15, 300 s: straight 60 s, turn 240 s "
          "paying out 150 -> 250 m) vs the same turn at fixed length, 150 m (N = 15) and "
          "250 m (N = 25)")
    print(f"{'stepper':9s} {'case':12s} {'CPU (s)':>8s} {'steps':>7s} {'rejected':>9s} "
          f"{'nodes end':>10s} {'payout / this':>14s}")
    for stepper in ("rk4", "implicit"):
        for _, twin in CASES:
            run(stepper, twin)  # compile (or load the cache)
        best = {}
        for label, twin in CASES:
            out = [run(stepper, twin) for _ in range(max(1, a.repeat))]
            best[label] = min(out, key=lambda x: x[0])
            assert best[label][4] == "finished", (stepper, label, best[label][4])
        pay = best["payout"][0]
        for label, _ in CASES:
            cpu, steps, rej, nodes, _ = best[label]
            ratio = f"{pay / cpu:14.2f}" if label != "payout" else f"{'':14s}"
            print(f"{stepper:9s} {label:12s} {cpu:8.3f} {steps:7d} "
                  f"{'-' if rej is None else rej:>9} {nodes:10d} {ratio}")


if __name__ == "__main__":
    main()
