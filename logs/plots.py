"""Figures of a run's time history (matplotlib, Agg): what `towline simulate --plot DIR` and
`towline plot LOG` write.

* history: body depth; layback and radius about the turn centre; top and body tension,
  against time.  Legs shaded and labelled, the steady solver's values for each leg dashed,
  the settling band around each settled value, the peaks of each leg marked.
* plan: the body's track under the vehicle's, seen from above (x east, north up: a port
  turn is counter-clockwise), leg starts marked.

Inputs are the export columns (lumped/series.py, SI), the legs' descriptions (RunMeta.legs)
and their reports (the ``towline.status`` metadata's ``legs``: settled values, steady
references, transient metrics; absent for an unfinished log, then nothing dashed).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from towline.units import OutputUnits

DPI = 160
LEG_COLOURS = ("#f2f2f2", "#dde8f3")


def _wrap(text: str, width: int) -> str:
    """Lines of at most ``width``, broken at '; ' first, then at spaces."""
    import textwrap

    lines = []
    for line in text.splitlines():
        parts = line.split("; ") if len(line) > width else [line]
        lines += [textwrap.fill(p, width) for p in parts]
    return "\n".join(lines)


def _leg_label(i: int, spec: Mapping[str, Any], ou: OutputUnits) -> str:
    kind = spec.get("kind", "?")
    s = f"leg {i + 1}: {kind}"
    if kind == "turn":
        r = spec.get("radius")
        if isinstance(r, (int, float)):
            s += f" {spec.get('direction', '')} R {ou.convert(r, 'length'):.4g} {ou.unit('length')}"
    if spec.get("angle") is not None:
        s += f", {math.degrees(spec['angle']):.3g} deg"
    return s


def _legs(cols, legs_meta):
    """(index, t0, t1) of each leg present in the samples."""
    t, leg = cols["t"], cols["leg"]
    out = []
    for i in np.unique(leg):
        sel = np.nonzero(leg == i)[0]
        out.append((int(i), float(t[sel[0]]), float(t[sel[-1]])))
    return out


def history_figure(cols: Mapping[str, np.ndarray], *, legs_meta: Sequence[Mapping] = (),
                   reports: Sequence[Mapping] | None = None, title: str = "",
                   units: OutputUnits | None = None):
    """The history figure (a matplotlib Figure)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ou = units or OutputUnits()
    fl, ff = ou.factor("length"), ou.factor("force")
    ul, uf = ou.unit("length"), ou.unit("force")
    t = np.asarray(cols["t"], float)
    reports = list(reports or [])
    dl = np.asarray(cols.get("deployed_length", np.full(len(t), np.nan)), float)
    winch = bool(np.any(np.isfinite(dl)) and np.nanmax(dl) > np.nanmin(dl))
    npan = 5 if winch else 4  # a panel of the winch's length history when it changes
    fig, axs = plt.subplots(npan, 1, figsize=(11, 11.5 + 2.2 * (npan - 4)), sharex=True,
                            constrained_layout=True,
                            gridspec_kw={"height_ratios": (1.2, 1.2, 1, 1, 0.9)[:npan]})
    panels = [
        (axs[0], [("body_depth", "body depth", "#1f4e9c")], f"body depth below vehicle ({ul})",
         True),
        (axs[1], [("layback", "layback", "#2a8c4a"), ("body_radius", "radius about turn centre",
                                                       "#c46a10")],
         f"layback, radius ({ul})", False),
        (axs[2], [("top_tension", "top tension (at the vehicle)", "#b0202a")],
         f"top tension ({uf})", False),
        (axs[3], [("body_tension", "body tension (body-end segment)", "#6a3d9a")],
         f"body tension ({uf})", False),
    ] + ([(axs[4], [("deployed_length", "deployed length (winch)", "#7a4fc0")],
           f"deployed length ({ul})", False)] if winch else [])
    spans = _legs(cols, legs_meta)
    for ax, series, ylabel, invert in panels:
        labelled: set[str] = set()
        for k, (i, t0, t1) in enumerate(spans):
            ax.axvspan(t0, t1, color=LEG_COLOURS[k % 2], zorder=0, lw=0)
        for name, label, colour in series:
            f = ff if name.endswith("tension") else fl
            y = np.asarray(cols[name], float) * f
            ax.plot(t, y, color=colour, lw=1.6, label=label, zorder=3)
            for i, t0, t1 in spans:
                sel = (cols["leg"] == i) & np.isfinite(y)
                if not np.any(sel):
                    continue
                rep = reports[i] if i < len(reports) else {}
                q = ((rep.get("metrics") or {}).get("quantities") or {}).get(name, {})
                sv = q.get("steady")
                if sv is not None:
                    lab = f"{label}, steady solver"
                    ax.hlines(sv * f, t0, t1, colors=colour, linestyles="--", lw=1.1,
                              zorder=2, label=None if lab in labelled else lab)
                    labelled.add(lab)
                if q.get("settled") is not None and q.get("band") is not None:
                    ts = q.get("settle_time")
                    xs = t0 + ts if ts is not None else t0
                    lab = f"settle band ({(rep.get('metrics') or {}).get('band', {}).get('text')})"
                    ax.fill_between([xs, t1], (q["settled"] - q["band"]) * f,
                                    (q["settled"] + q["band"]) * f, color=colour, alpha=0.22,
                                    lw=0, zorder=1, label=None if lab in labelled else lab)
                    labelled.add(lab)
                    if ts is not None:
                        ax.axvline(xs, color=colour, lw=0.8, ls=":", zorder=2)
                # the leg's peak: the maximum, or for layback and radius the extreme on the
                # far side of the leg's end value from its start (the overshoot side)
                ti, yi = t[sel], y[sel]
                up = name not in ("layback", "body_radius") or yi[-1] >= yi[0]
                j = int(np.argmax(yi)) if up else int(np.argmin(yi))
                if j in (0, len(yi) - 1):  # at the leg's start or end: not a peak
                    continue
                ax.plot(ti[j], yi[j], "o", mfc="white", mec=colour, mew=1.5, ms=6, zorder=4)
                right = ti[j] > t[0] + 0.85 * (t[-1] - t[0])
                ax.annotate(f"{yi[j]:.4g} at {ti[j]:.0f} s", (ti[j], yi[j]),
                            textcoords="offset points", ha="right" if right else "left",
                            xytext=(-5 if right else 5, -12 if invert else 5),
                            fontsize=8, color=colour)
        ax.set_ylabel(ylabel)
        ax.margins(y=0.12)
        ax.grid(True, alpha=0.35, lw=0.6)
        ax.legend(loc="best", fontsize=8, framealpha=0.85)
        if invert:
            ax.invert_yaxis()
    for k, (i, t0, t1) in enumerate(spans):
        spec = legs_meta[i] if i < len(legs_meta) else {}
        axs[0].text(0.5 * (t0 + t1), 1.01, _leg_label(i, spec, ou), transform=axs[0]
                    .get_xaxis_transform(), ha="center", va="bottom", fontsize=9)
    axs[-1].set_xlabel("time (s)")
    axs[0].set_xlim(t[0], t[-1])
    if title:
        fig.suptitle(_wrap(title, 130), fontsize=10)
    return fig


def _tracks(ax, cols, sel, f, spans, legs_meta, ou, *, label_legs=True):
    vx, vz = np.asarray(cols["vehicle_x"]) * f, -np.asarray(cols["vehicle_z"]) * f
    bx, bz = np.asarray(cols["body_x"]) * f, -np.asarray(cols["body_z"]) * f
    ax.plot(vx[sel], vz[sel], color="#222222", lw=1.5, label="vehicle")
    ax.plot(bx[sel], bz[sel], color="#1f4e9c", lw=1.2, label="body")
    idx = np.nonzero(sel)[0]
    for i, t0, _t1 in spans:
        j = int(np.searchsorted(cols["t"], t0))
        if not (idx[0] <= j <= idx[-1]):
            continue
        ax.plot([vx[j], bx[j]], [vz[j], bz[j]], color="#888888", lw=0.8, ls="--")
        ax.plot(vx[j], vz[j], "o", color="#222222", ms=5)
        ax.plot(bx[j], bz[j], "o", color="#1f4e9c", ms=4)
        if label_legs:
            ax.annotate(f"{i + 1}", (vx[j], vz[j]), textcoords="offset points",
                        xytext=(6, -14 if i % 2 else 6), fontsize=9, fontweight="bold")
    if label_legs:
        text = "\n".join(f"{_leg_label(i, legs_meta[i] if i < len(legs_meta) else {}, ou)}"
                         " starts at the numbered dot" for i, _a, _b in spans)
        ax.text(0.02, 0.02, text, transform=ax.transAxes, fontsize=8, va="bottom",
                bbox={"facecolor": "white", "alpha": 0.85, "edgecolor": "#cccccc"})
    k = idx[-1]
    ax.plot(vx[k], vz[k], "s", color="#222222", ms=5)
    ax.plot(bx[k], bz[k], "s", color="#1f4e9c", ms=5)
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.35, lw=0.6)


def plan_figure(cols: Mapping[str, np.ndarray], *, legs_meta: Sequence[Mapping] = (),
                title: str = "", units: OutputUnits | None = None):
    """Plan view of the body's and the vehicle's tracks (a matplotlib Figure): the whole run
    and, when it has turns, the turn legs on their own (the body spiralling in to its settled
    circle inside the vehicle's)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ou = units or OutputUnits()
    f, ul = ou.factor("length"), ou.unit("length")
    spans = _legs(cols, legs_meta)
    turn = np.isfinite(np.asarray(cols["body_radius"], float))
    n = 2 if np.any(turn) else 1
    fig, axs = plt.subplots(1, n, figsize=(7.5 * n, 7.5), constrained_layout=True,
                            squeeze=False)
    ax = axs[0, 0]
    _tracks(ax, cols, np.ones(len(cols["t"]), bool), f, spans, legs_meta, ou)
    ax.set_title("whole run (squares: the end)", fontsize=9)
    if n == 2:
        z = axs[0, 1]
        _tracks(z, cols, turn, f, spans, legs_meta, ou, label_legs=False)
        z.set_title("the turn legs only", fontsize=9)
    for a in axs[0]:
        a.set_xlabel(f"along the start course ({ul})")
        a.set_ylabel(f"to port of the start course ({ul})")
        a.legend(loc="upper right", fontsize=8)
    if title:
        fig.suptitle(_wrap(title, 120), fontsize=10)
    return fig


def write_figures(out_dir: str | Path, stem: str, cols, *, legs_meta=(), reports=None,
                  title: str = "", fmt: str = "png", units: OutputUnits | None = None
                  ) -> list[Path]:
    """Write ``<stem>-history.<fmt>`` and ``<stem>-plan.<fmt>`` into out_dir (PNG at DPI)."""
    import matplotlib.pyplot as plt

    d = Path(out_dir)
    d.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, fig in (("history", history_figure(cols, legs_meta=legs_meta, reports=reports,
                                                 title=title, units=units)),
                      ("plan", plan_figure(cols, legs_meta=legs_meta, title=title,
                                           units=units))):
        p = d / f"{stem}-{name}.{fmt}"
        fig.savefig(p, dpi=DPI)
        plt.close(fig)
        paths.append(p)
    return paths
