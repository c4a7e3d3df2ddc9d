"""lumped.drag_point = 'arc' (a segment's drag at its arc midpoint, lumped/packing.py
drag_stencil): the stencil against polynomials it must reproduce, the default left as it
was, issue 15's three N = 40 targets with grading 'mild' against the continuum (like with
like), the error still O(N^-2), both steppers settling on the option's discrete steady state,
and bad input.  Exact restart and mirror symmetry with it: tests/test_sections.py; its
linearization against dense differences: tests/test_equilibrium_steady.py."""

from dataclasses import replace

import numpy as np
import pytest

from towline.errors import InputError
from towline.lumped import equilibrium as E
from towline.lumped import kernel as K
from towline.lumped import packing as P
from towline.lumped.model import LumpedOptions, discretize, options_from_section
from towline.lumped.path import Leg
from towline.lumped.simulate import Simulation
from towline.scenario import build_system
from towline.steady.cases import preset
from towline.steady.model import Tow
from towline.validation.cases_sections import TWO_SECTIONS, line_errors


@pytest.fixture(scope="module")
def fig5():
    return build_system(preset("fig5")).system


def test_stencil_reproduces_cubics_and_stops_at_breaks():
    """Equal segments: (-1, 9, 9, -1) / 16 inside, the one-sided quadratic (3, 6, -1) / 8 next
    to a break, the chord for a segment alone between two breaks.  Graded segments: the
    velocity of any cubic in s (quadratic next to a break) at the arc midpoint, exactly; no
    weight on a node beyond a break."""
    w = P.drag_stencil(np.full(6, 2.0), (3,))
    assert np.allclose(w[1], [-1 / 16, 9 / 16, 9 / 16, -1 / 16], rtol=0, atol=1e-15)
    assert np.allclose(w[0], [0.0, 3 / 8, 6 / 8, -1 / 8], rtol=0, atol=1e-15)
    assert np.allclose(w[2], [-1 / 8, 6 / 8, 3 / 8, 0.0], rtol=0, atol=1e-15)
    assert np.allclose(P.drag_stencil(np.full(3, 1.0), (1, 2))[1], [0, 0.5, 0.5, 0], atol=0)
    rng = np.random.default_rng(3)
    L0 = rng.uniform(0.5, 3.0, 12)
    breaks = (4, 9)
    w = P.drag_stencil(L0, breaks)
    s = np.concatenate([[0.0], np.cumsum(L0)])
    cut = [0, 4, 9, 12]
    for j in range(12):
        a = max(c for c in cut if c <= j)
        b = min(c for c in cut if c > j)
        nodes = np.arange(j - 1, j + 3)
        assert np.all(w[j][(nodes < a) | (nodes > b)] == 0.0), j
        deg = int(np.count_nonzero(w[j])) - 1
        sm = s[j] + 0.5 * L0[j]
        for p in range(deg + 1):
            f = np.where((nodes >= 0) & (nodes <= 12), s[np.clip(nodes, 0, 12)] ** p, 0.0)
            assert abs(w[j] @ f - sm ** p) < 1e-11 * max(1.0, sm ** p), (j, p)


def test_default_is_the_chord_and_the_arc_code_reduces_to_it():
    """The default packs I_ARC = 0 and the chord's weights (RK4 compiles the chord in:
    arc_arg None).  With I_ARC = 1 and the chord's weights the arc code (both drivers and the
    implicit stepper's rhs) gives the chord's numbers bit for bit: the drag point is the only
    thing the option moves."""
    sysm = build_system(TWO_SECTIONS).system
    opts = LumpedOptions(n_segments=15, initial="hanging", stepper="rk4")
    sim = Simulation(sysm, [Leg(kind="turn", radius=40.0, direction="port", duration=1e9)],
                     opts, compare=False)
    prm = sim.disc.prm
    assert prm[P.I_ARC] == 0.0 and K.arc_arg(prm) is None
    assert np.array_equal(discretize(sysm, replace(opts, drag_point="chord")).prm, prm)
    chordw = prm.copy()
    chordw[P.I_ARC] = 1.0
    n = sim.n
    r, v = sim.r.copy(), sim.v.copy()
    v[:, 2] += np.linspace(0.0, 0.3, n)  # a velocity that varies along the line
    acc = [np.empty_like(r), np.empty_like(r)]
    ten = [np.empty(n - 1), np.empty(n - 1)]
    K.rhs(r, v, prm, acc[0], ten[0])
    K.rhs(r, v, chordw, acc[1], ten[1])
    assert np.array_equal(acc[0][:-1], acc[1][:-1]) and np.array_equal(ten[0], ten[1])
    for fn in (K._run_block_general, K._run_block_soa):
        res = []
        for p, arc in ((prm, None), (chordw, chordw)):
            o = (np.zeros((3, n, 3)), np.zeros((3, n, 3)), np.zeros((3, n - 1)),
                 np.zeros(3, dtype=np.int64))
            rr, vv = r.copy(), v.copy()
            assert fn(rr, vv, 0.0, 0, 300, sim.dt, 100, p.copy(), sim.path.pieces,
                      sim.path.table, sim.path.y0, *o, K.law_arg(p), None, None,
                      arc) == (K.OK, 300, 3)
            res.append((rr, vv, o[2]))
        assert all(np.array_equal(a, b) for a, b in zip(*res))


def test_all_three_targets_at_n40_with_mild_and_arc(fig5):
    """Issue 15's targets at N = 40 with lumped.grading = 'mild', drag_point = 'arc', against
    the continuum: straight-tow depth within 0.2 % and body-end segment tension within 1 % of
    T(l) (the straight tow moves every node at one velocity, so the drag point changes
    nothing there: measured 0.063 %, 0.78 %, as 'mild' alone), the turn's body radius within
    0.2 % (measured 0.080 %; the chord midpoint gives 0.396 %, uniform 0.388 %)."""
    straight = replace(fig5, tow=Tow(speed=fig5.tow.speed))
    s = line_errors(straight, 40, "mild", 0.0, "arc")
    assert abs(s["depth"]) < 0.002 and abs(s["seg0"]) < 0.01
    k = 1.0 / fig5.tow.turn_radius
    t = line_errors(fig5, 40, "mild", k, "arc")
    tc = line_errors(fig5, 40, "mild", k, "chord")
    assert abs(t["radius"]) < 0.002 < abs(tc["radius"])
    assert abs(t["radius"]) < 0.25 * abs(tc["radius"])


@pytest.mark.parametrize("grading", ["uniform", "mild"])
def test_arc_turn_error_is_still_second_order(fig5, grading):
    """N = 20, 40, 80 with the arc drag point: each doubling cuts the turn's body radius
    error ~4x (the midpoint rule's own O(L0^2) error stays)."""
    k = 1.0 / fig5.tow.turn_radius
    e = [abs(line_errors(fig5, n, grading, k, "arc")["radius"]) for n in (20, 40, 80)]
    for a, b in zip(e, e[1:]):
        assert 3.3 < a / b < 4.7, e


@pytest.mark.parametrize("stepper", ["rk4", "implicit"])
def test_time_domain_settles_on_the_arc_steady_state(stepper):
    """The two-section line with an in-line body (joint and body: one-sided stencils there),
    graded 'mild', drag point 'arc', started from the continuum shape: either stepper settles
    on the Newton equilibrium of the same line to 1e-6 of the length."""
    from _settle_helpers import settle_from_continuum

    line = build_system(TWO_SECTIONS).system
    opts = LumpedOptions(n_segments=15, window=20.0, output_interval=0.5, tol=1e-9,
                         stepper=stepper, grading="mild", drag_point="arc")
    sim = Simulation(line, [Leg(kind="turn", radius=40.0, direction="port",
                                until="converged")], opts, start="turn")
    assert sim.disc.prm[P.I_ARC] == 1.0
    eq, off, res, X = settle_from_continuum(sim)
    assert off > 1e-5 * 30.0
    assert res.status.reason == "converged", res.status
    assert np.abs(X - eq.r).max() < 1e-6 * 30.0
    chord = E.equilibrium(line, options=replace(opts, drag_point="chord"),
                          curvature=1.0 / 40.0)
    # the option moved the steady state by far more than the settling tolerance (2.8 mm)
    assert np.abs(chord.r - eq.r).max() > 50 * 1e-6 * 30.0


def test_bad_drag_point_names_the_field():
    for make in (lambda: LumpedOptions(drag_point="mid"),
                 lambda: options_from_section({"drag_point": "mid"})):
        with pytest.raises(InputError) as e:
            make()
        assert e.value.field == "lumped.drag_point"
        assert "'chord' or 'arc'" in str(e.value) and "\n" not in str(e.value)


def test_arc_is_refused_with_a_winch():
    """The stencil's weights follow the segment lengths; a winch changes the top one's."""
    sysm = build_system(TWO_SECTIONS).system
    legs = [Leg(kind="straight", duration=10.0, payout_rate=0.5)]
    with pytest.raises(InputError) as e:
        Simulation(sysm, legs, LumpedOptions(n_segments=15, drag_point="arc"))
    assert e.value.field == "lumped.drag_point" and "winch" in str(e.value)
