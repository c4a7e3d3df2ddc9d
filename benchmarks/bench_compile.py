"""Where a first run's compiling goes: each numba dispatcher's own compile time, callees excluded.

Runs one command (``towline steady`` or the default ``towline simulate``, with logs) in a new
process with an empty compile cache and everything compiled in that process
(TOWLINE_PRECOMPILE=0), listening to numba's compile events, and prints per dispatcher
(module.function): the CPU seconds of its own compilation (typing, lowering, LLVM; the
compilations of the callees it triggers are subtracted), of which inside numba's LLVM lock,
and how many specializations were compiled (more than one: the same code through the
compiler again, for another argument type).  CPU rather than wall time: on a shared machine
the wall time of the same work drifts by 2-3x with the load.

    python benchmarks/bench_compile.py steady [--top 25]
    python benchmarks/bench_compile.py simulate [--top 25]
    python benchmarks/bench_compile.py            # both
    python benchmarks/bench_compile.py --group stability   # a second process's kernels alone

(``--group``: the kernels of one of towline/precompile.py's groups, compiled with their
explicit signatures as the second process compiles them, instead of a command.)
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile

CHILD = r'''
import collections, json, sys, time
import towline.jit  # the cache folder first (NUMBA_CACHE_DIR: the parent's empty one)
from numba.core import event as ev

stack, own, llvm, count, lock = [], collections.defaultdict(float), \
    collections.defaultdict(float), collections.Counter(), []


class Compile(ev.Listener):
    def on_start(self, e):
        fn = getattr((e.data or {}).get("dispatcher"), "py_func", None)
        name = (f"{fn.__module__.removeprefix('towline.')}.{fn.__qualname__}" if fn is not None
                else "?")
        stack.append([name, time.process_time(), 0.0, 0.0])

    def on_end(self, e):
        name, t0, child, lt = stack.pop()
        dt = time.process_time() - t0
        own[name] += dt - child
        llvm[name] += lt
        count[name] += 1
        if stack:
            stack[-1][2] += dt


class Llvm(ev.Listener):
    def on_start(self, e):
        lock.append(time.process_time())

    def on_end(self, e):
        t0 = lock.pop()
        if not lock and stack:
            stack[-1][3] += time.process_time() - t0


ev.register("numba:compile", Compile())
ev.register("numba:llvm_lock", Llvm())
from towline.cli import main
try:
    argv = json.loads(sys.argv[1])
    if argv[0] == "--group":
        from towline.precompile import compile_groups
        rc = compile_groups(argv[1:]) or 0
    else:
        rc = main(argv)
except SystemExit as e:
    rc = e.code
print(json.dumps({"rc": rc, "rows": [[k, own[k], llvm[k], count[k]] for k in own]}))
'''


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("command", nargs="?", choices=("steady", "simulate"),
                    help="the command (default: both, one after the other)")
    ap.add_argument("--top", type=int, default=25, help="rows to print (default 25)")
    ap.add_argument("--group", choices=("stability", "implicit", "logs"),
                    help="compile one second-process group of towline/precompile.py instead")
    a = ap.parse_args()
    if a.group:
        report(a.group, a.top, group=True)
        return 0
    for command in ([a.command] if a.command else ["steady", "simulate"]):
        report(command, a.top)
    return 0


def report(command: str, top: int, group: bool = False) -> None:
    work = tempfile.mkdtemp(prefix="towline-bench-compile-")
    cache = os.path.join(work, "cache")
    argv = ["--group", command] if group else ["steady"] if command == "steady" else \
        ["simulate", "--out", os.path.join(work, "run"), "--no-progress"]
    env = dict(os.environ, NUMBA_CACHE_DIR=cache, TOWLINE_PRECOMPILE="0")
    try:
        p = subprocess.run([sys.executable, "-c", CHILD, json.dumps(argv)], env=env, cwd=work,
                           capture_output=True, text=True)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    if p.returncode != 0 or not p.stdout.strip():
        raise SystemExit(f"towline {command} failed: {p.stderr.strip()[-300:]}")
    d = json.loads(p.stdout.strip().splitlines()[-1])
    rows = sorted(d["rows"], key=lambda r: -r[1])
    total = sum(r[1] for r in rows)
    what = f"the {command} group" if group else f"towline {command}"
    print(f"{what}, empty cache, one process: {len(rows)} dispatchers, "
          f"{sum(r[3] for r in rows)} specializations, {total:.1f} CPU s compiling")
    print(f"  {'own CPU s':>9s}  {'LLVM':>5s}  {'x':>3s}  dispatcher")
    for name, sec, lt, n in rows[:top]:
        print(f"  {sec:9.2f}  {lt:5.2f}  {n:3d}  {name}")
    rest = rows[top:]
    if rest:
        print(f"  {sum(r[1] for r in rest):9.2f}  {sum(r[2] for r in rest):5.2f}  "
              f"{sum(r[3] for r in rest):3d}  the other {len(rest)}")


if __name__ == "__main__":
    sys.exit(main())
