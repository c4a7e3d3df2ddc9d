"""The paper's cases and other named standard cases, in one place (used by the tests, the
command line and the validation alike).

Each preset is written in the units of its source (strings such as '0.5in' are converted
exactly by towline.units when the scenario is built).  Values not in the paper are marked.
"""

from __future__ import annotations

import copy
from typing import Any

# Figs. 5-8 of the paper: fresh water at 50 F; circular cable d = 0.5 in, mg = 0.3 lbf/ft,
# l = 6000 ft; sphere d_B = 1.2 ft, m_B g = 250 lbf.  The paper gives no C_DB (0.5 assumed,
# sub-critical) and Fig. 5's axis values are lost: 6 kn on a 1000 ft radius is the default.
_FIG5: dict[str, Any] = {
    "name": "fig5",
    "description": "Choo & Casarella Figs. 5-7: circular cable 6000 ft, 250 lbf sphere, fresh "
                   "water 50 F; ship at 6 kn on a 1000 ft turn radius",
    "fluid": {"preset": "fresh_water", "temperature": "50F"},
    "cable": {"length": "6000ft", "diameter": "0.5in", "weight_per_length": "0.3lbf/ft",
              "normal_drag": "paper", "tangential_drag": "paper"},
    "body": {"shape": "sphere", "diameter": "1.2ft", "weight": "250lbf",
             "drag_coefficient": 0.5},
    "tow": {"speed": "6kn", "turn_radius": "1000ft", "turn": "port"},
}

# Fig. 8: the same with a stranded cable, K_s = 10 (the paper's conservative value).
_FIG8_LEFT = copy.deepcopy(_FIG5)
_FIG8_LEFT.update(name="fig8-left", description="Fig. 8: stranded cable K_s = 10, left-handed "
                  "lay, port turn (conclusion 2: deeper body, smaller radius)")
_FIG8_LEFT["cable"].update(ks=10.0, lay="left")
_FIG8_RIGHT = copy.deepcopy(_FIG8_LEFT)
_FIG8_RIGHT.update(name="fig8-right", description="Fig. 8: stranded cable K_s = 10, "
                   "right-handed lay, port turn")
_FIG8_RIGHT["cable"]["lay"] = "right"

# Fig. 9: Noonan's tank test.  Fresh water 73 F; stranded 7x19 right-handed, d = 0.25 in,
# mg = 0.1072 lbf/ft, l = 34 ft; sphere d_B = 5.0 in, m_B g = 3.57 lbf.  The carriage speed
# and radius are lost with the figure: 2 ft/s on a 20 ft radius is an assumption.
_FIG9: dict[str, Any] = {
    "name": "fig9-noonan",
    "description": "Fig. 9, Noonan's tank test: stranded 7x19 right-lay cable 34 ft, 3.57 lbf "
                   "sphere, fresh water 73 F (speed and radius assumed: 2 ft/s, 20 ft)",
    "fluid": {"preset": "fresh_water", "temperature": "73F"},
    "cable": {"length": "34ft", "diameter": "0.25in", "weight_per_length": "0.1072lbf/ft",
              "ks": 10.0, "lay": "right"},
    "body": {"shape": "sphere", "diameter": "5.0in", "weight": "3.57lbf",
             "drag_coefficient": 0.5},
    "tow": {"speed": "2ft/s", "turn_radius": "20ft", "turn": "starboard"},
}

# An aerial case: an aircraft orbiting with a long trailing wire and a drogue (after the
# systems of Skop & Choo and Crist; numbers are representative, not from the paper).
_AERIAL: dict[str, Any] = {
    "name": "aerial-orbit",
    "description": "Aircraft orbiting at 60 m/s on a 600 m radius, 5000 m wire (3.2 mm, "
                   "0.06 kg/m), 40 kg drogue; ISA sea-level air",
    "fluid": {"preset": "air"},
    "cable": {"length": "5000m", "diameter": "3.2mm", "mass_per_length": "0.06kg/m",
              "normal_drag": "constant", "cd_normal": 1.2, "tangential_drag": "diameter",
              "ct": 0.01},
    "body": {"shape": "general", "mass": "40kg", "drag_area": "0.3m^2"},
    "tow": {"speed": "60m/s", "turn_radius": "600m", "turn": "port"},
}

# A published case (issue 8): WHOI Cable, Gobat, Grosenbaugh & Triantafyllou, WHOI-97-15 (1997),
# App. E "Towed Vehicle Example", steady straight tow: ship 2.57 m/s into a 0.5 m/s current
# (3.07 m/s relative).  Constant-coefficient drag (normal Cd 1.5 on d, tangential 0.01 on the
# perimeter pi d); the viscosity does not enter (constant laws).  Sled: Cd 0.77 on the frontal
# area of a 0.736 m sphere, added mass 106.99 kg (half the displaced volume of that sphere).
# WHOI Cable: depth 331.25 m, layback 928.2 m, tension 12101 N at the ship, 6871 N at the sled.
_WHOI: dict[str, Any] = {
    "name": "whoi-towed",
    "description": "WHOI Cable towed-vehicle example (WHOI-97-15 App. E): 1000 m cable, "
                   "1135 kg sled, 2.57 m/s into a 0.5 m/s current, sea water",
    "fluid": {"preset": "custom", "density": "1025kg/m^3", "viscosity": "1.08e-3Pa*s",
              "g": "9.81m/s^2", "name": "sea water (WHOI Cable example)"},
    "cable": {"length": "1000m", "diameter": "0.0173m", "mass_per_length": "1.12kg/m",
              "wet_weight_per_length": "8.89N/m", "normal_added_mass_per_length": "0.24kg/m",
              "normal_drag": "constant", "cd_normal": 1.5, "tangential_drag": "perimeter",
              "ct": 0.01, "EA": "1.2717e7N"},
    "body": {"shape": "general", "name": "sled", "mass": "1135kg", "buoyancy": "4448N",
             "drag_coefficient": 0.77, "reference_area": 0.4254470435197441,  # pi 0.736^2 / 4 m^2
             "added_mass": "106.99kg"},
    "tow": {"speed": "2.57m/s", "current": "0.5m/s"},
}

PRESETS: dict[str, dict[str, Any]] = {p["name"]: p for p in (_FIG5, _FIG8_LEFT, _FIG8_RIGHT,
                                                               _FIG9, _AERIAL, _WHOI)}
DEFAULT_PRESET = "fig5"


def preset(name: str) -> dict[str, Any]:
    """A deep copy of the named preset's raw scenario dict (values in source units)."""
    from towline.errors import InputError

    if name not in PRESETS:
        raise InputError("preset", name, "one of " + ", ".join(sorted(PRESETS)))
    return copy.deepcopy(PRESETS[name])
