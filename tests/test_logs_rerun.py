"""The .rrd recording: read back with Rerun's own reader; entities, row counts, values."""

from __future__ import annotations

import numpy as np
import pytest
from rerun.chunk import RrdReader

from towline.logs import schemas as S
from towline.logs.rerun_sink import (HISTORY, HISTORY_COMPONENT, PLOTS, RerunSink,
                                     to_vehicle_frame, vehicle_quaternion)
from towline.logs.synthetic import synthetic_blocks, synthetic_meta
from towline.lumped.stream import RunStatus, SampleBlock, concat_blocks
from towline.errors import InputError

from _logs_helpers import rerun_cli

N_NODES, N_SAMPLES = 11, 120
# float32 coordinates of points up to ~1e3 m from the origin are rounded by up to
# 2**-24 * 1024 m ~ 6e-5 m each; rotating and translating them back adds a few such roundings
F32_ATOL = 1e-3  # m


def _write(path, blocks, meta=None, **kw):
    sink = RerunSink(path, **{"tension_scale": 10_000.0, **kw})
    sink.open(meta or synthetic_meta(N_NODES))
    for b in blocks:
        sink.write(b)
    sink.close(RunStatus(reason="finished", n_samples=sum(len(b) for b in blocks)))
    return sink


@pytest.fixture(scope="module")
def rrd(tmp_path_factory):
    d = tmp_path_factory.mktemp("rrd")
    blocks = list(synthetic_blocks(n_samples=N_SAMPLES, block_size=50, n_nodes=N_NODES))
    _write(d / "run.rrd", blocks)
    return d / "run.rrd", concat_blocks(blocks)


def _columns(path):
    """{(entity, column): list of per-row values} over all chunks, rows sorted by sim_time."""
    return {k: [v for _, v in rows] for k, rows in _timed(path).items()}


def _timed(path):
    """{(entity, column): [(sim_time ns, value)]} sorted by time; static rows have time -1."""
    rows: dict = {}
    for ch in RrdReader(path).stream():
        rb = ch.to_record_batch()
        t = (rb.column("sim_time").cast("int64").to_numpy() if "sim_time" in rb.schema.names
             else np.full(ch.num_rows, -1))
        for name in rb.schema.names:
            if ":" in name:
                rows.setdefault((ch.entity_path, name), []).extend(
                    zip(t.tolist(), rb.column(name).to_pylist()))
    return {k: sorted(vals, key=lambda x: x[0]) for k, vals in rows.items()}


def _one(rows):
    """Rows of one instance each (Rerun keeps every row a list) -> an array."""
    assert all(len(r) == 1 for r in rows)
    return np.array([r[0] for r in rows], dtype=float)


def _rotate(q, v):
    """Rotate vectors v (..., 3) by unit quaternions q (..., 4) xyzw (Hamilton convention,
    the one Rerun's RotationQuat uses): v + 2w (u x v) + 2 u x (u x v)."""
    u, w = q[..., :3], q[..., 3:]
    c = np.cross(u, v)
    return v + 2.0 * w * c + 2.0 * np.cross(u, c)


def _in_vehicle_frame(cols, ent="/world/cable"):
    """The logged world cable (k, n, 3) expressed in the logged vehicle frame: the inverse of
    the Transform3D at /world/vehicle_frame (parent from child: p_world = R p_vf + t)."""
    strips = cols[(ent, "LineStrips3D:strips")]
    r = np.array([[s[0] for s in row] + [row[-1][1]] for row in strips], dtype=float)
    t = _one(cols[("/world/vehicle_frame", "Transform3D:translation")])
    q = _one(cols[("/world/vehicle_frame", "Transform3D:quaternion")])
    q_inv = q * np.array([-1.0, -1.0, -1.0, 1.0])
    return _rotate(q_inv[:, None, :], r - t[:, None, :])


def test_entities_and_row_counts(rrd):
    path, ref = rrd
    reader = RrdReader(path)
    assert len(reader.recordings()) == 1 and len(reader.blueprints()) == 1  # embedded layout
    cols = _columns(path)
    assert len(cols[("/world/cable", "LineStrips3D:strips")]) == N_SAMPLES
    assert len(cols[("/world/cable", "LineStrips3D:colors")]) == N_SAMPLES
    assert len(cols[("/world/body", "Points3D:positions")]) == N_SAMPLES
    for c in ("translation", "quaternion"):
        assert len(cols[("/world/vehicle_frame", f"Transform3D:{c}")]) == N_SAMPLES
    for ent, series in PLOTS.items():
        rows = cols[("/" + ent, "Scalars:scalars")]
        assert len(rows) == N_SAMPLES and {len(r) for r in rows} == {len(series)}
        names = cols[("/" + ent, "SeriesLines:names")]
        assert names == [[nm for _, nm, _ in series]]  # static legend with units
    assert len(cols[("/world/vehicle_frame/steady", "LineStrips3D:strips")]) == 1  # static
    assert len(cols[("/world/vehicle_frame/vehicle", "Points3D:positions")]) == 1  # static
    assert len(cols[("/world/vehicle_frame", "TransformAxes3D:axis_length")]) == 1
    # no second copy of the geometry: the vehicle-frame view goes through the transform
    assert not any(e.startswith("/vehicle_frame") for e, _ in cols)
    # trails refresh every 20 samples (at least 1 s apart) and once at the end
    n_trail = len(cols[("/world/body/trail", "LineStrips3D:strips")])
    assert n_trail == N_SAMPLES // 20 + (N_SAMPLES % 20 != 0)
    assert len(cols[("/world/vehicle/trail", "LineStrips3D:strips")]) == n_trail
    assert len(cols[("/run_info", "TextDocument:text")]) == 1
    assert "finished" in cols[("/run_status", "TextDocument:text")][0][0]
    hist = cols[("/world/body", HISTORY_COMPONENT)]
    assert len(hist) == N_SAMPLES and {len(r) for r in hist} == {len(HISTORY)}
    assert len(cols[("/towline/run", "TextDocument:text")]) == 1  # static documents
    assert len(cols[("/towline/status", "TextDocument:text")]) == 1


def test_history_reads_back_as_the_blocks_export_columns(rrd):
    # float64 all the way (Rerun's Scalars and the towline:history list): bit for bit
    from towline.logs.rrd_reader import read_rrd
    from towline.lumped.series import derive

    path, ref = rrd
    r = read_rrd(path)
    want = derive(ref)
    assert r.finished and set(r.columns) == set(want)
    for k, v in want.items():
        np.testing.assert_array_equal(r.columns[k], v, err_msg=k)
        assert r.columns[k].dtype == v.dtype, k
    hist = np.array(_columns(path)[("/world/body", HISTORY_COMPONENT)])
    np.testing.assert_array_equal(hist[:, HISTORY.index("body_x")], ref.r[:, 0, 0])
    np.testing.assert_array_equal(hist[:, HISTORY.index("t")], ref.t)


def test_blueprint_views_the_cable_from_the_vehicle_frame(rrd):
    """The vehicle-frame view has the vehicle frame as its origin (its reference frame) and
    takes in the world cable and body, which Rerun places through the transform tree."""
    path, _ = rrd
    reader = RrdReader(path)
    views: dict = {}
    for ch in reader.stream(store=reader.blueprints()[0]):
        rb = ch.to_record_batch()
        for name in ("ViewBlueprint:space_origin", "ViewContents:query"):
            if name in rb.schema.names:
                views.setdefault(ch.entity_path.split("/")[2], {})[name] = \
                    rb.column(name).to_pylist()[-1]
    by_origin = {v["ViewBlueprint:space_origin"][0]: v for v in views.values()
                 if "ViewBlueprint:space_origin" in v}
    assert set(by_origin) == {"world", "world/vehicle_frame", "plots/body", "plots/tension",
                              "plots/convergence", "plots/vehicle"}
    q = next(v["ViewContents:query"] for k, v in views.items()
             if v.get("ViewBlueprint:space_origin") == ["world/vehicle_frame"])
    assert {"+ /world/cable", "+ /world/body", "+ /world/vehicle_frame/**"} <= set(q)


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
    # the colours are the tension ramp (a 4096-step table of it: a channel may be 1/255 off)
    packed = np.array(cols[("/world/cable", "LineStrips3D:colors")], dtype=np.uint32)
    rgba = np.stack([(packed >> s) & 0xFF for s in (24, 16, 8, 0)], axis=-1).astype(int)
    exact = S.tension_rgba(ref.tension, 10_000.0).astype(int)
    assert np.abs(rgba - exact).max() <= 1
    np.testing.assert_array_equal(_one(cols[("/world/body", "Points3D:positions")]),
                                  ref.r[:, 0].astype(np.float32))
    body = np.array(cols[("/plots/body", "Scalars:scalars")], dtype=float)
    np.testing.assert_array_equal(body[:, 1], ref.body_depth)
    np.testing.assert_allclose(body[:, 0], ref.body_radius, rtol=0, atol=0, equal_nan=True)
    np.testing.assert_allclose(body[:, 2], np.degrees(ref.lag_angle), rtol=0, atol=0,
                               equal_nan=True)
    veh = np.array(cols[("/plots/vehicle", "Scalars:scalars")], dtype=float)
    np.testing.assert_array_equal(veh[:, :3], ref.vehicle_pos)
    np.testing.assert_array_equal(veh[:, 3], np.degrees(ref.vehicle_heading))
    np.testing.assert_array_equal(np.array(cols[("/plots/tension", "Scalars:scalars")])[:, 0],
                                  ref.top_tension)
    # the vehicle frame: translation = vehicle position, rotation = heading about +y
    np.testing.assert_array_equal(
        _one(cols[("/world/vehicle_frame", "Transform3D:translation")]),
        ref.vehicle_pos.astype(np.float32))
    np.testing.assert_allclose(
        _one(cols[("/world/vehicle_frame", "Transform3D:quaternion")]),
        np.stack([0 * ref.t, np.sin(ref.vehicle_heading / 2), 0 * ref.t,
                  np.cos(ref.vehicle_heading / 2)], axis=1), rtol=0, atol=1e-7)
    # the logged cable seen through the logged transform is the cable in the vehicle frame
    vf = _in_vehicle_frame(cols)
    np.testing.assert_allclose(vf, to_vehicle_frame(ref.r, ref.vehicle_pos, ref.vehicle_heading),
                               rtol=0, atol=F32_ATOL)
    np.testing.assert_allclose(vf[50, -1], 0.0, atol=F32_ATOL)  # last node is the vehicle
    ov = np.asarray(cols[("/world/vehicle_frame/steady", "LineStrips3D:strips")][0][0])
    np.testing.assert_allclose(ov, synthetic_meta().steady_overlay, rtol=1e-6)


def test_converged_cable_lies_on_the_steady_overlay(tmp_path):
    """A cable that is the steady shape carried by the vehicle (as in a converged turn) comes
    back, through the logged transform, onto the logged steady overlay."""
    meta = synthetic_meta(41)
    ov = np.asarray(meta.steady_overlay)
    blocks = []
    for b in synthetic_blocks(n_samples=400, block_size=100, n_nodes=41, dt_out=0.25, R=200.0):
        h = b.vehicle_heading
        c, s = np.cos(h)[:, None], np.sin(h)[:, None]
        # vehicle frame -> inertial: x along (cos h, 0, -sin h), z along (sin h, 0, cos h)
        r = b.vehicle_pos[:, None, :] + np.stack(
            [c * ov[:, 0] + s * ov[:, 2], 0.0 * c + ov[:, 1],
             -s * ov[:, 0] + c * ov[:, 2]], axis=-1)
        blocks.append(SampleBlock(**{**{f: getattr(b, f) for f in SampleBlock.__dataclass_fields__},
                                     "r": r}))
    assert np.ptp(concat_blocks(blocks).vehicle_heading) > 1.0  # the vehicle really turned
    _write(tmp_path / "c.rrd", blocks, meta=meta)
    cols = _columns(tmp_path / "c.rrd")
    logged_ov = np.asarray(cols[("/world/vehicle_frame/steady", "LineStrips3D:strips")][0][0])
    vf = _in_vehicle_frame(cols)
    np.testing.assert_allclose(vf, np.broadcast_to(logged_ov, vf.shape), rtol=0, atol=F32_ATOL)


def test_vehicle_quaternion_matches_the_frame():
    h = np.array([0.0, 0.5, -2.0, 3.0])
    q = vehicle_quaternion(h).astype(float)
    np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1.0, atol=1e-7)
    ex, ey, ez = np.eye(3)
    fwd = np.stack([np.cos(h), 0 * h, -np.sin(h)], axis=1)
    stbd = np.stack([np.sin(h), 0 * h, np.cos(h)], axis=1)
    np.testing.assert_allclose(_rotate(q, np.broadcast_to(ex, (4, 3))), fwd, atol=1e-6)
    np.testing.assert_allclose(_rotate(q, np.broadcast_to(ey, (4, 3))), [ey] * 4, atol=1e-6)
    np.testing.assert_allclose(_rotate(q, np.broadcast_to(ez, (4, 3))), stbd, atol=1e-6)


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


def _small_blocks(whole, size):
    return [SampleBlock(**{f: getattr(whole, f)[i:i + size]
                           for f in SampleBlock.__dataclass_fields__})
            for i in range(0, len(whole), size)]


@pytest.mark.parametrize("cable_interval_s", [0.0, 1.0])
def test_buffered_sends_equal_one_send(tmp_path, cable_interval_s):
    """The sink buffers blocks and sends whole columns every buffer_samples samples; how the
    samples are grouped (tiny blocks, a buffer that splits them) changes no row and no value."""
    blocks = list(synthetic_blocks(n_samples=N_SAMPLES, block_size=50, n_nodes=N_NODES))
    small = _small_blocks(concat_blocks(blocks), 3)
    out = {}
    for name, bl, buf in [("one", blocks, 10_000), ("split", small, 7)]:
        # threaded=False: the sends happen in write(), at known points (the writer thread's
        # result is checked against this in test_threaded_equals_unthreaded)
        sink = RerunSink(tmp_path / f"{name}.rrd", tension_scale=10_000.0, buffer_samples=buf,
                         cable_interval_s=cable_interval_s, threaded=False)
        sink.open(synthetic_meta(N_NODES))
        for b in bl:
            sink.write(b)
        if name == "split":
            assert 0 < sink.n_written < N_SAMPLES  # sent in several goes before close
        sink.close(RunStatus(reason="finished", n_samples=N_SAMPLES))
        out[name] = _timed(tmp_path / f"{name}.rrd")
    a, b = out["one"], out["split"]
    keys = [k for k in a if k[0].startswith(("/world", "/plots")) and not k[0].endswith("/trail")]
    assert ("/world/cable", "LineStrips3D:strips") in keys and set(keys) <= set(b)
    for k in keys:
        assert repr(a[k]) == repr(b[k]), k  # repr: NaN rows equal too; times included


def test_threaded_equals_unthreaded(tmp_path):
    """The writer thread sends exactly what write() would have sent itself (small buffers, so
    that it runs many times while blocks keep coming)."""
    blocks = _small_blocks(concat_blocks(list(synthetic_blocks(
        n_samples=N_SAMPLES, block_size=50, n_nodes=N_NODES))), 4)
    out = {}
    for threaded in (False, True):
        sink = RerunSink(tmp_path / f"{threaded}.rrd", tension_scale=10_000.0, buffer_samples=9,
                         threaded=threaded)
        sink.open(synthetic_meta(N_NODES))
        for b in blocks:
            sink.write(b)
        sink.close(RunStatus(reason="finished", n_samples=N_SAMPLES))
        assert sink.n_written == N_SAMPLES
        out[threaded] = _timed(tmp_path / f"{threaded}.rrd")
    a, b = out[False], out[True]
    keys = [k for k in a if k[0].startswith(("/world", "/plots")) and not k[0].endswith("/trail")]
    assert ("/world/cable", "LineStrips3D:strips") in keys and set(keys) == set(
        k for k in b if k[0].startswith(("/world", "/plots")) and not k[0].endswith("/trail"))
    for k in keys:
        assert repr(a[k]) == repr(b[k]), k


def test_cable_interval_thins_only_the_cable(tmp_path):
    """cable_interval_s = 1 s at 0.1 s output: the cable at the first sample of each second
    and at the last sample; every other entity keeps every sample."""
    blocks = list(synthetic_blocks(n_samples=N_SAMPLES + 5, block_size=50, n_nodes=N_NODES))
    ref = concat_blocks(blocks)
    _write(tmp_path / "t.rrd", blocks, cable_interval_s=1.0)
    rows = _timed(tmp_path / "t.rrd")
    t_cable = np.array([t for t, _ in rows[("/world/cable", "LineStrips3D:strips")]]) / 1e9
    expected = np.r_[np.arange(0.0, 12.0 + 1e-9, 1.0), ref.t[-1]]  # 0, 1, ..., 12 s, 12.4 s
    np.testing.assert_allclose(t_cable, expected, atol=1e-6)
    assert len(rows[("/world/cable", "LineStrips3D:colors")]) == len(expected)
    last = np.asarray(rows[("/world/cable", "LineStrips3D:strips")][-1][1][-1], dtype=np.float32)
    np.testing.assert_array_equal(last, ref.r[-1, -2:].astype(np.float32))  # the final cable
    for k in [("/world/body", "Points3D:positions"), ("/world/vehicle_frame",
              "Transform3D:quaternion"), ("/plots/body", "Scalars:scalars")]:
        assert len(rows[k]) == len(ref)


@pytest.mark.parametrize("bad", [-0.1, float("nan"), float("inf")])
def test_cable_interval_must_be_a_time(tmp_path, bad):
    with pytest.raises(InputError, match="cable_interval_s"):
        RerunSink(tmp_path / "x.rrd", cable_interval_s=bad)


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


def test_cable_colours_of_slack_nan_and_overload():
    """NaN and slack (0, or a negative rounding) take the dark end of the ramp, tensions at or
    above the scale the red end; strips are the two end nodes of each segment."""
    from towline.logs.rerun_sink import _cable_arrays, color_table

    r = np.arange(2 * 4 * 3, dtype=float).reshape(2, 4, 3)
    ten = np.array([[np.nan, 0.0, -1.0], [5000.0, 1e4, 1e9]])
    strips, colors = _cable_arrays(r, ten, color_table(1e4), 1e4)
    packed = np.array(colors.to_pylist(), dtype=np.uint32).reshape(2, 3)
    rgba = np.stack([(packed >> s) & 0xFF for s in (24, 16, 8, 0)], axis=-1)
    np.testing.assert_array_equal(rgba, S.tension_rgba(ten, 1e4))
    np.testing.assert_array_equal(np.array(strips.to_pylist()), np.stack([r[:, :-1], r[:, 1:]],
                                                                         axis=2).reshape(6, 2, 3))
