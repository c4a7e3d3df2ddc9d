"""logs/_rrd_native.py makes the calls of Rerun's native module that Rerun's Python SDK makes for
the same recording: the blueprint, the static entities, the documents and the columns' component
descriptors and Arrow types.  The reference is the SDK itself (rerun.blueprint, rr.Points3D, ...),
as logs/rerun_sink.py used it before; each call is recorded at ``rerun_bindings`` and compared
argument by argument (the random ids of views and containers matched in order of appearance)."""

from __future__ import annotations

import re

import numpy as np
import pytest

rr = pytest.importorskip("rerun")
import rerun_bindings  # noqa: E402

from towline.logs import _rrd_native as N  # noqa: E402
from towline.logs import rerun_sink as R  # noqa: E402
from towline.logs.synthetic import synthetic_meta  # noqa: E402
from towline.lumped.stream import RunStatus  # noqa: E402

TRACED = ("new_recording", "new_blueprint", "set_time_sequence", "log_arrow_msg",
          "send_arrow_chunk", "memory_recording", "flush", "save", "send_recording_name",
          "disconnect", "disconnect_orphaned_recordings", "connect_grpc")
UUID = re.compile(r"[0-9a-f]{8}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{12}")


def _sdk_blueprint():
    """logs/rerun_sink.py's blueprint as the SDK built it."""
    import rerun.blueprint as rrb

    plots = rrb.Vertical(
        rrb.TimeSeriesView(origin="plots/body", name="Body: radius, depth (m), lag (deg)"),
        rrb.TimeSeriesView(origin="plots/tension", name="Top and body tension (N)"),
        rrb.TimeSeriesView(origin="plots/convergence", name="Convergence"),
        rrb.TimeSeriesView(origin="plots/vehicle", name="Vehicle x, y, z (m), heading (deg)"),
    )
    views = rrb.Vertical(
        rrb.Spatial3DView(origin="world", name="Cable, body and vehicle (inertial frame)"),
        rrb.Spatial3DView(origin=R.VEHICLE_FRAME,
                          contents=["+ /world/cable", "+ /world/body",
                                    f"+ /{R.VEHICLE_FRAME}/**"],
                          name="Cable in the vehicle frame, steady solution overlaid"),
    )
    return rrb.Blueprint(rrb.Horizontal(views, plots, column_shares=[3, 2]),
                         collapse_panels=False)


def _sdk_static(rec, meta) -> None:
    """logs/rerun_sink.py's log_static as the SDK logged it."""
    rec.send_recording_name(meta.scenario_name or "towline run")
    rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Y_UP, static=True)
    rec.log(R.VEHICLE_FRAME, rr.TransformAxes3D(20.0), static=True)
    rec.log(f"{R.VEHICLE_FRAME}/vehicle", rr.Points3D([[0.0, 0.0, 0.0]],
                                                      colors=[[120, 200, 255]],
                                                      labels=["vehicle"]), static=True)
    if meta.steady_overlay is not None:
        ov = np.asarray(meta.steady_overlay, dtype=float)
        rec.log(f"{R.VEHICLE_FRAME}/steady",
                rr.LineStrips3D([ov], colors=[[255, 0, 255]], radii=[-2.0],
                                labels=["steady solution"]), static=True)
    for ent, rgb in R.TRAILS.items():
        rec.log(ent, rr.LineStrips3D.from_fields(colors=[rgb]), static=True)
    for ent, series in R.PLOTS.items():
        rec.log(ent, rr.SeriesLines(names=[nm for _, nm, _ in series],
                                    colors=[c for _, _, c in series]), static=True)
    info = (f"towline {meta.version}\nscenario: {meta.scenario_name or '(unnamed)'}\n"
            f"nodes: {meta.n_nodes}\nsolver: {meta.solver}\n"
            f"model options: {meta.model_options}")
    rec.log("run_info", rr.TextDocument(info), static=True)


def _meta():
    return synthetic_meta(6)


STATUS = RunStatus(reason="converged", message="leg 1 converged", t_end=12.5, n_samples=26)


def _sdk_run(path, meta):
    rec = rr.RecordingStream("towline")
    rec.save(path, default_blueprint=_sdk_blueprint())
    _sdk_static(rec, meta)
    rec.log(R.RUN_DOC, rr.TextDocument("{}"), static=True)
    rec.log("run_status", rr.TextDocument(R.run_status_text(STATUS)), static=True)
    rec.flush()
    rec.disconnect()


def _native_run(path, meta):
    rec = N.Stream.recording("towline")
    rec.save(path, default_blueprint=R.blueprint("towline"))
    R.log_static(rec, meta)
    R.log_text(rec, R.RUN_DOC, "{}")
    R.log_text(rec, "run_status", R.run_status_text(STATUS))
    rec.flush()
    rec.disconnect()


def _trace(monkeypatch, run, path):
    """The calls ``run(path)`` makes of rerun_bindings, normalized: streams and ids by order of
    appearance, descriptors as (component, archetype, type), arrays as (type, values)."""
    calls, streams, ids = [], [], {}

    def stream(x):
        for i, s in enumerate(streams):
            if s is x:
                return f"stream{i}"
        streams.append(x)
        return f"stream{len(streams) - 1}"

    def uid(text):
        return UUID.sub(lambda m: ids.setdefault(m.group(0), f"id{len(ids)}"), text)

    def norm(k, v):
        if k in ("recording", "blueprint_stream"):
            return stream(v)
        if k == "recording_id":
            return "random"
        if k == "path":
            return "path"
        if k == "default_blueprint":
            return "blueprint" if v is not None else None
        if isinstance(v, dict):
            out = []
            for d, a in v.items():
                key = (d.component, d.archetype, d.component_type) if hasattr(
                    d, "component") else d
                vals = a.to_pylist()
                if str(a.type) == str(N.UUID_TYPE):  # the root container's id
                    import uuid

                    vals = [uid(str(uuid.UUID(bytes=bytes(x)))) for x in vals]
                vals = [uid(x) if isinstance(x, str) else x for x in vals]
                out.append((key, str(a.type), vals))
            return out
        if isinstance(v, str):
            return uid(v)
        return v

    for name in TRACED:
        f = getattr(rerun_bindings, name)

        def wrapped(*a, _f=f, _name=name, **kw):
            out = _f(*a, **kw)
            calls.append((_name, [norm("", x) for x in a],
                          {k: norm(k, v) for k, v in sorted(kw.items())}))
            if _name in ("new_recording", "new_blueprint"):
                stream(out)
            return out

        monkeypatch.setattr(rerun_bindings, name, wrapped)
    run(path, _meta())
    monkeypatch.undo()
    return calls


def test_native_stream_makes_the_sdks_calls(tmp_path, monkeypatch):
    sdk = _trace(monkeypatch, _sdk_run, tmp_path / "sdk.rrd")
    native = _trace(monkeypatch, _native_run, tmp_path / "native.rrd")
    assert [c[0] for c in native] == [c[0] for c in sdk]
    for got, want in zip(native, sdk):
        assert got == want
    assert (tmp_path / "native.rrd").stat().st_size > 0


def test_column_descriptors_and_types_are_the_sdks():
    d = R._descriptors()

    def same(a, b):
        assert (a.component, a.archetype, a.component_type) == \
            (b.component, b.archetype, b.component_type)

    same(d["positions"], rr.Points3D.descriptor_positions())
    same(d["translation"], rr.Transform3D.descriptor_translation())
    same(d["quaternion"], rr.Transform3D.descriptor_quaternion())
    same(d["scalars"], rr.Scalars.descriptor_scalars())
    same(d["strips"], rr.LineStrips3D.descriptor_strips())
    same(d["colors"], rr.LineStrips3D.descriptor_colors())
    same(d["history"], rr.ComponentDescriptor(R.HISTORY_COMPONENT))
    assert N.VEC3 == rr.components.Position3DBatch._ARROW_DATATYPE
    assert N.VEC3 == rr.components.Translation3DBatch._ARROW_DATATYPE
    assert N.QUAT == rr.components.RotationQuatBatch._ARROW_DATATYPE
    assert N.LINE_STRIP3D == rr.components.LineStrip3DBatch._ARROW_DATATYPE


def test_simulate_sinks_do_not_import_the_sdk(tmp_path):
    """A run with its logs (the .rrd too) imports rerun_bindings, never the SDK's Python layer."""
    import subprocess
    import sys

    code = ("import sys\n"
            "from towline.logs.rerun_sink import RerunSink\n"
            "from towline.logs.synthetic import synthetic_blocks, synthetic_meta\n"
            f"s = RerunSink({str(tmp_path / 'x.rrd')!r}, threaded=False)\n"
            "s.open(synthetic_meta(6))\n"
            "for b in synthetic_blocks(n_samples=30, block_size=10, n_nodes=6): s.write(b)\n"
            "from towline.lumped.stream import RunStatus\n"
            "s.close(RunStatus(reason='converged', message='', t_end=1.0, n_samples=30))\n"
            "print('rerun' in sys.modules, 'rerun_bindings' in sys.modules)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         cwd=tmp_path, check=True).stdout.split()
    assert out == ["False", "True"]
