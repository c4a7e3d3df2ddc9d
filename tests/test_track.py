"""Recorded tracks and heave (lumped/track.py, lumped/path.py): a track sampled from the
built-in legs reproduces the built-in run; the smoothing length means what the docs say;
the lat/lon projection against the meridian arc; malformed tracks get one line naming the
row; a heaving tow point makes the tension oscillate at the heave period; the example
scenario runs."""

import math
import sys
from pathlib import Path as FsPath

import numpy as np
import pytest

from towline.cli import main
from towline.errors import InputError
from towline.lumped.model import LumpedOptions
from towline.lumped.path import Leg, Path, leg_from_dict, path_from_section
from towline.lumped.series import derive
from towline.lumped.simulate import Simulation
from towline.lumped.track import enu_from_latlon, read_track, smooth

REPO = FsPath(__file__).resolve().parent.parent
# the small tow and its built-in path: examples/track_accuracy.py's (which prints the figures
# of docs/operations.md these tests check)
sys.path.insert(0, str(REPO / "examples"))
try:
    from track_accuracy import L, write_track
    from track_accuracy import LEGS as BUILTIN
    from track_accuracy import system as small
finally:
    sys.path.pop(0)


@pytest.mark.parametrize("stepper", ["rk4", "implicit"])
def test_track_sampled_every_second_reproduces_the_builtin_run(tmp_path, stepper):
    """Straight 20 s, then a 20 m port turn entered over 10 s, sampled every 1 s: with the
    interpolating spline (smoothing 0) every node at every sample within 1e-5 of the length
    of the built-in run (measured: 3.2e-7 with either stepper; with smoothing 0.25 s: 2.3e-4,
    docs/operations.md)."""
    builtin = write_track(tmp_path / "tr.csv")
    tr = read_track(tmp_path / "tr.csv", smoothing=0.0)
    track = Path(legs=[Leg(kind="track", duration=tr.duration, track=tr)], speed0=1.0)
    ts = np.linspace(0.0, 60.0, 601)
    a = np.array([builtin.state(t) for t in ts])
    b = np.array([track.state(t) for t in ts])
    # the tow point itself (measured: 3.5e-6 m, 1.3e-5 m/s)
    assert np.max(np.abs(a[:, :3] - b[:, :3])) / L < 1e-6
    assert np.max(np.abs(a[:, 3:6] - b[:, 3:6])) < 5e-5
    assert track.speed0 == pytest.approx(1.0, rel=1e-12) and track.curvature0 == 0.0
    opts = LumpedOptions(n_segments=8, output_interval=0.5, stepper=stepper)
    ra = Simulation(small(), BUILTIN, opts, compare=False).run().samples
    rb = Simulation(small(), track.legs, opts, compare=False).run().samples
    assert ra.r.shape == rb.r.shape and ra.t[-1] == pytest.approx(60.0)
    assert np.max(np.abs(ra.r - rb.r)) / L < 1e-5


def test_smoothing_length_halves_the_power_at_period_2_pi_h():
    """The smoothing spline with length h is a low-pass filter with gain 1/(1 + (omega h)^4)
    (lumped/track.py): a sinusoid of period 2 pi h comes out at amplitude 1/2, one of 10 x
    that period almost untouched."""
    h = 3.0
    t = np.arange(0.0, 600.0, 0.5)
    for period, gain in ((2 * math.pi * h, 0.5), (20 * math.pi * h, 1.0 / (1 + 1e-4))):
        y = np.sin(2 * math.pi * t / period)
        mid = (t > 150) & (t < 450)
        amp = np.max(np.abs(smooth(t, y, h)(t[mid])))
        assert amp == pytest.approx(gain, abs=0.01)


def test_latlon_tangent_plane_against_the_meridian_arc():
    """10 km due north of 45 N: the tangent-plane north equals the WGS84 meridian arc
    within 2.5e-6 of the distance, and east is ~0 (docs: (d/R)^2 accuracy)."""
    from scipy.integrate import quad

    a, f = 6378137.0, 1.0 / 298.257223563
    e2 = f * (2 - f)
    lat0 = math.radians(45.0)

    def m(phi):
        return a * (1 - e2) / (1 - e2 * math.sin(phi) ** 2) ** 1.5

    dphi = 10e3 / m(lat0)
    arc = quad(m, lat0, lat0 + dphi)[0]
    e, n = enu_from_latlon(np.degrees([lat0, lat0 + dphi]), np.array([7.0, 7.0]))
    assert abs(n[1] - arc) / arc < 2.5e-6 and abs(e[1]) < 1e-6


def test_track_after_builtin_legs_is_placed_where_the_vehicle_is(tmp_path):
    """A track leg after a straight leg and a turn starts where the vehicle is, on its course,
    with the velocity continuous; the built-in leg after it starts where the track ends."""
    write_track(tmp_path / "tr.csv")
    legs = [Leg(kind="straight", duration=10.0),
            Leg(kind="turn", radius=30.0, direction="starboard", duration=15.0),
            leg_from_dict({"kind": "track", "track": "tr.csv"}, 2, base=tmp_path),
            Leg(kind="straight", duration=5.0)]
    p = Path(legs=legs, speed0=1.0)
    for t0 in (p.leg_starts[2], p.leg_starts[3]):
        before, after = p.state(t0 - 1e-7), p.state(t0 + 1e-7)
        assert np.max(np.abs(before[:6] - after[:6])) < 1e-5
        assert abs(math.remainder(before[9] - after[9], 2 * math.pi)) < 1e-5
    with pytest.raises(InputError, match=r"path.legs\[1\].track.*velocity would jump"):
        Path(legs=[Leg(kind="straight", duration=10.0), legs[2]], speed0=2.0)


def test_track_round_trips_through_a_checkpoint_dict(tmp_path):
    write_track(tmp_path / "tr.csv")
    legs, _ = path_from_section({"track": "tr.csv", "smoothing": "2s"}, None, base=tmp_path)
    p = Path(legs=legs, speed0=1.0)
    q = Path.from_dict(p.to_dict())
    assert np.array_equal(p.pieces, q.pieces) and np.array_equal(p.table, q.table)


GOOD = ["t,x,y"] + [f"{i},{2.0 * i},0" for i in range(10)]


def _case(lines):
    return "\n".join(lines) + "\n"


MALFORMED = {
    "non-monotonic": (_case(GOOD[:5] + ["2.5,5,0"] + GOOD[6:]), r"line 6, column t.*after"),
    "repeated time": (_case(GOOD[:5] + ["3,8,0"] + GOOD[6:]), r"line 6, column t"),
    "gap": (_case(GOOD[:6] + [f"{i + 20},{2.0 * (i + 20)},0" for i in range(5, 10)]),
            r"line 7, column t.*gap"),
    "NaN": (_case(GOOD[:4] + ["3,nan,0"] + GOOD[5:]), r"line 5, column x.*finite number"),
    "empty cell": (_case(GOOD[:4] + ["3,,0"] + GOOD[5:]), r"line 5, column x"),
    "jump": (_case(GOOD[:7] + ["6,500,0"] + GOOD[8:]), r"line 8\).*jump in position"),
    "missing column": (_case(["t,x"] + [f"{i},{i}" for i in range(10)]),
                       r"line 1\).*column 'y'"),
    "unknown column": (_case(["t,x,y,speed"] + [f"{i},{i},0,1" for i in range(10)]),
                       r"line 1, column speed"),
    "short row": (_case(GOOD[:3] + ["2,4"] + GOOD[4:]), r"line 4\).*3 cells"),
    "too few rows": (_case(GOOD[:3]), r"at least 5 samples"),
}


@pytest.mark.parametrize("name", MALFORMED)
def test_malformed_tracks_name_the_row(tmp_path, name):
    text, msg = MALFORMED[name]
    (tmp_path / "bad.csv").write_text(text)
    with pytest.raises(InputError, match=msg):
        read_track(tmp_path / "bad.csv")


def test_a_file_that_is_not_utf8_csv_names_the_line(tmp_path):
    (tmp_path / "bad.csv").write_bytes(b"t,x,y\n0,0,0\n1,2,0\n\xff\xfe\x00garbage\n")
    with pytest.raises(InputError, match=r"line 4\).*UTF-8"):
        read_track(tmp_path / "bad.csv")


def test_cli_malformed_track_exits_2_with_one_line(tmp_path, monkeypatch, capsys):
    """One line naming the row, exit 2, nothing computed (no logs written)."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "bad.csv").write_text(MALFORMED["jump"][0])
    sc = (REPO / "examples" / "ship-turn.toml").read_text().replace("ship-turn.csv", "bad.csv")
    (tmp_path / "s.toml").write_text(sc)
    rc = main(["simulate", "--scenario", str(tmp_path / "s.toml"), "--no-progress"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and "bad.csv line 8" in err[0]
    assert not (tmp_path / "runs").exists()


def test_heave_fields_are_checked():
    with pytest.raises(InputError, match="heave_period"):
        leg_from_dict({"kind": "straight", "duration": 60, "heave_amplitude": 1.0}, 0)
    with pytest.raises(InputError, match="never settles"):
        leg_from_dict({"kind": "straight", "heave_amplitude": 1.0, "heave_period": 5}, 0)


def test_heave_is_consistent_and_the_tension_oscillates_at_its_period():
    """0.2 m heave of 4 s period on a straight tow: the vertical velocity is the derivative
    of the height (finite differences, O(dt^2)), and the top tension of the lumped model
    oscillates with its spectral peak at the heave period, by orders of magnitude more than
    the same tow without heave."""
    leg = leg_from_dict({"kind": "straight", "duration": "80s", "heave_amplitude": "0.2m",
                         "heave_period": "4s"}, 0)
    p = Path(legs=[leg], speed0=1.0)
    ts = np.linspace(0.0, 80.0, 8001)
    st = np.array([p.state(t) for t in ts])
    assert st[:, 1].max() == pytest.approx(0.2, abs=1e-6) and st[0, 1] == st[-1, 1] == 0.0
    assert np.max(np.abs(np.gradient(st[:, 1], ts) - st[:, 4])) < 3e-5
    mid = (ts > 5) & (ts < 75)  # the envelope's acceleration jumps at the ramps' ends
    assert np.max(np.abs(np.gradient(st[:, 4], ts) - st[:, 7])[mid]) < 1e-4
    opts = LumpedOptions(n_segments=8, output_interval=0.1, stepper="rk4")
    runs = [Simulation(small(), [lg], opts, compare=False).run().samples
            for lg in (leg, Leg(kind="straight", duration=80.0))]
    tens = []
    for s in runs:
        c = derive(s)
        sel = (c["t"] >= 20.0) & (c["t"] <= 60.0)
        tens.append(c["top_tension"][sel] - c["top_tension"][sel].mean())
    x = tens[0] * np.hanning(len(tens[0]))
    f = np.fft.rfftfreq(len(x), 0.1)
    peak = f[1 + np.argmax(np.abs(np.fft.rfft(x))[1:])]
    assert 1.0 / peak == pytest.approx(4.0, rel=0.03)
    assert tens[0].std() > 1.0 and tens[0].std() > 1e6 * tens[1].std()


def test_example_ship_turn_runs_and_its_track_is_what_the_script_writes(tmp_path, monkeypatch,
                                                                          capsys):
    """examples/ship-turn.toml (a recorded starboard turn in lat/lon with heave) runs end to
    end; its track file is the one examples/make_ship_track.py writes."""
    sys.path.insert(0, str(REPO / "examples"))
    try:
        import make_ship_track
    finally:
        sys.path.pop(0)
    make_ship_track.main(tmp_path / "again.csv")
    assert (tmp_path / "again.csv").read_text() == (REPO / "examples" / "ship-turn.csv").read_text()
    monkeypatch.chdir(tmp_path)
    rc = main(["simulate", "--scenario", str(REPO / "examples" / "ship-turn.toml"), "--no-logs",
               "--no-progress", "--json", "-"])
    out = capsys.readouterr().out
    import json

    summ = json.loads(out)
    assert rc == 0
    leg = summ["legs"][0]
    assert leg["kind"] == "track" and leg["t_end"] == pytest.approx(300.0)
    q = leg["metrics"]["quantities"]
    assert q["lateral"]["max"] > 10.0  # a starboard turn swings the body out to starboard


def test_logged_speed_course_and_rate_of_turn_follow_the_track(tmp_path):
    """The sample columns (lumped/series.py) of a track run: speed over ground, course and
    rate of turn equal the smoothed track's own (path curvature x speed from lumped/path.py)
    within the central differences' O(dt^2) error (dt = 0.5 s here)."""
    from towline.lumped.path import path_eval

    write_track(tmp_path / "tr.csv")
    legs, _ = path_from_section({"track": "tr.csv"}, None, base=tmp_path)
    sim = Simulation(small(), legs, LumpedOptions(n_segments=4, output_interval=0.5),
                     compare=False)
    c = derive(sim.run().samples)
    t = c["t"]
    st, kap, leg = np.empty((len(t), 10)), np.empty(len(t)), np.empty(len(t), dtype=np.int64)
    path_eval(sim.path.pieces, sim.path.table, sim.path.y0, t, st, kap, leg)
    u = np.hypot(st[:, 3], st[:, 5])
    assert np.max(np.abs(c["vehicle_speed"] - u)) < 1e-12
    assert np.max(np.abs(c["vehicle_course"] - c["vehicle_heading"])) < 1e-12
    err = np.abs(c["vehicle_turn_rate"] - u * kap)
    # the rudder ramp's ends (t = 20, 30 s) are kinks of the rate of turn: a central
    # difference over them is off by up to dt/4 x the jump of its slope, U/(R T) = 5e-3 rad/s^2
    kink = (np.abs(t - 20.0) <= 0.5) | (np.abs(t - 30.0) <= 0.5)
    smooth_part = ~kink
    smooth_part[[0, -1]] = False  # one-sided ends
    assert np.max(err[kink]) <= 0.5 / 4 * 5e-3 * 1.05
    assert np.max(err[smooth_part]) < 1e-4 * 0.5 ** 2  # rad/s, O(dt^2)
    # 1 m/s on a 20 m turn; the cubic through 1 s samples overshoots where the rudder ramp
    # ends (a kink of the curvature) by 1.8e-3 (measured)
    assert np.max(u * kap) == pytest.approx(1.0 / 20.0, rel=3e-3)
    assert np.median(u[t > 35.0] * kap[t > 35.0]) == pytest.approx(1.0 / 20.0, rel=1e-4)


def test_example_heave_straight_runs_and_the_body_heaves(tmp_path, monkeypatch, capsys):
    """examples/heave-straight.toml: 1 m of heave at 10 s on a straight tow moves the 36 m
    deep towfish by more than 0.5 m up and down (measured 35.0 to 36.8 m)."""
    import json

    monkeypatch.chdir(tmp_path)
    rc = main(["simulate", "--scenario", str(REPO / "examples" / "heave-straight.toml"),
               "--no-logs", "--no-progress", "--json", "-"])
    q = json.loads(capsys.readouterr().out)["legs"][0]["metrics"]["quantities"]
    assert rc == 0 and q["body_depth"]["max"] - q["body_depth"]["min"] > 1.0


@pytest.mark.parametrize("stepper", ["rk4", "implicit"])
def test_a_track_run_restarts_from_its_checkpoint_bit_for_bit(tmp_path, stepper):
    """The track travels in the checkpoint (Path.to_dict): stop at max_time 25.3 s of a 60 s
    heaving track, restart, go on; the same as one run, bit for bit.  (The implicit stepper
    stops at the end of the block max_time falls in: a step cut there would differ.)"""
    write_track(tmp_path / "tr.csv")
    legs, _ = path_from_section({"track": "tr.csv", "smoothing": "1s"}, None, base=tmp_path)
    legs = [Leg(**{**legs[0].__dict__, "heave_amplitude": 0.1, "heave_period": 5.0})]
    opts = dict(n_segments=6, output_interval=0.5, stepper=stepper)
    full = Simulation(small(), legs, LumpedOptions(max_time=60.0, **opts)).run()
    ck = tmp_path / "ck.npz"
    Simulation(small(), legs, LumpedOptions(max_time=25.3, **opts)).run(checkpoint=ck)
    second = Simulation.from_checkpoint(ck, max_time=60.0).run()
    assert second.t == full.t == pytest.approx(60.0)
    assert np.array_equal(second.r, full.r) and np.array_equal(second.v, full.v)
