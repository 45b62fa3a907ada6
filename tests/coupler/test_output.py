"""Output files: readable by xarray after every record, CF attributes, H5Part layout."""
from __future__ import annotations

import h5py
import numpy as np
import xarray as xr

from coupler.output import H5PartWriter, TimeSeriesFile
from coupler.output.h5part import count_steps, read_step


def test_timeseries_file_is_readable_after_each_record(tmp_path, monkeypatch):
    import coupler.output.netcdf as nc

    monkeypatch.setattr(nc, "FLUSH_SECONDS", 0.0)  # every record goes to disk at once
    x = np.linspace(0, 1, 5)
    f = TimeSeriesFile(tmp_path / "a.nc", coords={"x": x}, series={"eta": ("x",), "dt": ()},
                       static={"h": (("x",), np.ones(5))}, attrs={"scene": "{}"})
    for n in range(3):
        f.append(0.1 * n, eta=np.full(5, n), dt=0.01)
        with xr.open_dataset(tmp_path / "a.nc", engine="h5netcdf") as ds:
            assert ds.sizes["time"] == n + 1
            np.testing.assert_array_equal(ds["eta"].values[-1], n)
            assert ds["time"].attrs["units"] == "s" and ds["time"].attrs["axis"] == "T"
            assert ds["eta"].attrs["units"] == "m" and "long_name" in ds["eta"].attrs
            assert ds["x"].attrs["axis"] == "X"
            assert ds.attrs["scene"] == "{}"
    np.testing.assert_allclose(ds["time"].values, [0.0, 0.1, 0.2])


def test_h5part_layout(tmp_path):
    w = H5PartWriter(tmp_path / "p.h5part")
    pos = np.random.default_rng(0).random((7, 2))
    for n in range(2):
        w.write(0.5 * n, pos, pos * 2, np.full(7, 1000.0), np.zeros(7), np.arange(7), np.zeros(7, int))
    assert count_steps(tmp_path / "p.h5part") == 2
    with h5py.File(tmp_path / "p.h5part") as f:
        g = f["Step#1"]
        assert g.attrs["TimeValue"] == 0.5
        assert set(g) == {"x", "y", "z", "u", "v", "w", "rho", "p", "id", "type"}
        np.testing.assert_array_equal(g["y"][()], 0.0)
        np.testing.assert_array_equal(g["z"][()], pos[:, 1])
    s = read_step(tmp_path / "p.h5part", 0)
    np.testing.assert_array_equal(s["w"], 2 * pos[:, 1])


def test_buffered_records_leave_a_complete_file_and_flush_on_demand(tmp_path):
    from coupler.output.netcdf import flush_all

    f = TimeSeriesFile(tmp_path / "b.nc", coords={}, series={"dt": ()})
    for n in range(5):
        f.append(float(n), dt=0.1 * n)
    with xr.open_dataset(tmp_path / "b.nc", engine="h5netcdf") as ds:
        assert ds.sizes["time"] <= 5  # a valid file, possibly without the newest records
    flush_all()
    with xr.open_dataset(tmp_path / "b.nc", engine="h5netcdf") as ds:
        np.testing.assert_allclose(ds["dt"].values, 0.1 * np.arange(5))


def test_a_reader_holding_the_file_does_not_stop_the_writer(tmp_path):
    """xarray / h5py readers in another process take HDF5's file lock; a run flushing its
    records meanwhile must go on (found when a progress peek at sph_gauges.nc killed a run)."""
    import subprocess
    import sys

    path = tmp_path / "c.nc"
    f = TimeSeriesFile(path, coords={}, series={"dt": ()})
    f.append(0.0, dt=1.0)
    f.flush()
    reader = subprocess.Popen([sys.executable, "-c", "import h5py, sys, time; h = h5py.File(sys.argv[1], 'r'); "
                               "print('open', flush=True); time.sleep(5)", str(path)],
                              stdout=subprocess.PIPE, text=True)
    try:
        assert reader.stdout.readline().strip() == "open"
        f.append(1.0, dt=2.0)
        f.flush()
    finally:
        reader.kill()
        reader.wait()
    with xr.open_dataset(path, engine="h5netcdf") as ds:
        np.testing.assert_array_equal(ds["dt"].values, [1.0, 2.0])
