"""Transient answers out of `towline simulate`, `towline export` and `towline plot` on a small
real run: the metrics in --json and in the MCAP status, the export round trip (CSV and
Parquet equal the MCAP samples), one top tension everywhere, the radius empty on straight
legs (also during the rudder ramp out of the turn), the figures of a finished and of an
unfinished log, and bad input (one line naming the field, exit 2, nothing computed); a fixed
leg of a multi-root case measured against the root it is on."""

import json
import math

import numpy as np
import pytest

from towline.cli import main
from test_lumped_cli import SMALL as SMALL_TURN

# the small scenario of test_lumped_cli on two fixed-duration legs (a second of computing)
SMALL = SMALL_TURN + """
[[path.legs]]
kind = "turn"
radius = "5m"
angle = "90deg"
transition = "5s"
[[path.legs]]
kind = "straight"
duration = "20s"
transition = "4s"
"""


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    d = tmp_path_factory.mktemp("tr")
    scen = d / "small.toml"
    scen.write_text(SMALL)
    out = {"dir": d, "csv": d / "h.csv", "parquet": d / "h.parquet", "plot": d / "fig",
           "json": d / "s.json", "prefix": d / "run"}
    rc = main(["simulate", "--scenario", str(scen), "--no-progress", "--out", str(d / "run"),
               "--csv", str(out["csv"]), "--parquet", str(out["parquet"]), "--plot",
               str(out["plot"]), "--json", str(out["json"])])
    assert rc == 0
    return out


def _mcap_cols(path):
    from towline.logs.export import columns
    from towline.logs.mcap_reader import read_mcap

    c = read_mcap(path)
    return c, columns(c.block)


def test_fixed_duration_legs_report_metrics_and_distance_from_steady(run):
    d = json.loads(run["json"].read_text())
    turn, straight = d["legs"]
    for lg in (turn, straight):
        m = lg["metrics"]
        assert m["settled"] is False and m["message"].startswith("did not settle")
        q = m["quantities"]["body_depth"]
        assert q["settle_time"] is None and q["steady"] is not None
        assert q["end_minus_steady"] == pytest.approx(q["end"] - q["steady"], rel=1e-12)
        assert q["min"] <= q["end"] <= q["max"]
    # the 90 deg turn ends in its transient: the body is still short of its steady depth
    assert turn["metrics"]["quantities"]["body_depth"]["end_minus_steady"] < 0
    # the same reports in the MCAP status metadata
    c, _ = _mcap_cols(run["prefix"].with_suffix(".mcap"))
    assert json.loads(c.status["legs"]) == d["legs"]


def test_export_round_trip_equals_the_mcap_samples(run):
    from towline.logs.export import read_csv

    c, ref = _mcap_cols(run["prefix"].with_suffix(".mcap"))
    got, units = read_csv(run["csv"])
    assert set(got) == set(ref) and len(got["t"]) == c.n_samples
    for k in ref:
        np.testing.assert_array_equal(got[k], ref[k], err_msg=k)  # bit for bit, NaN = NaN
    assert units["t"] == "s" and units["body_depth"] == "m" and units["top_tension"] == "N"
    import pyarrow.parquet as pq

    tab = pq.read_table(run["parquet"])
    assert tab.schema.field("body_radius").metadata[b"unit"] == b"m"
    for k in ref:
        np.testing.assert_array_equal(tab.column(k).to_numpy(), ref[k], err_msg=k)
    # towline export of the log gives the same CSV
    out = run["dir"] / "again.csv"
    assert main(["export", str(run["prefix"].with_suffix(".mcap")), "--csv", str(out)]) == 0
    assert out.read_text() == run["csv"].read_text()


def test_one_top_tension_and_no_radius_on_straight_legs(run):
    from towline.lumped.series import top_tension_at_vehicle

    c, cols = _mcap_cols(run["prefix"].with_suffix(".mcap"))
    np.testing.assert_array_equal(c.block.top_tension, top_tension_at_vehicle(c.block.tension))
    d = json.loads(run["json"].read_text())
    assert d["legs"][1]["metrics"]["quantities"]["top_tension"]["end"] == cols["top_tension"][-1]
    straight = cols["leg"] == 1
    assert straight.any() and np.all(np.isnan(cols["body_radius"][straight]))
    assert np.all(np.isnan(cols["lag_angle"][straight]))
    # in the turn, radius about the turn's centre: never more than the start's offset
    turn = cols["leg"] == 0
    r = cols["body_radius"][turn]
    assert np.all(np.isfinite(r)) and r.max() < 10.0


def _png_size(path):
    import matplotlib.image as mpimg

    return mpimg.imread(path).shape


def test_plot_of_a_run_and_of_an_unfinished_log(run, tmp_path):
    figs = sorted(p.name for p in run["plot"].iterdir())
    assert figs == ["run-history.png", "run-plan.png"]
    h, w, _ = _png_size(run["plot"] / "run-history.png")
    assert w >= 11 * 150 and h >= 11 * 150  # 11 in wide at >= 150 dpi
    # a log cut short mid-file (a killed run): plot and export what it holds
    from towline.logs.mcap_sink import McapSink
    from towline.lumped.model import options_from_section
    from towline.lumped.path import path_from_section
    from towline.lumped.simulate import Simulation
    from towline.scenario import build_system, load_toml

    sc = build_system(load_toml(run["dir"] / "small.toml")[0])
    legs, start = path_from_section(sc.sections["path"], sc.system.tow)
    sim = Simulation(sc.system, legs, options_from_section(sc.sections["lumped"]), start=start)
    full = tmp_path / "full.mcap"
    sim.run([McapSink(full, chunk_bytes=20000, threaded=False)])  # many small chunks
    src = full.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(src[: len(src) * 2 // 3])
    assert main(["plot", str(cut), "--out", str(tmp_path / "f"), "--format", "svg"]) == 0
    assert (tmp_path / "f" / "cut-history.svg").stat().st_size > 0
    assert (tmp_path / "f" / "cut-plan.svg").stat().st_size > 0
    assert main(["export", str(cut), "--csv", str(tmp_path / "cut.csv"), "--every", "2s"]) == 0
    from towline.logs.export import read_csv

    got, _ = read_csv(tmp_path / "cut.csv")
    assert 0 < len(got["t"]) and np.all(np.diff(got["t"]) >= 2.0 - 1e-9)


@pytest.mark.parametrize("argv, field", [
    (["simulate", "--settle-band", "5N"], "--settle-band"),
    (["simulate", "--settle-band", "5"], "--settle-band"),
    (["simulate", "--set", "lumped.settle_band=2kn"], "lumped.settle_band"),
])
def test_bad_band_is_one_line_exit_2_and_nothing_run(argv, field, tmp_path, capsys,
                                                     monkeypatch):
    monkeypatch.chdir(tmp_path)
    rc = main(argv + ["--no-progress"])
    err = capsys.readouterr().err
    assert rc == 2 and field in err and len(err.strip().splitlines()) == 1
    assert "Traceback" not in err and not (tmp_path / "runs").exists()


@pytest.mark.parametrize("extra, field", [(["--to", "500s"], "--to"),
                                          (["--from=-5s"], "--from"),
                                          (["--every", "0s"], "--every")])
def test_export_range_outside_the_log(run, extra, field, tmp_path, capsys):
    out = tmp_path / "x.csv"
    rc = main(["export", str(run["prefix"].with_suffix(".mcap")), "--csv", str(out)] + extra)
    err = capsys.readouterr().err
    assert rc == 2 and field in err and len(err.strip().splitlines()) == 1
    assert not out.exists()


def test_marine_units_print_feet_knots_and_lbf_for_a_us_case(capsys, tmp_path):
    from towline.lumped.metrics import leg_metrics, parse_band
    from towline.units import OutputUnits
    from towline.lumped.cli import _print_metrics
    import io

    m = leg_metrics(np.array([0.0, 1.0]), {"body_depth": np.array([0.3048, 3.048]),
                                           "top_tension": np.array([4.4482216152605, 0.0])},
                    settled=True, band=parse_band("2%"))
    buf = io.StringIO()
    _print_metrics(m, OutputUnits("marine", us=True), buf, 1.0)
    text = buf.getvalue()
    assert "body depth (ft)" in text and "top tension (lbf)" in text
    row = next(line for line in text.splitlines() if "body depth" in line).split()
    assert float(row[3]) == pytest.approx(1.0) and float(row[4]) == pytest.approx(10.0)
    assert not math.isnan(m.quantities["body_depth"].settle_time)


def test_metrics_of_a_restarted_run_equal_the_uninterrupted_run(run, tmp_path, capsys):
    # the checkpoint keeps the samples' columns: the metrics of the leg that spans the
    # restart cover all of it
    ck = tmp_path / "ck.npz"
    scen = run["dir"] / "small.toml"
    assert main(["simulate", "--scenario", str(scen), "--no-progress", "--no-logs",
                 "--max-time", "6s", "--checkpoint", str(ck)]) == 1
    capsys.readouterr()
    js = tmp_path / "r.json"
    assert main(["simulate", "--restart", str(ck), "--no-progress", "--no-logs",
                 "--json", str(js)]) == 0
    whole = json.loads(run["json"].read_text())["legs"]
    parts = json.loads(js.read_text())["legs"]
    for a, b in zip(whole, parts):
        ma, mb = a["metrics"], b["metrics"]
        assert ma["t_from"] == mb["t_from"] and ma["n_samples"] == mb["n_samples"]
        for k, qa in ma["quantities"].items():
            qb = mb["quantities"][k]
            for f in ("start", "end", "max", "t_max", "min", "t_min"):
                assert qb[f] == pytest.approx(qa[f], rel=1e-9, abs=1e-12), (k, f)


def test_headers_describe_the_case_run_not_the_preset_text(capsys):
    assert main(["steady", "--speed", "8kn", "--radius", "500ft"]) == 0
    head = capsys.readouterr().out.splitlines()[0]
    assert "tow.speed = 8kn" in head and "tow.turn_radius = 500ft" in head
    assert "6 kn on a 1000 ft" not in head  # the preset's description is of another case
    assert main(["steady"]) == 0
    assert "6 kn on a 1000 ft" in capsys.readouterr().out.splitlines()[0]
    from towline.scenario import build_system, describe_system
    from towline.units import OutputUnits

    sc = build_system({"preset": "fig5", "tow": {"speed": "8kn"}})
    line = describe_system(sc.system, OutputUnits("marine", us=True))
    assert "8 kn" in line and "1000 ft port turn" in line and "6000 ft" in line


def _lone_rrd(run, tmp_path, name="lone"):
    """The run's .rrd copied into a folder of its own: no .mcap beside it."""
    d = tmp_path / name
    d.mkdir()
    lone = d / f"{name}.rrd"
    lone.write_bytes(run["prefix"].with_suffix(".rrd").read_bytes())
    assert not lone.with_suffix(".mcap").exists()
    return lone


def test_export_of_an_rrd_alone_equals_the_mcap_export(run, tmp_path, capsys):
    # Rerun's Scalars are float64 and the history is logged as float64: bit for bit, not to
    # float32 precision
    lone = _lone_rrd(run, tmp_path)
    out = tmp_path / "r.csv"
    assert main(["export", str(lone), "--csv", str(out)]) == 0
    assert out.read_text() == run["csv"].read_text()
    pq_out = tmp_path / "r.parquet"
    assert main(["export", str(lone), "--parquet", str(pq_out), "--every", "2s",
                 "--from", "3s"]) == 0
    import pyarrow.parquet as pq

    from towline.logs.export import select

    _, ref = _mcap_cols(run["prefix"].with_suffix(".mcap"))
    want = select(ref, every=2.0, t_from=3.0)
    tab = pq.read_table(pq_out)
    for k in want:
        np.testing.assert_array_equal(tab.column(k).to_numpy(), want[k], err_msg=k)
    # the plot's inputs beside the columns: the run's facts and the legs' reports
    from towline.logs.export import read_history

    h, m = read_history(lone), read_history(run["prefix"].with_suffix(".mcap"))
    assert h.finished and h.reports == m.reports and h.reports
    assert h.meta.legs == m.meta.legs and h.meta.solver == m.meta.solver
    assert h.meta.scenario == m.meta.scenario and h.meta.n_nodes == m.meta.n_nodes
    assert h.meta.scenario_text == m.meta.scenario_text


def test_plot_of_an_rrd_alone_writes_the_figures(run, tmp_path, capsys):
    from towline.history_cli import run_title
    from towline.logs.export import read_history
    from towline.units import OutputUnits

    lone = _lone_rrd(run, tmp_path)
    capsys.readouterr()
    assert main(["plot", str(lone)]) == 0
    assert capsys.readouterr().err == ""  # a finished recording: no warning
    h, w, _ = _png_size(lone.parent / "lone-history.png")
    assert w >= 11 * 150 and h >= 11 * 150
    assert (lone.parent / "lone-plan.png").stat().st_size > 0
    # the title names the case and its settings as the .mcap's does
    a, b = read_history(lone), read_history(run["prefix"].with_suffix(".mcap"))
    ou = OutputUnits()
    assert run_title(a.meta, a.reports, ou) == run_title(b.meta, b.reports, ou)
    assert "segments" in run_title(a.meta, a.reports, ou)


def test_unfinished_rrd_alone_exports_and_plots_what_it_holds(run, tmp_path, capsys):
    # a recording cut short mid-file (a killed run), from many small sends: the samples up to
    # the cut, equal to the first rows of the finished run's export
    from towline.logs.export import read_csv
    from towline.logs.rerun_sink import RerunSink
    from towline.lumped.model import options_from_section
    from towline.lumped.path import path_from_section
    from towline.lumped.simulate import Simulation
    from towline.scenario import build_system, load_toml

    sc = build_system(load_toml(run["dir"] / "small.toml")[0])
    legs, start = path_from_section(sc.sections["path"], sc.system.tow)
    sim = Simulation(sc.system, legs, options_from_section(sc.sections["lumped"]), start=start)
    full = tmp_path / "full.rrd"
    sim.run([RerunSink(full, buffer_samples=5, threaded=False)])
    src = full.read_bytes()
    cut = tmp_path / "cut.rrd"
    cut.write_bytes(src[: len(src) // 2])
    assert main(["export", str(cut), "--csv", str(tmp_path / "cut.csv")]) == 0
    got, _ = read_csv(tmp_path / "cut.csv")
    ref, _ = read_csv(run["csv"])
    n = len(got["t"])
    assert 10 <= n < len(ref["t"]) - 10
    for k in ref:
        # the rate of turn is a central difference of the samples, one-sided at the ends
        # (lumped/series.py): the cut file's last sample is an end, the finished run's not
        m = n - 1 if k == "vehicle_turn_rate" else n
        np.testing.assert_array_equal(got[k][:m], ref[k][:m], err_msg=k)
    capsys.readouterr()
    assert main(["plot", str(cut), "--out", str(tmp_path / "f"), "--format", "svg"]) == 0
    err = capsys.readouterr().err
    assert "was not finished" in err and f"recovered {n} samples" in err
    assert (tmp_path / "f" / "cut-history.svg").stat().st_size > 0


def _old_rrd(path, blocks, meta):
    """A recording as towline wrote it before the history was logged: the old plots (no body
    tension), no towline:history component, no towline/run document."""
    from towline.logs import rerun_sink as R
    from towline.logs._rrd_native import Stream

    old_plots = {**R.PLOTS, "plots/tension": R.PLOTS["plots/tension"][:1]}
    rec = Stream.recording("towline")
    rec.save(path, default_blueprint=R.blueprint())
    R.log_static(rec, meta)
    saved = R.PLOTS
    R.PLOTS = old_plots
    try:
        for b in blocks:
            t = R._time(b.t)
            for ent, tt, cols in R.body_and_frame_sends(b, t) + R.plot_sends(b, t):
                rec.send_columns(ent, indexes=[R._TimeIndex(tt)], columns=cols)
    finally:
        R.PLOTS = saved
    rec.flush()
    rec.disconnect()


@pytest.mark.parametrize("beside", [False, True])
def test_older_rrd_is_one_line_naming_what_it_lacks(tmp_path, capsys, beside):
    from towline.logs.synthetic import synthetic_blocks, synthetic_meta

    old = tmp_path / "old.rrd"
    _old_rrd(old, list(synthetic_blocks(n_samples=30, block_size=10, n_nodes=6)),
             synthetic_meta(6))
    if beside:
        (tmp_path / "old.mcap").write_bytes(b"")
    for argv in (["export", str(old), "--csv", str(tmp_path / "n.csv")],
                 ["plot", str(old), "--out", str(tmp_path / "f")]):
        capsys.readouterr()
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
        assert "older towline" in err and "body_tension" in err and "cable_angle" in err
        assert ("the .mcap beside it has them: towline export old.mcap" in err) == beside
        assert "old.mcap" in err
    assert not (tmp_path / "n.csv").exists() and not (tmp_path / "f").exists()


def test_fixed_leg_on_the_third_whirl_ends_measured_against_that_root():
    # a multi-root whirl (validation/cases_analytic.py) started on its third root and run for
    # a fixed 20 s: its "own steady state" is the root it is on (nearest in radius and depth),
    # not the first (6 x smaller in radius)
    from towline.lumped.model import LumpedOptions
    from towline.lumped.path import Leg
    from towline.lumped.simulate import Simulation
    from towline.scenario import build_system
    from towline.validation import analytic as A
    from towline.validation.cases_analytic import _whirl_raw

    # three whirls of a 100 m chain with a 10 kg end mass at 1.05 x its first critical speed
    # on a 0.5 m circle in a thin fluid (as tests/test_settled_verdict.py)
    om1 = A.critical_speeds_determinant(100.0, 10.0, 9.80665, 2)[0]
    raw = _whirl_raw(0.1, 1.05 * om1, 0.5, rho=0.01, length=100.0)
    raw["cable"]["EA"] = 1e7
    whirl = build_system(raw).system
    sim = Simulation(whirl, [Leg(kind="turn", radius=0.5, direction="port", duration=20.0)],
                     LumpedOptions(n_segments=20, EA=1e7), start="turn", root=3)
    res = sim.run(keep_samples=False)
    q = res.legs[0].metrics.quantities["body_radius"]
    radii = sorted(rt.solution.R0 for rt in sim._refs[0].roots)
    assert len(radii) == 3 and q.steady == pytest.approx(radii[2], rel=1e-12)
    assert abs(q.end_minus_steady) < 0.05 * radii[2]


def test_steady_table_in_marine_units_is_the_si_table_converted(capsys):
    # the fig5 case is given in US units: --units marine prints ft and lbf, converted exactly
    assert main(["steady", "--no-stability"]) == 0
    si = capsys.readouterr().out.splitlines()
    assert main(["steady", "--no-stability", "--units", "marine"]) == 0
    us = capsys.readouterr().out.splitlines()
    i = next(k for k, line in enumerate(si) if line.lstrip().startswith("#"))
    assert "R0 m" in si[i] and "R0 ft" in us[i] and "T vehicle lbf" in us[i]
    a, b = si[i + 1].split(), us[i + 1].split()
    assert float(b[1]) == pytest.approx(float(a[1]) / 0.3048, abs=1e-4)  # R0
    assert float(b[4]) == pytest.approx(float(a[4]) / 4.4482216152605, abs=1e-2)  # T vehicle


def test_export_of_a_file_that_is_no_recording_is_one_line(tmp_path, capsys):
    bad = tmp_path / "junk.rrd"
    bad.write_bytes(b"not a recording at all" * 10)
    assert main(["export", str(bad), "--csv", str(tmp_path / "n.csv")]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "junk.rrd" in err and "Traceback" not in err
    assert not (tmp_path / "n.csv").exists()
