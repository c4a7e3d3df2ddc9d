"""Model and solver options of the lumped-mass simulator, the [lumped] section, and the kernel
parameter vector (lumped/packing.py) built from a steady.model.System.

Defaults (and why):

* ``n_segments = 40``.  The lumped model's settled shape differs from the continuum (elastic
  steady solver, Morison added mass, same EA) by O(1/N^2): midpoint lumping of distributed
  loads (tests/test_lumped_steady.py shows the error falling 4x per doubling).  Measured on
  the paper's Fig. 5 case at N = 20 / 40: steady turn body radius 1.8 / 0.64 %, top tension
  1.4 / 0.34 %, depth 0.007 / 0.0015 %, lag 1.3 / 0.34 %; straight tow depth 3.0 / 1.1 %
  (the sharp bend of the straight-towed cable within tens of metres of the body is under-
  resolved by 46 m segments).  40 keeps the turn, which the paper is about, within 1 % and
  the default run (turn entry to convergence and exit, ~12000 s simulated) near 20 s wall;
  the cost grows as N^2 (N nodes and dt ~ 1/N).  Raise N for the straight-tow depth.
* ``EA``: the cable's EA; for the paper's inextensible cable a stiff-but-finite default
  ``E A`` with ``E = 1e11 Pa`` (steel wire rope's effective modulus, about half of steel's
  2e11 Pa, on the full area ``pi d^2 / 4``).  Static stretch is then ``T / EA`` ~ 1e-4 for the
  paper's cases, and the elastic steady solver with the same EA is the like-for-like reference.
* internal damping ratio ``zeta = 0.8`` of the highest axial mode (MoorDyn's convention, Hall &
  Goupee 2015): ``c_int = zeta L0 sqrt(EA m)`` (N s), i.e. ``c_int = 2 zeta EA / omega_max``
  with ``omega_max = 2 sqrt(EA / (m L0^2))``.  Lower axial modes get ``zeta omega / omega_max``.
* ``dt``: RK4's stability limit on the highest axial mode.  A chain of masses ``m L0`` and
  springs ``EA / L0`` has ``omega_max = 2 sqrt(EA / (m L0^2))`` (the lighter body-end node has
  the body's mass added; added mass acts only normal to the segment, so it does not lower the
  axial frequency).  The damped mode's eigenvalue is ``omega (-zeta +- i sqrt(1 - zeta^2))``;
  RK4's stability region reaches ``|z| = 2.785`` on the negative real axis and ``2.83`` on the
  imaginary axis, and at least 2.6 in between, so ``dt = safety * 2.6 / omega_max`` with
  ``safety = 0.8``.  Transverse modes (``2 sqrt(T / (m_eff L0^2))``, T << EA) and drag
  (relaxation rate ``d f_n / d V / m_eff``) are checked too and the smallest limit wins.
* ``tol = 1e-4`` of the cable length: the shape's peak-to-peak change over the last revolution
  (or straight-leg window).  The lumped model's discretization error at the default N is ~1e-3
  of the length, so a residual transient 10x smaller does not blur the comparison with the
  steady solver.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from towline.steady import description as D
from towline.steady import forces as F
from towline.steady.current import Current
from towline.steady.model import System
from towline.errors import InputError
from towline.units import parse

from . import grading as _grading
from . import packing as P
from . import steppers as _steppers
from .metrics import parse_band

DEFAULT_N = 40
E_DEFAULT = 1.0e11  # Pa, effective modulus of steel wire rope for an inextensible cable
DEFAULT_ZETA = 0.8
DEFAULT_SAFETY = 0.8
RK4_RADIUS = 2.6  # |z| RK4 is stable for, in every direction between the imaginary and real axes
DEFAULT_TOL = 1.0e-4
DEFAULT_STRETCH_LIMIT = 0.10
DEFAULT_MAX_TIME = 20000.0  # s
GRADINGS = ("uniform",) + tuple(_grading.SHARES)  # ("uniform", "bend", "mild")
DRAG_POINTS = _grading.DRAG_POINTS  # ("chord", "arc")
STEPPERS = _steppers.KEYS  # the registry's keys (lumped/steppers)
# The implicit stepper (TR-BDF2) is the default: every validation case gives with it what it
# gives with RK4 (`towline validate --full`: the same 187 of 190 checks pass, the same three open
# findings fail); RK4 stays as `--stepper rk4`, the explicit reference.
DEFAULT_STEPPER = "implicit"
DEFAULT_STEP_TOL = 1.0e-5  # implicit stepper: local error per step, fraction of cable length
# the smallest step tolerance: 1e-15 of the length is round-off (the positions' last bits) and
# the stepper's Newton then fails at every step size (a blow-up at t = 0); 1e-13 still runs
MIN_STEP_TOL = 1.0e-12


@dataclass(frozen=True, kw_only=True)
class LumpedOptions:
    """Model and solver options (SI).

    n_segments: N (>= 1).  EA: N (None: the cable's, or E_DEFAULT * A if inextensible).
    damping_ratio: internal axial damping as a ratio of critical on the highest axial mode.
    current: (3,) m/s uniform current (inertial); None = from the system's [current]
      (uniform or a profile, steady/current.py), tow.current (against the vehicle's initial
      course) or still fluid.
    dt: s (None: automatic, see module doc); dt_safety: factor on the stability limit.
    output_interval: s between samples (rounded to a whole number of steps).
    tol: convergence tolerance (fraction of the cable length).
    window: s, straight-leg convergence window (None: max(60 s, cable length / speed)).
    max_time: s of simulated time at most.  stretch_limit: strain taken as a blow-up.
    initial: 'steady' (the steady solver's solution for the first leg's motion), 'hanging'
      (hanging still below the vehicle, moving with it).
    stepper: 'rk4' (default: fixed step at the axial stability limit, the explicit
      reference) or 'implicit' (TR-BDF2 with error control, lumped/implicit.py; the step
      follows the motion, not the axial waves).
    step_tol: the implicit stepper's local error per step, a fraction of the cable length
      (on positions and on step x velocities; 1e-3 .. 1e-7).  With 'implicit', dt (if given)
      is the largest step.
    settle_band: the band of the transient metrics' settling time (lumped/metrics.py):
      '5m' (absolute, length quantities) or '2%' (of the change over the leg).
    grading: 'uniform' (equal segments in each piece between section joints and bodies),
      'bend' (half the nodes follow the bend of the steady straight tow: short segments
      where it bends sharply, lumped/grading.py) or 'mild' (a tenth of them).
    drag_point: 'chord' (a segment's drag, side force and current at the mean of its two
      nodes' velocities and depths) or 'arc' (at its arc midpoint: a cubic through four
      nodes in unstretched arc length, one-sided near joints, in-line bodies and the ends,
      packing.drag_stencil; with 'mild' it meets all three of issue 15's N = 40 targets,
      lumped/grading.py).  Not with a winch (payout or haul-in).
    """

    n_segments: int = DEFAULT_N
    EA: float | None = None
    damping_ratio: float = DEFAULT_ZETA
    current: tuple[float, float, float] | None = None
    dt: float | None = None
    dt_safety: float = DEFAULT_SAFETY
    output_interval: float = 1.0
    tol: float = DEFAULT_TOL
    window: float | None = None
    max_time: float = DEFAULT_MAX_TIME
    stretch_limit: float = DEFAULT_STRETCH_LIMIT
    initial: str = "steady"
    stepper: str = DEFAULT_STEPPER
    step_tol: float = DEFAULT_STEP_TOL
    settle_band: str = "2%"
    grading: str = "uniform"
    drag_point: str = "chord"

    def __post_init__(self):
        n = self.n_segments
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1 or n > 100000:
            raise InputError("lumped.segments", n, "a whole number of segments from 1 to 100000")

        def pos(name, x, strict=True, allow_none=False, maximum=None):
            if x is None and allow_none:
                return
            if isinstance(x, bool) or not isinstance(x, (int, float)) or math.isnan(x) \
                    or math.isinf(x) or x < 0 or (strict and x == 0) \
                    or (maximum is not None and x > maximum):
                what = f"a finite number {'>' if strict else '>='} 0"
                if maximum is not None:
                    what += f" and <= {maximum:g}"
                raise InputError(name, x, what)

        pos("lumped.EA", self.EA, allow_none=True)
        pos("lumped.damping_ratio", self.damping_ratio, strict=False, maximum=1.0)
        pos("lumped.dt", self.dt, allow_none=True)
        pos("lumped.dt_safety", self.dt_safety, maximum=1.0)
        pos("lumped.output_interval", self.output_interval)
        pos("lumped.tol", self.tol, maximum=1.0)
        pos("lumped.window", self.window, allow_none=True)
        pos("lumped.max_time", self.max_time)
        pos("lumped.stretch_limit", self.stretch_limit)
        pos("lumped.step_tol", self.step_tol, maximum=0.1)
        if self.step_tol < MIN_STEP_TOL:
            raise InputError("lumped.step_tol", self.step_tol,
                             f"a fraction of the length from {MIN_STEP_TOL:g} (below: round-off)"
                             " to 0.1")
        parse_band(self.settle_band, "lumped.settle_band")
        if self.dt is not None and self.dt > self.output_interval:
            # RK4 would take no step at all between samples (issue 14 item 9)
            raise InputError("lumped.dt", self.dt, f"a step <= the output interval "
                                                   f"({self.output_interval:g} s)")
        if self.stepper not in STEPPERS:
            raise InputError("lumped.stepper", self.stepper,
                             " or ".join(f"'{k}'" for k in STEPPERS))
        if self.grading not in GRADINGS:
            raise InputError("lumped.grading", self.grading,
                             ", ".join(f"'{k}'" for k in GRADINGS[:-1]) + f" or '{GRADINGS[-1]}'")
        if self.drag_point not in DRAG_POINTS:
            raise InputError("lumped.drag_point", self.drag_point,
                             " or ".join(f"'{k}'" for k in DRAG_POINTS))
        if self.initial not in ("steady", "hanging"):
            raise InputError("lumped.initial", self.initial, "'steady' or 'hanging'")
        if self.current is not None:
            c = self.current
            if len(c) != 3 or not all(isinstance(x, (int, float)) and math.isfinite(x) for x in c):
                raise InputError("lumped.current", c, "three finite numbers (m/s), [x, y, z]")

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["current"] = list(self.current) if self.current is not None else None
        return d


LUMPED_FIELDS = {"segments": "int", "EA": "stiffness", "damping_ratio": "dimensionless",
                 "current": "vector", "dt": "time", "dt_safety": "dimensionless",
                 "output_interval": "time", "tol": "dimensionless", "window": "time",
                 "max_time": "time", "stretch_limit": "dimensionless", "initial": "str",
                 "stepper": "str", "step_tol": "dimensionless",
                 "settle_band": "str", "grading": "str", "drag_point": "str"}


def options_from_section(sec: dict[str, Any], **over) -> LumpedOptions:
    """LumpedOptions from a raw [lumped] section (values may carry units), then keyword
    overrides (None = keep).  Raises InputError."""
    kw: dict[str, Any] = {}
    for key, val in sec.items():
        f = f"lumped.{key}"
        if key not in LUMPED_FIELDS:
            raise InputError(f, val, "a known field of [lumped]: " + ", ".join(LUMPED_FIELDS))
        kind = LUMPED_FIELDS[key]
        if kind == "int":
            if isinstance(val, bool) or not isinstance(val, int):
                raise InputError(f, val, "a whole number")
            kw["n_segments"] = val
        elif kind == "str":
            kw[key] = val
        elif kind == "vector":
            if not isinstance(val, list) or len(val) != 3:
                raise InputError(f, val, "three numbers [x, y, z] (m/s)")
            kw[key] = tuple(parse(x, "speed", f) for x in val)
        else:
            kw[key] = parse(val, kind, f)
    for k, v in over.items():
        if v is not None:
            kw[k] = v
    return LumpedOptions(**kw)


@dataclass(frozen=True)
class Discretization:
    """Everything derived from (System, LumpedOptions) that the kernel needs (SI)."""

    prm: np.ndarray
    n_segments: int
    L0: float
    EA: float
    EA_default: bool
    c_int: float
    m: float
    w: float
    m_a: float
    omega_axial: float
    dt_limits: dict[str, float]
    dt: float
    current: tuple[float, float, float]
    layout: Layout | None = None
    section_EA: tuple[float, ...] = ()  # N, per section from the body up
    profile: Current | None = None  # a current varying with depth (then current: its surface value)
    #: what prm was packed from (lumped/winch.py Line): L0, EA and the section records per
    #: segment (SI), the segments' section index, the point bodies, the packing's scalars
    seg_props: dict | None = None

    def model_options(self) -> dict[str, Any]:
        mo = {"segments": self.n_segments, "EA": self.EA,
              "EA_source": "default E=1e11 Pa * A (cable inextensible)" if self.EA_default
              else "cable", "internal_damping_Ns": self.c_int,
              "added_mass": "morison (normal to segment, per unstretched length)",
              "drag_on": "stretched length", "current": list(self.current),
              "current_profile": self.profile.to_dict() if self.profile is not None else None,
              "omega_axial_max": self.omega_axial}
        if self.prm[P.I_ARC] != 0.0:  # (a default run's metadata stays as it was)
            mo["drag_point"] = "arc midpoint (lumped/packing.py drag_stencil)"
        return mo


def ea_of(system: System, opts: LumpedOptions, cable=None) -> tuple[float, bool]:
    """EA (N) of a section (default: the body-end one) and whether it is the default."""
    cable = system.line_sections()[0] if cable is None else cable
    if opts.EA is not None:
        return float(opts.EA), False
    if cable.EA is not None:
        return float(cable.EA), False
    return E_DEFAULT * cable.area, True


@dataclass(frozen=True)
class Layout:
    """Where the segments are: L0 (N,) unstretched lengths (m), section (N,) the section
    index of each segment, inline_nodes: the node of each in-line body (system.inline order),
    joints: the node at each section joint."""

    L0: np.ndarray
    section: np.ndarray
    inline_nodes: tuple[int, ...]
    joints: tuple[int, ...]

    @property
    def uniform(self) -> bool:
        """One piece of equal segments (today's uniform cable)."""
        return len(self.joints) == 0 and len(self.inline_nodes) == 0 \
            and bool(np.all(self.L0 == self.L0[0]))


def pieces(system: System) -> tuple[np.ndarray, np.ndarray]:
    """The line cut at section joints and in-line bodies: piece end points s (m from the
    body, increasing, from 0 to l) and the section index of each piece."""
    secs = system.line_sections()
    ends = np.cumsum([c.length for c in secs])
    ends[-1] = system.cable.length
    cuts = sorted(set([0.0, float(system.cable.length)] + [float(e) for e in ends[:-1]]
                      + [float(ib.at) for ib in system.inline]))
    pts = np.array(cuts)
    mids = 0.5 * (pts[:-1] + pts[1:])
    sec = np.searchsorted(ends, mids)
    return pts, np.minimum(sec, len(secs) - 1)


def layout(system: System, n: int, density=None) -> Layout:
    """N segments over the pieces (pieces()): each piece gets a whole number of segments (at
    least one), in proportion to its length, equal within the piece; or, with density
    (s_grid (m), rho (1/m): a positive node density on a fine grid from 0 to l, see
    lumped/grading.py), in proportion to the integral of rho over it, the nodes inside a
    piece at equal steps of that integral (equidistribution)."""
    pts, sec = pieces(system)
    lens = np.diff(pts)
    npc = len(lens)
    if n < npc:
        raise InputError("lumped.segments", n,
                         f"at least {npc} (one per piece between section joints and in-line "
                         "bodies)")
    if density is None:
        weight = lens
    else:
        sg, rho = density
        cum = np.concatenate([[0.0], np.cumsum(0.5 * (rho[1:] + rho[:-1]) * np.diff(sg))])
        cum_at = np.interp(pts, sg, cum)
        weight = np.diff(cum_at)
    cnt = np.maximum(1, np.round(n * weight / weight.sum()).astype(int))
    while cnt.sum() > n:
        k = int(np.argmin(np.where(cnt > 1, weight / cnt, np.inf)))
        cnt[k] -= 1
    while cnt.sum() < n:
        cnt[int(np.argmax(weight / cnt))] += 1
    if density is None:
        L0 = np.concatenate([np.full(c, ln / c) for c, ln in zip(cnt, lens)])
    else:
        parts = []
        for k, c in enumerate(cnt):
            # nodes at equal steps of the cumulative density inside piece k, ends exact
            q = np.interp(np.linspace(cum_at[k], cum_at[k + 1], c + 1), cum, sg)
            q[0], q[-1] = pts[k], pts[k + 1]
            parts.append(np.diff(q))
        L0 = np.concatenate(parts)
    seg_sec = np.concatenate([np.full(c, k) for c, k in zip(cnt, sec)])
    first = np.concatenate([[0], np.cumsum(cnt)])  # node at each piece end
    node_at = {float(p): int(f) for p, f in zip(pts, first)}
    inl = tuple(node_at[float(ib.at)] for ib in system.inline)
    secs = system.line_sections()
    ends = np.cumsum([c.length for c in secs])[:-1]
    joints = tuple(node_at[float(e)] for e in ends if float(e) in node_at)
    return Layout(L0=L0, section=seg_sec, inline_nodes=inl, joints=joints)


def discretize(system: System, opts: LumpedOptions, *, max_speed: float | None = None,
               max_tension: float | None = None, density=None) -> Discretization:
    """Kernel parameters (lumped/packing.py) and the automatic time step.

    max_speed (m/s) and max_tension (N) bound the drag and transverse-wave limits on dt
    (defaults: the tow speed and the hanging tension sum |w_B| + sum |w| l, times 3).
    Scalars of the Discretization (L0, EA, m, w, m_a, c_int) are the body-end segment's."""
    fl, bd, tow = system.fluid, system.body, system.tow
    n = int(opts.n_segments)
    secs = system.line_sections()
    eas = [ea_of(system, opts, c) for c in secs]
    if density is None and opts.grading != "uniform":
        density = _grading.straight_tow_density(system, tuple(e[0] for e in eas), opts.grading)
    lay = layout(system, n, density)
    L0s = lay.L0
    ea_default = any(e[1] for e in eas)

    # the physical description's section records (steady/description.py), per segment
    rec = D.sections(system)[lay.section]
    ea = np.array([e[0] for e in eas], dtype=float)[lay.section]
    m, w, m_a = (rec[:, f].copy() for f in (D.S_M, D.S_W, D.S_MA))
    c_int = opts.damping_ratio * L0s * np.sqrt(ea * m)
    omegas = 2.0 * np.sqrt(ea / (m * L0s * L0s))
    omega = float(omegas.max())
    prof = system.current
    if opts.current is not None:
        if prof is not None:
            raise InputError("lumped.current", list(opts.current),
                             "no lumped.current with a [current] section (one current)")
        cur = tuple(float(x) for x in opts.current)
    elif prof is not None:  # inertial x = the initial course, z = its starboard
        cur = (prof.along[0], 0.0, prof.across[0])
        if prof.uniform:
            prof = None  # uniform: the header's current, today's path exactly
    else:
        cur = (-float(tow.current), 0.0, 0.0)  # against the initial course (+x)

    # the point bodies' records of the physical description, at their nodes
    bodies = [(0, D.body(bd, fl))] + [(nd, D.body(ib.body, fl))
                                      for nd, ib in zip(lay.inline_nodes, system.inline)]
    arc = None if opts.drag_point == "chord" else P.drag_stencil(
        L0s, lay.joints + lay.inline_nodes)
    prm = P.pack(rho=fl.density, mu=fl.viscosity, current=cur,
                 stretch_limit=opts.stretch_limit, L0=L0s, EA=ea, c_int=c_int, sections=rec,
                 bodies=bodies, profile_table=prof.table() if prof is not None else None,
                 drag_weights=arc)
    scalars = dict(rho=fl.density, mu=fl.viscosity, current=cur,
                   stretch_limit=opts.stretch_limit,
                   profile_table=prof.table() if prof is not None else None)
    # --- time-step limits (s)
    limits = {"axial": RK4_RADIUS / omega}
    u = max_speed if max_speed is not None else 3.0 * (tow.speed + system.current_speed) + 1e-9
    tmax = max_tension if max_tension is not None else \
        3.0 * (sum(abs(b[1][D.B_W]) for b in bodies)
               + math.fsum(abs(c.wet_weight(fl)) * c.length for c in secs)) + 1e-9
    m_eff = m * L0s + m_a * L0s
    limits["transverse"] = float((RK4_RADIUS / (2.0 * np.sqrt(tmax / L0s / m_eff))).min())
    if fl.density > 0.0 and u > 0.0:
        # d f_n / d V_n ~ 2 f_n / V_n per unit length, relaxation rate over m_eff per length
        rate = 0.0
        for c in secs:
            dfn = 2.0 * F.normal_drag(u, c.diameter, fl.density, fl.viscosity, c.cd_law,
                                      c.cd_normal) / u
            rate = max(rate, dfn / (c.mass(fl) + c.added_mass(fl)))
        if rate > 0.0:
            limits["drag"] = 2.785 / rate
    dt_auto = opts.dt_safety * min(limits.values())
    dt = float(opts.dt) if opts.dt is not None else dt_auto
    return Discretization(prm=prm, n_segments=n, L0=float(L0s[0]), EA=float(ea[0]),
                          EA_default=ea_default, c_int=float(c_int[0]), m=float(m[0]),
                          w=float(w[0]), m_a=float(m_a[0]), omega_axial=omega,
                          dt_limits=limits, dt=dt, current=cur, layout=lay,
                          section_EA=tuple(e[0] for e in eas), profile=prof,
                          seg_props=dict(L0=L0s, EA=ea, sections=rec,
                                         section=lay.section.astype(float), bodies=bodies,
                                         scalars=scalars))


def hanging_tensions(prm: np.ndarray) -> np.ndarray:
    """Segment tensions (N, (N,)) of the line hanging still in static equilibrium, lumped
    exactly: segment j carries every node load below it (half of each segment's wet weight on
    each end node, point bodies' wet weights), clipped at 0 (a buoyant part goes slack)."""
    n = int(prm[P.I_NSEG])
    hw = P.seg_slice(prm, P.G_HW)
    load = hw.copy()
    load[1:] += hw[:-1]
    for k in range(int(prm[P.I_NBODY])):
        o = P.body(n, k)
        load[int(prm[o + P.B_NODE])] += prm[o + P.B_W]
    return np.maximum(np.cumsum(load), 0.0)


def hanging_lengths(prm: np.ndarray) -> np.ndarray:
    """Stretched segment lengths (m, (N,)) of the hanging line: L0 (1 + T / EA)."""
    return P.seg_slice(prm, P.G_L0) * (1.0 + hanging_tensions(prm) / P.seg_slice(prm, P.G_EA))

