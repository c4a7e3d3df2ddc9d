"""Blocks stepped in batches (lumped/simulate.py BATCH_SAMPLES) give the run one block at a
time gives, bit for bit: every sample, the legs' reports (settled state, verdicts, metrics),
the final state and the stepper's counters.  The small scenario's batches hold ~170 blocks,
so the decisions that void the blocks stepped after them all fall inside a batch: the step
tolerance tightened on a stalled turn, the turn's end, the straight leg's start (its step
tolerance reset), the run's end; the fixed-duration turn ends by time inside a batch."""

from __future__ import annotations

import math
import tomllib

import numpy as np
import pytest

import towline.lumped.simulate as S
from towline.lumped.model import options_from_section
from towline.lumped.path import path_from_section
from towline.scenario import build_system

from _scenarios import SMALL

# a turn of fixed duration (it ends inside a block), then straight until converged
FIXED_TURN = SMALL + """
[[path.legs]]
kind = "turn"
radius = "5m"
direction = "port"
duration = "47.3s"
transition = "2s"
[[path.legs]]
kind = "straight"
until = "converged"
"""


def _run(text: str, stepper: str, batch_samples: int, monkeypatch):
    monkeypatch.setattr(S, "BATCH_SAMPLES", batch_samples)
    # a batch also ends after BATCH_SECONDS of wall time: on a loaded machine that could end
    # every batch before the decision the test needs inside one
    monkeypatch.setattr(S, "BATCH_SECONDS", math.inf)
    sc = build_system(tomllib.loads(text))
    opts = options_from_section(sc.sections.get("lumped", {}), stepper=stepper)
    legs, start = path_from_section(dict(sc.sections.get("path", {})), sc.system.tow)
    sim = S.Simulation(sc.system, legs, opts, start=start)
    sim.stepper = _Counted(sim.stepper)
    return sim, sim.run(), sim.stepper.calls


class _Counted:
    """A stepper that records the first step of every block it is asked to step."""

    def __init__(self, stepper):
        self._s = stepper
        self.calls: list[int] = []

    def advance(self, *a):
        self.calls.append(int(a[3]))
        return self._s.advance(*a)

    def __getattr__(self, name):
        return getattr(self._s, name)


@pytest.mark.parametrize("stepper", ["implicit", "rk4"])
@pytest.mark.parametrize("text", [SMALL, FIXED_TURN], ids=["turn-entry-exit", "fixed-turn"])
def test_batches_of_blocks_run_as_one_block_at_a_time(text, stepper, monkeypatch):
    batch = S.BATCH_SAMPLES
    one, r1, c1 = _run(text, stepper, 1, monkeypatch)
    many, rb, cb = _run(text, stepper, batch, monkeypatch)
    assert r1.status.reason == "converged" and rb.status == r1.status
    assert len(c1) == len(set(c1))  # one block at a time: nothing stepped in vain
    assert len(cb) > len(c1), "no decision voided blocks of a batch"
    for f in r1.samples.__dataclass_fields__:
        np.testing.assert_array_equal(getattr(rb.samples, f), getattr(r1.samples, f), err_msg=f)
    assert [lg.to_dict() for lg in rb.legs] == [lg.to_dict() for lg in r1.legs]
    assert rb.t == r1.t and rb.steps == r1.steps and rb.stepper_stats == r1.stepper_stats
    np.testing.assert_array_equal(rb.r, r1.r)
    np.testing.assert_array_equal(rb.v, r1.v)
    h1, hb = one.hist.to_arrays(one.n), many.hist.to_arrays(many.n)
    for k in h1:
        np.testing.assert_array_equal(hb[k], h1[k], err_msg=k)
    if stepper == "implicit" and text is SMALL:
        assert r1.legs[0].step_tol < 1e-5  # the turn's step tolerance was tightened
