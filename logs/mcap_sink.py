"""MCAP sink: the archive of record of a run, written while the run goes.

Chunks are lz4-compressed (zstd or none on request).  Every message of a buffered block is
encoded by one compiled call (:mod:`logs._encode`, the GIL released) and goes into the open chunk
of :class:`logs.mcap_writer.McapWriter` at once.  A chunk is normally closed only when it fills
(``chunk_bytes``); to bound what a killed process loses, a flusher thread closes the open chunk,
writes it and fsyncs the file every ``flush_interval_s`` seconds of wall time.  A SIGKILLed run
thus loses at most the last interval; the reader (:mod:`logs.mcap_reader`) recovers every
complete chunk of a file without a summary.  The finished file is closed, not fsynced (see
close()).
"""

from __future__ import annotations

import json
import math
import os
import struct
import threading
import time
from pathlib import Path

import numpy as np

from lumped.stream import RunMeta, RunStatus, SampleBlock

from . import schemas as S
from ._encode import SCRATCH, Templates
from ._safe import BlockBuffer, Worker, defer_sigint, fsync
from .errors import LogWriteError
from .mcap_writer import McapWriter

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


def _jsonable(x):
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, (np.floating, np.integer)):
        return x.item()
    raise TypeError(f"not JSON-able: {type(x).__name__}")


def _dumps(x) -> str:
    return json.dumps(x, default=_jsonable, allow_nan=True)


class _Layout:
    """Byte offsets of the float64 columns of one sample's row (see McapSink._rows)."""

    def __init__(self, n: int):
        self.off: dict[str, tuple[int, int]] = {}
        p = 0
        for name, w in (("t", 1), ("r", 3 * n), ("v", 3 * n), ("tension", n - 1),
                        ("vehicle_pos", 3), ("vehicle_vel", 3), ("vehicle_heading", 1),
                        ("body_radius", 1), ("body_depth", 1), ("top_tension", 1),
                        ("lag_angle", 1), ("convergence", 1), ("q_vehicle", 4),
                        ("body_pos", 3), ("q_body", 4)):
            self.off[name] = (8 * p, 8 * w)
            p += w
        self.width = p

    def __getitem__(self, name: str) -> tuple[int, int]:
        return self.off[name]


# integer and float columns of the compiled encoder
_I_NS, _I_SEC, _I_NSEC, _I_LEG = range(4)
_SERIES_F = ("body_radius_m", "body_depth_m", "top_tension_N", "lag_angle_rad", "lag_angle_deg",
             "convergence")
_VEHICLE_F = ("x_m", "y_m", "z_m", "vx_m_s", "vy_m_s", "vz_m_s", "heading_rad", "heading_deg")
_SRC_F64, _SRC_POINTS = 0, 1


def _pb_double(t: Templates, key: bytes, lay: _Layout, name: str, j: int = 0) -> None:
    t.lit(key).raw(_SRC_F64, lay[name][0] + 8 * j, 8)


def build_templates(n: int, ch: dict[str, int]) -> tuple[Templates, _Layout]:
    """The per-sample messages (state, series, vehicle, points, /tf vehicle, /tf body) as
    templates for the compiled encoder; bytes equal to schemas.cable_state, series_json,
    vehicle_json, point_clouds and frame_transform."""
    from . import _pb

    lay = _Layout(n)
    t = Templates()
    # towline.CableState (schemas.cable_state)
    _pb_double(t, b"\x09", lay, "t")
    t.lit(_pb.f_varint(2, n))
    for num, name in ((3, "r"), (4, "v"), (5, "tension"), (6, "vehicle_pos"), (7, "vehicle_vel")):
        o, w = lay[name]
        t.lit(_pb.key(num, 2) + _pb.varint(w)).raw(_SRC_F64, o, w)
    for key, name in ((b"\x41", "vehicle_heading"), (b"\x49", "body_radius"),
                      (b"\x51", "body_depth"), (b"\x59", "top_tension"), (b"\x61", "lag_angle"),
                      (b"\x69", "convergence")):
        _pb_double(t, key, lay, name)
    t.lit(b"\x70").varint(_I_LEG).end(ch["state"])
    # towline.Series (JSON)
    t.lit('{"timestamp":{"sec":').integer(_I_SEC).lit(',"nsec":').integer(_I_NSEC)
    t.lit('},"t_s":').secs(_I_NS)
    for j, name in enumerate(_SERIES_F):
        t.lit(f',"{name}":').g9(j)
    t.lit(',"leg":').integer(_I_LEG).lit("}").end(ch["series"])
    # towline.Vehicle (JSON)
    t.lit('{"timestamp":{"sec":').integer(_I_SEC).lit(',"nsec":').integer(_I_NSEC).lit("}")
    for j, name in enumerate(_VEHICLE_F):
        t.lit(f',"{name}":').g9(len(_SERIES_F) + j)
    t.lit("}").end(ch["vehicle"])
    # foxglove.PointCloud (schemas.point_clouds)
    per = n * S.POINT_STRIDE
    t.timestamp(_I_SEC, _I_NSEC).lit(
        _pb.f_str(2, WORLD) + _pb.f_len(3, S._IDENTITY_POSE) + _pb.f_fixed32(4, S.POINT_STRIDE)
        + S._POINT_FIELDS + _pb.key(6, 2) + _pb.varint(per)).raw(_SRC_POINTS, 0, per)
    t.end(ch["points"])
    # foxglove.FrameTransform world -> vehicle, world -> body (schemas.frame_transform)
    for child, pos, q in ((VEHICLE, "vehicle_pos", "q_vehicle"), (BODY, "body_pos", "q_body")):
        t.timestamp(_I_SEC, _I_NSEC).lit(_pb.f_str(2, WORLD) + _pb.f_str(3, child))
        t.lit(b"\x22\x1b")
        for j, key in enumerate((b"\x09", b"\x11", b"\x19")):
            _pb_double(t, key, lay, pos, j)
        t.lit(b"\x2a\x24")
        for j, key in enumerate((b"\x09", b"\x11", b"\x19", b"\x21")):
            _pb_double(t, key, lay, q, j)
        t.end(ch["tf"])
    return t, lay


class McapSink:
    """Writes one run to ``path`` (.mcap).  See the README section 'Logs' for the channels."""

    def __init__(self, path: str | os.PathLike, *, flush_interval_s: float = 2.0,
                 scene_interval_s: float = 10.0, tension_scale: float | None = None,
                 chunk_bytes: int = 4 * 1024 * 1024, compression: str = "lz4",
                 buffer_samples: int = 2000, threaded: bool = True):
        self.path = Path(path)
        self.flush_interval_s = float(flush_interval_s)
        self.scene_interval_s = float(scene_interval_s)
        self.tension_scale = tension_scale
        self._chunk_bytes = int(chunk_bytes)
        if compression not in ("lz4", "zstd", "none"):
            raise ValueError(f"compression {compression!r}: allowed lz4, zstd, none")
        self._compression = compression
        self.buffer_samples = max(1, int(buffer_samples))
        self._pending = BlockBuffer(self.buffer_samples)
        # the writer thread may lag by this much before write() encodes on the caller's thread
        self._max_pending = 4 * self.buffer_samples
        self.threaded = bool(threaded)
        self._lock = threading.RLock()
        self._file = None
        self._writer: McapWriter | None = None
        self._worker: Worker | None = None
        self._t_safe = -math.inf  # s, the last sample in a chunk handed to the file
        self._n_safe = 0
        self._closed = False
        self._dirty = False
        self._last_scene_t = -math.inf
        self._t_last = -math.inf
        self.n_written = 0  # samples handed to the writer
        self.n_flushed = 0  # samples known to be on disk
        self.bytes_written = 0
        self.encode_seconds = 0.0  # wall time in preparing and encoding messages (benchmarks)

    # -- SampleSink ------------------------------------------------------------------------
    def open(self, meta: RunMeta) -> None:
        with defer_sigint(), self._lock:
            self.meta = meta
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._file = open(self.path, "wb")
            w = self._writer = McapWriter(self._file, chunk_bytes=self._chunk_bytes,
                                          compression=self._compression)
            w.start(profile="", library=f"towline {meta.version}")
            pb = lambda name: w.register_schema(name, "protobuf", S.descriptor_set(name))  # noqa: E731
            js = lambda sch: w.register_schema(  # noqa: E731
                sch["title"], "jsonschema", json.dumps(sch).encode())
            s_points, s_tf, s_state = pb("foxglove.PointCloud"), pb("foxglove.FrameTransform"), \
                pb("towline.CableState")
            s_scene, s_series, s_veh = js(S.SCENE_UPDATE_SCHEMA), js(S.SERIES_SCHEMA), \
                js(S.VEHICLE_SCHEMA)
            ch = {
                "state": w.register_channel(TOPIC_STATE, "protobuf", s_state,
                                            {"units": "SI: m, m/s, N, rad, s"}),
                "series": w.register_channel(TOPIC_SERIES, "json", s_series),
                "vehicle": w.register_channel(TOPIC_VEHICLE, "json", s_veh),
                "points": w.register_channel(TOPIC_POINTS, "protobuf", s_points,
                                             {"frame": WORLD, "units": "m, N"}),
                "line": w.register_channel(TOPIC_LINE, "json", s_scene, {"frame": WORLD}),
                "tf": w.register_channel(TOPIC_TF, "protobuf", s_tf),
            }
            self._ch = ch
            self._tpls: dict[int, tuple] = {}  # node count -> (templates, layout)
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
                w.add_attachment(name=name, media_type=media, data=meta.scenario_text.encode())
            # Viewers want z up: a fixed map -> world transform (rotate +90 deg about x: y -> z).
            h = math.sqrt(0.5)
            w.add_message(ch["tf"], 0, S.frame_transform(0, MAP, WORLD, (0, 0, 0), (h, 0, 0, h)))
            self._flush_locked()
            self._worker = Worker(self.flush_interval_s, self._write_pending, self.flush,
                                  "towline-mcap-writer")

    def write(self, block: SampleBlock) -> None:
        """Buffer the block.  The buffer is encoded and added to the open chunk once
        ``buffer_samples`` samples wait (by the writer thread unless ``threaded`` is off), at
        every flush (wall-clock interval) and at close, so the per-block costs of encoding are
        paid per thousand samples, not per block of a few (a killed run still loses at most
        the flush interval).  Raises LogWriteError once writing the file has failed."""
        if len(block) == 0 or self._writer is None or self._closed:
            return
        self._raise_worker_error()
        due = self._pending.add(block)
        if not self.threaded or self._pending.n >= self._max_pending:
            if due:  # no writer thread, or it lags far behind: write on this thread
                self._write_pending()
        elif due:
            self._worker.kick()

    def _raise_worker_error(self) -> None:
        w = self._worker
        if w is not None and w.error is not None:
            raise w.error

    def _failed(self, e: OSError) -> LogWriteError:
        t = "" if not math.isfinite(self._t_safe) else f", up to t = {self._t_safe:.6g} s"
        return LogWriteError(f"{self.path}: writing failed ({e.strerror or e}); the file keeps "
                             f"its first {self._n_safe} samples{t} (`towline info` reads them)")

    def _mark_safe(self) -> None:
        """All samples so far are in chunks handed to the file (none in the open chunk)."""
        if self._writer.open_messages == 0:
            self._n_safe, self._t_safe = self.n_written, self._t_last

    def _write_pending(self) -> None:
        with self._lock:
            block, n = self._pending.peek()
            if block is None or self._writer is None:
                return
            try:
                self._write_block(block)
            except OSError as e:
                raise self._failed(e) from e
            self._pending.drop(n)

    def _templates(self, n: int):
        """(frozen templates, layout) for blocks of n nodes (built once; RunMeta's n_nodes is
        not trusted to match the blocks)."""
        got = self._tpls.get(n)
        if got is None:
            tpl, lay = build_templates(n, self._ch)
            got = self._tpls[n] = (tpl.freeze(), lay)
        return got

    def _scratch(self, k: int, n: int, width: int):
        """Input buffers of the encoder for k samples of n nodes, reused from block to block
        (touching fresh memory costs more than filling it on some machines)."""
        key = (n, width)
        have = getattr(self, "_scratch_bufs", None)
        if have is None or have[0] != key or have[1] < k:
            cap = max(k, 64)
            have = self._scratch_bufs = (key, cap, np.empty((cap, width)),
                                         np.empty((cap, n), dtype=S._POINT_DTYPE),
                                         np.empty((cap, 4), dtype=np.int64),
                                         np.empty((cap, len(_SERIES_F) + len(_VEHICLE_F))))
        _, _, f, pts, ints, fl = have
        return f[:k], pts[:k], ints[:k], fl[:k]

    def _rows(self, block: SampleBlock, ns: np.ndarray, rgba: np.ndarray, node_t: np.ndarray):
        """The encoder's inputs: (float64 row bytes, point bytes), int and float columns."""
        k, n = block.r.shape[0], block.r.shape[1]
        lay = self._templates(n)[1]
        f, pts, ints, fl = self._scratch(k, n, lay.width)

        def put(name, x):
            o, w = lay[name]
            f[:, o // 8:(o + w) // 8] = np.asarray(x, float).reshape(k, -1)

        for name in ("t", "r", "v", "tension", "vehicle_pos", "vehicle_vel", "vehicle_heading",
                     "body_radius", "body_depth", "top_tension", "lag_angle", "convergence"):
            put(name, getattr(block, name))
        put("q_vehicle", S.heading_quats(block.vehicle_heading))
        vb = block.v[:, 0]
        moving = vb[:, 0] ** 2 + vb[:, 2] ** 2 > 1e-12
        hb = np.where(moving, np.arctan2(-vb[:, 2], vb[:, 0]), block.vehicle_heading)
        put("body_pos", block.r[:, 0])
        put("q_body", S.heading_quats(hb))
        pts["x"], pts["y"], pts["z"] = block.r[..., 0], block.r[..., 1], block.r[..., 2]
        pts["tension"] = node_t
        pts["rgba"] = rgba
        ints[:, _I_NS] = ns
        ints[:, _I_SEC] = ns // 1_000_000_000
        ints[:, _I_NSEC] = ns % 1_000_000_000
        ints[:, _I_LEG] = block.leg
        lag, h = np.asarray(block.lag_angle, float), np.asarray(block.vehicle_heading, float)
        for j, x in enumerate((block.body_radius, block.body_depth, block.top_tension, lag,
                               np.degrees(lag), block.convergence)):
            fl[:, j] = x
        j = len(_SERIES_F)
        fl[:, j:j + 3] = block.vehicle_pos
        fl[:, j + 3:j + 6] = block.vehicle_vel
        fl[:, j + 6] = h
        fl[:, j + 7] = np.degrees(h)
        return (f.view(np.uint8), pts.view(np.uint8).reshape(k, -1)), ints, fl

    def _write_block(self, block: SampleBlock) -> None:
        """Encode and add the block, in slices of about one chunk (so the buffers stay the
        size of a chunk and are reused)."""
        tpl = self._templates(block.r.shape[1])[0]
        m = max(1, self._chunk_bytes // tpl.max_sample_bytes)
        k = len(block)
        if k <= m:
            self._write_slice(block, tpl)
            return
        for a in range(0, k, m):
            self._write_slice(SampleBlock(**{f: getattr(block, f)[a:a + m]
                                             for f in SampleBlock.__dataclass_fields__}), tpl)

    def _write_slice(self, block: SampleBlock, tpl) -> None:
        # Encode everything first (interruptible: nothing committed yet), whole slice at once.
        t_enc = time.perf_counter()
        ns = ns_of(block.t)
        node_t = S.node_tension(block.tension)
        if self.tension_scale is None:
            self.tension_scale = S.nice_scale(1.25 * float(np.nanmax(block.tension)))
        rgba = S.tension_rgba(node_t, self.tension_scale)
        srcs, ints, fl = self._rows(block, ns, rgba, node_t)
        t_enc = time.perf_counter() - t_enc
        k = len(block)
        # the cable line (JSON, costly) only every scene_interval_s of simulated time
        last_scene = self._last_scene_t
        scenes = []
        for i, ti in enumerate(block.t.tolist()):
            if ti - last_scene >= self.scene_interval_s - 1e-9:
                data = S.scene_update_json_fast(int(ns[i]), block.r[i], rgba[i], WORLD)
                scenes.append(_message_record(self._ch["line"], int(ns[i]), data))
                last_scene = ti
        with defer_sigint(), self._lock:
            w = self._writer
            # straight into the open chunk's buffer (committed only when complete)
            sc = b"".join(scenes)
            view = w.reserve(k * tpl.max_sample_bytes + SCRATCH + len(sc))
            t0 = time.perf_counter()
            buf, ch, off, lt = tpl.encode(srcs, ints, fl, _I_NS, view)
            self.encode_seconds += t_enc + time.perf_counter() - t0
            nb = buf.shape[0]
            if scenes:
                view[nb:nb + len(sc)] = np.frombuffer(sc, dtype=np.uint8)
                lens = np.array([len(x) for x in scenes])
                ch = np.concatenate([ch, np.full(len(scenes), self._ch["line"])])
                off = np.concatenate([off, nb + np.cumsum(lens) - lens])
                lt = np.concatenate([lt, [int.from_bytes(x[15:23], "little") for x in scenes]])
                nb += len(sc)
            w.commit(nb, ch, off, lt)
            self.bytes_written += nb
            self._last_scene_t = last_scene
            self._t_last = float(block.t[-1])
            self.n_written += k
            self._dirty = True
            self._mark_safe()

    def flush(self) -> None:
        """Close the open chunk, write it out and fsync (called by the flusher thread)."""
        with self._lock:
            if not self._closed:
                self._write_pending()
            if self._dirty and not self._closed:
                self._flush_locked()

    def _flush_locked(self) -> None:
        try:
            self._writer.flush()
        except OSError as e:
            raise self._failed(e) from e
        fsync(self._file)
        self._dirty = False
        self.n_flushed = self.n_written
        self._mark_safe()

    def close(self, status: RunStatus) -> None:
        """Finish the file (summary, indexes, footer).  Safe to call more than once, after
        open() failed, and after a KeyboardInterrupt (Ctrl-C is held back while finishing)."""
        if self._closed:
            return
        if self._worker is not None:
            self._worker.stop()
        with defer_sigint(), self._lock:
            self._closed = True
            if self._writer is None:
                if self._file is not None:
                    self._file.close()
                return
            try:
                failed = self._worker.error if self._worker is not None else None
                if failed is not None:  # try to finish the file all the same, then say why
                    try:
                        self._write_pending()
                        self._writer.finish()
                    except Exception:  # noqa: BLE001 - the first failure is the one to report
                        pass
                    raise failed
                self._write_pending()
                self._writer.close_chunk()  # the status record after the last samples
                self._writer.add_metadata("towline.status", {
                    "reason": status.reason, "message": status.message,
                    "t_end": repr(float(status.t_end)), "n_samples": str(int(status.n_samples)),
                    "n_logged": str(self.n_written),
                    "tension_scale_N": repr(float(self.tension_scale or float("nan"))),
                })
                try:
                    self._writer.finish()
                except OSError as e:
                    raise self._failed(e) from e
                self.n_flushed = self.n_written
            finally:
                # handed to the operating system, not fsynced: a killed process cannot lose it,
                # and like the data between periodic flushes only a machine that goes down in
                # the next seconds could (an fsync of the last interval's megabytes here would
                # be a tenth of a second on the run's thread)
                try:
                    self._file.close()
                except OSError:  # a full disk: already reported by the write that failed
                    pass


def _message_record(channel: int, log_time: int, data: bytes) -> bytes:
    """One MCAP Message record (opcode 5; sequence 0; publish time = log time, ns)."""
    return struct.pack("<BQHIQQ", 5, 22 + len(data), channel, 0, log_time, log_time) + data
