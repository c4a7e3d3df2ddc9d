"""Winch payout and haul-in: the deployed length against time, the top segment that follows
it, and the nodes inserted and removed at the top (SI units).

The winch (at the vehicle, node N) pays cable out or hauls it in at the rate ``dD/dt`` (m/s,
> 0 out).  Only the TOP segment (N-1, joining node N-1 and the vehicle) changes: its
unstretched length is ``L0_top(t) = D(t) - D_fix`` with ``D_fix`` the sum of the unstretched
lengths of the segments below it, which stay as they are.  Within a block of steps the
kernels set, at every stage time, the top segment's length-dependent fields and node N-1's
mass from ``D(t)`` (:func:`apply`, lumped/packing.py layout):

* ``L0``, ``1/L0``, half the wet weight ``w L0 / 2`` (Eq. 13) and half the normal added mass
  ``m_a L0 / 2`` of segment N-1 (c_int / L0 stays: ``c_int = zeta L0 sqrt(EA m)``,
  lumped/model.py);
* node N-1's mass ``m_{N-1} = (its fixed part) + m L0 / 2`` and its mass-matrix constants;
* I_MDOT = ``m (dD/dt) / 2`` (kg/s): the cable mass that node N-1 gains per second.  New cable
  leaves the drum with the cable's velocity there, ``v_d = v_N - (dD/dt) (r_N - r_{N-1}) /
  L0_top`` (:func:`drum_velocity`: the tow point's velocity less the payout along the top
  segment), so node N-1 feels the momentum flux ``I_MDOT (v_d - v_{N-1})`` (N;
  lumped/kernel.py): with the other half of the top segment's mass on the prescribed vehicle
  node, the line gains momentum ``m (dD/dt) v_d``, exactly what the paid-out cable carries,
  at the velocity the node bookkeeping below gives the vehicle node's share.  Hauling in
  (dD/dt < 0) takes mass away at the same velocity.  (The fluid's added mass is not the
  cable's: it brings no momentum.)
* I_L0DOT = ``dD/dt``: the top segment's internal damping acts on its strain rate,
  ``d(L/L0)/dt = (dL/dt - (L/L0) dL0/dt) / L0`` (as MoorDyn's line damping does when its
  unstretched length changes): paying out at speed u lengthens the segment at about u with
  its strain unchanged, and a damping on dL/dt alone would add a spurious tension
  ``c_int u / L0`` (~950 N at 1 m/s for examples/payout-turn.toml) and snap the top slack.

Nodes.  Every top segment stays between ``L_nom`` and ``2 L_nom``, ``L_nom`` the top piece's
segment length when the run starts (the segments of a piece between section joints and bodies
are equal, lumped/model.py layout): past ``2 L_nom`` a node is inserted at ``L_nom`` above
node N-1 (:meth:`Line.split`: the old top becomes a fixed segment of ``L_nom``, the new top
has the rest); below ``L_nom`` node N-1 is removed (:meth:`Line.merge`) unless it is a section
joint, an in-line body or the end body (then the winch may not haul in further:
:func:`schedule` refuses such a plan).  So no segment is ever shorter than the line's own
segments were: the RK4 stability limit of the run holds, whatever the winch does.  The
inserted node lies on the old top segment's chord at ``L_nom`` of unstretched length from
node N-1, its velocity interpolated the same way between node N-1's and the velocity of the
cable where it leaves the drum, ``v_N - (dD/dt) (L / L0) t`` (:func:`drum_velocity`; t the
top segment's unit tangent toward the vehicle): the material the vehicle node's half of the
top segment stands for is cable, not drum, and moves so.  Both new segments then keep the old
strain AND its rate (interpolating toward v_N itself gave the lower one the strain rate
(dD/dt) / l_top and the upper one its opposite: a jump of 2 c_int (dD/dt) / l_top between
them, ~950 N at 1 m/s in examples/payout-turn.toml, that yanked the new node along the line
at every insertion), and since the lumped masses are linear in the segment lengths the mass
and the momentum (the vehicle node's share at the drum's cable velocity) are conserved
exactly; with the winch at rest that is v_N.  A removed node's momentum goes to node N-2
(its mass grows by half of what the removed node carried) and to the vehicle; the velocity of
node N-2 is set so that the momentum of the line (vehicle node's share included, at the
drum's cable velocity before and after) is unchanged.

Then (:meth:`WinchRun.keep_accelerations`) the free nodes are moved, their velocities kept,
until each has the acceleration it had before the change (a new node: its lower
neighbour's), under the forces of the line as it now is: Newton on the right-hand side with
its Jacobian (the tension's analytic, the rest by colored differences), to BALANCE_TOL of
L_nom.  On the chord a new node is off the
balance of the loads it now carries (its halves of the two segments' weight and drag, which
the old top segment lumped on its ends; the strain is measured on the chord, so the refined
line's balance also sits a little further up the whole line): it rang at its segments'
transverse period, about 1 s and a few cm in examples/payout-turn.toml, and the implicit
stepper's error control resolved that with steps of tenths of a second after every
insertion.  Moving only the new node to its own balance stretches both new segments by the
square of the move (the line then sheds the extra tension); moving every node keeps the
tensions continuous.  The mass and the momentum are untouched (only positions move).
If Newton does not converge in BALANCE_ITER iterations the nodes stay where the change put
them.  (The kernels' momentum flux takes new cable at the same drum velocity; on v_N it
differed by I_MDOT (dD/dt) (L / L0) t, m (dD/dt)^2 / 2 along the line: 0.18 N in
examples/payout-turn.toml against ~700 N of top tension.)

Blocks end where the top length leaves ``[L_nom, 2 L_nom]`` (:func:`steps_in_range`, on the
run's own time grid), and the node is inserted or removed between blocks: the kernels see a
fixed node count, a restart from a checkpoint at any block end continues bit for bit.

The schedule (:func:`schedule`): ``D(t)`` piecewise quadratic.  A leg with ``payout_rate``
pays out (> 0) or hauls in (< 0) at that rate for its whole duration (the winch starts and
stops at once: the rate jumps, the length stays continuous).  A leg with a target ``length``
runs the winch on a trapezoidal speed profile from the leg's start: it accelerates at
``winch_accel`` to ``winch_speed``, runs at that speed and decelerates at ``winch_accel`` to
stop at the target exactly (a triangle peaking at ``sqrt(winch_accel |dL|)`` when the change
``dL`` is shorter than ``winch_speed^2 / winch_accel``).

Layout of the winch array ``wch`` (float64):

=============  =====  ===============================================================
index          unit   meaning
=============  =====  ===============================================================
W_DFIX         m      D_fix: unstretched length of segments 0 .. N-2
W_LNOM         m      L_nom (see above)
W_M            kg/m   mass per length of the top section
W_W            N/m    wet weight per length of the top section (Eq. 13)
W_MA           kg/m   normal added mass per length of the top section
W_NMFIX        kg     node N-1's mass without the top segment's half (half of segment
                      N-2's mass, plus a point body's virtual mass at the node)
W_H1           kg     half the normal added mass of segment N-2 (0 when N = 1)
W_NP           -      number of schedule pieces p
then p rows    t0 (s), D0 (m), u0 (m/s), a (m/s^2): D(t) = D0 + u0 tau + a tau^2 / 2,
of 4           tau = t - t0, from t0 to the next row's t0 (the last row: for ever)
=============  =====  ===============================================================
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from functools import cached_property

import numpy as np

from towline.errors import InputError
from towline.jit import njit

from towline.steady import description as D

from . import packing as P

(W_DFIX, W_LNOM, W_M, W_W, W_MA, W_NMFIX, W_H1, W_NP) = range(8)
N_WHDR = 8
N_WCOL = 4
#: m/s^2, the winch's acceleration when a leg gives a target length without winch_accel
DEFAULT_WINCH_ACCEL = 0.1
#: the top segment's bounds are L_nom (1 - EDGE) and 2 L_nom (1 + EDGE): a haul-in that
#: returns exactly to the starting length (L_nom up to round-off) keeps the starting nodes
EDGE = 1e-9
#: after nodes go in or out, Newton moves the free nodes until its correction is below this
#: fraction of L_nom (10 um on examples/payout-turn.toml's 10 m segments), in at most
#: BALANCE_ITER iterations
BALANCE_TOL = 1e-6
BALANCE_ITER = 8
#: a block is cut where the top segment would pass HI_CUT L_nom (a node goes in at block ends
#: once it is past 2 L_nom: Line.hi_cut)
HI_CUT = 2.5
#: s, a schedule piece starting this close after a step's start is taken as passed already
#: (next_kink): a step that landed on a kink ends a rounding error off it
KINK_GAP = 1e-9


@njit(inline="always")
def deployed(wch, t):
    """Deployed length D (m) and winch rate dD/dt (m/s) at time t (s)."""
    p = int(wch[W_NP])
    k = 0
    while k + 1 < p and wch[N_WHDR + N_WCOL * (k + 1)] <= t:
        k += 1
    o = N_WHDR + N_WCOL * k
    tau = t - wch[o]
    if tau < 0.0:
        tau = 0.0
    u0 = wch[o + 2]
    a = wch[o + 3]
    return wch[o + 1] + tau * (u0 + 0.5 * a * tau), u0 + a * tau


@njit(inline="always")
def apply(prm, wch, t):
    """Set prm's top segment (N-1), node N-1 and I_MDOT to the winch's state at time t (s)
    (module docstring)."""
    n = int(prm[P.I_NSEG])
    j = n - 1
    d, rate = deployed(wch, t)
    L0 = d - wch[W_DFIX]
    prm[P.seg(n, P.G_L0) + j] = L0
    prm[P.seg(n, P.G_IL0) + j] = 1.0 / L0
    prm[P.seg(n, P.G_HW) + j] = 0.5 * (wch[W_W] * L0)
    h2 = 0.5 * (wch[W_MA] * L0)
    prm[P.seg(n, P.G_HMA) + j] = h2
    nm = wch[W_NMFIX] + 0.5 * (wch[W_M] * L0)
    h1 = wch[W_H1]
    a = nm + (h1 + h2)
    prm[P.node(n, P.N_M) + j] = nm
    prm[P.node(n, P.N_IA) + j] = 1.0 / a
    prm[P.node(n, P.N_E1) + j] = a - h1
    prm[P.node(n, P.N_E2) + j] = a - h2
    prm[P.I_MDOT] = 0.5 * (wch[W_M] * rate)
    prm[P.I_L0DOT] = rate


@njit
def apply_at(prm, wch, t):
    """apply() from Python."""
    apply(prm, wch, t)


@njit
def steps_in_range(wch, t_origin, step0, nmax, dt, lo, hi):
    """How many steps from global step step0 (times t_origin + step dt, s) keep the top
    segment's length within [lo, hi] (m): the first k in 1..nmax whose step step0 + k has
    it outside, or nmax if none does."""
    for k in range(1, nmax + 1):
        d, _ = deployed(wch, t_origin + (step0 + k) * dt)
        L0 = d - wch[W_DFIX]
        if L0 > hi or L0 < lo:
            return k
    return nmax


def schedule_array(pieces: np.ndarray) -> np.ndarray:
    """A winch array holding only the schedule (for deployed_py)."""
    hdr = np.zeros(N_WHDR)
    hdr[W_NP] = pieces.shape[0]
    return np.concatenate([hdr, np.ascontiguousarray(pieces, dtype=float).ravel()])


def deployed_py(wch: np.ndarray, t) -> np.ndarray:
    """D (m) at the times t (s), (k,), from Python: deployed()'s arithmetic on arrays (a
    kernel call per time cost ~1 ms per batch of samples)."""
    t = np.atleast_1d(np.asarray(t, dtype=float))
    p = int(wch[W_NP])
    rows = wch[N_WHDR:N_WHDR + N_WCOL * p].reshape(p, N_WCOL)
    k = np.maximum(np.searchsorted(rows[:, 0], t, side="right") - 1, 0)
    tau = np.maximum(t - rows[k, 0], 0.0)
    return rows[k, 1] + tau * (rows[k, 2] + 0.5 * rows[k, 3] * tau)


@njit
def _deployed1(wch, t):
    d, _ = deployed(wch, t)
    return d


@njit
def _deployed_rate(wch, t):
    return deployed(wch, t)


@njit(inline="always")
def next_kink(wch, t):
    """The first time (s) later than t + KINK_GAP where the schedule's next piece starts
    (the winch's rate or acceleration jumps there: D(t) is only piecewise smooth), or inf
    if none does.  The implicit stepper ends a step there (lumped/implicit.py run_block):
    a step across the kink has its error estimate spoilt by the jump and is rejected."""
    p = int(wch[W_NP])
    for k in range(p):
        t0 = wch[N_WHDR + N_WCOL * k]
        if t0 > t + KINK_GAP:
            return t0
    return math.inf


# ----------------------------------------------------------------------------- schedule
def _profile(t0: float, d0: float, target: float, speed: float, accel: float):
    """Trapezoidal (or triangular) winch speed profile from d0 to target (m) starting at t0
    (s): its pieces [(t0, D0, u0, a)] and the time it ends (s)."""
    dl = target - d0
    if dl == 0.0:
        return [], t0
    s = 1.0 if dl > 0 else -1.0
    dist = abs(dl)
    if dist >= speed * speed / accel:
        ta = speed / accel
        da = 0.5 * speed * ta
        tc = (dist - 2.0 * da) / speed
        rows = [(t0, d0, 0.0, s * accel), (t0 + ta, d0 + s * da, s * speed, 0.0),
                (t0 + ta + tc, target - s * da, s * speed, -s * accel)]
        return rows, t0 + 2.0 * ta + tc
    up = math.sqrt(accel * dist)
    ta = up / accel
    rows = [(t0, d0, 0.0, s * accel), (t0 + ta, d0 + s * 0.5 * dist, s * up, -s * accel)]
    return rows, t0 + 2.0 * ta


def has_winch(legs) -> bool:
    """True if any leg pays out or hauls in."""
    return any(lg.payout_rate != 0.0 or lg.length is not None for lg in legs)


def schedule(path, length0: float, d_min: float) -> np.ndarray:
    """The pieces (p, 4) of D(t) for path (lumped/path.py Path; its known leg starts) from the
    length length0 (m) at its start.  Legs whose start is not known yet (after an open-ended
    leg the simulator has not ended) keep the length.  Raises InputError (naming the leg's
    field) for a target the winch cannot reach within a leg's duration, or a length below
    d_min (m) or not above 0."""
    rows = [(path.t_start, length0, 0.0, 0.0)]
    d = length0
    starts = list(path.leg_starts)
    for li, lg in enumerate(path.legs):
        t0 = starts[li]
        if not math.isfinite(t0):
            break
        t1 = starts[li + 1] if li + 1 < len(starts) else path.t_end
        if li + 1 < len(starts) and not math.isfinite(t1):
            t1 = math.inf
        pre = f"path.legs[{li}]"
        if lg.payout_rate != 0.0:
            if not math.isfinite(t1):
                raise InputError(f"{pre}.payout_rate", lg.payout_rate,
                                 "a rate on a leg with a duration or an angle (a cable that "
                                 "keeps paying out never settles: use a target length)")
            rows.append((t0, d, lg.payout_rate, 0.0))
            d = d + lg.payout_rate * (t1 - t0)
            rows.append((t1, d, 0.0, 0.0))
            field = f"{pre}.payout_rate"
        elif lg.length is not None:
            accel = lg.winch_accel if lg.winch_accel is not None else DEFAULT_WINCH_ACCEL
            prof, t_done = _profile(t0, d, lg.length, lg.winch_speed, accel)
            if t_done > t1 * (1.0 + 1e-12) + 1e-9:
                raise InputError(f"{pre}.length", lg.length,
                                 f"a length the winch reaches within the leg: from {d:.6g} m "
                                 f"at {lg.winch_speed:g} m/s (accel {accel:g} m/s^2) it takes "
                                 f"{t_done - t0:.6g} s, the leg lasts {t1 - t0:.6g} s")
            rows.extend(prof)
            d = float(lg.length)
            rows.append((t_done, d, 0.0, 0.0))
            field = f"{pre}.length"
        else:
            continue
        if not d >= d_min * (1.0 - 1e-12):
            raise InputError(field, getattr(lg, field.rsplit(".", 1)[1]),
                             f"a deployed length >= {d_min:.6g} m at the leg's end (it would "
                             f"be {d:.6g} m: the top section keeps at least one segment above "
                             "its lowest joint, in-line body or the end body)")
    # later rows at the same time replace earlier ones (a leg's start where the last ended)
    out: list[tuple] = []
    for r in rows:
        while out and out[-1][0] >= r[0]:
            out.pop()
        out.append(r)
    return np.array(out, dtype=float).reshape(-1, N_WCOL)


def length_extremes(pieces: np.ndarray) -> tuple[float, float]:
    """The smallest and largest D (m) of a schedule (its piece ends and turning points)."""
    vals = [float(pieces[0, 1])]
    for k in range(pieces.shape[0]):
        t0, d0, u0, a = pieces[k]
        vals.append(d0)
        if k + 1 < pieces.shape[0]:
            tau = pieces[k + 1, 0] - t0
            vals.append(d0 + tau * (u0 + 0.5 * a * tau))
            if a != 0.0 and 0.0 < -u0 / a < tau:
                tt = -u0 / a
                vals.append(d0 + tt * (u0 + 0.5 * a * tt))
    return min(vals), max(vals)


def system_at_length(system, length: float):
    """The steady.model System with its line paid out or hauled in to length (m): the top
    section (the cable itself if it has no sections) longer or shorter by the difference."""
    dl = float(length) - system.cable.length
    cable = replace(system.cable, length=float(length))
    if not system.sections:
        return replace(system, cable=cable)
    secs = list(system.sections)
    secs[-1] = replace(secs[-1], length=secs[-1].length + dl)
    return replace(system, cable=cable, sections=tuple(secs))


# ----------------------------------------------------------------------------- the line
#: the per-segment arrays of a Line (first axis N): EA (N), the section records of
#: steady/description.py (N, N_S) and the section index
SEG_KEYS = ("EA", "sections", "section")


@dataclass
class Line:
    """The deployed line: L0 (N,) m and the per-segment arrays of SEG_KEYS (EA in N, the
    section records of steady/description.py, the section index), the point bodies [(node,
    body record of steady/description.py)], the packing's scalars (rho, mu, current,
    stretch_limit, profile_table), the damping ratio zeta (c_int = zeta L0 sqrt(EA m)) and
    L_nom (m)."""

    L0: np.ndarray
    seg: dict
    bodies: list
    scalars: dict
    zeta: float
    l_nom: float

    @property
    def n(self) -> int:
        return int(self.L0.shape[0])

    @property
    def m(self) -> np.ndarray:
        """kg/m, the segments' mass per unstretched length."""
        return self.seg["sections"][:, D.S_M]

    def with_L0(self, L0: np.ndarray) -> "Line":
        """This line (as the run started) with the segments L0 (m): segments beyond the
        start's are the top section's (splits copy the top segment, merges remove one)."""
        n = L0.shape[0]
        n0 = self.n
        if n <= n0:
            seg = {k: np.concatenate([a[:n - 1], a[-1:]]) for k, a in self.seg.items()}
        else:
            seg = {k: np.concatenate([a, np.repeat(a[-1:], n - n0, axis=0)])
                   for k, a in self.seg.items()}
        return Line(L0=np.asarray(L0, dtype=float).copy(), seg=seg, bodies=self.bodies,
                    scalars=self.scalars, zeta=self.zeta, l_nom=self.l_nom)

    def _c_int(self) -> np.ndarray:
        """N s, each segment's internal damping, zeta L0 sqrt(EA m) (lumped/model.py)."""
        return self.zeta * self.L0 * np.sqrt(self.seg["EA"] * self.m)

    def top_damping(self) -> float:
        """N s/m, the top segment's c_int / L0 at L0 = L_nom (pack's arithmetic)."""
        c = self.zeta * self.l_nom * np.sqrt(self.seg["EA"][-1] * self.m[-1])
        return float(c / self.l_nom)

    def pack(self) -> np.ndarray:
        """prm for the line as it is (lumped/packing.py pack)."""
        s = self.seg
        return P.pack(**self.scalars, L0=self.L0, EA=s["EA"], c_int=self._c_int(),
                      sections=s["sections"], bodies=self.bodies)

    def pack_split(self, prm: np.ndarray) -> np.ndarray:
        """pack() of this line, made by split() from the line that prm packs (the same
        numbers: lumped/packing.py split_top)."""
        rec = self.seg["sections"]
        return P.split_top(prm, self.L0, self._c_int(), rec[:, D.S_M], rec[:, D.S_W],
                           rec[:, D.S_MA], self.bodies)

    @property
    def lo(self) -> float:
        """m, a top segment shorter than this loses its lower node (if it can)."""
        return self.l_nom * (1.0 - EDGE)

    @property
    def hi(self) -> float:
        """m, a top segment longer than this gets a node inserted (at a block end)."""
        return 2.0 * self.l_nom * (1.0 + EDGE)

    @property
    def hi_cut(self) -> float:
        """m, a block is cut where the top segment would grow past this (HI_CUT L_nom): a
        node goes in at the first block end after the top passes hi, unless that block
        pays out more than (HI_CUT - 2) L_nom."""
        return HI_CUT * self.l_nom * (1.0 + EDGE)

    def special_top(self) -> bool:
        """Node N-1 may not be removed: the end body, an in-line body or a section joint."""
        return self._special_top

    @cached_property
    def bounds(self) -> tuple:
        """(n, lo, hi, the lower bound a block is cut at (lo, or -inf if node N-1 may not go),
        hi_cut), for the winch's checks between blocks (one attribute, not five properties a
        block)."""
        return (self.n, self.lo, self.hi, -math.inf if self.special_top() else self.lo,
                self.hi_cut)

    @cached_property
    def _special_top(self) -> bool:
        # a line's nodes, bodies and sections never change (a split or merge makes a new
        # Line; only L0 is updated in place), and WinchRun.steps asks at every block
        n = self.n
        if n == 1:
            return True
        if any(int(b[0]) == n - 1 for b in self.bodies):
            return True
        return int(self.seg["section"][n - 2]) != int(self.seg["section"][n - 1])

    def d_fix(self) -> float:
        """m, the unstretched length of the segments below the top (D_fix)."""
        return self._d_fix

    @cached_property
    def _d_fix(self) -> float:
        # (only the top segment's L0 is updated in place: WinchRun.sync)
        return float(self.L0[:-1].sum())

    def s_special(self) -> float:
        """Arc length (m) of the highest node that can never be removed."""
        n = self.n
        top = int(self.seg["section"][n - 1])
        k = n - 1  # lowest node of the top piece: walk down while nodes are removable
        nodes = {int(b[0]) for b in self.bodies}
        while k > 0 and k not in nodes and int(self.seg["section"][k - 1]) == top:
            k -= 1
        return float(np.sum(self.L0[:k]))

    def winch(self, pieces: np.ndarray) -> np.ndarray:
        """The winch array (module docstring) for this line and a schedule."""
        n = self.n
        rec = self.seg["sections"]
        hdr = np.zeros(N_WHDR)
        hdr[W_DFIX] = self.d_fix()
        hdr[W_LNOM] = self.l_nom
        hdr[W_M] = rec[n - 1, D.S_M]
        hdr[W_W] = rec[n - 1, D.S_W]
        hdr[W_MA] = rec[n - 1, D.S_MA]
        nmfix = 0.0
        if n >= 2:
            nmfix = 0.5 * (rec[n - 2, D.S_M] * self.L0[n - 2])
            hdr[W_H1] = 0.5 * (rec[n - 2, D.S_MA] * self.L0[n - 2])
        nmfix += self._body_mass(n - 1)
        hdr[W_NMFIX] = nmfix
        hdr[W_NP] = pieces.shape[0]
        return np.concatenate([hdr, np.ascontiguousarray(pieces, dtype=float).ravel()])

    def _body_mass(self, node: int) -> float:
        """kg, the virtual mass of the point bodies at node (Eq. 43)."""
        return sum(float(b[1][D.B_M]) for b in self.bodies if int(b[0]) == node)

    def split(self, l_top: float, r: np.ndarray, v: np.ndarray, rate: float = 0.0):
        """Insert a node L_nom above node N-1 on a top segment of l_top (m) while the winch
        runs at rate (m/s): the new line and the state (r, v) with the node on the chord, its
        velocity interpolated between node N-1's and the cable's at the drum (module
        docstring)."""
        n = self.n
        f = self.l_nom / l_top
        rn = r[n - 1] + f * (r[n] - r[n - 1])
        vn = v[n - 1] + f * (drum_velocity(r[n - 1], r[n], v[n], l_top, rate) - v[n - 1])
        L0 = np.concatenate([self.L0[:-1], [self.l_nom, l_top - self.l_nom]])
        seg = {k: np.concatenate([a, a[-1:]]) for k, a in self.seg.items()}
        line = Line(L0=L0, seg=seg, bodies=self.bodies, scalars=self.scalars, zeta=self.zeta,
                    l_nom=self.l_nom)
        return (line, np.concatenate([r[:n], rn[None], r[n:]]),
                np.concatenate([v[:n], vn[None], v[n:]]))

    def merge(self, l_top: float, r: np.ndarray, v: np.ndarray, rate: float = 0.0):
        """Remove node N-1 below a top segment of l_top (m) while the winch runs at rate
        (m/s): the new line and state; node N-2 takes the momentum the removed node carried
        beyond its own share (module docstring)."""
        n = self.n
        m = self.m[n - 1]
        lb = float(self.L0[n - 2])
        L0 = np.concatenate([self.L0[:-2], [lb + l_top]])
        seg = {k: a[:-1].copy() for k, a in self.seg.items()}
        line = Line(L0=L0, seg=seg, bodies=self.bodies, scalars=self.scalars, zeta=self.zeta,
                    l_nom=self.l_nom)
        # momentum of nodes N-2, N-1 and the vehicle's share, before and after
        m_low = 0.5 * self.m[n - 3] * self.L0[n - 3] if n >= 3 else 0.0
        m_low += self._body_mass(n - 2)
        m_a = m_low + 0.5 * m * lb  # node N-2 before
        m_b = 0.5 * m * (lb + l_top)  # node N-1
        m_c = 0.5 * m * l_top  # the vehicle's share
        p = m_a * v[n - 2] + m_b * v[n - 1] + m_c * drum_velocity(r[n - 1], r[n], v[n], l_top,
                                                                  rate)
        m_a2 = m_low + 0.5 * m * (lb + l_top)
        m_c2 = 0.5 * m * (lb + l_top)
        v2 = np.delete(v, n - 1, axis=0)
        v2[n - 2] = (p - m_c2 * drum_velocity(r[n - 2], r[n], v[n], lb + l_top, rate)) / m_a2
        return line, np.delete(r, n - 1, axis=0), v2

    def top_of(self, d: float) -> float:
        """The top segment's unstretched length (m) at the deployed length d (m)."""
        return d - self.d_fix()

    def settle_layout(self, d: float) -> "Line":
        """The line after the winch has brought it to d (m), with splits and merges as the
        run makes them (the state is not needed: a layout only)."""
        line = self
        r = np.zeros((line.n + 1, 3))
        v = np.zeros((line.n + 1, 3))
        while True:
            top = line.top_of(d)
            if top > line.hi:
                line, r, v = line.split(top, r, v)
            elif top < line.lo and not line.special_top():
                line, r, v = line.merge(top, r, v)
            else:  # the top segment at d (a split or merge leaves it where it was made)
                return replace(line, L0=np.concatenate([line.L0[:-1], [top]]))

    def max_segments(self, d_max: float) -> int:
        """The most segments the line can have at deployed lengths up to d_max (m)."""
        s0 = self.s_special()
        below = self.n - int(round((np.sum(self.L0) - s0) / self.l_nom))
        k = int(math.floor((d_max - s0) / self.l_nom + 1e-9))
        return max(self.n, below + max(1, k))

    def mass(self) -> float:
        """The cable's mass in the water (kg): sum of m L0 over the segments."""
        return float(np.sum(self.m * self.L0))


class WinchRun:
    """A run's winch bookkeeping (lumped/simulate.py holds one when a leg pays out or hauls
    in): the line as it is (``line``), its packing ``prm`` and winch array ``wch`` (the
    kernels' arguments), the schedule of the path as far as it is known, the deployed length
    and the line's layout at each leg's end (``leg_lengths``, ``leg_lines``: the legs'
    steady references) and the stream's node count ``n_stream`` (the most nodes the plan can
    need).  SI.

    make() from the system, the path, the discretization and the options; then, between
    blocks: resize() at the state's time (nodes in or out), steps() to cut a block where the
    next node goes in or out, sync() after a block, rebuild() when a leg's end is decided."""

    def __init__(self, system, path, disc, zeta: float):
        import dataclasses

        from .path import Path

        self.system = system
        self.length0 = float(system.cable.length)
        self.line0 = line_of(disc, zeta)
        self.d_min = self.line0.s_special() + self.line0.l_nom
        self.lref = float(disc.prm[P.I_LREF])
        # every leg given an end: the lengths do not depend on when the legs start
        legs = [dataclasses.replace(lg, duration=1.0e6, until=None) if lg.open_ended else lg
                for lg in path.legs]
        plan = Path(legs=legs, speed0=path.speed0, heading0=path.heading0, pos0=path.pos0,
                    curvature0=path.curvature0, t_start=path.t_start)
        pcs = schedule(plan, self.length0, self.d_min)
        wp = schedule_array(pcs)
        ends = [plan.leg_starts[i + 1] if i + 1 < len(legs) else plan.t_end
                for i in range(len(legs))]
        self.leg_lengths = [float(deployed_py(wp, t1)[0]) for t1 in ends]
        self.d_max = length_extremes(pcs)[1]
        self.n_stream = self.line0.max_segments(self.d_max) + 1
        self.leg_lines = []  # the line's layout at each leg's end, as the run makes it
        line = self.line0
        k = 0
        for i, t1 in enumerate(ends):
            while k < pcs.shape[0] and pcs[k, 0] < t1 + 1e-9:
                line = line.settle_layout(float(deployed_py(wp, pcs[k, 0])[0]))
                k += 1
            line = line.settle_layout(self.leg_lengths[i])
            self.leg_lines.append(line)
        self.line = self.line0
        self.rebuild(path)
        self.repack(float(path.t_start))

    def max_tension(self) -> float:
        """N, the dt limits' tension bound (lumped/model.py discretize) for the longest line."""
        fl = self.system.fluid
        secs = self.system.line_sections()
        w = max(abs(c.wet_weight(fl)) for c in secs)
        return 3.0 * (abs(self.system.body.wet_weight(fl))
                      + sum(abs(ib.body.wet_weight(fl)) for ib in self.system.inline)
                      + math.fsum(abs(c.wet_weight(fl)) * c.length for c in secs)
                      + w * max(0.0, self.d_max - self.length0)) + 1e-9

    def rebuild(self, path) -> None:
        """The schedule of path as it is known (again when a leg's end is decided: the legs
        after it now start); prm keeps its state."""
        self.pieces = schedule(path, self.length0, self.d_min)
        self.wch = self.line.winch(self.pieces)
        self._top_at = None

    def repack(self, t: float, prm: np.ndarray | None = None) -> None:
        """prm (the line's pack(), or that packing given) and the winch array of the line as
        it is, at time t (s).  The finite-difference scale I_LREF stays the run's (the
        packing's mean would follow the top segment's length at the moment of packing, and a
        restart would differ)."""
        self.prm = self.line.pack() if prm is None else prm
        # the top segment's c_int / L0 as at L_nom: packed at the top's length of the moment,
        # zeta sqrt(EA m) L0 / L0 differs from it in the last bit for some lengths, and a
        # restart (restore: packed at the checkpoint's length) would not continue bit for bit
        n = self.line.n
        self.prm[P.seg(n, P.G_CL) + n - 1] = self.line.top_damping()
        self.prm[P.I_LREF] = self.lref
        self.wch = self.line.winch(self.pieces)
        apply_at(self.prm, self.wch, t)
        self._top_at = None  # (sync's (t, the top segment's L0 then), for resize)

    def restore(self, L0: np.ndarray, t: float) -> None:
        """The line of a checkpoint (its segments L0, m) at time t (s)."""
        self.line = self.line0.with_L0(np.asarray(L0, dtype=float))
        self.repack(t)

    def deployed(self, t) -> np.ndarray:
        return deployed_py(self.wch, t)

    def snapshot(self) -> tuple:
        """The line as it is (with its packing and winch array), for restore_snapshot: a
        batch of blocks (lumped/simulate.py) may put nodes in or out after a block whose end
        a decision then makes the state again."""
        return self.line, self.prm, self.wch

    def restore_snapshot(self, snap: tuple, t: float) -> None:
        """The line of a snapshot(), at time t (s) (sync: the top segment of t)."""
        self.line, self.prm, self.wch = snap
        self._top_at = None
        self.sync(t)

    def sync(self, t: float) -> None:
        """prm and the line's top segment at time t (s), after a block (the winch array's
        D_fix is the line's: the segments below the top stay as they were packed)."""
        apply_at(self.prm, self.wch, t)
        n = self.line.bounds[0]
        # apply's top length D(t) - D_fix (the same number as deployed() gives again;
        # P.seg(n, P.G_L0) + n - 1 inline)
        top = float(self.prm[P.N_HDR + P.G_L0 * n + n - 1])
        self.line.L0[-1] = top
        self._top_at = (float(t), top)

    def _change(self, d: float, packed: bool = False) -> int:
        """+1 if the top segment at the deployed length d (m) is past its upper bound (a node
        goes in), -1 if below its lower one and node N-1 may go (a node goes out), else 0.
        packed: the line is the one wch was packed for (its D_fix, not a sum again)."""
        return self._change_at(d - self.wch[W_DFIX] if packed else self.line.top_of(d))

    def _change_at(self, top: float) -> int:
        """_change for the top segment's unstretched length top (m)."""
        _, lo, hi, lo_cut, _ = self.line.bounds
        if top > hi:
            return 1
        if top < lo and lo_cut == lo:  # (lo_cut: -inf if node N-1 may not go)
            return -1
        return 0

    def needs_resize(self, t: float) -> bool:
        """True if resize() at time t (s) would insert or remove a node."""
        return self._change(_deployed1(self.wch, float(t))) != 0

    def resize(self, t: float, r, v, ist, stepper):
        """Insert or remove nodes at the top until the top segment is within its bounds at
        time t (s): (changed, r, v, ist) with the stepper's carried state resized."""
        at = self._top_at
        if at is not None and at[0] == t and self._change_at(at[1]) == 0:
            return False, r, v, ist  # (after sync at t, between blocks: mostly so)
        d, rate = _deployed_rate(self.wch, float(t))
        if self._change(d, packed=True) == 0:
            return False, r, v, ist
        from .implicit import N_BWS
        from .kernel import rhs

        acc = np.empty_like(r)
        rhs(r, v, self.prm, acc, np.empty(self.line.n))
        target = acc[:-1]  # each free node's acceleration (m/s^2) before
        new = []  # the nodes put in (their indices in the line as it ends)
        packed = self.prm  # the line's packing as it goes (None: pack it afresh)
        while True:
            top = self.line.top_of(d)
            n_old = self.line.n + 1
            change = self._change_at(top)
            if change > 0:
                self.line, r, v = self.line.split(top, r, v, rate)
                target = np.concatenate([target, target[-1:]])
                new.append(n_old - 1)
                packed = None if packed is None else self.line.pack_split(packed)
            elif change < 0:
                self.line, r, v = self.line.merge(top, r, v, rate)
                target = np.delete(target, n_old - 2, axis=0)
                new = [i for i in new if i < n_old - 2]
                packed = None
            else:
                break
            ist = stepper.resize_state(ist, n_old, change)
        if self.line.n + 1 > self.n_stream:
            from towline.errors import SolverError

            raise SolverError(f"the line grew to {self.line.n + 1} nodes, more than the "
                              f"{self.n_stream} planned")
        r, v = np.ascontiguousarray(r), np.ascontiguousarray(v)
        self.repack(t, packed)
        target = np.ascontiguousarray(target)
        ws = np.zeros((N_BWS, self.line.n, 3, 3))
        if self.keep_accelerations(r, v, target, ws) and rate > 0.0 and new:
            # the new nodes follow the payout (their velocities change, and with them the
            # drag: the nodes move again to the accelerations they had, with the last
            # balance's soft Jacobian blocks)
            self.follow_the_payout(new, d, rate, r, v)
            self.keep_accelerations(r, v, target, ws, reuse=True)
        return True, r, v, ist

    def follow_the_payout(self, new, d: float, rate: float, r: np.ndarray,
                          v: np.ndarray) -> None:
        """The nodes put in (indices new) after keep_accelerations moved them off their
        chords: each node's offset from the chord between the node below it and the vehicle
        grows as cable comes off the drum, and its velocity (v, in place) takes that growth,
        ``(dD/dt / L_above) delta_perp`` (delta_perp: the node's offset perpendicular to the
        chord, m; L_above: the unstretched length from the node to the vehicle, m; dD/dt > 0:
        paying out); the free nodes then share the momentum that added, so the line's
        momentum is unchanged (module docstring).  Why: a node between segments of lengths
        a and b balances its share of the weight and drag, w (a + b) / 2, with the kink
        T (1/a + 1/b) delta, so delta = w a b / (2 T) grows with the top segment b at
        delta dD/dt / b.  Without it the node moves with the chord and swings across it at its
        transverse period (about 1 s in examples/payout-turn.toml), which the implicit
        stepper's error control resolves with short steps."""
        n = self.line.n
        m = P.node_slice(self.prm, P.N_M)
        L0 = self.line.L0
        dp = [0.0, 0.0, 0.0]
        for i in new:  # (3-vectors as floats: numpy's per-call cost was most of this)
            a = r[i - 1].tolist()
            c = [x - y for x, y in zip(r[n].tolist(), a)]
            off = [x - y for x, y in zip(r[i].tolist(), a)]
            f = (off[0] * c[0] + off[1] * c[1] + off[2] * c[2]) / (c[0] * c[0] + c[1] * c[1]
                                                                     + c[2] * c[2])
            g = rate / (d - float(L0[:i].sum()))  # 1/s; d - sum: m, node to vehicle
            mi = float(m[i])
            for k in range(3):
                dv = g * (off[k] - f * c[k])
                v[i, k] += dv
                dp[k] += mi * dv
        v[:n] -= np.array(dp) / float(m.sum())

    def keep_accelerations(self, r: np.ndarray, v: np.ndarray, target: np.ndarray,
                           ws: np.ndarray | None = None, reuse: bool = False) -> bool:
        """Move the free nodes (r, in place; the velocities v stay) so that each has the
        acceleration target (n, 3; m/s^2) under the line's prm as it now is: Newton on
        rhs(r) = target with the Jacobian d acc / d r (lumped/implicit.py balance: the
        analytic tension blocks at every iterate, the soft ones by colored differences, block
        Thomas, in one compiled call), until the last correction is below BALANCE_TOL of
        L_nom (module docstring).  Returns False, r as it was, if that fails in BALANCE_ITER.
        ws, reuse: lumped/implicit.py balance's (ws None: its own)."""
        from .implicit import N_BWS, balance
        from .kernel import variant

        if ws is None:
            ws = np.zeros((N_BWS, self.line.n, 3, 3))
        return bool(balance(r, v, self.prm, target, BALANCE_TOL * self.line.l_nom,
                            BALANCE_ITER, ws, reuse, *variant(self.prm)))

    def steps(self, t_origin: float, step: int, nsteps: int, dt: float) -> int:
        """nsteps cut where the top segment would leave [lo, hi_cut] (a node goes out there
        or in, between blocks; paying out, a node goes in at the next block end after the
        top passes hi, so a block is cut only if it pays out more than half a segment)."""
        b = self.line.bounds
        return int(steps_in_range(self.wch, t_origin, step, nsteps, dt, b[3], b[4]))

    def pad(self, a: np.ndarray, fill) -> np.ndarray:
        """(k, n_act, ...) sample arrays to the stream's (k, n_stream, ...): the nodes on the
        drum at the tow point (fill 'last': the vehicle node repeated), their segments 0."""
        k, na = a.shape[0], a.shape[1]
        want = self.n_stream if a.ndim == 3 else self.n_stream - 1
        if na == want:
            return a
        out = np.empty((k, want) + a.shape[2:])
        out[:, :na] = a
        out[:, na:] = a[:, na - 1:na] if fill == "last" else 0.0
        return out


def drum_velocity(r_low: np.ndarray, r_top: np.ndarray, v_top: np.ndarray, l0: float,
                  rate: float) -> np.ndarray:
    """The cable's velocity (m/s) where it leaves the drum at the tow point: the tow point's
    v_top less the payout along the top segment (from r_low to r_top, m; unstretched length
    l0, m), rate (L / l0) t (rate: dD/dt, m/s; L / l0 the stretch; t the unit tangent toward
    the tow point).  The material the vehicle node's half of the top segment stands for
    moves with it (module docstring)."""
    if rate == 0.0:
        return v_top
    return v_top - (rate / l0) * (r_top - r_low)


def line_of(disc, zeta: float) -> Line:
    """The Line of a lumped/model.py Discretization (its seg_props)."""
    sp = disc.seg_props
    L0 = np.asarray(sp["L0"], dtype=float).copy()
    seg = {k: np.asarray(sp[k], dtype=float).copy() for k in SEG_KEYS}
    return Line(L0=L0, seg=seg, bodies=list(sp["bodies"]), scalars=dict(sp["scalars"]),
                zeta=zeta, l_nom=float(L0[-1]))


def lumped_mass(prm: np.ndarray, m_top: float) -> float:
    """The mass the lumped line carries (kg): the free nodes' masses (lumped/packing.py N_M:
    the cable's halves plus the point bodies' virtual masses) plus the vehicle node's half of
    the top segment, m_top L0_top / 2 (m_top: the top section's kg/m).  It equals the cable's
    mass in the water, sum m L0 (m times the deployed length on a uniform line), plus the
    bodies' virtual masses."""
    n = int(prm[P.I_NSEG])
    top = P.seg_slice(prm, P.G_L0)[n - 1]
    return float(np.sum(P.node_slice(prm, P.N_M))) + 0.5 * (m_top * top)


__all__ = ["Line", "WinchRun", "line_of", "schedule", "apply", "apply_at", "deployed", "steps_in_range",
           "has_winch", "length_extremes", "lumped_mass", "DEFAULT_WINCH_ACCEL"]
