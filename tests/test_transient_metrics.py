"""lumped/metrics.py against synthetic leg histories whose extremes, overshoot and settling
times are known in closed form (first-order approach, damped oscillation), and the band's
input checks."""

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from towline.errors import InputError
from towline.lumped.metrics import LegMetrics, leg_metrics, parse_band, settle_time

T0 = 100.0  # leg start (s): times in the metrics are absolute, settling times from the start


def _grid(t_end=600.0, dt=0.05):
    return T0 + np.arange(0.0, t_end + dt / 2, dt)


def test_first_order_approach_settles_at_tau_ln_50_without_overshoot():
    # depth 200 m -> 260 m with time constant 40 s: |x - x_s| = 60 e^(-t/tau) <= 2 % of 60
    # from t = tau ln 50 on; no overshoot; extremes at the ends
    t = _grid()
    tau = 40.0
    x = 260.0 - 60.0 * np.exp(-(t - T0) / tau)
    m = leg_metrics(t, {"body_depth": x}, settled=True, band=parse_band("2%"), t_start=T0)
    q = m.quantities["body_depth"]
    assert q.start == 200.0 and q.end == pytest.approx(260.0, abs=1e-4)
    assert q.overshoot == 0.0 and q.overshoot_percent == 0.0
    assert q.settle_time == pytest.approx(tau * math.log(50.0), abs=1e-3)
    assert (q.min, q.t_min) == (200.0, T0)
    assert q.t_max == t[-1]
    # absolute band 5 m: 60 e^(-t/tau) = 5 (the end value is 1e-5 m short of 260 m)
    m5 = leg_metrics(t, {"body_depth": x}, settled=True, band=parse_band("5m"))
    assert m5.quantities["body_depth"].settle_time == pytest.approx(tau * math.log(12.0),
                                                                    abs=1e-2)
    assert m5.quantities["body_depth"].band == 5.0


def test_damped_oscillation_overshoot_peak_and_settling():
    # top tension 10 kN -> 14 kN, x = x_s - 4000 e^(-t/tau) cos(w t): the first peak is where
    # tan(w t) = -1/(w tau); the last exit from the 2 % band is the last root of
    # 4000 e^(-t/tau) |cos(w t)| = 80
    tau, w = 60.0, 2 * math.pi / 50.0
    t = _grid(t_end=1200.0, dt=0.02)
    s = t - T0
    x = 14000.0 - 4000.0 * np.exp(-s / tau) * np.cos(w * s)
    m = leg_metrics(t, {"top_tension": x}, settled=True, band=parse_band("2%"), t_start=T0)
    q = m.quantities["top_tension"]
    t1 = (math.pi - math.atan(1.0 / (w * tau))) / w
    peak = 14000.0 - 4000.0 * math.exp(-t1 / tau) * math.cos(w * t1)
    assert q.max == pytest.approx(peak, abs=1e-2)
    assert q.t_max == pytest.approx(T0 + t1, abs=0.02)
    assert q.overshoot == pytest.approx(peak - q.end, abs=1e-2)
    assert q.overshoot_percent == pytest.approx(100 * (peak - q.end) / (q.end - 10000.0),
                                                abs=1e-4)
    assert q.min == 10000.0 and q.t_min == T0
    # the last exit: between the extremum of |cos| before the envelope falls below 2 % and the
    # next zero of cos
    env = lambda u: 4000.0 * math.exp(-u / tau)  # noqa: E731
    u_env = tau * math.log(4000.0 / 80.0)  # the envelope reaches the band here
    k = math.floor(w * u_env / math.pi)  # last extremum of |cos| (k pi / w) before it
    f = lambda u: env(u) * abs(math.cos(w * u)) - 80.0  # noqa: E731
    u_exit = brentq(f, k * math.pi / w, (k + 0.5) * math.pi / w)
    assert q.settle_time == pytest.approx(u_exit, abs=0.02)
    # the band is 2 % of the change, in N
    assert q.band == pytest.approx(0.02 * (q.end - 10000.0))


def test_fixed_duration_leg_reports_distance_from_its_steady_state():
    t = _grid(t_end=300.0)
    x = 200.0 + 0.1 * (t - T0)  # still diving when the leg ends
    m = leg_metrics(t, {"body_depth": x}, settled=False, band=parse_band("2%"),
                    steady={"body_depth": 260.0})
    q = m.quantities["body_depth"]
    assert not m.settled
    assert math.isnan(q.settle_time) and math.isnan(q.overshoot) and math.isnan(q.settled)
    assert q.end_minus_steady == pytest.approx(230.0 - 260.0)
    assert q.end_minus_steady_percent == pytest.approx(-100 * 30.0 / 260.0)
    assert m.message.startswith("did not settle") and "body_depth -30" in m.message


def test_slack_body_end_and_straight_leg_radius():
    t = np.arange(0.0, 10.0, 1.0)
    bt = np.array([5.0, 3.0, 0.0, 0.0, 2.0, 7.0, 9.0, 8.0, 8.0, 8.0])
    m = leg_metrics(t, {"body_tension": bt, "body_radius": np.full(10, np.nan)},
                    settled=False, band=parse_band("2%"))
    assert m.body_slack and m.t_slack == 2.0 and m.slack_time == 2.0
    assert "body_radius" not in m.quantities  # empty on a straight leg
    q = m.quantities["body_tension"]
    assert (q.min, q.t_min, q.max, q.t_max) == (0.0, 2.0, 9.0, 6.0)
    back = LegMetrics.from_dict(m.to_dict())
    assert back.to_dict() == m.to_dict()


def test_settle_time_edges():
    t = np.arange(5.0)
    assert settle_time(t, np.zeros(5), 0.0, 1.0) == 0.0  # never left
    assert math.isnan(settle_time(t, np.array([0, 0, 0, 0, 5.0]), 0.0, 1.0))  # still out
    assert settle_time(t, np.array([3.0, 1.0, 0, 0, 0]), 0.0, 2.0) == 0.5


@pytest.mark.parametrize("text", ["5", "5N", "2 %%", "-2%", "150%", "0m", 5.0])
def test_bad_band_is_refused_naming_the_field(text):
    with pytest.raises(InputError) as e:
        parse_band(text, "--settle-band")
    assert e.value.field == "--settle-band"


def test_band_units():
    assert parse_band("15ft").value == pytest.approx(15 * 0.3048)
    assert parse_band("2%").relative and parse_band("2 %").value == pytest.approx(0.02)


def test_settling_time_counts_from_the_leg_start_not_its_first_sample():
    # a leg starting between two samples (a fixed-duration leg before it ended off the grid)
    t = T0 + 0.4 + np.arange(0.0, 400.0, 0.5)
    tau = 40.0
    x = 1.0 - np.exp(-(t - T0) / tau)
    m = leg_metrics(t, {"body_depth": x}, settled=True, band=parse_band("2%"), t_start=T0)
    q = m.quantities["body_depth"]
    # the change runs from the first sample's value, so the band is 2 % of (x_end - x(t_0));
    # x enters it where 1 - exp(-s / tau) = x_end - w, s counted from the leg start T0
    w = 0.02 * (q.end - q.start)
    assert q.settle_time == pytest.approx(-tau * math.log(1.0 - q.end + w), abs=2e-3)


def test_the_simulator_keeps_every_column_the_metrics_read():
    from towline.lumped.metrics import KINDS
    from towline.lumped.series import COLUMNS, TRACE_COLUMNS

    assert set(TRACE_COLUMNS) == set(KINDS) | {"t", "leg"} and set(TRACE_COLUMNS) <= set(COLUMNS)



def test_a_leg_that_starts_settled_has_no_change_and_settles_at_once():
    # a leg that starts on its steady state: the depth moves by round-off only (1e-10 m), so
    # 2 % of "the change" is no band, and a percentage of it no overshoot; with the run's
    # resolution (1e-4 of a 1000 m cable: 0.1 m) the band is 0.1 m, the overshoot has no
    # percentage and the settling time is 0 (it never left the band)
    t = _grid(t_end=100.0, dt=1.0)
    x = 372.582 + 1e-10 * np.sin(t)
    bare = leg_metrics(t, {"body_depth": x}, settled=True, band=parse_band("2%"), t_start=T0)
    assert bare.quantities["body_depth"].settle_time > 50.0  # 2 % of 1e-10 m: the noise
    m = leg_metrics(t, {"body_depth": x}, settled=True, band=parse_band("2%"), t_start=T0,
                    resolution={"length": 0.1})
    q = m.quantities["body_depth"]
    assert q.band == 0.1 and q.settle_time == 0.0
    assert math.isnan(q.overshoot_percent) and 0.0 <= q.overshoot < 3e-10
    # a real change is unaffected by a resolution below 2 % of it: 200 m -> 260 m, band 1.2 m
    tau = 40.0
    t = _grid()
    x = 260.0 - 60.0 * np.exp(-(t - T0) / tau)
    m = leg_metrics(t, {"body_depth": x}, settled=True, band=parse_band("2%"), t_start=T0,
                    resolution={"length": 0.1})
    q = m.quantities["body_depth"]
    assert q.band == pytest.approx(1.2, abs=1e-6) and q.overshoot_percent == 0.0
    assert q.settle_time == pytest.approx(tau * math.log(50.0), abs=1e-3)
