"""Speed of the lumped-mass simulator, side by side with MoorDyn v2 (RK2), in one run.

    .venv/bin/python benchmarks/bench_lumped.py            # everything (~25 min on 2 shared cores,
                                                           # mostly the N = 200 stability searches)
    .venv/bin/python benchmarks/bench_lumped.py --quick    # N = 20, 50 only (~1.5 min)

Prints:
1. numba compile time of the first run in a fresh cache, and the start-up of a second process
   using that cache (what a user sees the second time).
2. The same constant-coefficient case in both (validation/peers/moordyn_peer.py, TowCase:
   100 m, 10 mm, 0.2 kg/m, EA 1 MN, damping ratio 0.8 of a segment's axial mode in both;
   Cdn 1.2 on d l, Cdt 0.008 on pi d l, Can 1, Cat 0; 50 kg body, 10 L, CdA 0.2 m^2,
   Ca 0.5; sea water), started hanging still and towed impulsively round a 100 m port circle
   at 2 m/s.  At N = 20, 50, 100, 200, each code at its own largest stable step (same test
   for both: no NaN/runaway, peak tension <= 1.5 x that of a run at 1/50 of a segment period,
   bisection to 2 %): wall seconds per simulated second (fastest of 3 runs, both codes, the
   two codes' runs alternating so that both see the same load on a shared machine; ours: the
   whole Simulation.run incl. sampling every 0.1 s, MoorDyn: its Step calls only), the speed
   ratio, ns per node per right-hand-side evaluation (ours alone: the
   right-hand side run_block uses, in a loop, as run_block runs it; "in-step" for both: wall
   per step / nodes / evaluations per step, RK4: 4, RK2: 2), and each code's accuracy at that
   step against its own fine-step reference (max node position error after T_ACC s,
   relative to the cable length).  Both codes' steps sit at the linear stability limit of
   the highest axial mode (damping ratio 0.8: |z| = 2.79 for RK4, 2.20 for RK2).
3. The wall time of the default case (`towline simulate`: Fig. 5, turn entry until converged
   and exit until settled) and MoorDyn's wall time for the same simulated span, estimated from
   its measured wall per simulated second on that case's constant-coefficient twin at N = 40
   at its largest stable step (MoorDyn cannot start from a steady tow nor detect convergence).
"""

from __future__ import annotations

import argparse
import math
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))

T_ACC = 2.0  # s, accuracy check span
T_STAB = 2.0  # s, stability probe span
U = 2.0
RADIUS = 100.0
ZETA = 0.8
REPEAT = 3  # timing runs per figure; the fastest is reported (shared machine)


def _print(*a):
    print(*a, flush=True)


# ----------------------------------------------------------------------------- compile time
def compile_times() -> tuple[float, float]:
    code = ("import time; t0 = time.perf_counter();"
            "from towline.scenario import build_system; from towline.lumped.simulate import Simulation;"
            "from towline.lumped.model import LumpedOptions; from towline.lumped.path import Leg;"
            "s = build_system({'preset': 'fig9-noonan'}).system;"
            "sim = Simulation(s, [Leg(kind='straight', duration=0.01)],"
            " LumpedOptions(n_segments=4, initial='hanging'), compare=False);"
            "sim.run(keep_samples=False); print(time.perf_counter() - t0)")
    with tempfile.TemporaryDirectory() as d:
        env = dict(os.environ, NUMBA_CACHE_DIR=d)
        out = []
        for _ in range(2):
            p = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                               text=True, cwd=os.path.dirname(HERE), check=True)
            out.append(float(p.stdout.strip().splitlines()[-1]))
    return out[0], out[1]


# ----------------------------------------------------------------------------- the case
def md_case():
    from towline.validation.peers.moordyn_peer import TowCase

    return TowCase(length=100.0, diameter=0.01, mass_per_length=0.2, EA=1.0e6, damping=-ZETA,
                   cdn=1.2, cdt=0.008, can=1.0, cat=0.0, rho=1025.0, g=9.80665, body_mass=50.0,
                   body_volume=0.01, body_cd=1.0, body_area=0.2, body_ca=0.5)


def our_system(case):
    from towline.steady.model import Body, Cable, Fluid, System, Tow

    fl = Fluid(density=case.rho, viscosity=1.08e-3, g=case.g, name="sea water")
    cb = Cable(length=case.length, diameter=case.diameter, mass_per_length=case.mass_per_length,
               EA=case.EA, normal_drag="constant", cd_normal=case.cdn,
               tangential_drag="perimeter", ct=case.cdt, added_mass_coefficient=case.can)
    bd = Body(mass=case.body_mass, volume=case.body_volume, drag_area=case.body_cd * case.body_area,
              added_mass_coefficient=case.body_ca)
    return System(fluid=fl, cable=cb, body=bd, tow=Tow(speed=U, turn_radius=RADIUS))


def our_sim(system, n, dt, t_end, out_dt=None):
    from towline.lumped.model import LumpedOptions
    from towline.lumped.path import Leg
    from towline.lumped.simulate import Simulation

    o = LumpedOptions(n_segments=n, dt=dt, output_interval=out_dt or dt, max_time=t_end,
                      initial="hanging", damping_ratio=ZETA, stretch_limit=1.0, stepper="rk4")
    sim = Simulation(system, [Leg(kind="turn", radius=RADIUS, direction="port", duration=1e9)],
                     o, compare=False)
    sim.v[:-1] = 0.0  # hanging STILL, then towed impulsively (as MoorDyn's static IC start)
    return sim


def path_fn():
    from towline.lumped.path import Leg, Path

    p = Path(legs=[Leg(kind="turn", radius=RADIUS, direction="port", duration=1e9)], speed0=U)

    def f(t):
        s = p.state(t)
        return s[0:3].copy(), s[3:6].copy()
    return f


def our_stable(system, n, dt, t_end, bound):
    sim = our_sim(system, n, dt, t_end, out_dt=5 * dt)
    res = sim.run(keep_samples=True)
    if res.status.reason == "blowup":
        return False
    return float(np.max(res.samples.tension)) <= bound


def our_largest_stable_dt(system, n, period, rel_tol=0.02):
    dt_ref = period / 50.0
    ref = our_sim(system, n, dt_ref, T_STAB, out_dt=5 * dt_ref).run()
    bound = 1.5 * float(np.max(ref.samples.tension))
    dt = 0.2 * period
    if our_stable(system, n, dt, T_STAB, bound):
        lo, hi = dt, 2 * dt
        while our_stable(system, n, hi, T_STAB, bound):
            lo, hi = hi, 2 * hi
    else:
        hi, lo = dt, dt / 2
        while not our_stable(system, n, lo, T_STAB, bound):
            hi, lo = lo, lo / 2
    while hi / lo > 1 + rel_tol:
        mid = math.sqrt(lo * hi)
        if our_stable(system, n, mid, T_STAB, bound):
            lo = mid
        else:
            hi = mid
    return lo


def _steps_dt(dt, t):
    """dt adjusted so that t is a whole number of steps (for like-for-like end times)."""
    k = max(1, math.ceil(t / dt - 1e-9))
    return t / k


def bench_n(n, t_speed, quick):
    from towline.lumped import kernel as K
    from towline.validation.peers.moordyn_peer import largest_stable_dt, run_moordyn, segment_period

    case = md_case()
    system = our_system(case)
    period = segment_period(case, n)
    path = path_fn()
    row = {"N": n, "period": period}
    # each code's largest stable step, then the timing runs of the two codes alternating (the
    # machine is shared: both see the same load), the fastest of REPEAT runs of each
    dt_o = our_largest_stable_dt(system, n, period)
    row["dt_ours"] = dt_o
    dt_m = largest_stable_dt(case, n, vehicle_path=path, t_end=T_STAB, rel_tol=0.02)
    row["dt_md"] = dt_m
    out_m = dt_m * max(1, round(0.1 / dt_m))
    tm = out_m * max(1, round(t_speed / out_m))
    best = best_m = math.inf
    for _ in range(REPEAT):
        sim = our_sim(system, n, dt_o, t_speed, out_dt=max(dt_o, 0.1))
        res = sim.run(keep_samples=False)
        best = min(best, res.wall_seconds)
        m = run_moordyn(case, n_segments=n, dt=dt_m, t_end=tm, vehicle_path=path,
                        output_dt=out_m)
        best_m = min(best_m, m.wall_time)
    row["wall_ours"] = best / res.t
    row["wall_md"] = best_m / tm
    row["ns_step_md"] = best_m / m.steps / (n + 1) / 2 * 1e9
    # ns per node per RHS (pure kernel, in a loop): the right-hand side run_block uses (the
    # structure-of-arrays one up to K.MAX_SOA_SEGMENTS segments)
    acc = np.zeros_like(sim.r)
    ten = np.zeros(n)
    reps = max(10, int(3e6 / n))
    prm = sim.disc.prm
    if n <= K.MAX_SOA_SEGMENTS:
        def loop(k):
            K.soa_rhs_loop(sim.r, sim.v, prm, k, None if K.simple_laws(prm) else prm)
    else:
        def loop(k):
            K.rhs_loop(sim.r, sim.v, prm, acc, ten, k, *K.variant(prm))
    loop(2)
    tb = math.inf
    csr = K.get_mxcsr() if K._X86 else None  # as run_block runs it: subnormals flushed
    if csr is not None:
        K.set_mxcsr(csr | K._MXCSR_FTZ_DAZ)
    try:
        for _ in range(REPEAT):
            t0 = time.perf_counter()
            loop(reps)
            tb = min(tb, time.perf_counter() - t0)
    finally:
        if csr is not None:
            K.set_mxcsr(csr)
    row["ns_rhs_ours"] = tb / reps / (n + 1) * 1e9
    row["ns_step_ours"] = best / res.steps / (n + 1) / 4 * 1e9
    # accuracy at the largest stable step vs a fine-step reference (same end time)
    d1 = _steps_dt(dt_o, T_ACC)
    a = our_sim(system, n, d1, T_ACC).run(keep_samples=False)
    fine = _steps_dt(period / 200.0, T_ACC)
    b = our_sim(system, n, fine, T_ACC).run(keep_samples=False)
    row["err_ours"] = float(np.max(np.linalg.norm(a.r - b.r, axis=1))) / case.length
    # --- MoorDyn's accuracy (RK2, its default)
    d2 = _steps_dt(dt_m, T_ACC)
    ma = run_moordyn(case, n_segments=n, dt=d2, t_end=T_ACC, vehicle_path=path, output_dt=T_ACC)
    f2 = _steps_dt(period / 200.0, T_ACC)
    mb = run_moordyn(case, n_segments=n, dt=f2, t_end=T_ACC, vehicle_path=path, output_dt=T_ACC)
    row["err_md"] = float(np.max(np.linalg.norm(ma.r[-1] - mb.r[-1], axis=1))) / case.length
    # the two models' fine solutions against each other (model differences, not step error)
    row["ours_vs_md"] = float(np.max(np.linalg.norm(b.r - mb.r[-1], axis=1))) / case.length
    return row


def default_case(quick):
    """Wall time of `towline simulate`'s default run; MoorDyn's estimate for the span."""
    from towline.lumped.simulate import Simulation
    from towline.scenario import build_system
    from towline.validation.peers.moordyn_peer import TowCase, largest_stable_dt, run_moordyn

    sc = build_system({"preset": "fig5"})
    sim = Simulation(sc.system, scenario_name="fig5")
    t0 = time.perf_counter()
    res = sim.run(keep_samples=False)
    wall = time.perf_counter() - t0
    s = sc.system
    fl, cb, bd = s.fluid, s.cable, s.body
    n = sim.disc.n_segments
    case = TowCase(length=cb.length, diameter=cb.diameter, mass_per_length=cb.mass(fl),
                   EA=sim.disc.EA, damping=-ZETA, cdn=1.2, cdt=0.0, can=1.0, cat=0.0,
                   rho=fl.density, g=fl.g, body_mass=bd.mass, body_volume=bd.displaced_volume(fl),
                   body_cd=1.0, body_area=bd.cda, body_ca=0.5)
    from towline.lumped.path import Leg, Path

    p = Path(legs=[Leg(kind="turn", radius=s.tow.turn_radius,
                       direction="port", duration=1e9)], speed0=s.tow.speed)

    def path(t):
        st = p.state(t)
        return st[0:3].copy(), st[3:6].copy()

    t_span = 20.0 if quick else 60.0
    dt_m = largest_stable_dt(case, n, vehicle_path=path, t_end=5.0, rel_tol=0.05)
    tm = dt_m * max(1, round(t_span / dt_m))
    m = run_moordyn(case, n_segments=n, dt=dt_m, t_end=tm, vehicle_path=path,
                    output_dt=dt_m * max(1, round(1.0 / dt_m)))
    md_per_s = m.wall_time / tm
    return {"t_sim": res.t, "wall": wall, "status": res.status.reason, "dt": sim.dt,
            "n": n, "md_dt": dt_m, "md_wall_per_s": md_per_s, "md_wall_est": md_per_s * res.t,
            "ours_wall_per_s": wall / res.t}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="N = 20, 50 only, shorter runs")
    args = ap.parse_args()
    from towline.validation.peers.moordyn_peer import moordyn_version

    _print("bench_lumped: Towline lumped-mass (RK4, numba) vs MoorDyn", moordyn_version(),
           "(RK2, C++)")
    c1, c2 = compile_times()
    _print(f"compile: first run in a fresh numba cache {c1:.2f} s (import + jit + run); "
           f"second process with that cache {c2:.2f} s")
    ns = (20, 50) if args.quick else (20, 50, 100, 200)
    t_speed = 5.0 if args.quick else 10.0
    _print(f"\nconstant-coefficient tow, impulsive start round a {RADIUS:g} m circle at {U:g} m/s,"
           f" each at its largest stable step; accuracy: max node error after {T_ACC:g} s vs "
           "its own run at 1/200 segment period, / length")
    hdr = (f"{'N':>4} {'dt ours':>9} {'dt MD':>9} {'wall/sim-s ours':>15} {'MD':>9} "
           f"{'speed-up':>8} {'ns/node/RHS ours':>16} {'(in-step)':>9} {'MD':>7} "
           f"{'err ours':>9} {'err MD':>9} {'ours-MD':>8}")
    _print(hdr)
    rows = []
    for n in ns:
        r = bench_n(n, t_speed, args.quick)
        rows.append(r)
        _print(f"{n:>4} {r['dt_ours']:>9.3g} {r['dt_md']:>9.3g} {r['wall_ours']:>15.4g} "
               f"{r['wall_md']:>9.4g} {r['wall_md'] / r['wall_ours']:>7.2f}x "
               f"{r['ns_rhs_ours']:>16.1f} {r['ns_step_ours']:>9.1f} {r['ns_step_md']:>7.1f} "
               f"{r['err_ours']:>9.2e} {r['err_md']:>9.2e} {r['ours_vs_md']:>8.1e}")
    worst = min(r["wall_md"] / r["wall_ours"] for r in rows)
    acc_ok = all(r["err_ours"] <= r["err_md"] for r in rows)
    _print(f"target >= 3x faster at every N: {'MET' if worst >= 3 else 'NOT MET'} "
           f"(worst {worst:.2f}x); accuracy equal or better at every N: "
           f"{'yes' if acc_ok else 'NO'}")
    d = default_case(args.quick)
    _print(f"\ndefault case (fig5, N = {d['n']}, dt {d['dt']:.3g} s): {d['status']} after "
           f"{d['t_sim']:.0f} s simulated in {d['wall']:.1f} s wall "
           f"({d['ours_wall_per_s'] * 1e3:.2f} ms per simulated s)")
    _print(f"  MoorDyn, same N, constant-coefficient twin, largest stable dt {d['md_dt']:.3g} s: "
           f"{d['md_wall_per_s'] * 1e3:.2f} ms per simulated s -> about {d['md_wall_est']:.0f} s "
           f"for the same {d['t_sim']:.0f} s ({d['md_wall_est'] / d['wall']:.1f}x ours)")


if __name__ == "__main__":
    main()
