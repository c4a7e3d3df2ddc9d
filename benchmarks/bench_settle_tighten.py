"""What tightening the implicit step tolerance on a stalled leg costs and buys, side by side in
one run (lumped/legs.py Itinerary.tighten_step_tol, docs/settled-verdict.md).

    .venv/bin/python benchmarks/bench_settle_tighten.py      # ~1 min on 2 shared cores

Fig. 5 (the default `towline simulate` case: turn entry until converged, then the exit), N = 20,
implicit TR-BDF2 at the default tolerances, twice: as the run does it (a leg that stalls off its
discrete steady state tightens the step tolerance tenfold, at most once a window), and the
reference without tightening (STEP_TOL_FLOOR raised so that no tightening is allowed: the leg
ends off_equilibrium as before).  Prints, for each: the turn leg's body radius, depth and top
tension against its discrete steady state (%), whether it ended off_equilibrium, the step
tolerance it ended with, when it converged (s), steps, rhs evaluations, Newton failures and
the wall time of Simulation.run (best of 2, the first call compiles), and the ratios.  Step and
rhs counts are deterministic; wall times drift by tens of % on this shared machine.
"""

from __future__ import annotations

import time


def run(tighten: bool):
    from towline.lumped import legs as L
    from towline.lumped import simulate as S
    from towline.lumped.model import LumpedOptions
    from towline.scenario import build_system
    from towline.steady.cases import preset

    floor = L.STEP_TOL_FLOOR
    L.STEP_TOL_FLOOR = floor if tighten else 1.0
    try:
        best, res = float("inf"), None
        for _ in range(2):
            sim = S.Simulation(build_system(preset("fig5")).system, None,
                               LumpedOptions(n_segments=20, stepper="implicit"))
            t0 = time.perf_counter()
            res = sim.run(keep_samples=False)
            best = min(best, time.perf_counter() - t0)
    finally:
        L.STEP_TOL_FLOOR = floor
    return res, best


def main():
    rows = {}
    for label, tighten in (("reference (no tightening)", False), ("tightened", True)):
        res, wall = run(tighten)
        turn = res.legs[0]
        d = turn.equilibrium_diff_percent
        st = res.stepper_stats
        rows[label] = (st, wall)
        print(f"{label:27s} radius {d['body_radius']:+.4f} %  depth {d['body_depth']:+.4f} %  "
              f"top T {d['top_tension']:+.4f} %  off_equilibrium {turn.off_equilibrium}  "
              f"step_tol {turn.step_tol:.0e}  converged at {turn.t_converged:.0f} s  "
              f"steps {st['steps']}  rhs {st['rhs_evaluations']}  "
              f"Newton failures {st['newton_failures']}  wall {wall:.2f} s", flush=True)
    (a, wa), (b, wb) = rows.values()
    print(f"ratio tightened / reference: steps {b['steps'] / a['steps']:.2f}, rhs evaluations "
          f"{b['rhs_evaluations'] / a['rhs_evaluations']:.2f}, wall {wb / wa:.2f}")


if __name__ == "__main__":
    main()
