"""`towline export` and `towline plot`: a run's time history as CSV/Parquet and figures, from
any log (finished or cut short), and the same for `towline simulate --csv/--parquet/--plot`.

Bad input (a range outside the log, an unreadable file, an unwritable output) is one line
naming the field, exit 2, and nothing is written.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path
from typing import Any

from towline.errors import InputError


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "export", help="a log's time history as CSV or Parquet (units in the header)",
        description="Write the time history of a towline log (.mcap or .rrd, each on its "
                    "own; unfinished logs too) as CSV or Parquet: t, leg, vehicle "
                    "position/speed/heading, body position (inertial and vehicle frame), "
                    "depth, layback, lateral offset, radius about the current turn centre "
                    "(empty on straight legs), top tension (at the vehicle), body tension, "
                    "lag, cable angle, convergence measure. SI; units in the CSV header and "
                    "in the Parquet field metadata.")
    p.add_argument("file", help="a towline .mcap (or .rrd) log")
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--csv", metavar="FILE", help="write CSV here")
    g.add_argument("--parquet", metavar="FILE", help="write Parquet here")
    p.add_argument("--every", metavar="T", help="at most one sample per T (e.g. 5s)")
    p.add_argument("--from", dest="t_from", metavar="T", help="first time (e.g. 600s)")
    p.add_argument("--to", dest="t_to", metavar="T", help="last time")
    p.set_defaults(func=cmd_export)
    q = subparsers.add_parser(
        "plot", help="history figure and plan view of a log",
        description="Write the history figure (depth, layback/radius, tensions against time; "
                    "legs shaded, steady references dashed, the settle band, peaks marked) "
                    "and the plan view (the body's track under the vehicle's) of a towline "
                    "log, finished or not.")
    q.add_argument("file", help="a towline .mcap (or .rrd) log")
    q.add_argument("--out", metavar="DIR", help="folder for the figures (default: beside the "
                                                "log)")
    q.add_argument("--format", dest="plot_format", choices=("png", "svg", "pdf"),
                   default="png", help="figure format (default png, 160 dpi)")
    q.add_argument("--units", choices=("si", "marine"), default="si",
                   help="axis units: si or marine (kn; ft and lbf for a case given in US "
                        "units, else m and kN)")
    q.set_defaults(func=cmd_plot)


def _time(v: str | None, field: str) -> float | None:
    from towline.units import parse

    return None if v is None else parse(v, "time", field)


def cmd_export(args) -> int:
    """``towline export LOG --csv FILE``: one-line errors, exit 2 (logs/cli.py's guard)."""
    from towline.logs.cli import _guard

    return _guard(_export)(args)


def _export(args) -> int:
    from towline.logs.export import check_output, log_columns, select, write

    every = _time(args.every, "--every")
    t_from, t_to = _time(args.t_from, "--from"), _time(args.t_to, "--to")
    fmt, out = ("csv", args.csv) if args.csv else ("parquet", args.parquet)
    check_output(out, "--" + fmt)
    cols = select(log_columns(args.file), every=every, t_from=t_from, t_to=t_to)
    p = write(out, cols, fmt)
    print(f"wrote {p} ({len(cols['t'])} samples, t = {cols['t'][0]:g} .. {cols['t'][-1]:g} s)")
    return 0


def cmd_plot(args) -> int:
    """``towline plot LOG``: one-line errors, exit 2 (logs/cli.py's guard)."""
    from towline.logs.cli import _guard

    return _guard(_plot)(args)


def run_title(meta, reports, units) -> str:
    """Case and key settings, for a figure's title, from a log's RunMeta."""
    from towline.lumped.simulate import _system_from_dict
    from towline.scenario import describe_system

    name = meta.scenario_name or meta.scenario.get("name") or "run"
    try:
        case = describe_system(_system_from_dict(meta.scenario), units)
    except Exception:  # noqa: BLE001 - an old or foreign log: the title is only a title
        case = ""
    s = meta.solver or {}
    band = next(((r.get("metrics") or {}).get("band", {}).get("text") for r in reports or []
                 if r.get("metrics")), None)
    keys = [f"{meta.n_nodes - 1} segments", str(s.get("stepper_key", "?")),
            f"tol {s.get('tol', math.nan):g}"]
    if band:
        keys.append(f"settle band {band}")
    return f"{Path(str(name)).name}: {case}\n" + ", ".join(keys)


def _units(args, meta) -> Any:
    from towline.scenario import case_in_us_units
    from towline.units import OutputUnits

    return OutputUnits(args.units, us=meta is not None and case_in_us_units(
        meta.scenario_name, meta.scenario_text))


def _plot(args) -> int:
    from towline.logs.export import read_history
    from towline.logs.plots import write_figures

    src = Path(args.file)
    out = Path(args.out) if args.out else src.parent
    if out.exists() and not out.is_dir():
        raise InputError("--out", str(out), "a folder")
    h = read_history(src)
    if not h.finished:
        print(f"warning: {h.recovery_note}", file=sys.stderr)
    ou = _units(args, h.meta)
    meta_legs = h.meta.legs if h.meta is not None else []
    title = run_title(h.meta, h.reports, ou) if h.meta is not None else src.stem
    paths = write_figures(out, src.stem, h.columns, legs_meta=meta_legs, reports=h.reports,
                          title=title, fmt=args.plot_format, units=ou)
    print("wrote " + ", ".join(str(p) for p in paths))
    return 0


def simulate_outputs(args, sim, res, units) -> list[str]:
    """--csv / --parquet / --plot of `towline simulate` from the run's samples."""
    from towline.logs.export import columns, write
    from towline.logs.plots import write_figures

    if res.samples is None:
        return []
    cols = columns(res.samples)
    done = []
    for fmt in ("csv", "parquet"):
        out = getattr(args, fmt, None)
        if out:
            done.append(str(write(out, cols, fmt)))
    if getattr(args, "plot", None):
        reports = [lg.to_dict() for lg in res.legs]
        stem = Path(args._log_prefix).name if getattr(args, "_log_prefix", None) else \
            Path(str(sim.scenario_name or sim.system.name or "run")).stem
        done += [str(p) for p in write_figures(
            args.plot, stem, cols, legs_meta=res.meta.legs, reports=reports,
            title=run_title(res.meta, reports, units), fmt=args.plot_format, units=units)]
    return done


def check_simulate_outputs(args) -> None:
    """Refuse unwritable --csv/--parquet/--plot paths before the run."""
    from towline.logs.export import check_output

    for fmt in ("csv", "parquet"):
        if getattr(args, fmt, None):
            check_output(getattr(args, fmt), "--" + fmt)
    d = getattr(args, "plot", None)
    if d and Path(d).exists() and not Path(d).is_dir():
        raise InputError("--plot", d, "a folder (created if missing)")
