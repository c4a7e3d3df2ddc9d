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

Sharing the work.  A group lists its entry points and, before them, the kernels they call, in
the order numba finishes compiling them in one process (callees first).  While a child runs,
every compilation of either process is *claimed* first (:class:`Claims`, a file per kernel and
signature in the cache folder): a kernel claimed by the other process is waited for and then
loaded from the cache, never compiled twice.  When the command reaches a group the child is
still compiling, it does not just wait: it takes the group's kernels nobody has claimed yet,
in the list's order, compiles them, and then waits for the ones the child holds
(:func:`compile_list`).  So both cores compile until the group is done, and the callees the
command's own kernels share with a group (the equilibrium's Jacobians and the implicit
stepper's, say) are compiled once, by whichever process gets there first.
"""

from __future__ import annotations

import atexit
import hashlib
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
    compiles exactly these), callees before their callers (the order numba finishes them in
    one process)."""
    from numba import types as t

    f8, i8, u1, u4, f4, b1 = t.float64, t.int64, t.uint8, t.uint32, t.float32, t.boolean

    def a(dt, nd):
        return t.Array(dt, nd, "C")

    a1, a2, a3, a4 = a(f8, 1), a(f8, 2), a(f8, 3), a(f8, 4)
    im, ke = "towline.lumped.implicit", "towline.lumped.kernel"
    six = t.UniTuple(a3, 6)
    # what the equilibrium (towline steady's stability line; towline simulate's initial
    # state) and the implicit stepper share: the right-hand side, the Jacobians, the block
    # solves (lumped/kernel.py, lumped/implicit.py), in the variant of a uniform current and
    # the chord drag point (kernel.variant: None, None; a line with a current profile or the
    # arc drag point compiles its own variant in the command)
    shared = [
        (ke, "_rhs", (a2, a2, a1, a2, a1, a1, t.none, t.none)),
        (im, "mass_blocks", (a2, a1, a3)),
        (im, "inv3", (a2, a2)),
        (im, "soft_jacobians",
         (a2, a2, a1, a1, a2) + (a3,) * 6 + (b1, b1, f8, t.none, t.none)),
        (im, "tension_blocks", (a2, a2, a1, a3, a3)),
        (im, "assemble_ws", (a2, a2, a1) + (a3,) * 12 + (b1, b1, f8, a4)),
        (im, "block_factor", (a3,) * 5),
        (im, "block_solve", (a3, a3, a3, a2, a2)),
        (im, "arc_update", (a2, a2, f8, a2)),
    ]
    return {
        # the stability line of towline steady (lumped/equilibrium.py: Python's Newton and
        # linearization call these)
        "stability": shared,
        # towline simulate's initial state (the same) and the implicit stepper's block
        # (lumped/implicit.py run_block)
        "implicit": shared + [
            (ke, "_set_vehicle", (a2, a2, f8, f8, a2, a2, a1)),
            (im, "_vehicle_w", (a2, a2, f8, f8, a2, a2, a1, a1, t.none)),
            (im, "weight_scale", (a1,)),
            (im, "_hermite", (f8, f8, a2, a2, a2, a2, i8, i8)),
            (im, "_project_predictor", (a2, a2, a2, f8, a2, a2, f8)),
            (im, "_newton_matrix", (a3,) * 6 + (f8,) + (a3,) * 5),
            (im, "_stage", (a2, a2, a2, a2, f8, f8, a1, a2, a2, f8, a2, a1) + (a3,) * 5
             + (a2, a1, f8, i8, six, six, a4, a2, f8, t.none, t.none, t.none)),
            (im, "block_matvec", (a3, a3, a3, a2, a2)),
            (im, "_vehicle", (a2, a2, f8, f8, a2, a2, a1)),
            (im, "run_block",
             (a2, a2, f8, i8, i8, f8, i8, a1, a2, a2, f8, a3, a3, a2, a(i8, 1), a1,
              t.none, t.none, t.none)),  # no winch, a uniform current, the chord drag point
            # the vehicle's path at the samples (lumped/simulate.py _make_block: after the
            # first block, when the command would compile it last)
            ("towline.lumped.path", "path_eval", (a2, a2, f8, a1, a2, a1, a(i8, 1))),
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


#: the entry points of each group, by name (module.qualname without ``towline.``), without
#: importing numba's types (what start() registers as pending: the command's first call of
#: one of them makes it join in, :func:`_helper`)
KERNELS = {
    # the steady state's first compiled call is the right-hand side (lumped/equilibrium.py)
    "stability": ("lumped.kernel._rhs",),
    "implicit": ("lumped.kernel._rhs", "lumped.implicit.run_block"),
    "logs": ("logs._encode.encode_samples", "logs._encode.encode_scene",
             "logs.rerun_sink._cable_kernel"),
}

_CHILDREN: list[subprocess.Popen] = []


def _marker(group: str) -> Path:
    return Path(os.environ["NUMBA_CACHE_DIR"]) / f"precompiled-{group}"


class Claims:
    """Who compiles what, while two processes compile into one cache: before numba compiles a
    kernel for a signature (towline.jit ``_TypeDispatcher.compile``), the process creates
    ``claims/<key>`` (exclusively: the first one wins; it holds its process id); when done,
    ``claims/<key>.done``.  The other process, finding the claim, waits for the ``.done`` (or
    for the holder to exit) and numba then loads the kernel from the cache.

    No deadlock: a process waits for a claim only while typing a kernel that calls the claimed
    one, and calls have no cycles, so the holder never waits for the waiter's kernels.  A
    holder that exits without finishing (killed, or a kernel that fails) only costs the
    waiter the compilation, which it then does itself."""

    def __init__(self, folder: Path, children=()):
        self.dir = folder
        self.dir.mkdir(parents=True, exist_ok=True)
        self.children = {c.pid: c for c in children}  # this process's: poll(), not kill(0)
        self.waited = 0.0  # s spent waiting for the other process's kernels

    def key(self, disp, args) -> str:
        text = f"{jit.kernel_name(disp.py_func)}{tuple(args)}"
        return hashlib.sha1(text.encode()).hexdigest()[:20]

    def state(self, disp, args) -> str:
        """'done', 'taken' (by a live process) or 'free'."""
        k = self.key(disp, args)
        if (self.dir / f"{k}.done").exists():
            return "done"
        pid = self._holder(k)
        return "taken" if pid is not None and self._alive(pid) else "free"

    def holder(self, disp, sig):
        """The process id that claimed the kernel (None: nobody)."""
        return self._holder(self.key(disp, sig))

    def _holder(self, k):
        try:
            return int((self.dir / k).read_text() or 0) or None
        except (OSError, ValueError):
            return None

    def _alive(self, pid: int) -> bool:
        if pid == os.getpid():
            return True
        proc = self.children.get(pid)
        if proc is not None:
            return proc.poll() is None
        try:
            os.kill(pid, 0)
            return True
        except ProcessLookupError:
            return False
        except OSError:  # pragma: no cover - another user's process: assume alive
            return True

    def _take(self, k: str) -> bool:
        try:
            fd = os.open(self.dir / k, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
        except FileExistsError:
            pid = self._holder(k)
            if pid is None or self._alive(pid) or pid == os.getpid():
                return False
            (self.dir / k).write_text(str(os.getpid()))  # a dead holder's claim: ours now
            return True
        with os.fdopen(fd, "w") as f:
            f.write(str(os.getpid()))
        return True

    def _wait(self, k: str) -> None:
        t0 = time.perf_counter()
        done = self.dir / f"{k}.done"
        while not done.exists():
            pid = self._holder(k)
            if pid is None or not self._alive(pid) or time.perf_counter() - t0 > WAIT_LIMIT:
                break
            time.sleep(0.01)
        self.waited += time.perf_counter() - t0

    def compile(self, disp, sig, args, compile):
        """towline.jit's hook: compile(sig) (numba's), claimed."""
        k = self.key(disp, args)
        if (self.dir / f"{k}.done").exists():
            return compile(sig)  # loads it from the cache
        if not self._take(k):
            self._wait(k)
            return compile(sig)  # loads it (or compiles it, if the holder gave up)
        try:
            return compile(sig)
        finally:
            (self.dir / f"{k}.done").write_text("")


def _claims() -> Claims:
    if jit.CLAIMS is None:
        jit.CLAIMS = Claims(Path(os.environ["NUMBA_CACHE_DIR"]) / "claims", _CHILDREN)
    return jit.CLAIMS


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
    their markers say they are in the cache already.  Returns the groups handed over.  From
    then on this process claims its compilations (:class:`Claims`)."""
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
        _claims().children[proc.pid] = proc
        for k, g in enumerate(groups):
            helper = _helper(g, groups[k + 1:])
            for name in KERNELS[g]:
                jit.PENDING[name] = helper
        started += groups
    return started


def _helper(group: str, later=()):
    """The command's part of a group the child is compiling (towline.jit calls it at the
    first call of one of the group's entry points): compile_list (with the child's later
    groups ``later`` as work to do meanwhile), then the first-run report says how long the
    command waited for the child and how many kernels the child did."""
    def run():
        claims = _claims()
        w0 = claims.waited
        by_child, n = compile_list(group, later)
        if jit._WATCH.depth == 0:  # (inside a compilation its seconds count already)
            jit.waited(claims.waited - w0, f"{group} kernels", f"{by_child} of {n}")
    return run


def _items(group: str):
    import importlib

    return [(getattr(importlib.import_module(m), n), sig) for m, n, sig in _groups()[group]]


def _claim_pass(items) -> list:
    """Compile (or load) the items no other process has claimed, in order; returns the
    others."""
    claims = jit.CLAIMS
    later = []
    for disp, sig in items:
        if claims is not None and claims.state(disp, sig) == "taken":
            later.append((disp, sig))
            continue
        disp.compile(sig)
    return later


def compile_list(group: str, later=()) -> tuple[int, int]:
    """Compile (or load from the cache) every kernel of the group in the list's order: first
    the ones no other process has claimed, then those of the groups ``later`` (needed after
    this one: work to do instead of waiting), then, waiting for them, the group's others.
    Returns (how many of the group's kernels another process compiled, how many there
    are)."""
    items = _items(group)
    rest = _claim_pass(items)
    for g in later:
        _claim_pass(_items(g))
    for disp, sig in rest:
        disp.compile(sig)
    claims = jit.CLAIMS
    if claims is None:
        return 0, len(items)
    me = os.getpid()
    return sum(1 for disp, sig in items if claims.holder(disp, sig) not in (me, None)), len(items)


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
    marker when it is done (the child's work: its compilations claimed, as the command's)."""
    _claims()
    rest = []
    for g in groups:  # first what nobody has claimed, then what the command holds
        rest += _claim_pass(_items(g))
    for disp, sig in rest:
        disp.compile(sig)
    for g in groups:
        # the marker holds this process's CPU seconds and its id (benchmarks/bench_latency.py)
        _marker(g).write_text(f"{time.process_time():.3f} {os.getpid()}\n")


if __name__ == "__main__":
    compile_groups(sys.argv[1:])
