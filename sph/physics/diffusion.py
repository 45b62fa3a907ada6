"""Density diffusion (delta-SPH) added to the continuity equation.

    D_a = - 2 delta h c0 sum_b psi_ab (r_ab . grad_a W_ab) / (|r_ab|^2 + eta^2) m_b / rho_b,
    eta^2 = 0.01 h^2,

* Molteni & Colagrossi (2009):    psi_ab = rho_b - rho_a
* Fourtakas et al. (2019):        psi_ab = (rho_b - rho_a) - rho_ba^H, the hydrostatic part
      rho_ba^H = rho0 [ (1 + rho0 g (z_a - z_b) / B)^(1/gamma) - 1 ]
  removed, so that a hydrostatic column is left untouched.

(r_ab . grad W < 0, so a denser neighbour raises rho_a.) With DBC, as DualSPHysics
does (JSphCpu InteractionForcesFluid, DDT / DDT2), a particle with any boundary
neighbour gets no diffusion at all; with mDBC boundary neighbours are left out of
the sum (DualSPHysics DDT2Full). That holds for both forms here: for Molteni-Colagrossi
with mDBC DualSPHysics instead keeps the boundary neighbours in the sum (it cancels the
term only with DBC), a departure the session-31 review found; the shipped scenes use
Fourtakas.
"""
import numpy as np


def hydrostatic_density_difference(dz_ab, rho0, g, B, gamma):
    """rho_ba^H = rho0 [(1 + rho0 g z_ab / B)^(1/gamma) - 1] (Fourtakas et al. 2019, eq. 13)."""
    return rho0 * ((1.0 + rho0 * g * dz_ab / B) ** (1.0 / gamma) - 1.0)


def diffusion_pairs(psi_ab, r_ab, gradw, m_b, rho_b, h, c0, delta, eta2):
    dot3 = np.einsum("ij,ij->i", r_ab, gradw)
    r2 = np.einsum("ij,ij->i", r_ab, r_ab)
    return -2.0 * delta * h * c0 * psi_ab * dot3 / (r2 + eta2) * m_b / rho_b
