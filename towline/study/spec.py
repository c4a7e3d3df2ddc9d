"""A study file: a scenario file (preset and/or inline sections) plus a ``[study]`` table that
says what to vary and what to compute.  Parsed into a :class:`Study`, which expands into an
ordered, deterministic list of :class:`Case`.

TOML example::

    preset = "fig5"                 # the base scenario, exactly as in a scenario file
    [cable]
    ks = 10
    lay = "left"

    [study]
    name = "speed-radius"           # optional; default the file's stem
    compute = "steady"              # steady | transient | both | describe
    combine = "product"             # product (full factorial) | zip (element by element)
    seed = 1                        # seed of the random draws (default 0)
    base = "other.toml"             # optional: a scenario file to start from (relative to here)

    [study.vary]                    # "section.field" = values; order = column order
    "tow.speed" = {from = "2kn", to = "10kn", n = 9}          # a range, ends included
    "tow.turn_radius" = ["500ft", "1000ft", "2000ft"]          # a list
    # "cable.ks" = {from = 1, to = 100, n = 5, spacing = "log"}
    # "body.drag_coefficient" = {dist = "normal", mean = 0.5, std = 0.05, n = 50}
    # "cable.cd_normal" = {dist = "uniform", low = 1.0, high = 1.5, n = 50}
    # "cable.ct" = {dist = "loguniform", low = 0.003, high = 0.03, n = 50}
    # "preset" = ["fig8-left", "fig8-right"]                  # whole presets too

    [study.steady]                  # options handed to the steady solver (optional)
    [study.lumped]                  # options handed to the lumped simulator (optional)

Values with units are converted to SI with the field's kind (towline.scenario.SCHEMA); the table
records the SI value.  Word fields (``cable.lay``, ``tow.turn``) take lists of words.  Random
draws use numpy's PCG64 seeded with ``[seed, k]`` for the k-th varied parameter, so a draw does not
change when another parameter is added after it.
"""

from __future__ import annotations

import copy
import hashlib
import itertools
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from towline.errors import InputError
from towline.scenario import PASS_THROUGH, SCHEMA, load_toml, merge
from towline.units import parse

COMPUTE_KINDS = ("steady", "transient", "both", "describe")
COMBINE = ("product", "zip")
DISTRIBUTIONS = ("uniform", "normal", "loguniform")
STUDY_KEYS = ("name", "compute", "combine", "seed", "base", "vary", "steady", "lumped",
              "description")


@dataclass(frozen=True)
class Parameter:
    """One varied input: its key ('tow.speed'), its values (SI floats or words) and how they
    were given ('list', 'range', 'random')."""

    key: str
    values: tuple[Any, ...]
    how: str

    @property
    def numeric(self) -> bool:
        return all(isinstance(v, float) for v in self.values)


@dataclass(frozen=True)
class Case:
    """One case: its index in the study and the values of the varied parameters."""

    index: int
    inputs: dict[str, Any]


@dataclass
class Study:
    name: str
    compute: str
    combine: str
    seed: int
    base: dict[str, Any]                 # the base raw scenario (no [study] table)
    parameters: list[Parameter]
    options: dict[str, dict[str, Any]] = field(default_factory=dict)  # steady / lumped options
    source: str = ""

    # ------------------------------------------------------------------ expansion
    def cases(self) -> list[Case]:
        if not self.parameters:
            return [Case(0, {})]
        keys = [p.key for p in self.parameters]
        if self.combine == "product":
            combos = itertools.product(*(p.values for p in self.parameters))
        else:
            combos = zip(*(p.values for p in self.parameters))
        return [Case(i, dict(zip(keys, c))) for i, c in enumerate(combos)]

    @property
    def n_legs(self) -> int:
        """How many legs a transient case runs (study/cases.py transient_legs, on the first
        case): the metric columns are given for each.  1 for the other kinds, or when the
        first case's scenario does not resolve (its row says why)."""
        if self.compute not in ("transient", "both"):
            return 1
        from towline.errors import TowlineError
        from towline.scenario import build_system

        from .cases import transient_legs

        try:
            return len(transient_legs(build_system(self.case_raw(self.cases()[0])))[0])
        except TowlineError:
            return 1

    @property
    def grid_shape(self) -> tuple[int, ...] | None:
        """The shape of the full-factorial grid (None when zipped)."""
        if self.combine != "product":
            return None
        return tuple(len(p.values) for p in self.parameters)

    def case_raw(self, case: Case) -> dict[str, Any]:
        """The raw scenario dict of one case: the base with the case's values set."""
        raw = copy.deepcopy(self.base)
        over: dict[str, Any] = {}
        for key, val in case.inputs.items():
            if key == "preset":
                raw["preset"] = val
                continue
            sec, fld = key.split(".", 1)
            over.setdefault(sec, {})[fld] = val
        return merge(raw, over)

    def fingerprint(self) -> str:
        """A hash of everything that decides the results: base, cases, compute, options."""
        doc = {"compute": self.compute, "base": self.base, "options": self.options,
               "cases": [[c.index, c.inputs] for c in self.cases()]}
        text = json.dumps(doc, sort_keys=True, default=repr)
        return hashlib.sha256(text.encode()).hexdigest()[:16]


# ---------------------------------------------------------------------------- parsing
def _kind(key: str) -> str | None:
    """The unit kind of a varied field, 'str' for words, None for pass-through sections."""
    if key == "preset":
        return "str"
    if "." not in key:
        raise InputError(f"study.vary.{key}", key, "a 'section.field' key such as 'tow.speed' "
                         "(or 'preset')")
    sec, fld = key.split(".", 1)
    if sec in SCHEMA:
        if fld not in SCHEMA[sec]:
            raise InputError(f"study.vary.{key}", key,
                             f"a known field of [{sec}]: " + ", ".join(SCHEMA[sec]))
        return SCHEMA[sec][fld]
    if sec in ("steady", "lumped"):
        return None
    raise InputError(f"study.vary.{key}", key, "a field of one of the sections " +
                     ", ".join(list(SCHEMA) + ["steady", "lumped"]))


def _convert(key: str, kind: str | None, v: Any, where: str) -> Any:
    if kind == "str":
        if not isinstance(v, str):
            raise InputError(where, v, "a word (string)")
        return v
    if kind is None:  # options of another package: numbers as floats, words as they are
        if isinstance(v, bool) or isinstance(v, str):
            return v
        if isinstance(v, (int, float)):
            return float(v)
        raise InputError(where, v, "a number, a word or true/false")
    if kind == "number-or-str" and isinstance(v, str):
        try:
            return parse(v, "dimensionless", where)
        except InputError:
            return v
    return parse(v, "dimensionless" if kind == "number-or-str" else kind, where)


# bounds on what a study file can ask for (issue 14 item 9): checked before any value is made
MAX_VALUES = 100_000      # values of one parameter
MAX_CASES = 1_000_000     # cases of a study (the product of the parameters' counts)


def _count(where: str, n: Any) -> int:
    if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= MAX_VALUES:
        raise InputError(where, n, f"a whole number of values from 1 to {MAX_VALUES}")
    return n


def _parameter(key: str, spec: Any, seed: int, k: int) -> Parameter:
    where = f"study.vary.{key}"
    kind = _kind(key)
    if isinstance(spec, list):
        if not spec:
            raise InputError(where, spec, "a non-empty list of values")
        vals = tuple(_convert(key, kind, v, f"{where}[{i}]") for i, v in enumerate(spec))
        return Parameter(key, vals, "list")
    if not isinstance(spec, dict):
        raise InputError(where, spec, "a list of values, a range {from, to, n} or a random draw "
                         "{dist, n, ...}")
    if kind in ("str", None):
        raise InputError(where, spec, "a list of values (ranges and draws are for numbers with "
                         "a unit kind)")
    unit_kind = "dimensionless" if kind == "number-or-str" else kind
    if "dist" in spec:
        dist = spec["dist"]
        if dist not in DISTRIBUTIONS:
            raise InputError(f"{where}.dist", dist, "one of " + ", ".join(DISTRIBUTIONS))
        need = {"uniform": ("low", "high"), "loguniform": ("low", "high"),
                "normal": ("mean", "std")}[dist]
        extra = set(spec) - {"dist", "n", *need}
        if extra:
            x = sorted(extra)[0]
            raise InputError(f"{where}.{x}", spec[x], f"only dist, n, {need[0]}, {need[1]} "
                             f"for a {dist} draw")
        for f in ("n", *need):
            if f not in spec:
                raise InputError(f"{where}.{f}", None, f"a value ({dist} draw needs n, "
                                 f"{need[0]}, {need[1]})")
        n = _count(f"{where}.n", spec["n"])
        a = parse(spec[need[0]], unit_kind, f"{where}.{need[0]}")
        b = parse(spec[need[1]], unit_kind, f"{where}.{need[1]}")
        rng = np.random.Generator(np.random.PCG64([seed, k]))
        if dist == "uniform":
            if not b > a:
                raise InputError(f"{where}.high", spec["high"], f"a value > low ({a:g} SI)")
            x = rng.uniform(a, b, n)
        elif dist == "loguniform":
            if not (a > 0 and b > a):
                raise InputError(f"{where}.low", spec["low"], "0 < low < high for a loguniform")
            x = np.exp(rng.uniform(math.log(a), math.log(b), n))
        else:
            if not b >= 0:
                raise InputError(f"{where}.std", spec["std"], "a standard deviation >= 0")
            x = rng.normal(a, b, n)
        return Parameter(key, tuple(float(v) for v in x), "random")
    extra = set(spec) - {"from", "to", "n", "spacing"}
    if extra:
        x = sorted(extra)[0]
        raise InputError(f"{where}.{x}", spec[x], "a range {from, to, n, spacing} or a draw "
                         "{dist, n, ...}")
    for f in ("from", "to", "n"):
        if f not in spec:
            raise InputError(f"{where}.{f}", None, "a value (a range needs from, to and n)")
    n = _count(f"{where}.n", spec["n"])
    a = parse(spec["from"], unit_kind, f"{where}.from")
    b = parse(spec["to"], unit_kind, f"{where}.to")
    spacing = spec.get("spacing", "linear")
    if spacing not in ("linear", "log"):
        raise InputError(f"{where}.spacing", spacing, "'linear' or 'log'")
    if spacing == "log":
        if not (a > 0 and b > 0):
            raise InputError(f"{where}.from", spec["from"], "from > 0 and to > 0 for log spacing")
        x = np.geomspace(a, b, n) if n > 1 else np.array([a])
    else:
        x = np.linspace(a, b, n) if n > 1 else np.array([a])
    if not all(math.isfinite(v) for v in x):
        raise InputError(where, spec, "finite ends")
    return Parameter(key, tuple(float(v) for v in x), "range")


def study_from_dict(raw: dict[str, Any], source: str = "", here: Path | None = None) -> Study:
    """A Study from a parsed study file.  Raises InputError naming the bad field."""
    raw = copy.deepcopy(raw)
    st = raw.pop("study", None)
    if not isinstance(st, dict):
        raise InputError("study", st, "a [study] table (with study.vary and study.compute)")
    for k in st:
        if k not in STUDY_KEYS:
            raise InputError(f"study.{k}", st[k], "one of the fields " + ", ".join(STUDY_KEYS))
    base: dict[str, Any] = {}
    if "base" in st:
        bpath = Path(st["base"])
        if here is not None and not bpath.is_absolute():
            bpath = here / bpath
        base, _ = load_toml(bpath)
        base.pop("study", None)
    base = merge(base, raw)
    compute = st.get("compute", "steady")
    if compute not in COMPUTE_KINDS:
        raise InputError("study.compute", compute, "one of " + ", ".join(COMPUTE_KINDS))
    combine = st.get("combine", "product")
    if combine not in COMBINE:
        raise InputError("study.combine", combine, "one of " + ", ".join(COMBINE))
    seed = st.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise InputError("study.seed", seed, "a whole number >= 0")
    vary = st.get("vary", {})
    if not isinstance(vary, dict):
        raise InputError("study.vary", vary, "a table of 'section.field' = values")
    params = [_parameter(k, v, seed, i) for i, (k, v) in enumerate(vary.items())]
    total = math.prod(len(p.values) for p in params) if combine == "product" else \
        (len(params[0].values) if params else 0)
    if total > MAX_CASES:
        raise InputError("study.vary", f"{total:.3g} cases", f"at most {MAX_CASES} cases "
                         "(fewer values, or combine = 'zip')")
    if combine == "zip" and params:
        n0 = len(params[0].values)
        for p in params[1:]:
            if len(p.values) != n0:
                raise InputError(f"study.vary.{p.key}", f"{len(p.values)} values",
                                 f"{n0} values, as many as {params[0].key} (combine = 'zip')")
    options: dict[str, dict[str, Any]] = {}
    for pkg in ("steady", "lumped"):
        o = st.get(pkg, {})
        if not isinstance(o, dict):
            raise InputError(f"study.{pkg}", o, "a table of options")
        # options may also come from the scenario's own [steady] / [lumped] sections
        options[pkg] = merge(base.get(pkg, {}) if isinstance(base.get(pkg), dict) else {}, o)
    for k in list(base):
        if k in PASS_THROUGH and k in ("steady", "lumped"):
            base.pop(k)
    name = st.get("name") or (Path(source).stem if source else "study")
    return Study(name=str(name), compute=compute, combine=combine, seed=seed, base=base,
                 parameters=params, options=options, source=source)


def load_study(path: str | Path) -> Study:
    raw, _text = load_toml(path)
    p = Path(path)
    return study_from_dict(raw, source=str(p), here=p.parent)
