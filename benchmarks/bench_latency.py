"""Latency of the everyday commands, each beside the floor measured in the same run.

The floor is ``python -c "import numpy, numba"``: what any numba program pays before it does
anything.  Figures (new processes, wall time, min and median of several repeats):

- ``towline steady`` (the default case, with its stability line), warm compile cache;
- ``towline simulate`` of the default case with its logs (MCAP + Rerun), warm cache, with the
  default stepper and with ``--stepper implicit``;
- the first run of each with an empty compile cache (NUMBA_CACHE_DIR a fresh temp folder;
  the least of --cold-repeats runs, each run's wall time beside it),
  its CPU seconds (user + system of the command and of the process it compiles in beside
  it, towline/precompile.py: on a loaded machine the wall time says more about the load),
  and what it compiled, kernel by kernel (towline.jit's report on stderr).

Targets: steady <= 0.4 s above the floor warm; simulate <= 1.5 s above the floor warm; cold
steady <= 10 s; cold simulate <= 20 s.  Wall times on a shared machine drift by tens of %, so
each figure is printed beside the floor of the same run, and as its excess over it, with the
CPU seconds of the same processes (user + system, all threads: the sinks' writer threads
count) above the floor's.

With ``--reference PYTHON`` (the python of another install, e.g. a virtual environment with
the code before a change) every warm figure is also measured with that install's towline,
alternating run by run with this one's, and printed beside it ("ref" rows); the cold runs
are this install's only.

    python benchmarks/bench_latency.py [--repeats 5] [--cold-repeats 1] [--skip-cold]
                                       [--reference OTHER/bin/python]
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

from bench_cold import second_cpu  # noqa: E402  (benchmarks/ is sys.path[0])

TARGETS = {"steady": 0.4, "simulate": 1.5}  # s above the floor, warm
COLD_TARGETS = {"steady": 10.0, "simulate": 20.0}  # s, whole run


def towline_exe(python: str = sys.executable) -> list[str]:
    """The installed `towline` script beside the interpreter, else `python -m towline`."""
    exe = Path(python).with_name("towline")
    return [str(exe)] if exe.exists() else [python, "-m", "towline"]


def _cpu() -> float:
    ru = resource.getrusage(resource.RUSAGE_CHILDREN)
    return ru.ru_utime + ru.ru_stime


CPU: dict[int, float] = {}  # id(CompletedProcess) -> its CPU seconds (with its own children)


def timed(cmd: list[str], env: dict[str, str], cwd: str) -> tuple[float, subprocess.CompletedProcess]:
    return timed_cpu(cmd, env, cwd)[::2]


def timed_cpu(cmd: list[str], env: dict[str, str], cwd: str
              ) -> tuple[float, float, subprocess.CompletedProcess]:
    """(wall s, CPU s of the child: user + system, every thread, with the processes it
    waited for: a first run's compiling child, process) of one run; the CPU seconds also
    in CPU[id(process)]."""
    c, t = _cpu(), time.perf_counter()
    p = subprocess.run(cmd, env=env, cwd=cwd, capture_output=True, text=True)
    dt, dc = time.perf_counter() - t, _cpu() - c
    CPU[id(p)] = dc
    return dt, dc, p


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
    ap.add_argument("--reference", metavar="PYTHON",
                    help="also measure the warm figures with this python's towline (another "
                         "install), alternating with this one's")
    ap.add_argument("--cold-serial", action="store_true",
                    help="also the cold runs in one process (TOWLINE_PRECOMPILE=0)")
    a = ap.parse_args()

    work = tempfile.mkdtemp(prefix="towline-bench-latency-")
    env = dict(os.environ)
    env.pop("NUMBA_CACHE_DIR", None)  # the warm runs use the install's own cache
    # every install compiles its modules' bytecode once (pip does at install; an editable
    # checkout when it may write it), as a user's would
    env.pop("PYTHONDONTWRITEBYTECODE", None)

    def commands(python: str) -> dict[str, list[str]]:
        tl = towline_exe(python)
        sim = tl + ["simulate", "--out", str(Path(work) / "run"), "--no-progress"]
        return {"floor": [python, "-c", "import numpy, numba"], "steady": tl + ["steady"],
                "simulate": sim, "implicit": sim + ["--stepper", "implicit"]}

    installs = {"": sys.executable}
    if a.reference:
        installs["ref"] = a.reference
    cases = {(who, name): cmd for who, py in installs.items()
             for name, cmd in commands(py).items()}
    floor_cmd = cases[("", "floor")]

    # warm the cache (and check the commands run), then interleave the repeats so that a load
    # change on the machine hits every figure alike
    for (who, name), cmd in cases.items():
        if name != "floor":
            _, p = timed(cmd, env, work)
            check(p, f"{who} {name}".strip())
            if name == "steady" and "stability" not in p.stdout:
                raise SystemExit("towline steady printed no stability line")
    warm: dict[tuple[str, str], list[float]] = {k: [] for k in cases}
    cpu: dict[tuple[str, str], list[float]] = {k: [] for k in cases}
    for _ in range(a.repeats):
        for key, cmd in cases.items():
            dt, dc, p = timed_cpu(cmd, env, work)
            check(p, " ".join(key).strip())
            warm[key].append(dt)
            cpu[key].append(dc)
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
                    dt, p = timed(cases[("", name.rstrip("1"))], cenv, work)
                    check(p, f"cold {name}")
                    cold[name].append(dt)
                    cold_cpu[name].append(CPU[id(p)])
                    # the CPU seconds of each child (written in its groups' markers: "CPU
                    # pid", a child's last group holding its total)
                    cold_child[name].append(second_cpu(Path(cache)))
                    kernels[name] = [ln.strip() for ln in p.stderr.splitlines()
                                     if ln.strip().startswith("kernel ")
                                     or "second process" in ln]
                finally:
                    shutil.rmtree(cache, ignore_errors=True)
            cold["floor"].append(timed(floor_cmd, env, work)[0])
    shutil.rmtree(work, ignore_errors=True)

    fmin = min(warm[("", "floor")])
    fmed = statistics.median(warm[("", "floor")])
    print(f"latency of the everyday commands ({a.repeats} warm repeats, min / median, s; "
          f"{os.cpu_count()} cores; load average {os.getloadavg()[0]:.1f} at the end)")
    if a.reference:
        print(f"  ref: {a.reference} (alternating with this install, {sys.executable})")
    for who in installs:
        f = warm[(who, "floor")]
        fc = cpu[(who, "floor")]
        w = f"{who:<3s}"
        print(f"  {w} floor  python -c 'import numpy, numba'      {min(f):6.2f} / "
              f"{statistics.median(f):6.2f}   CPU {min(fc):5.2f} / {statistics.median(fc):5.2f}")
    for name, label in (("steady", "towline steady (with stability)"),
                        ("simulate", "towline simulate (default, logs)"),
                        ("implicit", "  the same, --stepper implicit")):
        tgt = TARGETS.get(name, TARGETS["simulate"])
        for who in installs:
            t, c = warm[(who, name)], cpu[(who, name)]
            f, fc = warm[(who, "floor")], cpu[(who, "floor")]
            mn, md = min(t), statistics.median(t)
            ex, exm = mn - min(f), md - statistics.median(f)
            cx, cxm = min(c) - min(fc), statistics.median(c) - statistics.median(fc)
            ok = "ok" if ex <= tgt else "MISSED"
            print(f"  {who:<3s} warm   {label:<35s}{mn:6.2f} / {md:6.2f}   above floor "
                  f"{ex:5.2f} / {exm:5.2f}   CPU above {cx:5.2f} / {cxm:5.2f}   target <= "
                  f"{tgt:.1f}  {ok}")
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
                  f"{'':8s}target <= {COLD_TARGETS[name.rstrip('1')]:.0f} (whole run)  {ok}"
                  + (f"  (each run: {', '.join(f'{x:.2f}' for x in t)})" if len(t) > 1
                     else ""))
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
