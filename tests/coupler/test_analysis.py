import numpy as np
import pytest

from coupler.analysis import gauge_errors, harmonic_fit, phase_difference_deg


def test_harmonic_fit_recovers_known_harmonics():
    w = 2 * np.pi / 2.0
    t = np.linspace(0, 20, 2001)
    y = 0.01 + 0.04 * np.cos(w * t - 0.3) + 0.005 * np.cos(2 * w * t - 1.1)
    mean, amp, ph = harmonic_fit(t, y, w, 3)
    np.testing.assert_allclose([mean, amp[0], amp[1], amp[2]], [0.01, 0.04, 0.005, 0.0], atol=1e-12)
    np.testing.assert_allclose(ph[:2], [0.3, 1.1], atol=1e-10)


def test_gauge_errors_of_a_scaled_shifted_copy():
    w = 2 * np.pi / 2.0
    t = np.linspace(0, 20, 4001)
    target = 0.04 * np.cos(w * t)
    model = 1.03 * 0.04 * np.cos(w * t - np.radians(5.0))
    da, dp = gauge_errors(t, model, target, w, 2.0, t_start=4.0)
    assert abs(da - 0.03) < 1e-10 and abs(dp - 5.0) < 1e-8
    assert phase_difference_deg(np.radians(179.0), np.radians(-179.0)) == -2.0 or \
        abs(phase_difference_deg(np.radians(179.0), np.radians(-179.0)) + 2.0) < 1e-9


def test_whole_period_window_tolerates_a_record_a_sample_short():
    """A record that ends a millisecond short of t_start + 2 T (a duration rounded down)
    is fitted over two periods, not one; a record short by more than half a sample over
    one period holds one."""
    from coupler.analysis import window_whole_periods

    T, dt = 2.0, 0.05
    t = np.arange(0.0, 10.0 - 1e-3, dt)
    t = np.append(t, 10.0 - 1e-3)             # the last record, 1 ms short of 6 s + 2 T
    m = window_whole_periods(t, 6.0, t[-1], T)
    assert abs((t[m][-1] - t[m][0]) - 4.0) < dt                     # two periods
    m = window_whole_periods(t, 6.0 + 0.6 * dt, t[-1], T)
    assert abs((t[m][-1] - t[m][0]) - 2.0) < dt                     # more than half a sample short: one period
    # the fit sees the amplitude of both periods: a wave 10 % higher in the earlier period
    y = np.where(t < 8.0, 1.1, 1.0) * np.cos(np.pi * t)
    da, _ = gauge_errors(t, y, np.cos(np.pi * t), np.pi, T, t_start=6.0)
    assert 0.04 < da < 0.06


def test_group_velocity_limits_and_developed_window():
    """c_g -> c/2 in deep water and -> c in shallow water (linear theory); the developed
    window starts after the source's ramp plus the group-velocity travel."""
    import math

    from coupler.report import _wave_from_scene, developed_start, group_velocity

    deep = _wave_from_scene({"wave": {"theory": "airy", "height": 0.01, "depth": 10.0, "period": 1.0}})
    shallow = _wave_from_scene({"wave": {"theory": "airy", "height": 0.001, "depth": 0.1, "period": 20.0}})
    assert abs(group_velocity(deep) / deep.c - 0.5) < 1e-6
    assert abs(group_velocity(shallow) / shallow.c - 1.0) < 1e-3
    scene = {"wave": {"theory": "stokes2", "height": 0.08, "depth": 1.0, "period": 2.0},
             "sph": {"ramp_periods": 1.0}}
    w = _wave_from_scene(scene)
    kh = w.k * w.depth
    cg = 0.5 * w.c * (1 + 2 * kh / math.sinh(2 * kh))
    assert abs(group_velocity(w) - cg) < 1e-12 and abs(cg - 1.88) < 0.01
    t0, off = developed_start(scene, w, sph_gauges=True)
    assert (t0, off) == (1.5 * 2.0, 0.0)
    coupled = {**scene, "farfield": {"ramp_periods": 3.0}, "coupling": {"inlet_x": 10.0}}
    assert developed_start(coupled, w, sph_gauges=True) == (3.5 * 2.0, 10.0)


def test_incident_and_reflected_waves_separated_from_gauges():
    """Synthetic partial standing wave: a_I = 0.04 m, a_R = 0.1 a_I at a known phase."""
    from coupler.analysis import harmonic_fit, separate_incident_reflected
    k, omega = 1.2, np.pi
    t = np.arange(0.0, 8.0, 0.05)
    xs = np.array([6.0, 6.7, 7.4, 8.1, 8.8])
    Z = []
    for x in xs:
        eta = 0.04 * np.cos(omega * t - k * x - 0.3) + 0.004 * np.cos(omega * t + k * x + 1.1)
        _, A, p = harmonic_fit(t, eta, omega, 2)
        Z.append(A[0] * np.exp(1j * p[0]))
    I, R = separate_incident_reflected(xs, Z, k)
    assert abs(I) == pytest.approx(0.04, rel=1e-9) and abs(R / I) == pytest.approx(0.1, rel=1e-9)
    with pytest.raises(ValueError, match="cannot separate"):
        separate_incident_reflected([1.0, 1.0 + np.pi / k], Z[:2], k)


def test_running_period_mean_removes_every_harmonic_and_keeps_a_slow_wave():
    """Harmonics 1..4 of T average out over one period exactly; a slow cosine of period T_l
    comes back scaled by the trapezoid rule's closed-form gain over n = T / dt intervals,
    sin(pi T / T_l) / (n tan(pi dt / T_l)) (-> sinc(T / T_l) as dt -> 0)."""
    from coupler.analysis import running_period_mean

    T, dt, Tl = 2.0, 0.05, 10.0
    t = np.arange(0.0, 40.0 + dt / 2, dt)
    waves = sum(0.01 / n * np.cos(n * 2 * np.pi * t / T - 0.3 * n) for n in range(1, 5))
    slow = 0.002 * np.cos(2 * np.pi * t / Tl)
    m = running_period_mean(t, waves + slow + 0.001, T)
    ok = np.isfinite(m)
    assert ok.sum() == t.size - 40 and not ok[:20].any() and not ok[-20:].any()
    n = round(T / dt)
    gain = np.sin(np.pi * T / Tl) / (n * np.tan(np.pi * dt / Tl))
    assert abs(gain - np.sinc(T / Tl)) < 1e-3
    np.testing.assert_allclose(m[ok], gain * slow[ok] + 0.001, atol=1e-12)
    with pytest.raises(ValueError, match="whole number"):
        running_period_mean(t, waves, 2.01)
