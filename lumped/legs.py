"""The legs of a lumped-mass run as it goes: which leg is current, the switch to the next, each
leg's motion, convergence window and steady references, and each leg's report (SI).

    it = Itinerary.new(path, system=..., options=..., disc=..., winch=None)
    it.current, it.reports[it.current]      # the leg being run, its LegReport
    it.window(i), it.reference(i)           # leg i's convergence window (s), its steady states
    it.switch(li, t, stepper, ist, step_tol)  # the samples reached leg li at time t (s)
    last = it.end_current(t)                # an until-converged leg ended at t (s)

A leg run until converged has no end time until it converges: the path (lumped/path.py Path)
is rebuilt with that leg's end (``Path.with_leg_end``) when it does, so the legs after it
start then; a winch's plan (lumped/winch.py) follows the new path.  The convergence measure,
the verdicts and the settled values are lumped/convergence.py's; this module says on which
leg they are taken, against which reference, and keeps their results.

The implicit stepper's step tolerance is a leg's: it starts at the run's ``step_tol`` on every
leg and is tightened on a leg that stalls off its discrete steady state
(:meth:`Itinerary.tighten_step_tol`, docs/settled-verdict.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from towline.errors import InputError

from . import winch as WI
from .convergence import MIN_SAMPLES_PER_WINDOW, Reference, leg_reference, steady_values
from .metrics import LegMetrics, leg_metrics, steady_reference
from .path import P_LEG, P_T0, Path

STEP_TOL_TIGHTEN = 0.1  # implicit: factor on the step tolerance when a leg stalls off its root
STEP_TOL_FLOOR = 1e-8  # implicit: the step tolerance is never tightened below this
STEP_TOL_HELPED = 0.8  # a tightening that leaves more than this of the offset: stop tightening
STEP_TOL_JUDGED = 2.0  # windows after a tightening before the leg may end off its steady state

_DICT_FIELDS = ("settled", "steady", "diff_percent", "equilibrium", "equilibrium_diff_percent",
                "window")


@dataclass
class LegReport:
    """What happened on one leg (SI; times in s, angles in rad).

    t_start/t_end: leg start and end (nan if not reached / not ended).
    converged: the leg met the tolerance; t_converged: when (the block end where it was seen).
    settle_time: from the leg start to the first time after which the body stays within
      tol * l of its settled position in the vehicle frame.
    settled: body_radius (m, nan straight), body_depth (m, down), top_tension (N),
      lag_angle (rad, nan straight), body_x, body_z (m, vehicle frame).
    steady: the same quantities from the steady solver (elastic, Morison added mass, same EA);
    diff_percent: 100 (lumped - steady) / |steady| for each (body_x, body_z: / cable length).
    status: 'converged' | 'periodic' | 'undamped' | '' (not ended by convergence);
    equilibrium: the settled quantities of the discrete steady state the leg settled on
      (lumped/convergence.py), equilibrium_diff_percent against it (as diff_percent);
    root, n_roots: which root (1-based) of how many, stability: its verdict;
    no_reference: why there is no steady reference ('' if there is one);
    off_equilibrium: the leg stopped changing off its discrete steady state (by more than
      tol: the stepper's own error, lumped/convergence.py) and ended there;
    step_tol: the implicit stepper's step tolerance the leg ended with, when the leg stalled
      off its steady state and the run tightened it (Itinerary.tighten_step_tol; nan if not),
      t_step_tol: when it last did (s), step_tol_measure: the leg's distance to its steady
      state then;
    window: mean and amplitude over the last window (periodic, undamped).
    metrics: lumped.metrics.LegMetrics, the leg's transient answers (set when the run ends)."""

    index: int
    kind: str
    t_start: float = math.nan
    t_end: float = math.nan
    open_ended: bool = False
    converged: bool = False
    t_converged: float = math.nan
    settle_time: float = math.nan
    settled: dict[str, float] | None = None
    steady: dict[str, float] | None = None
    diff_percent: dict[str, float] | None = None
    status: str = ""
    equilibrium: dict[str, float] | None = None
    equilibrium_diff_percent: dict[str, float] | None = None
    root: int = 0
    n_roots: int = 0
    stability: str = ""
    no_reference: str = ""
    window: dict[str, dict[str, float]] | None = None
    off_equilibrium: bool = False
    metrics: LegMetrics | None = None
    step_tol: float = math.nan
    t_step_tol: float = -math.inf
    step_tol_measure: float = math.inf
    slack_top: bool = False  # the top segment carried no tension at the settled state

    def to_dict(self) -> dict[str, Any]:
        def j(x):
            if isinstance(x, LegMetrics):
                return x.to_dict()
            if isinstance(x, dict):
                return {k: j(v) for k, v in x.items()}
            if isinstance(x, float) and not math.isfinite(x):
                return None
            return x
        return {k: j(v) for k, v in self.__dict__.items()}

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> "LegReport":
        def u(x):
            if isinstance(x, dict):
                return {k: u(v) for k, v in x.items()}
            return math.nan if x is None else x
        out = cls(index=d["index"], kind=d["kind"])
        for k, v in d.items():
            if k in ("index", "kind"):
                continue
            if k == "metrics":
                out.metrics = LegMetrics.from_dict(v) if v else None
                continue
            setattr(out, k, v if k in ("open_ended", "converged", "status", "root",
                                       "n_roots", "stability", "no_reference",
                                       "off_equilibrium", "slack_top") else
                    (None if v is None and k in _DICT_FIELDS else u(v)))
        return out


def leg_motion(path: Path, i: int) -> tuple[float, float]:
    """(speed m/s, curvature 1/m) of leg i of path once its ramps are done."""
    u = path.speed0
    for lg in path.legs[: i + 1]:
        if lg.speed is not None:
            u = lg.speed
    return u, path.legs[i].curvature


class Itinerary:
    """The legs of a run as it goes (module docstring).

    path: lumped/path.py Path, replaced when an until-converged leg ends; reports: one
    LegReport per leg; current: the index of the leg the state is on; steady: leg -> the
    steady solver's first solution for it (or None; the legs compared, ``solve_steady``);
    refs: leg -> its discrete steady states (lumped/convergence.py Reference, cached).
    system, options (lumped/model.py LumpedOptions), disc (its Discretization: the current
    and its profile) and winch (lumped/winch.py WinchRun, or None for a line of fixed length)
    are the run's."""

    def __init__(self, path: Path, reports: list[LegReport], current: int, *, system,
                 options, disc=None, winch=None):
        self.path = path
        self.reports = reports
        self.current = current
        self.system = system
        self.options = options
        self.disc = disc
        self.winch = winch
        self.length = system.cable.length
        self.steady: dict[int, Any] = {}
        self.refs: dict[int, Reference] = {}
        self._ss_cache: tuple[Any, dict[int, float]] = (None, {})

    @classmethod
    def new(cls, path: Path, **kw) -> "Itinerary":
        """A run from the path's start: on its first leg, no leg reported yet."""
        reports = [LegReport(index=i, kind=lg.kind, open_ended=lg.open_ended)
                   for i, lg in enumerate(path.legs)]
        reports[0].t_start = path.t_start
        return cls(path, reports, 0, **kw)

    @classmethod
    def restored(cls, path: Path, reports: list[dict[str, Any]], current: int,
                 **kw) -> "Itinerary":
        """A run continued from a checkpoint: its path, legs' reports (LegReport.to_dict) and
        current leg."""
        return cls(path, [LegReport.from_dict(d) for d in reports], current, **kw)

    # -- each leg
    def motion(self, i: int) -> tuple[float, float]:
        """(speed, curvature) of leg i once its ramps are done."""
        return leg_motion(self.path, i)

    def window(self, i: int) -> float:
        """Leg i's convergence window (s): one revolution 2 pi / |Omega| in a turn; on a
        straight leg options.window, else max(60 s, l / U, 2 pi sqrt(l / g))."""
        u, k = self.motion(i)
        if k != 0.0 and u > 0.0:
            return 2.0 * math.pi / (u * abs(k))
        if self.options.window is not None:
            return float(self.options.window)
        l_ = self.system.cable.length
        w = max(60.0, 2.0 * math.pi * math.sqrt(l_ / self.system.fluid.g))
        if u > 0.0:
            w = max(w, l_ / u)
        return w

    def windows(self) -> list[float]:
        """Every leg's convergence window (s)."""
        return [self.window(i) for i in range(len(self.path.legs))]

    def check_output_interval(self, out: float) -> None:
        """Refuse an output interval out (s) so long that an open-ended leg's convergence
        window (one revolution in a turn) holds fewer than MIN_SAMPLES_PER_WINDOW samples:
        that leg could never converge (issue 14 item 5)."""
        for i, lg in enumerate(self.path.legs):
            w = self.window(i)
            if lg.open_ended and w / out < MIN_SAMPLES_PER_WINDOW - 1e-9:
                raise InputError("lumped.output_interval", out,
                                 f"at most {w / MIN_SAMPLES_PER_WINDOW:.4g} s: leg {i + 1}'s "
                                 f"convergence window ({w:.4g} s"
                                 + (", one revolution" if lg.kind == "turn" else "")
                                 + f") must hold at least {MIN_SAMPLES_PER_WINDOW} samples")

    def steady_start(self, li: int) -> float:
        """Start of leg li's last (constant) piece (cached per path: a block asks per leg)."""
        path, cache = self._ss_cache
        if path is not self.path:
            self._ss_cache = path, cache = self.path, {}
        if li not in cache:
            rows = self.path.pieces[self.path.pieces[:, P_LEG] == li]
            cache[li] = float(rows[-1, P_T0]) if len(rows) else math.nan
        return cache[li]

    def reference(self, i: int) -> Reference | None:
        """Leg i's discrete steady states (lumped/convergence.py), cached; None while the
        heading of a straight leg in a current is not known yet (it follows the legs before)."""
        if i in self.refs:
            return self.refs[i]
        u, k = self.motion(i)
        cur = np.asarray(self.disc.current, dtype=float)
        heading = 0.0
        if k == 0.0 and (np.any(cur != 0.0) or self.disc.profile is not None):
            t_ss = self.steady_start(i)
            if not math.isfinite(t_ss) or (i > 0 and not math.isfinite(
                    self.path.leg_starts[i])):
                return None
            heading = float(self.path.state(t_ss)[9])
        if self.winch is not None and self.winch.leg_lengths[i] != self.length:
            # the steady state of the line as the winch left it: the continuum at that
            # length, the discrete one on the line's own segments (lumped/winch.py)
            w = self.winch
            ref = leg_reference(WI.system_at_length(self.system, w.leg_lengths[i]),
                                self.options, u, k, cur, heading, profile=self.disc.profile,
                                line=w.leg_lines[i])
        else:
            ref = leg_reference(self.system, self.options, u, k, cur, heading,
                                profile=self.disc.profile)
        self.refs[i] = ref
        return ref

    def solve_steady(self) -> None:
        """The steady solver's first solution for every leg (fixed legs too: where they
        ended; a track has no steady state), into steady and each report's steady."""
        for i in range(len(self.path.legs)):
            if self.path.legs[i].kind == "track":  # no steady state to compare with
                self.steady[i] = None
                continue
            ref = self.reference(i)
            self.steady[i] = ref.roots[0].solution if ref is not None and ref.ok else None
        for i, sol in self.steady.items():
            if sol is not None:
                self.reports[i].steady = steady_values(sol, self.path.legs[i].kind)

    # -- switching
    def switch(self, li: int, t: float, stepper, ist: np.ndarray | None,
               step_tol: float) -> None:
        """The samples reached leg li at time t (s, the first sample on it): the current leg
        ends where li starts, li starts, and the stepper's tolerance (its carried state ist,
        None for a fixed step) goes back to step_tol.  (The convergence history starts
        afresh: the caller's.)"""
        if ist is not None:
            stepper.set_tol(ist, step_tol)
        self.reports[self.current].t_end = self.path.leg_starts[li] if li < len(
            self.path.leg_starts) else t
        self.current = li
        self.reports[li].t_start = self.path.leg_starts[li]

    def end_current(self, t: float) -> bool:
        """The current leg (run until converged) ended at t (s): the path gets its end, so
        the legs after it start then (and a winch's plan with them).  True if it was the
        last leg (its report's t_end is then t)."""
        self.path = self.path.with_leg_end(self.current, t)
        if self.winch is not None:  # the legs after it now start: their winch plan too
            self.winch.rebuild(self.path)
            self.winch.sync(t)
        if self.current == len(self.path.legs) - 1:
            self.reports[self.current].t_end = t
            return True
        return False

    def tighten_step_tol(self, t: float, stepper, ist: np.ndarray | None,
                         measure: float) -> bool:
        """The current leg stalled off its discrete steady state at time t (s;
        lumped/convergence.py Tracker.stalled, measure: its distance then): with the implicit
        stepper (carried state ist), tighten its step tolerance by STEP_TOL_TIGHTEN (down to
        STEP_TOL_FLOOR) and go on; True if it did, or if the last tightening is less than a
        window old (the shape is still moving to its new offset, slowly: a stall seen then is
        that approach).  False (the leg then ends off its steady state) also when the last
        tightening did not bring the offset below STEP_TOL_HELPED of what it was: then the
        offset is not the step size's (a tightening shrinks a step-size bias ~4.6x, but the
        shape approaches its new offset at the leg's slowest decay, so the next stall sees
        only part of that: fig5 N = 20, the offset down 38 % at the stall after the first;
        aerial-orbit N = 20, 75 % and 55 % after its first two).  Those two ends (the floor,
        no help) wait until STEP_TOL_JUDGED windows after the last tightening: the measure is
        the worst sample of the window, and the window after a tightening holds the stepper's
        own transient to its smaller steps.
        TR-BDF2's error control accepts a steady bias of the rotating shape of O((Omega h)^2)
        (its second-order error on the revolution), with steps h ~ tol^(1/3): a tenth of the
        tolerance shrinks the bias ~4.6x (docs/settled-verdict.md).  The next leg goes back
        to step_tol (switch)."""
        lr = self.reports[self.current]
        if ist is None:
            return False
        w = self.window(self.current)
        if t - lr.t_step_tol < w * (1.0 - 1e-9):
            return True
        m = measure
        tol = stepper.tol(ist)
        if tol is None:
            return False  # a stepper without a step tolerance
        if tol <= STEP_TOL_FLOOR * (1.0 + 1e-9) or m > STEP_TOL_HELPED * lr.step_tol_measure:
            # at the floor, or the last tightening did not help enough: the leg ends, but
            # not on a window that still holds the stepper's own transient to the smaller
            # steps (fig9-noonan N = 20: step rejections and body-end tension spikes of
            # 1.9e-4 up to 57 s after the tightening to the floor at 993 s, a window being
            # 63 s; judged at 1056 s it ended off_equilibrium, given until 1119 s it
            # converged at 1143 s)
            return bool(t - lr.t_step_tol < STEP_TOL_JUDGED * w * (1.0 - 1e-9))
        stepper.set_tol(ist, max(STEP_TOL_FLOOR, STEP_TOL_TIGHTEN * tol))
        lr.step_tol, lr.t_step_tol, lr.step_tol_measure = float(stepper.tol(ist)), t, m
        return True

    # -- results
    def void_after_blowup(self) -> None:
        """Guard (issue 14 item 5): after a blow-up, no leg from the one that blew up on is
        reported converged (a leg that converged before it keeps its result)."""
        for lr in self.reports[self.current + 1:]:
            lr.converged = False
            lr.t_converged = math.nan
            lr.settled = lr.diff_percent = None

    def finish(self, cols: dict[str, np.ndarray], band, t_end: float, dt: float) -> None:
        """Each leg's transient metrics (lumped/metrics.py) from the run's samples (cols:
        lumped/series.py Traces.columns; band: the settling band, metrics.parse_band; t_end:
        the run's end, s; dt: the time grid's step, s)."""
        for lr in self.reports:  # the leg's samples, from the one at its start time
            t1 = lr.t_end if math.isfinite(lr.t_end) else t_end
            sel = (cols["t"] >= lr.t_start - 1e-9 * dt) & (cols["t"] <= t1 + 1e-9 * dt)
            if np.any(sel):
                own = cols["leg"][sel] == lr.index  # radius, lag: about this leg's centre
                ser = {k: (np.where(own, v[sel], np.nan) if k in ("body_radius", "lag_angle")
                           else v[sel]) for k, v in cols.items()
                       if k != "deployed_length" or self.winch is not None}
                ref = self.refs.get(lr.index)
                if not lr.open_ended and ref is not None and ref.ok and len(ref.roots) > 1:
                    # a fixed leg's own steady state: the root nearest its end state
                    r1, d1 = ser["body_radius"][-1], ser["body_depth"][-1]
                    sol = min((rt.solution for rt in ref.roots),
                              key=lambda q: math.hypot(q.R0 - r1, q.depth - d1))
                    lr.steady = steady_values(sol, self.path.legs[lr.index].kind)
                tol = self.options.tol  # the run's resolution: its convergence tolerance
                top = np.abs(ser["top_tension"])
                res = {"length": tol * self.length, "angle": tol,
                       "force": tol * float(np.max(top)) if np.all(np.isfinite(top)) else 0.0}
                lr.metrics = leg_metrics(
                    cols["t"][sel], ser, settled=lr.converged,
                    band=band, steady=steady_reference(lr.steady), t_start=lr.t_start,
                    t_end=t1, resolution=res)


__all__ = ["LegReport", "Itinerary", "leg_motion", "STEP_TOL_TIGHTEN", "STEP_TOL_FLOOR",
           "STEP_TOL_HELPED", "STEP_TOL_JUDGED"]
