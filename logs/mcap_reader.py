"""Read a towline MCAP file back into arrays, including files that were never finished.

The file is read front to back, record by record (no reliance on the summary at the end), so a
file cut short by a killed process yields every complete chunk before the cut.  Chunks whose
CRC does not match are reported and skipped.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from mcap.exceptions import InvalidMagic
from mcap.records import (Attachment, Channel, Chunk, DataEnd, Footer, Header, Message,
                          Metadata, Schema)
from mcap.stream_reader import StreamReader, breakup_chunk

from towline.lumped.stream import RunMeta, SampleBlock

from .errors import LogError
from .mcap_sink import TOPIC_STATE
from .schemas import decode_cable_state

_ARRAY_KEYS = ("t", "r", "v", "tension", "vehicle_pos", "vehicle_vel", "vehicle_heading",
               "body_radius", "body_depth", "top_tension", "lag_angle", "convergence", "leg",
               "deployed_length", "n_deployed")


@dataclass
class LogContents:
    """What an MCAP file holds, as restored by :func:`read_mcap`."""

    path: Path
    meta: RunMeta | None
    block: SampleBlock | None  # None when no sample was recovered
    finished: bool  # the file has its footer (was closed cleanly)
    status: dict[str, str] | None  # the run's end (towline.status metadata), if written
    channels: dict[str, dict] = field(default_factory=dict)  # topic -> schema, encoding, count
    attachments: list[tuple[str, str, int]] = field(default_factory=list)  # name, media, bytes
    attachment_data: dict[str, bytes] = field(default_factory=dict)
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)
    n_chunks: int = 0
    problems: list[str] = field(default_factory=list)
    library: str = ""

    @property
    def n_samples(self) -> int:
        return 0 if self.block is None else len(self.block)

    @property
    def time_span(self) -> tuple[float, float]:
        if self.block is None:
            return (math.nan, math.nan)
        return (float(self.block.t[0]), float(self.block.t[-1]))

    def recovery_note(self) -> str:
        """One line for an unfinished file: how much was recovered."""
        if self.finished:
            return ""
        t0, t1 = self.time_span
        span = f", t = {t0:g} .. {t1:g} s" if self.n_samples else ""
        why = f" ({self.problems[0]})" if self.problems else ""
        return (f"{self.path} was not finished (the run was killed or the file cut short){why}; "
                f"recovered {self.n_samples} samples from {self.n_chunks} complete chunks{span}")

    def describe(self) -> str:
        """Human-readable summary for `towline info`."""
        L = [f"{self.path}: MCAP, written by {self.library or '?'}"]
        L.append("  state: " + ("finished cleanly" if self.finished else "NOT finished"))
        if self.status:
            L.append(f"  run ended: {self.status.get('reason', '?')}"
                     + (f" ({self.status['message']})" if self.status.get("message") else "")
                     + f", t_end = {float(self.status.get('t_end', 'nan')):g} s")
        if self.meta is not None:
            m = self.meta
            L.append(f"  towline version {m.version}; {m.n_nodes} nodes; scenario "
                     f"{m.scenario_name or '(unnamed)'}; {len(m.legs)} legs"
                     + ("; steady overlay" if m.steady_overlay is not None else ""))
            if m.solver:
                L.append("  solver: " + ", ".join(f"{k}={v}" for k, v in m.solver.items()))
        t0, t1 = self.time_span
        L.append(f"  samples: {self.n_samples}" + (f", t = {t0:g} .. {t1:g} s" if self.n_samples
                                                   else ""))
        L.append(f"  chunks: {self.n_chunks}")
        L.append("  channels:")
        for topic, c in sorted(self.channels.items()):
            L.append(f"    {topic:<18} {c['schema']:<22} {c['encoding']:<9} {c['count']} msgs")
        for name, media, size in self.attachments:
            L.append(f"  attachment: {name} ({media}, {size} bytes)")
        for name in self.metadata:
            L.append(f"  metadata: {name}")
        for p in self.problems:
            L.append(f"  problem: {p}")
        if not self.finished:
            L.append("  " + self.recovery_note())
        return "\n".join(L)


def _meta_from(md: dict[str, str]) -> RunMeta:
    ov = json.loads(md.get("steady_overlay", "null"))
    return RunMeta(
        scenario=json.loads(md.get("scenario", "{}")),
        model_options=json.loads(md.get("model_options", "{}")),
        solver=json.loads(md.get("solver", "{}")),
        version=md.get("version", "?"),
        n_nodes=int(md.get("n_nodes", "0")),
        scenario_text=None,
        scenario_name=md.get("scenario_name") or None,
        steady_overlay=None if ov is None else np.asarray(ov, dtype=float),
        legs=json.loads(md.get("legs", "[]")),
    )


def read_mcap(path: str | Path) -> LogContents:
    """Load a towline MCAP file.  Raises :class:`logs.errors.LogError` (one clear line) when the
    file is missing or is not an MCAP file; a file cut short is returned with ``finished`` False
    and what could be recovered (see :meth:`LogContents.recovery_note`)."""
    path = Path(path)
    try:
        f = open(path, "rb")
    except OSError as e:
        raise LogError(f"cannot open {path}: {e.strerror or e}") from None
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    counts: dict[int, int] = {}
    states: list[bytes] = []
    out = LogContents(path=path, meta=None, block=None, finished=False, status=None)
    scenario_text = None
    with f:
        reader = StreamReader(f, emit_chunks=True, validate_crcs=False)
        records = reader.records
        while True:
            try:
                rec = next(records)
            except StopIteration:
                break
            except InvalidMagic:
                if out.n_chunks == 0 and not channels and not out.library:
                    raise LogError(f"{path} is not an MCAP file (bad magic bytes)") from None
                out.problems.append("bad magic at the end")
                break
            except Exception as e:  # truncated record, garbage length...
                if not out.library and type(e).__name__ == "EndOfFile":
                    raise LogError(f"{path} is cut off before its first record "
                                   "(nothing to recover)") from None
                if not out.library:
                    raise LogError(f"{path} is not a readable MCAP file "
                                   f"({type(e).__name__}: {e})") from None
                out.problems.append(f"file ends in a partial record ({type(e).__name__})")
                break
            if isinstance(rec, Header):
                out.library = rec.library or "?"
                continue
            if isinstance(rec, Chunk):
                try:
                    inner = breakup_chunk(rec, validate_crc=True)
                except Exception as e:
                    out.problems.append(f"skipped a corrupt chunk at t = "
                                        f"{rec.message_start_time / 1e9:g} s ({type(e).__name__})")
                    continue
                out.n_chunks += 1
            else:
                inner = [rec]
            for r in inner:
                if isinstance(r, Message):
                    counts[r.channel_id] = counts.get(r.channel_id, 0) + 1
                    ch = channels.get(r.channel_id)
                    if ch is not None and ch.topic == TOPIC_STATE:
                        states.append(r.data)
                elif isinstance(r, Schema):
                    schemas[r.id] = r
                elif isinstance(r, Channel):
                    channels[r.id] = r
                elif isinstance(r, Metadata):
                    out.metadata[r.name] = dict(r.metadata)
                elif isinstance(r, Attachment):
                    out.attachments.append((r.name, r.media_type, len(r.data)))
                    out.attachment_data[r.name] = bytes(r.data)
                    scenario_text = r.data.decode(errors="replace")
                elif isinstance(r, (DataEnd,)):
                    pass
                elif isinstance(r, Footer):
                    out.finished = True
    for cid, ch in channels.items():
        sch = schemas.get(ch.schema_id)
        out.channels[ch.topic] = {"schema": sch.name if sch else "(none)",
                                  "encoding": ch.message_encoding, "count": counts.get(cid, 0)}
    if "towline.run" in out.metadata:
        out.meta = _meta_from(out.metadata["towline.run"])
        if scenario_text is not None:
            object.__setattr__(out.meta, "scenario_text", scenario_text)
    out.status = out.metadata.get("towline.status")
    if states:
        try:
            out.block = _block_from_states(states)
        except Exception as e:
            raise LogError(f"{path}: the state channel cannot be decoded ({e})") from None
    return out


def _block_from_states(states: list[bytes]) -> SampleBlock:
    rows = [decode_cable_state(b) for b in states]
    cols = {}
    for k in _ARRAY_KEYS:
        vals = [row[k] for row in rows]
        if k in ("leg", "n_deployed"):
            cols[k] = np.asarray(vals, dtype=np.int64)
        elif isinstance(vals[0], np.ndarray):
            cols[k] = np.stack(vals)
        else:
            cols[k] = np.asarray(vals, dtype=np.float64)
    return SampleBlock(**cols)
