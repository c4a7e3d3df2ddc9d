"""`towline simulate`: a small scenario file end to end (--json), restart, bad input (exit 2,
one line, no traceback)."""

import json

import pytest

from towline.cli import main

from _scenarios import SMALL



pytestmark = pytest.mark.usefixtures("in_tmp")  # tests/conftest.py


@pytest.fixture
def scen(scenario_file):
    return scenario_file(SMALL)


@pytest.mark.parametrize("stepper", [["--stepper", "rk4"], ["--stepper", "implicit",
                                                           "--step-tol", "1e-6"]])
def test_simulate_small_scenario_json(scen, capsys, stepper):
    rc = main(["simulate", "--scenario", str(scen), "--json", "--no-logs"] + stepper)
    out = capsys.readouterr().out
    assert rc == 0
    d = json.loads(out)
    assert d["status"] == "converged" and d["segments"] == 6
    assert d["stepper"] == ("rk4" if "rk4" in stepper else "implicit")
    if "rk4" not in stepper:
        assert d["settings"]["step_tol"] == 1e-6 and d["stepper_stats"]["steps"] > 0
    turn, straight = d["legs"]
    assert turn["kind"] == "turn" and turn["converged"] and straight["converged"]
    for k in ("body_radius", "body_depth", "top_tension", "lag_angle"):
        assert abs(turn["diff_percent"][k]) < 1.0  # N = 6 on this case: ~0.3 %
    assert d["units"]["top_tension"] == "N" and d["settings"]["EA_N"] == 2e4
    # the transient metrics of settled legs: settled values are the legs' ends, the band
    # settling times fall inside the legs, one top tension in the table and the metrics
    for lg in (turn, straight):
        m = lg["metrics"]
        assert m["settled"] and m["band"]["text"] == "2 % of the change"
        q = m["quantities"]
        assert q["top_tension"]["settled"] == lg["settled"]["top_tension"]
        assert q["body_depth"]["settled"] == lg["settled"]["body_depth"]
        for k in ("body_depth", "layback", "top_tension"):
            assert 0 <= q[k]["settle_time"] <= lg["t_end"] - lg["t_start"]
            assert q[k]["overshoot"] >= 0
    assert "body_radius" not in straight["metrics"]["quantities"]
    assert turn["metrics"]["quantities"]["body_radius"]["settled"] == turn["settled"]["body_radius"]


def test_simulate_text_summary_and_restart(scen, tmp_path, capsys):
    ck = tmp_path / "ck.npz"
    rc = main(["simulate", "--scenario", str(scen), "--max-time", "20s", "--checkpoint",
               str(ck), "--no-progress"])
    cap = capsys.readouterr()
    assert rc == 1 and "max_time" in cap.err  # stopped before convergence: exit 1, said why
    assert "leg 1 (turn port" in cap.out and ck.exists()
    rc = main(["simulate", "--restart", str(ck), "--no-progress"])
    cap = capsys.readouterr()
    assert rc == 0 and "status: converged" in cap.out and "diff %" in cap.out


@pytest.mark.parametrize("argv, field", [
    (["-n", "0"], "lumped.segments"),
    (["--dt", "5kn"], "--dt"),
    (["--tol", "2"], "lumped.tol"),
    (["--set", "lumped.colour=3"], "lumped.colour"),
    (["--set", "path.start=sideways"], "path.start"),
    (["--restart", "/nonexistent/ck.npz"], "--restart"),
    (["--rrd-cable-interval=-1s"], "--rrd-cable-interval"),
    (["--rrd-cable-interval", "3kn"], "--rrd-cable-interval"),
])
def test_bad_input_exit_2_one_line(argv, field, capsys):
    rc = main(["simulate", "--no-progress", *argv])
    err = capsys.readouterr().err
    assert rc == 2
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and field in lines[0] and "Traceback" not in err


def test_bad_leg_in_scenario_file(tmp_path, capsys):
    p = tmp_path / "bad.toml"
    p.write_text(SMALL + '\n[[path.legs]]\nkind = "zigzag"\n')
    rc = main(["simulate", "--scenario", str(p), "--no-progress"])
    err = capsys.readouterr().err
    assert rc == 2 and "path.legs[0].kind" in err and len(err.strip().splitlines()) == 1


def test_rrd_cable_interval_thins_only_the_cable(scen, tmp_path, capsys):
    """--rrd-cable-interval 2s at 0.5 s output: the .rrd draws the cable once per 2 s of
    simulated time (and at the last sample) while the body keeps every sample; the MCAP file
    keeps every sample."""
    from rerun.chunk import RrdReader

    from towline.logs.mcap_reader import read_mcap

    def rows(path, entity, column):
        return sum(ch.num_rows for ch in RrdReader(path).stream()
                   if ch.entity_path == entity and column in ch.to_record_batch().schema.names)

    rc = main(["simulate", "--scenario", str(scen), "--max-time", "20s", "--no-progress",
               "--rrd-cable-interval", "2s", "--out", str(tmp_path / "run")])
    assert rc in (0, 1), capsys.readouterr().err
    n = read_mcap(tmp_path / "run.mcap").n_samples
    n_cable = rows(tmp_path / "run.rrd", "/world/cable", "LineStrips3D:strips")
    n_body = rows(tmp_path / "run.rrd", "/world/body", "Points3D:positions")
    assert n_body == n == 41  # 0 .. 20 s every 0.5 s
    assert n_cable == 11  # 0, 2, ..., 18 s and the last sample (20 s)
