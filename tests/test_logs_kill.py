"""A run killed with SIGKILL leaves recoverable files; one stopped by Ctrl-C leaves finished ones."""

from __future__ import annotations

import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from towline.logs._decimate import DEFAULT_DISPLAY_INTERVAL_S, slot_starts
from towline.logs.cli import rrd_summary
from towline.logs.mcap_reader import read_mcap
from towline.logs.synthetic import synthetic_blocks
from towline.lumped.stream import concat_blocks

from _logs_helpers import REPO, assert_blocks_identical, quiet_env, rerun_cli

pytestmark = pytest.mark.skipif(sys.platform == "win32", reason="POSIX signals")


def _start(tmp_path: Path, interval=0.05, pause=0.25):
    home = tmp_path / "home"
    p = subprocess.Popen([sys.executable, str(REPO / "tests" / "_logs_writer_child.py"),
                          str(tmp_path / "run"), str(interval), str(pause)],
                         env=quiet_env(home), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                         text=True)
    return p, home


def _lines(p, count, timeout=60.0):
    out, t0 = [], time.monotonic()
    while len(out) < count:
        line = p.stdout.readline()
        assert line, p.stderr.read()
        out.append(line.split())
        assert time.monotonic() - t0 < timeout
    return out


def test_sigkill_loses_at_most_the_last_flush_interval(tmp_path):
    p, home = _start(tmp_path)
    try:
        lines = _lines(p, 4)
    finally:
        p.kill()
        p.wait(timeout=30)
    assert p.returncode == -signal.SIGKILL
    handed, mcap_flushed, rrd_flushed = map(int, lines[-1])
    assert mcap_flushed == handed == 80  # the flusher had written every block handed over

    c = read_mcap(tmp_path / "run.mcap")
    assert not c.finished
    assert c.n_samples >= mcap_flushed
    # what was recovered is exactly what the run produced (a prefix of the stream)
    ref = concat_blocks(list(synthetic_blocks(n_samples=c.n_samples, block_size=20,
                                              n_nodes=21)))
    assert_blocks_identical(ref, c.block)
    assert f"recovered {c.n_samples} samples" in c.recovery_note()

    s = rrd_summary(tmp_path / "run.rrd", recover_to=tmp_path / "rec.rrd")
    assert s["rows"]["/world/cable"] >= rrd_flushed >= 80
    # the killed .rrd on its own (logs/rrd_reader.py, not through the .mcap): the samples it
    # holds, the run's own numbers
    from towline.logs.rrd_reader import read_rrd
    from towline.lumped.series import derive

    r = read_rrd(tmp_path / "run.rrd")
    assert not r.finished and r.n_samples >= rrd_flushed
    want = derive(concat_blocks(list(synthetic_blocks(n_samples=r.n_samples, block_size=20,
                                                      n_nodes=21))))
    for k, v in want.items():
        np.testing.assert_array_equal(r.columns[k], v, err_msg=k)
    assert not any(home.rglob("*")) if home.exists() else True


def test_sigint_leaves_valid_finished_files(tmp_path):
    p, home = _start(tmp_path)
    _lines(p, 3)
    p.send_signal(signal.SIGINT)
    out, err = p.communicate(timeout=60)
    assert p.returncode == 0, err
    assert "closed interrupted" in out
    c = read_mcap(tmp_path / "run.mcap")
    assert c.finished and not c.problems and c.status["reason"] == "interrupted"
    assert c.n_samples == int(c.status["n_samples"]) >= 60
    r = rerun_cli(["rrd", "verify", str(tmp_path / "run.rrd")], home)
    assert r.returncode == 0, r.stdout + r.stderr
    s = rrd_summary(tmp_path / "run.rrd")
    assert not s["recovered"] and s["rows"]["/world/cable"] == c.n_samples


def test_ctrl_c_during_a_real_run_finishes_both_files(tmp_path):
    """`towline simulate` (the simulator's thread plus the sinks' writer threads) stopped by
    Ctrl-C part way: exit 130, both files finished, every sample handed over is in them."""
    home = tmp_path / "home"
    home.mkdir()
    p = subprocess.Popen(
        [sys.executable, "-m", "towline.cli", "simulate", "--max-time", "20000",
         "--output-interval", "0.02", "--out", str(tmp_path / "run"), "--no-progress"],
        env=quiet_env(home), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        cwd=tmp_path)
    mcap = tmp_path / "run.mcap"
    t0 = time.monotonic()
    while (not mcap.exists() or mcap.stat().st_size < 8_000_000) and p.poll() is None \
            and time.monotonic() - t0 < 120:
        time.sleep(0.05)
    assert p.poll() is None, "the run ended before it could be interrupted"
    p.send_signal(signal.SIGINT)
    out, err = p.communicate(timeout=120)
    assert p.returncode == 130, err
    assert "Traceback" not in err
    c = read_mcap(mcap)
    assert c.finished and not c.problems and c.status["reason"] == "interrupted"
    assert c.n_samples == int(c.status["n_samples"]) > 2000
    assert (c.block.t[1:] > c.block.t[:-1]).all()  # no sample written twice
    s = rrd_summary(tmp_path / "run.rrd")
    assert not s["recovered"] and s["rows"]["/world/body"] == c.n_samples
    # the cable is drawn once per display interval (0.1 s by default) and at the last sample
    drawn = slot_starts(c.block.t, -np.inf, DEFAULT_DISPLAY_INTERVAL_S)
    assert s["rows"]["/world/cable"] == len(drawn) + (drawn[-1] != c.n_samples - 1)
