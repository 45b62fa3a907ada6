"""coupler.drift against particle paths whose Lagrangian mean velocity is known."""
import h5py
import numpy as np
import pytest

from coupler.drift import depth_averaged_error, measure_drift
from coupler.output import H5PartWriter
from potential_flow.waves import make_wave

WAVE = make_wave("stokes2", 0.08, 1.0, period=2.0)


def write_paths(path, interval, duration, drift_of_z, final=None):
    """Particles on a lattice (x in [-0.3, 2], z in [0.05, 0.95] above the bed) moving on
    ellipses of the wave's period around a centre that drifts at drift_of_z(z - h);
    ``final``: one more snapshot at that time (a run's last state at run.duration)."""
    xs, zs = np.meshgrid(np.arange(-0.3, 2.0, 0.1), np.arange(0.05, 1.0, 0.1), indexing="ij")
    x0, z0 = xs.ravel(), zs.ravel()
    n = x0.size
    w = H5PartWriter(path)
    ud = drift_of_z(z0 - 1.0)
    om = WAVE.omega
    for t in list(np.arange(0.0, duration + 1e-9, interval)) + ([final] if final is not None else []):
        x = x0 + ud * t + 0.03 * np.sin(om * t - WAVE.k * x0)
        z = z0 + 0.02 * np.cos(om * t - WAVE.k * x0)
        pos = np.column_stack([x, z])
        w.write(float(t), pos, np.zeros_like(pos), np.full(n, 1000.0), np.zeros(n), np.arange(n),
                np.where(x0 < 0, 2, 0).astype(np.int8))


def test_drift_of_known_paths_equals_the_imposed_profile(tmp_path):
    path = tmp_path / "p.h5part"
    write_paths(path, 0.5, 16.0, WAVE.stokes_drift)
    d = measure_drift(path, WAVE, x0=0.0, water_depth=1.0, ramp_time=2.0, x_end=10.0)
    for region in ("buffer", "fluid"):
        m = d[f"count_{region}"] > 0
        # bin means of u_SD at the particles' depths against u_SD at the bin centres
        np.testing.assert_allclose(d[f"drift_{region}"][m], d["drift_analytic"][m], rtol=0.02)
        assert abs(depth_averaged_error(d, region)) < 0.01


def test_return_current_enters_the_reference(tmp_path):
    """A far-field source carries the flume's return current U: particles drift at u_SD + U."""
    zmf = WAVE.zero_mass_flux(keep="period")
    path = tmp_path / "p.h5part"
    write_paths(path, 0.5, 16.0, lambda z: zmf.stokes_drift(z) + zmf.current)
    d = measure_drift(path, zmf, x0=0.0, water_depth=1.0, ramp_time=2.0, x_end=10.0)
    assert abs(depth_averaged_error(d, "buffer")) < 0.02


def test_snapshots_that_miss_whole_periods_give_nan_not_a_biased_drift(tmp_path):
    path = tmp_path / "p.h5part"
    write_paths(path, 1.3, 15.6, WAVE.stokes_drift)     # no snapshot at 15.6 - 2 n
    d = measure_drift(path, WAVE, x0=0.0, water_depth=1.0, ramp_time=2.0, x_end=10.0)
    assert np.isnan(depth_averaged_error(d, "buffer")) and np.isnan(depth_averaged_error(d, "fluid"))


def test_buffer_particles_that_became_fluid_are_told_apart(tmp_path):
    """Buffer particles that cross x0 (here those starting within 0.15 m of it) turn FLUID
    and drift three times faster: the 'buffer' bins mix both, 'buffer_resident' keeps the
    ones whose path was the inlet's kinematics all along."""
    xs, zs = np.meshgrid(np.arange(-0.3, 2.0, 0.1), np.arange(0.05, 1.0, 0.1), indexing="ij")
    x0, z0 = xs.ravel(), zs.ravel()
    n = x0.size
    crossing = (x0 < 0) & (x0 > -0.15)
    ud = WAVE.stokes_drift(z0 - 1.0) * np.where(crossing, 3.0, 1.0)
    path = tmp_path / "p.h5part"
    w = H5PartWriter(path)
    for t in np.arange(0.0, 16.0 + 1e-9, 0.5):
        x = x0 + ud * t + 0.03 * np.sin(WAVE.omega * t - WAVE.k * x0)
        z = z0 + 0.02 * np.cos(WAVE.omega * t - WAVE.k * x0)
        kind = np.where(x0 < 0, 2, 0)
        kind[crossing & (t > 8.0)] = 0
        pos = np.column_stack([x, z])
        w.write(float(t), pos, np.zeros_like(pos), np.full(n, 1000.0), np.zeros(n), np.arange(n),
                kind.astype(np.int8))
    d = measure_drift(path, WAVE, x0=0.0, water_depth=1.0, ramp_time=2.0, x_end=10.0)
    assert abs(depth_averaged_error(d, "buffer_resident")) < 0.01
    assert depth_averaged_error(d, "buffer") > 0.5            # (2 x 1 + 3) / 3 - 1 = 0.67
    assert d["count_buffer_resident"].sum() == (x0 < -0.15).sum()


@pytest.mark.parametrize("interval, divides", [(0.5, True), (0.4, True), (1.3, False), (2.0 / 3.0 + 1e-4, False),
                                               (0.3, False)])
def test_the_snapshot_rule_predicts_whether_the_drift_is_measured(tmp_path, interval, divides):
    """snapshot_interval_problem (the advice line and drift.nc's note) against what
    measure_drift gets from snapshots every ``interval`` (T = 2 s, 16 s): an interval that
    divides T measures every particle; one that does not measures none, or, by luck, those
    whose t1 = t2 - n T lands on a snapshot (0.3 s here: t2 = 15.9 s and every particle's
    n = 6, 15.9 - 12 = 13 x 0.3), so it is flagged too."""
    from coupler.drift import snapshot_interval_problem

    path = tmp_path / "p.h5part"
    write_paths(path, interval, 16.0, WAVE.stokes_drift)
    d = measure_drift(path, WAVE, x0=0.0, water_depth=1.0, ramp_time=2.0, x_end=10.0)
    problem = snapshot_interval_problem(interval, WAVE.period, 16.0)
    assert (problem is None) == divides, (interval, problem)
    finite = np.isfinite(depth_averaged_error(d, "fluid"))
    if divides:
        assert finite and d["count_fluid"].sum() == 200
    elif interval != 0.3:
        assert not finite
        assert f"every {interval:g} s do not divide the wave period T = 2 s" in problem


def test_a_wave_scene_whose_snapshots_miss_the_period_gets_advice():
    from coupler.build import advice
    from coupler.scene import load_scene
    from pathlib import Path

    scene = Path(__file__).resolve().parents[2] / "configs" / "stokes2_deep.toml"
    assert not any("do not divide the wave period" in a for a in advice(load_scene(scene)))
    lines = advice(load_scene(scene, ["sph.output_interval=0.5"]))
    assert any("snapshots every 0.5 s do not divide the wave period T = 1.128226899 s" in a for a in lines)


def test_report_says_why_the_drift_is_missing(tmp_path):
    from coupler.drift import snapshot_interval_problem, write_drift
    from coupler.report import make_report

    path = tmp_path / "p.h5part"
    write_paths(path, 1.3, 15.6, WAVE.stokes_drift)
    d = measure_drift(path, WAVE, x0=0.0, water_depth=1.0, ramp_time=2.0, x_end=10.0)
    write_drift(tmp_path / "drift.nc", d, {}, note=snapshot_interval_problem(1.3, WAVE.period, 15.6))
    lines = make_report([tmp_path], tmp_path / "fig")
    assert any(line.startswith(f"{tmp_path}: no drift: particle snapshots every 1.3 s do not divide") for line in lines)


def test_the_final_snapshot_off_the_grid_is_not_t2(tmp_path):
    """A run writes its last state at run.duration (15.8 s here, off the 0.5 s grid): from
    there no t2 - n T has a snapshot. With the interval given, t2 is the last snapshot on
    the grid (15.5 s) and every particle is measured."""
    path = tmp_path / "p.h5part"
    write_paths(path, 0.5, 15.5, WAVE.stokes_drift, final=15.8)
    blind = measure_drift(path, WAVE, x0=0.0, water_depth=1.0, ramp_time=2.0, x_end=10.0)
    assert np.isnan(depth_averaged_error(blind, "fluid"))
    d = measure_drift(path, WAVE, x0=0.0, water_depth=1.0, ramp_time=2.0, x_end=10.0, interval=0.5)
    assert d["t2"] == 15.5 and d["count_fluid"].sum() == 200
    assert abs(depth_averaged_error(d, "fluid")) < 0.01


def test_a_first_snapshot_off_the_grid_does_not_move_it(tmp_path):
    """An SPH that waited for the wave writes its first snapshot at its start (3.25 s), then
    on the schedule's grid k x 0.5 s from t = 0: the grid is not counted from the start
    (which left only the first snapshot on it, t2 = 3.25 s, in the main job)."""
    from coupler.output import H5PartWriter

    src = tmp_path / "p.h5part"
    write_paths(src, 0.25, 15.5, WAVE.stokes_drift, final=15.8)
    with h5py.File(src) as f:
        keep = [k for k in f if k.startswith("Step#") and (f[k].attrs["TimeValue"] == 3.25 or
                (f[k].attrs["TimeValue"] > 3.25 and f[k].attrs["TimeValue"] % 0.5 < 1e-9)
                or f[k].attrs["TimeValue"] == 15.8)]
        steps = sorted(keep, key=lambda k: f[k].attrs["TimeValue"])
        dst = tmp_path / "q.h5part"
        w = H5PartWriter(dst)
        for k in steps:
            g = f[k]
            pos = np.column_stack([g["x"][()], g["z"][()]])
            w.write(float(g.attrs["TimeValue"]), pos, pos * 0, g["rho"][()], g["p"][()], g["id"][()], g["type"][()])
    d = measure_drift(dst, WAVE, x0=0.0, water_depth=1.0, ramp_time=4.0, x_end=10.0, interval=0.5)
    assert d["t2"] == 15.5 and d["count_fluid"].sum() > 0
    assert abs(depth_averaged_error(d, "fluid")) < 0.01


def test_a_run_too_short_to_measure_says_so(tmp_path):
    """Snapshots on the period's grid, but the run ends before a whole period has passed any
    particle after the ramp: drift.nc is all NaN and now says why (review, session 29)."""
    from coupler.drift import write_drift
    from coupler.report import make_report

    path = tmp_path / "p.h5part"
    write_paths(path, 0.5, 3.0, WAVE.stokes_drift)
    d = measure_drift(path, WAVE, x0=0.0, water_depth=1.0, ramp_time=2.0, x_end=10.0, interval=0.5)
    assert d["count_fluid"].sum() == 0 and d["count_buffer"].sum() == 0
    write_drift(tmp_path / "drift.nc", d, {})
    lines = make_report([tmp_path], tmp_path / "fig")
    assert any(line.startswith(f"{tmp_path}: no drift: no particle was measured") for line in lines), lines
    write_paths(tmp_path / "q.h5part", 0.5, 15.5, WAVE.stokes_drift)
    full = measure_drift(tmp_path / "q.h5part", WAVE, x0=0.0, water_depth=1.0, ramp_time=2.0, x_end=10.0,
                         interval=0.5)
    write_drift(tmp_path / "full.nc", full, {})
    import xarray as xr

    with xr.open_dataset(tmp_path / "full.nc", engine="h5netcdf") as ds:
        assert "note" not in ds.attrs and ds.attrs["t2_units"] == "s"


@pytest.mark.parametrize("times", [(3.25, 3.4), (3.25,), (3.25, 3.5, 3.6)])
def test_a_record_without_a_window_measures_nothing(tmp_path, times):
    """An SPH that waited for the wave (first snapshot at its start, 3.25 s) and ended before
    a whole period on the 0.5 s grid: NaN bins and zero counts, drift.nc noting why (it
    raised IndexError, no snapshot on the grid, and the run exited 1)."""
    import xarray as xr

    from coupler.drift import write_drift

    path = tmp_path / "p.h5part"
    w = H5PartWriter(path)
    pos = np.column_stack([np.linspace(-0.3, 2.0, 30), np.full(30, 0.5)])
    for t in times:
        w.write(float(t), pos, np.zeros_like(pos), np.full(30, 1000.0), np.zeros(30), np.arange(30),
                np.where(pos[:, 0] < 0, 2, 0).astype(np.int8))
    d = measure_drift(path, WAVE, x0=0.0, water_depth=1.0, ramp_time=3.0, x_end=10.0, interval=0.5)
    for name in ("buffer", "fluid", "buffer_resident"):
        assert np.all(np.isnan(d[f"drift_{name}"])) and d[f"count_{name}"].sum() == 0
    np.testing.assert_allclose(d["drift_analytic"], WAVE.stokes_drift(d["depth_bin"]))
    write_drift(tmp_path / "drift.nc", d, {})
    with xr.open_dataset(tmp_path / "drift.nc", engine="h5netcdf") as ds:
        assert "no particle was measured" in ds.attrs["note"] and ds.sizes["depth_bin"] == 10
