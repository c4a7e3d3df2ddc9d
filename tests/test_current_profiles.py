"""Current profiles (issue 16, part 2): a [current] section, uniform or a table of depth and
velocity, in both models.

Checked against: today's uniform current (tow.current) bit for bit, in both models and with
both steppers; the profile code path of the lumped kernels with equal rows against the uniform
path, bit for bit; the vector equation (14) along the steady solver's sheared straight tow
(tests/_steady_helpers.py, independent of the working equations); the lumped model's discrete
steady state and its time-domain settled state against the steady solver, like with like
(elastic, Morison added mass), converging as O(N^-2) (measured order); the summary of a turn in
a profile ("no steady reference"); one line for every bad table."""

from __future__ import annotations

import json
import math
import tomllib
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from towline.cli import main
from towline.errors import InputError
from towline.lumped import kernel as K
from towline.lumped import packing as P
from towline.lumped.equilibrium import equilibrium
from towline.lumped.model import LumpedOptions, discretize
from towline.lumped.path import Leg
from towline.lumped.simulate import Simulation
from towline.lumped.steady_link import reference_system
from towline.scenario import build_system, current_from_section
from towline.steady.current import Current
from towline.steady.solver import SolveOptions, solve

from _settle_helpers import settle_from_continuum
from _steady_helpers import eq14_residual

EXAMPLE = Path(__file__).resolve().parent.parent / "examples" / "sheared-current.toml"
LIKE = SolveOptions(added_mass="morison", elastic=True)  # the lumped model's physics


def small(current=None, tow_current=0.0, laws=None):
    """tests/test_equilibrium_timedomain.py's 10 m stranded cable with a 5 kg buoyant body at
    1 m/s, straight; current: a raw [current] table."""
    raw = {"fluid": {"preset": "fresh_water"},
           "cable": {"length": "10m", "diameter": "5mm", "mass_per_length": 0.2, "EA": 2e4,
                     "ks": 10, "lay": "left", **(laws or {})},
           "body": {"shape": "general", "mass": 5.0, "drag_area": 0.01, "volume": 0.001,
                    "added_mass_coefficient": 0.5},
           "tow": {"speed": 1.0, "current": tow_current}}
    if current is not None:
        raw["current"] = current
    return build_system(raw).system


#: a shear over the small cable's depth: 0.3 m/s against the course at the surface, turning
#: to 0.4 m/s toward starboard (and 0.1 m/s with the course) at 10 m
SMALL_SHEAR = {"columns": ["depth", "along", "across"],
               "profile": [[0.0, -0.3, 0.0], ["10m", 0.1, 0.4]]}
#: WHOI's towed sled (1000 m) in a current sheared linearly over the cable's depth range
WHOI_SHEAR = {"columns": ["depth", "along", "across"],
              "profile": [[0.0, -0.5, 0.0], ["500m", 0.0, 0.3]]}


# ----------------------------------------------------------------------------- the section
def test_speed_and_direction_convert_exactly_and_toward():
    """180 deg (toward, against the course) is along = -speed, across = 0 exactly; 90 deg is
    toward starboard; knots are converted exactly (1852/3600)."""
    c = current_from_section({"speed": "0.5m/s", "direction": "180deg"})
    assert c.along == (-0.5,) and c.across == (0.0,) and c.uniform
    c = current_from_section({"speed": "1kn", "direction": "90deg"})
    assert c.along == (0.0,) and c.across == (1852 / 3600,)
    c = current_from_section({"profile": [[0, "1kn", "180deg"], ["100m", "2kn", "45deg"]]})
    assert c.depth == (0.0, 100.0) and c.along[0] == -1852 / 3600
    assert c.along[1] == pytest.approx(2 * 1852 / 3600 * math.sqrt(0.5), rel=1e-15)
    assert c.across[1] == pytest.approx(2 * 1852 / 3600 * math.sqrt(0.5), rel=1e-15)


def test_profile_is_linear_between_rows_and_constant_beyond():
    c = Current(depth=(10.0, 30.0), along=(1.0, 3.0), across=(0.0, -2.0))
    a, b = c.at([0.0, 10.0, 15.0, 30.0, 100.0])
    np.testing.assert_array_equal(a, [1.0, 1.0, 1.5, 3.0, 3.0])
    np.testing.assert_array_equal(b, [0.0, 0.0, -0.5, -2.0, -2.0])


BAD = [
    ({"profile": [[0, 0.5, "0deg"], [0, 0.2, "0deg"]]}, "current.profile[1].depth"),
    ({"profile": [[0, 0.5, "0deg"], [100, 0.2, "0deg"], [50, 0.1, "0deg"]]},
     "current.profile[2].depth"),
    ({"profile": [[0, 0.5, "0deg"], ["nan", 0.2, "0deg"]]}, "current.profile[1].depth"),
    ({"profile": [[0, 0.5, "0deg"], [10, 0.2]]}, "current.profile[1]"),
    ({"profile": [[0, 0.5, "0deg"]], "colums": ["depth", "along", "across"]}, "current.colums"),
    ({"profile": [[0, 0.5, "0deg"]], "columns": ["depth", "u", "v"]}, "current.columns"),
    ({"profile": [[0, "0.5lbf", "0deg"]]}, "current.profile[0].speed"),
    ({"speed": "1kn"}, "current.direction"),
    ({"speed": "1kn", "direction": "0deg", "along": 0.3}, "current.along"),
    ({"speed": "1kn", "profile": [[0, 0.5, "0deg"]]}, "current.speed"),
]


@pytest.mark.parametrize("raw,field", BAD)
def test_bad_tables_name_the_field_and_row(raw, field):
    with pytest.raises(InputError) as e:
        current_from_section(raw)
    assert e.value.field == field, str(e.value)


def test_bad_table_on_the_command_line_is_one_line_and_exit_2(tmp_path, capsys):
    f = tmp_path / "bad.toml"
    f.write_text('preset = "whoi-towed"\n[tow]\ncurrent = 0.0\n[current]\n'
                 'profile = [[0, "1kn", "180deg"], ["50m", "1kn", "180deg"], '
                 '["20m", "1kn", "180deg"]]\n')
    for cmd in ("steady", "simulate"):
        assert main([cmd, "--scenario", str(f), "--no-logs"] if cmd == "simulate"
                    else [cmd, "--scenario", str(f)]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "current.profile[2].depth" in err[0], err
        assert "Traceback" not in err[0]


def test_tow_current_and_current_section_together_are_refused():
    with pytest.raises(InputError) as e:
        build_system({"preset": "whoi-towed", "current": {"along": -0.5}})  # tow.current 0.5
    assert e.value.field == "tow.current"


# ----------------------------------------------------------------------------- uniform = today
def test_uniform_current_section_is_tow_current_exactly_in_the_steady_solver():
    base = solve(build_system({"preset": "whoi-towed"}).system)  # tow.current = 0.5 m/s
    sec = solve(build_system({"preset": "whoi-towed", "tow": {"current": 0.0},
                              "current": {"speed": "0.5m/s", "direction": "180deg"}}).system)
    a, b = base.solutions[0], sec.solutions[0]
    for k in ("s", "T", "phi", "psi", "x", "y", "z"):
        np.testing.assert_array_equal(getattr(a.profile_grid, k), getattr(b.profile_grid, k))
    assert a.depth == b.depth and a.T_vehicle == b.T_vehicle


@pytest.mark.parametrize("stepper", ["implicit", "rk4"])
def test_uniform_current_section_is_tow_current_exactly_in_the_lumped_model(stepper):
    """The same 20 s of a straight tow, bit for bit, and the same discrete steady state."""
    opts = LumpedOptions(n_segments=8, output_interval=0.5, stepper=stepper)
    legs = [Leg(kind="straight", duration=20.0)]
    runs = []
    for sysm in (small(tow_current=0.2), small(current={"along": -0.2})):
        res = Simulation(sysm, legs, opts, start="straight").run()
        runs.append(res)
        eq = equilibrium(sysm, options=opts)
        runs.append(eq)
    r0, e0, r1, e1 = runs
    np.testing.assert_array_equal(r0.r, r1.r)
    np.testing.assert_array_equal(r0.samples.r, r1.samples.r)
    np.testing.assert_array_equal(r0.samples.tension, r1.samples.tension)
    np.testing.assert_array_equal(e0.r, e1.r)


def _with_equal_rows(prm, k=3):
    """prm with a profile of k equal rows holding its uniform current (x, z): the kernels' profile
    path (lookup per segment and per body) instead of the header's current."""
    cx, cz = prm[P.I_CURX], prm[P.I_CURZ]
    tab = np.concatenate([np.linspace(0.0, 50.0, k), np.full(k, cx), np.full(k, cz)])
    out = np.concatenate([prm, tab])
    out[P.I_NCUR] = k
    return out


@pytest.mark.parametrize("laws", ["general", "constant"])
@pytest.mark.parametrize("stepper", ["implicit", "rk4"])
def test_profile_path_with_equal_rows_is_the_uniform_path_bit_for_bit(stepper, laws):
    """A profile whose rows are all equal gives exactly today's uniform current through the
    profile code path (RK4's structure-of-arrays block with both law specializations, the
    implicit stepper with its Jacobians), not only through the uniform shortcut."""
    lw = {} if laws == "general" else {"normal_drag": "constant", "tangential_drag": "diameter",
                                       "ct": 0.01, "ks": 0.0, "lay": "none"}
    sysm = small(current={"along": -0.2, "across": 0.15}, laws=lw)
    opts = LumpedOptions(n_segments=8, output_interval=0.5, stepper=stepper)
    legs = [Leg(kind="straight", duration=20.0)]
    out = []
    for rows in (False, True):
        sim = Simulation(sysm, legs, opts, start="straight")
        if rows:
            sim.disc = replace(sim.disc, prm=_with_equal_rows(sim.disc.prm))
            assert K.profile_arg(sim.disc.prm) is not None
        out.append(sim.run())
    assert (K.law_arg(sim.disc.prm) is None) == (laws == "constant")
    np.testing.assert_array_equal(out[0].samples.r, out[1].samples.r)
    np.testing.assert_array_equal(out[0].samples.tension, out[1].samples.tension)


def test_rhs_profile_path_with_equal_rows_is_the_uniform_path_bit_for_bit():
    """The (N+1, 3) right-hand side (RK4 beyond the SoA limit, tensions) likewise, with both
    law specializations and a perturbed state (velocities off the rigid motion)."""
    sysm = small(current={"along": -0.2, "across": 0.15})
    sim = Simulation(sysm, [Leg(kind="straight", duration=1.0)],
                     LumpedOptions(n_segments=8), start="straight")
    r, v = sim.r.copy(), sim.v.copy()
    v[:-1] += 0.05 * np.sin(np.arange(3 * 8).reshape(8, 3))
    prm, prm2 = sim.disc.prm, _with_equal_rows(sim.disc.prm)
    for general in (True, False):
        a1, a2 = np.zeros((9, 3)), np.zeros((9, 3))
        t1, t2 = np.zeros(8), np.zeros(8)
        K._rhs(r, v, prm, a1, t1, prm if general else None, None)
        K._rhs(r, v, prm2, a2, t2, prm2 if general else None, prm2)
        np.testing.assert_array_equal(a1, a2)
        np.testing.assert_array_equal(t1, t2)


# ----------------------------------------------------------------------------- sheared, steady
def test_sheared_straight_tow_satisfies_the_vector_equation_14():
    """The steady solver's MODE_FLOW solution (3-D: the shear has a cross component) satisfies
    Eq. (14) with V = U e_x - c(depth) evaluated independently (tests/_steady_helpers.py; its
    finite-difference level, as for the straight tows of tests/test_steady_eq14.py); the body
    end balances its drag along V at its depth; the depth the current is taken at is the shape's
(the vehicle at the surface)."""
    sysm = build_system({"preset": "whoi-towed", "tow": {"current": 0.0},
                         "current": WHOI_SHEAR}).system
    res = solve(sysm)
    sol = res.solutions[0]
    assert sol.lateral_offset > 10.0  # pushed to starboard by the cross current
    rel, stretch_err = eq14_residual(sysm, sol, elastic=True)
    assert np.nanmax(rel) < 1e-5
    assert np.nanmax(np.abs(stretch_err)) < 1e-6
    pr = sol.profile([0.0, sysm.cable.length])
    # the current was taken at depth D - Y(s) with D the body's own depth Y(l) (shot for)
    from towline.steady import equations as E
    assert abs(sol._setup.p[E.P_DB] - sol.depth) < 1e-9 * sysm.cable.length
    fl, bd = sysm.fluid, sysm.body
    al, ac = sysm.current.at(sol.depth)
    V = np.array([sysm.tow.speed - al[0], -ac[0]])  # forward, starboard
    D = bd.drag(float(np.hypot(*V)), fl)
    T0, phi0, psi0 = pr.T[0], pr.phi[0], pr.psi[0]
    tau0 = np.array([math.cos(phi0), math.sin(psi0) * math.sin(phi0),
                     math.cos(psi0) * math.sin(phi0)])
    want = np.array([D * V[0] / np.hypot(*V), bd.wet_weight(fl), D * V[1] / np.hypot(*V)])
    np.testing.assert_allclose(T0 * tau0, want, rtol=1e-12, atol=1e-9 * np.abs(want).max())


def test_steady_solver_refuses_a_profile_in_a_turn_with_one_line(capsys):
    sysm = build_system({"preset": "fig5", "current": WHOI_SHEAR}).system
    with pytest.raises(InputError) as e:
        solve(sysm)
    assert e.value.field == "current" and "turn" in e.value.allowed


# ----------------------------------------------------------------------------- lumped vs steady
def _order(e):
    return np.log2(np.abs(e[:-1] / e[1:]))


def test_discrete_steady_state_in_a_shear_converges_to_steady_at_second_order():
    """WHOI's sled in a shear (along and across, linear over the cable's depth): the lumped
    model's discrete steady state (the current at each segment's midpoint and at the body)
    against the steady solver with the lumped model's physics, N = 20, 40, 80.  Measured:
    errors in body depth 0.98, 0.24, 0.060 m (orders 2.03, 1.99) and behind the vehicle 0.88,
    0.23, 0.059 m (1.92, 1.97); lateral 0.057, 0.023, 0.0043 m (falling, its order 1.3-2.4: a
    small difference of two larger lumping errors)."""
    sysm = build_system({"preset": "whoi-towed", "tow": {"current": 0.0},
                         "current": WHOI_SHEAR}).system
    err = []
    for n in (20, 40, 80):
        opts = LumpedOptions(n_segments=n)
        eq = equilibrium(sysm, options=opts)
        sysr = reference_system(sysm, discretize(sysm, opts).section_EA,
                                speed=sysm.tow.speed, curvature=0.0)
        sol = solve(sysr, LIKE).solutions[0]
        err.append([eq.depth - sol.depth, eq.r[0, 0] - sol.body_offset["x"],
                    eq.r[0, 2] - sol.body_offset["z"]])
    err = np.array(err)
    o = _order(err[:, :2])
    assert np.all((o > 1.85) & (o < 2.15)), (err, o)
    assert abs(err[2, 2]) < abs(err[1, 2]) < abs(err[0, 2]) < 0.1


@pytest.mark.parametrize("stepper", ["implicit", "rk4"])
def test_time_domain_in_a_shear_settles_on_the_discrete_state_and_converges_to_steady(stepper):
    """The small cable in a shear: started off its discrete steady state (on the continuum
    shape), each run settles on that state (to 1e-6 of the length, as in
    tests/test_equilibrium_timedomain.py), and the settled body depth and position approach
    the steady solver's as O(N^-2).  Measured (both steppers alike): errors in body depth
    3.18e-4, 8.01e-5 m, behind 5.04e-3, 1.26e-3 m, lateral 2.77e-3, 6.94e-4 m at N = 8, 16
    (orders 1.99, 2.00, 2.00; N = 32 continues at 2.00), the runs settled to 1.3e-9 m of the
    discrete state."""
    errs = []
    for n in (8, 16):
        sysm = small(current=SMALL_SHEAR)
        opts = LumpedOptions(n_segments=n, window=10.0, output_interval=0.5, tol=1e-9,
                             stepper=stepper)
        sim = Simulation(sysm, [Leg(kind="straight", until="converged")], opts,
                         start="straight")
        eq, off, res, X = settle_from_continuum(sim)
        L = sysm.cable.length
        assert off > 1e-5 * L
        assert res.status.reason == "converged", res.status
        assert np.abs(X - eq.r).max() < 1e-6 * L
        sysr = reference_system(sysm, sim.disc.section_EA, speed=1.0, curvature=0.0)
        sol = solve(sysr, LIKE).solutions[0]
        assert abs(sol.lateral_offset) > 0.05 * L  # the shear makes it three-dimensional
        errs.append([-X[0, 1] - sol.depth, X[0, 0] - sol.body_offset["x"],
                     X[0, 2] - sol.body_offset["z"]])
    o = _order(np.array(errs))
    assert np.all((o > 1.9) & (o < 2.1)), (errs, o)


# ----------------------------------------------------------------------------- a turn
def test_simulate_a_turn_in_a_profile_reports_no_steady_reference(tmp_path, monkeypatch,
                                                                   capsys):
    """tests/test_current_in_turn.py's small turn, in a [current] profile instead of
    tow.current: the turn runs in the time domain and its summary says 'no steady reference';
    the straight exit leg, on a new heading, settles on its discrete steady state in the
    profile rotated to its course, and the steady solver's twin of it agrees (0.015 % in
    depth at N = 6)."""
    from test_current_in_turn import SMALL
    monkeypatch.chdir(tmp_path)
    text = SMALL.replace('current = "0.1m/s"\n', '') + (
        '[current]\nprofile = [[0, "0.1m/s", "180deg"], ["5m", "0.05m/s", "120deg"]]\n')
    assert "tow.current" not in text and 'current = "0.1m/s"' not in text
    (tmp_path / "s.toml").write_text(text)
    rc = main(["simulate", "--scenario", "s.toml", "--no-logs", "--no-progress"])
    out = capsys.readouterr().out
    assert rc in (0, 1)
    turn_part = out.split("leg 1 (turn")[1].split("leg 2")[0]
    assert "no steady reference" in turn_part
    exit_part = out.split("leg 2 (straight): ")[1]
    assert "settled on root 1 of 1" in exit_part and "no steady reference" not in exit_part
    depth = exit_part.split("body depth (m)")[1].split()
    assert abs(float(depth[4])) < 0.1  # diff % against the steady solver


# ----------------------------------------------------------------------------- the example
def test_example_sheared_current_runs_in_both_models(tmp_path, monkeypatch, capsys):
    """examples/sheared-current.toml: the steady solver (one solution, to starboard) and
    `towline simulate` (converged; the settled state equals the discrete steady state, and is
    within the N = 20 lumping error of the steady solver: measured 0.28 % in depth)."""
    monkeypatch.chdir(tmp_path)
    assert main(["steady", "--scenario", str(EXAMPLE), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    sol = d["solutions"][0]
    assert sol["lateral_offset"] > 10.0
    assert main(["simulate", "--scenario", str(EXAMPLE), "--json", "--no-logs"]) == 0
    s = json.loads(capsys.readouterr().out)
    assert s["status"] == "converged"
    leg = s["legs"][0]
    assert abs(leg["diff_percent"]["body_depth"]) < 0.5
    from towline.validation.cases_current import SCENARIO
    assert tomllib.loads(EXAMPLE.read_text()) == tomllib.loads(SCENARIO)  # the validation case's


@pytest.mark.parametrize("stepper", ["rk4", "implicit"])
def test_restart_in_a_profile_is_exact(tmp_path, stepper):
    """A turn in a profile stopped at max_time 8.2 s (RK4 at 8.2 s, the implicit stepper at
    the end of its block) and continued from its checkpoint (which rebuilds the system,
    [current] included): the same bits as one run to 20 s."""
    sysm = small(current=SMALL_SHEAR)

    def sim(max_time):
        o = LumpedOptions(n_segments=8, output_interval=0.5, stepper=stepper, max_time=max_time)
        return Simulation(sysm, [Leg(kind="turn", radius=20.0, direction="port",
                                     transition=2.0, duration=1e9)], o, start="straight")
    full = sim(20.0).run()
    ck = tmp_path / "ck.npz"
    first = sim(8.2).run(checkpoint=ck)
    assert first.status.reason == "finished" and 7.9 < first.t < 15.0
    again = Simulation.from_checkpoint(ck, max_time=20.0)
    assert again.system.current == sysm.current and again.disc.profile is not None
    second = again.run()
    assert len(second.samples.t) > 5
    assert np.array_equal(second.r, full.r) and np.array_equal(second.v, full.v)
    k = np.searchsorted(full.samples.t, second.samples.t[0])
    assert np.array_equal(second.samples.r, full.samples.r[k:])


@pytest.mark.parametrize("how", ["section", "lumped"])
def test_straight_leg_across_a_uniform_current_has_a_steady_reference(how):
    """A uniform current across the course (a [current] table, or [lumped] current as a
    vector): the straight leg converges on its discrete steady state, whose continuum twin is
    the steady straight tow in that current (MODE_FLOW), no longer 'no steady reference'."""
    if how == "section":
        sysm = small(current={"speed": "0.2m/s", "direction": "90deg"})
        opts = LumpedOptions(n_segments=8, window=10.0, output_interval=0.5)
    else:
        sysm = small()
        opts = LumpedOptions(n_segments=8, window=10.0, output_interval=0.5,
                             current=(0.0, 0.0, 0.2))
    res = Simulation(sysm, [Leg(kind="straight", until="converged")], opts,
                     start="straight").run(keep_samples=False)
    lg = res.legs[0]
    assert res.status.reason == "converged" and lg.converged, res.status
    assert not lg.no_reference and lg.equilibrium is not None and lg.steady is not None
    assert lg.settled["body_z"] > 0.1  # pushed to starboard


def test_set_flags_give_a_current_section_and_the_title_says_so(tmp_path, monkeypatch, capsys):
    """--set current.speed=... --set current.direction=... is a [current] table; the case's
    title names the fields changed from the preset."""
    monkeypatch.chdir(tmp_path)
    assert main(["steady", "--preset", "whoi-towed", "--set", "tow.current=0", "--set",
                 "current.speed=0.5m/s", "--set", "current.direction=180deg"]) == 0
    out = capsys.readouterr().out
    assert "current.speed = 0.5m/s" in out and "current 0.5 m/s toward 180 deg" in out
    assert "331.180" in out  # today's whoi-towed depth (tow.current = 0.5 m/s), unchanged


def test_depth_shooting_converges_or_says_it_did_not():
    """The steady straight tow in a profile shoots for the body depth: converged to 1e-12 of
    the length in a few secant steps; cut short (one step), it says so instead of returning a
    shape whose current sits at the wrong depths."""
    from towline.steady.solver import _shoot_depth, setup
    sysm = build_system({"preset": "whoi-towed", "tow": {"current": 0.0},
                         "current": WHOI_SHEAR}).system
    st = setup(sysm, SolveOptions())
    counter = [0, 0]
    st_d, note = _shoot_depth(st, SolveOptions(), counter)
    assert st_d is not None and "shot to" in note and counter[1] <= 8
    st_1, why = _shoot_depth(st, SolveOptions(), [0, 0], max_iter=1)
    assert st_1 is None and "did not converge" in why
