"""`towline simulate --live / --connect`: a real Rerun process started here (``rerun --save``:
it listens for gRPC on 127.0.0.1 and writes what it receives to a file, no display) gets the
.rrd's entities, blueprint and rows; the run's files are the same with and without the live
view; a viewer that goes away does not stop the run (one line); no display / nothing at the
address: one line, exit 2, nothing computed."""

import os
import signal
import subprocess
import time
from collections import defaultdict

import numpy as np
import pytest
from mcap.reader import make_reader

from towline.cli import main
from towline.logs.live_sink import LiveSink, free_port, grpc_url, reachable
from towline.logs.rerun_sink import RUN_DOC, STATUS_DOC
from towline.lumped.stream import SampleBlock

from _logs_helpers import SMALL_SCENARIO, VENV_BIN, quiet_env

SMALL = SMALL_SCENARIO


pytestmark = pytest.mark.usefixtures("in_tmp")  # tests/conftest.py


@pytest.fixture
def scen(scenario_file):
    return scenario_file(SMALL)


class Receiver:
    """``rerun --port P --bind 127.0.0.1 --save FILE``: a Rerun gRPC server process (the same
    server the viewer runs) that writes every message it receives to FILE."""

    def __init__(self, tmp_path):
        self.path = tmp_path / "received.rrd"
        self.port = free_port()
        exe = VENV_BIN / "rerun"
        cmd = [str(exe)] if exe.exists() else [str(VENV_BIN / "python"), "-m", "rerun_cli"]
        self.proc = subprocess.Popen(
            cmd + ["--port", str(self.port), "--bind", "127.0.0.1", "--save", str(self.path)],
            env=quiet_env(tmp_path / "home"), stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
        t_end = time.monotonic() + 30
        while not reachable("127.0.0.1", self.port, 0.2):
            assert self.proc.poll() is None and time.monotonic() < t_end, "no Rerun server"
            time.sleep(0.05)
        self.url = grpc_url("127.0.0.1", self.port)

    def stop(self):
        """Ctrl-C to its process group (the `rerun` script and the server it runs): the server
        finishes writing its file."""
        if self.proc.poll() is None:
            os.killpg(self.proc.pid, signal.SIGINT)
            try:
                self.proc.wait(timeout=20)
            except subprocess.TimeoutExpired:
                self.kill()

    def kill(self):
        """The viewer goes away at once (SIGKILL to its process group)."""
        if self.proc.poll() is None:
            os.killpg(self.proc.pid, signal.SIGKILL)
            self.proc.wait()


@pytest.fixture
def receiver(tmp_path):
    r = Receiver(tmp_path)
    yield r
    r.stop()


def _settled(path, quiet_s=1.0, max_s=20.0):
    """Wait until the file a `rerun --save` process writes has not grown for quiet_s (it
    receives and writes on its own threads; Ctrl-C at once may lose what is in flight)."""
    t_end = time.monotonic() + max_s
    last, since = -1, time.monotonic()
    while time.monotonic() < t_end:
        size = path.stat().st_size if path.exists() else -1
        if size != last:
            last, since = size, time.monotonic()
        elif time.monotonic() - since >= quiet_s:
            return
        time.sleep(0.05)


#: what only the .rrd file holds: the documents `towline export` and `towline plot` read
FILE_ONLY = {"/" + RUN_DOC, "/" + STATUS_DOC}


def _rrd_rows(path):
    """entity -> {component column: list of rows (Python values)} of the recording in time
    order, without row ids (they carry the wall clock); and the blueprint's views."""
    import warnings

    from rerun.chunk import RrdReader

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # a file written by `rerun --save` has no footer
        r = RrdReader(path)
        rows: dict = defaultdict(lambda: defaultdict(list))
        for ch in r.stream(store=r.recordings()[0]):
            rb = ch.to_record_batch()
            t = (rb.column("sim_time").cast("int64").to_pylist() if "sim_time" in rb.schema.names
                 else [None] * rb.num_rows)
            for name in rb.schema.names:
                # row ids and the recording's start time carry the wall clock
                if "RowId" in name or name in ("sim_time", "log_time", "log_tick",
                                               "RecordingInfo:start_time"):
                    continue
                # repr: NaN (e.g. the convergence before a full window) compares equal
                rows[ch.entity_path][name] += [(ti, repr(v)) for ti, v in
                                               zip(t, rb.column(name).to_pylist()) if v is not None]
        views = set()
        for ch in r.stream(store=r.blueprints()[0]):
            rb = ch.to_record_batch()
            if "ViewBlueprint:display_name" in rb.schema.names:
                for i in range(rb.num_rows):
                    views.add(tuple(str(rb.column(c)[i]) for c in (
                        "ViewBlueprint:class_identifier", "ViewBlueprint:display_name",
                        "ViewBlueprint:space_origin")))
    out = {e: {c: sorted(v, key=lambda x: (x[0] is not None, x[0] or 0)) for c, v in cols.items()}
           for e, cols in rows.items()}
    return out, views


def _mcap_messages(path):
    with open(path, "rb") as f:
        reader = make_reader(f)
        msgs = [(ch.topic, m.log_time, m.data) for _, ch, m in reader.iter_messages()]
        meta = [(m.name, dict(m.metadata)) for m in reader.iter_metadata()]
    return msgs, meta


def test_connect_streams_the_rrds_entities_and_the_files_are_unchanged(scen, tmp_path,
                                                                        receiver, capsys):
    base = ["simulate", "--scenario", str(scen), "--max-time", "30s", "--output-interval",
            "0.1s", "--no-progress"]
    assert main(base + ["--out", str(tmp_path / "plain")]) in (0, 1)
    assert main(base + ["--out", str(tmp_path / "live"), "--connect", receiver.url]) in (0, 1)
    err = capsys.readouterr().err
    assert f"live view: streaming to {receiver.url}" in err and "went away" not in err
    _settled(receiver.path)
    receiver.stop()

    # the files: the same messages and metadata (chunking follows the wall clock, so compare
    # what they hold), the same .rrd rows and blueprint
    msgs_plain, meta_plain = _mcap_messages(tmp_path / "plain.mcap")
    msgs_live, meta_live = _mcap_messages(tmp_path / "live.mcap")
    assert msgs_plain == msgs_live and meta_plain == meta_live
    rows_plain, views_plain = _rrd_rows(tmp_path / "plain.rrd")
    rows_live, views_live = _rrd_rows(tmp_path / "live.rrd")
    assert rows_plain == rows_live and views_plain == views_live

    # the live view: the .rrd's entities and views (but the documents and the history only
    # `towline export` and `towline plot` read); the plots complete; the newest state
    got, views = _rrd_rows(receiver.path)
    assert set(got) == set(rows_live) - FILE_ONLY
    assert "towline:history" in rows_live["/world/body"]
    assert "towline:history" not in got["/world/body"]
    assert views == views_live and len(views) == 6
    n = len(rows_live["/plots/body"]["Scalars:scalars"])
    assert n == 301  # 0 .. 30 s every 0.1 s
    for ent in ("/plots/body", "/plots/tension", "/plots/convergence", "/plots/vehicle"):
        assert got[ent]["Scalars:scalars"] == rows_live[ent]["Scalars:scalars"]
    for ent in ("/world/vehicle_frame/vehicle", "/world/vehicle_frame/steady", "/run_info",
                "/run_status", "/world"):
        assert got[ent] == rows_live[ent], ent
    cable = got["/world/cable"]["LineStrips3D:strips"]
    assert 1 <= len(cable) <= n
    assert cable[-1] == rows_live["/world/cable"]["LineStrips3D:strips"][-1]  # the last sample
    body = got["/world/body"]["Points3D:positions"]
    assert len(body) == len(cable) and body[-1] == rows_live["/world/body"][
        "Points3D:positions"][-1]
    assert got["/world/body/trail"]["LineStrips3D:strips"][-1][0] == rows_live[
        "/world/body/trail"]["LineStrips3D:strips"][-1][0]  # the path up to the end


def _blocks(n_blocks, k=50, n=11):
    for j in range(n_blocks):
        t = (j * k + np.arange(k)) * 0.01
        z = np.zeros((k, n, 3))
        z[:, :, 1] = -np.linspace(10, 0, n)[None]
        yield SampleBlock(t=t, r=z, v=np.zeros((k, n, 3)), tension=np.full((k, n - 1), 100.0),
                          vehicle_pos=z[:, -1].copy(), vehicle_vel=np.zeros((k, 3)),
                          vehicle_heading=np.zeros(k), body_radius=np.full(k, np.nan),
                          body_depth=np.full(k, 10.0), top_tension=np.full(k, 100.0),
                          lag_angle=np.full(k, np.nan), convergence=np.full(k, np.nan),
                          leg=np.zeros(k, dtype=np.int64))


def test_a_viewer_that_goes_away_is_reported_once_and_not_waited_for(tmp_path, receiver):
    from towline.logs.synthetic import synthetic_meta
    from towline.lumped.stream import RunStatus

    said = []
    sink = LiveSink(receiver.url, frame_interval_s=0.01, check_interval_s=0.05, say=said.append)
    sink.open(synthetic_meta(11))
    blocks = list(_blocks(60))
    for b in blocks[:20]:
        sink.write(b)
        time.sleep(0.01)
    t_end = time.monotonic() + 10
    while sink.frames == 0 and time.monotonic() < t_end:
        time.sleep(0.01)
    assert sink.frames > 0 and sink.gone is None
    receiver.kill()  # the viewer goes away
    t_end = time.monotonic() + 10
    for b in blocks[20:]:
        sink.write(b)
        time.sleep(0.02)
    while sink.gone is None and time.monotonic() < t_end:
        sink.write(blocks[-1])
        time.sleep(0.02)
    assert sink.gone is not None
    frames = sink.frames
    t0 = time.monotonic()
    for b in blocks:  # after: write() only returns
        sink.write(b)
    sink.close(RunStatus(reason="finished", t_end=1.0, n_samples=1))
    assert time.monotonic() - t0 < 2.0 and sink.frames == frames
    assert len(said) == 1 and "went away" in said[0] and "the run goes on" in said[0]


def test_live_without_a_display_is_one_line_and_nothing_runs(scen, tmp_path, monkeypatch,
                                                              capsys):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr("sys.platform", "linux")
    rc = main(["simulate", "--scenario", str(scen), "--live", "--no-progress", "--out",
               str(tmp_path / "out" / "run")])
    err = capsys.readouterr().err
    assert rc == 2 and len(err.strip().splitlines()) == 1
    assert "--live" in err and "display" in err and "--connect" in err
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("url, what", [("rerun+http://127.0.0.1:{port}/proxy", "nothing answers"),
                                       ("ftp://127.0.0.1:1/x", "a Rerun viewer's address")])
def test_connect_to_nothing_is_one_line(scen, tmp_path, capsys, url, what):
    rc = main(["simulate", "--scenario", str(scen), "--connect", url.format(port=free_port()),
               "--no-progress", "--out", str(tmp_path / "out" / "run")])
    err = capsys.readouterr().err
    assert rc == 2 and len(err.strip().splitlines()) == 1 and "--connect" in err and what in err
    assert not (tmp_path / "out").exists()


@pytest.mark.slow
def test_cli_viewer_killed_mid_run_one_line_files_complete(scen, tmp_path):
    """`towline simulate --connect` in its own process; the Rerun process is killed once the
    stream has started: the run goes on to its end, writes complete files, and stderr has one
    line about it (Rerun's own error lines kept quiet, quiet_rerun_logs)."""
    from towline.logs.mcap_reader import read_mcap

    rx = Receiver(tmp_path)
    env = quiet_env(tmp_path / "home")
    env.pop("RUST_LOG", None)
    p = subprocess.Popen(
        [str(VENV_BIN / "towline"), "simulate", "--scenario", str(scen), "--max-time", "400s",
         "--output-interval", "0.01s", "--tol", "1e-30", "--no-progress", "--connect", rx.url,
         "--out", str(tmp_path / "run")], env=env, cwd=tmp_path, stdout=subprocess.PIPE,
        stderr=subprocess.PIPE, text=True)
    first = p.stderr.readline()
    assert "live view: streaming to" in first
    time.sleep(0.5)
    rx.kill()
    out, err = p.communicate(timeout=600)
    assert p.returncode == 1, err  # max_time reached before convergence (the --tol)
    lines = [x for x in err.splitlines() if x.strip()]
    assert sum("went away" in x for x in lines) == 1, err
    assert not any("ERROR" in x for x in lines), err
    c = read_mcap(tmp_path / "run.mcap")
    assert c.finished and c.n_samples == 40001


def test_live_spawns_a_viewer_on_loopback_and_streams_to_it(scen, tmp_path, monkeypatch,
                                                            capsys):
    """--live with a display: spawn_viewer starts the viewer on 127.0.0.1 and a free port, and
    the run streams to it.  Here the 'viewer' is the same Rerun executable in its --save mode
    (no window: the machine has no display), started by spawn_viewer's own command line."""
    import towline.logs.cli as logs_cli
    import towline.logs.live_sink as live

    received = tmp_path / "spawned.rrd"
    real_exe, real_spawn = logs_cli.rerun_exe, live.spawn_viewer
    started = []

    def spawn(**kw):
        proc, url = real_spawn(**kw)
        started.append(proc)
        return proc, url

    monkeypatch.setattr(logs_cli, "rerun_exe", lambda: real_exe() + ["--save", str(received)])
    monkeypatch.setattr(logs_cli, "has_display", lambda: True)
    monkeypatch.setattr(live, "spawn_viewer", spawn)
    monkeypatch.setenv("CI", "1")
    try:
        rc = main(["simulate", "--scenario", str(scen), "--max-time", "10s", "--no-progress",
                   "--live", "--out", str(tmp_path / "run")])
        err = capsys.readouterr().err
        assert rc in (0, 1), err
        assert "live view: streaming to rerun+http://127.0.0.1:" in err
        assert "went away" not in err
        (proc,) = started
        assert proc.poll() is None  # the viewer stays open after the run
        assert "--bind" in proc.args and proc.args[proc.args.index("--bind") + 1] == "127.0.0.1"
    finally:
        for proc in started:
            if proc.poll() is None:
                _settled(received)
                os.killpg(proc.pid, signal.SIGINT)
                proc.wait(timeout=20)
    got, views = _rrd_rows(received)
    rows, views_file = _rrd_rows(tmp_path / "run.rrd")
    assert set(got) == set(rows) - FILE_ONLY and views == views_file
    assert got["/plots/body"]["Scalars:scalars"] == rows["/plots/body"]["Scalars:scalars"]


def test_a_viewer_that_does_not_start_is_one_line(scen, tmp_path, monkeypatch, capsys):
    import towline.logs.cli as logs_cli

    monkeypatch.setattr(logs_cli, "rerun_exe", lambda: [str(VENV_BIN / "python"), "-c",
                                                        "import sys; sys.exit('no GPU here')"])
    monkeypatch.setattr(logs_cli, "has_display", lambda: True)
    rc = main(["simulate", "--scenario", str(scen), "--max-time", "5s", "--no-progress",
               "--live", "--out", str(tmp_path / "run")])
    err = capsys.readouterr().err
    assert rc == 2 and len(err.strip().splitlines()) == 1
    assert "the Rerun viewer did not start" in err and "no GPU here" in err
    assert "Traceback" not in err
