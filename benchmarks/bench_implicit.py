"""Implicit stepper and discrete steady state: figures side by side, in one run (issue 6).

    .venv/bin/python benchmarks/bench_implicit.py            # ~5-10 min on 2 shared cores
    .venv/bin/python benchmarks/bench_implicit.py --quick    # shorter window, no MoorDyn search
    .venv/bin/python benchmarks/bench_implicit.py --steady-state-only   # section 3 alone

Prints:
1. The default turn-entry transient (`towline simulate`'s default: Fig. 5, 6 kn into a 1000 ft
   port turn from the steady straight tow, 30 s rudder ramp) at N = 100 over a window of
   WINDOW s (default 600 s: the entry transient, a full revolution is 620 s): the wall time
   of a whole Simulation.run (sampling every 1 s, convergence bookkeeping included) for
   - a FINE-STEP RK4 reference (dt / 4),
   - our RK4 at its automatic (stability-limited) dt,
   - our implicit stepper (TR-BDF2) at step tolerances 1e-3 .. 1e-6 of the cable length,
   and each one's largest body-position difference from the reference over every sample of
   the window (fraction of the cable length; target <= 1e-3), with the ratios.  The same
   for a WHOI-like turn entry (WHOI Cable's towed-vehicle example, 1000 m of cable, without
   its current, into a 500 m port turn; `--no-whoi` skips it): a speed-up belongs to its case.
2. MoorDyn v2 (RK2) on the same window: the constant-coefficient twin of the case at N = 100
   (validation/peers/moordyn_peer.py, as benchmarks/bench_lumped.py builds it) at its
   largest stable step (bisection, 5 %), wall time measured on a shorter span and scaled to
   the window (its cost per step is constant; it cannot start from a steady tow).
3. The discrete steady state (lumped/equilibrium.py) at N = 50 .. 800: Newton time (fastest
   of 3; the continuum first guess excluded and shown apart), iterations, body radius and
   depth against the continuum solver (elastic, Morison added mass, same EA: 1/N^2); and at
   N = 40 and 100 against the time-domain run (implicit, step tol 1e-9) started from the
   continuum shape and run until the shape changes by less than 1e-8 of the length per
   revolution.
4. Cost against N (50 .. 800): the implicit stepper on the entry window, wall / N.
The machine has 2 cores shared with other helpers: wall times are noisy by tens of percent.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))

ZETA = 0.8


def _p(*a):
    print(*a, flush=True)


def fig5():
    from towline.scenario import build_system

    return build_system({"preset": "fig5"}).system


WHOI_TURN_RADIUS = "500m"


def whoi_turn():
    """A WHOI-like turn entry: WHOI Cable's towed-vehicle example (1000 m of 17.3 mm cable, a
    1135 kg sled, 2.57 m/s; steady/cases.py) without its current, into a 500 m port turn."""
    from towline.scenario import build_system

    return build_system({"preset": "whoi-towed",
                         "tow": {"turn_radius": WHOI_TURN_RADIUS, "current": 0.0}}).system


def entry_run(system, n, window, **opt):
    """The default turn entry (turn until converged, then straight), stopped at `window`."""
    from towline.lumped.model import LumpedOptions
    from towline.lumped.simulate import Simulation

    o = LumpedOptions(n_segments=n, output_interval=1.0, max_time=window, **opt)
    sim = Simulation(system, options=o, compare=False)
    t0 = time.perf_counter()
    res = sim.run()
    wall = time.perf_counter() - t0
    return wall, res, sim


def transient(system, n, window, quick, label="fig5"):
    from towline.lumped.model import LumpedOptions, discretize

    L = system.cable.length
    dt_auto = discretize(system, LumpedOptions(n_segments=n)).dt
    # fine step: a whole number of steps per 1 s sample
    k = 4 * math.ceil(1.0 / dt_auto)
    entry_run(system, n, 5.0, stepper="implicit")  # compile / load caches
    entry_run(system, n, 5.0)
    w_ref, ref, _ = entry_run(system, n, window, dt=1.0 / k)
    rows = []
    w_rk, rk, s_rk = entry_run(system, n, window)
    rows.append(("RK4 dt %.3g ms" % (s_rk.dt * 1e3), w_rk, rk, None))
    for tol in ((1e-3, 1e-5) if quick else (1e-3, 1e-4, 1e-5, 1e-6)):
        w, res, _ = entry_run(system, n, window, stepper="implicit", step_tol=tol,
                              tol=max(1e-4, 10 * tol))
        rows.append((f"implicit step tol {tol:.0e}", w, res, res.stepper_stats))
    body_ref = ref.samples.r[:, 0]
    _p(f"1. turn entry, {label}, N = {n}, window {window:g} s, samples every 1 s "
       f"({len(body_ref)} samples)")
    _p(f"   fine-step RK4 reference: dt = {1e3 / k:.3g} ms, {w_ref:.2f} s wall")
    out = {}
    for name, w, res, st in rows:
        assert len(res.samples) == len(body_ref)
        err = float(np.max(np.linalg.norm(res.samples.r[:, 0] - body_ref, axis=1))) / L
        terr = float(np.max(np.abs(res.samples.tension - ref.samples.tension))
                     / np.max(ref.samples.tension))
        extra = (f", {st['steps']} steps, {st['newton_failures']} Newton retries, "
                 f"{st['rhs_evaluations']} rhs" if st else "")
        ratio = f" ({w_rk / w:.0f}x less wall than RK4)" if st else ""
        _p(f"   {name:24s}: {w:7.3f} s wall{ratio}, body error {err:.1e} L (target <= 1e-3), "
           f"tension {100 * terr:.2f} % of peak{extra}")
        out[name] = (w, err)
    return out, w_rk


def moordyn(system, n, window, quick):
    """MoorDyn's wall time for the window at its largest stable step (estimate: measured on a
    shorter span, scaled)."""
    from towline.lumped.model import LumpedOptions, discretize
    from towline.lumped.path import Leg, Path
    from towline.validation.peers.moordyn_peer import (TowCase, largest_stable_dt, moordyn_version,
                                               run_moordyn)

    fl, cb, bd = system.fluid, system.cable, system.body
    ea = discretize(system, LumpedOptions(n_segments=n)).EA
    case = TowCase(length=cb.length, diameter=cb.diameter, mass_per_length=cb.mass(fl), EA=ea,
                   damping=-ZETA, cdn=1.2, cdt=0.0, can=1.0, cat=0.0, rho=fl.density, g=fl.g,
                   body_mass=bd.mass, body_volume=bd.displaced_volume(fl), body_cd=1.0,
                   body_area=bd.cda, body_ca=0.5)
    p = Path(legs=[Leg(kind="turn", radius=system.tow.turn_radius, direction="port",
                       duration=1e9)], speed0=system.tow.speed)

    def path(t):
        st = p.state(t)
        return st[0:3].copy(), st[3:6].copy()

    t0 = time.perf_counter()
    dt_m = largest_stable_dt(case, n, vehicle_path=path, t_end=5.0, rel_tol=0.05)
    t_search = time.perf_counter() - t0
    span = 10.0 if quick else 30.0
    tm = dt_m * max(1, round(span / dt_m))
    m = run_moordyn(case, n_segments=n, dt=dt_m, t_end=tm, vehicle_path=path,
                    output_dt=dt_m * max(1, round(1.0 / dt_m)))
    per_s = m.wall_time / tm
    _p(f"2. MoorDyn {moordyn_version()} (RK2) N = {n}: largest stable dt {dt_m * 1e3:.3g} ms "
       f"(search {t_search:.0f} s), {per_s:.3g} s wall per simulated s (measured over "
       f"{tm:.3g} s) -> {per_s * window:.1f} s for the {window:g} s window")
    return per_s * window


def steady_state(system, quick):
    from towline.lumped.equilibrium import equilibrium
    from towline.lumped.steady_link import steady_solution

    L = system.cable.length
    _p("3. discrete steady state (Newton; the continuum guess apart)")
    sol = None
    for n in ((50, 100, 200) if quick else (50, 100, 200, 400, 800)):
        eq = equilibrium(system, n, solution=sol)
        if sol is None:
            sol, _ = steady_solution(system, eq.disc.EA, speed=system.tow.speed,
                                     curvature=1 / system.tow.turn_radius)
        best = min(equilibrium(system, n, solution=sol).seconds for _ in range(3))
        eq = equilibrium(system, n, solution=sol)
        dr = eq.body_radius - sol.R0
        dd = eq.depth - sol.depth
        _p(f"   N = {n:4d}: {best * 1e3:7.2f} ms Newton ({eq.iterations} iterations; target "
           f"<= 10 ms at N = 100), guess {eq.guess_seconds * 1e3:.1f} ms | vs continuum: radius "
           f"{dr:+.2e} m, depth {dd:+.2e} m ({math.hypot(dr, dd) / L:.1e} L)")
    t_all = []
    for _ in range(3):
        t0 = time.perf_counter()
        eq = equilibrium(system, 100)
        t_all.append(time.perf_counter() - t0)
    _p(f"   N =  100 from scratch (as Simulation and `towline steady` call it, the continuum "
       f"solve for the first guess included): {min(t_all) * 1e3:.1f} ms, of which Newton "
       f"{eq.seconds * 1e3:.2f} ms")
    from towline.lumped.model import LumpedOptions
    from towline.lumped.path import Leg
    from towline.lumped.simulate import Simulation
    from towline.lumped.steady_link import rigid_velocities, vehicle_frame_to_inertial

    for n in ((40,) if quick else (40, 100)):
        legs = [Leg(kind="turn", radius=system.tow.turn_radius, direction="port",
                    until="converged")]
        o = LumpedOptions(n_segments=n, output_interval=5.0, tol=1e-8, step_tol=1e-9,
                          stepper="implicit", max_time=40000.0)
        sim = Simulation(system, legs, o, start="turn", compare=False)
        eq = sim.initial_equilibrium
        vs = sim.path.state(0.0)
        s = np.arange(sim.n) * sim.disc.L0
        s[-1] = L
        cont = sim._steady_initial.shape_in_vehicle_frame(s)
        r = vehicle_frame_to_inertial(cont, vs)
        r[-1] = vs[0:3]
        sim.r[:] = r
        sim.v[:] = rigid_velocities(r, sim.path, 0.0)
        t0 = time.perf_counter()
        res = sim.run(keep_samples=False)
        w = time.perf_counter() - t0
        X = sim._vehicle_frame(res.r, res.r[-1], sim.path.state(res.t)[9])
        _p(f"   N = {n:4d}: time domain from the continuum shape ({np.abs(cont - eq.r).max() / L:.1e}"
           f" L off) {res.status.reason} at t = {res.t:.0f} s ({w:.1f} s wall): settled vs "
           f"equilibrium {np.abs(X - eq.r).max() / L:.1e} L (target <= 1e-6)")


def cost_vs_n(system, window, quick):
    _p(f"4. cost against N: implicit (step tol 1e-5), turn entry over {window:g} s")
    prev = None
    for n in ((50, 100, 200) if quick else (50, 100, 200, 400, 800)):
        entry_run(system, n, 2.0, stepper="implicit")
        w, res, _ = entry_run(system, n, window, stepper="implicit")
        st = res.stepper_stats
        per = w / n
        _p(f"   N = {n:4d}: {w:7.3f} s wall, {st['steps']} steps, {st['newton_failures']} "
           f"retries, {1e3 * per:.3f} ms per segment" +
           (f" (x{per / prev:.2f} per segment vs the previous N)" if prev else ""))
        prev = per


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="shorter window, fewer N, MoorDyn "
                                                         "on a shorter span")
    ap.add_argument("--window", type=float, default=None, help="entry window (s), default 600")
    ap.add_argument("--no-moordyn", action="store_true")
    ap.add_argument("--no-whoi", action="store_true", help="skip the WHOI-like turn entry")
    ap.add_argument("--steady-state-only", action="store_true",
                    help="section 3 alone (the discrete steady state)")
    args = ap.parse_args()
    window = args.window or (200.0 if args.quick else 600.0)
    s = fig5()
    if args.steady_state_only:
        steady_state(s, args.quick)
        return
    n = 100
    res, w_rk = transient(s, n, window, args.quick)
    ok = {k: v for k, v in res.items() if k.startswith("implicit") and v[1] <= 1e-3}
    best = min(ok.items(), key=lambda kv: kv[1][0]) if ok else None
    w_md = None
    if not args.no_moordyn:
        try:
            w_md = moordyn(s, n, window, args.quick)
        except Exception as e:  # moordyn not installed, or its run failed
            _p(f"2. MoorDyn: not run ({type(e).__name__}: {e})")
    if best:
        name, (w_im, err) = best
        _p(f"   => fastest implicit within 1e-3 L: {name} ({err:.1e} L), {w_im:.3f} s: "
           f"{w_rk / w_im:.0f}x less wall than our RK4 (target >= 10x)" +
           (f", {w_md / w_im:.0f}x less than MoorDyn (target >= 30x)" if w_md else ""))
    if not args.no_whoi:
        transient(whoi_turn(), n, window, args.quick,
                                  label=f"WHOI-like (1000 m cable, {WHOI_TURN_RADIUS} port turn)")
    steady_state(s, args.quick)
    cost_vs_n(s, min(window, 300.0), args.quick)


if __name__ == "__main__":
    main()
