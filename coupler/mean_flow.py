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

``lagrangian_mean_velocity`` follows each particle over a window of whole periods
instead; ``drift_excess`` subtracts what theory expects there (Stokes drift plus the
wave's Eulerian current) and ``layer_means`` averages the excess over an upper and a
lower layer of an x-range. Near an inlet a positive upper and a negative lower excess
is a clockwise mean circulation cell that the inlet drives; the inlet paper reports an
anticlockwise one for Inlet U (Kanehira et al., section III.A).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from coupler.output.h5part import open_particles, readable_steps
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
    steps = readable_steps(h5part)[0]   # by name: a kill can leave the file's listing damaged
    with open_particles(h5part) as f:
        for n in steps:
            g = f[f"Step#{n}"]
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


def lagrangian_mean_velocity(h5part: str | Path, t0: float, span: float) -> dict:
    """Each moving particle's Lagrangian mean velocity over [t0, t0 + span].

    u_L = (x(t0 + span) - x(t0)) / span for the FLUID and BUFFER particles present in
    the snapshots at t0 and t0 + span (found within 1e-6 span); with ``span`` a whole
    number of periods the orbital motion cancels and u_L is the Stokes drift plus the
    Eulerian mean current at the particle's mean position (Longuet-Higgins 1953).
    The positions returned, ``x`` and ``z``, are the particle's means over the
    snapshots in [t0, t0 + span) (its orbit's centre when they divide the period
    equally), ``kind`` its type at t0. Raises ValueError without the two snapshots."""
    from coupler.drift import _snapshots

    steps, times = _snapshots(h5part)
    tol = 1e-6 * span
    i0, i1 = (int(np.argmin(np.abs(times - t))) for t in (t0, t0 + span))
    if abs(times[i0] - t0) > tol or abs(times[i1] - t0 - span) > tol:
        raise ValueError(f"{h5part}: no snapshots at t = {t0:g} s and {t0 + span:g} s "
                         f"(have {times[0]:g}..{times[-1]:g} s)")
    inside = [i for i in range(len(times)) if t0 - tol <= times[i] < t0 + span - tol]
    with open_particles(h5part) as f:
        def read(i, names):
            g = f[f"Step#{steps[i]}"]
            d = {k: g[k][()] for k in names}
            o = np.argsort(d["id"], kind="stable")
            return {k: v[o] for k, v in d.items()}

        a, b = read(i0, ("id", "x", "z", "type")), read(i1, ("id", "x"))
        ids, ia, ib = np.intersect1d(a["id"], b["id"], assume_unique=True, return_indices=True)
        keep = a["type"][ia] != 1          # BOUNDARY particles do not move
        ids, ia, ib = ids[keep], ia[keep], ib[keep]
        sx, sz, n = np.zeros(ids.size), np.zeros(ids.size), np.zeros(ids.size)
        for i in inside:
            d = a if i == i0 else read(i, ("id", "x", "z"))
            pos = np.clip(np.searchsorted(d["id"], ids), 0, d["id"].size - 1)
            found = d["id"][pos] == ids
            sx[found] += d["x"][pos[found]]
            sz[found] += d["z"][pos[found]]
            n[found] += 1
    return {"id": ids, "x": sx / n, "z": sz / n, "kind": a["type"][ia],
            "u": (b["x"][ib] - a["x"][ia]) / span}


def drift_excess(lag: dict, wave, water_depth: float) -> np.ndarray:
    """u_L - (u_SD(z) + U) per particle (m/s): the Lagrangian mean velocity beyond the
    second-order Stokes drift u_SD(z) = c (ak)^2 cosh(2k(h+z)) / (2 sinh^2 kh) (the inlet
    paper's eq. 2) and the wave's Eulerian current U (``wave.current``: 0 in raschii's
    frame, -M/h in the closed flume's); z above still water, capped at 0 for particles
    whose mean height is above it."""
    z = np.minimum(lag["z"] - water_depth, 0.0)
    return lag["u"] - (wave.stokes_drift(z) + float(getattr(wave, "current", 0.0)))


def layer_means(lag: dict, values: np.ndarray, x_range: tuple[float, float], water_depth: float,
                z_split: float, z_top: float) -> tuple[float, float]:
    """Means of ``values`` over the particles whose mean position lies in ``x_range``,
    in the upper layer (z_split <= z - h < z_top) and the lower one (z - h < z_split);
    heights above still water. NaN for an empty layer."""
    zr = lag["z"] - water_depth
    inx = (lag["x"] >= x_range[0]) & (lag["x"] < x_range[1])
    up, lo = inx & (zr >= z_split) & (zr < z_top), inx & (zr < z_split)
    return (float(values[up].mean()) if up.any() else float("nan"),
            float(values[lo].mean()) if lo.any() else float("nan"))
