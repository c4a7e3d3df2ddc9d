"""The simulator's sample stream: what lumped/ hands to whoever listens (logs/, tests, API users).

The simulator never imports logs/; logs/ implements :class:`SampleSink`.

Frames and units (SI throughout)
--------------------------------
Inertial frame ``(x, y, z)``, right-handed, ``y`` up (the paper's elevation axis), origin where
the run starts.  Seen from above, a PORT turn (turn centre to port, the paper's Omega > 0) is
counter-clockwise.  The vehicle's heading ``h`` (rad) gives its forward direction
``(cos h, 0, -sin h)``, so ``h`` grows in a port turn.

Vehicle frame: origin at the vehicle, ``x`` forward, ``y`` up, ``z`` to starboard.  In a steady
turn the converged cable is fixed in this frame.

Node 0 is the body; node ``n_nodes - 1`` is on the vehicle.  Segment ``j`` joins nodes ``j`` and
``j + 1``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np


@dataclass(frozen=True, kw_only=True)
class RunMeta:
    """Fixed facts of one run, given to a sink once, before the first block.

    scenario:      the scenario as a JSON-able dict (SI values), as the command line resolved it.
    model_options: JSON-able dict of model options (drag laws, added-mass form, EA, damping...).
    solver:        JSON-able dict of solver settings (stepper, dt in s, output interval in s...).
    version:       towline's version string.
    n_nodes:       number of nodes (segments + 1).
    scenario_text: the scenario file's text, if the run came from a file (attached to logs).
    scenario_name: that file's name (or a preset's name).
    steady_overlay: optional (n, 3) array (m), the steady solver's cable shape in the vehicle
                   frame, for the leg that has one (a static overlay in the vehicle-frame view).
    legs:          JSON-able list describing the vehicle's legs in order (kind, start time...).
    """

    scenario: dict[str, Any]
    model_options: dict[str, Any]
    solver: dict[str, Any]
    version: str
    n_nodes: int
    scenario_text: str | None = None
    scenario_name: str | None = None
    steady_overlay: np.ndarray | None = None
    legs: list[dict[str, Any]] = field(default_factory=list)


@dataclass(frozen=True, kw_only=True)
class SampleBlock:
    """k consecutive output samples.  Arrays are owned by the block (sinks may keep them).

    t:               (k,) s, simulation time.
    r:               (k, n_nodes, 3) m, node positions, inertial frame.
    v:               (k, n_nodes, 3) m/s, node velocities, inertial frame.
    tension:         (k, n_nodes - 1) N, segment tensions (0 where slack).
    vehicle_pos:     (k, 3) m, inertial frame (equals r[:, -1]).
    vehicle_vel:     (k, 3) m/s.
    vehicle_heading: (k,) rad, see the module docstring.
    body_radius:     (k,) m, horizontal distance of the body from the centre of the current
                     leg's turn, the circle its rudder ramp leads to (NaN on a straight leg).
    body_depth:      (k,) m, depth of the body below the vehicle (positive down).
    top_tension:     (k,) N, tension at the vehicle (lumped/series.py).
    lag_angle:       (k,) rad, angle about the turn centre by which the body trails the vehicle
                     (NaN on a straight leg).
    convergence:     (k,) the convergence measure (dimensionless, relative to the cable length;
                     NaN until a full window of history exists).
    leg:             (k,) int, index of the vehicle's leg at each sample.
    deployed_length: (k,) m, the cable's unstretched length in the water (the winch's, when a
                     leg pays out or hauls in: lumped/winch.py; NaN if not given).
    n_deployed:      (k,) int, nodes in the water, the vehicle's included (default n_nodes).
                     Nodes from n_deployed on are still on the winch's drum: they sit at the
                     tow point (positions and velocities the vehicle's) and their segments
                     carry 0 N.
    """

    t: np.ndarray
    r: np.ndarray
    v: np.ndarray
    tension: np.ndarray
    vehicle_pos: np.ndarray
    vehicle_vel: np.ndarray
    vehicle_heading: np.ndarray
    body_radius: np.ndarray
    body_depth: np.ndarray
    top_tension: np.ndarray
    lag_angle: np.ndarray
    convergence: np.ndarray
    leg: np.ndarray
    deployed_length: np.ndarray | None = None
    n_deployed: np.ndarray | None = None

    def __post_init__(self):
        k = self.t.shape[0]
        if self.deployed_length is None:
            object.__setattr__(self, "deployed_length", np.full(k, np.nan))
        if self.n_deployed is None:
            object.__setattr__(self, "n_deployed", np.full(k, self.r.shape[1], dtype=np.int64))

    def __len__(self) -> int:
        return int(self.t.shape[0])

    def sub(self, a: int, b: int) -> "SampleBlock":
        """Samples a..b-1 (views of this block's arrays)."""
        return SampleBlock(**{f: getattr(self, f)[a:b] for f in _FIELDS})


@dataclass(frozen=True, kw_only=True)
class RunStatus:
    """How a run ended.  reason: 'finished', 'converged', 'blowup', 'interrupted' or 'error'.
    legs: the JSON-able report of each leg (lumped/legs.py LegReport.to_dict: settled
    state, steady reference, transient metrics), when the run got that far."""

    reason: str
    message: str = ""
    t_end: float = float("nan")
    n_samples: int = 0
    legs: list[dict[str, Any]] | None = None


class SampleSink(Protocol):
    """Consumer of the sample stream.  open() once, write() per block, close() exactly once,
    also when the run fails or is interrupted (the simulator guarantees it)."""

    def open(self, meta: RunMeta) -> None: ...

    def write(self, block: SampleBlock) -> None: ...

    def close(self, status: RunStatus) -> None: ...


SCALAR_FIELDS = ("body_radius", "body_depth", "top_tension", "lag_angle", "convergence")


_FIELDS = tuple(SampleBlock.__dataclass_fields__)


def concat_blocks(blocks: list[SampleBlock]) -> SampleBlock:
    """Join blocks along time (for in-memory results and readers)."""
    if not blocks:
        raise ValueError("concat_blocks: no blocks")
    names = SampleBlock.__dataclass_fields__.keys()
    return SampleBlock(**{k: np.concatenate([getattr(b, k) for b in blocks]) for k in names})
