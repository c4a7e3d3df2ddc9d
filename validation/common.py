"""Small helpers shared by the case modules (SI throughout)."""

from __future__ import annotations

import math
from contextlib import contextmanager
from typing import Any

import numpy as np


#: the stepper of the cases' lumped time-domain runs that do not ask for one (None: the model's
#: default, LumpedOptions.stepper); `towline validate --stepper` sets it for a run
_STEPPER: list[str | None] = [None]


@contextmanager
def time_stepper(name: str | None):
    """Run the cases inside with ``name`` ('rk4' or 'implicit') as the stepper of their
    time-domain runs (runs that name their own, e.g. an RK4 time-step check or a comparison of
    both steppers, keep theirs)."""
    old = _STEPPER[0]
    _STEPPER[0] = name
    try:
        yield
    finally:
        _STEPPER[0] = old


def stepper_options(kw: dict[str, Any]) -> dict[str, Any]:
    """``kw`` (LumpedOptions keywords) with the chosen stepper unless it names one."""
    if _STEPPER[0] is not None and "stepper" not in kw:
        return {**kw, "stepper": _STEPPER[0]}
    return kw


def plt():
    """matplotlib.pyplot on the Agg backend."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as _plt

    return _plt


def system(raw: dict[str, Any]):
    """steady.model.System from a raw scenario dict (towline.scenario)."""
    from towline.scenario import build_system

    return build_system(raw).system


def preset(name: str, **over) -> dict[str, Any]:
    """A preset's raw dict merged with section overrides, e.g. tow={'speed': 3.0}."""
    from towline.steady.cases import preset as _p
    from towline.scenario import merge

    return merge(_p(name), over)


def steady(sys_, **opts):
    """steady.solver.solve with SolveOptions(**opts)."""
    from towline.steady.solver import SolveOptions, solve

    return solve(sys_, SolveOptions(**opts))


def rel(a: float, b: float) -> float:
    return abs(a - b) / abs(b) if b != 0 else abs(a - b)


def observed_order(ns, errs) -> float:
    """Least-squares slope of log(err) against log(N), sign flipped (err ~ N^-p -> p)."""
    ns, errs = np.asarray(ns, float), np.asarray(errs, float)
    ok = (errs > 0) & np.isfinite(errs)
    if ok.sum() < 2:
        return math.nan
    return -float(np.polyfit(np.log(ns[ok]), np.log(errs[ok]), 1)[0])
