"""Where a warm everyday command spends its time above the floor, phase by phase (CPU seconds).

Runs one command in a new process with a warm compile cache and prints the CPU time
(``time.process_time``: all threads, so the sinks' writer threads count too; and
``time.thread_time``: the main thread's alone, the part no second core can take over; CPU
rather than wall because on a shared machine the wall time of the same work drifts by 2-3x
with the load), and how often each function was called, of: the floor (``import numpy, numba``, the first thing done), importing rerun (the .rrd
sink's Rerun modules, simulate only: rerun_bindings and pyarrow, or the whole SDK in an
install whose sink logs through it), and the functions below, each with its callees.  The numba
cache loads of a dispatcher land in the function that first calls it (numba's own first-use
set-up, ~0.2-0.3 s, in the very first one).  "garbage collection" is the time of Python's
collector's passes (in whichever phase they fall).  Functions are wrapped only for timing; the
command runs unchanged (the wrappers add ~10 % to the Python parts).

    python benchmarks/bench_warm_phases.py simulate [--repeats 3]   # implicit, default case
    python benchmarks/bench_warm_phases.py steady [--repeats 3]
    python benchmarks/bench_warm_phases.py simulate --reference OTHER/bin/python

Each repeat is a new process; min / median over the repeats.  The first (unmeasured) run
warms the cache.  With ``--reference`` the same phases are measured with another install's
python (e.g. a virtual environment with the code before a change), its processes
alternating with this one's, and printed beside them; a phase that install does not have
is left empty.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile

PHASES = {
    "simulate": [
        ("towline.lumped.simulate", "Simulation.__init__"),
        ("towline.lumped.simulate", "Simulation._solve_steady"),
        ("towline.logs.mcap_sink", "McapSink.open"),
        ("towline.logs.rerun_sink", "RerunSink.open"),
        ("towline.lumped.simulate", "Simulation.run"),
        ("towline.lumped.implicit", "run_block"),
        ("towline.lumped.simulate", "Simulation._block_ends"),
        ("towline.lumped.simulate", "Simulation._make_block"),
        ("towline.lumped.simulate", "Simulation._history"),
        ("towline.lumped.simulate", "Simulation._add_history"),
        ("towline.lumped.simulate", "Simulation._update"),
        ("towline.lumped.convergence", "Tracker.add"),
        ("towline.lumped.convergence", "Tracker.add_rows"),
        ("towline.lumped.convergence", "Tracker.evaluate"),
        ("towline.lumped.simulate", "Simulation._decide_block_end"),
        ("towline.lumped.convergence", "Tracker.verdict"),
        ("towline.lumped.convergence", "Tracker.classify"),
        ("towline.lumped.series", "Traces.add"),
        ("towline.lumped.simulate", "Simulation._leg_metrics"),  # an install before legs.py
        ("towline.lumped.legs", "Itinerary.finish"),
        ("towline.logs.mcap_sink", "McapSink.close"),
        ("towline.logs.rerun_sink", "RerunSink.close"),
    ],
    "steady": [
        ("towline.steady.solver", "setup"),
        ("towline.steady.solver", "solve"),
        ("towline.steady.cli", "solution_stability"),
        ("towline.lumped.equilibrium", "equilibrium"),
        ("towline.lumped.equilibrium", "linearization"),
        ("towline.lumped.equilibrium", "eigenvalues"),
        ("towline.steady.critical", "folds_near"),
    ],
}

# the child: time the phases of one command, print them as JSON on the last line of stdout
CHILD = r'''
import functools, importlib, json, sys, threading, time
T = {}  # phase -> (process CPU s, main thread CPU s)
MAIN = threading.main_thread()

def clocks():
    return time.process_time(), time.thread_time()

def add(key, c0, calls=0):
    p, m = clocks()
    a, b, n = T.get(key, (0.0, 0.0, 0))
    T[key] = (a + p - c0[0], b + m - c0[1], n + calls)

c0 = clocks()
import numpy, numba
add("floor: import numpy, numba", c0)
PH = json.loads(sys.argv[1]); CMD = json.loads(sys.argv[2])
import gc
_gc = []

def _collected(phase, info):  # Python's garbage collector, every pass after the floor
    if phase == "start":
        _gc.append(clocks())
    elif _gc:
        add("garbage collection (every pass)", _gc.pop(), 1)
gc.callbacks.append(_collected)

def wrap(modname, qual):
    obj = importlib.import_module(modname)
    *owner, name = qual.split(".")
    for p in owner:
        obj = getattr(obj, p, None)
    f = getattr(obj, name, None)
    if f is None:  # not in this install
        return
    @functools.wraps(f)
    def w(*a, **k):
        if threading.current_thread() is not MAIN:  # the sinks' threads: in "whole process"
            return f(*a, **k)
        c = clocks()
        try:
            return f(*a, **k)
        finally:
            add(qual, c, 1)
    setattr(obj, name, w)
    # modules that imported it by name
    for m in list(sys.modules.values()):
        if getattr(m, "__name__", "").startswith("towline") and getattr(m, name, None) is f:
            setattr(m, name, w)

c = clocks()
from towline import cli
add("import towline's commands", c)
if CMD[0] == "simulate":  # the .rrd sink's Rerun modules: its native module, or the whole SDK
    c = clocks()
    try:
        from towline.logs import _rrd_native
        import pyarrow, rerun_bindings
    except ImportError:
        import rerun
    add("import Rerun (the .rrd sink)", c)
for modname, qual in PH:
    importlib.import_module(modname)
for modname, qual in PH:
    wrap(modname, qual)
c = clocks()
rc = cli.main(CMD)
add("command (cli.main)", c)
T["whole process"] = (*clocks(), 0)
print(json.dumps({"rc": rc, "T": T}))
'''


def _runs(python: str, args: list[str], work: str) -> dict:
    p = subprocess.run([python, "-c", CHILD] + args, capture_output=True, text=True, cwd=work)
    if p.returncode != 0:
        raise SystemExit(f"{python} failed: "
                         f"{(p.stderr.strip().splitlines() or ['?'])[-1][:200]}")
    d = json.loads(p.stdout.strip().splitlines()[-1])
    if d["rc"] != 0:
        raise SystemExit(f"{python}: the command exited {d['rc']}")
    return d["T"]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("command", choices=sorted(PHASES))
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--reference", metavar="PYTHON",
                    help="also measure with this python's towline (another install)")
    a = ap.parse_args()
    work = tempfile.mkdtemp(prefix="towline-bench-phases-")
    cmd = (["simulate", "--stepper", "implicit", "--out", os.path.join(work, "run"),
            "--no-progress"] if a.command == "simulate" else ["steady"])
    args = [json.dumps(PHASES[a.command]), json.dumps(cmd)]
    installs = {"this": sys.executable}
    if a.reference:
        installs["ref"] = a.reference
    os.environ.pop("PYTHONDONTWRITEBYTECODE", None)  # as an install runs (benchmarks/bench_latency.py)
    runs: dict[str, list] = {k: [] for k in installs}
    for k in range(a.repeats + 1):
        for who, py in installs.items():
            t = _runs(py, args, work)
            if k:  # the first run warms the cache
                runs[who].append(t)
    print(f"towline {' '.join(cmd[:3] if a.command == 'simulate' else cmd)}: CPU seconds per "
          f"phase (each with its callees; {a.repeats} new processes, min / median; all "
          f"threads, then the main thread alone; load average {os.getloadavg()[0]:.1f})")
    if a.reference:
        print(f"  ref: {a.reference}; this: {sys.executable}")
    keys = list(runs["this"][0])
    for key in runs.get("ref", [{}])[0]:
        if key not in keys:
            keys.insert(len(keys) - 2, key)

    def fig(rs, key, col):
        v = [r[key][col] for r in rs if key in r]
        return f"{min(v):6.3f} / {statistics.median(v):6.3f}" if v else f"{'-':>15s}"

    head = "".join(f"  {who + ' all threads':>17s}  {who + ' main thread':>17s}  calls"
                   for who in installs)
    print(f"  {'':36s}{head}")
    for key in keys + ["above the floor"]:
        row = ""
        for who in installs:
            rs = runs[who]
            if key == "above the floor":
                rs = [dict(r, **{key: [w - f for w, f in zip(r["whole process"][:2],
                                                          r["floor: import numpy, numba"][:2])]})
                      for r in rs]
            n = [r[key][2] for r in rs if key in r and len(r[key]) > 2]
            row += (f"  {fig(rs, key, 0):>17s}  {fig(rs, key, 1):>17s}  "
                    f"{(str(min(n)) if n and min(n) else ''):>5s}")
        label = "above the floor (whole - floor)" if key == "above the floor" else key
        print(f"  {label:36s}{row}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
