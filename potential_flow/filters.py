"""Savitzky-Golay smoothing of the free surface and breaking detection.

Smoothing: a Savitzky-Golay filter (Savitzky & Golay 1964; scipy.signal.savgol_filter)
of window ``window`` and polynomial order ``order`` applied to eta and phi_s every few
steps, as OceanWave3D does against saw-tooth instabilities of steep waves
(Engsig-Karup et al. 2009, sec. 6.1).

Breaking: a surface particle breaks when its downward Lagrangian acceleration exceeds
``factor * g`` (the kinematic limit, g/2 being the crest acceleration of the limiting
Stokes wave, Longuet-Higgins 1963). For a surface particle, with W(x, t) = w(x, eta, t)
and U(x, t) = u(x, eta, t), DW/Dt = W_t + U W_x (exact: the kinematic condition
eta_t + U eta_x = W turns it into w_t + u w_x + w w_z). It is estimated at the middle of a
step from the states at its two ends: W_t by the centred difference, U W_x as the mean of
the two ends, both second order in dt. Until session 31 W_t came from the first and the
last RK4 stage of one step and U W_x from its start; the last stage's state
y0 + dt k3 is first order, so the estimate grew with the step. On a steady Fenton wave at
80 % of the highest (kh = 1, 16 ppw; raschii's crest value -0.30 g) it read -0.27 / -0.38 /
-0.49 / -0.60 g at Courant 0.05 / 1 / 1.33 / 1.6, and stopped that wave as "breaking" at
its first step at Courant 1.33; the centred form reads -0.27 / -0.26 / -0.29 / -0.32 g.
"""
from __future__ import annotations

import numpy as np

from .errors import InstabilityError


def smooth(f: np.ndarray, window: int, order: int, periodic: bool) -> np.ndarray:
    """Savitzky-Golay smoothed copy of f (x along axis 0)."""
    if window <= 0:
        return np.array(f, copy=True)
    # imported here: scipy.signal costs ~0.8 s at import, about a quarter of a short run's
    # whole process, and only scenes that smooth (or break) need it
    from scipy.signal import savgol_filter

    return savgol_filter(f, window, order, axis=0, mode="wrap" if periodic else "interp")


def lagrangian_vertical_acceleration(W_new, W_old, UWx_new, UWx_old, dt):
    """DW/Dt at the middle of a step of ``dt`` at the surface nodes, from W and U W_x at
    its two ends: (W_new - W_old) / dt + (UWx_new + UWx_old) / 2."""
    return (W_new - W_old) / dt + 0.5 * (UWx_new + UWx_old)


def breaking_nodes(acc: np.ndarray, g: float, factor: float) -> np.ndarray:
    """Indices where the downward acceleration exceeds factor * g."""
    return np.nonzero(acc < -factor * g)[0]


def handle_breaking(idx, x, t, eta, phi_s, filter_locally: bool, window: int, order: int,
                    periodic: bool) -> bool:
    """Raise :class:`InstabilityError` at the first breaking node, or, with
    ``filter_locally``, replace eta and phi_s by their smoothed values within one
    window of each breaking node (in place). Returns True when something was filtered."""
    if len(idx) == 0:
        return False
    if not filter_locally:
        raise InstabilityError("wave breaking: downward Lagrangian acceleration beyond the limit",
                               time=t, x=float(x[idx[0]]))
    n = x.size
    win = window if window >= 5 else 7
    ordr = min(order, win - 2)
    mask = np.zeros(n, bool)
    for i in idx:
        lo, hi = i - win, i + win + 1
        if periodic:
            mask[np.arange(lo, hi) % n] = True
        else:
            mask[max(lo, 0):min(hi, n)] = True
    eta[mask] = smooth(eta, win, ordr, periodic)[mask]
    phi_s[mask] = smooth(phi_s, win, ordr, periodic)[mask]
    return True
