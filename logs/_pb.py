"""A minimal Protocol Buffers wire-format encoder/decoder and descriptor builder.

Why hand-rolled: Rerun's MCAP importer (0.41) turns Foxglove messages into Rerun archetypes only
when they are protobuf-encoded (its docs list "Foxglove schemas (Protobuf)"), and the protobuf
package is not a dependency of towline.  The wire format we need is small: varints, fixed
64/32-bit numbers, length-delimited fields (strings, bytes, sub-messages, packed repeated doubles).
An MCAP protobuf schema is a serialized ``google.protobuf.FileDescriptorSet``; we build one from a
compact table of message definitions (field numbers copied from the Foxglove .proto files).
"""

from __future__ import annotations

import struct
from dataclasses import dataclass, field

import numpy as np

# ---------------------------------------------------------------------------- wire encoding

_WT_VARINT, _WT_I64, _WT_LEN, _WT_I32 = 0, 1, 2, 5


def varint(n: int) -> bytes:
    """Unsigned LEB128 (negative int64 as two's complement, as protobuf does)."""
    if n < 0:
        n += 1 << 64
    out = bytearray()
    while True:
        b = n & 0x7F
        n >>= 7
        if n:
            out.append(b | 0x80)
        else:
            out.append(b)
            return bytes(out)


def key(num: int, wt: int) -> bytes:
    return varint((num << 3) | wt)


def f_varint(num: int, value: int) -> bytes:
    return key(num, _WT_VARINT) + varint(int(value))


def f_double(num: int, value: float) -> bytes:
    return key(num, _WT_I64) + struct.pack("<d", value)


def f_fixed32(num: int, value: int) -> bytes:
    return key(num, _WT_I32) + struct.pack("<I", value)


def f_len(num: int, data: bytes) -> bytes:
    return key(num, _WT_LEN) + varint(len(data)) + data


def f_str(num: int, s: str) -> bytes:
    return f_len(num, s.encode())


def f_packed_doubles(num: int, arr: np.ndarray) -> bytes:
    """``repeated double`` (packed, the proto3 default): raw little-endian float64, bit-exact."""
    return f_len(num, np.ascontiguousarray(arr, dtype="<f8").tobytes())


# ---------------------------------------------------------------------------- wire decoding


def _read_varint(buf: bytes, i: int) -> tuple[int, int]:
    shift = 0
    result = 0
    while True:
        if i >= len(buf):
            raise ValueError("truncated varint")
        b = buf[i]
        i += 1
        result |= (b & 0x7F) << shift
        if not b & 0x80:
            return result, i
        shift += 7
        if shift > 70:
            raise ValueError("varint too long")


def decode_fields(buf: bytes) -> dict[int, list]:
    """Split one message into {field number: [raw values]}: ints for varint, bytes otherwise
    (8 bytes for I64, 4 for I32, the payload for LEN)."""
    out: dict[int, list] = {}
    i, n = 0, len(buf)
    while i < n:
        k, i = _read_varint(buf, i)
        num, wt = k >> 3, k & 7
        if wt == _WT_VARINT:
            v, i = _read_varint(buf, i)
        elif wt == _WT_I64:
            v, i = buf[i : i + 8], i + 8
        elif wt == _WT_I32:
            v, i = buf[i : i + 4], i + 4
        elif wt == _WT_LEN:
            ln, i = _read_varint(buf, i)
            v, i = buf[i : i + ln], i + ln
        else:
            raise ValueError(f"unsupported wire type {wt}")
        if i > n:
            raise ValueError("truncated field")
        out.setdefault(num, []).append(v)
    return out


# ---------------------------------------------------------------------------- descriptors

# FieldDescriptorProto.Type
DOUBLE, FLOAT, INT64, UINT64, INT32, FIXED64, FIXED32, BOOL, STRING = 1, 2, 3, 4, 5, 6, 7, 8, 9
MESSAGE, BYTES, UINT32, ENUM = 11, 12, 13, 14
OPTIONAL, REPEATED = 1, 3


@dataclass
class Field:
    name: str
    number: int
    type: int
    type_name: str = ""  # fully qualified, e.g. ".foxglove.Vector3"
    repeated: bool = False


@dataclass
class Message:
    file: str  # e.g. "foxglove/PointCloud.proto"
    package: str
    name: str
    fields: list[Field]
    enums: dict[str, list[tuple[str, int]]] = field(default_factory=dict)  # nested enums
    deps: list[str] = field(default_factory=list)  # other message full names it uses


def _json_name(name: str) -> str:
    parts = name.split("_")
    return parts[0] + "".join(p[:1].upper() + p[1:] for p in parts[1:])


def _field_proto(f: Field) -> bytes:
    b = f_str(1, f.name) + f_varint(3, f.number)
    b += f_varint(4, REPEATED if f.repeated else OPTIONAL) + f_varint(5, f.type)
    if f.type_name:
        b += f_str(6, f.type_name)
    return b + f_str(10, _json_name(f.name))


def _message_proto(m: Message) -> bytes:
    b = f_str(1, m.name)
    for f in m.fields:
        b += f_len(2, _field_proto(f))
    for ename, values in m.enums.items():
        e = f_str(1, ename)
        for vname, vnum in values:
            e += f_len(2, f_str(1, vname) + f_varint(2, vnum))
        b += f_len(4, e)
    return b


def file_descriptor_set(registry: dict[str, Message], root: str) -> bytes:
    """Serialized FileDescriptorSet holding ``root`` (full name, e.g. 'foxglove.PointCloud') and
    everything it needs, one file per message, dependencies before dependants."""
    order: list[str] = []

    def visit(name: str) -> None:
        if name in order:
            return
        for d in registry[name].deps:
            visit(d)
        order.append(name)

    visit(root)
    files = b""
    for name in order:
        m = registry[name]
        fd = f_str(1, m.file) + f_str(2, m.package)
        for d in m.deps:
            fd += f_str(3, registry[d].file)
        fd += f_len(4, _message_proto(m)) + f_str(12, "proto3")
        files += f_len(1, fd)
    return files
