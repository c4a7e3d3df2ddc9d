"""The time grid of a lumped-mass run (SI): steps, samples and blocks, and where a run stops.

    grid = TimeGrid.for_run(stepper, options, dt_auto, window_min, t_origin)
    grid.t                      # s, the state's time: t_origin + step * dt
    n = grid.next_block(path_end, max_time, adaptive)   # steps of the next block (<= 0: stop)

Layout (what a checkpoint keeps of it, lumped/checkpoint.py):

    dt           s      the step (RK4), or the sample grid (the implicit stepper's steps are
                        its own; it ends a step on every sample time)
    k_out        int    steps per sample (the output interval is k_out * dt)
    block_steps  int    steps per block, a multiple of k_out: about a twentieth of the
                        shortest convergence window (lumped/steppers/base.py block_steps)
    t_origin     s      the time of step 0
    step         int    the state's step: its time is t_origin + step * dt exactly

Exact restart: times are ``t_origin + step * dt`` with an integer step, never a sum of steps;
blocks end at multiples of ``block_steps``, and convergence is decided only there, so a run
restarted from a checkpoint written at a block end continues bit for bit like the
uninterrupted run.  The stepper chooses the grid (its ``grid``, lumped/steppers/); this module
only keeps and counts it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np


@dataclass
class TimeGrid:
    """The run's time grid and the state's place on it (module docstring: the layout)."""

    dt: float
    k_out: int
    block_steps: int
    t_origin: float
    step: int = 0

    @classmethod
    def for_run(cls, stepper, options, dt_auto: float, window_min: float,
                t_origin: float) -> "TimeGrid":
        """A new run's grid at step 0: the stepper's ``grid(options, dt_auto, window_min)``
        (dt_auto: the stability limit of the discretization, s; window_min: the shortest
        convergence window of the legs, s)."""
        dt, k_out, block_steps = stepper.grid(options, dt_auto, window_min)
        return cls(dt=dt, k_out=k_out, block_steps=block_steps, t_origin=t_origin)

    @classmethod
    def from_arrays(cls, d: Mapping[str, Any]) -> "TimeGrid":
        """The grid a checkpoint kept (its 0-d arrays dt, k_out, block_steps, t_origin, step)."""
        return cls(dt=float(d["dt"]), k_out=int(d["k_out"]), block_steps=int(d["block_steps"]),
                   t_origin=float(d["t_origin"]), step=int(d["step"]))

    def to_arrays(self) -> dict[str, np.ndarray]:
        """The checkpoint's arrays of the grid (lumped/checkpoint.py)."""
        return dict(step=np.array(self.step), t_origin=np.array(self.t_origin),
                    dt=np.array(self.dt), k_out=np.array(self.k_out),
                    block_steps=np.array(self.block_steps))

    @property
    def t(self) -> float:
        """The state's time (s)."""
        return self.t_origin + self.step * self.dt

    @property
    def output_interval(self) -> float:
        """Time between samples (s)."""
        return self.dt * self.k_out

    @property
    def samples_per_block(self) -> int:
        """The most samples one block writes (its sample buffers' rows)."""
        return self.block_steps // self.k_out + 2

    def at_block_end(self) -> bool:
        """The state is at a block end (where convergence is decided, checkpoints exact)."""
        return self.step % self.block_steps == 0

    def steps_until(self, t: float) -> int:
        """Whole steps from the state to time t (s), on the grid."""
        return int(math.floor((t - self.t_origin) / self.dt + 1e-9)) - self.step

    def next_block(self, path_end: float, max_time: float, adaptive: bool) -> int:
        """Steps of the next block: to the next multiple of block_steps, cut at the path's
        end (s, inf for none) and, for a fixed step, at max_time (s); <= 0 when the run stops
        here.  adaptive: the stepper chooses its own steps (it has a step tolerance)."""
        t_stop = min(max_time, path_end)
        n_left = self.steps_until(t_stop)
        if n_left <= 0:
            return n_left
        to_end = self.block_steps - self.step % self.block_steps
        if adaptive and max_time < path_end:
            # an adaptive stepper's steps depend on where a block ends: max_time inside a
            # block would cut a step the uninterrupted run does not cut, and a restart could
            # not continue it bit for bit.  So max_time stops at the end of the block it
            # falls in (the path's end still cuts).
            n_path = math.inf if math.isinf(path_end) else self.steps_until(path_end)
            return min(to_end, n_path)
        return min(to_end, n_left)


__all__ = ["TimeGrid"]
