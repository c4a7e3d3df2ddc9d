"""The lumped-mass right-hand side and the fixed-step RK4 loop, in numba (SI units).

Discretization (after Crist; PHYSICS.md "The lumped-mass model", DERIVATION.md conventions):
``N`` segments of unstretched length ``L0 = l / N``; node 0 is the body, node ``N`` is on the
vehicle (prescribed by lumped/path.py).  Segment ``j`` joins nodes ``j`` and ``j + 1``; its
unit tangent ``tau = (r_{j+1} - r_j) / L`` points towards the vehicle, as the paper's does.

Per segment (forces lumped half to each end node):

* tension, tension-only, Kelvin-Voigt: ``T = EA eps + c_int d(eps)/dt`` if ``eps = L/L0 - 1 > 0``
  and ``T >= 0``, else 0 (N); ``c_int`` (N s) is internal axial damping (it vanishes in rigid
  motion, so it does not move a steady state);
* hydrodynamic forces on the STRETCHED length ``L`` (DERIVATION.md), evaluated on the relative
  velocity ``V = (v_j + v_{j+1})/2 - current`` with the steady solver's own functions
  (steady/forces.py): normal drag ``f_n`` along ``n = -V_perp / |V_perp|`` (Eqs. 22-26),
  tangential drag ``f_t tau`` (Eq. 27, signed), side force ``f_s b`` with
  ``b = V x tau / |V x tau|`` (Eq. 28);
* wet weight ``w L0`` (Eq. 13, per UNSTRETCHED length) along ``-y``;
* Morison added mass ``m_a L0`` normal to the segment: half of ``m_a L0 (I - tau tau^T)`` goes
  into each end node's 3x3 mass matrix (per UNSTRETCHED length).

Node mass matrix ``M_i = m_i I + sum_adjacent (m_a L0 / 2)(I - tau tau^T)`` with
``m_i = m L0`` (interior) and ``m_0 = m L0 / 2 + M_B`` (body mass plus its added mass, isotropic,
Eq. 43).  The body node adds its wet weight ``w_B`` (Eq. 44) along ``-y``, its drag
``D(|V_B|)`` opposing ``V_B = v_0 - current`` (Eq. 42) and a depressor's lift
``(1/2) rho C_L A |V_B|^2`` along ``-y``.  A vacuum (rho = 0) has no fluid forces.

One pass over the segments: after segment ``j`` node ``j`` has all its loads, so its 3x3 system
is solved there; nothing is allocated in the right-hand side.
"""

from __future__ import annotations

import math

import numpy as np

from steady.forces import body_drag, normal_drag, side_force, tangential_drag
from towline.jit import njit

from .path import vehicle_state

# parameter vector layout (float64)
(I_EA, I_CINT, I_L0, I_MSEG, I_WSEG, I_MASEG, I_D, I_RHO, I_MU, I_CDLAW, I_CD, I_CTLAW, I_CT,
 I_KS, I_LAY, I_MB, I_WB, I_BLAW, I_CDA, I_DREF, I_CLA, I_CURX, I_CURY, I_CURZ,
 I_STRETCH) = range(25)
N_PRM = 25

OK, BLOWUP_NAN, BLOWUP_STRETCH = 0, 1, 2


@njit
def rhs(r, v, prm, acc, tension):
    """Accelerations of the free nodes 0..N-1 (m/s^2) into acc (n, 3); segment tensions (N)
    into tension (N,).  r, v: (N+1, 3) node positions (m) and velocities (m/s), node N on the
    vehicle.  Returns the largest segment strain (-)."""
    nseg = r.shape[0] - 1
    ea = prm[I_EA]
    cint = prm[I_CINT]
    l0 = prm[I_L0]
    mseg = prm[I_MSEG]
    wseg = prm[I_WSEG]
    maseg = prm[I_MASEG]
    d = prm[I_D]
    rho = prm[I_RHO]
    mu = prm[I_MU]
    cdlaw = int(prm[I_CDLAW])
    cd = prm[I_CD]
    ctlaw = int(prm[I_CTLAW])
    ct = prm[I_CT]
    ks = prm[I_KS]
    lay = prm[I_LAY]
    cx = prm[I_CURX]
    cy = prm[I_CURY]
    cz = prm[I_CURZ]
    inv_l0 = 1.0 / l0
    half_ma = 0.5 * maseg
    # loads carried to node j from segment j-1 (force, and added-mass tensor xx xy xz yy yz zz)
    gx = 0.0
    gy = 0.0
    gz = 0.0
    axx = 0.0
    axy = 0.0
    axz = 0.0
    ayy = 0.0
    ayz = 0.0
    azz = 0.0
    eps_max = -1.0
    for j in range(nseg):
        dx = r[j + 1, 0] - r[j, 0]
        dy = r[j + 1, 1] - r[j, 1]
        dz = r[j + 1, 2] - r[j, 2]
        L = math.sqrt(dx * dx + dy * dy + dz * dz)
        il = 1.0 / L
        tx = dx * il
        ty = dy * il
        tz = dz * il
        eps = L * inv_l0 - 1.0
        if eps > eps_max:
            eps_max = eps
        ten = 0.0
        if eps > 0.0:
            ldot = (tx * (v[j + 1, 0] - v[j, 0]) + ty * (v[j + 1, 1] - v[j, 1])
                    + tz * (v[j + 1, 2] - v[j, 2]))
            ten = ea * eps + cint * ldot * inv_l0
            if ten < 0.0:
                ten = 0.0
        tension[j] = ten
        # relative velocity of the segment to the fluid
        ux = 0.5 * (v[j, 0] + v[j + 1, 0]) - cx
        uy = 0.5 * (v[j, 1] + v[j + 1, 1]) - cy
        uz = 0.5 * (v[j, 2] + v[j + 1, 2]) - cz
        vt = ux * tx + uy * ty + uz * tz
        px = ux - vt * tx
        py = uy - vt * ty
        pz = uz - vt * tz
        vn = math.sqrt(px * px + py * py + pz * pz)
        ft = tangential_drag(vt, vn, d, rho, mu, ctlaw, ct) * L
        hx = ft * tx
        hy = ft * ty
        hz = ft * tz
        if vn > 0.0:
            fn = normal_drag(vn, d, rho, mu, cdlaw, cd) * L
            fs = side_force(vn, vt, d, rho, mu, ks, lay) * L
            ivn = 1.0 / vn
            # n = -V_perp / V_n ;  b = V x tau / V_n
            bx = (uy * tz - uz * ty) * ivn
            by = (uz * tx - ux * tz) * ivn
            bz = (ux * ty - uy * tx) * ivn
            hx += -fn * px * ivn + fs * bx
            hy += -fn * py * ivn + fs * by
            hz += -fn * pz * ivn + fs * bz
        hx *= 0.5
        hy *= 0.5
        hz *= 0.5
        hy -= 0.5 * wseg
        # node j: carried loads + lower half of segment j
        fx = gx + hx + ten * tx
        fy = gy + hy + ten * ty
        fz = gz + hz + ten * tz
        sxx = half_ma * (1.0 - tx * tx)
        sxy = -half_ma * tx * ty
        sxz = -half_ma * tx * tz
        syy = half_ma * (1.0 - ty * ty)
        syz = -half_ma * ty * tz
        szz = half_ma * (1.0 - tz * tz)
        mxx = axx + sxx
        mxy = axy + sxy
        mxz = axz + sxz
        myy = ayy + syy
        myz = ayz + syz
        mzz = azz + szz
        if j == 0:
            m = 0.5 * mseg + prm[I_MB]
            fy -= prm[I_WB]
            bvx = v[0, 0] - cx
            bvy = v[0, 1] - cy
            bvz = v[0, 2] - cz
            sp = math.sqrt(bvx * bvx + bvy * bvy + bvz * bvz)
            if sp > 0.0:
                dr = body_drag(sp, rho, mu, int(prm[I_BLAW]), prm[I_CDA], prm[I_DREF]) / sp
                fx -= dr * bvx
                fy -= dr * bvy
                fz -= dr * bvz
                fy -= 0.5 * rho * prm[I_CLA] * sp * sp
        else:
            m = mseg
        mxx += m
        myy += m
        mzz += m
        # solve the symmetric 3x3 system (adjugate / determinant)
        c00 = myy * mzz - myz * myz
        c01 = mxz * myz - mxy * mzz
        c02 = mxy * myz - mxz * myy
        c11 = mxx * mzz - mxz * mxz
        c12 = mxy * mxz - mxx * myz
        c22 = mxx * myy - mxy * mxy
        idet = 1.0 / (mxx * c00 + mxy * c01 + mxz * c02)
        acc[j, 0] = (c00 * fx + c01 * fy + c02 * fz) * idet
        acc[j, 1] = (c01 * fx + c11 * fy + c12 * fz) * idet
        acc[j, 2] = (c02 * fx + c12 * fy + c22 * fz) * idet
        # carry the upper half of segment j to node j + 1
        gx = hx - ten * tx
        gy = hy - ten * ty
        gz = hz - ten * tz
        axx = sxx
        axy = sxy
        axz = sxz
        ayy = syy
        ayz = syz
        azz = szz
    return eps_max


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


@njit
def run_block(r, v, t_origin, step0, nsteps, dt, k_out, prm, pieces, table, y0,
              out_r, out_v, out_ten, out_step):
    """Advance (r, v) in place by up to nsteps RK4 steps of dt (s) from global step step0
    (t = t_origin + step * dt, so a restart reproduces the times bit for bit).

    After every global step that is a multiple of k_out a sample (positions, velocities,
    tensions, step number) is written to out_*.  Stops early on a blow-up: a non-finite state
    (code 1) or a segment strain above prm[I_STRETCH] (code 2); the state is then the last good
    one.  Returns (code, steps done, samples written)."""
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
        vehicle_state(pieces, table, y0, th, vsh)  # stages 2 and 3 share t + dt/2
        vehicle_state(pieces, table, y0, t1, vs1)  # stage 4 and the step's end share t + dt
        emax = rhs(r, v, prm, acc, ten)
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
        rhs(rs, vs_, prm, acc, ten)
        for i in range(nseg):
            for c in range(3):
                kr[i, c] += 2.0 * vs_[i, c]
                kv[i, c] += 2.0 * acc[i, c]
                rs[i, c] = r[i, c] + h2 * vs_[i, c]
                vs_[i, c] = v[i, c] + h2 * acc[i, c]
        # stage 3
        _put_vehicle(vsh, rs, vs_)
        rhs(rs, vs_, prm, acc, ten)
        for i in range(nseg):
            for c in range(3):
                kr[i, c] += 2.0 * vs_[i, c]
                kv[i, c] += 2.0 * acc[i, c]
                rs[i, c] = r[i, c] + h * vs_[i, c]
                vs_[i, c] = v[i, c] + h * acc[i, c]
        # stage 4
        _put_vehicle(vs1, rs, vs_)
        rhs(rs, vs_, prm, acc, ten)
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
                rhs(r, v, prm, acc, ten)
                for i in range(n):
                    for c in range(3):
                        out_r[nsamp, i, c] = r[i, c]
                        out_v[nsamp, i, c] = v[i, c]
                for i in range(nseg):
                    out_ten[nsamp, i] = ten[i]
                out_step[nsamp] = step + 1
                nsamp += 1
    return code, done, nsamp


@njit
def tensions(r, v, prm, out):
    """Segment tensions (N) of a state into out (N,); returns the largest strain."""
    acc = np.empty_like(r)
    return rhs(r, v, prm, acc, out)


@njit
def rhs_loop(r, v, prm, acc, ten, reps):
    """reps evaluations of the right-hand side (for the benchmark's ns per node per RHS)."""
    s = 0.0
    for _ in range(reps):
        s += rhs(r, v, prm, acc, ten)
    return s
