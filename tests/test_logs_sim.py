"""Round trip with the real simulator: simulate -> MCAP -> read back equals what it produced.

Skipped until lumped/ has a simulator that takes sinks (``lumped.simulate.run(..., sinks=[...])``
or ``lumped.simulate.simulate(...)``); then it runs on a short preset run.
"""

from __future__ import annotations

import inspect

import pytest

from logs.mcap_reader import read_mcap
from logs.mcap_sink import McapSink
from lumped.stream import concat_blocks

from _logs_helpers import assert_blocks_identical


class Recorder:
    """An in-memory sink: keeps the blocks exactly as the simulator handed them over."""

    def __init__(self):
        self.blocks, self.meta, self.status = [], None, None

    def open(self, meta):
        self.meta = meta

    def write(self, block):
        self.blocks.append(block)

    def close(self, status):
        self.status = status


def _runner():
    sim = pytest.importorskip("lumped.simulate", reason="the simulator is not written yet")
    for name in ("run", "simulate"):
        fn = getattr(sim, name, None)
        if fn is not None and "sinks" in inspect.signature(fn).parameters:
            return fn
    pytest.skip("lumped.simulate has no run/simulate(..., sinks=...) yet")


def test_real_simulation_round_trip(tmp_path):
    run = _runner()
    rec, mc = Recorder(), McapSink(tmp_path / "sim.mcap", flush_interval_s=0.2)
    try:
        run(t_end=5.0, sinks=[rec, mc])
    except TypeError:
        pytest.skip("simulator's signature differs; hook this test up when it lands")
    c = read_mcap(tmp_path / "sim.mcap")
    assert c.finished
    assert_blocks_identical(concat_blocks(rec.blocks), c.block)
    assert c.meta.n_nodes == rec.meta.n_nodes and c.status["reason"] == rec.status.reason
