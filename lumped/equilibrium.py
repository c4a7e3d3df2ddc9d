"""The lumped model's discrete steady state, solved directly, and its linear stability (SI).

Steady state.  In a steady turn every node moves rigidly with the vehicle: seen from the frame
turning with it the shape is frozen, so in inertial terms node i has velocity
``v_i = Omega J x (r_i - c)`` and acceleration ``a_i = -Omega^2 (r_i - c)_horizontal`` (c the
turn centre, Omega = U kappa, docs/DERIVATION.md section 1; the paper's Eqs. 1-2).  The equilibrium is the
nonlinear system, in the 3N free node positions (node N is the vehicle, fixed),

    g_i(r) = acc_i(r, v(r)) + Omega^2 (r_i - c)_h = 0,          i = 0..N-1,

with ``acc`` the very right-hand side the time stepper integrates (lumped/kernel.py ``rhs_of``:
tension, drag, side force, Morison added mass, weight, body loads).  Straight tow: Omega = 0,
every node moves with the vehicle's velocity and g = acc.  Internal damping vanishes in rigid
motion (segment lengths constant), so it does not enter.  Coordinates: the vehicle frame at
heading 0 (x forward, y up, z starboard, origin at the vehicle; turn centre at z = -1/kappa).

Newton on g with the block-tridiagonal Jacobian dg/dr (colored finite differences,
lumped/implicit.py) and block Thomas solves, damped by backtracking on |g|; the first guess is
the continuum (elastic, Morison added mass) steady solution at the nodes' unstretched arc
lengths ``s_i = i l / N`` (steady.solver.solve + shape_in_vehicle_frame), so the Newton
iterations only remove the O(1/N^2) lumping error.

Stability.  About an equilibrium, with rotating-frame node positions q and velocities u of the
free nodes (state x = (q, u), 6N), the equations of motion in the turning frame are

    dq/dt = u,   du/dt = acc(q, Omega J x (q - c) + u) - 2 Omega J x u - Omega J x (Omega J x (q - c))

(Coriolis and centrifugal terms; acc is rotation covariant, so it can be evaluated with the
rotating components at the instant the frames coincide).  ``acc = M(q)^-1 F`` already solves
with the node mass matrices including the Morison added mass, so the linearization
``dx/dt = A x`` with

    A = [[0, I], [A_r + A_v W - W^2, A_v - 2 W]],   W = Omega [J x]  (block diagonal)

is the generalized eigenproblem ``(lambda^2 M + lambda C + K) x = 0`` reduced by M^-1, with the
derivative of M(q) included.  Eigenvalues with a positive real part are unstable modes.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from towline.steady.model import System
from towline.errors import InputError, SolverError
from towline.jit import njit

from . import frames
from . import kernel as K
from . import packing as P
from .implicit import acc_jacobians, arc_update, block_factor, block_solve, soft_params
from .kernel import rhs, rhs_of
from .model import LumpedOptions, discretize


# ----------------------------------------------------------------------------- the solve
# Newton's iteration and the dense linearization are Python driving compiled kernels (the
# right-hand side lumped/kernel.py _rhs, the Jacobian blocks lumped/implicit.py soft_jacobians
# and assemble_ws, the block solves, arc_update), each compiled once and shared with the
# implicit stepper.  As compiled kernels of their own, newton_equilibrium and
# rotating_jacobian cost ~4.5 CPU s of every first run (their own typing and lowering, and
# LLVM optimizing and emitting again every callee linked into each: benchmarks/
# bench_compile.py), for loops over 3N numbers between kernel calls.  The floating-point
# operations are the same, in the same order (elementwise numpy, or Python floats where a
# sum's order matters): the same numbers, bit for bit.
@njit(inline="always", python=True)
def set_rigid(r, v, omega, cz, u):
    """Velocities (m/s) of points r moving rigidly with the vehicle (heading-0 vehicle frame):
    rotation Omega J about (0, *, cz) in a turn, translation (u, 0, 0) if omega == 0.
    Whole columns: numpy from Python, the same elementwise operations compiled (arc_couplings)."""
    if omega != 0.0:
        v[:, 0] = omega * (r[:, 2] - cz)
        v[:, 1] = 0.0
        v[:, 2] = -omega * r[:, 0]
    else:
        v[:, 0] = u
        v[:, 1] = 0.0
        v[:, 2] = 0.0


def eq_residual(r, v, prm, omega, cz, u, acc, ten, g):
    """g_i = acc_i(r, v(r)) + Omega^2 (r_i - c)_h (m/s^2), i = 0..N-1; returns max strain."""
    set_rigid(r, v, omega, cz, u)
    emax = rhs(r, v, prm, acc, ten)
    n = r.shape[0] - 1
    w2 = omega * omega
    g[:, 0] = acc[:n, 0] + w2 * r[:n, 0]
    g[:, 1] = acc[:n, 1]
    if omega != 0.0:
        g[:, 2] = acc[:n, 2] + w2 * (r[:n, 2] - cz)
    else:
        g[:, 2] = acc[:n, 2]
    return emax


def eq_jacobian(r, v, prm, psoft, omega, acc0, lo, di, up):
    """Blocks dg_i/dr_j (1/s^2) of the steady-state residual: the rigid-motion rhs Jacobian
    (implicit.acc_jacobians: analytic axial law, colored differences for the rest) plus the
    centripetal term Omega^2 on x and z.  v must be the rigid velocities of r."""
    acc_jacobians(r, v, prm, psoft, acc0, lo, di, up, lo, di, up, False, True, omega)
    w2 = omega * omega
    di[:, 0, 0] += w2
    di[:, 2, 2] += w2


def _norm(g):
    """|g| (2-norm), the squares summed in g's order (as a compiled loop sums them)."""
    s = 0.0
    for x in g.ravel().tolist():
        s += x * x
    return math.sqrt(s)


def _maxabs(g):
    """max |g_k|, at least 0; a NaN is passed over (as the compiled loop's comparison does)."""
    a = np.abs(g)
    return float(np.max(a, initial=0.0, where=~np.isnan(a)))


def newton_equilibrium(r, v, prm, omega, cz, u, xtol, gtol, max_iter, info):
    """Solve g(r) = 0 in place (r: (N+1, 3), node N fixed).  Damped Newton: full steps while
    |g| falls, else halving (down to 1/1024; then the step is taken anyway).
    info[0] = iterations, info[1] = max |g| (m/s^2), info[2] = last max |step| (m),
    info[3] = max strain.  Returns 0 converged: max |g| <= gtol (m/s^2) AND the step small
    (max |step| < xtol, or a plateau of the step below 1e4 xtol: the round-off level of g for
    stiff cables at large N) -- a small step alone is not enough (a stalled line search makes
    small steps far from a root); 1 not converged, 2 singular Jacobian, 3 non-finite."""
    n = r.shape[0] - 1
    acc = np.empty_like(r)
    ten = np.empty(n)
    g = np.empty((n, 3))
    gt = np.empty((n, 3))
    dx = np.empty((n, 3))
    r0 = np.empty((n + 1, 3))
    lo, di, up, sinv, cp = (np.zeros((n, 3, 3)) for _ in range(5))
    psoft = soft_params(prm)
    code = 1
    emax = eq_residual(r, v, prm, omega, cz, u, acc, ten, g)
    nrm = _norm(g)
    step = math.inf
    prev = math.inf
    it = 0
    while it < max_iter:
        if not math.isfinite(nrm):
            code = 3
            break
        eq_jacobian(r, v, prm, psoft, omega, acc, lo, di, up)
        if not block_factor(lo, di, up, sinv, cp):
            code = 2
            break
        np.negative(g, out=dx)
        block_solve(lo, sinv, cp, dx, dx)
        r0[:] = r
        lam = 1.0
        while True:
            arc_update(r0, dx, lam, r)
            emax = eq_residual(r, v, prm, omega, cz, u, acc, ten, gt)
            nt = _norm(gt)
            if (math.isfinite(nt) and nt <= (1.0 - 1e-4 * lam) * nrm) or lam < 1e-3:
                break
            lam *= 0.5
        it += 1
        step = _maxabs(r[:n] - r0[:n])
        g[:] = gt
        nrm = nt
        gmax = _maxabs(g)
        # converged; or stagnating at the round-off level (a plateau within 1e4 xtol); and
        # in both cases the residual itself at its round-off level
        if (step < xtol or (step < 1e4 * xtol and step > 0.5 * prev)) and gmax <= gtol:
            code = 0
            break
        prev = step
    gmax = _maxabs(g)
    info[0] = it
    info[1] = gmax
    info[2] = step
    info[3] = emax
    return code


def rotating_jacobian(r, v, prm, omega, cz, u, out):
    """The 6N x 6N linearization A of the turning-frame equations of motion about the
    equilibrium r (module doc), dense, state order (q_0..q_{N-1}, u_0..u_{N-1}), 3 components
    each: A = [[0, I], [A_r|rigid + Omega^2 P_h, A_v - 2 W]] with the block Jacobians of
    implicit.acc_jacobians (A_r|rigid = A_r + A_v W).  out (6N, 6N) zeroed by the caller."""
    n = r.shape[0] - 1
    acc0 = np.empty_like(r)
    ten = np.empty(n)
    set_rigid(r, v, omega, cz, u)
    rhs(r, v, prm, acc0, ten)
    psoft = soft_params(prm)
    lo_r, di_r, up_r, lo_v, di_v, up_v = (np.zeros((n, 3, 3)) for _ in range(6))
    acc_jacobians(r, v, prm, psoft, acc0, lo_r, di_r, up_r, lo_v, di_v, up_v, False, True,
                  omega)
    dlo, ddi, dup = (np.zeros((n, 3, 3)) for _ in range(3))
    acc_jacobians(r, v, prm, psoft, acc0, dlo, ddi, dup, lo_v, di_v, up_v, True, False,
                  omega)  # A_v (its non-rigid A_r is not needed)
    m3 = 3 * n
    k = np.arange(m3)
    out[k, m3 + k] = 1.0  # dq/dt = u
    i = np.arange(n)
    for a in range(3):
        row = m3 + 3 * i + a
        for b in range(3):
            out[row, 3 * i + b] = di_r[:, a, b]
            out[row, m3 + 3 * i + b] = di_v[:, a, b]
            out[row[1:], 3 * (i[1:] - 1) + b] = lo_r[1:, a, b]
            out[row[1:], m3 + 3 * (i[1:] - 1) + b] = lo_v[1:, a, b]
            out[row[:-1], 3 * (i[:-1] + 1) + b] = up_r[:-1, a, b]
            out[row[:-1], m3 + 3 * (i[:-1] + 1) + b] = up_v[:-1, a, b]
    # centrifugal: d/dq of -W^2 (q - c) = +Omega^2 on x, z;  Coriolis -2 W u
    w2 = omega * omega
    out[m3 + 3 * i, 3 * i] += w2
    out[m3 + 3 * i + 2, 3 * i + 2] += w2
    out[m3 + 3 * i, m3 + 3 * i + 2] -= 2.0 * omega
    out[m3 + 3 * i + 2, m3 + 3 * i] += 2.0 * omega


@njit
def arc_couplings(r, v, prm, omega, cz, u, out, profile, arc):
    """The couplings of node i to nodes i +- 2 into the linearization out (rotating_jacobian's
    layout), which the arc drag point (packing I_ARC: a segment's drag on the velocities of
    nodes j-1..j+2) adds and the block-tridiagonal Jacobians leave out: d acc_{i+-2} / d q_i
    (with the rigid velocities following q_i) and d acc_{i+-2} / d u_i, by colored forward
    differences of the rhs without tension (soft_params: the axial law couples neighbours
    only), five colors (node i's loads reach i-2..i+2).  The node mass matrix M_{i+-2} does
    not depend on q_i, so these are the acceleration's own derivatives.  profile, arc:
    kernel.variant(prm) (kernel.rhs_of)."""
    n = r.shape[0] - 1
    m3 = 3 * n
    psoft = soft_params(prm)
    set_rigid(r, v, omega, cz, u)
    acc0 = np.empty_like(r)
    acc = np.empty_like(r)
    ten = np.empty(n)
    rhs_of(r, v, psoft, acc0, ten, profile, arc)
    l0 = prm[P.I_LREF]
    hs = np.empty(n)
    xs = np.empty(n)
    for mat in range(2):
        for color in range(5):
            for k in range(3):
                for i in range(color, n, 5):
                    if mat == 0:
                        xs[i] = r[i, k]
                        tmp = r[i, k] + 1e-7 * l0
                        hs[i] = tmp - r[i, k]
                        r[i, k] = tmp
                        if k == 0:  # the rigid velocity follows (set_rigid)
                            v[i, 2] -= omega * hs[i]
                        elif k == 2:
                            v[i, 0] += omega * hs[i]
                    else:
                        tmp = v[i, k] + 1e-7 * (abs(v[i, k]) + 1.0)
                        hs[i] = tmp - v[i, k]
                        v[i, k] = tmp
                rhs_of(r, v, psoft, acc, ten, profile, arc)
                for i in range(color, n, 5):
                    if mat == 0:
                        r[i, k] = xs[i]
                set_rigid(r, v, omega, cz, u)
                for i in range(color, n, 5):
                    col = m3 * mat + 3 * i + k
                    for j in (i - 2, i + 2):
                        if 0 <= j < n:
                            for a in range(3):
                                out[m3 + 3 * j + a, col] = (acc[j, a] - acc0[j, a]) / hs[i]
    set_rigid(r, v, omega, cz, u)


# ----------------------------------------------------------------------------- Python API
def _motion(system: System, speed, curvature):
    tow = system.tow
    sp = float(tow.speed if speed is None else speed)
    if curvature is None:
        k = 0.0 if tow.straight else (1.0 if tow.turn == "port" else -1.0) / tow.turn_radius
    else:
        k = float(curvature)
    return sp, k


@dataclass
class Equilibrium:
    """A discrete steady state (SI), in the vehicle frame at heading 0 (x forward, y up, z
    starboard, origin at the vehicle): r (N+1, 3) node positions, body first, vehicle last;
    v (N+1, 3) their inertial velocities; tension (N,) per segment (N).  omega (rad/s, > 0
    port), curvature (1/m), speed (m/s), turn centre at z = cz (m; nan straight).
    iterations, residual (max |g|, m/s^2), step (last Newton step, m), seconds (Newton only),
    guess_seconds (continuum first guess), max_strain; continuation: the EA (N) of each
    stage when Newton needed continuation in EA (empty if it converged from the guess)."""

    r: np.ndarray
    v: np.ndarray
    tension: np.ndarray
    speed: float
    curvature: float
    omega: float
    cz: float
    iterations: int
    residual: float
    step: float
    seconds: float
    guess_seconds: float
    max_strain: float
    disc: Any = field(repr=False)
    guess: np.ndarray | None = field(repr=False, default=None)
    continuation: tuple[float, ...] = ()

    @property
    def n_segments(self) -> int:
        return self.r.shape[0] - 1

    @property
    def body_radius(self) -> float:
        """Body's distance from the turn centre (m; nan straight)."""
        if self.omega == 0.0:
            return math.nan
        return float(math.hypot(self.r[0, 0], self.r[0, 2] - self.cz))

    @property
    def depth(self) -> float:
        """Body below the vehicle (m)."""
        return float(-self.r[0, 1])

    def state_at(self, vs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Inertial (r, v) of this steady state for a vehicle at state vs (path.Path.state(t):
        position, heading vs[9])."""
        h = float(vs[9])
        return frames.to_inertial(self.r, vs[0:3], h), frames.rotate_to_inertial(self.v, h)


def _restretch(xyz: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    """(N+1, 3) positions rebuilt from the vehicle (node N at the origin) down: segment j keeps
    the direction of xyz's chord j and gets the length lengths[j] (m)."""
    n = len(lengths)
    out = np.zeros_like(xyz)
    for j in range(n - 1, -1, -1):
        d = xyz[j + 1] - xyz[j]
        out[j] = out[j + 1] - d / np.linalg.norm(d) * lengths[j]
    return out


def continuum_guess(system: System, n_segments: int, EA, speed: float, curvature: float,
                    solution=None, prm=None) -> np.ndarray:
    """(N+1, 3) vehicle-frame node positions from the continuum steady solution (elastic, same
    EA: N, or one per section; Morison added mass), or from a given steady Solution, at
    s_i = i l / N, or at the nodes of the packed line prm (lumped/packing.py: segment lengths
    and EA per segment).

    The chord of a curved cable is shorter than its arc (by L0^3 kappa^2 / 24), which for a
    coarse N can exceed the elastic stretch L0 T / EA and leave segments slack (no axial
    stiffness: a singular Newton matrix).  So the guess is rebuilt from the vehicle down: each
    segment keeps its continuum chord direction and gets the length L0 (1 + T(s_mid) / EA)."""
    if solution is None:
        from .steady_link import steady_solution

        solution, res = steady_solution(system, EA, speed=speed, curvature=curvature,
                                        current=system.tow.current if curvature == 0.0 else 0.0)
        if solution is None:
            raise SolverError(f"no continuum steady solution to start from: {res.message}")
    l_ = system.cable.length
    if prm is None:
        s = np.linspace(0.0, l_, n_segments + 1)
        L0 = np.full(n_segments, l_ / n_segments)
        ea = np.full(n_segments, float(EA[0]) if np.ndim(EA) else float(EA))
    else:
        s = np.minimum(P.node_arc_lengths(prm), l_)
        L0 = P.seg_slice(prm, P.G_L0)
        ea = P.seg_slice(prm, P.G_EA)
    pr = solution.profile(s)
    xyz = np.column_stack([pr.x, pr.y, pr.z]).astype(float)
    tm = 0.5 * (np.asarray(pr.T[1:]) + np.asarray(pr.T[:-1]))
    return _restretch(xyz, L0 * (1.0 + np.maximum(tm, 0.0) / ea))


GTOL_ROUNDOFF = 64.0  # residual tolerance, in units of g's round-off level (see residual_tol)
CONTINUATION_STRAIN = 1e-4  # strain T / EA of the first (softest) continuation stage
CONTINUATION_FACTOR = 10.0  # EA ratio between stages (halved in log when a stage fails)


def residual_tol(prm: np.ndarray, r: np.ndarray, g: float) -> float:
    """Newton's residual tolerance (m/s^2) for max |g|: GTOL_ROUNDOFF times the round-off level
    of the axial acceleration, eps EA |r|max / (L0 m L0) (a segment's length from coordinates
    of size |r|max carries an error eps |r|max; times EA / L0 on a node of mass m L0; the
    stiffest segment over the lightest node of a line of sections), and at least 1e-10 g.
    Measured: a converged N = 200, EA = 2e9 N whirl sits at 0.6 x that level."""
    n = int(prm[P.I_NSEG])
    stiff = float(np.max(P.seg_slice(prm, P.G_EA) * P.seg_slice(prm, P.G_IL0)))  # EA / L0
    nm = P.node_slice(prm, P.N_M)
    ms = float(np.min(nm[1:] if n > 1 else nm))  # the lightest node off the end body
    noise = np.finfo(float).eps * stiff * float(np.max(np.abs(r))) / ms
    return max(GTOL_ROUNDOFF * noise, 1e-10 * g)


def _newton(system, disc, guess, omega, czk, sp, xtol, max_iter):
    """(code, r, v, info) of newton_equilibrium from guess on discretization disc."""
    n = disc.n_segments
    r = np.ascontiguousarray(np.array(guess, dtype=float))
    r[n] = 0.0
    v = np.zeros_like(r)
    info = np.zeros(4)
    gtol = residual_tol(disc.prm, r, system.fluid.g)
    code = newton_equilibrium(r, v, disc.prm, omega, czk, sp, xtol, gtol, max_iter, info)
    return code, r, v, info


def _segment_tensions(r: np.ndarray, L0, EA) -> np.ndarray:
    """EA (|chord| / L0 - 1), clipped at 0 (N): the static tension of each segment (L0 (m), EA
    (N): numbers, or arrays per segment)."""
    return np.maximum(EA * (np.linalg.norm(np.diff(r, axis=0), axis=1) / L0 - 1.0), 0.0)


def _continuation(system, opts, disc, guess, omega, czk, sp, xtol, max_iter):
    """Newton on a stiff cable from an easier state: solve at EA_0 (strain
    CONTINUATION_STRAIN under the guess's largest tension), then raise EA by
    CONTINUATION_FACTOR a stage up to the target, each stage starting from the last solution
    re-stretched to the new EA (segment directions kept, lengths L0 (1 + T / EA)).  A stage
    that fails is retried with the square root of the factor, down to a factor of 1.05.  A line
    of sections scales every segment's EA by the same factor (its stiffest segment's EA is the
    one named).  Returns (code, r, v, info, [EA of every stage solved])."""
    from dataclasses import replace

    L0 = P.seg_slice(disc.prm, P.G_L0)
    eas = P.seg_slice(disc.prm, P.G_EA).copy()
    ea_t = float(eas.max())

    def stage(ea):
        """disc with every segment's EA scaled by ea / ea_t (the axial law alone: a steady
        state has no strain rate, so the damping does not matter)."""
        prm = disc.prm.copy()
        n = disc.n_segments
        prm[P.seg(n, P.G_EA):P.seg(n, P.G_EA) + n] = eas * (ea / ea_t)
        return replace(disc, prm=prm)

    tmax = float(np.max(_segment_tensions(guess, L0, eas)))
    ea = min(ea_t, max(tmax, 1e-12) / CONTINUATION_STRAIN)
    r = _restretch(guess, L0 * (1.0 + _segment_tensions(guess, L0, eas) / (eas * (ea / ea_t))))
    stages: list[float] = []
    fac = CONTINUATION_FACTOR
    ea_done = None
    r_done = None
    while True:
        d = disc if ea == ea_t else stage(ea)
        code, rr, v, info = _newton(system, d, r, omega, czk, sp, xtol, max_iter)
        if code == 0:
            stages.append(ea)
            if ea == ea_t:
                return code, rr, v, info, stages
            ea_done, r_done = ea, rr
        else:
            if ea_done is None:
                return code, rr, v, info, stages  # not even the softest stage
            fac = math.sqrt(fac)
            if fac < 1.05:
                return code, rr, v, info, stages
        ea = min(ea_t, ea_done * fac)
        ten = _segment_tensions(r_done, L0, eas * (ea_done / ea_t))
        r = _restretch(r_done, L0 * (1.0 + ten / (eas * (ea / ea_t))))


def equilibrium(system: System, n_segments: int | None = None, *,
                options: LumpedOptions | None = None, speed: float | None = None,
                curvature: float | None = None, guess: np.ndarray | None = None,
                solution=None, xtol: float = 1e-12, max_iter: int = 60,
                density=None, disc=None) -> Equilibrium:
    """The lumped model's steady state for a steady turn (curvature != 0, 1/m, > 0 port) or a
    straight tow (curvature 0), default the system's tow.

    guess: (N+1, 3) vehicle-frame positions to start from; else the shape of ``solution`` (a
    steady.solver.Solution), else the continuum solver's solution.  xtol: Newton stops when
    its step is below xtol * cable length and max |g| is at its round-off level
    (:func:`residual_tol`).  If Newton fails from the guess, continuation in EA from a soft
    cable (:func:`_continuation`; Equilibrium.continuation lists its stages).  density:
    (s_grid (m), rho (1/m)), a node density that places the nodes (model.layout) instead of
    options.grading.  Raises SolverError if neither converges."""
    opts = options if options is not None else LumpedOptions(
        n_segments=n_segments if n_segments is not None else 40)
    if n_segments is not None and opts.n_segments != n_segments:
        from dataclasses import replace
        opts = replace(opts, n_segments=n_segments)
    sp, k = _motion(system, speed, curvature)
    if k != 0.0 and sp <= 0.0:
        raise InputError("tow.speed", sp, "a speed > 0 (m/s) in a turn")
    # disc: a given discretization (a line after payout, lumped/convergence.py
    # line_discretization) instead of the options'
    disc = discretize(system, opts, density=density) if disc is None else disc
    n = disc.n_segments
    if k != 0.0 and (any(c != 0.0 for c in disc.current) or disc.profile is not None):
        raise InputError("lumped.current", list(disc.current), "no current in a steady turn")
    t0 = time.perf_counter()
    if guess is None:
        guess = continuum_guess(system, n, disc.section_EA, sp, k, solution,
                                prm=None if disc.layout.uniform else disc.prm)
    guess = np.asarray(guess, dtype=float)
    if guess.shape != (n + 1, 3) or not np.all(np.isfinite(guess)):
        raise InputError("guess", f"array of shape {guess.shape}", f"finite ({n + 1}, 3) positions")
    t1 = time.perf_counter()
    omega = sp * k
    cz = -1.0 / k if k != 0.0 else math.nan
    czk = cz if k != 0.0 else 0.0
    xt = xtol * system.cable.length
    code, r, v, info = _newton(system, disc, guess, omega, czk, sp, xt, max_iter)
    stages: list[float] = []
    if code != 0:
        g0 = guess.copy()
        g0[n] = 0.0
        code2, r2, v2, info2, stages = _continuation(system, opts, disc, g0, omega, czk, sp,
                                                     xt, max_iter)
        if code2 == 0:
            code, r, v, info = code2, r2, v2, info2
    t2 = time.perf_counter()
    if code != 0:
        why = {1: f"not converged in {max_iter} iterations (last step {info[2]:.3g} m, "
                  f"residual {info[1]:.3g} m/s^2)",
               2: "singular Jacobian", 3: "non-finite residual"}[code]
        raise SolverError(f"discrete steady state (N = {n}): {why}, also by continuation in EA")
    ten = np.empty(n)
    K.tensions(r, v, disc.prm, ten)
    return Equilibrium(r=r, v=v.copy(), tension=ten, speed=sp, curvature=k, omega=omega, cz=cz,
                       iterations=int(info[0]), residual=float(info[1]), step=float(info[2]),
                       seconds=t2 - t1, guess_seconds=t1 - t0, max_strain=float(info[3]),
                       disc=disc, guess=guess, continuation=tuple(stages))


# ----------------------------------------------------------------------------- stability
@dataclass
class Stability:
    """Linear stability of a discrete steady state in the turning frame.

    eigenvalues (6N complex, 1/s, sorted by decreasing real part); max_real (1/s); verdict
    'stable' | 'unstable' | 'marginal'; growth_time 1/max_real (s) when unstable;
    equilibrium: the Equilibrium linearized about."""

    eigenvalues: np.ndarray
    max_real: float
    verdict: str
    equilibrium: Equilibrium
    tol: float

    @property
    def stable(self) -> bool:
        return self.verdict == "stable"

    @property
    def growth_time(self) -> float:
        return 1.0 / self.max_real if self.max_real > 0 else math.inf

    def leading_mode(self) -> np.ndarray:
        return self.eigenvalues[0]

    def to_dict(self, n_eig: int = 6) -> dict[str, Any]:
        ev = self.eigenvalues[:n_eig]
        return {"verdict": self.verdict, "max_real": self.max_real,
                "leading_eigenvalues": [[float(e.real), float(e.imag)] for e in ev],
                "n_segments": self.equilibrium.n_segments}


def linearization(eq: Equilibrium) -> np.ndarray:
    """The dense 6N x 6N turning-frame system matrix A about eq (module doc)."""
    n = eq.n_segments
    a = np.zeros((6 * n, 6 * n))
    r = eq.r.copy()
    v = np.zeros_like(r)
    czk = eq.cz if eq.omega != 0.0 else 0.0
    rotating_jacobian(r, v, eq.disc.prm, eq.omega, czk, eq.speed, a)
    if eq.disc.prm[P.I_ARC] != 0.0:  # compiled only for a line that uses it
        arc_couplings(r, v, eq.disc.prm, eq.omega, czk, eq.speed, a, *K.variant(eq.disc.prm))
    return a


_BLAS = []


def _blas_lib():
    """numpy's bundled OpenBLAS (ctypes), or None."""
    if not _BLAS:
        lib = None
        try:
            import ctypes
            import glob
            import os

            d = os.path.join(os.path.dirname(np.__file__), "..", "numpy.libs")
            for f in glob.glob(os.path.join(d, "*openblas*")):
                cand = ctypes.CDLL(f)
                if hasattr(cand, "scipy_openblas_set_num_threads64_"):
                    lib = cand
                    break
        except Exception:  # pragma: no cover - another BLAS: leave it alone
            lib = None
        _BLAS.append(lib)
    return _BLAS[0]


def eigenvalues(a: np.ndarray) -> np.ndarray:
    """np.linalg.eigvals with numpy's OpenBLAS on one thread: a 240 x 240 eigenproblem takes
    40 ms single-threaded, but up to seconds when its threads spin against other processes on
    a loaded machine."""
    lib = _blas_lib()
    if lib is None:
        return np.linalg.eigvals(a)
    n0 = int(lib.scipy_openblas_get_num_threads64_())
    lib.scipy_openblas_set_num_threads64_(1)
    try:
        return np.linalg.eigvals(a)
    finally:
        lib.scipy_openblas_set_num_threads64_(n0)


def stability(system: System, solution=None, n_segments: int = 40, *,
              options: LumpedOptions | None = None, eq: Equilibrium | None = None,
              rel_tol: float = 1e-9) -> Stability:
    """Eigenvalues of the discrete model linearized about the steady state nearest the steady
    solver's ``solution`` (a steady.solver.Solution of this system; None: the continuum
    solver's solution for the system's tow) at N = n_segments, and a verdict.

    Verdict, with tol = rel_tol * max |lambda| (the round-off level of the finite-difference
    linearization relative to the stiff axial modes) + 1e-9 1/s:
    'unstable' if some eigenvalue has Re > tol (a mode grows as exp(Re t));
    'marginal' if the leading eigenvalue is real and within tol of 0 (a neutral static
    direction: at or next to a fold, where two steady solutions meet);
    'stable' otherwise -- including oscillatory modes whose damping is below tol: the
    high cable modes in a thin fluid (air, or the whirl cases) are damped only by a
    |Re| ~ 1e-7 .. 1e-5 1/s that the linearization cannot resolve against its stiffest
    mode, but they do not grow (max_real says how small the margin is)."""
    if eq is None:
        eq = equilibrium(system, n_segments, options=options, solution=solution)
    a = linearization(eq)
    ev = eigenvalues(a)
    ev = ev[np.argsort(-ev.real, kind="stable")]
    mr = float(ev[0].real)
    tol = rel_tol * float(np.max(np.abs(ev))) + 1e-9
    if mr > tol:
        verdict = "unstable"
    elif mr >= -tol and abs(ev[0].imag) <= tol:
        verdict = "marginal"
    else:
        verdict = "stable"
    return Stability(eigenvalues=ev, max_real=mr, verdict=verdict, equilibrium=eq, tol=tol)
