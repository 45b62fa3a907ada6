import json

import pytest


def test_importing_the_tradeoff_benchmark_leaves_the_environment_alone(benchmark_script):
    """It set NUMBA_NUM_THREADS = 1 on import: in a pytest process whose numba threads were
    running, every later compilation then raised (the slow suite's SPH tests, whenever a
    kernel was not in numba's cache)."""
    import os

    before = dict(os.environ)
    benchmark_script("farfield_tradeoff")
    assert dict(os.environ) == before


@pytest.mark.slow
def test_tradeoff_benchmark_runs(tmp_path, benchmark_script):
    main = benchmark_script("farfield_tradeoff").main
    out = tmp_path / "r.json"
    main(["--quick", "--periods", "1", "--out", str(out)])
    data = json.loads(out.read_text())
    rows = data["stream_function_kh1_50pct"]
    assert len(rows) == 4
    # higher order at the same resolution is more accurate
    e = {(r["order"], r["ppw"]): r["err_over_H"] for r in rows}
    assert e[(6, 16)] < e[(2, 16)]


def test_tradeoff_benchmark_flume_only(tmp_path, benchmark_script):
    """--flume-only: the shipped OceanWave3D-like flume, its time stepping timed, its error at
    20 T against the exact stream-function wave below OceanWave3D's 1.6 % of H."""
    mod = benchmark_script("farfield_tradeoff")
    out = tmp_path / "flume.json"
    mod.main(["--flume-only", "--repeat", "1", "--out", str(out)])
    data = json.loads(out.read_text())
    (run,) = data["runs"]
    assert run["steps"] == 641 and run["wall_s"] > 0 and data["median_wall_s"] == run["wall_s"]
    assert run["err_over_H_2to6m"] < 0.016
    with pytest.raises(SystemExit):
        mod.main(["--flume-only", "--repeat", "0", "--out", str(out)])


def test_farfield_delivery_at_the_inlet(benchmark_script):
    """benchmarks/tradeoff.py --farfield-delivery: the far field of coupled_stokes2 delivers the
    Stokes-2 target at the SPH inlet (first harmonic within 1 % and 1 deg at order 6, 16 ppw;
    measured 0.31 % and 0.45 deg over 12-26 s), and order 2 loses phase (measured 2.7 deg)."""
    mod = benchmark_script("tradeoff")
    six = mod.farfield_delivery("6:16", duration=18.0)
    two = mod.farfield_delivery("2:16", duration=18.0)
    assert six["amplitude"] < 0.01 and six["phase"] < 1.0 and six["mean_level_mm"] < 0.3
    assert two["phase"] > 2 * six["phase"]


def test_dealiasing_benchmark_truncation_and_interpolant(benchmark_script):
    """The truncation keeps modes up to M (mode M as its cosine on request) and the
    interpolant reproduces a trigonometric polynomial between the nodes: checked on
    sum_m (cos + sin) of m k x, whose truncations are known in closed form."""
    import numpy as np

    mod = benchmark_script("spectral_dealiasing")
    L, n = 2.0, 12
    x = np.arange(n) * L / n
    k = 2 * np.pi / L

    def f(x, modes, sines=True):
        return sum(np.cos(m * k * x) + (np.sin(m * k * x) if sines else 0.0) / m for m in range(1, modes + 1))

    full = f(x, 5)
    np.testing.assert_allclose(mod.truncate(full, 3, False), f(x, 3), atol=1e-13)
    np.testing.assert_allclose(mod.truncate(full, 4, True), f(x, 3) + np.cos(4 * k * x), atol=1e-13)
    xs = np.linspace(0.03, 1.97, 17)
    np.testing.assert_allclose(mod.series_at(f(x, 4), xs, L), f(xs, 4), atol=1e-12)


def test_dealiasing_benchmark_refuses_no_periods(capsys, benchmark_script):
    with pytest.raises(SystemExit) as exit_:
        benchmark_script("spectral_dealiasing").main(["--periods", "0"])
    assert exit_.value.code == 2 and "--periods = 0 is not allowed" in capsys.readouterr().err
