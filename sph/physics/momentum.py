"""Pressure gradient of the momentum equation (Monaghan 1992; DualSPHysics):

    dv_a/dt = - sum_b m_b (p_a + p_b) / (rho_a rho_b) grad_a W_ab
"""


def pressure_pairs(m_b, p_a, p_b, rho_a, rho_b, gradw):
    return -(m_b * (p_a + p_b) / (rho_a * rho_b))[:, None] * gradw
