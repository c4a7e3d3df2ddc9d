"""A peer: MoorDyn v2 (optional 'peers' extra) on a constant-coefficient case it can represent,
against our lumped model and the steady solver (validation/peers/moordyn_peer.py): a straight
tow (peer-moordyn), and a turn entry, steady turn and exit with the fairlead on our vehicle's
path (peer-moordyn-turn; a short version runs in tests/test_peer_moordyn_turn.py)."""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from .common import plt, rel, steady, system
from .registry import CaseResult, case, check

U = 2.0  # m/s


def _raw():
    return {"name": "peer-tow",
            "fluid": {"preset": "custom", "density": 1025.0, "viscosity": 1.08e-3, "g": 9.80665},
            "cable": {"length": 100.0, "diameter": 0.01, "mass_per_length": 0.2, "EA": 1e6,
                      "normal_drag": "constant", "cd_normal": 1.2,
                      "tangential_drag": "perimeter", "ct": 0.008,
                      "added_mass_coefficient": 1.0},
            "body": {"shape": "general", "mass": 50.0, "volume": 0.01, "drag_area": 0.05,
                     "added_mass_coefficient": 0.5},
            "tow": {"speed": U}}


@case("peer-moordyn", "MoorDyn v2 vs our lumped model and the steady solver: straight tow, "
      "constant coefficients", tags=("full",), group="peer")
def peer_moordyn(ctx):
    """A case both codes represent exactly: 100 m cable, d = 10 mm, 0.2 kg/m, EA = 1e6 N,
    C_Dn = 1.2 on d, C_t = 0.008 on the perimeter (MoorDyn's Cdt convention), C_a = 1; body
    50 kg, 0.01 m^3, CdA = 0.05 m^2 (isotropic in MoorDyn), C_a = 0.5; sea water 1025 kg/m^3;
    straight tow at 2 m/s.  Same N (10 and 40), same step (ours set to MoorDyn's dtM = 0.1
    segment periods; MoorDyn RK2, ours RK4 -- the settled state does not depend on the
    stepper), same internal damping BA (N s) as ours.  MoorDyn starts from its static IC and is
    towed impulsively for 400 s; ours from the steady state, settled to 1e-5 of the length.

    What differs, by construction (validation/peers/moordyn_peer.py): MoorDyn evaluates drag at NODES (node
    velocity, tangent = chord i-1 -> i+1, on half the adjacent UNSTRETCHED lengths); ours per
    SEGMENT (segment tangent, on the STRETCHED length, half to each node).  Both are O(1/N^2)
    approximations of the same continuum apart from the stretched/unstretched drag length
    (strain here ~5e-4).  Tension read-out: MoorDyn's per-segment tension evaluated on the
    output state (harness tension_state), ours per segment; top tension extrapolated to the tow
    point from the last two segments in both.

    Checks (tolerances).  (1) At N = 40, MoorDyn and ours agree within 0.5 % on body depth, layback and top
    tension: each is within ~0.1 % of the continuum at N = 40 (the O(1/N^2) error of a gently
    curved 100 m cable), and the drag-length convention adds ~T/EA = 0.05 %.  (2) MoorDyn
    converges towards the steady solution as N grows: its depth error at N = 40 is at most a
    third of that at N = 10 (O(1/N^2) predicts 1/16; 1/3 allows the unstretched-length offset
    that does not vanish with N).  The N = 10 numbers are reported side by side."""
    name = "peer-moordyn"
    from towline.validation.peers.moordyn_peer import TowCase, run_moordyn, segment_period

    from .lumped_api import run_turn, settled_vehicle_frame

    sysm = system(_raw())
    cb, bd, fl = sysm.cable, sysm.body, sysm.fluid
    sol = steady(sysm, elastic=True, added_mass="morison").solutions[0]
    rows = []
    tab = ["| N | model | depth (m) | layback (m) | top tension (N) | vs steady: depth | "
           "layback | top T |", "|---|---|---|---|---|---|---|---|",
           f"| - | steady (elastic, continuum) | {sol.depth:.4f} | {-sol.body_offset['x']:.4f} | "
           f"{sol.T_vehicle:.3f} | | | |"]
    out = {}
    fig, ax = plt().subplots(figsize=(7, 4))
    pr = sol.profile_grid
    ax.plot(pr.x, pr.y, "k-", lw=3, alpha=0.3, label="steady (continuum)")
    for n in (10, 40):
        res, sim = run_turn(sysm, n, tol=1e-5)
        case_md = TowCase(length=cb.length, diameter=cb.diameter,
                          mass_per_length=cb.mass_per_length, EA=cb.EA, damping=sim.disc.c_int,
                          cdn=cb.cd_normal, cdt=cb.ct, can=1.0, cat=0.0, rho=fl.density,
                          g=fl.g, body_mass=bd.mass, body_volume=bd.volume, body_cd=1.0,
                          body_area=bd.drag_area, body_ca=0.5)
        dtm = 0.1 * segment_period(case_md, n)

        def path(t):
            return np.array([U * t, 0.0, 0.0]), np.array([U, 0.0, 0.0])

        k_out = max(1, round(1.0 / dtm))
        md = run_moordyn(case_md, n_segments=n, dt=dtm, t_end=400.0, vehicle_path=path,
                         output_dt=k_out * dtm)
        rm = md.r[-1] - md.vehicle_pos[-1][None, :]
        tm = md.tension_state[-1]
        md_q = (-rm[0, 1], -rm[0, 0], 1.5 * tm[-1] - 0.5 * tm[-2])
        X = settled_vehicle_frame(res, sim)
        ours_q = (-X[0, 1], -X[0, 0], 1.5 * res.tension[-1] - 0.5 * res.tension[-2])
        ref_q = (sol.depth, -sol.body_offset["x"], sol.T_vehicle)
        out[n] = (md_q, ours_q)
        for lab, q in (("MoorDyn 2 (RK2)", md_q), ("ours (lumped, RK4)", ours_q)):
            tab.append(f"| {n} | {lab} | {q[0]:.4f} | {q[1]:.4f} | {q[2]:.3f} | "
                       f"{100 * (q[0] / ref_q[0] - 1):+.3f}% | {100 * (q[1] / ref_q[1] - 1):+.3f}% "
                       f"| {100 * (q[2] / ref_q[2] - 1):+.3f}% |")
        ax.plot(rm[:, 0], rm[:, 1], "o", ms=3, mfc="none", label=f"MoorDyn N={n}")
        ax.plot(X[:, 0], X[:, 1], "x", ms=3, label=f"ours N={n}")
        if n == 40:
            for i, lab in enumerate(("body depth", "layback", "top tension")):
                rows.append(check(name, f"N=40: MoorDyn vs ours, {lab}", md_q[i], ours_q[i],
                                  0.005))
        # settledness of the MoorDyn run: last 50 s
        drift = float(np.max(np.abs(md.r[-50:, 0, 1] - md.r[-1, 0, 1])))  # ~50 s
        rows.append(check(name, f"N={n}: MoorDyn settled (body depth drift over the last 50 s)",
                          drift / cb.length, 0.0, 1e-4, kind="max"))
    e10 = rel(out[10][0][0], sol.depth)
    e40 = rel(out[40][0][0], sol.depth)
    rows.append(check(name, "MoorDyn depth error vs steady: N=40 / N=10", e40 / e10 if e10 else 0,
                      0.0, 1.0 / 3.0, kind="max"))
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x forward (m)")
    ax.set_ylabel("y up (m)")
    ax.set_title("peer: MoorDyn v2 vs ours, straight tow at 2 m/s")
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    ctx.savefig(fig, "shape")
    return CaseResult(rows=rows, tables=["\n".join(tab)])


# ----------------------------------------------------------------------------- a turn
R_TURN = 50.0  # m, port: the vehicle circle of the turn case (100 m cable, body at ~20 m)
TRANSITION = 30.0  # s, the default rudder ramp of turn entry and exit (lumped/path.py)
QUANTITIES = (("body_depth", "body depth", "m"), ("body_radius", "body radius", "m"),
              ("top_tension", "top tension", "N"))
SETTLE_BAND = 0.02  # of the change between a leg's start and end values (the default)


def _turn_legs(turn_time: float, exit_time: float, lead: float):
    from towline.lumped.path import Leg

    return [Leg(kind="straight", duration=lead),
            Leg(kind="turn", radius=R_TURN, direction="port", duration=turn_time,
                transition=TRANSITION),
            Leg(kind="straight", duration=exit_time, transition=TRANSITION)]


def _series(t, r, vehicle_pos, tension, centre):
    """Body depth (m, below the vehicle), body radius about the fixed centre of the steady
    arc (m; defined on every leg, unlike the stream's radius about the current turn centre)
    and top tension extrapolated to the vehicle (lumped/simulate.py top_tension_extrapolated,
    N), from (k, N+1, 3) positions, (k, 3) vehicle positions and (k, N) segment tensions."""
    depth = vehicle_pos[:, 1] - r[:, 0, 1]
    radius = np.hypot(r[:, 0, 0] - centre[0], r[:, 0, 2] - centre[2])
    top = 1.5 * tension[:, -1] - 0.5 * tension[:, -2]
    return {"t": np.asarray(t, float), "body_depth": depth, "body_radius": radius,
            "top_tension": top}


def transient_metrics(s: dict, t_turn: float, t_exit: float) -> dict[str, float]:
    """Peak body depth and its time, peak top tension and its time (s from the turn start),
    and the body depth's settling time after turn entry and after exit (s from the leg's
    start, into SETTLE_BAND of the change from the leg's start value to its end value), by
    lumped/metrics.py leg_metrics on each leg's samples (the turn's up to the exit, the
    exit's to the end), the same for MoorDyn's histories and ours."""
    from towline.lumped.metrics import SettleBand, leg_metrics

    t = s["t"]
    band = SettleBand(value=SETTLE_BAND, relative=True)
    legs = []
    for a, b in ((t_turn, t_exit), (t_exit, math.inf)):
        m = (t >= a - 1e-9) & (t <= b + 1e-9)
        legs.append(leg_metrics(t[m], {q: s[q][m] for q in ("body_depth", "top_tension")},
                                settled=True, band=band, t_start=a).quantities)
    out = {}
    for q, key in (("body_depth", "peak_depth"), ("top_tension", "peak_top_tension")):
        top = max((lg[q] for lg in legs), key=lambda x: x.max)
        out[key], out[key + "_time"] = top.max, top.t_max - t_turn
    out["settle_turn"] = legs[0]["body_depth"].settle_time
    out["settle_exit"] = legs[1]["body_depth"].settle_time
    return out


@dataclass
class TurnComparison:
    """MoorDyn and our model (each stepper) on the same turn entry and exit (SI).

    series: {'moordyn' | 'rk4' | 'implicit': {t (s from our start), body_depth, body_radius,
    top_tension}} on the same sample times; metrics: transient_metrics of each; t_turn, t_exit:
    leg starts (s); lumping: our discrete steady states against the continuum (relative, per
    quantity, turn and straight), moordyn_lumping: MoorDyn's steady straight tow (the end of its
    spin-up) against it; radius_scale: the continuum's steady body radius in the turn (m),
    what body radius differences are divided by; strain: the largest T / EA; tol: {stepper:
    {quantity: relative tolerance, sample by sample}}; spin_up: MoorDyn's straight-tow spin-up
    (s), spin_drift: its body depth drift over the last 50 s of it (m); step_tol: the implicit
    stepper's step tolerance (nan without it)."""

    n: int
    series: dict
    metrics: dict
    t_turn: float
    t_exit: float
    lumping: dict
    moordyn_lumping: dict
    radius_scale: float
    strain: float
    tol: dict
    spin_up: float
    spin_drift: float
    step_tol: float


def turn_comparison(n: int, *, turn_time: float, exit_time: float, spin_up: float = 400.0,
                    lead: float = 20.0, output_dt: float = 1.0,
                    steppers=("rk4", "implicit")) -> TurnComparison:
    """Run the constant-coefficient case (_raw) on the turn path (straight lead, turn entry
    with a TRANSITION s rudder ramp onto the R_TURN port circle, turn_time s on it in all,
    exit with the same ramp, exit_time s) through our model (each stepper, from its discrete
    steady straight tow) and MoorDyn (static IC, spin_up s of straight tow, then the same
    path shifted by spin_up: its coupled fairlead is set per coupling step to our vehicle's
    path, positions exact at each step end, lumped/path.py).  Tolerances: turn_peer_moordyn
    (tol = e_ours + e_MD + T_max / EA, + 10 step_tol for the implicit stepper)."""
    from towline.lumped.equilibrium import equilibrium
    from towline.lumped.frames import starboard
    from towline.lumped.model import LumpedOptions
    from towline.lumped.path import P_LEG, P_T0
    from towline.lumped.simulate import Simulation, top_tension_extrapolated
    from towline.validation.peers.moordyn_peer import TowCase, run_moordyn, segment_period

    sysm = system(_raw())
    cb, bd, fl = sysm.cable, sysm.body, sysm.fluid
    legs = _turn_legs(turn_time, exit_time, lead)
    series, metrics, sims = {}, {}, {}
    for st in steppers:
        sim = Simulation(sysm, legs, LumpedOptions(n_segments=n, stepper=st,
                                                   output_interval=output_dt), compare=False)
        res = sim.run(keep_samples=True)
        if res.status.reason != "finished":
            raise RuntimeError(f"our run ({st}) ended {res.status.reason}: "
                               f"{res.status.message}")
        sims[st] = (sim, res)
    sim, res = sims[steppers[0]]
    path = sim.path
    t_turn, t_exit = path.leg_starts[1], path.leg_starts[2]
    rows = path.pieces[path.pieces[:, P_LEG] == 1]
    vs = path.state(float(rows[-1, P_T0]))  # the steady arc's first moment
    k = 1.0 / R_TURN
    h = float(vs[9])
    centre = vs[0:3] - starboard(h) / k
    for st, (sm, rs) in sims.items():
        smp = rs.samples
        series[st] = _series(smp.t, smp.r, smp.vehicle_pos, smp.tension, centre)
    # MoorDyn: the same case, fairlead on our path after a straight spin-up
    c_int = sim.disc.c_int
    case_md = TowCase(length=cb.length, diameter=cb.diameter,
                      mass_per_length=cb.mass_per_length, EA=cb.EA, damping=c_int,
                      cdn=cb.cd_normal, cdt=cb.ct, can=1.0, cat=0.0, rho=fl.density, g=fl.g,
                      body_mass=bd.mass, body_volume=bd.volume, body_cd=1.0,
                      body_area=bd.drag_area, body_ca=0.5)
    coupling = 0.05  # s: 20 fairlead updates a second (the chord of the arc: h^2 U^2 / 8R)
    sub = max(1, math.ceil(coupling / (0.1 * segment_period(case_md, n))))
    dtm = coupling / sub
    t_end_ours = float(res.samples.t[-1])
    u = sysm.tow.speed

    def md_path(t):
        if t < spin_up:
            return np.array([u * (t - spin_up), 0.0, 0.0]), np.array([u, 0.0, 0.0])
        s_ = path.state(t - spin_up)
        return s_[0:3].copy(), s_[3:6].copy()

    md = run_moordyn(case_md, n_segments=n, dt=dtm, coupling_dt=coupling,
                     t_end=spin_up + t_end_ours, vehicle_path=md_path, output_dt=output_dt)
    j0 = int(round(spin_up / output_dt))
    sel = slice(j0, j0 + len(res.samples.t))
    series["moordyn"] = _series(md.t[sel] - spin_up, md.r[sel], md.vehicle_pos[sel],
                                md.tension_state[sel], centre)
    if not np.allclose(series["moordyn"]["t"], series[steppers[0]]["t"], atol=1e-6):
        raise RuntimeError("MoorDyn's and our sample times differ")
    j50 = int(round(50.0 / output_dt))
    spin_drift = float(np.max(np.abs(md.r[j0 - j50:j0 + 1, 0, 1] - md.r[j0, 0, 1])))
    for key, s in series.items():
        metrics[key] = transient_metrics(s, t_turn, t_exit)
    # what the models' lumping does: our discrete steady states against the continuum
    opts = LumpedOptions(n_segments=n)
    lumping, cont = {}, {}
    for kind, kappa in (("turn", k), ("straight", 0.0)):
        eq = equilibrium(sysm, options=opts, speed=u, curvature=kappa)
        sysr = replace(sysm, tow=replace(sysm.tow, turn_radius=R_TURN if kappa else math.inf))
        sol = steady(replace(sysr, cable=replace(cb, EA=sim.disc.EA)), elastic=True,
                     added_mass="morison").solutions[0]
        cont[kind] = sol
        lumping[kind] = {"body_depth": rel(eq.depth, sol.depth),
                         "top_tension": rel(top_tension_extrapolated(eq.tension),
                                            sol.T_vehicle)}
        if kappa:
            lumping[kind]["body_radius"] = rel(eq.body_radius, sol.R0)
    e_n = max(v for d in lumping.values() for v in d.values())
    sol = cont["straight"]  # MoorDyn's own steady straight tow (its spin-up's end) likewise
    md0 = series["moordyn"]
    moordyn_lumping = {"body_depth": rel(float(md0["body_depth"][0]), sol.depth),
                  "top_tension": rel(float(md0["top_tension"][0]), sol.T_vehicle)}
    e_md = max(moordyn_lumping.values())
    t_max = max(float(np.max(s["top_tension"])) for s in series.values())
    strain = t_max / sim.disc.EA
    step_tol = sims["implicit"][0].step_tol if "implicit" in sims else math.nan
    base = e_n + e_md + strain
    tol = {st: {q: base + (10.0 * step_tol if st == "implicit" else 0.0)
                for q, _l, _u in QUANTITIES} for st in steppers}
    return TurnComparison(n=n, series=series, metrics=metrics, t_turn=t_turn, t_exit=t_exit,
                          lumping=lumping, moordyn_lumping=moordyn_lumping,
                          radius_scale=float(cont["turn"].R0), strain=strain, tol=tol,
                          spin_up=spin_up, spin_drift=spin_drift, step_tol=step_tol)


def turn_rows(name: str, cmp: TurnComparison) -> list:
    """The checks of a TurnComparison (turn_peer_moordyn states and derives them)."""
    rows = []
    md = cmp.series["moordyn"]
    for st, tq in cmp.tol.items():
        s = cmp.series[st]
        for q, lab, unit in QUANTITIES:
            den = cmp.radius_scale if q == "body_radius" else np.abs(s[q])
            err = float(np.max(np.abs(md[q] - s[q]) / den))
            what = "steady radius" if q == "body_radius" else "ours"
            rows.append(check(name, f"N={cmp.n} {st}: {lab} history, max |MoorDyn - ours| / "
                              f"{what}", err, 0.0, tq[q], kind="max"))
        mo, mm = cmp.metrics[st], cmp.metrics["moordyn"]
        for key, lab, q in (("peak_depth", "peak body depth", "body_depth"),
                            ("peak_top_tension", "peak top tension", "top_tension")):
            rows.append(check(name, f"N={cmp.n} {st}: {lab}, MoorDyn vs ours", mm[key], mo[key],
                              tq[q], unit="m" if q == "body_depth" else "N"))
        for key, lab in (("peak_depth_time", "time of the peak depth"),
                         ("settle_turn", "depth settling time after turn entry"),
                         ("settle_exit", "depth settling time after exit")):
            rows.append(check(name, f"N={cmp.n} {st}: {lab}, MoorDyn vs ours", mm[key], mo[key],
                              _time_tol(cmp, st, key), kind="abs", unit="s"))
    rows.append(check(name, f"N={cmp.n}: MoorDyn settled before the turn (body depth drift "
                      "over the last 50 s of its spin-up, / length)",
                      cmp.spin_drift / 100.0, 0.0, 1e-4, kind="max"))
    return rows


def _time_tol(cmp: TurnComparison, st: str, key: str) -> float:
    """Tolerance (s) on a time metric: the time a depth difference of tol x depth moves it.
    A peak's time moves by sqrt(2 dq / |q''|) (the peak is flat); a settling time (a band
    crossing) by dq / |q'| at the crossing; plus one output interval (the sampling)."""
    s = cmp.series[st]
    t, d = s["t"], s["body_depth"]
    dt = float(t[1] - t[0])
    m = cmp.metrics[st]
    dq = cmp.tol[st]["body_depth"]
    if key == "peak_depth_time":
        i = int(np.argmin(np.abs(t - (cmp.t_turn + m[key]))))
        i = min(max(i, 2), len(t) - 3)
        curv = abs(d[i + 2] - 2 * d[i] + d[i - 2]) / (2 * dt) ** 2
        return math.sqrt(2.0 * dq * d[i] / max(curv, 1e-300)) + dt
    t0 = cmp.t_turn if key == "settle_turn" else cmp.t_exit
    i = int(np.argmin(np.abs(t - (t0 + m[key]))))
    i = min(max(i, 1), len(t) - 2)
    slope = abs(d[i + 1] - d[i - 1]) / (2 * dt)
    return dq * d[i] / max(slope, 1e-300) + dt


def turn_figure(ctx, cmp: TurnComparison, title: str):
    """Depth, radius and top tension against time, MoorDyn and ours (each stepper)."""
    fig, axs = plt().subplots(3, 1, figsize=(7, 7), sharex=True)
    styles = {"moordyn": ("k-", "MoorDyn 2 (RK2)"), "rk4": ("C0--", "ours, RK4"),
              "implicit": ("C3:", "ours, implicit TR-BDF2")}
    for ax, (q, lab, unit) in zip(axs, QUANTITIES):
        for key, s in cmp.series.items():
            sty, lb = styles[key]
            ax.plot(s["t"] - cmp.t_turn, s[q], sty, lw=1.2, label=lb)
        for tl in (0.0, cmp.t_exit - cmp.t_turn):
            ax.axvline(tl, color="0.6", lw=0.8)
        ax.set_ylabel(f"{lab} ({unit})")
        ax.grid(alpha=0.3)
    axs[0].legend(fontsize=7)
    axs[-1].set_xlabel("time from the turn entry (s); lines: entry and exit")
    axs[0].set_title(title)
    fig.tight_layout()
    ctx.savefig(fig, "histories")


def turn_table(cmp: TurnComparison) -> str:
    keys = (("peak_depth", "peak depth (m)"), ("peak_depth_time", "its time (s)"),
            ("peak_top_tension", "peak top tension (N)"),
            ("peak_top_tension_time", "its time (s)"),
            ("settle_turn", "settling after entry (s)"), ("settle_exit", "settling after exit (s)"))
    lines = ["| metric | MoorDyn 2 | " + " | ".join(f"ours {st}" for st in cmp.tol) + " |",
             "|---|---|" + "---|" * len(cmp.tol)]
    for k, lab in keys:
        lines.append(f"| {lab} | {cmp.metrics['moordyn'][k]:.4g} | "
                     + " | ".join(f"{cmp.metrics[st][k]:.4g}" for st in cmp.tol) + " |")
    lines += ["", "| our lumping vs continuum (N = %d) | depth | radius | top tension |" % cmp.n,
              "|---|---|---|---|"]
    for kind, d in list(cmp.lumping.items()) + [("MoorDyn, straight", cmp.moordyn_lumping)]:
        lines.append(f"| {kind} | {100 * d['body_depth']:.3f} % | "
                     f"{100 * d.get('body_radius', math.nan):.3f} % | "
                     f"{100 * d['top_tension']:.3f} % |")
    lines += ["", f"Largest strain T/EA: {cmp.strain:.2e}; implicit step tolerance "
              f"{cmp.step_tol:.1e}; tolerances (relative, sample by sample): "
              + ", ".join(f"{st} {100 * v['body_depth']:.3f} %" for st, v in cmp.tol.items())]
    return "\n".join(lines)


@case("peer-moordyn-turn", "MoorDyn v2 vs our lumped model (RK4 and implicit): turn entry, "
      "steady turn and exit, constant coefficients", tags=("full",), group="peer")
def turn_peer_moordyn(ctx):
    """The peer-moordyn case (100 m cable, 10 mm, 0.2 kg/m, EA = 1e6 N, C_Dn = 1.2, C_t =
    0.008 on the perimeter, C_a = 1; body 50 kg, 0.01 m^3, CdA = 0.05 m^2, C_a = 0.5; 2 m/s)
    on a turn: 20 s straight, turn entry onto a 50 m port circle with a 30 s rudder ramp,
    900 s in the turn (~5.7 revolutions of 157 s), exit with the same ramp, 600 s straight;
    N = 40.  MoorDyn's fairlead (a Coupled point) is set at every coupling step (0.05 s) to
    our vehicle's path (lumped/path.py), after a 400 s straight spin-up from its static IC;
    our model starts from its discrete steady straight tow.  MoorDyn RK2 at dtM <= 0.1 segment
    periods; ours RK4 at its stability limit and the implicit TR-BDF2 at its default step
    tolerance.  Histories sampled every second; body radius about the fixed centre of the
    steady arc; top tension extrapolated to the tow point from the last two segments in both.

    Tolerance (relative, sample by sample, on depth, radius and top tension), from what
    differs between the models:
    * lumping: MoorDyn puts drag and added mass on NODES (node tangent = chord i-1 -> i+1,
      half the adjacent unstretched lengths), ours per SEGMENT (its tangent, stretched
      length).  Both are O(1/N^2) approximations of the same continuum, with different
      constants, so each model's own distance from the continuum bounds its share:
      e_ours = our discrete steady states' largest relative difference from the continuum
      steady solution (turn and straight; depth, radius, top tension), e_MD = MoorDyn's
      steady straight tow (the end of its spin-up, before the compared window's turn)
      against the continuum (depth, top tension); both printed below.  The same discretized
      physics drives the transient, so its difference is bounded by the same sum.  (A first
      version assumed MoorDyn within e_ours too, i.e. 2 e_ours; at N = 10 MoorDyn's top
      tension is 2.2 % from the continuum against our 0.5 %, so that was wrong and each
      model's own figure is used.)  Body radius differences are divided by the continuum's
      steady radius in the turn, not the local radius: the lumping error is a displacement
      of the body, whose size does not depend on how far the turn centre is (the local
      radius sweeps from 165 m on the straight lead to 19 m at the entry's dip);
    * the drag length, stretched or not: + the largest strain T/EA;
    * time schemes: MoorDyn RK2 at 0.1 segment periods and our RK4 have local errors
      (omega dt)^3 ~ 1e-9 on the motion's modes (periods of tens of seconds): nothing; the
      implicit stepper's error control keeps each step's error below step_tol x length, and
      its global error in these smooth transients is a few local errors (the L-stable
      scheme forgets them within steps): + 10 step_tol for it.
    * fairlead kinematics: MoorDyn moves the coupled point on the chord of each 0.05 s
      step, ending on our path: off the arc by h^2 U^2 / (8 R) = 2.5e-5 m: nothing.
    The tolerance is the same for the three quantities: tol = e_ours + e_MD + T_max/EA
    (+ 10 step_tol implicit).  Transient metrics (peak body depth
    and its time, peak top tension and its time, the depth's settling time into 2 % of
    the change after entry and after exit; by lumped/metrics.py on each leg's samples):
    peaks within the same relative tol; times within the time a depth difference of tol
    moves them (a flat peak: sqrt(2 tol d / |d''|); a band crossing: tol d / |d'|) plus one
    sample.  MoorDyn settled before the turn: its depth drift over the last 50 s of the
    spin-up below 1e-4 of the length (a start-up transient left would show as a difference
    at the turn start)."""
    name = "peer-moordyn-turn"
    cmp = turn_comparison(40, turn_time=900.0, exit_time=600.0)
    rows = turn_rows(name, cmp)
    turn_figure(ctx, cmp, "peer: MoorDyn v2 vs ours, turn entry and exit (N = 40, R = 50 m)")
    return CaseResult(rows=rows, tables=[turn_table(cmp)])
