"""Closed-form and semi-analytic references (SI): the whirling chain (Kolodner 1955), its
linear response with an end mass (Bessel functions), and the critical angle of a towed cable.

Whirling chain, linearized (small radius R(s), s from the body, vacuum, tension T = m g (s + a),
a = M / m the end mass as a length of chain):  d/ds(T dR/ds) + m Omega^2 R = 0.  With
xi = s + a and z = 2 Omega sqrt(xi / g) the solutions are J0(z), Y0(z).  The body's radial
balance T(0) R'(0) = -M Omega^2 R(0) gives R'(0) = -(Omega^2/g) R(0), i.e.
    A (J1(z_a) - z_a/2 J0(z_a)) + B (Y1(z_a) - z_a/2 Y0(z_a)) = 0,    z_a = 2 Omega sqrt(a/g),
and the critical speeds (R(l) = 0 with R != 0) are the zeros in Omega of
    D(Omega) = (J1(z_a) - z_a/2 J0(z_a)) Y0(z_l) - (Y1(z_a) - z_a/2 Y0(z_a)) J0(z_l),
    z_l = 2 Omega sqrt((l + a)/g).
For a -> 0 (free end) only J0 is regular and R(l) = 0 gives Kolodner's
Omega_n = (j_0n / 2) sqrt(g / l).
"""

from __future__ import annotations

import math

import numpy as np
from scipy import linalg as sl
from scipy import optimize as so
from scipy import special as sp


def kolodner(n: int, length: float, g: float) -> float:
    """Omega_n = (j_0n / 2) sqrt(g / l) (rad/s): free-end whirling chain (Kolodner 1955)."""
    return float(sp.jn_zeros(0, n)[-1] / 2.0 * math.sqrt(g / length))


def _ab(a: float, omega: float, g: float) -> tuple[float, float]:
    za = 2.0 * omega * math.sqrt(a / g)
    A = -(sp.y1(za) - 0.5 * za * sp.y0(za))
    B = sp.j1(za) - 0.5 * za * sp.j0(za)
    return A, B


def bessel_shape(s, length: float, a: float, omega: float, g: float) -> np.ndarray:
    """Linear whirl shape R(s) / R(l) for an end mass a = M/m (m of chain), at Omega (rad/s)."""
    s = np.asarray(s, float)
    if a == 0.0:
        f = sp.j0(2.0 * omega * np.sqrt(s / g))
        return f / sp.j0(2.0 * omega * math.sqrt(length / g))
    A, B = _ab(a, omega, g)
    z = 2.0 * omega * np.sqrt((s + a) / g)
    zl = 2.0 * omega * math.sqrt((length + a) / g)
    return (A * sp.j0(z) + B * sp.y0(z)) / (A * sp.j0(zl) + B * sp.y0(zl))


def bessel_gain(length: float, a: float, omega: float, g: float) -> float:
    """R(0) / R(l) of the linear whirl (the body's radius per unit vehicle radius)."""
    return float(bessel_shape(np.array([0.0]), length, a, omega, g)[0])


def critical_speeds_determinant(length: float, a: float, g: float, n: int) -> list[float]:
    """The first n zeros of D(Omega) (rad/s), bracketed on a fine grid then Brent-polished."""
    def det(om):
        if a == 0.0:
            return sp.j0(2.0 * om * math.sqrt(length / g))
        A, B = _ab(a, om, g)
        zl = 2.0 * om * math.sqrt((length + a) / g)
        return -(A * sp.j0(zl) + B * sp.y0(zl))

    hi = kolodner(n + 1, length, g) * 1.5
    xs = np.linspace(1e-6, hi, 4000)
    ds = np.array([det(x) for x in xs])
    roots = [so.brentq(det, xs[i], xs[i + 1], xtol=1e-15, rtol=1e-14)
             for i in range(len(xs) - 1) if ds[i] * ds[i + 1] < 0]
    return roots[:n]


def critical_speeds_fe(length: float, a: float, g: float, n: int, elements: int = 400
                       ) -> list[float]:
    """The first n critical speeds (rad/s) from the linearized equation's generalized
    eigenproblem, computed independently of the Bessel solution: linear finite elements for
    int T R' v' ds = Omega^2 (int m R v ds + M R(0) v(0)), R(l) = 0 (per unit m), on `elements`
    and 2x `elements`, Richardson-extrapolated (the P1 eigenvalue error is O(h^2))."""
    def fe(ne):
        h = length / ne
        smid = (np.arange(ne) + 0.5) * h
        T = g * (smid + a)  # per unit m; T linear, so the midpoint is the element mean
        K = np.zeros((ne + 1, ne + 1))
        Mm = np.zeros((ne + 1, ne + 1))
        for e in range(ne):
            K[e:e + 2, e:e + 2] += T[e] / h * np.array([[1.0, -1.0], [-1.0, 1.0]])
            Mm[e:e + 2, e:e + 2] += h / 6.0 * np.array([[2.0, 1.0], [1.0, 2.0]])
        Mm[0, 0] += a
        lam = sl.eigh(K[:-1, :-1], Mm[:-1, :-1], eigvals_only=True, subset_by_index=[0, n - 1])
        return np.sqrt(lam)

    c, f = fe(elements), fe(2 * elements)
    return list((4.0 * f - c) / 3.0)


def critical_angle_constant(w: float, rho: float, d: float, cd: float, U: float) -> float:
    """Critical angle phi_c (rad) of a long inextensible cable in straight tow with a constant
    normal drag coefficient: w cos(phi) = (1/2) rho d C_D U^2 sin^2(phi), i.e. with
    c = rho d C_D U^2 / (2 w): cos(phi_c) = (sqrt(1 + 4 c^2) - 1) / (2 c)."""
    c = 0.5 * rho * d * cd * U * U / w
    return math.acos((math.sqrt(1.0 + 4.0 * c * c) - 1.0) / (2.0 * c))


def critical_angle(w: float, fn, U: float) -> float:
    """Critical angle (rad) for any normal-drag law fn(V_n) (N/m): root of
    w cos(phi) - fn(U sin phi) on (0, pi/2)."""
    return so.brentq(lambda p: w * math.cos(p) - fn(U * math.sin(p)), 1e-9, 0.5 * math.pi,
                     xtol=1e-15, rtol=1e-14)
