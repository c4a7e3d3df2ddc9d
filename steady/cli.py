"""`towline steady` (every steady solution of one case) and `towline steady sweep`.

Nothing heavy is imported at module level: the numba kernels load inside the handlers.
Exit codes: 0 solved (at least one solution), 1 no steady solution, 2 bad input.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from typing import Any

from towline.errors import InputError


def _add_solve_options(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("solver")
    g.add_argument("--added-mass", dest="added_mass", metavar="FORM",
                   help="added-mass form: 'paper' (Eq. 29, default) or 'morison' (as a "
                        "lumped-mass model applies it)")
    e = g.add_mutually_exclusive_group()
    e.add_argument("--elastic", dest="elastic", action="store_const", const=True,
                   help="elastic cable, stretch T/EA (needs --set cable.EA=...; on by default "
                        "when cable.EA is given)")
    e.add_argument("--inextensible", dest="elastic", action="store_const", const=False,
                   help="ignore cable.EA (the paper's inextensible cable)")
    g.add_argument("--points", metavar="N", help="points of the output profiles (default 101)")
    g.add_argument("--json", nargs="?", const="-", metavar="FILE",
                   help="write the result as JSON (SI) to FILE, or to stdout if no FILE")


def register(subparsers) -> None:
    from towline.scenario import add_scenario_arguments

    p = subparsers.add_parser(
        "steady", help="steady turn or straight tow: every steady configuration",
        description="Every steady configuration of the cable and towed body behind a vehicle "
                    "in a steady turn (Choo & Casarella 1971) or a straight tow. With no "
                    "arguments: the paper's Fig. 5 case (6 kn on a 1000 ft turn radius).")
    add_scenario_arguments(p)
    _add_solve_options(p)
    p.add_argument("--profile", action="store_true",
                   help="also print the cable profile (11 points, SI) of each solution")
    p.add_argument("--units", choices=("si", "marine"), default="si",
                   help="units of the solution table: si (m, N) or marine (ft and lbf if the "
                        "case was given in US units, else m and kN); --json stays SI")
    st = p.add_mutually_exclusive_group()
    st.add_argument("--stability", metavar="N", default=None,
                    help="segments of the lumped model whose eigenvalues, linearized about "
                         "each solution in the turning frame, say whether it is stable "
                         "(default 40; a dense eigenproblem: the cost grows as N^3)")
    st.add_argument("--no-stability", dest="no_stability", action="store_true",
                    help="do not compute the stability of the solutions")
    p.add_argument("--no-fold-check", dest="no_fold_check", action="store_true",
                   help="do not look for folds within 10%% of the speed and turn radius")
    p.set_defaults(func=run_steady, steady_command=None)
    sub = p.add_subparsers(dest="steady_command", metavar="SUBCOMMAND")
    s = sub.add_parser(
        "sweep", argument_default=argparse.SUPPRESS,
        help="sweep one parameter: table, branches, figures",
        description="Solve the scenario at each value of one parameter, follow the solution "
                    "branches, print a table and write PNG figures (side view R vs depth, plan "
                    "view, R0 and depth vs the parameter).",
        epilog="VALUES: START:STOP:N (N points, both ends), START:STOP:N:log, or A,B,C; units "
               "allowed, e.g. --param speed --values 2kn:10kn:9")
    s.add_argument("--param", required=True,
                   help="speed, radius, length, ks, or any numeric SECTION.FIELD")
    s.add_argument("--values", required=True, help="START:STOP:N[:log] or A,B,C")
    s.add_argument("--out", metavar="DIR", help="write side.png, plan.png, summary.png here")
    add_scenario_arguments(s)
    _add_solve_options(s)
    s.set_defaults(func=run_sweep)
    from .continuation_cli import register as register_continuation

    register_continuation(sub)  # `steady continue`, `steady critical`


# ----------------------------------------------------------------------------- helpers
def _options(args, sections):
    from towline.steady.solver import MAX_POINTS, options_from_section

    pts = getattr(args, "points", None)
    if pts is not None:
        try:
            pts = int(pts)
        except ValueError:
            raise InputError("--points", args.points,
                             f"an integer from 2 to {MAX_POINTS}") from None
    am = getattr(args, "added_mass", None)
    if am is not None and am not in ("paper", "morison"):
        raise InputError("--added-mass", am, "'paper' or 'morison'")
    return options_from_section(sections.get("steady"), added_mass=am,
                                elastic=getattr(args, "elastic", None), points=pts)


def _check_json_target(path: str | None) -> None:
    if path and path != "-":
        try:
            with open(path, "a"):
                pass
        except OSError as e:
            raise InputError("--json", path, f"a writable file ({e.strerror})") from None


def _make_out_dir(path: str | None) -> None:
    """Create the --out directory (InputError if it cannot be)."""
    if path:
        from pathlib import Path

        try:
            Path(path).mkdir(parents=True, exist_ok=True)
        except OSError as e:
            raise InputError("--out", path, f"a writable directory ({e.strerror})") from None


def _write_json(path: str, data: dict[str, Any]) -> None:
    text = json.dumps(data, indent=1, allow_nan=False)
    if path == "-":
        sys.stdout.write(text + "\n")
    else:
        with open(path, "w") as f:
            f.write(text + "\n")


def _deg(x: float) -> float:
    return math.degrees(x)


def describe_system(system) -> str:
    from towline.units import KNOT

    fl, cb, bd, tw = system.fluid, system.cable, system.body, system.tow
    if tw.straight:
        mot = f"straight tow at {tw.speed:.4g} m/s ({tw.speed / KNOT:.3g} kn)"
        if tw.current:
            mot += f", current {tw.current:.4g} m/s against the course"
        if system.current is not None:
            mot += ", " + system.current.describe()
    else:
        mot = (f"{tw.speed:.4g} m/s ({tw.speed / KNOT:.3g} kn) on a {tw.turn_radius:.5g} m radius,"
               f" {tw.turn} turn (Omega = {tw.omega:+.5g} rad/s)")
    lay = "circular" if cb.lay_sign == 0 else f"stranded K_s = {cb.ks:g}, {cb.lay} lay"
    ea = "inextensible" if cb.EA is None else f"EA = {cb.EA:.4g} N"
    return (f"  vehicle: {mot}\n"
            f"  fluid:   {fl.name or 'custom'} (rho {fl.density:.6g} kg/m^3, mu {fl.viscosity:.4g} Pa s)\n"
            f"  cable:   l = {cb.length:.6g} m, d = {cb.diameter * 1e3:.4g} mm, w = "
            f"{cb.wet_weight(fl):.4g} N/m in the fluid, {lay}, {ea}\n"
            f"  body:    {bd.name}, net weight {bd.wet_weight(fl):.5g} N, virtual mass "
            f"{bd.virtual_mass(fl):.5g} kg")


def format_result(res, title: str = "", profile: bool = False, units=None) -> str:
    """The printed result; the solution table in ``units`` (towline.units.OutputUnits,
    default SI), everything else SI."""
    from towline.units import OutputUnits

    ou = units or OutputUnits()
    fl_, ff_ = ou.factor("length"), ou.factor("force")
    ul, uf = ou.unit("length"), ou.unit("force")
    lines = []
    if title:
        lines.append(title)
    lines.append(describe_system(res.system))
    el = res.system.cable.EA is not None and res.options.elastic is not False
    lines.append(f"  solver:  added mass {res.options.added_mass}, "
                 f"{'elastic' if el else 'inextensible'}; {res.integrations} integrations, "
                 f"{res.seconds * 1e3:.1f} ms")
    lines.append("")
    lines.append(res.message + ".")
    if res.solutions:
        if res.mode == "turn":
            hdr = (f"{'#':>2} {'R0 ' + ul:>10} {'depth ' + ul:>10} {'T body ' + uf:>10} "
                   f"{'T vehicle ' + uf:>13} {'lag deg':>8} {'phi_l':>7} {'psi_l':>7} "
                   f"{'F in ' + uf:>10} {'F aft ' + uf:>10} {'F down ' + uf:>10} {'resid m':>9}")
            lines.append(hdr)
            for k, s in enumerate(res.solutions):
                f = {key: v * ff_ for key, v in s.force_on_vehicle.items()}
                lines.append(f"{k + 1:>2} {s.R0 * fl_:>10.4f} {s.depth * fl_:>10.3f} "
                             f"{s.T_body * ff_:>10.2f} {s.T_vehicle * ff_:>13.2f} "
                             f"{_deg(s.lag):>8.2f} {_deg(s.phi_vehicle):>7.2f} "
                             f"{_deg(s.psi_vehicle):>7.2f} {f['inward']:>10.2f} {f['aft']:>10.2f} "
                             f"{f['down']:>10.2f} {s.residual:>9.1e}"
                             + ("  (tangent)" if s.tangent else ""))
        else:
            lines.append(f"{'#':>2} {'depth ' + ul:>10} {'behind ' + ul:>10} "
                         f"{'to stbd ' + ul:>10} {'T body ' + uf:>10} {'T vehicle ' + uf:>13} "
                         f"{'phi_l deg':>9} {'F aft ' + uf:>10} {'F down ' + uf:>10}")
            for k, s in enumerate(res.solutions):
                f = {key: v * ff_ for key, v in s.force_on_vehicle.items()}
                lines.append(f"{k + 1:>2} {s.depth * fl_:>10.3f} "
                             f"{-s.body_offset['x'] * fl_:>10.3f} "
                             f"{s.lateral_offset * fl_:>10.3f} {s.T_body * ff_:>10.2f} "
                             f"{s.T_vehicle * ff_:>13.2f} {_deg(s.phi_vehicle):>9.2f} "
                             f"{f['aft']:>10.2f} {f['down']:>10.2f}")
        lines.append("  (phi_l, psi_l: the paper's cable angles at the vehicle; lag: theta(l), "
                     "the body's angle behind the vehicle; F: force of the cable on the vehicle)")
        if profile:
            import numpy as np

            for k, s in enumerate(res.solutions):
                l_ = res.system.cable.length
                pr = s.profile(np.linspace(0.0, l_, 11))
                lines.append(f"\nprofile of solution {k + 1} (s from the body; x fwd, y up, "
                             f"z stbd from the vehicle):")
                lines.append(f"{'s m':>9} {'T N':>10} {'phi deg':>8} {'psi deg':>8} {'R m':>9} "
                             f"{'theta deg':>9} {'Y m':>9} {'x m':>9} {'y m':>9} {'z m':>9}")
                for i in range(len(pr.s)):
                    lines.append(f"{pr.s[i]:>9.2f} {pr.T[i]:>10.2f} {_deg(pr.phi[i]):>8.2f} "
                                 f"{_deg(pr.psi[i]):>8.2f} {pr.R[i]:>9.3f} "
                                 f"{_deg(pr.theta[i]):>9.2f} {pr.Y[i]:>9.3f} {pr.x[i]:>9.3f} "
                                 f"{pr.y[i]:>9.3f} {pr.z[i]:>9.3f}")
    elif res.scan is not None:
        import numpy as np

        sc = res.scan
        lines.append("residual R(l; R0) - R_l over the range scanned:")
        idx = np.unique(np.linspace(0, len(sc.R0) - 1, 16).astype(int))
        for i in idx:
            r = sc.residual[i]
            lines.append(f"  R0 = {sc.R0[i]:>12.5g} m  residual = "
                         + (f"{r:>12.5g} m" if np.isfinite(r) else
                            f"{'none':>12}   ({E_text(sc.status[i])} at s = {sc.s_stop[i]:.4g} m)"))
        for a, b, why in sc.failed_intervals():
            lines.append(f"  no solution for R0 in [{a:.5g}, {b:.5g}] m: {why}")
    return "\n".join(lines)


def E_text(code) -> str:
    from towline.steady.equations import STATUS_TEXT

    return STATUS_TEXT[int(code)]


DEFAULT_STABILITY_N = 40


def _stability_n(args) -> int | None:
    if getattr(args, "no_stability", False):
        return None
    v = getattr(args, "stability", None)
    if v is None:
        return DEFAULT_STABILITY_N
    try:
        n = int(v)
    except ValueError:
        n = 0
    if n < 2 or n > 400:
        raise InputError("--stability", v, "a whole number of segments from 2 to 400")
    return n


def solution_stability(system, solutions, n: int) -> list[dict[str, Any]]:
    """Per solution: the lumped model's discrete equilibrium nearest it (N = n segments,
    Morison added mass, the cable's EA or the lumped default) and the eigenvalues of its
    turning-frame linearization (lumped/equilibrium.py ``stability``).  Each entry:
    verdict ('stable' | 'unstable' | 'marginal' | 'unknown'), max_real (1/s), leading
    [re, im] (1/s), growth_time (s, unstable only), n_segments, message (if unknown).
    The lumped package is imported here only (steady itself does not depend on it)."""
    from towline.lumped.equilibrium import stability

    out = []
    for sol in solutions:
        try:
            st = stability(system, sol, n)
        except Exception as e:  # Newton off this solution, or a singular linearization
            out.append({"verdict": "unknown", "message": f"{type(e).__name__}: {e}",
                        "n_segments": n})
            continue
        lead = st.eigenvalues[0]
        out.append({"verdict": st.verdict, "max_real": float(st.max_real),
                    "leading": [float(lead.real), float(lead.imag)],
                    "growth_time": float(st.growth_time) if st.max_real > 0 and
                    st.verdict == "unstable" else None,
                    "n_segments": n, "tol": float(st.tol),
                    "equilibrium_R0": (float(st.equilibrium.body_radius)
                                       if math.isfinite(st.equilibrium.body_radius) else None),
                    "equilibrium_depth": float(st.equilibrium.depth)})
    return out


def format_stability(stab: list[dict[str, Any]]) -> str:
    if not stab:
        return ""
    n = stab[0]["n_segments"]
    lines = [f"stability (eigenvalues of the lumped model, N = {n}, linearized about each "
             f"solution in the frame turning with the vehicle):"]
    for k, d in enumerate(stab):
        if d["verdict"] == "unknown":
            lines.append(f"{k + 1:>2} unknown: {d['message']}")
            continue
        re_, im = d["leading"]
        ev = f"{re_:+.3g}" + (f" {'+-'} {abs(im):.3g}i" if im != 0.0 else "")
        txt = f"{k + 1:>2} {d['verdict']:<9} leading eigenvalue {ev} 1/s"
        if d["verdict"] == "unstable":
            txt += f" (grows e-fold in {d['growth_time']:.3g} s)"
        lines.append(txt)
    lines.append("  (unstable: a disturbance grows as exp(Re t) and the system leaves this "
                 "solution; stable: every mode decays or, if |Re| is below the round-off "
                 "level, stays bounded; marginal: a real eigenvalue ~0, at a fold)")
    return "\n".join(lines)


def format_folds_near(near: list[dict[str, Any]]) -> str:
    """One line per fold near the case (steady.critical.folds_near)."""
    lines = []
    for f in near:
        lines.append(f"note: a fold at {f['param']} = {f['p']:.6g} {f['unit']} "
                     f"({100 * f['relative']:+.2f} % from this case): two steady turns meet "
                     f"and vanish there (R0 = {f['R0']:.5g} m, depth {f['depth']:.5g} m); "
                     f"see towline steady continue")
    return "\n".join(lines)


# ----------------------------------------------------------------------------- handlers
def run_steady(args) -> int:
    import time

    from towline.jit import compile_seconds
    from towline.scenario import scenario_from_args

    wall0, compile0 = time.perf_counter(), compile_seconds()

    sc = scenario_from_args(args)
    options = _options(args, sc.sections)
    _check_json_target(args.json)
    import towline.steady.solver as S

    nst = _stability_n(args)
    if nst:
        from towline.precompile import start

        start("stability")  # a first run: compiled by a second process meanwhile
    S.setup(sc.system, options)  # option/system compatibility (e.g. --elastic needs cable.EA)
    res = S.solve(sc.system, options)
    stab = solution_stability(sc.system, res.solutions, nst) if nst and res.solutions else []
    near = []
    if res.mode == "turn" and not getattr(args, "no_fold_check", False):
        from towline.steady.critical import folds_near

        near = folds_near(sc.raw, solve_options=options)
    if args.json:
        d = res.to_dict()
        d["folds_near"] = near
        d["scenario"] = {"source": sc.source_name}
        # the command's time (input, solve, stability) and, of it, compiling (0 warm)
        d["wall_seconds"] = time.perf_counter() - wall0
        d["compile_seconds"] = compile_seconds() - compile0
        if stab and isinstance(d.get("solutions"), list):
            for sd, st in zip(d["solutions"], stab):
                sd["stability"] = st
        _write_json(args.json, d)
    if args.json != "-":
        from towline.scenario import case_title

        title = f"towline steady: {case_title(sc.raw, sc.source_name)}"
        from towline.scenario import case_in_us_units
        from towline.units import OutputUnits

        ou = OutputUnits(getattr(args, "units", "si") or "si",
                         us=case_in_us_units(sc.source_name, sc.source_text))
        print(format_result(res, title, profile=args.profile, units=ou))
        if stab:
            print(format_stability(stab))
        if near:
            print(format_folds_near(near))
    return 0 if res.ok else 1


def run_sweep(args) -> int:
    from towline.scenario import raw_from_args

    for k, v in (("json", None), ("out", None), ("points", None), ("added_mass", None),
                 ("elastic", None), ("preset", None), ("scenario", None), ("set", [])):
        if not hasattr(args, k):
            setattr(args, k, v)
    for k in ("speed", "radius", "turn", "length", "ks", "lay"):
        if not hasattr(args, k):
            setattr(args, k, None)
    raw, name, _text = raw_from_args(args)
    from towline.steady.sweep import parse_values, resolve_param
    from towline.scenario import build_system

    sc = build_system(raw)  # the base case: bad input stops here, before any computing
    sec, fld, kind = resolve_param(args.param)
    values = parse_values(args.values, kind)
    options = _options(args, sc.sections)
    from towline.steady.solver import setup

    setup(sc.system, options)
    _check_json_target(args.json)
    _make_out_dir(args.out)
    from tqdm import tqdm

    from towline.steady.sweep import run_sweep as _run

    with tqdm(total=len(values), desc=f"sweep {args.param}", file=sys.stderr, disable=None,
              leave=False) as bar:
        sw = _run(raw, args.param, values, options, progress=lambda i: bar.update(1))
    if args.json:
        _write_json(args.json, sw.to_dict())
    figs = []
    if args.out:
        from towline.steady.figures import write_sweep_figures

        figs = write_sweep_figures(sw, args.out)
    if args.json != "-":
        from towline.scenario import case_title

        print(f"towline steady sweep: {case_title(sc.raw, name)}; {sec}.{fld} over "
              f"{len(values)} values")
        print(describe_system(sc.system))
        print(f"{'value (SI)':>12} {'n':>2} {'branch':>6} {'R0 m':>10} {'depth m':>10} "
              f"{'T vehicle N':>11} {'lag deg':>8}")
        bmap = {(i, j): b.id for b in sw.branches for i, j in b.points}
        for i, (v, r, e) in enumerate(zip(sw.values, sw.results, sw.errors)):
            if r is None:
                print(f"{v:>12.5g}  -  {e}")
                continue
            if not r.solutions:
                print(f"{v:>12.5g} {0:>2}   none  {r.message}")
            for j, s in enumerate(r.solutions):
                print(f"{v:>12.5g} {len(r.solutions):>2} {bmap[(i, j)]:>6} {s.R0:>10.4f} "
                      f"{s.depth:>10.3f} {s.T_vehicle:>11.2f} {_deg(s.lag):>8.2f}")
        print(f"{len(sw.branches)} branch{'es' if len(sw.branches) != 1 else ''}")
        for f in figs:
            print(f"wrote {f}")
    n_ok = sum(r is not None and r.ok for r in sw.results)
    if n_ok == 0:  # every row failed: the sweep has no answer, and says so in one line
        print(f"towline steady sweep: error: no value of {sec}.{fld} gave a steady solution "
              f"({len(values)} of {len(values)} rows failed)", file=sys.stderr)
        return 1
    return 0
