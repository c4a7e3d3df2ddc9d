"""Implicit stepper and discrete steady state: figures side by side (issue 6).

Prints, in one run: the default turn-entry transient (fig5) at N = 100 over a window of
WINDOW seconds (not the whole run to convergence: the RK4 reference takes minutes), wall time
of our RK4 (at its automatic stability-limited dt) and of TR-BDF2 at tol 1e-5, the body
position difference between them (fraction of the cable length), the ratio; the discrete
steady state at N = 50..800 (Newton time, agreement with the continuum solver).
MoorDyn is NOT in this run yet (see /work/notes/readme_implicit.md).  The machine has 2
cores shared with other helpers: wall times are noisy by tens of percent.
"""

import sys
import time

import numpy as np

from lumped import implicit as I
from lumped import kernel as K
from lumped.equilibrium import equilibrium
from lumped.model import LumpedOptions
from lumped.simulate import Simulation
from lumped.steady_link import steady_solution
from steady.cases import preset
from towline.scenario import build_system

WINDOW = float(sys.argv[1]) if len(sys.argv) > 1 else 600.0


def run(fn, sim, T, *extra):
    n = sim.n
    nst = int(round(T / sim.dt))
    ns = nst // sim.k_out + 2
    o = (np.zeros((ns, n, 3)), np.zeros((ns, n, 3)), np.zeros((ns, n - 1)),
         np.zeros(ns, dtype=np.int64))
    r, v = sim.r.copy(), sim.v.copy()
    t0 = time.perf_counter()
    res = fn(r, v, 0.0, 0, nst, sim.dt, sim.k_out, sim.disc.prm, sim.path.pieces,
             sim.path.table, sim.path.y0, *o, *extra)
    return time.perf_counter() - t0, res, o


def main():
    s = build_system(preset("fig5")).system
    L = s.cable.length
    print(f"turn entry, fig5, N = 100, window {WINDOW:g} s (2 shared cores)")
    for n in (100,):
        sim = Simulation(s, options=LumpedOptions(n_segments=n, output_interval=5.0),
                         compare=False)
        run(I.run_block, sim, 10.0, I.new_state(L, tol=1e-5))  # compile
        ist = I.new_state(L, tol=1e-5)
        ti, ri, oi = run(I.run_block, sim, WINDOW, ist)
        tr, rr, orr = run(K.run_block, sim, WINDOW)
        ns = rr[2]
        d = np.abs(oi[0][:ns, 0] - orr[0][:ns, 0]).max() / L
        print(f"  RK4 dt {sim.dt:.3g} s: {tr:.3f} s wall | TR-BDF2 tol 1e-5: {ti:.3f} s wall, "
              f"{int(ist[I.S_STEPS])} steps, {int(ist[I.S_NJAC])} Jacobians, "
              f"{int(ist[I.S_NRHS])} rhs | RK4/implicit = {tr / ti:.1f}x (target >= 10x) | "
              f"body max diff {d:.2e} L (target <= 1e-3)")
    print("discrete steady state (Newton only; continuum guess excluded)")
    sol = None
    for n in (50, 100, 200, 400, 800):
        eq = equilibrium(s, n, solution=sol)
        if sol is None:
            sol, _ = steady_solution(s, eq.disc.EA, speed=s.tow.speed,
                                     curvature=1 / s.tow.turn_radius)
        best = min(equilibrium(s, n, solution=sol).seconds for _ in range(3))
        eq = equilibrium(s, n, solution=sol)
        print(f"  N = {n:4d}: {best * 1e3:7.2f} ms ({eq.iterations} Newton iterations; target "
              f"<= 10 ms at N = 100) | body vs continuum: radius {eq.body_radius - sol.R0:+.2e} m, "
              f"depth {eq.depth - sol.depth:+.2e} m ({(abs(eq.body_radius - sol.R0) + abs(eq.depth - sol.depth)) / L:.1e} L)")


if __name__ == "__main__":
    main()
