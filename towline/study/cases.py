"""What one case of a study computes, by name: ``steady``, ``transient``, ``both``, ``describe``.

Each kind is a small function ``(scenario, options) -> dict`` of outputs (SI), plus the list of
columns it fills (so that the table has the same columns when every case fails).  The solvers
are imported lazily, inside the functions: a worker imports only what its kind needs.

:func:`run_case` is the task a worker runs: it builds the case's scenario, calls the kind, and
turns any failure into a row with ``success = False`` and the message (an impossible input is an
InputError, a solver that gives up is a SolverError; anything else is reported with its type).
A row holds no timing and nothing random, so the same case gives the same row on any worker.

Kinds
-----
describe   No solver: the derived quantities of the resolved inputs (turn rate, wet weights,
           drag of the body and of the cable at the tow speed, Reynolds number).  Cheap; a dry
           run that checks every case of a study resolves before an expensive one is started.
steady     The continuum steady turn (steady.solver.solve, options from [study.steady] and
           the scenario's [steady]): number of solutions and, for the first one (the solver's
           order), body radius R0, depth, tension at the vehicle and lag angle.  No solution
           is a failed case whose message is the solver's.
transient  The lumped-mass simulation (lumped.simulate.Simulation) along the scenario's
           [path] if it has one, else the turn entry (one leg until converged): the first
           leg's settled body radius, depth, top tension, lag angle, the settling time from
           the rudder order, and every leg's transient metrics, prefixed ``leg<k>_`` (k = 1 for
           the first leg; lumped/metrics.py LegMetrics.columns: end state, extremes and their
           times from the leg start, overshoot, settling time into the [lumped] settle_band).
           The number of legs is the study's (Study.n_legs); a leg not reached is NaN.
both       steady and transient, and the relative differences of radius and depth.
"""

from __future__ import annotations

import math
import traceback
from typing import Any, Callable

from towline.errors import TowlineError

# column -> (type: 'float' | 'int' | 'bool' | 'str', unit / description)
DESCRIBE_COLUMNS = {
    "omega": ("float", "rad/s, signed turn rate (> 0 port), Eq. (2)"),
    "cable_wet_weight": ("float", "N/m, net weight in the fluid per length, Eq. (13)"),
    "body_wet_weight": ("float", "N, m_B g - buoyancy, Eq. (44)"),
    "body_drag": ("float", "N, body drag at the tow speed, Eq. (42)"),
    "cable_normal_drag": ("float", "N/m, normal drag of cable across the flow at the tow "
                          "speed, Eq. (22)"),
    "cable_reynolds": ("float", "-, d rho V / mu at the tow speed, Eq. (19)"),
}
STEADY_COLUMNS = {
    "steady_n_solutions": ("int", "-, number of steady solutions found"),
    "steady_body_radius": ("float", "m, body radius R0 (first solution)"),
    "steady_depth": ("float", "m, body depth below the vehicle (first solution)"),
    "steady_top_tension": ("float", "N, tension at the vehicle (first solution)"),
    "steady_lag_angle": ("float", "rad, angle theta(l) by which the body lags the vehicle"),
}
TRANSIENT_COLUMNS = {
    "transient_body_radius": ("float", "m, settled body radius"),
    "transient_depth": ("float", "m, settled body depth below the vehicle"),
    "transient_top_tension": ("float", "N, settled tension at the vehicle"),
    "transient_lag_angle": ("float", "rad, settled lag angle"),
    "settling_time": ("float", "s, time from the start of the turn to convergence"),
}
def _metric_columns(n_legs: int) -> dict[str, tuple[str, str]]:
    """``leg<k>_<quantity>_<field>`` and ``leg<k>_body_slack`` for legs k = 1 .. n_legs."""
    from towline.lumped.metrics import COLUMN_FIELDS, KINDS
    from towline.units import SI_UNIT

    what = {"end": "at the end of the leg", "max": "maximum", "t_max": "time of the maximum",
            "min": "minimum", "t_min": "time of the minimum", "overshoot": "overshoot beyond "
            "the settled value", "overshoot_percent": "overshoot, % of the change",
            "settle_time": "settling time into the settle band",
            "end_minus_steady": "end - steady state"}
    out = {}
    for k in range(1, n_legs + 1):
        for q, kind in KINDS.items():
            for f in COLUMN_FIELDS:
                unit = ("s" if f in ("t_max", "t_min", "settle_time") else
                        "%" if f == "overshoot_percent" else SI_UNIT[kind])
                out[f"{leg_prefix(k - 1)}{q}_{f}"] = (
                    "float", f"{unit}, {q} {what[f]} (leg {k}; times from its start)")
        out[f"{leg_prefix(k - 1)}body_slack"] = (
            "float", f"-, 1 if the body-end segment went slack on leg {k}")
    return out


def leg_prefix(i: int) -> str:
    """The column prefix of the metrics of leg index i (0-based): ``leg<i+1>_``."""
    return f"leg{i + 1}_"


BOTH_EXTRA = {
    "radius_difference": ("float", "-, (transient - steady) / steady body radius"),
    "depth_difference": ("float", "-, (transient - steady) / steady depth"),
}

def output_columns(compute: str, n_legs: int = 1) -> dict[str, tuple[str, str]]:
    """The output columns of a kind; a transient's metrics for ``n_legs`` legs."""
    transient_cols = {**TRANSIENT_COLUMNS, **_metric_columns(n_legs)}
    return {"describe": DESCRIBE_COLUMNS, "steady": STEADY_COLUMNS,
            "transient": transient_cols,
            "both": {**STEADY_COLUMNS, **transient_cols, **BOTH_EXTRA}}[compute]



class CaseFailed(Exception):
    """A kind's way of saying 'no result' with partial outputs (e.g. no steady solution)."""

    def __init__(self, message: str, outputs: dict[str, Any] | None = None):
        super().__init__(message)
        self.outputs = outputs or {}


# ---------------------------------------------------------------------------- kinds
def describe(scenario, options: dict[str, dict[str, Any]]) -> dict[str, Any]:
    from towline.steady import forces as F

    s = scenario.system
    fl, cb, bd, tw = s.fluid, s.cable, s.body, s.tow
    v = tw.relative_speed
    if s.current is not None:  # the vehicle through the water at the surface ([current] table)
        v = math.hypot(tw.speed - s.current.along[0], s.current.across[0])
    cd = F.normal_drag(v, cb.diameter, fl.density, fl.viscosity, cb.cd_law, cb.cd_normal)
    re = cb.diameter * fl.density * v / fl.viscosity if fl.viscosity > 0 else 0.0
    return {"omega": tw.omega, "cable_wet_weight": cb.wet_weight(fl),
            "body_wet_weight": bd.wet_weight(fl), "body_drag": bd.drag(v, fl),
            "cable_normal_drag": float(cd), "cable_reynolds": re}


def _get(obj, *names, default=math.nan):
    """The first attribute (or key) of obj among names; solvers' results are objects."""
    for n in names:
        if isinstance(obj, dict) and n in obj:
            return obj[n]
        if hasattr(obj, n):
            return getattr(obj, n)
    return default


def steady(scenario, options: dict[str, dict[str, Any]]) -> dict[str, Any]:
    """steady.solver.solve with the [steady] options; the first solution's numbers.  No
    solution is a failed case (``steady_n_solutions = 0``, the solver's message)."""
    from towline.steady.solver import options_from_section, solve

    res = solve(scenario.system, options_from_section(options.get("steady") or {}))
    sols = list(res.solutions)
    out: dict[str, Any] = {"steady_n_solutions": len(sols)}
    if sols:
        s0 = sols[0]
        out.update(steady_body_radius=float(s0.R0), steady_depth=float(s0.depth),
                   steady_top_tension=float(s0.T_vehicle), steady_lag_angle=float(s0.lag))
    else:
        raise CaseFailed(res.message or "no steady solution", out)
    return out


def transient(scenario, options: dict[str, dict[str, Any]]) -> dict[str, Any]:
    """lumped.simulate.Simulation: the vehicle, on a straight course (the cable in its steady
    straight-tow shape), puts the rudder over into the scenario's turn and holds it until the
    cable settles (one leg, until converged; [study.lumped] / [lumped] options).  A straight
    tow runs its straight leg until converged.  Not settling (max_time, blow-up) is a failed
    case with the simulator's message."""
    from towline.lumped.model import options_from_section
    from towline.lumped.simulate import Simulation

    system = scenario.system
    legs, start, root = transient_legs(scenario)
    sim = Simulation(system, legs, options_from_section(options.get("lumped") or {}),
                     start=start, root=root, compare=False)
    res = sim.run(keep_samples=False)
    lr = res.legs[0]
    st = lr.settled or {}
    out = {"transient_body_radius": float(st.get("body_radius", math.nan)),
           "transient_depth": float(st.get("body_depth", math.nan)),
           "transient_top_tension": float(st.get("top_tension", math.nan)),
           "transient_lag_angle": float(st.get("lag_angle", math.nan)),
           "settling_time": float(lr.settle_time)}
    for i, lg in enumerate(res.legs):
        if lg.metrics is not None:
            out.update(lg.metrics.columns(prefix=leg_prefix(i)))
    if res.status.reason == "blowup" or any(lg.open_ended and not lg.converged
                                            for lg in res.legs):
        raise CaseFailed(f"did not settle ({res.status.reason}): {res.status.message}", out)
    return out


def transient_legs(scenario):
    """(legs, start, root) a transient case runs: the scenario's [path] if it has one, else
    the tow's turn entry (or its straight tow), one leg until converged."""
    from towline.lumped.path import Leg, path_from_section

    tow = scenario.system.tow
    if scenario.sections.get("path"):
        psec = dict(scenario.sections["path"])
        root = psec.pop("root", None)
        legs, start = path_from_section(psec, tow)
        return legs, start, root
    return ([Leg(kind="straight", until="converged") if tow.straight else
             Leg(kind="turn", radius=tow.turn_radius, direction=tow.turn, until="converged")],
            "straight", None)


def both(scenario, options: dict[str, dict[str, Any]]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    msgs = []
    for part in (steady, transient):
        try:
            out.update(part(scenario, options))
        except CaseFailed as e:
            out.update(e.outputs)
            msgs.append(f"{part.__name__}: {e}")
    r, rt = out.get("steady_body_radius", math.nan), out.get("transient_body_radius", math.nan)
    d, dt = out.get("steady_depth", math.nan), out.get("transient_depth", math.nan)
    out["radius_difference"] = (rt - r) / r if r else math.nan
    out["depth_difference"] = (dt - d) / d if d else math.nan
    if msgs:
        raise CaseFailed("; ".join(msgs), out)
    return out


KINDS: dict[str, Callable[..., dict[str, Any]]] = {
    "describe": describe, "steady": steady, "transient": transient, "both": both}

# A small case per kind, run once per worker to compile (or load from cache) the jitted kernels:
# the transient one is cut short (a few segments, 2 s of simulated time): compiling is the point.
WARM_UP_PRESET = "fig9-noonan"
WARM_UP_LUMPED = {"segments": 4, "max_time": 2.0, "EA": 1.0e5}


def warm_up(compute: str, options: dict[str, dict[str, Any]] | None = None) -> str:
    """Import the kind's solver and run one small case so numba compiles (or loads its cache)
    once per worker process, not inside the first timed case.  Returns a status line."""
    from towline.scenario import build_system

    sc = build_system({"preset": WARM_UP_PRESET})
    kinds = {"both": ("steady", "transient")}.get(compute, (compute,))
    opts = {"steady": (options or {}).get("steady") or {}, "lumped": WARM_UP_LUMPED}
    for k in kinds:
        try:
            KINDS[k](sc, opts)
        except CaseFailed:
            pass  # the cut-short transient does not settle: it compiled all the same
        except Exception as e:  # noqa: BLE001 - a warm-up that fails must not stop a worker
            return f"warm-up of {k} failed: {type(e).__name__}: {e}"
    return f"warmed up {compute}"


# ---------------------------------------------------------------------------- the task
def _failure_message(e: BaseException) -> str:
    if isinstance(e, (TowlineError, CaseFailed)):
        return str(e)
    tb = traceback.extract_tb(e.__traceback__)
    where = f" (at {tb[-1].filename.rsplit('/', 1)[-1]}:{tb[-1].lineno})" if tb else ""
    return f"{type(e).__name__}: {e}{where}"


def run_case(task: dict[str, Any]) -> dict[str, Any]:
    """Run one case.  task: {'index', 'compute', 'raw' (the case's raw scenario dict),
    'options' ({'steady': {...}, 'lumped': {...}})}.  Returns {'case', 'outputs', 'success',
    'message'}; never raises for a failing case."""
    from towline.scenario import build_system, merge

    out: dict[str, Any] = {}
    try:
        sc = build_system(task["raw"])
        opts = {pkg: merge(task["options"].get(pkg, {}), sc.sections.get(pkg, {}))
                for pkg in ("steady", "lumped")}
        out = KINDS[task["compute"]](sc, opts)
        ok, msg = True, ""
    except CaseFailed as e:
        out, ok, msg = e.outputs, False, _failure_message(e)
    except Exception as e:  # noqa: BLE001 - a failed case is a row, never the end of a study
        ok, msg = False, _failure_message(e)
    return {"case": task["index"], "outputs": out, "success": ok, "message": msg}


def run_batch(tasks: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Several cases in one task (fewer round trips when cases are cheap)."""
    return [run_case(t) for t in tasks]
