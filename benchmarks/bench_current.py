"""What a current profile costs the lumped model, side by side with a uniform current, in one run.

    .venv/bin/python benchmarks/bench_current.py        # ~1 min on 2 shared cores

The case: examples/sheared-current.toml (validation/cases_current.py SCENARIO: WHOI Cable's
1000 m cable and sled at 5 kn in a 3-row profile), against the same system in a uniform current
equal to the profile's surface value (the same time step: the automatic dt depends on the
largest current speed, the same here).  Prints, fastest of several repeats:
1. ns per node per right-hand-side evaluation at N = 20, 100: RK4's structure-of-arrays block
   (kernel.soa_rhs_loop, the current looked up once per segment into rows by _currents_soa,
   then the vectorized segment pass) and the (N+1, 3) right-hand side the implicit stepper
   and the discrete steady state call (kernel.rhs_loop), uniform vs profile and their ratio;
2. a whole straight-tow run of 300 s at N = 40, started hanging still below the ship
   (Simulation.run, sampling every 1 s), with RK4 (the same steps in both) and with the
   implicit stepper at a step tolerance of 1e-7 of the length (wall per step: its steps follow
   the motion), uniform vs profile.
Wall times drift by tens of percent on a shared machine: read the ratios.
"""

from __future__ import annotations

import tomllib
from dataclasses import replace

import numpy as np

from bench_steady import best  # fastest of n calls (s); benchmarks/ is the script's folder


def main() -> int:
    from towline.lumped import kernel as K
    from towline.lumped.model import LumpedOptions
    from towline.lumped.path import Leg
    from towline.lumped.simulate import Simulation
    from towline.scenario import build_system
    from towline.steady.current import Current
    from towline.validation.cases_current import SCENARIO

    prof = build_system(tomllib.loads(SCENARIO)).system
    c = prof.current
    uni = replace(prof, current=Current.uniform_of(c.along[0], c.across[0]))
    print("1. ns per node per right-hand side (uniform | profile | ratio)")
    for n in (20, 100):
        row = []
        for sysm in (uni, prof):
            sim = Simulation(sysm, [Leg(kind="straight", duration=1.0)],
                             LumpedOptions(n_segments=n, stepper="rk4"), start="straight")
            r, v, prm = sim.r, sim.v, sim.disc.prm
            g, pa = K.law_arg(prm), K.profile_arg(prm)
            acc, ten = np.zeros_like(r), np.zeros(n)
            reps = 200_000 // n
            K.soa_rhs_loop(r, v, prm, 10, g, pa)
            pr, arc = K.variant(prm)
            K.rhs_loop(r, v, prm, acc, ten, 10, pr, arc)
            a = best(lambda: K.soa_rhs_loop(r, v, prm, reps, g, pa), 15) / reps / (n + 1)
            b = best(lambda: K.rhs_loop(r, v, prm, acc, ten, reps, pr, arc), 15) / reps / (n + 1)
            row.append((a * 1e9, b * 1e9))
        (ua, ub), (pa_, pb) = row
        print(f"  N = {n:3d}  RK4 SoA block {ua:6.2f} | {pa_:6.2f} | {pa_ / ua:4.2f}x    "
              f"(N+1, 3) rhs {ub:6.2f} | {pb:6.2f} | {pb / ub:4.2f}x")
    print("2. 300 s of a straight tow from hanging, N = 40 (uniform | profile | ratio)")
    for stepper in ("rk4", "implicit"):
        out = []
        for sysm in (uni, prof):
            def run():
                o = LumpedOptions(n_segments=40, stepper=stepper, max_time=300.0,
                                  initial="hanging", step_tol=1e-7)
                sim = Simulation(sysm, [Leg(kind="straight", duration=300.0)], o,
                                 start="straight")
                return sim.run(keep_samples=False)
            res = run()  # compile / load the cache
            steps = res.stepper_stats.get("steps") if res.stepper_stats else None
            steps = steps or res.steps
            out.append((best(run, 3), steps))
        (wu, su), (wp, sp) = out
        print(f"  {stepper:8s} wall {wu:7.3f} s ({su} steps) | {wp:7.3f} s ({sp} steps) | "
              f"per step {(wp / sp) / (wu / su):4.2f}x")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
