"""coupler.mean_flow against a synthetic snapshot file whose mean current is known."""
import numpy as np
import pytest

from coupler.mean_flow import mean_current_profile, return_current
from coupler.output.h5part import H5PartWriter
from sph.particles import BOUNDARY, FLUID

T = 2.0


def write_snapshots(path, t_end=20.0, dt=0.5):
    """Particles on a 0.02 m lattice below z = 0.9 m; u = U(z) + 0.3 cos(omega t) with
    U(z) = -0.01 + 0.02 z (m/s), plus a wall row moving at 5 m/s that must be ignored."""
    xs, zs = np.meshgrid(np.arange(0.01, 4.0, 0.02), np.arange(0.01, 0.9, 0.02), indexing="ij")
    x, z = xs.ravel(), zs.ravel()
    wall = np.arange(0.0, 4.0, 0.02)
    pos = np.concatenate([np.stack([x, z], 1), np.stack([wall, np.full(wall.size, 0.3)], 1)])
    kind = np.concatenate([np.full(x.size, FLUID), np.full(wall.size, BOUNDARY)])
    w = H5PartWriter(path)
    for t in np.arange(0.0, t_end + 1e-9, dt):
        u = np.concatenate([-0.01 + 0.02 * z + 0.3 * np.cos(2 * np.pi * t / T), np.full(wall.size, 5.0)])
        vel = np.stack([u, np.zeros_like(u)], 1)
        w.write(t, pos, vel, np.full(u.size, 1000.0), np.zeros(u.size), np.arange(u.size), kind)


def test_window_means_recover_the_current_profile(tmp_path):
    f = tmp_path / "particles.h5part"
    write_snapshots(f)
    out = mean_current_profile(f, (1.0, 3.0), z_top=0.8, period=T, t_start=2.0, periods_per_window=2,
                               n_bins=4)
    # windows [2, 6), [6, 10), [10, 14), [14, 18); [18, 20] is incomplete and left out
    np.testing.assert_allclose(out["t_mid"], [4.0, 8.0, 12.0, 16.0])
    np.testing.assert_allclose(out["z"], [0.1, 0.3, 0.5, 0.7])
    # the oscillation cancels over whole periods sampled at T/4; the profile is linear in z,
    # so each bin's mean is its centre's value
    np.testing.assert_allclose(out["u"], np.broadcast_to(-0.01 + 0.02 * out["z"], (4, 4)), atol=1e-12)


def test_bad_arguments_name_themselves(tmp_path):
    with pytest.raises(ValueError, match="x_range"):
        mean_current_profile(tmp_path / "none.h5part", (3.0, 1.0), 0.8, T, 0.0)


def test_return_current_is_second_order_stokes_flux():
    """-M / h against the second-order flux g a^2 / (2 c) (independent closed form)."""
    from potential_flow.waves import make_wave

    w = make_wave("stokes2", 0.08, 1.0, period=2.0)
    expected = -9.81 * 0.04 ** 2 / (2 * w.c * 1.0)
    assert return_current(w) == pytest.approx(expected, rel=0.03)


def test_long_run_benchmark_refuses_a_folder_without_sph_outputs(tmp_path, capsys, benchmark_script):
    """benchmarks/long_run.py: a folder that is not an SPH run, or a window < 1, exits 2
    naming what is wrong, before any reading."""
    mod = benchmark_script("long_run")
    with pytest.raises(SystemExit) as e:
        mod.main([str(tmp_path)])
    assert e.value.code == 2 and "sph_gauges.nc" in capsys.readouterr().err
    with pytest.raises(SystemExit) as e:
        mod.main([str(tmp_path), "--window", "0"])
    assert e.value.code == 2 and "--window 0" in capsys.readouterr().err


def write_orbits(path, wave, cell, duration=12.0, dt=0.5, depth=1.0):
    """Particles on ellipses of the wave's period (whole periods sampled at T/4) whose
    centres move at u_SD(z) + U + cell(x, z): a known Lagrangian mean velocity."""
    from sph.particles import BUFFER

    xs, zs = np.meshgrid(np.arange(-0.5, 6.0, 0.05), np.arange(0.025, 0.95, 0.05), indexing="ij")
    xc, zc = xs.ravel(), zs.ravel()
    ud = wave.stokes_drift(zc - depth) + wave.current + cell(xc, zc - depth)
    n = xc.size
    w = H5PartWriter(path)
    for t in np.arange(0.0, duration + 1e-9, dt):
        ph = 2 * np.pi * t / T - wave.k * xc
        pos = np.column_stack([xc + ud * t + 0.03 * np.sin(ph), zc + 0.02 * np.cos(ph)])
        w.write(float(t), pos, np.zeros_like(pos), np.full(n, 1000.0), np.zeros(n), np.arange(n),
                np.where(xc < 0, BUFFER, FLUID).astype(np.int8))


def test_lagrangian_excess_finds_a_circulation_cell_near_the_inlet(tmp_path):
    """A cell of +-0.02 m/s in the first metre (upper half forward, lower half back) on
    top of the Stokes drift and return current of the closed flume: recovered near the
    inlet, zero beyond it and in the buffer, to the drift the paths move through."""
    from coupler.mean_flow import drift_excess, lagrangian_mean_velocity, layer_means
    from potential_flow.waves import make_wave

    wave = make_wave("stokes2", 0.08, 1.0, period=2.0).zero_mass_flux()
    assert wave.current < 0

    def cell(x, z):
        return np.where((x >= 0) & (x < 1.0), np.where(z >= -0.5, 0.02, -0.02), 0.0)

    path = tmp_path / "p.h5part"
    write_orbits(path, wave, cell)
    lag = lagrangian_mean_velocity(path, 2.0, 5 * T)
    ex = drift_excess(lag, wave, 1.0)
    near = layer_means(lag, ex, (0.2, 0.8), 1.0, -0.5, -0.06)
    far = layer_means(lag, ex, (2.0, 5.0), 1.0, -0.5, -0.06)
    buf = layer_means(lag, ex, (-0.5, -0.15), 1.0, -0.5, -0.06)  # clear of the cell's backflow
    # a centre crosses at most ~0.1 m of u_SD's range in a window: |error| << 1 mm/s
    np.testing.assert_allclose(near, (0.02, -0.02), atol=5e-4)
    np.testing.assert_allclose(far, (0.0, 0.0), atol=5e-4)
    np.testing.assert_allclose(buf, (0.0, 0.0), atol=5e-4)
    with pytest.raises(ValueError, match="no snapshots"):
        lagrangian_mean_velocity(path, 2.25, 4.0)


def test_report_draws_the_mean_drift_map(tmp_path):
    """wavecouple report: mean_drift_<run>.png from a run folder whose particle paths
    hold a known cell (the numbers themselves are tested above)."""
    import json

    import xarray as xr

    from coupler.report import _plot_mean_drift
    from potential_flow.waves import make_wave

    scene = {"run": {"duration": 12.0, "output_interval": 0.5},
             "wave": {"theory": "stokes2", "height": 0.08, "period": 2.0, "depth": 1.0},
             "sph": {"inlet": "uw", "dp": 0.05, "tank_length": 6.0, "tank_height": 1.4, "water_depth": 1.0,
                     "damping_length": 1.0, "buffer_width": 0.5, "ramp_periods": 1.0,
                     "analytic_frame": "zero_mass_flux"}}
    run = tmp_path / "cell"
    run.mkdir()
    xr.Dataset({"eta": (("time", "gauge"), np.zeros((2, 1)))},
               coords={"time": [0.0, 12.0], "x": ("gauge", [2.0])},
               attrs={"scene": json.dumps(scene)}).to_netcdf(run / "sph_gauges.nc", engine="h5netcdf")
    wave = make_wave("stokes2", 0.08, 1.0, period=2.0).zero_mass_flux()
    write_orbits(run / "particles.h5part", wave, lambda x, z: np.where((x >= 0) & (x < 1), 0.01, 0.0))
    lines = []
    _plot_mean_drift(run, tmp_path, lines)
    assert (tmp_path / "mean_drift_cell.png").exists() and lines
    # a run too short for one developed period draws nothing
    scene["run"]["duration"] = 1.0
    lines = []
    short = tmp_path / "short"
    short.mkdir()
    xr.Dataset(attrs={"scene": json.dumps(scene)}).to_netcdf(short / "sph_gauges.nc", engine="h5netcdf")
    write_orbits(short / "particles.h5part", wave, lambda x, z: 0.0 * x, duration=1.0)
    _plot_mean_drift(short, tmp_path, lines)
    assert not lines


def test_report_mean_drift_window_starts_when_the_developed_wave_reaches_a_coupled_inlet(tmp_path, monkeypatch):
    """A far field feeding the SPH inlet 13 m into its tank: the developed wave reaches the
    inlet at (2 + 0.5) T + 13 m / c_g = 11.9 s, not at 5 s. A 12 s run has no developed period
    there and draws no map (it drew one over 5-9 s, the still tank before the wave), and a 16 s
    run averages over 12-16 s."""
    import json

    import xarray as xr

    import coupler.mean_flow
    from coupler.report import _plot_mean_drift
    from potential_flow.waves import make_wave

    windows = []
    lmv = coupler.mean_flow.lagrangian_mean_velocity
    monkeypatch.setattr(coupler.mean_flow, "lagrangian_mean_velocity",
                        lambda f, t0, span: (windows.append((t0, t0 + span)), lmv(f, t0, span))[1])
    scene = {"run": {"duration": 16.0, "output_interval": 0.5},
             "wave": {"theory": "stokes2", "height": 0.08, "period": 2.0, "depth": 1.0},
             "farfield": {"ramp_periods": 2.0},
             "coupling": {"transport": "inprocess", "inlet_x": 13.0},
             "sph": {"inlet": "uw", "dp": 0.05, "tank_length": 6.0, "tank_height": 1.4, "water_depth": 1.0,
                     "damping_length": 1.0, "buffer_width": 0.5, "analytic_frame": "zero_mass_flux"}}
    wave = make_wave("stokes2", 0.08, 1.0, period=2.0).zero_mass_flux()
    for duration, window in ((12.0, None), (16.0, (12.0, 16.0))):
        run = tmp_path / f"coupled{duration:g}"
        run.mkdir()
        scene["run"]["duration"] = duration
        xr.Dataset({"eta": (("time", "gauge"), np.zeros((2, 1)))},
                   coords={"time": [0.0, duration], "x": ("gauge", [2.0])},
                   attrs={"scene": json.dumps(scene)}).to_netcdf(run / "sph_gauges.nc", engine="h5netcdf")
        write_orbits(run / "particles.h5part", wave, lambda x, z: 0.0 * x, duration=duration)
        lines, windows[:] = [], []
        _plot_mean_drift(run, tmp_path, lines)
        drawn = (tmp_path / f"mean_drift_{run.name}.png").exists()
        if window is None:
            assert not lines and not drawn and not windows
        else:
            assert lines and drawn and windows == [pytest.approx(window)]
