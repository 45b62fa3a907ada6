"""Physics terms of the WCSPH equations, one concept per module (pure NumPy, pairwise).

Each function takes pair arrays (one row per interacting pair a-b, with r_ab = r_a - r_b,
grad W = F(r) r_ab the gradient of W_ab with respect to r_a) and returns the pair
contribution to particle a. :mod:`sph.interaction` sums them (reference twin) and
fuses them into one numba gather loop.
"""
from sph.physics.continuity import continuity_pairs
from sph.physics.diffusion import diffusion_pairs, hydrostatic_density_difference
from sph.physics.gravity import add_gravity
from sph.physics.momentum import pressure_pairs
from sph.physics.viscosity import (artificial_viscosity_pairs, equivalent_viscosity, laminar_viscosity_pairs,
                                   visc_dt_pairs)

__all__ = ["continuity_pairs", "diffusion_pairs", "hydrostatic_density_difference", "add_gravity",
           "pressure_pairs", "artificial_viscosity_pairs", "equivalent_viscosity", "laminar_viscosity_pairs",
           "visc_dt_pairs"]
