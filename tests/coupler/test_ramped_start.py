"""A far field spun up before the SPH starts (``coupling.sph_start``), its kinematics ramped
in at the inlet (``coupling.ramp_periods``, :class:`coupler.sources.RampedSource`).

The reference is the closed-form ramp r(t) = (1 - cos(pi t / ramp)) / 2 (written out in the
test) and a raschii wave sampled by :class:`AnalyticSource` with that ramp: wrapping an
unramped analytic source must give its frames.
"""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from coupler.cli import main
from coupler.interface import InterfaceGrid
from coupler.sources import AnalyticSource, RampedSource, ramp_factor
from potential_flow.waves import make_wave

ROOT = Path(__file__).resolve().parents[2]
SCENE = ROOT / "configs" / "coupled_stokes2.toml"
BIN = Path(sys.executable).parent
WAVE = make_wave("stokes2", 0.08, 1.0, period=2.0)
GRID = InterfaceGrid.for_buffer(0.0, 0.6, 0.05, depth=1.0, crest=0.06, n_levels=16)


def test_ramp_factor_is_the_half_cosine_ramp_moved_to_the_start():
    src = AnalyticSource(WAVE, GRID, 0.05, ramp=1.5)
    for t in np.linspace(0.0, 2.0, 41):
        closed_form = 0.5 * (1 - np.cos(np.pi * t / 1.5)) if t < 1.5 else 1.0
        assert ramp_factor(t + 7.25, 7.25, 1.5) == pytest.approx(closed_form, abs=1e-15)
        assert src.factor(t) == pytest.approx(closed_form, abs=1e-15)
    assert ramp_factor(3.0, 7.25, 1.5) == 0.0 and ramp_factor(9.0, 7.25, 1.5) == 1.0


@pytest.mark.parametrize("t", [0.13, 0.55, 0.9, 1.37])
def test_ramped_analytic_source_equals_the_analytic_ramp(t):
    """Surface, dummy nodes and the velocity at every node wet under both surfaces are the
    analytic source's ramped values (its surface velocities are taken at r eta, ours at eta:
    they differ by r (1 - r) eta du/dz, so they are compared only where r = 1)."""
    ramp = 1.5
    ours = RampedSource(AnalyticSource(WAVE, GRID, 0.05), start=0.0, ramp=ramp).frame(t)
    ref = AnalyticSource(WAVE, GRID, 0.05, ramp=ramp).frame(t)
    np.testing.assert_allclose(ours.eta, ref.eta, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(np.isnan(ours.u), np.isnan(ref.u))
    wet = ~np.isnan(ref.u)
    raw = AnalyticSource(WAVE, GRID, 0.05).frame(t)
    both = wet & ~np.isnan(raw.u)
    np.testing.assert_allclose(ours.u[both], ref.u[both], rtol=1e-13, atol=1e-15)
    np.testing.assert_allclose(ours.w[both], ref.w[both], rtol=1e-13, atol=1e-15)
    # nodes the ramped surface wets above the wave's own (a trough) carry r u_surf
    r = ramp_factor(t, 0.0, ramp)
    newly = wet & np.isnan(raw.u)
    cols = np.nonzero(newly)[0]
    np.testing.assert_allclose(ours.u[newly], r * raw.u_surf[cols], rtol=1e-14)
    np.testing.assert_allclose(ours.u_surf, r * raw.u_surf, rtol=1e-14)


def test_before_the_start_at_rest_and_after_the_ramp_untouched():
    inner = AnalyticSource(WAVE, GRID, 0.05)
    src = RampedSource(inner, start=4.0, ramp=1.0)
    early = src.frame(3.5)
    assert np.all(early.eta == 0.0) and np.all(np.nan_to_num(early.u) == 0.0)
    assert np.all(np.isnan(early.u) == (GRID.z[None, :] > 0.0))
    late, plain = src.frame(5.25), inner.frame(5.25)
    for a, b in ((late.eta, plain.eta), (late.u, plain.u), (late.w, plain.w), (late.u_surf, plain.u_surf)):
        np.testing.assert_array_equal(a, b)
    assert src.time_of(7) == inner.time_of(7) and src.t_end == inner.t_end


def _sets(pairs):
    return [a for kv in pairs for a in ("--set", kv)]


@pytest.mark.parametrize("pairs, key", [
    (["coupling.ramp_periods=2"], "coupling.ramp_periods"),
    (["coupling.sph_start=25", "coupling.ramp_periods=2"], "coupling.sph_start"),
    (["coupling.sph_start=-1"], "coupling.sph_start"),
    # within the loop's 1e-9 s of the end: it passed the check, and the run took it as the end
    (["run.duration=0.3", "coupling.sph_start=0.2999999999"], "coupling.sph_start"),
])
def test_bad_start_or_ramp_is_refused_before_any_work(pairs, key, tmp_path, capsys):
    out = tmp_path / "bad"
    assert main(["run", str(SCENE), "--out", str(out), "--quiet"] + _sets(pairs)) == 2
    err = capsys.readouterr().err
    assert key in err
    assert not (out / "farfield.nc").exists()


def test_sph_start_refused_with_an_analytic_source(capsys):
    scene = ROOT / "configs" / "stokes2_intermediate.toml"
    # an analytic scene has no [coupling]: the key arrives with a section of its own
    assert main(["check", str(scene), "--set", "coupling.sph_start=4", "--set", "coupling.transport=file",
                 "--set", "coupling.file=x.nc"]) == 2
    assert main(["check", str(scene), "--set", "coupling.sph_start=4"]) == 2
    assert "coupling" in capsys.readouterr().err


def _kinetic(d: Path):
    with xr.open_dataset(d / "sph_diagnostics.nc", engine="h5netcdf") as ds:
        names = [v for v in ds.data_vars if "kinetic" in v]
        return ds.time.values.copy(), ds[names[0]].values.copy(), ds.total_mass.values.copy()


@pytest.mark.slow   # three coupled runs, one over MPI: 82 s of CI's 14 min on session 20's machine
def test_spun_up_far_field_ramped_in_at_the_inlet(tmp_path, capsys):
    """The SPH starts at rest at 6 s with the far field's developed-front wave at the inlet:
    ramped over half a second the flume's kinetic energy 0.1 s in is a small fraction of
    an unramped hand-over's (r(0.1) = 0.095, so roughly r^2 ~ 1 % of it), mass stays exact,
    and the check line and the start message say what happens."""
    base = ["sph.dp=0.05", "run.duration=6.3", "sph.output_interval=0.1", "coupling.sph_start=6"]
    outs = {}
    for name, extra in (("ramped", ["coupling.ramp_periods=0.25"]), ("plain", [])):
        outs[name] = tmp_path / name
        assert main(["run", str(SCENE), "--out", str(outs[name]), "--quiet"] + _sets(base + extra)) == 0
    err = capsys.readouterr().err
    assert "SPH starts at t = 6 s, coupling.sph_start, kinematics ramped in over 0.25 periods" in err
    info = json.loads((outs["ramped"] / "run_info.json").read_text())
    assert info["sph_start_s"] == 6.0
    t, ke_r, m = _kinetic(outs["ramped"])
    _, ke_p, _ = _kinetic(outs["plain"])
    assert t[0] == pytest.approx(6.0) and ke_r[0] == 0.0
    i = int(np.argmin(np.abs(t - 6.1)))
    assert ke_p[i] > 0 and ke_r[i] < 0.1 * ke_p[i]
    assert np.abs(m / m[0] - 1).max() < 1e-12
    with xr.open_dataset(outs["ramped"] / "sph_gauges.nc", engine="h5netcdf") as g:
        assert g.time.values[0] == pytest.approx(6.0) and np.isfinite(g.eta.values).all()
    # over MPI the SPH rank skips the frames before 6 s as they arrive: the same gauges
    mpi = tmp_path / "ramped_mpi"
    cmd = [str(BIN / "mpiexec"), "-n", "2", str(BIN / "wavecouple"), "run", str(SCENE), "--out", str(mpi),
           "--quiet"] + _sets(base + ["coupling.ramp_periods=0.25", "coupling.transport=mpi"])
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=240)
    assert r.returncode == 0, r.stderr
    with xr.open_dataset(mpi / "sph_gauges.nc", engine="h5netcdf") as a, \
            xr.open_dataset(outs["ramped"] / "sph_gauges.nc", engine="h5netcdf") as b:
        np.testing.assert_allclose(a.eta.values, b.eta.values, rtol=0, atol=1e-12)
    assert main(["check", str(SCENE)] + _sets(base + ["coupling.ramp_periods=0.25"])) == 0
    assert "SPH at rest until t = 6 s (coupling.sph_start), the far field's kinematics ramped in over " \
           "0.25 periods" in capsys.readouterr().out
