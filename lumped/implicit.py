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
