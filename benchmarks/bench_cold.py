"""A first run (empty compile cache) of a command, this install against another one, their runs
alternating: wall seconds and CPU seconds, split into the command's and its second process's.

    python benchmarks/bench_cold.py steady --reference OTHER/bin/python [--repeats 2]
    python benchmarks/bench_cold.py simulate --reference OTHER/bin/python [--repeats 1]

Each run gets a fresh NUMBA_CACHE_DIR and TOWLINE_PRECOMPILE=1 (the second process always
starts; by itself a command starts it only when a core is idle).  CPU: user + system of the
command and of every process it started (``resource.getrusage(RUSAGE_CHILDREN)``); the
second processes' own CPU seconds are read from the group markers they write in the cache
folder (towline/precompile.py: "CPU-seconds pid"; a reference install whose markers hold the
seconds alone has one second process per marker), the command's part is the rest.  On a
shared machine the wall time drifts with the load by far more than the CPU time, so the CPU
seconds and their split are the figures to compare; the wall times are indicative.
"""

from __future__ import annotations

import argparse
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ARGV = {"steady": ["steady"], "simulate": ["simulate", "--no-progress", "--out", "run"]}


def second_cpu(cache: Path) -> list[float]:
    """CPU seconds of each second process, from its group markers (the last one a process
    writes holds its total)."""
    per: dict[str, float] = {}
    for f in sorted(cache.glob("precompiled-*")):
        parts = (f.read_text() or "0").split()
        pid = parts[1] if len(parts) > 1 else f.name
        per[pid] = max(per.get(pid, 0.0), float(parts[0]))
    return sorted(per.values(), reverse=True)


def cold_run(python: str, command: str) -> tuple[float, float, list[float]]:
    """(wall s, CPU s of the command and its children, [CPU s of each second process])."""
    work = tempfile.mkdtemp(prefix="towline-bench-cold-")
    env = dict(os.environ, NUMBA_CACHE_DIR=os.path.join(work, "cache"), TOWLINE_PRECOMPILE="1")
    try:
        r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        p = subprocess.run([python, "-m", "towline", *ARGV[command]], cwd=work, env=env,
                           capture_output=True, text=True)
        wall = time.perf_counter() - t0
        r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
        if p.returncode not in (0, 1):
            raise SystemExit(f"{python}: towline {command} failed: {p.stderr.strip()[-300:]}")
        cpu = (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)
        return wall, cpu, second_cpu(Path(work) / "cache")
    finally:
        shutil.rmtree(work, ignore_errors=True)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("command", choices=sorted(ARGV))
    ap.add_argument("--reference", help="another install's python, run alternately")
    ap.add_argument("--repeats", type=int, default=1)
    a = ap.parse_args()
    pythons = [("this", sys.executable)] + ([("ref", a.reference)] if a.reference else [])
    print(f"cold towline {a.command} (empty cache, TOWLINE_PRECOMPILE=1); seconds")
    print(f"  {'install':<5s} {'wall':>7s} {'CPU':>7s} {'command':>8s}  second processes  "
          f"load")
    for _ in range(a.repeats):
        for label, py in pythons:
            wall, cpu, second = cold_run(py, a.command)
            sec = " + ".join(f"{c:.2f}" for c in second) or "-"
            print(f"  {label:<5s} {wall:7.2f} {cpu:7.2f} {cpu - sum(second):8.2f}  "
                  f"{sec:<16s}  {os.getloadavg()[0]:.1f}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
