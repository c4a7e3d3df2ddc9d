"""`towline simulate`: the lumped-mass time-domain run.

With no arguments: the paper's Fig. 5 case (6 kn, 1000 ft radius, port) entering the turn from
a steady straight tow, run until converged, then exiting the turn until settled again.
Nothing heavy is imported at module level.

Exit codes (docs/exit-codes.md): 0 converged (or the path's last leg ended), 1 blow-up, max
time reached before convergence or a slack top segment, 2 bad input (nothing computed), 74 an
output that could not be written (the summary is still printed), 130 Ctrl-C, 143 SIGTERM (both
leave the checkpoint, the summary and finished logs).
"""

from __future__ import annotations

import json
import math
import os
import sys
from pathlib import Path
from typing import Any

from towline.errors import EXIT_IO, EXIT_NOT_SETTLED, EXIT_SIGINT, EXIT_SIGTERM, InputError
from towline.lumped.grading import DRAG_POINTS, SHARES as GRADING_SHARES
from towline.lumped.steppers import KEYS as STEPPER_KEYS
from towline.outputs import check_output_file, claim_free, release_claim, write_text


def register(subparsers) -> None:
    from towline.scenario import add_scenario_arguments

    p = subparsers.add_parser(
        "simulate", help="lumped-mass time-domain run: turn entry, steady turn, turn exit",
        description="Integrate the lumped-mass cable and body in time (numba) along the "
                    "vehicle's path until the motion settles. With no arguments: the paper's "
                    "Fig. 5 case entering a 1000 ft port turn at 6 kn from a steady straight "
                    "tow, until converged, then out of the turn until settled again; the summary "
                    "compares each settled state with the steady solver (elastic, Morison added "
                    "mass, same EA).")
    add_scenario_arguments(p)
    g = p.add_argument_group("lumped model and solver (also in the scenario's [lumped] table)")
    g.add_argument("-n", "--segments", metavar="N", help="number of segments (default 40)")
    g.add_argument("--grading", choices=("uniform",) + tuple(GRADING_SHARES),
                   help="segment lengths: uniform (default), bend (half the nodes where the "
                        "steady straight tow bends sharply, near a heavy body) or mild (a "
                        "tenth of them: the straight tow's bend resolved, the turn's error as "
                        "uniform's)")
    g.add_argument("--drag-point", dest="drag_point", choices=DRAG_POINTS,
                   help="where a segment's drag is evaluated: chord (the mean of its two "
                        "nodes' velocities; default) or arc (its arc midpoint, a cubic through "
                        "four nodes: the turn's lumping error 5-6x smaller at the same N; "
                        "docs/sections.md)")
    g.add_argument("--stepper", choices=STEPPER_KEYS,
                   help="time stepper: implicit (TR-BDF2 with error control: the steps follow "
                        "the motion; default) or rk4 (the explicit reference: a fixed step at "
                        "the axial stability limit, far slower; how much depends on the case: "
                        "docs/internals.md)")
    g.add_argument("--step-tol", dest="step_tol", metavar="X",
                   help="implicit stepper: local error per step, fraction of the cable length "
                        "(default 1e-5)")
    g.add_argument("--dt", help="time step, e.g. 5ms (default: automatic from the highest "
                                "axial mode); with --stepper implicit: the largest step")
    g.add_argument("--output-interval", dest="output_interval", metavar="DT",
                   help="time between samples (default 1 s)")
    g.add_argument("--tol", help="convergence tolerance, fraction of the cable length "
                                 "(default 1e-4)")
    g.add_argument("--max-time", dest="max_time", metavar="T",
                   help="stop after this much simulated time (default 20000 s)")
    g.add_argument("--initial", choices=("steady", "hanging"),
                   help="initial state: the steady solver's solution for the motion before the "
                        "first leg (default), or hanging still below the vehicle")
    g.add_argument("--start", choices=("straight", "turn"),
                   help="the vehicle's motion before the first leg (path.start; default "
                        "straight)")
    g.add_argument("--root", metavar="K",
                   help="with --start turn: start on the K-th steady solution of the turn "
                        "(1 = smallest body radius; path.root; default 1)")
    g.add_argument("--transition", metavar="T",
                   help="turn entry/exit curvature ramp time of the default legs (path.transition;"
                        " default 30 s; 0 = instant rudder)")
    w = p.add_argument_group("winch (on the default path: the turn leg, or the straight tow's "
                             "one leg; docs/operations.md)")
    w.add_argument("--payout-rate", dest="payout_rate", metavar="V",
                   help="pay out (> 0) or haul in (< 0) at this rate from the leg's start for "
                        "--payout-time, e.g. 0.5 or -1kn (then the leg goes on until it "
                        "settles)")
    w.add_argument("--payout-time", dest="payout_time", metavar="T",
                   help="how long --payout-rate runs (s)")
    w.add_argument("--payout-length", dest="payout_length", metavar="L",
                   help="target deployed length (m) the winch reaches from the leg's start at "
                        "--winch-speed (a trapezoidal speed profile)")
    w.add_argument("--winch-speed", dest="winch_speed", metavar="V",
                   help="winch speed to reach --payout-length at (m/s)")
    w.add_argument("--winch-accel", dest="winch_accel", metavar="A",
                   help="winch acceleration of --payout-length (default 0.1 m/s^2)")
    g.add_argument("--settle-band", dest="settle_band", metavar="BAND",
                   help="band of the transient settling times: a length (5m: every length "
                        "quantity within 5 m of its settled value) or a percentage of the "
                        "change over the leg (default 2%%; lumped.settle_band)")
    g.add_argument("--checkpoint", metavar="FILE.npz",
                   help="write the final state here (exact restart with --restart)")
    g.add_argument("--restart", metavar="FILE.npz",
                   help="continue a run from a checkpoint (its scenario and step are used)")
    o = p.add_argument_group("output")
    o.add_argument("--out", metavar="DIR|PREFIX",
                   help="where the run's logs go: a directory (default runs/, files named "
                        "<case>-<UTC time>.mcap/.rrd) or a file prefix")
    o.add_argument("--no-logs", dest="no_logs", action="store_true", help="write no logs")
    o.add_argument("--display-interval", dest="display_interval", metavar="T",
                   help="draw the cable (MCAP point cloud, .rrd cable) at most once per T of "
                        "simulated time, and at the last sample (default 0.1s; 0 = every "
                        "sample); the exact state, the transforms and the plots keep every "
                        "sample")
    o.add_argument("--rrd-cable-interval", dest="rrd_cable_interval", metavar="T",
                   help="the .rrd cable's own interval (the older, narrower form of "
                        "--display-interval, which it overrides for the .rrd only)")
    o.add_argument("--live", action="store_true",
                   help="open the Rerun viewer and stream the run to it as it computes (same "
                        "view as the .rrd; needs a display); the files are still written")
    o.add_argument("--connect", metavar="URL",
                   help="stream the run live to a Rerun viewer already running at URL, e.g. "
                        "rerun+http://127.0.0.1:9876/proxy (implies --live)")
    o.add_argument("--json", nargs="?", const="-", metavar="FILE",
                   help="write the summary as JSON (SI) to FILE, or to stdout if no FILE")
    o.add_argument("--no-progress", dest="no_progress", action="store_true",
                   help="no progress bar")
    o.add_argument("--yes", action="store_true",
                   help="start a run even when its estimated wall time is above "
                        f"{LONG_RUN_HOURS:g} h (otherwise refused with the estimate)")
    o.add_argument("--units", choices=("si", "marine"), default="si",
                   help="units of the printed summary: si (m, N, deg) or marine (kn; ft and "
                        "lbf if the case was given in US units, else m and kN); --json stays SI")
    o.add_argument("--csv", metavar="FILE", help="write the time history as CSV (units in "
                                                 "the header; see towline export)")
    o.add_argument("--parquet", metavar="FILE", help="write the time history as Parquet "
                                                     "(units in the field metadata)")
    o.add_argument("--plot", metavar="DIR", help="write the history figure and the plan view "
                                                 "into DIR (see towline plot)")
    o.add_argument("--format", dest="plot_format", choices=("png", "svg", "pdf"),
                   default="png", help="figure format of --plot (default png, 150 dpi)")
    p.set_defaults(func=cmd_simulate)


DEFAULT_OUT = "runs"
LOG_SUFFIXES = (".mcap", ".rrd")
LONG_RUN_HOURS = 2.0  # a run estimated to take longer asks for --yes
# wall seconds per node and step, a low estimate (benchmarks/bench_*.py measure the real ones):
# a run refused for its estimate would take at least that long
COST_PER_NODE_STEP = {"rk4": 0.1e-6, "implicit": 1.0e-6}
# flags a restart cannot honour: the checkpoint fixes the physics, the discretization, the
# stepper and the path (allowed with --restart: --max-time, --tol, --step-tol and the outputs)
RESTART_FIXED = (("segments", "--segments"), ("stepper", "--stepper"), ("dt", "--dt"),
                 ("output_interval", "--output-interval"), ("initial", "--initial"),
                 ("start", "--start"), ("transition", "--transition"),
                 ("preset", "--preset"), ("scenario", "--scenario"), ("speed", "--speed"),
                 ("radius", "--radius"), ("turn", "--turn"), ("length", "--length"),
                 ("ks", "--ks"), ("lay", "--lay"), ("set", "--set"), ("root", "--root"),
                 ("payout_rate", "--payout-rate"), ("payout_time", "--payout-time"),
                 ("payout_length", "--payout-length"), ("winch_speed", "--winch-speed"),
                 ("winch_accel", "--winch-accel"))
WINCH_FLAGS = (("payout_rate", "--payout-rate", "speed"), ("payout_time", "--payout-time", "time"),
               ("payout_length", "--payout-length", "length"),
               ("winch_speed", "--winch-speed", "speed"),
               ("winch_accel", "--winch-accel", "acceleration"))



def _log_prefix(args) -> str:
    """Where this run's logs go, checked writable before anything is computed: a directory
    (default runs/; files <case>-<UTC time>.mcap/.rrd) or a file prefix."""
    import time
    from pathlib import Path

    from towline.logs.cli import check_writable

    if args.restart:
        case = Path(args.restart).stem
    elif args.scenario:
        case = Path(args.scenario).stem
    else:
        case = args.preset or "fig5"
    name = f"{case}-{time.strftime('%Y%m%dT%H%M%SZ', time.gmtime())}"
    out = args.out if args.out is not None else DEFAULT_OUT + "/"
    return str(check_writable(out, name=name))


def _check_flags(args) -> None:
    """Refuse flags that would be ignored or overridden (issue 14 item 6), in one line."""
    if args.restart:
        given = [flag for attr, flag in RESTART_FIXED if getattr(args, attr, None)]
        if given:
            raise InputError(given[0], _flag_value(args, given[0]),
                             "nothing with --restart: the checkpoint fixes the scenario, "
                             "segments, stepper, dt, output interval and path (allowed: "
                             "--max-time, --tol, --step-tol, --checkpoint and the outputs)")
    if args.no_logs and args.out is not None:
        raise InputError("--out", args.out, "no --out with --no-logs (no logs are written)")
    if args.json not in (None, "-"):
        check_output_file(args.json, "--json")
    if args.checkpoint is not None:
        check_output_file(args.checkpoint, "--checkpoint")
        if args.json not in (None, "-") and Path(args.json).resolve() == \
                Path(args.checkpoint).resolve():
            raise InputError("--json", args.json, "a file other than the --checkpoint file")


def _flag_value(args, flag: str):
    v = getattr(args, flag.lstrip("-").replace("-", "_"), None)
    return v[0] if isinstance(v, list) and v else v


def _check_run_length(sim, yes: bool) -> None:
    """Refuse a run whose wall time up to max_time is estimated above LONG_RUN_HOURS (steps x
    nodes x a low cost per node-step) unless --yes; the RK4 step is known, the implicit
    stepper's largest step is --dt (without it the estimate is skipped)."""
    o = sim.options
    span = min(o.max_time, sim.path.t_end) - (sim.t_origin + sim.step * sim.dt)
    if o.stepper == "rk4":
        step = sim.dt
    elif o.dt is not None:
        step = float(o.dt)
    else:
        return
    steps = max(0.0, span / step)
    est = steps * sim.n * COST_PER_NODE_STEP[o.stepper]
    if est > LONG_RUN_HOURS * 3600.0 and not yes:
        raise InputError("run length", f"{steps:.3g} steps of {step:.3g} s",
                         f"a run of at most about {LONG_RUN_HOURS:g} h: up to max-time "
                         f"{o.max_time:g} s it would take at least ~{est / 3600.0:.3g} h on "
                         f"{sim.n - 1} segments; give --yes to run it anyway, or a larger "
                         "--dt, a smaller --max-time or fewer --segments")


def _make_sinks(args, meta) -> list:
    """The sample sinks of this run: an MCAP file and a Rerun recording (logs/)."""
    from towline.logs.cli import open_sinks

    return open_sinks(args._log_prefix, display_interval_s=args._display_interval,
                      rrd_cable_interval_s=args._rrd_cable_interval)


def _interval(args, name: str, default: float | None) -> float | None:
    """--<name> (a time >= 0; 0 = every sample) in s, checked before anything is computed."""
    from towline.units import parse

    v = getattr(args, name, None)
    if v is None:
        return default
    flag = "--" + name.replace("_", "-")
    t = parse(v, "time", flag)
    if not math.isfinite(t) or t < 0:
        raise InputError(flag, v, "a time >= 0, e.g. 0.1s (0 = every sample)")
    return t


def _root(v, field: str) -> int | None:
    """--root / path.root as a whole number >= 1 (None: not given)."""
    if v is None:
        return None
    try:
        k = int(v)
        if isinstance(v, bool) or (isinstance(v, float) and v != k):
            raise ValueError
    except (TypeError, ValueError):
        raise InputError(field, v, "a whole number >= 1 (1 = the smallest body radius)") \
            from None
    if k < 1:
        raise InputError(field, v, "a whole number >= 1 (1 = the smallest body radius)")
    return k


def _live_target(args):
    """Where the live view goes, checked before anything is computed: ('connect', URL) when a
    viewer answers at --connect, ('spawn', None) for --live with a display, or None."""
    if getattr(args, "connect", None):
        from towline.logs.live_sink import grpc_url, parse_url, quiet_rerun_logs, reachable

        host, port = parse_url(args.connect)
        if not reachable(host, port):
            raise InputError("--connect", args.connect,
                             f"the address of a running Rerun viewer (nothing answers at "
                             f"{host}:{port}; start one with `rerun`)")
        quiet_rerun_logs()
        return "connect", grpc_url(host, port)
    if getattr(args, "live", False):
        from towline.logs.cli import has_display
        from towline.logs.live_sink import quiet_rerun_logs

        if not has_display():
            raise InputError("--live", "no display", "a display (DISPLAY or WAYLAND_DISPLAY) "
                             "for the viewer; or --connect URL to a viewer running elsewhere "
                             "(`towline replay` opens the files later)")
        quiet_rerun_logs()
        return "spawn", None
    return None


def _live_sinks(args) -> list:
    """The live view's sink (logs/live_sink.py), started last: the viewer this run opens, or
    the one --connect names."""
    if args._live is None:
        return []
    from towline.logs.live_sink import LiveSink, spawn_viewer

    how, url = args._live
    proc = None
    if how == "spawn":
        proc, url = spawn_viewer()
    print(f"live view: streaming to {url}", file=sys.stderr)
    return [LiveSink(url, viewer=proc)]


def _opt_overrides(args) -> dict[str, Any]:
    from towline.units import parse

    over: dict[str, Any] = {}
    if args.segments is not None:
        try:
            over["n_segments"] = int(args.segments)
        except ValueError:
            raise InputError("--segments", args.segments, "a whole number >= 1") from None
    for flag, key, kind in (("dt", "dt", "time"), ("output_interval", "output_interval", "time"),
                            ("max_time", "max_time", "time"), ("tol", "tol", "dimensionless"),
                            ("step_tol", "step_tol", "dimensionless")):
        v = getattr(args, flag)
        if v is not None:
            over[key] = parse(v, kind, "--" + flag.replace("_", "-"))
    if args.initial is not None:
        over["initial"] = args.initial
    if getattr(args, "settle_band", None) is not None:
        from towline.lumped.metrics import parse_band

        parse_band(args.settle_band, "--settle-band")
        over["settle_band"] = args.settle_band
    if args.stepper is not None:
        over["stepper"] = args.stepper
    if args.grading is not None:
        over["grading"] = args.grading
    if getattr(args, "drag_point", None) is not None:
        over["drag_point"] = args.drag_point
    return over


class _Progress:
    """tqdm bar over simulated time; the total is re-estimated from the convergence measure's
    exponential decay on the current leg."""

    def __init__(self, enabled: bool):
        self.enabled = enabled
        self.bar = None
        self.hist: list[tuple[float, float]] = []
        self.leg = -1

    def __call__(self, p: dict[str, Any]) -> None:
        if not self.enabled:
            return
        if self.bar is None:
            # made at the first report, after the first block: a first run's compile message
            # (towline.jit) comes first and ends, rather than a bar frozen at 0 meanwhile
            from tqdm import tqdm

            from towline import jit

            jit.end_report()
            self.bar = tqdm(total=1.0, unit="s", unit_scale=False, dynamic_ncols=True,
                            desc="simulated", bar_format="{desc}: {n:.0f}/{total:.0f} s "
                            "|{bar}| [{elapsed}<{remaining}] {postfix}", file=sys.stderr)
        t, m, tol = p["t"], p["measure"], p["tol"]
        if p["leg"] != self.leg:
            self.leg, self.hist = p["leg"], []
        if math.isfinite(m) and m > 0:
            self.hist.append((t, math.log(m)))
        self.hist = self.hist[-20:]
        left_leg = p["window"]
        if len(self.hist) >= 3:
            (t0, l0), (t1, l1) = self.hist[0], self.hist[-1]
            if t1 > t0 and l1 < l0:
                rate = (l0 - l1) / (t1 - t0)
                left_leg = max(0.0, (l1 - math.log(tol)) / rate)
        elapsed_leg = t - (p["leg_start"] if math.isfinite(p["leg_start"]) else 0.0)
        legs_after = p["n_legs"] - 1 - p["leg"]
        total = t + left_leg + legs_after * (elapsed_leg + left_leg)
        total = max(min(total, p["max_time"]), t)  # an adaptive stepper may end past max_time
        self.bar.total = total
        self.bar.n = t
        self.bar.set_postfix_str(f"leg {p['leg'] + 1}/{p['n_legs']} conv {m:.2e} (tol {tol:.0e})",
                                 refresh=False)
        self.bar.refresh()

    def close(self):
        if self.bar is not None:
            self.bar.close()


def _fmt(x: float, unit: str = "", nd: int = 4) -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "-"
    return f"{x:.{nd}g}{(' ' + unit) if unit else ''}"


_QLABEL = {"body_depth": "body depth", "layback": "layback", "lateral": "lateral (stbd)",
           "body_radius": "body radius", "top_tension": "top tension",
           "body_tension": "body tension", "lag_angle": "lag angle",
           "cable_angle": "cable angle", "deployed_length": "deployed length"}


def _print_metrics(m, ou, out, interval: float) -> None:
    """The transient table of one leg (lumped/metrics.py LegMetrics) in the output units."""
    from towline.lumped.metrics import KINDS

    if m.settled:
        band = (m.band.describe() if m.band.relative else
                _fmt(ou.convert(m.band.value, "length"), ou.unit("length")))
        print(f"  transient (times from the leg start; settling band {band}):", file=out)
        tail = f"{'overshoot':>20s} {'settle':>8s}"
    else:
        print("  transient (times from the leg start): did not settle (fixed duration or "
              "stopped); end-steady: how far from its own steady state it ended", file=out)
        tail = f"{'steady':>10s} {'end-steady':>11s}"
    print(f"  {'':20s} {'start':>10s} {'end':>10s} {'min':>10s} {'at':>6s} {'max':>10s} "
          f"{'at':>6s} " + tail, file=out)
    for name, q in m.quantities.items():
        kind = KINDS[name]
        scale = max(abs(v) for v in (q.start, q.end, q.min, q.max))
        f = ou.factor(kind)

        def v(x, nd=6):  # in the output unit; below 1e-9 of the quantity's scale: 0
            return _fmt(0.0 if abs(x) < 1e-9 * scale else x * f, nd=nd)
        label = f"{_QLABEL[name]} ({ou.unit(kind)})"
        row = (f"  {label:20s} {v(q.start):>10s} {v(q.end):>10s} {v(q.min):>10s} "
               f"{_fmt(q.t_min - m.t_start, nd=4):>6s} {v(q.max):>10s} "
               f"{_fmt(q.t_max - m.t_start, nd=4):>6s} ")
        if m.settled:
            ov = ("-" if not math.isfinite(q.overshoot) else
                  f"{v(q.overshoot, 3)} ({_fmt(q.overshoot_percent, nd=2)} %)"
                  if math.isfinite(q.overshoot_percent) else f"{v(q.overshoot, 3)} (no change)")
            row += f"{ov:>20s} {_fmt(q.settle_time, 's', nd=4):>8s}"
        else:
            row += f"{v(q.steady):>10s} {v(q.end_minus_steady, 4):>11s}"
        print(row, file=out)
    if m.body_slack:
        print(f"  body-end segment SLACK from t = {_fmt(m.t_slack - m.t_start, 's')} after the "
              f"leg start ({_fmt(m.slack_time, 's')} in all): body tension peaks are snatch "
              "loads", file=out)
    if m.t_from > m.t_start + interval * (1 + 1e-9):
        print(f"  (metrics over the samples from t = {_fmt(m.t_from, 's')}, after a restart)",
              file=out)


def _print_summary(res, sim, out=None, units=None, title=None) -> None:
    from towline.scenario import describe_system
    from towline.units import OutputUnits

    out = out or sys.stdout
    ou = units or OutputUnits()
    d = sim.disc
    if res.stepper_stats is not None:
        st = res.stepper_stats
        how = (f"implicit (TR-BDF2, step tol {sim.step_tol:.0e} of the length), "
               f"{st['steps']} steps ({st['rejected']} rejected, {st['newton_failures']} "
               f"Newton retries)")
    else:
        how = f"RK4 dt = {sim.dt:.4g} s, {res.steps} steps"
    title = title or sim.scenario_name or sim.system.name or "scenario"
    print(f"towline simulate: {title}\n  {describe_system(sim.system, ou)}", file=out)
    print(f"  {d.n_segments} segments, "
          f"EA = {d.EA:.4g} N{' (default E = 1e11 Pa x A)' if d.EA_default else ''}, "
          f"{how} in {res.wall_seconds:.1f} s wall (jit {res.compile_seconds:.1f} s)",
          file=out)
    print(f"status: {res.status.reason}" + (f" - {res.status.message}" if res.status.message
                                            else ""), file=out)
    names = (("body_radius", "body radius", "length"), ("body_depth", "body depth", "length"),
             ("top_tension", "top tension", "force"), ("body_tension", "body tension", "force"),
             ("lag_angle", "lag angle", "angle"))
    for lg, spec in zip(res.legs, sim.path.legs):
        what = spec.kind
        if spec.kind == "turn":
            what += (f" {spec.direction} R = "
                     f"{_fmt(ou.convert(spec.radius, 'length'), ou.unit('length'), 5)}")
        if spec.angle is not None:
            what += f", {math.degrees(spec.angle):.4g} deg"
        elif not math.isinf(spec.duration):
            what += f", {spec.duration:.5g} s"
        head = f"leg {lg.index + 1} ({what}): start {_fmt(lg.t_start, 's')}"
        if lg.converged:
            head += (f", settled {_fmt(lg.settle_time, 's')} after its start "
                     f"(converged at t = {_fmt(lg.t_converged, 's')})")
        elif lg.status in ("periodic", "undamped"):
            head += (f", {lg.status} (no steady state reached; seen at t = "
                     f"{_fmt(lg.t_converged, 's')})")
        elif lg.open_ended:
            head += ", not converged"
        elif math.isfinite(lg.t_end):
            head += f", end {_fmt(lg.t_end, 's')} (fixed duration: not settled)"
        print(head, file=out)
        if lg.n_roots:
            st = f", {lg.stability}" if lg.stability else ""
            print(f"  settled on root {lg.root} of {lg.n_roots}{st} (discrete steady state "
                  f"nearest in radius and depth)", file=out)
        if lg.off_equilibrium:
            print("  the shape stopped changing off the discrete steady state by more than "
                  "--tol (the stepper's own error; --stepper rk4 or a smaller --step-tol "
                  "reach it)", file=out)
        if math.isfinite(lg.step_tol):
            print(f"  the implicit step tolerance was tightened to {lg.step_tol:.0e} to settle "
                  "on the steady state (its error control held the shape off it)", file=out)
        if lg.no_reference and (lg.settled or lg.window):
            print(f"  {lg.no_reference}", file=out)
        if lg.window:
            print(f"  {'last window':20s} {'mean':>12s} {'amplitude':>12s}", file=out)
            for k, label, kind in names:
                if k not in lg.window["mean"]:
                    continue
                f = ou.factor(kind)
                mv, av = lg.window["mean"][k], lg.window["amplitude"][k]
                if not math.isfinite(mv):
                    continue
                print(f"  {label + ' (' + ou.unit(kind) + ')':20s} {_fmt(mv * f, nd=6):>12s} "
                      f"{_fmt(av * f, nd=4):>12s}", file=out)
        elif lg.settled:
            print(f"  {'':20s} {'lumped':>12s} {'discrete':>12s} {'diff %':>8s} "
                  f"{'steady':>12s} {'diff %':>8s}", file=out)
            for k, label, kind in names:
                f = ou.factor(kind)
                lv = lg.settled.get(k, math.nan)
                ev = (lg.equilibrium or {}).get(k, math.nan)
                sv = (lg.steady or {}).get(k, math.nan)
                if not math.isfinite(lv) and not math.isfinite(sv):
                    continue
                de = (lg.equilibrium_diff_percent or {}).get(k, math.nan)
                dp = (lg.diff_percent or {}).get(k, math.nan)
                print(f"  {label + ' (' + ou.unit(kind) + ')':20s} {_fmt(lv * f, nd=6):>12s} "
                      f"{_fmt(ev * f, nd=6):>12s} {_fmt(de, nd=3):>8s} "
                      f"{_fmt(sv * f, nd=6):>12s} {_fmt(dp, nd=3):>8s}", file=out)
        if lg.metrics is not None:
            _print_metrics(lg.metrics, ou, out, sim.dt * sim.k_out)


def _output_units(args, sim):
    """--units, with feet and lbf for 'marine' when the case was given in US units."""
    from towline.scenario import case_in_us_units
    from towline.units import OutputUnits

    return OutputUnits(getattr(args, "units", "si") or "si",
                       us=case_in_us_units(sim.scenario_name, sim.scenario_text))


def cmd_simulate(args, sinks_hook=None) -> int:
    """Handler of `towline simulate`; sinks_hook(args, meta) -> list of sinks (default
    _make_sinks).  Every input and output path is checked before anything is computed.
    (The garbage collector's settings: towline/cli.py GC_THRESHOLD0.)"""
    return _cmd_simulate(args, sinks_hook)


def _cmd_simulate(args, sinks_hook) -> int:
    import time

    from towline.history_cli import check_simulate_outputs
    from towline.jit import compile_seconds

    clock0 = time.perf_counter(), compile_seconds()
    over = _opt_overrides(args)
    check_simulate_outputs(args)
    args._display_interval = _interval(args, "display_interval", None)
    args._rrd_cable_interval = _interval(args, "rrd_cable_interval", None)
    _check_flags(args)
    args._live = _live_target(args)
    args._log_prefix = None if args.no_logs else _log_prefix(args)  # checked, not created
    sim, title = _build(args, over)
    units = _output_units(args, sim)
    meta = sim.meta()
    if args._log_prefix is not None:
        # the files are created now, exclusively: a run that finds the name taken (another
        # run in the same second, an earlier run with this prefix) takes <prefix>-2, -3, ...
        args._log_prefix = str(claim_free(args._log_prefix, LOG_SUFFIXES))
    try:
        hook = sinks_hook or _make_sinks
        sinks = [] if args.no_logs else hook(args, meta)
        sinks += _live_sinks(args)
    except BaseException:
        if args._log_prefix is not None:  # nothing was written: give the name back
            release_claim(Path(args._log_prefix), LOG_SUFFIXES)
        raise
    _note_output_interval(sim)
    prog = _Progress(not args.no_progress and not (args.json == "-"))
    try:
        # the samples are kept in memory only for the outputs made from them
        keep = any(getattr(args, k, None) for k in ("csv", "parquet", "plot"))
        res = sim.run(sinks, progress=prog, checkpoint=args.checkpoint, keep_samples=keep)
    finally:
        prog.close()
    return _report(args, sim, res, sinks, units, title, clock0)


def _build(args, over):
    """The Simulation (from the scenario or the checkpoint) and the summary's title; refuses
    an absurdly long run (_check_run_length)."""
    from towline.lumped.model import options_from_section
    from towline.lumped.path import path_from_section
    from towline.lumped.simulate import Simulation
    from towline.scenario import case_title, scenario_from_args

    if args.restart:
        keep = {k: over[k] for k in ("max_time", "tol", "step_tol", "settle_band")
                if k in over}
        sim = Simulation.from_checkpoint(args.restart, **keep)
        title = f"{sim.scenario_name or 'run'} (restarted from {args.restart})"
    else:
        sc = scenario_from_args(args)
        opts = options_from_section(sc.sections.get("lumped", {}), **over)
        _precompile(args, opts)
        psec = dict(sc.sections.get("path", {}))
        if args.start is not None:
            psec["start"] = args.start
        if args.transition is not None:
            psec["transition"] = args.transition
        root = _root(args.root if args.root is not None else psec.pop("root", None),
                     "--root" if args.root is not None else "path.root")
        psec.pop("root", None)
        base = os.path.dirname(os.path.abspath(args.scenario)) if args.scenario else None
        legs, start = path_from_section(psec, sc.system.tow, base=base)
        winch = _winch_args(args)
        if winch:
            if psec.get("legs") is not None or "track" in psec:
                k = next(iter(winch))
                raise InputError(k, winch[k][0], "only on the default path (give the legs of "
                                 "[[path.legs]] payout_rate or length instead)")
            legs = _winch_legs(legs, winch)
        try:
            sim = Simulation(sc.system, legs, opts, start=start,
                             scenario_name=sc.source_name, scenario_text=sc.source_text,
                             root=root)
        except InputError as e:  # a winch plan the flags made: name the flag
            if winch and e.field.startswith("path.legs[") and e.field.rsplit(".", 1)[-1] in (
                    "payout_rate", "length", "duration"):
                flag = {"payout_rate": "--payout-rate", "length": "--payout-length",
                        "duration": "--payout-time"}[e.field.rsplit(".", 1)[-1]]
                raise InputError(flag, winch.get(flag, (e.value,))[0], e.allowed) from None
            raise
        title = case_title(sc.raw, sc.source_name)
    _check_run_length(sim, getattr(args, "yes", False))
    return sim, title


def _precompile(args, opts) -> None:
    """A first run: the implicit stepper's block and then the log encoders compile in a second
    process while this one compiles and solves the initial state, the two sharing the work
    (towline/precompile.py; one second process, not one per group: on two cores a third
    only competes, and each process pays numba's start again)."""
    from towline.precompile import start

    groups = ["implicit"] if opts.stepper == "implicit" else []
    if not args.no_logs or args._live is not None:
        groups.append("logs")
    if groups:
        start("+".join(groups))


def _winch_args(args) -> dict:
    """The winch flags given: {flag: (text, SI value)}, each checked (one line naming the
    flag) and together: a rate with its time, a target length with its winch speed."""
    from towline.units import parse

    out = {}
    for attr, flag, kind in WINCH_FLAGS:
        v = getattr(args, attr, None)
        if v is None:
            continue
        x = parse(v, kind, flag)
        if not math.isfinite(x) or (x <= 0.0 and attr != "payout_rate") or \
                (attr == "payout_rate" and x == 0.0):
            what = ("a finite speed != 0 (m/s; < 0 hauls in)" if attr == "payout_rate" else
                    f"a finite {kind} > 0")
            raise InputError(flag, v, what)
        out[flag] = (v, x)
    if not out:
        return out
    rate, time_, length = (f in out for f in ("--payout-rate", "--payout-time",
                                               "--payout-length"))
    if rate and length:
        raise InputError("--payout-length", out["--payout-length"][0],
                         "either --payout-rate or --payout-length, not both")
    if rate != time_:
        f = "--payout-rate" if rate else "--payout-time"
        raise InputError(f, out[f][0], "--payout-rate and --payout-time together")
    if length and "--winch-speed" not in out:
        raise InputError("--winch-speed", None, "a winch speed > 0 (m/s) with --payout-length")
    if not length and ("--winch-speed" in out or "--winch-accel" in out):
        f = "--winch-speed" if "--winch-speed" in out else "--winch-accel"
        raise InputError(f, out[f][0], "only with --payout-length")
    return out


def _winch_legs(legs, winch: dict):
    """The default path's legs with the winch on its first leg (the turn, or the straight
    tow's one leg): a target length on it, or a rate for a time as a leg of its own (the
    same motion) before the rest of it."""
    import dataclasses

    first = legs[0]
    if "--payout-length" in winch:
        acc = winch["--winch-accel"][1] if "--winch-accel" in winch else None
        return [dataclasses.replace(first, length=winch["--payout-length"][1],
                                    winch_speed=winch["--winch-speed"][1],
                                    winch_accel=acc)] + list(legs[1:])
    t = winch["--payout-time"][1]
    if t < first.transition:
        raise InputError("--payout-time", winch["--payout-time"][0],
                         f"a time >= the leg's transition ({first.transition:g} s)")
    paying = dataclasses.replace(first, duration=t, until=None,
                                 payout_rate=winch["--payout-rate"][1])
    rest = dataclasses.replace(first, transition=0.0)
    return [paying, rest] + list(legs[1:])


def _note_output_interval(sim) -> None:
    """Say so when a user --dt made the output interval a whole number of steps."""
    o = sim.options
    got = sim.dt * sim.k_out
    if o.stepper == "rk4" and o.dt is not None and abs(got - o.output_interval) > \
            1e-9 * o.output_interval:
        print(f"towline simulate: note: output interval {o.output_interval:.6g} s rounded to "
              f"{got:.6g} s ({sim.k_out} steps of dt = {sim.dt:.6g} s)", file=sys.stderr)


def _report(args, sim, res, sinks, units, title, clock0) -> int:
    """The summary (always printed, even when an output cannot be written), the JSON, the
    history outputs, where the logs are, and the exit code.  clock0: (wall clock, compile
    seconds) at the command's start."""
    import time

    from towline.errors import OutputError
    from towline.history_cli import simulate_outputs
    from towline.jit import compile_seconds

    summ = res.summary()
    # the whole command (set-up: the steady first guess; the run; the logs) and, of it, the
    # time spent compiling kernels (0 with a warm cache): stepping etc. is the difference
    summ["wall_seconds"] = time.perf_counter() - clock0[0]
    summ["compile_seconds"] = compile_seconds() - clock0[1]
    summ["settings"] = {"segments": sim.disc.n_segments, "EA_N": sim.disc.EA,
                        "EA_default": sim.disc.EA_default, "dt_s": sim.dt,
                        "output_interval_s": sim.dt * sim.k_out, "tol": sim.options.tol,
                        "stepper": sim.options.stepper, "step_tol": sim.step_tol,
                        "internal_damping_Ns": sim.disc.c_int}
    summ["units"] = {"times": "s", "body_radius": "m", "body_depth": "m (down)",
                     "top_tension": "N", "body_tension": "N", "lag_angle": "rad", "body_x": "m",
                     "body_z": "m", "diff_percent": "%",
                     "metrics": "each quantity's 'unit' (SI); times s, absolute "
                     "(settle_time: from the leg start)"}
    failed = []  # outputs that could not be written: each one line, exit 74
    if res.checkpoint_error:
        failed.append(res.checkpoint_error)
    if args.json:
        text = json.dumps(summ, indent=2, allow_nan=False, default=str)
        if args.json == "-":
            print(text)
        else:
            try:
                write_text(args.json, text + "\n", "--json")
            except OutputError as e:
                failed.append(str(e))
            _print_summary(res, sim, units=units, title=title)
    else:
        _print_summary(res, sim, units=units, title=title)
    try:
        written = simulate_outputs(args, sim, res, units)
    except OSError as e:
        written = []
        failed.append(f"{getattr(e, 'filename', None) or 'an output'}: writing failed "
                      f"({e.strerror or e})")
    if written:
        print("wrote " + ", ".join(written), file=sys.stderr if args.json == "-" else sys.stdout)
    if not args.no_logs and sinks:
        paths = [str(getattr(s, "path", "")) for s in sinks if hasattr(s, "path")]
        print("logs: " + ", ".join(p for p in paths if p) +
              (f"\n  open with: towline replay {paths[-1]}" if paths else ""),
              file=sys.stderr if args.json == "-" else sys.stdout)
    for msg in failed:
        print(f"towline simulate: error: {msg}", file=sys.stderr)
    r = res.status.reason
    if r == "interrupted":
        return EXIT_SIGINT
    if r == "terminated":
        return EXIT_SIGTERM
    if failed:
        return EXIT_IO
    if r == "blowup":
        print(f"towline simulate: {res.status.message}", file=sys.stderr)
        return EXIT_NOT_SETTLED
    if r == "finished" and res.status.message:
        print(f"towline simulate: {res.status.message}", file=sys.stderr)
        return EXIT_NOT_SETTLED
    slack = [lg.index + 1 for lg in res.legs if getattr(lg, "slack_top", False)]
    if slack:
        print(f"towline simulate: leg {slack[0]}: the top segment is slack at the settled "
              "state (no tension at the vehicle): the cable is not towed, this is not a "
              "steady tow", file=sys.stderr)
        return EXIT_NOT_SETTLED
    return 0
