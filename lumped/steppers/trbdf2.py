"""TR-BDF2 with error control (lumped/implicit.py run_block): the step follows the motion, not
the axial waves."""

from __future__ import annotations

import math

import numpy as np

from .. import implicit as I
from .. import kernel as K
from .base import block_steps


class TRBDF2:
    key = "implicit"
    label = ("TR-BDF2 (implicit, L-stable, error control, Newton on the block-tridiagonal "
             "Jacobian, numba)")

    def grid(self, options, dt_auto, window_min):
        """The stepper chooses its own steps; dt is only the time grid of the samples (times
        t_origin + step dt stay exact on restart)."""
        dt = float(options.output_interval)
        return dt, 1, block_steps(window_min, dt)

    def state(self, state, length, step_tol, n_nodes, options):
        if state is None:
            return I.new_state(length, tol=step_tol, n_nodes=n_nodes,
                               hmax=float(options.dt) if options.dt is not None else math.inf)
        # a restart keeps a tolerance tightened on its leg (Simulation's stall handling)
        state[I.S_TOL] = min(state[I.S_TOL], step_tol)
        return state

    def resize_state(self, state, n_nodes, change):
        """The carried state for a line of n_nodes nodes that gains (change +1: a node
        inserted below the vehicle, lumped/winch.py) or loses (-1: node N-1 removed) one: the
        last derivative of an inserted node is its lower neighbour's; the step size is kept
        (the inserted node follows the payout, WinchRun.follow_the_payout, so the state after
        the change is as smooth as before it)."""
        if state is None or state.shape[0] < I.N_IST + 3 * n_nodes:
            return state
        acc = state[I.N_IST:I.N_IST + 3 * (n_nodes - 1)].reshape(-1, 3)
        if change > 0:
            acc = np.concatenate([acc, acc[-1:]])
        else:
            acc = np.delete(acc, acc.shape[0] - 1, axis=0)
        return np.concatenate([state[:I.N_IST], acc.ravel(), np.zeros(3)])  # room: n nodes

    def tol(self, state):
        """The local error tolerance in use (fraction of the cable length)."""
        return float(state[I.S_TOL])

    def set_tol(self, state, tol):
        state[I.S_TOL] = tol

    def advance(self, r, v, t_origin, step0, nsteps, dt, k_out, prm, pieces, table, y0,
                out_r, out_v, out_ten, out_step, state, winch=None):
        return I.run_block(r, v, t_origin, step0, nsteps, dt, k_out, prm, pieces, table, y0,
                           out_r, out_v, out_ten, out_step, state, winch, *K.variant(prm))

    def stats(self, state, state0):
        keys = (I.S_STEPS, I.S_REJECT, I.S_NFAIL, I.S_NJAC, I.S_NRHS)
        d = {k: state[k] - state0[k] for k in keys}
        return {"steps": int(d[I.S_STEPS]), "rejected": int(d[I.S_REJECT]),
                "newton_failures": int(d[I.S_NFAIL]), "jacobians": int(d[I.S_NJAC]),
                "rhs_evaluations": int(d[I.S_NRHS]), "last_step_s": float(state[I.S_H])}

    def solver_meta(self, meta, step_tol):
        meta["step_tol"] = step_tol
        meta["sample_grid"] = meta["dt"]
        meta["dt"] = None
        return meta

    def blowup_what(self, code, stretch_limit):
        return ("the implicit step fell below its minimum (Newton failed at every step size)"
                if code == K.BLOWUP_NAN else
                f"a segment stretched more than {stretch_limit:.3g}")
