"""Latency of the everyday commands, each beside the floor measured in the same run.

The floor is ``python -c "import numpy, numba"``: what any numba program pays before it does
anything.  Figures (new processes, wall time, min and median of several repeats):

- ``towline steady`` (the default case, with its stability line), warm compile cache;
- ``towline simulate`` of the default case with its logs (MCAP + Rerun), warm cache, with the
  default stepper and with ``--stepper implicit``;
- the first run of each with an empty compile cache (NUMBA_CACHE_DIR a fresh temp folder),
  its CPU seconds (user + system of the command and of the process it compiles in beside
  it, towline/precompile.py: on a loaded machine the wall time says more about the load),
  and what it compiled, kernel by kernel (towline.jit's report on stderr).

Targets: steady <= 0.4 s above the floor warm; simulate <= 1.5 s above the floor warm; cold
steady <= 10 s; cold simulate <= 20 s.  Wall times on a shared machine drift by tens of %, so
each figure is printed beside the floor of the same run, and as its excess over it.

    python benchmarks/bench_latency.py [--repeats 5] [--cold-repeats 1] [--skip-cold]
                                       [--cold-serial]

The cold runs hand kernels to a second process (TOWLINE_PRECOMPILE=1; by itself a command
does that only when a core is idle); --cold-serial adds the same cold runs with everything
compiled in the command's own process (TOWLINE_PRECOMPILE=0), for comparison.  Each cold run's
CPU seconds are split into the command's and its second processes' (each child writes its
own into the cache): on two idle cores the run's compiling takes about the larger of them.
"""

from __future__ import annotations

import argparse
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

TARGETS = {"steady": 0.4, "simulate": 1.5}  # s above the floor, warm
COLD_TARGETS = {"steady": 10.0, "simulate": 20.0}  # s, whole run


def towline_exe() -> list[str]:
    """The installed `towline` script beside this interpreter, else `python -m towline`."""
    exe = Path(sys.executable).with_name("towline")
    return [str(exe)] if exe.exists() else [sys.executable, "-m", "towline"]


def _cpu_children() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


CPU: dict[int, float] = {}  # id(CompletedProcess) -> its CPU seconds (with its own children)


def timed(cmd: list[str], env: dict[str, str], cwd: str) -> tuple[float, subprocess.CompletedProcess]:
    """Wall seconds of cmd; its CPU seconds (user + system, with the processes it waited for:
    a first run's compiling child) in CPU[id(result)]."""
    c = _cpu_children()
    t = time.perf_counter()
    p = subprocess.run(cmd, env=env, cwd=cwd, capture_output=True, text=True)
    dt = time.perf_counter() - t
    CPU[id(p)] = _cpu_children() - c
    return dt, p


def check(p: subprocess.CompletedProcess, what: str) -> None:
    if p.returncode != 0:
        tail = (p.stderr.strip().splitlines() or ["(no stderr)"])[-1][:200]
        raise SystemExit(f"{what} failed (exit {p.returncode}): {tail}")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5, help="warm repeats of each (default 5)")
    ap.add_argument("--cold-repeats", type=int, default=1,
                    help="cold repeats of each (default 1; each compiles everything)")
    ap.add_argument("--skip-cold", action="store_true", help="warm figures only")
    ap.add_argument("--cold-serial", action="store_true",
                    help="also the cold runs in one process (TOWLINE_PRECOMPILE=0)")
    a = ap.parse_args()

    tl = towline_exe()
    work = tempfile.mkdtemp(prefix="towline-bench-latency-")
    env = dict(os.environ)
    env.pop("NUMBA_CACHE_DIR", None)  # the warm runs use the install's own cache
    floor_cmd = [sys.executable, "-c", "import numpy, numba"]
    steady_cmd = tl + ["steady"]
    sim_cmd = tl + ["simulate", "--out", str(Path(work) / "run"), "--no-progress"]
    cases = {"floor": floor_cmd, "steady": steady_cmd, "simulate": sim_cmd,
             "implicit": sim_cmd + ["--stepper", "implicit"]}

    # warm the cache (and check the commands run), then interleave the repeats so that a load
    # change on the machine hits every figure alike
    for name in ("steady", "simulate", "implicit"):
        _, p = timed(cases[name], env, work)
        check(p, name)
    if "stability" not in timed(steady_cmd, env, work)[1].stdout:
        raise SystemExit("towline steady printed no stability line")
    warm: dict[str, list[float]] = {k: [] for k in cases}
    for _ in range(a.repeats):
        for name, cmd in cases.items():
            dt, p = timed(cmd, env, work)
            check(p, name)
            warm[name].append(dt)
    cold_names = ["steady", "simulate"] + (["steady1", "simulate1"] if a.cold_serial else [])
    cold: dict[str, list[float]] = {k: [] for k in ["floor"] + cold_names}
    cold_cpu: dict[str, list[float]] = {k: [] for k in cold_names}
    cold_child: dict[str, list[list[float]]] = {k: [] for k in cold_names}
    kernels: dict[str, list[str]] = {}  # the cold runs' compile report (towline.jit), per kernel
    if not a.skip_cold:
        for _ in range(a.cold_repeats):
            for name in cold_names:
                cache = tempfile.mkdtemp(prefix="towline-cold-cache-")
                # the second process always (it starts by itself only with a core to spare:
                # towline/precompile.py), or none
                cenv = dict(env, NUMBA_CACHE_DIR=cache,
                            TOWLINE_PRECOMPILE="0" if name.endswith("1") else "1")
                try:
                    dt, p = timed(cases[name.rstrip("1")], cenv, work)
                    check(p, f"cold {name}")
                    cold[name].append(dt)
                    cold_cpu[name].append(CPU[id(p)])
                    # the CPU seconds of each child (written in its group's marker)
                    cold_child[name].append([float(f.read_text() or 0.0) for f in
                                             sorted(Path(cache).glob("precompiled-*"))])
                    kernels[name] = [ln.strip() for ln in p.stderr.splitlines()
                                     if ln.strip().startswith("kernel ")
                                     or "second process" in ln]
                finally:
                    shutil.rmtree(cache, ignore_errors=True)
            cold["floor"].append(timed(floor_cmd, env, work)[0])
    shutil.rmtree(work, ignore_errors=True)

    fmin = min(warm["floor"])
    fmed = statistics.median(warm["floor"])
    print(f"latency of the everyday commands ({a.repeats} warm repeats, min / median, s; "
          f"{os.cpu_count()} cores)")
    print(f"  floor  python -c 'import numpy, numba'      {fmin:6.2f} / {fmed:6.2f}")
    for name, label in (("steady", "towline steady (with stability)"),
                        ("simulate", "towline simulate (default, logs)"),
                        ("implicit", "  the same, --stepper implicit")):
        t = warm[name]
        mn, md = min(t), statistics.median(t)
        ex = mn - fmin
        ok = "ok" if ex <= TARGETS.get(name, TARGETS["simulate"]) else "MISSED"
        print(f"  warm   {label:<35s}{mn:6.2f} / {md:6.2f}   above floor {ex:5.2f} / "
              f"{md - fmed:5.2f}   target <= {TARGETS.get(name, TARGETS['simulate']):.1f}  {ok}")
    if not a.skip_cold:
        labels = [("steady", "towline steady"), ("simulate", "towline simulate")]
        if a.cold_serial:
            labels += [("steady1", "  steady, one process"),
                       ("simulate1", "  simulate, one process")]
        for name, label in labels:
            t = cold[name]
            mn = min(t)
            ok = "ok" if mn <= COLD_TARGETS[name.rstrip("1")] else "MISSED"
            print(f"  cold   {label:<35s}{mn:6.2f}{'':9s}above floor {mn - fmin:5.2f}"
                  f"{'':8s}target <= {COLD_TARGETS[name.rstrip('1')]:.0f} (whole run)  {ok}")
            k = cold_cpu[name].index(min(cold_cpu[name]))
            ch = cold_child[name][k]
            split = (f"; command {cold_cpu[name][k] - sum(ch):.2f} + second processes "
                     + " + ".join(f"{c:.2f}" for c in ch) if ch else "")
            print(f"         {'':35s}CPU {cold_cpu[name][k]:6.2f} s (user + system, every "
                  f"process of the run{split})")
        for name in ("steady", "simulate"):
            print(f"  cold {name}: what it compiled (the first run's report on stderr)")
            for ln in kernels.get(name, []):
                print(f"    {ln}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
