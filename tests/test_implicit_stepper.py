"""TR-BDF2 stepper (lumped/implicit.py) against the RK4 kernel on the turn-entry transient."""

import numpy as np
import pytest

from towline.steady.cases import preset
from towline.scenario import build_system

from towline.lumped import implicit as I
from towline.lumped import kernel as K
from towline.lumped.model import LumpedOptions
from towline.lumped.simulate import Simulation


@pytest.fixture(scope="module")
def entry():
    s = build_system(preset("fig5")).system
    # RK4's set-up (its dt is the sample grid both kernels step on)
    sim = Simulation(s, options=LumpedOptions(n_segments=20, output_interval=5.0,
                                              stepper="rk4"), compare=False)
    return s, sim


def _run(fn, sim, T, *extra):
    n = sim.n
    nst = int(round(T / sim.dt))
    ns = nst // sim.k_out + 2
    o = (np.zeros((ns, n, 3)), np.zeros((ns, n, 3)), np.zeros((ns, n - 1)),
         np.zeros(ns, dtype=np.int64))
    r, v = sim.r.copy(), sim.v.copy()
    res = fn(r, v, 0.0, 0, nst, sim.dt, sim.k_out, sim.disc.prm, sim.path.pieces,
             sim.path.table, sim.path.y0, *o, *extra)
    return res, o, r, v


def test_matches_rk4_sample_stream(entry):
    s, sim = entry
    T = 150.0
    ist = I.new_state(s.cable.length, tol=1e-5)
    ri, oi, r1, _ = _run(I.run_block, sim, T, ist, None, *K.variant(sim.disc.prm))
    rk, ok, r2, _ = _run(K.run_block, sim, T)
    assert ri[0] == rk[0] == K.OK and ri[1] == rk[1] and ri[2] == rk[2]
    ns = rk[2]
    assert np.array_equal(oi[3][:ns], ok[3][:ns])  # same sample steps (times)
    # body position over the whole history: within 1e-4 of the cable length (tol 1e-5 per
    # step; the error accumulates over ~100 steps)
    assert np.abs(oi[0][:ns, 0] - ok[0][:ns, 0]).max() < 1e-4 * s.cable.length
    assert np.abs(r1 - r2).max() < 1e-4 * s.cable.length
    # many RK4 steps per implicit step: the point of the stepper
    assert ist[I.S_STEPS] < ri[1] / 50


@pytest.fixture(scope="module")
def entry600(entry):
    s, sim = entry
    return _run(K.run_block, sim, 600.0)


@pytest.mark.parametrize("tol", [1e-3, 1e-4, 1e-6])
def test_robust_at_user_tolerances(entry, entry600, tol):
    """The default turn entry (fig5, N = 20) over 600 s, at step tolerances users pick.
    Regressions guarded: at tol 1e-4 the step used to collapse to ~0.03 s with the body 3 % of
    the length off (Newton's position test left the stiff axial modes unconverged), and
    Newton failed about twice per step (a frozen axial Jacobian).  Measured: body within
    3.3e-4 / 4.1e-4 / 2.8e-5 of the length of RK4 over every sample, tensions within
    0.44 / 0.77 / 0.04 % of the peak, 40 / 42 / 98 steps (RK4: 61560), 9 / 8 / 0 Newton
    retries.  Asserted with ~2-3x room: body < 1e-3 L (1e-4 L at 1e-6), tension < 2 % of the
    peak (interpolated linearly between step ends), fewer than 1 step per 300 RK4 steps,
    Newton retries below half the steps."""
    s, sim = entry
    rk, ok, _, _ = entry600
    ist = I.new_state(s.cable.length, tol=tol, n_nodes=sim.n)
    ri, oi, _, _ = _run(I.run_block, sim, 600.0, ist, None, *K.variant(sim.disc.prm))
    assert ri[0] == K.OK and ri[1] == rk[1] and ri[2] == rk[2]
    ns = rk[2]
    L = s.cable.length
    body = np.abs(oi[0][:ns, 0] - ok[0][:ns, 0]).max() / L
    assert body < (1e-4 if tol < 1e-5 else 1e-3)
    ten = (np.abs(oi[2][:ns] - ok[2][:ns]).max(axis=1) / ok[2][:ns].max(axis=1)).max()
    assert ten < 0.02
    assert ist[I.S_STEPS] < rk[1] / 300
    assert ist[I.S_NFAIL] < 0.5 * ist[I.S_STEPS]


def test_a_tolerance_that_never_converges_does_not_ask_below_round_off(tmp_path):
    """--tol 1e-30 (a run meant to go to --max-time) with the implicit stepper: the step
    tolerance in use stops at MIN_STEP_TOL (1e-12) instead of 1e-31 of the length, at which
    Newton failed at every step size at t = 0 (a blow-up); an explicit --step-tol above it is
    kept, one below it refused."""
    from towline.errors import InputError
    from towline.lumped.model import MIN_STEP_TOL

    system = build_system(preset("fig5")).system
    sim = Simulation(system, options=LumpedOptions(n_segments=8, stepper="implicit",
                                                   tol=1e-30, max_time=120.0))
    assert sim.step_tol == MIN_STEP_TOL
    res = sim.run([])
    assert res.status.reason == "finished", res.status.message
    assert "reached max_time" in res.status.message
    tight = Simulation(system, options=LumpedOptions(n_segments=8, stepper="implicit",
                                                     step_tol=1e-11))
    assert tight.step_tol == 1e-11  # min(step_tol, tol / 10) as before
    with pytest.raises(InputError, match="lumped.step_tol"):
        LumpedOptions(n_segments=8, stepper="implicit", step_tol=1e-15)
