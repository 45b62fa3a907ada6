"""Linear reflection model of the velocity damping zone (sph.damping_reflection)
against two independent references: energy conservation without damping (|R| = 1 at
the end wall) and the long-wave impedance step, for which continuity of p and of the
flux (dp/dx) / (beta - i omega) give R = (s - 1) / (s + 1), s = sqrt(1 + i beta / omega)."""
import math

import numpy as np
import pytest

from potential_flow.waves import airy_wavelength
from sph.damping import DampingZone
from sph.damping_reflection import damping_reflection, zone_reflection


def test_wall_without_damping_reflects_everything():
    r = damping_reflection(2.0, 1.0, 8.0, 4.0, lambda x: np.zeros_like(x), 10.0)
    assert r.coefficient == pytest.approx(1.0, abs=1e-3)
    assert 2 * math.pi / r.k == pytest.approx(airy_wavelength(1.0, 2.0), rel=2e-3)


@pytest.mark.parametrize("beta_over_omega", [0.25, 1.0])
def test_long_wave_step_matches_impedance_formula(beta_over_omega):
    T, h = 40.0, 1.0                       # kh = 0.05: long waves
    omega = 2 * math.pi / T
    L = airy_wavelength(h, T)
    start = 1.5 * L
    r = damping_reflection(T, h, start, 6 * L, lambda x: (x >= start).astype(float),
                           beta_over_omega * omega, points_per_wavelength=200, nz=11)
    s = np.sqrt(1 + 1j * beta_over_omega)
    assert r.coefficient == pytest.approx(abs((s - 1) / (s + 1)), rel=0.02)


def test_longer_zone_reflects_less_and_grid_converged():
    short = zone_reflection(DampingZone(10.0, 4.0, 10.0, "quadratic"), 2.0, 1.0)
    fine = zone_reflection(DampingZone(10.0, 4.0, 10.0, "quadratic"), 2.0, 1.0,
                           points_per_wavelength=160, nz=61)
    long = zone_reflection(DampingZone(10.0, 8.0, 10.0, "quadratic"), 2.0, 1.0)
    assert abs(short.coefficient - fine.coefficient) < 0.05 * fine.coefficient
    assert long.coefficient < 0.2 * short.coefficient


def test_zone_start_too_close_is_refused():
    with pytest.raises(ValueError, match="zone_start"):
        damping_reflection(2.0, 1.0, 1.0, 4.0, lambda x: x * 0, 10.0)
