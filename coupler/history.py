"""Period-by-period history of a long run: does the error grow, does the level drift,
does the inlet buffer empty?

For each gauge and each whole wave period after the developed wave has arrived, the
first-harmonic amplitude and phase of eta are fitted (``coupler.analysis.harmonic_fit``)
over that one period, for the model and for the target, and the period-mean level
eta_bar is taken. Over the periods the trend of each quantity is a least-squares line,
reported per 10 periods; "no growing error" means the amplitude-error and phase trends
are small against the errors themselves.

The buffer history is the number of buffer particles over time relative to the
first output. Inlet UW creates no particle (without ``refill``): buffer particles that
cross x0 become fluid and are not replaced, so the buffer empties from its upstream
edge and the top (where the Stokes drift is largest) at the rate of the mass flux
through x0. ``1 - fill`` is the buffer gap.
"""
from __future__ import annotations

import numpy as np

from coupler.analysis import harmonic_fit, phase_difference_deg


def windows(t, t_start: float, span: float, min_samples: int = 8):
    """Yield (lo, hi, mask) for the whole windows [t_start + i span, t_start + (i + 1) span)
    that end by the last sample, skipping those with fewer than ``min_samples`` samples."""
    t = np.asarray(t, float)
    n = int(np.floor((t[-1] - t_start) / span + 1e-9)) if t.size else 0
    for i in range(max(n, 0)):
        lo, hi = t_start + i * span, t_start + (i + 1) * span
        m = (t >= lo - 1e-9) & (t < hi - 1e-9)
        if m.sum() >= min_samples:
            yield lo, hi, m


def period_history(t, eta, eta_target, omega: float, period: float, t_start: float) -> dict:
    """Per whole period [t_start + n T, t_start + (n + 1) T]: amplitude error (relative),
    phase error (degrees), mean level of the model and of the target.

    Returns a dict of arrays (``t_mid``, ``amplitude_error``, ``phase_error_deg``,
    ``mean_level``, ``target_mean_level``) and the trends per 10 periods."""
    t = np.asarray(t, float)
    eta = np.asarray(eta, float)
    eta_target = np.asarray(eta_target, float)
    rows = []
    for lo, hi, m in windows(t, t_start, period):
        mean_m, a_m, p_m = harmonic_fit(t[m], eta[m], omega, 3)
        mean_t, a_t, p_t = harmonic_fit(t[m], eta_target[m], omega, 3)
        rows.append((0.5 * (lo + hi), a_m[0] / a_t[0] - 1.0, phase_difference_deg(p_m[0], p_t[0]),
                     mean_m, mean_t))
    arr = np.array(rows, float).reshape(-1, 5)
    out = {"t_mid": arr[:, 0], "amplitude_error": arr[:, 1], "phase_error_deg": arr[:, 2],
           "mean_level": arr[:, 3], "target_mean_level": arr[:, 4]}
    out["trend_per_10_periods"] = {
        key: _slope(arr[:, 0], arr[:, j]) * 10 * period
        for j, key in ((1, "amplitude_error"), (2, "phase_error_deg"), (3, "mean_level"))}
    return out


def _slope(x, y) -> float:
    if len(x) < 3:
        return float("nan")
    return float(np.polyfit(x, y, 1)[0])


def buffer_fill(n_buffer) -> np.ndarray:
    """Buffer particles relative to the first output (1: full, 0: empty)."""
    n = np.asarray(n_buffer, float)
    if n.size == 0 or n[0] <= 0:
        return np.full(n.shape, np.nan)
    return n / n[0]


def incident_reflected_history(t, eta, x, eta_target, k: float, omega: float, period: float,
                               t_start: float, periods_per_window: int = 5) -> dict:
    """Per window of ``periods_per_window`` whole periods from ``t_start``: the first
    harmonic at a row of gauges split into an incident and a reflected wave
    (``coupler.analysis.separate_incident_reflected``, Mansard & Funke 1980).

    ``eta`` and ``eta_target`` are (time, gauge); the target is a pure incident wave, so
    ``incident_error`` = |I| / |I_target| - 1 is the error of the wave the inlet sends,
    ``reflection`` = |R| / |I| what comes back from downstream, and
    ``incident_phase_error_deg`` = arg I - arg I_target. A reflection alone moves the
    gauge amplitudes by up to +-|R / I| (modulated with 2 k x) but leaves the incident
    amplitude alone; an incident error moves every gauge alike. The gauges must not all
    be a multiple of L/2 apart (ValueError)."""
    from coupler.analysis import separate_incident_reflected

    t = np.asarray(t, float)
    eta = np.asarray(eta, float)
    eta_target = np.asarray(eta_target, float)
    rows = []
    for lo, hi, m in windows(t, t_start, periods_per_window * period):
        Z, Zt = [], []
        for j in range(eta.shape[1]):
            _, a, p = harmonic_fit(t[m], eta[m, j], omega, 3)
            _, at, pt = harmonic_fit(t[m], eta_target[m, j], omega, 3)
            Z.append(a[0] * np.exp(1j * p[0]))
            Zt.append(at[0] * np.exp(1j * pt[0]))
        I, R = separate_incident_reflected(x, Z, k)
        It, _ = separate_incident_reflected(x, Zt, k)
        rows.append((0.5 * (lo + hi), abs(I) / abs(It) - 1.0, abs(R) / abs(I),
                     phase_difference_deg(np.angle(I), np.angle(It))))
    arr = np.array(rows, float).reshape(-1, 4)
    return {"t_mid": arr[:, 0], "incident_error": arr[:, 1], "reflection": arr[:, 2],
            "incident_phase_error_deg": arr[:, 3]}
