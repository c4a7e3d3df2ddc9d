"""Lumped (time domain) against steady (continuum), like with like: matched options (the same
EA through the elastic steady option, Morison added mass in the steady solver, the same drag
laws: both models call steady/forces.py).  Steady turns on the paper's Figs. 5-8 cases and the
aerial orbit; the error against N; what each matched option is worth; straight tow; turn
entry/exit transients at two N and two dt."""

from __future__ import annotations

import math

import numpy as np

from towline.lumped.series import top_tension_at_vehicle

from .common import observed_order, plt, preset, rel, steady, system
from .registry import CaseResult, case, check


# ----------------------------------------------------------------------------- helpers
def reference(sysm, EA):
    """The like-for-like steady solution: elastic with the lumped model's EA, Morison."""
    from dataclasses import replace

    s2 = replace(sysm, cable=replace(sysm.cable, EA=EA))
    return steady(s2, elastic=True, added_mass="morison").solutions[0]


def shape_errors(X, tension, sol, sysm):
    """Whole-shape differences between lumped nodes (vehicle frame X, (N+1, 3), body first) and
    the steady solution at the same unstretched s: max |dR|/l, max |d depth|/l, max |d theta|
    (rad), max |dT|/T(l) (segment tensions at their midpoints).  Straight tow: x, depth, z."""
    n = X.shape[0] - 1
    l_ = sysm.cable.length
    s = np.linspace(0.0, l_, n + 1)
    pr = sol.profile(s)
    sm = (np.arange(n) + 0.5) * l_ / n
    prm = sol.profile(sm)
    out = {"T": float(np.max(np.abs(tension - prm.T)) / pr.T[-1])}
    depth_l = -X[:, 1]
    depth_s = pr.Y[-1] - pr.Y
    out["depth"] = float(np.max(np.abs(depth_l - depth_s)) / l_)
    if sysm.tow.straight:
        out["x"] = float(np.max(np.abs(X[:, 0] - pr.x)) / l_)
        out["z"] = float(np.max(np.abs(X[:, 2] - pr.z)) / l_)
        return out, None
    rl = sysm.tow.turn_radius
    sg = -1.0 if sysm.tow.turn == "port" else 1.0  # turn centre at z = sg * R_l
    rel_z = X[:, 2] - sg * rl
    R = np.hypot(X[:, 0], rel_z)
    ang = np.unwrap(np.arctan2(X[::-1, 0], -sg * rel_z[::-1]))[::-1]  # vehicle = 0
    theta = ang - ang[0]  # from the body, like the steady theta (port > 0)
    out["R"] = float(np.max(np.abs(R - pr.R)) / l_)
    out["theta"] = float(np.max(np.abs(np.abs(theta) - np.abs(pr.theta))))
    return out, (R, depth_l, theta)


def _overlay(ax_s, ax_p, sol, lumped_pts, label, color):
    pr = sol.profile_grid
    ax_s.plot(pr.R, pr.Y[-1] - pr.Y, "-", color=color, lw=2.5, alpha=0.35)
    th = pr.theta - pr.theta[-1]
    ax_p.plot(pr.R * np.cos(th), pr.R * np.sin(th), "-", color=color, lw=2.5, alpha=0.35)
    if lumped_pts is not None:
        R, depth, theta = lumped_pts
        thl = np.sign(pr.theta[-1] or 1.0) * np.abs(theta) - pr.theta[-1]
        ax_s.plot(R, depth, "o", color=color, ms=2.5, label=label)
        ax_p.plot(R * np.cos(thl), R * np.sin(thl), "o", color=color, ms=2.5, label=label)


PRESETS_TURN = ("fig5", "fig8-left", "fig8-right", "aerial-orbit")


def _like_with_like(ctx, name, presets, n, tol_q, tol_lag, tol_shape):
    from .lumped_api import run_turn, settled_vehicle_frame

    rows = []
    tab = ["| preset | N | quantity | lumped | steady | diff |", "|---|---|---|---|---|---|"]
    p = plt()
    fig, axes = p.subplots(len(presets), 2, figsize=(9, 3.4 * len(presets)), squeeze=False)
    colors = ("C0", "C1", "C2", "C3")
    for k, pre in enumerate(presets):
        sysm = system(preset(pre))
        res, sim = run_turn(sysm, n, start="straight")
        lg = res.legs[0]
        sol = reference(sysm, sim.disc.EA)
        ld = lg.settled
        q = {"body_radius": (ld["body_radius"], sol.R0, "m"),
             "body_depth": (ld["body_depth"], sol.depth, "m"),
             "top_tension": (ld["top_tension"], sol.T_vehicle, "N")}
        rows.append(check(name, f"{pre} N={n}: settled ({res.status.reason})",
                          float(res.status.reason == "converged"), 1.0, 0, kind="abs"))
        for key, (lv, sv, unit) in q.items():
            rows.append(check(name, f"{pre} N={n}: {key.replace('_', ' ')}", lv, sv, tol_q,
                              unit=unit))
            tab.append(f"| {pre} | {n} | {key} | {lv:.6g} | {sv:.6g} | {100 * rel(lv, sv):.3f}% |")
        rows.append(check(name, f"{pre} N={n}: lag", abs(ld["lag_angle"]), abs(sol.lag), tol_lag,
                          kind="abs", unit="rad"))
        X = settled_vehicle_frame(res, sim)
        errs, pts = shape_errors(X, res.tension, sol, sysm)
        for key, lab in (("R", "max |dR(s)|/l"), ("depth", "max |dY(s)|/l"),
                         ("theta", "max |dtheta(s)| (rad)"), ("T", "max |dT(s)|/T(l)")):
            tl = tol_shape["theta" if key == "theta" else ("T" if key == "T" else "pos")]
            rows.append(check(name, f"{pre} N={n}: shape {lab}", errs[key], 0.0, tl, kind="max"))
        _overlay(axes[k, 0], axes[k, 1], sol, pts, f"lumped N={n}", colors[k])
        axes[k, 0].invert_yaxis()
        axes[k, 0].set_title(f"{pre}: side view (line: steady, dots: lumped)", fontsize=9)
        axes[k, 0].set_xlabel("R (m)")
        axes[k, 0].set_ylabel("depth (m)")
        axes[k, 1].set_aspect("equal", adjustable="datalim")
        axes[k, 1].set_title(f"{pre}: plan view, rotating frame", fontsize=9)
        for a in axes[k]:
            a.grid(alpha=0.3)
            a.legend(fontsize=7)
    fig.tight_layout()
    ctx.savefig(fig, "overlay")
    return rows, tab


@case("lumped-vs-steady-fast", "Lumped (N=20, time domain) vs steady, like with like: Fig. 5",
      group="lumped")
def lumped_vs_steady_fast(ctx):
    """The fig5 preset (6 kn, 1000 ft, 6000 ft cable) through the lumped model with N = 20
    segments, integrated in the time domain from the straight tow (the rudder goes over at
    t = 0; the simulator starts on the discrete straight-tow equilibrium, so the run has to
    travel to the turn's state) until the shape stops changing in the turning frame (tol 1e-4
    of the length per revolution), against the steady solver with matched options:
    elastic with the lumped model's EA (1e11 Pa x A for the paper's inextensible cable), Morison
    added mass, the paper's drag laws (both models call steady/forces.py).

    Tolerances at N = 20: 3 % on body radius, depth and top tension, 0.1 rad on the lag;
    whole shape: 5e-3 of the length on R(s) and depth(s), 0.1 rad on theta(s), 3 % of T(l) on
    T(s).  Why: the lumped model converges to the continuum as O(1/N^2) (lumped-convergence
    measures order 2.0 on this case), with errors at N = 20 of 1.6 % (R0, the body sits near
    the axis where R is small) and 1.4 % (top tension, extrapolated from the two top segments);
    the tolerance is about twice that, and the N = 40 case (full set) tightens it to 1 %."""
    rows, tab = _like_with_like(ctx, "lumped-vs-steady-fast", ("fig5",), 20, 0.03, 0.1,
                                {"pos": 5e-3, "theta": 0.1, "T": 0.03})
    return CaseResult(rows=rows, tables=["\n".join(tab)])


@case("lumped-vs-steady", "Lumped (N=40, time domain) vs steady, like with like: Figs. 5, 8, "
      "aerial orbit", tags=("full",), group="lumped")
def lumped_vs_steady(ctx):
    """fig5, fig8-left, fig8-right (stranded K_s = 10, side force) and aerial-orbit (5 km wire,
    60 m/s, 600 m radius, air) through the lumped model with N = 40, settled in the time
    domain from the straight tow (turn entry at t = 0, as in lumped-vs-steady-fast), against the elastic Morison steady solver with the lumped model's EA.

    Tolerances at N = 40: 1 % on body radius, depth and top tension; 0.03 rad on the lag; whole
    shape 2e-3 of the length on R(s) and depth(s), 0.03 rad on theta(s), 1 % of T(l) on T(s).
    Why: O(1/N^2) convergence (lumped-convergence) with measured errors at N = 40 of about
    0.4 % (R0 of fig5, 1.2 % of the aerial R0 scaled by the 65 m radius: 0.3 % of it) and
    0.34 % (top tension); the tolerance is 2-3x the expected error.  The default settle
    tolerance (1e-4 l of motion per revolution) adds up to ~0.5 % of the small R0: started on
    the turn's own equilibrium instead (an earlier version), R0 came out 0.60 % (fig8-left) and
    0.28 % (aerial) off, against 0.06 % and 0.76 % from the straight tow (lumped-convergence
    check 3).  Note (options-worth): the
    unmatched options (paper added mass, inextensible cable) shift these quantities by less
    than this tolerance in these cases (1e-5 and 0.05-0.3 %), so at N = 40 this case checks the
    lumped model's physics and discretization, not the option matching; lumped-convergence
    (N up to 320, errors down to ~0.01 %) is where the matching shows."""
    rows, tab = _like_with_like(ctx, "lumped-vs-steady", PRESETS_TURN, 40, 0.01, 0.03,
                                {"pos": 2e-3, "theta": 0.03, "T": 0.01})
    return CaseResult(rows=rows, tables=["\n".join(tab)])


@case("lumped-convergence", "Lumped error against N (10..320), observed order",
      tags=("full",), group="lumped")
def lumped_convergence(ctx):
    """The lumped model's discrete steady state (lumped.equilibrium: Newton on the same
    right-hand side in the turning frame; the time domain settles on that state, check 3) at
    N = 10, 20, 40, 80, 160, 320 on fig5 and
    aerial-orbit, against the like-for-like steady solution (elastic, Morison, same EA).
    Errors: body radius, depth and top tension (relative), lag (rad), and the whole shape
    (max over s of |dR|, |d depth| / l, |dT| / T(l)).

    Checks: (1) the observed order of the error (least-squares slope of log error against log N
    over N = 40..320) lies within 2 +- 0.3 for R0, depth and top tension: the lumped model puts
    half of each segment's distributed load on each end node (midpoint rule, second order) and
    reads tensions at segment midpoints, so 2 is the expected order; the band allows the
    pre-asymptotic curvature at coarse N; depth errors so small that round-off (1e-9 of l)
    dominates are excluded.  (2) At N = 320 every error is below 0.05 % (R0, depth, top
    tension): the extrapolated O(1/N^2) error there is ~0.01 %.  (3) The time domain settles ON
    the discrete equilibrium (the target of issue 6: agreement to 1e-6 of the cable length):
    fig5 at N = 20, started from the straight tow (the rudder goes over at t = 0) so that the
    run has to travel to the turn's state, integrated until the convergence measure (largest node displacement over a
    revolution in the turning frame, / l) is below tol = 1e-7, against lumped.equilibrium at
    the same N.  Tolerances: 1e-6 of the length on the largest node distance and on the body's
    radius and depth, 1e-6 relative on the top tension.  Why: the convergence test bounds the
    motion over one revolution by tol l; the approach to the fixed point is exponential, with a
    decay factor q per revolution, so what remains after the stop is ~tol l q / (1 - q), below
    tol l for q < 1/2 (measured: 0.2-0.3 tol l at tol 1e-6..1e-8); 1e-6 l is the issue-6 target
    and 10x that bound.  The top
    tension follows the shape quasi-statically (the axial modes are damped at 0.8 of critical),
    so its relative error is of the order of the shape's, 1e-7; 1e-6 with margin.  Cost: ~15000
    s of simulated time, ~10 s of wall time at N = 20.

    History: a first version ran the time domain at the default tol 1e-4 and checked R0 to 2e-4
    relative; that failed (R0 0.2 % apart, 0.04 m) because 1e-4 l = 0.18 m of allowed motion is
    ~1 % of the 20 m R0 -- the check was inconsistent with its own stopping rule, not a model
    error.  At tol 1e-4, 1e-6, 1e-7, 1e-8 the R0 difference was measured as 2.0e-3, 2.2e-5,
    1.9e-6, 2.3e-7 (relative): it falls with the tolerance, so the time domain converges to the
    discrete equilibrium.  Note for the lumped docstring: at the default tol 1e-4 a settled R0
    near the axis is uncertain by ~0.2 %, and the discretization error at N = 40 is 0.39 % (R0)
    and 0.34 % (top tension) on fig5, not "about 0.1 %"."""
    from towline.lumped.equilibrium import equilibrium

    name = "lumped-convergence"
    ns = [10, 20, 40, 80, 160, 320]
    rows = []
    tab = ["| preset | N | R0 err | depth err | top T err | lag err (rad) | shape R/l | "
           "shape T/T(l) |", "|---|---|---|---|---|---|---|---|"]
    tab_td: list[str] = []
    p = plt()
    fig, axes = p.subplots(1, 2, figsize=(9.5, 4))
    for k, pre in enumerate(("fig5", "aerial-orbit")):
        sysm = system(preset(pre))
        errs = {"R0": [], "depth": [], "T": [], "lag": [], "shapeR": [], "shapeT": []}
        sol = None
        for n in ns:
            eq = equilibrium(sysm, n)
            if sol is None:
                sol = reference(sysm, eq.disc.EA)
            t_top = top_tension_at_vehicle(eq.tension)
            errs["R0"].append(rel(eq.body_radius, sol.R0))
            errs["depth"].append(rel(eq.depth, sol.depth))
            errs["T"].append(rel(t_top, sol.T_vehicle))
            se, pts = shape_errors(eq.r, eq.tension, sol, sysm)
            errs["lag"].append(se["theta"])
            errs["shapeR"].append(se["R"])
            errs["shapeT"].append(se["T"])
            tab.append(f"| {pre} | {n} | {100 * errs['R0'][-1]:.4f}% | "
                       f"{100 * errs['depth'][-1]:.5f}% | {100 * errs['T'][-1]:.4f}% | "
                       f"{errs['lag'][-1]:.2e} | {errs['shapeR'][-1]:.2e} | "
                       f"{errs['shapeT'][-1]:.2e} |")
            if n == 20 and pre == "fig5":
                rows += _time_domain_vs_equilibrium(name, sysm, eq, t_top, tab_td)
        sel = [i for i, n in enumerate(ns) if n >= 40]
        for key in ("R0", "depth", "T"):
            e = np.array(errs[key])[sel]
            nn = np.array(ns)[sel]
            ok = e > 1e-9
            order = observed_order(nn[ok], e[ok]) if ok.sum() >= 2 else math.nan
            if ok.sum() >= 2:
                rows.append(check(name, f"{pre}: observed order of the {key} error (N=40..320)",
                                  order, 2.0, 0.3, kind="abs"))
            rows.append(check(name, f"{pre}: {key} error at N=320", errs[key][-1], 0.0, 5e-4,
                              kind="max"))
        ax = axes[k]
        for key, lab, mk in (("R0", "body radius", "o"), ("depth", "depth", "s"),
                             ("T", "top tension", "^"), ("shapeR", "shape max|dR|/l", "v"),
                             ("shapeT", "shape max|dT|/T(l)", "d")):
            e = np.array(errs[key])
            o = observed_order(np.array(ns)[sel], e[sel])
            ax.loglog(ns, np.where(e > 0, e, np.nan), mk + "-", ms=4,
                      label=f"{lab} (order {o:.2f})")
        ax.loglog(ns, 1.0 / np.array(ns, float) ** 2, "k:", label="1/N^2")
        ax.set_xlabel("segments N")
        ax.set_ylabel("relative error vs steady")
        ax.set_title(pre)
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=7)
    fig.tight_layout()
    ctx.savefig(fig, "order")
    return CaseResult(rows=rows, tables=["\n".join(tab), "\n".join(tab_td)])


#: convergence tolerance (fraction of the length) of the time-domain run compared with the
#: discrete equilibrium in lumped-convergence; see its docstring
TD_TOL = 1e-7


def _time_domain_vs_equilibrium(name, sysm, eq, t_top, tab):
    """Checks (3) of lumped-convergence: time domain settled to TD_TOL vs lumped.equilibrium."""
    from .lumped_api import run_turn

    n = eq.n_segments
    l_ = sysm.cable.length
    # from the straight tow (start 'straight': the simulator's initial state is the discrete
    # straight-tow equilibrium), so that the run has to travel to the turn's state
    res, sim = run_turn(sysm, n, tol=TD_TOL, max_time=100000.0, start="straight")
    ld = res.legs[0].settled
    r_eq, _v = eq.state_at(sim.path.state(res.t))
    dmax = float(np.max(np.linalg.norm(res.r - r_eq, axis=1))) / l_
    t_td = top_tension_at_vehicle(res.tension)
    tab += ["| fig5, N = %d | time domain (tol %.0e) | discrete equilibrium | difference |" % (
        n, TD_TOL), "|---|---|---|---|",
        f"| body radius (m) | {ld['body_radius']:.9g} | {eq.body_radius:.9g} | "
        f"{abs(ld['body_radius'] - eq.body_radius) / l_:.2e} l |",
        f"| depth (m) | {ld['body_depth']:.9g} | {eq.depth:.9g} | "
        f"{abs(ld['body_depth'] - eq.depth) / l_:.2e} l |",
        f"| top tension (N) | {t_td:.9g} | {t_top:.9g} | {rel(t_td, t_top):.2e} |",
        f"| simulated time to settle (s) | {res.t:.0f} | Newton: {eq.iterations} iterations | |"]
    return [check(name, f"fig5 N={n}: settled at tol {TD_TOL:g} ({res.status.reason})",
                  float(res.status.reason == "converged"), 1.0, 0, kind="abs"),
            check(name, f"fig5 N={n}: time domain vs discrete equilibrium, max node distance / l",
                  dmax, 0.0, 1e-6, kind="max"),
            check(name, f"fig5 N={n}: time domain vs discrete equilibrium, |dR0| / l",
                  abs(ld["body_radius"] - eq.body_radius) / l_, 0.0, 1e-6, kind="max"),
            check(name, f"fig5 N={n}: time domain vs discrete equilibrium, |d depth| / l",
                  abs(ld["body_depth"] - eq.depth) / l_, 0.0, 1e-6, kind="max"),
            check(name, f"fig5 N={n}: time domain vs discrete equilibrium, top T",
                  t_td, t_top, 1e-6, unit="N")]


@case("options-worth", "What each matched option is worth (steady alone)", group="lumped")
def options_worth(ctx):
    """In the steady solver alone, on fig5, fig8-left and aerial-orbit, with the lumped model's
    default EA (1e11 Pa x A): the like-for-like reference (elastic, Morison added mass) against
    inextensible + Morison, elastic + paper (Eq. 29), and the paper's own model (inextensible,
    Eq. 29).  The differences (in %) are what a user should expect between the paper's numbers
    and the lumped model's converged numbers when the options are not matched: a table, not a
    pass/fail.

    Check that the elastic option reduces to the paper's equations: elastic with EA x 1e6
    equals the inextensible solution.  Tolerance 1e-6 relative on R0 and depth: the strain is
    then ~1e-10, its effect on R0 (the most sensitive quantity, ~1 %/1e-3 strain from the
    table) ~1e-8, and the integrator's rtol 1e-10; a mistake in the (1+eps) factors would show
    at 1e-4 or more only if it scaled with eps, so this check is about the limit, not the
    factors (the factors are checked by the lumped comparisons and the WHOI case).

    Finding (from the table): on these cases the added-mass form is worth almost nothing
    (R0 changes by ~1e-5 relative: the rotation is slow, Omega = 0.01 rad/s on fig5, so the
    centripetal added-mass forces are tiny against weight and drag), and the elastic option is
    worth 0.05 % (fig5) to 0.27 % (aerial, where the thin wire stretches 0.4 %) in R0 and
    depth.  Both are far below the lumped model's discretization error at N = 40 (~0.4 %), so
    matching them matters only when comparing converged results (N >= 160, lumped-convergence).
    """
    from dataclasses import replace

    from towline.lumped.model import E_DEFAULT

    name = "options-worth"
    rows = []
    tab = ["| preset | variant | R0 | depth | top T | lag |", "|---|---|---|---|---|---|"]
    for pre in ("fig5", "fig8-left", "aerial-orbit"):
        sysm = system(preset(pre))
        EA = E_DEFAULT * sysm.cable.area
        s_el = replace(sysm, cable=replace(sysm.cable, EA=EA))
        ref = steady(s_el, elastic=True, added_mass="morison").solutions[0]
        variants = {"inextensible, Morison": steady(sysm, elastic=False,
                                                     added_mass="morison").solutions[0],
                    "elastic, paper Eq. 29": steady(s_el, elastic=True,
                                                     added_mass="paper").solutions[0],
                    "paper's model (inextensible, Eq. 29)": steady(sysm, elastic=False,
                                                                  added_mass="paper").solutions[0]}
        tab.append(f"| {pre} | reference: elastic EA={EA:.3g} N, Morison | {ref.R0:.4f} m | "
                   f"{ref.depth:.3f} m | {ref.T_vehicle:.1f} N | {ref.lag:.4f} rad |")
        for lab, s in variants.items():
            tab.append(f"| {pre} | {lab} | {100 * (s.R0 / ref.R0 - 1):+.3f}% | "
                       f"{100 * (s.depth / ref.depth - 1):+.4f}% | "
                       f"{100 * (s.T_vehicle / ref.T_vehicle - 1):+.3f}% | "
                       f"{s.lag - ref.lag:+.2e} rad |")
        if pre == "fig5":
            stiff = replace(sysm, cable=replace(sysm.cable, EA=EA * 1e6))
            s_st = steady(stiff, elastic=True, added_mass="morison").solutions[0]
            s_in = variants["inextensible, Morison"]
            rows += [check(name, "fig5: elastic EA x 1e6 vs inextensible, R0", s_st.R0, s_in.R0,
                           1e-6, unit="m"),
                     check(name, "fig5: elastic EA x 1e6 vs inextensible, depth", s_st.depth,
                           s_in.depth, 1e-6, unit="m")]
    return CaseResult(rows=rows, tables=["\n".join(tab)])


@case("straight-tow", "Straight tow: lumped settled in the time domain vs steady straight-tow "
      "mode", tags=("full",), group="lumped")
def straight_tow(ctx):
    """The fig5 cable and sphere towed straight at 6 kn (tow.turn_radius = inf), lumped N = 80
    settled in the time domain (straight leg, shape still over a window) from the cable
    hanging still below the vehicle (lumped.initial = 'hanging'; the default start is the
    discrete equilibrium itself), against the steady solver's straight-tow mode, elastic with the lumped model's EA, Morison (irrelevant in
    straight tow: no acceleration).  Like with like: node i (i = 0 the body) against the
    elastic continuum profile at its unstretched arc length s_i = i l / N (the profile carries
    the stretch), segment j's tension against the continuum T at the segment's midpoint
    s_j+1/2 = (j + 1/2) l / N, the top tension extrapolated to the vehicle (1.5 T_N-1 - 0.5
    T_N-2, second order).  Depth, layback and top tension: 1 %; whole shape: max |dx|,
    |d depth| over s: 2e-3 of the length; T(s): 1 % of T(l).  Why: the lumped model converges
    to the steady straight tow as O(1/N^2) (discrete equilibria, table below: depth error 3.0,
    0.31, 0.077 % at N = 20, 80, 160); at N = 80 the expected error is ~0.3-0.4 %, the
    tolerance ~3x that.

    Error against N (second table, lumped.equilibrium, the state the time domain settles on):
    observed order of the body depth, top tension and body-end segment tension errors over
    N = 320..1280, where a segment (<= 5.7 m) is short against the ~100 m bend at the body, in
    2 +- 0.3 (the band of lumped-convergence).

    Finding (the T(s) check fails at N = 80, 2.5 % of T(l) in the body-end segment; every
    other segment is within 0.37 %).  Not a comparison error: the comparison above is like
    with like, and the discrete equilibrium gives the same 2.46 %.  It is the model's
    discretization at the body end: the body node carries half of segment 0's distributed
    load, evaluated on that segment's chord, so T_0 = |F_body + (L0/2) q(segment 0)| is a
    one-sided (end-point) rule for the continuum's T(L0/2) = |F_body + int_0^L0/2 q ds|, with
    an error ~ L0^2 q' / 8 -- second order, but q' is large there: the normal drag varies as
    sin^2(phi) while the cable turns from the body's 74 deg to the critical angle (12 deg)
    over ~100 m, one to four segments at N = 20..80.  So this error is pre-asymptotic at
    N = 80 (local order 0.6, 0.9, 1.3, 1.6, 1.8, 1.9 from N = 20 to 1280) and reaches 1 % of
    T(l) only at N ~ 160.  The other segments' loads are split between their end nodes (a
    trapezoidal rule between midpoints, second order); the second segment, still in the bend,
    converges irregularly at a smaller level (<= 0.21 % of T(l) from N = 160).  Users reading the tension near a heavy body in a
    straight tow at N <= 80 should expect percent-level errors there; depth and top tension
    are within 0.4 % at N = 80.  (A first version ran N = 20: depth -3.0 %, top tension -3.7 %;
    same cause.)"""
    from .lumped_api import run_turn, settled_vehicle_frame

    name = "straight-tow"
    sysm = system(preset("fig5", tow={"turn_radius": "inf"}))
    res, sim = run_turn(sysm, 80, initial="hanging")
    sol = reference(sysm, sim.disc.EA)
    X = settled_vehicle_frame(res, sim)
    t_top = top_tension_at_vehicle(res.tension)
    rows = [check(name, "settled (converged)", float(res.status.reason == "converged"), 1.0, 0,
                  kind="abs"),
            check(name, "depth", -X[0, 1], sol.depth, 0.01, unit="m"),
            check(name, "layback", -X[0, 0], -sol.body_offset["x"], 0.01, unit="m"),
            check(name, "top tension", t_top, sol.T_vehicle, 0.01, unit="N")]
    errs, _ = shape_errors(X, res.tension, sol, sysm)
    rows += [check(name, "shape max |dx(s)|/l", errs["x"], 0, 2e-3, kind="max"),
             check(name, "shape max |d depth(s)|/l", errs["depth"], 0, 2e-3, kind="max"),
             check(name, "shape max |dT(s)|/T(l)", errs["T"], 0, 0.01, kind="max")]
    rows_n, tab_n, conv = _straight_tow_vs_n(name, sysm, sol)
    rows += rows_n
    fig, (ax, ax2) = plt().subplots(1, 2, figsize=(10, 4), gridspec_kw={"width_ratios": [3, 2]})
    pr = sol.profile_grid
    ax.plot(pr.x, pr.y, "b-", lw=2.5, alpha=0.4, label="steady straight-tow mode")
    ax.plot(X[:, 0], X[:, 1], "ro", ms=3, label="lumped N=80, settled")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x forward (m)")
    ax.set_ylabel("y up (m)")
    ax.set_title("straight tow, fig5 cable and sphere at 6 kn")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    ns = np.array(conv["N"], float)
    for key, lab, mk in (("depth", "body depth", "s"), ("topT", "top tension", "^"),
                         ("seg0", "body-end segment T / T(l)", "o"),
                         ("interior", "other segments, max / T(l)", "v")):
        ax2.loglog(ns, conv[key], mk + "-", ms=4, label=lab)
    ax2.loglog(ns, 10.0 / ns ** 2, "k:", label="10/N^2")
    ax2.axhline(0.01, color="r", lw=0.6, ls="--")
    ax2.set_xlabel("segments N")
    ax2.set_ylabel("relative error vs steady")
    ax2.set_title("discrete equilibrium vs steady", fontsize=9)
    ax2.grid(alpha=0.3, which="both")
    ax2.legend(fontsize=7)
    fig.tight_layout()
    ctx.savefig(fig, "shape")
    return CaseResult(rows=rows, tables=["\n".join(tab_n)])


def _straight_tow_vs_n(name, sysm, sol):
    """Error of the discrete straight-tow equilibrium against the steady solution, N = 20..1280,
    like with like (nodes at s_i = i l / N, segment tensions at their midpoints)."""
    from towline.lumped.equilibrium import equilibrium

    from .lumped_api import segment_midpoint_s

    l_ = sysm.cable.length
    ns = [20, 40, 80, 160, 320, 640, 1280]
    conv = {"N": ns, "depth": [], "topT": [], "seg0": [], "interior": [], "shape": []}
    tab = ["| N | segment (m) | depth err | top T err | body-end segment T err / T(l) | "
           "other segments max / T(l) | shape max /d depth(s)//l |",
           "|---|---|---|---|---|---|---|"]
    for n in ns:
        eq = equilibrium(sysm, n, curvature=0.0)
        tm = sol.profile(segment_midpoint_s(l_, n)).T
        dT = np.abs(eq.tension - tm) / sol.T_vehicle
        t_top = top_tension_at_vehicle(eq.tension)
        errs, _ = shape_errors(eq.r, eq.tension, sol, sysm)
        conv["depth"].append(rel(eq.depth, sol.depth))
        conv["topT"].append(rel(t_top, sol.T_vehicle))
        conv["seg0"].append(float(dT[0]))
        conv["interior"].append(float(dT[1:].max()))
        conv["shape"].append(errs["depth"])
        tab.append(f"| {n} | {l_ / n:.2f} | {100 * conv['depth'][-1]:.4f}% | "
                   f"{100 * conv['topT'][-1]:.4f}% | {100 * dT[0]:.3f}% | "
                   f"{100 * dT[1:].max():.3f}% | {errs['depth']:.2e} |")
    sel = [i for i, n in enumerate(ns) if n >= 320]
    rows = []
    for key, lab in (("depth", "body depth"), ("topT", "top tension"),
                     ("seg0", "body-end segment tension")):
        o = observed_order(np.array(ns)[sel], np.array(conv[key])[sel])
        rows.append(check(name, f"discrete equilibrium: observed order of the {lab} error "
                          "(N=320..1280)", o, 2.0, 0.3, kind="abs"))
    return rows, tab, conv



#: the common fixed-duration path of the transients' N and dt comparisons (s): turn entry
#: (DEFAULT_TRANSITION ramp) held for TURN_S, then turn exit held for EXIT_S
TURN_S, EXIT_S = 1200.0, 600.0


def _transient(sysm, n, dt=None, legs=None, **opt):
    """A run of the default initial state (lumped.initial = 'steady': the discrete straight-tow
    equilibrium) along ``legs``, samples kept; opt: more LumpedOptions (stepper, step_tol)."""
    from towline.lumped.model import LumpedOptions
    from towline.lumped.simulate import Simulation

    from .common import stepper_options

    opt = stepper_options(opt)
    opts = LumpedOptions(n_segments=n, **opt) if dt is None else \
        LumpedOptions(n_segments=n, dt=dt, **opt)
    sim = Simulation(sysm, legs, opts, start="straight", compare=legs is None)
    return sim.run(keep_samples=True), sim


def _default_legs(sysm, fixed: bool):
    """The default turn entry and exit with the default rudder ramp (lumped.path
    DEFAULT_TRANSITION): until converged, or for the fixed TURN_S and EXIT_S."""
    from towline.lumped.path import DEFAULT_TRANSITION, Leg

    tow = sysm.tow
    kw_t = dict(duration=TURN_S) if fixed else dict(until="converged")
    kw_s = dict(duration=EXIT_S) if fixed else dict(until="converged")
    return [Leg(kind="turn", radius=tow.turn_radius, direction=tow.turn,
                transition=DEFAULT_TRANSITION, **kw_t),
            Leg(kind="straight", transition=DEFAULT_TRANSITION, **kw_s)]


def _top_t(s):
    """Top tension at the vehicle from a SampleBlock, extrapolated from the two top segments
    (1.5 T_N-1 - 0.5 T_N-2, second order; the last segment alone sits L0/2 below the vehicle,
    a different point for each N)."""
    return top_tension_at_vehicle(s.tension)


def _hist_diff(a, b, l_):
    """Sample-by-sample differences of two runs on the same fixed path (same sample times):
    max |d depth| / l, max |d top T| / max T, max |d R0| / l (turn leg), max |d lag| (rad, turn
    leg, wrapped), and the time of the largest top-T difference."""
    if len(a.t) != len(b.t) or np.max(np.abs(a.t - b.t)) > 1e-6:
        raise AssertionError("the two runs' samples are not at the same times")
    tb = _top_t(b)
    dT = np.abs(_top_t(a) - tb) / np.max(tb)
    turn = (a.leg == 0) & (b.leg == 0) & np.isfinite(a.body_radius) & np.isfinite(b.body_radius)
    dlag = np.angle(np.exp(1j * (a.lag_angle[turn] - b.lag_angle[turn])))
    return {"depth": float(np.max(np.abs(a.body_depth - b.body_depth))) / l_,
            "T": float(np.max(dT)), "t_T": float(a.t[np.argmax(dT)]),
            "R": float(np.max(np.abs(a.body_radius[turn] - b.body_radius[turn]))) / l_,
            "lag": float(np.max(np.abs(dlag)))}


# the implicit stepper's time error on the fixed path of transients (b), N = 20: a tenth of the
# N = 20 vs N = 40 tolerances (5e-3 l in depth, 3 % of the top tension), so that the time
# stepping cannot matter against the discretization the case is about
IMPLICIT_TOL_DEPTH = 5e-4
IMPLICIT_TOL_T = 3e-3


@case("transients", "Turn entry and exit (default case): histories, settling times, two N and "
      "two dt", tags=("full",), group="lumped")
def transients(ctx):
    """The default case (fig5: 6 kn, 1000 ft port turn) from a steady straight tow, with the
    default legs: the rudder ramps the path curvature over lumped.path.DEFAULT_TRANSITION =
    30 s (turn entry), the turn is held, then the vehicle straightens over 30 s (turn exit).
    Every run starts on the lumped model's own discrete straight-tow equilibrium (the
    simulator's default initial state, lumped.equilibrium), so that what follows is the
    response to the path alone (see finding 2).

    (a) Histories and settling times: the legs run until converged (default tol 1e-4 l) at
    N = 20 and N = 40; body radius (turn leg), depth, top tension, lag; settling times (body
    within 1e-4 l of its final vehicle-frame position) agree to 10 % between the two N (the
    settle instant is a threshold crossing of a slowly decaying oscillation; the decay rates
    differ by the O(1/N^2) shape error, ~1 %).

    (b) Two dt and two N on a common FIXED path: turn for 1200 s, then straight for 600 s,
    so that the runs are compared sample by sample at the same times (legs that run "until
    converged" end at the first block end where the test passes, which differs between runs).
    dt: N = 20 at the automatic dt and at dt/2 agree to 1e-6 of the length in depth and 1e-5
    of the largest top tension (these two runs ask for stepper = 'rk4', the explicit
    reference: it checks RK4's time step).  The implicit stepper's own time error: N = 20 at the default step_tol against step_tol/10, and
    against RK4, agree to 5e-4 of the length in depth and 3e-3 of the largest top tension (a
    tenth of the N = 20 vs N = 40 tolerances: the time stepping must not matter against the
    discretization).  Why RK4's dt pair agrees so closely: RK4's error is O((omega dt)^4) per unit phase; the modes
    that carry the transient (pendulum and transverse, periods >= 60 s) have omega dt < 1e-3,
    so their error is < 1e-12; the axial modes near the step limit are integrated poorly but
    are excited only by the ramp's jerk U^2 kappa / 30 s = 1e-3 m/s^3 (response ~ jerk /
    omega^3 ~ 1e-10 m, i.e. ~1e-5 N of tension) and damped at 0.8 of critical.  N: N = 20
    against N = 40 agree to 0.5 % of the length in depth and 3 % of the largest top tension
    at every sample (tolerances set from the steady discretization differences of the two N:
    ~0.2 % in depth and 1.1 % in top tension in the turn, before the run).  And the
    difference between N and 2N falls at second order: the observed order log2(max|h20 -
    h40| / max|h40 - h80|) of the depth, top tension and body radius histories is 2 +- 0.3
    (the band of lumped-convergence): the shape error is O(1/N^2) and the transient is driven
    by it.

    Findings.  (1) The N = 20 vs N = 40 depth and top-tension checks fail (about 1.4 % of l
    and 3.7 %, in the descent ~600 s into the turn, when the body sinks from 400 m to 1660 m):
    the tolerances were set from the steady states, but the transient's O(1/N^2) error is
    about 3x the steady one there (a small difference in the descent rate accumulates into a
    depth difference), and the straight tow at either end of the path already differs by
    4.2e-3 l in depth between N = 20 and 40 (straight-tow case: 3.0 % vs 1.1 % of the depth).
    They converge at second order (N = 40 vs 80 is ~3.8x smaller: the order checks pass), so
    this is N = 20 being coarse for a transient, not a model error.  The Richardson estimate
    of the default N = 40's own error in these histories is (4/3) max|h40 - h80| (last row
    of the second table below).  (2) History: a first version of this case reported a 27 % "instant-rudder spike"
    of the top tension (transition 0; N = 20 vs 40 differed by 27 % of T, dt vs dt/2 by
    5.5e-3).  It was mostly not the rudder: lumped.initial = 'steady' then mapped the
    CONTINUUM shape onto the nodes, which is off the discrete equilibrium by the O(1/N^2)
    lumping error, and the top tension jolted in the first seconds (measured, 60 s of straight
    tow from 3819 N: 2669..5094 N at N = 20, 2759..7286 N at N = 40).  Over the first 120 s of
    an instant-rudder turn, N = 20 and 40 differed by 41 % of the top tension from the
    continuum start and by 2.6 % (the straight-tow discretization offset, no spike) from the
    discrete equilibrium.  The lumped model has since made the discrete equilibrium the
    default start (commit b5d262e), which these runs use."""
    name = "transients"
    sysm = system(preset("fig5"))
    l_ = sysm.cable.length
    # (a) until converged, default legs with the 30 s rudder
    runs = {key: _transient(sysm, n, legs=_default_legs(sysm, fixed=False))
            for key, n in (("N20", 20), ("N40", 40))}
    rows = []
    for i, lab in ((0, "turn entry"), (1, "turn exit")):
        s20 = runs["N20"][0].legs[i].settle_time
        s40 = runs["N40"][0].legs[i].settle_time
        rows.append(check(name, f"{lab} settle time N=20 vs N=40", s20, s40, 0.10, unit="s"))
    # (b) the common fixed path
    fx = {"N20": _transient(sysm, 20, legs=_default_legs(sysm, fixed=True))}
    # RK4 (the explicit reference) at its automatic dt and at dt/2; the implicit stepper
    # (whose dt is only the largest step) at its default step_tol and at a tenth of it
    fx["N20rk4"] = _transient(sysm, 20, legs=_default_legs(sysm, fixed=True), stepper="rk4")
    fx["N20dt2"] = _transient(sysm, 20, dt=0.5 * fx["N20rk4"][0].dt,
                              legs=_default_legs(sysm, fixed=True), stepper="rk4")
    fx["N20imp"] = _transient(sysm, 20, legs=_default_legs(sysm, fixed=True),
                              stepper="implicit")
    fx["N20tol10"] = _transient(sysm, 20, legs=_default_legs(sysm, fixed=True),
                                stepper="implicit", step_tol=0.1 * fx["N20imp"][1].step_tol)
    for key, n in (("N40", 40), ("N80", 80)):
        fx[key] = _transient(sysm, n, legs=_default_legs(sysm, fixed=True))
    smp = {k: v[0].samples for k, v in fx.items()}
    d_dt = _hist_diff(smp["N20rk4"], smp["N20dt2"], l_)
    d_tol = _hist_diff(smp["N20imp"], smp["N20tol10"], l_)
    d_imp = _hist_diff(smp["N20imp"], smp["N20rk4"], l_)
    d_24 = _hist_diff(smp["N20"], smp["N40"], l_)
    d_48 = _hist_diff(smp["N40"], smp["N80"], l_)
    rows += [check(name, "fixed path, RK4 dt vs dt/2 (N=20): max |d depth(t)|/l", d_dt["depth"],
                   0.0, 1e-6, kind="max"),
             check(name, "fixed path, RK4 dt vs dt/2 (N=20): max |d top T(t)|/max T", d_dt["T"],
                   0.0, 1e-5, kind="max"),
             check(name, "fixed path, implicit step_tol vs step_tol/10 (N=20): max |d depth(t)|/l",
                   d_tol["depth"], 0.0, IMPLICIT_TOL_DEPTH, kind="max"),
             check(name, "fixed path, implicit step_tol vs step_tol/10 (N=20): max |d top T(t)|/"
                   "max T", d_tol["T"], 0.0, IMPLICIT_TOL_T, kind="max"),
             check(name, "fixed path, implicit vs RK4 (N=20): max |d depth(t)|/l",
                   d_imp["depth"], 0.0, IMPLICIT_TOL_DEPTH, kind="max"),
             check(name, "fixed path, implicit vs RK4 (N=20): max |d top T(t)|/max T",
                   d_imp["T"], 0.0, IMPLICIT_TOL_T, kind="max"),
             check(name, "fixed path, N=20 vs N=40: max |d depth(t)|/l", d_24["depth"], 0.0,
                   5e-3, kind="max"),
             check(name, "fixed path, N=20 vs N=40: max |d top T(t)|/max T", d_24["T"], 0.0,
                   0.03, kind="max")]
    for key, lab in (("depth", "depth"), ("T", "top tension"), ("R", "body radius")):
        o = math.log2(d_24[key] / d_48[key]) if d_48[key] > 0 else math.nan
        rows.append(check(name, f"fixed path, observed order in N of the {lab} history "
                          "(N=20, 40, 80)", o, 2.0, 0.3, kind="abs"))
    tab = ["| run | dt (s) | turn entry settle time (s) | turn exit settle time (s) | "
           "steps | wall (s) |", "|---|---|---|---|---|---|"]
    for key, (res, sim) in runs.items():
        tab.append(f"| {key}, until converged | {res.dt:.5f} | {res.legs[0].settle_time:.0f} | "
                   f"{res.legs[1].settle_time:.0f} | {res.steps} | {res.wall_seconds:.1f} |")
    for key, (res, sim) in fx.items():
        tab.append(f"| {key}, fixed path | {res.dt:.5f} | - | - | {res.steps} | "
                   f"{res.wall_seconds:.1f} |")
    tab2 = ["| fixed path | max /d depth//l | max /d top T//max T (at t) | max /d R0//l (turn) | "
            "max /d lag/ (rad, turn) |", "|---|---|---|---|---|"]
    for lab, d in (("N=20: RK4 dt vs dt/2", d_dt), ("N=20: implicit step_tol vs step_tol/10",
                                                      d_tol), ("N=20: implicit vs RK4", d_imp),
                   ("N=20 vs N=40", d_24), ("N=40 vs N=80", d_48)):
        tab2.append(f"| {lab} | {d['depth']:.2e} | {d['T']:.2e} ({d['t_T']:.0f} s) | "
                    f"{d['R']:.2e} | {d['lag']:.2e} |")
    tab2.append(f"| Richardson estimate of the N=40 error, (4/3) x (N=40 vs N=80) | "
                f"{4 / 3 * d_48['depth']:.2e} | {4 / 3 * d_48['T']:.2e} | "
                f"{4 / 3 * d_48['R']:.2e} | {4 / 3 * d_48['lag']:.2e} |")
    _transient_figure(ctx, runs, fx)
    return CaseResult(rows=rows, tables=["\n".join(tab), "\n".join(tab2)])


def _transient_figure(ctx, runs, fx):
    p = plt()
    fig, axes = p.subplots(4, 2, figsize=(11, 8.5), sharex="col")
    for col, (rr, keys) in enumerate(((runs, ("N20", "N40")),
                                      (fx, ("N20", "N20dt2", "N40", "N80")))):
        for key in keys:
            s = rr[key][0].samples
            st = {"N20": "-", "N20dt2": "--", "N40": ":", "N80": "-."}[key]
            lab = {"N20": "N=20", "N20dt2": "N=20, RK4 dt/2", "N40": "N=40", "N80": "N=80"}[key]
            ax = axes[:, col]
            ax[0].plot(s.t, s.body_radius, st, label=lab)
            ax[1].plot(s.t, s.body_depth, st, label=lab)
            ax[2].plot(s.t, _top_t(s) / 1e3, st, label=lab)
            ax[3].plot(s.t, np.degrees(s.lag_angle), st, label=lab)
        res0 = rr[keys[0]][0]
        for ax in axes[:, col]:
            for lg in res0.legs:
                if math.isfinite(lg.t_start):
                    ax.axvline(lg.t_start, color="k", lw=0.6, alpha=0.5)
                if col == 0 and math.isfinite(lg.settle_time):
                    ax.axvline(lg.t_start + lg.settle_time, color="g", lw=0.6, ls="--",
                               alpha=0.6)
            ax.grid(alpha=0.3)
        axes[0, col].set_yscale("log")
        axes[0, col].legend(fontsize=7)
    axes[0, 0].set_title("until converged (green dashed: settled)", fontsize=9)
    axes[0, 1].set_title(f"fixed path: turn {TURN_S:.0f} s, straight {EXIT_S:.0f} s", fontsize=9)
    for r, lab in enumerate(("body radius (m)", "body depth (m)", "top tension (kN)",
                             "lag (deg)")):
        axes[r, 0].set_ylabel(lab)
    for c in range(2):
        axes[3, c].set_xlabel("time (s); black: leg starts")
    fig.suptitle("fig5: turn entry at t = 0 (30 s rudder ramp), turn exit", fontsize=10)
    fig.tight_layout()
    ctx.savefig(fig, "histories")
