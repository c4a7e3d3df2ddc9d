"""Time histories out of a run, without code: CSV and Parquet.

The columns are lumped/series.py's (``t``, ``leg``, vehicle position/speed/heading, body
position inertial and in the vehicle frame, depth, layback, lateral offset, radius about the
current turn centre, top and body tension, lag, cable angle, the convergence measure), SI:

* CSV: one header row ``name [unit]`` (``t [s]``, ``body_depth [m]``), then one row a sample;
  numbers written with 17 significant digits (they read back to the same doubles); NaN (the
  radius and lag on a straight leg) is an empty cell.
* Parquet: float64 columns (``leg`` and ``n_deployed`` int64); each field's metadata holds ``unit`` and
  ``description``; the table's metadata holds ``towline.units`` (JSON: name -> unit).

    from towline.logs.export import log_columns, select, write_csv
    cols = log_columns("runs/fig5-....mcap")          # .mcap or .rrd, finished or not
    write_csv("out.csv", select(cols, every=5.0, t_from=0.0, t_to=3000.0))
"""

from __future__ import annotations

import csv
import json
import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping

import numpy as np

from towline.errors import InputError
from towline.lumped.series import COLUMNS, derive
from towline.lumped.stream import RunMeta, SampleBlock
from towline.units import SI_UNIT

from .errors import LogError


#: the whole-number columns (int64 in Parquet and when a CSV is read back)
INT_COLUMNS = ("leg", "n_deployed")


def unit_of(name: str) -> str:
    """SI unit of a column ('' for dimensionless)."""
    return SI_UNIT[COLUMNS[name][0]]


def columns(block: SampleBlock) -> dict[str, np.ndarray]:
    """The export columns of a sample block (lumped/series.py derive)."""
    return derive(block)


@dataclass(frozen=True)
class LogHistory:
    """A log's time history and what its figures need: the export columns, the run's facts,
    the legs' reports (None for an unfinished log) and, for an unfinished log, one line on
    what was recovered."""

    path: Path
    columns: dict[str, np.ndarray]
    meta: RunMeta | None
    reports: list | None
    finished: bool
    recovery_note: str


def read_history(path: str | os.PathLike) -> LogHistory:
    """The history of a towline log: an .mcap (finished or cut short: logs/mcap_reader.py
    recovers every complete chunk) or an .rrd on its own (logs/rrd_reader.py; the same columns
    and numbers).  LogError (one line) for a log without samples."""
    p = Path(path)
    if p.suffix == ".rrd":
        from .rrd_reader import read_rrd

        r = read_rrd(p)
        cols, meta, status, finished, note = (r.columns, r.meta, r.status, r.finished,
                                              r.recovery_note())
    else:
        from .mcap_reader import read_mcap

        c = read_mcap(p)
        cols = None if c.block is None else columns(c.block)
        meta, status, finished, note = c.meta, c.status, c.finished, c.recovery_note()
    if cols is None:
        raise LogError(f"{p} holds no samples")
    reports = json.loads((status or {}).get("legs", "null") or "null")
    return LogHistory(path=p, columns=cols, meta=meta, reports=reports, finished=finished,
                      recovery_note=note)


def log_columns(path: str | os.PathLike) -> dict[str, np.ndarray]:
    """The export columns of a towline log (.mcap or .rrd, finished or not; read_history)."""
    return read_history(path).columns


def select(cols: Mapping[str, np.ndarray], *, every: float | None = None,
           t_from: float | None = None, t_to: float | None = None) -> dict[str, np.ndarray]:
    """The samples in [t_from, t_to] (s), thinned to at most one per ``every`` s (the first
    sample at or after each multiple of ``every`` from t_from).  Raises InputError (naming
    --from, --to or --every) for a range outside the log or an empty selection."""
    t = np.asarray(cols["t"], float)
    if len(t) == 0:
        raise InputError("log", "empty", "a log with samples")
    t0, t1 = float(t[0]), float(t[-1])
    if every is not None and not (math.isfinite(every) and every > 0):
        raise InputError("--every", every, "a time > 0, e.g. 5s")
    for name, v in (("--from", t_from), ("--to", t_to)):
        if v is not None and not (math.isfinite(v) and t0 - 1e-9 <= v <= t1 + 1e-9):
            raise InputError(name, v, f"a time within the log, {t0:g} .. {t1:g} s")
    a = t0 if t_from is None else t_from
    b = t1 if t_to is None else t_to
    if b < a:
        raise InputError("--to", t_to, f"a time >= --from ({a:g} s)")
    keep = (t >= a - 1e-9) & (t <= b + 1e-9)
    if every is not None:
        slot = np.floor((t - a) / every + 1e-9)
        first = np.concatenate([[True], slot[1:] != slot[:-1]])
        keep &= first
    idx = np.nonzero(keep)[0]
    return {k: np.asarray(v)[idx] for k, v in cols.items()}


def check_output(path: str | os.PathLike, field: str) -> Path:
    """Refuse, before anything is computed, an output file that cannot be written."""
    p = Path(path)
    if p.is_dir():
        raise InputError(field, str(p), "a file path, not a folder")
    folder = p.parent if str(p.parent) else Path(".")
    if not folder.is_dir():
        raise InputError(field, str(p), f"a file in an existing folder ({folder} is missing)")
    if not os.access(folder, os.W_OK):
        raise InputError(field, str(p), f"a file in a writable folder ({folder})")
    return p


def write_csv(path: str | os.PathLike, cols: Mapping[str, np.ndarray]) -> Path:
    """CSV with a ``name [unit]`` header; returns the path."""
    names = [k for k in COLUMNS if k in cols]
    p = Path(path)
    with open(p, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow([f"{k} [{unit_of(k)}]" if unit_of(k) else k for k in names])
        arrs = [np.asarray(cols[k]) for k in names]
        for i in range(len(arrs[0])):
            w.writerow([_cell(a[i]) for a in arrs])
    return p


def _cell(x) -> str:
    if isinstance(x, (np.integer, int)):
        return str(int(x))
    x = float(x)
    return "" if math.isnan(x) else repr(x)


def read_csv(path: str | os.PathLike) -> tuple[dict[str, np.ndarray], dict[str, str]]:
    """(columns, units) of a CSV written by :func:`write_csv` (empty cells are NaN)."""
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    head, body = rows[0], rows[1:]
    names, units = [], {}
    for h in head:
        name, _, u = h.partition(" [")
        names.append(name)
        units[name] = u.rstrip("]")
    out = {}
    for j, n in enumerate(names):
        vals = [r[j] for r in body]
        out[n] = (np.array([int(v) for v in vals], dtype=np.int64) if n in INT_COLUMNS else
                  np.array([float(v) if v else math.nan for v in vals]))
    return out, units


def write_parquet(path: str | os.PathLike, cols: Mapping[str, np.ndarray]) -> Path:
    """Parquet with each field's unit and description in its metadata (needs pyarrow, in
    towline's 'study' extra)."""
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:  # pragma: no cover - the study extra installs it
        raise InputError("--parquet", str(path), "pyarrow installed (pip install "
                                                 "'towline[study]'), or use --csv") from None
    names = [k for k in COLUMNS if k in cols]
    fields, arrays = [], []
    for k in names:
        typ = pa.int64() if k in INT_COLUMNS else pa.float64()
        fields.append(pa.field(k, typ, metadata={"unit": unit_of(k),
                                                 "description": COLUMNS[k][1]}))
        arrays.append(pa.array(np.asarray(cols[k]), type=typ))
    schema = pa.schema(fields, metadata={"towline.units": json.dumps(
        {k: unit_of(k) for k in names})})
    p = Path(path)
    pq.write_table(pa.Table.from_arrays(arrays, schema=schema), p)
    return p


def write(path: str | os.PathLike, cols: Mapping[str, np.ndarray], fmt: str) -> Path:
    """fmt 'csv' or 'parquet'."""
    return write_csv(path, cols) if fmt == "csv" else write_parquet(path, cols)
