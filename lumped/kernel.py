"""The lumped-mass right-hand side and the fixed-step RK4 loop, in numba (SI units).

Discretization (after Crist; docs/PHYSICS.md, "The lumped-mass model"; docs/DERIVATION.md,
section 6):
``N`` segments of unstretched lengths ``L0_j`` (they may differ: sections, graded
segmentation); node 0 is the body, node ``N`` is on the vehicle (prescribed by
lumped/path.py).  Segment ``j`` joins nodes ``j`` and ``j + 1``; its unit tangent
``tau = (r_{j+1} - r_j) / L`` points towards the vehicle, as the paper's does.  The line's
properties reach every kernel through one vector ``prm`` (lumped/packing.py: its layout).

Per segment (forces lumped half to each end node), each law from steady/forces.py:

* tension, tension-only, Kelvin-Voigt (``axial_tension``): ``T = EA eps + (c_int / L0) dL/dt``
  if ``eps = L/L0 - 1 > 0`` and ``T >= 0``, else 0 (N); ``c_int`` (N s) is internal axial
  damping (it vanishes in rigid motion, so it does not move a steady state);
* hydrodynamic forces on the STRETCHED length ``L`` (docs/DERIVATION.md, section 6), evaluated on
  the relative velocity ``V = (v_j + v_{j+1})/2 - current``, the current taken at the depth of
  the segment's midpoint ``-(y_j + y_{j+1})/2`` when it has a profile (packing I_NCUR,
  steady/current.py ``flow_at``; a point body: at its node's depth); with lumped.drag_point =
  'arc' (packing I_ARC) both at the segment's ARC midpoint instead, the four-node stencil of
  packing.drag_stencil (``_drag_point``; docs/sections.md, "The drag point"): normal drag
  ``f_n`` along ``n = -V_perp / |V_perp|`` (Eqs. 22-26), tangential drag ``f_t tau`` (Eq. 27,
  signed), side force ``f_s b`` with ``b = V x tau / |V x tau|`` (Eq. 28);
* wet weight ``w L0`` (Eq. 13, per UNSTRETCHED length) along ``-y``;
* Morison added mass ``m_a L0`` normal to the segment: half of ``m_a L0 (I - tau tau^T)`` goes
  into each end node's 3x3 mass matrix (per UNSTRETCHED length).

Node mass matrix ``M_i = m_i I + h_{i-1} (I - t_{i-1} t_{i-1}^T) + h_i (I - t_i t_i^T)``
(``h_j = m_a L0_j / 2``; ``m_i``: half of each adjacent segment's mass plus the virtual mass of
a point body at the node, Eq. 43), inverted in closed form (``_node_acc``).  A point body (the
end body at node 0, in-line bodies elsewhere) adds its wet weight (Eq. 44) along ``-y``, its
drag ``D(|V_B|)`` opposing ``V_B = v_i - current`` (Eq. 42) and a depressor's lift along
``-y`` (``_point_loads``).  A vacuum (rho = 0) has no fluid forces.

The right-hand side is written once, per segment (``_seg_geom``, ``_seg_coeffs``, ``_seg_h``)
and per node (``_node_acc``, ``_point_loads``), all inlined.  ``general`` is ``None`` for
constant-coefficient laws on every segment (packing I_SIMPLE) and then the force laws reduce,
at compile time, to their quadratic coefficients (no Reynolds number, no side force); else any
array, and the laws of steady/forces.py are called per segment.  ``profile`` likewise: ``None``
for a uniform current (the header's I_CURX..Z, compiled in as today), else prm, and the
current is looked up per segment and per point body (``_flow``).  ``arc`` likewise: ``None``
for the chord midpoint (today's code), else prm (``_drag_point``: the stencil when prm's
I_ARC says so); the callers choose both in Python (``variant``) and pass them down, so that a
line compiles only the variant it uses.  Two loops drive these
pieces over two storage layouts: ``_rhs`` on (N+1, 3) arrays (through ``rhs_of``: the
implicit stepper, the steady state, tensions; and RK4 beyond MAX_SOA_SEGMENTS) and
run_block's structure-of-arrays block, whose passes LLVM vectorizes (see the section comment
there).
"""

from __future__ import annotations

import math
import platform

import numpy as np
from llvmlite import ir
from numba import types
from numba.extending import intrinsic, overload

from towline.jit import njit
from towline.steady.current import flow_at
from towline.steady.forces import (axial_tension, body_drag, body_lift, normal_drag, side_force,
                                   tangential_drag)

from .packing import (B_CDA, B_CLA, B_DREF, B_LAW, B_NODE, B_W, G_A0, G_A1, G_A2, G_A3, G_CD,
                      G_CDLAW, G_CL, G_CT, G_CTLAW, G_D, G_EA, G_HMA, G_HW, G_IL0, G_KN, G_KS,
                      G_KT, G_LAY, I_ARC, I_CURX, I_CURY, I_CURZ, I_L0DOT, I_MDOT, I_MU,
                      I_NBODY, I_NCUR, I_NSEG, I_RHO, I_SIMPLE, I_STRETCH, N_E1, N_E2, N_IA,
                      body, cur_table, node, seg)
from .path import vehicle_state
from . import winch as WI

OK, BLOWUP_NAN, BLOWUP_STRETCH = 0, 1, 2


def _simple_laws_py(prm):
    """simple_laws in Python (run_block's choice, without compiling anything)."""
    return bool(prm[I_SIMPLE] == 1.0)


@njit
def simple_laws(prm):
    """True when every segment's force laws need no Reynolds number: constant normal C_D,
    quadratic tangential drag and no side force (packing I_SIMPLE)."""
    return prm[I_SIMPLE] == 1.0


def law_arg(prm):
    """The ``general`` argument of the kernels for prm: None (constant coefficients) or prm."""
    return None if _simple_laws_py(prm) else prm


def profile_arg(prm):
    """The ``profile`` argument of the kernels for prm: None (a uniform current) or prm."""
    return None if prm[I_NCUR] == 0.0 else prm


def arc_arg(prm):
    """The ``arc`` argument of the kernels for prm: None (drag at the chord midpoint) or prm
    (at the arc midpoint, packing I_ARC)."""
    return None if prm[I_ARC] == 0.0 else prm


@njit(inline="always")
def _arc_point(prm, r, v, n, j):
    """Velocity (m/s) and height y (m) of segment j's arc midpoint: packing G_A0..G_A3's
    weights on nodes j-1, j, j+1, j+2 (packing.drag_stencil; an index beyond the line's ends
    is clamped, its weight is 0)."""
    w0 = prm[seg(n, G_A0) + j]
    w1 = prm[seg(n, G_A1) + j]
    w2 = prm[seg(n, G_A2) + j]
    w3 = prm[seg(n, G_A3) + j]
    jm = j - 1 if j > 0 else 0
    jp = j + 2 if j + 2 <= n else n
    return ((w0 * v[jm, 0] + w1 * v[j, 0]) + (w2 * v[j + 1, 0] + w3 * v[jp, 0]),
            (w0 * v[jm, 1] + w1 * v[j, 1]) + (w2 * v[j + 1, 1] + w3 * v[jp, 1]),
            (w0 * v[jm, 2] + w1 * v[j, 2]) + (w2 * v[j + 1, 2] + w3 * v[jp, 2]),
            (w0 * r[jm, 1] + w1 * r[j, 1]) + (w2 * r[j + 1, 1] + w3 * r[jp, 1]))


@njit(inline="always")
def _chord_point(r, v, j):
    """Velocity (m/s) and height y (m) of segment j's chord midpoint."""
    return (0.5 * (v[j, 0] + v[j + 1, 0]), 0.5 * (v[j, 1] + v[j + 1, 1]),
            0.5 * (v[j, 2] + v[j + 1, 2]), 0.5 * (r[j, 1] + r[j + 1, 1]))


@njit(inline="always")
def _arc_on(arc):
    """Whether the kernels evaluate the drag at the arc midpoint: False for arc None
    (compiled away), else prm's I_ARC (a run-time test, once per right-hand side)."""
    if arc is None:
        return False
    return arc[I_ARC] != 0.0


@njit(inline="always")
def _drag_point(arc, on, r, v, n, j):
    """Velocity (m/s) and height y (m) at which segment j's drag is evaluated (and the
    current looked up): its chord midpoint, (v_j + v_{j+1}) / 2 and (y_j + y_{j+1}) / 2,
    when arc is None (compiled away) or on (_arc_on) is False; else its arc midpoint
    (_arc_point)."""
    if arc is None:  # (pruned while typing: arc[...] below is not typed for None)
        return _chord_point(r, v, j)
    if not on:
        return _chord_point(r, v, j)
    return _arc_point(arc, r, v, n, j)


@njit(inline="always")
def _flow(profile_prm, y, cx, cy, cz):
    """The current (m/s, inertial) at height y (m; depth -y): the uniform (cx, cy, cz) when
    profile_prm is None (compiled away) or has no profile, else its table (packing
    I_NCUR) by steady/current.py flow_at (horizontal: cy stays)."""
    if profile_prm is None:
        return cx, cy, cz
    k = int(profile_prm[I_NCUR])
    if k == 0:
        return cx, cy, cz
    o = cur_table(int(profile_prm[I_NSEG]), int(profile_prm[I_NBODY]))
    ax, az = flow_at(profile_prm, o, k, -y)
    return ax, cy, az


# ----------------------------------------------------------------------------- the RHS, once
@njit(inline="always", error_model="numpy")
def _seg_geom(x0, y0, z0, x1, y1, z1, vx0, vy0, vz0, vx1, vy1, vz1, mx, my, mz, il0, ea, cl,
              cx, cy, cz):
    """Segment from node positions (m) and velocities (m/s): stretched length L (m), unit
    tangent tau, strain eps (-), tension (N, axial_tension), the relative flow
    u = m - current at the drag point's velocity m (m/s: the chord midpoint's
    (v_j + v_{j+1})/2, or the arc midpoint's, _drag_point), its tangential part V_t (m/s,
    signed) and normal part V_perp = u - V_t tau (m/s, vector), Eq. (21).  il0: 1/L0 (1/m);
    ea: N; cl: c_int/L0."""
    dx = x1 - x0
    dy = y1 - y0
    dz = z1 - z0
    L = math.sqrt(dx * dx + dy * dy + dz * dz)
    il = 1.0 / L
    tx = dx * il
    ty = dy * il
    tz = dz * il
    eps = L * il0 - 1.0
    ldot = tx * (vx1 - vx0) + ty * (vy1 - vy0) + tz * (vz1 - vz0)
    ten = axial_tension(eps, ldot, ea, cl)
    ux = mx - cx
    uy = my - cy
    uz = mz - cz
    vt = ux * tx + uy * ty + uz * tz
    px = ux - vt * tx
    py = uy - vt * ty
    pz = uz - vt * tz
    return L, tx, ty, tz, eps, ten, ux, uy, uz, vt, px, py, pz


@njit(inline="always", error_model="numpy")
def _seg_coeffs(L, vt, vn, kn, kt, prm, n, j, general):
    """Half of segment j's drag on its stretched length L (m), as coefficients of the flow:
    c_t (N, along tau), c_n (N s/m, times -V_perp) and c_s (N s/m, times V x tau), Eqs.
    (22)-(28).  general None: the constant-coefficient laws (kn, kt: packing G_KN, G_KT; no
    side force); else the laws of steady/forces.py with segment j's coefficients from prm."""
    if general is None:
        return kt * L * vt * abs(vt), kn * L * vn, 0.0
    rho = prm[I_RHO]
    mu = prm[I_MU]
    d = prm[seg(n, G_D) + j]
    hl = 0.5 * L
    c_t = tangential_drag(vt, vn, d, rho, mu, int(prm[seg(n, G_CTLAW) + j]),
                          prm[seg(n, G_CT) + j]) * hl
    c_n = 0.0
    c_s = 0.0
    if vn > 0.0:
        ivn = hl / vn
        c_n = normal_drag(vn, d, rho, mu, int(prm[seg(n, G_CDLAW) + j]),
                          prm[seg(n, G_CD) + j]) * ivn
        c_s = side_force(vn, vt, d, rho, mu, prm[seg(n, G_KS) + j],
                         prm[seg(n, G_LAY) + j]) * ivn
    return c_t, c_n, c_s


@njit(inline="always", error_model="numpy")
def _seg_h(c_t, c_n, c_s, tx, ty, tz, ux, uy, uz, px, py, pz, hw, general):
    """H = c_t tau - c_n V_perp + c_s (u x tau) - (w L0 / 2) e_y (N): half the segment's drag
    and wet weight; the segment puts H + T tau on its lower node and H - T tau on its upper
    one.  The side-force term is left out at compile time for constant coefficients."""
    if general is None:
        return c_t * tx - c_n * px, c_t * ty - c_n * py - hw, c_t * tz - c_n * pz
    return (c_t * tx - c_n * px + c_s * (uy * tz - uz * ty),
            c_t * ty - c_n * py + c_s * (uz * tx - ux * tz) - hw,
            c_t * tz - c_n * pz + c_s * (ux * ty - uy * tx))


@njit(inline="always", error_model="numpy")
def _node_acc(fx, fy, fz, t1x, t1y, t1z, h1, tx, ty, tz, h2, ia, e1, e2):
    """Acceleration (m/s^2) of a node with force f (N) and the Morison added mass halves h1,
    h2 (kg) of its lower and upper segments (tangents t1, t): solves
    (a I - h1 t1 t1^T - h2 t t^T) x = f, a = m + h1 + h2 (m: the node's mass), in closed form
    (Woodbury with a 2x2 system; h1 = 0 at the end node is Sherman-Morrison).  ia = 1/a,
    e1 = a - h1, e2 = a - h2: the node's constants (packing N_IA, N_E1, N_E2)."""
    c = t1x * tx + t1y * ty + t1z * tz
    s1 = t1x * fx + t1y * fy + t1z * fz
    s2 = tx * fx + ty * fy + tz * fz
    q = ia / (e1 * e2 - (h1 * h2) * (c * c))
    w1 = q * h1 * (e2 * s1 + h2 * c * s2)
    w2 = q * h2 * (e1 * s2 + h1 * c * s1)
    return (ia * fx + (w1 * t1x + w2 * tx), ia * fy + (w1 * t1y + w2 * ty),
            ia * fz + (w1 * t1z + w2 * tz))


@njit(inline="always")
def _point_loads(vx, vy, vz, prm, o, rho, mu, cx, cy, cz):
    """Loads (N) on the point body whose record starts at prm[o] (packing B_*), at node
    velocity v (m/s): wet weight (Eq. 44), drag opposing V_B = v - current (Eq. 42,
    steady/forces.py body_drag) and a depressor's lift (body_lift), both on |V_B|."""
    bvx = vx - cx
    bvy = vy - cy
    bvz = vz - cz
    fx = 0.0
    fy = -prm[o + B_W]
    fz = 0.0
    sp = math.sqrt(bvx * bvx + bvy * bvy + bvz * bvz)
    if sp > 0.0:
        dr = body_drag(sp, rho, mu, int(prm[o + B_LAW]), prm[o + B_CDA], prm[o + B_DREF]) / sp
        fx -= dr * bvx
        fy -= dr * bvy
        fz -= dr * bvz
        fy -= body_lift(sp, rho, prm[o + B_CLA])
    return fx, fy, fz


@njit(inline="always", error_model="numpy")
def _top_tension(L, tx, ty, tz, eps, vx0, vy0, vz0, vx1, vy1, vz1, prm, nseg, l0dot):
    """Tension (N) of the top segment while the winch changes its unstretched length at
    l0dot (m/s; packing I_L0DOT): the Kelvin-Voigt damping on the strain rate,
    axial_tension(eps, dL/dt - (L / L0) dL0/dt, EA, c_int / L0)."""
    j = nseg - 1
    ldot = tx * (vx1 - vx0) + ty * (vy1 - vy0) + tz * (vz1 - vz0)
    ldot -= L * prm[seg(nseg, G_IL0) + j] * l0dot
    return axial_tension(eps, ldot, prm[seg(nseg, G_EA) + j], prm[seg(nseg, G_CL) + j])


@njit(error_model="numpy")
def _rhs(r, v, prm, acc, tension, general, profile=None, arc=None):
    """rhs on (N+1, 3) arrays, one pass over the segments (after segment j node j has all
    its loads and is solved).  acc doubles as the point loads' scratch (no allocation).
    profile: None (uniform current) or prm (the current at each depth, _flow).  arc: None
    (drag at each segment's chord midpoint) or prm (where packing I_ARC says, _drag_point)."""
    nseg = r.shape[0] - 1
    rho = prm[I_RHO]
    mu = prm[I_MU]
    cx = prm[I_CURX]
    cy = prm[I_CURY]
    cz = prm[I_CURZ]
    for i in range(nseg):
        acc[i, 0] = 0.0
        acc[i, 1] = 0.0
        acc[i, 2] = 0.0
    for k in range(int(prm[I_NBODY])):
        o = body(nseg, k)
        i = int(prm[o + B_NODE])
        qx, qy, qz = _flow(profile, r[i, 1], cx, cy, cz)
        gx, gy, gz = _point_loads(v[i, 0], v[i, 1], v[i, 2], prm, o, rho, mu, qx, qy, qz)
        acc[i, 0] += gx
        acc[i, 1] += gy
        acc[i, 2] += gz
    l0dot = prm[I_L0DOT]
    mdot = prm[I_MDOT]
    if mdot != 0.0:  # the winch's momentum flux on node N-1 (lumped/winch.py): the new
        i = nseg - 1  # cable leaves the drum at v_N - (dD/dt) (r_N - r_{N-1}) / L0_top
        f = l0dot * prm[seg(nseg, G_IL0) + i]
        acc[i, 0] += mdot * ((v[nseg, 0] - f * (r[nseg, 0] - r[i, 0])) - v[i, 0])
        acc[i, 1] += mdot * ((v[nseg, 1] - f * (r[nseg, 1] - r[i, 1])) - v[i, 1])
        acc[i, 2] += mdot * ((v[nseg, 2] - f * (r[nseg, 2] - r[i, 2])) - v[i, 2])
    eps_max = -1.0
    # upper-node load of segment j - 1 (b) and its tangent (t1) and added-mass half (h1)
    bx = 0.0
    by = 0.0
    bz = 0.0
    t1x = 0.0
    t1y = 0.0
    t1z = 0.0
    h1 = 0.0
    on = _arc_on(arc)
    for j in range(nseg):
        mx, my, mz, yd = _drag_point(arc, on, r, v, nseg, j)
        fx, fy, fz = _flow(profile, yd, cx, cy, cz)
        L, tx, ty, tz, eps, ten, ux, uy, uz, vt, px, py, pz = _seg_geom(
            r[j, 0], r[j, 1], r[j, 2], r[j + 1, 0], r[j + 1, 1], r[j + 1, 2],
            v[j, 0], v[j, 1], v[j, 2], v[j + 1, 0], v[j + 1, 1], v[j + 1, 2], mx, my, mz,
            prm[seg(nseg, G_IL0) + j], prm[seg(nseg, G_EA) + j], prm[seg(nseg, G_CL) + j],
            fx, fy, fz)
        if j == nseg - 1 and l0dot != 0.0:  # the winch's top segment (lumped/winch.py)
            ten = _top_tension(L, tx, ty, tz, eps, v[j, 0], v[j, 1], v[j, 2], v[j + 1, 0],
                               v[j + 1, 1], v[j + 1, 2], prm, nseg, l0dot)
        if eps > eps_max:
            eps_max = eps
        tension[j] = ten
        vn = math.sqrt(px * px + py * py + pz * pz)
        c_t, c_n, c_s = _seg_coeffs(L, vt, vn, prm[seg(nseg, G_KN) + j],
                                    prm[seg(nseg, G_KT) + j], prm, nseg, j, general)
        hx, hy, hz = _seg_h(c_t, c_n, c_s, tx, ty, tz, ux, uy, uz, px, py, pz,
                            prm[seg(nseg, G_HW) + j], general)
        h2 = prm[seg(nseg, G_HMA) + j]
        fx = (hx + ten * tx) + bx + acc[j, 0]
        fy = (hy + ten * ty) + by + acc[j, 1]
        fz = (hz + ten * tz) + bz + acc[j, 2]
        acc[j, 0], acc[j, 1], acc[j, 2] = _node_acc(
            fx, fy, fz, t1x, t1y, t1z, h1, tx, ty, tz, h2, prm[node(nseg, N_IA) + j],
            prm[node(nseg, N_E1) + j], prm[node(nseg, N_E2) + j])
        bx = hx - ten * tx
        by = hy - ten * ty
        bz = hz - ten * tz
        t1x = tx
        t1y = ty
        t1z = tz
        h1 = h2
    return eps_max


@njit(inline="always", python=True)  # a one-line wrapper: no dispatcher of its own
def rhs_of(r, v, prm, acc, tension, profile, arc):
    """Accelerations of the free nodes 0..N-1 (m/s^2) into acc (n, 3); segment tensions (N)
    into tension (N,).  r, v: (N+1, 3) node positions (m) and velocities (m/s), node N on the
    vehicle.  Returns the largest segment strain (-).

    The general laws for every line (the implicit stepper and the steady state call this from
    compiled code, where a choice on prm's value would compile both specializations; their
    cost is in the Jacobians and the linear algebra, not here).  RK4 chooses the
    constant-coefficient specialization in Python (law_arg).  profile, arc: the choices
    profile_arg and arc_arg (``variant``) made once in Python and passed down, so that a line
    with a uniform current and the chord drag point compiles neither the profile's lookup
    nor the arc's stencil (as RK4 does).  None, or the line's packing the choice was made
    on: the current profile (I_NCUR and its table) and the drag point (I_ARC, G_A0..G_A3)
    are read from it, and prm may be its soft copy (lumped/implicit.py soft_params) or
    carry the winch's top segment (lumped/winch.py apply): neither touches those fields.
    With an array the current is its profile if it has one (a run-time test on I_NCUR;
    uniform: the header's) and the drag point its I_ARC's (a run-time test): with None the
    same numbers, bit for bit."""
    return _rhs(r, v, prm, acc, tension, prm, profile, arc)


def variant(prm) -> tuple:
    """(profile, arc) of rhs_of and the implicit kernels for prm: profile_arg, arc_arg."""
    return profile_arg(prm), arc_arg(prm)


def rhs(r, v, prm, acc, tension):
    """rhs_of with the profile and arc chosen from prm (variant): for Python callers."""
    return _rhs(r, v, prm, acc, tension, prm, profile_arg(prm), arc_arg(prm))


# ----------------------------------------------------------------------------- SoA path
# run_block's path up to MAX_SOA_SEGMENTS segments.  The state, the RK4 stage state and sums,
# the accelerations, the per-segment work rows and the line's per-segment and per-node
# properties (copied from prm once per block) all live in ONE flat array B, row k at
# B[k * S : k * S + S] with the row length S a compile-time constant.  Every loop below then
# has no loop-carried state and only constant distances between the rows it reads and writes,
# so LLVM vectorizes it with no run-time alias checks (with separate arrays those checks made
# it stay scalar below ~45 segments); error_model="numpy" lets 1/L not raise, so the loops
# have no early exit.  The loops call the same inlined pieces as rhs: for constant
# coefficients one segment loop (_segments_soa); else three (_geometry_soa, _laws_soa calling
# steady/forces.py per segment, _drag_soa).  Point bodies: _points_soa; nodes: _nodes_soa.

#: row length of the SoA block (elements); S - 1 is the most segments the SoA path takes.
#: Not a multiple of 4 KiB / 8: rows start in different L1 sets (no 4K aliasing).
S = 1032
MAX_SOA_SEGMENTS = S - 1
# row offsets (elements) in the SoA block: state X (r then v), stage state Y, stage sums K (k_r
# then k_v), accelerations A, segment work W (tension, strain, tangent, half drag - weight),
# the general laws' rows W_VT .. W_CS, the line's properties P (per segment: 1/L0, EA,
# c_int/L0, half wet weight, half added mass, constant-law K_N, K_T; per node: 1/a, a - h1, a - h2), the
# point loads F (per node; zero where there is no point body), with a current profile the
# current at each segment's drag point C (m/s, _currents_soa; unused for a uniform current)
# and, with the arc drag point (arc_arg), each segment's drag-point velocity (m/s) and height
# (m) U (_arc_points_soa) from the stencil weights P_A (packing G_A0..G_A3; unused for chord)
X_RX, X_RY, X_RZ, X_VX, X_VY, X_VZ = (k * S for k in range(6))
Y_RX, Y_RY, Y_RZ, Y_VX, Y_VY, Y_VZ = (k * S for k in range(6, 12))
K_RX, K_RY, K_RZ, K_VX, K_VY, K_VZ = (k * S for k in range(12, 18))
A_X, A_Y, A_Z = (k * S for k in range(18, 21))
W_TEN, W_EPS, W_TX, W_TY, W_TZ, W_HX, W_HY, W_HZ = (k * S for k in range(21, 29))
W_VT, W_VN, W_L, W_CT, W_CN, W_CS = (k * S for k in range(29, 35))
P_IL0, P_EA, P_CL, P_HW, P_HMA, P_KN, P_KT = (k * S for k in range(35, 42))
P_IA, P_E1, P_E2 = (k * S for k in range(42, 45))
F_X, F_Y, F_Z = (k * S for k in range(45, 48))
C_X, C_Y, C_Z = (k * S for k in range(48, 51))
U_X, U_Y, U_Z, U_H = (k * S for k in range(51, 55))
P_A0, P_A1, P_A2, P_A3 = (k * S for k in range(55, 59))
N_ROWS = 59
#: prm's per-segment fields copied into the P rows (in that order), then the node constants
_P_FIELDS = (G_IL0, G_EA, G_CL, G_HW, G_HMA, G_KN, G_KT)
_N_FIELDS = (N_IA, N_E1, N_E2)


@njit
def _load_params_soa(nseg, B, prm):
    """The line's per-segment and per-node properties from prm into the P rows."""
    for k in range(len(_P_FIELDS)):
        o = seg(nseg, _P_FIELDS[k])
        for j in range(nseg):
            B[P_IL0 + k * S + j] = prm[o + j]
    for k in range(len(_N_FIELDS)):
        o = node(nseg, _N_FIELDS[k])
        for j in range(nseg):
            B[P_IA + k * S + j] = prm[o + j]


@njit(inline="always")
def _drag_point_soa(arc, B, j):
    """_drag_point of segment j of the stage state Y: the chord midpoint for arc None
    (compiled away), else the U rows (_arc_points_soa)."""
    if arc is None:
        return (0.5 * (B[Y_VX + j] + B[Y_VX + j + 1]), 0.5 * (B[Y_VY + j] + B[Y_VY + j + 1]),
                0.5 * (B[Y_VZ + j] + B[Y_VZ + j + 1]), 0.5 * (B[Y_RY + j] + B[Y_RY + j + 1]))
    return B[U_X + j], B[U_Y + j], B[U_Z + j], B[U_H + j]


@njit(inline="always", error_model="numpy")
def _seg_geom_soa(B, j, cx, cy, cz, arc=None):
    """_seg_geom of segment j of the stage state Y, in the current (cx, cy, cz) (m/s), with
    its drag point's velocity (_drag_point_soa)."""
    mx, my, mz, _ = _drag_point_soa(arc, B, j)
    return _seg_geom(B[Y_RX + j], B[Y_RY + j], B[Y_RZ + j], B[Y_RX + j + 1], B[Y_RY + j + 1],
                     B[Y_RZ + j + 1], B[Y_VX + j], B[Y_VY + j], B[Y_VZ + j], B[Y_VX + j + 1],
                     B[Y_VY + j + 1], B[Y_VZ + j + 1], mx, my, mz, B[P_IL0 + j], B[P_EA + j],
                     B[P_CL + j], cx, cy, cz)


@njit
def _load_arc_soa(nseg, B, prm):
    """The drag-point stencil's weights (packing G_A0..G_A3) from prm into the P_A rows."""
    for k in range(4):
        o = seg(nseg, G_A0 + k)
        for j in range(nseg):
            B[P_A0 + k * S + j] = prm[o + j]


@njit(inline="always", error_model="numpy")
def _arc_point_soa(B, j, jm, jp):
    """Segment j's arc midpoint velocity and height into the U rows (nodes jm, j, j+1, jp)."""
    w0 = B[P_A0 + j]
    w1 = B[P_A1 + j]
    w2 = B[P_A2 + j]
    w3 = B[P_A3 + j]
    B[U_X + j] = (w0 * B[Y_VX + jm] + w1 * B[Y_VX + j]) + (w2 * B[Y_VX + j + 1]
                                                          + w3 * B[Y_VX + jp])
    B[U_Y + j] = (w0 * B[Y_VY + jm] + w1 * B[Y_VY + j]) + (w2 * B[Y_VY + j + 1]
                                                          + w3 * B[Y_VY + jp])
    B[U_Z + j] = (w0 * B[Y_VZ + jm] + w1 * B[Y_VZ + j]) + (w2 * B[Y_VZ + j + 1]
                                                          + w3 * B[Y_VZ + jp])
    B[U_H + j] = (w0 * B[Y_RY + jm] + w1 * B[Y_RY + j]) + (w2 * B[Y_RY + j + 1]
                                                          + w3 * B[Y_RY + jp])


@njit(error_model="numpy")
def _arc_points_soa(nseg, B):
    """Every segment's arc midpoint (_arc_point's numbers) of the stage state Y into the U
    rows: the inner segments in one vectorized loop, the two end ones with their indices
    clamped at the line's ends (weight 0 there)."""
    for j in range(1, nseg - 1):
        _arc_point_soa(B, j, j - 1, j + 2)
    _arc_point_soa(B, 0, 0, min(2, nseg))
    if nseg > 1:
        _arc_point_soa(B, nseg - 1, nseg - 2, nseg)


@njit
def _currents_soa(nseg, B, prm, arc=None):
    """A current profile (prm's table) at each segment's drag point depth of the stage state
    Y into the C rows (a scalar pass: the table lookup branches), so that the segment passes
    after it read rows and stay vectorized."""
    cx = prm[I_CURX]
    cy = prm[I_CURY]
    cz = prm[I_CURZ]
    for j in range(nseg):
        _, _, _, yd = _drag_point_soa(arc, B, j)
        fx, fy, fz = _flow(prm, yd, cx, cy, cz)
        B[C_X + j] = fx
        B[C_Y + j] = fy
        B[C_Z + j] = fz


@njit(inline="always")
def _seg_flow_soa(profile, B, j, cx, cy, cz):
    """The current (m/s) at segment j: the uniform (cx, cy, cz) for profile None (compiled
    away), else the C rows (_currents_soa)."""
    if profile is None:
        return cx, cy, cz
    return B[C_X + j], B[C_Y + j], B[C_Z + j]


@njit(error_model="numpy")
def _segments_soa(nseg, B, prm, profile=None, arc=None):
    """Constant coefficients: per segment j of the stage state Y into the W rows: tension T
    (N), strain (-), unit tangent tau and H (N, _seg_h).  profile, arc: as _rhs's."""
    if arc is not None:
        _arc_points_soa(nseg, B)
    if profile is not None:
        _currents_soa(nseg, B, prm, arc)
    cx = prm[I_CURX]
    cy = prm[I_CURY]
    cz = prm[I_CURZ]
    for j in range(nseg):
        fx, fy, fz = _seg_flow_soa(profile, B, j, cx, cy, cz)
        L, tx, ty, tz, eps, ten, ux, uy, uz, vt, px, py, pz = _seg_geom_soa(B, j, fx, fy, fz,
                                                                            arc)
        vn = math.sqrt(px * px + py * py + pz * pz)
        c_t, c_n, c_s = _seg_coeffs(L, vt, vn, B[P_KN + j], B[P_KT + j], prm, nseg, j, None)
        hx, hy, hz = _seg_h(c_t, c_n, c_s, tx, ty, tz, ux, uy, uz, px, py, pz, B[P_HW + j],
                            None)
        B[W_TEN + j] = ten
        B[W_EPS + j] = eps
        B[W_TX + j] = tx
        B[W_TY + j] = ty
        B[W_TZ + j] = tz
        B[W_HX + j] = hx
        B[W_HY + j] = hy
        B[W_HZ + j] = hz


@njit(error_model="numpy")
def _geometry_soa(nseg, B, prm, profile=None, arc=None):
    """General laws, pass 1 (vectorized): tension, strain, tangent, stretched length L (m),
    V_t (signed) and V_n = |V_perp| (m/s), Eq. (21).  A profile: into the C rows first, read
    again by _drag_soa; the arc drag point: into the U rows first, likewise."""
    if arc is not None:
        _arc_points_soa(nseg, B)
    if profile is not None:
        _currents_soa(nseg, B, prm, arc)
    cx = prm[I_CURX]
    cy = prm[I_CURY]
    cz = prm[I_CURZ]
    for j in range(nseg):
        fx, fy, fz = _seg_flow_soa(profile, B, j, cx, cy, cz)
        L, tx, ty, tz, eps, ten, ux, uy, uz, vt, px, py, pz = _seg_geom_soa(B, j, fx, fy, fz,
                                                                            arc)
        B[W_TEN + j] = ten
        B[W_EPS + j] = eps
        B[W_TX + j] = tx
        B[W_TY + j] = ty
        B[W_TZ + j] = tz
        B[W_VT + j] = vt
        B[W_VN + j] = math.sqrt(px * px + py * py + pz * pz)
        B[W_L + j] = L


@njit
def _laws_soa(nseg, B, prm):
    """General laws, pass 2 (scalar: the laws branch on Re_n and call log / pow): _seg_coeffs
    per segment into the W_CT, W_CN, W_CS rows."""
    for j in range(nseg):
        c_t, c_n, c_s = _seg_coeffs(B[W_L + j], B[W_VT + j], B[W_VN + j], 0.0, 0.0, prm, nseg,
                                    j, prm)
        B[W_CT + j] = c_t
        B[W_CN + j] = c_n
        B[W_CS + j] = c_s


@njit(error_model="numpy")
def _drag_soa(nseg, B, prm, profile=None, arc=None):
    """General laws, pass 3 (vectorized): H per segment (_seg_h) into the W_H rows."""
    cx = prm[I_CURX]
    cy = prm[I_CURY]
    cz = prm[I_CURZ]
    for j in range(nseg):
        fx, fy, fz = _seg_flow_soa(profile, B, j, cx, cy, cz)
        tx = B[W_TX + j]
        ty = B[W_TY + j]
        tz = B[W_TZ + j]
        mx, my, mz, _ = _drag_point_soa(arc, B, j)
        ux = mx - fx
        uy = my - fy
        uz = mz - fz
        vt = B[W_VT + j]
        hx, hy, hz = _seg_h(B[W_CT + j], B[W_CN + j], B[W_CS + j], tx, ty, tz, ux, uy, uz,
                            ux - vt * tx, uy - vt * ty, uz - vt * tz, B[P_HW + j], prm)
        B[W_HX + j] = hx
        B[W_HY + j] = hy
        B[W_HZ + j] = hz


@njit
def _points_soa(nseg, B, prm, profile=None):
    """Point bodies' loads (_point_loads at the stage velocity, in the current at the node's
    depth) into the F rows."""
    rho = prm[I_RHO]
    mu = prm[I_MU]
    cx = prm[I_CURX]
    cy = prm[I_CURY]
    cz = prm[I_CURZ]
    for k in range(int(prm[I_NBODY])):
        o = body(nseg, k)
        i = int(prm[o + B_NODE])
        fx, fy, fz = _flow(profile, B[Y_RY + i], cx, cy, cz)
        gx, gy, gz = _point_loads(B[Y_VX + i], B[Y_VY + i], B[Y_VZ + i], prm, o, rho, mu, fx,
                                  fy, fz)
        B[F_X + i] = gx
        B[F_Y + i] = gy
        B[F_Z + i] = gz


@njit(error_model="numpy")
def _nodes_soa(nseg, B, prm, profile=None):
    """Accelerations (m/s^2) of the free nodes into the A rows from the W, P and F rows
    (_node_acc; the end node has no lower segment: h1 = 0)."""
    _points_soa(nseg, B, prm, profile)
    for j in range(1, nseg):
        tx = B[W_TX + j]
        ty = B[W_TY + j]
        tz = B[W_TZ + j]
        t1x = B[W_TX + j - 1]
        t1y = B[W_TY + j - 1]
        t1z = B[W_TZ + j - 1]
        ten = B[W_TEN + j]
        ten1 = B[W_TEN + j - 1]
        fx = (B[W_HX + j] + ten * tx) + (B[W_HX + j - 1] - ten1 * t1x) + B[F_X + j]
        fy = (B[W_HY + j] + ten * ty) + (B[W_HY + j - 1] - ten1 * t1y) + B[F_Y + j]
        fz = (B[W_HZ + j] + ten * tz) + (B[W_HZ + j - 1] - ten1 * t1z) + B[F_Z + j]
        ax, ay, az = _node_acc(fx, fy, fz, t1x, t1y, t1z, B[P_HMA + j - 1], tx, ty, tz,
                               B[P_HMA + j], B[P_IA + j], B[P_E1 + j], B[P_E2 + j])
        B[A_X + j] = ax
        B[A_Y + j] = ay
        B[A_Z + j] = az
    tx = B[W_TX]
    ty = B[W_TY]
    tz = B[W_TZ]
    ten = B[W_TEN]
    fx = (B[W_HX] + ten * tx) + 0.0 + B[F_X]
    fy = (B[W_HY] + ten * ty) + 0.0 + B[F_Y]
    fz = (B[W_HZ] + ten * tz) + 0.0 + B[F_Z]
    ax, ay, az = _node_acc(fx, fy, fz, 0.0, 0.0, 0.0, 0.0, tx, ty, tz, B[P_HMA], B[P_IA],
                           B[P_E1], B[P_E2])
    B[A_X] = ax
    B[A_Y] = ay
    B[A_Z] = az


def _seg_soa(nseg, B, prm, general, profile=None, arc=None):
    """The segment pass of the SoA right-hand side.  In compiled code _seg_soa_typed picks the
    pass while typing; called from Python it runs the same compiled passes."""
    if general is None:
        _segments_soa(nseg, B, prm, profile, arc)
    else:
        _geometry_soa(nseg, B, prm, profile, arc)
        _laws_soa(nseg, B, prm)
        _drag_soa(nseg, B, prm, profile, arc)


@overload(_seg_soa, jit_options={"error_model": "numpy"})
def _seg_soa_typed(nseg, B, prm, general, profile=None, arc=None):
    """general None (constant coefficients): one vectorized loop; else (any array) geometry,
    laws, drag.  Chosen on the argument's type while typing, so a run compiles only the pass
    it uses (an `if general is None` is not pruned for an array argument).  profile: None
    (uniform current) or prm, passed on (_flow); arc: None (chord midpoint) or prm (the arc
    midpoint, _arc_points_soa), passed on."""
    if isinstance(general, types.NoneType):
        def impl(nseg, B, prm, general, profile=None, arc=None):
            _segments_soa(nseg, B, prm, profile, arc)
        return impl

    def impl(nseg, B, prm, general, profile=None, arc=None):
        _geometry_soa(nseg, B, prm, profile, arc)
        _laws_soa(nseg, B, prm)
        _drag_soa(nseg, B, prm, profile, arc)
    return impl


@njit(error_model="numpy")
def _strain_above(nseg, B, lim):
    bad = False
    for j in range(nseg):
        bad |= B[W_EPS + j] > lim
    return bad


def _no_winch(winch):
    """While typing: the winch argument is None (given, or left at its default)."""
    return isinstance(winch, (types.NoneType, types.Omitted)) or winch is None


def winch_soa(nseg, B, prm, winch, t):
    """The winch's state at time t (s) into prm and the SoA block's P rows of the top segment
    and node N-1 (lumped/winch.py apply); nothing for a line of fixed length (winch None)."""
    if winch is not None:
        _winch_soa_impl(nseg, B, prm, winch, t)


@njit
def _winch_soa_impl(nseg, B, prm, winch, t):
    WI.apply(prm, winch, t)
    j = nseg - 1
    B[P_IL0 + j] = prm[seg(nseg, G_IL0) + j]
    B[P_HW + j] = prm[seg(nseg, G_HW) + j]
    B[P_HMA + j] = prm[seg(nseg, G_HMA) + j]
    B[P_IA + j] = prm[node(nseg, N_IA) + j]
    B[P_E1 + j] = prm[node(nseg, N_E1) + j]
    B[P_E2 + j] = prm[node(nseg, N_E2) + j]


@overload(winch_soa)
def _winch_soa_typed(nseg, B, prm, winch, t):
    """Chosen on the winch argument's type while typing: a line of fixed length compiles no
    winch code at all."""
    if _no_winch(winch):
        def impl(nseg, B, prm, winch, t):
            pass
        return impl

    def impl(nseg, B, prm, winch, t):
        _winch_soa_impl(nseg, B, prm, winch, t)
    return impl


def thrust_soa(nseg, B, prm, winch):
    """After the segment pass: the top segment's tension on its strain rate (_top_tension)
    and the winch's momentum flux I_MDOT (v_d - v_{N-1}) (N; v_d the drum's cable velocity,
    _rhs) added to its H row (H of segment
    N-1 goes to node N-1 and to the prescribed vehicle node only); nothing for winch None."""
    if winch is not None:
        _thrust_soa_impl(nseg, B, prm)


@njit
def _thrust_soa_impl(nseg, B, prm):
    # the top segment's tension on its strain rate (_top_tension), then the momentum flux
    j = nseg - 1
    cx = prm[I_CURX]
    cy = prm[I_CURY]
    cz = prm[I_CURZ]
    L, tx, ty, tz, eps, ten, ux, uy, uz, vt, px, py, pz = _seg_geom_soa(B, j, cx, cy, cz)
    B[W_TEN + j] = _top_tension(L, tx, ty, tz, eps, B[Y_VX + j], B[Y_VY + j], B[Y_VZ + j],
                                B[Y_VX + j + 1], B[Y_VY + j + 1], B[Y_VZ + j + 1], prm, nseg,
                                prm[I_L0DOT])
    md = prm[I_MDOT]  # at the drum's cable velocity (_rhs)
    f = prm[I_L0DOT] * prm[seg(nseg, G_IL0) + j]
    B[W_HX + j] += md * ((B[Y_VX + nseg] - f * (B[Y_RX + nseg] - B[Y_RX + j])) - B[Y_VX + j])
    B[W_HY + j] += md * ((B[Y_VY + nseg] - f * (B[Y_RY + nseg] - B[Y_RY + j])) - B[Y_VY + j])
    B[W_HZ + j] += md * ((B[Y_VZ + nseg] - f * (B[Y_RZ + nseg] - B[Y_RZ + j])) - B[Y_VZ + j])


@overload(thrust_soa)
def _thrust_soa_typed(nseg, B, prm, winch):
    if _no_winch(winch):
        def impl(nseg, B, prm, winch):
            pass
        return impl

    def impl(nseg, B, prm, winch):
        _thrust_soa_impl(nseg, B, prm)
    return impl


def top_ratio(winch, t0, t1):
    """The top segment's unstretched length at t1 over that at t0 (s): 1.0 for winch None."""
    if winch is None:
        return 1.0
    return _top_ratio_impl(winch, t0, t1)


@njit
def _top_ratio_impl(winch, t0, t1):
    d0, _ = WI.deployed(winch, t0)
    d1, _ = WI.deployed(winch, t1)
    return (d1 - winch[WI.W_DFIX]) / (d0 - winch[WI.W_DFIX])


@overload(top_ratio)
def _top_ratio_typed(winch, t0, t1):
    if _no_winch(winch):
        def impl(winch, t0, t1):
            return 1.0
        return impl

    def impl(winch, t0, t1):
        return _top_ratio_impl(winch, t0, t1)
    return impl


def winch_kink(winch, t):
    """The next kink of the winch's schedule after t (s) (lumped/winch.py next_kink): inf
    for winch None."""
    if winch is None:
        return math.inf
    return WI.next_kink(winch, t)


@overload(winch_kink)
def _winch_kink_typed(winch, t):
    if _no_winch(winch):
        def impl(winch, t):
            return math.inf
        return impl

    def impl(winch, t):
        return WI.next_kink(winch, t)
    return impl


def winch_prm(prm, winch, t):
    """The winch's state at time t (s) into prm (lumped/winch.py apply); nothing for winch
    None (the (N+1, 3) loops and the implicit stepper)."""
    if winch is not None:
        WI.apply_at(prm, winch, t)


@overload(winch_prm)
def _winch_prm_typed(prm, winch, t):
    if _no_winch(winch):
        def impl(prm, winch, t):
            pass
        return impl

    def impl(prm, winch, t):
        WI.apply(prm, winch, t)
    return impl


@njit
def _put_vehicle_soa(n, vs, B, x_too):
    """The vehicle node n's position and velocity (vs[0:6]) into the stage state Y, and also
    into the state X if x_too."""
    B[Y_RX + n] = vs[0]
    B[Y_RY + n] = vs[1]
    B[Y_RZ + n] = vs[2]
    B[Y_VX + n] = vs[3]
    B[Y_VY + n] = vs[4]
    B[Y_VZ + n] = vs[5]
    if x_too:
        B[X_RX + n] = vs[0]
        B[X_RY + n] = vs[1]
        B[X_RZ + n] = vs[2]
        B[X_VX + n] = vs[3]
        B[X_VY + n] = vs[4]
        B[X_VZ + n] = vs[5]


@njit(error_model="numpy")
def _stage1(nseg, B, h):
    """After the first evaluation (Y = X): K = (v, a), Y = X + h (v, a)."""
    for i in range(nseg):
        vx = B[X_VX + i]
        vy = B[X_VY + i]
        vz = B[X_VZ + i]
        ax = B[A_X + i]
        ay = B[A_Y + i]
        az = B[A_Z + i]
        B[K_RX + i] = vx
        B[K_RY + i] = vy
        B[K_RZ + i] = vz
        B[K_VX + i] = ax
        B[K_VY + i] = ay
        B[K_VZ + i] = az
        B[Y_RX + i] = B[X_RX + i] + h * vx
        B[Y_RY + i] = B[X_RY + i] + h * vy
        B[Y_RZ + i] = B[X_RZ + i] + h * vz
        B[Y_VX + i] = B[X_VX + i] + h * ax
        B[Y_VY + i] = B[X_VY + i] + h * ay
        B[Y_VZ + i] = B[X_VZ + i] + h * az


@njit(error_model="numpy")
def _stage23(nseg, B, h):
    """After the second or third evaluation (at Y): K += 2 (v_Y, a), Y = X + h (v_Y, a)."""
    for i in range(nseg):
        vx = B[Y_VX + i]
        vy = B[Y_VY + i]
        vz = B[Y_VZ + i]
        ax = B[A_X + i]
        ay = B[A_Y + i]
        az = B[A_Z + i]
        B[K_RX + i] += 2.0 * vx
        B[K_RY + i] += 2.0 * vy
        B[K_RZ + i] += 2.0 * vz
        B[K_VX + i] += 2.0 * ax
        B[K_VY + i] += 2.0 * ay
        B[K_VZ + i] += 2.0 * az
        B[Y_RX + i] = B[X_RX + i] + h * vx
        B[Y_RY + i] = B[X_RY + i] + h * vy
        B[Y_RZ + i] = B[X_RZ + i] + h * vz
        B[Y_VX + i] = B[X_VX + i] + h * ax
        B[Y_VY + i] = B[X_VY + i] + h * ay
        B[Y_VZ + i] = B[X_VZ + i] + h * az


@njit(error_model="numpy")
def _finish(nseg, B, h6):
    """After the fourth evaluation: K += (v_Y, a); if every K is finite, X += h6 K and Y = X
    (the next step's first evaluation point) and return True; else leave X and return False."""
    bad = False
    for i in range(nseg):
        krx = B[K_RX + i] + B[Y_VX + i]
        kry = B[K_RY + i] + B[Y_VY + i]
        krz = B[K_RZ + i] + B[Y_VZ + i]
        kvx = B[K_VX + i] + B[A_X + i]
        kvy = B[K_VY + i] + B[A_Y + i]
        kvz = B[K_VZ + i] + B[A_Z + i]
        B[K_RX + i] = krx
        B[K_RY + i] = kry
        B[K_RZ + i] = krz
        B[K_VX + i] = kvx
        B[K_VY + i] = kvy
        B[K_VZ + i] = kvz
        s = (krx + kvx) + (kry + kvy) + (krz + kvz)
        bad |= (s - s) != 0.0
    if bad:
        return False
    for i in range(nseg):
        rx = B[X_RX + i] + h6 * B[K_RX + i]
        ry = B[X_RY + i] + h6 * B[K_RY + i]
        rz = B[X_RZ + i] + h6 * B[K_RZ + i]
        vx = B[X_VX + i] + h6 * B[K_VX + i]
        vy = B[X_VY + i] + h6 * B[K_VY + i]
        vz = B[X_VZ + i] + h6 * B[K_VZ + i]
        B[X_RX + i] = rx
        B[X_RY + i] = ry
        B[X_RZ + i] = rz
        B[X_VX + i] = vx
        B[X_VY + i] = vy
        B[X_VZ + i] = vz
        B[Y_RX + i] = rx
        B[Y_RY + i] = ry
        B[Y_RZ + i] = rz
        B[Y_VX + i] = vx
        B[Y_VY + i] = vy
        B[Y_VZ + i] = vz
    return True




@njit(nogil=True)  # the GIL is released: a sink's writer thread runs meanwhile
def _run_block_soa(r, v, t_origin, step0, nsteps, dt, k_out, prm, pieces, table, y0,
                   out_r, out_v, out_ten, out_step, general, profile=None, winch=None,
                   arc=None):
    """run_block on the SoA block (at most MAX_SOA_SEGMENTS segments): the same steps and
    stage order as _run_block_general.  general: None for simple_laws, else any array (see
    _seg_soa); profile: None for a uniform current, else prm (profile_arg); winch: None
    (fixed length) or lumped/winch.py's array (prm is then updated in place at every stage
    time); arc: None for the chord midpoint's drag, else prm (arc_arg)."""
    n = r.shape[0]
    nseg = n - 1
    B = np.zeros(N_ROWS * S)
    _load_params_soa(nseg, B, prm)
    if arc is not None:
        _load_arc_soa(nseg, B, prm)
    for i in range(n):
        B[X_RX + i] = r[i, 0]
        B[X_RY + i] = r[i, 1]
        B[X_RZ + i] = r[i, 2]
        B[X_VX + i] = v[i, 0]
        B[X_VY + i] = v[i, 1]
        B[X_VZ + i] = v[i, 2]
        B[Y_RX + i] = r[i, 0]
        B[Y_RY + i] = r[i, 1]
        B[Y_RZ + i] = r[i, 2]
        B[Y_VX + i] = v[i, 0]
        B[Y_VY + i] = v[i, 1]
        B[Y_VZ + i] = v[i, 2]
    vst = np.empty(10)
    vsh = np.empty(10)
    vs1 = np.empty(10)
    h = dt
    h2 = 0.5 * dt
    h6 = dt / 6.0
    lim = prm[I_STRETCH]
    nsamp = 0
    code = 0
    done = 0
    for k in range(nsteps):
        step = step0 + k
        t = t_origin + step * dt
        th = t_origin + (step + 0.5) * dt
        t1 = t_origin + (step + 1) * dt
        # stage 1 at X (Y = X; the vehicle node is at t: set at the end of the previous step)
        if k == 0:
            vehicle_state(pieces, table, y0, t, vst)
            _put_vehicle_soa(nseg, vst, B, True)
            winch_soa(nseg, B, prm, winch, t)
        vehicle_state(pieces, table, y0, th, vsh)  # stages 2 and 3 share t + dt/2
        vehicle_state(pieces, table, y0, t1, vs1)  # stage 4 and the step's end share t + dt
        _seg_soa(nseg, B, prm, general, profile, arc)
        thrust_soa(nseg, B, prm, winch)
        if _strain_above(nseg, B, lim):
            code = BLOWUP_STRETCH
            break
        _nodes_soa(nseg, B, prm, profile)
        _stage1(nseg, B, h2)
        # stage 2
        _put_vehicle_soa(nseg, vsh, B, False)
        winch_soa(nseg, B, prm, winch, th)
        _seg_soa(nseg, B, prm, general, profile, arc)
        thrust_soa(nseg, B, prm, winch)
        _nodes_soa(nseg, B, prm, profile)
        _stage23(nseg, B, h2)
        # stage 3
        _seg_soa(nseg, B, prm, general, profile, arc)
        thrust_soa(nseg, B, prm, winch)
        _nodes_soa(nseg, B, prm, profile)
        _stage23(nseg, B, h)
        # stage 4
        _put_vehicle_soa(nseg, vs1, B, False)
        winch_soa(nseg, B, prm, winch, t1)
        _seg_soa(nseg, B, prm, general, profile, arc)
        thrust_soa(nseg, B, prm, winch)
        _nodes_soa(nseg, B, prm, profile)
        if not _finish(nseg, B, h6):
            code = BLOWUP_NAN
            break
        _put_vehicle_soa(nseg, vs1, B, True)
        done += 1
        if (step + 1) % k_out == 0:
            if nsamp < out_r.shape[0]:
                _seg_soa(nseg, B, prm, general, profile, arc)
                thrust_soa(nseg, B, prm, winch)  # the top tension on its strain rate
                for i in range(n):
                    out_r[nsamp, i, 0] = B[X_RX + i]
                    out_r[nsamp, i, 1] = B[X_RY + i]
                    out_r[nsamp, i, 2] = B[X_RZ + i]
                    out_v[nsamp, i, 0] = B[X_VX + i]
                    out_v[nsamp, i, 1] = B[X_VY + i]
                    out_v[nsamp, i, 2] = B[X_VZ + i]
                for i in range(nseg):
                    out_ten[nsamp, i] = B[W_TEN + i]
                out_step[nsamp] = step + 1
                nsamp += 1
    for i in range(n):
        r[i, 0] = B[X_RX + i]
        r[i, 1] = B[X_RY + i]
        r[i, 2] = B[X_RZ + i]
        v[i, 0] = B[X_VX + i]
        v[i, 1] = B[X_VY + i]
        v[i, 2] = B[X_VZ + i]
    return code, done, nsamp


@njit
def _put_vehicle(vs, r, v):
    n = r.shape[0] - 1
    r[n, 0] = vs[0]
    r[n, 1] = vs[1]
    r[n, 2] = vs[2]
    v[n, 0] = vs[3]
    v[n, 1] = vs[4]
    v[n, 2] = vs[5]


@njit
def _set_vehicle(pieces, table, y0, t, r, v, vs):
    vehicle_state(pieces, table, y0, t, vs)
    n = r.shape[0] - 1
    r[n, 0] = vs[0]
    r[n, 1] = vs[1]
    r[n, 2] = vs[2]
    v[n, 0] = vs[3]
    v[n, 1] = vs[4]
    v[n, 2] = vs[5]


# ----------------------------------------------------------------------------- subnormals
# A cable started exactly at rest (initial = "hanging", v = 0) gets velocities that fall off
# super-exponentially ahead of each wave front (every RK4 stage couples only neighbours):
# values like 1e-160 m/s whose squares are subnormal.  x86 handles subnormal operands and
# results in microcode, ~100 cycles each: at N >= 140 this tripled the cost of a step for the
# first seconds of such a run.  run_block therefore sets the x86 MXCSR flush-to-zero and
# denormals-are-zero bits (FTZ, DAZ) for its own duration and restores them: values below
# 2.2e-308 (in any unit here: far below the round-off of every state variable) become 0; every
# other operation is unchanged IEEE arithmetic.  Other CPUs: left as they are.
_MXCSR_FTZ_DAZ = 0x8040
_X86 = platform.machine().lower() in ("x86_64", "amd64", "i386", "i686", "x86")


def _mxcsr_codegen(name):
    def codegen(context, builder, signature, args):
        i32 = ir.IntType(32)
        slot = builder.alloca(i32)
        if args:
            builder.store(args[0], slot)
        fnty = ir.FunctionType(ir.VoidType(), [ir.PointerType(ir.IntType(8))])
        fn = builder.module.declare_intrinsic(name, fnty=fnty)
        builder.call(fn, [builder.bitcast(slot, ir.PointerType(ir.IntType(8)))])
        if args:
            return context.get_dummy_value()
        return builder.load(slot)
    return codegen


@intrinsic
def _stmxcsr(typingctx):
    return types.uint32(), _mxcsr_codegen("llvm.x86.sse.stmxcsr")


@intrinsic
def _ldmxcsr(typingctx, value):
    return types.void(types.uint32), _mxcsr_codegen("llvm.x86.sse.ldmxcsr")


@njit
def get_mxcsr():
    """The calling thread's x86 MXCSR register (x86 only)."""
    return _stmxcsr()


@njit
def set_mxcsr(value):
    """Load value into the calling thread's x86 MXCSR register (x86 only)."""
    _ldmxcsr(np.uint32(value))



def run_block(r, v, t_origin, step0, nsteps, dt, k_out, prm, pieces, table, y0,
              out_r, out_v, out_ten, out_step, winch=None):
    """Advance (r, v) in place by up to nsteps RK4 steps of dt (s) from global step step0
    (t = t_origin + step * dt, so a restart reproduces the times bit for bit).

    After every global step that is a multiple of k_out a sample (positions, velocities,
    tensions, step number) is written to out_*.  Stops early on a blow-up: a non-finite state
    (code 1) or a segment strain above prm[I_STRETCH] (code 2); the state is then the last good
    one.  Returns (code, steps done, samples written).

    Up to MAX_SOA_SEGMENTS segments the steps run on a structure-of-arrays block whose passes
    LLVM vectorizes (_run_block_soa; for constant-coefficient laws, simple_laws, the whole
    right-hand side, else all but the force laws themselves); beyond, on the (N+1, 3) arrays
    (_run_block_general).  Same steps and stages: results equal up to round-off.  The choice
    is made here, in Python, so that a run compiles only the path it uses.  On x86 the block
    runs with subnormals flushed to zero (see the "subnormals" comment above).

    winch: None for a line of fixed length (no winch code is compiled in), else the array of
    lumped/winch.py: the top segment follows the winch at every stage time, and prm (the
    caller's, updated in place) ends at the block end's winch state."""
    old = get_mxcsr() if _X86 else None
    if old is not None:
        set_mxcsr(old | _MXCSR_FTZ_DAZ)
    try:
        if r.shape[0] - 1 <= MAX_SOA_SEGMENTS:
            return _run_block_soa(r, v, t_origin, step0, nsteps, dt, k_out, prm, pieces, table,
                                  y0, out_r, out_v, out_ten, out_step, law_arg(prm),
                                  profile_arg(prm), winch, arc_arg(prm))
        return _run_block_general(r, v, t_origin, step0, nsteps, dt, k_out, prm, pieces,
                                  table, y0, out_r, out_v, out_ten, out_step, law_arg(prm),
                                  profile_arg(prm), winch, arc_arg(prm))
    finally:
        if old is not None:
            set_mxcsr(old)


@njit(nogil=True)  # the GIL is released: a sink's writer thread runs meanwhile
def _run_block_general(r, v, t_origin, step0, nsteps, dt, k_out, prm, pieces, table, y0,
                       out_r, out_v, out_ten, out_step, general, profile=None, winch=None,
                       arc=None):
    """run_block on the (N+1, 3) arrays (_rhs; general, profile, arc: as law_arg,
    profile_arg, arc_arg give them; winch as _run_block_soa)."""
    n = r.shape[0]
    nseg = n - 1
    rs = np.empty_like(r)
    vs_ = np.empty_like(v)
    kr = np.empty_like(r)
    kv = np.empty_like(v)
    acc = np.empty_like(r)
    ten = np.empty(nseg)
    vst = np.empty(10)
    vsh = np.empty(10)
    vs1 = np.empty(10)
    h = dt
    h2 = 0.5 * dt
    h6 = dt / 6.0
    lim = prm[I_STRETCH]
    nsamp = 0
    code = 0
    done = 0
    for k in range(nsteps):
        step = step0 + k
        t = t_origin + step * dt
        th = t_origin + (step + 0.5) * dt
        t1 = t_origin + (step + 1) * dt
        # stage 1 (the vehicle node is already at t: set at the end of the previous step)
        if k == 0:
            _set_vehicle(pieces, table, y0, t, r, v, vst)
            winch_prm(prm, winch, t)
        vehicle_state(pieces, table, y0, th, vsh)  # stages 2 and 3 share t + dt/2
        vehicle_state(pieces, table, y0, t1, vs1)  # stage 4 and the step's end share t + dt
        emax = _rhs(r, v, prm, acc, ten, general, profile, arc)
        if emax > lim:
            code = BLOWUP_STRETCH
            break
        for i in range(nseg):
            for c in range(3):
                kr[i, c] = v[i, c]
                kv[i, c] = acc[i, c]
                rs[i, c] = r[i, c] + h2 * v[i, c]
                vs_[i, c] = v[i, c] + h2 * acc[i, c]
        # stage 2
        _put_vehicle(vsh, rs, vs_)
        winch_prm(prm, winch, th)
        _rhs(rs, vs_, prm, acc, ten, general, profile, arc)
        for i in range(nseg):
            for c in range(3):
                kr[i, c] += 2.0 * vs_[i, c]
                kv[i, c] += 2.0 * acc[i, c]
                rs[i, c] = r[i, c] + h2 * vs_[i, c]
                vs_[i, c] = v[i, c] + h2 * acc[i, c]
        # stage 3
        _put_vehicle(vsh, rs, vs_)
        _rhs(rs, vs_, prm, acc, ten, general, profile, arc)
        for i in range(nseg):
            for c in range(3):
                kr[i, c] += 2.0 * vs_[i, c]
                kv[i, c] += 2.0 * acc[i, c]
                rs[i, c] = r[i, c] + h * vs_[i, c]
                vs_[i, c] = v[i, c] + h * acc[i, c]
        # stage 4
        _put_vehicle(vs1, rs, vs_)
        winch_prm(prm, winch, t1)
        _rhs(rs, vs_, prm, acc, ten, general, profile, arc)
        chk = 0.0
        for i in range(nseg):
            for c in range(3):
                kr[i, c] += vs_[i, c]
                kv[i, c] += acc[i, c]
                chk += kr[i, c] + kv[i, c]
        if not math.isfinite(chk):
            code = BLOWUP_NAN
            break
        for i in range(nseg):
            for c in range(3):
                r[i, c] += h6 * kr[i, c]
                v[i, c] += h6 * kv[i, c]
        _put_vehicle(vs1, r, v)
        done += 1
        if (step + 1) % k_out == 0:
            if nsamp < out_r.shape[0]:
                _rhs(r, v, prm, acc, ten, general, profile, arc)
                for i in range(n):
                    for c in range(3):
                        out_r[nsamp, i, c] = r[i, c]
                        out_v[nsamp, i, c] = v[i, c]
                for i in range(nseg):
                    out_ten[nsamp, i] = ten[i]
                out_step[nsamp] = step + 1
                nsamp += 1
    return code, done, nsamp


def tensions(r, v, prm, out):
    """Segment tensions (N) of a state into out (N,); returns the largest strain.  Through
    the specialization of _rhs that rhs_of (the steady state, the stability line, the
    implicit stepper) compiles for this line anyway (the general laws, prm's variant): the
    tensions and the strain do not depend on the drag laws or the current (_seg_geom,
    _top_tension), so they are the same numbers as the constant-coefficient specialization
    gives, without compiling it a second time."""
    acc = np.empty_like(r)
    return _rhs(r, v, prm, acc, out, prm, profile_arg(prm), arc_arg(prm))


@njit
def rhs_loop(r, v, prm, acc, ten, reps, profile, arc):
    """reps evaluations of the right-hand side (for the benchmark's ns per node per RHS;
    profile, arc: variant(prm))."""
    s = 0.0
    for _ in range(reps):
        s += rhs_of(r, v, prm, acc, ten, profile, arc)
    return s


@njit
def soa_rhs_loop(r, v, prm, reps, general, profile=None, arc=None):
    """reps evaluations of run_block's structure-of-arrays right-hand side on the state (r, v)
    (for the benchmark's ns per node per RHS; at most MAX_SOA_SEGMENTS segments; general:
    None for simple_laws, else prm, as run_block passes it; arc: as arc_arg)."""
    n = r.shape[0]
    nseg = n - 1
    B = np.zeros(N_ROWS * S)
    _load_params_soa(nseg, B, prm)
    if arc is not None:
        _load_arc_soa(nseg, B, prm)
    for i in range(n):
        B[Y_RX + i] = r[i, 0]
        B[Y_RY + i] = r[i, 1]
        B[Y_RZ + i] = r[i, 2]
        B[Y_VX + i] = v[i, 0]
        B[Y_VY + i] = v[i, 1]
        B[Y_VZ + i] = v[i, 2]
    s = 0.0
    for _ in range(reps):
        _seg_soa(nseg, B, prm, general, profile, arc)
        _nodes_soa(nseg, B, prm, profile)
        s += B[A_X]
    return s
