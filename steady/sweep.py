"""Sweeps of the steady solution over one parameter, with the solution branches followed.

A sweep takes a raw scenario dict (towline.scenario), a parameter (a short name such as
'speed' or any 'section.field') and values (SI floats); it solves each point and links the
solutions of neighbouring points into branches by nearest (R0, depth), scaled by the cable
length.  SI throughout.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np

from towline.errors import InputError

from .solver import SolveOptions, SteadyResult, solve

#: short names -> (section, field)
PARAMS = {"speed": ("tow", "speed"), "radius": ("tow", "turn_radius"),
          "turn_radius": ("tow", "turn_radius"), "length": ("cable", "length"),
          "ks": ("cable", "ks")}


def resolve_param(name: str) -> tuple[str, str, str]:
    """(section, field, unit kind) of a sweep parameter: a short name (speed, radius, length,
    ks) or SECTION.FIELD of a numeric scenario field."""
    from towline.scenario import SCHEMA

    if name in PARAMS:
        sec, fld = PARAMS[name]
    elif "." in name:
        sec, fld = name.split(".", 1)
    else:
        raise InputError("--param", name, "one of " + ", ".join(PARAMS) + " or SECTION.FIELD")
    kind = SCHEMA.get(sec, {}).get(fld)
    if kind is None or kind in ("str",):
        raise InputError("--param", name, "a numeric scenario field (speed, radius, length, ks, "
                         "or SECTION.FIELD such as body.weight)")
    if kind == "number-or-str":
        kind = "dimensionless"
    return sec, fld, kind


_RANGE = re.compile(r"^([^:]+):([^:]+):([^:]+?)(?::(lin|log))?$")


def parse_values(text: str, kind: str, fieldname: str = "--values") -> np.ndarray:
    """Sweep values, SI: 'START:STOP:N' (N points, both ends; ':log' for geometric spacing) or
    a comma list 'A,B,C'.  Each value may carry a unit of the parameter's kind ('2kn:10kn:9')."""
    from towline.units import parse

    text = text.strip()
    m = _RANGE.match(text)
    if m:
        a = parse(m.group(1).strip(), kind, fieldname)
        b = parse(m.group(2).strip(), kind, fieldname)
        try:
            n = int(m.group(3))
        except ValueError:
            raise InputError(fieldname, text, "START:STOP:N with an integer N >= 2") from None
        if n < 2 or n > 100_000:
            raise InputError(fieldname, text, "START:STOP:N with 2 <= N <= 100000")
        if not (math.isfinite(a) and math.isfinite(b)):
            raise InputError(fieldname, text, "finite START and STOP")
        if m.group(4) == "log":
            if a <= 0 or b <= 0:
                raise InputError(fieldname, text, "START, STOP > 0 for ':log'")
            return np.geomspace(a, b, n)
        return np.linspace(a, b, n)
    parts = [t for t in text.split(",") if t.strip()]
    if not parts:
        raise InputError(fieldname, text, "START:STOP:N[:log] or a comma list of values")
    return np.array([parse(t.strip(), kind, fieldname) for t in parts], float)


@dataclass
class Branch:
    """A solution branch: indices into the sweep and the solution index at each."""

    id: int
    points: list[tuple[int, int]] = field(default_factory=list)  # (sweep index, solution index)


@dataclass
class SweepResult:
    param: str
    section: str
    field: str
    values: np.ndarray  # SI
    results: list[SteadyResult | None]  # None: the point's inputs were invalid
    errors: list[str | None]
    branches: list[Branch]

    def rows(self) -> list[dict[str, Any]]:
        out = []
        for i, (v, r, e) in enumerate(zip(self.values, self.results, self.errors)):
            if r is None:
                out.append({"value": float(v), "error": e, "n_solutions": 0, "solutions": []})
                continue
            out.append({"value": float(v), "n_solutions": len(r.solutions), "message": r.message,
                        "solutions": [s.to_dict(with_profile=False) for s in r.solutions]})
        return out

    def to_dict(self, with_profiles: bool = False) -> dict[str, Any]:
        d = {"param": self.param, "field": f"{self.section}.{self.field}",
             "values": [float(v) for v in self.values], "rows": self.rows(),
             "branches": [{"id": b.id, "points": [{"index": i, "solution": j,
                                                    "value": float(self.values[i]),
                                                    "R0": _f(self.results[i].solutions[j].R0),
                                                    "depth": self.results[i].solutions[j].depth}
                                                   for i, j in b.points]}
                          for b in self.branches]}
        if with_profiles:
            for row, r in zip(d["rows"], self.results):
                if r is not None:
                    for sd, s in zip(row["solutions"], r.solutions):
                        sd["profile"] = s.profile_grid.to_dict()
        return d


def _f(x):
    return None if not math.isfinite(x) else float(x)


def follow_branches(results: list[SteadyResult | None], scale: float) -> list[Branch]:
    """Link solutions of consecutive sweep points by nearest (R0, depth)/scale (greedy, each
    solution used once); a solution with no partner within 0.25 scale starts a new branch."""
    branches: list[Branch] = []
    open_: list[Branch] = []  # branches that reached the previous point
    for i, r in enumerate(results):
        sols = r.solutions if r is not None else []
        keys = [(0.0 if not math.isfinite(s.R0) else s.R0, s.depth) for s in sols]
        used: set[int] = set()
        nxt: list[Branch] = []
        pairs = []
        for b in open_:
            pi, pj = b.points[-1]
            ps = results[pi].solutions[pj]
            pk = (0.0 if not math.isfinite(ps.R0) else ps.R0, ps.depth)
            for j, k in enumerate(keys):
                dist = math.hypot(k[0] - pk[0], k[1] - pk[1]) / scale
                pairs.append((dist, id(b), j, b))
        pairs.sort(key=lambda t: (t[0], t[1], t[2]))
        taken: set[int] = set()
        for dist, bid, j, b in pairs:
            if bid in taken or j in used or dist > 0.25:
                continue
            b.points.append((i, j))
            taken.add(bid)
            used.add(j)
            nxt.append(b)
        for j in range(len(sols)):
            if j not in used:
                b = Branch(id=len(branches), points=[(i, j)])
                branches.append(b)
                nxt.append(b)
        open_ = nxt
    return branches


def run_sweep(raw: dict[str, Any], param: str, values: np.ndarray,
              options: SolveOptions | None = None,
              progress: Callable[[int], None] | None = None) -> SweepResult:
    """Solve the scenario raw (towline.scenario dict) at each value (SI) of param.  The base
    scenario is checked first (InputError); a point whose value is invalid for the model
    (e.g. a speed of 0 in a turn) is recorded with its error and the sweep goes on."""
    from towline.scenario import build_system, merge

    sec, fld, _kind = resolve_param(param)
    base = build_system(raw)  # the base case must be valid
    results: list[SteadyResult | None] = []
    errors: list[str | None] = []
    for i, v in enumerate(values):
        try:
            sc = build_system(merge(raw, {sec: {fld: float(v)}}))
        except InputError as e:
            results.append(None)
            errors.append(str(e))
        else:
            results.append(solve(sc.system, options))
            errors.append(None)
        if progress:
            progress(i)
    scale = base.system.cable.length
    return SweepResult(param=param, section=sec, field=fld, values=np.asarray(values, float),
                       results=results, errors=errors,
                       branches=follow_branches(results, scale))
