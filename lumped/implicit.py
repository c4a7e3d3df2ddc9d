"""Implicit time stepping of the lumped-mass model (SI units), and the block-tridiagonal
linear algebra it shares with lumped/equilibrium.py.

Jacobian.  The accelerations of node i (lumped/kernel.py ``rhs``) depend only on nodes i-1, i,
i+1 (the two adjacent segments: tension, drag on the mean velocity, Morison added mass in the
node's 3x3 mass matrix).  So ``A_r = d acc / d r`` and ``A_v = d acc / d v`` are block
tridiagonal with 3x3 blocks.  They are computed by *colored finite differences on the existing
rhs*: nodes i = c (mod 3) are perturbed together (their influence rows never overlap), one
component at a time, i.e. 3 colors x 3 components = 9 rhs evaluations per matrix (18 for both),
whatever N.  Why not analytic: the rhs calls the steady solver's own force laws
(steady/forces.py: C_D(Re_n), tangential drag, side force, body drag) with their Reynolds-number
branches; differentiating all of them by hand (and keeping them in sync) is error-prone, while
the colored differences reuse exactly the rhs the RK4 stepper integrates, cost O(N), and are
accurate to ~1e-7 relative -- ample for Newton (the converged state is fixed by the residual,
not by the Jacobian) and for eigenvalues (checked against central differences in the tests).

Linear solves.  ``block_factor`` / ``block_solve``: block Thomas (block LU without pivoting
across blocks, 3x3 inverses by partial-pivoting Gauss-Jordan), O(N).  The Newton matrices
``I - d h A_v - (d h)^2 A_r`` are close to the identity plus a discrete Laplacian-like
stiffness, for which block elimination without pivoting is stable.

Stepper: TR-BDF2 (Bank et al. 1985; Hosea & Shampine 1996), an L-stable, stiffly accurate
second-order ESDIRK with gamma = 2 - sqrt(2) and the same Newton matrix in both implicit stages;
see ``run_trbdf2``.
"""

from __future__ import annotations

import math

import numpy as np

from towline.jit import njit

from . import kernel as K
from .kernel import rhs


# ----------------------------------------------------------------------------- 3x3 helpers
@njit
def inv3(a, out):
    """out = a^-1 for a 3x3 matrix (Gauss-Jordan with partial pivoting).  Returns False if
    singular."""
    m = np.empty((3, 6))
    for i in range(3):
        for j in range(3):
            m[i, j] = a[i, j]
            m[i, 3 + j] = 1.0 if i == j else 0.0
    for c in range(3):
        p = c
        best = abs(m[c, c])
        for i in range(c + 1, 3):
            if abs(m[i, c]) > best:
                best = abs(m[i, c])
                p = i
        if best == 0.0 or not math.isfinite(best):
            return False
        if p != c:
            for j in range(6):
                tmp = m[c, j]
                m[c, j] = m[p, j]
                m[p, j] = tmp
        piv = 1.0 / m[c, c]
        for j in range(6):
            m[c, j] *= piv
        for i in range(3):
            if i != c:
                f = m[i, c]
                if f != 0.0:
                    for j in range(6):
                        m[i, j] -= f * m[c, j]
    for i in range(3):
        for j in range(3):
            out[i, j] = m[i, 3 + j]
    return True


@njit
def block_factor(lo, di, up, sinv, cp):
    """Block Thomas factorization of the block-tridiagonal matrix with blocks lo[i] (row i,
    column i-1), di[i], up[i] (column i+1), i = 0..n-1 (lo[0], up[n-1] unused).

    Writes sinv[i] = S_i^-1 (S_i = di[i] - lo[i] cp[i-1]) and cp[i] = S_i^-1 up[i].
    Returns False if a pivot block is singular.  O(n)."""
    n = di.shape[0]
    s = np.empty((3, 3))
    for i in range(n):
        for a in range(3):
            for b in range(3):
                acc = di[i, a, b]
                if i > 0:
                    for k in range(3):
                        acc -= lo[i, a, k] * cp[i - 1, k, b]
                s[a, b] = acc
        if not inv3(s, sinv[i]):
            return False
        if i < n - 1:
            for a in range(3):
                for b in range(3):
                    acc = 0.0
                    for k in range(3):
                        acc += sinv[i, a, k] * up[i, k, b]
                    cp[i, a, b] = acc
    return True


@njit
def block_solve(lo, sinv, cp, b, x):
    """Solve with a block_factor'ed matrix: x (n, 3) from b (n, 3) (x may alias b)."""
    n = sinv.shape[0]
    y = np.empty(3)
    for i in range(n):
        for a in range(3):
            acc = b[i, a]
            if i > 0:
                for k in range(3):
                    acc -= lo[i, a, k] * x[i - 1, k]
            y[a] = acc
        for a in range(3):
            x[i, a] = sinv[i, a, 0] * y[0] + sinv[i, a, 1] * y[1] + sinv[i, a, 2] * y[2]
    for i in range(n - 2, -1, -1):
        for a in range(3):
            x[i, a] -= (cp[i, a, 0] * x[i + 1, 0] + cp[i, a, 1] * x[i + 1, 1]
                        + cp[i, a, 2] * x[i + 1, 2])


@njit
def block_matvec(lo, di, up, x, out):
    """out = J x for the block-tridiagonal J (n, 3 blocks)."""
    n = di.shape[0]
    for i in range(n):
        for a in range(3):
            acc = 0.0
            for k in range(3):
                acc += di[i, a, k] * x[i, k]
                if i > 0:
                    acc += lo[i, a, k] * x[i - 1, k]
                if i < n - 1:
                    acc += up[i, a, k] * x[i + 1, k]
            out[i, a] = acc


# ----------------------------------------------------------------------------- Jacobians
@njit
def fd_jacobians(r, v, prm, acc0, lo_r, di_r, up_r, lo_v, di_v, up_v, with_v):
    """Colored forward-difference Jacobians of the rhs accelerations of the free nodes
    0..N-1: A_r = d acc / d r (1/s^2) and, if with_v, A_v = d acc / d v (1/s), as blocks
    (n, 3, 3).  acc0: rhs(r, v) already evaluated.  r, v are restored on exit.
    Cost: 9 (or 18) rhs evaluations, O(N)."""
    n = r.shape[0] - 1
    l0 = prm[K.I_L0]
    acc = np.empty_like(r)
    ten = np.empty(n)
    hs = np.empty(n)
    xs = np.empty(n)
    nmat = 2 if with_v else 1
    for mat in range(nmat):
        x = r if mat == 0 else v
        for color in range(3):
            for k in range(3):
                for i in range(color, n, 3):
                    if mat == 0:
                        h = 1e-7 * (abs(x[i, k]) + l0)
                    else:
                        h = 1e-7 * (abs(x[i, k]) + 1.0)
                    xs[i] = x[i, k]
                    tmp = x[i, k] + h
                    hs[i] = tmp - x[i, k]
                    x[i, k] = tmp
                rhs(r, v, prm, acc, ten)
                for i in range(color, n, 3):
                    x[i, k] = xs[i]
                    ih = 1.0 / hs[i]
                    for a in range(3):
                        if mat == 0:
                            di_r[i, a, k] = (acc[i, a] - acc0[i, a]) * ih
                            if i > 0:
                                up_r[i - 1, a, k] = (acc[i - 1, a] - acc0[i - 1, a]) * ih
                            if i < n - 1:
                                lo_r[i + 1, a, k] = (acc[i + 1, a] - acc0[i + 1, a]) * ih
                        else:
                            di_v[i, a, k] = (acc[i, a] - acc0[i, a]) * ih
                            if i > 0:
                                up_v[i - 1, a, k] = (acc[i - 1, a] - acc0[i - 1, a]) * ih
                            if i < n - 1:
                                lo_v[i + 1, a, k] = (acc[i + 1, a] - acc0[i + 1, a]) * ih


# ----------------------------------------------------------------------------- split Jacobian
@njit
def mass_blocks(r, prm, mb):
    """Node mass matrices M_i (kg), i = 0..N-1, exactly as kernel.rhs forms them: m_i I plus
    half the Morison added mass m_a L0 (I - tau tau^T) of each adjacent segment; the body node
    adds M_B (Eq. 43)."""
    n = r.shape[0] - 1
    half_ma = 0.5 * prm[K.I_MASEG]
    for i in range(n):
        for a in range(3):
            for b in range(3):
                mb[i, a, b] = 0.0
    for j in range(n):
        dx = r[j + 1, 0] - r[j, 0]
        dy = r[j + 1, 1] - r[j, 1]
        dz = r[j + 1, 2] - r[j, 2]
        il = 1.0 / math.sqrt(dx * dx + dy * dy + dz * dz)
        t = (dx * il, dy * il, dz * il)
        for node in (j, j + 1):
            if node < n:
                for a in range(3):
                    for b in range(3):
                        mb[node, a, b] += half_ma * ((1.0 if a == b else 0.0) - t[a] * t[b])
    for i in range(n):
        m = prm[K.I_MSEG] + (prm[K.I_MB] - 0.5 * prm[K.I_MSEG] if i == 0 else 0.0)
        for a in range(3):
            mb[i, a, a] += m


@njit
def soft_params(prm):
    """The parameter vector without the axial law (EA = c_int = 0): every load but tension."""
    p = prm.copy()
    p[K.I_EA] = 0.0
    p[K.I_CINT] = 0.0
    p[K.I_STRETCH] = math.inf
    return p


@njit
def tension_blocks(r, v, prm, kr, kv):
    """Analytic derivatives of the tension force T tau of each segment j (on node j; minus it
    on node j+1) with respect to the segment vector Delta = r_{j+1} - r_j and its rate:
    kr[j] = tau g^T + (T / L)(I - tau tau^T), g = dT/dDelta = (EA / L0) tau
    + (c_int / L0)(I - tau tau^T) dv / L  (N/m);  kv[j] = (c_int / L0) tau tau^T (N s/m).
    Zero where the segment is slack (T = 0: the tension-only kink, taken one-sided)."""
    n = r.shape[0] - 1
    ea = prm[K.I_EA]
    cint = prm[K.I_CINT]
    l0 = prm[K.I_L0]
    for j in range(n):
        d = np.empty(3)
        dv = np.empty(3)
        for a in range(3):
            d[a] = r[j + 1, a] - r[j, a]
            dv[a] = v[j + 1, a] - v[j, a]
        L = math.sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2])
        t = d / L
        eps = L / l0 - 1.0
        ldot = t[0] * dv[0] + t[1] * dv[1] + t[2] * dv[2]
        ten = ea * eps + cint * ldot / l0 if eps > 0.0 else 0.0
        if ten <= 0.0:
            for a in range(3):
                for b in range(3):
                    kr[j, a, b] = 0.0
                    kv[j, a, b] = 0.0
            continue
        # g = (EA/L0) tau + (c_int/L0) (dv - ldot tau) / L
        g = np.empty(3)
        for a in range(3):
            g[a] = ea / l0 * t[a] + cint / l0 * (dv[a] - ldot * t[a]) / L
        for a in range(3):
            for b in range(3):
                kr[j, a, b] = t[a] * g[b] + ten / L * ((1.0 if a == b else 0.0) - t[a] * t[b])
                kv[j, a, b] = cint / l0 * t[a] * t[b]


@njit
def acc_jacobians(r, v, prm, psoft, acc0, lo_r, di_r, up_r, lo_v, di_v, up_v, with_v,
                  rigid, omega):
    """Block-tridiagonal Jacobians of the rhs accelerations of nodes 0..N-1 at (r, v):
    A_r = d acc / d r (1/s^2) and, if with_v, A_v = d acc / d v (1/s).

    The stiff axial law is differentiated analytically (tension_blocks); everything else
    (drag, side force, weight, body, the change of the added-mass matrix) by colored forward
    differences of Q_i(r) = M_i(r) (acc_soft_i(r) - acc0_i), with acc_soft the rhs without
    tension (9 rhs evaluations; 9 more for A_v), so the finite-difference error scales with the
    soft loads, not with EA (a plain difference of the full rhs has errors ~1e-7 of EA/L0,
    which the condition number ~ (EA/T) N^2 of a stiff cable amplifies beyond use).  Then
    A = M^-1 (dQ + dF_tension).  acc0: rhs(r, v, prm) evaluated.

    rigid: velocities follow the positions rigidly (v_i = Omega J x (r_i - c), so d v_i / d r_i
    = Omega [J x]): A_r is then the total derivative used by the steady state and the
    turning-frame linearization.  r, v are restored on exit."""
    n = r.shape[0] - 1
    l0 = prm[K.I_L0]
    acc = np.empty_like(r)
    accs = np.empty_like(r)
    ten = np.empty(n)
    hs = np.empty(n)
    xs = np.empty(n)
    vsave = np.empty((n, 3))
    m0 = np.empty((n, 3, 3))
    m1 = np.empty((n, 3, 3))
    minv = np.empty((n, 3, 3))
    q0 = np.empty((n, 3))
    mass_blocks(r, prm, m0)
    rhs(r, v, psoft, accs, ten)
    for i in range(n):
        inv3(m0[i], minv[i])
        for a in range(3):
            q0[i, a] = 0.0
            for b in range(3):
                q0[i, a] += m0[i, a, b] * (accs[i, b] - acc0[i, b])
    # --- soft part of A_r by colored differences of Q
    for color in range(3):
        for k in range(3):
            for i in range(color, n, 3):
                xs[i] = r[i, k]
                tmp = r[i, k] + 1e-7 * l0 + 1e-9 * abs(r[i, k])
                hs[i] = tmp - r[i, k]
                r[i, k] = tmp
                if rigid:
                    for a in range(3):
                        vsave[i, a] = v[i, a]
                    # v = Omega (z - cz, 0, -x):  dv_x = Omega dz, dv_z = -Omega dx
                    if k == 0:
                        v[i, 2] -= omega * hs[i]
                    elif k == 2:
                        v[i, 0] += omega * hs[i]
            rhs(r, v, psoft, acc, ten)
            mass_blocks(r, prm, m1)
            for i in range(color, n, 3):
                r[i, k] = xs[i]
                if rigid:
                    for a in range(3):
                        v[i, a] = vsave[i, a]
                ih = 1.0 / hs[i]
                for j in range(max(0, i - 1), min(n, i + 2)):
                    for a in range(3):
                        q = 0.0
                        for b in range(3):
                            q += m1[j, a, b] * (acc[j, b] - acc0[j, b])
                        dq = (q - q0[j, a]) * ih
                        if j == i:
                            di_r[i, a, k] = dq
                        elif j == i - 1:
                            up_r[j, a, k] = dq
                        else:
                            lo_r[j, a, k] = dq
    # --- soft part of A_v (M does not depend on v): colored differences of acc_soft
    if with_v:
        for color in range(3):
            for k in range(3):
                for i in range(color, n, 3):
                    xs[i] = v[i, k]
                    tmp = v[i, k] + 1e-7 * (abs(v[i, k]) + 1.0)
                    hs[i] = tmp - v[i, k]
                    v[i, k] = tmp
                rhs(r, v, psoft, acc, ten)
                for i in range(color, n, 3):
                    v[i, k] = xs[i]
                    ih = 1.0 / hs[i]
                    for j in range(max(0, i - 1), min(n, i + 2)):
                        for a in range(3):
                            dq = (acc[j, a] - accs[j, a]) * ih
                            if j == i:
                                di_v[i, a, k] = dq
                            elif j == i - 1:
                                up_v[j, a, k] = dq
                            else:
                                lo_v[j, a, k] = dq
    # --- analytic tension part, in force units, then M^-1 on every block row
    kr = np.empty((n, 3, 3))
    kv = np.empty((n, 3, 3))
    tension_blocks(r, v, prm, kr, kv)
    if rigid:
        # d/dr through v: kv W with W = Omega [J x]:  (W x)_x = Omega x_z, (W x)_z = -Omega x_x
        for j in range(n):
            for a in range(3):
                c0 = kv[j, a, 0]
                c2 = kv[j, a, 2]
                kr[j, a, 0] += -omega * c2
                kr[j, a, 2] += omega * c0
    for j in range(n):
        for a in range(3):
            for b in range(3):
                x = kr[j, a, b]
                di_r[j, a, b] -= x
                if j + 1 < n:
                    up_r[j, a, b] += x
                    lo_r[j + 1, a, b] += x
                    di_r[j + 1, a, b] -= x
                if with_v:
                    y = kv[j, a, b]
                    # A_v soft part is already in acceleration units: add M^-1 y below
                    kv[j, a, b] = y
    tmp = np.empty((3, 3))
    for i in range(n):
        for blk in range(3):
            if blk == 0:
                mat = di_r
            elif blk == 1:
                if i == 0:
                    continue
                mat = lo_r
            else:
                if i == n - 1:
                    continue
                mat = up_r
            for a in range(3):
                for b in range(3):
                    tmp[a, b] = (minv[i, a, 0] * mat[i, 0, b] + minv[i, a, 1] * mat[i, 1, b]
                                 + minv[i, a, 2] * mat[i, 2, b])
            for a in range(3):
                for b in range(3):
                    mat[i, a, b] = tmp[a, b]
    if with_v:
        for j in range(n):
            # M^-1 kv into rows j (cols j: -, j+1: +) and j+1 (cols j: +, j+1: -)
            for a in range(3):
                for b in range(3):
                    pj = (minv[j, a, 0] * kv[j, 0, b] + minv[j, a, 1] * kv[j, 1, b]
                          + minv[j, a, 2] * kv[j, 2, b])
                    di_v[j, a, b] -= pj
                    if j + 1 < n:
                        up_v[j, a, b] += pj
                        pk = (minv[j + 1, a, 0] * kv[j, 0, b] + minv[j + 1, a, 1] * kv[j, 1, b]
                              + minv[j + 1, a, 2] * kv[j, 2, b])
                        lo_v[j + 1, a, b] += pk
                        di_v[j + 1, a, b] -= pk
