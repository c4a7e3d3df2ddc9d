"""Winch payout and haul-in (lumped/winch.py), checked against the steady solver at the
current length, against itself (payout then an equal haul-in, a restart from a checkpoint),
and against conservation of mass and momentum; with both steppers."""

from __future__ import annotations

import math
import subprocess
import sys
import tomllib
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from towline.errors import InputError
from towline.lumped import winch as WI
from towline.lumped.model import LumpedOptions
from towline.lumped.path import Leg, leg_from_dict
from towline.lumped.simulate import Simulation
from towline.scenario import build_system
from towline.steady.solver import SolveOptions, solve
from towline.lumped.steady_link import reference_system

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "payout-turn.toml"
STEPPERS = ("rk4", "implicit")


def _system():
    raw = tomllib.loads(EXAMPLE.read_text())
    return build_system(raw).system


def _sim(legs, stepper, n=8, compare=False, **kw):
    o = LumpedOptions(n_segments=n, stepper=stepper, output_interval=kw.pop("out", 1.0), **kw)
    return Simulation(_system(), legs, o, compare=compare)


@pytest.mark.parametrize("stepper", STEPPERS)
def test_slow_payout_tracks_the_steady_solution_at_the_current_length(stepper):
    """A very slow payout (0.005 m/s against the tow's 3 m/s: 10 m in 2000 s) on a straight
    tow: the body depth keeps the offset from the steady solver's depth at the deployed length
    of the moment that the discretization has at the start (quasi-static tracking; at
    0.05 m/s the slower flow past the cable and body already moves the depth 0.5 %)."""
    sysm = _system()
    sim = _sim([Leg(kind="straight", duration=2000.0, payout_rate=0.005)], stepper, out=20.0)
    res = sim.run()
    s = res.samples
    assert res.status.reason == "finished"
    ea = sim.disc.section_EA

    def steady_depth(length):
        sy = reference_system(WI.system_at_length(sysm, length), ea, speed=sysm.tow.speed,
                              curvature=0.0, current=0.0)
        return solve(sy, SolveOptions(added_mass="morison", elastic=True)).solutions[0].depth

    rel0 = s.body_depth[0] / steady_depth(s.deployed_length[0]) - 1.0
    for i in (25, 50, 75, 100):
        rel = s.body_depth[i] / steady_depth(s.deployed_length[i]) - 1.0
        assert abs(rel - rel0) < 2e-3, (i, s.deployed_length[i], rel, rel0)
    assert s.deployed_length[-1] == pytest.approx(160.0, abs=1e-9)


@pytest.mark.parametrize("stepper", STEPPERS)
def test_payout_then_equal_haul_in_returns_to_the_starting_state(stepper):
    """Pay out 30 m, haul in 30 m, tow on: the same nodes, the same segments (to round-off)
    and, settled, the starting state (a discrete steady state) within 1e-4 of the length."""
    legs = [Leg(kind="straight", duration=30.0, payout_rate=1.0),
            Leg(kind="straight", duration=30.0, payout_rate=-1.0),
            Leg(kind="straight", duration=240.0)]
    sim = _sim(legs, stepper)
    r0 = sim.r.copy()
    L00 = sim.line.L0.copy()
    res = sim.run()
    assert res.status.reason == "finished"
    assert int(res.samples.n_deployed.max()) > r0.shape[0]  # it did insert nodes
    assert sim.r.shape == r0.shape
    np.testing.assert_allclose(sim.line.L0, L00, rtol=1e-9)
    d = (sim.r - sim.r[-1]) - (r0 - r0[-1])  # relative to the vehicle (straight: no turn)
    assert np.max(np.abs(d)) < 1e-4 * 150.0


@pytest.mark.parametrize("stepper", STEPPERS)
def test_mass_in_the_water_is_m_times_the_deployed_length(stepper, monkeypatch):
    """At every block end of a payout and haul-in (one block per batch: the sinks see each):
    the lumped masses (free nodes plus the vehicle's half of the top segment) equal m times
    the deployed length plus the body's virtual mass, to round-off."""
    import towline.lumped.simulate as S

    monkeypatch.setattr(S, "BATCH_SAMPLES", 1)
    sysm = _system()
    legs = [Leg(kind="straight", duration=25.0, payout_rate=1.5),
            Leg(kind="straight", duration=25.0, payout_rate=-1.0)]
    sim = _sim(legs, stepper, max_time=50.0)
    m = sysm.cable.mass(sysm.fluid)
    mb = sysm.body.virtual_mass(sysm.fluid)
    seen = []

    class Probe:
        def open(self, meta):
            pass

        def write(self, blk):
            t = sim.t_origin + sim.step * sim.dt
            d = float(sim.winch.deployed(t)[0])
            seen.append((d, WI.lumped_mass(sim.prm, m), sim.line.mass()))

        def close(self, status):
            pass

    sim.run([Probe()])
    assert len(seen) > 5
    for d, lumped, cable in seen:
        assert lumped == pytest.approx(m * d + mb, rel=1e-12)
        assert cable == pytest.approx(m * d, rel=1e-12)


def test_node_insertion_and_removal_conserve_mass_and_momentum():
    """Line.split and Line.merge on a random state: the mass and the momentum of the line
    (the vehicle node's share included) are unchanged to round-off."""
    sim = _sim([Leg(kind="straight", duration=10.0, payout_rate=1.0)], "rk4")
    line = sim.line
    rng = np.random.default_rng(3)
    n = line.n
    r = np.cumsum(rng.normal(size=(n + 1, 3)), axis=0)
    v = rng.normal(size=(n + 1, 3))

    def masses(ln):  # per node, the vehicle's share last
        mseg = ln.m * ln.L0
        nm = np.zeros(ln.n + 1)
        nm[:-1] += 0.5 * mseg
        nm[1:] += 0.5 * mseg
        nm[0] += sim.system.body.virtual_mass(sim.system.fluid)
        return nm

    def momentum(ln, r, v, rate):  # the vehicle's share moves with the cable at the drum
        m = masses(ln)
        vd = WI.drum_velocity(r[-2], r[-1], v[-1], float(ln.L0[-1]), rate)
        return (m[:-1, None] * v[:-1]).sum(axis=0) + m[-1] * vd

    top = 1.9 * line.l_nom * 1.1
    big = replace(line, L0=np.concatenate([line.L0[:-1], [top]]))
    for rate in (0.0, 1.3, -0.7):  # the winch at rest (the share at v_N), paying out, in
        for op, ln in (("split", big), ("merge", replace(line, L0=np.concatenate(
                [line.L0[:-1], [0.6 * line.l_nom]])))):
            l_top = float(ln.L0[-1])
            new, r2, v2 = getattr(ln, op)(l_top, r, v, rate)
            m0, m1 = masses(ln), masses(new)
            assert m1.sum() == pytest.approx(m0.sum(), rel=1e-13)
            p0, p1 = momentum(ln, r, v, rate), momentum(new, r2, v2, rate)
            if rate == 0.0:
                p0 = (m0[:, None] * v).sum(axis=0)
                np.testing.assert_allclose(momentum(ln, r, v, 0.0), p0, rtol=0, atol=0)
            np.testing.assert_allclose(p1, p0, rtol=1e-12, atol=1e-12 * np.abs(p0).max())
            np.testing.assert_array_equal(r2[-1], r[-1])
            np.testing.assert_array_equal(v2[-1], v[-1])


def test_an_inserted_node_keeps_the_strain_and_its_rate():
    """A node inserted while paying out: both new segments have the old top segment's strain
    and strain rate (lumped/kernel.py's d(L/L0)/dt with the top's dL0/dt = dD/dt), so the
    internal damping's tension has no jump at the new node."""
    sim = _sim([Leg(kind="straight", duration=10.0, payout_rate=1.0)], "rk4")
    line = sim.line
    n = line.n
    rng = np.random.default_rng(5)
    r = np.cumsum(rng.normal(size=(n + 1, 3)) + [3.0, 0.0, 0.0], axis=0)
    v = rng.normal(size=(n + 1, 3))
    l_top = 2.1 * line.l_nom
    big = replace(line, L0=np.concatenate([line.L0[:-1], [l_top]]))
    rate = 1.3

    def strain_and_rate(a, b, va, vb, l0, l0dot):
        d = b - a
        length = np.linalg.norm(d)
        return length / l0 - 1.0, (d @ (vb - va) / length - length / l0 * l0dot) / l0

    e0, de0 = strain_and_rate(r[n - 1], r[n], v[n - 1], v[n], l_top, rate)
    new, r2, v2 = big.split(l_top, r, v, rate)
    e1, de1 = strain_and_rate(r2[n - 1], r2[n], v2[n - 1], v2[n], line.l_nom, 0.0)
    e2, de2 = strain_and_rate(r2[n], r2[n + 1], v2[n], v2[n + 1], l_top - line.l_nom, rate)
    np.testing.assert_allclose([e1, e2], [e0, e0], rtol=1e-12)
    np.testing.assert_allclose([de1, de2], [de0, de0], rtol=1e-9)


@pytest.mark.parametrize("stepper", STEPPERS)
def test_restart_of_a_payout_continues_bit_for_bit(stepper, tmp_path):
    """A payout run stopped at max_time (with nodes inserted) and restarted from its
    checkpoint ends exactly where the uninterrupted run ends."""
    legs = [Leg(kind="straight", duration=40.0, payout_rate=1.0),
            Leg(kind="straight", duration=20.0, payout_rate=-0.5)]
    whole = _sim(legs, stepper)
    whole.run()
    part = _sim(legs, stepper, max_time=23.0)
    part.run(checkpoint=tmp_path / "c.npz")
    rest = Simulation.from_checkpoint(tmp_path / "c.npz", compare=False, max_time=1e4)
    assert rest.line.n == part.line.n
    rest.run()
    assert rest.r.shape == whole.r.shape
    np.testing.assert_array_equal(rest.r, whole.r)
    np.testing.assert_array_equal(rest.v, whole.v)


def test_the_packing_at_every_block_end_is_the_one_a_restart_makes():
    """Along a payout (nodes going in) and a haul-in (nodes going out), the kernels' packing
    and winch array at every block end are bit for bit what a restart from a checkpoint
    there makes (WinchRun.restore: the line packed afresh at its current top length): the
    top segment's damping is packed as at L_nom (packed at the length of the moment it
    differed in the last bit), and a split is packed as pack() packs the split line."""
    import copy

    from towline.lumped import simulate as S

    legs = [Leg(kind="straight", duration=40.0, payout_rate=1.0),
            Leg(kind="straight", duration=20.0, payout_rate=-0.5)]
    sim = _sim(legs, "implicit")
    seen = []
    step_blocks = S.Simulation._step_blocks

    def one_block(self, nsteps, nb, cap, buf):  # a batch of one block: every end is checked
        ends = step_blocks(self, nsteps, 1, cap, buf)
        wr = self.winch
        t = self.t_origin + self.step * self.dt
        again = copy.copy(wr)
        again.restore(wr.line.L0.copy(), t)
        np.testing.assert_array_equal(again.prm, wr.prm)
        np.testing.assert_array_equal(again.wch, wr.wch)
        seen.append(wr.line.n)
        return ends

    S.Simulation._step_blocks = one_block
    try:
        sim.run()
    finally:
        S.Simulation._step_blocks = step_blocks
    assert max(seen) > seen[0] and seen[-1] < max(seen)  # nodes went in, then out


def test_a_split_line_is_packed_as_pack_packs_it():
    """Line.pack_split (lumped/packing.py split_top) gives pack()'s numbers bit for bit for a
    line with sections, an in-line body and a current profile."""
    raw = tomllib.loads((ROOT / "examples" / "depressor-tow.toml").read_text())
    raw["current"] = {"profile": [["0m", "1kn", "180deg"], ["200m", "0.4kn", "90deg"]]}
    sc = build_system(raw)
    sim = Simulation(sc.system, [Leg(kind="straight", duration=10.0, payout_rate=1.0)],
                     LumpedOptions(n_segments=12), compare=False)
    line = sim.line
    prm = line.pack()
    n = line.n
    r = np.cumsum(np.ones((n + 1, 3)), axis=0)
    big = replace(line, L0=np.concatenate([line.L0[:-1], [2.3 * line.l_nom]]))
    new, _, _ = big.split(float(big.L0[-1]), r, r, 0.7)
    np.testing.assert_array_equal(new.pack_split(big.pack()), new.pack())
    np.testing.assert_array_equal(new.pack_split(prm), new.pack())


def test_bad_winch_input_is_one_line_naming_the_field():
    for d, field in (({"duration": 10, "payout_rate": "fast"}, "payout_rate"),
                     ({"payout_rate": 1.0}, "payout_rate"),  # until converged
                     ({"length": 200}, "winch_speed"),
                     ({"length": -5, "winch_speed": 1}, "length"),
                     ({"duration": 10, "length": 200, "winch_speed": 1, "payout_rate": 1},
                      "length"),
                     ({"duration": 10, "winch_accel": 1}, "winch_accel")):
        with pytest.raises(InputError) as e:
            leg_from_dict(dict(kind="straight", **d), 0)
        assert e.value.field == f"path.legs[0].{field}"
    # a target the winch cannot reach within the leg, a haul-in below one segment
    for leg, field in ((Leg(kind="straight", duration=10.0, length=300.0, winch_speed=1.0),
                        "length"),
                       (Leg(kind="straight", duration=200.0, payout_rate=-1.0),
                        "payout_rate")):
        with pytest.raises(InputError) as e:
            _sim([leg], "rk4")
        assert e.value.field == f"path.legs[0].{field}"


def test_trapezoidal_winch_profile():
    """The target length is reached exactly, at the winch speed, accelerating at the given
    rate; a short change is a triangle."""
    p, t_end = WI._profile(10.0, 150.0, 250.0, 1.0, 0.2)
    w = WI.schedule_array(np.array(p + [(t_end, 250.0, 0.0, 0.0)]))
    assert t_end == pytest.approx(10.0 + 5.0 + 95.0 + 5.0)
    d = WI.deployed_py(w, [10.0, 15.0, 60.0, t_end, t_end + 50])
    np.testing.assert_allclose(d, [150.0, 152.5, 197.5, 250.0, 250.0], rtol=1e-12)
    p, t_end = WI._profile(0.0, 100.0, 99.0, 1.0, 0.25)  # 1 m: a triangle, peak 0.5 m/s
    assert t_end == pytest.approx(4.0)
    assert WI.deployed_py(WI.schedule_array(np.array(p)), [2.0])[0] == pytest.approx(99.5)


def test_payout_turn_example_and_its_transient_metrics(tmp_path):
    """examples/payout-turn.toml (fewer segments): the winch reaches 250 m during the turn,
    the length history is in the MCAP log, the CSV and the plot, and the transient metrics
    of the turn report its extremes."""
    out = tmp_path / "run"
    cmd = [sys.executable, "-m", "towline", "simulate", "--scenario", str(EXAMPLE),
           "--segments", "6", "--stepper", "rk4", "--out", str(out), "--no-progress",
           "--json", str(tmp_path / "s.json"), "--csv", str(tmp_path / "h.csv"),
           "--plot", str(tmp_path / "plots")]
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr[-2000:]
    import json

    summ = json.loads((tmp_path / "s.json").read_text())
    assert summ["deployed_length_end_m"] == pytest.approx(250.0, rel=1e-12)
    assert summ["segments"] == 6 and summ["segments_end"] > 6
    turn = summ["legs"][1]["metrics"]["quantities"]
    assert turn["top_tension"]["min"] < turn["top_tension"]["start"]
    assert turn["body_depth"]["max"] > turn["body_depth"]["start"]
    import csv

    rows = list(csv.DictReader(open(tmp_path / "h.csv")))
    dl = np.array([float(r["deployed_length [m]"]) for r in rows])
    nd = np.array([int(r["n_deployed"]) for r in rows])
    assert dl[0] == pytest.approx(150.0) and dl[-1] == pytest.approx(250.0)
    assert nd[-1] > nd[0]
    from towline.logs.mcap_reader import read_mcap

    log = read_mcap(out.with_suffix(".mcap"))
    np.testing.assert_allclose(log.block.deployed_length, dl, rtol=1e-15)
    np.testing.assert_array_equal(log.block.n_deployed, nd)
    p = subprocess.run([sys.executable, "-m", "towline", "export", str(out.with_suffix(".mcap")),
                        "--csv", str(tmp_path / "e.csv")], capture_output=True, text=True,
                       timeout=300)
    assert p.returncode == 0, p.stderr
    rows = list(csv.DictReader(open(tmp_path / "e.csv")))
    np.testing.assert_allclose([float(r["deployed_length [m]"]) for r in rows], dl,
                               rtol=1e-15)
    assert [int(r["n_deployed"]) for r in rows] == list(nd)
    from towline.logs.export import log_columns
    from towline.logs.plots import history_figure

    cols = log_columns(out.with_suffix(".mcap"))
    fig = history_figure(cols)  # a fifth panel: the deployed length
    ax = fig.axes[4]
    assert "deployed length" in ax.get_ylabel()
    np.testing.assert_allclose(ax.lines[0].get_ydata(), dl, rtol=1e-12)
    assert any(f.suffix == ".png" for f in (tmp_path / "plots").iterdir())
    from rerun.chunk import RrdReader

    rows = []
    for ch in RrdReader(out.with_suffix(".rrd")).stream():
        if ch.entity_path == "/plots/winch":
            rb = ch.to_record_batch()
            if "Scalars:scalars" in rb.schema.names and "sim_time" in rb.schema.names:
                t = rb.column("sim_time").cast("int64").to_numpy()
                rows += zip(t.tolist(), rb.column("Scalars:scalars").to_pylist())
    rows.sort()
    got = np.array([v for _, v in rows])  # (deployed length, nodes) per sample
    np.testing.assert_allclose(got[:, 0], dl, rtol=1e-12)
    np.testing.assert_array_equal(got[:, 1], nd)


def test_cli_winch_flags_on_the_default_path():
    """Bad values get one line naming the flag, exit 2, nothing computed."""
    base = [sys.executable, "-m", "towline", "simulate", "--preset", "fig5", "--no-logs",
            "--segments", "6"]
    for extra, flag in ((["--payout-rate", "1"], "--payout-time"),
                        (["--payout-rate", "x", "--payout-time", "5"], "--payout-rate"),
                        (["--payout-length", "2000"], "--winch-speed"),
                        (["--payout-length", "100", "--winch-speed", "1"], "--payout-length"),
                        (["--winch-accel", "-1", "--payout-length", "2000",
                          "--winch-speed", "1"], "--winch-accel")):
        p = subprocess.run(base + extra, capture_output=True, text=True, timeout=300)
        assert p.returncode == 2, p.stderr
        err = [ln for ln in p.stderr.splitlines() if "error" in ln]
        assert len(err) == 1 and flag in err[0], p.stderr
        assert "Traceback" not in p.stderr


def test_steady_payout_study_is_a_length_sweep():
    """The steady payout study (docs/operations.md): `towline steady sweep --param length`
    gives the body depth and the tension at the vehicle against the scope; both grow with the
    length on a straight tow, and the depth at 250 m is the steady solver's own."""
    import json

    cmd = [sys.executable, "-m", "towline", "steady", "sweep", "--scenario", str(EXAMPLE),
           "--radius", "inf", "--param", "length", "--values", "150,200,250", "--json"]
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    rows = json.loads(p.stdout)["rows"]
    depth = [r["solutions"][0]["depth"] for r in rows]
    top = [r["solutions"][0]["T_vehicle"] for r in rows]
    assert depth[0] < depth[1] < depth[2] and top[0] < top[1] < top[2]
    sysm = WI.system_at_length(_system(), 250.0)
    sol = solve(replace(sysm, tow=replace(sysm.tow, turn_radius=math.inf)),
                SolveOptions()).solutions[0]
    assert depth[2] == pytest.approx(sol.depth, rel=1e-9)


@pytest.mark.parametrize("stepper", STEPPERS)
def test_payout_leg_settles_on_the_steady_state_of_the_grown_line(stepper):
    """An until-converged leg with a target length (150 -> 200 m): it converges after the
    winch stops, on the discrete steady state of the line as the winch left it (its own
    segments, like with like), and is compared with the steady solver at 200 m."""
    legs = [Leg(kind="straight", until="converged", length=200.0, winch_speed=1.0,
                winch_accel=0.2)]
    sim = _sim(legs, stepper, compare=True)
    res = sim.run()
    lr = res.legs[0]
    assert res.status.reason == "converged", res.status.message
    assert sim.line.n == sim.winch.leg_lines[0].n > 8
    assert abs(lr.equilibrium_diff_percent["body_depth"]) < 0.01
    sysm = WI.system_at_length(_system(), 200.0)
    steady = solve(reference_system(sysm, sim.disc.section_EA, speed=sysm.tow.speed,
                                    curvature=0.0, current=0.0),
                   SolveOptions(added_mass="morison", elastic=True)).solutions[0]
    assert lr.steady["body_depth"] == pytest.approx(steady.depth, rel=1e-9)
    assert abs(lr.diff_percent["body_depth"]) < 2.0  # the N = 8 discretization error


def test_a_recorded_track_leg_may_pay_out():
    """payout_rate on a track leg (lumped/track.py): the winch runs for the track's
    duration."""
    leg = leg_from_dict({"kind": "track", "track": "ship-turn.csv", "payout_rate": "0.5"}, 0,
                        base=str(ROOT / "examples"))
    assert leg.payout_rate == 0.5
    sim = _sim([leg], "rk4")
    assert sim.winch.leg_lengths[0] == pytest.approx(150.0 + 0.5 * leg.track.duration)
    assert sim.n_stream > sim.r.shape[0]


@pytest.mark.parametrize("stepper", STEPPERS)
def test_ctrl_c_during_a_payout_keeps_a_checkpoint_that_continues_exactly(stepper, tmp_path):
    """Ctrl-C (KeyboardInterrupt at a block end) while the winch runs: the run says so, keeps
    its samples, and its checkpoint continues bit for bit like the uninterrupted run."""
    legs = [Leg(kind="straight", duration=40.0, payout_rate=1.0)]
    whole = _sim(legs, stepper)
    whole.run()
    part = _sim(legs, stepper)
    seen = []

    def prog(d):
        seen.append(d["t"])
        if d["t"] > 25.0:
            raise KeyboardInterrupt

    res = part.run(progress=prog, checkpoint=tmp_path / "c.npz")
    assert res.status.reason == "interrupted" and res.samples.t[-1] > 25.0
    assert res.samples.n_deployed[-1] > res.samples.n_deployed[0]
    rest = Simulation.from_checkpoint(tmp_path / "c.npz", compare=False)
    rest.run()
    np.testing.assert_array_equal(rest.r, whole.r)
    np.testing.assert_array_equal(rest.v, whole.v)


@pytest.mark.parametrize("stepper", STEPPERS)
def test_batches_of_blocks_with_a_winch_run_as_one_block_at_a_time(stepper, monkeypatch):
    """With a winch, blocks are stepped in batches too (a batch ends before the block that
    puts a node in or takes one out): a payout, a haul-in and a leg that ends when it
    converges (its decision voids the blocks stepped after it in the batch) give, bit for
    bit, what one block at a time gives."""
    import towline.lumped.simulate as S

    legs = [Leg(kind="straight", duration=40.0, payout_rate=1.0),
            Leg(kind="straight", duration=20.0, payout_rate=-0.5),
            Leg(kind="straight", until="converged")]

    def run(batch):
        monkeypatch.setattr(S, "BATCH_SAMPLES", batch)
        # a batch also ends after BATCH_SECONDS of wall time (a loaded machine: every batch
        # could end before the leg's decision)
        monkeypatch.setattr(S, "BATCH_SECONDS", math.inf)
        sim = _sim(legs, stepper)
        calls = []
        adv = sim.stepper.advance

        def counted(*a):
            calls.append(int(a[3]))
            return adv(*a)

        sim.stepper = replace_advance(sim.stepper, counted)
        return sim, sim.run(), calls

    batch = S.BATCH_SAMPLES
    one, r1, c1 = run(1)
    many, rb, cb = run(batch)
    assert r1.status.reason == "converged" and rb.status == r1.status
    assert len(c1) == len(set(c1))  # one block at a time: nothing stepped in vain
    assert len(cb) > len(c1), "no decision voided blocks of a batch"
    assert int(r1.samples.n_deployed.max()) > int(r1.samples.n_deployed[0])
    for f in r1.samples.__dataclass_fields__:
        np.testing.assert_array_equal(getattr(rb.samples, f), getattr(r1.samples, f), err_msg=f)
    assert [lg.to_dict() for lg in rb.legs] == [lg.to_dict() for lg in r1.legs]
    assert rb.steps == r1.steps and rb.stepper_stats == r1.stepper_stats
    np.testing.assert_array_equal(rb.r, r1.r)
    np.testing.assert_array_equal(rb.v, r1.v)
    np.testing.assert_array_equal(many.line.L0, one.line.L0)
    np.testing.assert_array_equal(many.prm, one.prm)


class replace_advance:
    """A stepper whose advance is another function (the rest: the stepper's own)."""

    def __init__(self, stepper, advance):
        self._s = stepper
        self.advance = advance

    def __getattr__(self, name):
        return getattr(self._s, name)


@pytest.mark.parametrize("stepper", STEPPERS)
def test_a_node_put_in_leaves_every_acceleration_as_it_was(stepper):
    """Stopped at the block end where a node goes in (paying out on a straight tow): after
    the insertion every free node has the acceleration it had before (the new node its lower
    neighbour's), the tension has no jump at the new node (its two segments' tensions rise
    from the one below's, the top one at most 2 % above the old top segment's: the refined
    line's chords follow the curved cable more closely, so its strain is a little higher),
    and the velocities are Line.split's but for the new node's offset from the chord growing
    with the payout (WinchRun.follow_the_payout), its momentum shared by all free nodes: the
    line's momentum is unchanged."""
    from towline.lumped import packing as P
    from towline.lumped.kernel import rhs

    legs = [Leg(kind="straight", duration=40.0, payout_rate=1.0)]
    probe = _sim(legs, stepper)
    w0 = probe.winch
    k_hi = int(WI.steps_in_range(w0.wch, probe.t_origin, 0, 10 ** 9, probe.dt, -math.inf,
                                 w0.line.hi))  # the top passes 2 L_nom at this step
    k = -(-k_hi // probe.block_steps) * probe.block_steps  # the block end a node goes in at
    sim = _sim(legs, stepper, max_time=k * probe.dt)
    sim.run()
    wr = sim.winch
    t = sim.t_origin + sim.step * sim.dt
    assert sim.step == k and wr.needs_resize(t) and sim.line.L0[-1] > wr.line.hi
    n = sim.line.n
    acc0, ten0 = np.empty_like(sim.r), np.empty(n)
    rhs(sim.r, sim.v, sim.prm, acc0, ten0)
    d = float(wr.deployed(t)[0])
    _, _, v_split = sim.line.split(sim.line.top_of(d), sim.r, sim.v, 1.0)
    changed, r, v, _ = wr.resize(t, sim.r.copy(), sim.v.copy(), sim.ist, sim.stepper)
    assert changed and r.shape[0] == n + 2
    acc1, ten1 = np.empty_like(r), np.empty(n + 1)
    rhs(r, v, wr.prm, acc1, ten1)
    want = np.concatenate([acc0[:n], acc0[n - 1:n]])
    np.testing.assert_allclose(acc1[:n + 1], want, rtol=0, atol=1e-6)
    np.testing.assert_array_equal(r[-1], sim.r[-1])
    assert ten0[n - 2] < ten1[n - 1] < ten1[n] < ten0[n - 1] * 1.02
    assert np.max(np.abs(r[:n] - sim.r[:n])) < 0.01 * wr.line.l_nom  # small moves
    m = P.node_slice(wr.prm, P.N_M)
    dv = v[:n + 1] - v_split[:n + 1]
    np.testing.assert_allclose((m[:, None] * dv).sum(axis=0), 0.0, rtol=0,
                               atol=1e-12 * np.abs(m[:, None] * v[:n + 1]).sum())
    shift = np.delete(dv, n, axis=0)  # every node but the new one: the same shift
    np.testing.assert_allclose(shift, np.broadcast_to(shift[0], shift.shape), rtol=0,
                               atol=1e-15)
    c = (r[n + 1] - r[n - 1]) / np.linalg.norm(r[n + 1] - r[n - 1])
    off = r[n] - r[n - 1]
    perp = off - (off @ c) * c
    assert np.linalg.norm(perp) > 1e-3  # the new node is off its chord, and follows the payout
    # (the rate is 1 m/s; after the velocities changed the nodes moved again by a little:
    # the offset is a few per cent off the one the velocity was made from)
    np.testing.assert_allclose(dv[n] - shift[0], perp / float(wr.line.L0[-1]), rtol=0.1)
    np.testing.assert_array_equal(v[-1], sim.v[-1])


def test_a_node_put_in_follows_the_payout():
    """WinchRun.follow_the_payout on a random state: each new node's velocity gains
    (dD/dt / L_above) times its offset perpendicular to the chord from the node below it to
    the vehicle (L_above: the unstretched length from the node to the vehicle), and every
    free node the same shift that keeps the momentum of the free nodes."""
    from towline.lumped import packing as P

    sim = _sim([Leg(kind="straight", duration=10.0, payout_rate=1.0)], "implicit")
    wr = sim.winch
    n = wr.line.n
    rng = np.random.default_rng(7)
    r = np.cumsum(rng.normal(size=(n + 1, 3)), axis=0)
    v = rng.normal(size=(n + 1, 3))
    v0 = v.copy()
    d, rate = float(np.sum(wr.line.L0)), 1.3
    wr.follow_the_payout([n - 1], d, rate, r, v)
    m = P.node_slice(wr.prm, P.N_M)
    np.testing.assert_allclose((m[:, None] * v[:n]).sum(axis=0),
                               (m[:, None] * v0[:n]).sum(axis=0), rtol=1e-13, atol=1e-13)
    c = (r[n] - r[n - 2]) / np.linalg.norm(r[n] - r[n - 2])
    off = r[n - 1] - r[n - 2]
    want = rate / float(wr.line.L0[-1]) * (off - (off @ c) * c)
    shift = -m[n - 1] * want / m.sum()
    np.testing.assert_allclose(v[n - 1] - v0[n - 1], want + shift, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(v[:n - 1] - v0[:n - 1], np.broadcast_to(shift, (n - 1, 3)),
                               rtol=1e-12, atol=1e-15)
    np.testing.assert_array_equal(v[n], v0[n])


def _paying_out_line():
    """A line paying out at 1 m/s, prm at t = 0 (its top segment's length and rate set), its
    tow point moving away along the top segment at the payout speed (the top segment taut:
    its damping acts on the strain rate, lumped/winch.py)."""
    from towline.lumped import packing as P

    sim = _sim([Leg(kind="straight", duration=40.0, payout_rate=1.0)], "implicit")
    wr = sim.winch
    WI.apply_at(wr.prm, wr.wch, 0.0)
    n = sim.line.n
    r, v = sim.r.copy(), sim.v.copy()
    d = r[n] - r[n - 1]
    v[n] += wr.prm[P.I_L0DOT] * d / np.linalg.norm(d)
    return wr.prm, n, r, v


def test_the_momentum_flux_takes_new_cable_at_the_drum_velocity():
    """The kernels' momentum flux on node N-1 is I_MDOT (v_d - v_{N-1}) with v_d the cable's
    velocity where it leaves the drum (lumped/winch.py drum_velocity), the velocity the node
    bookkeeping gives the vehicle node's share: not the tow point's v_N."""
    from towline.lumped import packing as P
    from towline.lumped.implicit import mass_blocks
    from towline.lumped.kernel import rhs

    prm, n, r, v = _paying_out_line()
    v[:-1] += 0.1 * np.random.default_rng(3).standard_normal((n, 3))
    rate = float(prm[P.I_L0DOT])
    assert rate == 1.0 and prm[P.I_MDOT] > 0.0
    acc1, acc0, ten = np.empty_like(r), np.empty_like(r), np.empty(n)
    rhs(r, v, prm, acc1, ten)
    p0 = prm.copy()
    p0[P.I_MDOT] = 0.0
    rhs(r, v, p0, acc0, ten)
    mb = np.empty((n, 3, 3))
    mass_blocks(r, prm, mb)
    flux = mb[n - 1] @ (acc1[n - 1] - acc0[n - 1])  # N
    l0 = float(P.seg_slice(prm, P.G_L0)[n - 1])
    want = prm[P.I_MDOT] * (WI.drum_velocity(r[n - 1], r[n], v[n], l0, rate) - v[n - 1])
    np.testing.assert_allclose(flux, want, rtol=1e-9, atol=1e-12)
    np.testing.assert_array_equal(acc1[:n - 1], acc0[:n - 1])


def test_the_newton_matrix_differentiates_the_winch_top_tension():
    """The implicit stepper's analytic axial blocks (lumped/implicit.py tension_blocks) of
    the top segment include the winch's strain-rate term (lumped/kernel.py _top_tension):
    they equal central differences of its tension force T tau in the segment vector and in
    its rate.  (Without the term T, hence T / L, was off by c_int dD/dt / L0.)"""
    from towline.lumped.implicit import tension_blocks
    from towline.lumped.kernel import tensions

    prm, n, r, v = _paying_out_line()

    def force(r, v):
        ten = np.empty(n)
        tensions(r, v, prm, ten)
        d = r[n] - r[n - 1]
        return ten[n - 1] * d / np.linalg.norm(d)

    assert np.linalg.norm(force(r, v)) > 100.0  # taut
    kr, kv = np.zeros((n, 3, 3)), np.zeros((n, 3, 3))
    tension_blocks(r, v, prm, kr, kv)
    for x, k, h in ((r, kr, 1e-5), (v, kv, 1e-5)):
        col = np.empty((3, 3))
        for b in range(3):
            xp, xm = x.copy(), x.copy()
            xp[n, b] += h
            xm[n, b] -= h
            args_p = (xp, v) if x is r else (r, xp)
            args_m = (xm, v) if x is r else (r, xm)
            col[:, b] = (force(*args_p) - force(*args_m)) / (2.0 * h)
        np.testing.assert_allclose(k[n - 1], col, rtol=0, atol=1e-6 * np.abs(col).max())
