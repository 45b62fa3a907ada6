"""`wavecouple report` on a far-field run alone: gauge errors and wall time, no SPH columns or panels."""
from __future__ import annotations

import json
from pathlib import Path

import matplotlib.image as mpimg

from coupler.cli import main

ROOT = Path(__file__).resolve().parents[2]


def _farfield_report(tmp_path, capsys, name: str, duration: float) -> tuple[Path, str]:
    """Run farfield_stokes2 for ``duration`` seconds into tmp_path/name, then report on it:
    (run folder, the report's stdout)."""
    run = tmp_path / name
    assert main(["run", str(ROOT / "configs" / "farfield_stokes2.toml"), "--out", str(run), "--quiet",
                 "--set", f"run.duration={duration:g}"]) == 0
    capsys.readouterr()
    assert main(["report", str(run)]) == 0
    return run, capsys.readouterr().out


def test_report_of_a_farfield_run_has_no_sph_quantities(tmp_path, capsys):
    run, out = _farfield_report(tmp_path, capsys, "ff", 24)
    table = [ln for ln in out.splitlines() if ln.startswith("ff ")][0]
    cells = table.split()
    # run, gauge x, amplitude error, phase error, then drift buf, drift fl, mass chg, excl, wall s
    assert cells[0] == "ff" and cells[2].endswith("%") and "nan" not in table
    assert cells[4:8] == ["-"] * 4                 # drift buf, drift fl, mass chg, excl
    info = json.loads((run / "run_info.json").read_text())
    assert info["steps"] > 0 and float(cells[8]) == round(info["wall_time_s"], 1)
    amp = float(cells[2].rstrip("%"))
    assert abs(amp) < 2.0                          # the README's far-field wave at its first gauge
    h, w = mpimg.imread(run / "history.png").shape[:2]
    assert w / h < 3.6                             # three panels (no buffer fill), not four


def test_report_ignores_files_an_earlier_scene_left_in_the_folder(tmp_path, capsys):
    """An SPH run, then a far-field run into the same folder: the SPH files stay (nothing written
    is deleted) but belong to another scene, and the report says so and leaves them out."""
    run = tmp_path / "shared"
    assert main(["run", str(ROOT / "configs" / "dam_break.toml"), "--out", str(run), "--quiet",
                 "--set", "run.duration=0.02", "--set", "sph.dp=0.04"]) == 0
    assert main(["run", str(ROOT / "configs" / "farfield_stokes2.toml"), "--out", str(run), "--quiet",
                 "--set", "run.duration=1.0"]) == 0
    capsys.readouterr()
    assert main(["report", str(run)]) == 0
    out = capsys.readouterr().out
    assert "ignored particles.h5part, sph_diagnostics.nc" in out and "another scene" in out
    table = [ln for ln in out.splitlines() if ln.startswith("shared ")][0]
    assert table.split()[4:8] == ["-"] * 4          # no SPH mass change or exclusions from the old run
    assert not (tmp_path / "shared" / "mass.png").exists()
    json.loads((run / "summary.json").read_text(), parse_constant=_refuse)   # strict JSON, no NaN


def _refuse(name):
    raise ValueError(f"summary.json holds {name}")


def test_report_on_a_folder_without_outputs_exits_2(tmp_path, capsys):
    (tmp_path / "empty").mkdir()
    assert main(["report", str(tmp_path / "empty")]) == 2
    assert "holds no run_info.json and no output files" in capsys.readouterr().err


def test_report_says_why_a_short_run_has_no_gauge_errors(tmp_path, capsys):
    """A run shorter than the developed wave's arrival printed rows of '-' without a reason."""
    from coupler.report import developed_start, group_velocity, _wave_from_scene, _scene_of, _open

    run, out = _farfield_report(tmp_path, capsys, "short", 4)
    with _open(run / "gauges.nc") as ds:
        scene = _scene_of(ds)
        x = float(ds["x"].values[0])
    wave = _wave_from_scene(scene)
    t0, off = developed_start(scene, wave, sph_gauges=False)
    arrival = t0 + (x + off) / group_velocity(wave)   # ramp + half a period, then c_g: after 4 s
    assert f"no gauge error: no whole period of the developed wave at x = {x:.4g} m: it arrives at " \
           f"t = {arrival:.3g} s and the record ends at 4 s" in out


def test_report_of_a_coupled_run_adds_the_far_fields_own_gauges(tmp_path, capsys):
    """A coupled run writes the far field's gauges.nc beside sph_gauges.nc; the table shows
    both (session 30's README review: only the SPH's were reported). The SPH starts late
    (coupling.sph_start) so that the run is short; the far-field gauges, in its own frame just
    past the 2 L generation zone, see the developed wave from about 10.9 s."""
    run = tmp_path / "cpl"
    assert main(["run", str(ROOT / "configs" / "coupled_stokes2.toml"), "--out", str(run), "--quiet",
                 "--set", "sph.dp=0.1", "--set", "sph.buffer_width=0.45", "--set", "coupling.sph_start=13.0",
                 "--set", "run.duration=13.5", "--set", "gauges.x=[11.0,12.0]",
                 "--set", "sph.output_interval=0.5"]) == 0
    capsys.readouterr()
    assert main(["report", str(run)]) == 0
    out = capsys.readouterr().out.splitlines()
    i = next(k for k, ln in enumerate(out) if ln.startswith("  its far field"))
    rows = [out[i].split()[3:], out[i + 1].split()]
    assert [float(r[0]) for r in rows] == [11.0, 12.0]
    for r in rows:   # the far field's first developed periods: within the scene's 1 % / 2 deg
        assert abs(float(r[1].rstrip("%"))) < 1.0 and abs(float(r[2])) < 2.0, out
    summary = json.loads((run / "summary.json").read_text())[0]
    assert [g["x"] for g in summary["farfield_gauges"]] == [11.0, 12.0]
    assert [g["x"] for g in summary["gauges"]] == [2.615, 5.23, 7.845]     # the SPH's, in the tank's frame


def test_report_of_a_coupled_run_stopped_while_its_sph_waited(tmp_path, capsys, monkeypatch):
    """Ctrl-C while the SPH waits for the wave leaves its files without a record. report
    crashed on them (IndexError at the gauge fit, the gauge plot and the drift map, from
    t[-1]); it now says why each SPH gauge has no error, and still draws the rest. The stop
    names the far field's time beside the SPH's, which stood at 0 (it said only t = 0)."""
    import coupler.coupled

    def interrupted_wait(scene, kin):
        kin.source.frame(1.0)          # the far field has stepped to 1 s of the wait
        raise KeyboardInterrupt

    monkeypatch.setattr(coupler.coupled, "sph_start_time", interrupted_wait)
    run = tmp_path / "waited"
    assert main(["run", str(ROOT / "configs" / "coupled_stokes2.toml"), "--out", str(run), "--quiet",
                 "--set", "run.duration=5.0"]) == 130
    info = json.loads((run / "run_info.json").read_text())
    assert info["status"] == "interrupted"
    # the SPH's clock stood at 0 while it waited; the far field's is named beside it
    assert "; the far field had reached t = 1.0000 s; the SPH at t = 0.0000 s; outputs" in capsys.readouterr().err
    assert info["stop_reason"].endswith("; the far field had reached t = 1.0000 s")
    assert main(["report", str(run)]) == 0
    out = capsys.readouterr().out
    assert "no gauge error: x = 2.615 m: no records (the run ended before sph_gauges.nc's first output" in out
    assert (run / "summary.json").exists()


def test_report_skips_an_unreadable_output_file_and_names_it(tmp_path, capsys):
    """A file left empty or truncated (a process killed while it created it, a copy cut short)
    made report end in an h5py OSError traceback (exit 1); an unparsable run_info.json in a
    JSONDecodeError. Each is named and left out; the rest is reported."""
    run = tmp_path / "cut"
    assert main(["run", str(ROOT / "configs" / "farfield_stokes2.toml"), "--out", str(run), "--quiet",
                 "--set", "run.duration=1.0"]) == 0
    (run / "diagnostics.nc").write_bytes(b"")
    data = (run / "gauges.nc").read_bytes()
    (run / "gauges.nc").write_bytes(data[: len(data) // 2])
    (run / "run_info.json").write_text('{"status": "comp')
    capsys.readouterr()
    assert main(["report", str(run)]) == 0
    out = capsys.readouterr().out
    assert "ignored diagnostics.nc, gauges.nc: not readable (empty or truncated)" in out
    assert "ignored run_info.json: not readable JSON" in out
    assert "another scene" not in out
    assert (run / "summary.json").exists() and not (run / "gauges.png").exists()


def test_report_lists_gauges_without_a_target_and_says_why(tmp_path, capsys):
    """A far field over [bathymetry] (dingemans_bar) writes gauges.nc without eta_target: the
    table showed one row of '-' for its six gauges, and no reason."""
    run = tmp_path / "bar"
    assert main(["run", str(ROOT / "configs" / "dingemans_bar.toml"), "--out", str(run), "--quiet",
                 "--set", "run.duration=0.5"]) == 0
    capsys.readouterr()
    assert main(["report", str(run)]) == 0
    out = capsys.readouterr().out
    assert "gauges.nc has no eta_target (a far field over [bathymetry] has no target wave)" in out
    summary = json.loads((run / "summary.json").read_text())[0]
    assert [g["x"] for g in summary["gauges"]] == [18.04, 24.44, 35.04, 41.04, 45.44, 52.04]
    assert all(g["amplitude_error"] is None for g in summary["gauges"])


def test_a_stop_while_the_far_field_steps_to_a_fixed_sph_start_names_its_time(tmp_path, capsys, monkeypatch):
    """With a fixed coupling.sph_start and coupling.ramp_periods > 0 the source is wrapped
    (RampedSource), and the stop message lost the far field's time (found by helper-38):
    Ctrl-C while the in-process far field steps to the start must name how far it got."""
    import coupler.sources

    def interrupted(self, t):
        self.inner.frame(1.0)          # the far field has stepped to 1 s of the 2 s before the start
        raise KeyboardInterrupt

    monkeypatch.setattr(coupler.sources.RampedSource, "frame", interrupted)
    run = tmp_path / "ramped"
    assert main(["run", str(ROOT / "configs" / "coupled_stokes2.toml"), "--out", str(run), "--quiet",
                 "--set", "run.duration=5.0", "--set", "coupling.sph_start=2.0",
                 "--set", "coupling.ramp_periods=1.0"]) == 130
    err = capsys.readouterr().err
    assert "; the far field had reached t = 1.0000 s; the SPH at t = 2.0000 s; outputs" in err, err
