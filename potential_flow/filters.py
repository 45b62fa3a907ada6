"""Savitzky-Golay smoothing of the free surface and breaking detection.

Smoothing: a Savitzky-Golay filter (Savitzky & Golay 1964; scipy.signal.savgol_filter)
of window ``window`` and polynomial order ``order`` applied to eta and phi_s every few
steps, as OceanWave3D does against saw-tooth instabilities of steep waves
(Engsig-Karup et al. 2009, sec. 6.1).

Breaking: a surface particle breaks when its downward Lagrangian acceleration exceeds
``factor * g`` (the kinematic limit, g/2 being the crest acceleration of the limiting
Stokes wave, Longuet-Higgins 1963). For a surface particle, with W(x, t) = w(x, eta, t)
and U(x, t) = u(x, eta, t), DW/Dt = W_t + U W_x; W_t is taken as the backward difference
between two consecutive time steps.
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


def lagrangian_vertical_acceleration(W_new, W_old, U, W_x, dt):
    """DW/Dt ~ (W_new - W_old) / dt + U W_x at the surface nodes."""
    return (W_new - W_old) / dt + U * W_x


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
