"""Every bundled scene in configs/ passes `check` and runs (shortened) to a clean exit.

`stokes2_deep.toml` gives wave.wavelength instead of wave.period; until 2026-12-16 its run died
in the inlet set-up (a None period), although `check` passed it.
"""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SCENES = sorted(p.stem for p in (ROOT / "configs").glob("*.toml"))
# shortened: a few output intervals; SPH scenes coarser, the SPH of a coupled scene from t = 0
SHORT = {"dam_break": ["run.duration=0.02"],
         "still_water": ["run.duration=0.02"],
         "stokes2_intermediate": ["run.duration=0.02", "sph.dp=0.05"],
         "stokes2_deep": ["run.duration=0.02", "sph.dp=0.05"],
         "coupled_stokes2": ["run.duration=0.1", "coupling.arrival_threshold=0"]}


def _cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "coupler.cli", *args], capture_output=True, text=True,
                          timeout=300, cwd=ROOT)


def test_every_scene_is_listed():
    assert {"coupled_stokes2", "farfield_stokes2", "dingemans_bar", "stokes2_deep"} <= set(SCENES)


@pytest.mark.parametrize("name", SCENES)
def test_bundled_scene_checks_and_runs(name, tmp_path):
    sets = [a for kv in SHORT.get(name, ["run.duration=0.3"]) for a in ("--set", kv)]
    scene = str(ROOT / "configs" / f"{name}.toml")
    chk = _cli("check", scene, *sets)
    assert chk.returncode == 0, chk.stderr
    run = _cli("run", scene, "--out", str(tmp_path / name), "--quiet", *sets)
    assert run.returncode == 0, run.stderr[-3000:]
    assert "Traceback" not in run.stderr
    files = sorted((tmp_path / name).glob("*.nc"))
    assert files
    _assert_cf_annotated(files)


def _assert_cf_annotated(files) -> None:
    """Every variable and coordinate has a long_name, every non-index one units too, no time
    series is all NaN (sph_diagnostics' total_mass was, in closed tanks), and the resolved
    scene is in the global attributes."""
    import numpy as np
    import xarray as xr

    for path in files:
        with xr.open_dataset(path, engine="h5netcdf") as ds:
            assert "scene" in ds.attrs and "scene_sha256" in ds.attrs, path.name
            for name, var in {**ds.coords, **ds.data_vars}.items():
                assert "long_name" in var.attrs, (path.name, name)
                if name not in ("gauge", "probe", "column", "level") and var.dtype.kind == "f":
                    assert "units" in var.attrs, (path.name, name)
                if name in ds.data_vars and "time" in var.dims and var.size and var.dtype.kind == "f":
                    assert not np.isnan(var.values).all(), (path.name, name, "all NaN")
