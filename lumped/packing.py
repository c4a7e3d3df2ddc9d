"""The one packing of a discretized line for the lumped kernels (lumped/kernel.py,
lumped/implicit.py, lumped/equilibrium.py): one flat float64 vector ``prm``.

A line of ``N`` segments (segment ``j`` joins nodes ``j`` and ``j + 1``; node 0 is the end
body, node ``N`` is on the vehicle) with per-segment properties (sections may differ) and
point bodies at nodes (the end body at node 0, in-line bodies at interior nodes).

Layout of ``prm`` (SI; ``n = N``, ``nb`` point bodies).  Header, ``prm[0 : N_HDR]``:

=============  =======  =========================================================
index          unit     meaning
=============  =======  =========================================================
I_NSEG         -        N, the number of segments
I_RHO          kg/m^3   fluid density
I_MU           Pa s     fluid dynamic viscosity
I_CURX..Z      m/s      uniform current (inertial frame)
I_STRETCH      -        a segment strain above this is a blow-up
I_SIMPLE       -        1.0: every segment has constant-coefficient laws (constant
                        C_D, quadratic tangential drag, no side force), else 0.0
I_NBODY        -        nb, the number of point bodies
I_LREF         m        mean unstretched segment length (scale of finite differences)
I_NCUR         -        k, rows of the current's profile (0: the uniform I_CURX..Z)
I_MDOT         kg/s     cable mass the top free node N-1 gains per second from the winch
                        (lumped/winch.py; 0 for a line of fixed length): it feels the
                        momentum flux I_MDOT (v_d - v_{N-1}), v_d the drum's cable
                        velocity v_N - I_L0DOT (r_N - r_{N-1}) / L0_top
I_L0DOT        m/s      rate of change of the top segment's unstretched length (the winch's
                        dD/dt; 0 for a fixed line): its Kelvin-Voigt damping acts on the
                        strain rate, (dL/dt - (L / L0) dL0/dt) / L0 (lumped/kernel.py)
I_ARC          -        1.0: a segment's drag is evaluated at its arc midpoint (the G_A0..G_A3
                        stencil, lumped.drag_point = 'arc'); 0.0: at its chord midpoint
                        (v_j + v_{j+1}) / 2, the default
=============  =======  =========================================================

Per segment, field-major: field ``f`` of segment ``j`` is ``prm[seg(n, f) + j]``
(``seg(n, f) = N_HDR + f n``), built from the discretization (L0, EA, c_int) and the
physical description's record of the segment's section (steady/description.py S_*, the
packing the steady solver reads too); the point bodies below from its body records (B_*):

=========  =======  ===============================================================
field      unit     meaning
=========  =======  ===============================================================
G_L0       m        unstretched length L0
G_IL0      1/m      1 / L0
G_EA       N        axial stiffness EA
G_CL       N s/m    internal damping per strain rate over L0: c_int / L0
G_HW       N        half the segment's wet weight, w L0 / 2 (Eq. 13), along -y
G_HMA      kg       half the segment's normal added mass, m_a L0 / 2 (Morison)
G_KN       kg/m^2   constant-law normal drag, halved: k_n / 2 (f_n = k_n V_n^2, Eq. 22;
                    steady/forces.py quadratic_drag_coefficients)
G_KT       kg/m^2   constant-law tangential drag, halved and signed: -k_t / 2
                    (f_t = -k_t V_t |V_t|, the Eq. 27 alternatives)
G_D        m        diameter
G_CDLAW    -        normal drag law code (steady/forces.py CD_*)
G_CD       -        constant normal C_D
G_CTLAW    -        tangential drag law code (CT_*)
G_CT       -        tangential coefficient C_t
G_KS       -        side-force coefficient K_s (Eq. 28)
G_LAY      -        lay sign (+1 left, -1 right, 0 circular)
G_A0..G_A3 -        drag-point stencil: weights of nodes j-1, j, j+1, j+2 for the
                    velocity (and height) at which segment j's drag is evaluated
                    (:func:`drag_stencil`; the chord midpoint's 0, 1/2, 1/2, 0 unless
                    I_ARC; a weight of a node beyond the line's ends is 0)
=========  =======  ===============================================================

Per free node ``i = 0 .. N-1``: ``prm[node(n, f) + i]`` (``node(n, f) = N_HDR +
N_SEG_FIELDS n + f n``):

=========  =======  ===============================================================
N_M        kg       the node's isotropic mass: half of each adjacent segment's m L0
                    plus the virtual mass (mass + added mass, Eq. 43) of a point
                    body at the node
N_IA       1/kg     1 / a, a = m + h1 + h2 (h1, h2: the G_HMA of the segments below
                    and above the node; h1 = 0 at the end body): the node mass
                    matrix's closed-form inverse (kernel._node_acc)
N_E1       kg       a - h1
N_E2       kg       a - h2
=========  =======  ===============================================================

Point bodies, record ``k = 0 .. nb-1`` at ``prm[body(n, k) + f]`` (``body(n, k) = N_HDR +
(N_SEG_FIELDS + N_NODE_FIELDS) n + N_BODY_FIELDS k``); record 0 is the end body (node 0):

=========  =======  ===============================================================
B_NODE     -        node index (0 for the end body)
B_W        N        wet weight (weight minus buoyancy, Eq. 44), along -y
B_LAW      -        drag law code (BODY_CD_*)
B_CDA      m^2      C_D times reference area (constant law)
B_DREF     m        reference diameter (sphere law, Re)
B_CLA      m^2      lift coefficient times area (lift downward, a depressor's)
=========  =======  ===============================================================

The current's profile, if k = prm[I_NCUR] > 0, at ``prm[cur_table(n, nb) + f k + i]``
(``cur_table(n, nb) = body(n, nb)``, after the point bodies), as steady/current.py packs it:
f = 0 depth of row i (m below the surface y = 0), f = 1 the inertial x component (m/s), f = 2
the inertial z component (m/s) (the current is horizontal).  The kernels take it at each
segment's midpoint depth and at each point body's depth (lumped/kernel.py).
"""

from __future__ import annotations

import numpy as np

from towline.jit import njit
from towline.steady import description as D
from towline.steady import forces as F

(I_NSEG, I_RHO, I_MU, I_CURX, I_CURY, I_CURZ, I_STRETCH, I_SIMPLE, I_NBODY,
 I_LREF, I_NCUR, I_MDOT, I_L0DOT, I_ARC) = range(14)
N_HDR = 14
(G_L0, G_IL0, G_EA, G_CL, G_HW, G_HMA, G_KN, G_KT, G_D, G_CDLAW, G_CD, G_CTLAW, G_CT, G_KS,
 G_LAY, G_A0, G_A1, G_A2, G_A3) = range(19)
N_SEG_FIELDS = 19
N_M, N_IA, N_E1, N_E2 = range(4)
N_NODE_FIELDS = 4
B_NODE, B_W, B_LAW, B_CDA, B_DREF, B_CLA = range(6)
N_BODY_FIELDS = 6


@njit(inline="always", python=True)
def seg(n, f):
    """Offset of per-segment field f (G_*) in prm for n segments."""
    return N_HDR + f * n


@njit(inline="always", python=True)
def node(n, f):
    """Offset of per-node field f (N_*) in prm for n segments."""
    return N_HDR + N_SEG_FIELDS * n + f * n


@njit(inline="always", python=True)
def body(n, k):
    """Offset of point body k's record in prm for n segments."""
    return N_HDR + (N_SEG_FIELDS + N_NODE_FIELDS) * n + N_BODY_FIELDS * k


@njit(inline="always", python=True)
def cur_table(n, nb):
    """Offset of the current's profile table in prm for n segments and nb point bodies."""
    return body(n, nb)


def seg_slice(prm, f):
    """prm's per-segment field f as a view (Python side)."""
    n = int(prm[I_NSEG])
    return prm[seg(n, f):seg(n, f) + n]


def node_slice(prm, f):
    n = int(prm[I_NSEG])
    return prm[node(n, f):node(n, f) + n]


def is_simple(cdlaw, ctlaw, ks, lay, rho, mu) -> bool:
    """Constant-coefficient laws on a segment: constant C_D, quadratic tangential drag and no
    side force (K_s = 0, circular, or no fluid)."""
    no_side = ks == 0.0 or lay == 0.0 or rho == 0.0 or mu == 0.0
    return bool(int(cdlaw) == F.CD_CONSTANT
                and int(ctlaw) in (F.CT_DIAMETER, F.CT_PERIMETER) and no_side)


def drag_stencil(L0, breaks) -> np.ndarray:
    """(N, 4) weights of nodes j-1, j, j+1, j+2 that give the velocity at segment j's ARC
    midpoint, s_j + L0_j / 2 in unstretched arc length s (m; node_arc_lengths), by Lagrange
    interpolation in s: the cubic through the four nodes ((-1, 9, 9, -1) / 16 for equal
    segments).  breaks: the nodes the line bends at (its ends 0 and N, section joints,
    in-line point bodies): no stencil crosses one.  A segment with only one node beyond it
    on one side takes the one-sided quadratic through j, j+1, j+2 (or j-1, j, j+1; (3, 6,
    -1) / 8 for equal segments); a segment alone between two breaks takes its chord
    midpoint (1/2, 1/2).  A chord's midpoint velocity is off the arc's by L0^2 v'' / 8
    (inside a turn: the drag of a circling line is evaluated too slow); the cubic's error is
    O(L0^4), the quadratic's O(L0^3), so the lumping error of the drag stays O(N^-2) with a
    smaller constant (the midpoint rule's own L0^2 f'' / 24)."""
    L0 = np.asarray(L0, dtype=float)
    n = L0.shape[0]
    s = np.concatenate([[0.0], np.cumsum(L0)])
    cut = sorted(set(int(b) for b in breaks) | {0, n})
    w = np.zeros((n, 4))
    for a, b in zip(cut[:-1], cut[1:]):
        for j in range(a, b):
            lo = j - 1 if j - 1 >= a else j  # a node beyond the segment below it, if any
            hi = j + 2 if j + 2 <= b else j + 1  # and above it
            nodes = range(lo, hi + 1)  # 4: the cubic, 3: a one-sided quadratic, 2: the chord
            sm = s[j] + 0.5 * L0[j]
            for i in nodes:
                li = 1.0
                for k in nodes:
                    if k != i:
                        li *= (sm - s[k]) / (s[i] - s[k])
                w[j, i - (j - 1)] = li
    return w


def pack(*, rho, mu, current, stretch_limit, L0, EA, c_int, sections, bodies,
         profile_table=None, drag_weights=None) -> np.ndarray:
    """The prm vector (layout in the module docstring) in SI from the physical description
    (steady/description.py): sections (N, N_S), each segment's section record (m, w, m_a, d,
    drag laws and coefficients, K_s, lay); bodies [(node, body record), ...] with the end body
    first (node 0); and the discretization's per-segment arrays (N,): L0 (m), EA (N), c_int
    (N s).  profile_table: the current's profile (steady/current.py Current.table in the
    inertial frame: depths, x, z), or None for the uniform current.  drag_weights: None (the
    chord midpoint, I_ARC = 0) or drag_stencil's (N, 4) weights (I_ARC = 1)."""
    L0, EA, c_int = (np.asarray(a, dtype=float) for a in (L0, EA, c_int))
    rec = np.asarray(sections, dtype=float)
    m, w, m_a, d, cdlaw, cd, ctlaw, ct, ks, lay = (
        rec[:, f].copy() for f in (D.S_M, D.S_W, D.S_MA, D.S_D, D.S_CDLAW, D.S_CD, D.S_CTLAW,
                                   D.S_CT, D.S_KS, D.S_LAY))
    n = L0.shape[0]
    if not bodies or int(bodies[0][0]) != 0:
        raise ValueError("the end body (node 0) comes first")
    nb = len(bodies)
    tab = np.zeros(0) if profile_table is None else np.asarray(profile_table, dtype=float)
    prm = np.zeros(N_HDR + (N_SEG_FIELDS + N_NODE_FIELDS) * n + N_BODY_FIELDS * nb
                   + tab.shape[0])
    prm[cur_table(n, nb):] = tab
    prm[I_NCUR] = tab.shape[0] // 3
    prm[I_NSEG] = n
    prm[I_RHO] = rho
    prm[I_MU] = mu
    prm[I_CURX], prm[I_CURY], prm[I_CURZ] = current
    prm[I_STRETCH] = stretch_limit
    prm[I_NBODY] = nb
    prm[I_LREF] = float(L0.sum()) / n
    simple = all(is_simple(cdlaw[j], ctlaw[j], ks[j], lay[j], rho, mu) for j in range(n))
    prm[I_SIMPLE] = 1.0 if simple else 0.0
    kq = [F.quadratic_drag_coefficients(d[j], rho, cd[j], int(ctlaw[j]), ct[j]) for j in range(n)]
    kn = np.array([0.5 * k[0] for k in kq])
    kt = np.array([-0.5 * k[1] for k in kq])
    fields = _length_fields(L0, c_int, w, m_a)
    fields.update({G_EA: EA, G_KN: kn, G_KT: kt, G_D: d, G_CDLAW: cdlaw, G_CD: cd,
                   G_CTLAW: ctlaw, G_CT: ct, G_KS: ks, G_LAY: lay})
    if drag_weights is None:
        aw = np.zeros((n, 4))
        aw[:, 1:3] = 0.5
    else:
        aw = np.asarray(drag_weights, dtype=float)
        prm[I_ARC] = 1.0
    for k, f in enumerate((G_A0, G_A1, G_A2, G_A3)):
        fields[f] = aw[:, k]
    for f, a in fields.items():
        prm[seg(n, f):seg(n, f) + n] = a
    nm = _node_masses(m, L0, bodies)
    for k, (nd, rb) in enumerate(bodies):
        wb, law, cda, dref, cla = (rb[f] for f in (D.B_W, D.B_LAW, D.B_CDA, D.B_DREF,
                                                   D.B_CLA))
        nd = int(nd)
        o = body(n, k)
        prm[o + B_NODE] = nd
        prm[o + B_W] = wb
        prm[o + B_LAW] = law
        prm[o + B_CDA] = cda
        prm[o + B_DREF] = dref
        prm[o + B_CLA] = cla
    _put_node_fields(prm, n, nm)
    return prm


def _length_fields(L0, c_int, w, m_a) -> dict:
    """The per-segment fields that follow the unstretched length L0 (m): {field: values}
    from c_int (N s), the wet weight w (N/m) and normal added mass m_a (kg/m) per length."""
    return {G_L0: L0, G_IL0: 1.0 / L0, G_CL: c_int / L0, G_HW: 0.5 * (w * L0),
            G_HMA: 0.5 * (m_a * L0)}


def _node_masses(m, L0, bodies) -> np.ndarray:
    """Each free node's mass (kg, (N,)): half of each adjacent segment's m L0 (m: kg/m) plus
    the virtual mass of the point bodies at it."""
    n = L0.shape[0]
    mseg = m * L0
    nm = np.zeros(n)
    nm += 0.5 * mseg  # lower half of segment j on node j
    nm[1:] += 0.5 * mseg[:-1]  # upper half of segment j - 1 on node j
    for k, (nd, rb) in enumerate(bodies):
        nd = int(nd)
        if not 0 <= nd < n:
            raise ValueError(f"point body {k} at node {nd} of {n}")
        nm[nd] += rb[D.B_M]
    return nm


def _put_node_fields(prm, n, nm) -> None:
    """The node fields N_M, N_IA, N_E1, N_E2 of prm (n segments, G_HMA set) from the node
    masses nm (kg)."""
    h2 = prm[seg(n, G_HMA):seg(n, G_HMA) + n]
    h1 = np.concatenate([[0.0], h2[:-1]])
    a = nm + (h1 + h2)
    for f, v in ((N_M, nm), (N_IA, 1.0 / a), (N_E1, a - h1), (N_E2, a - h2)):
        prm[node(n, f):node(n, f) + n] = v


def split_top(prm, L0, c_int, m, w, m_a, bodies) -> np.ndarray:
    """What pack() gives for the line of prm (n segments) with its top segment split in two
    of the same section (lumped/winch.py Line.split): L0, c_int, m, w, m_a the new line's
    (n + 1,) arrays as pack takes them (m, s, kg/m, N/m, kg/m), bodies its point bodies.
    The fields that do not follow the length are prm's (the new top's the old top's), and so
    are the length fields of the segments below the old top and the node fields of the nodes
    below node n-1 (their lengths did not change: pack's numbers); the two top segments' and
    nodes n-1 and n's are pack's arithmetic on the new arrays, in pack's order: the same
    numbers, without pack's work over the whole line (the winch splits the top at every node
    it puts in)."""
    n = int(prm[I_NSEG])
    n2 = n + 1
    L0 = np.asarray(L0, dtype=float)
    out = np.empty(prm.shape[0] + N_SEG_FIELDS + N_NODE_FIELDS)
    out[:N_HDR] = prm[:N_HDR]
    out[I_NSEG] = n2
    out[I_LREF] = float(L0.sum()) / n2
    out[I_MDOT] = out[I_L0DOT] = 0.0  # (pack's: the winch's state is applied after)
    old = prm[N_HDR:N_HDR + N_SEG_FIELDS * n].reshape(N_SEG_FIELDS, n)
    new = out[N_HDR:N_HDR + N_SEG_FIELDS * n2].reshape(N_SEG_FIELDS, n2)
    new[:, :n] = old
    new[:, n] = old[:, n - 1]
    k = n - 1  # the old top, now L_nom, and the new top above it
    for f, a in _length_fields(L0[k:], c_int[k:], w[k:], m_a[k:]).items():
        new[f, k:] = a
    # (offsets as node() and body() give them: a Python call each costs more than this)
    o1 = N_HDR + N_SEG_FIELDS * n  # node(n, 0)
    o2 = N_HDR + N_SEG_FIELDS * n2  # node(n2, 0)
    out[o2 + N_NODE_FIELDS * n2:] = prm[o1 + N_NODE_FIELDS * n:]  # body(., 0) on: the point
    # bodies and the current's table; nodes 0..n-2 as they were; n-1 and n: _node_masses and
    # _put_node_fields' arithmetic
    for f in range(N_NODE_FIELDS):
        out[o2 + f * n2:o2 + f * n2 + k] = prm[o1 + f * n:o1 + f * n + k]
    hma = new[G_HMA]
    for j in (k, n):
        nm = 0.5 * (m[j] * L0[j])
        if j > 0:
            nm += 0.5 * (m[j - 1] * L0[j - 1])
        for nd, rb in bodies:
            if int(nd) == j:
                nm += rb[D.B_M]
        h1 = hma[j - 1] if j > 0 else 0.0
        h2 = hma[j]
        a = nm + (h1 + h2)
        out[o2 + N_M * n2 + j] = nm
        out[o2 + N_IA * n2 + j] = 1.0 / a
        out[o2 + N_E1 * n2 + j] = a - h1
        out[o2 + N_E2 * n2 + j] = a - h2
    return out


def node_arc_lengths(prm) -> np.ndarray:
    """Unstretched arc length of every node from the body (m, (N+1,)): 0, then the
    cumulative segment lengths (i L0 exactly when all are equal)."""
    L0 = seg_slice(prm, G_L0)
    if np.all(L0 == L0[0]):
        return np.arange(L0.shape[0] + 1) * L0[0]
    return np.concatenate([[0.0], np.cumsum(L0)])

