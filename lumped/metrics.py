"""Transient metrics of one leg: what a turn does to the tow, from a leg's time history.

Pure functions over arrays (SI: s, m, N, rad); no I/O, no simulator.  The histories are the
columns of lumped/series.py for the samples of one leg::

    from towline.lumped.metrics import leg_metrics, parse_band
    m = leg_metrics(t, {"body_depth": depth, "top_tension": top, ...}, settled=True,
                    band=parse_band("2%"), steady={"body_depth": 270.4}, t_start=0.0)
    m.quantities["body_depth"].max, m.quantities["body_depth"].t_max
    m.quantities["body_depth"].overshoot, m.quantities["body_depth"].settle_time
    m.to_dict()

Definitions (per quantity ``x(t)`` over the leg's samples ``t_0 .. t_end``):

* start / end: ``x(t_0)`` and ``x(t_end)``.  On a leg that settled (ran until converged),
  the settled value is ``x_s = x(t_end)``; a fixed-duration leg (``angle`` or ``duration``)
  has no settled value: it reports ``end - steady``, how far from its own steady state (the
  steady solver's, for the leg's final motion) it ended.
* extremes: max and min of the samples and the sample times where they occur.
* overshoot (settled legs): how far ``x`` went beyond ``x_s`` on the far side from the start,
  ``max(x) - x_s`` when ``x_s > x(t_0)``, else ``x_s - min(x)`` (never below 0), in the
  quantity's unit and in % of the change ``|x_s - x(t_0)|``.
* settling time into a band (settled legs): the time from the leg's start until ``x`` enters
  ``|x - x_s| <= w`` for the last time (linear interpolation between the samples around the
  crossing), with ``w`` either absolute (``5m``: length quantities only) or a fraction of the
  change (``2%``, the control engineers' default).  0 when the leg never left the band.
  The band is never narrower than the run's resolution (``resolution``: for a simulation, its
  convergence tolerance: ``tol`` of the cable length for lengths, ``tol`` rad for angles,
  ``tol`` of the largest top tension for forces): a leg that starts on its settled state
  changes by round-off only, and 2 % of that is no band.  A change within the resolution is
  no change: its overshoot has no percentage.
* body-end slack: the body-end segment's tension is 0 at some sample (a slack cable at the
  body: the peaks of body tension there mean snatch loads).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from typing import Any, Mapping

import numpy as np

from towline.errors import InputError
from towline.units import SI_UNIT, parse

# quantity -> unit kind (towline/units.py)
KINDS = {"body_depth": "length", "layback": "length", "lateral": "length",
         "body_radius": "length", "top_tension": "force", "body_tension": "force",
         "lag_angle": "angle", "cable_angle": "angle",
         # the winch's (lumped/winch.py): only in a run whose legs pay out or haul in
         "deployed_length": "length"}
#: the quantities whose overshoot and settling are reported
SETTLING = ("body_depth", "layback", "lateral", "body_radius", "top_tension", "body_tension")
DEFAULT_BAND = "2%"
#: the per-quantity fields of LegMetrics.columns
COLUMN_FIELDS = ("end", "max", "t_max", "min", "t_min", "overshoot", "overshoot_percent",
                 "settle_time", "end_minus_steady")


def _jsonable(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def _unjson(x) -> float:
    return math.nan if x is None else float(x)


@dataclass(frozen=True, kw_only=True)
class SettleBand:
    """A settling band: ``value`` m (absolute, length quantities only) or, with ``relative``,
    a fraction of the change between the leg's start and settled values."""

    value: float
    relative: bool

    def __post_init__(self):
        if not (math.isfinite(self.value) and self.value > 0) or (self.relative and
                                                                   self.value >= 1.0):
            raise InputError("settle band", self.value,
                             "a length > 0 (e.g. 5m) or a percentage in (0, 100) (e.g. 2%)")

    def width(self, kind: str, change: float) -> float:
        """Half-width of the band (the quantity's SI unit) for a quantity of unit kind
        ``kind`` whose value changed by ``change``; NaN where the band does not apply."""
        if self.relative:
            w = self.value * abs(change)
            return w if w > 0 else math.nan
        return self.value if kind == "length" else math.nan

    def describe(self) -> str:
        return (f"{100 * self.value:g} % of the change" if self.relative
                else f"{self.value:g} m")

    def to_dict(self) -> dict[str, Any]:
        return {"value": self.value, "relative": self.relative, "text": self.describe()}


_PCT = re.compile(r"^\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*%\s*$")


def parse_band(text: Any, field: str = "--settle-band") -> SettleBand:
    """``'5m'`` (any length unit of towline/units.py: ``15ft``) or ``'2%'``.  A bare number
    is refused (is it metres or percent?).  Raises InputError naming ``field``."""
    want = "a length such as 5m or 15ft, or a percentage of the change such as 2%"
    if isinstance(text, SettleBand):
        return text
    if not isinstance(text, str):
        raise InputError(field, text, want)
    m = _PCT.match(text)
    if not m and not re.search(r"[A-Za-z]", text):
        raise InputError(field, text, want + " (a bare number has no unit)")
    try:
        if m:
            return SettleBand(value=float(m.group(1)) / 100.0, relative=True)
        return SettleBand(value=parse(text, "length", field), relative=False)
    except InputError:
        raise InputError(field, text, want) from None


@dataclass(frozen=True, kw_only=True)
class Quantity:
    """One quantity over one leg (its SI unit in ``unit``; times in s, ``t_max``/``t_min``
    absolute, ``settle_time`` from the leg's start).  NaN where not defined."""

    name: str
    unit: str
    start: float
    end: float
    max: float
    t_max: float
    min: float
    t_min: float
    settled: float = math.nan
    overshoot: float = math.nan
    overshoot_percent: float = math.nan
    band: float = math.nan
    settle_time: float = math.nan
    steady: float = math.nan
    end_minus_steady: float = math.nan

    @property
    def end_minus_steady_percent(self) -> float:
        return (100.0 * self.end_minus_steady / abs(self.steady)
                if math.isfinite(self.steady) and self.steady != 0 else math.nan)

    def to_dict(self) -> dict[str, Any]:
        d: dict[str, Any] = {"unit": self.unit}
        for k in ("start", "end", "max", "t_max", "min", "t_min", "settled", "overshoot",
                  "overshoot_percent", "band", "settle_time", "steady", "end_minus_steady",
                  "end_minus_steady_percent"):
            d[k] = _jsonable(getattr(self, k))
        return d

    @classmethod
    def from_dict(cls, name: str, d: Mapping[str, Any]) -> "Quantity":
        kw = {k: _unjson(v) for k, v in d.items() if k not in ("unit",
                                                             "end_minus_steady_percent")}
        return cls(name=name, unit=d.get("unit", ""), **kw)


@dataclass(frozen=True, kw_only=True)
class LegMetrics:
    """The transient answers of one leg.

    t_start, t_end: s, the leg's start and end (t_from: first sample used; later than t_start
      when the run was restarted part way through the leg).  settled: the leg ran until
      converged and converged.  band: the SettleBand used.  quantities: name -> Quantity.
    body_slack: the body-end segment went slack; t_slack: first time (s), slack_time: s in
      total (sum of sample intervals with 0 tension).
    message: one line, e.g. why a leg has no settled values."""

    t_start: float
    t_end: float
    t_from: float
    n_samples: int
    settled: bool
    band: SettleBand
    quantities: dict[str, Quantity] = field(default_factory=dict)
    body_slack: bool = False
    t_slack: float = math.nan
    slack_time: float = 0.0
    message: str = ""

    def to_dict(self) -> dict[str, Any]:
        return {"t_start": _jsonable(self.t_start), "t_end": _jsonable(self.t_end),
                "t_from": _jsonable(self.t_from), "n_samples": self.n_samples,
                "settled": self.settled, "band": self.band.to_dict(),
                "body_slack": self.body_slack, "t_slack": _jsonable(self.t_slack),
                "slack_time": _jsonable(self.slack_time), "message": self.message,
                "quantities": {k: q.to_dict() for k, q in self.quantities.items()}}

    def columns(self, prefix: str = "") -> dict[str, float]:
        """Flat SI columns for a table (study rows): ``<prefix><quantity>_<field>`` for
        end, max, t_max, min, t_min (times from the leg's start), overshoot,
        overshoot_percent, settle_time, end_minus_steady; NaN where not defined."""
        out: dict[str, float] = {}
        for name in KINDS:
            q = self.quantities.get(name)
            for f in COLUMN_FIELDS:
                v = math.nan if q is None else getattr(q, f)
                if f in ("t_max", "t_min"):
                    v -= self.t_start
                out[f"{prefix}{name}_{f}"] = float(v)
        out[prefix + "body_slack"] = float(self.body_slack)
        return out

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> "LegMetrics":
        b = d["band"]
        return cls(t_start=_unjson(d["t_start"]), t_end=_unjson(d["t_end"]),
                   t_from=_unjson(d["t_from"]), n_samples=int(d["n_samples"]),
                   settled=bool(d["settled"]),
                   band=SettleBand(value=b["value"], relative=b["relative"]),
                   body_slack=bool(d["body_slack"]), t_slack=_unjson(d["t_slack"]),
                   slack_time=_unjson(d["slack_time"]), message=d.get("message", ""),
                   quantities={k: Quantity.from_dict(k, q)
                               for k, q in d["quantities"].items()})


def settle_time(t: np.ndarray, x: np.ndarray, target: float, width: float) -> float:
    """Time (s, absolute) after which ``|x - target| <= width`` holds to the end of the
    samples: the last exit from the band, crossing interpolated linearly.  ``t[0]`` if it
    never left; NaN if the last sample is outside or ``width`` is not finite."""
    if not math.isfinite(width) or len(t) == 0:
        return math.nan
    e = np.abs(x - target) - width
    out = np.nonzero(~(e <= 0))[0]  # outside (NaN counts as outside)
    if len(out) == 0:
        return float(t[0])
    j = int(out[-1])
    if j == len(t) - 1:
        return math.nan
    ej, ek = e[j], e[j + 1]
    if not math.isfinite(ej):
        return float(t[j + 1])
    return float(t[j] + (t[j + 1] - t[j]) * ej / (ej - ek))


def quantity(name: str, t: np.ndarray, x: np.ndarray, *, settled: bool, band: SettleBand,
             steady: float = math.nan, kind: str | None = None,
             t_start: float | None = None, resolution: float = 0.0) -> Quantity | None:
    """The metrics of one quantity (samples ``x`` at times ``t``, SI; the settling time from
    ``t_start``, default the first sample); None if no sample of ``x`` is finite (e.g. the
    radius on a straight leg).  ``resolution`` (SI, >= 0): the smallest change that counts
    and the narrowest settling band (module doc)."""
    kind = kind or KINDS.get(name, "dimensionless")
    ok = np.isfinite(x)
    if not np.any(ok):
        return None
    tt, xx = t[ok], x[ok]
    imax, imin = int(np.argmax(xx)), int(np.argmin(xx))
    start, end = float(xx[0]), float(xx[-1])
    kw: dict[str, Any] = {}
    if settled and name in SETTLING:
        change = end - start
        if abs(change) > resolution:
            over = float(xx[imax]) - end if change > 0 else end - float(xx[imin])
            over = max(over, 0.0)
            kw.update(overshoot=over, overshoot_percent=100.0 * over / abs(change))
        else:  # no change (within the resolution): how far it went either way, no percentage
            kw.update(overshoot=max(float(xx[imax]) - end, end - float(xx[imin]), 0.0))
        w = band.width(kind, change)
        if resolution > 0.0 and (math.isfinite(w) or band.relative):
            w = max(w, resolution) if math.isfinite(w) else resolution
        t0 = float(t[0]) if t_start is None else float(t_start)
        kw.update(settled=end, band=w, settle_time=settle_time(tt, xx, end, w) - t0)
    if math.isfinite(steady):
        kw.update(steady=float(steady), end_minus_steady=end - float(steady))
    return Quantity(name=name, unit=SI_UNIT[kind], start=start, end=end,
                    max=float(xx[imax]), t_max=float(tt[imax]), min=float(xx[imin]),
                    t_min=float(tt[imin]), **kw)


def leg_metrics(t: np.ndarray, series: Mapping[str, np.ndarray], *, settled: bool,
                band: SettleBand, steady: Mapping[str, float] | None = None,
                t_start: float | None = None, t_end: float | None = None,
                message: str = "", resolution: Mapping[str, float] | None = None
                ) -> LegMetrics:
    """The metrics of one leg from its samples: ``t`` (k,) s and ``series`` name -> (k,)
    arrays (SI; names of :data:`KINDS`, others ignored; ``body_tension`` also gives the
    slack flag).  ``settled``: the leg converged (its last sample is the settled state).
    ``steady``: the steady state of the leg's final motion (name -> SI value) if known.
    t_start / t_end: the leg's (default: first / last sample time).  ``resolution``: unit
    kind (``length``, ``force``, ``angle``) -> the run's resolution in it (module doc; none
    by default)."""
    t = np.asarray(t, dtype=float)
    steady = steady or {}
    resolution = resolution or {}
    qs: dict[str, Quantity] = {}
    for name in KINDS:
        if name in series:
            q = quantity(name, t, np.asarray(series[name], dtype=float), settled=settled,
                         band=band, steady=steady.get(name, math.nan), t_start=t_start,
                         resolution=resolution.get(KINDS[name], 0.0))
            if q is not None:
                qs[name] = q
    slack = dict(body_slack=False)
    if "body_tension" in series and len(t):
        s = np.asarray(series["body_tension"]) <= 0.0
        if np.any(s):
            dts = np.diff(t, append=t[-1])
            slack = dict(body_slack=True, t_slack=float(t[np.argmax(s)]),
                         slack_time=float(np.sum(dts[s])))
    t0 = float(t[0]) if len(t) else math.nan
    t1 = float(t[-1]) if len(t) else math.nan
    if not message and not settled:
        far = [f"{q.name} {q.end_minus_steady:+.4g} {q.unit}" for q in qs.values()
               if math.isfinite(q.end_minus_steady) and q.name in ("body_depth", "body_radius",
                                                                   "top_tension")]
        message = "did not settle" + (" (end - steady state: " + ", ".join(far) + ")"
                                      if far else "")
    return LegMetrics(t_start=t0 if t_start is None else float(t_start),
                      t_end=t1 if t_end is None else float(t_end), t_from=t0,
                      n_samples=int(len(t)), settled=settled, band=band, quantities=qs,
                      message=message, **slack)


def steady_reference(steady: Mapping[str, float] | None) -> dict[str, float]:
    """The quantities of :data:`KINDS` from a steady-state dict with the simulator's keys
    (body_radius, body_depth, top_tension, lag_angle, body_x (m forward), body_z (m to
    starboard), lumped/legs.py LegReport.steady)."""
    if not steady:
        return {}
    out = {k: float(steady[k]) for k in ("body_radius", "body_depth", "top_tension",
                                           "lag_angle") if k in steady}
    if "body_x" in steady:
        out["layback"] = -float(steady["body_x"])
    if "body_z" in steady:
        out["lateral"] = float(steady["body_z"])
    return out
