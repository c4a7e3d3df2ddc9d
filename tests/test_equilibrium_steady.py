"""The lumped model's discrete steady state (lumped/equilibrium.py): Newton converges, its
residual is the rhs's own, it approaches the continuum solver as 1/N^2, and the
turning-frame linearization matches a dense difference of the rhs."""


import numpy as np
import pytest

from towline.steady.cases import preset
from towline.steady.model import Tow
from dataclasses import replace
from towline.scenario import build_system

from towline.lumped import equilibrium as E
from towline.lumped import kernel as K
from towline.lumped.steady_link import steady_solution


@pytest.fixture(scope="module")
def fig5():
    return build_system(preset("fig5")).system


def _residual(eq):
    r = eq.r.copy()
    v = np.zeros_like(r)
    n = eq.n_segments
    acc = np.empty_like(r)
    ten = np.empty(n)
    g = np.empty((n, 3))
    cz = eq.cz if eq.omega != 0 else 0.0
    E.eq_residual(r, v, eq.disc.prm, eq.omega, cz, eq.speed, acc, ten, g)
    return g


@pytest.mark.parametrize("straight", [False, True])
def test_newton_converges_and_is_an_equilibrium(fig5, straight):
    sysx = replace(fig5, tow=Tow(speed=fig5.tow.speed)) if straight else fig5
    eq = E.equilibrium(sysx, 40)
    assert eq.iterations <= 8
    # residual force per node against the node weight scale: an equilibrium to round-off
    g = _residual(eq)
    w_node = eq.disc.w * eq.disc.L0
    m_node = eq.disc.m * eq.disc.L0
    assert np.abs(g).max() * m_node < 1e-7 * w_node
    assert np.all(eq.tension > 0)


def test_approaches_continuum_as_n_grows(fig5):
    eq0 = E.equilibrium(fig5, 25)
    sol, _ = steady_solution(fig5, eq0.disc.EA, speed=fig5.tow.speed,
                             curvature=1 / fig5.tow.turn_radius)
    errs = []
    for n in (25, 50, 100):
        eq = E.equilibrium(fig5, n, solution=sol)
        errs.append(abs(eq.body_radius - sol.R0) + abs(eq.depth - sol.depth))
    # second-order lumping error: each doubling of N cuts it by ~4 (allow 3.5..4.5)
    for a, b in zip(errs, errs[1:]):
        assert 3.5 < a / b < 4.5
    assert errs[-1] < 1e-5 * fig5.cable.length


@pytest.mark.parametrize("drag_point", ["chord", "arc"])
def test_linearization_matches_dense_differences(fig5, drag_point):
    """Also with lumped.drag_point = 'arc': then the couplings of node i to i +- 2 (the
    stencil's, outside the block-tridiagonal Jacobians: equilibrium.arc_couplings) are
    checked on their own scale too."""
    from towline.lumped.model import LumpedOptions

    eq = E.equilibrium(fig5, options=LumpedOptions(n_segments=8, drag_point=drag_point))
    a = E.linearization(eq)
    n = eq.n_segments
    om, cz = eq.omega, eq.cz

    def f(x):
        q = eq.r.copy()
        q[:n] = x[:3 * n].reshape(n, 3)
        u = x[3 * n:].reshape(n, 3)
        v = np.zeros_like(q)
        E.set_rigid(q, v, om, cz, eq.speed)
        v[:n] += u
        acc = np.empty_like(q)
        K.rhs(q, v, eq.disc.prm, acc, np.empty(n))
        out = acc[:n].copy()
        out[:, 0] += om * om * q[:n, 0] - 2 * om * u[:, 2]  # centrifugal, Coriolis
        out[:, 2] += om * om * (q[:n, 2] - cz) + 2 * om * u[:, 0]
        return np.concatenate([u.ravel(), out.ravel()])

    x0 = np.concatenate([eq.r[:n].ravel(), np.zeros(3 * n)])
    d = np.zeros_like(a)
    for j in range(6 * n):
        h = 1e-5 if j < 3 * n else 1e-6
        xp = x0.copy(); xp[j] += h
        xm = x0.copy(); xm[j] -= h
        d[:, j] = (f(xp) - f(xm)) / (2 * h)
    # central differences are exact to ~h^2 curvature terms; the stiff axial entries
    # (EA / (m L0^2) ~ 1e3) dominate the scale
    assert np.abs(a - d).max() < 1e-5 * np.abs(d).max()
    far = np.zeros_like(a, dtype=bool)  # rows of node j, columns of node i = j -+ 2
    for i in range(n):
        for j in (i - 2, i + 2):
            if 0 <= j < n:
                for off in (0, 3 * n):
                    far[3 * n + 3 * j:3 * n + 3 * j + 3, off + 3 * i:off + 3 * i + 3] = True
    scale = np.abs(d[far]).max()
    if drag_point == "chord":
        assert scale == 0.0 and np.all(a[far] == 0.0)
    else:
        assert scale > 0.0 and np.abs(a[far] - d[far]).max() < 1e-3 * scale


def test_fig5_turn_is_stable(fig5):
    st = E.stability(fig5, n_segments=20)
    assert st.verdict == "stable"
    assert st.max_real < 0
