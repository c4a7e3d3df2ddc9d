"""Compiled encoder of MCAP Message records: a whole SampleBlock's messages in one numba call.

Why: at dense output (a sample every RK4 step, ~9 us of simulation at 41 nodes) Python-level
encoding (slices, joins, string formatting: ~30 us a sample) cost several times the simulation.
:func:`encode_samples` writes the messages of every sample of a block (full state, two JSON
series, point cloud where the display decimation keeps it, two transforms) straight into one byte buffer, MCAP record headers
included, reading the block's arrays directly, and returns the message index (channel, offset,
log time) as arrays.  It holds no Python objects, so it runs with the GIL released (``nogil``):
on a sink's writer thread it overlaps the simulator, whose numba blocks release the GIL too.

The bytes are those of the per-sample encoders in :mod:`logs.schemas` (tests check protobuf
messages byte for byte).  JSON numbers are written like C's ``%.9g`` (9 significant digits;
non-finite values as ``null``): the digits come from one correctly scaled, rounded float, so a
value may differ from printf's in the 9th digit at an exact decimal tie; the exact values are
in the protobuf full-state channel.  Times are integer ns (MCAP log time = simulation time).
"""

from __future__ import annotations

import numpy as np
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

from towline.jit import njit

RECORD_HEAD = 31  # opcode 1, length 8, channel 2, sequence 4, log time 8, publish time 8
SCRATCH = 64  # slack at the end of an output buffer (the number formatter's scratch digits)
P10 = 10.0 ** np.arange(0, 309)  # the number formatter's powers of ten


@intrinsic
def _memcpy(typingctx, dst, dst_off, src, src_off, nbytes):
    """Copy nbytes from byte src_off of the C-contiguous uint8 array src to byte dst_off of
    dst (LLVM's memcpy: numba's slice assignment checks for overlap and is ~4x slower on the
    kilobyte rows here).  The ranges must not overlap; the caller keeps them in bounds."""
    sig = types.void(dst, types.intp, src, types.intp, types.intp)

    def codegen(context, builder, signature, args):
        d, do, sr, so, nb = args
        da = context.make_array(signature.args[0])(context, builder, d)
        sa = context.make_array(signature.args[2])(context, builder, sr)
        cgutils.raw_memcpy(builder, builder.gep(da.data, [do]), builder.gep(sa.data, [so]),
                           nb, 1)

    return sig, codegen


@njit
def _put_u64(out, p, x):
    for j in range(8):
        out[p + j] = (x >> (8 * j)) & 0xFF


@njit
def _put_varint(out, p, x):
    u = np.uint64(x)
    while u >= 0x80:
        out[p] = np.uint8((u & np.uint64(0x7F)) | np.uint64(0x80))
        u = u >> np.uint64(7)
        p += 1
    out[p] = np.uint8(u)
    return p + 1


@njit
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


@njit
def _head(out, p, ch, lt):
    """An MCAP Message record header at p (its length is filled in by _end); returns p after."""
    out[p] = 5
    out[p + 9] = ch & 0xFF
    out[p + 10] = (ch >> 8) & 0xFF
    for q in range(11, 15):
        out[p + q] = 0
    _put_u64(out, p + 15, lt)
    _put_u64(out, p + 23, lt)
    return p + RECORD_HEAD


@njit
def _end(out, start, p):
    _put_u64(out, start + 1, p - start - 9)  # record length after opcode + length


@njit
def _lit(out, p, lits, lit_off, j):
    a = lit_off[j, 0]
    b = lit_off[j, 1]
    if b <= 16:  # a short loop costs less than a call
        for q in range(b):
            out[p + q] = lits[a + q]
    else:
        _memcpy(out, p, lits, a, b)
    return p + b


@njit
def _raw(out, p, src, i, a, c):
    """Bytes [a, a+c) of row i of the C-contiguous uint8 matrix src."""
    if c <= 16:
        for q in range(c):
            out[p + q] = src[i, a + q]
    else:
        _memcpy(out, p, src, i * src.shape[1] + a, c)
    return p + c


@njit
def _ts(out, p, sec, nsec):
    """Protobuf field 1, google.protobuf.Timestamp {1: sec, 2: nsec} (both always written)."""
    out[p] = 0x0A
    out[p + 1] = 2 + _varint_len(sec) + _varint_len(nsec)
    out[p + 2] = 0x08
    p = _put_varint(out, p + 3, sec)
    out[p] = 0x10
    return _put_varint(out, p + 1, nsec)


@njit
def _node_tension(ten, i, a, n):
    """Node a's tension (N) of sample i: the end nodes take their segment's, inner nodes the
    mean of their two segments (schemas.node_tension)."""
    if a == 0:
        return ten[i, 0]
    if a == n - 1:
        return ten[i, n - 2]
    return 0.5 * (ten[i, a] + ten[i, a - 1])


@njit
def _colour_index(tn, scale, steps):
    """Row of the colour table for tension tn (schemas.tension_rgba)."""
    x = tn / scale
    if x != x:
        x = 0.0
    y = np.rint(x * steps)
    return 0 if y <= 0.0 else (steps if y >= steps else int(y))


@njit
def _json_stamp(out, p, lits, lit_off, j, sec, nsec):
    """Pieces j, j+1, j+2 around the "timestamp" object's sec and nsec."""
    p = _lit(out, p, lits, lit_off, j)
    p = _put_int(out, p, sec)
    p = _lit(out, p, lits, lit_off, j + 1)
    p = _put_int(out, p, nsec)
    return _lit(out, p, lits, lit_off, j + 2)


@njit
def _json_numbers(out, p, lits, lit_off, j, js, i, col, count, p10):
    """count members: piece j + m (the key), then js[i, col + m] like %.9g."""
    for m in range(count):
        p = _lit(out, p, lits, lit_off, j + m)
        p = _put_g(out, p, js[i, col + m], 9, p10)
    return p


# the literal pieces encode_samples needs, in this order (see logs.mcap_sink.sample_literals)
L_STATE_N, L_STATE_V, L_STATE_T, L_STATE_VP, L_STATE_VV = range(5)
L_SER = 5  # 10 pieces: '{"timestamp":{"sec":', ',"nsec":', '},"t_s":', 6 x ',"key":', ',"leg":'
L_VEH = 15  # 11 pieces: '{"timestamp":{"sec":', ',"nsec":', '}', 8 x ',"key":'
L_PC_HEAD = 26
L_TF_V, L_TF_B = 27, 28
N_LITERALS = 29
# columns of the scalar matrix sc (float64, raw-copied): see logs.mcap_sink
SC_T, SC_H, SC_BR, SC_DEPTH, SC_TOP, SC_LAG, SC_CONV, SC_QV, SC_QB, SC_DL = (0, 1, 2, 3, 4, 5, 6,
                                                                         7, 11, 15)
N_SC = 16
N_JSON = 14  # JSON values per sample: 6 of the series, 8 of the vehicle


@njit(nogil=True)
def encode_samples(out, msg_ch, msg_off, msg_lt, chans, lits, lit_off, ns, leg, r, r_u8, v_u8,
                   ten, ten_u8, sc_u8, vp_u8, vv_u8, js, ramp, scale, p10, cloud, nd):
    """The MCAP Message records of every sample i of a block, into out from 0: the full state
    (towline.CableState), the series and vehicle JSON, the cable's foxglove.PointCloud (only
    where cloud[i] != 0: the display channel is decimated, logs._decimate), and the world ->
    vehicle and world -> body foxglove.FrameTransforms (channels chans[0..4], the transforms
    both on chans[4]); bytes as schemas.cable_state, series_json, vehicle_json, point_clouds
    and frame_transform give.  Log time = publish time = ns[i].

    r (k, n, 3) m and ten (k, n-1) N: node positions and segment tensions; *_u8: the same
    float64 rows as bytes (r_u8 (k, 24n), v_u8 (k, 24n), ten_u8 (k, 8(n-1)), vp_u8 and vv_u8
    (k, 24), sc_u8 (k, 8 N_SC)); js (k, N_JSON) the JSON values; ramp (m+1, 4) uint8: the
    tension colour at tension / scale = j / m (schemas.tension_rgba); nd (k,) the nodes in
    the water (CableState n_deployed; its deployed_length is sc's SC_DL column).  The messages' channels,
    record offsets and log times go to msg_ch, msg_off, msg_lt in file order (5 per sample, 6
    with its point cloud: 5 k + sum(cloud != 0) in all).  Returns the bytes written."""
    k = ns.shape[0]
    n = r.shape[1]
    steps = ramp.shape[0] - 1
    pf = np.empty(5 * n, dtype=np.float32)  # one sample's points (see foxglove.PointCloud)
    pfu = pf.view(np.uint8)
    p = 0
    m0 = 0  # index of sample i's first message
    for i in range(k):
        lt = ns[i]
        sec = lt // 1_000_000_000
        nsec = lt % 1_000_000_000
        with_cloud = cloud[i] != 0
        nm = 6 if with_cloud else 5
        for j in range(nm):
            msg_lt[m0 + j] = lt
            msg_ch[m0 + j] = chans[min(j if with_cloud or j < 3 else j + 1, 4)]
        # towline.CableState
        msg_off[m0] = p
        start = p
        p = _head(out, p, chans[0], lt)
        out[p] = 0x09
        p = _raw(out, p + 1, sc_u8, i, 8 * SC_T, 8)
        p = _lit(out, p, lits, lit_off, L_STATE_N)  # n; r's key and length
        p = _raw(out, p, r_u8, i, 0, 24 * n)
        p = _lit(out, p, lits, lit_off, L_STATE_V)
        p = _raw(out, p, v_u8, i, 0, 24 * n)
        p = _lit(out, p, lits, lit_off, L_STATE_T)
        p = _raw(out, p, ten_u8, i, 0, 8 * (n - 1))
        p = _lit(out, p, lits, lit_off, L_STATE_VP)
        p = _raw(out, p, vp_u8, i, 0, 24)
        p = _lit(out, p, lits, lit_off, L_STATE_VV)
        p = _raw(out, p, vv_u8, i, 0, 24)
        for key, col in ((0x41, SC_H), (0x49, SC_BR), (0x51, SC_DEPTH), (0x59, SC_TOP),
                         (0x61, SC_LAG), (0x69, SC_CONV)):
            out[p] = key
            p = _raw(out, p + 1, sc_u8, i, 8 * col, 8)
        out[p] = 0x70
        p = _put_varint(out, p + 1, leg[i])
        out[p] = 0x79  # deployed_length (15, double)
        p = _raw(out, p + 1, sc_u8, i, 8 * SC_DL, 8)
        out[p] = 0x80  # n_deployed (16, varint): a two-byte key
        out[p + 1] = 0x01
        p = _put_varint(out, p + 2, nd[i])
        _end(out, start, p)
        # towline.Series (JSON)
        msg_off[m0 + 1] = p
        start = p
        p = _head(out, p, chans[1], lt)
        p = _json_stamp(out, p, lits, lit_off, L_SER, sec, nsec)
        p = _put_secs(out, p, lt)
        p = _json_numbers(out, p, lits, lit_off, L_SER + 3, js, i, 0, 6, p10)
        p = _lit(out, p, lits, lit_off, L_SER + 9)
        p = _put_int(out, p, leg[i])
        out[p] = 125  # '}'
        p += 1
        _end(out, start, p)
        # towline.Vehicle (JSON)
        msg_off[m0 + 2] = p
        start = p
        p = _head(out, p, chans[2], lt)
        p = _json_stamp(out, p, lits, lit_off, L_VEH, sec, nsec)
        p = _json_numbers(out, p, lits, lit_off, L_VEH + 3, js, i, 6, 8, p10)
        out[p] = 125
        p += 1
        _end(out, start, p)
        # foxglove.PointCloud: per node x, y, z, tension (float32), RGBA
        if with_cloud:
            msg_off[m0 + 3] = p
            start = p
            p = _head(out, p, chans[3], lt)
            p = _ts(out, p, sec, nsec)
            p = _lit(out, p, lits, lit_off, L_PC_HEAD)
            for a in range(n):  # the points in pf (float32 x, y, z, tension + 4 colour bytes)
                pf[5 * a] = r[i, a, 0]
                pf[5 * a + 1] = r[i, a, 1]
                pf[5 * a + 2] = r[i, a, 2]
                tn = _node_tension(ten, i, a, n)
                pf[5 * a + 3] = tn
                ci = _colour_index(tn, scale, steps)
                for q in range(4):
                    pfu[20 * a + 16 + q] = ramp[ci, q]
            _memcpy(out, p, pfu, 0, 20 * n)
            p += 20 * n
            _end(out, start, p)
        # foxglove.FrameTransform world -> vehicle, world -> body
        for j in range(2):
            msg_off[m0 + nm - 2 + j] = p
            start = p
            p = _head(out, p, chans[4], lt)
            p = _ts(out, p, sec, nsec)
            p = _lit(out, p, lits, lit_off, L_TF_V + j)  # frames, translation's key, length
            for c in range(3):
                out[p] = 0x09 + 8 * c
                if j == 0:
                    p = _raw(out, p + 1, vp_u8, i, 8 * c, 8)
                else:
                    p = _raw(out, p + 1, r_u8, i, 8 * c, 8)  # node 0: the body
            out[p] = 0x2A
            out[p + 1] = 0x24
            p += 2
            q0 = SC_QV if j == 0 else SC_QB
            for c in range(4):
                out[p] = 0x09 + 8 * c
                p = _raw(out, p + 1, sc_u8, i, 8 * (q0 + c), 8)
            _end(out, start, p)
        m0 += nm
    return p


# the literal pieces encode_scene needs (see logs.mcap_sink.scene_literals)
LS_HEAD, LS_NSEC, LS_POINTS, LS_COLOURS, LS_TAIL = range(5)
LS_X, LS_Y, LS_Z, LS_PEND = 5, 6, 7, 8
LS_R, LS_G, LS_B, LS_CEND = 9, 10, 11, 12
N_SCENE_LITERALS = 13


@njit(nogil=True)
def encode_scene(out, lits, lit_off, cs, cs_off, sec, nsec, r, ten, i, ramp, scale, p10):
    """foxglove.SceneUpdate (JSON) of sample i's cable into out from 0 (schemas.
    scene_update_json: positions like %.7g, per-vertex colours from the tension colour table
    as the component texts cs[cs_off[c, 0]:...] of round(c / 255, 4)).  Returns the length."""
    n = r.shape[1]
    steps = ramp.shape[0] - 1
    p = _lit(out, 0, lits, lit_off, LS_HEAD)
    p = _put_int(out, p, sec)
    p = _lit(out, p, lits, lit_off, LS_NSEC)
    p = _put_int(out, p, nsec)
    p = _lit(out, p, lits, lit_off, LS_POINTS)
    for a in range(n):
        if a:
            out[p] = 44  # ','
            p += 1
        for c in range(3):
            p = _lit(out, p, lits, lit_off, LS_X + c)
            p = _put_g(out, p, r[i, a, c], 7, p10)
        p = _lit(out, p, lits, lit_off, LS_PEND)
    p = _lit(out, p, lits, lit_off, LS_COLOURS)
    for a in range(n):
        if a:
            out[p] = 44
            p += 1
        ci = _colour_index(_node_tension(ten, i, a, n), scale, steps)
        for c in range(3):
            p = _lit(out, p, lits, lit_off, LS_R + c)
            v = np.int64(ramp[ci, c])  # an int64 index: _lit's one specialization
            p = _lit(out, p, cs, cs_off, v)
        p = _lit(out, p, lits, lit_off, LS_CEND)
    return _lit(out, p, lits, lit_off, LS_TAIL)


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


def g_texts(values, prec: int = 9) -> list[str]:
    """The formatter alone: each value as the JSON number (or null) :func:`encode_block`
    writes."""
    v = np.ascontiguousarray(values, dtype=np.float64).reshape(-1)
    out = np.empty(24 * v.shape[0] + SCRATCH, dtype=np.uint8)
    ends = format_g(v, prec, P10, out)
    raw = out.tobytes()
    starts = np.concatenate([[0], ends[:-1]])
    return [raw[a:b].decode() for a, b in zip(starts.tolist(), ends.tolist())]
