"""Compiled relaxation-zone blends: the fast path of ``RelaxationZones.apply``.

The same blend q <- q_T + Gamma (q - q_T) as ``relaxation._blend`` and the same targets
(module ``relaxation``): in the generation zone the permanent wave of
``PermanentWaveTable`` ramped by R(t), in the absorption zone eta_T = 0 and
phi_s,T = R(t)-ramped mean flow U X + p0 - C t (or 0 without a current). One call per zone
instead of some fifteen NumPy calls: on the OceanWave3D-like flume the zones took 45 us
a blend, a tenth of the time stepping. The NumPy path in ``relaxation`` is the twin
(``tests/potential_flow/test_relaxation.py``); the table's sums round in another order than
NumPy's complex matrix product, the blends round alike.
"""
from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def relax_generation(eta, phi_s, t, r, lo, gamma, basis, e_hat, p_hat, omega_n, table_u, table_c,
                     xg, ramp_current, mean_u, mean_p0, mean_c):
    """Blend nodes lo .. lo + gamma.size - 1 toward the generation zone's target at t
    (the arguments after t and r: ``RelaxationZones.generation_args``):
    eta_T = Re sum_n basis[j, n] e_hat[n] exp(-i omega_n[n] t) and phi_T the same with p_hat
    plus table_u x - table_c t (the table's own current and Bernoulli constant); then the
    ramp R = r on the whole target (``ramp_current``) or on the wave only, about the mean
    flow mean_u x + mean_p0 - mean_c t."""
    m = e_hat.size
    ew = np.empty(m, np.complex128)
    pw = np.empty(m, np.complex128)
    for n in range(m):
        ph = np.exp(-1j * omega_n[n] * t)
        ew[n] = e_hat[n] * ph
        pw[n] = p_hat[n] * ph
    for j in range(gamma.size):
        se = 0.0
        sp = 0.0
        for n in range(m):
            b = basis[j, n]
            se += b.real * ew[n].real - b.imag * ew[n].imag
            sp += b.real * pw[n].real - b.imag * pw[n].imag
        et = se
        pt = sp + table_u * xg[j] - table_c * t
        if ramp_current:
            et = r * et
            pt = r * pt
        else:
            mean = mean_u * xg[j] + mean_p0 - mean_c * t
            et = r * et
            pt = mean + r * (pt - mean)
        g = gamma[j]
        i = lo + j
        eta[i] = (eta[i] - et) * g + et
        phi_s[i] = (phi_s[i] - pt) * g + pt


@njit(cache=True)
def relax_absorption(eta, phi_s, t, r, lo, gamma, absorb_phi, with_current, xa, ramp_current,
                     mean_u, mean_p0, mean_c):
    """Blend nodes lo .. lo + gamma.size - 1 (the arguments after t and r:
    ``RelaxationZones.absorption_args``) toward eta_T = 0 and (``absorb_phi``)
    phi_T = mean_u X + mean_p0 - mean_c t at the return-current coordinate X = xa (ramped
    by r with ``ramp_current``), or phi_T = 0 without a current."""
    for j in range(gamma.size):
        g = gamma[j]
        i = lo + j
        eta[i] = eta[i] * g
        if absorb_phi:
            if with_current:
                pt = mean_u * xa[j] + mean_p0 - mean_c * t
                if ramp_current:
                    pt = r * pt
                phi_s[i] = (phi_s[i] - pt) * g + pt
            else:
                phi_s[i] = phi_s[i] * g
