"""Figures of a study table (matplotlib, Agg): what fits the study's shape.

- one varied parameter (or several zipped): each output against it, one panel per output;
- two parameters in a full-factorial grid: a map (pcolormesh with contours) per output;
- anything else (three or more, random draws): each output against each input, as scatter.

Failed cases are left out (NaN in the maps: blank cells).  Files: ``<out stem>_<output>.png``
beside the table (maps) or ``<out stem>_lines.png`` / ``<out stem>_scatter.png``.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from . import cases as C
from .spec import Study


def _outputs(study: Study, table) -> list[str]:
    """Float output columns with at least one finite value (of a transient's metrics, the
    first leg's, as the table had them before every leg's were added: one panel a column)."""
    out = []
    for name, (typ, _) in C.output_columns(study.compute, 1).items():
        if typ not in ("float", "int"):
            continue
        col = np.asarray(table.column(name).to_pylist(), dtype=float)
        if np.isfinite(col).any():
            out.append(name)
    return out


def _label(table, name: str) -> str:
    meta = table.schema.field(name).metadata or {}
    desc = meta.get(b"unit", b"").decode()
    if desc.startswith("input, "):
        unit = desc[len("input, "):].split(" (")[0].strip()
    else:
        unit = desc.split(",")[0].strip()
    return f"{name} ({unit})" if unit and unit != "-" else name


def _grid(n: int) -> tuple[int, int]:
    cols = min(3, n)
    return math.ceil(n / cols), cols


def make_figures(study: Study, table, out: str | Path) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(out)
    stem = out.with_suffix("")
    ok = np.asarray(table.column("success").to_pylist(), dtype=bool)
    outputs = _outputs(study, table)
    numeric = [p for p in study.parameters if p.numeric]
    if not outputs or not numeric:
        return []
    files: list[Path] = []
    col = {n: np.asarray(table.column(n).to_pylist(), dtype=float) for n in outputs}
    shape = study.grid_shape
    if shape is not None and len(study.parameters) == 2 and len(numeric) == 2 \
            and all(s > 1 for s in shape):
        px, py = study.parameters  # the first varies slowest: rows of the grid
        x = np.asarray(px.values)
        y = np.asarray(py.values)
        ix, iy = np.argsort(x, kind="stable"), np.argsort(y, kind="stable")
        x, y = x[ix], y[iy]
        for name in outputs:
            z = np.where(ok, col[name], np.nan).reshape(shape)  # z[i, j] at (x_i, y_j)
            z = z[ix][:, iy]
            fig, ax = plt.subplots(figsize=(6, 4.5), layout="constrained")
            m = ax.pcolormesh(x, y, z.T, shading="nearest")
            fig.colorbar(m, ax=ax, label=_label(table, name))
            if np.isfinite(z).sum() >= 4 and np.nanmax(z) > np.nanmin(z):
                cs = ax.contour(x, y, z.T, colors="k", linewidths=0.6)
                ax.clabel(cs, fontsize=7)
            ax.set_xlabel(_label(table, px.key))
            ax.set_ylabel(_label(table, py.key))
            ax.set_title(f"{study.name}: {name}")
            f = stem.with_name(f"{stem.name}_{name}.png")
            fig.savefig(f, dpi=110)
            plt.close(fig)
            files.append(f)
        return files
    one_d = len(study.parameters) == 1 or (study.combine == "zip" and
                                           all(p.how != "random" for p in study.parameters))
    rows, cols = _grid(len(outputs))
    if one_d:
        p = numeric[0]
        x = np.asarray(table.column(p.key).to_pylist(), dtype=float)
        order = np.argsort(x, kind="stable")
        fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.3 * rows),
                                 layout="constrained", squeeze=False)
        for ax, name in zip(axes.flat, outputs):
            y = np.where(ok, col[name], np.nan)
            ax.plot(x[order], y[order], "o-", ms=3)
            if (~ok).any():
                ax.plot(x[~ok], np.zeros((~ok).sum()) + np.nanmin(y) if np.isfinite(y).any()
                        else np.zeros((~ok).sum()), "rx", label="failed")
                ax.legend(fontsize=7)
            ax.set_xlabel(_label(table, p.key))
            ax.set_ylabel(_label(table, name))
            ax.grid(alpha=0.3)
        for ax in list(axes.flat)[len(outputs):]:
            ax.set_visible(False)
        fig.suptitle(study.name)
        f = stem.with_name(f"{stem.name}_lines.png")
        fig.savefig(f, dpi=110)
        plt.close(fig)
        return [f]
    ins = numeric[:4]
    fig, axes = plt.subplots(len(outputs), len(ins), figsize=(3.2 * len(ins),
                             2.6 * len(outputs)), layout="constrained", squeeze=False)
    for i, name in enumerate(outputs):
        for j, p in enumerate(ins):
            ax = axes[i, j]
            x = np.asarray(table.column(p.key).to_pylist(), dtype=float)
            ax.plot(x[ok], col[name][ok], ".", ms=3)
            if i == len(outputs) - 1:
                ax.set_xlabel(_label(table, p.key), fontsize=8)
            if j == 0:
                ax.set_ylabel(name, fontsize=8)
            ax.tick_params(labelsize=7)
    fig.suptitle(study.name)
    f = stem.with_name(f"{stem.name}_scatter.png")
    fig.savefig(f, dpi=100)
    plt.close(fig)
    return [f]


def summary(table) -> dict[str, Any]:
    ok = table.column("success").to_pylist()
    return {"cases": len(ok), "succeeded": sum(ok), "failed": len(ok) - sum(ok)}
