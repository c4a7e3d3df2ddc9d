"""The block encoders of logs/schemas.py (whole SampleBlocks at once, for speed) give exactly the
messages of the per-sample reference encoders: the same bytes for protobuf, the same JSON values
for the series and the SceneUpdate."""

from __future__ import annotations

import json
import math

import numpy as np

from logs import schemas as S
from logs.mcap_sink import ns_of
from logs.synthetic import synthetic_blocks


def _block():
    b = next(iter(synthetic_blocks(n_samples=40, block_size=40, n_nodes=9)))
    # undefined values (NaN -> null), a negative leg (10-byte varint), times with nanoseconds
    b.lag_angle[:5] = np.nan
    b.convergence[3] = np.inf
    b.leg[7] = -1
    b.leg[8] = 300
    b.t[:] = b.t + 1.23456789e-3
    return b


def test_block_protobuf_encoders_equal_per_sample_ones():
    b = _block()
    ns = ns_of(b.t)
    ts = S.timestamp_fields(ns)
    states = S.cable_states(b)
    node_t = S.node_tension(b.tension)
    rgba = S.tension_rgba(node_t, 1000.0)
    clouds = S.point_clouds_block(ts, b.r, node_t, rgba)
    ref_clouds = S.point_clouds(ns, b.r, node_t, rgba)
    tfs = S.frame_transforms_block(ts, "world", "vehicle", b.vehicle_pos,
                                   S.heading_quats(b.vehicle_heading))
    for i in range(len(b)):
        assert states[i] == S.cable_state(b, i)
        assert clouds[i] == ref_clouds[i]
        assert tfs[i] == S.frame_transform(int(ns[i]), "world", "vehicle", b.vehicle_pos[i],
                                           S.heading_quat(float(b.vehicle_heading[i])))
        back = S.decode_cable_state(states[i])
        assert back["leg"] == int(b.leg[i])
        assert np.array_equal(back["r"].view(np.uint64), b.r[i].view(np.uint64))


def test_block_json_encoders_equal_per_sample_ones():
    b = _block()
    ns = ns_of(b.t)
    ser, veh = S.series_jsons(b, ns), S.vehicle_jsons(b, ns)
    rgba = S.tension_rgba(S.node_tension(b.tension), 1000.0)
    for i in range(len(b)):
        n = int(ns[i])
        assert json.loads(ser[i]) == json.loads(S.series_json(b, i, n))
        assert json.loads(veh[i]) == json.loads(S.vehicle_json(b, i, n))
        assert json.loads(ser[i])["t_s"] == b.t[i]  # time exact
        assert json.loads(ser[i])["lag_angle_rad"] is None or math.isfinite(b.lag_angle[i])
        fast = S.scene_update_json_fast(n, b.r[i], rgba[i])
        assert json.loads(fast) == json.loads(S.scene_update_json(n, b.r[i], rgba[i]))
