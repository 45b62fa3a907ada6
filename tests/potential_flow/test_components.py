"""Component checks against independent references: RK4 order, Fourier derivatives,
Savitzky-Golay smoothing, the zero-mass-flux frame, the Zakharov right-hand side."""
import math

import numpy as np
import pytest

from potential_flow.filters import smooth
from potential_flow.spectral import FourierDerivative
from potential_flow.timestepping import RK4, rk_step
from potential_flow.waves import make_wave

from .conftest import periodic_stream_model


def test_rk4_fourth_order_on_oscillator():
    """y' = i y (as a real 2-vector): error at t = 1 against exp(i t) falls as dt^4."""
    rhs = lambda t, y: (-y[1], y[0])  # noqa: E731
    errs = []
    for n in (20, 40):
        y = (np.array([1.0]), np.array([0.0]))
        for k in range(n):
            y = rk_step(rhs, k / n, y, 1.0 / n, RK4)
        errs.append(math.hypot(y[0][0] - math.cos(1.0), y[1][0] - math.sin(1.0)))
    assert abs(math.log2(errs[0] / errs[1]) - 4.0) < 0.2
    assert sum(RK4.b) == pytest.approx(1.0)


def test_fourier_derivative_exact_for_trig_polynomials():
    L, n = 2.5, 32
    x = np.arange(n) * L / n
    F = FourierDerivative(n, L, nz=3)
    k = 2 * np.pi / L
    f = np.sin(3 * k * x) + 0.5 * np.cos(7 * k * x)
    np.testing.assert_allclose(F.diff(f, 1), 3 * k * np.cos(3 * k * x) - 3.5 * k * np.sin(7 * k * x),
                               atol=1e-11)
    f2 = np.outer(f, [1.0, 2.0, 3.0])
    np.testing.assert_allclose(F.diff(f2, 2)[:, 2], 3 * (-(3 * k) ** 2 * np.sin(3 * k * x)
                                                        - 0.5 * (7 * k) ** 2 * np.cos(7 * k * x)),
                               atol=1e-9)


def test_savgol_keeps_polynomials_and_damps_sawtooth():
    x = np.linspace(0, 1, 41)
    p = 1 + 2 * x - 3 * x ** 2 + x ** 4
    np.testing.assert_allclose(smooth(p, 9, 4, periodic=False), p, atol=1e-12)
    saw = (-1.0) ** np.arange(40)
    # Nyquist response of the 7-point quartic SG filter [5,-30,75,131,75,-30,5]/231:
    # |131 - 2*75 - 2*30 - 2*5| / 231 = 89/231
    np.testing.assert_allclose(np.abs(smooth(saw, 7, 4, periodic=True)), 89 / 231, atol=1e-12)


def test_zero_mass_flux_frame_of_fenton_wave():
    """OceanWave3D's stream-function test: L = 1 m, h = 1 m, H/L = 0.08, g = 9.82:
    c = Q/h = 1.2842 m/s in the frame of zero mass flux (Rienecker & Fenton 1981)."""
    w = make_wave("fenton", 0.08, 1.0, length=1.0, g=9.82)
    z = w.zero_mass_flux()
    assert z.c == pytest.approx(w._model.Q / 1.0, rel=1e-8)
    assert z.c == pytest.approx(1.2842, abs=1e-4)
    assert abs(z.mean_mass_flux()) < 1e-10
    x = np.linspace(0, 1, 7)
    # same wave, moved by the current: eta_zmf(x, t) = eta(x - U t, t)
    np.testing.assert_allclose(z.eta(x, 0.4), w.eta(x - z.current * 0.4, 0.4), atol=1e-12)


@pytest.mark.parametrize("theory", ["stokes2", "fenton"])
def test_zero_mass_flux_wave_keeps_a_wavemakers_period(theory):
    """A flume driven at period T carries the zero-mass-flux wave of that period (its
    wavelength adjusts); keeping the length instead changes T by U / c."""
    w = make_wave(theory, 0.08, 1.0, period=2.0)
    z = w.zero_mass_flux(keep="period")
    assert z.period == pytest.approx(2.0, rel=1e-11)
    assert abs(z.mean_mass_flux()) < 1e-10
    assert z.current < 0 and z.current == pytest.approx(-w.mean_mass_flux() / 1.0, rel=0.02)
    # Doppler: c' = L' / T = c_E(L') + U, and L' < L by about U / c (dispersion shifts it a little)
    assert z.length / w.length - 1 == pytest.approx(z.current / w.c, rel=0.5)
    x = np.linspace(0.0, z.length, 9)
    np.testing.assert_allclose(z.eta(x, 0.7 + z.period), z.eta(x, 0.7), atol=1e-12)
    zl = w.zero_mass_flux(keep="length")
    assert zl.length == w.length and zl.period / 2.0 - 1 == pytest.approx(-zl.current / (w.c + zl.current), rel=1e-9)


def test_zakharov_rhs_reproduces_exact_wave_motion():
    """For a wave of permanent form eta_t = -c eta_x; the model's eta_t and phi_s_t at
    t = 0 (Laplace solve + Zakharov conditions) against raschii's wave."""
    m = periodic_stream_model(0.5, ppw=32, nz=13, solver="direct")
    et, pt = m._rhs(0.0, (m.eta, m.phi_s))
    t = m.target
    dt = 1e-5
    et_ex = (t.eta(m.x, dt) - t.eta(m.x, -dt)) / (2 * dt)
    pt_ex = (t.model_surface_potential(m.x, dt) - t.model_surface_potential(m.x, -dt)) / (2 * dt)
    assert np.abs(et - et_ex).max() < 5e-4 * np.abs(et_ex).max()
    assert np.abs(pt - pt_ex).max() < 5e-4 * np.abs(pt_ex).max()


def test_airy_wavelength_deep_and_shallow():
    """Deep water (k h ~ 350, where cosh overflows) and the usual range."""
    from potential_flow.waves import airy_wavelength
    assert airy_wavelength(354.0, 2.0) == pytest.approx(9.81 * 4 / (2 * math.pi), rel=1e-12)
    L = airy_wavelength(1.0, 2.0)
    k = 2 * math.pi / L
    assert 9.81 * k * math.tanh(k) == pytest.approx((2 * math.pi / 2.0) ** 2, rel=1e-12)
