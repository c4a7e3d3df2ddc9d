"""Transient and both-kind studies (lumped-mass simulator): the same table on a process pool and
on a dask LocalCluster, and the settled turn close to the steady solution.

A light but real setting keeps it fast: the tank-test system (Fig. 9, 34 ft of cable) on 8
segments with EA = 1e5 N (static stretch T/EA ~ 2e-4), which settles in ~0.2 s of computing.
"""

from __future__ import annotations

import math

import pytest

from towline.study import run_study
from towline.study.spec import study_from_dict


BOTH = {
    "preset": "fig9-noonan",
    "study": {"name": "tank", "compute": "both",
              "vary": {"tow.speed": ["1.5ft/s", "2ft/s", "-1ft/s"]},
              "lumped": {"segments": 8, "EA": 1.0e5}},
}


def table_rows(t):
    return [{k: ("nan" if isinstance(v, float) and math.isnan(v) else v) for k, v in r.items()}
            for r in t.to_pylist()]


@pytest.fixture(scope="module")
def pool_table(tmp_path_factory):
    run = run_study(study_from_dict(BOTH), tmp_path_factory.mktemp("tr") / "t.parquet",
                    workers=2, progress=False)
    assert run.complete
    return run.table


def test_both_kind_rows(pool_table):
    r = pool_table.to_pylist()
    assert [x["success"] for x in r] == [True, True, False]
    assert r[2]["message"].startswith("tow.speed = -0.3048: expected")
    for x in r[:2]:
        assert x["settling_time"] > 0
        assert x["steady_n_solutions"] == 1
        # the settled lumped turn against the continuum: 8 segments give an O(1/N^2)
        # discretisation error (lumped/model.py: ~0.1 % at N = 40, so ~2.5 % at N = 8), and
        # the two models differ in added-mass form and EA (DESIGN/PHYSICS notes); 5 % bounds both
        assert abs(x["radius_difference"]) < 0.05
        assert abs(x["depth_difference"]) < 0.05
    # the paper's conclusion (1): the faster turn pulls the body in
    assert r[1]["transient_body_radius"] < r[0]["transient_body_radius"]


def test_transient_on_dask_is_the_same_table(pool_table, tmp_path):
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        run = run_study(study_from_dict(BOTH), tmp_path / "d.parquet", client=client,
                        progress=False)
    assert table_rows(run.table) == table_rows(pool_table)
    assert run.table.schema.equals(pool_table.schema, check_metadata=True)


def test_transient_follows_the_scenario_path_and_reports_every_legs_metrics(tmp_path):
    # a 90 deg turn (fixed duration) then 60 s straight: the study runs that path (not its
    # own turn until converged) and its rows carry each leg's transient metrics, leg1_ the
    # turn's, leg2_ the straight leg's
    spec = {"preset": "fig9-noonan",
            "path": {"legs": [{"kind": "turn", "radius": "10ft", "angle": "90deg",
                               "transition": "2s"},
                              {"kind": "straight", "duration": "60s"}]},
            "study": {"name": "path", "compute": "transient",
                      "vary": {"tow.speed": ["1.5ft/s", "2ft/s"]},
                      "lumped": {"segments": 8, "EA": 1.0e5}}}
    study = study_from_dict(spec)
    assert study.n_legs == 2
    run = run_study(study, tmp_path / "p.parquet", workers=1, progress=False)
    rows = run.table.to_pylist()
    assert [r["success"] for r in rows] == [True, True], [r["message"] for r in rows]
    names = run.table.schema.names
    assert "body_radius_end" not in names  # no unprefixed copy of the first leg's
    assert run.table.schema.field("leg2_top_tension_max").metadata[b"unit"].startswith(b"N,")
    for r in rows:
        assert math.isnan(r["settling_time"])  # a fixed-duration leg does not settle
        # the first leg is the 90 deg turn at 10 ft: a body radius, inside the turn
        assert 0 < r["leg1_body_radius_end"] < 10 * 0.3048 * 2
        for k in (1, 2):
            assert r[f"leg{k}_body_depth_min"] <= r[f"leg{k}_body_depth_end"] <= \
                r[f"leg{k}_body_depth_max"]
            assert 0 <= r[f"leg{k}_top_tension_t_max"] and r[f"leg{k}_body_slack"] in (0., 1.)
        # the second leg is straight: no radius about a turn centre; its times within 60 s
        assert math.isnan(r["leg2_body_radius_end"]) and math.isnan(r["leg2_body_radius_max"])
        for q in ("body_depth", "top_tension", "layback"):
            assert 0 <= r[f"leg2_{q}_t_max"] <= 60.0 + 1e-9
            assert 0 <= r[f"leg2_{q}_t_min"] <= 60.0 + 1e-9
    # every extreme of leg 1 lies within the 90 deg leg: 2 s of ramp (half the turn rate) and
    # the rest of the quarter circle at full rate, 1 s + pi R / (2 U)
    for r, u in zip(rows, (1.5, 2.0)):
        dur = 1.0 + math.pi * 10.0 / (2.0 * u)
        for q in ("body_depth", "top_tension", "body_radius"):
            assert r[f"leg1_{q}_t_max"] <= dur + 1e-9 and r[f"leg1_{q}_t_min"] <= dur + 1e-9
    # the columns are the legs' own metrics (the simulation of the first case, run directly)
    from towline.lumped.model import options_from_section
    from towline.lumped.simulate import Simulation
    from towline.scenario import build_system
    from towline.study.cases import transient_legs

    sc = build_system(study.case_raw(study.cases()[0]))
    legs, start, root = transient_legs(sc)
    res = Simulation(sc.system, legs, options_from_section(spec["study"]["lumped"]),
                     start=start, root=root, compare=False).run(keep_samples=False)
    for k, lg in enumerate(res.legs, start=1):
        m = lg.metrics
        assert rows[0][f"leg{k}_top_tension_max"] == m.quantities["top_tension"].max
        assert rows[0][f"leg{k}_body_depth_end"] == m.quantities["body_depth"].end
        assert rows[0][f"leg{k}_layback_t_min"] == m.quantities["layback"].t_min - m.t_start
