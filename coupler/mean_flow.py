"""Eulerian mean current in the SPH flume, from particle snapshots.

A regular wave in a closed flume carries a mass flux M = E / (rho c) = g a^2 / (2 c) per
unit width forward near the surface (Stokes drift); with no net flow through any section
a return current of depth mean -M / h flows below the troughs (Longuet-Higgins 1953, the
"zero mass flux" frame). How that current is distributed over the depth evolves slowly,
by viscosity and by streaming in the boundary layers, and a wave on a current changes its
length and height; so a long run's slow gauge drifts can come from its mean flow.

``mean_current_profile`` bins the fluid particles of each snapshot in depth within an
x-range, below the wave troughs (where every bin is wet at every phase), averages u per
bin, and then over the snapshots of each window of whole periods. With snapshots at an
interval that divides the period into m equal parts the harmonics 1..m-1 cancel exactly
in the average. Positions are in the SPH frame (bed at z = 0).
"""
from __future__ import annotations

from pathlib import Path

import h5py
import numpy as np

from sph.particles import FLUID


def mean_current_profile(h5part: str | Path, x_range: tuple[float, float], z_top: float,
                         period: float, t_start: float, periods_per_window: int = 5,
                         n_bins: int = 8) -> dict:
    """Window-mean horizontal velocity per depth bin between the bed and ``z_top``.

    Returns ``t_mid`` (window centres, s), ``z`` (bin centres, m above the bed) and
    ``u`` (window, bin) in m/s; a bin no fluid particle visits in a window is NaN."""
    x_lo, x_hi = x_range
    if not (x_hi > x_lo and z_top > 0 and period > 0 and periods_per_window >= 1 and n_bins >= 1):
        raise ValueError(f"mean_current_profile: x_range {x_range}, z_top {z_top}, period {period}, "
                         f"periods_per_window {periods_per_window}, n_bins {n_bins}: need x_hi > x_lo, "
                         "z_top > 0, period > 0, periods_per_window >= 1, n_bins >= 1")
    edges = np.linspace(0.0, z_top, n_bins + 1)
    span = periods_per_window * period
    sums: dict[int, list] = {}
    with h5py.File(h5part, "r") as f:
        for key in f:
            if not key.startswith("Step#"):
                continue
            g = f[key]
            t = float(g.attrs["TimeValue"])
            if t < t_start - 1e-9:
                continue
            w = int(np.floor((t - t_start) / span + 1e-9))
            x, z, u, kind = g["x"][()], g["z"][()], g["u"][()], g["type"][()]
            sel = (kind == FLUID) & (x >= x_lo) & (x < x_hi) & (z < z_top)
            b = np.clip(np.searchsorted(edges, z[sel], side="right") - 1, 0, n_bins - 1)
            n = np.bincount(b, minlength=n_bins)
            s = np.bincount(b, weights=u[sel], minlength=n_bins)
            with np.errstate(invalid="ignore", divide="ignore"):
                sums.setdefault(w, []).append(np.where(n > 0, s / np.maximum(n, 1), np.nan))
    # a window counts only when it is complete (the last one may be cut by the end of the run)
    per_window = max((len(v) for v in sums.values()), default=0)
    full = sorted(w for w, v in sums.items() if len(v) == per_window)
    u = np.array([np.nanmean(np.array(sums[w]), axis=0) for w in full]).reshape(-1, n_bins)
    return {"t_mid": t_start + (np.array(full, float) + 0.5) * span,
            "z": 0.5 * (edges[1:] + edges[:-1]), "u": u}


def return_current(wave) -> float:
    """Depth-mean return current -M / h (m/s) of a closed flume, with M the mass flux of
    ``wave`` in its zero-Eulerian-current frame (raschii's; ``TargetWave.mean_mass_flux``),
    about g a^2 / (2 c) to second order."""
    return -wave.mean_mass_flux() / wave.depth
