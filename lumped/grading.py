"""Graded segmentation: where the lumped line's nodes go (lumped/model.py layout).

A lumped segment represents its stretch of cable by a chord and its loads by a midpoint rule,
so its error grows with how sharply the line bends within it (the shape's curvature kappa, and
with it the normal drag's change along the line: near a heavy body, where the tangent turns
from the body's angle to the critical angle, and at section joints and point bodies).  The
grading equidistributes the node density

    rho(s) = (1 - a) / l + a sqrt(kappa(s)) / int_0^l sqrt(kappa) ds      (1/m)

(a share a of the nodes follow the bend, the rest are spread evenly: a = 0.5 for
lumped.grading = 'bend', 0.1 for 'mild'; SHARES), with kappa (1/m) the curvature of the
steady STRAIGHT tow at the scenario's speed (steady/solver.py: elastic, the lumped model's EA,
Morison added mass): the sharpest bend a tow has, within tens of metres of a heavy body.
h ~ kappa^-1/2 equalizes a second-order rule's local error h^2 kappa; the density is a fixed
smooth function of s, so refining N keeps the error O(N^-2).

Measured on the paper's Fig. 5 case at N = 40 (validation cases grading-straight-tow and
grading-turn, ``towline validate --case grading-straight-tow --case grading-turn``;
docs/sections.md), errors against the continuum, like with like; lumped.drag_point 'chord'
(the default: a segment's drag at the mean of its nodes' velocities) and 'arc' (at its arc
midpoint, lumped/packing.py drag_stencil):

    grading  drag point  straight depth  straight body-end T / T(l)  turn body radius
    uniform  chord       1.113 %         4.573 %                     0.388 %
    uniform  arc         1.113 %         4.573 %                     0.066 %
    bend     chord       0.0037 %        0.056 %                     1.050 %
    bend     arc         0.0037 %        0.056 %                     0.182 %
    mild     chord       0.063 %         0.775 %                     0.396 %
    mild     arc         0.063 %         0.775 %                     0.080 %

'mild' with drag_point = 'arc' meets all three of issue 15's targets (0.2 %, 1 %, 0.2 %)
at N = 40 (observed order of its turn radius error 1.99 over N = 40..160); 'bend' with it
just does (0.182 %, order 1.81 over N = 20..80).  A straight tow moves every node at one
velocity, so the drag point changes nothing there.  With the chord's drag the turn's 0.2 %
is out of reach of any grading at N = 40: its error is made along the whole line, with the
same sign everywhere (grading-turn's budget: 0.11 % in the lowest eighth, about 0.04 % in
each of the others; the body-end segment 0.03 %, the top one 0.004 %; a cable without
inertia has the same error, so it is not the lumping of mass, added mass or centripetal
load): the best grading for it (n ~ c^1/3 per region) gives 0.368 %.  Its cause is the
chord midpoint: inside a turn its velocity, the mean of the two nodes', is off the arc
midpoint's by L0^2 v'' / 8, towards the turn's centre, so every segment's drag is evaluated
too slow; the arc stencil's own error is O(L0^4).  'bend' moves half the nodes into the
bend and doubles the other segments, so the turn's error there grows ~4x.  'mild' with the
chord meets all three at N = 60 (turn 0.175 %).  No grading implies drag_point = 'arc': the
two are independent (the arc drag point helps every curved line, uniform too), and each
option's results stay what they were.
"""

from __future__ import annotations


import numpy as np

#: a, the share of the nodes that follow the straight tow's bend, per lumped.grading
SHARES = {"bend": 0.5, "mild": 0.1}
#: lumped.drag_point: where a segment's drag is evaluated, its chord midpoint (the default)
#: or its arc midpoint (lumped/packing.py drag_stencil)
DRAG_POINTS = ("chord", "arc")
BEND_SHARE = SHARES["bend"]
N_GRID = 4001


def density(solution, length: float, share: float = BEND_SHARE) -> tuple[np.ndarray, np.ndarray]:
    """(s_grid (m), rho (1/m)) from a steady Solution's shape on a fine grid of unstretched
    arc length s from 0 (body) to length (m)."""
    s = np.linspace(0.0, length, N_GRID)
    xyz = solution.shape_in_vehicle_frame(s)
    d = np.gradient(xyz, s, axis=0)
    tau = d / np.linalg.norm(d, axis=1)[:, None]
    kappa = np.linalg.norm(np.gradient(tau, s, axis=0), axis=1)
    root = np.sqrt(kappa)
    total = float(np.sum(0.5 * (root[1:] + root[:-1]) * np.diff(s)))
    rho = np.full_like(s, (1.0 - share) / length)
    if total > 0.0:
        rho += share * root / total
    return s, rho


def straight_tow_density(system, section_EA, grading: str = "bend") -> tuple[np.ndarray,
                                                                           np.ndarray]:
    """density() with the share SHARES[grading] from the steady straight tow of system at its
    tow speed and current, with the lumped model's EA per section (N).  Raises InputError if
    there is none."""
    from towline.errors import InputError

    from .steady_link import steady_solution

    tow = system.tow
    sol, res = steady_solution(system, section_EA, speed=tow.speed, curvature=0.0,
                               current=tow.current)
    if sol is None:
        raise InputError("lumped.grading", grading, "'uniform' here: the graded segmentation "
                         "needs a steady straight tow of this line (" + res.message + ")")
    return density(sol, system.cable.length, SHARES[grading])

