"""Live view: stream a run to a Rerun viewer while it computes (``towline simulate --live`` or
``--connect URL``), beside the .mcap and .rrd files, which it does not touch.

Same entities and blueprint as the .rrd (logs.rerun_sink), throttled to what a person can see:
every ``frame_interval_s`` of wall time (default 0.05 s, 20 frames a second when the simulator
hands over samples that often) the writer thread sends

- the plots' rows of every sample since the last frame (the plots are complete),
- the cable, the body point and the vehicle frame at the newest sample only,
- the body's and the vehicle's paths up to the newest sample (decimated to ``trail_points``),
  at most every ``trail_every_s`` of wall time.

The simulator's thread only appends the block to a list (``write``); everything else runs on
the sink's writer thread, whose Rerun calls release the GIL while Rerun encodes and sends.

A viewer that goes away (its process ended, or Rerun reports the gRPC connection severed at a
periodic flush) does not stop or slow the run: the sink says so once on stderr, disconnects and
drops everything after.  Nothing here raises into the run.
"""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import tempfile
import threading
import time
from urllib.parse import urlparse

import numpy as np

from towline.lumped.stream import RunMeta, RunStatus, SampleBlock

from . import schemas as S
from ._safe import Worker, defer_sigint
from .rerun_sink import (
    _History,
    _TimeIndex,
    _take,
    _time,
    blueprint,
    body_and_frame_sends,
    cable_send,
    color_table,
    log_static,
    log_text,
    plot_sends,
    run_status_text,
    trail_sends,
)

DEFAULT_PORT = 9876  # Rerun's default viewer port

#: Rerun's own log filter for a run with a live view, unless RUST_LOG is set: Rerun's gRPC client
#: and its sink switching would each print an ERROR line when the viewer goes away, beside this
#: sink's one line (set before rerun is imported; see quiet_rerun_logs)
LIVE_RUST_LOG = "warn,re_grpc_client=off,re_sdk::recording_stream=off"


def quiet_rerun_logs() -> None:
    """Have Rerun's Rust side keep quiet about a viewer that went away (the sink says it once):
    RUST_LOG = LIVE_RUST_LOG unless the user set RUST_LOG.  Effective only before rerun's
    first import in this process (``towline simulate`` imports it when the sinks open)."""
    os.environ.setdefault("RUST_LOG", LIVE_RUST_LOG)
URL_SCHEMES = ("rerun", "rerun+http", "rerun+https")


def parse_url(url: str) -> tuple[str, int]:
    """(host, port) of a Rerun gRPC URL such as ``rerun+http://127.0.0.1:9876/proxy``; a bare
    ``host:port`` is accepted too.  InputError naming --connect otherwise."""
    from towline.errors import InputError

    u = urlparse(url if "://" in url else f"rerun+http://{url}")
    try:
        port = u.port
    except ValueError:
        port = None
    if u.scheme not in URL_SCHEMES or not u.hostname or (u.path not in ("", "/", "/proxy")):
        raise InputError("--connect", url, "a Rerun viewer's address, e.g. "
                                           "rerun+http://127.0.0.1:9876/proxy or 127.0.0.1:9876")
    return u.hostname, port or DEFAULT_PORT


def grpc_url(host: str, port: int) -> str:
    return f"rerun+http://{host}:{port}/proxy"


def reachable(host: str, port: int, timeout_s: float = 1.0) -> bool:
    """Something accepts TCP connections at host:port."""
    try:
        socket.create_connection((host, port), timeout=timeout_s).close()
        return True
    except OSError:
        return False


def free_port(host: str = "127.0.0.1") -> int:
    s = socket.socket()
    try:
        s.bind((host, 0))
        return s.getsockname()[1]
    finally:
        s.close()


def spawn_viewer(*, port: int | None = None, wait_s: float = 20.0):
    """Start a Rerun viewer listening on 127.0.0.1 only (``--bind``), on ``port`` (default: a
    free one), and wait until it accepts connections.  Returns (process, URL).  Raises
    LogError when it does not start."""
    from .cli import rerun_exe, viewer_env
    from .errors import LogError

    port = port or free_port()
    cmd = rerun_exe() + ["--port", str(port), "--bind", "127.0.0.1", "--expect-data-soon",
                 "--hide-welcome-screen"]
    # its messages go to an unnamed temporary file (a pipe nobody reads would fill, or break
    # once closed): read back only when it does not start
    log = tempfile.TemporaryFile()
    proc = subprocess.Popen(cmd, env=viewer_env(), stdin=subprocess.DEVNULL,
                            stdout=subprocess.DEVNULL, stderr=log, start_new_session=True)
    t_end = time.monotonic() + wait_s
    while time.monotonic() < t_end:
        if proc.poll() is not None:
            log.seek(0)
            err = log.read().decode(errors="replace").strip().splitlines()
            raise LogError(f"the Rerun viewer did not start (exit code {proc.returncode}"
                           + (f": {err[-1][:200]}" if err else "") + ")")
        if reachable("127.0.0.1", port, 0.2):
            log.close()  # the viewer keeps its own handle
            return proc, grpc_url("127.0.0.1", port)
        time.sleep(0.05)
    proc.terminate()
    raise LogError(f"the Rerun viewer did not answer on 127.0.0.1:{port} within {wait_s:g} s")


def _thin(block: SampleBlock) -> SampleBlock:
    """The block with the body node only (what the plots and the paths read), so a frame does
    not copy the whole cable of every sample since the last frame."""
    f = {k: getattr(block, k) for k in SampleBlock.__dataclass_fields__}
    f["r"] = block.r[:, :1]
    f["v"] = block.v[:, :1]
    f["tension"] = block.tension[:, :1]
    return SampleBlock(**f)


def _concat(blocks: list[SampleBlock]) -> SampleBlock:
    if len(blocks) == 1:
        return blocks[0]
    return SampleBlock(**{k: np.concatenate([getattr(b, k) for b in blocks])
                          for k in SampleBlock.__dataclass_fields__})


class LiveSink:
    """Streams one run to the Rerun viewer at ``url`` (see the module docstring).

    viewer:  the viewer's process when this run started it (its exit means it went away).
    say:     where the one line about a viewer that went away goes (default: stderr)."""

    def __init__(self, url: str, *, viewer: subprocess.Popen | None = None,
                 frame_interval_s: float = 0.05, check_interval_s: float = 1.0,
                 trail_every_s: float = 0.5, trail_points: int = 500,
                 tension_scale: float | None = None, application_id: str = "towline",
                 recording_id: str | None = None, say=None):
        self.url = url
        self.viewer = viewer
        self.frame_interval_s = float(frame_interval_s)
        self.check_interval_s = float(check_interval_s)
        self.trail_every_s = float(trail_every_s)
        self.trail_points = int(trail_points)
        self.tension_scale = tension_scale
        self.application_id = application_id
        self.recording_id = recording_id
        self._say = say or (lambda msg: print(msg, file=sys.stderr, flush=True))
        self._rec = None
        self._lock = threading.Lock()  # the block list
        self._send_lock = threading.Lock()  # the stream
        self._blocks: list[SampleBlock] = []
        self._hist = _History()
        self._lut = None
        self._last_trail = -np.inf  # wall clock
        self._trail_n = 0  # samples in the paths last sent
        self._worker: Worker | None = None
        self.gone: str | None = None  # why the viewer is no longer sent to
        self.frames = 0  # frames sent (newest state drawn)
        self.n_sent = 0  # samples whose plot rows were sent
        self.frame_times: list[float] = []  # wall clock of each frame (benchmarks)
        self.cpu_seconds = 0.0  # CPU time of the writer thread's frames and checks

    # -- SampleSink ------------------------------------------------------------------------
    def open(self, meta: RunMeta) -> None:
        from ._rrd_native import Stream

        with defer_sigint():
            self.meta = meta
            rec = Stream.recording(self.application_id, self.recording_id)
            rec.connect_grpc(self.url, default_blueprint=blueprint(self.application_id))
            self._rec = rec
            log_static(rec, meta)
            self._worker = Worker(self.check_interval_s, self._frame, self._check,
                                  "towline-live", work_interval_s=self.frame_interval_s)

    def write(self, block: SampleBlock) -> None:
        """Keep the block for the next frame (the writer thread sends it)."""
        if len(block) == 0 or self.gone is not None or self._rec is None:
            return
        with self._lock:
            self._blocks.append(block)

    def close(self, status: RunStatus) -> None:
        """The last frame (the newest state, the whole paths), the run's status, a short
        flush; never raises (the live view is not part of the run's record)."""
        if self._worker is not None:
            self._worker.stop()
            self._worker = None
        rec = self._rec
        if rec is None:
            return
        with defer_sigint():
            try:
                self._frame(final=True)
                if self.gone is None:
                    log_text(rec, "run_status", run_status_text(status))
                    rec.flush(timeout_sec=5.0)
            except Exception as e:  # noqa: BLE001 - Rerun raises plain errors
                self._went_away(f"{type(e).__name__}: {e}")
            finally:
                try:
                    rec.disconnect()
                except Exception:  # noqa: BLE001
                    pass
                self._rec = None

    # -- the writer thread -----------------------------------------------------------------
    def _frame(self, final: bool = False) -> None:
        """Send the plots' rows since the last frame and the newest state."""
        with self._lock:
            blocks, self._blocks = self._blocks, []
        if self.gone is not None or not (blocks or final):
            return
        c0 = time.thread_time()
        try:
            with self._send_lock:
                if blocks:
                    self._send_frame(blocks, final)
                elif self._trail_n != self._hist.n:  # final: the paths up to the last sample
                    self._send_trails()
        except Exception as e:  # noqa: BLE001 - Rerun raises plain errors
            self._went_away(f"{type(e).__name__}: {e}")
        self.cpu_seconds += time.thread_time() - c0

    def _send_frame(self, blocks: list[SampleBlock], final: bool) -> None:
        last = _take(blocks[-1], [len(blocks[-1]) - 1])
        if self.tension_scale is None:
            self.tension_scale = S.nice_scale(1.25 * float(np.nanmax(blocks[0].tension)))
        if self._lut is None:
            self._lut = color_table(self.tension_scale)
        thin = _concat([_thin(b) for b in blocks])
        self._hist.add(thin.t, thin.r[:, 0], thin.vehicle_pos)
        t_last = _time(last.t)
        sends = plot_sends(thin, _time(thin.t))
        sends += body_and_frame_sends(last, t_last)
        sends.append(cable_send(last.r, last.tension, t_last, self._lut, self.tension_scale))
        self._send(sends)
        if final or time.monotonic() - self._last_trail >= self.trail_every_s:
            self._send_trails()
        self.frames += 1
        self.n_sent += len(thin)
        self.frame_times.append(time.perf_counter())

    def _send(self, sends) -> None:
        rec = self._rec
        for ent, t, cols in sends:
            rec.send_columns(ent, indexes=[_TimeIndex(t)], columns=cols)

    def _send_trails(self) -> None:
        """The body's and the vehicle's paths up to the newest sample."""
        self._send(trail_sends(self._hist.trails([self._hist.n - 1], self.trail_points)))
        self._trail_n = self._hist.n
        self._last_trail = time.monotonic()

    def _check(self) -> None:
        """Is the viewer still there?  Its process (if this run started it), then a flush of
        what was sent (Rerun raises when the gRPC connection is severed)."""
        if self.gone is not None or self._rec is None:
            return
        if self.viewer is not None and self.viewer.poll() is not None:
            self._went_away(f"the viewer's process ended (exit code {self.viewer.returncode})")
            return
        c0 = time.thread_time()
        try:
            with self._send_lock:
                self._rec.flush(timeout_sec=2.0)
        except Exception as e:  # noqa: BLE001 - Rerun raises plain errors
            self._went_away(f"{type(e).__name__}: {e}")
        self.cpu_seconds += time.thread_time() - c0

    def _went_away(self, why: str) -> None:
        if self.gone is not None:
            return
        self.gone = why
        with self._lock:
            self._blocks = []
        self._say(f"live view: the viewer at {self.url} went away ({why.strip()[:160]}); the run "
                  f"goes on without it and its files are still written")
        rec = self._rec
        if rec is not None:
            try:
                rec.disconnect()
            except Exception:  # noqa: BLE001
                pass
