"""Print the accuracy figures of docs/operations.md: a track sampled every second from the
built-in legs (lumped/path.py) and read back (lumped/track.py), for several smoothing lengths;
the lumped run on it against the built-in run; the lat/lon tangent plane against the meridian
arc.

    python examples/track_accuracy.py

Its small tow (:func:`system`, :data:`LEGS`, :func:`write_track`) is also the one
tests/test_track.py runs.
"""

from __future__ import annotations

import math
import tempfile
from pathlib import Path as FsPath

import numpy as np

from towline.lumped.model import LumpedOptions
from towline.lumped.path import Leg, Path
from towline.lumped.simulate import Simulation
from towline.lumped.track import enu_from_latlon, read_track
from towline.scenario import build_system

L = 10.0  # m
LEGS = [Leg(kind="straight", duration=20.0),
        Leg(kind="turn", radius=20.0, direction="port", duration=40.0, transition=10.0)]


def system():
    """The small tow: 10 m stranded cable, 5 kg body, 1 m/s (tests/test_track.py's too)."""
    raw = {"fluid": {"preset": "fresh_water"},
           "cable": {"length": f"{L}m", "diameter": "5mm", "mass_per_length": 0.2, "EA": 2e4,
                     "ks": 10, "lay": "right"},
           "body": {"shape": "general", "mass": 5.0, "drag_area": 0.01},
           "tow": {"speed": 1.0, "turn_radius": 20.0, "turn": "port"}}
    return build_system(raw).system


def write_track(path, legs=LEGS, dt: float = 1.0, speed0: float = 1.0) -> Path:
    """The built-in path's own positions every dt s (m, s) as a track file (t, x east,
    y north); returns that built-in lumped/path.py Path."""
    p = Path(legs=legs, speed0=speed0)
    with open(path, "w") as fh:
        fh.write("t,x,y\n")
        for t in np.arange(0.0, p.t_end + 1e-9, dt):
            s = p.state(t)
            fh.write(f"{t:.17g},{s[0]:.17g},{-s[2]:.17g}\n")
    return p


def main() -> None:
    with tempfile.TemporaryDirectory() as d:
        f = FsPath(d) / "track.csv"
        builtin = write_track(f)
        ts = np.linspace(0.0, 60.0, 1201)
        a = np.array([builtin.state(t) for t in ts])
        inner = (ts > 5.0) & (ts < 55.0)
        print("straight 20 s + 20 m port turn entered over 10 s at 1 m/s, sampled every 1 s")
        print("tow point error / cable length (10 m)")
        print(f"  {'smoothing h (s)':>16s} {'whole run':>10s} {'5..55 s':>10s}")
        tracks = {}
        for h in (0.0, 0.05, 0.25, 0.5, 1.0, 2.0):
            tr = read_track(f, smoothing=h)
            tracks[h] = tr
            q = Path(legs=[Leg(kind="track", duration=tr.duration, track=tr)], speed0=1.0)
            c = np.array([q.state(t) for t in ts])
            e = np.max(np.abs(a[:, [0, 2]] - c[:, [0, 2]]), axis=1) / L
            print(f"  {h:16g} {e.max():10.2e} {e[inner].max():10.2e}")
        print("lumped run (8 segments) on the track (smoothing 0) against the built-in run:")
        for stepper in ("rk4", "implicit"):
            opts = LumpedOptions(n_segments=8, output_interval=0.5, stepper=stepper)
            ra = Simulation(system(), LEGS, opts, compare=False).run().samples.r
            tr = tracks[0.0]
            rb = Simulation(system(), [Leg(kind="track", duration=tr.duration, track=tr)], opts,
                            compare=False).run().samples.r
            print(f"  {stepper:9s} every node, every sample: {np.max(np.abs(ra - rb)) / L:.2e}"
                  " of the length")
    a_, f_ = 6378137.0, 1.0 / 298.257223563
    e2 = f_ * (2 - f_)
    lat0 = math.radians(45.0)

    def m(phi):
        return a_ * (1 - e2) / (1 - e2 * math.sin(phi) ** 2) ** 1.5

    dphi = 10e3 / m(lat0)
    xs = np.linspace(lat0, lat0 + dphi, 2001)  # the meridian arc by Simpson's rule
    w = np.ones_like(xs)
    w[1:-1:2], w[2:-1:2] = 4.0, 2.0
    arc = float(np.sum(w * np.array([m(x) for x in xs])) * (xs[1] - xs[0]) / 3.0)
    _, n = enu_from_latlon(np.degrees([lat0, lat0 + dphi]), np.array([7.0, 7.0]))
    print(f"tangent plane, 10 km north of 45 N: north {n[1]:.4f} m, meridian arc {arc:.4f} m, "
          f"relative difference {abs(n[1] - arc) / arc:.2e}")


if __name__ == "__main__":
    main()
