"""MCAP sink: the archive of record of a run, written while the run goes.

Chunks are zstd-compressed.  A chunk is normally closed only when it fills (``chunk_bytes``); to
bound what a killed process loses, a flusher thread closes the open chunk, writes it and fsyncs
the file every ``flush_interval_s`` seconds of wall time (mcap 1.6's ``Writer.flush()`` closes
the chunk in progress).  A SIGKILLed run thus loses at most the last interval; the reader
(:mod:`logs.mcap_reader`) recovers every complete chunk of a file without a summary.
"""

from __future__ import annotations

import itertools
import json
import math
import os
import threading
from pathlib import Path

import numpy as np
from mcap.opcode import Opcode
from mcap.records import MessageIndex
from mcap.writer import CompressionType, Writer

from lumped.stream import RunMeta, RunStatus, SampleBlock

from . import schemas as S
from ._safe import BlockBuffer, Flusher, defer_sigint, fsync

FORMAT_VERSION = "1"
WORLD, VEHICLE, BODY, MAP = "world", "vehicle", "body", "map"

TOPIC_STATE = "/towline/state"
TOPIC_SERIES = "/towline/series"
TOPIC_VEHICLE = "/towline/vehicle"
TOPIC_POINTS = "/cable/points"
TOPIC_LINE = "/cable/line"
TOPIC_TF = "/tf"


def ns_of(t: np.ndarray) -> np.ndarray:
    """Simulation time (s) -> MCAP log time (integer ns, >= 0)."""
    return np.maximum(np.rint(np.asarray(t, dtype=float) * 1e9), 0).astype(np.int64)


# MCAP Message record header: opcode, record length, channel id, sequence, log and publish time
_HEAD_DTYPE = np.dtype([("op", "u1"), ("len", "<u8"), ("ch", "<u2"), ("seq", "<u4"),
                        ("lt", "<u8"), ("pt", "<u8")])
assert _HEAD_DTYPE.itemsize == 31


class _FastMessageIndex(MessageIndex):
    """mcap's MessageIndex, written with one numpy call instead of two struct packs a record
    (the same bytes)."""

    def write(self, stream) -> None:
        stream.start_record(Opcode.MESSAGE_INDEX)
        stream.write2(self.channel_id)
        stream.write4(len(self.records) * 16)
        stream.write(np.asarray(self.records, dtype="<u8").reshape(-1).tobytes())
        stream.finish_record()


def add_messages(w: Writer, chans: list[int], times: list[int], datas: list[bytes]) -> int:
    """``w.add_message(c, t, d, t)`` for many messages at once (log time = publish time).

    mcap 1.6's add_message costs ~10 us a message in Python (a record object, struct packs,
    index and statistics updates); this writes the same Message records into the open chunk in
    one go and does the same bookkeeping.  Falls back to add_message when the Writer's
    internals are not the ones this was written against.  Returns the payload bytes."""
    cb = getattr(w, "_Writer__chunk_builder", None)
    st = getattr(w, "_Writer__statistics", None)
    rb = getattr(cb, "record_writer", None)
    buf = getattr(rb, "_buffer", None)
    if cb is None or st is None or buf is None or not hasattr(cb, "message_indices") \
            or not hasattr(w, "_Writer__maybe_finalize_chunk"):
        for c, t, d in zip(chans, times, datas):
            w.add_message(c, t, d, t)
        return sum(map(len, datas))
    if not chans:
        return 0
    m = len(chans)
    lens = np.fromiter(map(len, datas), dtype=np.int64, count=m)
    ch = np.asarray(chans, dtype=np.int64)
    lt = np.asarray(times, dtype=np.int64)
    hdr = np.zeros(m, dtype=_HEAD_DTYPE)
    hdr["op"] = 5
    hdr["len"] = 22 + lens
    hdr["ch"] = ch
    hdr["lt"] = lt
    hdr["pt"] = lt
    raw = hdr.tobytes()
    parts: list = [None] * (2 * m)
    parts[0::2] = [raw[i:i + 31] for i in range(0, 31 * m, 31)]
    parts[1::2] = datas
    off = rb.count + np.concatenate([[0], np.cumsum(31 + lens)[:-1]])
    buf.write(b"".join(parts))
    idx = cb.message_indices
    cmc = st.channel_message_counts
    for c in np.unique(ch).tolist():
        sel = ch == c
        mi = idx.get(c)
        if mi is None:
            mi = idx[c] = _FastMessageIndex(channel_id=c, records=[])
        mi.records.extend(zip(lt[sel].tolist(), off[sel].tolist()))
        cmc[c] += int(sel.sum())
    total = int(lens.sum())
    t0, t1 = int(lt.min()), int(lt.max())
    if cb.num_messages == 0:
        cb.message_start_time = t0
    else:
        cb.message_start_time = min(cb.message_start_time, t0)
    cb.message_end_time = max(cb.message_end_time, t1)
    cb.num_messages += m
    st.message_start_time = t0 if st.message_count == 0 else min(st.message_start_time, t0)
    st.message_end_time = max(st.message_end_time, t1)
    st.message_count += m
    w._Writer__maybe_finalize_chunk()
    return total


def _jsonable(x):
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, (np.floating, np.integer)):
        return x.item()
    raise TypeError(f"not JSON-able: {type(x).__name__}")


def _dumps(x) -> str:
    return json.dumps(x, default=_jsonable, allow_nan=True)


class McapSink:
    """Writes one run to ``path`` (.mcap).  See the README section 'Logs' for the channels."""

    def __init__(self, path: str | os.PathLike, *, flush_interval_s: float = 2.0,
                 scene_interval_s: float = 10.0, tension_scale: float | None = None,
                 chunk_bytes: int = 4 * 1024 * 1024, compression: str = "lz4",
                 buffer_samples: int = 2000):
        self.path = Path(path)
        self.flush_interval_s = float(flush_interval_s)
        self.scene_interval_s = float(scene_interval_s)
        self.tension_scale = tension_scale
        self._chunk_bytes = int(chunk_bytes)
        self._compression = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4,
                             "none": CompressionType.NONE}[compression]
        self.buffer_samples = max(1, int(buffer_samples))
        self._pending = BlockBuffer(self.buffer_samples)
        self._lock = threading.RLock()
        self._file = None
        self._writer: Writer | None = None
        self._flusher: Flusher | None = None
        self._closed = False
        self._dirty = False
        self._last_scene_t = -math.inf
        self._t_last = -math.inf
        self.n_written = 0  # samples handed to the writer
        self.n_flushed = 0  # samples known to be on disk
        self.bytes_written = 0

    # -- SampleSink ------------------------------------------------------------------------
    def open(self, meta: RunMeta) -> None:
        with defer_sigint(), self._lock:
            self.meta = meta
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._file = open(self.path, "wb")
            w = self._writer = Writer(self._file, chunk_size=self._chunk_bytes,
                                      compression=self._compression)
            w.start(profile="", library=f"towline {meta.version} (mcap python)")
            pb = lambda name: w.register_schema(name, "protobuf", S.descriptor_set(name))  # noqa: E731
            js = lambda sch: w.register_schema(  # noqa: E731
                sch["title"], "jsonschema", json.dumps(sch).encode())
            s_points, s_tf, s_state = pb("foxglove.PointCloud"), pb("foxglove.FrameTransform"), \
                pb("towline.CableState")
            s_scene, s_series, s_veh = js(S.SCENE_UPDATE_SCHEMA), js(S.SERIES_SCHEMA), \
                js(S.VEHICLE_SCHEMA)
            self._ch_state = w.register_channel(TOPIC_STATE, "protobuf", s_state,
                                                {"units": "SI: m, m/s, N, rad, s"})
            self._ch_series = w.register_channel(TOPIC_SERIES, "json", s_series)
            self._ch_vehicle = w.register_channel(TOPIC_VEHICLE, "json", s_veh)
            self._ch_points = w.register_channel(TOPIC_POINTS, "protobuf", s_points,
                                                 {"frame": WORLD, "units": "m, N"})
            self._ch_line = w.register_channel(TOPIC_LINE, "json", s_scene, {"frame": WORLD})
            self._ch_tf = w.register_channel(TOPIC_TF, "protobuf", s_tf)
            md = {
                "format_version": FORMAT_VERSION,
                "version": meta.version,
                "n_nodes": str(int(meta.n_nodes)),
                "scenario": _dumps(meta.scenario),
                "model_options": _dumps(meta.model_options),
                "solver": _dumps(meta.solver),
                "legs": _dumps(meta.legs),
                "scenario_name": meta.scenario_name or "",
                "steady_overlay": _dumps(None if meta.steady_overlay is None
                                         else np.asarray(meta.steady_overlay, float)),
                "frames": "inertial 'world': x, y up, z (lumped/stream.py); 'map' is z-up for "
                          "viewers; 'vehicle': x forward, y up, z starboard",
            }
            w.add_metadata("towline.run", md)
            if meta.scenario_text is not None:
                name = meta.scenario_name or "scenario.txt"
                media = "application/toml" if name.endswith(".toml") else (
                    "application/json" if name.endswith(".json") else "text/plain")
                w.add_attachment(create_time=0, log_time=0, name=name, media_type=media,
                                 data=meta.scenario_text.encode())
            # Viewers want z up: a fixed map -> world transform (rotate +90 deg about x: y -> z).
            h = math.sqrt(0.5)
            w.add_message(self._ch_tf, 0, S.frame_transform(0, MAP, WORLD, (0, 0, 0),
                                                            (h, 0, 0, h)), 0)
            self._flush_locked()
            self._flusher = Flusher(self.flush_interval_s, self.flush, "towline-mcap-flush")

    def write(self, block: SampleBlock) -> None:
        """Buffer the block; the buffer is encoded and added to the open chunk once
        ``buffer_samples`` samples wait, at every flush (wall-clock interval) and at close, so
        the per-block costs of encoding are paid per thousand samples, not per block of a few
        (a killed run still loses at most the flush interval)."""
        if len(block) == 0 or self._writer is None or self._closed:
            return
        with self._lock:
            due = self._pending.add(block)
        if due:
            self._write_pending()

    def _write_pending(self) -> None:
        with self._lock:
            block, n = self._pending.peek()
            if block is None or self._writer is None:
                return
            self._write_block(block)
            self._pending.drop(n)

    def _write_block(self, block: SampleBlock) -> None:
        k = len(block)
        # Encode everything first (interruptible: nothing touched yet), whole block at once.
        ns = ns_of(block.t)
        node_t = S.node_tension(block.tension)
        if self.tension_scale is None:
            self.tension_scale = S.nice_scale(1.25 * float(np.nanmax(block.tension)))
        rgba = S.tension_rgba(node_t, self.tension_scale)
        ts = S.timestamp_fields(ns)
        per_sample = [
            (self._ch_state, S.cable_states(block)),
            (self._ch_series, S.series_jsons(block, ns)),
            (self._ch_vehicle, S.vehicle_jsons(block, ns)),
            (self._ch_points, S.point_clouds_block(ts, block.r, node_t, rgba, WORLD)),
        ]
        vb = block.v[:, 0]
        moving = vb[:, 0] ** 2 + vb[:, 2] ** 2 > 1e-12
        hb = np.where(moving, np.arctan2(-vb[:, 2], vb[:, 0]), block.vehicle_heading)
        tf_v = S.frame_transforms_block(ts, WORLD, VEHICLE, block.vehicle_pos,
                                        S.heading_quats(block.vehicle_heading))
        tf_b = S.frame_transforms_block(ts, WORLD, BODY, block.r[:, 0], S.heading_quats(hb))
        # the cable line (JSON, costly) only every scene_interval_s of simulated time
        last_scene = self._last_scene_t
        scenes: dict[int, bytes] = {}
        tl = block.t.tolist()
        for i in range(k):
            if tl[i] - last_scene >= self.scene_interval_s - 1e-9:
                scenes[i] = S.scene_update_json_fast(int(ns[i]), block.r[i], rgba[i], WORLD)
                last_scene = tl[i]
        cols = [d for _, d in per_sample] + [tf_v, tf_b]
        ids = [c for c, _ in per_sample] + [self._ch_tf, self._ch_tf]
        m = len(ids)
        datas = list(itertools.chain.from_iterable(zip(*cols)))
        chans = ids * k
        times = np.repeat(ns, m).tolist()
        for i in sorted(scenes, reverse=True):  # after the sample's points, before its /tf
            pos = i * m + len(per_sample)
            datas.insert(pos, scenes[i])
            chans.insert(pos, self._ch_line)
            times.insert(pos, int(ns[i]))
        with defer_sigint(), self._lock:
            self.bytes_written += add_messages(self._writer, chans, times, datas)
            self._last_scene_t = last_scene
            self._t_last = float(block.t[-1])
            self.n_written += k
            self._dirty = True

    def flush(self) -> None:
        """Close the open chunk, write it out and fsync (called by the flusher thread)."""
        with self._lock:
            if not self._closed:
                self._write_pending()
            if self._dirty and not self._closed:
                self._flush_locked()

    def _flush_locked(self) -> None:
        self._writer.flush()
        fsync(self._file)
        self._dirty = False
        self.n_flushed = self.n_written

    def close(self, status: RunStatus) -> None:
        """Finish the file (summary, indexes, footer).  Safe to call more than once, after
        open() failed, and after a KeyboardInterrupt (Ctrl-C is held back while finishing)."""
        if self._closed:
            return
        if self._flusher is not None:
            self._flusher.stop()
        with defer_sigint(), self._lock:
            self._closed = True
            if self._writer is None:
                if self._file is not None:
                    self._file.close()
                return
            try:
                self._write_pending()
                self._writer.add_metadata("towline.status", {
                    "reason": status.reason, "message": status.message,
                    "t_end": repr(float(status.t_end)), "n_samples": str(int(status.n_samples)),
                    "n_logged": str(self.n_written),
                    "tension_scale_N": repr(float(self.tension_scale or float("nan"))),
                })
                self._writer.finish()
                self.n_flushed = self.n_written
            finally:
                fsync(self._file)
                self._file.close()
