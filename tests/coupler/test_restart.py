"""Restart: a run stopped after a checkpoint and restarted gives the uninterrupted series."""
from __future__ import annotations

import shutil

import numpy as np
import pytest
import xarray as xr

from coupler.cli import main

SCENE = """
[run]
duration = 3.0
output_interval = 0.1
checkpoint_interval = 1.0
[wave]
theory = "stokes2"
height = 0.08
period = 2.0
depth = 1.0
[farfield]
points_per_wavelength = 12
order = 4
nz = 7
courant = 0.5
[gauges]
x = [6.0, 8.0]
"""


def test_farfield_restart_reproduces_the_uninterrupted_run(tmp_path, capsys):
    scene, full = _full_run(tmp_path)
    # a run "stopped" after its t = 2 checkpoint: the later checkpoint is gone, records after t = 2 remain
    part = tmp_path / "part"
    shutil.copytree(full, part)
    for p in part.glob("checkpoint_*_3.*.h5"):
        p.unlink()
    assert main(["run", str(scene), "--restart", str(part), "--quiet"]) == 0
    assert "restarted from the checkpoint at t = 2" in capsys.readouterr().err
    for name in ("gauges.nc", "farfield.nc"):
        with xr.open_dataset(full / name, engine="h5netcdf") as a, xr.open_dataset(part / name, engine="h5netcdf") as b:
            assert a.sizes == b.sizes
            # the continued records carry the same output times, typed decimals (ds.sel(time=2.3))
            np.testing.assert_array_equal(b["time"].values, a["time"].values)
            np.testing.assert_array_equal(b["time"].values, np.round(np.arange(31) * 0.1, 12))
            np.testing.assert_allclose(b["eta"].values, a["eta"].values, rtol=0, atol=1e-10)


def test_restart_without_checkpoints_is_a_clear_error(tmp_path, capsys):
    scene = tmp_path / "s.toml"
    scene.write_text(SCENE)
    (tmp_path / "empty").mkdir()
    assert main(["run", str(scene), "--restart", str(tmp_path / "empty"), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "it has none: the run ran without run.checkpoint_interval or stopped before its first one" in err


def test_pruning_keeps_the_newest_checkpoints_by_time(tmp_path):
    """Names sort 100 before 5 and 95; the two kept are 95 s and 100 s, of each role alone."""
    from coupler.restart import prune_checkpoints

    for t in (5.0, 10.0, 95.0, 100.0):
        (tmp_path / f"checkpoint_sph_{t:.9f}.h5").write_bytes(b"")
    (tmp_path / "checkpoint_farfield_5.000000000.h5").write_bytes(b"")
    prune_checkpoints(tmp_path, "sph", keep=2)
    assert sorted(p.name for p in tmp_path.glob("checkpoint_*.h5")) == [
        "checkpoint_farfield_5.000000000.h5", "checkpoint_sph_100.000000000.h5", "checkpoint_sph_95.000000000.h5"]


def _full_run(tmp_path, extra=(), text=SCENE):
    scene = tmp_path / "s.toml"
    scene.write_text(text)
    full = tmp_path / "full"
    assert main(["run", str(scene), "--out", str(full), "--quiet", *extra]) == 0
    return scene, full


def test_no_checkpoint_at_the_start(tmp_path):
    """A checkpoint at t = 0 would only run the scene again (and it is a large SPH run's
    biggest write): the first is at one interval."""
    _, full = _full_run(tmp_path)
    assert sorted(p.name for p in full.glob("checkpoint_*.h5")) == [
        "checkpoint_inprocess_2.000000000.h5", "checkpoint_inprocess_3.000000000.h5"]


def test_a_truncated_newest_checkpoint_falls_back_to_the_one_before(tmp_path, capsys):
    scene, full = _full_run(tmp_path)
    part = tmp_path / "part"
    shutil.copytree(full, part)
    newest = part / "checkpoint_inprocess_3.000000000.h5"
    newest.write_bytes(newest.read_bytes()[:1000])
    assert main(["run", str(scene), "--restart", str(part), "--quiet"]) == 0
    err = capsys.readouterr().err
    assert "checkpoint checkpoint_inprocess_3.000000000.h5 cannot be read (truncated or corrupt); trying" in err
    assert "restarted from the checkpoint at t = 2" in err
    with xr.open_dataset(full / "gauges.nc", engine="h5netcdf") as a, \
            xr.open_dataset(part / "gauges.nc", engine="h5netcdf") as b:
        np.testing.assert_allclose(b["eta"].values, a["eta"].values, rtol=0, atol=1e-10)


def test_a_refused_restart_names_what_differs(tmp_path, capsys):
    scene, full = _full_run(tmp_path)
    capsys.readouterr()
    assert main(["run", str(scene), "--restart", str(full), "--quiet", "--set", "run.duration=6",
                 "--set", "gauges.x=[6.0,9.0]"]) == 2
    err = capsys.readouterr().err
    assert "this one differs: gauges.x: [6.0, 8.0] -> [6.0, 9.0]; run.duration: 3.0 -> 6.0" in err
    assert "it cannot run longer" in err and err.count("\n") == 1   # refused before the plan and the build


def test_a_checkpoint_of_another_version_is_refused(tmp_path, capsys, monkeypatch):
    import coupler.scene

    scene, full = _full_run(tmp_path)
    monkeypatch.setattr(coupler.scene, "VERSION", "9.9.9")
    assert main(["run", str(scene), "--restart", str(full), "--quiet"]) == 2
    assert "written by wavecouple 0.1.0, this is 9.9.9" in capsys.readouterr().err.replace("0.1.0", "0.1.0")


def test_a_missing_output_file_refuses_the_restart(tmp_path, capsys):
    """Recreated, it started with the checkpoint's record count of empty (NaN, t = 0) records."""
    scene, full = _full_run(tmp_path)
    (full / "gauges.nc").unlink()
    assert main(["run", str(scene), "--restart", str(full), "--quiet"]) == 2
    assert "a run folder that still holds gauges.nc" in capsys.readouterr().err
    assert not (full / "gauges.nc").exists()


def test_a_checkpoint_that_cannot_be_written_is_skipped_and_the_run_goes_on(tmp_path, capsys, monkeypatch):
    import coupler.restart

    calls = []

    def full_disk(path, objects, attrs):
        calls.append(path)
        path.with_suffix(".tmp").write_bytes(b"partial")
        if len(calls) == 1:
            raise OSError(28, "No space left on device")
        return real(path, objects, attrs)

    real = coupler.restart.write_checkpoint
    monkeypatch.setattr(coupler.restart, "write_checkpoint", full_disk)
    scene, full = _full_run(tmp_path)
    err = capsys.readouterr().err
    assert "could not write checkpoint checkpoint_inprocess_1.000000000.h5 ([Errno 28] No space left on device); " \
           "the run goes on without it and there is no older one" in err
    assert not list(full.glob("*.tmp")) and (full / "checkpoint_inprocess_3.000000000.h5").exists()


def test_mpi_pruning_keeps_every_time_the_other_role_may_still_reach(tmp_path, monkeypatch):
    """The far field runs ahead: keeping its own two newest (1.5, 2.0) deleted 0.5 and 1.0,
    the only times the SPH had, and the job could not be restarted."""
    from coupler.restart import common_checkpoint_time, prune_checkpoints

    def touch(role, t):
        (tmp_path / f"checkpoint_{role}_{t:.9f}.h5").write_bytes(b"")

    for t in (0.5, 1.0, 1.5, 2.0):
        touch("farfield", t)
        prune_checkpoints(tmp_path, "farfield", keep=2, roles=("farfield", "sph"))
    assert len(list(tmp_path.glob("checkpoint_farfield_*"))) == 4   # no common time yet
    for t in (0.5, 1.0, 1.5):
        touch("sph", t)
        prune_checkpoints(tmp_path, "sph", keep=2, roles=("farfield", "sph"))
    touch("farfield", 2.5)
    prune_checkpoints(tmp_path, "farfield", keep=2, roles=("farfield", "sph"))
    names = sorted(p.name for p in tmp_path.glob("checkpoint_*.h5"))
    assert names == [f"checkpoint_farfield_{t:.9f}.h5" for t in (1.0, 1.5, 2.0, 2.5)] + \
        [f"checkpoint_sph_{t:.9f}.h5" for t in (1.0, 1.5)]
    monkeypatch.setattr("coupler.restart._readable", lambda p: True)   # empty stand-ins
    assert common_checkpoint_time(tmp_path, ("farfield", "sph")) == "1.500000000"


@pytest.mark.parametrize("start", [3.25, 3.6])
def test_mpi_pruning_drops_the_far_fields_checkpoints_of_the_sph_s_wait(tmp_path, monkeypatch, start):
    """The far field writes its own on the grid while the SPH waits for the wave, and runs
    ahead (a window of 16 frames is 0.8 s here): at its last one (4.0 s) the SPH had no two
    common times yet, and a 4 s job with 0.25 s checkpoints kept all 16 of the far field's
    (each rank pruned its own only). The SPH never goes back to a time before its own
    oldest, so the far field's older ones go as soon as the SPH has one, whichever rank
    prunes; a job stopped at the SPH's start restarts as it did (from 3.25 s)."""
    from coupler.restart import common_checkpoint_time, prune_checkpoints

    roles = ("farfield", "sph")
    monkeypatch.setattr("coupler.restart._readable", lambda p: True)   # empty stand-ins

    def write(role, t):
        (tmp_path / f"checkpoint_{role}_{t:.9f}.h5").write_bytes(b"")
        prune_checkpoints(tmp_path, role, keep=2, roles=roles)

    def held(role):
        return sorted(float(p.name.split("_")[-1][:-3]) for p in tmp_path.glob(f"checkpoint_{role}_*.h5"))

    grid = [0.25 * k for k in range(1, 17)]
    sph_times = [start] + [g for g in grid if g > start]
    lag = 0.75   # the far field three checkpoints ahead

    def sph_writes(upto):
        while sph_times and sph_times[0] <= upto + 1e-9:
            t = sph_times.pop(0)
            write("sph", t)
            if t == start:   # a job stopped here, just after the SPH's start
                assert held("farfield") == [g for g in grid if start <= g <= upto + lag + 1e-9]
                if start in grid:
                    assert common_checkpoint_time(tmp_path, roles) == f"{start:.9f}"

    for t in grid:
        write("farfield", t)
        sph_writes(t - lag)
    if start == 3.6:   # the SPH has none yet: every one stays
        assert len(held("farfield")) == 16
    sph_writes(4.0)   # the far field has ended
    assert held("farfield") == held("sph") == [3.75, 4.0]
    assert common_checkpoint_time(tmp_path, roles) == "4.000000000"


def test_checkpoints_off_the_output_grid_get_advice():
    from coupler.build import schedule_advice
    from coupler.scene import scene_from_dict
    import tomllib

    data = tomllib.loads(SCENE)
    data["run"]["checkpoint_interval"] = 0.25
    assert any("run.checkpoint_interval = 0.25 s is not a multiple of run.output_interval = 0.1 s"
               in a for a in schedule_advice(scene_from_dict(data)))
    data["run"]["checkpoint_interval"] = 0.3
    assert not any("checkpoint_interval" in a for a in schedule_advice(scene_from_dict(data)))


def test_a_full_disk_stops_the_run_cleanly_with_every_file_readable(tmp_path, capsys, monkeypatch):
    """The free space runs out after 20 flushes: exit 3 with one line, no traceback, and
    each file holds whole records (HDF5 left NaN records or unreadable files before)."""
    import coupler.output.space as space

    calls = {"n": 0}

    def shrinking(folder):
        calls["n"] += 1
        return 10 ** 12 if calls["n"] <= 20 else 2 ** 20
    monkeypatch.setattr(space, "free_bytes", shrinking)
    monkeypatch.setattr("coupler.output.netcdf.FLUSH_SECONDS", 0.0)   # a flush per record
    scene = tmp_path / "s.toml"
    scene.write_text(SCENE)
    out = tmp_path / "full"
    assert main(["run", str(scene), "--out", str(out), "--quiet"]) == 3
    err = capsys.readouterr().err
    assert "MiB free in" in err and "the run stops here" in err and "Traceback" not in err
    for name in ("gauges.nc", "farfield.nc", "diagnostics.nc"):
        with xr.open_dataset(out / name, engine="h5netcdf") as ds:
            assert 1 <= ds.sizes["time"] < 31 and np.isfinite(ds["time"].values).all()
            if "eta" in ds:
                assert np.isfinite(ds["eta"].values).all()


def test_a_full_disk_prints_one_line_and_no_traceback_at_exit(tmp_path):
    """In a process of its own: the interpreter's exit hook flushes again, and a file that
    had hit the full disk raised a second time there (a traceback after the one line)."""
    import subprocess
    import sys

    scene = tmp_path / "s.toml"
    scene.write_text(SCENE)
    script = ("import sys\nimport coupler.output.space as space\nimport coupler.output.netcdf as nc\n"
              "n = [0]\n"
              "def free(folder):\n    n[0] += 1\n    return 10 ** 12 if n[0] <= 20 else 2 ** 20\n"
              "space.free_bytes = free\nnc.FLUSH_SECONDS = 0.0\n"
              "from coupler.cli import main\n"
              f"sys.exit(main(['run', {str(scene)!r}, '--out', {str(tmp_path / 'o')!r}, '--quiet']))\n")
    r = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120)
    assert r.returncode == 3, r.stderr[-2000:]
    assert "the run stops here" in r.stderr and "Traceback" not in r.stderr and "Exception ignored" not in r.stderr


def test_a_checkpoint_or_file_of_the_older_layout_is_refused(tmp_path, capsys):
    """Session 19 wrote kinematics.nc's u, w as (time, z, x): a resumed old (time, x, z) file
    took the new records reshaped without an error (u off by 0.07 where |u| <= 0.05)."""
    import h5py

    scene, full = _full_run(tmp_path, text=SCENE + "[kinematics]\nx = [6.0, 7.0, 8.0]\nz = [-0.5, -0.2]\n")
    old_fmt = tmp_path / "old_fmt"
    shutil.copytree(full, old_fmt)
    for p in old_fmt.glob("checkpoint_*.h5"):
        with h5py.File(p, "a") as f:
            del f.attrs["checkpoint_format"]
    capsys.readouterr()
    assert main(["run", str(scene), "--restart", str(old_fmt), "--quiet"]) == 2
    assert "checkpoints of format 2: these have format 1" in capsys.readouterr().err
    old_layout = tmp_path / "old_layout"
    shutil.copytree(full, old_layout)
    with xr.open_dataset(full / "kinematics.nc", engine="h5netcdf") as ds:
        swapped = ds.load().transpose("time", "x", "z")
    (old_layout / "kinematics.nc").unlink()
    swapped.to_netcdf(old_layout / "kinematics.nc", engine="h5netcdf")
    assert main(["run", str(scene), "--restart", str(old_layout), "--quiet"]) == 2
    assert "kinematics.nc has u('time', 'x', 'z'), this version writes u('time', 'z', 'x')" in capsys.readouterr().err


def _farfield_time(checkpoint) -> float:
    """The clock of the far field inside an in-process coupled checkpoint."""
    import h5py

    found = []
    with h5py.File(checkpoint, "r") as f:
        f.visititems(lambda name, obj: found.append(float(obj.attrs["time"]))
                     if str(obj.attrs.get("__type__", "")).endswith(":PotentialFlowModel") else None)
    assert len(found) == 1
    return found[0]


def test_the_checkpoint_at_a_fixed_sph_start_holds_the_far_field_at_that_time(tmp_path, capsys):
    """With coupling.sph_start the SPH jumped to its start and wrote its checkpoint there
    while the in-process far field was still at t = 0 (it stepped to the start in the first
    SPH step): named 0.25 s, the checkpoint held a far field at 0 s, and a restart from it
    redid the far field's run to the start. The far field is now stepped to the start's
    frames first, as the arrival rule's scan steps it; the run is unchanged."""
    from pathlib import Path

    scene = Path(__file__).resolve().parents[2] / "configs" / "coupled_stokes2.toml"
    sets = [a for kv in ("sph.dp=0.1", "sph.buffer_width=0.5", "run.duration=0.35", "coupling.sph_start=0.25",
                         "run.checkpoint_interval=0.1", "sph.output_interval=0.1") for a in ("--set", kv)]
    full = tmp_path / "full"
    assert main(["run", str(scene), "--out", str(full), "--quiet"] + sets) == 0
    start = full / "checkpoint_inprocess_0.250000000.h5"
    assert _farfield_time(start) == pytest.approx(0.25, abs=1e-12)
    part = tmp_path / "part"
    shutil.copytree(full, part)
    (part / "checkpoint_inprocess_0.300000000.h5").unlink()
    capsys.readouterr()
    assert main(["run", str(scene), "--restart", str(part), "--quiet"] + sets) == 0
    assert "restarted from the checkpoint at t = 0.25" in capsys.readouterr().err
    for name in ("farfield.nc", "kinematics.nc", "gauges.nc", "sph_gauges.nc", "sph_diagnostics.nc"):
        with xr.open_dataset(full / name, engine="h5netcdf") as a, xr.open_dataset(part / name, engine="h5netcdf") as b:
            assert a.sizes == b.sizes, name
            np.testing.assert_array_equal(b["time"].values, a["time"].values)
            for v in a.data_vars:
                np.testing.assert_allclose(b[v].values, a[v].values, rtol=0, atol=1e-10, err_msg=f"{name}:{v}")


def test_a_fresh_run_over_a_completed_runs_checkpoints_keeps_its_own(tmp_path, capsys):
    """A shorter fresh run into the folder of a completed longer one: the old run's
    checkpoints (t = 2, 3 s) were every role's newest times, so pruning deleted the new
    run's own (t = 1 s) as it wrote them and a restart would have resumed the old run's
    state over the new run's files. They are now deleted first, with a line saying so."""
    scene, full = _full_run(tmp_path)
    capsys.readouterr()
    assert main(["run", str(scene), "--out", str(full), "--quiet", "--set", "run.duration=1.5"]) == 0
    assert "deleted the 2 checkpoints of the completed earlier run" in capsys.readouterr().err
    assert sorted(p.name for p in full.glob("checkpoint_*.h5")) == ["checkpoint_inprocess_1.000000000.h5"]


@pytest.mark.parametrize("status", ["interrupted", "stopped", "running"])
def test_a_fresh_run_over_an_unfinished_runs_checkpoints_is_refused(tmp_path, capsys, status):
    """An unfinished run's checkpoints can still continue it (--restart): a fresh run into
    its folder is refused before any work, naming the folder and both ways out, and leaves
    every file as it was."""
    import json

    scene, full = _full_run(tmp_path)
    info = json.loads((full / "run_info.json").read_text())
    info.update(status=status, stopped_at_s=2.5)
    (full / "run_info.json").write_text(json.dumps(info))
    before = {p.name: p.read_bytes() for p in full.iterdir()}
    capsys.readouterr()
    assert main(["run", str(scene), "--out", str(full), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert f"option '--out' = '{full}' is not allowed" in err
    assert f"holds 2 of a run that did not complete ({status} at t = 2.5 s)" in err
    assert f"--restart {full}" in err and "checkpoint_*.h5 first" in err
    assert {p.name: p.read_bytes() for p in full.iterdir()} == before
    # the restart it points to is accepted (the interrupted run continues)
    assert main(["run", str(scene), "--restart", str(full), "--quiet"]) == 0


def test_a_fresh_run_over_checkpoints_no_restart_can_use_deletes_them(tmp_path, capsys):
    """An MPI job stopped during the SPH's wait leaves the far field's checkpoints alone, with
    no common time (`--restart` refuses them): the run's docs say to run it again, and a fresh
    run into the folder goes ahead and deletes them."""
    import json

    scene = tmp_path / "s.toml"
    scene.write_text(SCENE)
    out = tmp_path / "waited"
    out.mkdir()
    (out / "checkpoint_farfield_1.000000000.h5").write_bytes(b"the wait's")
    (out / "run_info.json").write_text(json.dumps({"status": "interrupted", "stopped_at_s": 1.5}))
    assert main(["run", str(scene), "--out", str(out), "--quiet"]) == 0
    assert "of an earlier run that no restart can continue" in capsys.readouterr().err
    assert sorted(p.name for p in out.glob("checkpoint_*.h5")) == [
        "checkpoint_inprocess_2.000000000.h5", "checkpoint_inprocess_3.000000000.h5"]


def test_a_fresh_run_keeps_an_unfinished_runs_checkpoints_beside_another_roles(tmp_path):
    """A folder used by an MPI job and then, before session 37's check, by a one-process run
    that was interrupted holds both runs' checkpoints. `--restart` continues the one-process
    run (its role alone shares a time); the roles together are not one of a run's role sets,
    and a fresh run deleted them all, saying no restart could continue them."""
    import json

    from coupler.restart import checkpoints, clear_for_fresh_run
    from coupler.schema import SceneError

    out = tmp_path / "mixed"
    out.mkdir()
    for name in ("farfield_3.000000000", "sph_3.000000000", "inprocess_1.000000000", "inprocess_2.000000000"):
        (out / f"checkpoint_{name}.h5").write_bytes(b"x")
    (out / "run_info.json").write_text(json.dumps({"status": "interrupted", "stopped_at_s": 2.5}))
    assert sorted(checkpoints(out)["inprocess"]) == ["1.000000000", "2.000000000"]   # what --restart takes
    with pytest.raises(SceneError, match="holds 4 of a run that did not complete"):
        clear_for_fresh_run(out)
    assert len(list(out.glob("checkpoint_*.h5"))) == 4


def test_a_fresh_run_names_a_missing_run_info_json(tmp_path):
    """Checkpoints without run_info.json (copied in, or a run of an older version): the
    refusal said that run_info.json "gives no status", as if it were there."""
    from coupler.restart import clear_for_fresh_run
    from coupler.schema import SceneError

    out = tmp_path / "bare"
    out.mkdir()
    (out / "checkpoint_inprocess_1.000000000.h5").write_bytes(b"x")
    with pytest.raises(SceneError, match=r"did not complete \(the folder has no run_info.json\)"):
        clear_for_fresh_run(out)
    (out / "run_info.json").write_text("{not json")
    with pytest.raises(SceneError, match=r"did not complete \(its run_info.json does not read\)"):
        clear_for_fresh_run(out)
