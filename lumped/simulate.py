"""The time-domain run: the orchestrator that steps blocks, hands their samples to the sinks,
decides at each block end and stops, with a checkpoint that continues exactly.

    from towline.scenario import build_system
    from towline.lumped.simulate import Simulation
    sc = build_system({"preset": "fig5"})
    sim = Simulation(sc.system)                  # default: turn entry until settled, then exit
    res = sim.run()                              # SimResult
    res.status.reason, res.legs[0].settle_time, res.legs[0].settled, res.legs[0].diff_percent
    res.samples.t, res.samples.r, res.samples.tension   # lumped.stream.SampleBlock (all samples)

What each part is and where it lives:

    the time grid: dt, samples, blocks, max_time      lumped/timegrid.py  TimeGrid (sim.grid)
    the legs: current leg, switching, references,      lumped/legs.py      Itinerary
      step-tolerance reset and tightening, reports                         (sim.itinerary)
    convergence measure, verdicts, settled report      lumped/convergence.py  Tracker, settle
    inertial <-> vehicle frame                         lumped/frames.py
    steppers (RK4, TR-BDF2) behind one interface       lumped/steppers/
    checkpoint file layout and checks                  lumped/checkpoint.py
    the winch's nodes in and out                       lumped/winch.py     WinchRun
    the sample stream and its sinks                    lumped/stream.py

A leg run "until converged" ends at the first block end where its measure (the distance to its
discrete steady state over the last window, in the vehicle frame: lumped/convergence.py) is
below ``tol``.  Blocks are stepped in batches (BATCH_SAMPLES, BATCH_SECONDS), each block by
its own stepper call, then decided block by block; a decision that changes how the run goes
on voids the blocks stepped after it (docs/internals.md "Blocks and batches").

Exact restart: times are ``t_origin + step * dt`` with an integer step and convergence is
decided only at block ends (lumped/timegrid.py), so a run restarted from a checkpoint written
at a block end continues bit for bit like the uninterrupted run.  A batch of blocks (their
steps, their samples handed to the sinks, the decisions at their ends) is one piece: Ctrl-C or
SIGTERM is held to its end (towline/signals.py), so whatever stops a run (Ctrl-C, SIGTERM,
max_time, a blow-up: then the last good state) leaves a checkpoint that continues exactly.
"""

from __future__ import annotations

import dataclasses
import json
import math
import time
from dataclasses import dataclass
from pathlib import Path as FsPath
from typing import Any, Callable, Sequence

import numpy as np

from towline.steady.model import System
from towline.errors import InputError, OutputError, SolverError
from towline.jit import compile_seconds
from towline.signals import Terminated, defer_sigint

from . import frames
from . import kernel as K
from .checkpoint import CHECKPOINT_VERSION, read_checkpoint, write_checkpoint
from .convergence import Reference, Tracker, distances, history_stride, settle
from .legs import Itinerary, LegReport
from .metrics import parse_band
from .model import DEFAULT_MAX_TIME, MIN_STEP_TOL, LumpedOptions, discretize, hanging_lengths
from .packing import node_arc_lengths
from .path import Leg, Path, default_legs, path_eval
from . import steppers
from . import winch as WI
from .series import Traces, top_tension_at_vehicle
from .stream import RunMeta, RunStatus, SampleBlock, SampleSink, concat_blocks
from .steady_link import rigid_velocities, steady_solution, vehicle_frame_to_inertial
from .timegrid import TimeGrid

STEPPER_NAMES = {k: steppers.get(k).label for k in steppers.KEYS}
# blocks are stepped in batches of up to this many samples (and BATCH_SECONDS of wall time)
# before their samples are handled: the per-block Python costs are paid per batch
BATCH_SAMPLES = 512
BATCH_SECONDS = 0.1


@dataclass
class _BlockEnd:
    """The state at the end of one stepped block: the stepper's code, the samples of its batch
    up to it, the step count, node positions and velocities, the stepper's carried state."""

    code: int
    samples: int
    step: int
    r: np.ndarray
    v: np.ndarray
    ist: np.ndarray | None
    winch: tuple | None = None  # the winch's line there (lumped/winch.py WinchRun.snapshot)


class _Buffers:
    """A batch's sample buffers: positions (m), velocities (m/s), tensions (N) and global
    steps of up to rows samples of a line of n nodes.  With a winch (n: the stream's node
    count, lumped/winch.py) a batch goes on across a node going in or out: each block's
    stepper writes its samples into the first columns of its rows (the steppers write a
    line's own nodes and segments only), put() notes the block's node count, and finish()
    pads the rows of the batch as WinchRun.pad does and takes each sample's top tension, once
    per node count in the batch (per block, those array operations cost a sixth of a cheap
    implicit block)."""

    def __init__(self, rows: int, n: int, winch: bool):
        self.r = np.zeros((rows, n, 3))
        self.v = np.zeros((rows, n, 3))
        self.ten = np.zeros((rows, n - 1))
        self.step = np.zeros(rows, dtype=np.int64)
        self.nodes = np.zeros(rows, dtype=np.int64) if winch else None
        self.top = np.zeros(rows) if winch else None

    def kernel(self, s1: int, cap: int) -> tuple:
        """The four arrays a stepper writes the samples of a block into (from row s1, cap
        rows)."""
        return (self.r[s1:s1 + cap], self.v[s1:s1 + cap], self.ten[s1:s1 + cap],
                self.step[s1:s1 + cap])

    def put(self, s1: int, ns: int, n: int) -> None:
        """A winch run's block: its ns samples at rows s1.. are of a line of n nodes."""
        if self.nodes is not None:
            self.nodes[s1:s1 + ns] = n

    def finish(self, ns: int) -> None:
        """A winch run's batch of ns samples: each row padded to the stream's nodes (the
        nodes on the drum at the vehicle node, their segments 0 N) and its top tension."""
        if self.nodes is None or ns == 0:
            return
        nodes = self.nodes[:ns]
        # runs of rows of one node count (a block's rows are consecutive): slices, not the
        # rows of each count gathered and scattered (~0.2 ms a batch of a payout turn)
        cuts = [0, *(np.flatnonzero(nodes[1:] != nodes[:-1]) + 1).tolist(), ns]
        for a, b in zip(cuts[:-1], cuts[1:]):
            n = int(nodes[a])
            self.r[a:b, n:] = self.r[a:b, n - 1:n]
            self.v[a:b, n:] = self.v[a:b, n - 1:n]
            self.ten[a:b, n - 1:] = 0.0
            self.top[a:b] = top_tension_at_vehicle(self.ten[a:b, :n - 1])


def _version() -> str:
    try:
        from towline import __version__
        return str(__version__)
    except Exception:  # pragma: no cover
        return "unknown"


# ----------------------------------------------------------------------------- results
@dataclass
class SimResult:
    """A finished (or stopped) run.

    status: lumped.stream.RunStatus (reason 'finished', 'converged', 'periodic', 'undamped',
      'blowup', 'interrupted' (Ctrl-C), 'terminated' (SIGTERM), 'error'); meta: RunMeta; samples: every sample as one SampleBlock (None if keep_samples
      was off); legs: LegReport per leg; t: final time (s); r, v: final node positions (m) and
      velocities (m/s), (N+1, 3); tension: final segment tensions (N); dt: s; steps: RK4 steps
      taken in this run (implicit stepper: sample-grid steps); wall_seconds: of this run;
      compile_seconds: of wall_seconds, the time spent compiling kernels (0 with a warm
      cache; towline.jit's count of numba compilations); stepper: 'rk4' | 'implicit'; stepper_stats
      (implicit, this run): steps, rejected, newton_failures, jacobians, rhs_evaluations;
      checkpoint_error: the one-line reason the checkpoint could not be written, or None;
      deployed_length_end: m, the cable's length in the water at the end (the winch's,
      lumped/winch.py; r, v, tension are then of the line as it is then)."""

    status: RunStatus
    meta: RunMeta
    samples: SampleBlock | None
    legs: list[LegReport]
    t: float
    r: np.ndarray
    v: np.ndarray
    tension: np.ndarray
    dt: float
    steps: int
    wall_seconds: float
    compile_seconds: float = 0.0
    stepper: str = "rk4"
    stepper_stats: dict[str, float] | None = None
    checkpoint_error: str | None = None
    deployed_length_end: float = math.nan

    def summary(self) -> dict[str, Any]:
        """A JSON-able summary (what `towline simulate --json` prints)."""
        return {"status": self.status.reason, "message": self.status.message,
                "t_end_s": self.t, "n_samples": self.status.n_samples, "dt_s": self.dt,
                "steps": self.steps, "wall_seconds": self.wall_seconds,
                "compile_seconds": self.compile_seconds,
                "segments": int(self.meta.model_options.get("segments",
                                                             self.meta.n_nodes - 1)),
                "segments_end": int(self.r.shape[0] - 1),
                "deployed_length_end_m": self.deployed_length_end,
                "stepper": self.stepper,
                "stepper_stats": self.stepper_stats,
                "legs": [lg.to_dict() for lg in self.legs]}


# ----------------------------------------------------------------------------- helpers
def top_tension_extrapolated(tension: np.ndarray) -> float:
    """Tension at the vehicle (N) from one sample's segment tensions (N,) (N): the one
    definition, lumped/series.py top_tension_at_vehicle."""
    return float(top_tension_at_vehicle(tension))


def _wrap(a):
    return (a + np.pi) % (2.0 * np.pi) - np.pi


def _system_from_dict(d: dict[str, Any]) -> System:
    return System.from_dict(d)


def _jsonable(x):
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, float) and math.isinf(x):
        return "inf" if x > 0 else "-inf"
    if isinstance(x, float) and math.isnan(x):
        return None
    if isinstance(x, np.generic):
        return x.item()
    return x


# ----------------------------------------------------------------------------- the run
def _options_ok(od: dict[str, Any]) -> bool:
    """The saved options are exactly this towline's LumpedOptions fields."""
    from dataclasses import fields

    return set(od) <= {f.name for f in fields(LumpedOptions)}


class Simulation:
    """A lumped-mass run of ``system`` along ``legs`` (default: lumped.path.default_legs).

    start: 'straight' (the vehicle is on a straight course before the first leg) or 'turn'
      (already on the tow's turn: system.tow's radius and direction).
    root: with start 'turn', start on this steady solution of the turn (1-based, by body
      radius; default the first).
    options: LumpedOptions.  compare: compute the steady solver's solutions for the legs that
      run until converged (for the summary and the overlay).
    scenario / scenario_name / scenario_text: for RunMeta (defaults: system.to_dict()).
    """

    def __init__(self, system: System, legs: Sequence[Leg] | None = None,
                 options: LumpedOptions | None = None, *, start: str = "straight",
                 speed0: float | None = None, compare: bool = True,
                 scenario: dict[str, Any] | None = None, scenario_name: str | None = None,
                 scenario_text: str | None = None, root: int | None = None,
                 _restart: dict[str, Any] | None = None):
        self.system = system
        self.options = options or LumpedOptions()
        if start not in ("straight", "turn"):
            raise InputError("path.start", start, "'straight' or 'turn'")
        self.start = start
        if root is not None:
            if isinstance(root, bool) or not isinstance(root, (int, np.integer)) or root < 1:
                raise InputError("path.root", root, "a whole number >= 1 (1 = the smallest "
                                 "body radius)")
            if start != "turn":
                raise InputError("path.root", root, "only with path.start = 'turn' (the root "
                                 "of the turn the run starts on)")
            if (options or LumpedOptions()).initial != "steady":
                raise InputError("path.root", root, "only with lumped.initial = 'steady'")
        self.root = None if root is None else int(root)
        self._scenario_given = scenario
        self.scenario_name = scenario_name
        self.scenario_text = scenario_text
        self.compare = compare
        tow = system.tow
        if _restart is not None:
            path = Path.from_dict(_restart["path"])
        else:
            legs = list(legs) if legs is not None else default_legs(tow)
            k0 = 0.0
            if start == "turn":
                if tow.straight:
                    raise InputError("path.start", start,
                                     "'straight' (the scenario's tow has no turn radius)")
                k0 = (1.0 if tow.turn == "port" else -1.0) / tow.turn_radius
            u0 = tow.speed if speed0 is None else float(speed0)
            path = Path(legs=legs, speed0=u0, curvature0=k0)
        umax = path.max_speed + system.current_speed
        self.disc = discretize(system, self.options, max_speed=3.0 * umax + 1e-9)
        self.length = system.cable.length
        # the legs as the run goes (lumped/legs.py): the path, the current leg, the reports
        self.itinerary = (Itinerary.restored(path, _restart["legs"], int(_restart["cur_leg"]),
                                             system=system, options=self.options)
                          if _restart is not None else
                          Itinerary.new(path, system=system, options=self.options))
        self._winch_plan()
        # the legs' references are of this line: its discretization's current, the winch's plan
        self.itinerary.disc, self.itinerary.winch = self.disc, self.winch
        o = self.options
        self.stepper = steppers.get(o.stepper)
        # the time grid (lumped/timegrid.py): t = t_origin + step dt, samples, blocks
        self.grid = (TimeGrid.from_arrays(_restart) if _restart is not None else
                     TimeGrid.for_run(self.stepper, o, self.disc.dt,
                                      min(self.itinerary.windows()), path.t_start))
        self.n = self.n_stream
        self.itinerary.check_output_interval(self.grid.output_interval)
        if self._scenario_given is not None:
            self.scenario = self._scenario_given
        else:  # SI, as resolved: the physics plus this run's [lumped] and [path]
            self.scenario = dict(system.to_dict(), lumped=self.options.to_dict(),
                                 path=dict(self.path.to_dict(), start=self.start))
        self._steady_initial = None
        if compare or (o.initial == "steady" and _restart is None):
            self._solve_steady(need_initial=(o.initial == "steady" and _restart is None))
        if _restart is not None:
            self.r = np.ascontiguousarray(_restart["r"])
            self.v = np.ascontiguousarray(_restart["v"])
            self.hist = Tracker.from_arrays(_restart)
            self._sampled0 = True
            self.ist = (np.ascontiguousarray(_restart["ist"], dtype=float)
                        if _restart.get("ist") is not None else None)
            if self.winch is not None:
                self.winch.restore(_restart["line_L0"], self.t_origin + self.step * self.dt)
        else:
            self.r, self.v = self._initial_state()
            self.hist = Tracker()
            self._sampled0 = False
            self.ist = None
        self.ist = self.stepper.state(self.ist, self.length, self.step_tol,
                                      self.r.shape[0], o)
        # the samples' derived columns for the legs' transient metrics (kept in checkpoints)
        self.traces = Traces.from_arrays(_restart or {})

    @property
    def step_tol(self) -> float:
        """The implicit stepper's local error tolerance in use: min(step_tol, tol / 10), so
        the stepper's own error (which varies with the step size) stays well below the
        convergence tolerance and cannot keep a leg from converging; tol / 10 no smaller
        than lumped/model.py MIN_STEP_TOL: a tiny --tol (1e-30: a run that never converges)
        asked 1e-31 of the length, below round-off, and Newton failed at every step size at
        t = 0."""
        return min(self.options.step_tol, max(0.1 * self.options.tol, MIN_STEP_TOL))

    # -- the time grid (lumped/timegrid.py TimeGrid) and the legs (lumped/legs.py Itinerary)
    @property
    def dt(self) -> float:
        """The time grid's step (s): RK4's step, the implicit stepper's sample grid."""
        return self.grid.dt

    @property
    def k_out(self) -> int:
        """Steps per sample."""
        return self.grid.k_out

    @property
    def block_steps(self) -> int:
        """Steps per block."""
        return self.grid.block_steps

    @property
    def t_origin(self) -> float:
        """The time of step 0 (s)."""
        return self.grid.t_origin

    @property
    def step(self) -> int:
        """The state's step on the time grid: its time is t_origin + step * dt."""
        return self.grid.step

    @step.setter
    def step(self, value: int) -> None:
        self.grid.step = value

    @property
    def path(self) -> Path:
        """The vehicle's path, with the ends of the legs that converged (lumped/path.py)."""
        return self.itinerary.path

    @property
    def legs(self) -> list[LegReport]:
        """Each leg's report."""
        return self.itinerary.reports

    @property
    def cur_leg(self) -> int:
        """The leg the state is on."""
        return self.itinerary.current

    @property
    def _refs(self) -> dict[int, Reference]:
        return self.itinerary.refs

    # -- the winch (lumped/winch.py)
    def _winch_plan(self) -> None:
        """The winch's bookkeeping (lumped/winch.py WinchRun), or none for a line of fixed
        length (then prm is the discretization's and nothing below changes)."""
        self.winch = None
        self.n_stream = self.disc.n_segments + 1
        if not WI.has_winch(self.path.legs):
            return
        if self.options.drag_point != "chord":
            # the arc stencil's weights follow the segment lengths, and the winch changes the
            # top segment's at every stage (lumped/winch.py apply)
            raise InputError("lumped.drag_point", self.options.drag_point,
                             "'chord' on a line paid out or hauled in by a winch")
        self.winch = WI.WinchRun(self.system, self.path, self.disc, self.options.damping_ratio)
        if self.winch.d_max > self.length:  # the dt limits of the longest line (its tension)
            umax = self.path.max_speed + abs(self.system.tow.current)
            self.disc = discretize(self.system, self.options, max_speed=3.0 * umax + 1e-9,
                                   max_tension=self.winch.max_tension())
        self.n_stream = self.winch.n_stream

    @property
    def prm(self) -> np.ndarray:
        """The kernels' packing of the line as it is (lumped/packing.py)."""
        return self.disc.prm if self.winch is None else self.winch.prm

    @property
    def line(self):
        """The line as it is (lumped/winch.py Line), None for a line of fixed length."""
        return None if self.winch is None else self.winch.line

    # -- set-up
    def _current_along(self) -> float:
        if self.options.current is None:
            return float(self.system.tow.current)
        return 0.0

    def _solve_steady(self, need_initial: bool):
        ea = self.disc.section_EA
        if need_initial:
            sol, res = steady_solution(self.system, ea, speed=self.path.speed0,
                                       curvature=self.path.curvature0,
                                       current=self._current_along()
                                       if self.path.curvature0 == 0.0 else 0.0)
            if sol is None:
                raise SolverError("no steady solution for the initial motion ("
                                  + res.message + "); use lumped.initial = 'hanging'")
            if self.root is not None:
                sols = sorted(res.solutions, key=lambda x: x.R0)
                if not 1 <= self.root <= len(sols):
                    raise InputError("path.root", self.root,
                                     f"a root from 1 to {len(sols)} (the steady solutions of "
                                     "the starting turn, by body radius)")
                sol = sols[self.root - 1]
            self._steady_initial = sol
        if self.compare:
            self.itinerary.solve_steady()

    def _initial_state(self) -> tuple[np.ndarray, np.ndarray]:
        n = self.disc.n_segments + 1
        t0 = self.t_origin
        vs = self.path.state(t0)
        s = node_arc_lengths(self.disc.prm)
        s[-1] = self.length
        if self.options.initial == "steady":
            r = self._equilibrium_start(vs)
            if r is None:
                xyz = self._steady_initial.shape_in_vehicle_frame(s)
                r = vehicle_frame_to_inertial(xyz, vs)
        else:
            lj = hanging_lengths(self.disc.prm)  # static equilibrium, lumped exactly
            z = np.concatenate([[0.0], np.cumsum(lj[::-1])])[::-1]  # height below vehicle
            r = np.zeros((n, 3))
            r[:, :] = vs[0:3]
            r[:, 1] -= z
        r[-1] = vs[0:3]
        v = rigid_velocities(r, self.path, t0)
        return np.ascontiguousarray(r), np.ascontiguousarray(v)

    def _equilibrium_start(self, vs) -> np.ndarray | None:
        """Inertial node positions of the lumped model's own discrete steady state for the
        motion before the first leg (lumped/equilibrium.py, Newton from the continuum
        solution, milliseconds): a run started from it has no start-up transient at all (the
        continuum shape is off by the O(1/N^2) lumping error, which rings the axial modes and
        settles over many revolutions).  None if Newton does not converge (then the
        continuum shape is used)."""
        from .equilibrium import equilibrium

        try:
            eq = equilibrium(self.system, options=self.options, speed=self.path.speed0,
                             curvature=self.path.curvature0, solution=self._steady_initial)
        except (SolverError, InputError):
            return None
        self.initial_equilibrium = eq
        r, _ = eq.state_at(vs)
        return r

    def meta(self) -> RunMeta:
        overlay = None
        for i, sol in self.itinerary.steady.items():
            if sol is not None and self.path.legs[i].kind == "turn":
                overlay = np.asarray(sol.shape_in_vehicle_frame(), dtype=float)
                break
        d = self.disc
        solver = {"stepper": STEPPER_NAMES[self.options.stepper],
                  "stepper_key": self.options.stepper, "dt": self.dt,
                  "dt_auto_limits": d.dt_limits, "dt_safety": self.options.dt_safety,
                  "output_interval": self.dt * self.k_out, "steps_per_sample": self.k_out,
                  "block_steps": self.block_steps, "tol": self.options.tol,
                  "windows": self.itinerary.windows(),
                  "max_time": self.options.max_time,
                  "stretch_limit": self.options.stretch_limit,
                  "initial": self.options.initial, "start": self.start}
        solver = self.stepper.solver_meta(solver, self.step_tol)
        mo = d.model_options()
        mo["damping_ratio"] = self.options.damping_ratio
        return RunMeta(scenario=_jsonable(self.scenario), model_options=_jsonable(mo),
                       solver=_jsonable(solver), version=_version(), n_nodes=self.n,
                       scenario_text=self.scenario_text, scenario_name=self.scenario_name,
                       steady_overlay=overlay,
                       legs=[dict(lg.to_dict(), t_start=_jsonable(self.path.leg_starts[i]))
                             for i, lg in enumerate(self.path.legs)])

    # -- samples
    def _make_block(self, steps, rr, vv, tt, nodes=None, top=None) -> SampleBlock:
        """The samples at the global steps (k,) from positions rr, velocities vv (k, n, 3)
        and tensions tt (k, n - 1); with a winch, rows already padded to the stream's nodes
        come with their node counts and top tensions (nodes, top: _Buffers)."""
        k = len(steps)
        t = self.t_origin + steps.astype(np.float64) * self.dt
        st = np.empty((k, 10))
        kap = np.empty(k)
        leg = np.empty(k, dtype=np.int64)
        path_eval(self.path.pieces, self.path.table, self.path.y0, t, st, kap, leg)
        vp = st[:, 0:3].copy()
        head = st[:, 9].copy()
        br = np.full(k, np.nan)
        lag = np.full(k, np.nan)
        cen = self.path.turn_centres()[leg]  # about the leg's turn centre, none when straight
        turn = np.isfinite(cen[:, 0])
        if np.any(turn):
            kt = np.array([lg.curvature for lg in self.path.legs])[leg[turn]]
            dn = rr[turn] - np.stack([cen[turn, 0], vp[turn, 1], cen[turn, 1]], axis=1)[:, None]
            br[turn] = np.hypot(dn[:, 0, 0], dn[:, 0, 2])
            # the paper's theta(l): angle about the centre from the body to the vehicle, summed
            # node to node along the cable (so it may exceed pi)
            th = np.arctan2(-dn[:, :, 2], dn[:, :, 0])
            lag[turn] = np.sign(kt) * np.sum(_wrap(np.diff(th, axis=1)), axis=1)
        depth = vp[:, 1] - rr[:, 0, 1]
        top = top_tension_at_vehicle(tt) if top is None else top.copy()
        nd = np.full(k, rr.shape[1], dtype=np.int64) if nodes is None else nodes.copy()
        if self.winch is not None:
            w = self.winch
            dl = w.deployed(t)
            rr, vv, tt = w.pad(rr, "last"), w.pad(vv, "last"), w.pad(tt, 0.0)
        else:
            dl = np.full(k, float(self.length))
        return SampleBlock(t=t, r=rr.copy(), v=vv.copy(), tension=tt.copy(), vehicle_pos=vp,
                           vehicle_vel=st[:, 3:6].copy(), vehicle_heading=head,
                           body_radius=br, body_depth=depth,
                           top_tension=top, lag_angle=lag,
                           convergence=np.full(k, np.nan), leg=leg, deployed_length=dl,
                           n_deployed=nd)

    def _vehicle_frame(self, r, vp, h):
        return frames.to_vehicle(r, vp, h)

    def _update(self, blk: SampleBlock, steps: np.ndarray):
        """History per sample; the convergence measure once per block, at its last history
        sample (convergence is decided only at block ends, so the decision is the same as
        with a measure at every sample; the stream's per-sample ``convergence`` holds the
        latest measure).  A measure costs O(window history x N): at every sample it was most
        of a run's wall time once the implicit stepper made the stepping cheap.  The measure
        and the leg's reference: lumped/convergence.py.  (A batch of blocks: _history once,
        then _add_history block by block.)"""
        self._add_history(blk, self._history(blk, steps), 0, len(blk))

    def _history(self, blk: SampleBlock, steps: np.ndarray) -> list[tuple]:
        """What the tracker takes of blk's samples, as arrays for all of them at once: per run
        of samples on one leg, (first and end index in blk, leg, indices of its history
        samples, their t, vehicle-frame nodes (lumped/frames.py), body radius, depth and top
        tension, their distances to the leg's roots or None: convergence.distances, the
        same arithmetic per sample as one at a time)."""
        k = len(blk)
        if k == 0:
            return []
        Xb = frames.to_vehicle_block(blk.r, blk.vehicle_pos, blk.vehicle_heading)
        leg = blk.leg
        cuts = [0] + [int(i) + 1 for i in np.flatnonzero(leg[1:] != leg[:-1])] + [k]
        runs = []
        for a, b in zip(cuts[:-1], cuts[1:]):
            li = int(leg[a])
            every = history_stride(self.itinerary.window(li), self.grid.output_interval)
            sel = a + np.flatnonzero(steps[a:b] % (self.k_out * every) == 0)
            t, X = blk.t[sel], Xb[sel]
            br, bd = blk.body_radius[sel], blk.body_depth[sel]
            d = None
            if len(sel) and self.path.legs[li].open_ended:
                # from the leg's constant motion on: measured against its reference
                has = t >= self.itinerary.steady_start(li) - 1e-9
                ref = self.itinerary.reference(li) if has.any() else None
                if ref is not None and ref.ok:
                    j = int(np.argmax(has))
                    ten = blk.tension[sel[j:]]
                    d = np.full((len(sel), len(ref.roots)), math.inf)
                    d[j:] = np.stack([distances(rt, X[j:], ten, br[j:], bd[j:], self.length)
                                      for rt in ref.roots], axis=1)
            runs.append((a, b, li, sel, t, X, br, bd, blk.top_tension[sel], d))
        return runs

    def _add_history(self, blk: SampleBlock, runs: list[tuple], s0: int, s1: int) -> None:
        """Samples s0..s1-1 of blk (one block) to the tracker (runs: _history of blk), leg
        by leg (a new leg: _leg_changed), and the measure at the block's last history
        sample."""
        pending = -1
        for a, b, li, sel, t, X, br, bd, tt, d in runs:
            if b <= s0 or a >= s1:
                continue
            a0, b0 = max(a, s0), min(b, s1)
            if li != self.cur_leg:
                self._leg_changed(li, float(blk.t[a0]))
                pending = -1
            blk.convergence[a0:b0] = self.hist.measure
            i0, i1 = np.searchsorted(sel, (a0, b0))
            if i1 > i0:
                self.hist.add_rows(t[i0:i1], X[i0:i1], br[i0:i1], bd[i0:i1], tt[i0:i1],
                                   None if d is None else d[i0:i1], self.itinerary.window(li))
                pending = int(sel[i1 - 1])
        if pending >= 0:
            li = self.cur_leg
            self.hist.evaluate(self.itinerary.steady_start(li), self.itinerary.window(li),
                               self.length,
                               self.options.tol)
            blk.convergence[pending:s1] = self.hist.measure

    def _leg_changed(self, li: int, t: float):
        """The samples reached leg li at time t (s): the legs switch (lumped/legs.py, the
        step tolerance back to step_tol), the convergence history starts afresh."""
        self.itinerary.switch(li, t, self.stepper, self.ist, self.step_tol)
        self.hist = Tracker()

    # -- checkpoint (file layout and checks: lumped/checkpoint.py)
    def save_checkpoint(self, file: str | FsPath) -> None:
        """Everything needed to continue this run exactly (.npz, written atomically; raises
        towline.errors.OutputError when it cannot be written).  The implicit stepper's
        carried state (step size, counters, last derivative) is saved whole as 'ist'."""
        info = {"version": CHECKPOINT_VERSION, "system": self.system.to_dict(),
                "scenario": _jsonable(self.scenario), "scenario_name": self.scenario_name,
                "options": self.options.to_dict(), "path": self.path.to_dict(),
                "legs": [lg.to_dict() for lg in self.legs], "start": self.start}
        arrays = dict(self.hist.to_arrays(self.n), **self.traces.to_arrays())
        write_checkpoint(file, _jsonable(info), dict(
            r=self.r, v=self.v, **self.grid.to_arrays(), cur_leg=np.array(self.cur_leg),
            **({"ist": self.ist} if self.ist is not None else {}),
            **({"line_L0": self.line.L0} if self.winch is not None else {}), **arrays))

    def _final_checkpoint(self, file) -> str | None:
        """Write the checkpoint at the end of a run: a second Ctrl-C / SIGTERM meanwhile is
        held back and dropped (the run is stopping already); a write that fails is returned
        as its one-line message (the run's result is kept), not raised."""
        try:
            with defer_sigint():
                self.save_checkpoint(file)
        except KeyboardInterrupt:
            return None
        except OutputError as e:
            return str(e)
        return None

    @classmethod
    def from_checkpoint(cls, file: str | FsPath, *, compare: bool = True,
                        **option_overrides) -> "Simulation":
        """Continue a saved run.  option_overrides may change max_time (default: the saved
        one or lumped.model.DEFAULT_MAX_TIME, whichever is later), tol, step_tol and
        settle_band; the physics, dt, output interval, path and convergence history come from
        the checkpoint.  A file that is not a usable checkpoint raises InputError ('--restart') in one line."""
        info, data = read_checkpoint(file)
        try:
            system = _system_from_dict(info["system"])
            od = dict(info["options"])
            od["current"] = tuple(od["current"]) if od.get("current") is not None else None
            saved_max = float(od.get("max_time", DEFAULT_MAX_TIME))
        except (InputError, KeyError, TypeError, ValueError) as e:
            raise InputError("--restart", str(file), "a towline checkpoint .npz file; its "
                             f"system is not valid ({type(e).__name__}: {e})") from None
        if not _options_ok(od):
            raise InputError("--restart", str(file), "a towline checkpoint .npz file; its "
                             "options are not this towline's lumped options")
        try:
            saved = LumpedOptions(**od)
        except InputError as e:
            raise InputError("--restart", str(file), "a towline checkpoint .npz file; its "
                             f"options are not valid ({e})") from None
        over = {k: v for k, v in option_overrides.items() if v is not None}
        if "max_time" not in over:  # a stop, not physics: go on by default
            over["max_time"] = max(saved_max, DEFAULT_MAX_TIME)
        opts = dataclasses.replace(saved, **over)  # a bad override names its own field
        rs = {"path": info["path"], "legs": info["legs"], "dt": data["dt"],
              "k_out": data["k_out"], "block_steps": data["block_steps"], "r": data["r"],
              "v": data["v"], "step": data["step"], "t_origin": data["t_origin"],
              "cur_leg": data["cur_leg"], "ist": data.get("ist"),
              "line_L0": data.get("line_L0")}
        rs.update({k: data[k] for k in data if k.startswith(("h_", "tr_"))})
        try:
            return cls(system, options=opts, start=info.get("start", "straight"),
                       compare=compare, scenario=info["scenario"],
                       scenario_name=info.get("scenario_name"), _restart=rs)
        except InputError as e:
            if e.field == "--restart":
                raise
            raise InputError("--restart", str(file), "a towline checkpoint .npz file; its "
                             f"settings are not valid ({e})") from None
        except (KeyError, TypeError, ValueError, IndexError) as e:
            raise InputError("--restart", str(file), "a towline checkpoint .npz file; its "
                             f"path or legs are not valid ({type(e).__name__}: {e})") from None

    def _decide_block_end(self, t_now: float) -> str:
        """At a block end: the current (open-ended) leg's verdict ('converged', or 'periodic'
        / 'undamped': lumped/convergence.py Tracker.verdict, the step tolerance tightened on a
        stall: lumped/legs.py), if any; then the leg's report is settled and the leg ends here
        (the path switches to the next leg).  Returns the verdict when that was the last leg,
        else ''."""
        o = self.options
        it = self.itinerary
        li = it.current
        lg, lr = self.path.legs[li], self.legs[li]
        verdict = ""
        if lg.open_ended and li not in self.path.leg_ends:
            verdict, off = self.hist.verdict(
                it.steady_start(li), it.window(li), self.length, o.tol,
                lambda: it.tighten_step_tol(t_now, self.stepper, self.ist, self.hist.measure))
            if off:
                lr.off_equilibrium = True
        if not verdict:
            return ""
        lr.converged = verdict == "converged"
        lr.t_converged = t_now
        blk, i = self._last
        settle(lr, self.hist, blk.sub(i, i + 1), it.refs.get(lr.index), tol=o.tol,
               length=self.length, kind=lg.kind, status=verdict)
        return verdict if it.end_current(t_now) else ""

    # -- run
    def run(self, sinks: Sequence[SampleSink] = (), *,
            progress: Callable[[dict[str, Any]], None] | None = None,
            checkpoint: str | FsPath | None = None, keep_samples: bool = True,
            raise_on_blowup: bool = False) -> SimResult:
        """Integrate until the last leg converges or ends, or max_time.  Every sink is opened
        once and closed exactly once (also on blow-up, error and KeyboardInterrupt)."""
        meta = self.meta()
        blocks: list[SampleBlock] = []
        n_samples = 0
        self._consistent = True  # the state, step count and history agree (between blocks)
        opened: list[SampleSink] = []
        status = RunStatus(reason="error", message="not started")
        wall0 = time.perf_counter()
        steps0 = self.step
        compile0 = compile_seconds()
        o = self.options
        cap = self.grid.samples_per_block
        # the most blocks in a batch (with a winch nodes go in or out between its blocks:
        # _step_blocks)
        nb = max(1, BATCH_SAMPLES // cap)

        # the sample buffers of a batch of nb blocks (with a winch: of the stream's nodes)
        buf = _Buffers(nb * cap, self.n_stream, self.winch is not None)
        ten = np.zeros(self.r.shape[0] - 1)
        ist0 = self.ist.copy() if self.ist is not None else None
        checkpoint_error = None

        def emit(blk):
            # every sink gets the block and the run counts it, or (Ctrl-C before) none does:
            # a SIGINT meanwhile is raised after, so the logs and the status agree
            nonlocal n_samples
            with defer_sigint():
                # the run's own record first: a checkpoint after a sink failure (disk full)
                # holds every sample of the state it continues from
                self.traces.add(blk)
                for s in opened:
                    s.write(blk)
                if keep_samples:
                    blocks.append(blk)
                n_samples += len(blk)

        try:
            for s in sinks:
                s.open(meta)
                opened.append(s)
            K.tensions(self.r, self.v, self.prm, ten)  # compiles (or loads the cache)
            if not self._sampled0:
                steps = np.array([self.step], dtype=np.int64)
                blk = self._make_block(steps, self.r[None], self.v[None], ten[None])
                self._update(blk, steps)
                emit(blk)
                self._sampled0 = True
            reason, message = "finished", ""
            self._consistent = True
            try:
                while True:
                    nsteps = self._next_block()
                    if nsteps <= 0:
                        if math.isinf(self.path.t_end) or self.path.t_end > o.max_time:
                            message = (f"reached max_time = {o.max_time:g} s before leg "
                                       f"{self.cur_leg + 1} converged")
                            t_now = self.t_origin + self.step * self.dt
                            if t_now > o.max_time * (1 + 1e-12):
                                message += (f" (stopped at the end of the stepper's block, "
                                            f"t = {t_now:g} s)")
                        break
                    # a batch of blocks (their steps, their samples to the history and the
                    # convergence decision at each block end, the samples to the sinks) is one
                    # piece: Ctrl-C or SIGTERM meanwhile is held to its end, so the state, the
                    # step count, the history and a checkpoint always agree
                    with defer_sigint():
                        self._consistent = False
                        wr = self.winch
                        if wr is not None:  # nodes in or out at the top, then a block that
                            # ends where the next one goes in or out
                            _, self.r, self.v, self.ist = wr.resize(
                                self.t_origin + self.step * self.dt, self.r, self.v,
                                self.ist, self.stepper)
                            nsteps = wr.steps(self.t_origin, self.step, nsteps, self.dt)
                        ends = self._step_blocks(nsteps, nb, cap, buf)
                        code, stop, kept = self._block_ends(ends, buf)
                        t_now = self.t_origin + self.step * self.dt
                        sink_error = None
                        if kept is not None:
                            try:
                                emit(kept)
                            except Exception as e:  # a sink failed (disk full): decided first
                                sink_error = e
                        self._consistent = True
                        if code != K.OK:
                            reason = "blowup"
                            message = self._blowup_message(code)
                            self.itinerary.void_after_blowup()
                            if sink_error is not None:
                                raise sink_error
                            break
                        if sink_error is not None:
                            raise sink_error
                        if stop:
                            lg = self.path.legs[self.cur_leg]
                            reason = stop
                            message = (f"leg {self.cur_leg + 1} ({lg.kind}) {stop} at "
                                       f"t = {t_now:.6g} s")
                            break
                    if progress is not None:
                        progress({"t": t_now, "measure": self.hist.measure, "tol": o.tol,
                                  "leg": self.cur_leg, "n_legs": len(self.path.legs),
                                  "leg_start": self.legs[self.cur_leg].t_start,
                                  "window": self.itinerary.window(self.cur_leg),
                                  "max_time": o.max_time})
            except KeyboardInterrupt as e:
                # a signal held to the end of a block that itself ended the run (blow-up,
                # convergence) does not change how the run ended
                if reason == "finished":
                    t_i = self.t_origin + self.step * self.dt
                    if isinstance(e, Terminated):
                        reason, message = "terminated", f"terminated (SIGTERM) at t = {t_i:.6g} s"
                    else:
                        reason, message = "interrupted", f"interrupted at t = {t_i:.6g} s"
            t_end = self.t_origin + self.step * self.dt
            if reason == "finished" and not message and not math.isinf(self.path.t_end):
                self.legs[self.cur_leg].t_end = t_end
            self.itinerary.finish(self.traces.columns(),
                                  parse_band(o.settle_band, "lumped.settle_band"), t_end,
                                  self.dt)
            status = RunStatus(reason=reason, message=message, t_end=t_end,
                               n_samples=n_samples, legs=[lg.to_dict() for lg in self.legs])
            if checkpoint is not None:
                checkpoint_error = self._final_checkpoint(checkpoint)
        except BaseException as e:
            if status.reason == "error":
                status = RunStatus(reason="error", message=f"{type(e).__name__}: {e}",
                                   t_end=self.t_origin + self.step * self.dt,
                                   n_samples=n_samples)
                if checkpoint is not None and self._consistent:
                    # a sink failed (disk full) between blocks: the state is whole, keep it
                    self._final_checkpoint(checkpoint)
            raise
        finally:
            errs = []
            for s in opened:
                try:
                    with defer_sigint():
                        s.close(status)
                except KeyboardInterrupt:  # a second Ctrl-C while the files are finished
                    pass
                except Exception as e:
                    errs.append(e)
            if errs and status.reason != "error":
                raise errs[0]
        ten = np.zeros(self.r.shape[0] - 1)
        K.tensions(self.r, self.v, self.prm, ten)
        res = SimResult(status=status, meta=meta,
                        samples=concat_blocks(blocks) if (keep_samples and blocks) else None,
                        legs=self.legs, t=status.t_end, r=self.r.copy(), v=self.v.copy(),
                        tension=ten.copy(), dt=self.dt, steps=self.step - steps0,
                        wall_seconds=time.perf_counter() - wall0,
                        compile_seconds=compile_seconds() - compile0,
                        stepper=o.stepper, stepper_stats=self._stats(ist0),
                        checkpoint_error=checkpoint_error,
                        deployed_length_end=(float(self.length) if self.winch is None else
                                             float(self.winch.deployed(status.t_end)[0])))
        if status.reason == "blowup" and raise_on_blowup:
            raise SolverError(status.message)
        return res

    def _next_block(self) -> int:
        """Steps of the next block (lumped/timegrid.py TimeGrid.next_block: cut at the path's
        end and, a fixed step, at max_time); <= 0 when the run stops here."""
        return self.grid.next_block(self.path.t_end, self.options.max_time,
                                    self.stepper.tol(self.ist) is not None)

    def _step_blocks(self, nsteps, nb, cap, buf: _Buffers) -> list[_BlockEnd]:
        """Step up to nb blocks, the first of nsteps steps, each one stepper call exactly as
        if its samples were handled before the next (its samples at the next cap rows of the
        buffers); stop early at a blow-up, where the run stops (_next_block), at the
        block the next leg starts in or after BATCH_SECONDS of wall time.  With a winch,
        nodes go in or out between two blocks of a batch as between batches (WinchRun.resize:
        the stepping is the same).  Returns each block's end (_BlockEnd: the state there,
        before a node goes in or out)."""
        ends: list[_BlockEnd] = []
        s1 = 0
        w0 = time.perf_counter()
        # a new leg resets the step tolerance (_leg_changed): the blocks after its start would
        # be void if it was tightened, so a batch ends at the block the next leg starts in
        starts = self.path.leg_starts[self.cur_leg + 1:self.cur_leg + 2]
        t_next = starts[0] if starts and math.isfinite(starts[0]) else math.inf
        while True:
            wr = self.winch
            code, done, ns = self.stepper.advance(
                self.r, self.v, self.t_origin, self.step, nsteps, self.dt, self.k_out,
                self.prm, self.path.pieces, self.path.table, self.path.y0,
                *buf.kernel(s1, cap), self.ist, None if wr is None else wr.wch)
            self.step += done
            if wr is not None:  # prm and the line at the state's time (at this block end)
                t_e = self.t_origin + self.step * self.dt
                wr.sync(t_e)
                buf.put(s1, ns, self.r.shape[0])
            s1 += ns
            ends.append(_BlockEnd(code, s1, self.step, self.r.copy(), self.v.copy(),
                                  None if self.ist is None else self.ist.copy(),
                                  None if wr is None else wr.snapshot()))
            if code != K.OK or len(ends) >= nb or time.perf_counter() - w0 > BATCH_SECONDS \
                    or self.t_origin + self.step * self.dt >= t_next:
                return ends
            nsteps = self._next_block()
            if nsteps <= 0:
                return ends
            if wr is not None:  # nodes in or out, then a block that ends where the next go
                # (at t_e: the step count is this block end's)
                _, self.r, self.v, self.ist = wr.resize(t_e, self.r, self.v, self.ist,
                                                        self.stepper)
                nsteps = wr.steps(self.t_origin, self.step, nsteps, self.dt)

    def _block_ends(self, ends, buf: _Buffers) -> tuple[int, str, SampleBlock | None]:
        """The samples of the stepped blocks (one SampleBlock), then block by
        block, with the state set to that block's end: its samples to the history, and at a
        block end the convergence decision (_decide_block_end).  A decision that changes how
        the run goes on (the run or the leg ends, the step tolerance changes) makes the blocks
        stepped after it void: the state stays at that block end, their samples are dropped.
        Returns (the last block's stepper code, the verdict that ends the run or '', the
        samples kept or None)."""
        ns = ends[-1].samples
        buf.finish(ns)
        steps = buf.step[:ns].copy()
        batch = (self._make_block(steps, buf.r[:ns], buf.v[:ns], buf.ten[:ns],
                                  None if buf.nodes is None else buf.nodes[:ns],
                                  None if buf.top is None else buf.top[:ns]) if ns else None)
        runs = self._history(batch, steps) if ns else []
        s0 = 0
        code, stop = K.OK, ""
        # with a winch and more than one block, the line of a block end (prm and the line:
        # WinchRun.restore_snapshot) is needed where a decision may rebuild the winch's plan
        # on it (an open-ended leg's end) and where the state stays, not at every end
        lines = self.winch is not None and len(ends) > 1
        restored = False
        for e in ends:
            self.r, self.v, self.ist, self.step, code = e.r, e.v, e.ist, e.step, e.code
            t_e = self.t_origin + self.step * self.dt
            restored = False
            path0, tol0 = self.path, self.stepper.tol(self.ist)
            if e.samples > s0:
                self._add_history(batch, runs, s0, e.samples)
                self._last = (batch, e.samples - 1)
            s0 = e.samples
            if code != K.OK:
                break
            if self.grid.at_block_end():
                if lines and self.path.legs[self.cur_leg].open_ended:
                    self.winch.restore_snapshot(e.winch, t_e)
                    restored = True
                stop = self._decide_block_end(t_e)
            if stop or self.path is not path0 or self.stepper.tol(self.ist) != tol0:
                break
        if lines and not restored:  # prm and the line at the end the state stays at
            self.winch.restore_snapshot(e.winch, t_e)
        if not s0:
            return code, stop, None
        return code, stop, batch if s0 == ns else batch.sub(0, s0)

    def _stats(self, ist0) -> dict[str, float] | None:
        return self.stepper.stats(self.ist, ist0)

    def _blowup_message(self, code: int) -> str:
        t = self.t_origin + self.step * self.dt
        d = self.disc
        lim = min(d.dt_limits.values())
        if self.ist is not None:
            what = self.stepper.blowup_what(code, self.options.stretch_limit)
            return (f"blow-up just after t = {t:.6g} s (the last good state): {what}; likely "
                    "cause: a slack cable snapping "
                    "taut or a path too violent for the cable; try a finite turn transition, "
                    "more segments, a smaller --step-tol or --stepper rk4. Samples up to that "
                    "time are kept.")
        what = self.stepper.blowup_what(code, self.options.stretch_limit)
        if self.dt > lim:
            cause = (f"dt = {self.dt:.4g} s is above the stability limit {lim:.4g} s for "
                     f"EA = {d.EA:.4g} N on segments of {d.L0:.4g} m (use --dt below it, "
                     "or leave --dt out for the automatic step)")
        else:
            cause = ("a slack cable snapping taut or a path too violent for the cable "
                     f"(dt = {self.dt:.4g} s is within the stability limit {lim:.4g} s); try "
                     "a finite turn transition, more segments or a smaller --dt")
        # the step that failed is the one after the last good state: name both ends (a
        # blow-up in the first step is not "at t = 0 s")
        return (f"blow-up at t = {t + self.dt:.6g} s (the step from {t:.6g} s; the last good "
                f"state is kept): {what}; likely cause: {cause}. "
                "Samples up to that time are kept.")


def simulate(system: System, legs: Sequence[Leg] | None = None,
             options: LumpedOptions | None = None, *, sinks: Sequence[SampleSink] = (),
             progress=None, checkpoint=None, **kw) -> SimResult:
    """One call: Simulation(system, legs, options, **kw).run(sinks, ...)."""
    return Simulation(system, legs, options, **kw).run(sinks, progress=progress,
                                                       checkpoint=checkpoint)


__all__ = ["Simulation", "SimResult", "LegReport", "simulate", "LumpedOptions", "Leg", "Path"]
