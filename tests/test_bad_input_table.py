"""The bad-input table (issue 14): every class of hostile input to the command line (flags,
TOML files, checkpoints, logs) gets exactly one line on stderr naming what is wrong, its exit
code, no traceback, and nothing computed or written (no log files, no checkpoint, no JSON)."""

from __future__ import annotations

import io
import json
import os
import zipfile
from pathlib import Path

import numpy as np
import pytest

from towline.cli import main

from _scenarios import SMALL



@pytest.fixture(scope="module")
def good(tmp_path_factory):
    """A scenario file and a good checkpoint of it (20 s of the small turn entry)."""
    d = tmp_path_factory.mktemp("good")
    scen = d / "small.toml"
    scen.write_text(SMALL)
    ck = d / "ck.npz"
    cwd = os.getcwd()
    os.chdir(d)
    try:
        assert main(["simulate", "--scenario", str(scen), "--max-time", "20s", "--no-logs",
                     "--no-progress", "--checkpoint", str(ck), "--json", str(d / "s.json")]) == 1
    finally:
        os.chdir(cwd)
    return scen, ck


def _rewrite(src: Path, dst: Path, drop=(), replace=None):
    """A copy of checkpoint src with arrays dropped or replaced."""
    with np.load(src) as z:
        arrays = {k: z[k] for k in z.files if k not in drop}
    arrays.update(replace or {})
    np.savez(dst, **arrays)


def _bad_checkpoint(kind: str, ck: Path, d: Path) -> Path:
    p = d / f"{kind}.npz"
    data = ck.read_bytes()
    if kind == "empty":
        p.write_bytes(b"")
    elif kind == "text":
        p.write_text("this is a text file, not a checkpoint\n")
    elif kind == "truncated":
        p.write_bytes(data[: len(data) // 2])
    elif kind == "crc":
        # flip one byte inside the stored 'r' array (np.savez stores members uncompressed)
        with zipfile.ZipFile(io.BytesIO(data)) as zf:
            info = zf.getinfo("r.npy")
        off = info.header_offset + 30 + len(info.filename) + len(info.extra) + 200
        b = bytearray(data)
        b[off] ^= 0xFF
        p.write_bytes(bytes(b))
    elif kind == "missing":
        _rewrite(ck, p, drop=("r",))
    elif kind == "shape":
        _rewrite(ck, p, replace={"r": np.zeros((3, 3))})
    elif kind == "version":
        with np.load(ck) as z:
            info = json.loads(str(z["info"]))
        info["version"] = 99
        _rewrite(ck, p, replace={"info": np.array(json.dumps(info))})
    elif kind == "badjson":
        _rewrite(ck, p, replace={"info": np.array("{not json")})
    elif kind == "folder":
        p.mkdir()
    elif kind == "nonexistent":
        pass
    return p


CHECKPOINT_CASES = [
    ("empty", "this file is empty"),
    ("text", "not a .npz archive"),
    ("truncated", "truncated or damaged"),
    ("crc", "corrupt (CRC check failed)"),
    ("missing", "lacks the array(s) r"),
    ("shape", "array 'r' has shape (3, 3)"),
    ("version", "checkpoint version 99; this towline reads version 2"),
    ("badjson", "'info' record is not valid JSON"),
    ("folder", "not a folder"),
    ("nonexistent", "an existing checkpoint file"),
]


@pytest.mark.parametrize("kind, says", CHECKPOINT_CASES, ids=[c[0] for c in CHECKPOINT_CASES])
def test_bad_checkpoint_one_line(kind, says, good, tmp_path, capsys, monkeypatch):
    """Item 7: each damaged checkpoint: exit 2, one line naming the file and what is wrong."""
    monkeypatch.chdir(tmp_path)
    p = _bad_checkpoint(kind, good[1], tmp_path)
    rc = main(["simulate", "--restart", str(p), "--no-progress", "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    lines = [x for x in err.splitlines() if x.strip()]
    assert rc == 2, err
    assert len(lines) == 1 and "Traceback" not in err, err
    assert lines[0].startswith("towline simulate: error: --restart = ") and says in lines[0]
    assert str(p) in lines[0]
    assert not (tmp_path / "o").exists() or not any((tmp_path / "o").iterdir())
    assert not list(tmp_path.glob("o*.mcap"))  # the claimed log names were given back


def _w(tmp: Path, name: str, data: bytes) -> str:
    p = tmp / name
    p.write_bytes(data)
    return str(p)


# (argv builder, exit code, text in the one line); {scen} {ck} {tmp} are filled in
TABLE = [
    # item 6: flags a restart cannot honour, and contradictions
    ("simulate --restart {ck} -n 10", 2, "--segments = '10': expected nothing with --restart"),
    ("simulate --restart {ck} --preset fig5", 2, "--preset = 'fig5': expected nothing with"),
    ("simulate --restart {ck} --speed 7kn", 2, "--speed = '7kn': expected nothing with"),
    ("simulate --restart {ck} --set tow.speed=3kn", 2, "--set = 'tow.speed=3kn'"),
    ("simulate --restart {ck} --stepper implicit", 2, "--stepper = 'implicit'"),
    ("simulate --scenario {scen} --set tow.speed=6kn --speed 7kn", 2,
     "one value for tow.speed (--speed sets it too"),
    ("simulate --scenario {scen} --set tow.speed=6kn --set tow.speed=7kn", 2,
     "one value for tow.speed"),
    ("simulate --scenario {scen} --no-logs --out {tmp}/x", 2, "no --out with --no-logs"),
    # item 9: absurd values
    ("simulate --scenario {scen} --dt 1e9", 2, "lumped.dt = 1000000000.0: expected a step <="),
    ("simulate --scenario {scen} --dt 1e-9", 2, "give --yes to run it anyway"),
    ("simulate --scenario {scen} --output-interval 100s", 2,
     "must hold at least 8 samples"),
    ("simulate --scenario {scen} -n 1000000000", 2, "lumped.segments"),
    # item 5: the 50 kn on a 1 m radius: one revolution (0.24 s) is shorter than 8
    # samples of the default 1 s output interval, it could only "converge" falsely
    ("simulate --speed 50kn --radius 1m -n 10", 2,
     "lumped.output_interval = 1.0: expected at most 0.03053 s: leg 1's convergence window "
     "(0.2443 s, one revolution) must hold at least 8 samples"),
    ("steady --points 1000000000", 2, "steady.points = 1000000000: expected an integer from 2"),
    # item 4: outputs checked before anything is computed
    ("simulate --scenario {scen} --json /proc/towline-test/s.json", 2,
     "--json = '/proc/towline-test/s.json': expected a path in a writable folder"),
    ("simulate --scenario {scen} --json {tmp}", 2, "expected a file path, not a folder"),
    ("simulate --scenario {scen} --checkpoint /proc/towline-test/ck.npz", 2,
     "--checkpoint = '/proc/towline-test/ck.npz'"),
    ("simulate --scenario {scen} --checkpoint {tmp}/", 2, "a file path, not a folder"),
    ("simulate --scenario {scen} --out /proc/towline-test/run", 2,
     "expected a path in a writable folder"),
    # item 8: a scenario file that is not UTF-8, or not TOML
    ("simulate --scenario {latin1}", 2, "expected a UTF-8 text file (byte"),
    ("simulate --scenario {nottoml}", 2, "expected valid TOML"),
    ("simulate --scenario {tmp}", 2, "a TOML file, not a folder"),
    # item 11: the logs commands name themselves
    ("info {tmp}/none.mcap", 2, "towline info: error: cannot open"),
    ("replay {garbage}", 2, "towline replay: error: "),
    ("info {garbage}", 2, "towline info: error: "),
]


@pytest.mark.parametrize("cmd, rc, says", TABLE, ids=[t[0][:60] for t in TABLE])
def test_bad_input_table(cmd, rc, says, good, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    scen, ck = good
    inputs = tmp_path / "in"
    inputs.mkdir()
    subs = {"scen": str(scen), "ck": str(ck), "tmp": str(tmp_path),
            "latin1": _w(inputs, "l.toml", SMALL.replace('"small"', '"sm\xe5ll"')
                         .encode("latin-1")),
            "nottoml": _w(inputs, "n.toml", b"[cable\nlength = \n"),
            "garbage": _w(inputs, "g.mcap", b"not a log at all" * 4)}
    before = sorted(p for p in tmp_path.rglob("*"))
    got = main(cmd.format(**subs).split() + (["--no-progress"] if cmd.startswith("sim")
                                              else []))
    err = capsys.readouterr().err
    lines = [x for x in err.splitlines() if x.strip()]
    assert got == rc, err
    assert len(lines) == 1 and "Traceback" not in err, err
    assert says in lines[0], lines[0]
    assert sorted(p for p in tmp_path.rglob("*")) == before  # nothing written
    assert not Path("runs").exists()
