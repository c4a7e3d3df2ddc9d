"""The steady solver (steady/solver.py) as the lumped model needs it: a like-for-like reference
(elastic cable with the lumped model's EA, Morison added mass) and initial states mapped from
its vehicle-frame shape to node positions and rigid-motion velocities (SI)."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from towline.steady.model import System, Tow

from . import frames
from .path import Path


_KEEP = object()


def reference_system(system: System, EA, *, speed: float, curvature: float,
                     current: float = 0.0, flow=_KEEP) -> System:
    """The system with cable EA set (N: one value, or one per section from the body up) and
    the tow replaced by the given motion (curvature 1/m, > 0 port; 0 straight).  flow: the
    [current] of a straight tow (steady/current.py Current, in the course's frame; default the
    system's own); in a turn there is none (the steady solver takes no current there)."""
    fl = system.current if flow is _KEEP else flow
    if curvature != 0.0:
        fl = None
    if curvature == 0.0:
        tow = Tow(speed=speed, current=current)
    else:
        tow = Tow(speed=speed, turn_radius=1.0 / abs(curvature),
                  turn="port" if curvature > 0 else "starboard")
    eas = [float(x) for x in EA] if np.ndim(EA) else [float(EA)] * max(1, len(system.sections))
    sections = tuple(replace(c, EA=e) for c, e in zip(system.sections, eas))
    return replace(system, cable=replace(system.cable, EA=eas[0]), tow=tow, sections=sections,
                   current=fl)


def steady_solution(system: System, EA: float, *, speed: float, curvature: float,
                    current: float = 0.0, near=None):
    """(Solution or None, SteadyResult) of the elastic, Morison-added-mass steady solver.
    With several solutions, the one whose body radius/depth is nearest ``near`` (R0, depth),
    else the first."""
    from towline.steady.solver import SolveOptions, solve

    sysr = reference_system(system, EA, speed=speed, curvature=curvature, current=current)
    res = solve(sysr, SolveOptions(added_mass="morison", elastic=True))
    if not res.solutions:
        return None, res
    sols = res.solutions
    if near is not None and len(sols) > 1:
        def dist(s):
            r0 = 0.0 if math.isnan(s.R0) else s.R0
            return abs(r0 - near[0]) + abs(s.depth - near[1])
        sols = sorted(sols, key=dist)
    return sols[0], res


def vehicle_frame_to_inertial(xyz: np.ndarray, vs: np.ndarray) -> np.ndarray:
    """(n, 3) vehicle-frame points (x fwd, y up, z starboard, origin at the vehicle) to inertial
    positions, given the vehicle state vs (path.Path.state)."""
    return frames.to_inertial(np.asarray(xyz, dtype=float), vs[0:3], float(vs[9]))


def rigid_velocities(r: np.ndarray, path: Path, t: float) -> np.ndarray:
    """Velocities (m/s) of points r moving rigidly with the vehicle at time t: a translation
    on a straight path, a rotation about the turn centre (Omega = U kappa about +y) in a turn."""
    vs = path.state(t)
    k = path.curvature_at(t)
    if k == 0.0:
        return np.repeat(vs[None, 3:6], r.shape[0], axis=0)
    om = path.speed_at(t) * k
    h = vs[9]
    c = vs[0:3] - frames.starboard(h) / k  # the turn's centre
    d = r - c
    v = np.zeros_like(r)
    v[:, 0] = om * d[:, 2]
    v[:, 2] = -om * d[:, 0]
    return v
