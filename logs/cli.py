"""Command-line glue of the logs package: ``towline replay`` and ``towline info``, and the sink
factory the ``simulate`` command calls.

towline/cli.py wires these in::

    from towline.logs.cli import add_subcommands, open_sinks, check_writable
    add_subcommands(subparsers)            # adds 'replay' and 'info'; each sets args.func
    ...
    rc = args.func(args)                   # handlers return the exit code (0 ok, 2 error)

Handlers never let a traceback out: unreadable files give one line on stderr and exit 2.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
from pathlib import Path

from towline.errors import InputError, TowlineError

from .errors import LogError

MCAP_MAGIC = b"\x89MCAP0\r\n"
RRD_MAGIC = b"RRF2"


# ---------------------------------------------------------------------------- sinks


def _paths(out: str | os.PathLike, name: str) -> Path:
    """Output prefix (no suffix) for a directory or a prefix (a given .mcap/.rrd suffix is
    dropped)."""
    p = Path(out)
    if p.is_dir() or str(out).endswith(os.sep):
        return p / name
    if p.suffix in (".mcap", ".rrd"):
        return p.with_suffix("")
    return p


def check_writable(path: str | os.PathLike, *, name: str = "run",
                   suffixes: tuple[str, ...] = (".mcap", ".rrd")) -> Path:
    """Refuse, before a run starts, an output path where the log files cannot be written.

    ``path`` is a directory (files ``<path>/<name>.mcap`` and ``.rrd``) or a prefix
    (``<path>.mcap``, ``<path>.rrd``).  Returns the prefix.  Raises
    :class:`towline.errors.InputError` naming the path and what is needed."""
    prefix = _paths(path, name)
    folder = prefix.parent
    # the nearest existing ancestor must be a writable folder (missing folders are created)
    anc = folder
    while not anc.exists():
        if anc.parent == anc:
            break
        anc = anc.parent
    if not anc.is_dir():
        raise InputError("output", str(path), f"a path under a folder ({anc} is not a folder)")
    if not os.access(anc, os.W_OK | os.X_OK):
        raise InputError("output", str(path), f"a path in a writable folder ({anc} is not "
                                              "writable)")
    # a real probe: permission bits can lie (root, read-only mounts, ACLs)
    probe = anc / f".{prefix.name}.towline-probe-{os.getpid()}"
    try:
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as e:
        raise InputError("output", str(path),
                         f"a path in a writable folder ({e.strerror or e})") from None
    for suffix in suffixes:
        f = _with(prefix, suffix)
        if f.is_dir():
            raise InputError("output", str(f), "a file path, not a folder")
        if f.exists() and not os.access(f, os.W_OK):
            raise InputError("output", str(f), "a file that can be overwritten")
    return prefix


def _with(prefix: Path, suffix: str) -> Path:
    return prefix.parent / (prefix.name + suffix)


def open_sinks(out_dir_or_prefix: str | os.PathLike, *, mcap: bool = True, rrd: bool = True,
               flush_interval_s: float = 2.0, scene_interval_s: float = 10.0,
               tension_scale: float | None = None, name: str = "run",
               display_interval_s: float | None = None,
               rrd_cable_interval_s: float | None = None) -> list:
    """The sinks for one ``towline simulate`` run: an MCAP file and a Rerun recording at
    ``<prefix>.mcap`` / ``<prefix>.rrd`` (see :func:`check_writable` for the prefix).

    flush_interval_s: wall-clock seconds between forced flush + fsync (a killed run loses at
                      most about this much);
    scene_interval_s: simulation seconds between foxglove.SceneUpdate cable lines in the MCAP
                      (never less than the display interval: the JSON line costs ~0.1 ms);
    tension_scale:    N at the red end of the tension colours (default: 1.25 x the largest
                      tension of the first block, rounded up to 1/2/5 x 10^k);
    display_interval_s: the display channels (the MCAP point cloud, the .rrd cable) at most once
                      per this much simulated time and at the last sample (logs._decimate;
                      default 0.1 s, 0 = every sample); the state channel, the transforms and
                      the plots keep every sample;
    rrd_cable_interval_s: the .rrd cable's own interval, if given (the older, narrower form of
                      display_interval_s).
    Raises InputError for an unwritable path (before anything is created)."""
    from ._decimate import DEFAULT_DISPLAY_INTERVAL_S, check_interval
    from .mcap_sink import McapSink
    from .rerun_sink import RerunSink

    disp = check_interval(DEFAULT_DISPLAY_INTERVAL_S if display_interval_s is None
                          else display_interval_s, "display_interval_s")
    cable = disp if rrd_cable_interval_s is None else check_interval(
        rrd_cable_interval_s, "rrd_cable_interval_s")
    prefix = check_writable(out_dir_or_prefix, name=name)
    sinks: list = []
    if mcap:
        sinks.append(McapSink(_with(prefix, ".mcap"), flush_interval_s=flush_interval_s,
                              scene_interval_s=max(scene_interval_s, disp),
                              tension_scale=tension_scale, display_interval_s=disp))
    if rrd:
        sinks.append(RerunSink(_with(prefix, ".rrd"), flush_interval_s=flush_interval_s,
                               tension_scale=tension_scale, cable_interval_s=cable))
    return sinks


# ---------------------------------------------------------------------------- subcommands


def add_subcommands(subparsers) -> None:
    """Add ``replay`` and ``info`` to an argparse subparsers object (``parser.add_subparsers()``).
    Each sets ``func`` (handler taking the parsed args, returning an exit code)."""
    p = subparsers.add_parser(
        "replay", help="open a run's log in the Rerun viewer (an .mcap is rebuilt to .rrd)",
        description="FILE.mcap: rebuild the Rerun recording beside it (FILE.rrd) and open it; "
                    "FILE.rrd: open it.  With no display, prints where the file is and how to "
                    "open it.")
    p.add_argument("file", help="a towline .mcap or .rrd file")
    p.add_argument("-o", "--output", help="where to write the rebuilt .rrd (default: beside)")
    p.add_argument("--no-viewer", action="store_true", help="only (re)build, do not open")
    p.set_defaults(func=cmd_replay)
    q = subparsers.add_parser("info", help="print what a log file holds",
                              description="Summarise a towline .mcap or .rrd file: run, "
                                          "samples, time span, channels or entities.")
    q.add_argument("file", help="a towline .mcap or .rrd file")
    q.set_defaults(func=cmd_info)


#: towline/cli.py calls ``register(subparsers)`` on every package's cli module.
register = add_subcommands


def _kind(path: Path) -> str:
    try:
        with open(path, "rb") as f:
            head = f.read(8)
    except OSError as e:
        raise LogError(f"cannot open {path}: {e.strerror or e}") from None
    if head.startswith(MCAP_MAGIC):
        return "mcap"
    if head.startswith(RRD_MAGIC):
        return "rrd"
    if path.suffix in (".mcap", ".rrd"):
        raise LogError(f"{path} is not a valid {path.suffix[1:].upper()} file "
                       f"({'empty' if not head else 'wrong magic bytes'})")
    raise LogError(f"{path} is neither an MCAP nor a Rerun (.rrd) file")


def _guard(fn):
    """Run a handler: one-line errors prefixed ``towline <command>:``, exit codes 0 / 2 (bad
    input) / 74 (an output that could not be written) / 130 / 143, never a traceback."""
    from towline.errors import EXIT_SIGINT, EXIT_SIGTERM
    from towline.signals import Terminated

    cmd = "towline " + fn.__name__.removeprefix("cmd_")

    def run(args) -> int:
        try:
            return fn(args)
        except TowlineError as e:
            print(f"{cmd}: error: {e}", file=sys.stderr)
            return e.exit_code
        except Terminated:
            print(f"{cmd}: terminated (SIGTERM)", file=sys.stderr)
            return EXIT_SIGTERM
        except KeyboardInterrupt:
            print(f"{cmd}: interrupted", file=sys.stderr)
            return EXIT_SIGINT
        except Exception as e:  # a reader library choking on a damaged file
            print(f"{cmd}: error: cannot read {getattr(args, 'file', '?')}: "
                  f"{type(e).__name__}: {e}", file=sys.stderr)
            return 2

    run.__name__ = fn.__name__
    run.__doc__ = fn.__doc__
    return run


def repair_rrd(path: Path, dst: Path) -> int | None:
    """Copy the complete frames of an .rrd cut short (killed writer) to ``dst``; returns how
    many were kept, or None when the file's framing is not recognised.  Layout (Rerun 0.41): a
    12-byte stream header ('RRF2', version, options), then frames of (kind u64, length u64,
    payload); kind 0 ends the stream."""
    import struct

    data = path.read_bytes()
    if not data.startswith(RRD_MAGIC) or len(data) < 12:
        return None
    pos, n = 12, 0
    while pos + 16 <= len(data):
        kind, ln = struct.unpack_from("<QQ", data, pos)
        if kind == 0 or pos + 16 + ln > len(data):
            break
        pos += 16 + ln
        n += 1
    dst.write_bytes(data[:pos])
    return n


def _rrd_scan(path: Path) -> dict:
    import warnings

    from rerun.chunk import RrdReader

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # "no footer" (legacy layout) is reported by us
        reader = RrdReader(path)
        recs = reader.recordings()
        bps = reader.blueprints()
        rows: dict[str, int] = {}
        t0, t1 = float("inf"), float("-inf")
        for ch in reader.stream():
            if ch.is_static:
                rows.setdefault(ch.entity_path, 0)
                continue
            rows[ch.entity_path] = rows.get(ch.entity_path, 0) + ch.num_rows
            rb = ch.to_record_batch()
            if "sim_time" in rb.schema.names and ch.num_rows:
                col = rb.column("sim_time").cast("int64").to_numpy()
                t0, t1 = min(t0, col.min() / 1e9), max(t1, col.max() / 1e9)
    return {"recordings": recs, "blueprints": bps, "rows": rows, "t": (t0, t1),
            "path": path, "recovered": False}


def rrd_summary(path: Path, *, recover_to: Path | None = None) -> dict:
    """Entities and row counts of an .rrd (Rerun's own reader), sim_time span.  A file cut
    short is repaired into ``recover_to`` (default: a temporary file) and summarised from
    there, with ``recovered`` True."""
    try:
        s = _rrd_scan(path)
    except Exception as e:
        import tempfile

        dst = recover_to or Path(tempfile.mkdtemp(prefix="towline-rrd-")) / path.name
        try:
            n = repair_rrd(path, dst)
            s = _rrd_scan(dst) if n else None
        except Exception:
            s = None
        if s is None:
            raise LogError(f"{path} is not a readable Rerun recording ({e})") from None
        s["recovered"] = True
        s["path"] = dst
        s["note"] = (f"{path} was cut short ({e}); kept its {n} complete frames"
                     + (f" in {dst}" if recover_to else ""))
    if not s["recordings"]:
        raise LogError(f"{path} holds no Rerun recording")
    return s


@_guard
def cmd_info(args) -> int:
    """``towline info FILE``: print what a log holds."""
    path = Path(args.file)
    if _kind(path) == "mcap":
        from .mcap_reader import read_mcap

        c = read_mcap(path)
        print(c.describe())
        if not c.finished:
            print(f"warning: {c.recovery_note()}", file=sys.stderr)
        return 0
    s = rrd_summary(path)
    if s["recovered"]:
        print(f"warning: {s['note']}", file=sys.stderr)
    t0, t1 = s["t"]
    print(f"{path}: Rerun recording (.rrd), {len(s['recordings'])} recording(s), "
          f"{len(s['blueprints'])} blueprint(s)")
    if t1 >= t0:
        print(f"  sim_time: {t0:g} .. {t1:g} s")
    print("  entities (rows over time; 0 = static only):")
    for ent, n in sorted(s["rows"].items()):
        print(f"    {ent:<28} {n}")
    return 0


def has_display() -> bool:
    if sys.platform in ("darwin", "win32"):
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def rerun_exe() -> list[str]:
    """The command that runs the Rerun viewer of the installed rerun-sdk."""
    exe = shutil.which("rerun") or str(Path(sys.executable).with_name("rerun"))
    if not Path(exe).exists():
        return [sys.executable, "-m", "rerun_cli"]
    return [exe]


def viewer_command(path: Path) -> list[str]:
    return rerun_exe() + [str(path)]


def viewer_env() -> dict[str, str]:
    """Environment for the viewer: Rerun 0.41 sends no usage analytics when ``CI`` is set
    (besides ``rerun analytics disable``), so opening a log never talks to the network."""
    env = dict(os.environ)
    env.setdefault("CI", "1")
    return env


def open_viewer(path: Path, *, no_viewer: bool = False) -> None:
    if no_viewer or os.environ.get("TOWLINE_NO_VIEWER") or not has_display():
        why = "" if no_viewer or os.environ.get("TOWLINE_NO_VIEWER") else "no display found; "
        print(f"{why}the Rerun recording is {path}\n"
              f"open it with:  rerun {path}   (on a machine with a display; the Rerun viewer "
              f"comes with `pip install rerun-sdk==0.41.0`)")
        return
    subprocess.Popen(viewer_command(path), env=viewer_env(), start_new_session=True,
                     stdin=subprocess.DEVNULL)
    print(f"opened {path} in the Rerun viewer")


def rebuild_rrd(src, dst: Path, *, progress: bool = True):
    """Write the Rerun recording of a run read from MCAP (a LogContents) to ``dst``."""
    import json

    import numpy as np

    from towline.lumped.stream import RunStatus, SampleBlock

    from .rerun_sink import RerunSink

    b = src.block
    scale = None
    if src.status and src.status.get("tension_scale_N"):
        try:
            scale = float(src.status["tension_scale_N"])
        except ValueError:
            scale = None
    if scale is None or not np.isfinite(scale):
        from .schemas import nice_scale
        scale = nice_scale(1.25 * float(np.nanmax(b.tension)))
    meta = src.meta
    if meta is None:
        from towline.lumped.stream import RunMeta
        meta = RunMeta(scenario={}, model_options={}, solver={}, version="?",
                       n_nodes=b.r.shape[1])
    sink = RerunSink(dst, tension_scale=scale, flush_interval_s=3600.0)
    sink.open(meta)
    reason = "recovered"
    try:
        step = 500
        starts = range(0, len(b), step)
        try:
            from tqdm import tqdm
            starts = tqdm(starts, desc="rebuilding .rrd", unit="blk", disable=not progress,
                          leave=False)
        except ImportError:  # pragma: no cover
            pass
        names = SampleBlock.__dataclass_fields__.keys()
        for s in starts:
            sink.write(SampleBlock(**{k: getattr(b, k)[s:s + step] for k in names}))
        reason = (src.status or {}).get("reason", "finished" if src.finished else "recovered")
    finally:
        legs = (src.status or {}).get("legs")
        sink.close(RunStatus(reason=reason, message="rebuilt from MCAP by towline replay",
                             t_end=float(b.t[-1]), n_samples=len(b),
                             legs=None if legs is None else json.loads(legs)))
    return dst


@_guard
def cmd_replay(args) -> int:
    """``towline replay FILE``: (re)build the .rrd of an .mcap and open it in the viewer."""
    path = Path(args.file)
    kind = _kind(path)
    if kind == "rrd":
        # refuses a damaged file with a clear message; a cut-short one is repaired beside it
        s = rrd_summary(path, recover_to=path.with_name(path.stem + ".recovered.rrd"))
        if s["recovered"]:
            print(f"warning: {s['note']}", file=sys.stderr)
        open_viewer(s["path"], no_viewer=getattr(args, "no_viewer", False))
        return 0
    from .mcap_reader import read_mcap

    c = read_mcap(path)
    if not c.finished:
        print(f"warning: {c.recovery_note()}", file=sys.stderr)
    if c.block is None:
        raise LogError(f"{path} holds no complete sample to replay")
    dst = Path(args.output) if getattr(args, "output", None) else path.with_suffix(".rrd")
    if dst.resolve() == path.resolve():
        raise InputError("--output", str(dst), "a path other than the input file")
    check_writable(dst.with_suffix(""), suffixes=(".rrd",))
    # never overwrite an existing recording (the run's own .rrd beside its .mcap, an earlier
    # replay): the first free name of <stem>.rrd, <stem>-2.rrd, ... is created exclusively
    from towline.outputs import claim_free

    base = claim_free(dst.with_suffix(""), (".rrd",))
    dst = base.parent / (base.name + ".rrd")
    rebuild_rrd(c, dst, progress=sys.stderr.isatty())
    print(f"wrote {dst} ({c.n_samples} samples, t = {c.time_span[0]:g} .. "
          f"{c.time_span[1]:g} s)")
    open_viewer(dst, no_viewer=getattr(args, "no_viewer", False))
    return 0


def main(argv: list[str] | None = None) -> int:
    """Stand-alone entry (``python -m logs.cli``) until towline/cli.py wires the commands."""
    parser = argparse.ArgumentParser(prog="towline")
    sub = parser.add_subparsers(dest="command", required=True)
    add_subcommands(sub)
    args = parser.parse_args(argv)
    return args.func(args)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
