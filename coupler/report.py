"""``wavecouple report DIR [DIR ...]``: figures and a summary table from run folders.

Figures (PNG, in the output folder):
* ``gauges.png``: eta/a at each gauge against the target in an early and a late
  window (Kanehira et al., Fig. 4), one line per run folder;
* ``drift.png``: drift profiles (buffer and fluid domain) against the analytic
  Stokes drift (Fig. 3 inset);
* ``displacement_<run>.png``: the last particle snapshot coloured by net
  horizontal displacement since t = 0 (Fig. 3);
* ``mean_drift_<run>.png`` (runs with a whole-period window of particle snapshots after
  the wave has developed): each particle's Lagrangian mean velocity over the last (up
  to 5) whole periods minus theory's u_SD(z) + U, binned in x and z
  (``coupler.mean_flow``): a mean circulation next to the inlet shows as a red over
  blue pair, a surface layer that lags the Stokes drift as a blue band;
* ``mass.png``: fluid and total mass over time;
* ``history.png`` (runs with at least 3 developed periods): per-period amplitude and
  phase error and mean level at each gauge, and the inlet buffer's fill over time
  (``coupler.history``), to show whether a long run's error grows;
The summary table (printed and written as ``summary.json``): amplitude and phase
error per gauge, drift error, mass change, excluded particles, wall time.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from coupler.drift import group_velocity
from coupler.run_status import status_line
from coupler.history import buffer_fill, period_history


def _open(path):
    import xarray as xr

    return xr.open_dataset(path, engine="h5netcdf")


def _file_hash(path: Path) -> str | None:
    """The scene hash an output file was written with: NetCDF ``scene_sha256``, H5Part the
    SHA-256 of its ``scene`` attribute (the same canonical JSON); None if unreadable."""
    import hashlib

    import h5py

    try:
        with h5py.File(path, "r") as f:
            h = f.attrs.get("scene_sha256")
            if h is not None:
                return h.decode() if isinstance(h, bytes) else str(h)
            scene = f.attrs.get("scene")
            if scene is not None:
                scene = scene.decode() if isinstance(scene, bytes) else str(scene)
                return hashlib.sha256(scene.encode()).hexdigest()
    except OSError:
        return None
    return None


def _run_hash(d: Path) -> str | None:
    info = d / "run_info.json"
    if not info.exists():
        return None
    try:
        return json.loads(info.read_text()).get("scene_sha256")
    except json.JSONDecodeError:
        return None


def _readable(path: Path) -> bool:
    """``path`` opens as an HDF5 file (a NetCDF-4 or H5Part output); not a truncated or empty
    one, such as a process killed while it created the file leaves."""
    import h5py

    try:
        with h5py.File(path, "r"):
            return True
    except OSError:
        return False


def _run_info_ok(d: Path) -> bool:
    try:
        json.loads((d / "run_info.json").read_text())
        return True
    except (OSError, json.JSONDecodeError):
        return False


def _belongs(path: Path) -> bool:
    """A readable ``path`` was written by the last run in its folder (the scene of
    run_info.json): a run into a folder that held another scene's run leaves that run's other
    files behind."""
    run = _run_hash(path.parent)
    return run is None or _file_hash(path) in (run, None)


def _current(path: Path) -> bool:
    """``path`` exists, can be read and belongs to the last run in its folder (:func:`_belongs`)."""
    return path.exists() and _readable(path) and _belongs(path)


def _output_files(d: Path) -> list[Path]:
    return sorted(list(d.glob("*.nc")) + list(d.glob("*.h5part")))


def stale_outputs(d: Path) -> list[str]:
    """Output files in ``d`` written by a scene other than the last run's."""
    return [f.name for f in _output_files(d) if _readable(f) and not _belongs(f)]


def unreadable_outputs(d: Path) -> list[str]:
    """Output files in ``d`` that do not open (empty or truncated)."""
    return [f.name for f in _output_files(d) if not _readable(f)]


def damaged_particles(d: Path) -> str | None:
    """What a kill during a snapshot's write left wrong in ``particles.h5part`` (the report
    reads the steps before it), with how to rewrite the file for ParaView; None when whole."""
    from coupler.output.h5part import readable_steps

    f = d / "particles.h5part"
    if not _current(f):   # missing, unreadable or another scene's: said and skipped elsewhere
        return None
    steps, problem = readable_steps(f)
    if problem is None:
        return None
    return (f"particles.h5part: {problem} (a process killed while writing a snapshot); the report reads the "
            f"{len(steps)} steps that open; `python -m coupler.output.repair {f}` rewrites the file with them, "
            "for ParaView")


def _scene_of(ds) -> dict:
    try:
        return json.loads(ds.attrs.get("scene", "{}"))
    except json.JSONDecodeError:
        return {}


def _wave_from_scene(scene: dict):
    from potential_flow.waves import make_wave

    w = scene.get("wave")
    if not w:
        return None
    return make_wave(w.get("theory", "stokes2"), w["height"], w["depth"], period=w.get("period"),
                     length=w.get("wavelength"), order=w.get("fenton_order"), g=w.get("gravity", 9.81))


def developed_start(scene: dict, wave, sph_gauges: bool) -> tuple[float, float]:
    """(t0, x0): the developed wave is at x (gauge frame) from t0 + (x + x0) / c_g on.

    The wave is ramped over ``ramp_periods`` periods at its source (the SPH inlet's
    ramp for an analytic source, the far field's generation zone otherwise); its
    full-height part then travels at the group velocity. Half a period of margin covers
    the dispersive spread of the ramp's front. SPH gauges of a coupled run are measured from the inlet,
    which lies ``coupling.inlet_x`` into the far field.
    """
    ff, sph = scene.get("farfield") or {}, scene.get("sph") or {}
    if sph_gauges and not ff:
        ramp = sph.get("ramp_periods", 2.0)
    else:
        ramp = ff.get("ramp_periods", 2.0)
    offset = 0.0
    coupling = scene.get("coupling") or {}
    if sph_gauges and ff:
        offset = float(coupling.get("inlet_x") or 2 * wave.length)
    t0 = (ramp + 0.5) * wave.period
    start, inlet_ramp = coupling.get("sph_start"), coupling.get("ramp_periods", 0.0)
    if sph_gauges and start is not None and inlet_ramp > 0:
        # the far field's kinematics are ramped in at the inlet from coupling.sph_start:
        # the later of that ramp's developed wave and the far field's own
        t_inlet = float(start) + (inlet_ramp + 0.5) * wave.period
        if t_inlet >= t0 + offset / group_velocity(wave):
            return t_inlet, 0.0
    return t0, offset


def _gauge_rows(gfile: Path, keep_history: bool) -> tuple[list[dict] | None, object]:
    """First-harmonic errors per gauge of one gauge file (``sph_gauges.nc`` or the far field's
    ``gauges.nc``) against its ``eta_target``, from the developed wave's arrival on: (rows or
    None, the scene's raschii wave or None)."""
    from coupler.analysis import gauge_errors

    rows, wave = None, None
    if not _current(gfile):
        return rows, wave
    with _open(gfile) as ds:
        scene = _scene_of(ds)
        wave = _wave_from_scene(scene)
        if wave is not None and "eta_target" in ds:
            t = ds["time"].values
            start, offset = developed_start(scene, wave, sph_gauges=gfile.name == "sph_gauges.nc")
            rows = []
            for g in range(ds.sizes["gauge"]):
                x = float(ds["x"].values[g])
                t_arr = start + (x + offset) / group_velocity(wave)
                da, dphi = gauge_errors(t, ds["eta"].values[:, g], ds["eta_target"].values[:, g],
                                        wave.omega, wave.period, t_start=t_arr)
                row = {"x": x, "amplitude_error": da, "phase_error_deg": dphi}
                if not t.size:
                    row["note"] = (f"x = {x:.4g} m: no records (the run ended before {gfile.name}'s first "
                                   "output: an SPH still waiting for the wave has written none)")
                elif not np.isfinite(da):   # say why the table shows '-'
                    row["note"] = (f"no whole period of the developed wave at x = {x:.4g} m: it arrives at "
                                   f"t = {t_arr:.3g} s and the record ends at {t[-1]:.3g} s"
                                   if t_arr + wave.period > t[-1] + 1e-9 else
                                   f"x = {x:.4g} m: fewer than 8 finite samples in its whole periods "
                                   f"after t = {t_arr:.3g} s")
                hist = period_history(t, ds["eta"].values[:, g], ds["eta_target"].values[:, g],
                                      wave.omega, wave.period, t_arr)
                if hist["t_mid"].size >= 3:
                    if keep_history:
                        row["_history"] = hist
                    row["periods"] = int(hist["t_mid"].size)
                    row["trend_per_10_periods"] = hist["trend_per_10_periods"]
                    row["mean_level_change"] = float(hist["mean_level"][-1] - hist["mean_level"][0])
                rows.append(row)
        elif "gauge" in ds.sizes and "eta" in ds:
            # gauges without a target (a far field over [bathymetry]): listed, with the reason
            # for their '-' (the table showed one row of '-' for six gauges)
            rows = [{"x": float(x), "amplitude_error": None, "phase_error_deg": None} for x in ds["x"].values]
            if wave is not None and rows:   # a wave scene; a dam break or still tank has none to expect
                rows[0]["note"] = (f"{gfile.name} has no eta_target (a far field over [bathymetry] has no "
                                   "target wave), so its gauges have no error to show")
    return rows, wave


def run_summary(d: Path, keep_history: bool = False) -> dict:
    """Errors of one run folder against its target (what the table shows). With
    ``keep_history`` each gauge row also holds its per-period history under ``_history``
    (arrays, for :func:`_plot_history`; left out of summary.json). A coupled run's far-field
    gauges are under ``farfield_gauges``."""
    out = {"run": d.name}
    info = d / "run_info.json"
    if info.exists():
        try:
            out.update(json.loads(info.read_text()))
        except json.JSONDecodeError:   # said once by make_report
            pass
    sph_file, ff_file = d / "sph_gauges.nc", d / "gauges.nc"
    gfile = sph_file if _current(sph_file) else ff_file
    rows, wave = _gauge_rows(gfile, keep_history)
    if rows is not None:
        out["gauges"] = rows
    if gfile is sph_file and _current(ff_file):
        # a coupled run: the far field's own gauges too, in its frame, against the same target
        ff_rows, _ = _gauge_rows(ff_file, keep_history=False)
        if ff_rows:
            out["farfield_gauges"] = ff_rows
    if _current(d / "drift.nc"):
        with _open(d / "drift.nc") as ds:
            out["drift_error_buffer"] = float(ds.attrs.get("buffer_depth_averaged_error", np.nan))
            out["drift_error_fluid"] = float(ds.attrs.get("fluid_depth_averaged_error", np.nan))
            if "note" in ds.attrs:
                out["drift_note"] = str(ds.attrs["note"])
            if "buffer_resident_depth_averaged_error" in ds.attrs:
                out["drift_error_buffer_resident"] = float(ds.attrs["buffer_resident_depth_averaged_error"])
    if _current(d / "sph_diagnostics.nc"):
        with _open(d / "sph_diagnostics.nc") as ds:
            tm = ds["total_mass"].values if "total_mass" in ds else ds["fluid_mass"].values
            out["mass_change"] = float(tm[-1] / tm[0] - 1.0) if tm.size else float("nan")
            out["excluded"] = int(ds["excluded"].values[-1]) if ds.sizes["time"] else 0
            if "n_buffer" in ds and ds.sizes["time"] and ds["n_buffer"].values[0] > 0:
                # the count swings with the wave (particles cross x0 both ways): mean over
                # the last wave period
                tt = ds["time"].values
                fill = buffer_fill(ds["n_buffer"].values)
                T = wave.period if wave is not None else 0.0
                out["buffer_fill_last_period"] = float(fill[tt >= tt[-1] - T].mean())
    return out


def _save_figure(fig, path: Path, lines: list) -> None:
    import matplotlib.pyplot as plt

    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    lines.append(f"wrote {path}")


def _plot_gauges(dirs, out: Path, lines: list) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    series = []
    for d in dirs:
        f = d / "sph_gauges.nc" if _current(d / "sph_gauges.nc") else d / "gauges.nc"
        if _current(f):
            with _open(f) as ds:
                # no records: an SPH stopped while it waited for the wave; no gauge dimension:
                # an SPH with velocity probes only (sph.probes without sph.gauges)
                if ds.sizes["time"] and ds.sizes.get("gauge", 0) and "eta" in ds:
                    series.append((d.name, ds.load()))
    if not series:
        return
    ng = max(s.sizes["gauge"] for _, s in series)
    fig, axes = plt.subplots(ng, 2, figsize=(11, 2.4 * ng), squeeze=False, sharey=True)
    # each panel's title names every run's gauge position and window where runs differ (runs
    # of other scenes side by side: the last run's alone was shown for all)
    where: dict[int, dict[str, list[str]]] = {}
    when: dict[int, list[str]] = {0: [], 1: []}
    for name, ds in series:
        wave = _wave_from_scene(_scene_of(ds))
        a = wave.amplitude if wave is not None else 1.0
        T = wave.period if wave is not None else 1.0
        t = ds["time"].values
        t0, t_end = t[0], t[-1]
        if t0 <= 4 * T and t_end >= 8 * T:
            windows = [(4 * T, 8 * T), (t_end - 4 * T, t_end)]
            titles = ("early", "late")
        else:   # a short record: its two halves (the 4-8 T window would be empty or cut; an SPH
            # that waited for the wave starts its records late)
            mid = t0 + 0.5 * (t_end - t0)
            windows = [(t0, mid), (mid, t_end)]
            titles = ("first half", "second half")
        for g in range(ds.sizes["gauge"]):
            for j, (lo, hi) in enumerate(windows):
                ax = axes[g, j]
                m = (t >= lo) & (t <= hi)
                dot = "." if m.sum() == 1 else None   # a line through one record draws nothing
                ax.plot(t[m], ds["eta"].values[m, g] / a, marker=dot, label=name)
                if "eta_target" in ds and name == series[0][0]:
                    ax.plot(t[m], ds["eta_target"].values[m, g] / a, "k:", marker=dot,
                            label="target" if len(series) == 1 else f"target ({name})")   # the first run's
                ax.set_ylabel("eta / a" if wave is not None else "eta [m]")   # no wave: metres
            where.setdefault(g, {}).setdefault(f"{float(ds['x'].values[g]):.2f} m", []).append(name)
        for j in (0, 1):
            if titles[j] not in when[j]:
                when[j].append(titles[j])
    for g, xs in where.items():
        if len(xs) == 1:
            at = f"x = {next(iter(xs))}"
        else:
            at = "x = " + ", ".join(f"{x} ({', '.join(names)})" for x, names in xs.items())
        for j in (0, 1):
            axes[g, j].set_title(f"{at}, {' / '.join(when[j])}", fontsize=10 if len(xs) == 1 else 8)
    axes[-1, 0].set_xlabel("t [s]")
    axes[-1, 1].set_xlabel("t [s]")
    axes[0, 0].legend(fontsize=7)
    _save_figure(fig, out / "gauges.png", lines)


def _plot_drift(dirs, out: Path, lines: list) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    found = []
    for d in dirs:
        if _current(d / "drift.nc"):
            with _open(d / "drift.nc") as ds:
                # a run too short to measure any particle (report says so) has nothing to draw
                if np.isfinite(ds["drift_buffer"].values).any() or np.isfinite(ds["drift_fluid"].values).any():
                    found.append((d.name, d / "drift.nc"))
    if not found:
        return
    fig, ax = plt.subplots(1, 2, figsize=(9, 4), sharey=True)
    profiles = []
    for name, f in found:
        with _open(f) as ds:
            z = ds["depth_bin"].values
            line, = ax[0].plot(ds["drift_buffer"].values, z, "o-", label=name)
            ax[1].plot(ds["drift_fluid"].values, z, "o-", color=line.get_color(), label=name)
            profiles.append((name, line.get_color(), z, ds["drift_analytic"].values))
    # one analytic profile where every run has the same; else each run's own, in its colour
    # (the last run's alone was drawn as everyone's)
    same = all(p[2].shape == profiles[0][2].shape and np.allclose(p[2], profiles[0][2])
               and np.allclose(p[3], profiles[0][3], equal_nan=True) for p in profiles)
    for a, title in zip(ax, ("buffer zone", "fluid domain")):
        if same:
            a.plot(profiles[0][3], profiles[0][2], "m:", lw=2, label="analytic (eq. 2)")
        else:
            for name, color, z, analytic in profiles:
                a.plot(analytic, z, ":", color=color, lw=2, label=f"{name}: analytic (eq. 2)")
        a.set_title(title)
        a.set_xlabel("drift velocity [m/s]")
    ax[0].set_ylabel("initial z above SWL [m]")
    ax[0].legend(fontsize=7)
    _save_figure(fig, out / "drift.png", lines)


def _plot_displacement(d: Path, out: Path, lines: list) -> None:
    from coupler.output.h5part import read_step, readable_steps

    f = d / "particles.h5part"
    steps = readable_steps(f)[0] if _current(f) else []
    if len(steps) < 2:
        return
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    first = read_step(f, steps[0])
    last = read_step(f, steps[-1])
    x0 = dict(zip(first["id"].tolist(), first["x"].tolist()))
    move = last["type"] != 1
    disp = np.array([last["x"][i] - x0.get(int(last["id"][i]), np.nan) for i in np.flatnonzero(move)])
    fig, ax = plt.subplots(figsize=(11, 3.2))
    sc = ax.scatter(last["x"][move], last["z"][move], c=disp, s=1.5, cmap="coolwarm")
    ax.scatter(last["x"][~move], last["z"][~move], c="0.5", s=0.5)
    fig.colorbar(sc, ax=ax, label="net x displacement [m]")
    ax.set_xlabel("x [m] (SPH frame: from the inlet interface x0, or the left wall)")
    ax.set_ylabel("z above the bed [m]")
    ax.set_aspect("equal")
    ax.set_title(f"{d.name}: t = {last['time']:.2f} s")
    _save_figure(fig, out / f"displacement_{d.name}.png", lines)


def _plot_mass(dirs, out: Path, lines: list) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    found = [(d.name, d / "sph_diagnostics.nc") for d in dirs if _current(d / "sph_diagnostics.nc")]
    if not found:
        return
    fig, ax = plt.subplots(figsize=(7, 3.5))
    for name, f in found:
        with _open(f) as ds:
            ax.plot(ds["time"], ds["fluid_mass"], label=f"{name}: fluid")
            if "total_mass" in ds:
                ax.plot(ds["time"], ds["total_mass"], "--", label=f"{name}: fluid + buffer")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("mass [kg/m]")
    ax.legend(fontsize=7)
    _save_figure(fig, out / "mass.png", lines)


def _plot_history(dirs, rows: list[dict], out: Path, lines: list) -> None:
    """history.png from the per-period histories that run_summary(keep_history=True)
    left in ``rows`` (one per run folder of ``dirs``)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    panels = [(r["run"], g["x"], g["_history"]) for r in rows for g in r.get("gauges", []) if "_history" in g]
    buffers = []
    for d in dirs:
        if _current(d / "sph_diagnostics.nc"):
            with _open(d / "sph_diagnostics.nc") as ds:
                if "n_buffer" in ds and ds.sizes["time"] and ds["n_buffer"].values[0] > 0:
                    buffers.append((d.name, ds["time"].values, buffer_fill(ds["n_buffer"].values)))
    if not panels:
        return
    n = 4 if buffers else 3     # a run without an inlet buffer (far field alone) has no fill panel
    fig, axes = plt.subplots(1, n, figsize=(3.75 * n, 3.6))
    for name, x, h in panels:
        lab = f"{name}, x = {x:.2f} m"
        axes[0].plot(h["t_mid"], 100 * h["amplitude_error"], "o-", ms=3, label=lab)
        axes[1].plot(h["t_mid"], h["phase_error_deg"], "o-", ms=3, label=lab)
        axes[2].plot(h["t_mid"], 1000 * (h["mean_level"] - h["target_mean_level"]), "o-", ms=3, label=lab)
    for name, t, fill in buffers:
        axes[3].plot(t, fill, label=name)
    for ax, yl in zip(axes, ("amplitude error per period [%]", "phase error per period [deg]",
                             "mean level - target [mm]", "buffer particles / initial")):
        ax.set_xlabel("t [s]")
        ax.set_ylabel(yl)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=6)
    _save_figure(fig, out / "history.png", lines)


def _plot_mean_drift(d: Path, out: Path, lines: list, max_periods: int = 5) -> None:
    from coupler.coupled import target_wave
    from coupler.drift import _snapshots
    from coupler.mean_flow import drift_excess, lagrangian_mean_velocity
    from coupler.scene import scene_from_dict

    f, g = d / "particles.h5part", d / "sph_gauges.nc"
    if not (_current(f) and _current(g)):
        return
    with _open(g) as ds:
        scene = _scene_of(ds)
    if not scene.get("sph") or not scene.get("wave"):
        return
    sc = scene_from_dict(scene)
    wave = target_wave(sc)
    raschii_wave = _wave_from_scene(scene)
    start, offset = developed_start(scene, raschii_wave, sph_gauges=True)
    # the developed wave at the inlet interface (x = 0): a far field's travels coupling.inlet_x first
    start += offset / group_velocity(raschii_wave)
    _, times = _snapshots(f)
    if not times.size:   # no snapshot: an SPH stopped while it waited for the wave
        return
    T = raschii_wave.period
    n = min(max_periods, int(np.floor((times[-1] - start) / T + 1e-9)))
    if n < 1:
        return
    try:
        lag = lagrangian_mean_velocity(f, float(times[-1] - n * T), n * T)
    except ValueError:                  # snapshots not on whole periods
        return
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    depth = sc.sph.water_depth
    ex = 1e3 * drift_excess(lag, wave, depth)
    # bins of several particle spacings, so that each holds a steady count
    dx, dz = max(4 * sc.sph.dp, 0.1), max(2 * sc.sph.dp, 0.05)
    xe = np.arange(lag["x"].min(), lag["x"].max() + dx, dx)
    ze = np.arange(0.0, lag["z"].max() + dz, dz)
    s_, _, _ = np.histogram2d(lag["x"], lag["z"], (xe, ze), weights=ex)
    c_, _, _ = np.histogram2d(lag["x"], lag["z"], (xe, ze))
    with np.errstate(invalid="ignore", divide="ignore"):
        m = np.where(c_ >= 3, s_ / c_, np.nan)
    lim = max(float(np.nanpercentile(np.abs(m), 98)), 1e-3) if np.isfinite(m).any() else 1.0
    fig, ax = plt.subplots(figsize=(11, 3.4))
    pc = ax.pcolormesh(xe, ze - depth, m.T, cmap="RdBu_r", vmin=-lim, vmax=lim, shading="flat")
    ax.axvline(0.0, color="k", lw=0.8, ls="--")
    fig.colorbar(pc, ax=ax, label="u_L - (u_SD + U) [mm/s]")
    ax.set_xlabel("x [m] (inlet interface x0 = 0)")
    ax.set_ylabel("z above still water [m]")
    t0 = times[-1] - n * T
    ax.set_title(f"{d.name}: Lagrangian mean velocity beyond Stokes drift + current, {t0:.1f}-{times[-1]:.1f} s")
    _save_figure(fig, out / f"mean_drift_{d.name}.png", lines)


def _cell(value, fmt: str, width: int) -> str:
    """A table cell; '-' where the run has no such quantity (a far field alone has no
    drift, mass or excluded particles)."""
    if value is None or (isinstance(value, float) and not np.isfinite(value)):
        return "-".rjust(width)
    return format(value, fmt).rjust(width)


def _gauge_cells(g: dict) -> str:
    """A gauge's x, amplitude error and phase error, as the table's columns hold them."""
    return (f"{_cell(g['x'], '.2f', 8)} {_cell(g['amplitude_error'], '.3%', 9)} "
            f"{_cell(g['phase_error_deg'], '.2f', 8)}")


def format_table(rows: list[dict]) -> list[str]:
    head = f"{'run':<28} {'gauge x':>8} {'amp err':>9} {'phase':>8} {'drift buf':>10} {'drift fl':>9} " \
           f"{'mass chg':>10} {'excl':>5} {'wall s':>8}"
    lines = [head, "-" * len(head)]
    for r in rows:
        gauges = r.get("gauges") or [{"x": None, "amplitude_error": None, "phase_error_deg": None}]
        for i, g in enumerate(gauges):
            extra = ("", "", "", "", "") if i else (
                _cell(r.get("drift_error_buffer"), ".3f", 10), _cell(r.get("drift_error_fluid"), ".3f", 9),
                _cell(r.get("mass_change"), ".2e", 10), _cell(r.get("excluded"), "d", 5),
                _cell(r.get("wall_time_s"), ".1f", 8))
            lines.append(f"{r['run'] if i == 0 else '':<28} {_gauge_cells(g)} " + " ".join(extra))
        for i, g in enumerate(r.get("farfield_gauges") or []):   # x in the far field's frame
            lines.append(f"{'  its far field' if i == 0 else '':<28} {_gauge_cells(g)}")
    return lines


def _json_safe(value):
    """NaN and infinities as null (strict JSON has no NaN), numpy scalars as numbers."""
    if isinstance(value, dict):
        return {k: _json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_safe(v) for v in value]
    if isinstance(value, (np.floating, float)):
        return float(value) if np.isfinite(value) else None
    if isinstance(value, np.integer):
        return int(value)
    return value


def make_report(dirs: list[Path], out: Path) -> list[str]:
    out.mkdir(parents=True, exist_ok=True)
    lines: list[str] = []
    for d in dirs:
        ended = status_line(d)
        if ended:
            lines.append(f"{d}: {ended}")
        broken = unreadable_outputs(d)
        if broken:
            lines.append(f"{d}: ignored {', '.join(broken)}: not readable (empty or truncated)")
        damaged = damaged_particles(d)
        if damaged:
            lines.append(f"{d}: {damaged}")
        if (d / "run_info.json").exists() and not _run_info_ok(d):
            lines.append(f"{d}: ignored run_info.json: not readable JSON")
        stale = stale_outputs(d)
        if stale:
            lines.append(f"{d}: ignored {', '.join(stale)}: written by another scene than the last run's "
                         "(run_info.json)")
    rows = [run_summary(d, keep_history=True) for d in dirs]
    for d, r in zip(dirs, rows):
        if "drift_note" in r:
            lines.append(f"{d}: no drift: {r['drift_note']}")
        for g in r.get("gauges", []):
            if "note" in g:
                lines.append(f"{d}: no gauge error: {g['note']}")
        for g in r.get("farfield_gauges", []):
            if "note" in g:
                lines.append(f"{d}: no far-field gauge error: {g['note']}")
    _plot_gauges(dirs, out, lines)
    _plot_drift(dirs, out, lines)
    for d in dirs:
        _plot_displacement(d, out, lines)
        _plot_mean_drift(d, out, lines)
    _plot_mass(dirs, out, lines)
    _plot_history(dirs, rows, out, lines)
    for r in rows:
        for g in r.get("gauges", []):
            g.pop("_history", None)
    (out / "summary.json").write_text(json.dumps(_json_safe(rows), indent=2, allow_nan=False))
    lines.append(f"wrote {out / 'summary.json'}")
    return format_table(rows) + lines
