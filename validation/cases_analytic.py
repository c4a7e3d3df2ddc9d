"""Analytic limits: hanging still, the whirling chain in vacuum (Bessel response with an end
mass; Kolodner's critical speeds, shifted by the end mass; several solutions just above the
first one), and the critical angle of a long cable in straight tow."""

from __future__ import annotations

import math

import numpy as np

from . import analytic as A
from .common import plt, system
from .registry import CaseResult, case, check

G = 9.80665


def _hanging_raw(speed=0.0):
    return {"name": "hanging", "fluid": {"preset": "fresh_water", "temperature": "10C"},
            "cable": {"length": "500m", "diameter": "0.0127m", "weight_per_length": "4.4N/m",
                      "EA": "2e6N"},
            "body": {"shape": "sphere", "diameter": "0.3658m", "weight": "1112N"},
            "tow": {"speed": speed}}


@case("hanging-still", "Hanging still: T(s) = w_B + w s, stretched depth", group="analytic")
def hanging_still(ctx):
    """A 500 m elastic cable (EA = 2e6 N, so the static stretch is ~0.1 %) hanging still below
    a vehicle at rest, with a sphere at its end.  Exact: T(s) = w_B + w s and the depth is
    l + (w_B l + w l^2 / 2) / EA (the stretch integrated along the unstretched length).

    Tolerances.  Steady solver: 1e-8 relative on T along s, the top tension and the depth (its
    integrator runs at rtol 1e-10; 1e-8 leaves room for the sum of steps, not for any physics
    error).  Lumped model (N = 10, settled in the time domain from hanging unstretched): a
    chain of point masses with the segment weight lumped half to each node carries exactly the
    continuum tension at each segment midpoint, and a linear T makes each segment's stretch
    exact, so the discrete answer is exact for any N; what is left is the settling criterion
    (tol 1e-6 of the length here, i.e. 5e-4 m) -> 1e-5 relative on the depth and on the segment
    tensions (T per segment read at its midpoint)."""
    name = "hanging-still"
    sysm = system(_hanging_raw())
    cb, fl, bd = sysm.cable, sysm.fluid, sysm.body
    w, wb, l_, ea = cb.wet_weight(fl), bd.wet_weight(fl), cb.length, cb.EA
    depth_exact = l_ + (wb * l_ + 0.5 * w * l_ * l_) / ea
    from .common import steady

    sol = steady(sysm, elastic=True).solutions[0]
    s = np.linspace(0.0, l_, 51)
    pr = sol.profile(s)
    t_exact = wb + w * s
    rows = [check(name, "steady: max |T(s) - (w_B + w s)| / T(l)",
                  float(np.max(np.abs(pr.T - t_exact)) / t_exact[-1]), 0.0, 1e-8, kind="max"),
            check(name, "steady: top tension", sol.T_vehicle, wb + w * l_, 1e-8, unit="N"),
            check(name, "steady: depth (stretched)", sol.depth, depth_exact, 1e-8, unit="m")]
    fig, ax = plt().subplots(figsize=(5.5, 4))
    ax.plot(t_exact, s, "k-", lw=3, alpha=0.3, label="exact w_B + w s")
    ax.plot(pr.T, s, "b--", label="steady solver")
    from .lumped_api import run_turn, segment_midpoint_s

    res, sim = run_turn(sysm, 10, initial="hanging", tol=1e-6, max_time=3000.0)
    sm = segment_midpoint_s(l_, 10)
    depth_l = -float(res.r[0, 1] - res.r[-1, 1])
    rows += [check(name, "lumped N=10: max |T_seg - T(s_mid)| / T(l)",
                   float(np.max(np.abs(res.tension - (wb + w * sm)))) / (wb + w * l_), 0.0,
                   1e-5, kind="max"),
             check(name, "lumped N=10: depth", depth_l, depth_exact, 1e-5, unit="m")]
    ax.plot(res.tension, sm, "ro", ms=4, label="lumped N=10 (segment midpoints)")
    ax.set_xlabel("tension T (N)")
    ax.set_ylabel("s from the body (m)")
    ax.set_title("hanging still")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    ctx.savefig(fig, "tension")
    return CaseResult(rows=rows)


def _whirl_raw(a_ratio, omega, r_l, rho=None, length=100.0):
    fluid = {"preset": "vacuum"} if rho is None else {"preset": "custom", "density": rho,
                                                     "viscosity": 1.8e-5}
    return {"name": "whirl", "fluid": fluid,
            "cable": {"length": length, "diameter": 0.01, "mass_per_length": 1.0,
                      "normal_drag": "constant", "cd_normal": 1.2,
                      "tangential_drag": "diameter", "ct": 0.0},
            "body": {"shape": "general", "mass": a_ratio * length},
            "tow": {"speed": omega * r_l, "turn_radius": r_l, "turn": "port"}}


@case("whirl-bessel", "Small whirl in vacuum with an end mass: Bessel J0/Y0 shape",
      group="analytic")
def whirl_bessel(ctx):
    """A 100 m chain (1 kg/m) with a 10 kg end mass (a = M/m = 10 m) whirling in vacuum, its top
    on a circle of R_l = 1 mm (small amplitude), at 0.5, 0.8 and 0.95 of the first critical
    speed.  Linear theory (validation/analytic.py): R(s)/R_l = f(s)/f(l) with
    f = A J0(z) + B Y0(z), z = 2 Omega sqrt((s + a)/g), A, B from the body's balance.

    Tolerance: 1e-5 relative on the body's radius (R0/R_l) and on the whole shape R(s)/R_l.
    The steady solver's own error is ~1e-9 (rtol 1e-10); the neglected nonlinearity is of order
    (R0/l)^2 < 1e-8 at these amplitudes (R0 < 20 mm); the gain near the critical speed amplifies
    both by at most 1/(1 - Omega/Omega_1) = 20.  1e-5 thus bounds them with margin while a
    wrong end condition (e.g. no end mass in the body's radial balance) or a wrong centripetal
    term would show at the percent level.

    The lumped model enters through its discrete steady state (lumped.equilibrium: Newton in
    the turning frame), not the time domain: in vacuum nothing damps the transverse transient,
    so a time-domain run never settles.  Its cable is made nearly inextensible (EA = 1e9 N,
    strain m g (l + a) / EA = 1.1e-6) so that the linear inextensible theory applies: the
    strain shifts the gain by ~5 x strain near Omega_1 (measured at the default EA), ~6e-6.
    Checks: (a) at N = 320 the gain R0/R_l within 1e-4 relative of Bessel at each speed: the
    O(1/N^2) discretization error extrapolated from N = 40 (2.3e-3 at 0.95 Omega_1) is 3.5e-5
    at N = 320, plus the strain's 6e-6; 1e-4 is ~2.5x that.  (b) The observed order of the
    gain error over N = 40..320 at 0.95 Omega_1 is 2 +- 0.3 (the band of lumped-convergence);
    only there does the discretization error stay well above the strain's floor at every N.
    (A stiffer EA, 1e10 N, makes Newton stop on a small step with a residual of 1e-4 m/s^2 and
    a wrong R0 at N = 80: a finding for lumped.equilibrium's stopping rule.)"""
    name = "whirl-bessel"
    from .common import steady

    a, l_, r_l = 10.0, 100.0, 1e-3
    om1 = A.critical_speeds_determinant(l_, a, G, 1)[0]
    rows = []
    fig, ax = plt().subplots(figsize=(5.5, 4.5))
    s = np.linspace(0.0, l_, 101)
    for frac in (0.5, 0.8, 0.95):
        om = frac * om1
        sol = steady(system(_whirl_raw(a / l_, om, r_l, length=l_))).solutions[0]
        gain = A.bessel_gain(l_, a, om, G)
        pr = sol.profile(s)
        ref = A.bessel_shape(s, l_, a, om, G)
        rows.append(check(name, f"R0/R_l at {frac} Omega_1", sol.R0 / r_l, gain, 1e-5))
        rows.append(check(name, f"max |R(s)/R_l - Bessel| / gain at {frac} Omega_1",
                          float(np.max(np.abs(pr.R / r_l - ref)) / abs(gain)), 0.0, 1e-5,
                          kind="max"))
        ax.plot(ref, s, "k-", lw=3, alpha=0.3)
        ax.plot(pr.R / r_l, s, "--", label=f"steady, {frac} Omega_1")
    ax.plot([], [], "k-", lw=3, alpha=0.3, label="Bessel (linear theory)")
    lrows, tab = _whirl_lumped(name, a, l_, r_l, om1, ax)
    rows += lrows
    ax.set_xlabel("R(s) / R_l")
    ax.set_ylabel("s from the body (m)")
    ax.set_title("whirling chain, end mass a = 10 m, vacuum")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    ctx.savefig(fig, "shapes")
    return CaseResult(rows=rows, tables=["\n".join(tab)])


#: N, nearly inextensible EA of the lumped whirl (see whirl-bessel)
WHIRL_EA = 1e9


def _whirl_lumped_eq(a, l_, r_l, om, n):
    from towline.lumped.equilibrium import equilibrium
    from towline.lumped.model import LumpedOptions

    raw = _whirl_raw(a / l_, om, r_l, length=l_)
    raw["cable"]["EA"] = WHIRL_EA
    return equilibrium(system(raw), n, options=LumpedOptions(n_segments=n, EA=WHIRL_EA))


def _whirl_lumped(name, a, l_, r_l, om1, ax):
    from .common import observed_order

    ns = [40, 80, 160, 320]
    rows = []
    tab = ["| Omega / Omega_1 | Bessel gain | " + " | ".join(f"lumped N={n} error" for n in ns) +
           " |", "|---" * (2 + len(ns)) + "|"]
    for frac in (0.5, 0.8, 0.95):
        gain = A.bessel_gain(l_, a, frac * om1, G)
        errs, eq = [], None
        for n in ns:
            eq = _whirl_lumped_eq(a, l_, r_l, frac * om1, n)
            errs.append(abs(eq.body_radius / r_l / gain - 1.0))
        tab.append(f"| {frac} | {gain:.6f} | " + " | ".join(f"{e:.2e}" for e in errs) + " |")
        rows.append(check(name, f"lumped equilibrium N=320: R0/R_l at {frac} Omega_1",
                          eq.body_radius / r_l, gain, 1e-4))
        if frac == 0.95:
            rows.append(check(name, "lumped equilibrium: observed order of the gain error at "
                              "0.95 Omega_1 (N=40..320)", observed_order(ns, errs), 2.0, 0.3,
                              kind="abs"))
        e20 = _whirl_lumped_eq(a, l_, r_l, frac * om1, 20)
        R = np.hypot(e20.r[:, 0], e20.r[:, 2] - e20.cz) / r_l
        ax.plot(R, np.linspace(0.0, l_, len(R)), "o", ms=3, color="0.3",
                label="lumped equilibrium N=20" if frac == 0.5 else None)
    return rows, tab


@case("whirl-critical", "Kolodner's critical speeds, the end-mass shift, several solutions",
      group="analytic")
def whirl_critical(ctx):
    """Critical speeds of a whirling chain (l = 100 m, g = 9.80665).

    1. Free end: Kolodner's Omega_n = (j_0n/2) sqrt(g/l), n = 1..3, against an independent
       finite-element solution of the linearized eigenproblem (validation/analytic.py,
       Richardson-extrapolated P1 elements): tolerance 1e-6 relative (the extrapolated FE error
       is ~1e-8 here; 1e-6 is far below any modelling slip, which moves Omega by percent).
    2. End mass a = M/m = 10 m: the zeros of the Bessel determinant D(Omega) derived in
       validation/analytic.py against the FE eigenproblem with the mass at its end: 1e-6
       (same reason).  The shift itself is reported (Omega_1 falls by 3.7 %, Omega_2 RISES
       by 2.0 %: the heavy end acts almost like a node for the higher mode).
    3. The steady solver's critical speed: its body gain R0/R_l (R_l = 1 mm, vacuum) at 0.98
       and 0.99 Omega_1 extrapolated linearly in 1/gain to 1/gain = 0: tolerance 1e-3 relative
       (the linear extrapolation's own error, from the curvature of 1/gain(Omega), is ~1e-4).
    4. Several solutions near Omega_1 (imperfect pitchfork): in a very thin fluid
       (0.01 kg/m^3, drag keeps the cable off the axis so that the solutions below the axis are
       reachable), R_l = 0.5 m: exactly one steady solution at 0.95 Omega_1 and exactly three
       at 1.05 Omega_1 (the small anti-phase one, and two large ones born at a fold).  Counts
       are exact (tolerance 0).
    5. Through the lumped model's discrete steady state (lumped.equilibrium; the time domain
       cannot settle in vacuum): (a) its Omega_1 by the same 1/gain extrapolation at N = 160
       (EA = 1e9 N as in whirl-bessel): tolerance 1e-3 as for the steady solver (extrapolation
       ~1e-4; the discretization moves the gain at 0.99 Omega_1 by ~1e-4 relative, Omega by
       1e-2 of that).  (b) The three solutions at 1.05 Omega_1: Newton started from each
       continuum solution at N = 80 lands on three distinct discrete equilibria (their R0
       pairwise more than 1 m apart: exact), each within 1 % of R0 of the elastic steady
       solution with the same EA (the O(1/N^2) gain error at N = 80 is ~6e-4 at 0.95 Omega_1
       (whirl-bessel) and grows toward the fold; 1 % leaves that room)."""
    name = "whirl-critical"
    from .common import steady

    l_ = 100.0
    rows = []
    kol = [A.kolodner(n, l_, G) for n in (1, 2, 3)]
    fe0 = A.critical_speeds_fe(l_, 0.0, G, 3)
    for n in range(3):
        rows.append(check(name, f"free end Omega_{n + 1}: FE eigenproblem vs Kolodner", fe0[n],
                          kol[n], 1e-6, unit="rad/s"))
    a = 10.0
    det = A.critical_speeds_determinant(l_, a, G, 2)
    fe = A.critical_speeds_fe(l_, a, G, 2)
    for n in range(2):
        rows.append(check(name, f"end mass a=10 m Omega_{n + 1}: Bessel determinant vs FE",
                          det[n], fe[n], 1e-6, unit="rad/s",
                          note=f"shift {100 * (det[n] / kol[n] - 1):+.2f}% from Kolodner"))
    om1 = det[0]
    r_l = 1e-3
    inv = []
    fr = (0.98, 0.99)
    for f in fr:
        sol = steady(system(_whirl_raw(a / l_, f * om1, r_l, length=l_))).solutions[0]
        inv.append(r_l / sol.R0)
    # 1/gain linear in Omega -> zero crossing
    om_est = fr[1] * om1 + (0.0 - inv[1]) * (fr[1] - fr[0]) * om1 / (inv[1] - inv[0])
    rows.append(check(name, "steady solver's Omega_1 (1/gain -> 0)", om_est, om1, 1e-3,
                      unit="rad/s"))
    counts = {}
    sols_plot = {}
    for f in (0.95, 1.05):
        res = steady(system(_whirl_raw(a / l_, f * om1, 0.5, rho=0.01, length=l_)))
        counts[f] = len(res.solutions)
        sols_plot[f] = res.solutions
    rows.append(check(name, "solutions at 0.95 Omega_1 (thin fluid)", counts[0.95], 1, 0,
                      kind="abs"))
    rows.append(check(name, "solutions at 1.05 Omega_1 (thin fluid)", counts[1.05], 3, 0,
                      kind="abs"))
    rows += _critical_lumped(name, a, l_, r_l, om1, fr, sols_plot[1.05])
    # figure: critical speeds and the three solutions
    p = plt()
    fig, (a1, a2) = p.subplots(1, 2, figsize=(9, 4.2))
    oms = np.linspace(0.05, 1.0, 400)
    a1.plot(oms, [A.bessel_gain(l_, 0.0, o, G) for o in oms], "k-", label="free end (a = 0)")
    a1.plot(oms, [A.bessel_gain(l_, a, o, G) for o in oms], "b-", label="end mass a = 10 m")
    for k in kol[:2]:
        a1.axvline(k, color="k", ls=":", lw=0.8)
    for k in det:
        a1.axvline(k, color="b", ls=":", lw=0.8)
    a1.set_ylim(-20, 20)
    a1.set_xlabel("Omega (rad/s)")
    a1.set_ylabel("linear gain R0 / R_l")
    a1.set_title("linear response; dotted: critical speeds")
    a1.legend(fontsize=8)
    a1.grid(alpha=0.3)
    for i, s_ in enumerate(sols_plot[1.05]):
        pr = s_.profile_grid
        th = pr.theta - pr.theta[-1]
        a2.plot(pr.R * np.cos(th), pr.Y[-1] - pr.Y, label=f"solution {i + 1}: R0 = {s_.R0:.1f} m")
    a2.invert_yaxis()
    a2.set_xlabel("X in the vehicle's meridian plane (m)")
    a2.set_ylabel("depth (m)")
    a2.set_title("three steady whirls at 1.05 Omega_1")
    a2.legend(fontsize=8)
    a2.grid(alpha=0.3)
    fig.tight_layout()
    ctx.savefig(fig, "critical")
    tab = ["| mode | Kolodner free end (rad/s) | FE free end | end mass a=10 m: determinant | "
           "FE | shift |", "|---|---|---|---|---|---|"]
    for n in range(2):
        tab.append(f"| {n + 1} | {kol[n]:.8f} | {fe0[n]:.8f} | {det[n]:.8f} | {fe[n]:.8f} | "
                   f"{100 * (det[n] / kol[n] - 1):+.3f}% |")
    return CaseResult(rows=rows, tables=["\n".join(tab)])


def _critical_lumped(name, a, l_, r_l, om1, fr, sols):
    """Check 5 of whirl-critical (lumped discrete equilibrium)."""
    from dataclasses import replace

    from towline.lumped.equilibrium import equilibrium

    from .common import steady

    inv = [r_l / _whirl_lumped_eq(a, l_, r_l, f * om1, 160).body_radius for f in fr]
    om_est = fr[1] * om1 + (0.0 - inv[1]) * (fr[1] - fr[0]) * om1 / (inv[1] - inv[0])
    rows = [check(name, "lumped equilibrium N=160: Omega_1 (1/gain -> 0)", om_est, om1, 1e-3,
                  unit="rad/s")]
    sysm = system(_whirl_raw(a / l_, 1.05 * om1, 0.5, rho=0.01, length=l_))
    r0 = []
    elastic = None
    for k, s_ in enumerate(sols):
        eq = equilibrium(sysm, 80, solution=s_)
        if elastic is None:  # the elastic steady solutions with the lumped model's EA
            elastic = steady(replace(sysm, cable=replace(sysm.cable, EA=eq.disc.EA)),
                             elastic=True, added_mass="morison").solutions
        r0.append(eq.body_radius)
        ref = min((e.R0 for e in elastic), key=lambda x: abs(x - s_.R0))
        rows.append(check(name, f"lumped equilibrium N=80 from solution {k + 1} at 1.05 Omega_1: "
                          "R0 vs elastic steady", eq.body_radius, ref, 0.01, unit="m"))
    gaps = [abs(x - y) for i, x in enumerate(r0) for y in r0[i + 1:]]
    rows.append(check(name, "lumped equilibria at 1.05 Omega_1: distinct (R0 pairwise > 1 m)",
                      float(sum(g > 1.0 for g in gaps)), float(len(gaps)), 0, kind="abs"))
    return rows


@case("critical-angle", "Critical angle of a long cable in straight tow", group="analytic")
def critical_angle(ctx):
    """Far from the body a long inextensible cable in straight tow approaches the critical angle
    phi_c where its normal balance w cos(phi) = f_n(U sin phi) holds (docs/DERIVATION.md, section 7).  The WHOI
    cable (w = 8.89 N/m, constant C_D = 1.5) at 3.07 m/s: phi_c in closed form
    (validation/analytic.py); the paper's Fig. 5 cable with C_D(Re_n) of Eqs. (23)-(26) at 6 kn:
    phi_c by root-finding on the same force law the solver uses.

    Tolerances.  (a) A body whose end angle is already phi_c (w_B / D = tan(phi_c)): the
    whole cable is straight at phi_c, so phi(s) = phi_c to the integrator's accuracy: 1e-8 rad.
    (b) A heavy body (phi0 far from phi_c, here ~70 deg): the deviation decays like a power of
    T(0)/T(s) (linearizing the phi equation); at l = 3000 m the predicted deviation is below
    1e-4 rad, so 1e-3 rad at the vehicle is a tolerance with margin that still catches a 1 %
    error in f_n (which moves phi_c by ~3e-3 rad).  Lumped (N = 20, straight tow settled in
    the time domain): the top segment's angle to the flow against phi_c of the same elastic
    balance; 2e-3 rad (discretization O(1/N^2) of a curved cable near the body and the settle
    tolerance)."""
    name = "critical-angle"
    from .common import preset, steady
    from towline.steady import forces as F

    rows = []
    raw = preset("whoi-towed", tow={"speed": 3.07, "current": 0.0})
    sysm = system(raw)
    cb, fl = sysm.cable, sysm.fluid
    w, U = cb.wet_weight(fl), 3.07
    phic = A.critical_angle_constant(w, fl.density, cb.diameter, cb.cd_normal, U)
    # (a) body at phi_c: w_B = D tan(phi_c); choose D = 500 N
    D = 500.0
    cda = D / (0.5 * fl.density * U * U)
    wb = D * math.tan(phic)
    raw_a = preset("whoi-towed", tow={"speed": 3.07, "current": 0.0},
                   body={"shape": "general", "mass": wb / fl.g, "drag_area": cda})
    raw_a["body"] = {"shape": "general", "mass": wb / fl.g, "drag_area": cda}
    sol_a = steady(system(raw_a), elastic=False).solutions[0]
    pr_a = sol_a.profile(np.linspace(0, cb.length, 41))
    rows.append(check(name, "WHOI cable, body at phi_c: max |phi(s) - phi_c|",
                      float(np.max(np.abs(pr_a.phi - phic))), 0.0, 1e-8, kind="max",
                      unit="rad"))
    # (b) heavy body, long cable
    p = plt()
    fig, ax = p.subplots(figsize=(6, 4))
    for L in (1000.0, 3000.0):
        raw_b = preset("whoi-towed", tow={"speed": 3.07, "current": 0.0},
                       cable={"length": L})
        sol_b = steady(system(raw_b), elastic=False).solutions[0]
        if L == 3000.0:
            rows.append(check(name, f"WHOI cable l={L:g} m, 1135 kg sled: phi at the vehicle",
                              sol_b.phi_vehicle, phic, 1e-3, kind="abs", unit="rad"))
            pr = sol_b.profile(np.linspace(0, L, 301))
            ax.plot(pr.s, np.degrees(pr.phi), "b-", label="steady, WHOI cable, sled")
    ax.axhline(math.degrees(phic), color="b", ls=":", label="phi_c (closed form)")
    # paper's law, fig5 cable at 6 kn
    raw_p = preset("fig5", tow={"speed": "6kn", "turn_radius": "inf"}, cable={"length": "20000ft"})
    sysp = system(raw_p)
    cp, fp = sysp.cable, sysp.fluid
    wp = cp.wet_weight(fp)
    Up = sysp.tow.relative_speed
    phic_p = A.critical_angle(wp, lambda vn: F.normal_drag(vn, cp.diameter, fp.density,
                                                           fp.viscosity, cp.cd_law,
                                                           cp.cd_normal), Up)
    sol_p = steady(sysp, elastic=False).solutions[0]
    rows.append(check(name, "Fig. 5 cable (C_D(Re_n)), 6 kn, 20000 ft: phi at the vehicle",
                      sol_p.phi_vehicle, phic_p, 1e-3, kind="abs", unit="rad"))
    pr = sol_p.profile(np.linspace(0, cp.length, 301))
    ax.plot(pr.s, np.degrees(pr.phi), "g-", label="steady, Fig. 5 cable, sphere, 6 kn")
    ax.axhline(math.degrees(phic_p), color="g", ls=":", label="phi_c (root of the force law)")
    from towline.lumped.frames import forward

    from .lumped_api import run_turn

    raw_l = preset("whoi-towed", tow={"speed": 3.07, "current": 0.0},
                   cable={"length": 3000.0})
    sysl = system(raw_l)
    res, sim = run_turn(sysl, 20, tol=1e-5)
    d = res.r[-1] - res.r[-2]
    # angle between the top segment and the flow (the vehicle moves along its heading)
    vs = sim.path.state(res.t)
    fwd = forward(vs[9])
    phil = math.acos(abs(float(d @ fwd)) / float(np.linalg.norm(d)))
    eps = res.tension[-1] / cb.EA
    phic_e = A.critical_angle(w, lambda vn: (1 + eps) * 0.5 * fl.density * cb.diameter
                              * cb.cd_normal * vn * vn, U)
    rows.append(check(name, "lumped N=20, l=3000 m: top segment angle", phil, phic_e,
                      2e-3, kind="abs", unit="rad"))
    ax.set_xlabel("s from the body (m)")
    ax.set_ylabel("phi (deg)")
    ax.set_title("approach to the critical angle in straight tow")
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    ctx.savefig(fig, "phi")
    return CaseResult(rows=rows)
