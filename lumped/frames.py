"""The vehicle frame and the inertial frame (SI), in one place.

Inertial: x east-like (the initial course), y up, z to starboard of the initial course.
Vehicle frame at heading h (rad, the path's vs[9]): origin at the vehicle's attachment point,
x forward (cos h, 0, -sin h), y up, z starboard (sin h, 0, cos h).  Every conversion between
the two goes through here (lumped/steady_link.py, lumped/simulate.py, lumped/convergence.py,
lumped/equilibrium.py, lumped/series.py, logs/rerun_sink.py, validation).  (The steady
solver's own rotation of a current to a course, steady/current.py ``Current.rotated``, is the
same rotation below the lumped package, which steady does not import.)"""

from __future__ import annotations

import math

import numpy as np


def forward(h: float) -> np.ndarray:
    """(3,) the vehicle frame's x axis (forward) in inertial components, at heading h (rad)."""
    return np.array([math.cos(h), 0.0, -math.sin(h)])


def starboard(h: float) -> np.ndarray:
    """(3,) the vehicle frame's z axis (starboard) in inertial components, at heading h
    (rad); a port turn's centre is at -starboard(h) / curvature from the vehicle."""
    return np.array([math.sin(h), 0.0, math.cos(h)])


def to_vehicle(r: np.ndarray, origin: np.ndarray, h: float) -> np.ndarray:
    """(n, 3) inertial points r (m) -> the vehicle frame at origin (3,) and heading h."""
    d = r - origin[None, :]
    c, s = math.cos(h), math.sin(h)
    X = np.empty_like(d)
    X[:, 0] = d[:, 0] * c - d[:, 2] * s
    X[:, 1] = d[:, 1]
    X[:, 2] = d[:, 0] * s + d[:, 2] * c
    return X


def to_vehicle_block(r: np.ndarray, origin: np.ndarray, h: np.ndarray) -> np.ndarray:
    """(k, n, 3) inertial points r (m) of k samples -> each sample's vehicle frame, at origin
    (k, 3) and heading h (k,): to_vehicle for a whole sample block in one array operation,
    with the same floating-point operations per sample (bit-identical to k calls)."""
    d = r - origin[:, None, :]
    c = np.array([math.cos(x) for x in h])[:, None]
    s = np.array([math.sin(x) for x in h])[:, None]
    X = np.empty_like(d)
    X[:, :, 0] = d[:, :, 0] * c - d[:, :, 2] * s
    X[:, :, 1] = d[:, :, 1]
    X[:, :, 2] = d[:, :, 0] * s + d[:, :, 2] * c
    return X


def to_inertial(X: np.ndarray, origin: np.ndarray, h: float) -> np.ndarray:
    """(n, 3) vehicle-frame points X (m) -> inertial, the vehicle at origin (3,), heading h."""
    return origin[None, :] + rotate_to_inertial(X, h)


def rotate_to_inertial(X: np.ndarray, h: float) -> np.ndarray:
    """(n, 3) vehicle-frame vectors (velocities, offsets) -> inertial components."""
    c, s = math.cos(h), math.sin(h)
    out = np.empty_like(X)
    out[:, 0] = X[:, 0] * c + X[:, 2] * s
    out[:, 1] = X[:, 1]
    out[:, 2] = X[:, 2] * c - X[:, 0] * s
    return out
