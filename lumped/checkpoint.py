"""Checkpoint files of a lumped-mass run: write them whole or not at all, read them back
checked, with one line saying what is wrong with a file that is not a usable checkpoint.

Layout (a NumPy ``.npz``, no pickles), with ``n`` nodes (N + 1), ``k`` history samples in the
convergence window and ``m`` samples of the body's leg history:

    info        0-d str     JSON: version, system (SI), scenario, scenario_name, options
                            (lumped.model.LumpedOptions.to_dict), path, legs, start
    r, v        (n, 3) f8   node positions (m) and velocities (m/s), inertial
    step        0-d int     the global step number of the state (t = t_origin + step dt)
    t_origin    0-d f8      s;  dt: 0-d f8, s (RK4 step; implicit: the sample grid)
    k_out, block_steps, cur_leg   0-d int   steps per sample, steps per block, current leg
    h_t (k,) s, h_X (k, n, 3) m, h_br (k,) m, h_bd (k,) m, h_body (m, 3) m, h_body_t (m,) s,
    h_measure (p,)  and optional h_tt, h_dref, h_stats: the convergence history of the current
                        leg (lumped/convergence.py Tracker.to_arrays)
    tr_*        (q,)        optional: the samples' columns for the transient metrics
                            (lumped/series.py Traces.to_arrays)
    ist         (p,) f8     optional: the implicit stepper's carried state (lumped/implicit.py
                            new_state: step size, tolerance, counters, last derivative)
    line_L0     (N,) f8     optional, a run whose winch pays out or hauls in (lumped/winch.py):
                            the unstretched segment lengths of the line as it is (m); r and v
                            then hold its N + 1 nodes, the history the stream's nodes

The file is written to a temporary name beside the target and renamed over it, so an
interrupted or failed write (a second Ctrl-C, a full disk) never leaves a half-written
checkpoint where a good one was.
"""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from towline.errors import InputError, OutputError

# files without 'ist' are RK4 runs; version 2: the implicit stepper's ist has the slot S_HKINK
# (lumped/implicit.py), which shifts its last derivative: a version 1 ist would be misread
CHECKPOINT_VERSION = 2

INT_SCALARS = ("step", "k_out", "block_steps", "cur_leg")
FLOAT_SCALARS = ("t_origin", "dt")
INFO_KEYS = ("version", "system", "scenario", "options", "path", "legs")


def write_checkpoint(file: str | os.PathLike, info: dict[str, Any],
                     arrays: dict[str, np.ndarray]) -> None:
    """Write ``info`` (JSON-able) and ``arrays`` to ``file`` (.npz) atomically.  Raises
    towline.errors.OutputError (exit 74) naming the file when it cannot be written."""
    target = Path(file)
    tmp = None
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp",
                                   dir=str(target.parent))
        umask = os.umask(0)
        os.umask(umask)
        os.fchmod(fd, 0o666 & ~umask)  # as a plain open() would (mkstemp makes it 0600)
        with os.fdopen(fd, "wb") as f:
            np.savez(f, info=np.array(json.dumps(info)), **arrays)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, target)
        tmp = None
    except OSError as e:
        raise OutputError(f"{target}: writing the checkpoint failed "
                          f"({e.strerror or e})") from None
    finally:
        if tmp is not None:
            try:
                os.unlink(tmp)
            except OSError:
                pass


def _bad(file, what: str) -> InputError:
    return InputError("--restart", str(file), f"a towline checkpoint .npz file; {what}")


def read_checkpoint(file: str | os.PathLike) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """(info, arrays) of a checkpoint, checked: every array present with its shape and kind.
    Raises towline.errors.InputError (field '--restart') with one line saying what is wrong:
    missing, not a .npz (a text file, truncated, empty), corrupt (CRC), another version,
    missing or misshapen arrays."""
    import zipfile
    import zlib

    p = Path(file)
    if not p.exists():
        raise InputError("--restart", str(file), "an existing checkpoint file")
    if p.is_dir():
        raise InputError("--restart", str(file), "a checkpoint file, not a folder")
    try:
        size = p.stat().st_size
        with open(p, "rb") as f:
            head = f.read(4)
    except OSError as e:
        raise InputError("--restart", str(file),
                         f"a readable checkpoint file ({e.strerror or e})") from None
    if size == 0:
        raise _bad(file, "this file is empty")
    if head != b"PK\x03\x04":
        raise _bad(file, "this file is not one (not a .npz archive)")
    try:
        with np.load(p, allow_pickle=False) as z:
            data = {k: z[k] for k in z.files}
    except (zipfile.BadZipFile, EOFError, zlib.error) as e:
        msg = str(e)
        what = ("its data is corrupt (CRC check failed)" if "CRC" in msg else
                f"it is truncated or damaged ({type(e).__name__}: {msg})")
        raise _bad(file, what) from None
    except (OSError, ValueError) as e:
        raise _bad(file, f"it cannot be read ({e})") from None
    if "info" not in data:
        raise _bad(file, "it has no 'info' record (not written by towline simulate)")
    try:
        info = json.loads(str(data["info"]))
    except (ValueError, TypeError):
        raise _bad(file, "its 'info' record is not valid JSON") from None
    if not isinstance(info, dict):
        raise _bad(file, "its 'info' record is not a JSON object")
    ver = info.get("version")
    if ver != CHECKPOINT_VERSION:
        raise _bad(file, f"it is checkpoint version {ver!r}; this towline reads version "
                         f"{CHECKPOINT_VERSION} (continue it with the towline that wrote it)")
    missing = [k for k in INFO_KEYS if k not in info]
    if missing:
        raise _bad(file, f"its 'info' record lacks {', '.join(missing)}")
    _check_arrays(file, info, data)
    return info, data


def _check_arrays(file, info: dict[str, Any], d: dict[str, np.ndarray]) -> None:
    need = ("r", "v", *INT_SCALARS, *FLOAT_SCALARS, "h_t", "h_X", "h_br", "h_bd", "h_body",
            "h_body_t", "h_measure")
    missing = [k for k in need if k not in d]
    if missing:
        raise _bad(file, f"it lacks the array(s) {', '.join(missing)}")
    try:
        n = int(info["options"]["n_segments"]) + 1
    except (KeyError, TypeError, ValueError):
        raise _bad(file, "its options lack n_segments") from None

    def shape(key, want, kind="f"):
        a = d[key]
        ok = a.dtype.kind in (("i", "u") if kind == "i" else ("f", "i", "u"))
        if not ok or a.ndim != len(want) or any(w is not None and s != w
                                                for s, w in zip(a.shape, want)):
            wtxt = "(" + ", ".join("*" if w is None else str(w) for w in want) + ")"
            raise _bad(file, f"array '{key}' has shape {a.shape} and type {a.dtype}, not "
                             f"{'integer' if kind == 'i' else 'float'} {wtxt}")

    n_hist = n
    if "line_L0" in d:  # a winch run: the line's own nodes (the history: the stream's)
        shape("line_L0", (None,))
        n = int(d["line_L0"].shape[0]) + 1
        n_hist = None
    shape("r", (n, 3))
    shape("v", (n, 3))
    for k in INT_SCALARS:
        shape(k, (), "i")
    for k in FLOAT_SCALARS:
        shape(k, ())
    k = d["h_t"].shape[0] if d["h_t"].ndim == 1 else None
    shape("h_t", (None,))
    shape("h_X", (k, n_hist, 3))
    shape("h_br", (k,))
    shape("h_bd", (k,))
    m = d["h_body_t"].shape[0] if d["h_body_t"].ndim == 1 else None
    shape("h_body_t", (None,))
    shape("h_body", (m, 3))
    shape("h_measure", (None,))
    if "ist" in d:
        shape("ist", (None,))
    if not (np.all(np.isfinite(d["r"])) and np.all(np.isfinite(d["v"]))):
        raise _bad(file, "its state (r, v) is not finite")
    if not (float(d["dt"]) > 0.0 and np.isfinite(d["dt"]) and np.isfinite(d["t_origin"])):
        raise _bad(file, f"its time step dt = {float(d['dt'])!r} s is not a finite time > 0")
    if int(d["k_out"]) < 1 or int(d["block_steps"]) < 1 or int(d["step"]) < 0:
        raise _bad(file, "its step counters (step, k_out, block_steps) are out of range")
    if not 0 <= int(d["cur_leg"]) < max(1, len(info.get("legs") or [])):
        raise _bad(file, f"its current leg {int(d['cur_leg'])} is not one of its legs")
