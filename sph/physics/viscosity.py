"""Viscosity terms of the momentum equation.

Artificial viscosity (Monaghan 1992, as DualSPHysics applies it with the reference
sound speed c0):
    dv_a/dt += - sum_b m_b Pi_ab grad_a W_ab,
    Pi_ab = - alpha c0 mu_ab / rho_bar_ab  if v_ab . r_ab < 0 else 0,
    mu_ab = h v_ab . r_ab / (r_ab^2 + eta^2),   rho_bar = (rho_a + rho_b) / 2.

Laminar viscosity (Lo & Shao 2002):
    dv_a/dt += sum_b m_b 4 nu (r_ab . grad_a W_ab) / ((rho_a + rho_b)(r_ab^2 + eta^2)) v_ab

Viscous time-step term (DualSPHysics ViscDtMax): max_b v_ab . r_ab / (r_ab^2 + eta^2).

Equivalent kinematic viscosity of the artificial term in 2D: nu = alpha h c0 / 8
(Monaghan 2005, Rep. Prog. Phys. 68, 1703, sec. 4).
"""
import numpy as np


def _dot(a, b):
    return np.einsum("ij,ij->i", a, b)


def artificial_viscosity_pairs(m_b, rho_a, rho_b, r_ab, v_ab, gradw, h, c0, alpha, eta2):
    vr = _dot(v_ab, r_ab)
    mu = h * vr / (_dot(r_ab, r_ab) + eta2)
    pi = np.where(vr < 0.0, -alpha * c0 * mu / (0.5 * (rho_a + rho_b)), 0.0)
    return -(m_b * pi)[:, None] * gradw


def laminar_viscosity_pairs(m_b, rho_a, rho_b, r_ab, v_ab, gradw, nu, eta2):
    c = m_b * 4.0 * nu * _dot(r_ab, gradw) / ((rho_a + rho_b) * (_dot(r_ab, r_ab) + eta2))
    return c[:, None] * v_ab


def equivalent_viscosity(alpha, h, c0):
    """Kinematic viscosity [m2/s] that artificial viscosity alpha acts as in 2D."""
    return alpha * h * c0 / 8.0


def visc_dt_pairs(r_ab, v_ab, eta2):
    return _dot(v_ab, r_ab) / (_dot(r_ab, r_ab) + eta2)
