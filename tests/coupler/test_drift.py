"""coupler.drift against particle paths whose Lagrangian mean velocity is known."""
import numpy as np
import pytest

from coupler.drift import depth_averaged_error, measure_drift
from coupler.output import H5PartWriter
from potential_flow.waves import make_wave

WAVE = make_wave("stokes2", 0.08, 1.0, period=2.0)


def write_paths(path, interval, duration, drift_of_z):
    """Particles on a lattice (x in [-0.3, 2], z in [0.05, 0.95] above the bed) moving on
    ellipses of the wave's period around a centre that drifts at drift_of_z(z - h)."""
    xs, zs = np.meshgrid(np.arange(-0.3, 2.0, 0.1), np.arange(0.05, 1.0, 0.1), indexing="ij")
    x0, z0 = xs.ravel(), zs.ravel()
    n = x0.size
    w = H5PartWriter(path)
    ud = drift_of_z(z0 - 1.0)
    om = WAVE.omega
    for t in np.arange(0.0, duration + 1e-9, interval):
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
