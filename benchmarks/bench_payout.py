"""Payout during a turn against the same turn at fixed length, side by side in one run, with
each stepper (issue 16: a payout turn costs at most 1.5x the fixed-length turn).

    .venv/bin/python benchmarks/bench_payout.py            # ~1-2 min on 2 shared cores
    .venv/bin/python benchmarks/bench_payout.py --repeat 9 # best of 9 per case (default 5)

The case is examples/payout-turn.toml (a towfish on 150 m of cable at 3 m/s; a minute
straight, then a 240 s starboard turn on a 300 m radius during which the winch pays out to
250 m at 1 m/s), at N = 15, over the straight leg and the turn (300 s, samples every 1 s).
The fixed-length twin runs the same legs without the winch (150 m throughout).  For each
stepper the wall time of Simulation.run (the best of --repeat, kernels compiled beforehand)
of both, their ratio, the steps taken (the implicit stepper's internal steps) and the nodes
at the end.  Wall times drift by tens of percent on a shared machine: the ratio, measured
back to back, is the figure.
"""

from __future__ import annotations

import argparse
import dataclasses
import time
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _case(winch: bool):
    from towline.lumped.path import path_from_section
    from towline.scenario import build_system

    raw = tomllib.loads((ROOT / "examples" / "payout-turn.toml").read_text())
    sc = build_system(raw)
    legs, _ = path_from_section(raw["path"], sc.system.tow)
    legs = legs[:2]  # the straight leg and the turn: 300 s
    if not winch:
        legs = [dataclasses.replace(lg, length=None, winch_speed=None, winch_accel=None)
                for lg in legs]
    return sc.system, legs, raw["lumped"]


def run(stepper: str, winch: bool):
    from towline.lumped.model import options_from_section
    from towline.lumped.simulate import Simulation

    system, legs, lsec = _case(winch)
    opts = options_from_section(lsec, stepper=stepper, output_interval=1.0)
    sim = Simulation(system, legs, opts, compare=False)
    t0 = time.perf_counter()
    res = sim.run()
    wall = time.perf_counter() - t0
    steps = res.stepper_stats["steps"] if res.stepper_stats else res.steps
    return wall, steps, sim.r.shape[0], res.status.reason


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5, help="runs per case, the best is kept")
    a = ap.parse_args()
    print("payout turn (examples/payout-turn.toml, N = 15, 300 s: straight 60 s, turn 240 s "
          "paying out 150 -> 250 m) vs the same turn at fixed length")
    print(f"{'stepper':9s} {'fixed (s)':>10s} {'payout (s)':>11s} {'ratio':>7s} "
          f"{'steps fixed':>12s} {'steps payout':>13s} {'nodes end':>10s}")
    for stepper in ("rk4", "implicit"):
        run(stepper, False)  # compile (or load the cache)
        run(stepper, True)
        best = {}
        for w in (False, True):
            out = [run(stepper, w) for _ in range(max(1, a.repeat))]
            best[w] = min(out, key=lambda x: x[0])
        f, p = best[False], best[True]
        print(f"{stepper:9s} {f[0]:10.3f} {p[0]:11.3f} {p[0] / f[0]:7.2f} {f[1]:12d} "
              f"{p[1]:13d} {f[2]:>4d}->{p[2]:<4d}")


if __name__ == "__main__":
    main()
