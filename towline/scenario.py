"""Scenarios: a preset, a TOML file and command-line flags, resolved into a steady.model.System.

A scenario is a dict of sections.  The physics sections (fluid, cable, body, tow) are checked
here field by field; other known sections (``steady``, ``lumped``, ``path``, ``output``) are
handed, as raw dicts, to the code that owns them, which checks them likewise.  Values may carry
units (``'6kn'``); a bare number is SI.

TOML example::

    preset = "fig5"            # start from a named case (optional)
    [tow]
    speed = "8kn"
    turn_radius = "1500ft"
    [cable]
    ks = 10
    lay = "left"
"""

from __future__ import annotations

import argparse
import copy
import dataclasses
import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from towline.steady import cases
from towline.steady import model as M

from .errors import InputError
from .units import parse

# section -> field -> kind ('str' for words, 'number-or-str' for a number or a law name)
SCHEMA: dict[str, dict[str, str]] = {
    "fluid": {"preset": "str", "temperature": "temperature", "density": "density",
              "viscosity": "viscosity", "g": "acceleration", "name": "str"},
    "cable": {"length": "length", "diameter": "length", "mass_per_length": "mass_per_length",
              "weight_per_length": "force_per_length",
              "wet_weight_per_length": "force_per_length", "EA": "stiffness",
              "normal_drag": "str", "cd_normal": "dimensionless", "tangential_drag": "str",
              "ct": "dimensionless", "ks": "dimensionless", "lay": "str",
              "added_mass_coefficient": "dimensionless",
              "normal_added_mass_per_length": "mass_per_length"},
    "body": {"shape": "str", "name": "str", "diameter": "length", "weight": "force",
             "mass": "mass", "volume": "volume", "buoyancy": "force",
             "drag_law": "str", "drag_area": "area", "drag_coefficient": "number-or-str",
             "reference_area": "area", "reference_diameter": "length", "added_mass": "mass",
             "added_mass_coefficient": "dimensionless", "lift_coefficient": "dimensionless",
             "lift_area": "area"},
    "tow": {"speed": "speed", "turn_radius": "length", "turn": "str", "current": "speed"},
}
PASS_THROUGH = ("steady", "lumped", "path", "output", "study")
TOP_LEVEL = ("preset", "name", "description", "inline", "current")
#: a section's own mass fields: giving one of them replaces all of [cable]'s
_MASS_FIELDS = ("mass_per_length", "weight_per_length", "wet_weight_per_length")
FLUID_PRESETS = ("fresh_water", "sea_water", "air", "vacuum", "custom")


@dataclass
class Scenario:
    """A resolved scenario: the physical system, the raw sections for other owners, and where
    it came from (for logs)."""

    system: M.System
    sections: dict[str, dict[str, Any]] = field(default_factory=dict)
    raw: dict[str, Any] = field(default_factory=dict)
    source_name: str = ""
    source_text: str | None = None


def _convert_section(name: str, sec: Any, schema: dict[str, str] | None = None
                     ) -> dict[str, Any]:
    if not isinstance(sec, dict):
        raise InputError(name, sec, "a table of fields")
    schema = SCHEMA[name] if schema is None else schema
    out: dict[str, Any] = {}
    for key, val in sec.items():
        fname = f"{name}.{key}"
        if key not in schema:
            raise InputError(fname, val, "a known field of [" + name + "]: " + ", ".join(schema))
        kind = schema[key]
        if kind == "str":
            if not isinstance(val, str):
                raise InputError(fname, val, "a word (string)")
            out[key] = val
        elif kind == "number-or-str":
            if isinstance(val, str):
                try:
                    out[key] = parse(val, "dimensionless", fname)
                except InputError:
                    out[key] = val  # a law name, checked by the model
            else:
                out[key] = parse(val, "dimensionless", fname)
        else:
            out[key] = parse(val, kind, fname)
    return out


def _fluid(sec: dict[str, Any]) -> M.Fluid:
    p = sec.get("preset", "fresh_water" if "density" not in sec else "custom")
    if p not in FLUID_PRESETS:
        raise InputError("fluid.preset", p, "one of " + ", ".join(FLUID_PRESETS))
    if p == "custom" or "density" in sec or "viscosity" in sec:
        if "density" not in sec or "viscosity" not in sec:
            missing = "density" if "density" not in sec else "viscosity"
            raise InputError(f"fluid.{missing}", None,
                             "both fluid.density and fluid.viscosity for a custom fluid")
        return M.Fluid(density=sec["density"], viscosity=sec["viscosity"],
                       g=sec.get("g", M.G_STANDARD), name=sec.get("name", "custom fluid"))
    if p == "fresh_water":
        f = M.fresh_water(sec.get("temperature", 10.0))
    elif "temperature" in sec:
        raise InputError("fluid.temperature", sec["temperature"],
                         "no temperature for preset " + p + " (only fresh_water takes one)")
    else:
        f = {"sea_water": M.sea_water, "air": M.air, "vacuum": M.vacuum}[p]()
    if "g" in sec:
        f = M.Fluid(density=f.density, viscosity=f.viscosity, g=sec["g"], name=f.name)
    return f


def _body(sec: dict[str, Any], fluid: M.Fluid) -> M.Body:
    sec = dict(sec)
    shape = sec.pop("shape", "sphere" if "diameter" in sec else "general")
    if shape == "sphere":
        allowed = {"diameter", "mass", "weight", "drag_coefficient", "name"}
        extra = set(sec) - allowed
        if extra:
            k = sorted(extra)[0]
            raise InputError(f"body.{k}", sec[k], "a field of a sphere body: " +
                             ", ".join(sorted(allowed)) + " (or body.shape = 'general')")
        if "diameter" not in sec:
            raise InputError("body.diameter", None, "a sphere diameter (m)")
        return M.sphere(diameter=sec["diameter"], mass=sec.get("mass"), weight=sec.get("weight"),
                        drag_coefficient=sec.get("drag_coefficient", 0.5), g=fluid.g,
                        name=sec.get("name", "sphere"))
    if shape != "general":
        raise InputError("body.shape", shape, "'sphere' or 'general'")
    if "diameter" in sec:
        raise InputError("body.diameter", sec["diameter"],
                         "no diameter for a general body (use body.reference_diameter)")
    if "weight" in sec:
        if "mass" in sec:
            raise InputError("body.weight", sec["weight"], "either body.mass or body.weight")
        sec["mass"] = sec.pop("weight") / fluid.g
    if "mass" not in sec:
        raise InputError("body.mass", None, "a body mass (kg) or weight (N in air)")
    if isinstance(sec.get("drag_coefficient"), str):
        raise InputError("body.drag_coefficient", sec["drag_coefficient"],
                         "a number for a general body (or body.drag_law)")
    return M.Body(**sec)


def build_system(raw: dict[str, Any]) -> Scenario:
    """Resolve a raw scenario dict (preset name, sections) into a Scenario.  Raises InputError."""
    raw = copy.deepcopy(raw)
    for key in raw:
        if key not in SCHEMA and key not in PASS_THROUGH and key not in TOP_LEVEL:
            raise InputError(key, raw[key], "a known section: " +
                             ", ".join(list(SCHEMA) + list(PASS_THROUGH) + list(TOP_LEVEL)))
    base: dict[str, Any] = {}
    if "preset" in raw:
        base = cases.preset(raw["preset"])
    over = {k: v for k, v in raw.items() if k != "preset"}
    if isinstance(over.get("body"), dict) and isinstance(base.get("body"), dict):
        def shape(b):
            return b.get("shape", "sphere" if "diameter" in b else "general")
        if "shape" in over["body"] and shape(over["body"]) != shape(base["body"]):
            base = {k: v for k, v in base.items() if k != "body"}  # a new body, not a patch
    merged = merge(base, over)
    for sec in SCHEMA:
        if sec not in merged:
            raise InputError(sec, None, f"a [{sec}] section (or a preset)")
    cable_raw = dict(merged["cable"]) if isinstance(merged["cable"], dict) else merged["cable"]
    sections_raw = cable_raw.pop("sections", None) if isinstance(cable_raw, dict) else None
    conv = {sec: _convert_section(sec, cable_raw if sec == "cable" else merged[sec])
            for sec in SCHEMA}
    fluid = _fluid(conv["fluid"])
    sections = _sections(sections_raw, conv["cable"])
    if sections:  # [cable]: the line's length (default: the sections' sum), shared fields
        length = conv["cable"].get("length", math.fsum(c.length for c in sections))
        cable = dataclasses.replace(sections[0], length=length)
    else:
        cable = M.Cable(**conv["cable"])
    body = _body(conv["body"], fluid)
    tow = M.Tow(**conv["tow"])
    inline = _inline(merged.get("inline"), fluid)
    system = M.System(fluid=fluid, cable=cable, body=body, tow=tow,
                      name=str(merged.get("name", "")), sections=sections, inline=inline,
                      current=current_from_section(merged.get("current")))
    sections = {k: merged.get(k, {}) for k in PASS_THROUGH}
    for k, v in sections.items():
        if not isinstance(v, dict):
            raise InputError(k, v, "a table of fields")
    return Scenario(system=system, sections=sections, raw=merged)


def _renamed(old: str, new: str, fn):
    """fn(), with an InputError's field prefix old replaced by new (a section's or an
    in-line body's fields are named after it)."""
    try:
        return fn()
    except InputError as e:
        if e.field.startswith(old):
            raise InputError(new + e.field[len(old):], e.value, e.allowed) from None
        raise


def _sections(raw: Any, cable: dict[str, Any]) -> tuple:
    """[[cable.sections]] (from the body up) as Cables; each takes [cable]'s fields it does
    not give (but its own length, and all of its mass fields if it gives any)."""
    if raw is None:
        return ()
    if not isinstance(raw, list) or not raw:
        raise InputError("cable.sections", raw, "a list of [[cable.sections]] tables")
    out = []
    for k, sec in enumerate(raw):
        name = f"cable.sections[{k}]"
        own = _convert_section(name, sec, SCHEMA["cable"])
        if "length" not in own:
            raise InputError(f"{name}.length", None, "the section's length (m)")
        base = {f: v for f, v in cable.items() if f != "length"}
        if any(f in own for f in _MASS_FIELDS):
            base = {f: v for f, v in base.items() if f not in _MASS_FIELDS}
        out.append(_renamed("cable.", name + ".", lambda: M.Cable(**dict(base, **own))))
    return tuple(out)


def _inline(raw: Any, fluid: M.Fluid) -> tuple:
    """[[inline]] point bodies: at (arc length from the body) and a body's fields."""
    if raw is None:
        return ()
    if not isinstance(raw, list):
        raise InputError("inline", raw, "a list of [[inline]] tables")
    out = []
    for k, sec in enumerate(raw):
        name = f"inline[{k}]"
        if not isinstance(sec, dict):
            raise InputError(name, sec, "a table of fields")
        sec = dict(sec)
        if "at" not in sec:
            raise InputError(f"{name}.at", None, "the arc length from the body (m)")
        at = parse(sec.pop("at"), "length", f"{name}.at")
        sec.setdefault("name", f"inline {k}")
        conv = _renamed("body", name, lambda: _convert_section("body", sec))
        body = _renamed("body.", name + ".", lambda: _body(conv, fluid))
        out.append(_renamed("inline.", name + ".", lambda: M.InlineBody(at=at, body=body)))
    return tuple(out)


#: [current] fields: a uniform current (speed and direction, or along and across) or a profile
CURRENT_FIELDS = ("speed", "direction", "along", "across", "profile", "columns")
#: the columns a profile row may have (the default order: depth, speed, direction)
CURRENT_COLUMNS = (("depth", "speed", "direction"), ("depth", "along", "across"))
_COLUMN_KIND = {"depth": "length", "speed": "speed", "direction": "angle", "along": "speed",
                "across": "speed"}


def _toward(speed: float, direction: float) -> tuple[float, float]:
    """(along, across) (m/s) of a current of speed (m/s) flowing toward direction (rad,
    clockwise seen from above from the initial course).  A multiple of 90 deg, as
    towline.units gives it (k 90deg), is exact: 180deg is along = -speed, across = 0."""
    k = round(direction / (math.pi / 2))
    if direction == parse(f"{90 * k}deg", "angle", "current.direction"):
        c, s = ((1.0, 0.0), (0.0, 1.0), (-1.0, 0.0), (0.0, -1.0))[k % 4]
    else:
        c, s = math.cos(direction), math.sin(direction)
    return speed * c, speed * s


def current_from_section(raw: Any) -> M.Current | None:
    """The [current] section as a steady.current.Current (None if absent): a uniform current
    (speed and direction, or along and across) or a profile (rows [depth, speed, direction]
    or, with columns = ["depth", "along", "across"], components).  Values may carry units
    (depth: length; speed, along, across: speed; direction: angle, a bare number in rad)."""
    if raw is None:
        return None
    if not isinstance(raw, dict):
        raise InputError("current", raw, "a table of fields")
    for key, val in raw.items():
        if key not in CURRENT_FIELDS:
            raise InputError(f"current.{key}", val,
                             "a known field of [current]: " + ", ".join(CURRENT_FIELDS))
    if "profile" not in raw:
        if "columns" in raw:
            raise InputError("current.columns", raw["columns"], "a profile to go with it")
        polar = [k for k in ("speed", "direction") if k in raw]
        comps = [k for k in ("along", "across") if k in raw]
        if polar and comps:
            raise InputError(f"current.{comps[0]}", raw[comps[0]],
                             "either speed and direction or along and across, not both")
        if polar:
            if len(polar) < 2:
                miss = "direction" if "speed" in raw else "speed"
                raise InputError(f"current.{miss}", None, "speed and direction together")
            sp = parse(raw["speed"], "speed", "current.speed")
            if not math.isfinite(sp) or sp < 0:
                raise InputError("current.speed", raw["speed"], "a finite speed >= 0")
            al, ac = _toward(sp, _finite_angle(raw["direction"], "current.direction"))
        else:
            al = parse(raw.get("along", 0.0), "speed", "current.along")
            ac = parse(raw.get("across", 0.0), "speed", "current.across")
        return M.Current(depth=(0.0,), along=(al,), across=(ac,))
    other = [k for k in raw if k not in ("profile", "columns")]
    if other:
        raise InputError(f"current.{other[0]}", raw[other[0]],
                         "no uniform field with a profile (give every depth in the profile)")
    cols = tuple(raw.get("columns", CURRENT_COLUMNS[0]))
    if cols not in CURRENT_COLUMNS:
        raise InputError("current.columns", raw.get("columns"),
                         " or ".join(str(list(c)) for c in CURRENT_COLUMNS))
    rows = raw["profile"]
    if not isinstance(rows, list) or not rows:
        raise InputError("current.profile", rows, "a list of rows [" + ", ".join(cols) + "]")
    depth, along, across = [], [], []
    for i, row in enumerate(rows):
        name = f"current.profile[{i}]"
        if not isinstance(row, list) or len(row) != len(cols):
            raise InputError(name, row, f"a row of {len(cols)} values [" + ", ".join(cols) + "]")
        vals = {}
        for c, v in zip(cols, row):
            x = parse(v, _COLUMN_KIND[c], f"{name}.{c}")
            if not math.isfinite(x):
                raise InputError(f"{name}.{c}", v, "a finite number")
            vals[c] = x
        if "speed" in vals:
            if vals["speed"] < 0:
                raise InputError(f"{name}.speed", row[1], "a speed >= 0")
            a, b = _toward(vals["speed"], vals["direction"])
        else:
            a, b = vals["along"], vals["across"]
        depth.append(vals["depth"])
        along.append(a)
        across.append(b)
    return M.Current(depth=tuple(depth), along=tuple(along), across=tuple(across))


def _finite_angle(v: Any, name: str) -> float:
    x = parse(v, "angle", name)
    if not math.isfinite(x):
        raise InputError(name, v, "a finite angle (deg or rad)")
    return x


def merge(base: dict[str, Any], over: dict[str, Any]) -> dict[str, Any]:
    """Recursive dict merge (over wins)."""
    out = copy.deepcopy(base)
    for k, v in over.items():
        if isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k] = merge(out[k], v)
        else:
            out[k] = copy.deepcopy(v)
    return out


def load_toml(path: str | Path) -> tuple[dict[str, Any], str]:
    p = Path(path)
    try:
        text = p.read_bytes().decode("utf-8")
    except IsADirectoryError:
        raise InputError("scenario", str(path), "a TOML file, not a folder") from None
    except OSError as e:
        raise InputError("scenario", str(path), f"a readable TOML file ({e.strerror})") from None
    except UnicodeDecodeError as e:
        raise InputError("scenario", str(path), f"a UTF-8 text file (byte {e.start} is "
                                                f"{e.object[e.start:e.start + 1]!r}, not "
                                                "UTF-8)") from None
    import tomllib  # here: a run without a scenario file does not pay its import

    try:
        return tomllib.loads(text), text
    except tomllib.TOMLDecodeError as e:
        raise InputError("scenario", str(path), f"valid TOML ({e})") from None


# ----------------------------------------------------------------------------- command line
SHORTCUTS = {  # flag -> (section, field)
    "speed": ("tow", "speed"),
    "radius": ("tow", "turn_radius"),
    "turn": ("tow", "turn"),
    "length": ("cable", "length"),
    "ks": ("cable", "ks"),
    "lay": ("cable", "lay"),
}


def add_scenario_arguments(p: argparse.ArgumentParser) -> None:
    """The flags every command that takes a scenario shares."""
    g = p.add_argument_group("scenario (values may carry units: 6kn, 1000ft, 0.5in, 250lbf)")
    g.add_argument("--preset", help="a named case: " + ", ".join(sorted(cases.PRESETS)) +
                   f" (default {cases.DEFAULT_PRESET} when no scenario file is given)")
    g.add_argument("--scenario", metavar="FILE.toml", help="a TOML scenario file")
    g.add_argument("--speed", help="vehicle speed (tow.speed)")
    g.add_argument("--radius", help="vehicle turn radius (tow.turn_radius; 'inf' = straight)")
    g.add_argument("--turn", choices=M.TURNS, help="turn direction (tow.turn)")
    g.add_argument("--length", help="cable length (cable.length)")
    g.add_argument("--ks", help="side-force constant K_s (cable.ks)")
    g.add_argument("--lay", choices=M.LAYS, help="cable lay (cable.lay)")
    g.add_argument("--set", action="append", default=[], metavar="SECTION.FIELD=VALUE",
                   help="set any scenario field, e.g. --set body.weight=300lbf (repeatable)")


def _coerce_flag(text: str) -> Any:
    """A flag's text as TOML would read it: a whole number as int (`--set lumped.segments=6`
    must be 6, not 6.0, which a count refuses), a number as float, anything else as text."""
    t = text.strip()
    if t.lower() == "nan":
        return text
    try:
        return int(t)
    except ValueError:
        pass
    try:
        return float(t)
    except ValueError:
        return text


def raw_from_args(args: argparse.Namespace) -> tuple[dict[str, Any], str, str | None]:
    """The raw scenario dict from --preset/--scenario/flags, its source name and file text."""
    raw: dict[str, Any] = {}
    name, text = "", None
    if args.scenario:
        raw, text = load_toml(args.scenario)
        name = str(args.scenario)
        if args.preset:
            raw["preset"] = args.preset
    else:
        raw = {"preset": args.preset or cases.DEFAULT_PRESET}
        name = raw["preset"]
    over: dict[str, dict[str, Any]] = {}
    for flag, (sec, fld) in SHORTCUTS.items():
        v = getattr(args, flag, None)
        if v is not None:
            over.setdefault(sec, {})[fld] = _coerce_flag(v) if fld not in ("turn", "lay") else v
    for item in args.set:
        if "=" not in item or "." not in item.split("=", 1)[0]:
            raise InputError("--set", item, "SECTION.FIELD=VALUE, e.g. cable.ks=10")
        key, val = item.split("=", 1)
        sec, fld = key.split(".", 1)
        sec, fld = sec.strip(), fld.strip()
        # one field, one value: a flag and a --set (or two --set) for the same field would
        # leave one of them silently ignored
        if fld in over.get(sec, {}):
            flag = next((f"--{f}" for f, sf in SHORTCUTS.items() if sf == (sec, fld)
                         and getattr(args, f, None) is not None), f"--set {sec}.{fld}")
            raise InputError("--set", item, f"one value for {sec}.{fld} ({flag} sets it "
                                            "too; give it once)")
        over.setdefault(sec, {})[fld] = _coerce_flag(val.strip())
    return merge(raw, over), name, text


def scenario_from_args(args: argparse.Namespace) -> Scenario:
    raw, name, text = raw_from_args(args)
    sc = build_system(raw)
    sc.source_name, sc.source_text = name, text
    return sc


def fmt_inf(x: float) -> Any:
    return "inf" if isinstance(x, float) and math.isinf(x) else x


_US_UNIT = re.compile(r"\d\s*(ft|in|lbf|lb|yd)\b")


def given_in_us_units(raw: Any) -> bool:
    """Whether a raw scenario (dict, or a scenario file's text) gives lengths or forces in
    US units (ft, in, lbf ...): then ``--units marine`` prints feet and lbf."""
    if isinstance(raw, str):
        return bool(_US_UNIT.search(raw))
    if isinstance(raw, dict):
        return any(given_in_us_units(v) for v in raw.values())
    if isinstance(raw, list):
        return any(given_in_us_units(v) for v in raw)
    return False


def case_in_us_units(name: str | None, text: str | None) -> bool:
    """Whether a run's case was given in US units: its scenario file's text, or the preset
    it is named after (``--units marine`` then prints feet and lbf)."""
    return given_in_us_units(text or "") or bool(
        name and name in cases.PRESETS and given_in_us_units(cases.PRESETS[name]))


def describe_system(system, units=None) -> str:
    """One line describing the case as resolved (after --speed, --radius, --set overrides),
    in ``units`` (towline.units.OutputUnits; default SI)."""
    from .units import OutputUnits

    ou = units or OutputUnits()

    def q(x, kind, nd=4):
        return f"{ou.convert(x, kind):.{nd}g} {ou.unit(kind)}"

    cb, bd, tw, fl = system.cable, system.body, system.tow, system.fluid
    body = getattr(bd, "name", "body")
    dia = bd.reference_diameter
    mass = getattr(bd, "mass", None)
    what = body + (f" d {q(dia, 'length')}" if dia else "")
    if mass is not None:
        what += f", {q(mass * fl.g, 'force')} in air"
    turn = ("straight" if tw.straight else
            f"on a {q(tw.turn_radius, 'length', 5)} {tw.turn} turn")
    cur = f", current {q(tw.current, 'speed')}" if tw.current else ""
    if system.current is not None:
        cur = ", " + system.current.describe(lambda v: q(v, "speed"), lambda x: q(x, "length"))
    return (f"cable {q(cb.length, 'length', 5)} x {q(cb.diameter, 'length', 3)}, {what}, "
            f"{fl.name}; vehicle at {q(tw.speed, 'speed')} {turn}{cur}")


def changed_from_preset(raw: dict[str, Any], name: str | None) -> list[str]:
    """The fields of a resolved raw scenario that differ from the preset ``name`` (e.g.
    ``['tow.speed = 8kn']`` after --speed 8kn); [] when ``name`` is not a preset."""
    if not name or name not in cases.PRESETS:
        return []
    base = cases.preset(name)
    out = []
    for sec in (*SCHEMA, "current"):
        b, r = base.get(sec) or {}, raw.get(sec) or {}
        out += [f"{sec}.{k} = {v}" for k, v in r.items() if b.get(k) != v]
    return out


def case_title(raw: dict[str, Any], name: str | None) -> str:
    """``name -- description`` of the case run: the preset's description only when nothing
    was changed, else the changed fields (the preset's text would describe another case)."""
    changed = changed_from_preset(raw, name)
    if changed:
        return f"{name} with " + ", ".join(changed)
    desc = raw.get("description", "")
    return f"{name}" + (f" -- {desc}" if desc else "")
