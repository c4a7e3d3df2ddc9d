"""The physical description shared by both models: fluid, cable, towed body and tow.

Frozen, keyword-only dataclasses that check every field when built: a bad value raises
:class:`towline.errors.InputError` naming the field, the value and what is allowed, before any
computing starts.  Everything is SI (m, kg, s, N, Pa s); the paper's US units are converted at
the edges (towline.units, steady.cases).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from typing import Any

from towline.errors import InputError

from . import forces as F
from .current import Current

G_STANDARD = 9.80665  # m/s^2, standard gravity (exact by definition)


# ----------------------------------------------------------------------------- validation
def _finite(name: str, v: Any, *, minimum: float | None = None, strict: bool = False,
            unit: str = "", allow_inf: bool = False) -> float:
    what = "a finite number" if not allow_inf else "a number"
    if minimum is not None:
        what += f" {'>' if strict else '>='} {minimum:g}"
    if unit:
        what += f" ({unit})"
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise InputError(name, v, what)
    x = float(v)
    if math.isnan(x) or (math.isinf(x) and not allow_inf):
        raise InputError(name, v, what)
    if minimum is not None and (x < minimum or (strict and x == minimum)):
        raise InputError(name, v, what)
    return x


def _choice(name: str, v: Any, allowed: tuple[str, ...]) -> str:
    if v not in allowed:
        raise InputError(name, v, "one of " + ", ".join(repr(a) for a in allowed))
    return v


def _opt(name, v, **kw):
    return None if v is None else _finite(name, v, **kw)


def to_dict(obj) -> dict[str, Any]:
    """A JSON-able dict of a model dataclass (SI values; inf written as the string 'inf')."""
    out = {}
    for f in fields(obj):
        v = getattr(obj, f.name)
        if isinstance(v, float) and math.isinf(v):
            v = "inf" if v > 0 else "-inf"
        elif isinstance(v, tuple):
            v = list(v)
        out[f.name] = v
    return out


# ----------------------------------------------------------------------------- fluid
@dataclass(frozen=True, kw_only=True)
class Fluid:
    """The medium and gravity.

    density: kg/m^3 (>= 0; 0 is vacuum); viscosity: dynamic, Pa s (> 0 unless vacuum);
    g: gravitational acceleration, m/s^2 (> 0)."""

    density: float
    viscosity: float
    g: float = G_STANDARD
    name: str = ""

    def __post_init__(self):
        rho = _finite("fluid.density", self.density, minimum=0.0, unit="kg/m^3")
        mu = _finite("fluid.viscosity", self.viscosity, minimum=0.0, unit="Pa s")
        if rho > 0.0 and mu == 0.0:
            raise InputError("fluid.viscosity", self.viscosity,
                             "a viscosity > 0 (Pa s) when the density is > 0")
        _finite("fluid.g", self.g, minimum=0.0, strict=True, unit="m/s^2")
        object.__setattr__(self, "density", rho)
        object.__setattr__(self, "viscosity", mu)
        object.__setattr__(self, "g", float(self.g))

    @property
    def is_vacuum(self) -> bool:
        return self.density == 0.0


def fresh_water_density(t_c: float) -> float:
    """Density of air-free pure water at 101.325 kPa (kg/m^3), 0-40 C: Tanaka, Girard, Davis,
    Peuto & Bignell, "Recommended table for the density of water between 0 C and 40 C based on
    recent experimental reports", Metrologia 38 (2001) 301-309, Eq. (1)."""
    a1, a2, a3, a4, a5 = -3.983035, 301.797, 522528.9, 69.34881, 999.974950
    return a5 * (1.0 - (t_c + a1) ** 2 * (t_c + a2) / (a3 * (t_c + a4)))


def fresh_water_viscosity(t_c: float) -> float:
    """Dynamic viscosity of liquid water (Pa s), Vogel equation mu = A exp(B / (T - C)),
    A = 0.02939 mPa s, B = 507.88 K, C = 149.3 K (Viswanath & Natarajan, "Data Book on the
    Viscosity of Liquids", 1989); within 0.3% of IAPWS 2008 from 0 to 100 C."""
    t_k = t_c + 273.15
    return 0.02939e-3 * math.exp(507.88 / (t_k - 149.3))


def fresh_water(temperature_c: float = 10.0) -> Fluid:
    """Fresh water at temperature_c (deg C, 0 to 40).  The paper's 50 F is 10 C, 73 F is 22.78 C."""
    t = _finite("fluid.temperature", temperature_c, unit="deg C")
    if not 0.0 <= t <= 40.0:
        raise InputError("fluid.temperature", temperature_c, "0 to 40 deg C (32 to 104 F)")
    return Fluid(density=fresh_water_density(t), viscosity=fresh_water_viscosity(t),
                 name=f"fresh water at {t:g} C")


def sea_water() -> Fluid:
    """Sea water, nominal: 1025 kg/m^3, 1.08e-3 Pa s (about 20 C and 35 g/kg salinity)."""
    return Fluid(density=1025.0, viscosity=1.08e-3, name="sea water")


def air() -> Fluid:
    """Air, ISA sea level: 1.225 kg/m^3, 1.7894e-5 Pa s."""
    return Fluid(density=1.225, viscosity=1.7894e-5, name="air (ISA sea level)")


def vacuum() -> Fluid:
    return Fluid(density=0.0, viscosity=0.0, name="vacuum")


# ----------------------------------------------------------------------------- cable
NORMAL_DRAG_LAWS = ("paper", "constant")
TANGENTIAL_DRAG_LAWS = ("paper", "diameter", "perimeter")
LAYS = ("none", "left", "right")

#: Sign of the side force along the paper's b for a LEFT-handed lay (b = V x tau / |V x tau|,
#: V the cable's velocity relative to the fluid).  Fixed so that the paper's conclusion 2 holds:
#: a left lay turning to port gives a deeper body at a smaller radius than a circular cable
#: (tests/test_steady_paper_trends.py checks it).  A right lay has the opposite sign; the law
#: f_s b is then mirror-covariant, so (right lay, starboard) mirrors (left lay, port) exactly.
#: Determined numerically by the steady solver on fig5/fig8 (6 kn, 1000 ft, K_s = 10, port):
#: circular R0 = 20.282 m, depth 1654.02 m; with +1 a left lay gives R0 = 21.261 m, depth
#: 1647.04 m (shallower AND wider: contradicts conclusion 2); with -1 it gives R0 = 19.401 m,
#: depth 1659.80 m (deeper AND smaller radius, as the paper says).  Hence -1.
LEFT_LAY_SIGN = -1.0


def lay_sign(lay: str) -> float:
    """+-1 (or 0 for a circular cable) multiplying Eq. (28) along b, for the given lay."""
    return {"none": 0.0, "left": LEFT_LAY_SIGN, "right": -LEFT_LAY_SIGN}[lay]


@dataclass(frozen=True, kw_only=True)
class Cable:
    """The towline.

    length: unstretched length l (m); diameter: d (m).
    Mass: give exactly one of mass_per_length (kg/m) or weight_per_length (N/m in air, = m g).
    wet_weight_per_length: N/m; if given it overrides Eq. (13)'s w = m g - rho g A.
    EA: axial stiffness (N); None = inextensible (the paper's cable).
    normal_drag: 'paper' (Eqs. 23-26 of Re_n) or 'constant' (cd_normal on the diameter).
    tangential_drag: 'paper' (Eq. 27), 'diameter' (ct on d) or 'perimeter' (ct on pi d).
    ks, lay: side force of a stranded cable, Eq. (28); lay 'none' (circular), 'left', 'right'.
    added_mass_coefficient: C_a, added mass C_a rho A per unit length (the paper: 1).
    normal_added_mass_per_length: kg/m; if given it overrides C_a rho A.
    """

    length: float
    diameter: float
    mass_per_length: float | None = None
    weight_per_length: float | None = None
    wet_weight_per_length: float | None = None
    EA: float | None = None
    normal_drag: str = "paper"
    cd_normal: float = 1.2
    tangential_drag: str = "paper"
    ct: float = 0.0
    ks: float = 0.0
    lay: str = "none"
    added_mass_coefficient: float = 1.0
    normal_added_mass_per_length: float | None = None

    def __post_init__(self):
        _finite("cable.length", self.length, minimum=0.0, strict=True, unit="m")
        _finite("cable.diameter", self.diameter, minimum=0.0, strict=True, unit="m")
        if (self.mass_per_length is None) == (self.weight_per_length is None):
            raise InputError("cable.mass_per_length", self.mass_per_length,
                             "exactly one of cable.mass_per_length (kg/m) and "
                             "cable.weight_per_length (N/m in air)")
        _opt("cable.mass_per_length", self.mass_per_length, minimum=0.0, strict=True, unit="kg/m")
        _opt("cable.weight_per_length", self.weight_per_length, minimum=0.0, strict=True, unit="N/m")
        _opt("cable.wet_weight_per_length", self.wet_weight_per_length, unit="N/m")
        _opt("cable.EA", self.EA, minimum=0.0, strict=True, unit="N")
        _choice("cable.normal_drag", self.normal_drag, NORMAL_DRAG_LAWS)
        _finite("cable.cd_normal", self.cd_normal, minimum=0.0)
        _choice("cable.tangential_drag", self.tangential_drag, TANGENTIAL_DRAG_LAWS)
        _finite("cable.ct", self.ct, minimum=0.0)
        _finite("cable.ks", self.ks, minimum=0.0)
        _choice("cable.lay", self.lay, LAYS)
        if self.ks > 0.0 and self.lay == "none":
            raise InputError("cable.lay", self.lay, "'left' or 'right' when cable.ks > 0")
        _finite("cable.added_mass_coefficient", self.added_mass_coefficient, minimum=0.0)
        _opt("cable.normal_added_mass_per_length", self.normal_added_mass_per_length,
             minimum=0.0, unit="kg/m")

    # ---- derived quantities (SI)
    @property
    def area(self) -> float:
        """Cross-sectional area A = pi d^2 / 4 (m^2)."""
        return 0.25 * math.pi * self.diameter**2

    def mass(self, fluid: Fluid) -> float:
        """Mass per unit length m (kg/m)."""
        if self.mass_per_length is not None:
            return float(self.mass_per_length)
        return float(self.weight_per_length) / fluid.g

    def wet_weight(self, fluid: Fluid) -> float:
        """Net weight in the fluid per unit length w (N/m), Eq. (13), unless overridden."""
        if self.wet_weight_per_length is not None:
            return float(self.wet_weight_per_length)
        return F.net_weight_per_length(self.mass(fluid), fluid.g, fluid.density, self.area)

    def added_mass(self, fluid: Fluid) -> float:
        """Normal added mass per unit length (kg/m): C_a rho A, unless overridden."""
        if self.normal_added_mass_per_length is not None:
            return float(self.normal_added_mass_per_length)
        return self.added_mass_coefficient * fluid.density * self.area

    @property
    def cd_law(self) -> int:
        return F.CD_PAPER if self.normal_drag == "paper" else F.CD_CONSTANT

    @property
    def ct_law(self) -> int:
        return {"paper": F.CT_PAPER, "diameter": F.CT_DIAMETER,
                "perimeter": F.CT_PERIMETER}[self.tangential_drag]

    @property
    def lay_sign(self) -> float:
        return lay_sign(self.lay) if self.ks > 0.0 else 0.0

    @property
    def inextensible(self) -> bool:
        return self.EA is None


# ----------------------------------------------------------------------------- body
BODY_DRAG_LAWS = ("constant", "sphere-morrison2013")


@dataclass(frozen=True, kw_only=True)
class Body:
    """The towed body, as a data sheet describes it.

    mass: kg (>= 0).
    Buoyancy: volume (displaced, m^3) or buoyancy (N), not both; neither means none.
    Drag: drag_law 'constant' with either drag_area (C_D A, m^2) or drag_coefficient on
      reference_area (m^2); or 'sphere-morrison2013' (C_D of Re, Morrison 2013) on a sphere of
      reference_diameter (m).
    Added mass: added_mass (kg) or added_mass_coefficient on the displaced volume (a sphere:
      1/2); neither means none.
    Lift of a depressor (acts downward, as the paper's F_B allows): lift_coefficient on
      lift_area (m^2), L = C_L A (1/2) rho V^2.
    reference_diameter: also used for the body's Reynolds number (m).
    Use :func:`sphere` for the paper's sphere (Eqs. 43-44).
    """

    mass: float
    volume: float | None = None
    buoyancy: float | None = None
    drag_law: str = "constant"
    drag_area: float | None = None
    drag_coefficient: float | None = None
    reference_area: float | None = None
    reference_diameter: float | None = None
    added_mass: float | None = None
    added_mass_coefficient: float | None = None
    lift_coefficient: float = 0.0
    lift_area: float | None = None
    name: str = "body"

    def __post_init__(self):
        _finite("body.mass", self.mass, minimum=0.0, unit="kg")
        _opt("body.volume", self.volume, minimum=0.0, unit="m^3")
        _opt("body.buoyancy", self.buoyancy, unit="N")
        if self.volume is not None and self.buoyancy is not None:
            raise InputError("body.buoyancy", self.buoyancy,
                             "either body.buoyancy (N) or body.volume (m^3), not both")
        _choice("body.drag_law", self.drag_law, BODY_DRAG_LAWS)
        _opt("body.drag_area", self.drag_area, minimum=0.0, unit="m^2")
        _opt("body.drag_coefficient", self.drag_coefficient, minimum=0.0)
        _opt("body.reference_area", self.reference_area, minimum=0.0, strict=True, unit="m^2")
        _opt("body.reference_diameter", self.reference_diameter, minimum=0.0, strict=True,
             unit="m")
        if self.drag_law == "constant":
            if self.drag_area is not None and self.drag_coefficient is not None:
                raise InputError("body.drag_area", self.drag_area,
                                 "either body.drag_area (m^2) or body.drag_coefficient with "
                                 "body.reference_area, not both")
            if self.drag_coefficient is not None and self.reference_area is None:
                raise InputError("body.reference_area", None,
                                 "a reference area (m^2) for body.drag_coefficient")
        elif self.reference_diameter is None:
            raise InputError("body.reference_diameter", None,
                             "a sphere diameter (m) for body.drag_law 'sphere-morrison2013'")
        _opt("body.added_mass", self.added_mass, minimum=0.0, unit="kg")
        _opt("body.added_mass_coefficient", self.added_mass_coefficient, minimum=0.0)
        if self.added_mass is not None and self.added_mass_coefficient is not None:
            raise InputError("body.added_mass", self.added_mass,
                             "either body.added_mass (kg) or body.added_mass_coefficient, not both")
        if (self.added_mass_coefficient is not None and self.added_mass_coefficient > 0
                and self.volume is None and self.buoyancy is None):
            raise InputError("body.added_mass_coefficient", self.added_mass_coefficient,
                             "a displaced volume (body.volume or body.buoyancy) to apply it to")
        _finite("body.lift_coefficient", self.lift_coefficient, minimum=0.0)
        _opt("body.lift_area", self.lift_area, minimum=0.0, unit="m^2")
        if self.lift_coefficient > 0.0 and self.lift_area is None:
            raise InputError("body.lift_area", None, "a lift area (m^2) for body.lift_coefficient")

    # ---- derived quantities (SI)
    def displaced_volume(self, fluid: Fluid) -> float:
        """m^3: the volume given, or buoyancy / (rho g)."""
        if self.volume is not None:
            return float(self.volume)
        if self.buoyancy is not None and fluid.density > 0.0:
            return float(self.buoyancy) / (fluid.density * fluid.g)
        return 0.0

    def buoyancy_force(self, fluid: Fluid) -> float:
        """Upward buoyancy (N): the force given, or rho g volume."""
        if self.buoyancy is not None:
            return float(self.buoyancy) if fluid.density > 0.0 else 0.0
        return fluid.density * fluid.g * (self.volume or 0.0)

    def wet_weight(self, fluid: Fluid) -> float:
        """Net weight in the fluid w_B = m_B g - buoyancy (N), Eq. (44)."""
        return self.mass * fluid.g - self.buoyancy_force(fluid)

    def added_mass_value(self, fluid: Fluid) -> float:
        """Added mass (kg): given, or coefficient * rho * displaced volume (sphere: 1/2)."""
        if self.added_mass is not None:
            return float(self.added_mass) if fluid.density > 0.0 else 0.0
        c = self.added_mass_coefficient or 0.0
        return c * fluid.density * self.displaced_volume(fluid)

    def virtual_mass(self, fluid: Fluid) -> float:
        """M_B = m_B + added mass (kg), Eq. (43)."""
        return self.mass + self.added_mass_value(fluid)

    @property
    def cda(self) -> float:
        """C_D times reference area (m^2) for the constant law (0 if no drag given)."""
        if self.drag_area is not None:
            return float(self.drag_area)
        if self.drag_coefficient is not None:
            return float(self.drag_coefficient) * float(self.reference_area)
        if self.drag_law != "constant":
            return 0.5 * 0.25 * math.pi * float(self.reference_diameter) ** 2
        return 0.0

    @property
    def drag_law_code(self) -> int:
        return F.BODY_CD_CONSTANT if self.drag_law == "constant" else F.BODY_CD_MORRISON

    @property
    def cla(self) -> float:
        """Lift coefficient times area (m^2), lift acting downward."""
        return self.lift_coefficient * (self.lift_area or 0.0)

    def drag(self, speed: float, fluid: Fluid) -> float:
        """Drag (N) at the given speed relative to the fluid (m/s)."""
        return F.body_drag(speed, fluid.density, fluid.viscosity, self.drag_law_code, self.cda,
                           float(self.reference_diameter or 0.0))

    def lift(self, speed: float, fluid: Fluid) -> float:
        """Downward lift (N) at the given speed (m/s)."""
        return 0.5 * fluid.density * self.cla * speed * speed


def sphere(*, diameter: float, mass: float | None = None, weight: float | None = None,
           drag_coefficient: float | str = 0.5, g: float = G_STANDARD, name: str = "sphere") -> Body:
    """The paper's towed sphere (Eqs. 43-44): volume pi d^3/6, added mass (1/2) rho volume,
    drag C_DB on the frontal area pi d^2/4.

    diameter: d_B (m); give exactly one of mass (kg) or weight (N in air, m_B g);
    drag_coefficient: a number, or 'sphere-morrison2013' for Morrison's correlation of Re.
    The paper does not state C_DB; 0.5 is the sub-critical value (Re 1e3-2e5)."""
    d = _finite("body.diameter", diameter, minimum=0.0, strict=True, unit="m")
    if (mass is None) == (weight is None):
        raise InputError("body.mass", mass, "exactly one of body.mass (kg) and body.weight (N in air)")
    m = (_finite("body.mass", mass, minimum=0.0, unit="kg") if mass is not None
         else _finite("body.weight", weight, minimum=0.0, unit="N") / g)
    common = dict(mass=m, volume=math.pi * d**3 / 6.0, reference_diameter=d,
                  added_mass_coefficient=0.5, name=name)
    if isinstance(drag_coefficient, str):
        _choice("body.drag_coefficient", drag_coefficient, ("sphere-morrison2013",))
        return Body(drag_law="sphere-morrison2013", **common)
    cd = _finite("body.drag_coefficient", drag_coefficient, minimum=0.0)
    return Body(drag_law="constant", drag_coefficient=cd, reference_area=0.25 * math.pi * d**2,
                **common)


# ----------------------------------------------------------------------------- tow
TURNS = ("port", "starboard")


@dataclass(frozen=True, kw_only=True)
class Tow:
    """The vehicle's steady motion.

    speed: vehicle speed through the fluid at the attachment point (m/s, > 0 unless a hanging
      case with turn_radius inf).
    turn_radius: radius of the attachment point's circle (m, > 0; inf = straight tow).
    turn: 'port' (turn centre to port, the paper's Omega > 0) or 'starboard'.
    current: speed (m/s) of a uniform current flowing against the vehicle's course (in a
      straight tow the flow relative to the cable is speed + current).  With a turn it is
      the current against the vehicle's initial course, for the time domain only (towline
      simulate): a current during a turn has no steady state, so the steady solver refuses
      it (steady/solver.py setup).
    """

    speed: float
    turn_radius: float = math.inf
    turn: str = "port"
    current: float = 0.0

    def __post_init__(self):
        _finite("tow.speed", self.speed, minimum=0.0, unit="m/s")
        _finite("tow.turn_radius", self.turn_radius, minimum=0.0, strict=True, unit="m",
                allow_inf=True)
        _choice("tow.turn", self.turn, TURNS)
        _finite("tow.current", self.current, unit="m/s")
        if math.isfinite(self.turn_radius) and self.speed == 0.0:
            raise InputError("tow.speed", self.speed, "a speed > 0 (m/s) in a turn")

    @property
    def straight(self) -> bool:
        return math.isinf(self.turn_radius)

    @property
    def omega(self) -> float:
        """Signed angular speed (rad/s): speed / turn_radius, > 0 for a port turn (Eq. 2)."""
        if self.straight:
            return 0.0
        w = self.speed / self.turn_radius
        return w if self.turn == "port" else -w

    @property
    def relative_speed(self) -> float:
        """Speed of the vehicle relative to the fluid (m/s)."""
        return self.speed + self.current


@dataclass(frozen=True, kw_only=True)
class InlineBody:
    """A point body on the line (a depressor, a clump weight, a float, an instrument).

    at: arc length from the end body (m), strictly between 0 and the line's length;
    body: its mass, buoyancy, drag, added mass and lift, as the end body's (Body)."""

    at: float
    body: Body

    def __post_init__(self):
        _finite("inline.at", self.at, minimum=0.0, strict=True, unit="m")
        if not isinstance(self.body, Body):
            raise InputError("inline.body", self.body, "a Body")


@dataclass(frozen=True, kw_only=True)
class System:
    """Everything both models need: fluid, cable, body and tow.

    sections: the cable's sections from the body up (Cable each, with its own length), or
    () for one uniform cable; their lengths add up to cable.length (cable then describes the
    whole line's length, and the body-end section's other fields).  inline: point bodies on
    the line (InlineBody), at distinct positions strictly inside it.  current: the [current]
    section (steady/current.py Current: uniform or a profile against depth), or None (then
    tow.current, uniform against the course, as before; not both)."""

    fluid: Fluid
    cable: Cable
    body: Body
    tow: Tow
    name: str = ""
    sections: tuple = ()
    inline: tuple = ()
    current: Current | None = None

    def __post_init__(self):
        if self.current is not None:
            if not isinstance(self.current, Current):
                raise InputError("current", self.current, "a Current (steady/current.py)")
            if self.tow.current != 0.0:
                raise InputError("tow.current", self.tow.current,
                                 "0 when a [current] section is given (one current: give it "
                                 "in [current] or as tow.current, not both)")
        total = self.cable.length
        if self.sections:
            ssum = math.fsum(c.length for c in self.sections)
            if abs(ssum - total) > 1e-9 * total:
                raise InputError("cable.sections", f"lengths adding up to {ssum:.10g} m",
                                 f"section lengths adding up to cable.length = {total:.10g} m")
        ats = []
        for k, ib in enumerate(self.inline):
            if not 0.0 < ib.at < total:
                raise InputError(f"inline[{k}].at", ib.at,
                                 f"an arc length from the body strictly between 0 and "
                                 f"cable.length = {total:.10g} m")
            for j, a in enumerate(ats):
                if abs(a - ib.at) <= 1e-9 * total:
                    raise InputError(f"inline[{k}].at", ib.at,
                                     f"a position other than inline[{j}].at (two bodies "
                                     "cannot share a point)")
            ats.append(ib.at)

    @property
    def current_speed(self) -> float:
        """The largest speed of the current (m/s): |tow.current| or the [current]'s."""
        return self.current.max_speed if self.current is not None else abs(self.tow.current)

    @property
    def uniform(self) -> bool:
        """One uniform cable and no in-line body (the steady solver's line so far)."""
        return len(self.sections) <= 1 and not self.inline

    def line_sections(self) -> tuple:
        """The sections from the body up (the cable itself if none were given)."""
        return tuple(self.sections) if self.sections else (self.cable,)

    def to_dict(self) -> dict[str, Any]:
        d = {"name": self.name, "fluid": to_dict(self.fluid), "cable": to_dict(self.cable),
             "body": to_dict(self.body), "tow": to_dict(self.tow)}
        if self.sections:
            d["sections"] = [to_dict(c) for c in self.sections]
        if self.inline:
            d["inline"] = [{"at": ib.at, "body": to_dict(ib.body)} for ib in self.inline]
        if self.current is not None:
            d["current"] = self.current.to_dict()
        return d

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> "System":
        """The inverse of to_dict (SI values, 'inf' strings)."""
        def fix(x):
            return {k: (math.inf if v == "inf" else (-math.inf if v == "-inf" else v))
                    for k, v in x.items()}
        return cls(fluid=Fluid(**fix(d["fluid"])), cable=Cable(**fix(d["cable"])),
                   body=Body(**fix(d["body"])), tow=Tow(**fix(d["tow"])),
                   name=d.get("name", ""),
                   sections=tuple(Cable(**fix(c)) for c in d.get("sections", ())),
                   inline=tuple(InlineBody(at=float(ib["at"]), body=Body(**fix(ib["body"])))
                                for ib in d.get("inline", ())),
                   current=Current(**d["current"]) if d.get("current") else None)


__all__ = ["Current", "Fluid", "Cable", "Body", "Tow", "System", "InlineBody", "sphere", "fresh_water",
           "sea_water", "air", "vacuum", "lay_sign", "to_dict", "G_STANDARD", "field"]
