"""Running a study: cases out to workers, rows back into a journal, the table at the end.

Backends (both run :func:`towline.study.cases.run_batch` on the workers):

- local (default): a ``concurrent.futures.ProcessPoolExecutor`` with one process per core;
  each worker warms up (compiles or loads the numba kernels) once, in its initializer.
- dask: a ``dask.distributed.Client`` connected to a running scheduler (``--scheduler
  ADDRESS``) or given by the caller (a LocalCluster in the tests); a WorkerPlugin warms up each
  worker once, including workers that join later.

At most a bounded number of batches is in flight, so a study of a million cases does not hold a
million futures.

The journal (``<out>.journal.jsonl``, beside the output) holds a header line (the study's
fingerprint) and then one JSON line per finished case, flushed as it arrives.  A study started
again reads it and runs only the cases that are missing; a journal of another study (different
base, cases, compute or options) is refused unless ``restart`` is asked.  The table is built from
the journal's rows sorted by case index, so an interrupted-and-resumed study writes the very same
table as an uninterrupted one: rows carry no timing and JSON round-trips floats exactly.
"""

from __future__ import annotations

import json
import math
import os
import sys
from concurrent.futures import FIRST_COMPLETED
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterator

from towline import __version__
from towline.errors import InputError, SolverError

from . import cases as C
from .spec import Study

JOURNAL_VERSION = 1


# ---------------------------------------------------------------------------- journal
def journal_path(out: str | Path) -> Path:
    out = Path(out)
    return out.with_name(out.name + ".journal.jsonl")


def _json_default(o: Any) -> Any:
    if hasattr(o, "item"):  # numpy scalars
        return o.item()
    return repr(o)


class Journal:
    """Append-only JSONL of finished cases."""

    def __init__(self, path: Path, study: Study, n_cases: int, restart: bool = False):
        self.path = path
        self.fingerprint = study.fingerprint()
        self.rows: dict[int, dict[str, Any]] = {}
        header = {"journal": JOURNAL_VERSION, "study": self.fingerprint, "name": study.name,
                  "compute": study.compute, "n_cases": n_cases, "towline": __version__}
        if path.exists() and not restart:
            self._load(path)
            self._fh = open(path, "a+", encoding="utf-8")
            self._fh.seek(0, os.SEEK_END)
            if self._fh.tell() > 0:  # a line cut off by a kill: start a fresh line
                self._fh.seek(self._fh.tell() - 1)
                last = self._fh.read(1)
                if last != "\n":
                    self._fh.write("\n")
        else:
            path.parent.mkdir(parents=True, exist_ok=True)
            self._fh = open(path, "w", encoding="utf-8")
            self._write(header)

    def _load(self, path: Path) -> None:
        with open(path, encoding="utf-8") as fh:
            lines = fh.read().split("\n")
        try:
            head = json.loads(lines[0])
        except (json.JSONDecodeError, IndexError):
            raise InputError("journal", str(path), "a study journal (delete it or use "
                             "--restart)") from None
        if head.get("study") != self.fingerprint:
            raise InputError("journal", str(path), "the journal of this same study: the study "
                             "file changed since it was written (use --restart to start over, "
                             "or another --out)")
        for line in lines[1:]:
            if not line.strip():
                continue
            try:
                row = json.loads(line)
            except json.JSONDecodeError:  # the last line of a killed run
                continue
            self.rows.setdefault(int(row["case"]), row)

    def _write(self, obj: dict[str, Any]) -> None:
        self._fh.write(json.dumps(obj, default=_json_default, allow_nan=True) + "\n")
        self._fh.flush()

    def add(self, row: dict[str, Any]) -> None:
        if row["case"] in self.rows:
            return
        self.rows[row["case"]] = row
        self._write(row)

    def close(self) -> None:
        try:
            os.fsync(self._fh.fileno())
        except OSError:
            pass
        self._fh.close()


# ---------------------------------------------------------------------------- backends
def _die_with(parent_pid: int) -> None:
    """Make this worker process die with the study process ``parent_pid`` even when that is
    killed outright (SIGKILL: no cleanup runs there).  On Linux the kernel sends SIGKILL to
    the worker when its parent (the forkserver, which itself exits when the study's end of
    its pipe closes) dies (prctl PR_SET_PDEATHSIG); everywhere, a daemon thread checks every
    half second that the study process is still there (the numba kernels release the GIL,
    so it runs while a case computes)."""
    import threading

    if sys.platform.startswith("linux"):
        try:
            import ctypes
            import signal as _signal

            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(1, int(_signal.SIGKILL), 0, 0, 0)  # PR_SET_PDEATHSIG = 1
        except (OSError, AttributeError):  # pragma: no cover - no prctl (exotic libc)
            pass

    def watch():
        import time

        while True:
            time.sleep(0.5)
            try:
                os.kill(parent_pid, 0)
            except ProcessLookupError:
                os._exit(1)
            except PermissionError:  # pragma: no cover - the pid was reused by another user
                os._exit(1)

    threading.Thread(target=watch, name="towline-study-parent-watch", daemon=True).start()


def _init_worker(compute: str, options: dict[str, Any], parent_pid: int | None = None) -> None:
    if parent_pid is not None:
        _die_with(parent_pid)
    C.warm_up(compute, options)


class LocalBackend:
    name = "local"

    def __init__(self, workers: int | None, compute: str, options: dict[str, Any]):
        import multiprocessing as mp
        from concurrent.futures import ProcessPoolExecutor

        self.workers = workers or os.cpu_count() or 1
        # forkserver: no fork of a parent that may hold threads (tqdm's monitor, dask)
        ctx = mp.get_context("forkserver" if sys.platform != "win32" else "spawn")
        self._make = lambda: ProcessPoolExecutor(max_workers=self.workers, mp_context=ctx,
                                                 initializer=_init_worker,
                                                 initargs=(compute, options, os.getpid()))
        self.ex = self._make()
        self.isolating = False
        self.ever_ok = False

    @staticmethod
    def failure_kind(e: BaseException) -> str:
        from concurrent.futures.process import BrokenProcessPool

        return "pool-broken" if isinstance(e, BrokenProcessPool) else "case"

    def restart(self) -> None:
        self.ex.shutdown(wait=False, cancel_futures=True)
        self.ex = self._make()

    def submit(self, batch):
        return self.ex.submit(C.run_batch, batch)

    def wait(self, futures):
        from concurrent.futures import wait

        done, _ = wait(futures, return_when=FIRST_COMPLETED)
        return done

    def close(self, cancel: bool = False) -> None:
        self.ex.shutdown(wait=not cancel, cancel_futures=cancel)


class DaskBackend:
    name = "dask"

    def __init__(self, client, compute: str, options: dict[str, Any], own: bool = False):
        from .dask_support import WarmUp

        self.client = client
        self.own = own
        client.register_plugin(WarmUp(compute, options), name=f"towline-study-warm-up-{compute}")
        n = sum(client.nthreads().values())
        self.workers = max(1, n)
        self.isolating = False
        self.ever_ok = False

    @staticmethod
    def failure_kind(e: BaseException) -> str:
        """KilledWorker: the case killed a worker (dask retried it): a failed case.  Anything
        else raised by run_batch's machinery (it catches the cases' own errors) is the
        cluster's: no module towline on the workers, a lost connection."""
        from distributed import KilledWorker

        return "case" if isinstance(e, KilledWorker) else "infrastructure"

    def restart(self) -> None:  # pragma: no cover - dask reschedules by itself
        pass

    def submit(self, batch):
        return self.client.submit(C.run_batch, batch, pure=False)

    def wait(self, futures):
        from distributed import wait

        done, _ = wait(list(futures), return_when="FIRST_COMPLETED")
        return done

    def close(self, cancel: bool = False) -> None:
        if self.own:
            self.client.close()


def connect(address: str):
    """A dask.distributed Client for a running scheduler ('tcp://host:8786')."""
    try:
        from distributed import Client
    except ImportError:
        raise InputError("--scheduler", address, "dask.distributed installed "
                         "(pip install 'towline[study]')") from None
    try:
        return Client(address, timeout="10s")
    except (OSError, TimeoutError) as e:
        raise InputError("--scheduler", address, f"the address of a running dask scheduler "
                         f"({type(e).__name__}: {e})") from None


# ---------------------------------------------------------------------------- running
@dataclass
class StudyRun:
    """What a run did: rows done of the total, failures, the table if complete."""

    n_cases: int
    n_done: int
    n_new: int
    n_failed: int
    journal: Path
    table: Any = None  # a pyarrow.Table once every case is done

    @property
    def complete(self) -> bool:
        return self.n_done == self.n_cases


def _batches(tasks: list[dict[str, Any]], size: int) -> Iterator[list[dict[str, Any]]]:
    for i in range(0, len(tasks), size):
        yield tasks[i:i + size]


def _failed_rows(batch, e: BaseException, died: bool = False) -> list[dict[str, Any]]:
    what = "the worker process died running this case" if died else "worker failed"
    msg = f"{what}: {type(e).__name__}: {e}"
    return [{"case": t["index"], "outputs": {}, "success": False, "message": msg} for t in batch]


def _drive(backend, source: Iterator[list[dict[str, Any]]], record) -> None:
    """Keep a bounded number of batches in flight until the source is empty.

    A worker that dies (a crash in compiled code, out of memory) fails only the cases it was
    running: the local pool is restarted and the batches that were in flight are run again one
    at a time, so the one that kills its worker is found and recorded as a failure.  An error
    of the machinery itself (every worker dies at once, a dask worker that cannot import
    towline) stops the study with the completed cases kept in the journal."""
    inflight: dict[Any, list[dict[str, Any]]] = {}
    max_inflight = 4 * backend.workers
    suspects: list[list[dict[str, Any]]] = []   # batches to rerun alone after a crash
    deaths_in_a_row = 0
    held: list[dict[str, Any]] = []  # crash rows kept back until some case has succeeded
    while True:
        if suspects:
            if not inflight:
                b = suspects.pop(0)
                inflight[backend.submit(b)] = b
        else:
            while len(inflight) < max_inflight:
                b = next(source, None)
                if b is None:
                    break
                inflight[backend.submit(b)] = b
        if not inflight:
            if held:
                record(held)
            return
        for f in backend.wait(inflight.keys()):
            b = inflight.pop(f)
            try:
                rows = f.result()
            except Exception as e:  # noqa: BLE001 - sorted out below
                kind = backend.failure_kind(e)
                if kind == "infrastructure":
                    raise SolverError(f"the {backend.name} workers failed: "
                                      f"{type(e).__name__}: {e}") from e
                if kind == "pool-broken":
                    if len(b) == 1 and (backend.isolating or not inflight):
                        # this case killed its worker on its own: it failed
                        deaths_in_a_row += 1
                        if deaths_in_a_row >= 3 and not backend.ever_ok:
                            raise SolverError(f"the {backend.name} worker processes die on "
                                              f"start ({type(e).__name__}: {e})") from e
                        held.extend(_failed_rows(b, e, died=True))
                        if backend.ever_ok:  # not a pool that cannot start: record now
                            record(held)
                            held.clear()
                    else:  # one of these killed the pool: rerun them one case at a time
                        suspects.extend([t] for t in b)
                    for other in inflight.values():
                        suspects.extend([t] for t in other)
                    inflight.clear()
                    backend.restart()
                    backend.isolating = bool(suspects)
                    break
                record(_failed_rows(b, e, died=True))
                continue
            deaths_in_a_row = 0
            backend.ever_ok = True
            if held:
                record(held)
                held.clear()
            if not suspects:
                backend.isolating = False
            record(rows)


def run_study(study: Study, out: str | Path, *, client=None, scheduler: str | None = None,
              workers: int | None = None, batch_size: int | None = None,
              limit: int | None = None,
              restart: bool = False, progress: bool = True, on_row=None) -> StudyRun:
    """Run the study's missing cases and, once all are done, return the table.

    client: a dask.distributed Client to use; scheduler: an address to connect to (else a local
    process pool of ``workers`` processes, default all cores).  batch_size: cases per task
    (default: 1 for transients, up to 32 for the cheap kinds).  limit: run at most this many
    new cases, then stop (the journal keeps them; run again to go on).  on_row: called with
    each new row as it is journaled (monitoring, benchmarks).  The table does not
    depend on the backend, the number of workers, the batch size or interruptions."""
    if batch_size is not None and batch_size < 1:
        raise InputError("--batch", batch_size, "a whole number >= 1")
    if workers is not None and workers < 1:
        raise InputError("--workers", workers, "a whole number >= 1")
    all_cases = study.cases()
    journal = Journal(journal_path(out), study, len(all_cases), restart=restart)
    n_failed = sum(1 for r in journal.rows.values() if not r["success"])
    todo = [c for c in all_cases if c.index not in journal.rows]
    if limit is not None:
        todo = todo[:max(0, limit)]
    tasks = [{"index": c.index, "compute": study.compute, "raw": study.case_raw(c),
              "options": study.options} for c in todo]
    n_new = 0
    if tasks:
        if client is not None:
            backend: Any = DaskBackend(client, study.compute, study.options)
        elif scheduler:
            backend = DaskBackend(connect(scheduler), study.compute, study.options, own=True)
        else:
            backend = LocalBackend(min(workers or os.cpu_count() or 1, len(tasks)),
                                   study.compute, study.options)
        if batch_size is None:  # cheap kinds: a few batches per worker, not one case per task
            cheap = study.compute in ("steady", "describe")
            batch_size = max(1, min(32, len(tasks) // (8 * backend.workers))) if cheap else 1
        from tqdm import tqdm

        bar = tqdm(total=len(all_cases), initial=len(journal.rows), unit="case",
                   desc=f"{study.name} ({study.compute}, {backend.name} x{backend.workers})",
                   disable=not progress, dynamic_ncols=True, file=sys.stderr)

        def record(rows):
            nonlocal n_new, n_failed
            for row in rows:
                journal.add(row)
                if on_row is not None:
                    on_row(row)
                n_new += 1
                n_failed += not row["success"]
            bar.update(len(rows))
            bar.set_postfix(failed=n_failed, refresh=False)

        cancelled = True
        try:
            _drive(backend, _batches(tasks, batch_size), record)
            cancelled = False
        finally:
            bar.close()
            journal.close()
            backend.close(cancel=cancelled)
    else:
        journal.close()
    run = StudyRun(n_cases=len(all_cases), n_done=len(journal.rows), n_new=n_new,
                   n_failed=n_failed, journal=journal.path)
    if run.complete:
        run.table = build_table(study, journal.rows)
    return run


# ---------------------------------------------------------------------------- the table
def columns(study: Study) -> list[tuple[str, str, str]]:
    """(name, type, unit/description) of every column, in order."""
    from towline.scenario import SCHEMA
    from towline.units import SI_UNIT

    cols = [("case", "int", "index of the case in the study (row order)")]
    for p in study.parameters:
        if p.key == "preset":
            unit = "preset name"
        else:
            sec, fld = p.key.split(".", 1)
            kind = SCHEMA.get(sec, {}).get(fld)
            unit = SI_UNIT.get(kind, "") if kind else "option"
            unit = unit or "-"
        cols.append((p.key, "float" if p.numeric else "str", f"input, {unit} ({p.how})"))
    cols += [(k, t, d) for k, (t, d) in C.output_columns(study.compute,
                                                         study.n_legs).items()]
    cols += [("success", "bool", "the case computed"), ("message", "str", "why not")]
    return cols


def _cell(v: Any, typ: str) -> Any:
    if v is None:
        return None
    if typ == "float":
        try:
            return float(v)
        except (TypeError, ValueError):
            return math.nan
    if typ == "int":
        return int(v)
    if typ == "bool":
        return bool(v)
    return str(v)


def build_table(study: Study, rows: dict[int, dict[str, Any]]):
    """A pyarrow.Table, one row per case sorted by case index, fixed columns and types."""
    import pyarrow as pa

    pa_type = {"float": pa.float64(), "int": pa.int64(), "bool": pa.bool_(), "str": pa.string()}
    cols = columns(study)
    cases = {c.index: c for c in study.cases()}
    data: dict[str, list[Any]] = {name: [] for name, _, _ in cols}
    for i in sorted(rows):
        row, case = rows[i], cases[i]
        for name, typ, _ in cols:
            if name == "case":
                v = i
            elif name in case.inputs:
                v = case.inputs[name]
            elif name in ("success", "message"):
                v = row[name]
            else:
                v = row["outputs"].get(name, math.nan if typ == "float" else None)
            data[name].append(_cell(v, typ))
    fields = [pa.field(name, pa_type[typ], metadata={"unit": desc}) for name, typ, desc in cols]
    meta = {"towline.study": study.name, "towline.compute": study.compute,
            "towline.fingerprint": study.fingerprint(), "towline.version": __version__}
    return pa.table(data, schema=pa.schema(fields, metadata=meta))


def write_table(table, out: str | Path) -> Path:
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    suffix = out.suffix.lower()
    if suffix == ".parquet":
        import pyarrow.parquet as pq

        pq.write_table(table, out)
    elif suffix == ".csv":
        import pyarrow.csv as pacsv

        pacsv.write_csv(table, out)
    else:
        raise InputError("--out", str(out), "a file ending in .parquet or .csv")
    return out


def read_table(path: str | Path):
    path = Path(path)
    if path.suffix.lower() == ".parquet":
        import pyarrow.parquet as pq

        return pq.read_table(path)
    import pyarrow.csv as pacsv

    return pacsv.read_csv(path)
