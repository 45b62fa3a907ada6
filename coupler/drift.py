"""Stokes drift measured from particle paths (Kanehira et al., eq. 1-2 and Fig. 3).

For every fluid and buffer particle present at t = 0 and at the end t2, the mean
horizontal displacement velocity over [t1, t2] is (x(t2) - x(t1)) / (t2 - t1),
where t1 is when the developed wave has reached the particle (the end of the ramp
plus the travel time at the linear group velocity from the inlet), moved later so
that t2 - t1 is a whole number of periods (orbital motion then cancels); this needs a
particle snapshot at t1, i.e. ``sph.output_interval`` dividing T: particles whose t1
falls between snapshots are left out (all of them when the interval does not divide T,
and the drift is then NaN). Values
are binned against the particle's initial height above still water, separately
for particles that started in the buffer zone (x < x0) and in the fluid domain,
beside the analytic Lagrangian mean velocity u_SD(z) + U, with
u_SD(z) = c (ak)^2 cosh(2k(h + z)) / (2 sinh^2 kh) and U the Eulerian mean current of
the source's wave: 0 for raschii's wave (an analytic source), the return current of a
closed far-field flume when the far field is the source (its buffer particles follow
u_SD + U, which nearly cancel).

A buffer particle that crosses x0 becomes fluid and from then on moves as the SPH fluid
does, so "started in the buffer" mixes two paths; ``buffer_resident`` keeps only the
particles that are still buffer particles at t2 (their whole path was the inlet's
kinematics), which is the paper's "drift in the buffer zone" in a long run.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from coupler.output.h5part import open_particles, readable_steps
from sph.particles import BUFFER


#: a particle's t1 must have a snapshot within this fraction of T (plus 1e-9 s)
ON_TIME_TOLERANCE = 1e-6


def snapshot_interval_problem(interval: float, period: float, duration: float) -> str | None:
    """Why particle snapshots every ``interval`` cannot measure the drift of every particle
    of a wave of ``period`` over a run of ``duration`` (None when they can): t2 - n T must
    be a snapshot time for every whole n in the run, to within ON_TIME_TOLERANCE T, so T
    must be a whole multiple k of the interval to that accuracy times the number of
    periods. (When only some n land on snapshots, 3 T = 20 x 0.3 s say, only the
    particles whose t1 does are measured.)"""
    k = round(period / interval)
    periods = max(duration / period, 1.0)
    if k >= 1 and abs(k * interval - period) * periods <= ON_TIME_TOLERANCE * period:
        return None
    return (f"particle snapshots every {interval:g} s do not divide the wave period T = {period:.10g} s: "
            "drift.nc (the Stokes drift, measured over whole periods) leaves out every particle whose "
            "start falls between snapshots, and stays NaN when all do; set sph.output_interval to T / k, "
            f"e.g. {period / 4:.10g} (T/4)")


def group_velocity(wave) -> float:
    """Linear group velocity of the wave's phase speed and depth (``linear_group_velocity``)."""
    from potential_flow.waves import linear_group_velocity

    return linear_group_velocity(wave.c, wave.k * wave.depth)


def _snapshots(path):
    """The steps that open (by name: a kill can leave the file's listing or its newest
    step damaged, ``coupler.output.h5part.readable_steps``) and their times."""
    steps = readable_steps(path)[0]
    with open_particles(path) as f:
        times = np.array([f[f"Step#{n}"].attrs["TimeValue"] for n in steps])
    return steps, times


def _read(f, n, names):
    g = f[f"Step#{n}"]
    return {k: g[k][()] for k in names}


def measure_drift(h5part: str | Path, wave, x0: float, water_depth: float, ramp_time: float,
                  x_end: float, n_bins: int = 10, interval: float | None = None) -> dict:
    """Binned drift velocities; positions in the SPH frame (bed z = 0, inlet at x0).
    ``interval``: the snapshot interval; t2 is then the last snapshot on its grid k x
    interval from t = 0 (``coupler.schedules.TimeInterval``): a run writes its final state
    at run.duration too, off the grid unless the duration is a multiple of the interval,
    and t2 - n T measured from there missed every snapshot. (The first snapshot may be off
    the grid as well: an SPH that waited for the wave starts at 3.25 s.) A record with fewer
    than two snapshots up to the last one on the grid (that SPH ended before 3.5 s, say)
    measures nothing: every bin NaN, every count 0 and t2 NaN, which ``write_drift`` notes."""
    steps, times = _snapshots(h5part)
    T = wave.period
    if interval is not None and len(steps):
        k = times / interval
        on_grid = np.flatnonzero(np.abs(k - np.round(k)) * interval <= ON_TIME_TOLERANCE * T + 1e-9)
        # none on the grid: an SPH that waited for the wave (first snapshot at its start) and
        # ended before the next multiple of the interval; nothing measures then
        n_keep = on_grid[-1] + 1 if on_grid.size else 0
        steps, times = steps[:n_keep], times[:n_keep]
    if len(steps) < 2:   # no window of a whole period: every bin NaN, no particle counted
        return _unmeasured(wave, water_depth, n_bins)
    t2 = times[-1]
    cg = group_velocity(wave)
    with open_particles(h5part) as f:
        first = _read(f, steps[0], ("x", "z", "id", "type"))
        last = _read(f, steps[-1], ("x", "id", "type"))
        moving = first["type"] != 1
        ids0 = first["id"][moving]
        xi = first["x"][moving]
        zi = first["z"][moving] - water_depth
        t1 = ramp_time + np.maximum(xi - x0, 0.0) / cg
        nper = np.floor((t2 - t1) / T + 1e-9)
        ok = (nper >= 1) & (xi < x_end)
        t1 = t2 - nper * T
        # nearest snapshot to each particle's t1
        snap = np.clip(np.searchsorted(times, t1 - 1e-9), 0, len(times) - 1)
        x_at_t1 = np.full(xi.shape, np.nan)
        t_at = np.full(xi.shape, np.nan)
        for s in np.unique(snap[ok]):
            d = _read(f, steps[s], ("x", "id"))
            order = np.argsort(d["id"])
            sel = ok & (snap == s)
            pos = np.searchsorted(d["id"], ids0[sel], sorter=order)
            pos = np.clip(pos, 0, len(order) - 1)
            found = d["id"][order[pos]] == ids0[sel]
            idx = np.flatnonzero(sel)
            x_at_t1[idx[found]] = d["x"][order[pos[found]]]
            t_at[idx[found]] = times[s]
    order = np.argsort(last["id"])
    pos = np.clip(np.searchsorted(last["id"], ids0, sorter=order), 0, len(order) - 1)
    alive = last["id"][order[pos]] == ids0
    x2 = np.where(alive, last["x"][order[pos]], np.nan)
    # still a buffer particle at t2: its path was the inlet's kinematics throughout
    resident = alive & (last["type"][order[pos]] == BUFFER)
    vel = (x2 - x_at_t1) / (t2 - t_at)
    # the orbital motion cancels only over whole periods: a particle whose t1 has no
    # snapshot (snapshot interval not dividing T) is left out rather than biased
    on_time = np.abs(t_at - t1) <= ON_TIME_TOLERANCE * T + 1e-9
    valid = ok & alive & np.isfinite(vel) & on_time
    edges, out = _bins(wave, water_depth, n_bins)
    out["t2"] = float(t2)
    for name, region in (("buffer", xi < x0), ("fluid", xi >= x0), ("buffer_resident", (xi < x0) & resident)):
        sel = valid & region
        idx = np.clip(np.digitize(zi[sel], edges) - 1, 0, n_bins - 1)
        sums = np.bincount(idx, weights=vel[sel], minlength=n_bins)
        counts = np.bincount(idx, minlength=n_bins)
        with np.errstate(invalid="ignore", divide="ignore"):
            out[f"drift_{name}"] = np.where(counts > 0, sums / np.maximum(counts, 1), np.nan)
        out[f"count_{name}"] = counts
    return out


def _bins(wave, water_depth: float, n_bins: int) -> tuple[np.ndarray, dict]:
    """Depth-bin edges, and the bins' centres with the analytic profile there."""
    edges = np.linspace(-water_depth, 0.0, n_bins + 1)
    centres = 0.5 * (edges[1:] + edges[:-1])
    u_sd = wave.stokes_drift(centres)
    return edges, {"depth_bin": centres, "stokes_drift": u_sd,
                   "drift_analytic": u_sd + float(getattr(wave, "current", 0.0))}


def _unmeasured(wave, water_depth: float, n_bins: int) -> dict:
    """The result of a record too short to hold a whole period after any particle's t1:
    nothing measured, so no t2 either (NaN)."""
    out = _bins(wave, water_depth, n_bins)[1] | {"t2": float("nan")}
    for name in ("buffer", "fluid", "buffer_resident"):
        out[f"drift_{name}"] = np.full(n_bins, np.nan)
        out[f"count_{name}"] = np.zeros(n_bins, dtype=np.int64)
    return out


def depth_averaged_error(drift: dict, region: str = "buffer") -> float:
    """Error of the depth-averaged drift against the analytic u_SD + U, relative to the
    depth-averaged Stokes drift u_SD (bins with particles). With U = 0 this is
    mean(drift) / mean(u_SD) - 1; with a return current the net drift is nearly zero
    and only the Stokes part is a meaningful scale."""
    m = drift[f"count_{region}"] > 0
    if not m.any():
        return float("nan")
    return float((np.mean(drift[f"drift_{region}"][m]) - np.mean(drift["drift_analytic"][m]))
                 / np.mean(drift["stokes_drift"][m]))


def write_drift(path: str | Path, drift: dict, attrs: dict, note: str | None = None) -> None:
    """drift.nc; ``note``: why the drift could not be measured (a ``note`` attribute)."""
    import xarray as xr

    from coupler.output.conventions import cf

    ds = xr.Dataset(
        {k: ("depth_bin", np.asarray(drift[k]), cf(k)) for k in
         ("drift_buffer", "drift_fluid", "drift_buffer_resident", "drift_analytic", "stokes_drift",
          "count_buffer", "count_fluid", "count_buffer_resident")},
        coords={"depth_bin": ("depth_bin", drift["depth_bin"], cf("depth_bin"))},
        attrs={**attrs, "t2": drift["t2"], "t2_units": "s", "t2_long_name": "end of the drift measurement",
               "buffer_depth_averaged_error": depth_averaged_error(drift, "buffer"),
               "fluid_depth_averaged_error": depth_averaged_error(drift, "fluid"),
               "buffer_resident_depth_averaged_error": depth_averaged_error(drift, "buffer_resident"),
               **({"note": note} if note else {})})
    if note is None and not np.any(np.asarray(drift["count_buffer"]) + np.asarray(drift["count_fluid"])):
        ds.attrs["note"] = ("no particle was measured: the run ended before a whole wave period had passed "
                            "any particle after the developed wave reached it (a longer run.duration measures "
                            "the drift)")
    ds.to_netcdf(path, engine="h5netcdf")
