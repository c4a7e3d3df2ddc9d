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
second-order ESDIRK with gamma = 2 - sqrt(2) and the same Newton matrix form in both implicit
stages; see ``run_block``.  What makes Newton converge at long steps on a stiff cable (each
measured on the paper's Fig. 5 turn entry, N = 100, 600 s: 2168 Newton failures in 1111 steps
before, 4 in 179 after): (1) the axial Jacobian follows the segments' current directions
(_stage, _refresh); (2) predictors keep the step-start segment lengths
(_project_predictor); (3) the axial Newton correction is judged in tension, not in position;
(4) the last step's derivative, not rhs, starts the next block (ist).
"""

from __future__ import annotations

import math

import numpy as np

from towline.jit import njit
from towline.steady.forces import axial_tension

from . import kernel as K
from . import packing as P
from .kernel import rhs_of
from .winch import KINK_GAP


# ----------------------------------------------------------------------------- 3x3 helpers
@njit
def inv3(a, out):
    """out = a^-1 for a 3x3 matrix (cofactors over the determinant; allocation-free).
    Returns False if singular or non-finite."""
    c00 = a[1, 1] * a[2, 2] - a[1, 2] * a[2, 1]
    c01 = a[1, 2] * a[2, 0] - a[1, 0] * a[2, 2]
    c02 = a[1, 0] * a[2, 1] - a[1, 1] * a[2, 0]
    det = a[0, 0] * c00 + a[0, 1] * c01 + a[0, 2] * c02
    if det == 0.0 or not math.isfinite(det):
        return False
    idet = 1.0 / det
    out[0, 0] = c00 * idet
    out[1, 0] = c01 * idet
    out[2, 0] = c02 * idet
    out[0, 1] = (a[0, 2] * a[2, 1] - a[0, 1] * a[2, 2]) * idet
    out[1, 1] = (a[0, 0] * a[2, 2] - a[0, 2] * a[2, 0]) * idet
    out[2, 1] = (a[0, 1] * a[2, 0] - a[0, 0] * a[2, 1]) * idet
    out[0, 2] = (a[0, 1] * a[1, 2] - a[0, 2] * a[1, 1]) * idet
    out[1, 2] = (a[0, 2] * a[1, 0] - a[0, 0] * a[1, 2]) * idet
    out[2, 2] = (a[0, 0] * a[1, 1] - a[0, 1] * a[1, 0]) * idet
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


@njit
def arc_update(r0, dx, lam, r):
    """r = r0 + lam dx to first order, built segment by segment from the vehicle (node N,
    fixed) down: each segment takes the direction of its updated chord and the length
    |r0_{j+1} - r0_j| + lam tau . (dx_{j+1} - dx_j) (the linearized stretch).  A plain
    r0 + lam dx turns a transverse move delta of a node into a stretch delta^2 / (2 L0) that
    the axial stiffness EA / L0 multiplies into a huge spurious tension (the geometric
    nonlinearity of a stiff cable); this update moves nodes along arcs instead, so Newton's
    quadratic convergence is kept (the difference is O(dx^2)) and its reach is much larger."""
    n = r0.shape[0] - 1
    for a in range(3):
        r[n, a] = r0[n, a]
    for j in range(n - 1, -1, -1):
        ex = 0.0
        ey = 0.0
        ez = 0.0
        if j + 1 < n:
            ex = dx[j + 1, 0]
            ey = dx[j + 1, 1]
            ez = dx[j + 1, 2]
        ddx = lam * (ex - dx[j, 0])
        ddy = lam * (ey - dx[j, 1])
        ddz = lam * (ez - dx[j, 2])
        ox = r0[j + 1, 0] - r0[j, 0]
        oy = r0[j + 1, 1] - r0[j, 1]
        oz = r0[j + 1, 2] - r0[j, 2]
        lo_ = math.sqrt(ox * ox + oy * oy + oz * oz)
        ln = lo_ + (ox * ddx + oy * ddy + oz * ddz) / lo_
        cx = ox + ddx
        cy = oy + ddy
        cz = oz + ddz
        f = ln / math.sqrt(cx * cx + cy * cy + cz * cz)
        r[j, 0] = r[j + 1, 0] - f * cx
        r[j, 1] = r[j + 1, 1] - f * cy
        r[j, 2] = r[j + 1, 2] - f * cz


# ----------------------------------------------------------------------------- balance
#: balance's workspace: (N_BWS, N, 3, 3) blocks (its docstring)
N_BWS = 12


@njit
def balance(r, v, prm, target, tol, maxit, ws, reuse, profile, arc):
    """Move the free nodes 0..N-1 (r, (N+1, 3) m, in place; v stays) until rhs(r, v) equals
    target (N, 3; m/s^2): Newton on d acc / d r = M^-1 (soft force blocks + the analytic
    tension blocks), the soft blocks (drag, weight, the added mass's change: colored
    differences, soft_jacobians) at the first iterate and the tension blocks and M at every
    iterate (assemble_ws: the stepper's Newton matrix, without A_v), block Thomas, until the
    last correction is below tol (m) in every component, in at most maxit iterations.  Why
    not plain colored differences of the full rhs at every iterate: their error ~1e-7 of
    EA / L0 (soft_jacobians) slowed Newton to 4-5 iterations of 9 rhs each, ~0.1 ms per
    balance on examples/payout-turn.toml; the stiff part, the one that moves between iterates,
    is exact here and the soft part changes little over the few cm the nodes move.  ws
    (N_BWS, N, 3, 3): the Jacobian's lower, diagonal and upper blocks (0-2), block_factor's
    sinv and cp (3, 4), the soft blocks (5-7), assemble_ws's workspace (8-11); reuse: the soft
    blocks ws holds are taken (a balance again from near the last one).  Returns True then;
    else False with r as it was (a singular pivot block, a non-finite correction, or maxit).
    What lumped/winch.py WinchRun.keep_accelerations does after nodes go in or out, in one
    compiled call.  profile, arc: kernel.variant(prm)."""
    n = r.shape[0] - 1
    if ws.shape[0] < N_BWS or ws.shape[1] < n:
        raise ValueError("balance: ws must be (N_BWS, N, 3, 3)")
    acc = np.empty_like(r)
    ten = np.empty(n)
    lo = ws[0]
    di = ws[1]
    up = ws[2]
    sinv = ws[3]
    cp = ws[4]
    s_lo = ws[5]
    s_di = ws[6]
    s_up = ws[7]
    aws = ws[8:12]
    res = np.empty((n, 3))
    dx = np.empty((n, 3))
    r0 = r.copy()
    for it in range(maxit):
        rhs_of(r, v, prm, acc, ten, profile, arc)
        if it == 0 and not reuse:
            # (A_v not wanted: its blocks' arguments are the soft A_r's, untouched)
            soft_jacobians(r, v, prm, soft_params(prm), acc, s_lo, s_di, s_up, s_lo, s_di,
                           s_up, False, False, 0.0, profile, arc)
        assemble_ws(r, v, prm, s_lo, s_di, s_up, s_lo, s_di, s_up, lo, di, up, lo, di, up,
                    False, False, 0.0, aws)
        if not block_factor(lo, di, up, sinv, cp):
            break
        for i in range(n):
            for c in range(3):
                res[i, c] = target[i, c] - acc[i, c]
        block_solve(lo, sinv, cp, res, dx)
        big = 0.0
        finite = True
        for i in range(n):
            for c in range(3):
                if not math.isfinite(dx[i, c]):
                    finite = False
                elif abs(dx[i, c]) > big:
                    big = abs(dx[i, c])
        if not finite:
            break
        for i in range(n):
            for c in range(3):
                r[i, c] += dx[i, c]
        if big < tol:
            return True
    for i in range(n + 1):
        for c in range(3):
            r[i, c] = r0[i, c]
    return False


# ----------------------------------------------------------------------------- split Jacobian
@njit
def mass_blocks(r, prm, mb):
    """Node mass matrices M_i (kg), i = 0..N-1, exactly as kernel.rhs forms them: the node's
    isotropic mass m_i I (packing N_M: the adjacent half segments and a point body's virtual
    mass, Eq. 43) plus half the Morison added mass m_a L0 (I - tau tau^T) of each adjacent
    segment (packing G_HMA)."""
    n = r.shape[0] - 1
    for i in range(n):
        for a in range(3):
            for b in range(3):
                mb[i, a, b] = 0.0
    for j in range(n):
        half_ma = prm[P.seg(n, P.G_HMA) + j]
        dx = r[j + 1, 0] - r[j, 0]
        dy = r[j + 1, 1] - r[j, 1]
        dz = r[j + 1, 2] - r[j, 2]
        il = 1.0 / math.sqrt(dx * dx + dy * dy + dz * dz)
        t = (dx * il, dy * il, dz * il)
        for nd in (j, j + 1):
            if nd < n:
                for a in range(3):
                    for b in range(3):
                        mb[nd, a, b] += half_ma * ((1.0 if a == b else 0.0) - t[a] * t[b])
    for i in range(n):
        m = prm[P.node(n, P.N_M) + i]
        for a in range(3):
            mb[i, a, a] += m


@njit(inline="always", python=True)
def soft_params(prm):
    """The parameter vector without the axial law (EA = c_int = 0 on every segment): every
    load but tension."""
    p = prm.copy()
    n = int(prm[P.I_NSEG])
    for j in range(n):
        p[P.seg(n, P.G_EA) + j] = 0.0
        p[P.seg(n, P.G_CL) + j] = 0.0
    p[P.I_STRETCH] = math.inf
    return p


@njit
def weight_scale(prm):
    """Sum of the magnitudes of every wet weight on the line (N): segments and point bodies
    (the hanging tension's scale)."""
    n = int(prm[P.I_NSEG])
    s = 0.0
    for k in range(int(prm[P.I_NBODY])):
        s += abs(prm[P.body(n, k) + P.B_W])
    for j in range(n):
        s += 2.0 * abs(prm[P.seg(n, P.G_HW) + j])
    return s


@njit
def tension_blocks(r, v, prm, kr, kv):
    """Analytic derivatives of the tension force T tau of each segment j (on node j; minus it
    on node j+1; steady/forces.py axial_tension) with respect to the segment vector
    Delta = r_{j+1} - r_j and its rate:
    kr[j] = tau g^T + (T / L)(I - tau tau^T), g = dT/dDelta = (EA / L0) tau
    + (c_int / L0)(I - tau tau^T) dv / L  (N/m);  kv[j] = (c_int / L0) tau tau^T (N s/m).
    Zero where the segment is slack (T = 0: the tension-only kink, taken one-sided).
    Allocation-free (it runs at every Newton stage of the stepper)."""
    n = r.shape[0] - 1
    l0dot = prm[P.I_L0DOT]
    for j in range(n):
        ea = prm[P.seg(n, P.G_EA) + j]
        cl = prm[P.seg(n, P.G_CL) + j]
        il0 = prm[P.seg(n, P.G_IL0) + j]
        d0 = r[j + 1, 0] - r[j, 0]
        d1 = r[j + 1, 1] - r[j, 1]
        d2 = r[j + 1, 2] - r[j, 2]
        w0 = v[j + 1, 0] - v[j, 0]
        w1 = v[j + 1, 1] - v[j, 1]
        w2 = v[j + 1, 2] - v[j, 2]
        L = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
        t0 = d0 / L
        t1 = d1 / L
        t2 = d2 / L
        eps = L * il0 - 1.0
        ldot = t0 * w0 + t1 * w1 + t2 * w2
        lde = ldot  # the winch's top segment: damping on its strain rate (kernel.py
        if j == n - 1:  # _top_tension; l0dot 0 for a line of fixed length)
            lde -= L * il0 * l0dot
        ten = axial_tension(eps, lde, ea, cl)
        if ten <= 0.0:
            for a in range(3):
                for b in range(3):
                    kr[j, a, b] = 0.0
                    kv[j, a, b] = 0.0
            continue
        # g = (EA/L0) tau + (c_int/L0) (dv - ldot tau) / L
        c1 = ea * il0
        if j == n - 1:  # d/dDelta of -(L / L0) dL0/dt in the strain rate
            c1 -= cl * il0 * l0dot
        c2 = cl / L
        g0 = c1 * t0 + c2 * (w0 - ldot * t0)
        g1 = c1 * t1 + c2 * (w1 - ldot * t1)
        g2 = c1 * t2 + c2 * (w2 - ldot * t2)
        tl = ten / L
        cv = cl
        for a in range(3):
            ta = t0 if a == 0 else (t1 if a == 1 else t2)
            for b in range(3):
                tb = t0 if b == 0 else (t1 if b == 1 else t2)
                gb = g0 if b == 0 else (g1 if b == 1 else g2)
                kr[j, a, b] = ta * gb + tl * ((1.0 if a == b else 0.0) - ta * tb)
                kv[j, a, b] = cv * ta * tb


@njit
def soft_jacobians(r, v, prm, psoft, acc0, lo_r, di_r, up_r, lo_v, di_v, up_v, with_v,
                   rigid, omega, profile, arc):
    """Block-tridiagonal Jacobians of the rhs accelerations of nodes 0..N-1 at (r, v):
    A_r = d acc / d r (1/s^2) and, if with_v, A_v = d acc / d v (1/s).

    The stiff axial law is differentiated analytically (tension_blocks); everything else
    (drag, side force, weight, body, the change of the added-mass matrix) by colored forward
    differences of Q_i(r) = M_i(r) (acc_soft_i(r) - acc0_i), with acc_soft the rhs without
    tension (9 rhs evaluations; 9 more for A_v), so the finite-difference error scales with the
    soft loads, not with EA (a plain difference of the full rhs has errors ~1e-7 of EA/L0,
    which the condition number ~ (EA/T) N^2 of a stiff cable amplifies beyond use).  Then
    A = M^-1 (dQ + dF_tension).  acc0: rhs(r, v, prm) evaluated.  This function writes the
    soft blocks in FORCE units (dQ for A_r; M d acc_soft / d v for A_v); ``assemble_ws`` adds
    the analytic tension blocks at the current state and applies M^-1 (cheap, O(N), so a
    stepper refreshes it every step and keeps the soft part, which changes slowly).

    Colors: 3 (nodes i = c mod 3 perturbed together: node i's loads reach nodes i-1..i+1);
    with the arc drag point (packing I_ARC) 5, since its stencil reaches nodes i-2..i+2:
    the tridiagonal part is then exact and the couplings to i +- 2 (1/16 of the drag's for
    equal segments, none of the tension's) are left out of the Newton matrix: Newton
    converges on the same residual, at 15 instead of 9 rhs per matrix.

    rigid: velocities follow the positions rigidly (v_i = Omega J x (r_i - c), so d v_i / d r_i
    = Omega [J x]): A_r is then the total derivative used by the steady state and the
    turning-frame linearization.  r, v are restored on exit.  profile, arc:
    kernel.variant(prm) (kernel.rhs_of)."""
    n = r.shape[0] - 1
    ncol = 3 if prm[P.I_ARC] == 0.0 else 5
    l0 = prm[P.I_LREF]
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
    rhs_of(r, v, psoft, accs, ten, profile, arc)
    for i in range(n):
        inv3(m0[i], minv[i])
        for a in range(3):
            q0[i, a] = 0.0
            for b in range(3):
                q0[i, a] += m0[i, a, b] * (accs[i, b] - acc0[i, b])
    # --- soft part of A_r by colored differences of Q
    for color in range(ncol):
        for k in range(3):
            for i in range(color, n, ncol):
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
            rhs_of(r, v, psoft, acc, ten, profile, arc)
            mass_blocks(r, prm, m1)
            for i in range(color, n, ncol):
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
        for color in range(ncol):
            for k in range(3):
                for i in range(color, n, ncol):
                    xs[i] = v[i, k]
                    tmp = v[i, k] + 1e-7 * (abs(v[i, k]) + 1.0)
                    hs[i] = tmp - v[i, k]
                    v[i, k] = tmp
                rhs_of(r, v, psoft, acc, ten, profile, arc)
                for i in range(color, n, ncol):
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
    if with_v:
        tmp = np.empty((3, 3))
        for i in range(n):
            for mat in (lo_v, di_v, up_v):
                for a in range(3):
                    for b in range(3):
                        tmp[a, b] = (m0[i, a, 0] * mat[i, 0, b] + m0[i, a, 1] * mat[i, 1, b]
                                     + m0[i, a, 2] * mat[i, 2, b])
                for a in range(3):
                    for b in range(3):
                        mat[i, a, b] = tmp[a, b]


@njit
def assemble_ws(r, v, prm, s_lo_r, s_di_r, s_up_r, s_lo_v, s_di_v, s_up_v, lo_r, di_r, up_r,
                lo_v, di_v, up_v, with_v, rigid, omega, ws):
    """A_r (and A_v) = M(r)^-1 (soft force blocks + analytic tension blocks at (r, v)), with
    a caller's workspace ws (4, n, 3, 3): no allocation (the stepper calls it at the
    predictor of every implicit stage)."""
    n = r.shape[0] - 1
    m0 = ws[0]
    minv = ws[1]
    kr = ws[2]
    kv = ws[3]
    mass_blocks(r, prm, m0)
    for i in range(n):
        inv3(m0[i], minv[i])
        for a in range(3):
            for b in range(3):
                lo_r[i, a, b] = s_lo_r[i, a, b]
                di_r[i, a, b] = s_di_r[i, a, b]
                up_r[i, a, b] = s_up_r[i, a, b]
                if with_v:
                    lo_v[i, a, b] = s_lo_v[i, a, b]
                    di_v[i, a, b] = s_di_v[i, a, b]
                    up_v[i, a, b] = s_up_v[i, a, b]
    # --- analytic tension part, in force units, then M^-1 on every block row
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
                    di_v[j, a, b] -= y
                    if j + 1 < n:
                        up_v[j, a, b] += y
                        lo_v[j + 1, a, b] += y
                        di_v[j + 1, a, b] -= y
    tmp = np.empty((3, 3))
    for i in range(n):
        for blk in range(6 if with_v else 3):
            if blk == 0:
                mat = di_r
            elif blk == 1:
                if i == 0:
                    continue
                mat = lo_r
            elif blk == 2:
                if i == n - 1:
                    continue
                mat = up_r
            elif blk == 3:
                mat = di_v
            elif blk == 4:
                if i == 0:
                    continue
                mat = lo_v
            else:
                if i == n - 1:
                    continue
                mat = up_v
            for a in range(3):
                for b in range(3):
                    tmp[a, b] = (minv[i, a, 0] * mat[i, 0, b] + minv[i, a, 1] * mat[i, 1, b]
                                 + minv[i, a, 2] * mat[i, 2, b])
            for a in range(3):
                for b in range(3):
                    mat[i, a, b] = tmp[a, b]


# Python: a thin wrapper (two allocations, two kernel calls) of the steady state and the
# stability line (lumped/equilibrium.py); compiled, it cost its callees' code linked in and
# optimized by LLVM once more (~0.9 CPU s of a first run: benchmarks/bench_compile.py)
def acc_jacobians(r, v, prm, psoft, acc0, lo_r, di_r, up_r, lo_v, di_v, up_v, with_v,
                  rigid, omega):
    """soft_jacobians + assemble_ws: the full A_r (and A_v) at (r, v) (see soft_jacobians;
    its profile and arc: kernel.variant(prm))."""
    n = r.shape[0] - 1
    s_lo_r = np.zeros((n, 3, 3))
    s_di_r = np.zeros((n, 3, 3))
    s_up_r = np.zeros((n, 3, 3))
    s_lo_v = np.zeros((n, 3, 3))
    s_di_v = np.zeros((n, 3, 3))
    s_up_v = np.zeros((n, 3, 3))
    soft_jacobians(r, v, prm, psoft, acc0, s_lo_r, s_di_r, s_up_r, s_lo_v, s_di_v, s_up_v,
                   with_v, rigid, omega, *K.variant(prm))
    ws = np.empty((4, n, 3, 3))
    assemble_ws(r, v, prm, s_lo_r, s_di_r, s_up_r, s_lo_v, s_di_v, s_up_v, lo_r, di_r, up_r,
                lo_v, di_v, up_v, with_v, rigid, omega, ws)


# ----------------------------------------------------------------------------- TR-BDF2
GAMMA = 2.0 - math.sqrt(2.0)
D_TR = 0.5 * GAMMA  # diagonal of the ESDIRK tableau (= 1 - sqrt(2)/2)
W_TR = math.sqrt(2.0) / 4.0
E1 = (4.0 * W_TR - 1.0) / 3.0  # b - b_hat (Hosea & Shampine 1996)
E2 = -1.0 / 3.0
E3 = 2.0 * D_TR / 3.0

NEWTON_TOL = 1e-2  # Newton stops when its last correction is below this fraction of tol
MAXIT = 12
TEN_TOL = 1e-5  # Newton stops when its last axial correction is below this of max tension

# internal state vector `ist` carried between blocks (float64)
# (S_HKINK: the first step (s) from the winch schedule's next kink, run_block; inf: none yet)
(S_H, S_TOL, S_LEN, S_STEPS, S_REJECT, S_NFAIL, S_NJAC, S_NRHS, S_HMIN, S_HMAX,
 S_NREF, S_HCAP, S_HAVE_ACC, S_HKINK) = range(14)
N_IST = 14  # then, with new_state(n_nodes=...): the stage derivative acc (n_nodes, 3)


def new_state(length: float, tol: float = 1e-5, h0: float = 0.05, hmax: float = math.inf,
              hmin: float = 1e-9, n_nodes: int = 0) -> np.ndarray:
    """The stepper's carried state: first step h0 (s), tolerance tol (fraction of the cable
    length, per step, on positions and on h times velocities), counters; with n_nodes, room
    for the last step's derivative (the implicit relation's accelerations) so the next block
    starts from it instead of rhs at the block start (whose stiff axial components carry the
    Newton residual amplified by EA / L0: a noisy first stage)."""
    ist = np.zeros(N_IST + 3 * int(n_nodes))
    ist[S_H] = h0
    ist[S_TOL] = tol
    ist[S_LEN] = length
    ist[S_HMIN] = hmin
    ist[S_HMAX] = hmax
    ist[S_HCAP] = math.inf
    ist[S_HKINK] = math.inf
    return ist


@njit
def _vehicle(pieces, table, y0, t, r, v, vst):
    K._set_vehicle(pieces, table, y0, t, r, v, vst)


@njit
def _vehicle_w(pieces, table, y0, t, r, v, vst, prm, winch):
    """_vehicle, and the winch's state at t into prm (lumped/winch.py; nothing compiled for
    winch None): every rhs of a stage at time t sees the top segment of that time."""
    K._set_vehicle(pieces, table, y0, t, r, v, vst)
    K.winch_prm(prm, winch, t)


@njit
def _newton_matrix(lo_r, di_r, up_r, lo_v, di_v, up_v, dh, lo, di, up, sinv, cp):
    """Factor I - dh A_v - dh^2 A_r (the reduced Newton matrix of an implicit stage)."""
    n = di_r.shape[0]
    h2 = dh * dh
    for i in range(n):
        for a in range(3):
            for b in range(3):
                di[i, a, b] = (1.0 if a == b else 0.0) - dh * di_v[i, a, b] - h2 * di_r[i, a, b]
                lo[i, a, b] = -dh * lo_v[i, a, b] - h2 * lo_r[i, a, b]
                up[i, a, b] = -dh * up_v[i, a, b] - h2 * up_r[i, a, b]
    return block_factor(lo, di, up, sinv, cp)


@njit
def _project_predictor(r0, rb, vp, dh, rs, rt, ftop):
    """Put the predicted stage positions rb + dh vp back on the segment lengths of r0 (the
    step start), from the prescribed vehicle node rs[N] down, keeping each predicted segment
    direction; vp follows (r = rb + dh v).  Why: an extrapolated node next to the vehicle
    (which moves exactly on its path) is off by O((Omega tau)^3 R), already a strain of
    1e-3 on a 1000 ft turn at tau = 4 s -- tenfold the cable's working strain -- so the
    predictor starts Newton with slack or hugely overstretched segments, and it diverges.
    ftop: the top segment's unstretched length at the stage over that at the step start (the
    winch's, lumped/winch.py; 1.0 for a fixed line): its length is scaled by it (paying out
    at 1 m/s a 10 m segment grows 1 % in 0.1 s, forty times its working strain)."""
    n = r0.shape[0] - 1
    for i in range(n):
        for c in range(3):
            rt[i, c] = rb[i, c] + dh * vp[i, c]
    for c in range(3):
        rt[n, c] = rs[n, c]
    for j in range(n - 1, -1, -1):
        a0 = r0[j + 1, 0] - r0[j, 0]
        a1 = r0[j + 1, 1] - r0[j, 1]
        a2 = r0[j + 1, 2] - r0[j, 2]
        l0 = math.sqrt(a0 * a0 + a1 * a1 + a2 * a2)
        if j == n - 1:
            l0 *= ftop
        # direction: the predicted chord (rt[j + 1] already projected: use the unprojected
        # predicted node j against it)
        d0 = rt[j + 1, 0] - rt[j, 0]
        d1 = rt[j + 1, 1] - rt[j, 1]
        d2 = rt[j + 1, 2] - rt[j, 2]
        f = l0 / math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
        rt[j, 0] = rt[j + 1, 0] - f * d0
        rt[j, 1] = rt[j + 1, 1] - f * d1
        rt[j, 2] = rt[j + 1, 2] - f * d2
    for i in range(n):
        for c in range(3):
            vp[i, c] = (rt[i, c] - rb[i, c]) / dh


# inline: a two-call wrapper (called twice by _stage); as a dispatcher of its own it was
# compiled apart and its callees' code (assemble_ws, _newton_matrix and theirs) linked in and
# compiled by LLVM once more (~0.7 CPU s of a first run: benchmarks/bench_compile.py)
@njit(inline="always")
def _refresh(r, v, prm, sj, jm, ws, dh, lo, di, up, sinv, cp):
    """Newton matrix at the iterate (r, v): the analytic axial blocks follow the segments'
    current directions (soft blocks sj kept), then I - dh A_v - dh^2 A_r is factored."""
    assemble_ws(r, v, prm, sj[0], sj[1], sj[2], sj[3], sj[4], sj[5], jm[0], jm[1], jm[2],
                jm[3], jm[4], jm[5], True, False, 0.0, ws)
    return _newton_matrix(jm[0], jm[1], jm[2], jm[3], jm[4], jm[5], dh, lo, di, up, sinv, cp)


@njit
def _stage(r, v, rb, vb, dh, ts, prm, pieces, table, y0, acc, ten, lo, di, up, sinv, cp, g,
           vst, scale, maxit, sj, jm, ws, rt, dten, winch, profile, arc):
    """Solve the implicit stage r = rb + dh v, v = vb + dh a(ts, r, v) for v (v holds the
    predictor on entry).

    Newton matrix: the stiff axial part is assembled at the predictor (and again at the
    iterate whenever the contraction is slower than 1/4).  Why: the axial stiffness EA / L0
    is ~ EA / T times the transverse (geometric) stiffness T / L, so a segment that has
    turned by an angle alpha since the matrix was formed leaves an error EA alpha / L0 in it;
    modified Newton then contracts only by ~ alpha^2 EA / T, i.e. it diverges once the
    segments turn by more than sqrt(T / EA) (~0.01 rad for the paper's steel cable) within a
    step -- the cause of most step failures with a Jacobian frozen at the step start.
    Returns (code, iterations, emax, refreshes): code 0 converged, 1 diverging/slow,
    2 non-finite or singular.  profile, arc: as run_block's."""
    n = r.shape[0] - 1
    prev = math.inf
    ratio = 0.0
    emax = 0.0
    nref = 0
    for i in range(n):
        for c in range(3):
            r[i, c] = rb[i, c] + dh * v[i, c]
    _vehicle_w(pieces, table, y0, ts, r, v, vst, prm, winch)
    if not _refresh(r, v, prm, sj, jm, ws, dh, lo, di, up, sinv, cp):
        return 2, 0, emax, 1
    nref += 1
    for it in range(maxit):
        for i in range(n):
            for c in range(3):
                r[i, c] = rb[i, c] + dh * v[i, c]
        _vehicle_w(pieces, table, y0, ts, r, v, vst, prm, winch)
        if it > 0 and prev > 0.0 and ratio > 0.25 and it < maxit - 1:
            if not _refresh(r, v, prm, sj, jm, ws, dh, lo, di, up, sinv, cp):
                return 2, it, emax, nref
            nref += 1
        emax = rhs_of(r, v, prm, acc, ten, profile, arc)
        for i in range(n):
            for c in range(3):
                g[i, c] = -(v[i, c] - vb[i, c] - dh * acc[i, c])
        block_solve(lo, sinv, cp, g, g)
        # positions move along arcs (arc_update: no spurious stretch from a transverse
        # correction), velocities follow from r = r_b + dh v
        for i in range(n + 1):
            for c in range(3):
                rt[i, c] = r[i, c]
        arc_update(rt, g, dh, r)
        s = 0.0
        for i in range(n):
            for c in range(3):
                vn = (r[i, c] - rb[i, c]) / dh
                e = (vn - v[i, c]) * dh / scale
                v[i, c] = vn
                s += e * e
        # the axial part in its own norm: a correction dL of a segment's length changes its
        # tension by EA dL / L0, so it is measured against dten (N), not against tol * l
        # (at tol = 1e-4 of l, 1e-2 tol l of stretch on a steel cable is ~100 % of the
        # tension: the stiff modes were left unconverged and the step size collapsed)
        ax = 0.0
        for j in range(n):
            a0 = r[j + 1, 0] - r[j, 0]
            a1 = r[j + 1, 1] - r[j, 1]
            a2 = r[j + 1, 2] - r[j, 2]
            b0 = rt[j + 1, 0] - rt[j, 0]
            b1 = rt[j + 1, 1] - rt[j, 1]
            b2 = rt[j + 1, 2] - rt[j, 2]
            dl = abs(math.sqrt(a0 * a0 + a1 * a1 + a2 * a2) - math.sqrt(b0 * b0 + b1 * b1
                                                                        + b2 * b2))
            dl *= prm[P.seg(n, P.G_EA) + j] * prm[P.seg(n, P.G_IL0) + j]  # N
            if dl > ax:
                ax = dl
        ax /= dten
        dnorm = max(math.sqrt(s / (3 * n)), ax)
        if not math.isfinite(dnorm):
            return 2, it + 1, emax, nref
        ratio = dnorm / prev if prev > 0.0 and math.isfinite(prev) else 0.0
        # converged: the next correction (~ ratio dnorm / (1 - ratio)) is negligible
        if dnorm < NEWTON_TOL or (it > 0 and ratio < 0.5
                                  and dnorm * ratio / (1.0 - ratio) < 0.1 * NEWTON_TOL):
            # the stage derivative from the implicit relation, not from rhs at the last
            # iterate: a Newton residual left in the stiff axial modes is then not fed into
            # the next stage (Shampine's practice for stiff ESDIRK codes)
            for i in range(n):
                for c in range(3):
                    r[i, c] = rb[i, c] + dh * v[i, c]
                    acc[i, c] = (v[i, c] - vb[i, c]) / dh
            _vehicle_w(pieces, table, y0, ts, r, v, vst, prm, winch)
            return 0, it + 1, emax, nref
        if (it > 1 and ratio > 0.9) or (it > 0 and ratio > 2.0):
            return 1, it + 1, emax, nref
        prev = dnorm
    return 1, maxit, emax, nref


@njit
def _hermite(theta, h, x0, d0, x1, d1, i, c):
    """Cubic Hermite interpolant at theta in [0, 1] of x with derivatives d (step h)."""
    t2 = theta * theta
    t3 = t2 * theta
    h00 = 2.0 * t3 - 3.0 * t2 + 1.0
    h10 = t3 - 2.0 * t2 + theta
    h01 = -2.0 * t3 + 3.0 * t2
    h11 = t3 - t2
    return h00 * x0[i, c] + h10 * h * d0[i, c] + h01 * x1[i, c] + h11 * h * d1[i, c]


@njit(nogil=True)  # the GIL is released: a sink's writer thread runs meanwhile
def run_block(r, v, t_origin, step0, nsteps, dt, k_out, prm, pieces, table, y0,
              out_r, out_v, out_ten, out_step, ist, winch, profile, arc):
    """TR-BDF2 with error control: advance (r, v) in place from t = t_origin + step0 dt to
    t_origin + (step0 + nsteps) dt (SI), with the same arguments and results as
    kernel.run_block (samples at the global steps that are multiples of k_out, by cubic
    Hermite interpolation of positions and velocities between internal steps, tensions
    linearly between the step ends' own tensions: interpolated positions would carry strain
    errors of the interpolation times EA / L0) plus ist, the stepper's carried state
    (new_state; with n_nodes it also carries the last step's derivative to the next block).

    One step of size h (Hosea & Shampine 1996, gamma = 2 - sqrt 2, d = gamma / 2,
    w = sqrt 2 / 4): trapezoid to t + gamma h, BDF2 to t + h; each implicit stage
    ``X = X_b + d h f(X)`` is solved for the velocities with r = r_b + d h v substituted, so
    Newton's matrix is ``I - d h A_v - (d h)^2 A_r`` (3x3 blocks, block Thomas, O(N)).
    Local error: e = h (E1 K1 + E2 K2 + E3 K3) filtered by (I - d h J)^-1 (the same
    factorization), measured in RMS over the free nodes as |e_r| and h |e_v| against
    tol * length; accepted if <= 1, h <- h min(4, max(0.2, 0.9 err^-1/3)); a second
    rejection of the same step takes err^(-1/q), q (1 to 3) the order in h the two tries
    show.  With a winch (lumped/winch.py) a step ends on its schedule's next kink, and a step
    from a kink starts at most at ist's S_HKINK, the size the last kink's first accepted step
    showed.
    Newton matrix: the analytic axial blocks are re-assembled at every stage's predictor and
    again when Newton slows (_stage); the soft blocks (colored differences) are kept from
    step to step and refreshed when Newton is slow or fails (then the step is retried; a
    second failure halves h and caps it at 0.7 h, the cap relaxing by 5 % per accepted step
    and carried in ist): this is how a segment going slack or taut (the kink in the tension
    law) is passed without losing convergence.  Newton stops on the position correction
    (NEWTON_TOL of tol * length) AND the axial one in tension (TEN_TOL of the largest
    tension).  Returns (code, dt-steps done, samples written) as kernel.run_block.
    winch: as kernel.run_block (None: a line of fixed length, no winch code compiled in; else
    prm is updated in place at every stage time and ends at t_end's winch state).  profile,
    arc: kernel.variant(prm) (kernel.rhs_of: None compiles the current profile's lookup or
    the arc drag point out, as RK4 does)."""
    n = r.shape[0]
    nseg = n - 1
    psoft = soft_params(prm)
    lim = prm[P.I_STRETCH]
    tol = ist[S_TOL]
    scale = tol * ist[S_LEN]
    hmin = ist[S_HMIN]
    hmax = ist[S_HMAX]
    h = ist[S_H]
    acc0 = np.empty_like(r)
    acc2 = np.empty_like(r)
    acc3 = np.empty_like(r)
    r2 = np.empty_like(r)
    v2 = np.empty_like(r)
    r3 = np.empty_like(r)
    v3 = np.empty_like(r)
    rb = np.empty_like(r)
    vb = np.empty_like(r)
    rs = np.empty_like(r)
    vs_ = np.empty_like(r)
    accs = np.empty_like(r)
    ten = np.empty(nseg)
    g = np.empty((nseg, 3))
    er = np.empty((nseg, 3))
    ev = np.empty((nseg, 3))
    tmp = np.empty((nseg, 3))
    lo_r = np.zeros((nseg, 3, 3))
    di_r = np.zeros((nseg, 3, 3))
    up_r = np.zeros((nseg, 3, 3))
    lo_v = np.zeros((nseg, 3, 3))
    di_v = np.zeros((nseg, 3, 3))
    up_v = np.zeros((nseg, 3, 3))
    s_lo_r = np.zeros((nseg, 3, 3))
    s_di_r = np.zeros((nseg, 3, 3))
    s_up_r = np.zeros((nseg, 3, 3))
    s_lo_v = np.zeros((nseg, 3, 3))
    s_di_v = np.zeros((nseg, 3, 3))
    s_up_v = np.zeros((nseg, 3, 3))
    lo = np.zeros((nseg, 3, 3))
    di = np.zeros((nseg, 3, 3))
    up = np.zeros((nseg, 3, 3))
    sinv = np.zeros((nseg, 3, 3))
    cp = np.zeros((nseg, 3, 3))
    vst = np.empty(10)
    t = t_origin + step0 * dt
    t_end = t_origin + (step0 + nsteps) * dt
    next_step = (step0 // k_out + 1) * k_out  # next global step with a sample
    _vehicle_w(pieces, table, y0, t, r, v, vst, prm, winch)
    emax = rhs_of(r, v, prm, acc0, ten, profile, arc)
    carry = ist.shape[0] >= N_IST + 3 * n
    if carry and ist[S_HAVE_ACC] == 1.0:
        for i in range(nseg):
            for c in range(3):
                acc0[i, c] = ist[N_IST + 3 * i + c]
    ist[S_NRHS] += 1
    if emax > lim:
        return K.BLOWUP_STRETCH, 0, 0
    have_jac = False
    fresh = False
    nsamp = 0
    code = K.OK
    sj = (s_lo_r, s_di_r, s_up_r, s_lo_v, s_di_v, s_up_v)
    jm = (lo_r, di_r, up_r, lo_v, di_v, up_v)
    ws = np.empty((4, nseg, 3, 3))
    rt = np.empty_like(r)
    ten0 = np.empty(nseg)
    ten1 = np.empty(nseg)
    for i in range(nseg):
        ten0[i] = ten[i]
    vp = np.empty_like(r)
    accp = np.empty_like(r)
    hp = 0.0
    have_prev = False  # vp, accp: the previous step's start (for the predictor)
    hcap = ist[S_HCAP]  # step cap after a Newton failure, relaxed by 1.05 per accepted step
    t_rej = math.nan  # the last rejected step: its start (s), size (s) and error
    h_rej = 0.0
    e_rej = 0.0
    # the step from a kink was led by the error control (rejected or failed there) or by
    # S_HKINK: its accepted size sets S_HKINK (not a kink's first step limited otherwise: the
    # run's first step h0 at its start, a block end)
    kink_led = False
    while t < t_end - 1e-12 * max(1.0, abs(t_end)):
        if h > hmax:
            h = hmax
        if h > hcap:
            h = hcap
        # the step starts on a kink of the winch's schedule (its rate or acceleration jumps
        # at t): the line's response to the jump (an axial ringing) needs short steps that no
        # step before the kink announced
        on_kink = K.winch_kink(winch, t - 2.0 * KINK_GAP) <= t + KINK_GAP
        if on_kink and h >= ist[S_HKINK]:
            # at most what the last kink's first accepted step showed (S_HKINK, set below;
            # the steps before a kink, long on a smooth schedule, are no guide: from one they
            # failed Newton and were rejected 2-4 times before the error control took over)
            h = ist[S_HKINK]
            kink_led = True
        last = False
        hs = h
        if t + hs >= t_end - 1e-9 * hs:
            hs = t_end - t
            last = True
        # the winch's schedule is piecewise smooth (lumped/winch.py): end the step on its next
        # kink instead of stepping across it (the jump spoils the error estimate: rejections)
        kink = False
        tk = K.winch_kink(winch, t)
        if tk < t + hs and not (last and tk > t_end - 1e-9 * hs):
            hs = tk - t
            kink = True
            last = False
        if not have_jac:
            K.winch_prm(psoft, winch, t)  # the winch's top segment now (EA, c_int stay 0)
            soft_jacobians(r, v, prm, psoft, acc0, s_lo_r, s_di_r, s_up_r, s_lo_v, s_di_v,
                           s_up_v, True, False, 0.0, profile, arc)
            ist[S_NJAC] += 1
            ist[S_NRHS] += 1 + 6 * (3 if prm[P.I_ARC] == 0.0 else 5)  # soft_jacobians
            have_jac = True
            fresh = True
        dh = D_TR * hs
        # axial Newton tolerance / NEWTON_TOL: TEN_TOL of the largest tension (N)
        tmx = weight_scale(prm)
        for i in range(nseg):
            if ten0[i] > tmx:
                tmx = ten0[i]
        dten = TEN_TOL / NEWTON_TOL * tmx
        # ---- stage 2: trapezoid to t + gamma h
        t2 = t + GAMMA * hs
        th2 = 1.0 + GAMMA * hs / hp if have_prev else 0.0
        for i in range(nseg):
            for c in range(3):
                rb[i, c] = r[i, c] + dh * v[i, c]
                vb[i, c] = v[i, c] + dh * acc0[i, c]
                if have_prev:
                    # predictor: the previous step's cubic Hermite (v, acc at both of its
                    # ends) extrapolated to t + gamma h (third order; explicit Euler on the
                    # first step of a block), then put back on the segment lengths
                    v2[i, c] = _hermite(th2, hp, vp, accp, v, acc0, i, c)
                else:
                    v2[i, c] = v[i, c] + GAMMA * hs * acc0[i, c]
        _vehicle_w(pieces, table, y0, t2, r2, v2, vst, prm, winch)
        _project_predictor(r, rb, v2, dh, r2, rt, K.top_ratio(winch, t, t2))
        st, its, em2, nref = _stage(r2, v2, rb, vb, dh, t2, prm, pieces, table, y0, acc2,
                                    ten, lo, di, up, sinv, cp, g, vst, scale, MAXIT, sj, jm,
                                    ws, rt, dten, winch, profile, arc)
        ist[S_NRHS] += its
        ist[S_NREF] += nref
        slow = its > 4
        if st == 0:
            # ---- stage 3: BDF2 to t + h
            for i in range(nseg):
                for c in range(3):
                    rb[i, c] = r[i, c] + W_TR * hs * (v[i, c] + v2[i, c])
                    vb[i, c] = v[i, c] + W_TR * hs * (acc0[i, c] + acc2[i, c])
                    v3[i, c] = v[i, c] + (v2[i, c] - v[i, c]) / GAMMA  # predictor
            _vehicle_w(pieces, table, y0, t + hs, r3, v3, vst, prm, winch)
            _project_predictor(r, rb, v3, dh, r3, rt, K.top_ratio(winch, t, t + hs))
            st, its, em3, nref = _stage(r3, v3, rb, vb, dh, t + hs, prm, pieces, table, y0,
                                        acc3, ten, lo, di, up, sinv, cp, g, vst, scale, MAXIT,
                                        sj, jm, ws, rt, dten, winch, profile, arc)
            ist[S_NRHS] += its
            ist[S_NREF] += nref
            slow = slow or its > 4
        if st != 0:
            ist[S_NFAIL] += 1
            kink_led = kink_led or on_kink
            if not fresh and not on_kink:
                have_jac = False  # retry the step with fresh soft blocks
                continue
            # (from a kink the step is too long for the line's response to the jump, not
            # the soft blocks too old: halved at once, and not capped, the error control
            # takes it down from there)
            h = 0.5 * hs
            if not on_kink:
                hcap = 0.7 * hs
            if h < hmin:
                code = K.BLOWUP_NAN
                break
            continue
        # ---- error estimate, filtered by (I - d h J)^-1 (J and its factors: stage 3's)
        for i in range(nseg):
            for c in range(3):
                er[i, c] = hs * (E1 * v[i, c] + E2 * v2[i, c] + E3 * v3[i, c])
                ev[i, c] = hs * (E1 * acc0[i, c] + E2 * acc2[i, c] + E3 * acc3[i, c])
        # x_v: (I - dh A_v - dh^2 A_r) x_v = e_v + dh A_r e_r ;  x_r = e_r + dh x_v
        block_matvec(lo_r, di_r, up_r, er, tmp)
        for i in range(nseg):
            for c in range(3):
                tmp[i, c] = ev[i, c] + dh * tmp[i, c]
        block_solve(lo, sinv, cp, tmp, tmp)
        s = 0.0
        for i in range(nseg):
            for c in range(3):
                xr = (er[i, c] + dh * tmp[i, c]) / scale
                xv = hs * tmp[i, c] / scale
                s += xr * xr + xv * xv
        err = math.sqrt(s / (6 * nseg))
        if not math.isfinite(err):
            err = 1e10
        fac = 0.9 * err ** (-1.0 / 3.0) if err > 0.0 else 4.0
        fac = min(4.0, max(0.2, fac))
        if err > 1.0:
            ist[S_REJECT] += 1
            kink_led = kink_led or on_kink
            if t == t_rej and hs < h_rej and err < e_rej:
                # rejected again: the error fell as h^q with q from the two tries, not as the
                # h^3 the controller assumes (after a jump in the forcing's derivatives, the
                # winch's acceleration ramp (lumped/winch.py), q is ~1: h^3 took four tries)
                q = math.log(e_rej / err) / math.log(h_rej / hs)
                if q < 3.0:
                    fac = max(0.2, 0.9 * err ** (-1.0 / max(q, 1.0)))
            elif on_kink:
                # the first rejection from a kink: the error falls as h (the order the second
                # rejection found there, not h^3)
                fac = max(0.2, 0.9 / err)
            t_rej = t
            h_rej = hs
            e_rej = err
            h = hs * min(0.9, fac)
            if h < hmin:
                code = K.BLOWUP_NAN
                break
            if slow:
                have_jac = False
            continue
        if max(em2, em3) > lim:
            code = K.BLOWUP_STRETCH
            break
        # ---- accepted.  Tensions at the step end from the rhs at the new state
        if on_kink and kink_led and not (last or kink):
            # the next kink's first step: this one, scaled as the error falls from a kink
            # (as h: the order the rejections there show), to 0.8 of the tolerance
            ist[S_HKINK] = hs * min(2.0, max(0.2, 0.8 / err)) if err > 0.0 else 2.0 * hs
        kink_led = False
        t_new = t + hs
        _vehicle_w(pieces, table, y0, t_new, r3, v3, vst, prm, winch)
        rhs_of(r3, v3, prm, accs, ten1, profile, arc)
        ist[S_NRHS] += 1
        # samples inside (t, t + hs]: positions and velocities by cubic Hermite
        # interpolation; tensions linearly between the step ends (interpolated positions
        # would carry strain errors of the interpolation times EA)
        while nsamp < out_r.shape[0] and next_step <= step0 + nsteps:
            ts = t_origin + next_step * dt
            if ts > t_new + 1e-9 * hs and not (last and next_step == step0 + nsteps):
                break
            theta = (ts - t) / hs
            if theta > 1.0:
                theta = 1.0
            for i in range(nseg):
                for c in range(3):
                    rs[i, c] = _hermite(theta, hs, r, v, r3, v3, i, c)
                    vs_[i, c] = _hermite(theta, hs, v, acc0, v3, acc3, i, c)
            _vehicle(pieces, table, y0, ts, rs, vs_, vst)
            for i in range(n):
                for c in range(3):
                    out_r[nsamp, i, c] = rs[i, c]
                    out_v[nsamp, i, c] = vs_[i, c]
            for i in range(nseg):
                out_ten[nsamp, i] = (1.0 - theta) * ten0[i] + theta * ten1[i]
            out_step[nsamp] = next_step
            nsamp += 1
            next_step += k_out
        for i in range(nseg):
            ten0[i] = ten1[i]
            for c in range(3):
                vp[i, c] = v[i, c]
                accp[i, c] = acc0[i, c]
                r[i, c] = r3[i, c]
                v[i, c] = v3[i, c]
                acc0[i, c] = acc3[i, c]
        hp = hs
        have_prev = True
        t = t_new
        _vehicle_w(pieces, table, y0, t, r, v, vst, prm, winch)
        ist[S_STEPS] += 1
        fresh = False
        if hcap < math.inf:
            hcap *= 1.05
        if slow:
            have_jac = False
        if not (last or kink):
            h = hs * fac
        else:  # a step cut short (block end, a kink) does not shrink the next
            h = max(h, hs * fac) if hs < h else hs * fac
    ist[S_H] = h
    ist[S_HCAP] = hcap
    if carry:
        for i in range(nseg):
            for c in range(3):
                ist[N_IST + 3 * i + c] = acc0[i, c]
        ist[S_HAVE_ACC] = 1.0
    if code != K.OK:
        done = int(math.floor((t - t_origin) / dt + 1e-9)) - step0
        if done < 0:
            done = 0
        return code, done, nsamp
    # the state is at t_end exactly: snap the vehicle node
    _vehicle_w(pieces, table, y0, t_end, r, v, vst, prm, winch)
    return code, nsteps, nsamp
