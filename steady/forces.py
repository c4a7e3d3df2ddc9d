"""Force laws per unit length of cable and on the towed body (Choo & Casarella 1971).

Plain numba-jitted functions on SI floats, shared by the continuum solver (steady/) and the
lumped-mass model (lumped/): the very same code evaluates the forces in both.

Conventions (the paper's, Fig. 2): ``V`` is the velocity of the cable relative to the fluid,
``tau`` the unit tangent (towards the vehicle), ``phi`` the angle from ``V`` to ``tau``,
``V_n = V sin(phi) >= 0`` and ``V_t = V cos(phi)`` (signed), Eq. (21).  The frame is
``b = V x tau / (V sin phi)`` and ``n = b x tau``; the relative velocity's normal part is
``-V_n n``, so a drag force opposing it points along ``+n``.

Every function stays finite at ``phi -> 0`` (V_n -> 0), at ``Re -> 0`` and in vacuum
(``rho = 0``, ``mu = 0``): nothing is computed as ``0 * inf``.
"""

from __future__ import annotations

import math

from towline.jit import njit

# Normal-drag laws
CD_PAPER = 0  # Eqs. (23)-(26) of Re_n
CD_CONSTANT = 1  # a constant C_D on the diameter
# Tangential-drag laws
CT_PAPER = 0  # Eq. (27)
CT_DIAMETER = 1  # f_t = -(1/2) rho d C_t V_t |V_t|
CT_PERIMETER = 2  # f_t = -(1/2) rho pi d C_t V_t |V_t|   (WHOI Cable, MoorDyn)
# Body drag laws
BODY_CD_CONSTANT = 0
BODY_CD_MORRISON = 1  # sphere, Morrison (2013)

#: Above this Re_n Eq. (26) is not given by the paper; we hold C_D at its value here.
RE_N_MAX = 1.0e5

#: Euler-gamma-based constant of Eq. (24) (the paper prints -0.077215665 = 1/2 - gamma_E).
_S_CONST = -0.077215665


@njit(python=True)
def net_weight_per_length(m, g, rho, area):
    """Net weight of cable in the fluid per unit length (N/m), Eq. (13): w = m g - rho g A.

    m: kg/m, g: m/s^2, rho: kg/m^3, area: m^2."""
    return m * g - rho * g * area


@njit
def cd_paper(re_n):
    """Normal drag coefficient of a circular cylinder, Eqs. (23)-(26), for Re_n > 0.

    Eq. (23)-(24) for 0 < Re_n <= 1 (Lamb's Oseen solution), Eq. (25) for 1 < Re_n < 30,
    Eq. (26) for 30 <= Re_n < 1e5; above 1e5 (not given in the paper) C_D is held at
    Eq. (26)'s value at 1e5, 1.1126 (sub-critical plateau, before the drag crisis)."""
    if re_n <= 1.0:
        s = _S_CONST + math.log(8.0 / re_n)
        return 8.0 * math.pi / (re_n * s) * (1.0 - 0.87 / (s * s))
    if re_n < 30.0:
        return 1.45 + 8.55 * re_n**-0.90
    if re_n > RE_N_MAX:
        re_n = RE_N_MAX
    return 1.1 + 4.0 / math.sqrt(re_n)


@njit
def normal_drag(vn, d, rho, mu, law, cd):
    """Normal drag per unit length (N/m, >= 0, along +n), Eq. (22) with C_D from Eqs. (23)-(26).

    vn: normal speed V_n >= 0 (m/s); d: diameter (m); rho: kg/m^3; mu: Pa s;
    law: CD_PAPER or CD_CONSTANT; cd: the constant C_D (used with CD_CONSTANT).
    For Re_n <= 1 the product C_D V_n^2 is formed analytically (f_n = 4 pi mu V_n / S ...),
    so f_n -> 0 as V_n -> 0 without 0 * inf."""
    vn = abs(vn)
    if rho == 0.0 or vn == 0.0:
        return 0.0
    if law == CD_CONSTANT:
        return cd * d * 0.5 * rho * vn * vn
    if mu == 0.0:  # inviscid limit of the paper's law: Re_n -> inf, C_D held at Re_n = 1e5
        return cd_paper(RE_N_MAX) * d * 0.5 * rho * vn * vn
    re_n = d * rho * vn / mu
    if re_n < 1.0e-250:  # f_n ~ 4 pi mu V_n / ln(8/Re_n) is below any representable force
        return 0.0
    if re_n <= 1.0:
        s = _S_CONST + math.log(8.0 / re_n)
        # (1/2) rho d V_n^2 * 8 pi/(Re_n S) (1 - 0.87/S^2) = 4 pi mu V_n / S (1 - 0.87/S^2)
        return 4.0 * math.pi * mu * vn / s * (1.0 - 0.87 / (s * s))
    return cd_paper(re_n) * d * 0.5 * rho * vn * vn


@njit
def tangential_drag(vt, vn, d, rho, mu, law, ct):
    """Tangential drag per unit length (N/m, along +tau, signed: opposes V_t), Eq. (27).

    vt: V_t = V cos(phi) (m/s, signed); vn: V_n >= 0 (m/s); d: m; rho: kg/m^3; mu: Pa s.
    CT_PAPER:     f_t = -pi mu V_t (0.55 Re_n^(1/2) + 0.084 Re_n^(2/3)), Eq. (27)
                  (zero at phi = 0, as the paper's formula is; ct unused).
    CT_DIAMETER:  f_t = -(1/2) rho d ct V_t |V_t|.
    CT_PERIMETER: f_t = -(1/2) rho pi d ct V_t |V_t|."""
    if rho == 0.0 or vt == 0.0:
        return 0.0
    if law == CT_DIAMETER:
        return -0.5 * rho * d * ct * vt * abs(vt)
    if law == CT_PERIMETER:
        return -0.5 * rho * math.pi * d * ct * vt * abs(vt)
    if mu == 0.0:
        return 0.0
    re_n = d * rho * abs(vn) / mu
    return -math.pi * mu * vt * (0.55 * math.sqrt(re_n) + 0.084 * re_n ** (2.0 / 3.0))


@njit
def side_force(vn, vt, d, rho, mu, ks, lay_sign):
    """Side force of a stranded cable per unit length (N/m, along +b), Eq. (28) (Gay):

        f_s = lay_sign * K_s cos^(1/2)(phi) sin(phi) Re^(-1/2) d (1/2) rho V^2,  Re = d rho V / mu.

    vn = V sin(phi) >= 0, vt = V cos(phi) (m/s); d: m; rho: kg/m^3; mu: Pa s; ks: K_s (-);
    lay_sign: +1, -1 (see steady.model.lay_sign) or 0 for a circular cable.
    Re^(-1/2) rho V^2 is formed as sqrt(rho mu V^3 / d), finite in vacuum.
    For cos(phi) < 0 (flow along the cable the other way) cos^(1/2) is taken as
    sign(cos) |cos|^(1/2): relabelling tau -> -tau flips b but not the lay's handedness, so the
    physical force must not change."""
    if ks == 0.0 or lay_sign == 0.0 or rho == 0.0 or mu == 0.0:
        return 0.0
    v2 = vn * vn + vt * vt
    if v2 == 0.0:
        return 0.0
    v = math.sqrt(v2)
    c = vt / v
    s = abs(vn) / v
    c_half = math.sqrt(abs(c))
    if c < 0.0:
        c_half = -c_half
    return lay_sign * ks * c_half * s * 0.5 * d * math.sqrt(rho * mu * v2 * v / d)


@njit
def sphere_cd_morrison(re):
    """Drag coefficient of a smooth sphere, Morrison (2013) correlation, 0 < Re <= 1e6.

    F. A. Morrison, "An Introduction to Fluid Mechanics", Cambridge UP, 2013, Eq. 8.83 (data
    fit through the drag crisis near Re = 2.6e5).  Above 1e6 Re is held at 1e6; Re -> 0 gives
    Stokes' 24/Re (the caller forms C_D V^2 so it stays finite)."""
    if re <= 0.0:
        return math.inf
    if re > 1.0e6:
        re = 1.0e6
    a = re / 5.0
    b = re / 2.63e5
    return (
        24.0 / re
        + 2.6 * a / (1.0 + a**1.52)
        + 0.411 * b**-7.94 / (1.0 + b**-8.0)
        + 0.25 * (re / 1.0e6) / (1.0 + re / 1.0e6)
    )


@njit
def body_drag(speed, rho, mu, law, cda, d_ref):
    """Drag force on the towed body (N, >= 0, opposing its velocity relative to the fluid).

    speed: m/s; rho: kg/m^3; mu: Pa s;
    BODY_CD_CONSTANT: D = (1/2) rho CdA V^2 with cda = C_D * reference area (m^2);
    BODY_CD_MORRISON: sphere of diameter d_ref (m), C_D(Re_B) from Morrison (2013) on the
    frontal area pi d_ref^2 / 4, Re_B = d_ref rho V / mu (the paper's C_DB A_B (1/2) rho V_0^2,
    Eq. (42))."""
    v = abs(speed)
    if rho == 0.0 or v == 0.0:
        return 0.0
    if law == BODY_CD_MORRISON and mu > 0.0:
        re = d_ref * rho * v / mu
        area = 0.25 * math.pi * d_ref * d_ref
        if re < 1.0e-3:  # Stokes: (1/2) rho A V^2 * 24/Re = 3 pi mu d V
            return 3.0 * math.pi * mu * d_ref * v
        return 0.5 * rho * area * sphere_cd_morrison(re) * v * v
    return 0.5 * rho * cda * v * v


@njit(python=True)
def quadratic_drag_coefficients(d, rho, cd, ct_law, ct):
    """The constant-coefficient laws as coefficients: (k_n, k_t) (kg/m^2) with
    f_n = k_n V_n^2 (CD_CONSTANT, Eq. 22 with a constant C_D: k_n = (1/2) rho d C_D) and
    f_t = -k_t V_t |V_t| (CT_DIAMETER: k_t = (1/2) rho d C_t; CT_PERIMETER: (1/2) rho pi d C_t).
    d: m; rho: kg/m^3.  What normal_drag and tangential_drag compute for these laws, factored
    so that a kernel specialized to them needs no Reynolds number."""
    dd = math.pi * d if ct_law == CT_PERIMETER else d
    return 0.5 * rho * d * cd, 0.5 * rho * dd * ct


@njit(inline="always")
def axial_tension(eps, ldot, ea, cl):
    """Tension-only Kelvin-Voigt law of a segment (N): EA eps + (c_int / L0) dL/dt when the
    strain eps = L / L0 - 1 > 0 and that is > 0, else 0 (slack).  ldot: dL/dt (m/s);
    ea: EA (N); cl: c_int / L0 (N s/m).  Its derivatives (where taut): dT/d eps = EA,
    dT/d(dL/dt) = c_int / L0."""
    ten = ea * eps + cl * ldot
    return ten if (eps > 0.0) & (ten > 0.0) else 0.0


@njit(inline="always")
def body_lift(speed, rho, cla):
    """Downward lift of a depressor (N): (1/2) rho C_L A V^2.  speed: m/s; cla: C_L A (m^2)."""
    return 0.5 * rho * cla * speed * speed
