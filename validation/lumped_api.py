"""The lumped simulator as the validation cases use it (imported lazily: lumped/ is optional
at import time of the registry).  SI throughout."""

from __future__ import annotations

from typing import Any

import numpy as np

from .common import stepper_options


def run_turn(system, n: int, *, dt: float | None = None, tol: float | None = None,
             max_time: float | None = None, initial: str = "steady", start: str = "turn",
             legs=None, keep_samples: bool = False, **opt):
    """Integrate the lumped model on the system's steady turn (or straight tow) until settled.

    Returns lumped.simulate.SimResult; its legs[0].settled / .steady / .diff_percent hold the
    settled body radius, depth, top tension and lag against the elastic Morison steady solver."""
    from towline.lumped.model import LumpedOptions
    from towline.lumped.path import Leg
    from towline.lumped.simulate import Simulation

    kw: dict[str, Any] = dict(n_segments=n, initial=initial, **opt)
    if dt is not None:
        kw["dt"] = dt
    if tol is not None:
        kw["tol"] = tol
    if max_time is not None:
        kw["max_time"] = max_time
    tow = system.tow
    if legs is None:
        if tow.straight:
            legs = [Leg(kind="straight", until="converged")]
            start = "straight"
        else:
            legs = [Leg(kind="turn", radius=tow.turn_radius, direction=tow.turn,
                        until="converged")]
    sim = Simulation(system, legs, LumpedOptions(**stepper_options(kw)), start=start)
    return sim.run(keep_samples=keep_samples), sim


def settled_vehicle_frame(res, sim) -> np.ndarray:
    """(N+1, 3) final node positions in the vehicle frame (x fwd, y up, z stb; m)."""
    from towline.lumped.frames import to_vehicle

    vs = sim.path.state(res.t)
    return to_vehicle(res.r, vs[0:3], float(vs[9]))


def segment_midpoint_s(length: float, n: int) -> np.ndarray:
    """Unstretched arc length (m, from the body) of each segment's midpoint."""
    return (np.arange(n) + 0.5) * length / n

