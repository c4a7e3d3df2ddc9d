"""`towline validate [--full] [--out DIR] [--case NAME ...] [--stepper rk4|implicit] [--list]`.

Runs the validation cases (the fast set by default, every case with --full), prints the table,
writes DIR/REPORT.md with PNG figures, and exits 1 if any check fails.  Heavy imports happen in
the handler only."""

from __future__ import annotations

import argparse


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "validate", help="run the validation cases and write a report with figures",
        description="Run the validation cases (lumped vs steady, analytic limits, the paper, "
                    "a published case, a peer) and write a Markdown report with figures. "
                    "Exit status 1 if a check fails.")
    p.add_argument("--full", action="store_true",
                   help="run every case, including the heavy convergence studies (minutes)")
    p.add_argument("--out", default="validation-report", metavar="DIR",
                   help="report directory (default ./validation-report/)")
    p.add_argument("--case", action="append", default=None, metavar="NAME",
                   help="run only this case (repeatable); see --list")
    p.add_argument("--list", action="store_true", help="list the cases and exit")
    p.add_argument("--stepper", choices=("rk4", "implicit"), default=None,
                   help="stepper of the cases' lumped time-domain runs (default: the model's "
                        "default, implicit); runs that check one stepper or compare both keep "
                        "theirs")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=handler)


def handler(args: argparse.Namespace) -> int:
    import sys
    import time
    from pathlib import Path

    from .common import time_stepper
    from .registry import load_all, select
    from .report import write_report
    from .runner import all_rows, run_cases, text_table

    if args.list:
        for c in load_all().values():
            print(f"{c.name:28s} {','.join(c.tags):5s}  {c.title}")
        return 0
    cases = select(args.full, args.case)
    out = Path(args.out)
    t0 = time.perf_counter()
    with time_stepper(args.stepper):
        results = run_cases(cases, out, full=args.full, progress=not args.no_progress)
    seconds = time.perf_counter() - t0
    rows = all_rows(results)
    print(text_table(rows))
    path = write_report(results, out, full=args.full, seconds=seconds, stepper=args.stepper)
    n_fail = sum(not r.passed for r in rows)
    print(f"\n{len(results)} cases, {len(rows)} checks, {n_fail} failing, {seconds:.0f} s of "
          f"wall time; report: {path}", file=sys.stderr)
    for c, res in results:
        if res.error:
            print(f"case {c.name} raised: {res.error.splitlines()[0]}", file=sys.stderr)
    return 1 if n_fail else 0
