"""Graded segmentation (lumped/grading.py, lumped.grading = 'bend') on the paper's Fig. 5
case: the straight tow's discrete steady state against the continuum (elastic, Morison
added mass, same EA), like with like (segment tensions at their own midpoints), at N = 40
and under refinement; the turn's error still O(N^-2)."""

from dataclasses import replace

import pytest

from towline.lumped.model import LumpedOptions
from towline.scenario import build_system
from towline.steady.cases import preset
from towline.steady.model import Tow
from towline.validation.cases_sections import line_errors


@pytest.fixture(scope="module")
def fig5():
    return build_system(preset("fig5")).system


def _errors(sysm, n, grading, k):
    e = line_errors(sysm, n, grading, k)
    return e["depth"], e["seg0"], e["radius"], e


def test_straight_tow_targets_at_n40(fig5):
    """Issue targets at N = 40: depth within 0.2 % (uniform: 1.1 %), body-end segment tension
    within 1 % of T(l) (uniform: 4.6 %; 2.5 % even at N = 80).  Measured 0.004 %, 0.06 %."""
    straight = replace(fig5, tow=Tow(speed=fig5.tow.speed))
    du, su, _, _ = _errors(straight, 40, "uniform", 0.0)
    dg, sg, _, eq = _errors(straight, 40, "bend", 0.0)
    assert du > 0.01 and su > 0.04  # today's discretization, as the validation report has it
    assert dg < 0.002 and sg < 0.01
    assert eq["L0_min"] < 0.1 * eq["L0_max"]  # short segments where the tow bends


@pytest.mark.parametrize("kind", ["straight", "turn"])
def test_graded_error_is_still_second_order(fig5, kind):
    """N = 20, 40, 80 with the same grading: each doubling cuts the error ~4x."""
    sysm = fig5 if kind == "turn" else replace(fig5, tow=Tow(speed=fig5.tow.speed))
    k = 1.0 / fig5.tow.turn_radius if kind == "turn" else 0.0
    errs = [_errors(sysm, n, "bend", k) for n in (20, 40, 80)]
    keys = (0, 1) if kind == "straight" else (2,)
    for i in keys:
        e = [x[i] for x in errs]
        for a, b in zip(e, e[1:]):
            assert 3.3 < a / b < 4.7, (kind, i, e)


def test_bad_grading_names_the_field():
    from towline.errors import InputError
    with pytest.raises(InputError) as e:
        LumpedOptions(grading="fine")
    assert e.value.field == "lumped.grading"


def test_mild_meets_the_straight_tow_targets_at_n40_and_keeps_the_turn(fig5):
    """'mild' (a tenth of the nodes on the straight tow's bend) at N = 40: straight-tow depth
    within 0.2 % and body-end segment tension within 1 % of T(l) (measured 0.063 %, 0.78 %),
    and the turn's body radius error within 5 % of uniform's (0.396 % against 0.388 %; 'bend'
    costs the turn 2.7x).  The validation case grading-turn shows why no grading reaches the
    turn's 0.2 % at N = 40 (the best is 0.368 %)."""
    straight = replace(fig5, tow=Tow(speed=fig5.tow.speed))
    dm, sm, _, eq = _errors(straight, 40, "mild", 0.0)
    assert dm < 0.002 and sm < 0.01
    assert eq["L0_min"] > 0.15 * eq["L0_max"]  # milder than 'bend' (0.02): RK4's step
    k = 1.0 / fig5.tow.turn_radius
    ru = _errors(fig5, 40, "uniform", k)[2]
    rm = _errors(fig5, 40, "mild", k)[2]
    assert abs(rm - ru) < 0.05 * ru


def test_mild_meets_all_three_targets_at_n60(fig5):
    """At N = 60 'mild' meets all three (turn radius 0.175 %, straight depth 0.027 %, body-end
    tension 0.38 %); uniform does not (straight depth 0.54 %)."""
    straight = replace(fig5, tow=Tow(speed=fig5.tow.speed))
    dm, sm, _, _ = _errors(straight, 60, "mild", 0.0)
    rm = _errors(fig5, 60, "mild", 1.0 / fig5.tow.turn_radius)[2]
    assert dm < 0.002 and sm < 0.01 and rm < 0.002
    assert _errors(straight, 60, "uniform", 0.0)[0] > 0.002


@pytest.mark.parametrize("stepper", ["rk4", "implicit"])
@pytest.mark.parametrize("grading", ["bend", "mild"])
def test_graded_time_domain_settles_on_its_discrete_steady_state(stepper, grading):
    """A graded line (the two-section line with an in-line body of sections-turn) started
    from the continuum shape settles, with either stepper, on the Newton equilibrium of the
    same graded line to 1e-6 of the length."""
    import numpy as np

    from _settle_helpers import settle_from_continuum
    from towline.lumped.path import Leg
    from towline.lumped.simulate import Simulation
    from towline.validation.cases_sections import TWO_SECTIONS

    line = build_system(TWO_SECTIONS).system
    opts = LumpedOptions(n_segments=15, window=20.0, output_interval=0.5, tol=1e-9,
                         stepper=stepper, grading=grading)
    sim = Simulation(line, [Leg(kind="turn", radius=40.0, direction="port",
                                until="converged")], opts, start="turn")
    L0 = sim.disc.layout.L0
    assert L0.min() < 0.98 * L0.max()  # graded (uniform: 2 m in every piece)
    eq, off, res, X = settle_from_continuum(sim)
    assert off > 1e-5 * 30.0
    assert res.status.reason == "converged", res.status
    assert np.abs(X - eq.r).max() < 1e-6 * 30.0
