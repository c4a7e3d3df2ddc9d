"""The per-sample quantities a user reads off a run, derived from the sample stream
(lumped/stream.py SampleBlock): one definition for the summary, the transient metrics
(lumped/metrics.py), the exports (logs/export.py) and the plots.

Frames as in lumped/stream.py: inertial ``(x, y, z)`` with ``y`` up; the vehicle frame has
``x`` forward, ``y`` up, ``z`` to starboard, origin at the vehicle.  SI throughout.

Columns of :func:`derive` (each ``(k,)``; :data:`COLUMNS` gives unit kind and meaning):

=================  ======  ==========================================================
t                  s       simulation time
leg                -       index of the vehicle's leg (0-based)
vehicle_x/y/z      m       vehicle position, inertial
vehicle_speed      m/s     horizontal speed over ground, |(vx, vz)| (heave's vy not in it)
vehicle_heading    rad     heading (grows in a port turn)
vehicle_course     rad     direction of the horizontal velocity, atan2(-vz, vx), unwrapped
                           (the heading of every leg kind, a recorded track's included)
vehicle_turn_rate  rad/s   rate of turn d(course)/dt, central differences of the samples
                           (second order in the output interval; one-sided at the ends)
body_x/y/z         m       body position, inertial
body_fwd/up/stbd   m       body position in the vehicle frame (x forward, y up, z starboard)
body_depth         m       depth of the body below the vehicle (positive down)
layback            m       horizontal offset of the body behind the vehicle (-body_fwd)
lateral            m       horizontal offset of the body to starboard (body_stbd)
body_radius        m       horizontal distance of the body from the centre of the current
                           leg's turn (NaN on a straight leg, also while its rudder ramps)
top_tension        N       tension at the vehicle, :func:`top_tension_at_vehicle`
body_tension       N       tension of the body-end segment (0 when slack)
lag_angle          rad     angle about the turn centre by which the body trails (NaN straight)
cable_angle        rad     angle of the top segment below the horizontal at the vehicle
convergence        -       the convergence measure (fraction of the cable length; NaN until
                           a full window of the leg's history exists)
deployed_length    m       cable paid out, unstretched (the winch's, lumped/winch.py; the
                           cable length when no leg pays out or hauls in)
n_deployed         -       nodes in the water, the vehicle's included (the rest are on the
                           winch's drum, at the tow point)
=================  ======  ==========================================================
"""

from __future__ import annotations

import numpy as np

from . import frames
from .stream import SampleBlock

# column -> (unit kind of towline/units.py, description)
COLUMNS: dict[str, tuple[str, str]] = {
    "t": ("time", "simulation time"),
    "leg": ("dimensionless", "vehicle leg index (0-based)"),
    "vehicle_x": ("length", "vehicle position x, inertial"),
    "vehicle_y": ("length", "vehicle position y (up), inertial"),
    "vehicle_z": ("length", "vehicle position z, inertial"),
    "vehicle_speed": ("speed", "vehicle speed over ground (horizontal)"),
    "vehicle_heading": ("angle", "vehicle heading (grows in a port turn)"),
    "vehicle_course": ("angle", "vehicle course over ground (grows in a port turn)"),
    "vehicle_turn_rate": ("angular_speed", "vehicle rate of turn (> 0 to port)"),
    "body_x": ("length", "body position x, inertial"),
    "body_y": ("length", "body position y (up), inertial"),
    "body_z": ("length", "body position z, inertial"),
    "body_fwd": ("length", "body position forward of the vehicle, vehicle frame"),
    "body_up": ("length", "body position above the vehicle, vehicle frame"),
    "body_stbd": ("length", "body position to starboard of the vehicle, vehicle frame"),
    "body_depth": ("length", "body depth below the vehicle"),
    "layback": ("length", "horizontal offset of the body behind the vehicle"),
    "lateral": ("length", "horizontal offset of the body to starboard"),
    "body_radius": ("length", "body distance from the current turn centre (empty on straight "
                              "legs)"),
    "top_tension": ("force", "tension at the vehicle"),
    "body_tension": ("force", "tension of the body-end segment (0 = slack)"),
    "lag_angle": ("angle", "angle about the turn centre by which the body trails the vehicle"),
    "cable_angle": ("angle", "angle of the cable below the horizontal at the vehicle"),
    "convergence": ("dimensionless", "convergence measure (fraction of the cable length)"),
    "deployed_length": ("length", "deployed cable length (unstretched)"),
    "n_deployed": ("dimensionless", "nodes in the water (the vehicle's included)"),
}


def top_tension_at_vehicle(tension: np.ndarray) -> np.ndarray:
    """Tension at the vehicle (N) from segment tensions (..., N) (N).  A segment's tension
    lives at its midpoint, half a segment short of the vehicle; the linear extrapolation
    ``1.5 T_{N-1} - 0.5 T_{N-2}`` is second order in the segment length like the model and
    is what the continuum steady solver's T(l) is compared with.  Never below 0 (the cable
    carries no compression); one segment: its tension."""
    ten = np.asarray(tension, dtype=float)
    if ten.shape[-1] < 2:
        return ten[..., -1].copy()
    return np.maximum(1.5 * ten[..., -1] - 0.5 * ten[..., -2], 0.0)


def body_frame(r_body: np.ndarray, vehicle_pos: np.ndarray, heading: np.ndarray) -> np.ndarray:
    """(k, 3) body positions (m) in the vehicle frame from inertial (k, 3) positions
    (lumped/frames.py to_vehicle_block; heading (k,) rad)."""
    r = np.asarray(r_body, float)[:, None, :]
    return frames.to_vehicle_block(r, np.asarray(vehicle_pos, float), heading)[:, 0, :]


#: the per-sample quantities :func:`derive_from` needs: what a log must hold to give every
#: column of :func:`derive` (the body and vehicle positions, the vehicle's horizontal velocity
#: ``vehicle_vx``/``vehicle_vz`` (m/s), the body-end segment's tension, the cable angle at the
#: vehicle, and the block's own scalars)
INPUTS = ("t", "leg", "vehicle_x", "vehicle_y", "vehicle_z", "vehicle_vx", "vehicle_vz",
          "vehicle_heading", "body_x", "body_y", "body_z", "body_depth", "body_radius",
          "top_tension", "body_tension", "lag_angle", "cable_angle", "convergence",
          "deployed_length", "n_deployed")


def inputs(block: SampleBlock) -> dict[str, np.ndarray]:
    """The :data:`INPUTS` of every sample of ``block`` (SI, each ``(k,)``)."""
    r = block.r
    # the top segment in the water (nodes beyond n_deployed are on the drum, lumped/stream.py)
    top_i = np.asarray(block.n_deployed, dtype=np.int64) - 1
    rows = np.arange(r.shape[0])
    top = r[rows, top_i] - r[rows, top_i - 1]
    horiz = np.hypot(top[:, 0], top[:, 2])
    return {
        "t": block.t.astype(float), "leg": block.leg.astype(np.int64),
        "vehicle_x": block.vehicle_pos[:, 0], "vehicle_y": block.vehicle_pos[:, 1],
        "vehicle_z": block.vehicle_pos[:, 2],
        "vehicle_vx": block.vehicle_vel[:, 0], "vehicle_vz": block.vehicle_vel[:, 2],
        "vehicle_heading": block.vehicle_heading.astype(float),
        "body_x": r[:, 0, 0], "body_y": r[:, 0, 1], "body_z": r[:, 0, 2],
        "body_depth": block.body_depth.astype(float),
        "body_radius": block.body_radius.astype(float),
        "top_tension": block.top_tension.astype(float),
        "body_tension": block.tension[:, 0].astype(float),
        "lag_angle": block.lag_angle.astype(float),
        "cable_angle": np.arctan2(top[:, 1], horiz),
        "convergence": block.convergence.astype(float),
        "deployed_length": np.asarray(block.deployed_length, dtype=float),
        "n_deployed": np.asarray(block.n_deployed, dtype=np.int64),
    }


def derive_from(x) -> dict[str, np.ndarray]:
    """The columns of the module docstring from the :data:`INPUTS` ``x`` (a mapping of
    ``(k,)`` arrays, SI): the same numbers whether ``x`` comes from a sample block
    (:func:`inputs`) or from a log that stored them (logs/rrd_reader.py)."""
    t = np.asarray(x["t"], dtype=float)
    veh = np.stack([x["vehicle_x"], x["vehicle_y"], x["vehicle_z"]], axis=1)
    body = np.stack([x["body_x"], x["body_y"], x["body_z"]], axis=1)
    h = np.asarray(x["vehicle_heading"], dtype=float)
    vx, vz = np.asarray(x["vehicle_vx"], float), np.asarray(x["vehicle_vz"], float)
    X = body_frame(body, veh, h)
    course = np.unwrap(np.arctan2(-vz, vx))
    turn_rate = (np.gradient(course, t) if len(course) > 1
                 else np.full(len(course), np.nan))
    f = {k: np.asarray(x[k], dtype=float) for k in (
        "body_depth", "body_radius", "top_tension", "body_tension", "lag_angle", "cable_angle",
        "convergence")}
    return {
        "t": t, "leg": np.asarray(x["leg"]).astype(np.int64),
        "vehicle_x": veh[:, 0], "vehicle_y": veh[:, 1], "vehicle_z": veh[:, 2],
        "vehicle_speed": np.hypot(vx, vz), "vehicle_heading": h,
        "vehicle_course": course, "vehicle_turn_rate": turn_rate,
        "body_x": body[:, 0], "body_y": body[:, 1], "body_z": body[:, 2],
        "body_fwd": X[:, 0], "body_up": X[:, 1], "body_stbd": X[:, 2],
        "body_depth": f["body_depth"], "layback": -X[:, 0], "lateral": X[:, 2],
        "body_radius": f["body_radius"], "top_tension": f["top_tension"],
        "body_tension": f["body_tension"], "lag_angle": f["lag_angle"],
        "cable_angle": f["cable_angle"], "convergence": f["convergence"],
        "deployed_length": np.asarray(x["deployed_length"], dtype=float),
        "n_deployed": np.asarray(x["n_deployed"]).astype(np.int64),
    }


def derive(block: SampleBlock) -> dict[str, np.ndarray]:
    """The columns of the module docstring for every sample of ``block`` (SI)."""
    return derive_from(inputs(block))


#: the columns the transient metrics read (lumped/metrics.py KINDS, with t and leg)
TRACE_COLUMNS = ("t", "leg", "body_depth", "layback", "lateral", "body_radius", "top_tension",
                 "body_tension", "lag_angle", "cable_angle", "deployed_length")


class Traces:
    """The columns the transient metrics read, block by block: eleven numbers a sample, kept
    also when the run keeps no samples (a fraction of a sample block's node arrays)."""

    def __init__(self):
        self._parts: list[dict[str, np.ndarray]] = []

    def add(self, block: SampleBlock) -> None:
        d = derive(block)
        self._parts.append({k: d[k] for k in TRACE_COLUMNS})

    def columns(self) -> dict[str, np.ndarray]:
        if not self._parts:
            return {k: np.zeros(0, dtype=np.int64 if k == "leg" else float)
                    for k in TRACE_COLUMNS}
        if len(self._parts) > 1:
            self._parts = [{k: np.concatenate([p[k] for p in self._parts])
                            for k in TRACE_COLUMNS}]
        return dict(self._parts[0])

    def to_arrays(self, prefix: str = "tr_") -> dict[str, np.ndarray]:
        """For a checkpoint (.npz): ``prefix + column`` -> array."""
        return {prefix + k: v for k, v in self.columns().items()}

    @classmethod
    def from_arrays(cls, z, prefix: str = "tr_") -> "Traces":
        """From :meth:`to_arrays`' keys (a checkpoint without them: no earlier samples)."""
        out = cls()
        if all(prefix + k in z for k in TRACE_COLUMNS):
            out._parts = [{k: np.asarray(z[prefix + k]) for k in TRACE_COLUMNS}]
        return out
