"""The .rrd recording: read back with Rerun's own reader; entities, row counts, values."""

from __future__ import annotations

import numpy as np
import pytest
from rerun.chunk import RrdReader

from logs.rerun_sink import PLOTS, RerunSink, to_vehicle_frame
from logs.synthetic import synthetic_blocks, synthetic_meta
from lumped.stream import RunStatus, SampleBlock, concat_blocks

from _logs_helpers import rerun_cli

N_NODES, N_SAMPLES = 11, 120


@pytest.fixture(scope="module")
def rrd(tmp_path_factory):
    d = tmp_path_factory.mktemp("rrd")
    blocks = list(synthetic_blocks(n_samples=N_SAMPLES, block_size=50, n_nodes=N_NODES))
    sink = RerunSink(d / "run.rrd", tension_scale=10_000.0)
    sink.open(synthetic_meta(N_NODES))
    for b in blocks:
        sink.write(b)
    sink.close(RunStatus(reason="finished", n_samples=N_SAMPLES))
    return d / "run.rrd", concat_blocks(blocks)


def _columns(path):
    """{(entity, column): list of per-row values} over all chunks, rows sorted by sim_time."""
    rows: dict = {}
    for ch in RrdReader(path).stream():
        rb = ch.to_record_batch()
        t = (rb.column("sim_time").cast("int64").to_numpy() if "sim_time" in rb.schema.names
             else np.full(ch.num_rows, -1))
        for name in rb.schema.names:
            if ":" in name:
                rows.setdefault((ch.entity_path, name), []).extend(
                    zip(t.tolist(), rb.column(name).to_pylist()))
    return {k: [v for _, v in sorted(vals, key=lambda x: x[0])] for k, vals in rows.items()}


def test_entities_and_row_counts(rrd):
    path, ref = rrd
    reader = RrdReader(path)
    assert len(reader.recordings()) == 1 and len(reader.blueprints()) == 1  # embedded layout
    cols = _columns(path)
    for ent in ("/world/cable", "/vehicle_frame/cable"):
        assert len(cols[(ent, "LineStrips3D:strips")]) == N_SAMPLES
    for ent in ("/world/body", "/world/vehicle", "/vehicle_frame/body"):
        assert len(cols[(ent, "Points3D:positions")]) == N_SAMPLES
    for ent in PLOTS:
        assert len(cols[("/" + ent, "Scalars:scalars")]) == N_SAMPLES
        assert len(cols[("/" + ent, "SeriesLines:names")]) == 1  # static legend with units
    assert len(cols[("/vehicle_frame/steady", "LineStrips3D:strips")]) == 1  # static overlay
    # trails refresh every 20 samples (at least 1 s apart) and once at the end
    n_trail = len(cols[("/world/body/trail", "LineStrips3D:strips")])
    assert n_trail == N_SAMPLES // 20 + (N_SAMPLES % 20 != 0)


def test_values(rrd):
    path, ref = rrd
    cols = _columns(path)
    strips = cols[("/world/cable", "LineStrips3D:strips")]
    # one 2-point strip per segment, coordinates as float32
    assert len(strips[7]) == N_NODES - 1
    np.testing.assert_array_equal(np.asarray(strips[7][3], dtype=np.float32),
                                  ref.r[7, 3:5].astype(np.float32))
    colors = cols[("/world/cable", "LineStrips3D:colors")][7]
    assert len(colors) == N_NODES - 1 and len(set(colors)) > 1  # coloured per segment
    depth = np.array(cols[("/plots/body/depth", "Scalars:scalars")]).ravel()
    np.testing.assert_array_equal(depth, ref.body_depth)
    lag = np.array(cols[("/plots/body/lag_angle", "Scalars:scalars")], dtype=float).ravel()
    np.testing.assert_allclose(lag, np.degrees(ref.lag_angle), rtol=0, atol=0, equal_nan=True)
    vf = np.asarray(cols[("/vehicle_frame/cable", "LineStrips3D:strips")][50][-1][1])
    np.testing.assert_allclose(vf, 0.0, atol=1e-3)  # last node is the vehicle (float32)
    ov = np.asarray(cols[("/vehicle_frame/steady", "LineStrips3D:strips")][0][0])
    np.testing.assert_allclose(ov, synthetic_meta().steady_overlay, rtol=1e-6)
    assert np.array(cols[("/plots/vehicle/x", "Scalars:scalars")]).ravel()[-1] == \
        ref.vehicle_pos[-1, 0]


def test_rrd_verify_passes(rrd, tmp_path):
    path, _ = rrd
    home = tmp_path / "home"
    r = rerun_cli(["rrd", "verify", str(path)], home)
    assert r.returncode == 0, r.stdout + r.stderr
    assert not home.exists() or not any(home.rglob("*"))  # nothing into the (fake) home


def test_vehicle_frame_transform():
    # a point 10 m ahead of a vehicle at heading h is at (10, 0, 0) in the vehicle frame
    h = np.array([0.0, 0.5, -2.0])
    pos = np.array([[1.0, 2.0, 3.0]] * 3)
    ahead = pos + 10.0 * np.stack([np.cos(h), 0 * h, -np.sin(h)], axis=1)
    stbd = pos + 4.0 * np.stack([np.sin(h), 0 * h, np.cos(h)], axis=1)
    out = to_vehicle_frame(np.stack([ahead, stbd], axis=1), pos, h)
    np.testing.assert_allclose(out[:, 0], [[10.0, 0, 0]] * 3, atol=1e-12)
    np.testing.assert_allclose(out[:, 1], [[0, 0, 4.0]] * 3, atol=1e-12)


def test_writes_nothing_into_home(tmp_path, monkeypatch):
    home = tmp_path / "home"
    home.mkdir()
    for k, v in {"HOME": home, "XDG_CONFIG_HOME": home / ".config",
                 "XDG_DATA_HOME": home / ".local/share", "XDG_CACHE_HOME": home / ".cache"}.items():
        monkeypatch.setenv(k, str(v))
    sink = RerunSink(tmp_path / "x.rrd")
    sink.open(synthetic_meta(5, overlay=False))
    for b in synthetic_blocks(n_samples=30, block_size=10, n_nodes=5):
        sink.write(b)
    sink.close(RunStatus(reason="finished"))
    assert (tmp_path / "x.rrd").stat().st_size > 0
    assert list(home.rglob("*")) == []


def test_buffered_sends_equal_one_send(tmp_path):
    """The sink buffers blocks and sends whole columns every buffer_samples samples; how the
    samples are grouped (tiny blocks, a buffer that splits them) changes no row and no value."""
    blocks = list(synthetic_blocks(n_samples=N_SAMPLES, block_size=50, n_nodes=N_NODES))
    whole = concat_blocks(blocks)
    small = [SampleBlock(**{f: getattr(whole, f)[i:i + 3] for f in SampleBlock.__dataclass_fields__})
             for i in range(0, N_SAMPLES, 3)]
    out = {}
    for name, bl, buf in [("one", blocks, 10_000), ("split", small, 7)]:
        sink = RerunSink(tmp_path / f"{name}.rrd", tension_scale=10_000.0, buffer_samples=buf)
        sink.open(synthetic_meta(N_NODES))
        for b in bl:
            sink.write(b)
        if name == "split":
            assert 0 < sink.n_written < N_SAMPLES  # sent in several goes before close
        sink.close(RunStatus(reason="finished", n_samples=N_SAMPLES))
        out[name] = _columns(tmp_path / f"{name}.rrd")
    a, b = out["one"], out["split"]
    keys = [k for k in a if k[0].startswith(("/world", "/vehicle_frame", "/plots"))
            and not k[0].endswith("/trail")]
    assert keys and set(keys) <= set(b)
    for k in keys:
        assert repr(a[k]) == repr(b[k]), k  # repr: NaN rows equal too


def test_trail_values(rrd):
    """The last trail is the body's path from the first to the last sample (float32), thinned
    to at most trail_points points."""
    path, ref = rrd
    cols = _columns(path)
    last = np.asarray(cols[("/world/body/trail", "LineStrips3D:strips")][-1][0])
    assert 2 <= len(last) <= 500
    np.testing.assert_array_equal(last[0], ref.r[0, 0].astype(np.float32))
    np.testing.assert_array_equal(last[-1], ref.r[-1, 0].astype(np.float32))
    veh = np.asarray(cols[("/world/vehicle/trail", "LineStrips3D:strips")][-1][0])
    np.testing.assert_array_equal(veh[-1], ref.vehicle_pos[-1].astype(np.float32))
