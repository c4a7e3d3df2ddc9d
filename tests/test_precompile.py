"""A first run hands kernels to a second process (towline/precompile.py): the signatures it
compiles are the ones the commands call, a command waits for the child and counts the wait as
compile time, nothing starts with a warm cache or when switched off, and a cold command gives
the same output with and without the second process."""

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
        assert [f"{m.removeprefix('towline.')}.{n}" for m, n, _ in kernels] == \
            list(PC.KERNELS[g])
        for module, name, sig in kernels:
            assert sig in _sigs(module, name), (g, name, _sigs(module, name))


def test_nothing_starts_when_switched_off_or_warm(tmp_path, monkeypatch):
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


def test_waiting_for_the_child_counts_as_compiling(tmp_path, monkeypatch):
    """A waiter returns when the child writes the group's marker (or exits), and the wait is
    compile time (compile_seconds, which --json reports)."""
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    marker = PC._marker("implicit")
    child = subprocess.Popen([sys.executable, "-c",
                              f"import time; time.sleep(0.5); open({str(marker)!r}, 'w')"])
    c0 = jit.compile_seconds()
    PC._waiter(child, "implicit")()
    assert marker.exists()
    assert jit.compile_seconds() - c0 >= 0.3
    child.wait()
    quick = subprocess.Popen([sys.executable, "-c", "pass"])  # exits without a marker
    PC._waiter(quick, "logs")()  # returns: the command compiles the kernels itself
    assert quick.poll() is not None and not PC._marker("logs").exists()


@pytest.mark.slow
def test_cold_steady_same_output_with_a_second_process(tmp_path):
    """towline steady from an empty cache, with and without the second process: the same
    stdout; with it, the stability kernels came from the child (its marker, and the first-run
    report says so)."""
    out = {}
    for flag in ("0", "1"):
        cache = tmp_path / f"cache{flag}"
        env = dict(os.environ, NUMBA_CACHE_DIR=str(cache), TOWLINE_PRECOMPILE=flag)  # 1: always
        p = subprocess.run([sys.executable, "-m", "towline", "steady"], cwd=tmp_path, env=env,
                           capture_output=True, text=True, timeout=900)
        assert p.returncode == 0, p.stderr
        out[flag] = (p.stdout.splitlines(), p.stderr)
        assert (cache / "precompiled-stability").exists() == (flag == "1")
    strip = [ln for ln in out["0"][0] if "ms" not in ln]  # the solver line has its time
    assert strip == [ln for ln in out["1"][0] if "ms" not in ln]
    assert "stability kernels: compiled by a second process" in out["1"][1]
    assert "newton_equilibrium" not in out["1"][1]
