"""Time steppers of the lumped-mass model behind one interface, and their registry.

The physics says what the derivative is (lumped/kernel.py ``rhs``, one right-hand side); a
stepper decides how to advance it (in the spirit of scipy's ``OdeSolver`` and MoorDyn's
``Time.hpp`` schemes).  A stepper is an object with:

* ``key``, ``label``: its name in ``[lumped] stepper`` / ``--stepper``, and a line for the
  run's metadata;
* ``grid(options, dt_auto, window_min) -> (dt, k_out, block_steps)``: the time grid of the run
  (s, steps per sample, steps per block; times are ``t_origin + step dt`` exactly);
* ``state(state, length, step_tol, n_nodes, options) -> state``: its carried state, new
  (state None) or the one a checkpoint kept, set to this run's step_tol (a float64 array
  saved in checkpoints, or None);
* ``advance(r, v, t_origin, step0, nsteps, dt, k_out, prm, pieces, table, y0, out_r, out_v,
  out_ten, out_step, state, winch=None) -> (code, steps done, samples written)``:
  kernel.run_block's contract (codes kernel.OK / BLOWUP_NAN / BLOWUP_STRETCH; winch: None for
  a line of fixed length, else lumped/winch.py's array, and prm then follows it in place);
* ``tol(state)``, ``set_tol(state, tol)``: its local error tolerance (fraction of the cable
  length; None for a fixed step), which the simulator tightens on a stalled leg;
* ``stats(state, state0)``: counters of the run (or None); ``solver_meta(meta, step_tol)``:
  its entries of the run's solver metadata; ``blowup_what(code, stretch_limit)``: what a
  blow-up code means for it.

A new stepper is one module in this package plus one line in ``REGISTRY`` below; the
simulator, checkpoints and the command line do not change.  (The modules are imported when a
stepper is first asked for: the command line lists the keys without compiling anything.)
"""

from __future__ import annotations

import importlib

#: key -> (module in this package, class)
REGISTRY = {
    "rk4": ("rk4", "RK4"),
    "implicit": ("trbdf2", "TRBDF2"),
}
KEYS = tuple(REGISTRY)
_made: dict = {}


def get(key: str):
    """The registered stepper named key (KeyError if none)."""
    if key not in _made:
        mod, cls = REGISTRY[key]
        _made[key] = getattr(importlib.import_module(f".{mod}", __name__), cls)()
    return _made[key]


__all__ = ["REGISTRY", "KEYS", "get"]
