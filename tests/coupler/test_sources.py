"""Kinematics sources: analytic, kinematics.nc file, in-process far field, received frames."""
from __future__ import annotations

import numpy as np
import pytest
import raschii
import xarray as xr

from coupler.interface import InletKinematics, InterfaceFrame, InterfaceGrid
from coupler.sources import AnalyticSource, FileSource, InProcessSource, ReceivedSource, write_kinematics
from potential_flow.waves import make_wave

WAVE = make_wave("stokes2", 0.08, 1.0, period=2.0)
REF = raschii.StokesWave(height=0.08, depth=1.0, period=2.0, N=2)
GRID = InterfaceGrid.for_buffer(1.0, 2.0, 0.25, depth=1.0, crest=0.08, n_levels=12)


def test_analytic_frame_against_raschii():
    f = AnalyticSource(WAVE, GRID, 0.05).frame(0.3)
    eta = REF.surface_elevation(GRID.x, 0.3, include_depth=False)
    np.testing.assert_allclose(f.eta, eta, rtol=1e-12)
    X, Z = GRID.nodes()
    uv = REF.velocity(X.ravel(), Z.ravel() + 1.0, 0.3, all_points_wet=True)
    wet = ~f.dummy
    assert f.dummy.any() and wet.any()
    np.testing.assert_allclose(f.u[wet], uv[:, 0].reshape(X.shape)[wet], rtol=1e-12)
    np.testing.assert_allclose(f.w[wet], uv[:, 1].reshape(X.shape)[wet], rtol=1e-12, atol=1e-15)
    assert np.all(np.isnan(f.u[f.dummy])) and np.all(np.isnan(f.w[f.dummy]))
    us = REF.velocity(GRID.x, eta + 1.0, 0.3, all_points_wet=True)
    np.testing.assert_allclose(f.u_surf, us[:, 0], rtol=1e-12)


def test_analytic_ramp():
    src = AnalyticSource(WAVE, GRID, 0.05, ramp=2.0)
    f0, f1, full = src.frame(0.0), src.frame(1.0), AnalyticSource(WAVE, GRID, 0.05).frame(1.0)
    assert np.all(f0.eta == 0) and np.all(f0.u_surf == 0)
    np.testing.assert_allclose(f1.eta, 0.5 * full.eta, rtol=1e-12)
    X, Z = GRID.nodes()
    uv = REF.velocity(X.ravel(), Z.ravel() + 1.0, 1.0, all_points_wet=True)[:, 0].reshape(X.shape)
    wet = ~f1.dummy
    np.testing.assert_allclose(f1.u[wet], 0.5 * uv[wet], rtol=1e-12)
    np.testing.assert_array_equal(f1.dummy, GRID.dummy_mask(0.5 * full.eta))
    np.testing.assert_array_equal(src.frame(2.5).u, AnalyticSource(WAVE, GRID, 0.05).frame(2.5).u)


def _write_nc_by_hand(path, times, with_surface=True):
    """kinematics.nc written with plain xarray (independent of write_kinematics)."""
    src = AnalyticSource(WAVE, GRID, 0.1)
    fr = [src.frame(t) for t in times]
    data = {"eta": (("time", "x"), np.stack([f.eta for f in fr])),
            # store u as (time, z, x): FileSource must transpose
            "u": (("time", "z", "x"), np.stack([f.u.T for f in fr])),
            "w": (("time", "x", "z"), np.stack([np.nan_to_num(f.w, nan=-999.0) for f in fr]))}
    if with_surface:
        data["u_surf"] = (("time", "x"), np.stack([f.u_surf for f in fr]))
        data["w_surf"] = (("time", "x"), np.stack([f.w_surf for f in fr]))
    xr.Dataset(data, coords={"time": times, "x": GRID.x, "z": GRID.z}).to_netcdf(path, engine="h5netcdf")
    return fr


def test_file_source_round_trip(tmp_path):
    times = np.round(np.arange(0.0, 1.0 + 1e-9, 0.1), 12)
    path = tmp_path / "kinematics.nc"
    frames = _write_nc_by_hand(path, times)
    with FileSource(path) as fs:
        assert fs.interval == pytest.approx(0.1) and fs.t0 == 0.0 and fs.t_end == pytest.approx(1.0)
        np.testing.assert_array_equal(fs.grid.z, GRID.z)
        for t, ref in zip(times, frames):
            f = fs.frame(t)
            for k in ("eta", "u", "w", "u_surf", "w_surf"):
                np.testing.assert_array_equal(getattr(f, k), getattr(ref, k))   # NaN == NaN here
        with pytest.raises(ValueError, match=r"t=1\.1 is past the last record t=1\.0"):
            fs.frame(1.1)
        with pytest.raises(ValueError, match="not a record time"):
            fs.frame(0.55)
        # the inlet sees the same kinematics as from the analytic source
        a = InletKinematics(AnalyticSource(WAVE, GRID, 0.1), time_interpolation="hermite", x0_offset=1.0)
        b = InletKinematics(fs, time_interpolation="hermite", x0_offset=1.0)
        xs, zs = np.array([0.1, 0.6]), np.array([0.5, 1.03])
        for t in (0.35, 0.9, 1.0):
            np.testing.assert_allclose(b.velocity(xs, zs, t), a.velocity(xs, zs, t), rtol=1e-12)
        with pytest.raises(ValueError, match="past the last record"):
            b.velocity(xs, zs, 1.04)


def test_file_source_without_surface_values_and_writer(tmp_path):
    times = np.array([0.0, 0.1, 0.2])
    frames = _write_nc_by_hand(tmp_path / "a.nc", times, with_surface=False)
    with FileSource(tmp_path / "a.nc") as fs:
        f = fs.frame(0.1)
        # estimated by extrapolating the top two wet nodes to eta: close to the true value
        np.testing.assert_allclose(f.u_surf, frames[1].u_surf, rtol=0.05)
        assert np.all(np.isfinite(f.filled("surface").u))
    write_kinematics(tmp_path / "b.nc", frames, attrs={"source": "test"})
    ds = xr.open_dataset(tmp_path / "b.nc", engine="h5netcdf")
    assert ds["u"].dims == ("time", "z", "x") and ds["u"].attrs["units"] == "m s-1" and ds.attrs["source"] == "test"
    assert all("units" in ds[k].attrs and "long_name" in ds[k].attrs for k in ds.variables)
    ds.close()
    with FileSource(tmp_path / "b.nc") as fs:
        np.testing.assert_array_equal(fs.frame(0.2).w_surf, frames[2].w_surf)


def test_file_source_uneven_records(tmp_path):
    times = np.array([0.0, 0.1, 0.25, 0.3])
    _write_nc_by_hand(tmp_path / "k.nc", times)
    ana = AnalyticSource(WAVE, GRID, 0.05)
    xs, zs = np.array([0.2, 0.8]), np.array([0.99, 1.01])
    with FileSource(tmp_path / "k.nc") as fs:
        ik = InletKinematics(fs, time_interpolation="linear", x0_offset=1.0)
        u = ik.velocity(xs, zs, 0.2)[0]
    at = {t: InletKinematics(ana, x0_offset=1.0).velocity(xs, zs, t)[0] for t in (0.1, 0.25)}
    np.testing.assert_allclose(u, at[0.1] / 3 + 2 * at[0.25] / 3, rtol=1e-12)


class WaveModel:
    """A stand-in far field: the target wave, stepped in time; surface values above eta."""

    def __init__(self, dt):
        self.time, self.dt, self.steps = 0.0, dt, 0

    def time_step(self, dt):
        self.time += dt
        self.steps += 1

    def eta_at(self, x):
        return REF.surface_elevation(np.asarray(x), self.time, include_depth=False)

    def velocity_at(self, x, z):
        zc = np.minimum(z, self.eta_at(x))
        uv = REF.velocity(np.asarray(x), zc + 1.0, self.time, all_points_wet=True)
        return uv[:, 0], uv[:, 1]


def test_in_process_source_steps_the_model():
    model = WaveModel(dt=0.025)
    src = InProcessSource(model, GRID, interval=0.05)
    ana = AnalyticSource(WAVE, GRID, 0.05)
    ik = InletKinematics(src, time_interpolation="linear")
    ik.velocity(np.array([1.2]), np.array([0.9]), 0.12)
    assert model.time == pytest.approx(0.15) and model.steps == 6     # frames 0.10 and 0.15 needed
    f, r = src.frame(0.2), ana.frame(0.2)
    np.testing.assert_allclose(f.eta, r.eta, atol=1e-12)
    np.testing.assert_allclose(f.u[~r.dummy], r.u[~r.dummy], atol=1e-12)
    np.testing.assert_array_equal(f.dummy, r.dummy)
    np.testing.assert_allclose(f.u_surf, r.u_surf, atol=1e-12)
    with pytest.raises(ValueError, match="before the far-field model's time"):
        src.frame(0.1)


def test_received_source_from_messages():
    ana = AnalyticSource(WAVE, GRID, 0.05)
    wire = [ana.frame(n * 0.05).to_message() for n in range(6)]

    class ListSource(ReceivedSource):   # what an MPI source does with comm.Recv
        def receive(self):
            return InterfaceFrame.from_message(wire.pop(0), self.grid.x, self.grid.z)

    ik = InletKinematics(ListSource(GRID, 0.05), time_interpolation="hermite")
    ref = InletKinematics(ana, time_interpolation="hermite")
    xs, zs = np.array([0.3, 0.7]), np.array([0.95, 1.02])
    np.testing.assert_allclose(ik.velocity(xs, zs, 0.13), ref.velocity(xs, zs, 0.13), rtol=1e-13)
    np.testing.assert_allclose(ik.eta(xs, 0.13), ref.eta(xs, 0.13), rtol=1e-13)
