"""The six working equations of the steady towline and a compiled integrator for them.

State ``y = [T, phi, psi, R, theta, Y]`` as functions of the UNSTRETCHED arc length ``s`` from the
body (s = 0) to the vehicle (s = l), paper Eqs. (30)-(35) derived from the vector equation (14)
with the frame (5a)-(5c) (see docs/DERIVATION.md, sections 1-3):

    dT/ds       = w sin(psi) sin(phi) - m W^2 R cos(psi) sin(phi) - (1+e) f_t - f_a.tau     (16), (30)
    T dphi/ds   = w sin(psi) cos(phi) - m W^2 R cos(psi) cos(phi) + (1+e) T cos(psi) cos(phi)/R
                  - (1+e) f_n - f_a.n                                                      (17), (31)
    T sin(phi) dpsi/ds = w cos(psi) + m W^2 R sin(psi) - (1+e) T sin(psi) cos^2(phi)/R
                  + (1+e) f_s + f_a.b                         (18); the printed (32) has w cos(phi)
    dR/ds = (1+e) cos(psi) sin(phi),  dtheta/ds = (1+e) cos(phi)/R,  dY/ds = (1+e) sin(psi) sin(phi)
                                                                                            (33)-(35)

with W = Omega (rad/s, > 0: the solver always works in a PORT turn, a starboard turn being its
mirror), e = T/EA (0 for the paper's inextensible cable), f_n, f_t, f_s from steady.forces on the
relative speed V = W R (V_n = V sin(phi), V_t = V cos(phi)), and the added mass either
'paper' (Eq. 29: f_a = b m_a R W^2 sin(psi) sin^2(phi)) or 'morison'
(f_a = m_a W^2 R (b sin(psi) + n cos(psi) cos(phi))).

Straight tow (MODE_STRAIGHT, W -> 0, W R -> U): the same equations without the centripetal and
1/R terms; y[3] is then the lateral offset z (m, along the would-be e_R, i.e. starboard) and
y[4] the along-track distance x (m, body to vehicle):  dz/ds = (1+e) cos(psi) sin(phi),
dx/ds = (1+e) cos(phi).

Straight tow in a current with a profile or a cross component (MODE_FLOW): the relative
velocity of the cable through the water, V = U e_theta - c(depth) (U the vehicle speed, c the
current at the point's depth, steady/current.py: e_theta = x forward, e_R = z starboard),
changes with depth and need not lie along e_theta, so the cable becomes three-dimensional.  The
vector equation (14) is unchanged; only its fluid force is taken on the general V:
V_t = V.tau, V.n and V.b from (5a)-(5c), V_n = |V - V_t tau| = hypot(V.n, V.b) (19)-(21), and the
force f_t tau - f_n (V_perp / V_n) + f_s (V x tau) / V_n projected on n and b (tau x n = b):

    F_n = (-f_n V.n + f_s V.b) / V_n,    F_b = (-f_n V.b - f_s V.n) / V_n

take the places of f_n in (17)/(31) and of f_s in (18)/(32); with V = U e_theta (V.n = -V_n,
V.b = 0) they are f_n and f_s again.  The depth of a point is D - Y(s), D = Y(l) the body's depth
below the vehicle (the tow point at the surface), found by shooting on D (steady/solver.py).
The body end (45)-(47) and an in-line body's jump take their drag along the V at their depth.

Everything is SI: T in N, angles in rad, lengths in m.  The parameter vector ``p`` is built by
:func:`pack_section` (indices P_*): its head p[0:N_S] is the section's record of the physical
description (steady/description.py, the packing both models read), the fluid and the motion
follow; in MODE_FLOW the current's table follows at p[N_P:], packed as steady/current.py says.
A point body's vector is its record of the same module (B_*).
"""

from __future__ import annotations

import math
import types

import numpy as np

from towline.jit import njit

from . import description as D
from . import forces as F
from .current import flow_at

# ---- parameter vector layout (all float64, SI).  p[0:N_S]: the section's record
# (steady/description.py: names, units); a starboard turn's record has its lay sign flipped
P_M = D.S_M  # mass per unstretched length m (kg/m)
P_W = D.S_W  # net weight per unstretched length w (N/m), Eq. (13)
P_MA = D.S_MA  # normal added mass per unstretched length m_a (kg/m)
P_D = D.S_D  # cable diameter d (m)
P_CDLAW = D.S_CDLAW  # normal drag law code (steady.forces.CD_*)
P_CD = D.S_CD  # constant C_D (for CD_CONSTANT)
P_CTLAW = D.S_CTLAW  # tangential drag law code (steady.forces.CT_*)
P_CT = D.S_CT  # tangential coefficient (for CT_DIAMETER / CT_PERIMETER)
P_KS = D.S_KS  # K_s of Eq. (28)
P_LAY = D.S_LAY  # side-force sign along +b (+-1, 0 for a circular cable)
# then the fluid and the motion
P_RHO = 10  # fluid density (kg/m^3)
P_MU = 11  # fluid dynamic viscosity (Pa s)
P_OMEGA = 12  # angular speed W >= 0 (rad/s), port turn
P_INV_EA = 13  # 1/EA (1/N); 0 = inextensible
P_ADDED = 14  # ADDED_PAPER or ADDED_MORISON
P_MODE = 15  # MODE_TURN or MODE_STRAIGHT
P_U = 16  # relative flow speed in straight tow (m/s); MODE_FLOW: the vehicle's speed (m/s)
P_DB = 17  # MODE_FLOW: the body's depth below the tow point D (m), shot for
P_NCUR = 18  # MODE_FLOW: rows k of the current's table at p[N_P:] (steady/current.py)
N_P = 19

ADDED_PAPER = 0.0
ADDED_MORISON = 1.0
MODE_TURN = 0.0
MODE_STRAIGHT = 1.0
MODE_FLOW = 2.0  # straight tow, current varying with depth or across the course

# ---- integration status codes
OK = 0
SLACK = 1  # T <= 0
PHI_ZERO = 2  # sin(phi) -> 0 (tangent along the velocity: psi undefined)
AXIS = 3  # R -> 0 (cable through the axis of rotation)
NONFINITE = 4
MAX_STEPS = 5
STEP_UNDERFLOW = 6  # step size collapsed (an approach to a singular point)
STATUS_TEXT = {OK: "ok", SLACK: "tension reached zero (T <= 0)",
               PHI_ZERO: "cable tangent along the velocity (sin(phi) -> 0)",
               AXIS: "cable reached the axis of rotation (R -> 0)",
               NONFINITE: "non-finite state", MAX_STEPS: "too many steps",
               STEP_UNDERFLOW: "step size collapsed near a singular point"}

SIN_PHI_MIN = 1e-9


def pack_section(sec, *, rho, mu, omega, inv_ea, added, mode, u, flow=None,
                 depth_body=0.0) -> np.ndarray:
    """The parameter vector p (SI floats) of :func:`rhs`: the section's record sec
    (steady/description.py) at its head, then the fluid (kg/m^3, Pa s) and the motion (P_*);
    flow: the current's packed table (steady/current.py Current.table, MODE_FLOW), depth_body:
    D (m)."""
    tab = np.zeros(0) if flow is None else np.asarray(flow, dtype=float)
    p = np.zeros(N_P + tab.shape[0])
    p[N_P:] = tab
    p[0:D.N_S] = sec
    p[P_DB], p[P_NCUR] = depth_body, tab.shape[0] // 3
    p[P_RHO], p[P_MU], p[P_OMEGA] = rho, mu, omega
    p[P_INV_EA], p[P_ADDED] = inv_ea, added
    p[P_MODE], p[P_U] = mode, u
    return p


def pack(*, m, w, ma, omega, d, rho, mu, cd_law, cd, ct_law, ct, ks, lay, inv_ea, added,
         mode, u, flow=None, depth_body=0.0) -> np.ndarray:
    """:func:`pack_section` with the section given field by field (SI)."""
    sec = D.section_record(m=m, w=w, ma=ma, d=d, cd_law=cd_law, cd=cd, ct_law=ct_law, ct=ct,
                           ks=ks, lay=lay)
    return pack_section(sec, rho=rho, mu=mu, omega=omega, inv_ea=inv_ea, added=added,
                        mode=mode, u=u, flow=flow, depth_body=depth_body)


@njit(inline="always")
def flow_velocity(p, Y):
    """(V_x, V_z) (m/s): the velocity of a cable point at height Y (m above the body) through
    the water in MODE_FLOW, V = U e_theta - c at the depth D - Y (module doc)."""
    along, across = flow_at(p, N_P, int(p[P_NCUR]), p[P_DB] - Y)
    return p[P_U] - along, -across


@njit
def rhs(s, y, p, dy):
    """d y/ds of the six working equations (30)-(35) (with Eq. 18's w cos(psi)), into dy.

    s: unstretched arc length (m, unused: a uniform cable); y = [T (N), phi, psi (rad), R (m),
    theta (rad), Y (m)] (straight tow: y[3] = z, y[4] = x, m); p: see :func:`pack`."""
    T = y[0]
    phi = y[1]
    psi = y[2]
    R = y[3]
    sphi = math.sin(phi)
    cphi = math.cos(phi)
    if abs(cphi) < 1e-13:  # phi = 90 deg to round-off (vacuum: planar, exactly 0)
        cphi = 0.0
    spsi = math.sin(psi)
    cpsi = math.cos(psi)
    m = p[P_M]
    w = p[P_W]
    d = p[P_D]
    rho = p[P_RHO]
    mu = p[P_MU]
    stretch = 1.0 + T * p[P_INV_EA]  # 1 + eps, eps = T/EA
    straight = p[P_MODE] != MODE_TURN
    if straight:
        V = p[P_U]
        om2R = 0.0
        curv = 0.0  # 1/R -> 0
    else:
        om = p[P_OMEGA]
        V = om * R
        om2R = om * om * R
        curv = 1.0 / R
    if p[P_MODE] == MODE_FLOW:  # V = U e_theta - c(D - Y): the module doc's F_n, F_b
        vx, vz = flow_velocity(p, y[5])
        vdn = vz * cpsi * cphi - vx * sphi  # V.n, (5b)
        vdb = vz * spsi  # V.b, (5c)
        vt = vx * cphi + vz * cpsi * sphi  # V.tau, (5a)
        vn = math.sqrt(vdn * vdn + vdb * vdb)
        ft = F.tangential_drag(vt, vn, d, rho, mu, int(p[P_CTLAW]), p[P_CT])
        fn = 0.0
        fs = 0.0
        if vn > 0.0:
            f_n = F.normal_drag(vn, d, rho, mu, int(p[P_CDLAW]), p[P_CD])
            f_s = F.side_force(vn, vt, d, rho, mu, p[P_KS], p[P_LAY])
            fn = (-f_n * vdn + f_s * vdb) / vn  # F_n in place of f_n in (31)
            fs = (-f_n * vdb - f_s * vdn) / vn  # F_b in place of f_s in (32)
    else:
        vn = abs(V * sphi)
        vt = V * cphi
        fn = F.normal_drag(vn, d, rho, mu, int(p[P_CDLAW]), p[P_CD])
        ft = F.tangential_drag(vt, vn, d, rho, mu, int(p[P_CTLAW]), p[P_CT])
        fs = F.side_force(vn, vt, d, rho, mu, p[P_KS], p[P_LAY])
    ma = p[P_MA]
    if p[P_ADDED] == ADDED_MORISON:  # f_a = m_a W^2 R (b sin(psi) + n cos(psi) cos(phi))
        fa_n = ma * om2R * cpsi * cphi
        fa_b = ma * om2R * spsi
    else:  # Eq. (29): f_a = b m_a R W^2 sin(psi) sin^2(phi)
        fa_n = 0.0
        fa_b = ma * om2R * spsi * sphi * sphi
    dy[0] = w * spsi * sphi - m * om2R * cpsi * sphi - stretch * ft  # (16), (30); f_a.tau = 0
    dy[1] = (w * spsi * cphi - m * om2R * cpsi * cphi + stretch * T * cpsi * cphi * curv
             - stretch * fn - fa_n) / T  # (17), (31)
    dy[2] = (w * cpsi + m * om2R * spsi - stretch * T * spsi * cphi * cphi * curv
             + stretch * fs + fa_b) / (T * sphi)  # (18), (32) corrected
    dy[3] = stretch * cpsi * sphi  # (33) (straight: dz/ds)
    if straight:
        dy[4] = stretch * cphi  # dx/ds
    else:
        dy[4] = stretch * cphi * curv  # (34)
    dy[5] = stretch * spsi * sphi  # (35)


def _python_version(dispatcher, **replace):
    """The interpreted twin of a jitted function: same source, pure-Python callees."""
    f = dispatcher.py_func
    g = dict(f.__globals__)
    g.update(replace)
    return types.FunctionType(f.__code__, g, f.__name__ + "_python", f.__defaults__,
                              f.__closure__)


class _PyForces:
    normal_drag = staticmethod(F.normal_drag.py_func)
    tangential_drag = staticmethod(F.tangential_drag.py_func)
    side_force = staticmethod(F.side_force.py_func)


#: The same right-hand side, interpreted (pure Python force laws too): the benchmark's reference
#: and a cross-check of the compiled code.
rhs_python = _python_version(rhs, F=_PyForces)


# ----------------------------------------------------------------------------- integrator
# Dormand-Prince 5(4) coefficients (Dormand & Prince 1980; Hairer, Norsett & Wanner, Table 5.2)
_C2, _C3, _C4, _C5 = 1 / 5, 3 / 10, 4 / 5, 8 / 9
_A21 = 1 / 5
_A31, _A32 = 3 / 40, 9 / 40
_A41, _A42, _A43 = 44 / 45, -56 / 15, 32 / 9
_A51, _A52, _A53, _A54 = 19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729
_A61, _A62, _A63, _A64, _A65 = 9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656
_B1, _B3, _B4, _B5, _B6 = 35 / 384, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84
_E1, _E3, _E4, _E5, _E6, _E7 = (71 / 57600, -71 / 16695, 71 / 1920, -17253 / 339200, 22 / 525,
                                -1 / 40)


@njit
def _singular(y, straight):
    """Status code of a state that has left the domain of the equations (OK if inside)."""
    for i in range(6):
        if not math.isfinite(y[i]):
            return NONFINITE
    if y[0] <= 0.0:
        return SLACK
    if abs(math.sin(y[1])) < SIN_PHI_MIN:
        return PHI_ZERO
    # R -> 0 is singular through the 1/R terms, which all carry cos(phi): in the planar limit
    # (vacuum, phi = 90 deg exactly) the equations stay regular and R may change sign (the
    # cable passes through the axis, as Kolodner's higher whirling modes do)
    if (not straight) and y[3] <= 0.0 and abs(math.cos(y[1])) > 1e-12:
        return AXIS
    return OK


@njit(inline="always")
def _put_row(out, j, y):
    """out[j, :] = y, written as a loop: numba's array expressions (slice assignment,
    np.full, .copy()) cost seconds of compile time in integrate for nothing at run time."""
    for i in range(6):
        out[j, i] = y[i]


@njit
def integrate(y0, p, s_out, rtol, atol, max_steps):
    """Integrate the working equations from s = 0 with y(0) = y0 through the increasing
    unstretched arc lengths s_out (m, s_out[0] >= 0), landing exactly on each (adaptive
    Dormand-Prince 5(4), error per component below atol[i] + rtol |y_i|).

    Returns (out, n_done, status, nfev, s_stop): out[k] = y(s_out[k]) for k < n_done; status OK
    or the singular event (SLACK, PHI_ZERO, AXIS, NONFINITE, MAX_STEPS, STEP_UNDERFLOW) met at
    s_stop (m).  Never raises."""
    n_out = s_out.shape[0]
    out = np.empty((n_out, 6))
    for k in range(n_out):
        for i in range(6):
            out[k, i] = np.nan
    straight = p[P_MODE] != MODE_TURN
    y = np.empty(6)
    for i in range(6):
        y[i] = y0[i]
    st = _singular(y, straight)
    if st != OK:
        return out, 0, st, 0, 0.0
    k1 = np.empty(6)
    k2 = np.empty(6)
    k3 = np.empty(6)
    k4 = np.empty(6)
    k5 = np.empty(6)
    k6 = np.empty(6)
    k7 = np.empty(6)
    yt = np.empty(6)
    yn = np.empty(6)
    s = 0.0
    j = 0
    while j < n_out and s_out[j] <= 0.0:
        _put_row(out, j, y)
        j += 1
    if j == n_out:
        return out, n_out, OK, 0, 0.0
    s_end = s_out[n_out - 1]
    rhs(s, y, p, k1)
    nfev = 1
    h = 1e-3 * s_end
    hmin = 1e-13 * s_end
    steps = 0
    while j < n_out:
        if steps >= max_steps:
            return out, j, MAX_STEPS, nfev, s
        target = s_out[j]
        last = False
        h_free = h  # the step the controller wants, kept across a landing on an output point
        if s + 1.01 * h >= target:  # land exactly on the output point (no sliver steps)
            h = target - s
            last = True
        for i in range(6):
            yt[i] = y[i] + h * _A21 * k1[i]
        rhs(s + _C2 * h, yt, p, k2)
        for i in range(6):
            yt[i] = y[i] + h * (_A31 * k1[i] + _A32 * k2[i])
        rhs(s + _C3 * h, yt, p, k3)
        for i in range(6):
            yt[i] = y[i] + h * (_A41 * k1[i] + _A42 * k2[i] + _A43 * k3[i])
        rhs(s + _C4 * h, yt, p, k4)
        for i in range(6):
            yt[i] = y[i] + h * (_A51 * k1[i] + _A52 * k2[i] + _A53 * k3[i] + _A54 * k4[i])
        rhs(s + _C5 * h, yt, p, k5)
        for i in range(6):
            yt[i] = y[i] + h * (_A61 * k1[i] + _A62 * k2[i] + _A63 * k3[i] + _A64 * k4[i]
                                + _A65 * k5[i])
        rhs(s + h, yt, p, k6)
        for i in range(6):
            yn[i] = y[i] + h * (_B1 * k1[i] + _B3 * k3[i] + _B4 * k4[i] + _B5 * k5[i]
                                + _B6 * k6[i])
        rhs(s + h, yn, p, k7)
        nfev += 6
        steps += 1
        err = 0.0
        for i in range(6):
            e = h * (_E1 * k1[i] + _E3 * k3[i] + _E4 * k4[i] + _E5 * k5[i] + _E6 * k6[i]
                     + _E7 * k7[i])
            sc = atol[i] + rtol * max(abs(y[i]), abs(yn[i]))
            e = e / sc
            err += e * e
        err = math.sqrt(err / 6.0)
        bad = not math.isfinite(err)
        if not bad:
            bad = _singular(yn, straight) != OK
            if bad and err > 1.0:
                bad = False  # an ordinary rejection first
                err = max(err, 1.0 + 1e-9)
        if bad:
            last = False
            # the trial step left the domain: shrink towards the event, report it when it is
            # located to within hmin (or at once if the current state is already at it)
            if h <= hmin:
                st = _singular(yn, straight)
                if st == OK:
                    st = NONFINITE
                return out, j, st, nfev, s
            h *= 0.25
            continue
        if err <= 1.0:
            s = s + h if not last else target
            for i in range(6):
                y[i] = yn[i]
                k1[i] = k7[i]  # FSAL
            if last:
                _put_row(out, j, y)
                j += 1
                while j < n_out and s_out[j] <= s:
                    _put_row(out, j, y)
                    j += 1
            fac = 0.9 * err ** -0.2 if err > 0.0 else 5.0
            fac = min(5.0, max(0.2, fac))
            if not last:
                h *= fac
            else:  # the truncated step says little about the scale: resume the free one
                h = max(h * fac, min(h_free, 1.01 * h_free * fac))
        else:
            h *= max(0.1, 0.9 * err ** -0.25)
        if h < hmin:
            return out, j, STEP_UNDERFLOW, nfev, s
    return out, n_out, OK, nfev, s


# ----------------------------------------------------------------------------- body end
# a point body's vector: its record of the physical description (steady/description.py)
B_WB = D.B_W  # net weight of the body in the fluid w_B (N), Eq. (44)
B_MB = D.B_M  # virtual mass M_B (kg), Eq. (43)
B_LAW = D.B_LAW  # steady.forces.BODY_CD_*
B_CDA = D.B_CDA  # C_D * reference area (m^2)
B_DREF = D.B_DREF  # reference diameter (m)
B_CLA = D.B_CLA  # downward lift coefficient * area (m^2)
N_B = D.N_B


@njit
def body_end(r0, bp, p):
    """Initial state y(0) = [T0, phi0, psi0, R0, 0, 0] from the body's equation of motion,
    Eqs. (42)-(47) in the general form T0 tau0 = J w_eff + e_theta D - e_R M_B R0 W^2
    (w_eff = w_B + downward lift L; D = body drag at the relative speed W R0, or U in straight
    tow):  psi0 = atan2(w_eff, -M_B R0 W^2)  (45),  phi0 = atan2(hypot(w_eff, M_B R0 W^2), D)
    (46), T0 = sqrt(w_eff^2 + (M_B R0 W^2)^2 + D^2)  (47).  r0 in m (straight tow: ignored,
    the lateral offset starts at 0)."""
    y = np.zeros(6)
    if p[P_MODE] == MODE_FLOW:  # drag along V at the body's depth D: T0 tau0 = J w_eff + D V/|V|
        vx, vz = flow_velocity(p, 0.0)
        v = math.sqrt(vx * vx + vz * vz)
        drag = F.body_drag(v, p[P_RHO], p[P_MU], int(bp[B_LAW]), bp[B_CDA], bp[B_DREF])
        w_eff = bp[B_WB] + 0.5 * p[P_RHO] * bp[B_CLA] * v * v
        dx = drag * vx / v if v > 0.0 else 0.0
        dz = drag * vz / v if v > 0.0 else 0.0
        y[2] = math.atan2(w_eff, dz)
        y[1] = math.atan2(math.sqrt(w_eff * w_eff + dz * dz), dx)
        y[0] = math.sqrt(w_eff * w_eff + dz * dz + dx * dx)
        return y
    if p[P_MODE] == MODE_STRAIGHT:
        v = p[P_U]
        cen = 0.0
        y[3] = 0.0
    else:
        v = p[P_OMEGA] * r0
        cen = bp[B_MB] * r0 * p[P_OMEGA] ** 2
        y[3] = r0
    drag = F.body_drag(v, p[P_RHO], p[P_MU], int(bp[B_LAW]), bp[B_CDA], bp[B_DREF])
    w_eff = bp[B_WB] + 0.5 * p[P_RHO] * bp[B_CLA] * v * v
    y[2] = math.atan2(w_eff, -cen)
    y[1] = math.atan2(math.sqrt(w_eff * w_eff + cen * cen), drag)
    y[0] = math.sqrt(w_eff * w_eff + cen * cen + drag * drag)
    return y


# ----------------------------------------------------------------------------- sections
# A line of sections with in-line point bodies is integrated piece by piece (pieces end at
# section joints and bodies).  line = (ps, cuts, jb): ps (k, N_P) each piece's parameter
# vector (pack); cuts (k,) the unstretched arc length of each piece's upper end (m, the last
# = l); jb (k, N_B + 1) the point body at each piece's upper end (its body-end record, B_*,
# and in column N_B: 1.0 if there is one).  line None: one uniform cable, p alone.
JB_HAS = N_B


@njit
def inline_jump(y, jb, p):
    """The state just above an in-line body from the state y just below it (in place):
    R, theta, Y are continuous; the tension vector jumps by the body's loads in the frame
    turning with the vehicle (its equation of motion in steady rotation, as Eqs. 42-47 at the
    end body): T+ tau+ = T- tau- + J w_eff + e_theta D - e_R M_B R W^2, with
    tau = e_R cos(psi) sin(phi) + e_theta cos(phi) + J sin(psi) sin(phi) (5a)-(5c) and
    w_eff = w_B + downward lift, D the body's drag at its own speed W R (straight tow: U),
    M_B its virtual mass (kg).  Returns False if the tension above is not positive."""
    dr = 0.0  # e_R part of the drag (MODE_FLOW: along V at the body's depth)
    if p[P_MODE] == MODE_FLOW:
        vx, vz = flow_velocity(p, y[5])
        v = math.sqrt(vx * vx + vz * vz)
        cen = 0.0
    elif p[P_MODE] == MODE_STRAIGHT:
        v = p[P_U]
        cen = 0.0
    else:
        v = p[P_OMEGA] * y[3]
        cen = jb[B_MB] * y[3] * p[P_OMEGA] ** 2
    drag = F.body_drag(v, p[P_RHO], p[P_MU], int(jb[B_LAW]), jb[B_CDA], jb[B_DREF])
    if p[P_MODE] == MODE_FLOW and v > 0.0:
        dr = drag * vz / v
        drag = drag * vx / v
    w_eff = jb[B_WB] + F.body_lift(v, p[P_RHO], jb[B_CLA])
    T = y[0]
    sphi = math.sin(y[1])
    vr = T * sphi * math.cos(y[2]) - cen
    if p[P_MODE] == MODE_FLOW:
        vr += dr
    vth = T * math.cos(y[1]) + drag
    vy = T * sphi * math.sin(y[2]) + w_eff
    y[0] = math.sqrt(vr * vr + vth * vth + vy * vy)
    y[1] = math.atan2(math.sqrt(vr * vr + vy * vy), vth)
    y[2] = math.atan2(vy, vr)
    return y[0] > 0.0


@njit
def integrate_line(y0, p, s_out, rtol, atol, max_steps, line):
    """integrate() along a line of sections and in-line bodies (line = (ps, cuts, jb), see
    above; None: integrate(y0, p, ...) itself).  Same arguments and results; an output point
    at a body's position gets the state just below it."""
    if line is None:
        return integrate(y0, p, s_out, rtol, atol, max_steps)
    ps, cuts, jb = line
    n_out = s_out.shape[0]
    out = np.full((n_out, 6), np.nan)
    y = y0.copy()
    k = cuts.shape[0]
    j = 0
    s0 = 0.0
    nfev = 0
    for i in range(k):
        s1 = cuts[i]
        j2 = j
        while j2 < n_out and (s_out[j2] <= s1 or i == k - 1):
            j2 += 1
        loc = np.empty(j2 - j + 1)
        for q in range(j2 - j):
            loc[q] = max(s_out[j + q] - s0, 0.0)
        loc[j2 - j] = s1 - s0
        o, nd, st, nf, ss = integrate(y, ps[i], loc, rtol, atol, max_steps)
        nfev += nf
        for q in range(min(nd, j2 - j)):
            for c in range(6):
                out[j + q, c] = o[q, c]
        if st != OK:
            return out, j + min(nd, j2 - j), st, nfev, s0 + ss
        for c in range(6):
            y[c] = o[j2 - j, c]
        j = j2
        if i < k - 1 and jb[i, JB_HAS] == 1.0:
            if not inline_jump(y, jb[i], ps[i + 1]):
                return out, j, SLACK, nfev, s1
        s0 = s1
    return out, n_out, OK, nfev, s0


@njit
def scan_residuals(r0s, bp, p, s_end, rtol, atol, max_steps, line=None):
    """R(l; R0) for every R0 in r0s (m): (r_end (nan on failure), status, s_stop, nfev).
    line: a line of sections (integrate_line), or None for one uniform cable."""
    n = r0s.shape[0]
    r = np.empty(n)
    for k in range(n):
        r[k] = np.nan
    stat = np.zeros(n, np.int64)
    sstop = np.zeros(n)
    tot = 0
    so = np.empty(1)
    so[0] = s_end
    for k in range(n):
        y0 = body_end(r0s[k], bp, p)
        out, nd, st, nf, ss = integrate_line(y0, p, so, rtol, atol, max_steps, line)
        tot += nf
        stat[k] = st
        sstop[k] = ss if st != OK else s_end
        if st == OK:
            r[k] = out[0, 3]
    return r, stat, sstop, tot
