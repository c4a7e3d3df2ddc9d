"""What Rerun 0.41's own MCAP import (``rerun mcap convert``, the same decoders as dropping the
file on the viewer) makes of a run's file, as docs/foxglove.md states: the protobuf full state
becomes one struct component with every field (no plots), the JSON series stay raw bytes; the
way to the plots is ``towline replay FILE.mcap``, whose .rrd has them."""

import pytest

from towline.logs.cli import rebuild_rrd
from towline.logs.mcap_reader import read_mcap
from towline.logs.mcap_sink import McapSink
from towline.logs.synthetic import synthetic_blocks, synthetic_meta
from towline.lumped.stream import RunStatus

from _logs_helpers import rerun_cli


@pytest.fixture(scope="module")
def mcap(tmp_path_factory):
    path = tmp_path_factory.mktemp("imp") / "run.mcap"
    sink = McapSink(path)
    sink.open(synthetic_meta(11))
    for b in synthetic_blocks(n_samples=40, block_size=20, n_nodes=11):
        sink.write(b)
    sink.close(RunStatus(reason="finished", t_end=3.9, n_samples=40,
                         legs=[{"kind": "straight"}, {"kind": "turn"}]))
    return path


def _columns(path):
    import warnings

    from rerun.chunk import RrdReader

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        out = {}
        for ch in RrdReader(path).stream():
            rb = ch.to_record_batch()
            for name in rb.schema.names:
                out.setdefault(ch.entity_path, {})[name] = rb.column(name).type
    return out


def test_rerun_import_keeps_the_series_raw_and_the_state_as_one_struct(mcap, tmp_path):
    out = tmp_path / "conv.rrd"
    r = rerun_cli(["mcap", "convert", "--timeline-type", "duration", str(mcap), "-o", str(out)],
                  tmp_path / "home")
    assert r.returncode == 0, r.stderr
    cols = _columns(out)
    series = cols["/towline/series"]
    assert "McapMessage:data" in series  # raw JSON bytes
    assert not any(name.startswith("Scalars") for c in cols.values() for name in c)
    state = cols["/towline/state"]["towline.CableState:message"]
    fields = {state.value_type.field(i).name for i in range(state.value_type.num_fields)}
    assert {"body_depth", "body_radius", "top_tension", "lag_angle", "tension"} <= fields


def test_replay_rebuilds_the_plots(mcap, tmp_path):
    dst = rebuild_rrd(read_mcap(mcap), tmp_path / "replayed.rrd", progress=False)
    cols = _columns(dst)
    for ent in ("/plots/body", "/plots/tension", "/plots/vehicle", "/plots/convergence"):
        assert "Scalars:scalars" in cols[ent], ent


def test_replayed_rrd_exports_and_plots_as_its_mcap(mcap, tmp_path):
    # the .rrd that towline replay rebuilds from an .mcap stands on its own too
    import numpy as np

    from towline.logs.export import read_history

    dst = rebuild_rrd(read_mcap(mcap), tmp_path / "replayed.rrd", progress=False)
    a, b = read_history(dst), read_history(mcap)
    assert a.reports == b.reports == [{"kind": "straight"}, {"kind": "turn"}]
    assert a.meta.legs == b.meta.legs and a.meta.scenario_text == b.meta.scenario_text
    for k, v in b.columns.items():
        np.testing.assert_array_equal(a.columns[k], v, err_msg=k)
