"""Issue 15's cases: lines of sections with in-line bodies (both models), and graded
segmentation of the lumped line (lumped/grading.py)."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from .common import observed_order, plt, preset, rel, system
from .registry import CaseResult, case, check

#: a 30 m line: a heavy lower section (12 m, 8 mm, 0.3 kg/m, EA 0.5 MN) and a light upper one
#: (18 m, 12 mm, 0.15 kg/m, EA 0.2 MN, C_D 0.6), an 8 kg in-line body at 20 m, a 20 kg end body
TWO_SECTIONS = {
    "fluid": {"preset": "sea_water"},
    "cable": {"length": "30m", "diameter": "8mm", "mass_per_length": 0.3, "EA": 5e5,
              "normal_drag": "constant", "cd_normal": 1.2, "tangential_drag": "perimeter",
              "ct": 0.01,
              "sections": [{"length": "12m"},
                           {"length": "18m", "diameter": "12mm", "mass_per_length": 0.15,
                            "EA": 2e5, "cd_normal": 0.6}]},
    "body": {"shape": "general", "mass": 20.0, "volume": 0.004, "drag_area": 0.05},
    "inline": [{"at": "20m", "mass": 8.0, "volume": 0.001, "drag_area": 0.03,
                "added_mass": 1.0}],
    "tow": {"speed": 1.5, "turn_radius": 40.0, "turn": "port"}}


def line_errors(sysm, n: int, grading: str, curvature: float,
                drag_point: str = "chord") -> dict[str, float]:
    """The lumped discrete steady state (lumped/equilibrium.py) at N = n against the continuum
    (elastic, the same EA per section, Morison added mass), like with like: body depth and
    radius (relative), body-end segment tension against T at its own midpoint (/ T(l)), and
    the largest segment's length (m); with lumped.grading and lumped.drag_point as given."""
    from towline.lumped import packing as P
    from towline.lumped.equilibrium import equilibrium
    from towline.lumped.model import LumpedOptions
    from towline.lumped.steady_link import steady_solution

    eq = equilibrium(sysm, options=LumpedOptions(n_segments=n, grading=grading,
                                                 drag_point=drag_point), curvature=curvature)
    sol, _ = steady_solution(sysm, eq.disc.section_EA, speed=sysm.tow.speed,
                             curvature=curvature)
    s = P.node_arc_lengths(eq.disc.prm)
    t_mid = sol.profile(np.minimum(0.5 * (s[1:] + s[:-1]), sysm.cable.length)).T
    return {"depth": rel(eq.depth, sol.depth),
            "radius": rel(eq.body_radius, sol.R0) if curvature else float("nan"),
            "seg0": abs(eq.tension[0] - t_mid[0]) / sol.T_vehicle,
            "L0_min": float(eq.disc.layout.L0.min()), "L0_max": float(eq.disc.layout.L0.max())}


@case("sections-hanging", "Two sections and an in-line mass hanging still: exact", group="sections")
def sections_hanging(ctx):
    """TWO_SECTIONS hanging still (lumped, N = 3, 12, 45: nodes at the joint and the body):
    segment tensions against the continuum's T(s) at the segment midpoints, and the body
    depth against the integral of 1 + T / EA.  T(s) is piecewise linear (the weight of what
    hangs below s, jumping by the in-line body's wet weight), so lumping half of each
    segment's weight on each end node is exact and the midpoint rule integrates the stretch
    exactly: both must agree to round-off.  Tolerance 1e-9 (relative): the kernel forms the
    tension as EA (L / L0 - 1) from node positions summed over the line, ~1e-12 here."""
    from towline.lumped import kernel as K
    from towline.lumped import packing as P
    from towline.lumped.model import LumpedOptions, discretize, hanging_lengths

    name = "sections-hanging"
    sysm = system(TWO_SECTIONS)
    fl = sysm.fluid
    rows = []
    for n in (3, 12, 45):
        d = discretize(sysm, LumpedOptions(n_segments=n, initial="hanging"))
        s = P.node_arc_lengths(d.prm)
        mid = 0.5 * (s[:-1] + s[1:])
        t_cont = np.full_like(mid, sysm.body.wet_weight(fl))
        s0 = 0.0
        for c in sysm.sections:
            t_cont += c.wet_weight(fl) * np.clip(mid - s0, 0.0, c.length)
            s0 += c.length
        t_cont += np.where(mid > sysm.inline[0].at, sysm.inline[0].body.wet_weight(fl), 0.0)
        ea = P.seg_slice(d.prm, P.G_EA)
        depth = float(np.sum(d.layout.L0 * (1.0 + t_cont / ea)))  # exact: T linear in each
        lj = hanging_lengths(d.prm)
        r = np.zeros((n + 1, 3))
        r[:, 1] = -np.concatenate([[0.0], np.cumsum(lj[::-1])])[::-1]
        ten = np.zeros(n)
        K.tensions(r, np.zeros_like(r), d.prm, ten)
        rows.append(check(name, f"N={n}: max segment tension error / T", float(
            np.max(np.abs(ten - t_cont) / t_cont)), 0, 1e-9, kind="max"))
        rows.append(check(name, f"N={n}: depth", -r[0, 1], depth, 1e-9, unit="m"))
        if n == 12:
            fig_data = (mid, ten)
    fig, ax = plt().subplots(figsize=(6, 4))
    sf = np.linspace(0.0, sysm.cable.length, 601)
    tf = np.full_like(sf, sysm.body.wet_weight(fl))
    s0 = 0.0
    for c in sysm.sections:
        tf += c.wet_weight(fl) * np.clip(sf - s0, 0.0, c.length)
        s0 += c.length
    tf += np.where(sf > sysm.inline[0].at, sysm.inline[0].body.wet_weight(fl), 0.0)
    ax.plot(sf, tf, "b-", lw=2, alpha=0.5, label="continuum T(s)")
    ax.plot(*fig_data, "ro", ms=4, label="lumped N = 12, segment tensions at midpoints")
    ax.axvline(12.0, color="k", lw=0.6, ls=":")
    ax.axvline(sysm.inline[0].at, color="g", lw=0.6, ls="--", label="in-line body")
    ax.set_xlabel("s from the body (m)")
    ax.set_ylabel("tension (N)")
    ax.set_title("two sections and an in-line mass, hanging still", fontsize=9)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    ctx.savefig(fig, "tension")
    return CaseResult(rows=rows)


@case("sections-turn", "Two sections and an in-line body in a steady turn: lumped vs steady",
      group="sections")
def sections_turn(ctx):
    """TWO_SECTIONS in a 40 m port turn at 1.5 m/s and in a straight tow: the lumped model's
    discrete steady state at N = 15, 30, 60 (the pieces between joint and body halved each
    time) against the steady solver integrated section by section with the tension jump at
    the body, like with like (elastic, the same EA per section, Morison added mass).  The
    observed order of the body radius + depth error must be 2 +- 0.3 (the lumping error is
    O(N^-2), as for a uniform cable), and the error at N = 60 below 0.1 % of the length.
    Tolerances: +- 0.3 on the order is the band of the lumped-convergence case (a second-order
    error with a smooth coefficient gives 2.0 to a few thousandths over a halving sequence; a
    first-order slip at the joint or the body, e.g. a jump applied one node off, gives ~1);
    1e-3 of the length at N = 60 is 30 x the 3e-5 expected from the N = 15 error / 16."""
    name = "sections-turn"
    sysm = system(TWO_SECTIONS)
    from towline.steady.model import Tow

    rows = []
    curves = {}
    tab = ["| motion | N | body radius err | depth err |", "|---|---|---|---|"]
    for kind, sx, k in (("turn", sysm, 1.0 / 40.0),
                        ("straight", replace(sysm, tow=Tow(speed=1.5)), 0.0)):
        ns = (15, 30, 60)
        errs = []
        for n in ns:
            e = line_errors(sx, n, "uniform", k)
            tot = e["depth"] + (e["radius"] if k else 0.0)
            errs.append(tot)
            tab.append(f"| {kind} | {n} | {100 * e['radius']:.4f}% | {100 * e['depth']:.4f}% |")
        rows.append(check(name, f"{kind}: observed order (N = 15..60)", observed_order(ns, errs),
                          2.0, 0.3, kind="abs"))
        rows.append(check(name, f"{kind}: error at N = 60", errs[-1], 0, 1e-3, kind="max"))
        curves[kind] = (ns, errs)
    fig, ax = plt().subplots(figsize=(5, 4))
    for kind, (ns, errs) in curves.items():
        ax.loglog(ns, errs, "o-", label=f"{kind}: body radius + depth error (rel.)")
    nr = np.array((15, 60), float)
    ax.loglog(nr, curves["turn"][1][0] * (15.0 / nr) ** 2, "k:", label="N^-2")
    ax.set_xlabel("segments N")
    ax.set_ylabel("error vs steady (sections, in-line body)")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    fig.tight_layout()
    ctx.savefig(fig, "order")
    return CaseResult(rows=rows, tables=["\n".join(tab)])


@case("grading-straight-tow", "Graded segmentation: the Fig. 5 straight tow at N = 40",
      group="sections")
def grading_straight_tow(ctx):
    """The paper's Fig. 5 cable and sphere in a straight tow at 6 kn, lumped discrete steady
    state against the continuum (like with like) at N = 40 with lumped.grading = 'bend' (short
    segments where the steady straight tow bends, lumped/grading.py) and, for reference,
    'uniform'.  Targets (issue 15): body depth within 0.2 % (uniform: 1.1 %) and the body-end
    segment's tension within 1 % of T(l) (uniform: 4.6 %, and 2.5 % even at N = 80: the
    straight-tow case's finding).  The graded error must still fall as O(N^-2): observed
    order over N = 20..80 of 2 +- 0.3.  The turn's body radius with the same grading is shown
    too (0.2 % asked; not reached with the chord midpoint's drag: the turn's error is spread
    along the line, and the grading moves nodes away from it; grading-turn measures where it
    is made).  With lumped.drag_point = 'arc' (each segment's drag at its arc midpoint,
    lumped/packing.py drag_stencil) at N = 20, 40, 80: the straight tow is the same (every
    node moves at the tow's velocity, so the stencil gives the chord's), and the turn's body
    radius must be within the 0.2 % at N = 40 with its observed order 2 +- 0.3.  Tolerances:
    the targets themselves (0.2 %, 1 %), and +- 0.3 on the order as in sections-turn."""
    name = "grading-straight-tow"
    fig5 = system(preset("fig5"))
    from towline.steady.model import Tow

    straight = replace(fig5, tow=Tow(speed=fig5.tow.speed))
    uni = line_errors(straight, 40, "uniform", 0.0)
    ns = (20, 40, 80)
    gr = [line_errors(straight, n, "bend", 0.0) for n in ns]
    k = 1.0 / fig5.tow.turn_radius
    turn_u = line_errors(fig5, 40, "uniform", k)
    turn_g = line_errors(fig5, 40, "bend", k)
    arc_s = line_errors(straight, 40, "bend", 0.0, "arc")
    arc_t = [line_errors(fig5, n, "bend", k, "arc") for n in ns]
    rows = [check(name, "N=40 graded: depth error", gr[1]["depth"], 0, 0.002, kind="max"),
            check(name, "N=40 graded: body-end segment T error / T(l)", gr[1]["seg0"], 0, 0.01,
                  kind="max"),
            check(name, "graded: observed order of the depth error", observed_order(
                ns, [g["depth"] for g in gr]), 2.0, 0.3, kind="abs"),
            check(name, "graded: observed order of the body-end T error", observed_order(
                ns, [g["seg0"] for g in gr]), 2.0, 0.3, kind="abs"),
            check(name, "N=40 graded + arc drag point: depth error", arc_s["depth"], 0, 0.002,
                  kind="max"),
            check(name, "N=40 graded + arc drag point: body-end segment T error / T(l)",
                  arc_s["seg0"], 0, 0.01, kind="max"),
            check(name, "N=40 graded + arc drag point: turn radius error", arc_t[1]["radius"],
                  0, 0.002, kind="max"),
            check(name, "graded + arc drag point: observed order of the turn radius error",
                  observed_order(ns, [g["radius"] for g in arc_t]), 2.0, 0.3, kind="abs")]
    tab = ["| grading | N | depth err | body-end segment T err / T(l) | turn radius err | "
           "shortest / longest segment (m) |", "|---|---|---|---|---|---|",
           f"| uniform | 40 | {100 * uni['depth']:.3f}% | {100 * uni['seg0']:.3f}% | "
           f"{100 * turn_u['radius']:.3f}% | {uni['L0_min']:.1f} / {uni['L0_max']:.1f} |"]
    for n, g in zip(ns, gr):
        tr = f"{100 * turn_g['radius']:.3f}%" if n == 40 else ""
        tab.append(f"| bend | {n} | {100 * g['depth']:.4f}% | {100 * g['seg0']:.4f}% | {tr} | "
                   f"{g['L0_min']:.1f} / {g['L0_max']:.1f} |")
    for n, g in zip(ns, arc_t):
        st = (f"{100 * arc_s['depth']:.4f}% | {100 * arc_s['seg0']:.4f}%" if n == 40
              else " | ")
        tab.append(f"| bend + arc drag point | {n} | {st} | {100 * g['radius']:.4f}% | "
                   f"{g['L0_min']:.1f} / {g['L0_max']:.1f} |")
    fig, ax = plt().subplots(figsize=(5, 4))
    ax.loglog(ns, [g["depth"] for g in gr], "s-", label="graded: depth")
    ax.loglog(ns, [g["seg0"] for g in gr], "o-", label="graded: body-end segment T / T(l)")
    ax.loglog([40], [uni["depth"]], "s", mfc="none", ms=9, label="uniform N = 40: depth")
    ax.loglog([40], [uni["seg0"]], "o", mfc="none", ms=9, label="uniform N = 40: body-end T")
    ax.loglog(ns, [g["radius"] for g in arc_t], "^-", label="graded + arc: turn radius")
    ax.axhline(0.002, color="r", lw=0.6, ls="--")
    ax.axhline(0.01, color="r", lw=0.6, ls=":")
    ax.set_xlabel("segments N")
    ax.set_ylabel("relative error vs steady")
    ax.set_title("Fig. 5 straight tow, graded segments", fontsize=9)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=7)
    fig.tight_layout()
    ctx.savefig(fig, "errors")
    return CaseResult(rows=rows, tables=["\n".join(tab)])


def _step_density(edges, values) -> tuple[np.ndarray, np.ndarray]:
    """(s_grid (m), rho (1/m)): a piecewise-constant node density, values[b] on [edges[b],
    edges[b + 1]] (the grid repeats each inner edge, so the steps are exact)."""
    sg = np.repeat(np.asarray(edges, float), 2)[1:-1]
    return sg, np.repeat(np.asarray(values, float), 2)


@case("grading-turn", "Graded segmentation and the turn's body radius: where the error is "
      "made, what a grading can do", group="sections")
def grading_turn(ctx):
    """The paper's Fig. 5 case in its steady 1000 ft port turn at 6 kn: the lumped discrete
    steady state against the continuum (like with like, as in grading-straight-tow), to find
    where the turn's body radius error (0.39 % at N = 40, uniform) is made and what a
    grading can do for the issue's 0.2 %.  (a) Error budget: the 40 uniform segments in 8
    blocks of 5; block b refined alone (its segments halved, N = 45) removes 3/4 of its
    O(h^2) contribution, so c_b = (e - e_b) / 0.75 (signed relative radius errors); also
    the body-end and the top segment alone (the end rules), and the same turn with a cable
    without inertia (mass 1e-4 of its own, no added mass, the same wet weight, in both
    models): its radius error must be within 5 % of the real cable's (if the lumping of the
    cable's mass, added mass and centripetal load made the error, it would change by its
    share; 5 % as the budget's sum).  The contributions must add up
    to the total e within 5 % (tolerance: the budget is a sum of local h^2 terms only if the
    cross terms, O(h^3), are small; 5 % is ~10x the h^3 / h^2 ratio of one halving at these
    orders).  (b) The best any grading can do with N segments: n_b ~ c_b^(1/3) segments in
    block b minimizes sum c_b (5 / n_b)^2, giving 25 (sum c_b^(1/3))^3 / N^2; measured with
    that density (piecewise constant) it must agree with the prediction within 5 % (same
    reason), and it stays above the 0.2 % target: the check is that it does (kind 'min':
    the case pins the finding that no grading reaches 0.2 % at N = 40; it fails the day a
    better lumping rule lowers the turn's error, and the docs must then change).  (c)
    lumped.grading = 'mild' (a tenth of the nodes follow the straight tow's bend): the
    straight tow's targets at N = 40 (depth 0.2 %, body-end segment tension 1 % of T(l): the
    targets themselves as tolerances), the turn's radius error within 5 % of uniform's (the
    grading must not cost the turn: 5 % is one twentieth of the 2.7x that 'bend' costs it),
    all three targets at N = 60, the straight tow's largest segment tension error at N = 80
    within the 1 % of T(l) the straight-tow case asks (uniform: 2.46 %, its finding), and the
    observed orders (N = 40, 80, 160) in 2 +- 0.3 (the band of sections-turn).  (d)
    lumped.drag_point = 'arc' (each segment's drag at its arc midpoint, not its chord's:
    lumped/packing.py drag_stencil), uniform and 'mild': with 'mild' all three targets at
    N = 40 (the targets as tolerances) and the observed order of the turn's radius error
    (N = 40, 80, 160) in 2 +- 0.3."""
    from towline.lumped import packing as P
    from towline.lumped.equilibrium import equilibrium
    from towline.lumped.model import LumpedOptions
    from towline.lumped.steady_link import steady_solution
    from towline.steady.model import Tow

    name = "grading-turn"
    fig5 = system(preset("fig5"))
    straight = replace(fig5, tow=Tow(speed=fig5.tow.speed))
    length = fig5.cable.length
    k = 1.0 / fig5.tow.turn_radius
    ref = {}

    def errors(sysm, curv, n, grading="uniform", density=None, drag_point="chord"):
        """Signed relative errors: body radius (turn), depth, and the body-end segment's
        tension against T at its midpoint over T(l)."""
        key = (id(sysm), curv)  # the systems below live as long as ref
        eq = equilibrium(sysm, options=LumpedOptions(n_segments=n, grading=grading,
                                                     drag_point=drag_point),
                         curvature=curv, density=density, solution=ref.get(key))
        if key not in ref:
            ref[key] = steady_solution(sysm, eq.disc.section_EA, speed=sysm.tow.speed,
                                       curvature=curv)[0]
        sol = ref[key]
        s = P.node_arc_lengths(eq.disc.prm)
        dT = (eq.tension - sol.profile(0.5 * (s[1:] + s[:-1])).T) / sol.T_vehicle
        return {"radius": (eq.body_radius - sol.R0) / sol.R0 if curv else math.nan,
                "depth": (eq.depth - sol.depth) / sol.depth,
                "seg0": float(dT[0]), "segmax": float(np.abs(dT).max()),
                "L0_min": float(eq.disc.layout.L0.min()),
                "L0_max": float(eq.disc.layout.L0.max())}

    n, nb = 40, 8
    per = n // nb
    h = length / n
    e0 = errors(fig5, k, n)["radius"]
    edges = np.linspace(0.0, length, nb + 1)
    contrib = []
    for b in range(nb):
        vals = np.ones(nb)
        vals[b] = 2.0
        eb = errors(fig5, k, n + per, density=_step_density(edges, vals))["radius"]
        contrib.append((e0 - eb) / 0.75)
    contrib = np.array(contrib)
    ends = {}
    for j, what in ((0, "body-end segment"), (n - 1, "top segment (at the vehicle)")):
        cut = np.array([0.0, j * h, (j + 1) * h, length])
        cut = cut[np.concatenate([[True], np.diff(cut) > 0])]
        vals = np.where(np.isclose(cut[:-1], j * h), 2.0, 1.0)
        ends[what] = (e0 - errors(fig5, k, n + 1, density=_step_density(cut, vals))["radius"]) \
            / 0.75
    c5, fl = fig5.cable, fig5.fluid
    inert = replace(fig5, cable=replace(c5, weight_per_length=None,
                                        mass_per_length=1e-4 * c5.mass(fl),
                                        wet_weight_per_length=c5.wet_weight(fl),
                                        normal_added_mass_per_length=0.0))
    e_inert = errors(inert, k, n)["radius"]
    root = np.cbrt(np.abs(contrib))
    best_pred = per * per * float(root.sum()) ** 3 / (n * n)
    best = abs(errors(fig5, k, n, density=_step_density(edges, root))["radius"])
    uni_s = errors(straight, 0.0, n)
    mild = {m: (errors(straight, 0.0, m, "mild"), errors(fig5, k, m, "mild"))
            for m in (40, 60, 80, 160)}
    bend = errors(fig5, k, n, "bend")["radius"]
    ms, mt = mild[40]
    arc_u = errors(fig5, k, n, drag_point="arc")["radius"]
    arc = {m: (errors(straight, 0.0, m, "mild", drag_point="arc"),
               errors(fig5, k, m, "mild", drag_point="arc")) for m in (40, 80, 160)}
    rows = [check(name, "N=40 uniform: turn radius error budget, sum of the 8 blocks / total",
                  float(contrib.sum()) / e0, 1.0, 0.05),
            check(name, "N=40 uniform: turn radius error, cable without inertia vs with",
                  e_inert, e0, 0.05),
            check(name, "N=40, best grading from the budget: measured vs predicted radius error",
                  best, best_pred, 0.05),
            check(name, "N=40, best grading: turn radius error (stays above the 0.2 % target)",
                  best, 0, 0.002, kind="min"),
            check(name, "N=40 mild: straight-tow depth error", abs(ms["depth"]), 0, 0.002,
                  kind="max"),
            check(name, "N=40 mild: straight-tow body-end segment T error / T(l)",
                  abs(ms["seg0"]), 0, 0.01, kind="max"),
            check(name, "N=40 mild: turn radius error vs uniform's", abs(mt["radius"]), abs(e0),
                  0.05),
            check(name, "N=60 mild: turn radius error", abs(mild[60][1]["radius"]), 0, 0.002,
                  kind="max"),
            check(name, "N=60 mild: straight-tow depth error", abs(mild[60][0]["depth"]), 0,
                  0.002, kind="max"),
            check(name, "N=60 mild: straight-tow body-end segment T error / T(l)",
                  abs(mild[60][0]["seg0"]), 0, 0.01, kind="max"),
            check(name, "N=80 mild: straight-tow max segment T error / T(l) (uniform: 2.46 %)",
                  mild[80][0]["segmax"], 0, 0.01, kind="max")]
    rows += [check(name, "N=40 mild + arc drag point: turn radius error",
                   abs(arc[40][1]["radius"]), 0, 0.002, kind="max"),
             check(name, "N=40 mild + arc drag point: straight-tow depth error",
                   abs(arc[40][0]["depth"]), 0, 0.002, kind="max"),
             check(name, "N=40 mild + arc drag point: straight-tow body-end segment T error / "
                   "T(l)", abs(arc[40][0]["seg0"]), 0, 0.01, kind="max"),
             check(name, "mild + arc drag point: observed order of the turn radius error "
                   "(N = 40..160)", observed_order((40, 80, 160), [abs(arc[m][1]["radius"])
                                                                 for m in arc]), 2.0, 0.3,
                   kind="abs")]
    ns = (40, 80, 160)
    for key, label, i in (("depth", "straight-tow depth", 0), ("seg0", "straight-tow body-end T",
                                                                   0), ("radius", "turn radius", 1)):
        rows.append(check(name, f"mild: observed order of the {label} error (N = 40..160)",
                          observed_order(ns, [abs(mild[m][i][key]) for m in ns]), 2.0, 0.3,
                          kind="abs"))
    budget = ["| where (s from the body) | contribution to the N = 40 radius error |",
              "|---|---|"]
    for b in range(nb):
        budget.append(f"| block {b + 1}: {edges[b]:.0f}-{edges[b + 1]:.0f} m | "
                      f"{100 * contrib[b]:+.4f}% |")
    for what, c in ends.items():
        budget.append(f"| of which the {what} | {100 * c:+.4f}% |")
    budget.append(f"| sum / total (uniform, N = 40) | {100 * contrib.sum():+.4f}% / "
                  f"{100 * e0:+.4f}% |")
    budget.append(f"| total with a cable without inertia | {100 * e_inert:+.4f}% |")
    tab = ["| grading | N | straight depth err | straight body-end T err / T(l) | "
           "turn radius err | shortest / longest segment (m) |", "|---|---|---|---|---|---|",
           f"| uniform | 40 | {100 * abs(uni_s['depth']):.4f}% | {100 * abs(uni_s['seg0']):.4f}% "
           f"| {100 * abs(e0):.4f}% | {h:.1f} / {h:.1f} |",
           f"| bend | 40 | | | {100 * abs(bend):.4f}% | |",
           f"| best for the turn (budget) | 40 | | | {100 * best:.4f}% (predicted "
           f"{100 * best_pred:.4f}%) | |"]
    for m, (es, et) in mild.items():
        tab.append(f"| mild | {m} | {100 * abs(es['depth']):.4f}% | {100 * abs(es['seg0']):.4f}% "
                   f"| {100 * abs(et['radius']):.4f}% | {es['L0_min']:.1f} / {es['L0_max']:.1f} |")
    tab.append(f"| uniform + arc drag point | 40 | | | {100 * abs(arc_u):.4f}% | {h:.1f} / "
               f"{h:.1f} |")
    for m, (es, et) in arc.items():
        tab.append(f"| mild + arc drag point | {m} | {100 * abs(es['depth']):.4f}% | "
                   f"{100 * abs(es['seg0']):.4f}% | {100 * abs(et['radius']):.4f}% | "
                   f"{es['L0_min']:.1f} / {es['L0_max']:.1f} |")
    fig, (ax, bx) = plt().subplots(1, 2, figsize=(9, 3.8))
    mid = 0.5 * (edges[1:] + edges[:-1])
    ax.bar(mid, 100 * contrib, width=0.8 * (edges[1] - edges[0]), color="tab:blue")
    ax.set_xlabel("s from the body (m)")
    ax.set_ylabel("contribution to the radius error (%)")
    ax.set_title(f"turn, uniform N = 40: total {100 * e0:.3f} %", fontsize=9)
    ax.grid(alpha=0.3)
    ms_ = np.array(list(mild))
    bx.loglog(ms_, [100 * abs(mild[m][1]["radius"]) for m in ms_], "o-", label="mild: turn radius")
    bx.loglog(ms_, [100 * abs(mild[m][0]["depth"]) for m in ms_], "s-",
              label="mild: straight depth")
    bx.loglog(ms_, [100 * abs(mild[m][0]["seg0"]) for m in ms_], "^-",
              label="mild: straight body-end T")
    bx.loglog([40], [100 * abs(e0)], "o", mfc="none", ms=9, label="uniform N = 40: turn radius")
    bx.loglog(list(arc), [100 * abs(arc[m][1]["radius"]) for m in arc], "v-",
              label="mild + arc drag point: turn radius")
    bx.loglog([40], [100 * best], "D", mfc="none", ms=9, label="best grading N = 40: turn radius")
    bx.axhline(0.2, color="r", lw=0.6, ls="--")
    bx.axhline(1.0, color="r", lw=0.6, ls=":")
    bx.set_xlabel("segments N")
    bx.set_ylabel("error vs steady (%)")
    bx.grid(alpha=0.3, which="both")
    bx.legend(fontsize=6)
    fig.tight_layout()
    ctx.savefig(fig, "budget")
    return CaseResult(rows=rows, tables=["\n".join(budget), "\n".join(tab)])
