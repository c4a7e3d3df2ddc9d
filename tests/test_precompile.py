"""A first run hands kernels to a second process (towline/precompile.py): the signatures it
compiles are the ones the commands call, the two processes claim their compilations (a kernel
the other claimed is waited for, and the wait counts as compile time), nothing starts with a
warm cache or when switched off, and a cold command gives the same output with and without
the second process, no kernel compiled by both."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from towline import jit
from towline import precompile as PC
from towline.cli import main


def _sigs(module, name):
    import importlib

    return [tuple(s) for s in getattr(importlib.import_module(module), name).signatures]


def test_groups_are_the_signatures_the_commands_compile(tmp_path, monkeypatch, capsys):
    """Run the commands (MCAP and .rrd logs, the implicit default, the stability line): each
    group kernel was called with exactly the signature the child compiles -- were they to
    drift apart, the command would compile the kernel again itself."""
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("TOWLINE_PRECOMPILE", "0")  # the commands here compile (or load) all
    assert main(["steady"]) == 0
    assert main(["simulate", "-n", "8", "--max-time", "30s", "--no-progress",
                 "--out", str(tmp_path / "run")]) in (0, 1)
    capsys.readouterr()
    groups = PC._groups()
    assert set(groups) == set(PC.KERNELS)
    for g, kernels in groups.items():
        names = [f"{m.removeprefix('towline.')}.{n}" for m, n, _ in kernels]
        assert set(PC.KERNELS[g]) <= set(names) and len(set(names)) == len(names)
        for module, name, sig in kernels:
            if f"{module.removeprefix('towline.')}.{name}" in PC.KERNELS[g]:
                # an entry point (called from Python: loaded or compiled, so it has its
                # signature even with a warm cache; callees: the slow test below)
                assert sig in _sigs(module, name), (g, name, _sigs(module, name))


CALLEES = r"""
import importlib, sys
from towline import precompile as PC
from towline.cli import main
assert main(["steady"]) == 0
assert main(["simulate", "-n", "8", "--max-time", "30s", "--no-progress", "--out", sys.argv[1]]) in (0, 1)
for g, kernels in PC._groups().items():
    for module, name, sig in kernels:
        sigs = [tuple(s) for s in getattr(importlib.import_module(module), name).signatures]
        print("OK" if sig in sigs else "MISSING", g, name, sigs)
"""


@pytest.mark.slow
def test_group_callees_are_the_signatures_the_commands_compile(tmp_path):
    """With an empty cache (every callee compiled, so it has its signatures): each callee a
    group lists was compiled by the commands with exactly the listed signature (a callee
    listed with another signature would be compiled twice)."""
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "cache"), TOWLINE_PRECOMPILE="0")
    p = subprocess.run([sys.executable, "-c", CALLEES, str(tmp_path / "run")], cwd=tmp_path,
                       env=env, capture_output=True, text=True, timeout=1200)
    assert p.returncode == 0, p.stderr[-2000:]
    rows = [ln for ln in p.stdout.splitlines() if ln.startswith(("OK", "MISSING"))]
    assert len(rows) == sum(len(k) for k in PC._groups().values())
    assert all(ln.startswith("OK") for ln in rows), [ln for ln in rows if "MISSING" in ln]


def test_nothing_starts_when_switched_off_or_warm(tmp_path, monkeypatch):
    # an in-process command of an earlier test, on a cold cache (a fresh clone's run), may have
    # left the kernels it never called pending: this test sees only what its own start() adds
    monkeypatch.setattr(jit, "PENDING", {})
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    monkeypatch.setenv("TOWLINE_PRECOMPILE", "0")
    assert not PC.enabled() and PC.start("stability") == []
    monkeypatch.setenv("TOWLINE_PRECOMPILE", "1")
    monkeypatch.setattr(PC, "_cores", lambda: 1)
    assert not PC.enabled()
    monkeypatch.setattr(PC, "_cores", lambda: 2)
    assert PC.enabled()
    monkeypatch.delenv("TOWLINE_PRECOMPILE")  # automatic: only with a core to spare
    monkeypatch.setattr(os, "getloadavg", lambda: (1.8, 1.0, 1.0))
    assert not PC.enabled()
    monkeypatch.setattr(os, "getloadavg", lambda: (0.6, 1.0, 1.0))
    assert PC.enabled()
    monkeypatch.setenv("TOWLINE_PRECOMPILE", "1")
    for g in PC.KERNELS:  # every group's marker: the cache has them
        PC._marker(g).write_text("")
    assert PC.start("stability", "implicit+logs") == []
    assert not jit.PENDING


def test_a_claimed_kernel_is_waited_for(tmp_path, monkeypatch):
    """A kernel another live process claimed is waited for until that process marks it done
    (or exits without), and the wait is counted (the command's helper reports it as compile
    time: compile_seconds, which --json reports)."""
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    claims = PC.Claims(tmp_path / "claims")
    disp = jit.njit(lambda x: x + 1.0)
    done = claims.dir / f"{claims.key(disp, (jit._types.float64,))}.done"
    child = subprocess.Popen([sys.executable, "-c",
                              f"import time; time.sleep(0.5); open({str(done)!r}, 'w')"])
    k = claims.key(disp, (jit._types.float64,))
    (claims.dir / k).write_text(str(child.pid))
    claims.children[child.pid] = child
    assert claims.state(disp, (jit._types.float64,)) == "taken"
    assert not claims._take(k)
    claims._wait(k)
    assert done.exists() and claims.waited >= 0.3
    assert claims.state(disp, (jit._types.float64,)) == "done"
    child.wait()
    quick = subprocess.Popen([sys.executable, "-c", "pass"])  # exits, never done
    k2 = claims.key(disp, (jit._types.int64,))
    (claims.dir / k2).write_text(str(quick.pid))
    claims.children[quick.pid] = quick
    quick.wait()
    claims._wait(k2)  # returns: the holder is gone, this process compiles it itself
    assert claims.state(disp, (jit._types.int64,)) == "free" and claims._take(k2)
    c0 = jit.compile_seconds()
    jit.waited(0.4, "test kernels", "1 of 2")
    assert jit.compile_seconds() - c0 == pytest.approx(0.4)


def test_claimed_compile_marks_done(tmp_path, monkeypatch):
    """With claims on (a child started), a compilation claims its kernel and marks it done;
    the kernel runs as without."""
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    monkeypatch.setattr(jit, "CLAIMS", PC.Claims(tmp_path / "claims"))
    disp = jit.njit(cache=False)(lambda x: 2.0 * x)
    assert disp(3.0) == 6.0
    k = jit.CLAIMS.key(disp, (jit._types.float64,))
    assert (tmp_path / "claims" / k).read_text() == str(os.getpid())
    assert jit.CLAIMS.state(disp, (jit._types.float64,)) == "done"


@pytest.mark.slow
def test_cold_steady_same_output_with_a_second_process(tmp_path):
    """towline steady from an empty cache, with and without the second process: the same
    stdout; with it, the stability kernels came from the child (its marker, and the first-run
    report says so)."""
    import importlib
    import re

    out = {}
    for flag in ("0", "1"):
        cache = tmp_path / f"cache{flag}"
        env = dict(os.environ, NUMBA_CACHE_DIR=str(cache), TOWLINE_PRECOMPILE=flag)  # 1: always
        p = subprocess.Popen([sys.executable, "-m", "towline", "steady"], cwd=tmp_path,
                             env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        stdout, stderr = p.communicate(timeout=900)
        assert p.returncode == 0, stderr
        out[flag] = (stdout.splitlines(), stderr, p.pid)
        assert (cache / "precompiled-stability").exists() == (flag == "1")
    strip = [ln for ln in out["0"][0] if "ms" not in ln]  # the solver line has its time
    assert strip == [ln for ln in out["1"][0] if "ms" not in ln]
    assert re.search(r"stability kernels: \d+ of \d+ compiled by a second process", out["1"][1])
    # the work was shared, never done twice: no kernel the child claimed was compiled by the
    # command (its report names every kernel it compiled)
    claims = PC.Claims(tmp_path / "cache1" / "claims")
    mine = set(re.findall(r"kernel \d+: (\S+) compiled", out["1"][1]))
    theirs = set()
    for module, name, sig in PC._groups()["stability"]:
        disp = getattr(importlib.import_module(module), name)
        assert claims.state(disp, sig) == "done"
        if claims.holder(disp, sig) != out["1"][2]:
            theirs.add(jit.kernel_name(disp.py_func))
    assert theirs and not (mine & theirs)
