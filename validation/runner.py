"""Run validation cases, print the table, write the report (used by validation.cli and tests)."""

from __future__ import annotations

import time
import traceback
from dataclasses import dataclass, field
from pathlib import Path

from .registry import Case, CaseResult, Row

#: figures are kept small for the committed report: dpi and max size in bytes (checked)
FIG_DPI = 80
FIG_MAX_BYTES = 150_000


@dataclass
class Context:
    """Handed to each case: where to put figures, and whether the full set is running."""

    out: Path
    case: str = ""
    full: bool = False
    figures: list[Path] = field(default_factory=list)

    def savefig(self, fig, name: str) -> Path:
        """Save a matplotlib figure as <out>/<case>-<name>.png (small PNG), close it, record it."""
        import matplotlib.pyplot as plt

        p = self.out / f"{self.case}-{name}.png"
        fig.savefig(p, dpi=FIG_DPI)
        plt.close(fig)
        shrink_png(p)
        self.figures.append(p)
        return p


def shrink_png(p: Path, limit: int = 100_000) -> None:
    """Re-encode a PNG above `limit` bytes as a 256-colour palette image (line plots lose
    nothing visible; the committed report stays small)."""
    if p.stat().st_size <= limit:
        return
    from PIL import Image

    with Image.open(p) as im:
        q = im.convert("RGB").quantize(colors=256, method=Image.Quantize.MEDIANCUT)
    q.save(p, optimize=True)


def run_case(c: Case, out: Path, full: bool = False) -> CaseResult:
    """Run one case; an exception becomes a failing result (error text), never a crash."""
    ctx = Context(out=out, case=c.name, full=full)
    t0 = time.perf_counter()
    try:
        res = c.func(ctx)
        if not isinstance(res, CaseResult):
            raise TypeError(f"case {c.name} returned {type(res).__name__}, not CaseResult")
    except Exception as e:  # a case that raises is a finding, reported as a failure
        res = CaseResult(error=f"{type(e).__name__}: {e}\n" + traceback.format_exc(limit=6))
    for p in ctx.figures:
        if p not in res.figures:
            res.figures.append(p)
    res.seconds = time.perf_counter() - t0
    return res


def run_cases(cases: list[Case], out: Path, full: bool = False, progress: bool = True
              ) -> list[tuple[Case, CaseResult]]:
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    results = []
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(cases), desc="validate", unit="case", leave=True)
    for c in cases:
        if bar is not None:
            bar.set_postfix_str(c.name)
        results.append((c, run_case(c, out, full)))
        if bar is not None:
            bar.update(1)
    if bar is not None:
        bar.close()
    return results


def fmt_num(x: float) -> str:
    if x != x:
        return "nan"
    if x == 0:
        return "0"
    a = abs(x)
    if 1e-3 <= a < 1e5:
        return f"{x:.6g}"
    return f"{x:.4e}"


def fmt_err(r: Row) -> tuple[str, str]:
    if r.kind == "rel":
        return f"{100 * r.error:.3g}%", f"{100 * r.tolerance:.3g}%"
    if r.kind in ("max",):
        return fmt_num(r.error), "<= " + fmt_num(r.tolerance)
    if r.kind == "min":
        return fmt_num(r.error), ">= " + fmt_num(r.tolerance)
    return fmt_num(r.error), fmt_num(r.tolerance)


def all_rows(results) -> list[Row]:
    rows = []
    for c, res in results:
        if res.error is not None:
            rows.append(Row(case=c.name, quantity="(case raised)", value=float("nan"),
                            reference=float("nan"), error=float("nan"), tolerance=0.0,
                            passed=False, kind="abs", note=res.error.splitlines()[0]))
        elif not res.rows:
            rows.append(Row(case=c.name, quantity="(no rows)", value=float("nan"),
                            reference=float("nan"), error=float("nan"), tolerance=0.0,
                            passed=False, kind="abs"))
        rows.extend(res.rows)
    return rows


def text_table(rows: list[Row]) -> str:
    head = ("case", "quantity", "value", "reference", "error", "tolerance", "pass")
    body = []
    for r in rows:
        e, t = fmt_err(r)
        q = r.quantity + (f" ({r.unit})" if r.unit else "")
        body.append((r.case, q, fmt_num(r.value), fmt_num(r.reference) if r.kind in ("rel", "abs")
                     else "-", e, t, "PASS" if r.passed else "FAIL"))
    w = [max(len(h), *(len(b[i]) for b in body)) if body else len(h) for i, h in enumerate(head)]
    lines = ["  ".join(h.ljust(w[i]) for i, h in enumerate(head)),
             "  ".join("-" * x for x in w)]
    lines += ["  ".join(b[i].ljust(w[i]) for i in range(len(head))) for b in body]
    return "\n".join(lines)


def md_table(rows: list[Row], with_case: bool = True) -> str:
    head = (["case"] if with_case else []) + ["quantity", "value", "reference", "error",
                                              "tolerance", "pass"]
    out = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        e, t = fmt_err(r)
        q = r.quantity + (f" ({r.unit})" if r.unit else "")
        ref = fmt_num(r.reference) if r.kind in ("rel", "abs") else "-"
        cells = ([r.case] if with_case else []) + [q, fmt_num(r.value), ref, e, t,
                                                   "PASS" if r.passed else "**FAIL**"]
        out.append("| " + " | ".join(c.replace("|", "/") for c in cells) + " |")
    return "\n".join(out)
