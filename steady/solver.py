"""Every steady configuration of a towline behind a vehicle in a steady turn or a straight tow.

    from towline.steady.solver import solve, SolveOptions
    res = solve(system)                    # SteadyResult
    for sol in res.solutions:              # Solution
        sol.R0, sol.depth, sol.T_vehicle, sol.force_on_vehicle
        prof = sol.profile(s)              # Profile at unstretched arc lengths s (m)
        prof.x, prof.y, prof.z             # shape in the vehicle frame (m)

Turn: shooting on the body radius R0 (Choo & Casarella's method), inside the geometric bounds
(40)-(41): a scan of R(l; R0) - R_l on a grid dense near R0 = 0 (log spacing) and over the range
(linear spacing), refined where integrations fail, where the residual changes fast and at local
minima of |residual| (near-tangent double roots), every sign change polished by Brent's method (steady/roots.py).
An integration that meets a singular point (T -> 0, sin(phi) -> 0, R -> 0) marks its R0 as
having no solution; it never stops the search.

A starboard turn is solved as the mirror image of a port turn with the opposite lay
(docs/DERIVATION.md, section 5): theta -> -theta, vehicle-frame z -> -z.  Straight tow needs no shooting.

SI throughout: m, N, rad, s.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from towline.errors import InputError

from . import description as D
from . import equations as E
from . import forces as F
from .model import System
from .roots import brentq, fminbound

ADDED_MASS_FORMS = ("paper", "morison")


# ----------------------------------------------------------------------------- options
MAX_POINTS = 100_000  # profile points: more than any plot or table can use (issue 14)


@dataclass(frozen=True, kw_only=True)
class SolveOptions:
    """How to solve.

    added_mass: 'paper' (Eq. 29) or 'morison' (as a lumped-mass model applies it).
    elastic: None = elastic iff cable.EA is given; True = require cable.EA; False = ignore it.
    points: number of points of the stored profiles (uniform in unstretched s, both ends in).
    rtol: relative tolerance of the final integrations; scan_rtol: of the scan.
    n_log, n_lin: scan points spaced logarithmically near R0 = 0 and linearly over the range.
    """

    added_mass: str = "paper"
    elastic: bool | None = None
    points: int = 101
    rtol: float = 1e-10
    scan_rtol: float = 1e-7
    n_log: int = 48
    n_lin: int = 48
    max_steps: int = 200_000

    def __post_init__(self):
        if self.added_mass not in ADDED_MASS_FORMS:
            raise InputError("steady.added_mass", self.added_mass, "'paper' or 'morison'")
        if self.elastic not in (None, True, False):
            raise InputError("steady.elastic", self.elastic, "true or false")
        if isinstance(self.points, bool) or not isinstance(self.points, int) or \
                not 2 <= self.points <= MAX_POINTS:
            raise InputError("steady.points", self.points, f"an integer from 2 to {MAX_POINTS}")
        for name in ("rtol", "scan_rtol"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and 1e-14 <= v <= 1e-3):
                raise InputError(f"steady.{name}", v, "a number from 1e-14 to 1e-3")
        for name in ("n_log", "n_lin"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 4 or v > 100_000:
                raise InputError(f"steady.{name}", v, "an integer from 4 to 100000")


STEADY_FIELDS = {"added_mass": str, "elastic": bool, "points": int, "rtol": float,
                 "scan_rtol": float, "n_log": int, "n_lin": int}


def options_from_section(sec: dict[str, Any] | None, **override) -> SolveOptions:
    """SolveOptions from a scenario's raw [steady] table (checked field by field)."""
    kw: dict[str, Any] = {}
    for k, v in (sec or {}).items():
        if k not in STEADY_FIELDS:
            raise InputError(f"steady.{k}", v, "a known field of [steady]: " +
                             ", ".join(STEADY_FIELDS))
        t = STEADY_FIELDS[k]
        if t is float and isinstance(v, int) and not isinstance(v, bool):
            v = float(v)
        if t is int and isinstance(v, float) and v.is_integer():
            v = int(v)
        if not isinstance(v, t) or (t is not bool and isinstance(v, bool)):
            raise InputError(f"steady.{k}", v, f"a {t.__name__}")
        kw[k] = v
    kw.update({k: v for k, v in override.items() if v is not None})
    return SolveOptions(**kw)


# ----------------------------------------------------------------------------- setup
@dataclass(frozen=True)
class _Setup:
    p: np.ndarray  # equation parameters (port turn, lay flipped for starboard)
    bp: np.ndarray  # body parameters
    length: float  # l (m), unstretched
    r_vehicle: float  # R_l (m); inf for straight tow
    omega: float  # signed Omega (rad/s), > 0 port
    mirror: bool  # starboard turn: mirror of the port solution
    straight: bool
    atol: np.ndarray  # absolute scales of the six variables (N, rad, rad, m, rad, m)
    elastic: bool
    line: Any = None  # sections and in-line bodies: (ps, cuts, jb), equations.integrate_line


def setup(system: System, options: SolveOptions) -> _Setup:
    fl, cb, bd, tw = system.fluid, system.cable, system.body, system.tow
    secs = system.line_sections()
    if options.elastic is True:
        for k, c in enumerate(secs):
            if c.EA is None:
                name = "cable.EA" if not system.sections else f"cable.sections[{k}].EA"
                raise InputError(name, None, "an axial stiffness EA > 0 (N) for an elastic "
                                 "solve")
    elastic = all(c.EA is not None for c in secs) and options.elastic is not False
    straight = tw.straight
    if not straight and tw.current != 0.0:
        raise InputError("tow.current", tw.current,
                         "0 for the steady solver in a turn (a current during a turn has no "
                         "steady state; towline simulate runs it in the time domain)")
    cur = system.current
    if not straight and cur is not None and (not cur.uniform or cur.along[0] != 0.0
                                             or cur.across[0] != 0.0):
        raise InputError("current", cur.to_dict(),
                         "no current for the steady solver in a turn (a current during a turn "
                         "has no steady state; towline simulate runs it in the time domain)")
    mirror = (not straight) and tw.turn == "starboard"
    om = abs(tw.omega)
    u = tw.relative_speed if straight else 0.0
    flow = None  # MODE_FLOW: the current's table (equations module doc)
    if straight and cur is not None:
        if cur.uniform and cur.along_course:
            u = tw.speed - cur.along[0]  # today's uniform current along the course, exactly
        else:
            u, flow = tw.speed, cur.table()
    mode = E.MODE_TURN if not straight else (E.MODE_STRAIGHT if flow is None else E.MODE_FLOW)

    def params(c):
        sec = D.section(c, fl)  # the physical description's record (steady/description.py)
        sec[D.S_LAY] *= -1.0 if mirror else 1.0
        return E.pack_section(sec, rho=fl.density, mu=fl.viscosity, omega=om,
                              inv_ea=(1.0 / c.EA) if elastic else 0.0,
                              added=E.ADDED_MORISON if options.added_mass == "morison"
                              else E.ADDED_PAPER, mode=mode, u=u, flow=flow)

    p = params(secs[0])
    bp = body_params(bd, fl)
    l_ = cb.length
    r_l = tw.turn_radius
    line = None if system.uniform else _line(system, params)
    # absolute tolerances: tension on the scale of the weights and drags, angles in rad,
    # lengths on the scale of the cable
    if line is None:
        t_scale = max(abs(bp[E.B_WB]) + abs(p[E.P_W]) * l_, 1e-12)
    else:
        t_scale = max(abs(bp[E.B_WB]) + sum(abs(c.wet_weight(fl)) * c.length for c in secs)
                      + sum(abs(ib.body.wet_weight(fl)) for ib in system.inline), 1e-12)
    atol = np.array([t_scale, 1.0, 1.0, l_, 1.0, l_])  # scales; atol = rtol * scale
    return _Setup(p=p, bp=bp, length=l_, r_vehicle=r_l, omega=tw.omega, mirror=mirror,
                  straight=straight, atol=atol, elastic=elastic, line=line)


def body_params(bd, fl) -> np.ndarray:
    """A point body's vector for the equations (equations.B_*, SI): its record of the physical
    description (steady/description.py)."""
    return D.body(bd, fl)


def _line(system: System, params) -> tuple:
    """(ps, cuts, jb) of equations.integrate_line: the line cut at section joints and in-line
    bodies, each piece with its section's parameters, a body record at each piece's top."""
    secs = system.line_sections()
    ends = np.cumsum([c.length for c in secs])
    ends[-1] = system.cable.length
    at = {float(ib.at): ib.body for ib in system.inline}
    cuts = np.array(sorted(set([float(e) for e in ends] + list(at))))
    mids = 0.5 * (np.concatenate([[0.0], cuts[:-1]]) + cuts)
    sec = np.minimum(np.searchsorted(ends, mids), len(secs) - 1)
    ps = np.array([params(secs[k]) for k in sec])
    jb = np.zeros((len(cuts), E.N_B + 1))
    for i, c in enumerate(cuts[:-1]):
        if float(c) in at:
            jb[i, :E.N_B] = body_params(at[float(c)], system.fluid)
            jb[i, E.JB_HAS] = 1.0
    return ps, cuts, jb


def r0_bounds(st: _Setup) -> tuple[float, float]:
    """The bounds (40)-(41) on R0 (m): 0 < R0 <= R_l + l if l >= R_l, else R_l - l <= R0 <=
    R_l + l.  For an elastic cable l is the stretched length, bounded above by l (1 + T*/EA)
    with T* a generous bound on the tension."""
    l_ = st.length
    if st.p[E.P_INV_EA] > 0.0:
        om = st.p[E.P_OMEGA]
        rmax = st.r_vehicle + l_
        v = om * rmax
        bodies = [st.bp] if st.line is None else \
            [st.bp] + [r for r in st.line[2] if r[E.JB_HAS] == 1.0]
        rows = [st.p] if st.line is None else list(st.line[0])
        t_star = sum(math.hypot(abs(b[E.B_WB]), b[E.B_MB] * om * om * rmax)
                     + F.body_drag(v, st.p[E.P_RHO], st.p[E.P_MU], int(b[E.B_LAW]), b[E.B_CDA],
                                   b[E.B_DREF]) for b in bodies)
        t_star += l_ * max(abs(p[E.P_W]) + p[E.P_M] * om * om * rmax
                           + F.normal_drag(v, p[E.P_D], p[E.P_RHO], p[E.P_MU], int(p[E.P_CDLAW]),
                                           p[E.P_CD])
                           + abs(F.tangential_drag(v, v, p[E.P_D], p[E.P_RHO], p[E.P_MU],
                                                   int(p[E.P_CTLAW]), p[E.P_CT])) for p in rows)
        inv_ea = max(p[E.P_INV_EA] for p in rows)
        l_ = l_ * (1.0 + min(t_star * inv_ea, 1.0))
    hi = st.r_vehicle + l_
    lo = 0.0 if l_ >= st.r_vehicle else st.r_vehicle - l_
    return lo, hi


# ----------------------------------------------------------------------------- results
@dataclass
class Profile:
    """A solution evaluated at unstretched arc lengths s (m, from the body).

    T (N); phi, psi (rad, the paper's angles); R (m), theta (rad; sign of the actual turn:
    > 0 port, < 0 starboard), Y (m, above the body) in the paper's rotating cylindrical frame
    (nan in straight tow); x, y, z (m): the shape in the vehicle frame, x forward, y up,
    z starboard, origin at the attachment point."""

    s: np.ndarray
    T: np.ndarray
    phi: np.ndarray
    psi: np.ndarray
    R: np.ndarray
    theta: np.ndarray
    Y: np.ndarray
    x: np.ndarray
    y: np.ndarray
    z: np.ndarray

    def to_dict(self) -> dict[str, list[float]]:
        return {k: _jl(getattr(self, k)) for k in
                ("s", "T", "phi", "psi", "R", "theta", "Y", "x", "y", "z")}


@dataclass
class Solution:
    """One steady configuration (SI).  Every field: docs/reference.md, "JSON output"."""

    R0: float  # body radius (m); nan in straight tow
    depth: float  # body below the vehicle, Y(l) (m)
    T_body: float  # tension at the body end T(0) (N)
    T_vehicle: float  # tension at the vehicle T(l) (N)
    force_on_vehicle: dict[str, float]  # inward (to the turn centre), aft, down, starboard (N)
    phi_vehicle: float  # rad
    psi_vehicle: float  # rad
    depression_vehicle: float  # angle of the cable below the horizontal at the vehicle (rad)
    lag: float  # theta(l) (rad): the body lags the vehicle by this angle (> 0)
    body_offset: dict[str, float]  # the body in the vehicle frame: x, y, z (m)
    lateral_offset: float  # straight tow: body's lateral offset to starboard (m); 0 in a turn
    residual: float  # R(l; R0) - R_l (m) at the polished R0
    nfev: int  # right-hand-side evaluations for this solution (polish + profile)
    tangent: bool  # a near-tangent (double) root
    profile_grid: Profile
    _setup: Any = field(repr=False, default=None)
    _y0: Any = field(repr=False, default=None)
    _y_end: Any = field(repr=False, default=None)
    _rtol: float = field(repr=False, default=1e-10)

    def profile(self, s: Any) -> Profile:
        """The solution at unstretched arc lengths s (m, 0 <= s <= l, any order): re-integrated
        through exactly those points (same tolerance as the solve)."""
        s = np.atleast_1d(np.asarray(s, dtype=float))
        l_ = self._setup.length
        if s.ndim != 1 or not np.all(np.isfinite(s)) or s.min() < 0.0 or s.max() > l_ * (1 + 1e-12):
            raise InputError("s", s.tolist() if s.size < 8 else f"array of {s.size}",
                             f"finite arc lengths from 0 to l = {l_:g} m")
        order = np.argsort(s, kind="stable")
        ys = _integrate_grid(self._setup, self._y0, np.minimum(s[order], l_), self._rtol)
        out = np.empty_like(ys)
        out[order] = ys
        return _make_profile(self._setup, s, out, self._y_end)

    def shape_in_vehicle_frame(self, s: Any = None) -> np.ndarray:
        """(n, 3) array of x (forward), y (up), z (starboard) in m, origin at the vehicle, at s
        (default: the stored profile grid, body first)."""
        pr = self.profile_grid if s is None else self.profile(s)
        return np.column_stack([pr.x, pr.y, pr.z])

    def to_dict(self, with_profile: bool = True) -> dict[str, Any]:
        d = {"R0": _jf(self.R0), "depth": _jf(self.depth), "T_body": _jf(self.T_body),
             "T_vehicle": _jf(self.T_vehicle),
             "force_on_vehicle": {k: _jf(v) for k, v in self.force_on_vehicle.items()},
             "phi_vehicle": _jf(self.phi_vehicle), "psi_vehicle": _jf(self.psi_vehicle),
             "depression_vehicle": _jf(self.depression_vehicle), "lag": _jf(self.lag),
             "body_offset": {k: _jf(v) for k, v in self.body_offset.items()},
             "lateral_offset": _jf(self.lateral_offset),
             "residual": _jf(self.residual), "nfev": int(self.nfev), "tangent": self.tangent}
        if with_profile:
            d["profile"] = self.profile_grid.to_dict()
        return d


def shape_in_vehicle_frame(solution: Solution, s: Any = None) -> np.ndarray:
    """(n, 3): x forward, y up, z starboard (m), origin at the vehicle; see Solution."""
    return solution.shape_in_vehicle_frame(s)


@dataclass
class Scan:
    """The shooting scan: R0 (m), residual R(l; R0) - R_l (m, nan where the integration met a
    singular point), status code (steady.equations.STATUS_TEXT), s_stop (m) where it stopped."""

    R0: np.ndarray
    residual: np.ndarray
    status: np.ndarray
    s_stop: np.ndarray

    def failed_intervals(self) -> list[tuple[float, float, str]]:
        """Maximal runs of failed scan points: (R0 first, R0 last, reason of the first)."""
        out = []
        i, n = 0, len(self.R0)
        while i < n:
            if self.status[i] != E.OK:
                j = i
                while j + 1 < n and self.status[j + 1] != E.OK:
                    j += 1
                out.append((float(self.R0[i]), float(self.R0[j]),
                            E.STATUS_TEXT[int(self.status[i])]))
                i = j + 1
            else:
                i += 1
        return out

    def to_dict(self) -> dict[str, Any]:
        return {"R0": _jl(self.R0), "residual": _jl(self.residual),
                "status": [E.STATUS_TEXT[int(c)] for c in self.status],
                "s_stop": _jl(self.s_stop)}


@dataclass
class SteadyResult:
    """All steady solutions of a system (failures are values: solutions may be empty).

    mode: 'turn' or 'straight'; omega: signed Omega (rad/s, > 0 port); r0_bounds (m);
    message: a sentence for humans; scan: the shooting scan (None in straight tow);
    integrations / nfev: cost; seconds: wall time of the solve."""

    system: System
    options: SolveOptions
    mode: str
    omega: float
    solutions: list[Solution]
    r0_bounds: tuple[float, float] | None
    scan: Scan | None
    message: str
    integrations: int
    nfev: int
    seconds: float

    @property
    def ok(self) -> bool:
        return bool(self.solutions)

    def to_dict(self, with_profile: bool = True, with_scan: bool = True) -> dict[str, Any]:
        d = {"mode": self.mode, "omega": self.omega, "ok": self.ok, "message": self.message,
             "n_solutions": len(self.solutions),
             "r0_bounds": list(self.r0_bounds) if self.r0_bounds else None,
             "options": {"added_mass": self.options.added_mass,
                         "elastic": self.system.cable.EA is not None
                         and self.options.elastic is not False,
                         "points": self.options.points, "rtol": self.options.rtol},
             "integrations": self.integrations, "nfev": self.nfev,
             "seconds": self.seconds, "system": self.system.to_dict(),
             "solutions": [s.to_dict(with_profile) for s in self.solutions]}
        if with_scan and self.scan is not None:
            d["scan"] = self.scan.to_dict()
            d["scan"]["failed_intervals"] = [list(t) for t in self.scan.failed_intervals()]
        return d


def _jf(x: float) -> Any:
    x = float(x)
    if math.isfinite(x):
        return x
    return None if math.isnan(x) else ("inf" if x > 0 else "-inf")


def _jl(a: np.ndarray) -> list[Any]:
    return [_jf(v) for v in np.asarray(a, dtype=float)]


# ----------------------------------------------------------------------------- integration
def _integrate_grid(st: _Setup, y0: np.ndarray, s: np.ndarray, rtol: float) -> np.ndarray:
    out, nd, status, nfev, s_stop = E.integrate_line(y0, st.p, s, rtol, st.atol * rtol,
                                                     1_000_000, st.line)
    if status != E.OK:  # a polished solution reached l before; it should again
        raise RuntimeError(f"integration failed at s = {s_stop:g} m: {E.STATUS_TEXT[status]}")
    return out


def _make_profile(st: _Setup, s: np.ndarray, ys: np.ndarray, y_end: np.ndarray) -> Profile:
    """Profile (actual turn direction) from port-frame states ys at s; y_end = state at l."""
    T, phi, psi, a, b, Y = (ys[:, i].copy() for i in range(6))
    if st.straight:
        x = b - y_end[4]
        z = a - y_end[3]
        y = Y - y_end[5]
        R = np.full_like(T, np.nan)
        theta = np.full_like(T, np.nan)
    else:
        R, theta = a, b
        dth = theta - y_end[4]
        x = R * np.sin(dth)
        z = R * np.cos(dth) - y_end[3]
        y = Y - y_end[5]
        if st.mirror:
            theta = -theta
            z = -z
    return Profile(s=np.asarray(s, float), T=T, phi=phi, psi=psi, R=R, theta=theta, Y=Y,
                   x=x, y=y, z=z)


def _solution(st: _Setup, r0: float, options: SolveOptions, tangent: bool) -> Solution:
    y0 = E.body_end(r0, st.bp, st.p)
    l_ = st.length
    grid = np.linspace(0.0, l_, options.points)
    out, nd, status, nfev, s_stop = E.integrate_line(y0, st.p, grid, options.rtol,
                                                     st.atol * options.rtol,
                                                     options.max_steps, st.line)
    if status != E.OK:
        return None
    y_end = out[-1].copy()
    prof = _make_profile(st, grid, out, y_end)
    T_l, phi_l, psi_l = float(y_end[0]), float(y_end[1]), float(y_end[2])
    # tau at the vehicle (5a): along e_theta cos(phi), J sin(psi) sin(phi), e_R cos(psi) sin(phi);
    # the cable pulls the vehicle along -tau
    f_in = T_l * math.cos(psi_l) * math.sin(phi_l)
    f_aft = T_l * math.cos(phi_l)
    f_down = T_l * math.sin(psi_l) * math.sin(phi_l)
    if st.straight:
        # +z (the port-frame e_R) is starboard: the pull -tau has starboard part -f_in
        force = {"inward": math.nan, "aft": f_aft, "down": f_down, "starboard": -f_in}
        resid = 0.0
        r0_out = math.nan
        lag = 0.0
        lateral = float(prof.z[0])
    else:
        force = {"inward": f_in, "aft": f_aft, "down": f_down,
                 "starboard": -f_in if st.mirror is False else f_in}
        resid = float(y_end[3] - st.r_vehicle)
        r0_out = r0
        lag = float(y_end[4])
        lateral = 0.0
    return Solution(R0=r0_out, depth=float(y_end[5]), T_body=float(y0[0]), T_vehicle=float(T_l),
                    force_on_vehicle=force, phi_vehicle=float(phi_l), psi_vehicle=float(psi_l),
                    depression_vehicle=float(math.asin(max(-1.0, min(1.0, math.sin(psi_l)
                                                                     * math.sin(phi_l))))),
                    lag=lag, body_offset={"x": float(prof.x[0]), "y": float(prof.y[0]),
                                          "z": float(prof.z[0])},
                    lateral_offset=lateral, residual=resid, nfev=int(nfev), tangent=tangent,
                    profile_grid=prof, _setup=st, _y0=y0, _y_end=y_end, _rtol=options.rtol)


# ----------------------------------------------------------------------------- shooting
def _residual_fn(st: _Setup, rtol: float, max_steps: int, counter: list[int]):
    so = np.array([st.length])

    def f(r0: float) -> float:
        y0 = E.body_end(r0, st.bp, st.p)
        out, nd, status, nfev, _ = E.integrate_line(y0, st.p, so, rtol, st.atol * rtol,
                                                    max_steps, st.line)
        counter[0] += nfev
        counter[1] += 1
        return out[0, 3] - st.r_vehicle if status == E.OK else math.nan
    return f


def _scan_grid(lo: float, hi: float, n_log: int, n_lin: int) -> np.ndarray:
    """Scan points in [lo, hi] (lo = 0 excluded): log-spaced towards the low end, linear over
    the range."""
    lo_pos = lo if lo > 0.0 else hi * 1e-7
    g = np.concatenate([np.geomspace(lo_pos, hi, n_log),
                        np.linspace(lo if lo > 0.0 else hi / n_lin, hi, n_lin)])
    if lo == 0.0:
        g = np.concatenate([g, lo_pos * np.geomspace(1e-3, 1.0, 4)])
    # sorted, each value once: what np.unique gives, without importing numpy.ma (~20 ms of
    # a warm `towline steady`, which np.unique imports to rule out a masked array)
    g = np.sort(g)
    return g[np.concatenate([[True], g[1:] != g[:-1]])]


def _find_roots(st: _Setup, options: SolveOptions, counter: list[int]):
    """All roots of R(l; R0) - R_l in the bounds: (roots [(R0, tangent)], Scan)."""
    lo, hi = r0_bounds(st)
    r0s = _scan_grid(lo, hi, options.n_log, options.n_lin)
    atol_scan = st.atol * options.scan_rtol

    def evaluate(xs):
        r, stat, sstop, nf = E.scan_residuals(np.asarray(xs, float), st.bp, st.p, st.length,
                                              options.scan_rtol, atol_scan, options.max_steps,
                                              st.line)
        counter[0] += nf
        counter[1] += len(xs)
        return r - st.r_vehicle, stat, sstop

    res, stat, sstop = evaluate(r0s)
    scale = max(st.r_vehicle, st.length)
    # refinement passes: failure edges, fast change (non-monotone secants) -> insert midpoints
    for _pass in range(4):
        new = []
        ok = stat == E.OK
        for i in range(len(r0s) - 1):
            a, b = r0s[i], r0s[i + 1]
            if b - a < 1e-9 * scale:
                continue
            if ok[i] != ok[i + 1]:
                new.append(0.5 * (a + b))  # narrow the edge of a failed region
            elif ok[i] and ok[i + 1] and 0 < i < len(r0s) - 2 and ok[i - 1] and ok[i + 2]:
                s0 = (res[i] - res[i - 1]) / (r0s[i] - r0s[i - 1])
                s1 = (res[i + 1] - res[i]) / (b - a)
                s2 = (res[i + 2] - res[i + 1]) / (r0s[i + 2] - b)
                big = max(abs(s0), abs(s2), 1e-300)
                if (abs(s1) > 4.0 * big) or (s0 * s1 < 0 and abs(res[i]) < 10 * abs(res[i] - res[i-1])) \
                        or (s1 * s2 < 0 and abs(res[i + 1]) < 10 * abs(res[i + 2] - res[i + 1])):
                    new.append(0.5 * (a + b))
        if not new:
            break
        r_n, s_n, ss_n = evaluate(new)
        r0s = np.concatenate([r0s, new])
        res = np.concatenate([res, r_n])
        stat = np.concatenate([stat, s_n])
        sstop = np.concatenate([sstop, ss_n])
        idx = np.argsort(r0s)
        r0s, res, stat, sstop = r0s[idx], res[idx], stat[idx], sstop[idx]

    f = _residual_fn(st, options.rtol, options.max_steps, counter)
    xtol = 1e-13 * scale
    roots: list[tuple[float, bool]] = []
    ok = stat == E.OK
    n = len(r0s)

    def polish(a, b, fa, fb):
        if fa == 0.0:
            return a
        if fb == 0.0:
            return b
        # re-evaluate at the final tolerance: the scan's sign is at scan_rtol
        fa2, fb2 = f(a), f(b)
        if not (np.isfinite(fa2) and np.isfinite(fb2)) or fa2 * fb2 > 0:
            return None
        try:
            return brentq(f, a, b, xtol=xtol, rtol=1e-14, maxiter=200)
        except ValueError:
            return None

    for i in range(n - 1):
        if ok[i] and ok[i + 1] and res[i] * res[i + 1] <= 0 and not (res[i] == 0 and i > 0
                                                                      and res[i - 1] == 0):
            r = polish(r0s[i], r0s[i + 1], res[i], res[i + 1])
            if r is not None:
                roots.append((r, False))
    # local minima of |residual| without a sign change: possible pair of close roots or a
    # tangent double root
    for i in range(1, n - 1):
        if not (ok[i - 1] and ok[i] and ok[i + 1]):
            continue
        if res[i - 1] * res[i] <= 0 or res[i] * res[i + 1] <= 0:
            continue
        if abs(res[i]) < abs(res[i - 1]) and abs(res[i]) < abs(res[i + 1]):
            sgn = 1.0 if res[i] > 0 else -1.0

            def g(x):
                v = f(x)
                return sgn * v if np.isfinite(v) else abs(res[i]) * 10
            xm, gm = fminbound(g, r0s[i - 1], r0s[i + 1], xatol=1e-10 * scale)
            if gm < 0:  # two roots in (r0s[i-1], xm) and (xm, r0s[i+1])
                for a, b in ((r0s[i - 1], xm), (xm, r0s[i + 1])):
                    r = polish(a, b, f(a), f(b))
                    if r is not None:
                        roots.append((r, False))
            elif gm < 1e-8 * scale:
                roots.append((xm, True))
    roots.sort()
    # merge duplicates (a root at a scan point is seen by two intervals)
    merged: list[tuple[float, bool]] = []
    for r, t in roots:
        if merged and abs(r - merged[-1][0]) < 1e-9 * scale:
            continue
        merged.append((r, t))
    return merged, Scan(R0=r0s, residual=res, status=stat, s_stop=sstop), (lo, hi)


# ----------------------------------------------------------------------------- depth shooting
def at_body_depth(st: _Setup, depth: float) -> _Setup:
    """The setup with the body's depth D (m) below the tow point in every parameter vector
    (MODE_FLOW: the current at a point is taken at the depth D - Y)."""
    p = st.p.copy()
    p[E.P_DB] = depth
    line = st.line
    if line is not None:
        ps = line[0].copy()
        ps[:, E.P_DB] = depth
        line = (ps, line[1], line[2])
    return replace(st, p=p, line=line)


def _shoot_depth(st: _Setup, options: SolveOptions, counter: list[int],
                 max_iter: int = 60) -> tuple[_Setup | None, str]:
    """MODE_FLOW: the body depth D with Y(l; D) = D (the vehicle at the surface), by secant
    iteration from D = 0 on g(D) = Y(l; D) - D (a fixed-point step first), to 1e-12 of the
    length (accepted at 1e-8: the integrations' own noise); (setup at D, a note for the
    message), or (None, why) if an integration fails or D does not converge."""
    so = np.array([st.length])
    tol = 1e-12 * st.length

    def g(depth):
        s2 = at_body_depth(st, depth)
        y0 = E.body_end(0.0, s2.bp, s2.p)
        out, nd, status, nfev, _ = E.integrate_line(y0, s2.p, so, options.rtol,
                                                    st.atol * options.rtol, options.max_steps,
                                                    s2.line)
        counter[0] += nfev
        counter[1] += 1
        return out[0, 5] - depth if status == E.OK else math.nan

    failed = ": the integration met a singular point (no solution)"
    d0, g0 = 0.0, g(0.0)
    if not math.isfinite(g0):
        return None, failed
    d1, g1 = d0 + g0, math.inf
    for it in range(max_iter):
        g1 = g(d1)
        if not math.isfinite(g1):
            return None, failed
        if abs(g1) <= tol or g1 == g0:
            break
        d0, g0, d1 = d1, g1, d1 - g1 * (d1 - d0) / (g1 - g0)
    if not abs(g1) <= 1e-8 * st.length:
        return None, (f": the body depth in the current profile did not converge (Y(l) - D = "
                      f"{g1:.3g} m after {max_iter} secant steps; no solution)")
    return at_body_depth(st, d1), f" (current profile: body depth shot to {abs(g1):.1e} m)"


# ----------------------------------------------------------------------------- entry point
def solve(system: System, options: SolveOptions | None = None) -> SteadyResult:
    """Every steady solution of the system (turn: all roots of the shooting residual in the
    bounds (40)-(41); straight tow: the one solution).  Failures are values: a result with no
    solutions carries the scan and a message.  Raises InputError only for bad options."""
    options = options or SolveOptions()
    t0 = time.perf_counter()
    st = setup(system, options)
    counter = [0, 0]
    if st.straight:
        why = ": the integration met a singular point (no solution)"
        note, ok = "", True
        if st.p[E.P_MODE] == E.MODE_FLOW:
            st_d, note = _shoot_depth(st, options, counter)
            if st_d is None:
                ok, why, note = False, note, ""
            else:
                st = st_d
        sol = _solution(st, 0.0, options, False) if ok else None
        counter[0] += sol.nfev if sol else 0
        counter[1] += 1
        sols = [sol] if sol is not None else []
        msg = "straight tow: one solution" + note if sols else "straight tow" + why
        return SteadyResult(system=system, options=options, mode="straight", omega=0.0,
                            solutions=sols, r0_bounds=None, scan=None, message=msg,
                            integrations=counter[1], nfev=counter[0],
                            seconds=time.perf_counter() - t0)
    roots, scan, bounds = _find_roots(st, options, counter)
    sols = []
    for r0, tangent in roots:
        sol = _solution(st, r0, options, tangent)
        if sol is not None:
            counter[0] += sol.nfev
            counter[1] += 1
            sols.append(sol)
    lo, hi = bounds
    lost = len(roots) - len(sols)
    if sols:
        msg = (f"{len(sols)} steady solution{'s' if len(sols) > 1 else ''} for R0 in "
               f"({lo:g}, {hi:g}] m")
        if lost:
            msg += f" ({lost} more root{'s' if lost > 1 else ''} whose final integration failed)"
    else:
        good = np.isfinite(scan.residual)
        if good.any():
            rr = scan.residual[good]
            msg = (f"no steady solution for R0 in ({lo:g}, {hi:g}] m: the residual "
                   f"R(l) - R_l stays between {rr.min():.4g} and {rr.max():.4g} m where the "
                   f"integration reaches the vehicle")
        else:
            msg = (f"no steady solution for R0 in ({lo:g}, {hi:g}] m: every integration met a "
                   f"singular point ({E.STATUS_TEXT[int(scan.status[0])]})")
    return SteadyResult(system=system, options=options, mode="turn", omega=st.omega,
                        solutions=sols, r0_bounds=bounds, scan=scan, message=msg,
                        integrations=counter[1], nfev=counter[0],
                        seconds=time.perf_counter() - t0)
