"""The current: uniform, or a profile of horizontal velocity against depth, for both models.

Convention (SI: m, m/s).  The current is the velocity of the water over the ground, in the
oceanographic sense: it flows TOWARD its direction.  Components in the frame of the vehicle's
initial course (the lumped model's inertial frame: x along the initial course, y up, z to its
starboard):

    along   m/s   toward the vehicle's initial course (x); today's ``tow.current`` (m/s against
                  the course) is ``along = -tow.current``
    across  m/s   toward the starboard side of that course (z)

Given as speed and direction, ``direction`` is the angle TOWARD which the water flows, clockwise
seen from above from the vehicle's initial course: 0 = with the course, 90 deg = toward
starboard, 180 deg = against the course.  The current is horizontal (no vertical component).

A profile is a table of rows (depth below the surface y = 0 (m, the tow point's height), along,
across), depths strictly increasing; between rows the components are linear in depth, above the
first row and below the last they are constant (the first and last rows' values).  One row, or
rows that are all equal, is a uniform current.

The table reaches the compiled models packed field-major in a float vector, ``k`` rows at offset
``o``:  ``tab[o + i]`` depth of row i (m), ``tab[o + k + i]`` along (m/s), ``tab[o + 2 k + i]``
across (m/s) (:meth:`Current.table`); :func:`flow_at` evaluates it (steady/equations.py p
beyond N_P, lumped/packing.py the profile block).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from towline.errors import InputError
from towline.jit import njit

N_COLS = 3  # depth, along, across


@njit(inline="always")
def flow_at(tab, o, k, depth):
    """(along, across) of the current (m/s, module doc) at depth (m below the surface) from the
    k-row table packed at tab[o:] (field-major: depths, along, across): linear between rows,
    constant beyond the first and last.  Equal rows give their value exactly (a + t 0 = a)."""
    if depth <= tab[o]:
        return tab[o + k], tab[o + 2 * k]
    if depth >= tab[o + k - 1]:
        return tab[o + 2 * k - 1], tab[o + 3 * k - 1]
    i = 0
    while tab[o + i + 1] < depth:
        i += 1
    d0 = tab[o + i]
    t = (depth - d0) / (tab[o + i + 1] - d0)
    a0 = tab[o + k + i]
    c0 = tab[o + 2 * k + i]
    return a0 + t * (tab[o + k + i + 1] - a0), c0 + t * (tab[o + 2 * k + i + 1] - c0)


@dataclass(frozen=True, kw_only=True)
class Current:
    """A current, uniform or a profile (module doc: frame, direction and units).

    depth: m below the surface, >= 0 and strictly increasing (one row: uniform);
    along, across: m/s at each depth, toward the initial course and toward its starboard."""

    depth: tuple
    along: tuple
    across: tuple

    def __post_init__(self):
        n = len(self.depth)
        if n < 1:
            raise InputError("current.profile", [], "at least one row [depth, ...]")
        for name in ("along", "across"):
            if len(getattr(self, name)) != n:
                raise InputError(f"current.{name}", list(getattr(self, name)),
                                 f"{n} values, one per depth")
        for i in range(n):
            for name, unit in (("depth", "m"), ("along", "m/s"), ("across", "m/s")):
                v = getattr(self, name)[i]
                if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                    raise InputError(f"current.profile[{i}].{name}", v,
                                     f"a finite number ({unit})")
            if self.depth[i] < 0.0:
                raise InputError(f"current.profile[{i}].depth", self.depth[i],
                                 "a depth >= 0 (m below the surface)")
            if i > 0 and not self.depth[i] > self.depth[i - 1]:
                raise InputError(f"current.profile[{i}].depth", self.depth[i],
                                 f"a depth > the row above's {self.depth[i - 1]:g} m "
                                 "(depths strictly increasing)")
        for name in ("depth", "along", "across"):
            object.__setattr__(self, name, tuple(float(x) for x in getattr(self, name)))

    @classmethod
    def uniform_of(cls, along: float, across: float = 0.0) -> "Current":
        return cls(depth=(0.0,), along=(along,), across=(across,))

    @property
    def uniform(self) -> bool:
        """The same velocity at every depth."""
        return len(set(self.along)) == 1 and len(set(self.across)) == 1

    @property
    def along_course(self) -> bool:
        """No component across the initial course at any depth."""
        return all(c == 0.0 for c in self.across)

    @property
    def max_speed(self) -> float:
        """The largest speed of the current at any depth (m/s)."""
        return max(math.hypot(a, b) for a, b in zip(self.along, self.across))

    def describe(self, speed=lambda v: f"{v:.4g} m/s", length=lambda x: f"{x:.4g} m") -> str:
        """A few words: 'current 0.5 m/s toward 180 deg' or a profile's end rows (speed,
        length: formatters of an SI value with its unit)."""
        def row(i):
            a, b = self.along[i], self.across[i]
            d = math.degrees(math.atan2(b, a)) % 360.0
            return f"{speed(math.hypot(a, b))} toward {d:.4g} deg"
        if self.uniform:
            return f"current {row(0)}"
        k = len(self.depth) - 1
        return (f"current profile of {k + 1} rows: {row(0)} at {length(self.depth[0])} to "
                f"{row(k)} at {length(self.depth[k])} deep")

    def at(self, depth) -> tuple[np.ndarray, np.ndarray]:
        """(along, across) (m/s) at depths (m), as the compiled models evaluate it."""
        d = np.atleast_1d(np.asarray(depth, dtype=float))
        tab = self.table()
        k = len(self.depth)
        out = np.array([_flow_at_py(tab, 0, k, float(x)) for x in d])
        return out[:, 0], out[:, 1]

    def table(self) -> np.ndarray:
        """The packed table (module doc), 3 k floats."""
        return np.array(self.depth + self.along + self.across, dtype=float)

    def rotated(self, heading: float) -> "Current":
        """The same current in the frame of a course at heading (rad from the initial course,
        > 0 to port, lumped/path.py): components along that course and to its starboard."""
        if heading == 0.0:
            return self
        c, s = math.cos(heading), math.sin(heading)
        # course f = (cos h, 0, -sin h), its starboard (sin h, 0, cos h) in (x, y, z)
        al = tuple(a * c - b * s for a, b in zip(self.along, self.across))
        ac = tuple(a * s + b * c for a, b in zip(self.along, self.across))
        return Current(depth=self.depth, along=al, across=ac)

    def to_dict(self) -> dict[str, Any]:
        return {"depth": list(self.depth), "along": list(self.along),
                "across": list(self.across)}


_flow_at_py = flow_at.py_func

__all__ = ["Current", "flow_at", "N_COLS"]
