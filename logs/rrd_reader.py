"""Read a towline .rrd back into the export columns, with Rerun's own reader
(``rerun.chunk.RrdReader``), for `towline export` and `towline plot` without the .mcap.

What is read (logs/rerun_sink.py, "What `towline export` and `towline plot` read"): every
lumped/series.py INPUTS quantity of every sample, float64, from the plots' Scalars rows and the
``towline:history`` component of the ``world/body`` rows (rerun_sink.history_sources), the run's
facts from the static ``towline/run`` document and its end from ``towline/status``.  The
columns are then lumped/series.py derive_from's, the same numbers the .mcap of the run gives.

A recording cut short (a killed run) is read as far as its complete frames go
(logs/cli.py repair_rrd): the samples every entity holds up to the cut, ``finished`` False
and no status.  A recording written before the history was logged raises one line naming
what it lacks and pointing to the .mcap written beside it.
"""

from __future__ import annotations

import json
import tempfile
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from towline.lumped.series import INPUTS, derive_from
from towline.lumped.stream import RunMeta

from .errors import LogError
from .rerun_sink import HISTORY, RUN_DOC, STATUS_DOC, TIMELINE, history_sources

_TEXT = "TextDocument:text"


@dataclass
class RrdContents:
    """What :func:`read_rrd` restored from an .rrd."""

    path: Path
    meta: RunMeta | None
    columns: dict[str, np.ndarray] | None  # lumped/series.py derive columns; None: no sample
    finished: bool  # the run's end (towline/status) was written: the sink was closed
    status: dict[str, str] | None  # as the MCAP's towline.status metadata
    note: str = ""  # how a cut-short file was recovered

    @property
    def n_samples(self) -> int:
        return 0 if self.columns is None else len(self.columns["t"])

    def recovery_note(self) -> str:
        """One line for an unfinished recording: how much was recovered."""
        if self.finished:
            return ""
        span = (f", t = {self.columns['t'][0]:g} .. {self.columns['t'][-1]:g} s"
                if self.n_samples else "")
        why = f" ({self.note})" if self.note else ""
        return (f"{self.path} was not finished (the run was killed or the file cut short){why}; "
                f"recovered {self.n_samples} samples{span}")


def _scan(path: Path, sources) -> tuple[dict[str, str], dict]:
    """(static documents, {(entity, component): [(sim_time ns, (rows, width) values)]})."""
    from rerun.chunk import RrdReader

    wanted = {(e, c) for e, c, _ in sources.values()}
    ents = {e for e, _ in wanted}
    docs: dict[str, str] = {}
    parts: dict[tuple[str, str], list] = {k: [] for k in wanted}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # "no footer" of a cut-short file: said by the caller
        for ch in RrdReader(path).stream():
            ent = ch.entity_path.lstrip("/")
            if ent in (RUN_DOC, STATUS_DOC) and ch.is_static:
                rb = ch.to_record_batch()
                if _TEXT in rb.schema.names and rb.num_rows:
                    docs[ent] = rb.column(_TEXT).to_pylist()[-1][0]
                continue
            if ent not in ents or ch.is_static or not ch.num_rows:
                continue
            rb = ch.to_record_batch()
            if TIMELINE not in rb.schema.names:
                continue
            t = rb.column(TIMELINE).cast("int64").to_numpy()
            for e, comp in wanted:
                if e == ent and comp in rb.schema.names:
                    parts[(e, comp)].append((t, _matrix(rb.column(comp), path, ent, comp)))
    return docs, parts


def _matrix(arr, path, ent, comp) -> np.ndarray:
    """A list<float64> column of equal-length rows -> (rows, width) float64."""
    n = len(arr)
    if arr.null_count:
        raise LogError(f"{path}: {ent} {comp} has empty rows (not a towline recording?)")
    flat = np.asarray(arr.flatten().to_numpy(zero_copy_only=False), dtype=np.float64)
    if n and flat.size % n:
        raise LogError(f"{path}: {ent} {comp} rows differ in length")
    return flat.reshape(n, -1 if n else 0)


def _series(parts) -> tuple[np.ndarray, np.ndarray] | None:
    """Concatenated rows (sim_time ns, values) in time order (stable: rows sent in order)."""
    if not parts:
        return None
    t = np.concatenate([p[0] for p in parts])
    v = np.concatenate([p[1] for p in parts])
    order = np.argsort(t, kind="stable")
    return t[order], v[order]


def _mcap_hint(path: Path) -> str:
    m = path.with_suffix(".mcap")
    return (f"the .mcap beside it has them: towline export {m.name} / towline plot {m.name}"
            if m.exists() else f"the run's .mcap ({m.name}) has them")


def missing_line(path: Path, missing: list[str]) -> str:
    """The one line for a recording that lacks what export and plot need."""
    return (f"{path} was written by an older towline: it lacks {', '.join(missing)}; "
            f"{_mcap_hint(path)}")


def read_rrd(path: str | Path) -> RrdContents:
    """Load the history of a towline .rrd.  Raises LogError (one line) for a file that is not
    a readable recording, or one that lacks the history (:func:`missing_line`)."""
    from .cli import repair_rrd
    from .mcap_reader import _meta_from

    path = Path(path)
    if not path.is_file():
        raise LogError(f"cannot open {path}: no such file")
    sources = history_sources()
    note = ""
    try:
        docs, parts = _scan(path, sources)
    except Exception as e:  # noqa: BLE001 - Rerun's reader on a file cut mid-frame
        docs, n = None, 0
        with tempfile.TemporaryDirectory(prefix="towline-rrd-") as d:
            dst = Path(d) / path.name
            try:
                n = repair_rrd(path, dst)
                if n:
                    docs, parts = _scan(dst, sources)
            except Exception:  # noqa: BLE001 - not even its frames: the first error says why
                docs = None
        if docs is None:
            raise LogError(f"{path} is not a readable Rerun recording ({e})") from None
        note = f"cut short ({e}); kept its {n} complete frames"
    run = json.loads(docs[RUN_DOC]) if RUN_DOC in docs else None
    series = {k: _series(v) for k, v in parts.items()}
    missing = [k for k, (e, c, j) in sources.items()
               if series[(e, c)] is None or series[(e, c)][1].shape[1] <= j]
    if run is None or "rrd_history" not in run:
        missing.append("the run's facts (towline/run)")
    any_rows = any(s is not None and len(s[0]) for s in series.values())
    if missing and (any_rows or run is None):
        raise LogError(missing_line(path, missing))
    if run is not None and run.get("history") != list(HISTORY):
        raise LogError(f"{path}: its history columns {run.get('history')} are not this "
                       f"towline's {list(HISTORY)}; {_mcap_hint(path)}")
    meta = _meta_from(run)
    if run.get("scenario_text") is not None:
        object.__setattr__(meta, "scenario_text", run["scenario_text"])
    status = json.loads(docs[STATUS_DOC]) if STATUS_DOC in docs else None
    out = RrdContents(path=path, meta=meta, columns=None, finished=status is not None,
                      status=status, note=note)
    if missing:  # no sample at all (a run killed before its first flush)
        return out
    # every entity's rows are sent per block in the same order: a cut-short file holds a
    # prefix of each; the samples all of them hold
    n = min(len(s[0]) for s in series.values())
    t_ref = None
    for key, s in series.items():
        if t_ref is None:
            t_ref = s[0][:n]
        elif not np.array_equal(s[0][:n], t_ref):
            raise LogError(f"{path}: the rows of {key[0]} do not line up with the others' "
                           "sim_time (not a towline recording?)")
    if n == 0:
        return out
    x = {k: series[(e, c)][1][:n, j] for k, (e, c, j) in sources.items()}
    x["leg"] = x["leg"].astype(np.int64)
    assert set(x) == set(INPUTS)
    out.columns = derive_from(x)
    return out
