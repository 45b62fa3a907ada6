"""benchmarks/stability.py --reanalyse: it measures a JSON file's inlet rows again from an
earlier run's outputs, and must refuse a folder that holds another set-up's runs (session
42 overwrote the refill rows with the default run's before this check existed)."""
import math
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

def _fake_run(mod, tmp: Path, kh: float, frac: float, sets: list[str]) -> None:
    """The folder a run of this case would leave: its scene file, and sph_diagnostics.nc with
    the resolved scene (with ``sets`` applied) in its attributes and a buffer count."""
    from coupler.scene import load_scene

    case = mod._inlet_case(kh, frac, False)
    out = tmp / f"inlet_kh{kh:.2f}_{frac}"
    out.mkdir(parents=True)
    scene = mod.write_scene(case["data"], tmp / f"{out.name}.toml")
    ds = xr.Dataset({"n_buffer": ("time", np.array([150, 120, 90]))}, coords={"time": [0.0, 5.0, 7.0]},
                    attrs={"scene": load_scene(scene, sets).to_json()})
    ds.to_netcdf(out / "sph_diagnostics.nc", engine="h5netcdf")


def test_reanalyse_refuses_a_folder_of_another_set_up(tmp_path, benchmark_script):
    mod = benchmark_script("stability")
    _fake_run(mod, tmp_path, math.pi, 0.3, [])   # a run of the paper's buffer
    row = {"case": "inlet uw", "kh": math.pi, "H/H_break": 0.3, "rc": 3, "wall_s": 1.0,
           "sets": ["sph.refill=true"], "amp_err": 0.5}
    with pytest.raises(SystemExit, match="sph.refill"):
        mod.reanalyse_inlet([row], tmp_path, False)
    # the same folder for the rows it does hold: measured again, the run's own fields kept
    row = dict(row, sets=[])
    (new,) = mod.reanalyse_inlet([row], tmp_path, False)
    assert new["rc"] == 3 and new["wall_s"] == 1.0 and "amp_err" not in new   # a stopped run has no fit
    assert new["buffer_start"] == 150


def test_differing_keys_names_section_and_key(benchmark_script):
    mod = benchmark_script("stability")
    a = {"sph": {"refill": False, "dp": 0.04}, "wave": {"height": 0.1}}
    b = {"sph": {"refill": True, "dp": 0.04}, "wave": {"height": 0.1}, "farfield": {"order": 6}}
    assert mod._differing_keys(a, b) == ["farfield", "sph.refill"]
