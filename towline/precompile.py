"""A first run compiles some kernels in a second process, so that both cores work.

numba compiles one kernel at a time in a process (a global compiler lock), and a first run of
``towline steady`` or ``towline simulate`` spends most of its time compiling.  Kernels that a
command needs only later (the stability line's equilibrium and linearization after the steady
solve; the implicit stepper's block and the log encoders after the initial state) are
independent of the ones it needs first, so :func:`start` hands them to a child process
(``python -m towline.precompile GROUP...``) that compiles them, with their explicit signatures
(:data:`GROUPS`), into the same on-disk cache (towline/jit.py; numba's cache is safe for
several processes).  When the command reaches such a kernel, towline.jit waits for the child
and numba loads the kernel from the cache instead of compiling it again.  The compiled code is
the same either way (same source, same argument types).

Nothing is started with a warm cache (a marker per group in the cache folder says the group
was compiled there), with one usable core, without a cache folder in NUMBA_CACHE_DIR, on a
machine without a core to spare (load average above cores - 1: the child would only compete
with the command) unless TOWLINE_PRECOMPILE=1, or with TOWLINE_PRECOMPILE=0.  A child that fails or is slow only costs time: after waiting (at
most WAIT_LIMIT seconds) the command compiles what it still lacks itself.
"""

from __future__ import annotations

import atexit
import os
import subprocess
import sys
import time
from pathlib import Path

from towline import jit

WAIT_LIMIT = 600.0  # s: the longest a command waits for a child before compiling itself


def _groups():
    """{group: [(module, kernel, signature)]}: the kernels each group compiles, with the
    argument types the commands call them with (tests/test_precompile.py checks that a run
    compiles exactly these)."""
    from numba import types as t

    f8, i8, u1, u4, f4 = t.float64, t.int64, t.uint8, t.uint32, t.float32

    def a(dt, nd):
        return t.Array(dt, nd, "C")

    return {
        # the stability line of towline steady (lumped/equilibrium.py)
        "stability": [
            ("towline.lumped.equilibrium", "newton_equilibrium",
             (a(f8, 2), a(f8, 2), a(f8, 1), f8, f8, f8, f8, f8, i8, a(f8, 1))),
            ("towline.lumped.equilibrium", "rotating_jacobian",
             (a(f8, 2), a(f8, 2), a(f8, 1), f8, f8, f8, a(f8, 2))),
        ],
        # the implicit stepper's block (lumped/implicit.py run_block)
        "implicit": [
            ("towline.lumped.implicit", "run_block",
             (a(f8, 2), a(f8, 2), f8, i8, i8, f8, i8, a(f8, 1), a(f8, 2), a(f8, 2), f8,
              a(f8, 3), a(f8, 3), a(f8, 2), a(i8, 1), a(f8, 1), t.none)),  # no winch
        ],
        # the MCAP encoders and the .rrd cable colours (logs/_encode.py, logs/rerun_sink.py)
        "logs": [
            ("towline.logs._encode", "encode_samples",
             (a(u1, 1), a(i8, 1), a(i8, 1), a(i8, 1), a(i8, 1), a(u1, 1), a(i8, 2), a(i8, 1),
              a(i8, 1), a(f8, 3), a(u1, 2), a(u1, 2), a(f8, 2), a(u1, 2), a(u1, 2), a(u1, 2),
              a(u1, 2), a(f8, 2), a(u1, 2), f8, a(f8, 1), a(u1, 1), a(i8, 1))),
            ("towline.logs._encode", "encode_scene",
             (a(u1, 1), a(u1, 1), a(i8, 2), a(u1, 1), a(i8, 2), i8, i8, a(f8, 3), a(f8, 2), i8,
              a(u1, 2), f8, a(f8, 1))),
            ("towline.logs.rerun_sink", "_cable_kernel",
             (a(f8, 3), a(f8, 2), f8, a(u4, 1), a(f4, 4), a(u4, 2))),
        ],
    }


#: the kernels of each group, by name (module.qualname without ``towline.``), without
#: importing numba's types (what start() registers as pending)
KERNELS = {
    "stability": ("lumped.equilibrium.newton_equilibrium", "lumped.equilibrium.rotating_jacobian"),
    "implicit": ("lumped.implicit.run_block",),
    "logs": ("logs._encode.encode_samples", "logs._encode.encode_scene",
             "logs.rerun_sink._cable_kernel"),
}

_CHILDREN: list[subprocess.Popen] = []


def _marker(group: str) -> Path:
    return Path(os.environ["NUMBA_CACHE_DIR"]) / f"precompiled-{group}"


def _cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def _idle_core(cores: int) -> bool:
    """A core to spare: the load average of the last minute is at least one below the number
    of cores.  On a machine already busy the child would only compete with this process."""
    try:
        return os.getloadavg()[0] <= cores - 1.0
    except OSError:  # pragma: no cover
        return True


def enabled() -> bool:
    """Whether a second process may compile: a cache folder in NUMBA_CACHE_DIR (towline.jit's
    choice or the user's; the child inherits it, so it writes where this process reads), two
    cores or more, and TOWLINE_PRECOMPILE: unset, a core to spare (:func:`_idle_core`); 1,
    always; 0, never."""
    mode = os.environ.get("TOWLINE_PRECOMPILE", "")
    if mode == "0" or not os.environ.get("NUMBA_CACHE_DIR"):
        return False
    cores = _cores()
    return cores >= 2 and (mode == "1" or _idle_core(cores))


def start(*jobs: str) -> list[str]:
    """Compile the kernel groups of each job in a child process of its own, a job being a
    group name or names joined by '+' (compiled one after the other by one child), unless
    their markers say they are in the cache already.  Returns the groups handed over."""
    if not enabled():
        return []
    started = []
    for job in jobs:
        groups = [g for g in job.split("+") if not _marker(g).exists()]
        if not groups:
            continue
        try:
            proc = subprocess.Popen([sys.executable, "-m", "towline.precompile", *groups],
                                    stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                                    stderr=subprocess.DEVNULL, env=dict(os.environ))
        except OSError:  # pragma: no cover - cannot start a process: compile here
            continue
        if not _CHILDREN:
            atexit.register(_stop_children)
        _CHILDREN.append(proc)
        for g in groups:
            waiter = _waiter(proc, g)
            for name in KERNELS[g]:
                jit.PENDING[name] = waiter
        started += groups
    return started


def _waiter(proc: subprocess.Popen, group: str):
    def wait():
        t0 = time.perf_counter()
        marker = _marker(group)
        while not marker.exists() and proc.poll() is None:
            if time.perf_counter() - t0 > WAIT_LIMIT:
                proc.kill()
                break
            time.sleep(0.02)
        jit.waited(time.perf_counter() - t0, f"{group} kernels")
    return wait


def _stop_children() -> None:
    """At exit: a child still compiling is not needed any more (the cache stays valid: numba
    writes each entry whole)."""
    for proc in _CHILDREN:
        if proc.poll() is None:
            proc.terminate()
            try:
                proc.wait(timeout=2.0)
            except subprocess.TimeoutExpired:  # pragma: no cover
                proc.kill()


def compile_groups(groups) -> None:
    """Compile (or load from the cache) every kernel of the groups, writing each group's
    marker when it is done."""
    import importlib

    table = _groups()
    for g in groups:
        for module, name, sig in table[g]:
            getattr(importlib.import_module(module), name).compile(sig)
        # the marker holds this process's CPU seconds so far (benchmarks/bench_latency.py)
        _marker(g).write_text(f"{time.process_time():.3f}\n")


if __name__ == "__main__":
    compile_groups(sys.argv[1:])
