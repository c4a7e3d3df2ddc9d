"""Shared helpers of the steady tests: an independent check of the vector equation (14).

The check works in Cartesian coordinates of the rotating frame (I, J, K; J up) on a shape given
only as positions P(s) and tensions T(s) on a fine grid of unstretched s.  It differentiates
them with 4th-order central differences (an independent route from the integrator), builds
tau = P'/|P'|, the relative velocity V = Omega J x P (or U forward in straight tow, less the
[current] at the point's depth if the system has one), the
acceleration a = Omega J x V, the frame b = V x tau/|V x tau|, n = b x tau, evaluates the force
laws of steady.forces on V_n = |V x tau|, V_t = V.tau, and returns the residual of

    m a = d(T tau)/ds - w J + (1+e) (n f_n + tau f_t + b f_s) + f_a            (14)

(per unit unstretched length; e = T/EA) with f_a either the paper's b-part of
-m_a dV_perp/dt (Eq. 29) or Morison's -m_a a_perp.  Nothing here uses the angles phi, psi of
the working equations, so it checks their derivation, the mirror convention and the lay sign
law in the actual (not mirrored) frame.
"""

from __future__ import annotations


import numpy as np

from towline.steady import forces as F


def d1(f: np.ndarray, h: float) -> np.ndarray:
    """4th-order central first derivative along axis 0 (end 2 points: nan)."""
    out = np.full_like(f, np.nan, dtype=float)
    out[2:-2] = (f[:-4] - 8 * f[1:-3] + 8 * f[3:-1] - f[4:]) / (12 * h)
    return out


def cartesian(prof, straight: bool) -> np.ndarray:
    """Positions (n, 3) in the rotating frame (I, J, K) from a Profile (actual turn sign);
    straight tow: (forward, up, starboard) from the vehicle frame."""
    if straight:
        return np.column_stack([prof.x, prof.y, prof.z])
    # e_R(theta) = cos(theta) I - sin(theta) K  (docs/DERIVATION.md, section 1)
    return np.column_stack([prof.R * np.cos(prof.theta), prof.Y, -prof.R * np.sin(prof.theta)])


def eq14_residual(system, sol, n: int = 4001, added_mass: str = "paper", elastic: bool = False):
    """(relative residual array over interior points, stretch error array) for a solution."""
    fl, cb, tw = system.fluid, system.cable, system.tow
    l_ = cb.length
    s = np.linspace(0.0, l_, n)
    h = s[1] - s[0]
    pr = sol.profile(s)
    straight = tw.straight
    P = cartesian(pr, straight)
    T = pr.T
    dP = d1(P, h)
    stretch = np.linalg.norm(dP, axis=1)
    tau = dP / stretch[:, None]
    eps = T / cb.EA if elastic else np.zeros_like(T)
    stretch_err = stretch - (1 + eps)
    J = np.array([0.0, 1.0, 0.0])
    om = tw.omega
    if straight and system.current is not None:  # V = U e_x - c(depth), depth = -y
        along, across = system.current.at(-P[:, 1])
        V = np.column_stack([tw.speed - along, np.zeros(n), -across])
        a = np.zeros_like(V)
    elif straight:
        V = np.tile([tw.relative_speed, 0.0, 0.0], (n, 1))
        a = np.zeros_like(V)
    else:
        V = om * np.cross(J, P)
        a = om * np.cross(J, V)
    m, w, ma = cb.mass(fl), cb.wet_weight(fl), cb.added_mass(fl)
    lay = cb.lay_sign
    dTt = d1(T[:, None] * tau, h)
    res = np.full(n, np.nan)
    scale = np.full(n, np.nan)
    for i in range(2, n - 2):
        t = tau[i]
        vxt = np.cross(V[i], t)
        vn = np.linalg.norm(vxt)
        vt = float(V[i] @ t)
        b = vxt / vn if vn > 0 else np.zeros(3)
        nn = np.cross(b, t)
        fn = F.normal_drag(vn, cb.diameter, fl.density, fl.viscosity, cb.cd_law, cb.cd_normal)
        ft = F.tangential_drag(vt, vn, cb.diameter, fl.density, fl.viscosity, cb.ct_law, cb.ct)
        fs = F.side_force(vn, vt, cb.diameter, fl.density, fl.viscosity, cb.ks, lay)
        if added_mass == "morison":
            fa = -ma * (a[i] - (a[i] @ t) * t)
        else:  # the b-part of -m_a d(V_perp)/dt, V_perp rotating with Omega J
            vperp = V[i] - vt * t
            fa = -ma * b * float(b @ (om * np.cross(J, vperp)))
        hyd = (1 + eps[i]) * (nn * fn + t * ft + b * fs)
        r = m * a[i] - (dTt[i] - w * J + hyd + fa)
        res[i] = np.linalg.norm(r)
        scale[i] = (np.linalg.norm(dTt[i]) + abs(w) + np.linalg.norm(hyd) + np.linalg.norm(fa)
                    + m * np.linalg.norm(a[i]))
    return res[2:-2] / scale[2:-2], stretch_err[2:-2]


