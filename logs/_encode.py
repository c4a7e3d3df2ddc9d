"""Compiled encoder of MCAP Message records: a whole SampleBlock's messages in one numba call.

Why: at dense output (a sample every RK4 step, ~9 us of simulation at 41 nodes) Python-level
encoding (slices, joins, string formatting: ~30 us a sample) cost several times the simulation.
Here each message kind is a *template*: a short program of parts (literal bytes, raw bytes copied
from a per-sample byte row, a protobuf varint or timestamp, a JSON number or integer).  The
kernel runs every template for every sample straight into one byte buffer, MCAP record header
included, and returns the message index (channel, offset, log time) as arrays.  It holds no
Python objects, so it runs with the GIL released (``nogil``): on a sink's writer thread it
overlaps the simulator, whose numba blocks release the GIL too.

The bytes are those of the per-sample encoders in :mod:`logs.schemas` (tests check protobuf
messages byte for byte).  JSON numbers are written like C's ``%.9g`` (9 significant digits;
non-finite values as ``null``): the digits come from one correctly scaled, rounded float, so a
value may differ from printf's in the 9th digit at an exact decimal tie; the exact values are
in the protobuf full-state channel.  Times are integer ns (MCAP log time = simulation time).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from towline.jit import njit

# part opcodes: (op, a, b, c)
OP_LIT = 0     # literal bytes lits[a:a+b]
OP_RAW = 1     # srcs[a][i, b:b+c]: raw bytes of the sample's row (a = 0 or 1)
OP_VARINT = 2  # protobuf varint of ints[i, a] (two's complement for negatives)
OP_TS = 3      # protobuf field 1 google.protobuf.Timestamp {1: ints[i, a], 2: ints[i, b]}
OP_G9 = 4      # JSON number of floats[i, a] like %.9g, or null if not finite
OP_INT = 5     # decimal integer ints[i, a]
OP_SECS = 6    # decimal seconds of the ns count ints[i, a] (>= 0): "12.5", exact

_MAX_BYTES = {OP_VARINT: 10, OP_TS: 2 + 1 + 10 + 1 + 10, OP_G9: 24, OP_INT: 20, OP_SECS: 32}
RECORD_HEAD = 31  # opcode 1, length 8, channel 2, sequence 4, log time 8, publish time 8
SCRATCH = 64  # slack at the end of an output buffer (the number formatter's scratch digits)
_P10 = 10.0 ** np.arange(0, 309)


@njit(inline="always")
def _put_u64(out, p, x):
    for j in range(8):
        out[p + j] = (x >> (8 * j)) & 0xFF


@njit(inline="always")
def _put_varint(out, p, x):
    u = np.uint64(x)
    while u >= 0x80:
        out[p] = np.uint8((u & np.uint64(0x7F)) | np.uint64(0x80))
        u = u >> np.uint64(7)
        p += 1
    out[p] = np.uint8(u)
    return p + 1


@njit(inline="always")
def _varint_len(x):
    u = np.uint64(x)
    n = 1
    while u >= 0x80:
        u = u >> np.uint64(7)
        n += 1
    return n


@njit
def _put_uint(out, p, u):
    """Decimal digits of u >= 0."""
    n = 1
    x = u // 10
    while x > 0:
        n += 1
        x //= 10
    q = p + n
    while True:
        q -= 1
        out[q] = 48 + u % 10
        u //= 10
        if q == p:
            break
    return p + n


@njit
def _put_int(out, p, x):
    if x < 0:
        out[p] = 45  # '-'
        p += 1
        if x == -9223372036854775808:  # pragma: no cover - no such leg or time
            x += 1
        x = -x
    return _put_uint(out, p, x)


@njit
def _put_g(out, p, x, prec, p10):
    """x like C's printf("%.{prec}g") (prec <= 17), 'null' if not finite (JSON)."""
    if not np.isfinite(x):
        out[p] = 110
        out[p + 1] = 117
        out[p + 2] = 108
        out[p + 3] = 108
        return p + 4
    if x == 0.0:
        if np.signbit(x):
            out[p] = 45
            p += 1
        out[p] = 48
        return p + 1
    if x < 0.0:
        out[p] = 45
        p += 1
        x = -x
    e = int(np.floor(np.log10(x)))
    m = 0
    for _ in range(3):  # log10 may be one off near powers of ten: correct and rescale
        s = prec - 1 - e
        if s >= 0:
            y = x * p10[s] if s <= 308 else (x * p10[s - 300]) * p10[300]
        else:
            y = x / p10[-s] if -s <= 308 else (x / p10[-s - 300]) / p10[300]
        m = int(np.rint(y))
        if m >= int(p10[prec]):
            e += 1
        elif m < int(p10[prec - 1]):
            e -= 1
        else:
            break
    if m >= int(p10[prec]):  # rounded up to the next power of ten
        m = int(p10[prec - 1])
    # digits, most significant first, in scratch space past the number's own (at most 24
    # bytes; the buffer has SCRATCH bytes of slack); nd = digits after stripping trailing zeros
    dig = out[p + 24:p + 24 + prec]
    for j in range(prec - 1, -1, -1):
        dig[j] = 48 + m % 10
        m //= 10
    nd = prec
    while nd > 1 and dig[nd - 1] == 48:
        nd -= 1
    if -4 <= e < prec:  # fixed notation
        if e >= 0:
            for j in range(e + 1):
                out[p] = dig[j] if j < nd else 48
                p += 1
            if nd > e + 1:
                out[p] = 46
                p += 1
                for j in range(e + 1, nd):
                    out[p] = dig[j]
                    p += 1
        else:
            out[p] = 48
            out[p + 1] = 46
            p += 2
            for _ in range(-e - 1):
                out[p] = 48
                p += 1
            for j in range(nd):
                out[p] = dig[j]
                p += 1
        return p
    out[p] = dig[0]
    p += 1
    if nd > 1:
        out[p] = 46
        p += 1
        for j in range(1, nd):
            out[p] = dig[j]
            p += 1
    out[p] = 101  # 'e'
    out[p + 1] = 45 if e < 0 else 43
    p += 2
    ae = -e if e < 0 else e
    if ae < 10:
        out[p] = 48
        p += 1
    return _put_uint(out, p, ae)


@njit
def _put_secs(out, p, ns):
    p = _put_uint(out, p, ns // 1_000_000_000)
    frac = ns % 1_000_000_000
    if frac:
        out[p] = 46
        p += 1
        nd = 9
        while frac % 10 == 0:
            frac //= 10
            nd -= 1
        q = p + nd
        for _ in range(nd):
            q -= 1
            out[q] = 48 + frac % 10
            frac //= 10
        p += nd
    return p


@njit(nogil=True)
def encode_block(ops, tpl_start, tpl_chan, lits, src0, w0, src1, w1, ints, floats, ns_col, p10,
                 out, msg_ch, msg_off, msg_lt):
    """Every template (ops[tpl_start[j]:tpl_start[j+1]], channel tpl_chan[j]) for every sample
    i (rows i of the byte sources src0, src1 (flat, rows of w0, w1 bytes), of ints and floats)
    as MCAP Message records (opcode 5; sequence 0; log time = publish time = ints[i, ns_col]
    ns) into out from 0.  Message m's channel, record offset and log time go to msg_ch[m],
    msg_off[m], msg_lt[m] (m = i * n_templates + j).  Returns the bytes written."""
    k = ints.shape[0]
    nt = tpl_chan.shape[0]
    p = 0
    for i in range(k):
        lt = ints[i, ns_col]
        for j in range(nt):
            m = i * nt + j
            msg_ch[m] = tpl_chan[j]
            msg_off[m] = p
            msg_lt[m] = lt
            start = p
            out[p] = 5
            ch = tpl_chan[j]
            out[p + 9] = ch & 0xFF
            out[p + 10] = (ch >> 8) & 0xFF
            for q in range(11, 15):
                out[p + q] = 0
            _put_u64(out, p + 15, lt)
            _put_u64(out, p + 23, lt)
            p += RECORD_HEAD
            for o in range(tpl_start[j], tpl_start[j + 1]):
                op = ops[o, 0]
                a = ops[o, 1]
                b = ops[o, 2]
                if op == OP_LIT:
                    if b <= 16:  # a short loop costs less than a slice
                        for q in range(b):
                            out[p + q] = lits[a + q]
                    else:
                        out[p:p + b] = lits[a:a + b]
                    p += b
                elif op == OP_RAW:
                    c = ops[o, 3]
                    if a == 0:
                        s0 = i * w0 + b
                        if c <= 16:
                            for q in range(c):
                                out[p + q] = src0[s0 + q]
                        else:
                            out[p:p + c] = src0[s0:s0 + c]
                    else:
                        s1 = i * w1 + b
                        out[p:p + c] = src1[s1:s1 + c]
                    p += c
                elif op == OP_VARINT:
                    p = _put_varint(out, p, ints[i, a])
                elif op == OP_TS:
                    sec = ints[i, a]
                    nsec = ints[i, b]
                    out[p] = 0x0A
                    out[p + 1] = 2 + _varint_len(sec) + _varint_len(nsec)
                    out[p + 2] = 0x08
                    p = _put_varint(out, p + 3, sec)
                    out[p] = 0x10
                    p = _put_varint(out, p + 1, nsec)
                elif op == OP_G9:
                    p = _put_g(out, p, floats[i, a], 9, p10)
                elif op == OP_INT:
                    p = _put_int(out, p, ints[i, a])
                else:  # OP_SECS
                    p = _put_secs(out, p, ints[i, a])
            _put_u64(out, start + 1, p - start - 9)  # record length after opcode + length
    return p


@njit(nogil=True)
def format_g(values, prec, p10, out):
    """The %.{prec}g texts of values, one after another in out; returns the end offsets (for
    tests and for anyone who wants the formatter alone)."""
    ends = np.empty(values.shape[0], dtype=np.int64)
    p = 0
    for i in range(values.shape[0]):
        p = _put_g(out, p, values[i], prec, p10)
        ends[i] = p
    return ends


# ---------------------------------------------------------------------------- templates


class Templates:
    """Message templates built in Python: add parts with the methods, then :meth:`freeze`."""

    def __init__(self):
        self._ops: list[tuple[int, int, int, int]] = []
        self._starts: list[int] = [0]
        self._chans: list[int] = []
        self._lits = bytearray()
        self._max: list[int] = []
        self._cur_max = 0

    # parts of the template in progress
    def lit(self, b: bytes | str) -> Templates:
        b = b.encode() if isinstance(b, str) else bytes(b)
        if b:
            if self._ops and self._ops[-1][0] == OP_LIT and len(self._ops) > self._starts[-1] \
                    and self._ops[-1][1] + self._ops[-1][2] == len(self._lits):
                op, a, n, c = self._ops[-1]  # merge with the previous literal
                self._ops[-1] = (op, a, n + len(b), c)
            else:
                self._ops.append((OP_LIT, len(self._lits), len(b), 0))
            self._lits += b
            self._cur_max += len(b)
        return self

    def raw(self, src: int, offset: int, nbytes: int) -> Templates:
        self._ops.append((OP_RAW, int(src), int(offset), int(nbytes)))
        self._cur_max += int(nbytes)
        return self

    def _val(self, op: int, a: int, b: int = 0) -> Templates:
        self._ops.append((op, int(a), int(b), 0))
        self._cur_max += _MAX_BYTES[op]
        return self

    def varint(self, col: int) -> Templates:
        return self._val(OP_VARINT, col)

    def timestamp(self, sec_col: int, nsec_col: int) -> Templates:
        return self._val(OP_TS, sec_col, nsec_col)

    def g9(self, col: int) -> Templates:
        return self._val(OP_G9, col)

    def integer(self, col: int) -> Templates:
        return self._val(OP_INT, col)

    def secs(self, ns_col: int) -> Templates:
        return self._val(OP_SECS, ns_col)

    def end(self, channel: int) -> Templates:
        """Close the template in progress: its messages go to ``channel``."""
        self._starts.append(len(self._ops))
        self._chans.append(int(channel))
        self._max.append(self._cur_max)
        self._cur_max = 0
        return self

    def freeze(self) -> FrozenTemplates:
        return FrozenTemplates(
            ops=np.array(self._ops, dtype=np.int64).reshape(-1, 4),
            starts=np.array(self._starts, dtype=np.int64),
            chans=np.array(self._chans, dtype=np.int64),
            lits=np.frombuffer(bytes(self._lits) or b"\0", dtype=np.uint8).copy(),
            max_sample_bytes=sum(self._max) + RECORD_HEAD * len(self._chans))


@dataclass(frozen=True)
class FrozenTemplates:
    ops: np.ndarray
    starts: np.ndarray
    chans: np.ndarray
    lits: np.ndarray
    max_sample_bytes: int  # an upper bound of one sample's records

    @property
    def n(self) -> int:
        return int(self.chans.shape[0])

    def encode(self, srcs: tuple[np.ndarray, ...], ints: np.ndarray, floats: np.ndarray,
               ns_col: int, out: np.ndarray | None = None):
        """(bytes buffer (uint8 view of the records), channel, offset, log time per message)
        for k samples: srcs are (k, w) uint8 C-contiguous rows, ints (k, mi) int64, floats
        (k, mf) float64."""
        k = ints.shape[0]
        need = k * self.max_sample_bytes + SCRATCH
        if out is None or out.shape[0] < need:
            out = np.empty(need, dtype=np.uint8)
        m = k * self.n
        ch = np.empty(m, dtype=np.int64)
        off = np.empty(m, dtype=np.int64)
        lt = np.empty(m, dtype=np.int64)
        if len(srcs) not in (1, 2):
            raise ValueError("encode: one or two byte sources")
        s0 = np.ascontiguousarray(srcs[0], dtype=np.uint8)
        s1 = np.ascontiguousarray(srcs[-1], dtype=np.uint8)
        nb = encode_block(self.ops, self.starts, self.chans, self.lits, s0.reshape(-1),
                          s0.shape[1], s1.reshape(-1), s1.shape[1],
                          np.ascontiguousarray(ints, dtype=np.int64),
                          np.ascontiguousarray(floats, dtype=np.float64), ns_col, _P10, out,
                          ch, off, lt)
        return out[:nb], ch, off, lt


def g_texts(values, prec: int = 9) -> list[str]:
    """The formatter alone: each value as the JSON number (or null) :func:`encode_block`
    writes."""
    v = np.ascontiguousarray(values, dtype=np.float64).reshape(-1)
    out = np.empty(24 * v.shape[0] + SCRATCH, dtype=np.uint8)
    ends = format_g(v, prec, _P10, out)
    raw = out.tobytes()
    starts = np.concatenate([[0], ends[:-1]])
    return [raw[a:b].decode() for a, b in zip(starts.tolist(), ends.tolist())]
