"""Output records carry their output times as typed decimals (``ds.sel(time=0.3)`` works),
not the model's clock, a sum of steps off by round-off (4.000000000000002, 0.30000000000000004)."""
from __future__ import annotations

from pathlib import Path

import h5py
import numpy as np
import pytest
import xarray as xr

from coupler.cli import main

ROOT = Path(__file__).resolve().parents[2]


def _times(path: Path) -> np.ndarray:
    with xr.open_dataset(path, engine="h5netcdf") as ds:
        return ds["time"].values.copy()


def _snapshot_times(path: Path) -> list[float]:
    with h5py.File(path, "r") as f:
        return [float(f[f"Step#{n}"].attrs["TimeValue"]) for n in range(sum(k.startswith("Step#") for k in f))]


def test_farfield_files_are_stamped_with_their_output_times(tmp_path):
    out = tmp_path / "ff"
    assert main(["run", str(ROOT / "configs" / "farfield_stokes2.toml"), "--out", str(out), "--quiet",
                 "--set", "run.duration=1.2", "--set", "kinematics.x=[10.0]",
                 "--set", "kinematics.interval=0.05"]) == 0
    for name, interval in (("farfield.nc", 0.1), ("gauges.nc", 0.1), ("diagnostics.nc", 0.1),
                           ("kinematics.nc", 0.05)):
        t = _times(out / name)
        n = round(1.2 / interval) + 1
        np.testing.assert_array_equal(t, np.round(np.arange(n) * interval, 12), err_msg=name)
        with xr.open_dataset(out / name, engine="h5netcdf") as ds:
            ds.sel(time=0.3)
            ds.sel(time=1.2)
    for name in ("gauges.nc", "farfield.nc", "kinematics.nc"):          # which frame x is in
        with xr.open_dataset(out / name, engine="h5netcdf") as ds:
            assert "far-field frame" in ds["x"].attrs["long_name"], name
            assert ds["x"].attrs["units"] == "m" and ds["x"].attrs["axis"] == "X", name
    # the values the rules gave the unset keys are in every file: here the domain the model
    # built (its last node) and the step it took (100 steps to 1.2 s would be 0.012 s)
    import json

    with xr.open_dataset(out / "farfield.nc", engine="h5netcdf") as ff, \
            xr.open_dataset(out / "diagnostics.nc", engine="h5netcdf") as diag:
        by_rule = json.loads(ff.attrs["scene_by_rule"])["farfield"]
        assert by_rule["length"] == pytest.approx(float(ff["x"][-1]), rel=1e-12)
        assert by_rule["dt"] == pytest.approx(float(diag["dt"][-1]), rel=1e-12)


def _sph(out: Path, *sets: str) -> int:
    args = ["run", str(ROOT / "configs" / "still_water.toml"), "--out", str(out), "--quiet",
            "--set", "sph.dp=0.1", "--set", "run.output_interval=0.1", "--set", "sph.output_interval=0.1"]
    for kv in sets:
        args += ["--set", kv]
    return main(args)


def test_sph_files_are_stamped_with_their_output_times(tmp_path):
    out = tmp_path / "sph"
    assert _sph(out, "run.duration=0.4") == 0
    expected = np.round(np.arange(5) * 0.1, 12)
    for name in ("sph_gauges.nc", "sph_diagnostics.nc"):
        np.testing.assert_array_equal(_times(out / name), expected, err_msg=name)
        with xr.open_dataset(out / name, engine="h5netcdf") as ds:
            ds.sel(time=0.3)
    assert _snapshot_times(out / "particles.h5part") == expected.tolist()
    with xr.open_dataset(out / "sph_gauges.nc", engine="h5netcdf") as ds:
        # the SPH frame, and a level above sph.water_depth, not a sea level (review, session 29)
        assert "SPH frame" in ds["x"].attrs["long_name"] and ds["x"].attrs["units"] == "m"
        assert "standard_name" not in ds["eta"].attrs and ds["eta"].attrs["units"] == "m"


def test_an_sph_stop_adds_its_failed_state_to_the_snapshots_and_diagnostics_only(tmp_path, capsys):
    """A guard stops the run at step 1: particles.h5part, sph_diagnostics.nc and tracks.nc get
    the failed state at the stop time (rounded the same way), sph_gauges.nc ends on the last
    output time."""
    out = tmp_path / "stop"
    assert _sph(out, "run.duration=0.4", "sph.rho_max=1000.5", "sph.track_ids=[0]") == 3
    assert "SPH guard" in capsys.readouterr().err
    t_diag, t_snap = _times(out / "sph_diagnostics.nc"), _snapshot_times(out / "particles.h5part")
    assert _times(out / "sph_gauges.nc").tolist() == [0.0]
    assert t_diag.tolist() == t_snap and len(t_snap) == 2 and 0.0 < t_snap[1] < 0.01
    assert _times(out / "tracks.nc").tolist() == t_snap
    assert t_snap[1] == float(f"{t_snap[1]:.12g}")


def test_in_process_far_field_writes_nothing_past_the_run_end():
    """Hermite interpolation asks the in-process far field for frames past run.duration;
    its files still end there, as the SPH's do (a 0.2 s run's far-field files ended at
    0.30 s before session 29)."""
    from types import SimpleNamespace

    from coupler.coupled import FarfieldWithOutputs
    from coupler.schedules import TimeInterval

    model = SimpleNamespace(time=0.0, iteration=0, dt=0.05)

    def time_step(dt):
        model.time = round(model.time + dt, 12)
        model.iteration += 1

    model.time_step = time_step
    stamps = []
    stepped = FarfieldWithOutputs(model, [(TimeInterval(0.05), lambda m, t: stamps.append(t))], stop_time=0.2)
    for _ in range(6):           # two Hermite frames past the end, and one more
        stepped.time_step(0.05)
    assert stamps == pytest.approx([0.0, 0.05, 0.1, 0.15, 0.2])
