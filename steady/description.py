"""The physical description, packed once for both models' compiled code (SI floats).

steady/model.py describes a tow with checked dataclasses (Fluid, Cable, Body); the compiled
models read it as numbers.  This module is the one place that turns the dataclasses into those
numbers: one record per cable section and one per point body.  The steady solver puts a
section's record at the head of its parameter vector (steady/equations.py: p[0:N_S] is the
record, the motion follows) and a body's record in its body vector; the lumped model's packing
takes the same records, one per segment and one per point body, and builds its per-segment and
per-node fields from them (lumped/packing.py pack, called by lumped/model.py discretize).  The fluid enters both as (density, viscosity) beside them.

Section record ``sec[f]`` (float64, per unstretched length where it says so):

=========  =======  ================================================================
field      unit     meaning
=========  =======  ================================================================
S_M        kg/m     mass per unstretched length m (Cable.mass)
S_W        N/m      net weight in the fluid per unstretched length w, Eq. (13), or the
                    given wet weight (Cable.wet_weight)
S_MA       kg/m     normal added mass per unstretched length m_a = C_a rho A, or given
                    (Cable.added_mass)
S_D        m        diameter d
S_CDLAW    -        normal drag law code (steady/forces.py CD_*)
S_CD       -        constant normal drag coefficient C_D (for CD_CONSTANT)
S_CTLAW    -        tangential drag law code (CT_*)
S_CT       -        tangential coefficient C_t (for CT_DIAMETER, CT_PERIMETER)
S_KS       -        side-force coefficient K_s, Eq. (28)
S_LAY      -        side-force sign along b (+-1 for a lay, 0 for a circular cable or
                    K_s = 0; Cable.lay_sign)
=========  =======  ================================================================

The axial stiffness is not in the record: each model chooses it (the steady solver's elastic
option, 1/EA in its vector; the lumped model's EA default and override, lumped/model.py ea_of).

Point-body record ``bod[f]`` (the end body and in-line bodies alike):

=========  =======  ================================================================
B_W        N        net weight in the fluid w_B = m_B g - buoyancy, Eq. (44)
B_M        kg       virtual mass M_B = mass + added mass, Eq. (43)
B_LAW      -        drag law code (steady/forces.py BODY_CD_*)
B_CDA      m^2      drag coefficient times reference area (constant law)
B_DREF     m        reference diameter (sphere law, Reynolds number)
B_CLA      m^2      downward lift coefficient times area (a depressor's)
=========  =======  ================================================================
"""

from __future__ import annotations

import numpy as np

(S_M, S_W, S_MA, S_D, S_CDLAW, S_CD, S_CTLAW, S_CT, S_KS, S_LAY) = range(10)
N_S = 10
(B_W, B_M, B_LAW, B_CDA, B_DREF, B_CLA) = range(6)
N_B = 6


def section_record(*, m, w, ma, d, cd_law, cd, ct_law, ct, ks, lay) -> np.ndarray:
    """A section record (layout above) from its numbers (SI)."""
    sec = np.zeros(N_S)
    sec[S_M], sec[S_W], sec[S_MA], sec[S_D] = m, w, ma, d
    sec[S_CDLAW], sec[S_CD], sec[S_CTLAW], sec[S_CT] = cd_law, cd, ct_law, ct
    sec[S_KS], sec[S_LAY] = ks, lay
    return sec


def section(cable, fluid) -> np.ndarray:
    """The record of a steady.model.Cable in a steady.model.Fluid."""
    return section_record(m=cable.mass(fluid), w=cable.wet_weight(fluid),
                          ma=cable.added_mass(fluid), d=cable.diameter,
                          cd_law=float(cable.cd_law), cd=cable.cd_normal,
                          ct_law=float(cable.ct_law), ct=cable.ct, ks=cable.ks,
                          lay=cable.lay_sign)


def sections(system) -> np.ndarray:
    """(k, N_S): the records of the system's sections from the body up (one for a uniform
    cable)."""
    return np.array([section(c, system.fluid) for c in system.line_sections()])


def body(b, fluid) -> np.ndarray:
    """The record of a steady.model.Body in a steady.model.Fluid."""
    bod = np.zeros(N_B)
    bod[B_W] = b.wet_weight(fluid)
    bod[B_M] = b.virtual_mass(fluid)
    bod[B_LAW] = float(b.drag_law_code)
    bod[B_CDA] = b.cda
    bod[B_DREF] = float(b.reference_diameter or 0.0)
    bod[B_CLA] = b.cla
    return bod


__all__ = ["S_M", "S_W", "S_MA", "S_D", "S_CDLAW", "S_CD", "S_CTLAW", "S_CT", "S_KS", "S_LAY",
           "N_S", "B_W", "B_M", "B_LAW", "B_CDA", "B_DREF", "B_CLA", "N_B", "section_record",
           "section", "sections", "body"]
