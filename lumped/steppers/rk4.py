"""Classic fixed-step RK4 at the axial stability limit (lumped/kernel.py run_block)."""

from __future__ import annotations

import math

from .. import kernel as K
from .base import block_steps


class RK4:
    key = "rk4"
    label = "RK4 (fixed step, numba)"

    def grid(self, options, dt_auto, window_min):
        """dt: the automatic limit rounded so the output interval is a whole number of steps,
        or the user's dt; blocks of about a twentieth of the shortest convergence window."""
        if options.dt is None:
            k_out = max(1, math.ceil(options.output_interval / dt_auto - 1e-9))
            dt = options.output_interval / k_out
        else:
            dt = float(options.dt)
            k_out = max(1, round(options.output_interval / dt))
        return dt, k_out, k_out * max(1, block_steps(window_min, dt) // k_out)

    def state(self, state, length, step_tol, n_nodes, options):
        return None

    def resize_state(self, state, n_nodes, change):
        return None  # nothing carried per node

    def tol(self, state):
        return None  # a fixed step: no error tolerance

    def set_tol(self, state, tol):
        pass

    def advance(self, r, v, t_origin, step0, nsteps, dt, k_out, prm, pieces, table, y0,
                out_r, out_v, out_ten, out_step, state, winch=None):
        return K.run_block(r, v, t_origin, step0, nsteps, dt, k_out, prm, pieces, table, y0,
                           out_r, out_v, out_ten, out_step, winch)

    def stats(self, state, state0):
        return None

    def solver_meta(self, meta, step_tol):
        return meta

    def blowup_what(self, code, stretch_limit):
        return ("the state became non-finite (NaN/inf)" if code == K.BLOWUP_NAN else
                f"a segment stretched more than {stretch_limit:.3g}")
