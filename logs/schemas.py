"""Message schemas and encoders for towline's MCAP channels.

Protobuf (understood by Foxglove and by Rerun's MCAP importer): ``foxglove.PointCloud``,
``foxglove.FrameTransform`` and our own ``towline.CableState`` (full state, bit-exact float64).
JSON Schema (Foxglove; Rerun keeps them as raw/JSON): ``foxglove.SceneUpdate`` (the cable as a
line) and the scalar series.  Field numbers of the Foxglove messages follow the Foxglove SDK's
.proto files (foxglove/PointCloud.proto etc.); only fields we need and that existed in every
release are declared (decoders skip unknown fields).
"""

from __future__ import annotations

import json
import math

import numpy as np

from . import _pb
from ._pb import (
    BYTES,
    DOUBLE,
    ENUM,
    FIXED32,
    INT32,
    INT64,
    MESSAGE,
    STRING,
    UINT32,
    Field,
    Message,
)

# ---------------------------------------------------------------------------- registry

_REG: dict[str, Message] = {}


def _add(m: Message) -> None:
    _REG[f"{m.package}.{m.name}"] = m


_add(Message("google/protobuf/timestamp.proto", "google.protobuf", "Timestamp",
             [Field("seconds", 1, INT64), Field("nanos", 2, INT32)]))
_add(Message("foxglove/Vector3.proto", "foxglove", "Vector3",
             [Field("x", 1, DOUBLE), Field("y", 2, DOUBLE), Field("z", 3, DOUBLE)]))
_add(Message("foxglove/Quaternion.proto", "foxglove", "Quaternion",
             [Field("x", 1, DOUBLE), Field("y", 2, DOUBLE), Field("z", 3, DOUBLE),
              Field("w", 4, DOUBLE)]))
_add(Message("foxglove/Pose.proto", "foxglove", "Pose",
             [Field("position", 1, MESSAGE, ".foxglove.Vector3"),
              Field("orientation", 2, MESSAGE, ".foxglove.Quaternion")],
             deps=["foxglove.Vector3", "foxglove.Quaternion"]))
_add(Message("foxglove/PackedElementField.proto", "foxglove", "PackedElementField",
             [Field("name", 1, STRING), Field("offset", 2, FIXED32),
              Field("type", 3, ENUM, ".foxglove.PackedElementField.NumericType")],
             enums={"NumericType": [("UNKNOWN", 0), ("UINT8", 1), ("INT8", 2), ("UINT16", 3),
                                    ("INT16", 4), ("UINT32", 5), ("INT32", 6), ("FLOAT32", 7),
                                    ("FLOAT64", 8)]}))
_add(Message("foxglove/PointCloud.proto", "foxglove", "PointCloud",
             [Field("timestamp", 1, MESSAGE, ".google.protobuf.Timestamp"),
              Field("frame_id", 2, STRING),
              Field("pose", 3, MESSAGE, ".foxglove.Pose"),
              Field("point_stride", 4, FIXED32),
              Field("fields", 5, MESSAGE, ".foxglove.PackedElementField", repeated=True),
              Field("data", 6, BYTES)],
             deps=["google.protobuf.Timestamp", "foxglove.Pose", "foxglove.PackedElementField"]))
_add(Message("foxglove/FrameTransform.proto", "foxglove", "FrameTransform",
             [Field("timestamp", 1, MESSAGE, ".google.protobuf.Timestamp"),
              Field("parent_frame_id", 2, STRING),
              Field("child_frame_id", 3, STRING),
              Field("translation", 4, MESSAGE, ".foxglove.Vector3"),
              Field("rotation", 5, MESSAGE, ".foxglove.Quaternion")],
             deps=["google.protobuf.Timestamp", "foxglove.Vector3", "foxglove.Quaternion"]))

# Full state.  Arrays are row-major (n_nodes, 3) etc., packed float64: restored bit-exactly.
CABLE_STATE_FIELDS = {
    "t": 1, "n_nodes": 2, "r": 3, "v": 4, "tension": 5, "vehicle_pos": 6, "vehicle_vel": 7,
    "vehicle_heading": 8, "body_radius": 9, "body_depth": 10, "top_tension": 11,
    "lag_angle": 12, "convergence": 13, "leg": 14, "deployed_length": 15, "n_deployed": 16,
}
_add(Message("towline/CableState.proto", "towline", "CableState",
             [Field("t", 1, DOUBLE), Field("n_nodes", 2, UINT32),
              Field("r", 3, DOUBLE, repeated=True), Field("v", 4, DOUBLE, repeated=True),
              Field("tension", 5, DOUBLE, repeated=True),
              Field("vehicle_pos", 6, DOUBLE, repeated=True),
              Field("vehicle_vel", 7, DOUBLE, repeated=True),
              Field("vehicle_heading", 8, DOUBLE), Field("body_radius", 9, DOUBLE),
              Field("body_depth", 10, DOUBLE), Field("top_tension", 11, DOUBLE),
              Field("lag_angle", 12, DOUBLE), Field("convergence", 13, DOUBLE),
              Field("leg", 14, INT64), Field("deployed_length", 15, DOUBLE),
              Field("n_deployed", 16, UINT32)]))


def descriptor_set(full_name: str) -> bytes:
    """Schema data (a serialized FileDescriptorSet) for an MCAP protobuf schema."""
    return _pb.file_descriptor_set(_REG, full_name)


# ---------------------------------------------------------------------------- protobuf encoders


def _timestamp(ns: int) -> bytes:
    return _pb.f_varint(1, ns // 1_000_000_000) + _pb.f_varint(2, ns % 1_000_000_000)


def _vec3(x: float, y: float, z: float) -> bytes:
    return _pb.f_double(1, x) + _pb.f_double(2, y) + _pb.f_double(3, z)


def _quat(x: float, y: float, z: float, w: float) -> bytes:
    return _pb.f_double(1, x) + _pb.f_double(2, y) + _pb.f_double(3, z) + _pb.f_double(4, w)


_IDENTITY_POSE = _pb.f_len(1, _vec3(0.0, 0.0, 0.0)) + _pb.f_len(2, _quat(0.0, 0.0, 0.0, 1.0))

POINT_STRIDE = 20  # x, y, z, tension: float32; red, green, blue, alpha: uint8
_POINT_DTYPE = np.dtype([("x", "<f4"), ("y", "<f4"), ("z", "<f4"), ("tension", "<f4"),
                         ("rgba", "u1", (4,))])
_FLOAT32, _UINT8 = 7, 1
_POINT_FIELDS = b"".join(
    _pb.f_len(5, _pb.f_str(1, name) + _pb.f_fixed32(2, off) + _pb.f_varint(3, typ))
    for name, off, typ in [("x", 0, _FLOAT32), ("y", 4, _FLOAT32), ("z", 8, _FLOAT32),
                           ("tension", 12, _FLOAT32), ("red", 16, _UINT8),
                           ("green", 17, _UINT8), ("blue", 18, _UINT8), ("alpha", 19, _UINT8)]
)


def node_tension(tension: np.ndarray) -> np.ndarray:
    """(k, n_seg) segment tensions -> (k, n_nodes) node values: ends take their segment's,
    inner nodes the mean of their two segments (N)."""
    k, ns = tension.shape
    out = np.empty((k, ns + 1))
    out[:, 0] = tension[:, 0]
    out[:, -1] = tension[:, -1]
    out[:, 1:-1] = 0.5 * (tension[:, 1:] + tension[:, :-1])
    return out


def point_clouds(t_ns: np.ndarray, r: np.ndarray, node_t: np.ndarray, rgba: np.ndarray,
                 frame_id: str = "world") -> list[bytes]:
    """One foxglove.PointCloud per sample: cable nodes (m, frame ``frame_id``), node tension (N)
    and colour.  r: (k, n, 3); node_t: (k, n); rgba: (k, n, 4) uint8."""
    k, n, _ = r.shape
    pts = np.empty((k, n), dtype=_POINT_DTYPE)
    pts["x"], pts["y"], pts["z"] = r[..., 0], r[..., 1], r[..., 2]
    pts["tension"] = node_t
    pts["rgba"] = rgba
    raw = pts.tobytes()
    per = n * POINT_STRIDE
    head_fixed = (_pb.f_str(2, frame_id) + _pb.f_len(3, _IDENTITY_POSE)
                  + _pb.f_fixed32(4, POINT_STRIDE) + _POINT_FIELDS
                  + _pb.key(6, 2) + _pb.varint(per))
    return [_pb.f_len(1, _timestamp(int(t_ns[i]))) + head_fixed + raw[i * per:(i + 1) * per]
            for i in range(k)]


def frame_transform(ns: int, parent: str, child: str, trans, quat) -> bytes:
    return (_pb.f_len(1, _timestamp(ns)) + _pb.f_str(2, parent) + _pb.f_str(3, child)
            + _pb.f_len(4, _vec3(*map(float, trans))) + _pb.f_len(5, _quat(*map(float, quat))))


def heading_quat(h: float) -> tuple[float, float, float, float]:
    """Rotation of the vehicle frame in the inertial frame: about +y by the heading h (rad),
    which takes x to (cos h, 0, -sin h), as lumped/stream.py defines.  (x, y, z, w)."""
    return (0.0, math.sin(0.5 * h), 0.0, math.cos(0.5 * h))


def cable_state(block, i: int) -> bytes:
    """Sample i of a SampleBlock as towline.CableState (bit-exact float64)."""
    p = _pb
    return b"".join((
        p.f_double(1, float(block.t[i])), p.f_varint(2, block.r.shape[1]),
        p.f_packed_doubles(3, block.r[i]), p.f_packed_doubles(4, block.v[i]),
        p.f_packed_doubles(5, block.tension[i]), p.f_packed_doubles(6, block.vehicle_pos[i]),
        p.f_packed_doubles(7, block.vehicle_vel[i]), p.f_double(8, float(block.vehicle_heading[i])),
        p.f_double(9, float(block.body_radius[i])), p.f_double(10, float(block.body_depth[i])),
        p.f_double(11, float(block.top_tension[i])), p.f_double(12, float(block.lag_angle[i])),
        p.f_double(13, float(block.convergence[i])), p.f_varint(14, int(block.leg[i])),
        p.f_double(15, float(block.deployed_length[i])),
        p.f_varint(16, int(block.n_deployed[i])),
    ))


def decode_cable_state(buf: bytes) -> dict[str, np.ndarray | float | int]:
    """Inverse of :func:`cable_state`: arrays as float64, shapes restored from n_nodes."""
    f = _pb.decode_fields(buf)
    n = int(f[2][0])

    def arr(num: int, shape: tuple[int, ...]) -> np.ndarray:
        data = b"".join(f.get(num, [b""]))
        a = np.frombuffer(data, dtype="<f8").astype(np.float64)
        return a.reshape(shape)

    def dbl(num: int) -> float:
        return float(np.frombuffer(f[num][0], dtype="<f8")[0])

    leg = int(f.get(14, [0])[0])
    if leg >= 1 << 63:
        leg -= 1 << 64
    return {
        "t": dbl(1), "r": arr(3, (n, 3)), "v": arr(4, (n, 3)), "tension": arr(5, (n - 1,)),
        "vehicle_pos": arr(6, (3,)), "vehicle_vel": arr(7, (3,)),
        "vehicle_heading": dbl(8), "body_radius": dbl(9), "body_depth": dbl(10),
        "top_tension": dbl(11), "lag_angle": dbl(12), "convergence": dbl(13), "leg": leg,
        # the winch's length history (a log written before it has neither: NaN, all nodes)
        "deployed_length": dbl(15) if 15 in f else math.nan,
        "n_deployed": int(f[16][0]) if 16 in f else n,
    }


# ---------------------------------------------------------------------------- JSON channels


def _num(x: float) -> float | None:
    """JSON has no NaN: NaN (e.g. lag angle on a straight leg) is written as null.  Values of
    the JSON channels keep 9 significant digits (float32's resolution, plenty for plots; the
    exact values are in /towline/state)."""
    x = float(x)
    return float("%.9g" % x) if math.isfinite(x) else None


def _stamp(ns: int) -> dict[str, int]:
    return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}


_NUM = {"type": ["number", "null"]}
SERIES_SCHEMA = {
    "title": "towline.Series",
    "description": "Scalar time series of one sample (SI units; null where undefined).",
    "type": "object",
    "properties": {
        "timestamp": {"type": "object", "description": "simulation time",
                      "properties": {"sec": {"type": "integer"}, "nsec": {"type": "integer"}}},
        "t_s": {**_NUM, "description": "simulation time (s): the log time, exact to the ns"},
        "body_radius_m": {**_NUM, "description": "body's distance from the turn centre (m)"},
        "body_depth_m": {**_NUM, "description": "body's depth below the vehicle (m)"},
        "top_tension_N": {**_NUM, "description": "tension at the vehicle (N)"},
        "lag_angle_rad": {**_NUM, "description": "body's lag behind the vehicle about the turn centre (rad)"},
        "lag_angle_deg": {**_NUM, "description": "the same in degrees"},
        "convergence": {**_NUM, "description": "convergence measure (dimensionless)"},
        "leg": {"type": "integer", "description": "index of the vehicle's leg"},
    },
}
VEHICLE_SCHEMA = {
    "title": "towline.Vehicle",
    "description": "Vehicle position (m, inertial frame, y up), velocity (m/s) and heading (rad).",
    "type": "object",
    "properties": {
        "timestamp": SERIES_SCHEMA["properties"]["timestamp"],
        "x_m": _NUM, "y_m": _NUM, "z_m": _NUM,
        "vx_m_s": _NUM, "vy_m_s": _NUM, "vz_m_s": _NUM,
        "heading_rad": _NUM, "heading_deg": _NUM,
    },
}


def series_json(block, i: int, ns: int) -> bytes:
    lag = float(block.lag_angle[i])
    return json.dumps({
        "timestamp": _stamp(ns), "t_s": ns / 1e9,
        "body_radius_m": _num(block.body_radius[i]), "body_depth_m": _num(block.body_depth[i]),
        "top_tension_N": _num(block.top_tension[i]), "lag_angle_rad": _num(lag),
        "lag_angle_deg": _num(math.degrees(lag)), "convergence": _num(block.convergence[i]),
        "leg": int(block.leg[i]),
    }, separators=(",", ":")).encode()


def vehicle_json(block, i: int, ns: int) -> bytes:
    p, v, h = block.vehicle_pos[i], block.vehicle_vel[i], float(block.vehicle_heading[i])
    return json.dumps({
        "timestamp": _stamp(ns), "x_m": _num(p[0]), "y_m": _num(p[1]), "z_m": _num(p[2]),
        "vx_m_s": _num(v[0]), "vy_m_s": _num(v[1]), "vz_m_s": _num(v[2]),
        "heading_rad": _num(h), "heading_deg": _num(math.degrees(h)),
    }, separators=(",", ":")).encode()


# foxglove.SceneUpdate in JSON (Foxglove reads JSON-encoded Foxglove schemas; Rerun's importer
# has no SceneUpdate support in either encoding).  Schema trimmed to what we write.
_XYZ = {"type": "object", "properties": {k: {"type": "number"} for k in "xyz"}}
_RGBA = {"type": "object", "properties": {k: {"type": "number"} for k in "rgba"}}
_TIME = SERIES_SCHEMA["properties"]["timestamp"]
SCENE_UPDATE_SCHEMA = {
    "title": "foxglove.SceneUpdate",
    "description": "An update to the entities in a 3D scene",
    "type": "object",
    "properties": {
        "deletions": {"type": "array", "items": {"type": "object"}},
        "entities": {"type": "array", "items": {
            "type": "object",
            "properties": {
                "timestamp": _TIME, "frame_id": {"type": "string"}, "id": {"type": "string"},
                "lifetime": _TIME, "frame_locked": {"type": "boolean"},
                "metadata": {"type": "array"}, "arrows": {"type": "array"},
                "cubes": {"type": "array"}, "spheres": {"type": "array"},
                "cylinders": {"type": "array"}, "triangles": {"type": "array"},
                "texts": {"type": "array"}, "models": {"type": "array"},
                "lines": {"type": "array", "items": {
                    "type": "object",
                    "properties": {
                        "type": {"type": "integer", "description": "0 LINE_STRIP"},
                        "pose": {"type": "object", "properties": {
                            "position": _XYZ, "orientation": {
                                "type": "object",
                                "properties": {k: {"type": "number"} for k in "xyzw"}}}},
                        "thickness": {"type": "number"},
                        "scale_invariant": {"type": "boolean"},
                        "points": {"type": "array", "items": _XYZ},
                        "color": _RGBA, "colors": {"type": "array", "items": _RGBA},
                        "indices": {"type": "array", "items": {"type": "integer"}},
                    }}},
            }}},
    },
}


def scene_update_json(ns: int, r: np.ndarray, rgba: np.ndarray, frame_id: str = "world",
                      thickness_px: float = 3.0) -> bytes:
    """The cable (node positions r (n, 3), m) as one coloured LINE_STRIP entity 'cable'.
    Positions keep 7 significant digits (a drawing: 1 mm at 10 km; the exact state is in
    /towline/state)."""
    g = lambda x: float("%.7g" % x)  # noqa: E731
    pts = [{"x": g(a), "y": g(b), "z": g(c)} for a, b, c in r]
    cols = [{"r": round(c[0] / 255, 4), "g": round(c[1] / 255, 4), "b": round(c[2] / 255, 4),
             "a": 1.0} for c in rgba]
    stamp = _stamp(ns)
    ent = {
        "timestamp": stamp, "frame_id": frame_id, "id": "cable",
        "lifetime": {"sec": 0, "nsec": 0}, "frame_locked": False, "metadata": [],
        "arrows": [], "cubes": [], "spheres": [], "cylinders": [], "triangles": [],
        "texts": [], "models": [],
        "lines": [{
            "type": 0,
            "pose": {"position": {"x": 0, "y": 0, "z": 0},
                     "orientation": {"x": 0, "y": 0, "z": 0, "w": 1}},
            "thickness": thickness_px, "scale_invariant": True, "points": pts,
            "color": {"r": 1, "g": 1, "b": 1, "a": 1}, "colors": cols, "indices": [],
        }],
    }
    return json.dumps({"deletions": [], "entities": [ent]}, separators=(",", ":")).encode()


# ---------------------------------------------------------------------------- colours

# A perceptually ordered ramp (dark blue -> teal -> yellow -> red), 0..1 -> RGB.
_STOPS = np.array([0.0, 0.25, 0.5, 0.75, 1.0])
_RAMP = np.array([[48, 18, 59], [40, 150, 220], [80, 230, 120], [250, 190, 40], [190, 20, 10]],
                 dtype=float)


COLOUR_STEPS = 4096  # the tension colour is looked up at tension / scale rounded to 1/4096


def _ramp_rgba(x: np.ndarray) -> np.ndarray:
    out = np.empty(x.shape + (4,), dtype=np.uint8)
    for c in range(3):
        out[..., c] = np.interp(x, _STOPS, _RAMP[:, c]).astype(np.uint8)
    out[..., 3] = 255
    return out


#: (COLOUR_STEPS + 1, 4) uint8: the colour at tension / scale = j / COLOUR_STEPS
RAMP_TABLE = _ramp_rgba(np.linspace(0.0, 1.0, COLOUR_STEPS + 1))


def tension_rgba(tension: np.ndarray, scale_n: float) -> np.ndarray:
    """Colour (uint8 RGBA, shape tension.shape + (4,)) for tensions in N on a fixed 0..scale_n
    ramp; slack (0) is the dark end, at or above scale_n the red end, NaN as slack.  A table
    lookup at tension / scale_n rounded to 1/COLOUR_STEPS (the compiled MCAP encoder does the
    same lookup)."""
    x = np.asarray(tension, dtype=float) / scale_n
    x = np.where(np.isnan(x), 0.0, x)
    y = np.rint(x * COLOUR_STEPS)
    idx = np.clip(np.where(np.isfinite(y), y, np.where(y > 0, COLOUR_STEPS, 0)), 0,
                  COLOUR_STEPS).astype(np.int64)
    return RAMP_TABLE[idx]


def nice_scale(x: float) -> float:
    """Round a positive tension up to 1, 2 or 5 times a power of ten (N)."""
    if not math.isfinite(x) or x <= 0:
        return 1.0
    p = 10.0 ** math.floor(math.log10(x))
    for m in (1.0, 2.0, 5.0, 10.0):
        if m * p >= x:
            return m * p
    return 10.0 * p


def heading_quats(h: np.ndarray) -> np.ndarray:
    """:func:`heading_quat` for an array of headings (rad): (k, 4) (x, y, z, w)."""
    h = np.asarray(h, float)
    q = np.zeros((len(h), 4))
    q[:, 1] = np.sin(0.5 * h)
    q[:, 3] = np.cos(0.5 * h)
    return q


#: the JSON text of each colour component c / 255 (0..255) in a SceneUpdate, 4 decimals
COLOUR_COMPONENT_TEXT = [repr(round(c / 255, 4)) for c in range(256)]
