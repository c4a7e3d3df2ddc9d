"""The Markdown report: summary table, then one section per case (its docstring with the
tolerances and their justification, its rows, its extra tables and its figures)."""

from __future__ import annotations

import datetime as _dt
import platform
from pathlib import Path

from .runner import all_rows, md_table


def write_report(results, out: Path, *, full: bool, seconds: float,
                 stepper: str | None = None) -> Path:
    out = Path(out)
    rows = all_rows(results)
    n_fail = sum(not r.passed for r in rows)
    n_case_fail = sum(not res.passed for _c, res in results)
    try:
        from towline import __version__
    except Exception:  # pragma: no cover
        __version__ = "?"
    lines = [
        "# Towline validation report",
        "",
        f"`towline validate{' --full' if full else ''}"
        f"{f' --stepper {stepper}' if stepper else ''}` (towline {__version__}, Python "
        f"{platform.python_version()}), {_dt.date.today().isoformat()}: "
        f"{len(results)} cases, {len(rows)} checks, "
        f"**{n_case_fail} case(s) failing, {n_fail} check(s) failing**; "
        f"{seconds:.0f} s of wall time.",
        "",
        "Each row compares a computed value with a reference (an analytic result, the other "
        "model, the paper's stated trend, a published case or a peer code). `error` is relative "
        "(%) unless the tolerance is written as a bound (`<=`) or in the quantity's unit. "
        "Every tolerance is stated and justified in its case's section below. No tolerance was "
        "loosened to make a case pass: a failing row is a finding and its section says what it "
        "means.",
        "",
        "## Cases",
        "",
        "| case | title | tags | checks | result | seconds |",
        "|---|---|---|---|---|---|",
    ]
    for c, res in results:
        ok = "PASS" if res.passed else "**FAIL**"
        lines.append(f"| [{c.name}](#{c.name}) | {c.title} | {', '.join(c.tags)} | "
                     f"{len(res.rows)} | {ok} | {res.seconds:.1f} |")
    lines += ["", "## All checks", "", md_table(rows), ""]
    for c, res in results:
        lines += [f"<a id=\"{c.name}\"></a>", "", f"## {c.name}: {c.title}", "",
                  f"Tags: {', '.join(c.tags)}; {res.seconds:.1f} s.", "", c.doc, ""]
        if res.error is not None:
            lines += ["**The case raised an exception:**", "", "```", res.error.strip(), "```",
                      ""]
        if res.rows:
            lines += [md_table(res.rows, with_case=False), ""]
        for t in res.tables:
            lines += [t, ""]
        if res.text:
            lines += [res.text.strip(), ""]
        for p in res.figures:
            rel = Path(p).name
            lines += [f"![{rel}]({rel})", ""]
    path = out / "REPORT.md"
    path.write_text("\n".join(lines))
    return path
