"""The vehicle's prescribed path: a sequence of legs (straight, arc to port or starboard, turn
entry and exit with an optional finite rate of turn, speed changes), evaluated in numba.

Kinematics (SI: m, s, rad).  The vehicle moves at speed ``U(t)`` with signed path curvature
``kappa(t)`` (1/m, > 0 = turning to PORT, the paper's Omega > 0).  Its heading ``h`` obeys
``dh/dt = U kappa`` and its position ``dp/dt = U f(h)`` with ``f(h) = (cos h, 0, -sin h)``
(lumped/stream.py: a port turn is counter-clockwise seen from above, ``h`` grows).

The path is cut into *pieces*, in each of which ``U`` and ``kappa`` are linear in time
(``U = U0 + a tau``, ``kappa = k0 + dk tau``), so the heading is a cubic polynomial in ``tau``
and the velocity is continuous everywhere (the acceleration jumps where a ramp starts or
stops, or where a turn is entered without a transition).  Position: closed form in pieces of
constant speed and curvature (straight lines and circular arcs); in ramp pieces a table of
positions every ``<= 0.25 s`` (5-point Gauss-Legendre, exact to rounding for these smooth
integrands) plus a 5-point Gauss-Legendre integral from the nearest table point.

A recorded track (lumped/track.py) is one piece of its own kind (P_KIND = 1): C2 cubic pieces
of x, z and heave between the track's samples, kept in the table and found by bisection; its
heading is the course, the direction of the horizontal velocity.  Heave (any finite leg, and a
track's own) is added to the height with an envelope that fades it in and out (_heave).

A leg that runs "until converged" has an open end (duration inf) until the simulator decides
it has converged; :meth:`Path.with_leg_end` then rebuilds the pieces with that end time, so the
legs after it start from the vehicle's state at that moment.  A path is fully described by its
leg specs and those end times (both go into checkpoints).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from towline.errors import InputError
from towline.jit import njit
from towline.units import parse

# piece columns.  P_KIND: 0 = a built-in piece (the columns above), 1 = a recorded track
# (lumped/track.py): P_TAB = first row of its block in the table, P_NTAB = its intervals n;
# the block is n + 1 breakpoint rows (t_k in s of simulation time, reference course in rad),
# then 4 n coefficient rows (ascending powers of t - t_k: x, z, heave in m), placed in the
# inertial frame.  Heave of any piece: amplitude P_HA (m), angular frequency P_HW (rad/s),
# phase origin and envelope on [P_HT0, P_HT1] (s) ramped over P_HR (s), see _heave.
(P_T0, P_DUR, P_U0, P_A, P_K0, P_DK, P_H0, P_X0, P_Z0, P_LEG, P_TAB, P_NTAB, P_DTAB,
 P_KIND, P_HA, P_HW, P_HT0, P_HT1, P_HR) = range(19)
N_PCOL = 19
N_TCOL = 4  # table columns (ramp pieces use the first two: x, z)

_GL_X = np.array([-0.9061798459386640, -0.5384693101056831, 0.0, 0.5384693101056831,
                  0.9061798459386640])
_GL_W = np.array([0.2369268850561891, 0.4786286704993665, 0.5688888888888889,
                  0.4786286704993665, 0.2369268850561891])
# read-only, as compiled code sees a global array: _gl_int then has one specialization whether
# _build_table (called from Python with these) or vehicle_state (reading the globals) calls it
_GL_X.setflags(write=False)
_GL_W.setflags(write=False)

LEG_KINDS = ("straight", "turn", "track")
TABLE_STEP = 0.25  # s, spacing of the position table in ramp pieces


@njit
def _heading(pc, tau):
    """Heading (rad) at time tau (s) into piece pc: h0 + U0 k0 tau + (U0 dk + a k0) tau^2/2
    + a dk tau^3/3 (the integral of U kappa)."""
    u0 = pc[P_U0]
    a = pc[P_A]
    k0 = pc[P_K0]
    dk = pc[P_DK]
    return pc[P_H0] + tau * (u0 * k0 + tau * (0.5 * (u0 * dk + a * k0) + tau * (a * dk / 3.0)))


@njit
def _gl_int(pc, ta, tb, gx, gw):
    """Integral of U f(h) from ta to tb (s) in piece pc: (dx, dz) in m (5-point Gauss-Legendre)."""
    half = 0.5 * (tb - ta)
    mid = 0.5 * (tb + ta)
    sx = 0.0
    sz = 0.0
    for q in range(5):
        tq = mid + half * gx[q]
        h = _heading(pc, tq)
        u = pc[P_U0] + pc[P_A] * tq
        sx += gw[q] * u * math.cos(h)
        sz -= gw[q] * u * math.sin(h)
    return sx * half, sz * half


@njit
def find_piece(pieces, t):
    """Index of the piece containing time t (s): the last piece whose start is <= t."""
    n = pieces.shape[0]
    i = 0
    while i + 1 < n and pieces[i + 1, P_T0] <= t:
        i += 1
    return i


@njit
def vehicle_state(pieces, table, y0, t, out):
    """Vehicle position, velocity and acceleration at time t (s).

    pieces: (n, N_PCOL) piece table; table: (m, N_TCOL) positions (x, z) of ramp pieces and
    the blocks of track pieces; y0: height (m) of the tow point without heave.
    out: (10,) filled with x, y, z (m), vx, vy, vz (m/s), ax, ay, az (m/s^2), heading (rad)."""
    i = find_piece(pieces, t)
    pc = pieces[i]
    tau = t - pc[P_T0]
    if tau < 0.0:  # before the first piece: hold the start (only for t < 0)
        tau = 0.0
    if pc[P_KIND] == 1.0:
        _track_state(pc, table, pc[P_T0] + tau, out)
    else:
        _builtin_state(pc, table, tau, out)
    if pc[P_HA] != 0.0 or pc[P_KIND] == 1.0:
        _heave(pc, pc[P_T0] + tau, out)
    out[1] += y0


@njit
def _track_state(pc, table, t, out):
    """out as vehicle_state for a track piece at time t (s), y: the track's heave (m)."""
    b = int(pc[P_TAB])
    n = int(pc[P_NTAB])
    lo = 0
    hi = n - 1
    while lo < hi:  # the interval k with t_k <= t < t_k+1 (clamped to the first/last)
        mid = (lo + hi + 1) // 2
        if table[b + mid, 0] <= t:
            lo = mid
        else:
            hi = mid - 1
    k = lo
    tau = t - table[b + k, 0]
    c = b + n + 1 + 4 * k
    for j in range(3):  # x, z, heave: value, rate, acceleration of the cubic
        c0 = table[c, j]
        c1 = table[c + 1, j]
        c2 = table[c + 2, j]
        c3 = table[c + 3, j]
        col = 0 if j == 0 else (2 if j == 1 else 1)
        out[col] = c0 + tau * (c1 + tau * (c2 + tau * c3))
        out[3 + col] = c1 + tau * (2.0 * c2 + tau * 3.0 * c3)
        out[6 + col] = 2.0 * c2 + 6.0 * c3 * tau
    href = table[b + k, 1]
    h = math.atan2(-out[5], out[3])  # course: the direction of the horizontal velocity
    out[9] = href + ((h - href + math.pi) % (2.0 * math.pi) - math.pi)


@njit
def _heave(pc, t, out):
    """Vertical offset of the tow point (m, up) with its rates: the leg's sinusoid
    A sin(w (t - t0)) plus a track's own heave (out[1], out[4], out[7] on entry), times the
    envelope e(t): 0 at the leg's start t0 and end t1, 1 between, smoothstep ramps
    3 s^2 - 2 s^3 over P_HR s, so height and vertical velocity are continuous into and out of
    the leg.  y, vy, ay are the exact derivatives of the product (SI)."""
    t0 = pc[P_HT0]
    t1 = pc[P_HT1]
    rmp = pc[P_HR]
    tau = t - t0
    a = pc[P_HA]
    w = pc[P_HW]
    sn = math.sin(w * tau)
    f = out[1] + a * sn
    fd = out[4] + a * w * math.cos(w * tau)
    fdd = out[7] - a * w * w * sn
    e = 1.0
    ed = 0.0
    edd = 0.0
    if tau <= 0.0 or t >= t1:
        e = 0.0
    elif rmp > 0.0 and (tau < rmp or t1 - t < rmp):
        s = tau / rmp
        sg = 1.0
        if t1 - t < tau:
            s = (t1 - t) / rmp
            sg = -1.0
        if s > 1.0:
            s = 1.0
        e = s * s * (3.0 - 2.0 * s)
        ed = sg * 6.0 * s * (1.0 - s) / rmp
        edd = 6.0 * (1.0 - 2.0 * s) / (rmp * rmp)
    out[1] = e * f
    out[4] = ed * f + e * fd
    out[7] = edd * f + 2.0 * ed * fd + e * fdd


@njit
def _builtin_state(pc, table, tau, out):
    """out as vehicle_state for a built-in piece, tau (s) into it (y = 0: no offset)."""
    u0 = pc[P_U0]
    a = pc[P_A]
    k0 = pc[P_K0]
    dk = pc[P_DK]
    h = _heading(pc, tau)
    u = u0 + a * tau
    kap = k0 + dk * tau
    ch = math.cos(h)
    sh = math.sin(h)
    if a == 0.0 and dk == 0.0:
        if k0 == 0.0:
            x = pc[P_X0] + u0 * tau * ch
            z = pc[P_Z0] - u0 * tau * sh
        else:
            h0 = pc[P_H0]
            # sin h - sin h0 and cos h - cos h0 in product form (no cancellation for small turns)
            hm = 0.5 * (h + h0)
            s2 = math.sin(0.5 * (h - h0))
            x = pc[P_X0] + 2.0 * math.cos(hm) * s2 / k0
            z = pc[P_Z0] - 2.0 * math.sin(hm) * s2 / k0
    else:
        dtab = pc[P_DTAB]
        k = int(tau / dtab)
        ntab = int(pc[P_NTAB])
        if k > ntab - 1:
            k = ntab - 1
        if k < 0:
            k = 0
        j = int(pc[P_TAB]) + k
        dx, dz = _gl_int(pc, k * dtab, tau, _GL_X, _GL_W)
        x = table[j, 0] + dx
        z = table[j, 1] + dz
    out[0] = x
    out[1] = 0.0
    out[2] = z
    out[3] = u * ch
    out[4] = 0.0
    out[5] = -u * sh
    hd = u * kap  # heading rate
    out[6] = a * ch - u * hd * sh
    out[7] = 0.0
    out[8] = -a * sh - u * hd * ch
    out[9] = h


@njit
def path_eval(pieces, table, y0, ts, out, kappa, leg):
    """Vehicle states (k, 10) as :func:`vehicle_state`, path curvature (1/m) and leg index at
    each of the times ts (s)."""
    for i in range(ts.shape[0]):
        vehicle_state(pieces, table, y0, ts[i], out[i])
        j = find_piece(pieces, ts[i])
        if pieces[j, P_KIND] == 1.0:  # a track: (v x a) . y / |v|^3 of the horizontal motion
            o = out[i]
            u = math.hypot(o[3], o[5])
            kappa[i] = (o[5] * o[6] - o[3] * o[8]) / max(u, 1e-12) ** 3
        else:
            kappa[i] = pieces[j, P_K0] + pieces[j, P_DK] * (ts[i] - pieces[j, P_T0])
        leg[i] = int(pieces[j, P_LEG])


@njit
def _build_table(pc, ntab, dtab, gx, gw, out):
    """Positions (x, z) at tau = k dtab, k = 0..ntab-1, by chaining 5-point Gauss-Legendre."""
    x = pc[P_X0]
    z = pc[P_Z0]
    for k in range(ntab):
        out[k, 0] = x
        out[k, 1] = z
        dx, dz = _gl_int(pc, k * dtab, (k + 1) * dtab, gx, gw)
        x += dx
        z += dz


# ----------------------------------------------------------------------------- legs (Python)
@dataclass(frozen=True)
class Leg:
    """One leg of the vehicle's path (SI).

    kind: 'straight' or 'turn'; radius (m) and direction ('port'/'starboard') for a turn.
    duration: s (inf with until='converged': the simulator ends it when the system settles).
    angle: heading change of a turn (rad; instead of duration, constant speed only).
    transition: s, time over which the path curvature ramps linearly from the previous leg's
      value to this leg's (0 = instant rudder; a finite rate of turn otherwise).
    speed: target speed (m/s; None = keep), reached by a linear ramp over speed_ramp s.
    track: kind 'track': the recorded track (lumped/track.py), followed for its duration,
      placed so that it starts where the vehicle is, rotated to its heading.
    heave_amplitude (m), heave_period (s): sinusoidal heave of the tow point on this leg,
      faded in and out over heave_ramp s (default one period; a track's own heave: 10 s).
    payout_rate: m/s, the winch pays out (> 0) or hauls in (< 0) at this rate for the whole
      leg (a leg with a duration or an angle); length: m, or a target deployed length the
      winch reaches from the leg's start at winch_speed (m/s) with the acceleration
      winch_accel (m/s^2, default lumped/winch.py DEFAULT_WINCH_ACCEL): a trapezoidal speed
      profile (lumped/winch.py).
    """

    kind: str
    radius: float = math.inf
    direction: str = "port"
    duration: float = math.inf
    until: str | None = None
    angle: float | None = None
    transition: float = 0.0
    speed: float | None = None
    speed_ramp: float = 0.0
    track: Any = None
    heave_amplitude: float = 0.0
    heave_period: float = 0.0
    heave_ramp: float | None = None
    payout_rate: float = 0.0
    length: float | None = None
    winch_speed: float | None = None
    winch_accel: float | None = None

    @property
    def curvature(self) -> float:
        if self.kind != "turn":
            return 0.0
        return (1.0 if self.direction == "port" else -1.0) / self.radius

    @property
    def open_ended(self) -> bool:
        return math.isinf(self.duration) and self.angle is None

    def to_dict(self) -> dict[str, Any]:
        d = {"kind": self.kind, "duration": "inf" if math.isinf(self.duration) else self.duration,
             "until": self.until, "transition": self.transition, "speed_ramp": self.speed_ramp}
        if self.kind == "turn":
            d.update(radius=self.radius, direction=self.direction)
        if self.angle is not None:
            d["angle"] = self.angle
        if self.speed is not None:
            d["speed"] = self.speed
        if self.track is not None:
            d["track"] = self.track.to_dict()
        if self.heave_amplitude:
            d.update(heave_amplitude=self.heave_amplitude, heave_period=self.heave_period)
        if self.heave_ramp is not None:
            d["heave_ramp"] = self.heave_ramp
        if self.payout_rate:
            d["payout_rate"] = self.payout_rate
        for k in ("length", "winch_speed", "winch_accel"):
            if getattr(self, k) is not None:
                d[k] = getattr(self, k)
        return d

    @property
    def ramp(self) -> float:
        """s, the heave envelope's ramp (Leg docstring)."""
        if self.heave_ramp is not None:
            return self.heave_ramp
        return self.heave_period if self.heave_amplitude else 10.0


def _num(sec: dict, key: str, kind: str, field: str, default=None, minimum=0.0, strict=False):
    if key not in sec:
        return default
    v = sec[key]
    if isinstance(v, str) and v.strip().lower() == "inf":
        x = math.inf
    else:
        x = parse(v, kind, field)
    if math.isnan(x) or x < minimum or (strict and x == minimum):
        raise InputError(field, v, f"a {kind} {'>' if strict else '>='} {minimum:g}")
    return x


HEAVE_FIELDS = ("heave_amplitude", "heave_period", "heave_ramp")
WINCH_FIELDS = ("payout_rate", "length", "winch_speed", "winch_accel")
LEG_FIELDS = ("kind", "radius", "direction", "duration", "until", "angle", "transition",
              "speed", "speed_ramp", "track", "smoothing") + HEAVE_FIELDS + WINCH_FIELDS


def winch_fields(sec: dict, pre: str, finite: bool) -> dict[str, Any]:
    """payout_rate, length, winch_speed, winch_accel of a leg table (SI), checked (pre: the
    field's prefix in messages; finite: the leg has a duration or an angle)."""
    rate = 0.0
    if "payout_rate" in sec:
        v = sec["payout_rate"]
        rate = parse(v, "speed", f"{pre}.payout_rate")
        if not math.isfinite(rate):
            raise InputError(f"{pre}.payout_rate", v, "a finite speed (m/s, < 0 hauls in)")
        if rate != 0.0 and not finite:
            raise InputError(f"{pre}.payout_rate", v,
                             "a rate on a leg with a duration or an angle (a cable that keeps "
                             "paying out never settles: give a target length instead)")
    length = _num(sec, "length", "length", f"{pre}.length", None, strict=True)
    speed = _num(sec, "winch_speed", "speed", f"{pre}.winch_speed", None, strict=True)
    accel = _num(sec, "winch_accel", "acceleration", f"{pre}.winch_accel", None, strict=True)
    for k, x in (("length", length), ("winch_speed", speed), ("winch_accel", accel)):
        if x is not None and math.isinf(x):
            raise InputError(f"{pre}.{k}", sec[k], "a finite value > 0")
    if length is not None and rate != 0.0:
        raise InputError(f"{pre}.length", sec["length"],
                         "either payout_rate or a target length on a leg, not both")
    if length is not None and speed is None:
        raise InputError(f"{pre}.winch_speed", None,
                         "a winch speed > 0 (m/s) to reach the target length at")
    if length is None and (speed is not None or accel is not None):
        k = "winch_speed" if speed is not None else "winch_accel"
        raise InputError(f"{pre}.{k}", sec[k], "only with a target length on the leg")
    return {"payout_rate": rate, "length": length, "winch_speed": speed, "winch_accel": accel}


def _heave_fields(sec: dict, pre: str, finite: bool) -> dict[str, Any]:
    """heave_amplitude, heave_period, heave_ramp of a leg table (SI), checked."""
    amp = _num(sec, "heave_amplitude", "length", f"{pre}.heave_amplitude", 0.0)
    per = _num(sec, "heave_period", "time", f"{pre}.heave_period", 0.0)
    rmp = _num(sec, "heave_ramp", "time", f"{pre}.heave_ramp", None)
    if amp and not (0.0 < per < math.inf):
        raise InputError(f"{pre}.heave_period", sec.get("heave_period"),
                         "a finite time > 0 (s) with heave_amplitude")
    if math.isinf(amp) or (rmp is not None and math.isinf(rmp)):
        raise InputError(f"{pre}.heave_amplitude", sec.get("heave_amplitude"), "a finite value")
    if (amp or rmp is not None) and not finite:
        raise InputError(f"{pre}.heave_amplitude", sec.get("heave_amplitude"),
                         "heave on a leg with a duration or an angle (a heaving tow never "
                         "settles: no until = 'converged')")
    return {"heave_amplitude": amp, "heave_period": per, "heave_ramp": rmp}


def _track_leg(sec: dict, pre: str, base) -> Leg:
    from .track import DEFAULT_SMOOTHING, read_track

    for k in sec:
        if k not in ("kind", "track", "smoothing") + HEAVE_FIELDS + WINCH_FIELDS:
            raise InputError(f"{pre}.{k}", sec[k], "a field of a track leg: track, smoothing, "
                             + ", ".join(HEAVE_FIELDS + WINCH_FIELDS)
                             + " (it runs for the track's duration)")
    if not isinstance(sec.get("track"), str):
        raise InputError(f"{pre}.track", sec.get("track"), "a CSV file name")
    h = _num(sec, "smoothing", "time", f"{pre}.smoothing", DEFAULT_SMOOTHING)
    if math.isinf(h):
        raise InputError(f"{pre}.smoothing", sec["smoothing"], "a finite time >= 0 (s)")
    tr = read_track(sec["track"], smoothing=h, base=base)
    hv = _heave_fields(sec, pre, True)
    if 2.0 * (hv["heave_ramp"] or 0.0) > tr.duration:
        raise InputError(f"{pre}.heave_ramp", sec.get("heave_ramp"),
                         f"a ramp <= half the track's {tr.duration:g} s")
    return Leg(kind="track", duration=tr.duration, track=tr, **hv,
               **winch_fields(sec, pre, True))


def leg_from_dict(sec: dict[str, Any], i: int, base=None) -> Leg:
    """A Leg from a raw [[path.legs]] table (values may carry units).  base: the folder a
    track file's relative name is taken from.  Raises InputError."""
    pre = f"path.legs[{i}]"
    if not isinstance(sec, dict):
        raise InputError(pre, sec, "a table of leg fields")
    for k in sec:
        if k not in LEG_FIELDS:
            raise InputError(f"{pre}.{k}", sec[k], "a leg field: " + ", ".join(LEG_FIELDS))
    kind = sec.get("kind", "turn" if "radius" in sec else
                   ("track" if "track" in sec else "straight"))
    if kind not in LEG_KINDS:
        raise InputError(f"{pre}.kind", kind, "'straight', 'turn' or 'track'")
    if kind == "track":
        return _track_leg(sec, pre, base)
    for k in ("track", "smoothing"):
        if k in sec:
            raise InputError(f"{pre}.{k}", sec[k], "a field of a track leg (kind = 'track')")
    until = sec.get("until")
    if until not in (None, "converged"):
        raise InputError(f"{pre}.until", until, "'converged' (or leave it out)")
    duration = _num(sec, "duration", "time", f"{pre}.duration", math.inf, strict=True)
    angle = sec.get("angle")
    if angle is not None:
        angle = _num(sec, "angle", "angle", f"{pre}.angle", None, strict=True)
        if kind != "turn":
            raise InputError(f"{pre}.angle", sec["angle"], "an angle only on a turn leg")
        if "duration" in sec or until:
            raise InputError(f"{pre}.angle", sec["angle"],
                             "either angle, duration or until='converged', one of them")
    if until and "duration" in sec:
        raise InputError(f"{pre}.duration", sec["duration"],
                         "no duration with until = 'converged'")
    if angle is None and not until and math.isinf(duration):
        until = "converged"
    radius = math.inf
    direction = "port"
    if kind == "turn":
        if "radius" not in sec:
            raise InputError(f"{pre}.radius", None, "a turn radius (m) for a turn leg")
        radius = _num(sec, "radius", "length", f"{pre}.radius", strict=True)
        if math.isinf(radius):
            raise InputError(f"{pre}.radius", sec["radius"], "a finite radius (use a straight leg)")
        direction = sec.get("direction", "port")
        if direction not in ("port", "starboard"):
            raise InputError(f"{pre}.direction", direction, "'port' or 'starboard'")
    elif "radius" in sec or "direction" in sec:
        k = "radius" if "radius" in sec else "direction"
        raise InputError(f"{pre}.{k}", sec[k], "no radius/direction on a straight leg")
    transition = _num(sec, "transition", "time", f"{pre}.transition", 0.0)
    speed = _num(sec, "speed", "speed", f"{pre}.speed", None)
    speed_ramp = _num(sec, "speed_ramp", "time", f"{pre}.speed_ramp", 0.0)
    if math.isinf(transition) or math.isinf(speed_ramp):
        raise InputError(f"{pre}.transition", sec.get("transition"), "a finite time")
    if not math.isinf(duration) and (transition > duration or speed_ramp > duration):
        raise InputError(f"{pre}.duration", sec["duration"],
                         "a duration >= the leg's transition and speed_ramp times")
    if angle is not None and speed is not None:
        raise InputError(f"{pre}.speed", sec["speed"], "no speed change on a leg given by angle")
    hv = _heave_fields(sec, pre, not until)
    if not math.isinf(duration) and 2.0 * (hv["heave_ramp"] if hv["heave_ramp"] is not None
                                           else hv["heave_period"]) > duration:
        raise InputError(f"{pre}.duration", sec["duration"],
                         "a duration >= twice the heave ramp (default: one heave period)")
    wf = winch_fields(sec, pre, not until)
    return Leg(kind=kind, radius=radius, direction=direction, duration=duration, until=until,
               angle=angle, transition=transition, speed=speed, speed_ramp=speed_ramp, **hv,
               **wf)


PATH_FIELDS = ("legs", "start", "transition", "track", "smoothing")

#: s, curvature ramp of the default turn entry and exit: a ship takes tens of seconds to reach
#: its steady rate of turn, and an instant rudder (0) makes the vehicle's lateral acceleration
#: jump, which rings the cable's highest modes and makes the first seconds depend on N and dt.
DEFAULT_TRANSITION = 30.0


def path_from_section(sec: dict[str, Any], tow, base=None) -> tuple[list[Leg], str]:
    """(legs, start) from a [path] section.

    legs: [[path.legs]] tables (see :func:`leg_from_dict`); default: the scenario's tow (a turn
      of tow.turn_radius, or straight) until converged, then (for a turn) a straight leg until
      converged, i.e. turn entry and exit.
    start: 'straight' (default: the vehicle comes off a straight course) or 'turn' (already
      on the tow's turn at t = 0).
    transition: s, curvature ramp time of the default legs' turn entry and exit (default
      DEFAULT_TRANSITION).
    track, smoothing: the whole path is one track leg (lumped/track.py); base: the folder a
      relative track file name is taken from (the scenario file's)."""
    for k in sec:
        if k not in PATH_FIELDS:
            raise InputError(f"path.{k}", sec[k], "a known field of [path]: " +
                             ", ".join(PATH_FIELDS))
    start = sec.get("start", "straight")
    if start not in ("straight", "turn"):
        raise InputError("path.start", start, "'straight' or 'turn'")
    tr = _num(sec, "transition", "time", "path.transition", DEFAULT_TRANSITION)
    if math.isinf(tr):
        raise InputError("path.transition", sec["transition"], "a finite time (s)")
    raw = sec.get("legs")
    if "track" in sec:
        if raw is not None or "transition" in sec:
            k = "legs" if raw is not None else "transition"
            raise InputError(f"path.{k}", sec[k], "no path.legs or path.transition with "
                             "path.track (give a [[path.legs]] of kind = 'track' instead)")
        if start != "straight":
            raise InputError("path.start", start, "'straight': a track sets the start")
        t = {k: sec[k] for k in ("track", "smoothing") if k in sec}
        return [_track_leg(dict(t, kind="track"), "path", base)], start
    if "smoothing" in sec:
        raise InputError("path.smoothing", sec["smoothing"], "only with path.track")
    if raw is None:
        return default_legs(tow, transition=tr), start
    if "transition" in sec:
        raise InputError("path.transition", sec["transition"],
                         "no path.transition with explicit legs (give each leg a transition)")
    if not isinstance(raw, list) or not raw:
        raise InputError("path.legs", raw, "a non-empty list of legs ([[path.legs]] tables)")
    return [leg_from_dict(d, i, base) for i, d in enumerate(raw)], start


def default_legs(tow, transition: float = DEFAULT_TRANSITION) -> list[Leg]:
    if tow.straight:
        return [Leg(kind="straight", until="converged", transition=transition)]
    return [Leg(kind="turn", radius=tow.turn_radius, direction=tow.turn, until="converged",
                transition=transition),
            Leg(kind="straight", until="converged", transition=transition)]


def _set_heave(pc: np.ndarray, leg: Leg, t0: float, t1: float) -> None:
    """The heave columns of a piece of leg (running t0..t1 s)."""
    if leg.heave_amplitude or leg.kind == "track":
        pc[P_HA] = leg.heave_amplitude
        pc[P_HW] = 2.0 * math.pi / leg.heave_period if leg.heave_amplitude else 0.0
        pc[P_HT0], pc[P_HT1], pc[P_HR] = t0, t1, leg.ramp


#: 1/m, a track's starting curvature below this (radius > 1000 km) starts a straight tow
STRAIGHT_CURVATURE = 1e-6

#: m/s, the largest jump in velocity allowed where a track leg starts after another leg
TRACK_JOIN_TOL = 0.02


def _place_track(leg: Leg, li: int, t: float, x: float, z: float, h: float, u: float,
                 row0: int):
    """A track leg starting at time t (s) with the vehicle at (x, z) m, course h (rad),
    speed u (m/s): its piece, its table block (rows from row0), and the vehicle's
    (x, z, course, speed, curvature) at its end.  The track is moved rigidly: its first point
    to (x, z), its first course to h.  Raises InputError if the speeds differ by more than
    TRACK_JOIN_TOL x max(u, 1 m/s) (the velocity would jump)."""
    tk, c = leg.track.hermite()
    n = len(tk) - 1
    vx0, vz0, vy0 = c[0, 1, 0], c[0, 1, 1], c[0, 1, 2]
    u_tr = math.hypot(vx0, vz0)
    if li > 0 and math.hypot(u_tr - u, vy0) > TRACK_JOIN_TOL * max(u, 1.0):
        raise InputError(f"path.legs[{li}].track", leg.track.source,
                         f"a track that starts at the vehicle's speed {u:.4g} m/s (it starts "
                         f"at {u_tr:.4g} m/s, vertical {vy0:.3g} m/s: the velocity would "
                         "jump; set the speed of the leg before it)")
    rot = h - math.atan2(-vz0, vx0)
    cr, sr = math.cos(rot), math.sin(rot)
    # rotation about +y by rot (lumped/stream.py): (x, z) -> (x cr + z sr, -x sr + z cr)
    cx = c[:, :, 0] * cr + c[:, :, 1] * sr
    cz = -c[:, :, 0] * sr + c[:, :, 1] * cr
    cx[:, 0] += x - cx[0, 0]
    cz[:, 0] += z - cz[0, 0]
    tb = np.zeros((n + 1 + 4 * n, N_TCOL))
    tb[: n + 1, 0] = t + (tk - tk[0])
    vx, vz = cx[:, 1], cz[:, 1]
    tb[:n, 1] = np.unwrap(np.arctan2(-vz, vx))  # reference course of each interval
    tb[n, 1] = tb[n - 1, 1]
    coef = np.stack([cx, cz, c[:, :, 2]], axis=2)  # (n, 4, 3)
    tb[n + 1:, 0:3] = coef.reshape(4 * n, 3)
    pc = np.zeros(N_PCOL)
    pc[P_T0], pc[P_DUR], pc[P_LEG], pc[P_KIND] = t, leg.track.duration, li, 1.0
    pc[P_TAB], pc[P_NTAB] = row0, n
    _set_heave(pc, leg, t, t + leg.track.duration)
    out = np.zeros(10)
    tb_all = np.zeros((row0 + tb.shape[0], N_TCOL))
    tb_all[row0:] = tb
    pc_l = pc.copy()
    pc_l[P_TAB] = row0
    vehicle_state(np.array([pc_l]), tb_all, 0.0, t + leg.track.duration, out)
    ue = math.hypot(out[3], out[5])
    ke = (out[5] * out[6] - out[3] * out[8]) / max(ue, 1e-12) ** 3
    return pc, tb, (out[0], out[2], out[9], ue, ke)


# ----------------------------------------------------------------------------- path
@dataclass
class Path:
    """The legs and the start state; ``pieces``/``table`` are what the kernels evaluate.

    speed0: m/s at t = t_start; heading0: rad; pos0: (x, y, z) m; curvature0: the path
    curvature before the first leg (1/m; the first leg's transition ramps from it).
    leg_ends: {leg index: end time (s)} for open-ended legs the simulator has ended."""

    legs: list[Leg]
    speed0: float
    heading0: float = 0.0
    pos0: tuple[float, float, float] = (0.0, 0.0, 0.0)
    curvature0: float = 0.0
    t_start: float = 0.0
    leg_ends: dict[int, float] = field(default_factory=dict)
    pieces: np.ndarray = field(init=False, repr=False)
    table: np.ndarray = field(init=False, repr=False)
    leg_starts: list[float] = field(init=False)

    def __post_init__(self):
        if not self.legs:
            raise InputError("path.legs", [], "at least one leg")
        if self.legs[0].kind == "track":  # the track sets the start: speed, course, curvature
            _, c = self.legs[0].track.hermite()
            vx, vz, ax, az = c[0, 1, 0], c[0, 1, 1], 2.0 * c[0, 2, 0], 2.0 * c[0, 2, 1]
            self.speed0 = math.hypot(vx, vz)
            self.heading0 = math.atan2(-vz, vx)
            k0 = (vz * ax - vx * az) / max(self.speed0, 1e-12) ** 3
            # a start straighter than STRAIGHT_CURVATURE is straight (the spline's round-off)
            self.curvature0 = k0 if abs(k0) > STRAIGHT_CURVATURE else 0.0
        self._build()

    def with_leg_end(self, leg: int, t_end: float) -> "Path":
        ends = dict(self.leg_ends)
        ends[leg] = float(t_end)
        return replace(self, leg_ends=ends)

    def to_dict(self) -> dict[str, Any]:
        return {"legs": [lg.to_dict() for lg in self.legs], "speed0": self.speed0,
                "heading0": self.heading0, "pos0": list(self.pos0),
                "curvature0": self.curvature0, "t_start": self.t_start,
                "leg_ends": {str(k): v for k, v in self.leg_ends.items()}}

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> "Path":
        from .track import Track

        legs = [Leg(**{k: (Track.from_dict(v) if k == "track" else
                           math.inf if v == "inf" else v) for k, v in lg.items()})
                for lg in d["legs"]]
        return cls(legs=legs, speed0=d["speed0"], heading0=d["heading0"], pos0=tuple(d["pos0"]),
                   curvature0=d["curvature0"], t_start=d["t_start"],
                   leg_ends={int(k): v for k, v in d["leg_ends"].items()})

    # -- build the piece table
    def _build(self):
        rows: list[list[float]] = []
        tabs: list[np.ndarray] = []
        ntab_total = 0
        t = self.t_start
        u = self.speed0
        k = self.curvature0
        h = self.heading0
        x, y0, z = self.pos0
        self.leg_starts = []
        open_end = False
        for li, leg in enumerate(self.legs):
            if open_end:  # after an open-ended leg not yet ended: unknown start
                self.leg_starts.append(math.nan)
                continue
            self.leg_starts.append(t)
            if leg.kind == "track" and leg.track is None:
                raise InputError(f"path.legs[{li}].track", None, "a track (a CSV file name)")
            if leg.kind == "track":
                pc, tb, (x, z, h, u, k) = _place_track(leg, li, t, x, z, h, u, ntab_total)
                rows.append(list(pc))
                tabs.append(tb)
                ntab_total += tb.shape[0]
                t = t + leg.track.duration
                continue
            k_t = leg.curvature
            u_t = u if leg.speed is None else leg.speed
            tr = leg.transition if k_t != k else 0.0
            sr = leg.speed_ramp if u_t != u else 0.0
            if u_t != u and sr == 0.0:
                raise InputError(f"path.legs[{li}].speed_ramp", leg.speed_ramp,
                                 "a time > 0 (s) to change the speed over (the velocity must "
                                 "stay continuous)")
            dur = leg.duration
            if leg.angle is not None:
                # heading change during the curvature ramp (constant speed): u (k + k_t)/2 tr
                done = abs(u * 0.5 * (k + k_t) * tr)
                if u * abs(k_t) == 0.0:
                    raise InputError(f"path.legs[{li}].angle", leg.angle, "a turn at speed > 0")
                rem = (leg.angle - done) / (u * abs(k_t))
                if rem < 0:
                    raise InputError(f"path.legs[{li}].angle", leg.angle,
                                     f"an angle >= the {done:.4g} rad turned during the transition")
                dur = tr + rem
            if li in self.leg_ends:
                dur = self.leg_ends[li] - t
                if dur < max(tr, sr):
                    dur = max(tr, sr)
            cuts = [c for c in sorted({0.0, tr, sr, dur}) if c <= dur]
            for a_, b_ in zip(cuts[:-1], cuts[1:]):
                if b_ <= a_:
                    continue
                # values at the piece start, and rates
                def kap(tt):
                    return k_t if tr == 0.0 or tt >= tr else k + (k_t - k) * tt / tr

                def spd(tt):
                    return u_t if sr == 0.0 or tt >= sr else u + (u_t - u) * tt / sr

                dk = 0.0 if (tr == 0.0 or a_ >= tr) else (k_t - k) / tr
                da = 0.0 if (sr == 0.0 or a_ >= sr) else (u_t - u) / sr
                pc = np.zeros(N_PCOL)
                pc[P_T0] = t + a_
                pc[P_DUR] = b_ - a_
                pc[P_U0] = spd(a_)
                pc[P_A] = da
                pc[P_K0] = kap(a_)
                pc[P_DK] = dk
                pc[P_H0] = h
                pc[P_X0] = x
                pc[P_Z0] = z
                pc[P_LEG] = li
                _set_heave(pc, leg, t, t + dur)
                if da != 0.0 or dk != 0.0:
                    d = b_ - a_
                    ntab = max(4, int(math.ceil(d / TABLE_STEP))) + 1
                    dtab = d / (ntab - 1)
                    tb = np.zeros((ntab, N_TCOL))
                    _build_table(pc, ntab, dtab, _GL_X, _GL_W, tb)
                    pc[P_TAB] = ntab_total
                    pc[P_NTAB] = ntab
                    pc[P_DTAB] = dtab
                    tabs.append(tb)
                    ntab_total += ntab
                rows.append(list(pc))
                if math.isinf(b_):
                    open_end = True
                    break
                # state at the piece end
                out = np.zeros(10)
                tmp_pieces = np.array([pc])
                tmp_table = np.concatenate(tabs) if tabs else np.zeros((1, N_TCOL))
                vehicle_state(tmp_pieces, tmp_table, y0, t + b_, out)
                x, z, h = out[0], out[2], out[9]
            if not open_end:
                t = t + dur
                u, k = u_t, k_t
        self.pieces = np.ascontiguousarray(np.array(rows, dtype=np.float64))
        self.table = (np.ascontiguousarray(np.concatenate(tabs)) if tabs
                      else np.zeros((1, N_TCOL), dtype=np.float64))
        self.y0 = float(y0)
        self.t_end = t if not open_end else math.inf

    @property
    def max_speed(self) -> float:
        """m/s, the fastest the vehicle goes (start, legs' speeds, tracks' smoothed speeds)."""
        u = [self.speed0] + [lg.speed for lg in self.legs if lg.speed is not None]
        for i, lg in enumerate(self.legs):
            if lg.kind == "track" and math.isfinite(self.leg_starts[i]):
                ts = self.leg_starts[i] + np.linspace(0.0, lg.track.duration,
                                                      4 * len(lg.track.t))
                st = np.empty((len(ts), 10))
                path_eval(self.pieces, self.table, self.y0, ts, st, np.empty(len(ts)),
                          np.empty(len(ts), dtype=np.int64))
                u.append(float(np.max(np.hypot(st[:, 3], st[:, 5]))))
        return max(u)

    def turn_centres(self) -> np.ndarray:
        """(n_legs, 2) inertial (x, z) in m of each leg's turn centre: the centre of the
        circle of its constant-curvature part (also the centre its rudder ramp leads to);
        NaN for straight legs and legs not yet built."""
        out = np.full((len(self.legs), 2), np.nan)
        for pc in self.pieces:
            li, k = int(pc[P_LEG]), pc[P_K0]
            if k != 0.0 and pc[P_DK] == 0.0 and k == self.legs[li].curvature:
                out[li] = (pc[P_X0] - math.sin(pc[P_H0]) / k, pc[P_Z0] - math.cos(pc[P_H0]) / k)
        return out

    def leg_at(self, t: float) -> int:
        return int(self.pieces[find_piece(self.pieces, t), P_LEG])

    def state(self, t: float) -> np.ndarray:
        """(10,) x, y, z, vx, vy, vz, ax, ay, az, heading at time t (s)."""
        out = np.zeros(10)
        vehicle_state(self.pieces, self.table, self.y0, float(t), out)
        return out

    def curvature_at(self, t: float) -> float:
        pc = self.pieces[find_piece(self.pieces, t)]
        return float(pc[P_K0] + pc[P_DK] * (t - pc[P_T0]))

    def speed_at(self, t: float) -> float:
        pc = self.pieces[find_piece(self.pieces, t)]
        return float(pc[P_U0] + pc[P_A] * (t - pc[P_T0]))
