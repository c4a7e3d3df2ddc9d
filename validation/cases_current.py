"""Validation cases of the current (steady/current.py): a sheared straight tow in both models."""

from __future__ import annotations

import tomllib

import numpy as np

from .common import observed_order, plt, rel
from .registry import CaseResult, case, check

#: examples/sheared-current.toml's scenario (the installed package has no examples/ folder;
#: tests/test_current_profiles.py checks that the example reads as exactly this)
SCENARIO = """
name = "sheared-current"
description = "1000 m cable and a 1135 kg sled at 5 kn in a current turning from 1 kn against the course at the surface to 0.2 kn toward starboard at 400 m"
[fluid]
preset = "custom"
density = "1025kg/m^3"
viscosity = "1.08e-3Pa*s"
g = "9.81m/s^2"
name = "sea water"
[cable]
length = "1000m"
diameter = "0.0173m"
mass_per_length = "1.12kg/m"
wet_weight_per_length = "8.89N/m"
normal_added_mass_per_length = "0.24kg/m"
normal_drag = "constant"
cd_normal = 1.5
tangential_drag = "perimeter"
ct = 0.01
EA = "1.2717e7N"
[body]
shape = "general"
name = "sled"
mass = "1135kg"
buoyancy = "4448N"
drag_coefficient = 0.77
reference_area = "0.42545m^2"
added_mass = "106.99kg"
[tow]
speed = "5kn"
[current]
profile = [["0m", "1kn", "180deg"], ["150m", "0.6kn", "135deg"], ["400m", "0.2kn", "90deg"]]
[lumped]
segments = 20
"""


def _example_system():
    from towline.scenario import build_system

    return build_system(tomllib.loads(SCENARIO)).system


@case("sheared-current", "Straight tow in a sheared current (examples/sheared-current.toml): "
      "lumped (time domain and discrete steady state) vs steady, like with like",
      group="lumped")
def sheared_current(ctx):
    """examples/sheared-current.toml: WHOI Cable's 1000 m cable and 1135 kg sled at 5 kn in a
    current turning from 1 kn against the course at the surface through 0.6 kn toward 135 deg
    at 150 m to 0.2 kn toward starboard at 400 m (and below).  The steady solver takes the
    profile along the cable (MODE_FLOW, steady/equations.py), the lumped model the current at
    each segment's midpoint depth and at the body's depth; compared like with like (elastic,
    the lumped model's EA, Morison added mass: irrelevant in a straight tow).

    Checks and tolerances: (1) the time domain, N = 20, implicit stepper, started hanging
    still below the vehicle (so the run has to find the state itself) and run until its shape
    changes by less than 1e-8 of the length per window (the default 1e-4 stops 4e-6 of the
    length short of the state): converged, and its settled node positions equal the discrete
    steady state (lumped/equilibrium.py) to 1e-6 of the length (the bound of
    tests/test_equilibrium_timedomain.py; measured 8e-10); (2) that settled state against the
    steady solver: body depth, layback and lateral offset within 1 % (the O(N^-2) lumping error
    at N = 20 is measured at 0.28 % in depth, 0.11 % in layback, 0.23 % in lateral offset; 1 %
    is ~3x that, as in case straight-tow); (3) the
    discrete steady state at N = 20, 40, 80, 160: observed order of the body depth, layback and
    lateral offset errors in 2 +- 0.3 (the band of lumped-convergence: the midpoint rule of
    the lumping is second order; the profile's kinks at 150 m and 400 m fall inside segments,
    which the midpoint rule also takes at second order, so the lateral error, a small
    difference of larger ones, converges less regularly: local orders 2.6, 1.9, 1.7); (4) a
    uniform [current] of 0.5 m/s toward 180 deg is tow.current = 0.5 m/s bit for bit in the
    steady solver (error 0, tolerance 0)."""
    from towline.lumped.equilibrium import equilibrium
    from towline.lumped.model import LumpedOptions, discretize
    from towline.lumped.steady_link import reference_system
    from towline.steady.current import Current
    from towline.steady.solver import SolveOptions, solve

    from .lumped_api import run_turn, settled_vehicle_frame

    name = "sheared-current"
    like = SolveOptions(added_mass="morison", elastic=True)
    sysm = _example_system()
    l_ = sysm.cable.length
    res, sim = run_turn(sysm, 20, initial="hanging", stepper="implicit", tol=1e-8)
    X = settled_vehicle_frame(res, sim)
    eq20 = equilibrium(sysm, options=LumpedOptions(n_segments=20))
    sol = solve(reference_system(sysm, sim.disc.section_EA, speed=sysm.tow.speed,
                                 curvature=0.0), like).solutions[0]
    rows = [check(name, "time domain N=20 settled (converged)",
                  float(res.status.reason == "converged"), 1.0, 0, kind="abs"),
            check(name, "time domain vs discrete steady state, max |dr|/l",
                  float(np.abs(X - eq20.r).max()) / l_, 0, 1e-6, kind="max"),
            check(name, "time domain N=20: body depth", -X[0, 1], sol.depth, 0.01, unit="m"),
            check(name, "time domain N=20: layback", -X[0, 0], -sol.body_offset["x"], 0.01,
                  unit="m"),
            check(name, "time domain N=20: lateral offset (starboard)", X[0, 2],
                  sol.body_offset["z"], 0.01, unit="m")]
    ns = [20, 40, 80, 160]
    errs = {"depth": [], "layback": [], "lateral": []}
    tab = ["| N | body depth err | layback err | lateral offset err |", "|---|---|---|---|"]
    shapes = {}
    for n in ns:
        opts = LumpedOptions(n_segments=n)
        eq = equilibrium(sysm, options=opts)
        s_n = solve(reference_system(sysm, discretize(sysm, opts).section_EA,
                                     speed=sysm.tow.speed, curvature=0.0), like).solutions[0]
        errs["depth"].append(rel(eq.depth, s_n.depth))
        errs["layback"].append(rel(-eq.r[0, 0], -s_n.body_offset["x"]))
        errs["lateral"].append(rel(eq.r[0, 2], s_n.body_offset["z"]))
        shapes[n] = eq.r
        tab.append(f"| {n} | {100 * errs['depth'][-1]:.4f}% | {100 * errs['layback'][-1]:.4f}% "
                   f"| {100 * errs['lateral'][-1]:.4f}% |")
    for key in errs:
        rows.append(check(name, f"discrete steady state: observed order of the {key} error "
                          "(N=20..160)", observed_order(ns, errs[key]), 2.0, 0.3, kind="abs"))
    # (4) uniform [current] = tow.current, bit for bit
    from dataclasses import replace
    a = solve(replace(sysm, current=None, tow=replace(sysm.tow, current=0.5))).solutions[0]
    b = solve(replace(sysm, current=Current.uniform_of(-0.5))).solutions[0]
    diff = max(float(np.max(np.abs(getattr(a.profile_grid, k) - getattr(b.profile_grid, k))))
               for k in ("T", "phi", "psi", "x", "y", "z"))
    rows.append(check(name, "uniform [current] vs tow.current: max difference of the profile",
                      diff, 0, 0.0, kind="max"))
    # figure: the profile, the side view and the plan view
    fig, (ax0, ax1, ax2) = plt().subplots(1, 3, figsize=(13, 4.2),
                                          gridspec_kw={"width_ratios": [1, 2, 2]})
    d = np.linspace(0.0, 1.1 * sol.depth, 200)
    al, ac = sysm.current.at(d)
    ax0.plot(al, -d, "b-", label="along (toward the course)")
    ax0.plot(ac, -d, "r-", label="across (toward starboard)")
    ax0.set_xlabel("current (m/s)")
    ax0.set_ylabel("y up (m)")
    ax0.set_title("the profile", fontsize=9)
    ax0.legend(fontsize=7)
    ax0.grid(alpha=0.3)
    pr = sol.profile_grid
    for ax, (i, j), lab in ((ax1, (0, 1), "y up (m)"), (ax2, (0, 2), "z starboard (m)")):
        ax.plot(pr.x, pr.y if j == 1 else pr.z, "b-", lw=2.5, alpha=0.4, label="steady")
        ax.plot(X[:, i], X[:, j], "ro", ms=3, label="lumped N=20, time domain")
        ax.set_xlabel("x forward (m)")
        ax.set_ylabel(lab)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    ax1.set_title("side view", fontsize=9)
    ax2.set_title("plan view (the cable drifts to starboard)", fontsize=9)
    fig.tight_layout()
    ctx.savefig(fig, "shape")
    return CaseResult(rows=rows, tables=["\n".join(tab)])
