"""The case registry of the validation package.

A case is a plain function ``f(ctx) -> CaseResult`` registered with :func:`case`.  Its docstring
states every tolerance it applies AND why that tolerance is the right one (the report prints the
docstring next to the case's table).  Each case is tagged ``'fast'`` (a few seconds of compute:
it runs in CI through tests/test_validation_cases.py) or ``'full'`` (the heavy studies, run by
``towline validate --full``).

Rows are the unit of the report: ``(case, quantity, value, reference, error, tolerance, pass)``.
Errors are relative (``kind='rel'``: |value - reference| / |reference|), absolute (``'abs'``,
in the quantity's unit) or a bound (``'max'``: the value itself must not exceed the tolerance,
e.g. a residual or a drift).  A case that raises is recorded as a failing row, never a crash.
"""

from __future__ import annotations

import inspect
import math
import textwrap
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

TAGS = ("fast", "full")
KINDS = ("rel", "abs", "max", "min")


@dataclass
class Row:
    """One checked quantity.  value/reference in SI (unit says which); error as defined by kind."""

    case: str
    quantity: str
    value: float
    reference: float
    error: float
    tolerance: float
    passed: bool
    kind: str = "rel"
    unit: str = ""
    note: str = ""

    def to_dict(self) -> dict:
        return {k: getattr(self, k) for k in ("case", "quantity", "value", "reference", "error",
                                                "tolerance", "passed", "kind", "unit", "note")}


def check(case: str, quantity: str, value: float, reference: float, tolerance: float, *,
          kind: str = "rel", unit: str = "", note: str = "") -> Row:
    """A Row with its error computed and compared with the tolerance.

    kind 'rel': |v - ref| / |ref|; 'abs': |v - ref|; 'max': v itself (reference shown as 0),
    passes if v <= tolerance; 'min': passes if v >= tolerance (error = v).  A nan value fails."""
    if kind not in KINDS:
        raise ValueError(f"kind {kind!r} not in {KINDS}")
    v, r = float(value), float(reference)
    if kind == "rel":
        err = abs(v - r) / abs(r) if r != 0 else abs(v - r)
        ok = err <= tolerance
    elif kind == "abs":
        err = abs(v - r)
        ok = err <= tolerance
    elif kind == "max":
        err = v
        ok = v <= tolerance
    else:
        err = v
        ok = v >= tolerance
    if not math.isfinite(err):
        ok = False
    return Row(case=case, quantity=quantity, value=v, reference=r, error=err,
               tolerance=float(tolerance), passed=bool(ok), kind=kind, unit=unit, note=note)


@dataclass
class CaseResult:
    """What a case hands back: rows, figure paths (inside ctx.out) and extra Markdown text."""

    rows: list[Row] = field(default_factory=list)
    figures: list[Path] = field(default_factory=list)
    text: str = ""
    tables: list[str] = field(default_factory=list)  # extra Markdown tables (e.g. error vs N)
    seconds: float = 0.0
    error: str | None = None  # exception text if the case raised

    @property
    def passed(self) -> bool:
        return self.error is None and bool(self.rows) and all(r.passed for r in self.rows)


@dataclass(frozen=True)
class Case:
    name: str
    title: str
    func: Callable
    tags: tuple[str, ...]
    group: str

    @property
    def doc(self) -> str:
        return textwrap.dedent(inspect.getdoc(self.func) or "").strip()


CASES: dict[str, Case] = {}


def case(name: str, title: str, *, tags: tuple[str, ...] = ("fast",), group: str = ""):
    """Register a validation case ``f(ctx) -> CaseResult`` under ``name``."""
    for t in tags:
        if t not in TAGS:
            raise ValueError(f"tag {t!r} not in {TAGS}")

    def deco(f):
        if name in CASES:
            raise ValueError(f"case {name!r} registered twice")
        if not inspect.getdoc(f):
            raise ValueError(f"case {name!r} needs a docstring stating and justifying its "
                             "tolerances")
        CASES[name] = Case(name=name, title=title, func=f, tags=tuple(tags), group=group)
        return f

    return deco


def load_all() -> dict[str, Case]:
    """Import every case module (registration happens at import) and return the registry."""
    from . import (cases_analytic, cases_lumped, cases_paper, cases_peer,  # noqa: F401
                   cases_sections, cases_whoi)
    from . import cases_continuation, cases_current  # noqa: F401

    return CASES


def select(full: bool, names: list[str] | None = None) -> list[Case]:
    """The fast set (full=False), or every case (full=True); names restricts to those cases."""
    from towline.errors import InputError

    reg = load_all()
    if names:
        for n in names:
            if n not in reg:
                raise InputError("--case", n, "one of " + ", ".join(reg))
        return [reg[n] for n in names]
    return [c for c in reg.values() if full or "fast" in c.tags]
