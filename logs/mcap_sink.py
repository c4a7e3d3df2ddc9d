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

from towline.lumped.stream import RunMeta, RunStatus, SampleBlock

from . import schemas as S
from . import _encode as E
from ._decimate import check_interval, slot_starts
from ._encode import SCRATCH
from ._safe import WriterQueue, defer_sigint, fsync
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
TOPIC_TF_STATIC = "/tf_static"  # fixed frames: alone on their topic, found by a seeking viewer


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


_SERIES_F = ("body_radius_m", "body_depth_m", "top_tension_N", "lag_angle_rad", "lag_angle_deg",
             "convergence")
_VEHICLE_F = ("x_m", "y_m", "z_m", "vx_m_s", "vy_m_s", "vz_m_s", "heading_rad", "heading_deg")


def sample_literals(n: int) -> tuple[np.ndarray, np.ndarray, int]:
    """The constant pieces of a sample's six messages for n nodes, in the order
    logs._encode.encode_samples reads them: (bytes as uint8, (offset, length) per piece, an
    upper bound of one sample's record bytes)."""
    from . import _pb

    pieces = [
        _pb.f_varint(2, n) + _pb.key(3, 2) + _pb.varint(24 * n),
        _pb.key(4, 2) + _pb.varint(24 * n),
        _pb.key(5, 2) + _pb.varint(8 * (n - 1)),
        _pb.key(6, 2) + _pb.varint(24),
        _pb.key(7, 2) + _pb.varint(24),
        b'{"timestamp":{"sec":', b',"nsec":', b'},"t_s":',
        *[f',"{k}":'.encode() for k in _SERIES_F], b',"leg":',
        b'{"timestamp":{"sec":', b',"nsec":', b'}',
        *[f',"{k}":'.encode() for k in _VEHICLE_F],
        _pb.f_str(2, WORLD) + _pb.f_len(3, S._IDENTITY_POSE) + _pb.f_fixed32(4, S.POINT_STRIDE)
        + S._POINT_FIELDS + _pb.key(6, 2) + _pb.varint(n * S.POINT_STRIDE),
        _pb.f_str(2, WORLD) + _pb.f_str(3, VEHICLE) + b"\x22\x1b",
        _pb.f_str(2, WORLD) + _pb.f_str(3, BODY) + b"\x22\x1b",
    ]
    assert len(pieces) == E.N_LITERALS
    lits, lit_off = _pieces(pieces)
    lens = lit_off[:, 1]
    varint, number, ts = 10, 24, 24
    bound = (6 * E.RECORD_HEAD + int(lens.sum())
             + 9 + 48 * n + 8 * (n - 1) + 48 + 6 * 9 + 1 + varint + 9 + 2 + varint  # state
             + 2 * 20 + 32 + 6 * number + 20 + 1  # series
             + 2 * 20 + 8 * number + 1  # vehicle
             + ts + n * S.POINT_STRIDE  # point cloud
             + 2 * (ts + 3 * 9 + 2 + 4 * 9))  # transforms
    return lits, lit_off, bound


def _pieces(pieces: list[bytes]) -> tuple[np.ndarray, np.ndarray]:
    """Byte pieces -> (their concatenation as uint8, (offset, length) per piece)."""
    lens = np.array([len(x) for x in pieces], dtype=np.int64)
    off = np.concatenate([[0], np.cumsum(lens)[:-1]]).astype(np.int64)
    return np.frombuffer(b"".join(pieces), dtype=np.uint8).copy(), np.stack([off, lens], axis=1)


def scene_literals(frame_id: str = WORLD, thickness_px: float = 3.0):
    """The constant pieces of the cable's foxglove.SceneUpdate, in the order
    logs._encode.encode_scene reads them (schemas.scene_update_json's layout), and the colour
    component texts: (lits, offsets, component texts, their offsets)."""
    pieces = [
        b'{"deletions":[],"entities":[{"timestamp":{"sec":', b',"nsec":',
        ('},"frame_id":%s,"id":"cable","lifetime":{"sec":0,"nsec":0},"frame_locked":false,'
         '"metadata":[],"arrows":[],"cubes":[],"spheres":[],"cylinders":[],"triangles":[],'
         '"texts":[],"models":[],"lines":[{"type":0,"pose":{"position":{"x":0,"y":0,"z":0},'
         '"orientation":{"x":0,"y":0,"z":0,"w":1}},"thickness":%r,"scale_invariant":true,'
         '"points":[' % (json.dumps(frame_id), float(thickness_px))).encode(),
        b'],"color":{"r":1,"g":1,"b":1,"a":1},"colors":[', b'],"indices":[]}]}]}',
        b'{"x":', b',"y":', b',"z":', b'}',
        b'{"r":', b',"g":', b',"b":', b',"a":1.0}',
    ]
    assert len(pieces) == E.N_SCENE_LITERALS
    return (*_pieces(pieces), *_pieces([t.encode() for t in S.COLOUR_COMPONENT_TEXT]))


class McapSink:
    """Writes one run to ``path`` (.mcap).  See the README section 'Logs' for the channels."""

    def __init__(self, path: str | os.PathLike, *, flush_interval_s: float = 2.0,
                 scene_interval_s: float = 10.0, tension_scale: float | None = None,
                 chunk_bytes: int = 4 * 1024 * 1024, compression: str = "lz4",
                 buffer_samples: int = 2000, threaded: bool = True,
                 display_interval_s: float = 0.0):
        self.path = Path(path)
        self.flush_interval_s = float(flush_interval_s)
        self.scene_interval_s = float(scene_interval_s)
        # the point cloud: at the first sample of each slot of this much simulated time and at
        # the last sample (logs._decimate); 0 = every sample
        self.display_interval_s = check_interval(display_interval_s, "display_interval_s")
        self._last_cloud_t = -math.inf  # s, the last sample seen (for its point-cloud slot)
        self._cloud_tail = None  # (log time, r (n, 3), tension) of the last sample, if skipped
        self.tension_scale = tension_scale
        self._chunk_bytes = int(chunk_bytes)
        if compression not in ("lz4", "zstd", "none"):
            raise ValueError(f"compression {compression!r}: allowed lz4, zstd, none")
        self._compression = compression
        self.buffer_samples = max(1, int(buffer_samples))
        self._q = WriterQueue(self.buffer_samples, threaded)
        self._lock = threading.RLock()
        self._file = None
        self._writer: McapWriter | None = None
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
        self._scene_lits = None
        self._scene_buf = np.empty(0, dtype=np.uint8)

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
                "tf_static": w.register_channel(TOPIC_TF_STATIC, "protobuf", s_tf),
            }
            self._ch = ch
            self._lits: dict[int, tuple] = {}  # node count -> sample_literals(n)
            w.add_metadata("towline.run", run_metadata(meta))
            if meta.scenario_text is not None:
                name = meta.scenario_name or "scenario.txt"
                media = "application/toml" if name.endswith(".toml") else (
                    "application/json" if name.endswith(".json") else "text/plain")
                w.add_attachment(name=name, media_type=media, data=meta.scenario_text.encode())
            # Viewers want z up: a fixed map -> world transform (rotate +90 deg about x: y -> z),
            # on /tf_static: a viewer that seeks takes the last message of each topic before
            # the seek time, which on /tf would be a moving frame's, never this one
            h = math.sqrt(0.5)
            w.add_message(ch["tf_static"], 0, S.frame_transform(0, MAP, WORLD, (0, 0, 0), (h, 0, 0, h)))
            self._flush_locked()
            self._q.start(self.flush_interval_s, self._write_pending, self.flush,
                          "towline-mcap-writer")

    def write(self, block: SampleBlock) -> None:
        """Buffer the block.  The buffer is encoded and added to the open chunk once
        ``buffer_samples`` samples wait (by the writer thread unless ``threaded`` is off), at
        every flush (wall-clock interval) and at close, so the per-block costs of encoding are
        paid per thousand samples, not per block of a few (a killed run still loses at most
        the flush interval).  Raises LogWriteError once writing the file has failed."""
        if len(block) == 0 or self._writer is None or self._closed:
            return
        self._q.put(block, self._write_pending)

    def _failed(self, e: OSError) -> LogWriteError:
        t = "" if not math.isfinite(self._t_safe) else f", up to t = {self._t_safe:.6g} s"
        return LogWriteError(f"{self.path}: writing failed ({e.strerror or e}); the file keeps "
                             f"its first {self._n_safe} samples{t} (`towline info` reads them)")

    def _mark_safe(self) -> None:
        """All samples so far are in chunks handed to the file (none in the open chunk)."""
        if self._writer.open_messages == 0:
            self._n_safe, self._t_safe = self.n_written, self._t_last

    def _write_pending(self) -> None:
        """Write what is buffered.  The blocks leave the buffer before they are written and
        Ctrl-C is held back meanwhile, so no sample is written twice (a write that fails part
        way loses the rest of those blocks: the file is failing anyway, and says so)."""
        with self._lock, defer_sigint():
            block, n = self._q.pending.peek()
            if block is None or self._writer is None:
                return
            self._q.pending.drop(n)
            try:
                self._write_block(block)
            except OSError as e:
                raise self._failed(e) from e

    def _literals(self, n: int):
        """(literal bytes, offsets, bound per sample) for blocks of n nodes, built once
        (RunMeta's n_nodes is not trusted to match the blocks)."""
        got = self._lits.get(n)
        if got is None:
            got = self._lits[n] = sample_literals(n)
        return got

    def _scene(self, ns: int, r: np.ndarray, ten: np.ndarray, i: int) -> bytes:
        """The cable of sample i as foxglove.SceneUpdate JSON (compiled encoder)."""
        if self._scene_lits is None:
            self._scene_lits = scene_literals(WORLD)
        n = r.shape[1]
        need = 200 + len(self._scene_lits[0]) + n * (3 * 30 + 4 * 12) + E.SCRATCH
        if self._scene_buf.shape[0] < need:
            self._scene_buf = np.empty(2 * need, dtype=np.uint8)
        lits, lit_off, cs, cs_off = self._scene_lits
        nb = E.encode_scene(self._scene_buf, lits, lit_off, cs, cs_off, ns // 1_000_000_000,
                            ns % 1_000_000_000, r, ten, i, S.RAMP_TABLE,
                            float(self.tension_scale), E.P10)
        return self._scene_buf[:nb].tobytes()

    def _write_block(self, block: SampleBlock) -> None:
        """Encode and add the block, in slices of about one chunk (so the buffers stay the
        size of a chunk and are reused)."""
        bound = self._literals(block.r.shape[1])[2]
        m = max(1, self._chunk_bytes // bound)
        k = len(block)
        if k <= m:
            self._write_slice(block)
            return
        for a in range(0, k, m):
            self._write_slice(SampleBlock(**{f: getattr(block, f)[a:a + m]
                                             for f in SampleBlock.__dataclass_fields__}))

    def _write_slice(self, block: SampleBlock) -> None:
        # Prepare everything first (interruptible: nothing committed yet), whole slice at once.
        t_enc = time.perf_counter()
        k, n = block.r.shape[0], block.r.shape[1]
        lits, lit_off, bound = self._literals(n)
        ns = ns_of(block.t)
        if self.tension_scale is None:
            self.tension_scale = S.nice_scale(1.25 * float(np.nanmax(block.tension)))
        f8 = lambda x: np.ascontiguousarray(x, dtype=np.float64)  # noqa: E731
        r, v, ten = f8(block.r), f8(block.v), f8(block.tension)
        vp, vv, h = f8(block.vehicle_pos), f8(block.vehicle_vel), f8(block.vehicle_heading)
        lag = f8(block.lag_angle)
        sc = np.empty((k, E.N_SC))
        for col, x in ((E.SC_T, block.t), (E.SC_H, h), (E.SC_BR, block.body_radius),
                       (E.SC_DEPTH, block.body_depth), (E.SC_TOP, block.top_tension),
                       (E.SC_LAG, lag), (E.SC_CONV, block.convergence),
                       (E.SC_DL, block.deployed_length)):
            sc[:, col] = x
        sc[:, E.SC_QV:E.SC_QV + 4] = S.heading_quats(h)
        vb = v[:, 0]
        moving = vb[:, 0] ** 2 + vb[:, 2] ** 2 > 1e-12
        sc[:, E.SC_QB:E.SC_QB + 4] = S.heading_quats(
            np.where(moving, np.arctan2(-vb[:, 2], vb[:, 0]), h))
        js = np.empty((k, E.N_JSON))
        for col, x in enumerate((block.body_radius, block.body_depth, block.top_tension, lag,
                                 np.degrees(lag), block.convergence)):
            js[:, col] = x
        js[:, 6:9] = vp
        js[:, 9:12] = vv
        js[:, 12] = h
        js[:, 13] = np.degrees(h)
        # the cable line (JSON, costly) only every scene_interval_s of simulated time
        last_scene = self._last_scene_t
        scenes = []
        t = np.asarray(block.t, dtype=float)
        i = 0
        while True:  # the next sample at least scene_interval_s after the last scene
            i += int(np.searchsorted(t[i:] - last_scene, self.scene_interval_s - 1e-9))
            if i >= k:
                break
            scenes.append(_message_record(self._ch["line"], int(ns[i]),
                                          self._scene(int(ns[i]), r, ten, i)))
            last_scene = float(t[i])
        sel = slot_starts(t, self._last_cloud_t, self.display_interval_s)
        cloud = np.ones(k, dtype=np.uint8)
        if sel is not None:
            cloud[:] = 0
            cloud[sel] = 1
        n_msgs = 5 * k + int(cloud.sum())
        tail = None if cloud[-1] else (int(ns[-1]), r[-1].copy(), ten[-1].copy())
        chans = np.array([self._ch[c] for c in ("state", "series", "vehicle", "points", "tf")],
                         dtype=np.int64)
        leg = np.ascontiguousarray(block.leg, dtype=np.int64)
        ch = np.empty(6 * k, dtype=np.int64)
        off = np.empty(6 * k, dtype=np.int64)
        lt = np.empty(6 * k, dtype=np.int64)
        u8 = lambda x: x.reshape(k, -1).view(np.uint8)  # noqa: E731
        with defer_sigint(), self._lock:
            w = self._writer
            # straight into the open chunk's buffer (committed only when complete)
            sc_bytes = b"".join(scenes)
            view = w.reserve(k * bound + SCRATCH + len(sc_bytes))
            self._mark_safe()  # reserve() may have handed the chunk so far to the file
            nb = E.encode_samples(view, ch, off, lt, chans, lits, lit_off, ns, leg, r, u8(r),
                                  u8(v), ten, u8(ten), u8(sc), u8(vp), u8(vv), js,
                                  S.RAMP_TABLE, float(self.tension_scale), E.P10, cloud,
                                  np.ascontiguousarray(block.n_deployed, dtype=np.int64))
            ch, off, lt = ch[:n_msgs], off[:n_msgs], lt[:n_msgs]
            self.encode_seconds += time.perf_counter() - t_enc
            if nb > view.shape[0] - SCRATCH:  # pragma: no cover - sample_literals' bound is wrong
                raise RuntimeError(f"MCAP encoder wrote {nb} bytes past its {view.shape[0]}")
            if scenes:
                view[nb:nb + len(sc_bytes)] = np.frombuffer(sc_bytes, dtype=np.uint8)
                lens = np.array([len(x) for x in scenes])
                ch = np.concatenate([ch, np.full(len(scenes), self._ch["line"])])
                off = np.concatenate([off, nb + np.cumsum(lens) - lens])
                lt = np.concatenate([lt, [int.from_bytes(x[15:23], "little") for x in scenes]])
                nb += len(sc_bytes)
            w.commit(nb, ch, off, lt)
            self.bytes_written += nb
            self._last_scene_t = last_scene
            self._last_cloud_t = float(t[-1])
            self._cloud_tail = tail
            self._t_last = float(block.t[-1])
            self.n_written += k
            self._dirty = True
            self._mark_safe()

    def _write_cloud_tail(self) -> None:
        """The point cloud of the run's last sample, when the decimation skipped it (so the
        display ends where the run ended)."""
        tail, self._cloud_tail = self._cloud_tail, None
        if tail is None:
            return
        ns, r, ten = tail
        node_t = S.node_tension(ten[None])
        data = S.point_clouds(np.array([ns]), r[None], node_t,
                              S.tension_rgba(node_t, float(self.tension_scale)), WORLD)[0]
        try:
            self._writer.add_message(self._ch["points"], ns, data)
        except OSError as e:
            raise self._failed(e) from e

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
        self._q.stop()
        with defer_sigint(), self._lock:
            self._closed = True
            if self._writer is None:
                if self._file is not None:
                    self._file.close()
                return
            try:
                failed = self._q.error
                if failed is not None:  # try to finish the file all the same, then say why
                    try:
                        self._write_pending()
                        self._writer.finish()
                    except Exception:  # noqa: BLE001 - the first failure is the one to report
                        pass
                    raise failed
                self._write_pending()
                self._write_cloud_tail()
                self._writer.close_chunk()  # the status record after the last samples
                self._writer.add_metadata("towline.status", status_metadata(
                    status, n_logged=self.n_written, tension_scale=self.tension_scale))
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


def run_metadata(meta: RunMeta) -> dict[str, str]:
    """The ``towline.run`` metadata of a log (string values; logs/mcap_reader.py reads it
    back; the .rrd holds the same in its ``towline/run`` document)."""
    return {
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


def status_metadata(status: RunStatus, *, n_logged: int,
                    tension_scale: float | None) -> dict[str, str]:
    """The ``towline.status`` metadata of a log: how the run ended and, when it got that far,
    the legs' reports (JSON in ``legs``); the .rrd's ``towline/status`` document is the same."""
    return {
        "reason": status.reason, "message": status.message,
        "t_end": repr(float(status.t_end)), "n_samples": str(int(status.n_samples)),
        "n_logged": str(int(n_logged)),
        "tension_scale_N": repr(float(tension_scale or float("nan"))),
        **({"legs": json.dumps(status.legs, allow_nan=False, default=str)}
           if status.legs is not None else {}),
    }


def _message_record(channel: int, log_time: int, data: bytes) -> bytes:
    """One MCAP Message record (opcode 5; sequence 0; publish time = log time, ns)."""
    return struct.pack("<BQHIQQ", 5, 22 + len(data), channel, 0, log_time, log_time) + data
