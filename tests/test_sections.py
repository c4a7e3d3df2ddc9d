"""Lines of sections with in-line point bodies in the lumped model: the hanging line against
its exact continuum solution, exact restart and mirror symmetry with sections and point
bodies, the two drivers of the right-hand side against each other, and bad input."""

import math

import numpy as np
import pytest

from towline.errors import InputError
from towline.lumped import kernel as K
from towline.lumped import packing as P
from towline.lumped.model import LumpedOptions, discretize, hanging_lengths
from towline.lumped.path import Leg
from towline.lumped.simulate import Simulation
from towline.scenario import build_system


def raw_line(**over):
    """A 30 m line: a heavy armoured lower section (12 m) and a light faired upper one, a
    depressor-like in-line mass at 20 m, a 20 kg end body."""
    raw = {"fluid": {"preset": "sea_water"},
           "cable": {"length": "30m", "diameter": "8mm", "mass_per_length": 0.3, "EA": 5e5,
                     "normal_drag": "constant", "cd_normal": 1.2,
                     "tangential_drag": "perimeter", "ct": 0.01,
                     "sections": [{"length": "12m"},
                                  {"length": "18m", "diameter": "12mm",
                                   "mass_per_length": 0.15, "EA": 2e5, "cd_normal": 0.6}]},
           "body": {"shape": "general", "mass": 20.0, "volume": 0.004, "drag_area": 0.05},
           "inline": [{"at": "20m", "mass": 8.0, "volume": 0.001, "drag_area": 0.03,
                       "added_mass": 1.0}],
           "tow": {"speed": 1.5, "turn_radius": 40.0, "turn": "port"}}
    raw.update(over)
    return raw


def test_scenario_builds_sections_and_inline_bodies():
    sysm = build_system(raw_line()).system
    assert len(sysm.sections) == 2 and len(sysm.inline) == 1 and not sysm.uniform
    lower, upper = sysm.sections
    assert lower.length == 12.0 and lower.diameter == 0.008 and lower.mass_per_length == 0.3
    # the upper section takes [cable]'s fields it does not give
    assert upper.length == 18.0 and upper.diameter == 0.012 and upper.ct == 0.01
    assert upper.cd_normal == 0.6 and upper.EA == 2e5
    assert sysm.inline[0].at == 20.0 and sysm.inline[0].body.mass == 8.0


@pytest.mark.parametrize("n", [3, 7, 30, 61])
def test_segments_meet_joints_and_point_bodies(n):
    sysm = build_system(raw_line()).system
    d = discretize(sysm, LumpedOptions(n_segments=n, initial="hanging"))
    s = P.node_arc_lengths(d.prm)
    lay = d.layout
    assert len(lay.L0) == n and math.isclose(s[-1], 30.0, rel_tol=1e-14)
    assert math.isclose(s[lay.inline_nodes[0]], 20.0, rel_tol=1e-14)
    assert math.isclose(s[lay.joints[0]], 12.0, rel_tol=1e-14)


def _continuum_hanging(sysm, s):
    """Tension T(s) (N) of the line hanging still, exactly: the body's wet weight, the in-line
    bodies' below s, and the sections' wet weight between 0 and s (piecewise linear)."""
    fl = sysm.fluid
    t = np.full_like(s, sysm.body.wet_weight(fl))
    s0 = 0.0
    for c in sysm.sections:
        t += c.wet_weight(fl) * np.clip(s - s0, 0.0, c.length)
        s0 += c.length
    for ib in sysm.inline:
        t += np.where(s > ib.at, ib.body.wet_weight(fl), 0.0)
    return t


def _section_of(sysm, s):
    ends = np.cumsum([c.length for c in sysm.sections])
    return np.minimum(np.searchsorted(ends, s), len(ends) - 1)


@pytest.mark.parametrize("n", [3, 12, 45])
def test_hanging_two_sections_and_inline_mass_is_exact(n):
    """The lumped line hanging still is the continuum's exact solution: segment tensions are
    T(s) at the segment midpoints (T is linear between joints and bodies, so lumping half of
    each segment's weight on each end node is exact), with the exact jump of the in-line
    body's wet weight; the depth is the integral of 1 + T / EA over the unstretched length;
    and the right-hand side at that state gives no acceleration."""
    sysm = build_system(raw_line()).system
    d = discretize(sysm, LumpedOptions(n_segments=n, initial="hanging"))
    s = P.node_arc_lengths(d.prm)
    mid = 0.5 * (s[:-1] + s[1:])
    lj = hanging_lengths(d.prm)
    r = np.zeros((n + 1, 3))
    r[:, 1] = -np.concatenate([[0.0], np.cumsum(lj[::-1])])[::-1]
    v = np.zeros_like(r)
    acc = np.zeros_like(r)
    ten = np.zeros(n)
    K.rhs(r, v, d.prm, acc, ten)
    t_exact = _continuum_hanging(sysm, mid)
    # the kernel forms T = EA (L / L0 - 1) from node positions summed over a 30 m line: their
    # round-off (30 m x 2.2e-16) over a segment length, relative to the strain
    eps = lj / d.layout.L0 - 1.0
    rtol = 4.0 * 30.0 * 2.2e-16 / (d.layout.L0 * eps).min()
    assert np.allclose(ten, t_exact, rtol=rtol, atol=0.0)
    # the jump across the in-line body: its wet weight plus the half segments either side
    k = d.layout.inline_nodes[0]
    fl = sysm.fluid
    w = np.array([c.wet_weight(fl) for c in sysm.sections])[_section_of(sysm, mid)]
    jump = ten[k] - ten[k - 1]
    expect = sysm.inline[0].body.wet_weight(fl) + 0.5 * (w[k - 1] * d.layout.L0[k - 1]
                                                          + w[k] * d.layout.L0[k])
    assert math.isclose(jump, expect, rel_tol=1e-12)
    # depth: exact integral of (1 + T/EA) ds, piece by piece (T linear in each piece)
    depth = 0.0
    cuts = [0.0, 12.0, 20.0, 30.0]
    ea = {0: 5e5, 1: 2e5}
    for a, b in zip(cuts[:-1], cuts[1:]):
        sec = 0 if b <= 12.0 else 1
        tm = _continuum_hanging(sysm, np.array([0.5 * (a + b)]))[0]
        depth += (b - a) * (1.0 + tm / ea[sec])
    assert math.isclose(-r[0, 1], depth, rel_tol=1e-13)
    # equilibrium: accelerations are the same tension round-off (EA times the position
    # round-off over a segment length) over the lightest node's mass
    dten = 4.0 * 5e5 * 30.0 * 2.2e-16 / d.layout.L0.min()
    assert np.abs(acc[:-1]).max() < 2.0 * dten / P.node_slice(d.prm, P.N_M).min()


def _sim(turn, stepper="rk4", n=15, **kw):
    sysm = build_system(raw_line(tow={"speed": 1.5, "turn_radius": 40.0, "turn": turn})).system
    o = LumpedOptions(n_segments=n, initial="hanging", output_interval=0.5, stepper=stepper,
                      max_time=kw.pop("max_time", 20.0), **kw)
    return Simulation(sysm, [Leg(kind="turn", radius=40.0, direction=turn, transition=2.0,
                                 duration=1e9)], o)


@pytest.mark.parametrize("drag_point", ["chord", "arc"])
def test_port_and_starboard_turns_mirror_with_sections(drag_point):
    """A circular line (no lay): the starboard run is the port run mirrored in z (also with
    lumped.drag_point = 'arc', whose one-sided stencils sit at the joint and the body)."""
    a = _sim("port", drag_point=drag_point).run()
    b = _sim("starboard", drag_point=drag_point).run()
    assert a.status.reason == b.status.reason == "finished"
    ra, rb = a.samples.r, b.samples.r
    assert np.allclose(ra[..., 0], rb[..., 0], rtol=0.0, atol=1e-9 * 30.0)
    assert np.allclose(ra[..., 1], rb[..., 1], rtol=0.0, atol=1e-9 * 30.0)
    assert np.allclose(ra[..., 2], -rb[..., 2], rtol=0.0, atol=1e-9 * 30.0)
    assert np.abs(ra[..., 2]).max() > 1.0  # the turn did move the line sideways


@pytest.mark.parametrize("drag_point", ["chord", "arc"])
@pytest.mark.parametrize("stepper", ["rk4", "implicit"])
def test_restart_is_exact_with_sections_and_inline_bodies(tmp_path, stepper, drag_point):
    """Stopped at 8.2 s and continued: the same bits as one run to 14 s (blocks of 16
    samples, 8 s, here: the implicit stepper's steps restart at a block end, and the
    checkpoint is written at one); with either lumped.drag_point."""
    full = _sim("port", stepper, max_time=14.0, drag_point=drag_point).run()
    ck = tmp_path / "ck.npz"
    first = _sim("port", stepper, max_time=8.2, drag_point=drag_point).run(checkpoint=ck)
    assert first.status.reason == "finished" and 7.9 < first.t <= 8.2
    second = Simulation.from_checkpoint(ck, max_time=14.0).run()
    assert len(second.samples.t) > 5
    assert np.array_equal(second.r, full.r) and np.array_equal(second.v, full.v)
    k = np.searchsorted(full.samples.t, second.samples.t[0])
    assert np.array_equal(second.samples.r, full.samples.r[k:])
    assert np.array_equal(second.samples.tension, full.samples.tension[k:])


LAWS = {"constant": {},
        "paper+side": {"normal_drag": "paper", "tangential_drag": "paper", "ks": 2.0,
                       "lay": "left"}}


@pytest.mark.parametrize("drag_point", ["chord", "arc"])
@pytest.mark.parametrize("laws", sorted(LAWS))
def test_both_drivers_agree_with_sections(laws, drag_point):
    """The SoA block and the (N+1, 3) loop drive the same pieces: bit for bit with constant
    coefficients, to round-off with the general laws (an in-line body with a sphere law);
    with either lumped.drag_point."""
    raw = raw_line()
    raw["cable"].update(LAWS[laws])
    raw["inline"][0] = {"at": "20m", "diameter": "0.2m", "mass": 8.0,
                        "drag_coefficient": "sphere-morrison2013"}
    sim = Simulation(build_system(raw).system,
                     [Leg(kind="turn", radius=40.0, direction="port", duration=1e9)],
                     LumpedOptions(n_segments=20, initial="hanging", stepper="rk4",
                                   drag_point=drag_point),
                     compare=False)  # the RK4 grid: these are the RK4 block drivers
    prm = sim.disc.prm
    assert K.simple_laws(prm) == (laws == "constant")
    n = sim.n
    outs = []
    for fn in (K._run_block_general, K._run_block_soa):
        o = (np.zeros((12, n, 3)), np.zeros((12, n, 3)), np.zeros((12, n - 1)),
             np.zeros(12, dtype=np.int64))
        r, v = sim.r.copy(), sim.v.copy()
        res = fn(r, v, 0.0, 0, 1000, sim.dt, 100, prm, sim.path.pieces, sim.path.table,
                 sim.path.y0, *o, K.law_arg(prm), None, None, K.arc_arg(prm))
        assert res == (K.OK, 1000, 10)
        outs.append((r, v, o))
    (r1, v1, o1), (r2, v2, o2) = outs
    if laws == "constant":
        assert np.array_equal(r1, r2) and np.array_equal(v1, v2)
        assert np.array_equal(o1[2], o2[2])
    else:
        assert np.abs(r1 - r2).max() < 1e-10 * 30.0
        assert np.abs(o1[2] - o2[2]).max() < 1e-10 * o1[2].max()


def _field(raw):
    with pytest.raises(InputError) as e:
        build_system(raw)
    return e.value.field, str(e.value)


def test_bad_sections_and_inline_bodies_name_the_field():
    raw = raw_line()
    raw["cable"]["sections"][1]["length"] = "17m"
    f, msg = _field(raw)
    assert f == "cable.sections" and "30" in msg
    raw = raw_line()
    raw["cable"]["sections"][0]["length"] = 0.0
    assert _field(raw)[0] == "cable.sections[0].length"
    raw = raw_line()
    raw["cable"]["sections"][1]["diameter"] = -1.0
    assert _field(raw)[0] == "cable.sections[1].diameter"
    raw = raw_line()
    del raw["cable"]["sections"][1]["length"]
    assert _field(raw)[0] == "cable.sections[1].length"
    raw = raw_line(inline=[{"at": "31m", "mass": 1.0}])
    f, msg = _field(raw)
    assert f == "inline[0].at" and "strictly between 0" in msg
    raw = raw_line(inline=[{"at": "0m", "mass": 1.0}])
    assert _field(raw)[0] == "inline[0].at"
    raw = raw_line(inline=[{"at": "10m", "mass": 1.0}, {"at": "10m", "mass": 2.0}])
    f, msg = _field(raw)
    assert f == "inline[1].at" and "inline[0].at" in msg
    raw = raw_line(inline=[{"at": "10m", "mass": -1.0}])
    assert _field(raw)[0] == "inline[0].mass"
    raw = raw_line(inline=[{"at": "10m", "mass": 1.0, "colour": "red"}])
    assert _field(raw)[0] == "inline[0].colour"


def test_too_few_segments_name_the_field():
    sysm = build_system(raw_line()).system
    with pytest.raises(InputError) as e:
        discretize(sysm, LumpedOptions(n_segments=2))
    assert e.value.field == "lumped.segments"
