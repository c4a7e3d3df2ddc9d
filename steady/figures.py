"""PNG figures in the manner of the paper's Figs. 5-8 (matplotlib, Agg backend).

side view: the cable in the (R, depth) plane, one curve per sweep value (radius from the axis
of rotation against depth below the vehicle; the body end marked); plan view: the cable seen
from above in the frame turning with the vehicle (vehicle on the +X axis, turn centre at the
origin); summary: body radius R0 and depth against the swept parameter, one line per branch.
Straight tows are drawn in the vehicle frame (x along the track, depth; plan: x, z).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _label(sweep, v: float) -> str:
    from towline.units import KNOT, FT

    if sweep.field == "speed":
        return f"{v / KNOT:.3g} kn"
    if sweep.field in ("turn_radius", "length"):
        return f"{v:.4g} m ({v / FT:.4g} ft)"
    return f"{v:.4g}"


def write_sweep_figures(sweep, out_dir: str | Path) -> list[Path]:
    """side.png, plan.png and summary.png for a SweepResult into out_dir; returns the paths."""
    plt = _plt()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    cmap = plt.get_cmap("viridis")
    n = max(len(sweep.values) - 1, 1)
    # at most ~12 curves in the shape plots
    stride = max(1, math.ceil(len(sweep.values) / 12))
    fig_s, ax_s = plt.subplots(figsize=(7, 6))
    fig_p, ax_p = plt.subplots(figsize=(7, 7))
    straight = False
    for i, (v, r) in enumerate(zip(sweep.values, sweep.results)):
        if r is None or i % stride:
            continue
        c = cmap(i / n)
        for k, s in enumerate(r.solutions):
            pr = s.profile_grid
            depth = pr.Y[-1] - pr.Y
            ls = "-" if k == 0 else "--"
            lab = _label(sweep, v) if k == 0 else None
            if r.mode == "straight":
                straight = True
                ax_s.plot(pr.x, depth, ls, color=c, label=lab)
                ax_s.plot(pr.x[0], depth[0], "o", color=c)
                ax_p.plot(pr.x, pr.z, ls, color=c, label=lab)
            else:
                ax_s.plot(pr.R, depth, ls, color=c, label=lab)
                ax_s.plot(pr.R[0], depth[0], "o", color=c)
                th = pr.theta - pr.theta[-1]
                ax_p.plot(pr.R * np.cos(th), pr.R * np.sin(th), ls, color=c, label=lab)
                ax_p.plot(pr.R[0] * np.cos(th[0]), pr.R[0] * np.sin(th[0]), "o", color=c)
                if k == 0:
                    t = np.linspace(0, 2 * np.pi, 200)
                    rl = pr.R[-1]
                    ax_p.plot(rl * np.cos(t), rl * np.sin(t), ":", color=c, lw=0.6)
    ax_s.invert_yaxis()
    ax_s.set_xlabel("along track x (m)" if straight else "radius R from the turn axis (m)")
    ax_s.set_ylabel("depth below the vehicle (m)")
    ax_s.set_title(f"side view: sweep of {sweep.param}")
    ax_s.grid(True, alpha=0.3)
    ax_s.legend(fontsize=7)
    ax_p.set_aspect("equal", adjustable="datalim")
    ax_p.set_xlabel("x forward (m)" if straight else "X towards the vehicle (m)")
    ax_p.set_ylabel("z starboard (m)" if straight else "lateral, rotating frame (m)")
    ax_p.set_title(f"plan view: sweep of {sweep.param} (dots: body)")
    ax_p.grid(True, alpha=0.3)
    ax_p.legend(fontsize=7)
    for fig, name in ((fig_s, "side.png"), (fig_p, "plan.png")):
        p = out / name
        fig.tight_layout()
        fig.savefig(p, dpi=110)
        plt.close(fig)
        paths.append(p)
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(7, 7), sharex=True)
    for b in sweep.branches:
        xs = [sweep.values[i] for i, j in b.points]
        r0 = [sweep.results[i].solutions[j].R0 for i, j in b.points]
        dp = [sweep.results[i].solutions[j].depth for i, j in b.points]
        a1.plot(xs, r0, "o-", ms=3, label=f"branch {b.id}")
        a2.plot(xs, dp, "o-", ms=3)
    a1.set_ylabel("body radius R0 (m)")
    a2.set_ylabel("body depth (m)")
    a2.set_xlabel(f"{sweep.section}.{sweep.field} (SI)")
    a1.grid(True, alpha=0.3)
    a2.grid(True, alpha=0.3)
    if sweep.branches:
        a1.legend(fontsize=7)
    fig.tight_layout()
    p = out / "summary.png"
    fig.savefig(p, dpi=110)
    plt.close(fig)
    paths.append(p)
    return paths
