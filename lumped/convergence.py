"""Convergence and settling of a leg: measured against the lumped model's own discrete steady
state for the leg's final motion (lumped/equilibrium.py), and what a leg is when it has none
(SI; measures dimensionless).

Reference.  For a leg of constant speed U and curvature kappa once its ramps are done, the
steady solver (steady/solver.py, elastic with the lumped EA, Morison added mass) gives every
continuum solution (several in aerial cases); Newton (lumped.equilibrium) turns each into the
discrete steady state of the same N-segment model the time stepper integrates ("roots", sorted
by body radius; with several, each gets its linear stability verdict).  There is no
like-with-like reference when the steady solver cannot represent the leg's flow: a current
during a turn, uniform or a profile (the flow relative to the turning cable changes with
heading: no steady state at all), or a current with a vertical component.  A straight leg in
a current across its course or varying with depth is compared with the steady straight tow in
that current rotated to the leg's course (steady/equations.py MODE_FLOW).  Without a
reference the leg's reference says why ("no steady reference: ...").

Distance of a sample to root k (dimensionless): the largest of

    max_i |X_i - X_i^k| / l,   max_j |T_j - T_j^k| / max_j T_j^k,   |T_0 - T_0^k| / T_0^k,
    |R_B - R_B^k| / R_B^k (turns),   |d_B - d_B^k| / max(d_B^k, 1e-3 l)

(X the node positions in the vehicle frame, T the segment tensions, T_0 the body end's, R_B
the body radius about the turn centre, d_B the body depth).  The measure with a reference is
min over k of the largest distance to root k over the last window (one revolution in a turn,
lumped/legs.py ``Itinerary.window`` on a straight leg); the root settled on is that k.  A leg run
until converged ends when the measure is below tol: every sample of the last window, hence
the reported settled values, are within tol (relative) of the discrete steady state.  Over a
whole window, not at one sample: a standing oscillation passes through the steady state at
every node at once.

Without a reference the measure is the window's peak-to-peak as before: max over its samples
of max_i |X_i(t') - X_i(t)| / l and the peak-to-peak of R_B and d_B / l.

No steady state to converge to.  At every block end the window's mean and peak-to-peak
amplitude of (R_B, d_B, top tension) are recorded.  Once the leg's constant motion has lasted
PERIODIC_WINDOWS windows and the measure is above tol:
  'periodic' (a leg without a steady reference only): the last window's mean and amplitude
    equal those one and two windows earlier within PERIODIC_MATCH of the amplitude: the motion
    repeats with the window (the revolution: a current during a turn).  Relative to the
    amplitude, not to tol: a slowly decaying transient changes them by less than tol per
    window, but by a fixed fraction of its amplitude;
  'undamped': the amplitude has not decayed over the last UNDAMPED_WINDOWS windows (the
    smallest of the last window's amplitudes over them is at least UNDAMPED_RATIO of the
    earliest) and the shape still moves by tol or more over the window: swinging that does
    not die out (vacuum, a fluid-free whirl) would never meet any tolerance.  (A still shape
    whose top tension ripples by more than tol of itself, the implicit stepper's on a stiff
    wire, is not swinging.)  And the motion swings about a mean: over those windows the
    window means of every such quantity spread by at most UNDAMPED_MEAN of its smallest
    amplitude.  An undamped oscillation about a fixed state has a fixed mean, the window's
    peak-to-peak being its swing (a swing of period up to the window; the vacuum whirl: the
    means spread by ~1 % of the amplitude); a shape drifting one way (a slow approach, or a
    mode slower than the window, which the peak-to-peak of one window cannot tell from a
    drift) moves its mean by about its peak-to-peak every window (the third stiff-wire whirl
    under the implicit stepper: the means spread by 7-100 x the peak-to-peak, a lightly damped
    ~520 s swing about the stepper's own steady state): a window's peak-to-peak that does not
    shrink is then a drift rate, not an undamped swing, and the tolerance decides.
    Without a steady reference a swing that meets these tests is the leg's periodic state
    (a forced response to a current that turns with the heading, whose window statistics
    need not match within PERIODIC_MATCH: with the implicit stepper they did not on the small
    tow of tests/test_current_in_turn.py): it is called 'periodic'; 'undamped' is kept for
    legs whose steady state exists.
Either ends an until-converged leg with that status, the window's mean and amplitude; never
'converged'.

Stalled off the steady state.  A stepper's own error can hold the settled shape a little off
the discrete steady state: TR-BDF2's steps of ~15 s in a steady turn (Omega h ~ 0.15) hold
the fig5 body radius 0.08 % inside it at N = 20 (measured), however long the run.  When the
shape has stopped changing (window measure < STALL_FRACTION tol) and its distance to the
steady state no longer falls (by less than STALL_DECAY over a window), the leg has stalled:
the implicit stepper's tolerance is then tightened (lumped/legs.py Itinerary.tighten_step_tol);
when that is no longer possible the leg ends as 'converged' with off_equilibrium set: the
summary shows how far off it settled, never hides it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any, Callable

import numpy as np

from towline.errors import InputError, SolverError

from . import frames

PERIODIC_WINDOWS = 3  # windows of constant motion before a leg may be called periodic
PERIODIC_MATCH = 1e-3  # mean and amplitude repeat within this fraction of the amplitude
UNDAMPED_WINDOWS = 6  # windows over which an amplitude that does not decay means undamped
UNDAMPED_RATIO = 0.98  # amplitude kept over UNDAMPED_WINDOWS windows: not decaying
UNDAMPED_MEAN = 0.5  # window means within this of the amplitude: a swing about a mean
STALL_FRACTION = 0.1  # window measure (of tol) below which the shape has stopped changing
STALL_DECAY = 0.1  # the distance to the steady state falls by less than this a window: stalled
STATS = ("body_radius", "body_depth", "top_tension")
# a leg is never called converged on fewer samples than this in its window (issue 14 item 5)
MIN_SAMPLES_PER_WINDOW = 8
HIST_PER_WINDOW = 200  # the history keeps about this many samples per window


def history_stride(window: float, output_interval: float) -> int:
    """The history takes every this many samples (window and output interval in s): about
    HIST_PER_WINDOW per window."""
    return max(1, int(round(window / HIST_PER_WINDOW / output_interval)))


# ----------------------------------------------------------------------------- reference
@dataclass
class Root:
    """One discrete steady state of a leg's motion: eq (lumped.equilibrium.Equilibrium),
    solution (the continuum steady.solver.Solution it was started from), verdict
    ('stable' | 'unstable' | 'marginal', or '' when it is the only root and was not checked)."""

    eq: Any
    solution: Any
    verdict: str = ""

    def values(self) -> dict[str, float]:
        """The settled quantities of lumped/legs.py LegReport.settled, from the discrete
        steady state (SI)."""
        from .series import top_tension_at_vehicle

        e = self.eq
        turn = e.omega != 0.0
        lag = math.nan
        if turn:
            th = np.arctan2(-(e.r[:, 2] - e.cz), e.r[:, 0])
            d = np.diff(th)
            lag = float(np.sign(e.curvature) * np.sum((d + np.pi) % (2 * np.pi) - np.pi))
        return {"body_radius": e.body_radius if turn else math.nan, "body_depth": e.depth,
                "top_tension": float(top_tension_at_vehicle(e.tension)),
                "body_tension": float(e.tension[0]), "lag_angle": lag,
                "body_x": float(e.r[0, 0]), "body_z": float(e.r[0, 2])}


@dataclass
class Reference:
    """The discrete steady states of a leg's final motion (roots, sorted by body radius; empty
    if none) and, when there are none, why (reason)."""

    roots: list[Root] = field(default_factory=list)
    reason: str = ""

    @property
    def ok(self) -> bool:
        return bool(self.roots)


def current_along(current: np.ndarray, heading: float) -> float | None:
    """The steady straight tow's current (m/s, against the course) equal to the inertial
    current vector (m/s) for a course at heading (rad), or None if it has a component across
    the course (or vertical): then the steady solver has no like-with-like case."""
    c = np.asarray(current, dtype=float)
    e = frames.forward(heading)
    a = float(c @ e)
    if np.linalg.norm(c - a * e) > 1e-9 * max(1.0, float(np.linalg.norm(c))):
        return None
    return -a


def leg_reference(system, options, speed: float, curvature: float, current: np.ndarray,
                  heading: float, stability_check: bool = True, profile=None,
                  line=None) -> Reference:
    """Reference of a leg at speed (m/s) and curvature (1/m, > 0 port; 0 straight) in the
    inertial current (m/s, (3,)), or the current's profile (steady/current.py Current,
    inertial; lumped/model.py Discretization.profile), at the leg's heading (rad; straight
    legs): every discrete steady state, or why there is none.  A straight leg in a current
    across its course or varying with depth is compared in the leg's own frame (the system's
    [current] rotated to it: the steady solver's MODE_FLOW).  line: the discrete steady
    states on this line's segments (lumped/winch.py Line, after a payout or haul-in; system
    then has its length) instead of the options' discretization."""
    from towline.steady.current import Current
    from .equilibrium import equilibrium, stability
    from .model import discretize
    from .steady_link import reference_system
    from towline.steady.solver import SolveOptions, solve

    cur = np.asarray(current, dtype=float)
    flow = None  # the current in the leg's frame, when the steady straight tow needs MODE_FLOW
    if curvature != 0.0:
        if np.any(cur != 0.0) or profile is not None:
            return Reference(reason="no steady reference: a current during a turn has no "
                                    "steady state (the flow past the turning cable changes "
                                    "with heading)")
        c_steady = 0.0
        opts = replace(options, current=(0.0, 0.0, 0.0))
        system = replace(system, current=None)  # (a zero [current]: no current either)
    else:
        c_steady = current_along(cur, heading) if profile is None else None
        if c_steady is None:
            if profile is None and cur[1] != 0.0:
                return Reference(reason="no steady reference: the current has a vertical "
                                        "component (the steady straight tow takes a "
                                        "horizontal current)")
            flow = (profile if profile is not None
                    else Current.uniform_of(float(cur[0]), float(cur[2]))).rotated(heading)
            c_steady = 0.0
            system = replace(system, tow=replace(system.tow, current=0.0), current=flow)
            opts = replace(options, current=None)  # the system's, in the leg's frame
        else:
            opts = replace(options, current=(-c_steady, 0.0, 0.0))  # heading-0 vehicle frame
            system = replace(system, current=None)  # (a uniform [current] along the course)
    ea = discretize(system, opts).section_EA  # N, per section
    try:
        sysr = reference_system(system, ea, speed=speed, curvature=curvature,
                                current=c_steady)
        res = solve(sysr, SolveOptions(added_mass="morison", elastic=True))
    except (InputError, SolverError) as e:
        return Reference(reason=f"no steady reference: {e}")
    if not res.solutions:
        return Reference(reason=f"no steady reference: no steady solution ({res.message})")
    roots = []
    fails = []
    for sol in res.solutions:
        try:
            eq = equilibrium(system, options=opts, speed=speed, curvature=curvature,
                             solution=sol, disc=None if line is None else
                             line_discretization(system, opts, line))
        except (SolverError, InputError) as e:
            fails.append(str(e))
            continue
        roots.append(Root(eq=eq, solution=sol))
    if not roots:
        return Reference(reason="no steady reference: " + "; ".join(fails))
    roots.sort(key=lambda rt: (rt.eq.body_radius if rt.eq.omega != 0.0 else 0.0, rt.eq.depth))
    if stability_check and len(roots) > 1:
        for rt in roots:
            rt.verdict = stability(system, eq=rt.eq).verdict
    return Reference(roots=roots)


def line_discretization(system, opts, line):
    """A lumped/model.py Discretization of system (at the line's length) on the segments of
    line (lumped/winch.py Line), with the options' current (and the system's profile, as
    discretize gives it)."""
    from .model import Layout, discretize
    from . import winch as WI

    d = discretize(system, opts)
    ln = WI.Line(L0=line.L0, seg=line.seg, bodies=line.bodies,
                 scalars=dict(line.scalars, current=d.current,
                              profile_table=d.seg_props["scalars"]["profile_table"]),
                 zeta=line.zeta, l_nom=line.l_nom)
    lay = Layout(L0=line.L0.copy(), section=line.seg["section"].astype(int),
                 inline_nodes=tuple(int(b[0]) for b in line.bodies[1:]), joints=(-1,))
    return replace(d, prm=ln.pack(), n_segments=line.n, layout=lay)


# ----------------------------------------------------------------------------- the tracker
def distances(root: Root, X: np.ndarray, tension: np.ndarray, radius: np.ndarray,
              depth: np.ndarray, length: float) -> np.ndarray:
    """Dimensionless distances of k samples from a root (module doc): X (k, N+1, 3)
    vehicle-frame positions (m), tension (k, N) N, radius and depth of the body (k,) m ->
    (k,).  The largest of the five terms is taken as Python's ``max`` takes it (the first
    largest), so a sample's distance does not depend on the others in the call.  Samples of
    a line whose stream holds more nodes than the root (nodes still on the winch's drum
    after payout, lumped/winch.py) are compared on the root's nodes."""
    e = root.eq
    k = e.r.shape[0]
    if X.shape[1] > k:
        X = X[:, :k]
        tension = tension[:, :k - 1]
    dp = np.sqrt(np.max(np.sum((X - e.r[None]) ** 2, axis=2), axis=1)) / length
    tmax = float(np.max(e.tension))
    out = dp
    if tmax > 0:
        out = _pymax(out, np.max(np.abs(tension - e.tension[None]), axis=1) / tmax)
    else:
        out = _pymax(out, np.zeros_like(dp))
    e0 = float(e.tension[0])
    out = _pymax(out, np.abs(tension[:, 0] - e0) / e0 if e0 > 0 else np.zeros_like(dp))
    out = _pymax(out, np.abs(depth - e.depth) / max(abs(e.depth), 1e-3 * length))
    if e.omega != 0.0:
        fin = np.isfinite(radius)
        dr = np.where(fin, np.abs(np.where(fin, radius, 0.0) - e.body_radius) / e.body_radius,
                      math.inf)
    else:
        dr = np.zeros_like(dp)
    return _pymax(out, dr)


def _pymax(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Python's ``max(a, b)`` elementwise: b only where it is larger (a NaN first stays)."""
    return np.where(b > a, b, a)


def _mean(vals: np.ndarray) -> np.ndarray:
    """Column means (nan for a column of nan: the body radius on a straight leg)."""
    return np.array([float(np.mean(c)) if np.all(np.isfinite(c)) else math.nan
                     for c in vals.T])


class _Rows:
    """Rows appended at the back and dropped at the front, kept in one array: the live rows
    are one contiguous view (:meth:`view`), read without stacking a list of rows each time.
    The array grows by doubling; dropping only moves the front."""

    __slots__ = ("_a", "_i0", "_i1")

    def __init__(self, shape: tuple[int, ...] = (), rows: np.ndarray | None = None):
        self._a = np.empty((16,) + tuple(shape))
        self._i0 = self._i1 = 0
        if rows is not None and len(rows):
            self.extend(rows)

    @property
    def shape(self) -> tuple[int, ...]:
        return self._a.shape[1:]

    def __len__(self) -> int:
        return self._i1 - self._i0

    def view(self) -> np.ndarray:
        return self._a[self._i0:self._i1]

    def extend(self, rows: np.ndarray) -> None:
        k = len(rows)
        if self._i1 + k > self._a.shape[0]:
            n = len(self)
            a = np.empty((max(16, 2 * (n + k)),) + self._a.shape[1:])
            a[:n] = self.view()
            self._a, self._i0, self._i1 = a, 0, n
        self._a[self._i1:self._i1 + k] = rows
        self._i1 += k

    def drop(self, k: int) -> None:
        self._i0 += k


class Tracker:
    """Vehicle-frame history of the current leg and its convergence measure (module doc).

    Window samples (t, X, body radius, depth, top tension, distances to each root: arrays of
    the samples in the last window, oldest first, :class:`_Rows`), the whole leg's body track
    (for the settling time), per block end the window's mean and amplitude (``stats``, rows
    t, means (3), amplitudes (3), measure); measure: the deciding measure (nan until the
    leg's constant motion filled a window), measure_window: the peak-to-peak measure, root:
    index of the nearest root (or -1)."""

    def __init__(self):
        self.t = _Rows()
        self.X: _Rows | None = None  # (N+1, 3) rows, made at the first sample
        self.br = _Rows()
        self.bd = _Rows()
        self.tt = _Rows()
        self.dref = _Rows((0,))  # one column per root once the leg's reference is known
        self.body = _Rows((3,))
        self.body_t = _Rows()
        self.stats: list[np.ndarray] = []  # rows: t, means (3), amplitudes (3), measure
        self._st = np.zeros((0, 8))  # stats as an array (rows appended as stats grows)
        self.measure = math.nan
        self.measure_window = math.nan
        self.root = -1

    # -- samples
    def add(self, t: float, X: np.ndarray, radius: float, depth: float, top: float,
            tension: np.ndarray, ref: Reference | None, length: float, window: float):
        """One sample: :meth:`add_block` of one."""
        self.add_block(np.array([t], float), X[None], np.array([radius], float),
                       np.array([depth], float), np.array([top], float), tension[None], ref,
                       0, length, window)

    def add_block(self, t: np.ndarray, X: np.ndarray, radius: np.ndarray, depth: np.ndarray,
                  top: np.ndarray, tension: np.ndarray, ref: Reference | None, j: int,
                  length: float, window: float):
        """k samples of the leg (t (k,) s increasing, X (k, N+1, 3) m vehicle frame, radius,
        depth, top tension (k,), segment tensions (k, N)); from sample j on they are measured
        against ref (a reference with roots; None: none of them is): :meth:`add_rows` with
        their distances to its roots."""
        k = len(t)
        d = None
        if ref is not None and ref.ok and j < k:
            d = np.full((k, len(ref.roots)), math.inf)
            d[j:] = np.stack([distances(rt, X[j:], tension[j:], radius[j:], depth[j:], length)
                              for rt in ref.roots], axis=1)
        self.add_rows(t, X, radius, depth, top, d, window)

    def add_rows(self, t: np.ndarray, X: np.ndarray, radius: np.ndarray, depth: np.ndarray,
                 top: np.ndarray, d: np.ndarray | None, window: float):
        """k samples of the leg (as :meth:`add_block`) with their distances d (k, roots) to the
        leg's roots (inf: before the reference was known), or None when none of them is
        measured against a reference.  Then the samples older than the window before the last
        one are dropped."""
        k = len(t)
        if self.X is None:
            self.X = _Rows(X.shape[1:])
        self.t.extend(t)
        self.X.extend(X)
        self.br.extend(radius)
        self.bd.extend(depth)
        self.tt.extend(top)
        if d is None:  # samples without a reference count as far from every root
            self.dref.extend(np.full((k,) + self.dref.shape, math.inf))
        else:
            if self.dref.shape[0] != d.shape[1]:  # the reference is new: rows before it too
                self.dref = _Rows((d.shape[1],), np.full((len(self.dref), d.shape[1]),
                                                         math.inf))
            self.dref.extend(d)
        self.body.extend(X[:, 0])
        self.body_t.extend(t)
        tw = self.t.view()
        ndrop = int(np.searchsorted(tw, tw[-1] - window - 1e-9 * window, side="left"))
        ndrop = min(ndrop, len(tw) - 1)
        for rows in (self.t, self.X, self.br, self.bd, self.tt, self.dref):
            rows.drop(ndrop)

    def evaluate(self, t_steady: float, window: float, length: float, tol: float) -> float:
        """The measure at the last sample (module doc); nan until the window lies in the leg's
        constant motion (which starts at t_steady, s)."""
        tw = self.t.view()
        t = float(tw[-1])
        if not (t - t_steady >= window * (1 - 1e-9) and tw[0] >= t_steady - 1e-9 * window):
            self.measure = self.measure_window = math.nan
            self.root = -1
            return self.measure
        Xw = self.X.view()
        d = Xw - Xw[-1][None]
        disp = float(np.sqrt(np.max(np.einsum("knc,knc->kn", d, d))))
        br = self.br.view()
        bd = self.bd.view()
        pbr = float(np.ptp(br)) if np.all(np.isfinite(br)) else 0.0
        pbd = float(np.ptp(bd))
        self.measure_window = max(disp, pbr, pbd) / length
        if self.dref.shape[0]:
            dmax = np.max(self.dref.view(), axis=0)
            self.root = int(np.argmin(dmax))
            self.measure = float(dmax[self.root])
        else:
            self.root = -1
            self.measure = self.measure_window
        vals = np.column_stack([br, bd, self.tt.view()])
        self.stats.append(np.concatenate([[t], _mean(vals), np.ptp(vals, axis=0),
                                          [self.measure]]))
        return self.measure

    def _stats(self) -> np.ndarray:
        """``stats`` as an (m, 8) array, the rows added since the last call appended."""
        m = len(self._st)
        if m != len(self.stats):
            if m > len(self.stats):
                m, self._st = 0, np.zeros((0, 8))
            self._st = np.concatenate([self._st, np.asarray(self.stats[m:], float)
                                       .reshape(-1, 8)])
        return self._st

    def stalled(self, window: float, tol: float) -> bool:
        """With a reference: the shape has stopped changing (window measure below
        STALL_FRACTION tol) but stays off the nearest discrete steady state (measure >= tol)
        and that distance fell by less than STALL_DECAY over the last window: the stepper's
        own error keeps it there (the implicit stepper's large steps in a steady turn)."""
        if self.root < 0 or not self.stats or not (self.measure >= tol) \
                or not (self.measure_window < STALL_FRACTION * tol):
            return False
        st = self._stats()
        t = st[-1, 0]
        if t - st[0, 0] < window * (1 - 1e-9):
            return False
        prev = st[int(np.argmin(np.abs(st[:, 0] - (t - window)))), 7]
        return bool(self.measure > (1.0 - STALL_DECAY) * prev)

    # -- no steady state
    def classify(self, t_steady: float, window: float, length: float, tol: float,
                 has_reference: bool) -> str:
        """'periodic' (only without a reference: with one a steady state exists), 'undamped'
        or '' (module doc), from the block-end statistics."""
        if not self.stats or not math.isfinite(self.measure) or self.measure < tol:
            return ""
        st = self._stats()
        t = st[-1, 0]
        if t - t_steady < PERIODIC_WINDOWS * window * (1 - 1e-9):
            return ""
        scale = np.array([length, length, max(float(np.nanmax(np.abs(st[:, 3]))), 1e-300)])

        def at(tb):  # the statistics row at the block end nearest tb
            return st[int(np.argmin(np.abs(st[:, 0] - tb)))]

        cur = st[-1]
        amp = np.nan_to_num(cur[4:7])
        if not has_reference:
            same = True
            for lag in range(1, PERIODIC_WINDOWS):
                prev = at(t - lag * window)
                dm = np.nan_to_num(np.abs(cur[1:4] - prev[1:4]))
                da = np.nan_to_num(np.abs(cur[4:7] - prev[4:7]))
                same &= bool(np.all(dm <= PERIODIC_MATCH * amp + 1e-12 * scale)
                             and np.all(da <= PERIODIC_MATCH * amp + 1e-12 * scale))
            if same:
                return "periodic"
        if t - t_steady >= (UNDAMPED_WINDOWS + 1) * window * (1 - 1e-9) \
                and self.measure_window >= tol:
            sel = st[st[:, 0] >= t - UNDAMPED_WINDOWS * window - 1e-9 * window]
            a0 = np.nan_to_num(sel[0, 4:7] / scale)
            amin = np.nan_to_num(np.min(sel[:, 4:7], axis=0) / scale)
            big = a0 > tol
            spread = np.nan_to_num(np.ptp(sel[:, 1:4], axis=0) / scale)
            if np.any(big) and np.all(amin[big] >= UNDAMPED_RATIO * a0[big]) \
                    and np.all(spread[big] <= UNDAMPED_MEAN * amin[big]):
                return "undamped" if has_reference else "periodic"
        return ""

    def verdict(self, t_steady: float, window: float, length: float, tol: float,
                tighten: Callable[[], bool]) -> tuple[str, bool]:
        """At a block end of a leg run until converged: ('converged', 'periodic' or
        'undamped' (classify), or '' to go on; off_equilibrium).  The measure below tol is
        'converged'; a stall off the steady state (stalled) asks tighten() (the step
        tolerance, lumped/legs.py) and is 'converged' off the equilibrium when that did not
        go on.  Nothing is decided on fewer than MIN_SAMPLES_PER_WINDOW samples in the
        window.  t_steady: the start of the leg's constant motion (s); window (s); length:
        the cable's (m)."""
        if len(self.t) < MIN_SAMPLES_PER_WINDOW:
            return "", False
        m = self.measure
        if math.isfinite(m) and m < tol:
            return "converged", False
        if self.stalled(window, tol):
            return ("", False) if tighten() else ("converged", True)
        return self.classify(t_steady, window, length, tol, self.root >= 0), False

    def window_summary(self) -> dict[str, dict[str, float]]:
        """Mean and peak-to-peak amplitude over the last window of body radius, depth and top
        tension (m, m, N)."""
        vals = np.column_stack([self.br.view(), self.bd.view(), self.tt.view()])
        mean = _mean(vals)
        amp = np.ptp(vals, axis=0)
        return {"mean": {k: float(m) for k, m in zip(STATS, mean)},
                "amplitude": {k: float(a) for k, a in zip(STATS, amp)}}

    def settle_time(self, tol_len: float) -> float:
        """First time (s) after which the body stays within tol_len (m) of its last position
        in the vehicle frame."""
        bt = self.body_t.view()
        bx = self.body.view()
        dev = np.linalg.norm(bx - bx[-1][None], axis=1)
        bad = np.nonzero(dev >= tol_len)[0]
        if not len(bad):
            return float(bt[0])
        return float(bt[bad[-1] + 1]) if bad[-1] + 1 < len(bt) else float(bt[-1])

    # -- checkpoint
    def to_arrays(self, n: int) -> dict[str, np.ndarray]:
        X = self.X.view() if self.X is not None else np.zeros((0, n, 3))
        return {"h_t": self.t.view().copy(), "h_X": X.reshape(-1, n, 3).copy(),
                "h_br": self.br.view().copy(), "h_bd": self.bd.view().copy(),
                "h_tt": self.tt.view().copy(), "h_dref": self.dref.view().copy(),
                "h_body": self.body.view().copy(), "h_body_t": self.body_t.view().copy(),
                "h_stats": self._stats().copy(),
                "h_measure": np.array([self.measure, self.measure_window, self.root])}

    @classmethod
    def from_arrays(cls, z) -> "Tracker":
        h = cls()
        f8 = lambda x: np.asarray(x, dtype=float)  # noqa: E731
        t = f8(z["h_t"])
        h.t = _Rows((), t)
        X = f8(z["h_X"])
        h.X = _Rows(X.shape[1:], X)
        h.br = _Rows((), f8(z["h_br"]))
        h.bd = _Rows((), f8(z["h_bd"]))
        h.tt = _Rows((), f8(z["h_tt"]) if "h_tt" in z else np.full(len(t), math.nan))
        dref = f8(z["h_dref"]).reshape(len(t), -1) if "h_dref" in z else np.zeros((len(t), 0))
        h.dref = _Rows(dref.shape[1:], dref)
        h.body = _Rows((3,), f8(z["h_body"]).reshape(-1, 3))
        h.body_t = _Rows((), f8(z["h_body_t"]))
        h.stats = [x.copy() for x in z["h_stats"]] if "h_stats" in z else []
        m = z["h_measure"]
        h.measure = float(m[0])
        h.measure_window = float(m[1]) if len(m) > 1 else math.nan
        h.root = int(m[2]) if len(m) > 2 else -1
        return h


# ----------------------------------------------------------------------------- settled
def steady_values(sol, kind: str) -> dict[str, float]:
    """The settled quantities (lumped/legs.py LegReport.steady, SI) of a continuum steady
    solution (steady.solver.Solution) for a leg of this kind ('turn': body radius and lag
    angle; else nan)."""
    turn = kind == "turn"
    return {"body_radius": float(sol.R0) if turn else math.nan,
            "body_depth": float(sol.depth), "top_tension": float(sol.T_vehicle),
            "lag_angle": float(sol.lag) if turn else math.nan,
            "body_x": float(sol.body_offset["x"]), "body_z": float(sol.body_offset["z"])}


def percent_diff(got: dict[str, float], ref: dict[str, float],
                 length: float) -> dict[str, float]:
    """100 (got - ref) / |ref| per quantity (body_x, body_z: / the cable length (m); they
    may be ~0)."""
    out = {}
    for k, sv in ref.items():
        lv = got.get(k, math.nan)
        den = length if k in ("body_x", "body_z") else abs(sv)
        out[k] = 100.0 * (lv - sv) / den if math.isfinite(sv) and den != 0.0 else math.nan
    return out


def settle(lr, hist: Tracker, last, ref: Reference | None, *, tol: float, length: float,
           kind: str, status: str = "converged") -> None:
    """Fill a leg's report lr (lumped/legs.py LegReport) as it ends with status ('converged',
    or 'periodic' / 'undamped' with the last window's mean and amplitude): the settled state
    (last: the leg's last sample, a one-sample lumped/stream.py SampleBlock), the settle time
    (hist.settle_time within tol * length m), and the comparison with ref, the leg's
    discrete steady states (the root settled on, hist.root) and their continuum solutions."""
    h = hist
    lr.status = status
    lr.settle_time = h.settle_time(tol * length) - lr.t_start
    X = frames.to_vehicle(last.r[-1], last.vehicle_pos[-1], last.vehicle_heading[-1])
    # a slack top segment: the vehicle does not tow the cable; flagged, not a steady tow
    lr.slack_top = bool(last.tension[-1][int(last.n_deployed[-1]) - 2] <= 0.0)
    lr.settled = {"body_radius": float(last.body_radius[-1]),
                  "body_depth": float(last.body_depth[-1]),
                  "top_tension": float(last.top_tension[-1]),
                  "body_tension": float(last.tension[-1][0]),
                  "lag_angle": float(last.lag_angle[-1]),
                  "body_x": float(X[0, 0]), "body_z": float(X[0, 2])}
    if status != "converged":
        lr.window = h.window_summary()
    if ref is None or not ref.ok:
        lr.no_reference = ref.reason if ref is not None else "no steady reference"
        lr.steady = lr.diff_percent = None
        return
    if status != "converged":  # nothing settled to compare with a steady state
        lr.steady = lr.diff_percent = None
        return
    k = h.root if h.root >= 0 else 0
    rt = ref.roots[k]
    lr.root, lr.n_roots, lr.stability = k + 1, len(ref.roots), rt.verdict
    lr.equilibrium = rt.values()
    lr.equilibrium_diff_percent = percent_diff(lr.settled, lr.equilibrium, length)
    lr.steady = steady_values(rt.solution, kind)
    lr.diff_percent = percent_diff(lr.settled, lr.steady, length)
