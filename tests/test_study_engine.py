"""Studies: the study file, the same table from every backend, resuming, failures as rows."""

from __future__ import annotations

import argparse
import json
import math

import numpy as np
import pytest

from towline.errors import InputError
from towline.study import build_table, journal_path, load_study, read_table, run_study
from towline.study.spec import study_from_dict
from towline.units import parse


# six steady cases on the paper's Fig. 5 system; case 4 is impossible (a negative radius)
SMALL = {
    "preset": "fig5",
    "study": {"name": "small", "compute": "steady", "combine": "zip",
              "vary": {"tow.speed": ["4kn", "6kn", "8kn", "6kn", "6kn", "6kn"],
                       "tow.turn_radius": ["1000ft", "1000ft", "1000ft", "2000ft", -100.0,
                                           "3000ft"]}},
}


def small():
    return study_from_dict(SMALL, source="small.toml")


def rows(table):
    """The table as a list of dicts with NaN made comparable."""
    out = []
    for r in table.to_pylist():
        out.append({k: ("nan" if isinstance(v, float) and math.isnan(v) else v)
                    for k, v in r.items()})
    return out


def same(a, b) -> bool:
    """Identical tables: the same rows (NaN = NaN), the same schema and metadata, and the very
    same Parquet bytes (Table.equals treats NaN as unequal to itself)."""
    import io

    import pyarrow.parquet as pq

    def raw(t):
        buf = io.BytesIO()
        pq.write_table(t, buf)
        return buf.getvalue()

    return (rows(a) == rows(b) and a.schema.equals(b.schema, check_metadata=True)
            and raw(a) == raw(b))


# ---------------------------------------------------------------------------- the study file
def test_range_with_units_is_exact_linspace_in_si():
    st = study_from_dict({"preset": "fig5", "study": {"compute": "describe", "vary": {
        "tow.speed": {"from": "2kn", "to": "10kn", "n": 9},
        "tow.turn_radius": ["500ft", 300.0]}}})
    speed, radius = st.parameters
    assert speed.values == tuple(np.linspace(parse("2kn", "speed", "x"), parse("10kn", "speed", "x"), 9))
    assert radius.values == (parse("500ft", "length", "x"), 300.0)
    cases = st.cases()
    assert len(cases) == 18  # full factorial, the last parameter varies fastest
    assert cases[1].inputs == {"tow.speed": parse("2kn", "speed", "x"), "tow.turn_radius": 300.0}
    assert st.case_raw(cases[1])["tow"]["speed"] == parse("2kn", "speed", "x")


def test_random_draws_are_seeded_and_stable_when_parameters_are_added():
    def draws(vary, seed=3):
        return study_from_dict({"preset": "fig5", "study": {
            "compute": "describe", "combine": "zip", "seed": seed, "vary": vary}}).parameters

    one = draws({"cable.cd_normal": {"dist": "uniform", "low": 1.0, "high": 1.5, "n": 20}})
    two = draws({"cable.cd_normal": {"dist": "uniform", "low": 1.0, "high": 1.5, "n": 20},
                 "body.drag_coefficient": {"dist": "normal", "mean": 0.5, "std": 0.05, "n": 20}})
    assert one[0].values == two[0].values
    assert all(1.0 <= v < 1.5 for v in one[0].values)
    other = draws({"cable.cd_normal": {"dist": "uniform", "low": 1.0, "high": 1.5, "n": 20}}, 4)
    assert other[0].values != one[0].values
    lg = draws({"cable.ct": {"dist": "loguniform", "low": "0.003", "high": 0.03, "n": 50}})
    assert all(0.003 <= v < 0.03 for v in lg[0].values)


@pytest.mark.parametrize("vary, field", [
    ({"tow.sped": [1.0]}, "study.vary.tow.sped"),
    ({"tow.speed": {"from": "2kn", "to": "10lbf", "n": 3}}, "study.vary.tow.speed.to"),
    ({"tow.speed": {"from": 1, "to": 2}}, "study.vary.tow.speed.n"),
    ({"tow.speed": {"dist": "gamma", "n": 3}}, "study.vary.tow.speed.dist"),
    ({"tow.speed": [1.0, 2.0], "tow.turn_radius": [100.0]}, "study.vary.tow.turn_radius"),
])
def test_bad_study_names_the_field(vary, field):
    with pytest.raises(InputError) as e:
        study_from_dict({"preset": "fig5", "study": {"combine": "zip", "vary": vary}})
    assert e.value.field == field


def test_study_file_with_inline_sections(tmp_path):
    f = tmp_path / "lay.toml"
    f.write_text('preset = "fig5"\n[cable]\nks = 10\nlay = "left"\n'
                 '[study]\ncompute = "describe"\n[study.vary]\n"cable.lay" = ["left", "right"]\n')
    st = load_study(f)
    assert st.name == "lay"
    raws = [st.case_raw(c) for c in st.cases()]
    assert [r["cable"]["lay"] for r in raws] == ["left", "right"]
    assert all(r["cable"]["ks"] == 10 for r in raws)


# ---------------------------------------------------------------------------- running
@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The small study, uninterrupted, on a local process pool of 2."""
    out = tmp_path_factory.mktemp("ref") / "small.parquet"
    run = run_study(small(), out, workers=2, progress=False)
    assert run.complete
    return run.table


def test_impossible_case_is_a_row_and_the_rest_complete(reference):
    r = reference.to_pylist()
    assert [x["case"] for x in r] == list(range(6))
    bad = r[4]
    assert bad["success"] is False
    assert bad["message"].startswith("tow.turn_radius = -100.0: expected")
    assert math.isnan(bad["steady_body_radius"])
    good = [x for i, x in enumerate(r) if i != 4]
    assert all(x["success"] and x["steady_n_solutions"] >= 1 for x in good)
    # inputs in SI, outputs in SI and physical: the paper's conclusion (1), a faster turn on
    # the same radius pulls the body to a smaller radius
    assert r[1]["tow.speed"] == parse("6kn", "speed", "x")
    assert r[1]["tow.turn_radius"] == parse("1000ft", "length", "x")
    radii = [r[i]["steady_body_radius"] for i in (0, 1, 2)]
    assert radii[0] > radii[1] > radii[2] > 0


def test_table_does_not_depend_on_workers_or_batches(reference, tmp_path):
    run = run_study(small(), tmp_path / "b.parquet", workers=1, batch_size=4, progress=False)
    assert same(run.table, reference)


def test_dask_local_cluster_gives_the_same_table(reference, tmp_path):
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        run = run_study(small(), tmp_path / "d.parquet", client=client, progress=False)
        # the warm-up plugin ran on each worker
        plugins = client.run(lambda dask_worker: sorted(dask_worker.plugins))
    assert run.complete
    assert rows(run.table) == rows(reference)
    assert same(run.table, reference)
    assert all(any("towline-study-warm-up" in p for p in ps) for ps in plugins.values())


def test_resumed_study_gives_the_same_table(reference, tmp_path):
    out = tmp_path / "r.parquet"
    first = run_study(small(), out, workers=2, limit=2, progress=False)
    assert (first.n_done, first.table) == (2, None)
    # a kill in the middle of writing a line: the journal ends with half a row
    with open(journal_path(out), "a") as fh:
        fh.write('{"case": 5, "outputs": {"steady_n_sol')
    second = run_study(small(), out, workers=2, limit=1, progress=False)
    assert (second.n_done, second.n_new) == (3, 1)
    third = run_study(small(), out, workers=2, progress=False)
    assert third.complete and third.n_new == 3
    assert rows(third.table) == rows(reference)
    assert same(third.table, reference)
    # once done, a run again computes nothing and gives the same table
    again = run_study(small(), out, workers=2, progress=False)
    assert again.n_new == 0 and same(again.table, reference)
    lines = journal_path(out).read_text().splitlines()
    assert json.loads(lines[0])["n_cases"] == 6


def test_journal_of_another_study_is_refused(tmp_path):
    out = tmp_path / "x.parquet"
    st = study_from_dict({"preset": "fig5", "study": {"compute": "describe",
                                                      "vary": {"tow.speed": [1.0, 2.0]}}})
    run_study(st, out, workers=1, progress=False)
    st2 = study_from_dict({"preset": "fig5", "study": {"compute": "describe",
                                                       "vary": {"tow.speed": [1.0, 3.0]}}})
    with pytest.raises(InputError) as e:
        run_study(st2, out, workers=1, progress=False)
    assert e.value.field == "journal"
    assert run_study(st2, out, workers=1, restart=True, progress=False).complete


def test_cli_writes_csv_and_figures(tmp_path, capsys):
    from towline.study_cli import register

    f = tmp_path / "map.toml"
    f.write_text('preset = "fig5"\n[study]\ncompute = "describe"\n[study.vary]\n'
                 '"tow.speed" = {from = "2kn", to = "10kn", n = 3}\n'
                 '"tow.turn_radius" = ["500ft", "1000ft"]\n')
    p = argparse.ArgumentParser()
    register(p.add_subparsers())
    out = tmp_path / "map.csv"
    args = p.parse_args(["study", str(f), "--out", str(out), "--workers", "1", "--no-progress"])
    assert args.func(args) == 0
    t = read_table(out)
    assert t.num_rows == 6 and t.column("success").to_pylist() == [True] * 6
    # describe: omega = V / R (port turn), exactly as the model computes it
    om = t.column("omega").to_pylist()
    v = t.column("tow.speed").to_pylist()
    r = t.column("tow.turn_radius").to_pylist()
    assert om == pytest.approx([a / b for a, b in zip(v, r)], rel=1e-15)
    assert (tmp_path / "map_omega.png").stat().st_size > 0
    assert "6 cases, 6 succeeded" in capsys.readouterr().out


def test_build_table_has_fixed_columns_when_every_case_fails():
    st = study_from_dict({"preset": "fig5", "study": {"compute": "steady",
                                                      "vary": {"cable.length": [-1.0]}}})
    from towline.study.cases import run_case

    task = {"index": 0, "compute": "steady", "raw": st.case_raw(st.cases()[0]),
            "options": st.options}
    row = run_case(task)
    assert row["success"] is False and row["message"].startswith("cable.length = -1.0")
    t = build_table(st, {0: row})
    assert t.column_names == ["case", "cable.length", "steady_n_solutions",
                              "steady_body_radius", "steady_depth", "steady_top_tension",
                              "steady_lag_angle", "success", "message"]
