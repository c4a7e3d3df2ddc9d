"""The validation package's fast set: every case passes, and the report is written with its
figures (the full set is `towline validate --full`, documented in the README)."""

from __future__ import annotations

import re

import pytest

from towline.validation.registry import CASES, load_all, select
from towline.validation.runner import run_cases
from towline.validation.report import write_report


@pytest.fixture(scope="module")
def fast_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("validation-report")
    results = run_cases(select(full=False), out, progress=False)
    path = write_report(results, out, full=False, seconds=0.0)
    return out, results, path


def test_every_case_has_a_tag_and_a_tolerance_docstring():
    load_all()
    assert CASES
    for c in CASES.values():
        assert c.tags and set(c.tags) <= {"fast", "full"}
        assert "oleran" in c.doc, f"{c.name}: the docstring must state its tolerances"


def test_fast_set_passes(fast_run):
    _out, results, _path = fast_run
    assert len(results) >= 8
    failures = []
    for c, res in results:
        if res.error:
            failures.append(f"{c.name} raised: {res.error.splitlines()[0]}")
        for r in res.rows:
            if not r.passed:
                failures.append(f"{c.name}: {r.quantity} = {r.value:.6g} "
                                f"(error {r.error:.3g}, tolerance {r.tolerance:.3g})")
    assert not failures, "\n".join(failures)


def test_report_written_with_its_figures(fast_run):
    out, results, path = fast_run
    text = path.read_text()
    assert text.startswith("# Towline validation report")
    for c, res in results:
        assert f"## {c.name}:" in text
        assert res.figures or c.name in ("paper-conclusion-3", "options-worth")
    links = re.findall(r"!\[[^\]]*\]\(([^)]+\.png)\)", text)
    assert links
    for name in links:
        p = out / name
        assert p.is_file() and p.stat().st_size > 1000
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert p.stat().st_size <= 150_000, f"{name} is {p.stat().st_size} bytes"


def test_cli_exit_status_and_unknown_case(tmp_path, capsys):
    from towline.errors import InputError
    from towline.validation import cli

    import argparse

    ap = argparse.ArgumentParser()
    sub = ap.add_subparsers()
    cli.register(sub)
    args = ap.parse_args(["validate", "--case", "options-worth", "--out", str(tmp_path),
                          "--no-progress"])
    assert args.func(args) == 0
    assert (tmp_path / "REPORT.md").is_file()
    assert "options-worth" in capsys.readouterr().out
    bad = ap.parse_args(["validate", "--case", "no-such-case", "--out", str(tmp_path)])
    with pytest.raises(InputError, match="no-such-case"):
        bad.func(bad)


def test_a_failing_check_and_a_raising_case_are_failures(tmp_path):
    from towline.validation.registry import Case, CaseResult, check
    from towline.validation.runner import run_case

    def bad(ctx):
        """Tolerance: none (a test double)."""
        raise RuntimeError("boom")

    res = run_case(Case(name="x", title="x", func=bad, tags=("fast",), group=""), tmp_path)
    assert not res.passed and "boom" in res.error
    r = check("x", "q", 1.02, 1.0, 0.01)
    assert not r.passed and abs(r.error - 0.02) < 1e-12
    assert check("x", "q", float("nan"), 1.0, 0.01).passed is False
    assert CaseResult(rows=[r]).passed is False


@pytest.mark.parametrize("stepper", [None, "rk4", "implicit"])
def test_stepper_option_runs_the_time_domain_cases_with_it(tmp_path, capsys, monkeypatch,
                                                           stepper):
    # `towline validate --stepper X`: the cases' lumped time-domain runs use X (default: the
    # model's default, implicit); a run that names its own stepper keeps it
    import argparse

    from towline.lumped import simulate
    from towline.lumped.model import LumpedOptions
    from towline.validation import cli
    from towline.validation.common import stepper_options, time_stepper

    used = []
    real = simulate.Simulation.__init__

    def spy(self, system, legs, options, *a, **kw):
        used.append(options.stepper)
        real(self, system, legs, options, *a, **kw)

    monkeypatch.setattr(simulate.Simulation, "__init__", spy)
    ap = argparse.ArgumentParser()
    cli.register(ap.add_subparsers())
    argv = ["validate", "--case", "hanging-still", "--out", str(tmp_path), "--no-progress"]
    args = ap.parse_args(argv + (["--stepper", stepper] if stepper else []))
    assert args.func(args) == 0
    assert used and set(used) == {stepper or LumpedOptions().stepper}
    head = (tmp_path / "REPORT.md").read_text().splitlines()[2]
    assert (f"--stepper {stepper}" in head) == bool(stepper)
    capsys.readouterr()
    with time_stepper("rk4"):
        assert stepper_options({"n_segments": 4})["stepper"] == "rk4"
        assert stepper_options({"stepper": "implicit"})["stepper"] == "implicit"
    assert "stepper" not in stepper_options({"n_segments": 4})
