"""coupler.history against synthetic series whose per-period errors are known exactly."""
import numpy as np
import pytest

from coupler.history import buffer_fill, period_history

T = 2.0
OMEGA = 2 * np.pi / T


def series(amp_error, phase_deg, level, t):
    target = 0.04 * np.cos(OMEGA * t) + 0.004 * np.cos(2 * OMEGA * t)
    model = (0.04 * (1 + amp_error(t)) * np.cos(OMEGA * t - np.radians(phase_deg(t)))
             + 0.004 * np.cos(2 * OMEGA * t) + level(t))
    return model, target


def test_constant_errors_have_no_trend():
    t = np.arange(0, 40, T / 40)
    model, target = series(lambda t: -0.03 + 0 * t, lambda t: 5.0 + 0 * t, lambda t: 0.002 + 0 * t, t)
    h = period_history(t, model, target, OMEGA, T, t_start=4.0)
    assert h["t_mid"].size == 17            # [4, 38]: the unfinished last period is left out
    np.testing.assert_allclose(h["amplitude_error"], -0.03, atol=1e-10)
    np.testing.assert_allclose(h["phase_error_deg"], 5.0, atol=1e-8)
    np.testing.assert_allclose(h["mean_level"] - h["target_mean_level"], 0.002, atol=1e-12)
    for v in h["trend_per_10_periods"].values():
        assert abs(v) < 1e-8


def test_slow_growth_is_measured_per_ten_periods():
    """Errors that change slowly within a period: the fitted trend matches the imposed one."""
    t = np.arange(0, 60, T / 50)
    rate = 0.01 / (10 * T)          # 1 % amplitude error more every 10 periods
    model, target = series(lambda t: rate * t, lambda t: 0.2 * t, lambda t: 1e-4 * t, t)
    h = period_history(t, model, target, OMEGA, T, t_start=2.0)
    tr = h["trend_per_10_periods"]
    assert tr["amplitude_error"] == pytest.approx(0.01, rel=0.02)
    assert tr["phase_error_deg"] == pytest.approx(0.2 * 10 * T, rel=0.02)
    assert tr["mean_level"] == pytest.approx(1e-4 * 10 * T, rel=0.02)


def test_too_short_runs_give_no_trend_and_buffer_fill():
    t = np.arange(0, 5, T / 40)
    model, target = series(lambda t: 0 * t, lambda t: 0 * t, lambda t: 0 * t, t)
    h = period_history(t, model, target, OMEGA, T, t_start=2.0)
    assert h["t_mid"].size == 1 and np.isnan(h["trend_per_10_periods"]["amplitude_error"])
    np.testing.assert_allclose(buffer_fill([200, 190, 150]), [1.0, 0.95, 0.75])
    assert np.isnan(buffer_fill([0, 3])).all()


def test_incident_and_reflected_waves_are_told_apart():
    """Five gauges L/4 apart: a growing incident wave and a constant 3 % reflection
    (with its own phase) are recovered per window; the gauges' own amplitudes are not
    what is recovered (the reflection modulates them by +-3 %)."""
    from coupler.history import incident_reflected_history

    L = 5.2
    k = 2 * np.pi / L
    x = 2.6 + np.arange(5) * L / 4
    t = np.arange(0, 60 + 1e-9, T / 40)[:, None]
    grow = 1 + 0.002 * t                                  # +0.4 % per period (one window: 5)
    eta_t = 0.04 * np.cos(OMEGA * t - k * x)
    eta = 0.04 * grow * np.cos(OMEGA * t - k * x + 0.1) + 0.0012 * np.cos(OMEGA * t + k * x + 1.3)
    h = incident_reflected_history(t[:, 0], eta, x, eta_t, k, OMEGA, T, t_start=0.0, periods_per_window=5)
    assert h["t_mid"].size == 6
    # the window mean of 1 + 0.002 t is 1 + 0.002 t_mid (linear in t)
    np.testing.assert_allclose(h["incident_error"], 0.002 * h["t_mid"], rtol=0, atol=2e-4)
    np.testing.assert_allclose(h["reflection"], 0.0012 / (0.04 * (1 + 0.002 * h["t_mid"])), rtol=0.02)
    np.testing.assert_allclose(h["incident_phase_error_deg"], -np.degrees(0.1), atol=0.05)


def test_gauges_half_a_wavelength_apart_are_refused():
    from coupler.history import incident_reflected_history

    k = 2 * np.pi / 5.2
    x = np.array([2.6, 5.2, 7.8])
    t = np.arange(0, 20, T / 40)[:, None]
    eta = 0.04 * np.cos(OMEGA * t - k * x)
    with pytest.raises(ValueError, match="cannot separate"):
        incident_reflected_history(t[:, 0], eta, x, eta, k, OMEGA, T, t_start=0.0)
