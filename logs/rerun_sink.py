"""Rerun sink: a .rrd recording with a ready layout (embedded blueprint), written while the run
goes (Rerun's file sink streams; the sink's writer thread sends what is buffered and pushes
Rerun's batcher out every interval, so a killed run leaves a readable, footer-less .rrd;
close() writes the footer).

Entities (timeline ``sim_time``, a duration in s):
  world/cable            LineStrips3D, one 2-point strip per segment, coloured by tension (every
                         sample, or at most once per ``cable_interval_s`` of simulation time and
                         at the last sample)
  world/body             Points3D, the body's current position
  world/body/trail, world/vehicle/trail  LineStrips3D, the path so far (decimated to
                                      ``trail_points``, refreshed every ``trail_every`` samples
                                      and at least ``trail_interval_s`` of simulation time apart,
                                      and once more at the end)
  world/vehicle_frame    Transform3D, every sample: the vehicle frame (x forward, y up,
                         z starboard) in the inertial frame, translation = vehicle position,
                         rotation = heading h about +y, quaternion (0, sin h/2, 0, cos h/2);
                         static TransformAxes3D (the frame's axes)
  world/vehicle_frame/vehicle  static Points3D at the frame's origin: the vehicle
  world/vehicle_frame/steady   static: the steady solution's shape in the vehicle frame
                         (RunMeta.steady_overlay); it rides with the vehicle in the inertial view
  plots/body, plots/tension, plots/convergence, plots/vehicle
                         Scalars, one series per scalar of a row (see PLOTS): body radius,
                         depth, lag angle; top and body tension; convergence; vehicle x, y, z,
                         heading
  towline/run, towline/status  static TextDocuments holding JSON: the run's facts (RunMeta,
                         as the MCAP's ``towline.run`` metadata, with the scenario text) at
                         open, its end (RunStatus with the legs' reports, as ``towline.status``)
                         at close; ``towline/run``'s ``rrd_history`` names what HISTORY holds

What `towline export` and `towline plot` read (logs/rrd_reader.py): every sample's
lumped/series.py INPUTS, float64 (Rerun's Scalars are float64; its positions float32, so the
inputs are not taken from them): the plots' rows hold the vehicle position, body depth and
radius, top and body tension and the convergence measure; the rest (HISTORY: t, leg, the
vehicle's horizontal velocity and heading, the body position, the lag and cable angles) rides on
the ``world/body`` rows as one more component, ``towline:history`` (one list of float64 a row),
which the viewer does not draw.  The export of an .rrd alone is then the export of the .mcap of
the same run, number for number.

The vehicle-frame view is a Spatial3DView whose origin is ``world/vehicle_frame``: Rerun shows
every entity of a view relative to its origin's frame through the transform tree, so the world
cable is drawn once and seen from the vehicle without a second copy of its geometry.

Arrow arrays are built here from numpy (zero-copy where the layout allows) and sent as whole
columns: Rerun's own numpy path converts strips one at a time in Python.  Everything goes through
logs/_rrd_native.py, Rerun's native module without its Python SDK (whose import alone costs more
CPU than the rest of the .rrd): the same calls, descriptors and arrays as the SDK's archetypes.
The cable's strips and colours come from one compiled pass (``nogil``: on a writer thread it
overlaps the simulator).  ``send_arrow_chunk`` holds the GIL while Rerun builds the chunk (~40-60 us
a call, 7 calls per buffered send) and releases it to hand the chunk over; ``flush`` releases
it while it waits.  Rerun's batcher passes such chunks through unchanged; its file writer
thread encodes (Arrow IPC, LZ4: not configurable for file sinks) and writes them.
"""

from __future__ import annotations

import functools
import json
import os
import threading
from pathlib import Path

import numpy as np

from towline.lumped.frames import to_vehicle_block
from towline.lumped.series import INPUTS, inputs
from towline.lumped.stream import RunMeta, RunStatus, SampleBlock
from towline.jit import njit

from . import _rrd_native as N
from . import schemas as S
from ._decimate import check_interval, slot_starts
from ._safe import WriterQueue, defer_sigint
from .errors import LogWriteError
from .mcap_sink import run_metadata, status_metadata

TIMELINE = "sim_time"
VEHICLE_FRAME = "world/vehicle_frame"

# entity -> its series, each (SampleBlock field or derived key, legend name with unit, RGB).
# One entity per plot view, one scalar per series in each row: Rerun pays per row and entity
# (a row id, a time, offsets), so 4 entities of 1 to 4 scalars cost far less than 9 of 1.
PLOTS = {
    "plots/body": (("body_radius", "body radius (m)", (255, 170, 0)),
                   ("body_depth", "body depth (m)", (80, 160, 255)),
                   ("lag_angle_deg", "lag angle (deg)", (100, 220, 100))),
    "plots/tension": (("top_tension", "top tension (N)", (230, 60, 60)),
                      ("body_tension", "body tension (N)", (190, 120, 255))),
    "plots/convergence": (("convergence", "convergence (-)", (220, 220, 220)),),
    # the winch's length history (lumped/winch.py): constant for a line of fixed length
    "plots/winch": (("deployed_length", "deployed length (m)", (200, 120, 255)),
                    ("n_deployed", "nodes in the water (-)", (160, 160, 160))),
    "plots/vehicle": (("vehicle_x", "vehicle x (m)", (230, 80, 80)),
                      ("vehicle_y", "vehicle y (m)", (100, 220, 100)),
                      ("vehicle_z", "vehicle z (m)", (80, 160, 255)),
                      ("heading_deg", "vehicle heading (deg)", (240, 220, 60))),
}

#: the lumped/series.py INPUTS the plots do not hold exactly (t: sim_time is whole ns; the
#: angles are plotted in degrees; positions are float32 elsewhere), in the order of a
#: ``towline:history`` row on ``world/body``
HISTORY = ("t", "leg", "vehicle_vx", "vehicle_vz", "vehicle_heading", "body_x", "body_y",
           "body_z", "lag_angle", "cable_angle")
HISTORY_ENTITY = "world/body"
HISTORY_COMPONENT = "towline:history"
#: format of what export and plot read from an .rrd (towline/run's ``rrd_history``)
RRD_HISTORY_VERSION = 1


RUN_DOC, STATUS_DOC = "towline/run", "towline/status"


def run_document(meta: RunMeta) -> dict:
    """The ``towline/run`` document: the MCAP's ``towline.run`` metadata, the scenario text
    and the version of the history layout (``rrd_history``)."""
    return {**run_metadata(meta), "scenario_text": meta.scenario_text,
            "rrd_history": RRD_HISTORY_VERSION, "history": list(HISTORY)}


def history_sources() -> dict[str, tuple[str, str, int]]:
    """input name -> (entity, component column, index in its row) for every lumped/series.py
    INPUTS quantity in a recording."""
    src = {k: (HISTORY_ENTITY, HISTORY_COMPONENT, j) for j, k in enumerate(HISTORY)}
    for ent, series in PLOTS.items():
        for j, (key, _, _) in enumerate(series):
            if key in INPUTS and key not in src:
                src[key] = (ent, "Scalars:scalars", j)
    missing = set(INPUTS) - set(src)
    assert not missing, missing  # every input is somewhere (a check of the two tables)
    return {k: src[k] for k in INPUTS}


@functools.cache
def _descriptors() -> dict:
    """The component descriptors of the columns sent (built once, at first use)."""
    d = N.descriptor
    return {"positions": d("Points3D", "positions", "Position3D"),
            "translation": d("Transform3D", "translation", "Translation3D"),
            "quaternion": d("Transform3D", "quaternion", "RotationQuat"),
            "scalars": d("Scalars", "scalars", "Scalar"),
            "strips": d("LineStrips3D", "strips", "LineStrip3D"),
            "colors": d("LineStrips3D", "colors", "Color"),
            "history": N.B.ComponentDescriptor(HISTORY_COMPONENT)}


TRAILS = {"world/body/trail": (255, 170, 0), "world/vehicle/trail": (120, 200, 255)}

_EPS_T = 1e-9  # s, slack on the simulation-time intervals (output times carry rounding)
_LUT_STEPS = 4096  # colour table steps over 0..tension_scale


def _series(block: SampleBlock, key: str) -> np.ndarray:
    if key == "lag_angle_deg":
        return np.degrees(block.lag_angle)
    if key == "heading_deg":
        return np.degrees(block.vehicle_heading)
    if key.startswith("vehicle_"):
        return block.vehicle_pos[:, "xyz".index(key[-1])]
    if key == "body_tension":
        return block.tension[:, 0]
    return np.asarray(getattr(block, key), dtype=float)


def to_vehicle_frame(r: np.ndarray, pos: np.ndarray, h: np.ndarray) -> np.ndarray:
    """Inertial positions r (k, n, 3) -> vehicle frame (x forward (cos h, 0, -sin h), y up,
    z starboard (sin h, 0, cos h)), origin at the vehicle pos (k, 3); h (k,) rad: the one
    transform, lumped/frames.py to_vehicle_block."""
    return to_vehicle_block(r, pos, h)


def vehicle_quaternion(h: np.ndarray) -> np.ndarray:
    """(k, 4) float32 xyzw: the rotation by h (rad) about +y, which takes the vehicle frame's
    axes (x forward, y up, z starboard) to (cos h, 0, -sin h), (0, 1, 0), (sin h, 0, cos h)."""
    h = np.asarray(h, dtype=float)
    q = np.zeros((len(h), 4), dtype=np.float32)
    q[:, 1] = np.sin(0.5 * h)
    q[:, 3] = np.cos(0.5 * h)
    return q


# ------------------------------------------------------------------ Arrow arrays, built whole

class _Col:
    """One component column, ready for ``send_columns`` (the SDK's ComponentColumn interface: a
    descriptor and a list array with one entry per row)."""

    __slots__ = ("_descr", "_array")

    def __init__(self, descr, array):
        self._descr = descr
        self._array = array

    def component_descriptor(self):
        return self._descr

    def as_arrow_array(self):
        return self._array


@functools.lru_cache(maxsize=32)
def _offsets(n: int, step: int):
    """int32 Arrow array 0, step, ..., n*step (list offsets of n equal rows), cached: the block
    sizes repeat."""
    import pyarrow as pa

    return pa.array(np.arange(0, n * step + 1, step, dtype=np.int32))


def _values(x: np.ndarray):
    """Contiguous numpy -> flat Arrow array over the same memory (no copy)."""
    import pyarrow as pa

    x = np.ascontiguousarray(x)
    typ = {np.dtype(np.float32): pa.float32(), np.dtype(np.float64): pa.float64(),
           np.dtype(np.uint32): pa.uint32()}[x.dtype]
    return pa.Array.from_buffers(typ, x.size, [None, pa.py_buffer(x)])


def _vec(x: np.ndarray, dtype):
    """(m, d) array -> Arrow FixedSizeList<float32, d> of ``dtype`` (a Rerun component type)."""
    import pyarrow as pa

    return pa.FixedSizeListArray.from_arrays(_values(np.asarray(x, dtype=np.float32)),
                                             type=dtype)


def _rows(inner, k: int, per_row: int):
    """``inner`` (k * per_row entries) as k rows of per_row entries each."""
    import pyarrow as pa

    return pa.ListArray.from_arrays(_offsets(k, per_row), inner)


def _time(t: np.ndarray):
    """Times (s) -> the Arrow duration[ns] array of a sim_time column."""
    import pyarrow as pa

    ns = (np.asarray(t, dtype=float) * 1e9).astype("timedelta64[ns]")
    return pa.array(ns, pa.duration("ns"))


@njit(nogil=True)
def _cable_kernel(r, tension, steps_per_n, lut, pts, colors):  # pragma: no cover - compiled
    """Fill the segment strips and colours of k samples in one pass (no Python objects, so the
    GIL is released while it runs).

    r (k, n, 3) m, node positions; tension (k, n-1) N; steps_per_n = _LUT_STEPS / scale (1/N);
    lut (_LUT_STEPS + 1,) packed colours.  Out: pts (k, n-1, 2, 3) float32, the two end nodes
    of each segment; colors (k, n-1) uint32, lut at the rounded table step of the tension
    (NaN or <= 0 -> step 0, above the scale -> the last step)."""
    k, n = r.shape[0], r.shape[1]
    top = lut.shape[0] - 1
    for i in range(k):
        for j in range(n - 1):
            for c in range(3):
                pts[i, j, 0, c] = r[i, j, c]
                pts[i, j, 1, c] = r[i, j + 1, c]
            x = tension[i, j] * steps_per_n
            if not x > 0.0:  # NaN too
                x = 0.0
            elif x > top:
                x = top
            colors[i, j] = lut[int(x + 0.5)]


def _cable_arrays(r: np.ndarray, tension: np.ndarray, lut: np.ndarray, scale_n: float):
    """(k, n, 3) node positions and (k, n-1) tensions -> (the k*(n-1) two-point strips as a
    ready Arrow LineStrip3D array, their packed colours as an Arrow uint32 array)."""
    import pyarrow as pa

    k, n, _ = r.shape
    m = k * (n - 1)
    pts = np.empty((k, n - 1, 2, 3), dtype=np.float32)
    colors = np.empty((k, n - 1), dtype=np.uint32)
    _cable_kernel(np.ascontiguousarray(r, dtype=np.float64),
                  np.ascontiguousarray(tension, dtype=np.float64),
                  _LUT_STEPS / scale_n, lut, pts, colors)
    inner = _vec(pts.reshape(-1, 3), N.VEC3)
    return (pa.ListArray.from_arrays(_offsets(m, 2), inner, type=N.LINE_STRIP3D),
            _values(colors.reshape(-1)))


def _strips(pts: np.ndarray, lengths: np.ndarray):
    """Strips of different lengths, their points concatenated ((sum lengths, 3) m), as a
    ready Arrow LineStrip3D array (Rerun converts a list of arrays one strip at a time)."""
    import pyarrow as pa

    offsets = np.zeros(len(lengths) + 1, dtype=np.int32)
    np.cumsum(lengths, out=offsets[1:])
    return pa.ListArray.from_arrays(pa.array(offsets), _vec(pts, N.VEC3), type=N.LINE_STRIP3D)


def color_table(scale_n: float) -> np.ndarray:
    """Packed Rerun colours (uint32 0xRRGGBBAA) of S.tension_rgba at _LUT_STEPS + 1 tensions
    evenly spaced over 0..scale_n (N): a table lookup per segment instead of three np.interp
    passes (a colour channel may differ by one of its 255 steps from the exact ramp)."""
    rgba = S.tension_rgba(np.linspace(0.0, scale_n, _LUT_STEPS + 1), scale_n).astype(np.uint32)
    return (rgba[:, 0] << 24) | (rgba[:, 1] << 16) | (rgba[:, 2] << 8) | rgba[:, 3]


def body_and_frame_sends(block: SampleBlock, t, *, history: bool = False) -> list:
    """(entity, time column, component columns) of the body point and the vehicle frame's
    transform at every sample of ``block`` (``t``: its sim_time column); with ``history``,
    the body rows carry the ``towline:history`` component too (the .rrd file, not the live
    view)."""
    k = len(block)
    d = _descriptors()
    body = [_Col(d["positions"], _rows(_vec(block.r[:, 0], N.VEC3), k, 1))]
    if history:
        body.append(history_column(block))
    quats = vehicle_quaternion(block.vehicle_heading)
    return [
        (HISTORY_ENTITY, t, body),
        (VEHICLE_FRAME, t, [_Col(d["translation"], _rows(_vec(block.vehicle_pos, N.VEC3), k, 1)),
                            _Col(d["quaternion"], _rows(_vec(quats, N.QUAT), k, 1))]),
    ]


def history_column(block: SampleBlock) -> _Col:
    """The ``towline:history`` component of ``block``'s world/body rows (HISTORY, float64)."""
    x = inputs(block)
    k = len(block)
    vals = np.empty((k, len(HISTORY)))
    for j, key in enumerate(HISTORY):
        vals[:, j] = x[key]
    return _Col(_descriptors()["history"],
                _rows(_values(vals.reshape(-1)), k, len(HISTORY)))


def plot_sends(block: SampleBlock, t) -> list:
    """The plots' rows (PLOTS) at every sample of ``block`` (only its scalars are read)."""
    k = len(block)
    sc = _descriptors()["scalars"]
    sends = []
    for ent, series in PLOTS.items():
        vals = np.empty((k, len(series)))
        for j, (key, _, _) in enumerate(series):
            vals[:, j] = _series(block, key)
        sends.append((ent, t, [_Col(sc, _rows(_values(vals.reshape(-1)), k, len(series)))]))
    return sends


def trail_sends(trail) -> list:
    """The body's and the vehicle's path strips of ``_History.trails``' result."""
    tt, body, veh, lengths = trail
    t = _time(tt)
    d = _descriptors()["strips"]
    k = len(tt)
    return [("world/body/trail", t, [_Col(d, _rows(_strips(body, lengths), k, 1))]),
            ("world/vehicle/trail", t, [_Col(d, _rows(_strips(veh, lengths), k, 1))])]


def cable_send(r: np.ndarray, ten: np.ndarray, t, lut: np.ndarray, scale_n: float):
    """The cable strips and colours of k samples (r (k, n, 3) m, ten (k, n-1) N; ``t`` their
    sim_time column; lut = color_table(scale_n))."""
    k, ns = ten.shape
    strips, colors = _cable_arrays(r, ten, lut, scale_n)
    d = _descriptors()
    return ("world/cable", t, [_Col(d["strips"], _rows(strips, k, ns)),
                               _Col(d["colors"], _rows(colors, k, ns))])


class _History:
    """The body's and the vehicle's path so far, in arrays that grow by doubling (appending a
    block copies that block only)."""

    def __init__(self):
        self.n = 0
        self.t = np.empty(0)
        self.body = np.empty((0, 3))
        self.veh = np.empty((0, 3))

    def trails(self, ends, max_points: int):
        """(times, body points, vehicle points, points per strip) of the paths from the start
        to each sample index in ``ends``, each decimated to about ``max_points`` points (the
        end sample always included), or None when ``ends`` is empty."""
        if not len(ends):
            return None
        idx = []
        for e in ends:
            m = e + 1
            stride = max(1, -(-m // max_points))
            idx.append(np.append(np.arange(0, m - 1, stride), m - 1))
        lengths = np.array([len(x) for x in idx])
        idx = np.concatenate(idx)
        return self.t[np.asarray(ends)], self.body[idx], self.veh[idx], lengths

    def add(self, t, body, veh) -> None:
        k = len(t)
        if self.n + k > len(self.t):
            cap = max(1024, 2 * (self.n + k))
            for name in ("t", "body", "veh"):
                old = getattr(self, name)
                new = np.empty((cap,) + old.shape[1:])
                new[:self.n] = old[:self.n]
                setattr(self, name, new)
        self.t[self.n:self.n + k] = t
        self.body[self.n:self.n + k] = body
        self.veh[self.n:self.n + k] = veh
        self.n += k


#: the recording's default layout (logs/_rrd_native.py blueprint_storage): the inertial and the
#: vehicle-frame 3D views on the left, the plots on the right
LAYOUT = ("container", "horizontal", [
    ("container", "vertical", [
        ("view", "3D", "world", "Cable, body and vehicle (inertial frame)", None),
        # the origin's frame is the view's reference frame: the world cable, body and vehicle
        # are shown relative to the vehicle through the logged transform
        ("view", "3D", VEHICLE_FRAME, "Cable in the vehicle frame, steady solution overlaid",
         ["+ /world/cable", "+ /world/body", f"+ /{VEHICLE_FRAME}/**"]),
    ], None),
    ("container", "vertical", [
        ("view", "TimeSeries", "plots/body", "Body: radius, depth (m), lag (deg)", None),
        ("view", "TimeSeries", "plots/tension", "Top and body tension (N)", None),
        ("view", "TimeSeries", "plots/convergence", "Convergence", None),
        ("view", "TimeSeries", "plots/vehicle", "Vehicle x, y, z (m), heading (deg)", None),
    ], None),
], [3.0, 2.0])


def blueprint(application_id: str = "towline"):
    """The default blueprint (LAYOUT, panels expanded), for Stream.save / connect_grpc."""
    return N.blueprint_storage(application_id, LAYOUT)


def log_text(rec, entity: str, text: str) -> None:
    """A static TextDocument at ``entity``."""
    rec.log(entity, {N.descriptor("TextDocument", "text", "Text"): N.texts([text])},
            static=True)


def run_status_text(status: RunStatus) -> str:
    """The ``run_status`` document: how the run ended."""
    return (f"run ended: {status.reason}\n{status.message}\n"
            f"t_end = {status.t_end:g} s, {status.n_samples} samples")


def log_static(rec, meta: RunMeta) -> None:
    """What a recording holds before the first sample (name, axes, the vehicle frame's static
    children, the steady overlay, colours and legends, run information), on the stream
    ``rec`` (logs/_rrd_native.py Stream); the .rrd file and the live view share it."""
    import pyarrow as pa

    d = N.descriptor
    rec.send_recording_name(meta.scenario_name or "towline run")
    rec.log("world", {d("ViewCoordinates", "xyz", "ViewCoordinates"):
                      pa.array([N.RIGHT_HAND_Y_UP], N.VIEW_COORDINATES)}, static=True)
    # the vehicle rides on the vehicle frame's transform: a static point at its origin
    rec.log(VEHICLE_FRAME, {d("TransformAxes3D", "axis_length", "AxisLength"):
                            pa.array([20.0], pa.float32())}, static=True)
    rec.log(f"{VEHICLE_FRAME}/vehicle", {
        d("Points3D", "positions", "Position3D"): pa.array([[0.0, 0.0, 0.0]], N.VEC3),
        d("Points3D", "colors", "Color"): N.colors([(120, 200, 255)]),
        d("Points3D", "labels", "Text"): N.texts(["vehicle"])}, static=True)
    if meta.steady_overlay is not None:
        ov = np.asarray(meta.steady_overlay, dtype=float)
        rec.log(f"{VEHICLE_FRAME}/steady", {
            d("LineStrips3D", "strips", "LineStrip3D"): _strips(ov, np.array([len(ov)])),
            d("LineStrips3D", "radii", "Radius"): pa.array([-2.0], pa.float32()),
            d("LineStrips3D", "colors", "Color"): N.colors([(255, 0, 255)]),
            d("LineStrips3D", "labels", "Text"): N.texts(["steady solution"])}, static=True)
    for ent, rgb in TRAILS.items():  # colours static: the strips change, not they
        rec.log(ent, {d("LineStrips3D", "colors", "Color"): N.colors([rgb])}, static=True)
    for ent, series in PLOTS.items():
        rec.log(ent, {d("SeriesLines", "colors", "Color"): N.colors([c for _, _, c in series]),
                      d("SeriesLines", "names", "Name"): N.texts([nm for _, nm, _ in series])},
                static=True)
    info = (f"towline {meta.version}\nscenario: {meta.scenario_name or '(unnamed)'}\n"
            f"nodes: {meta.n_nodes}\nsolver: {meta.solver}\n"
            f"model options: {meta.model_options}")
    log_text(rec, "run_info", info)


class RerunSink:
    """Writes one run to ``path`` (.rrd).

    cable_interval_s: when > 0, the cable strips (most of the recording's bytes and of its
    cost) go out only at the first sample of each slot of this much simulation time (s), i.e.
    when floor(t / cable_interval_s) changes, and at the last sample; 0 = every sample.
    Everything else (the body point, the vehicle frame, the plots) has every sample.

    history: log the ``towline:history`` component (HISTORY) that `towline export` and
    `towline plot` read; False only gives the recording as it was before (the reference of
    benchmarks/bench_rrd_sink.py), which those commands refuse."""

    def __init__(self, path: str | os.PathLike, *, flush_interval_s: float = 2.0,
                 tension_scale: float | None = None, trail_interval_s: float = 1.0,
                 trail_every: int = 20, trail_points: int = 500, application_id: str = "towline",
                 recording_id: str | None = None, buffer_samples: int = 2000,
                 cable_interval_s: float = 0.0, threaded: bool = True, history: bool = True):
        self.path = Path(path)
        self.history = bool(history)
        self.flush_interval_s = float(flush_interval_s)
        self.tension_scale = tension_scale
        self.cable_interval_s = check_interval(cable_interval_s, "cable_interval_s")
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
        self._flush_failed: str | None = None
        self._closed = False
        self._dirty = False
        self._hist = _History()
        self._last_trail_t = -np.inf
        self._last_cable_t = -np.inf  # s, the last sample seen (for its cable slot)
        self._cable_tail: SampleBlock | None = None  # last sample, if its cable was skipped
        self._lut: np.ndarray | None = None
        self.buffer_samples = max(1, int(buffer_samples))
        self._q = WriterQueue(self.buffer_samples, threaded)
        self.n_written = 0
        self.n_flushed = 0

    def open(self, meta: RunMeta) -> None:
        with defer_sigint(), self._lock:
            self.meta = meta
            self.path.parent.mkdir(parents=True, exist_ok=True)
            rec = N.Stream.recording(self.application_id, self.recording_id)
            rec.save(self.path, default_blueprint=blueprint(self.application_id))
            self._rec = rec
            log_static(rec, meta)
            log_text(rec, RUN_DOC, json.dumps(run_document(meta)))
            rec.flush()
            self._q.start(self.flush_interval_s, self._send_pending, self.flush,
                          "towline-rrd-writer")

    def write(self, block: SampleBlock) -> None:
        """Buffer the block; whole columns go out (from the writer thread unless ``threaded``
        is off) once ``buffer_samples`` samples are waiting, at the writer's flush interval
        (wall clock) and at close, so that a simulator handing over small blocks costs a few
        send_columns calls per thousand samples, not 14 per block."""
        if len(block) == 0 or self._rec is None or self._closed:
            return
        self._q.put(block, self._send_pending)

    def _send_pending(self) -> None:
        with self._lock:
            block, n_blocks = self._q.pending.peek()
            if block is None or self._rec is None:
                return
            sends, state = self._encode(block)  # interruptible: nothing touched yet
            with defer_sigint():  # out of the buffer first: a failed send is not repeated
                self._q.pending.drop(n_blocks)
                self._send(sends)
                trail = self._commit(block, state)
                self._send_trail(trail)
                self.n_written += len(block)
                self._dirty = True

    def _send(self, sends) -> None:
        rec = self._rec
        for ent, t, cols in sends:
            rec.send_columns(ent, indexes=[_TimeIndex(t)], columns=cols)

    def _encode(self, block: SampleBlock):
        """The columns to send for ``block`` and the state to commit after (no state changed)."""
        k = len(block)
        if self.tension_scale is None:
            self.tension_scale = S.nice_scale(1.25 * float(np.nanmax(block.tension)))
        t = _time(block.t)
        sel, last_cable = self._due_cable(block.t)
        sends = []
        if sel is None or len(sel):
            sends.append(self._cable_send(block, sel, t))
        sends += body_and_frame_sends(block, t, history=self.history) + plot_sends(block, t)
        tail = None
        if sel is not None and (len(sel) == 0 or sel[-1] != k - 1):
            tail = _take(block, [k - 1])
        return sends, (self._due_trails(block), last_cable, tail)

    def _cable_send(self, block: SampleBlock, sel, t):
        r, ten = block.r, block.tension
        if sel is not None:
            r, ten, t = r[sel], ten[sel], _time(block.t[sel])
        if self._lut is None:
            self._lut = color_table(self.tension_scale)
        return cable_send(r, ten, t, self._lut, self.tension_scale)

    def _due_cable(self, t: np.ndarray):
        """(indices of ``block`` whose cable goes out, or None for all; the new last time):
        the first sample in each slot of ``cable_interval_s`` (logs._decimate)."""
        return slot_starts(t, self._last_cable_t, self.cable_interval_s), float(t[-1])

    def _due_trails(self, block: SampleBlock):
        """Samples of ``block`` where a trail refresh falls due (no state changed): at least
        ``trail_every`` samples and ``trail_interval_s`` after the previous one."""
        t = block.t
        k = len(t)
        due, last = [], self._last_trail_t
        i_min = max(0, self.trail_every - self._since_trail - 1)
        while i_min < k:
            j = max(i_min, int(np.searchsorted(t, last + self.trail_interval_s - _EPS_T,
                                               side="left")))
            if j >= k:
                break
            due.append(j)
            last = float(t[j])
            i_min = j + self.trail_every
        since = self._since_trail + k if not due else k - 1 - due[-1]
        return due, last, since

    def _commit(self, block: SampleBlock, state):
        """Commit the block's state; the decimated paths at its due trail samples."""
        (due, self._last_trail_t, self._since_trail), self._last_cable_t, tail = state
        self._cable_tail = tail
        base = self._hist.n
        self._hist.add(block.t, block.r[:, 0], block.vehicle_pos)
        return self._trail_points(base, due)

    def _trail_points(self, base, due):
        """(times, body points, vehicle points, points per strip) of the decimated paths up to
        each due sample (``base`` samples came before the block), or None."""
        return self._hist.trails([base + i for i in due], self.trail_points)

    def _send_trail(self, trail) -> None:
        if trail is not None:
            self._send(trail_sends(trail))

    def flush(self) -> None:
        """Send what is buffered and wait (up to 10 s) until Rerun's file writer has it.  A
        writer that does not answer (Rerun logs why, e.g. a full disk; its Python API reports
        nothing else) is not waited for again: close() then waits only briefly and says so."""
        with self._lock:
            self._send_pending()
            if self._dirty and not self._closed and self._rec is not None \
                    and self._flush_failed is None:
                n = self.n_written
                try:
                    self._rec.flush(timeout_sec=10.0)
                except Exception as e:  # noqa: BLE001 - Rerun raises a plain error on timeout
                    self._flush_failed = str(e) or type(e).__name__
                    return
                self._dirty = False
                self.n_flushed = n

    def close(self, status: RunStatus) -> None:
        """Flush and finish the .rrd (with its footer).  Idempotent; Ctrl-C held back."""
        if self._closed:
            return
        self._q.stop()
        with defer_sigint(), self._lock:
            self._closed = True
            rec = self._rec
            if rec is None:
                return
            try:
                self._send_pending()
                if self._cable_tail is not None:  # the cable at the last sample
                    tail = self._cable_tail
                    self._send([self._cable_send(tail, None, _time(tail.t))])
                    self._cable_tail = None
                if self._since_trail and self._hist.n:  # the trail up to the last sample
                    self._send_trail(self._trail_points(0, [self._hist.n - 1]))
                log_text(rec, "run_status", run_status_text(status))
                log_text(rec, STATUS_DOC, json.dumps(status_metadata(
                    status, n_logged=self.n_written, tension_scale=self.tension_scale)))
                # a run that failed (often: a full disk) or a writer that stopped answering gets
                # a short wait, not a minute's
                bad = self._flush_failed is not None or status.reason == "error"
                try:
                    rec.flush(timeout_sec=5.0 if bad else 60.0)
                except Exception as e:  # noqa: BLE001 - Rerun raises a plain error on timeout
                    raise LogWriteError(
                        f"{self.path}: Rerun's file writer did not finish ({e}); the "
                        f"recording may be cut short: `towline info {self.path.name}` keeps "
                        f"its complete part") from None
                if self._q.error is not None:
                    raise self._q.error
            finally:
                rec.disconnect()
                self._rec = None


class _TimeIndex:
    """A ready ``sim_time`` column (the SDK's TimeColumnLike interface of send_columns)."""

    __slots__ = ("_t",)

    def __init__(self, t):
        self._t = t

    def timeline_name(self) -> str:
        return TIMELINE

    def as_arrow_array(self):
        return self._t


def _take(block: SampleBlock, idx) -> SampleBlock:
    return SampleBlock(**{f: getattr(block, f)[idx] for f in SampleBlock.__dataclass_fields__})
