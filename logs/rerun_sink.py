"""Rerun sink: a .rrd recording with a ready layout (embedded blueprint), written while the run
goes (Rerun's file sink streams; a flusher thread pushes the batcher out every interval so a
killed run leaves a readable, footer-less .rrd; close() writes the footer).

Entities (timeline ``sim_time``, a duration in s):
  world/cable            LineStrips3D, one 2-point strip per segment, coloured by tension
  world/body, world/vehicle          Points3D, current position
  world/body/trail, world/vehicle/trail  LineStrips3D, the path so far (decimated to
                                      ``trail_points``, refreshed every ``trail_every`` samples
                                      and at least ``trail_interval_s`` of simulation time apart,
                                      and once more at the end)
  vehicle_frame/cable    the cable in the vehicle frame (x forward, y up, z starboard)
  vehicle_frame/steady   static: the steady solution's shape (RunMeta.steady_overlay)
  plots/...              Scalars: body radius, depth, top tension, lag angle, convergence,
                         vehicle x, y, z, heading
"""

from __future__ import annotations

import os
import threading
from pathlib import Path

import numpy as np

from lumped.stream import RunMeta, RunStatus, SampleBlock

from . import schemas as S
from ._safe import BlockBuffer, Flusher, defer_sigint

TIMELINE = "sim_time"

# entity -> (SampleBlock field or callable, legend name with unit)
PLOTS = {
    "plots/body/radius": ("body_radius", "body radius (m)"),
    "plots/body/depth": ("body_depth", "body depth (m)"),
    "plots/tension/top": ("top_tension", "top tension (N)"),
    "plots/body/lag_angle": ("lag_angle_deg", "lag angle (deg)"),
    "plots/convergence": ("convergence", "convergence (-)"),
    "plots/vehicle/x": ("vehicle_x", "vehicle x (m)"),
    "plots/vehicle/y": ("vehicle_y", "vehicle y (m)"),
    "plots/vehicle/z": ("vehicle_z", "vehicle z (m)"),
    "plots/vehicle/heading": ("heading_deg", "vehicle heading (deg)"),
}


def _series(block: SampleBlock, key: str) -> np.ndarray:
    if key == "lag_angle_deg":
        return np.degrees(block.lag_angle)
    if key == "heading_deg":
        return np.degrees(block.vehicle_heading)
    if key.startswith("vehicle_"):
        return block.vehicle_pos[:, "xyz".index(key[-1])]
    return np.asarray(getattr(block, key), dtype=float)


def to_vehicle_frame(r: np.ndarray, pos: np.ndarray, h: np.ndarray) -> np.ndarray:
    """Inertial positions r (k, n, 3) -> vehicle frame (x forward (cos h, 0, -sin h), y up,
    z starboard (sin h, 0, cos h)), origin at the vehicle pos (k, 3); h (k,) rad."""
    d = r - pos[:, None, :]
    c, s = np.cos(h)[:, None], np.sin(h)[:, None]
    out = np.empty_like(d)
    out[..., 0] = c * d[..., 0] - s * d[..., 2]
    out[..., 1] = d[..., 1]
    out[..., 2] = s * d[..., 0] + c * d[..., 2]
    return out


def rr_time_column(t: np.ndarray):
    import rerun as rr

    return rr.TimeColumn(TIMELINE, duration=np.asarray(t, dtype=float))


def _segments(r: np.ndarray):
    """(k, n, 3) node positions -> the k*(n-1) two-point strips (one per segment) as a ready
    Arrow LineStrip3D array (Rerun's numpy path computes the offsets in a Python loop)."""
    import pyarrow as pa
    import rerun as rr

    k, n, _ = r.shape
    m = k * (n - 1)
    pts = np.empty((k, n - 1, 2, 3), dtype=np.float32)
    pts[:, :, 0] = r[:, :-1]
    pts[:, :, 1] = r[:, 1:]
    dtype = rr.components.LineStrip3DBatch._ARROW_DATATYPE
    inner = pa.FixedSizeListArray.from_arrays(pa.array(pts.reshape(-1)), type=dtype.value_type)
    offsets = pa.array(np.arange(0, 2 * m + 1, 2, dtype=np.int32))
    return pa.ListArray.from_arrays(offsets, inner, type=dtype)


def _strips(strips: list[np.ndarray]):
    """Strips of different lengths (each (m_i, 3), m) as a ready Arrow LineStrip3D array (Rerun
    converts a list of arrays one strip at a time in Python)."""
    import pyarrow as pa
    import rerun as rr

    dtype = rr.components.LineStrip3DBatch._ARROW_DATATYPE
    pts = np.concatenate([np.asarray(x, dtype=np.float32).reshape(-1, 3) for x in strips])
    offsets = np.concatenate([[0], np.cumsum([len(x) for x in strips])]).astype(np.int32)
    inner = pa.FixedSizeListArray.from_arrays(pa.array(pts.reshape(-1)), type=dtype.value_type)
    return pa.ListArray.from_arrays(pa.array(offsets), inner, type=dtype)


def blueprint():
    import rerun.blueprint as rrb

    plots = rrb.Vertical(
        rrb.TimeSeriesView(origin="plots/body", name="Body: radius, depth (m), lag (deg)"),
        rrb.TimeSeriesView(origin="plots/tension", name="Top tension (N)"),
        rrb.TimeSeriesView(origin="plots/convergence", name="Convergence"),
        rrb.TimeSeriesView(origin="plots/vehicle", name="Vehicle x, y, z (m), heading (deg)"),
    )
    views = rrb.Vertical(
        rrb.Spatial3DView(origin="world", name="Cable, body and vehicle (inertial frame)"),
        rrb.Spatial3DView(origin="vehicle_frame",
                          name="Cable in the vehicle frame, steady solution overlaid"),
    )
    return rrb.Blueprint(rrb.Horizontal(views, plots, column_shares=[3, 2]),
                         collapse_panels=False)


class RerunSink:
    """Writes one run to ``path`` (.rrd)."""

    def __init__(self, path: str | os.PathLike, *, flush_interval_s: float = 2.0,
                 tension_scale: float | None = None, trail_interval_s: float = 1.0,
                 trail_every: int = 20, trail_points: int = 500, application_id: str = "towline",
                 recording_id: str | None = None, buffer_samples: int = 2000):
        self.path = Path(path)
        self.flush_interval_s = float(flush_interval_s)
        self.tension_scale = tension_scale
        self.trail_interval_s = float(trail_interval_s)
        self.trail_points = int(trail_points)
        # a refresh re-sends the whole decimated path (up to 2 x trail_points points): doing it
        # every sample would make it most of the file
        self.trail_every = max(1, int(trail_every))
        self._since_trail = 0
        self.application_id = application_id
        self.recording_id = recording_id
        self._rec = None
        self._lock = threading.RLock()
        self._flusher: Flusher | None = None
        self._closed = False
        self._dirty = False
        self._hist_t: list[np.ndarray] = []
        self._hist_body: list[np.ndarray] = []
        self._hist_veh: list[np.ndarray] = []
        self._last_trail_t = -np.inf
        self.buffer_samples = max(1, int(buffer_samples))
        self._pending = BlockBuffer(self.buffer_samples)
        self.n_written = 0
        self.n_flushed = 0

    def open(self, meta: RunMeta) -> None:
        import rerun as rr

        with defer_sigint(), self._lock:
            self.meta = meta
            self.path.parent.mkdir(parents=True, exist_ok=True)
            rec = rr.RecordingStream(self.application_id, recording_id=self.recording_id)
            rec.save(self.path, default_blueprint=blueprint())
            self._rec = rec
            rec.send_recording_name(meta.scenario_name or "towline run")
            rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Y_UP, static=True)
            rec.log("vehicle_frame", rr.ViewCoordinates.RIGHT_HAND_Y_UP, static=True)
            rec.log("vehicle_frame/origin", rr.Points3D([[0.0, 0.0, 0.0]], radii=[2.0],
                                                        colors=[[255, 255, 255]]), static=True)
            if meta.steady_overlay is not None:
                ov = np.asarray(meta.steady_overlay, dtype=float)
                rec.log("vehicle_frame/steady",
                        rr.LineStrips3D([ov], colors=[[255, 0, 255]], radii=[-2.0],
                                        labels=["steady solution"]), static=True)
            for ent, (_, name) in PLOTS.items():
                rec.log(ent, rr.SeriesLines(names=name), static=True)
            info = (f"towline {meta.version}\nscenario: {meta.scenario_name or '(unnamed)'}\n"
                    f"nodes: {meta.n_nodes}\nsolver: {meta.solver}\n"
                    f"model options: {meta.model_options}")
            rec.log("run_info", rr.TextDocument(info), static=True)
            rec.flush()
            self._flusher = Flusher(self.flush_interval_s, self.flush, "towline-rrd-flush")

    def write(self, block: SampleBlock) -> None:
        """Buffer the block; whole columns go out once ``buffer_samples`` samples are waiting,
        at the flusher's interval (wall clock) and at close, so that a simulator handing over
        small blocks costs a few send_columns calls per thousand samples, not 16 per block."""
        k = len(block)
        if k == 0 or self._rec is None or self._closed:
            return
        with self._lock:
            due = self._pending.add(block)
        if due:
            self._send_pending()

    def _send_pending(self) -> None:
        with self._lock:
            block, n_blocks = self._pending.peek()
            if block is None or self._rec is None:
                return
            sends, trail_state = self._encode(block)  # interruptible: nothing touched yet
            with defer_sigint():
                rec = self._rec
                times = [rr_time_column(block.t)]
                for ent, cols in sends:
                    rec.send_columns(ent, indexes=times, columns=cols)
                trail = self._commit_trails(block, trail_state)
                self._send_trail(rec, trail)
                self._pending.drop(n_blocks)
                self.n_written += len(block)
                self._dirty = True

    def _encode(self, block: SampleBlock):
        import rerun as rr

        k = len(block)
        n = block.r.shape[1]
        ns = n - 1
        if self.tension_scale is None:
            self.tension_scale = S.nice_scale(1.25 * float(np.nanmax(block.tension)))
        rgba = S.tension_rgba(block.tension, self.tension_scale).reshape(k * ns, 4)
        rv = to_vehicle_frame(block.r, block.vehicle_pos, block.vehicle_heading)
        lengths = np.full(k, ns)
        sends = [
            ("world/cable", rr.LineStrips3D.columns(
                strips=_segments(block.r), colors=rgba).partition(lengths)),
            ("vehicle_frame/cable",
             rr.LineStrips3D.columns(strips=_segments(rv), colors=rgba).partition(lengths)),
            ("world/body", rr.Points3D.columns(positions=block.r[:, 0])),
            ("world/vehicle", rr.Points3D.columns(positions=block.vehicle_pos)),
            ("vehicle_frame/body", rr.Points3D.columns(positions=rv[:, 0])),
        ]
        for ent, (key, _) in PLOTS.items():
            sends.append((ent, rr.Scalars.columns(scalars=_series(block, key))))
        return sends, self._due_trails(block)

    @staticmethod
    def _send_trail(rec, trail) -> None:
        import rerun as rr

        if trail is None:
            return
        tt, body, veh, _ = trail
        tcol = [rr.TimeColumn(TIMELINE, duration=tt)]
        rec.send_columns("world/body/trail", indexes=tcol, columns=rr.LineStrips3D.columns(
            strips=_strips(body), colors=np.tile([[255, 170, 0, 255]], (len(body), 1))))
        rec.send_columns("world/vehicle/trail", indexes=tcol, columns=rr.LineStrips3D.columns(
            strips=_strips(veh), colors=np.tile([[120, 200, 255, 255]], (len(veh), 1))))

    def _due_trails(self, block: SampleBlock):
        """Samples of ``block`` where a trail refresh falls due (no state changed)."""
        due = []
        last = self._last_trail_t
        since = self._since_trail
        for i, t in enumerate(block.t.tolist()):
            since += 1
            if since >= self.trail_every and t - last >= self.trail_interval_s - 1e-9:
                due.append(i)
                last = t
                since = 0
        return due, last, since

    def _commit_trails(self, block: SampleBlock, state):
        """Add the block to the path history; the decimated path at each due sample."""
        due, self._last_trail_t, self._since_trail = state
        self._hist_t.append(np.asarray(block.t, float))
        self._hist_body.append(block.r[:, 0])
        self._hist_veh.append(block.vehicle_pos)
        t_all = np.concatenate(self._hist_t)
        if len(self._hist_t) > 1:  # keep the history as one array
            self._hist_t = [t_all]
            self._hist_body = [np.concatenate(self._hist_body)]
            self._hist_veh = [np.concatenate(self._hist_veh)]
        base = len(t_all) - len(block)
        return self._trail_points(t_all, self._hist_body[0], self._hist_veh[0], base, due)

    def _trail_points(self, t_all, body_all, veh_all, base, due):
        if not due:
            return None
        tt, bs, vs = [], [], []
        for i in due:
            m = base + i + 1
            stride = max(1, -(-m // self.trail_points))
            idx = np.r_[np.arange(0, m - 1, stride), m - 1]
            tt.append(t_all[m - 1])
            bs.append(body_all[idx])
            vs.append(veh_all[idx])
        return np.asarray(tt), bs, vs, None

    def flush(self) -> None:
        with self._lock:
            self._send_pending()
            if self._dirty and not self._closed and self._rec is not None:
                n = self.n_written
                self._rec.flush(timeout_sec=30.0)
                self._dirty = False
                self.n_flushed = n

    def close(self, status: RunStatus) -> None:
        """Flush and finish the .rrd (with its footer).  Idempotent; Ctrl-C held back."""
        if self._closed:
            return
        if self._flusher is not None:
            self._flusher.stop()
        with defer_sigint(), self._lock:
            self._closed = True
            rec = self._rec
            if rec is None:
                return
            import rerun as rr

            try:
                self._send_pending()
                if self._since_trail and self._hist_t:  # the trail up to the last sample
                    t_all = self._hist_t[0]
                    tr = self._trail_points(t_all, self._hist_body[0], self._hist_veh[0], 0,
                                            [len(t_all) - 1])
                    self._send_trail(rec, tr)
                rec.log("run_status", rr.TextDocument(
                    f"run ended: {status.reason}\n{status.message}\n"
                    f"t_end = {status.t_end:g} s, {status.n_samples} samples"), static=True)
                rec.flush(timeout_sec=60.0)
            finally:
                rec.disconnect()
                self._rec = None
