"""Time-series analysis shared by tests, benchmarks and reports.

``harmonic_fit`` is a linear least-squares fit of a mean plus the first N
harmonics of a known angular frequency, y(t) ~ a0 + sum_n A_n cos(n w t - p_n):
the standard way to read amplitudes and phases of a regular wave from a gauge
over a whole number of periods.
"""
from __future__ import annotations

import numpy as np


def harmonic_fit(t, y, omega: float, n_harmonics: int = 3):
    """Return (mean, amplitudes[n], phases[n]) with y ~ mean + sum A_n cos(n omega t - phase_n)."""
    t = np.asarray(t, float)
    y = np.asarray(y, float)
    ok = np.isfinite(y)
    t, y = t[ok], y[ok]
    cols = [np.ones_like(t)]
    for n in range(1, n_harmonics + 1):
        cols += [np.cos(n * omega * t), np.sin(n * omega * t)]
    A = np.stack(cols, axis=1)
    coef, *_ = np.linalg.lstsq(A, y, rcond=None)
    c = coef[1::2]
    s = coef[2::2]
    return coef[0], np.hypot(c, s), np.arctan2(s, c)


def phase_difference_deg(p_model: float, p_target: float) -> float:
    """Wrapped phase difference model - target in degrees, in (-180, 180]."""
    d = np.degrees(p_model - p_target)
    return float((d + 180.0) % 360.0 - 180.0)


def window_whole_periods(t, t_start: float, t_end: float, period: float):
    """Mask of samples in [t_end - n T, t_end] with the largest whole n fitting after t_start.

    A record that falls short of n whole periods after t_start by less than half a sample
    interval still holds n: the window then starts up to half a sample before t_start. (A
    run asked for t_start + 2 T, rounded to the millisecond, can end a millisecond short;
    until session 42 that window held one period, and benchmarks/stability.py fitted its
    inlet cases over the last period where it meant two.)"""
    t = np.asarray(t, float)
    slack = 0.5 * float(np.median(np.diff(t))) if t.size > 1 else 0.0
    n = int(np.floor((t_end - t_start + slack) / period + 1e-9))
    if n < 1:
        return np.zeros_like(t, bool)
    lo = t_end - n * period
    return (t >= lo - 1e-9) & (t <= t_end + 1e-9)


def gauge_errors(t, eta, eta_target, omega: float, period: float, t_start: float, t_end: float | None = None):
    """First-harmonic amplitude error (relative) and phase error (degrees) over whole periods."""
    t = np.asarray(t, float)
    if t.size == 0:   # no records (an SPH stopped while it waited for the wave)
        return float("nan"), float("nan")
    t_end = t[-1] if t_end is None else t_end
    m = window_whole_periods(t, t_start, t_end, period)
    if m.sum() < 8:
        return float("nan"), float("nan")
    _, a_mod, p_mod = harmonic_fit(t[m], np.asarray(eta)[m], omega, 3)
    _, a_tar, p_tar = harmonic_fit(t[m], np.asarray(eta_target)[m], omega, 3)
    return float(a_mod[0] / a_tar[0] - 1.0), phase_difference_deg(p_mod[0], p_tar[0])


def running_period_mean(t, y, period: float) -> np.ndarray:
    """Centred running mean of y over one period T on a uniform time axis (NaN where the
    window does not fit).

    It splits a gauge record into a low-frequency part (mean level, seiches, set-down) and
    the wave band y - mean_T(y): every harmonic of T has a zero mean over a period and is
    removed from the running mean exactly (the trapezoid rule over a whole period of n
    samples is exact for them), while a slow oscillation of period T_l passes with the gain
    sin(pi T / T_l) / (n tan(pi dt / T_l)), sinc(T / T_l) as dt -> 0 (0.94 at T_l = 5 T).
    """
    t = np.asarray(t, float)
    y = np.asarray(y, float)
    dt = float(np.median(np.diff(t)))
    n = int(round(period / dt))
    if n < 2 or abs(n * dt - period) > 1e-6 * period:
        raise ValueError(f"running_period_mean: the period {period} s is not a whole number of "
                         f"samples of {dt} s")
    # a window of n + 1 samples with half weights at both ends spans exactly one period
    w = np.ones(n + 1)
    w[0] = w[-1] = 0.5
    w /= n
    out = np.full_like(y, np.nan)
    if y.size > n:
        out[n // 2: y.size - (n - n // 2)] = np.convolve(y, w, mode="valid")
    return out


def separate_incident_reflected(x, Z, k: float):
    """Incident and reflected complex amplitudes from first-harmonic amplitudes at gauges.

    ``Z[j] = A_j exp(i p_j)`` with eta_j ~ A_j cos(omega t - p_j) (``harmonic_fit``); the
    model Z_j = I exp(i k x_j) + R exp(-i k x_j) is fitted by least squares over all gauges
    (Mansard & Funke 1980). Two gauges a multiple of half a wavelength apart cannot
    separate the waves: the fit raises ValueError when the system is that ill-conditioned.
    Returns (I, R); |R / I| is the reflection coefficient."""
    x = np.asarray(x, float)
    M = np.stack([np.exp(1j * k * x), np.exp(-1j * k * x)], axis=1)
    if x.size < 2 or np.linalg.cond(M) > 1e3:
        raise ValueError(f"separate_incident_reflected: gauges at {x.tolist()} m cannot separate "
                         f"the waves for k = {k:.4g} 1/m (spacing a multiple of L/2?)")
    (I, R), *_ = np.linalg.lstsq(M, np.asarray(Z, complex), rcond=None)
    return complex(I), complex(R)
