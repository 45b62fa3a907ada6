import importlib.util
import json
from pathlib import Path

import pytest

SCRIPT = Path(__file__).resolve().parents[2] / "benchmarks" / "farfield_tradeoff.py"


def test_importing_the_tradeoff_benchmark_leaves_the_environment_alone():
    """It set NUMBA_NUM_THREADS = 1 on import: in a pytest process whose numba threads were
    running, every later compilation then raised (the slow suite's SPH tests, whenever a
    kernel was not in numba's cache)."""
    import os

    before = dict(os.environ)
    spec = importlib.util.spec_from_file_location("farfield_tradeoff", SCRIPT)
    spec.loader.exec_module(importlib.util.module_from_spec(spec))
    assert dict(os.environ) == before


@pytest.mark.slow
def test_tradeoff_benchmark_runs(tmp_path):
    spec = importlib.util.spec_from_file_location("farfield_tradeoff", SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    main = mod.main
    out = tmp_path / "r.json"
    main(["--quick", "--periods", "1", "--out", str(out)])
    data = json.loads(out.read_text())
    rows = data["stream_function_kh1_50pct"]
    assert len(rows) == 4
    # higher order at the same resolution is more accurate
    e = {(r["order"], r["ppw"]): r["err_over_H"] for r in rows}
    assert e[(6, 16)] < e[(2, 16)]


def test_tradeoff_benchmark_flume_only(tmp_path):
    """--flume-only: the shipped OceanWave3D-like flume, its time stepping timed, its error at
    20 T against the exact stream-function wave below OceanWave3D's 1.6 % of H."""
    spec = importlib.util.spec_from_file_location("farfield_tradeoff", SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    out = tmp_path / "flume.json"
    mod.main(["--flume-only", "--repeat", "1", "--out", str(out)])
    data = json.loads(out.read_text())
    (run,) = data["runs"]
    assert run["steps"] == 641 and run["wall_s"] > 0 and data["median_wall_s"] == run["wall_s"]
    assert run["err_over_H_2to6m"] < 0.016
    with pytest.raises(SystemExit):
        mod.main(["--flume-only", "--repeat", "0", "--out", str(out)])


def test_farfield_delivery_at_the_inlet():
    """benchmarks/tradeoff.py --farfield-delivery: the far field of coupled_stokes2 delivers the
    Stokes-2 target at the SPH inlet (first harmonic within 1 % and 1 deg at order 6, 16 ppw;
    measured 0.31 % and 0.45 deg over 12-26 s), and order 2 loses phase (measured 2.7 deg)."""
    spec = importlib.util.spec_from_file_location("tradeoff", SCRIPT.parent / "tradeoff.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    six = mod.farfield_delivery("6:16", duration=18.0)
    two = mod.farfield_delivery("2:16", duration=18.0)
    assert six["amplitude"] < 0.01 and six["phase"] < 1.0 and six["mean_level_mm"] < 0.3
    assert two["phase"] > 2 * six["phase"]
