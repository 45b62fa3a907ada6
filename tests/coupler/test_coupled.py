"""Coupled runs end to end: in-process, file and MPI sources; fallback; faults under MPI."""
from __future__ import annotations

import json
import math
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numba
import numpy as np
import pytest
import xarray as xr

from coupler.cli import main

ROOT = Path(__file__).resolve().parents[2]
SCENE = ROOT / "configs" / "coupled_stokes2.toml"
# SPH from t = 0 (coupling.arrival_threshold = 0): the wave reaches the inlet after 3 s
QUICK = ["--set", "sph.dp=0.05", "--set", "run.duration=0.2", "--set", "sph.output_interval=0.1",
         "--set", "coupling.arrival_threshold=0", "--quiet"]
BIN = Path(sys.executable).parent


def gauges(d: Path) -> np.ndarray:
    with xr.open_dataset(d / "sph_gauges.nc", engine="h5netcdf") as ds:
        return ds["eta"].values.copy()


def run_mpi(args, timeout=240, env=None):
    cmd = [str(BIN / "mpiexec"), "-n", "2", str(BIN / "wavecouple"), "run", str(SCENE)] + args
    return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout,
                          env={**os.environ, **(env or {})})


# tracked: a fluid particle and the first buffer particle (dp 0.05: 6580 fluid particles, ids 0-6579)
TRACKED = ["--set", "sph.track_ids=[0,6580]"]
WITH_TRACKS = ("sph_gauges.nc", "sph_diagnostics.nc", "gauges.nc", "tracks.nc")
# the module's two reference runs checkpoint every frame and track two particles, so the
# restart tests start from them instead of repeating them (CI time); neither changes the wave
CHECKPOINTED = QUICK + TRACKED + ["--set", "run.checkpoint_interval=0.1"]
# a window of 2 frames (of the job's 6) for the MPI run: see test_mpi_restart_reproduces_...
MPI_CHECKPOINTED = ["--set", "coupling.transport=mpi", "--set", "coupling.window=2"] + CHECKPOINTED


@pytest.fixture(scope="module")
def inprocess_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("inproc")
    assert main(["run", str(SCENE), "--out", str(out)] + CHECKPOINTED) == 0
    return out


@pytest.fixture(scope="module")
def mpi_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("mpi") / "full"
    r = run_mpi(["--out", str(out)] + MPI_CHECKPOINTED)
    assert r.returncode == 0, r.stderr[-3000:]
    return out


def test_inprocess_run_writes_every_output(inprocess_run):
    for name in ("farfield.nc", "kinematics.nc", "sph_gauges.nc", "sph_diagnostics.nc", "particles.h5part",
                 "run_info.json"):
        assert (inprocess_run / name).exists(), name
    assert np.isfinite(gauges(inprocess_run)).all()
    info = json.loads((inprocess_run / "run_info.json").read_text())
    # the cost is recorded with the threads it was measured on (the tradeoff table reads it)
    assert info["threads"] == numba.get_num_threads() and info["steps"] > 0
    assert info["sph_start_s"] == 0.0   # arrival_threshold = 0: from t = 0 (the key was missing)


def test_every_variable_and_coordinate_has_units_and_a_long_name(inprocess_run):
    """CF 3.1 and 3.2 (a CF checker warned on the gauge and probe index coordinates)."""
    files = sorted(inprocess_run.glob("*.nc"))
    assert len(files) >= 4
    for f in files:
        with xr.open_dataset(f, engine="h5netcdf", decode_times=False) as ds:
            for name in list(ds.variables):
                attrs = ds[name].attrs
                assert "units" in attrs and "long_name" in attrs, (f.name, name, attrs)


def test_sph_waits_for_the_far_field_wave(tmp_path):
    """With the default coupling.arrival_threshold (1 % of H/2) the SPH subdomain starts at the
    last interface frame before |eta| there first reaches 0.4 mm; the far field runs from 0."""
    from coupler.scene import load_scene

    out = tmp_path / "wait"
    args = ["sph.dp=0.05", "run.duration=3.4", "sph.output_interval=0.1"]
    assert main(["run", str(SCENE), "--out", str(out), "--quiet"]
                + [a for kv in args for a in ("--set", kv)]) == 0
    scene = load_scene(SCENE, args)
    threshold = 0.01 * scene.wave.height / 2
    t0 = json.loads((out / "run_info.json").read_text())["sph_start_s"]
    with xr.open_dataset(out / "kinematics.nc", engine="h5netcdf") as k:
        t, eta = k.time.values, np.abs(k.eta.values).max(axis=1)
    assert t[0] == 0.0
    crossing = t[np.argmax(eta >= threshold)]
    assert 2.5 < crossing < 3.4
    assert crossing - 0.1 - 1e-9 <= t0 < crossing and eta[t <= t0 + 1e-9].max() < threshold
    with xr.open_dataset(out / "sph_gauges.nc", engine="h5netcdf") as g:
        assert g.time.values[0] == pytest.approx(t0) and np.isfinite(g.eta.values).all()
    with xr.open_dataset(out / "sph_diagnostics.nc", engine="h5netcdf") as d:
        m = d.total_mass.values
        assert d.time.values[0] == pytest.approx(t0) and np.abs(m / m[0] - 1).max() < 1e-12
    # over MPI the SPH rank scans the frames it receives: the same start and the same wave
    r = run_mpi(["--out", str(tmp_path / "wait_mpi"), "--set", "coupling.transport=mpi", "--quiet"]
                + [a for kv in args for a in ("--set", kv)])
    assert r.returncode == 0, r.stderr
    assert json.loads((tmp_path / "wait_mpi" / "run_info.json").read_text())["sph_start_s"] == t0
    # to round-off: run by themselves the two are bitwise equal, but inside the whole suite
    # the in-process gauges once differed by 3e-16 m (cause not traced)
    np.testing.assert_allclose(gauges(tmp_path / "wait_mpi"), gauges(out), rtol=0, atol=1e-12)


@pytest.mark.parametrize("duration, threshold", [(4.0, 0.99), (2.03, 0.01)])
def test_sph_that_the_wave_never_reaches_does_not_run_and_says_so(tmp_path, capsys, duration, threshold):
    """Linear theory has the wave at the inlet by 3.4 s, but 99 % of H/2 is not reached by 4 s;
    1 % is not reached by 2.03 s, a run's end between two frames (0.05 s apart), where the
    SPH "started" at the frame before it, 2.0 s, until session 34."""
    out = tmp_path / "never"
    assert main(["run", str(SCENE), "--out", str(out), "--set", "sph.dp=0.05", "--set", f"run.duration={duration}",
                 "--set", f"coupling.arrival_threshold={threshold}", "--set", "kinematics.interval=0.07",
                 "--quiet"]) == 0
    err = capsys.readouterr().err
    assert f"did not reach the SPH inlet by t = {duration:g} s" in err and "SPH starts at" not in err
    # the far field still ran to each file's output times up to the end (2.03 s is 29 x 0.07:
    # kinematics.nc ended at 1.96 s, a review found) and to the end itself, with a record there
    # (since session 35, as a far field run alone writes one)
    for name, interval in (("farfield.nc", 0.05), ("kinematics.nc", 0.07)):
        with xr.open_dataset(out / name, engine="h5netcdf") as ds:
            grid = math.floor(duration / interval + 1e-9) * interval
            assert float(ds.time[-1]) == pytest.approx(duration, abs=1e-12), name
            assert float(ds.time[-2]) == pytest.approx(grid if grid < duration - 1e-9 else grid - interval), name
    info = json.loads((out / "run_info.json").read_text())
    assert info["steps"] == 0 and info["sph_start_s"] is None
    assert not (out / "drift.nc").exists() and (out / "farfield.nc").exists()


@pytest.mark.parametrize("sets, fragment", [(["run.duration=2.0"], "t = 3.4 s by linear theory, after "
                                            "run.duration = 2 s"),
                                            (["coupling.inlet_x=100"], "at most about 44.1 m")])
def test_check_warns_of_an_inlet_the_wave_cannot_reach_in_the_run(capsys, sets, fragment):
    """By linear theory the wave reaches x = 13 m at 3.4 s and x = 100 m at 50 s: with the SPH
    waiting for it, a 2 s run, or an inlet at 100 m in a 20 s run, never starts the SPH (the
    second once 'started' it at 2.3 s on a disturbance near the absorption zone)."""
    args = [a for kv in ["sph.dp=0.05", *sets] for a in ("--set", kv)]
    assert main(["check", str(SCENE), *args]) == 0
    out = capsys.readouterr().out
    assert "advice: coupling.inlet_x" in out and "SPH will not run" in out and fragment in out
    assert main(["check", str(SCENE), "--set", "sph.dp=0.05"]) == 0
    assert "SPH will not run" not in capsys.readouterr().out


def test_check_warns_of_gauges_in_the_relaxation_zones(capsys):
    scene = str(Path(__file__).resolve().parents[2] / "configs" / "farfield_stokes2.toml")
    assert main(["check", scene, "--set", "gauges.x=[1.0,15.0]", "--set", "farfield.length=24.0"]) == 0
    out = capsys.readouterr().out
    assert "advice: gauges.x[0] = 1 m lies in the generation zone" in out
    assert "advice: gauges.x[1] = 15 m lies in the absorption zone" in out
    assert "length from farfield.length" in out
    assert main(["check", scene]) == 0
    out = capsys.readouterr().out
    assert "lies in the" not in out and "length from half a wavelength past the last gauge" in out


def test_file_source_run_matches_inprocess(inprocess_run, tmp_path):
    out = tmp_path / "file"
    code = main(["run", str(SCENE), "--out", str(out), "--set", "coupling.transport=file",
                 "--set", f"coupling.file={inprocess_run / 'kinematics.nc'}"] + QUICK)
    assert code == 0
    a, b = gauges(inprocess_run), gauges(out)
    assert a.shape == b.shape
    # the file holds the frames the in-process source sampled, so only round-off separates them
    np.testing.assert_allclose(b, a, rtol=0, atol=1e-9)


def test_kinematics_file_holds_the_inlet_interface_nodes(inprocess_run):
    """The 0.2 s runs above see almost no wave at the inlet yet (|u| ~ 1e-10), so the
    file must be checked where it is: on the in-process source's own interface nodes
    (far-field frame). A double shift by inlet_x once put the columns 13 m downstream and
    the levels on another grid; the file-source run then replayed the wrong place."""
    from coupler.coupled import interface_grid_for
    from coupler.scene import load_scene

    scene = load_scene(SCENE, ["sph.dp=0.05"])   # the dp of QUICK: it sets the buffer width
    grid = interface_grid_for(scene)
    with xr.open_dataset(inprocess_run / "kinematics.nc", engine="h5netcdf") as ds:
        np.testing.assert_allclose(ds["x"].values, grid.x, rtol=0, atol=1e-12)
        np.testing.assert_allclose(ds["z"].values, grid.z, rtol=0, atol=1e-12)
    inlet = scene.coupling.inlet_x
    assert grid.x.min() < inlet <= grid.x.max() + 1e-12 and grid.x.min() >= inlet - 1.0


@pytest.mark.mpi
def test_mpi_run_equals_inprocess_to_1e12(inprocess_run, mpi_run):
    np.testing.assert_allclose(gauges(mpi_run), gauges(inprocess_run), rtol=0, atol=1e-12)
    # the SPH side in full (the MPI far field runs on past the end for frames the SPH may ask for)
    _compare_dirs(inprocess_run, mpi_run, ("sph_gauges.nc", "sph_diagnostics.nc", "tracks.nc"), atol=1e-12)


def test_mpi_scene_on_one_rank_falls_back_or_explains(tmp_path, capsys):
    code = main(["run", str(SCENE), "--out", str(tmp_path / "a"), "--set", "coupling.transport=mpi",
                 "--set", "coupling.fallback=false"] + QUICK)
    assert code == 2
    assert "mpiexec -n 2" in capsys.readouterr().err
    assert not (tmp_path / "a").exists()   # refused before any work: no empty output folder


@pytest.mark.mpi
def test_far_field_fault_stops_the_job_naming_the_rank(tmp_path):
    t0 = time.perf_counter()
    r = run_mpi(["--out", str(tmp_path / "f"), "--set", "coupling.transport=mpi"] + QUICK,
                env={"WAVECOUPLE_INJECT_FAULT": "farfield_step:2"}, timeout=120)
    assert r.returncode != 0
    assert "rank 0 (farfield) failed: RuntimeError: injected far-field fault at step 2" in r.stderr, r.stderr[-3000:]
    assert time.perf_counter() - t0 < 60
    with xr.open_dataset(tmp_path / "f" / "farfield.nc", engine="h5netcdf") as ds:
        assert ds.sizes["time"] >= 1


@pytest.mark.mpi
def test_sph_guard_stops_the_job_naming_the_rank(tmp_path):
    r = run_mpi(["--out", str(tmp_path / "g"), "--set", "coupling.transport=mpi", "--set", "sph.rho_max=1000.5",
                 "--set", "sph.max_excluded_fraction=0.0"] + QUICK, timeout=120)
    assert r.returncode != 0
    assert "[rank 1] (sph): failed: GuardError: SPH guard at step" in r.stderr, r.stderr[-3000:]


@pytest.mark.mpi
def test_killed_rank_ends_the_job(tmp_path):
    out = tmp_path / "k"
    cmd = [str(BIN / "mpiexec"), "-n", "2", str(BIN / "wavecouple"), "run", str(SCENE), "--out", str(out),
           "--set", "coupling.transport=mpi", "--set", "sph.dp=0.05", "--set", "run.duration=30", "--quiet"]
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.time() + 60
        while not (out / "sph_diagnostics.nc").exists() and time.time() < deadline:
            time.sleep(0.5)
        time.sleep(1.0)
        pids = subprocess.run(["pgrep", "-f", str(out)], capture_output=True, text=True).stdout.split()
        ranks = [int(x) for x in pids if int(x) != p.pid]
        assert ranks, "no rank process found"
        t_kill = time.perf_counter()
        os.kill(max(ranks), signal.SIGKILL)
        p.wait(timeout=30)
        assert time.perf_counter() - t_kill < 30
        assert p.returncode != 0
    finally:
        if p.poll() is None:
            p.kill()
            p.wait()
    with xr.open_dataset(out / "farfield.nc", engine="h5netcdf") as ds:
        assert ds.sizes["time"] >= 1


def _compare_dirs(a: Path, b: Path, names=("sph_gauges.nc", "sph_diagnostics.nc", "gauges.nc"), atol=1e-10):
    for name in names:
        with xr.open_dataset(a / name, engine="h5netcdf") as x, xr.open_dataset(b / name, engine="h5netcdf") as y:
            assert x.sizes == y.sizes, name
            np.testing.assert_allclose(y["time"].values, x["time"].values, rtol=0, atol=1e-12)
            for v in x.data_vars:
                np.testing.assert_allclose(y[v].values, x[v].values, rtol=0, atol=atol, err_msg=f"{name}:{v}")


def _stopped_copy(full: Path, dest: Path, t_last: str) -> Path:
    shutil.copytree(full, dest)
    for p in dest.glob(f"checkpoint_*_{t_last}*.h5"):
        p.unlink()
    return dest


def test_inprocess_restart_reproduces_the_uninterrupted_run(inprocess_run, tmp_path, capsys):
    full = inprocess_run
    part = _stopped_copy(full, tmp_path / "part", "0.2")
    capsys.readouterr()
    assert main(["run", str(SCENE), "--restart", str(part)] + CHECKPOINTED) == 0
    assert "restarted from the checkpoint at t = 0.1" in capsys.readouterr().err
    _compare_dirs(full, part, WITH_TRACKS)
    with xr.open_dataset(part / "tracks.nc", engine="h5netcdf") as ds, \
            xr.open_dataset(part / "sph_gauges.nc", engine="h5netcdf") as g:   # on the gauges' schedule
        np.testing.assert_array_equal(ds["time"].values, g["time"].values)
        assert ds["id"].values.tolist() == [0, 6580] and np.isfinite(ds["x"].values).all()
    # the throughput counts the continued steps only (the whole run's came back from the checkpoint)
    info = json.loads((part / "run_info.json").read_text())
    rate = info["particles"] * info["steps"] / info["wall_time_s"]
    assert info["particle_steps_per_s"] == pytest.approx(rate, rel=0.02)


@pytest.mark.slow   # 32 s of a CI near its 15 min on a slow machine; the in-process and MPI restarts stay in CI
def test_restart_of_an_sph_that_waited_reproduces_the_uninterrupted_run(tmp_path, capsys):
    """The SPH started at 3.25 s (coupling.arrival_threshold); a restart from its checkpoint
    at 3.3 s carries on at 3.3 s, not by waiting again, and keeps the start time."""
    ck = ["--set", "sph.dp=0.05", "--set", "run.duration=3.45", "--set", "sph.output_interval=0.1",
          "--set", "run.checkpoint_interval=0.1", "--quiet"]
    full = tmp_path / "full"
    assert main(["run", str(SCENE), "--out", str(full)] + ck) == 0
    assert sorted(p.name for p in full.glob("checkpoint_*.h5"))[-1].startswith("checkpoint_inprocess_3.4")
    part = _stopped_copy(full, tmp_path / "part", "3.4")
    capsys.readouterr()
    assert main(["run", str(SCENE), "--restart", str(part)] + ck) == 0
    assert "restarted from the checkpoint at t = 3.3" in capsys.readouterr().err
    _compare_dirs(full, part)
    assert json.loads((part / "run_info.json").read_text())["sph_start_s"] == 3.25


@pytest.mark.mpi
def test_mpi_restart_reproduces_the_uninterrupted_run(mpi_run, tmp_path):
    """A window of 2 frames (of the job's 6): the far field reaches each checkpoint time up
    to two frames ahead of the SPH, so its saved credit lags the SPH's checkpoint. That made
    every real MPI restart wait for ever (a credit the SPH never gives); now the restored
    credit starts at the checkpoint's frame."""
    full = mpi_run
    part = _stopped_copy(full, tmp_path / "part", "0.2")
    r = run_mpi(["--restart", str(part)] + MPI_CHECKPOINTED, timeout=120)
    assert r.returncode == 0, r.stderr[-3000:]
    _compare_dirs(full, part, WITH_TRACKS)


@pytest.mark.mpi
def test_an_mpi_job_with_a_fixed_sph_start_prunes_the_wait_and_restarts_from_the_start(tmp_path):
    """coupling.sph_start = 0.3 s: the far-field rank writes its checkpoints at 0.1 and 0.2 s
    while the SPH waits, and they stayed to the end (each rank pruned its own only). The
    SPH's checkpoint at its start held no frames (it fetched the start's in its first step),
    so a restart from it stopped: "frame t=0.30000000000000004 was not received"."""
    sets = ["--set", "coupling.transport=mpi", "--set", "sph.dp=0.1", "--set", "sph.buffer_width=0.5",
            "--set", "run.duration=0.45", "--set", "coupling.sph_start=0.3", "--set", "run.checkpoint_interval=0.1",
            "--set", "sph.output_interval=0.1", "--quiet"]
    full = tmp_path / "full"
    r = run_mpi(["--out", str(full)] + sets, timeout=200)
    assert r.returncode == 0, r.stderr[-3000:]
    names = sorted(p.name for p in full.glob("checkpoint_*.h5"))
    assert not [n for n in names if "_0.1" in n or "_0.2" in n], names
    part = _stopped_copy(full, tmp_path / "part", "0.4")
    r = run_mpi(["--restart", str(part)] + sets, timeout=200)
    assert r.returncode == 0, r.stderr[-3000:]
    _compare_dirs(full, part, ("sph_gauges.nc", "sph_diagnostics.nc", "gauges.nc", "kinematics.nc"))


@pytest.mark.mpi
def test_an_mpi_restart_refused_by_the_far_field_build_stops_both_ranks_with_2(mpi_run, tmp_path):
    """The far field's build refuses a folder missing gauges.nc; that ran before its error
    reporting, and the SPH rank waited 120 s for the handshake and exited 3."""
    full = shutil.copytree(mpi_run, tmp_path / "full")
    (full / "gauges.nc").unlink()
    t0 = time.perf_counter()
    r = run_mpi(["--restart", str(full)] + MPI_CHECKPOINTED, timeout=100)
    assert r.returncode == 2, r.stderr[-3000:]
    assert time.perf_counter() - t0 < 40
    assert "a run folder that still holds gauges.nc" in r.stderr and "timed out" not in r.stderr


def test_an_mpi_scene_restarted_on_one_rank_uses_or_names_its_checkpoints(tmp_path, capsys):
    """The one-rank fallback used to drop --restart: it ran from t = 0 over the folder."""
    ck = ["--set", "coupling.transport=mpi", "--set", "run.checkpoint_interval=0.1"] + QUICK
    fb = tmp_path / "fb"
    assert main(["run", str(SCENE), "--out", str(fb)] + ck) == 0      # fallback: in-process checkpoints
    part = _stopped_copy(fb, tmp_path / "fb_part", "0.2")
    capsys.readouterr()
    assert main(["run", str(SCENE), "--restart", str(part)] + ck) == 0
    assert "restarted from the checkpoint at t = 0.1" in capsys.readouterr().err
    _compare_dirs(fb, part, ("sph_gauges.nc", "gauges.nc"))
    mpi_like = tmp_path / "mpi_like"
    mpi_like.mkdir()
    for role in ("farfield", "sph"):
        shutil.copy(next(part.glob("checkpoint_inprocess_*.h5")), mpi_like / f"checkpoint_{role}_0.100000000.h5")
    assert main(["run", str(SCENE), "--restart", str(mpi_like)] + ck) == 2
    assert "the folder's checkpoints are an MPI job's: restart it under `mpiexec -n 2`" in capsys.readouterr().err


@pytest.mark.mpi
def test_mpi_job_refuses_a_track_id_beyond_its_particles_and_exits_2(tmp_path):
    """Both ranks load the scene the same way and refuse the id before any folder exists (the
    SPH rank's model keeps the same check as built; a refusal there reaches the far-field
    rank, which would otherwise wait for it: coupler.mpi_run)."""
    r = run_mpi(["--out", str(tmp_path / "o"), "--set", "coupling.transport=mpi", "--set",
                 "sph.track_ids=[5,999999999]"] + QUICK, timeout=120)
    assert r.returncode == 2, r.stderr[-3000:]
    assert "scene key 'sph.track_ids[1]' = 999999999 is not allowed: a particle id 0 <= id < " in r.stderr
    assert "Traceback" not in r.stderr and not (tmp_path / "o").exists()


def _one_rank_cannot(what: str, tmp_path):
    script = ROOT / "tests" / "coupler" / "mpi_scripts" / "folder_error.py"
    cmd = [str(BIN / "mpiexec"), "-n", "2", sys.executable, str(script), what, str(SCENE), "--out",
           str(tmp_path / "o"), "--set", "coupling.transport=mpi"] + QUICK
    try:
        return subprocess.run(cmd, capture_output=True, text=True, timeout=90)
    except subprocess.TimeoutExpired:
        pytest.fail("the job hung: rank 0 waited for the rank that had stopped")


@pytest.mark.mpi
def test_an_output_folder_that_one_rank_cannot_create_refuses_the_job_on_both(tmp_path):
    """Rank 1 cannot create --out (injected: tests/coupler/mpi_scripts/folder_error.py), rank 0
    can. Rank 0 used to go on into the fresh-folder broadcast and wait there for rank 1, which
    had exited: the job hung until the launcher was killed. Both ranks must now exit 2 with one
    message naming --out and the rank, within seconds."""
    r = _one_rank_cannot("folder", tmp_path)
    assert r.returncode == 2, r.stdout[-2000:] + r.stderr[-3000:]
    expected = ("option '--out' = '" + str(tmp_path / "o") + "' is not allowed: a folder that can be created "
                "(injected by the test), on every rank of the job; rank 1 could not")
    assert r.stderr.count(expected) == 1, r.stderr[-3000:]
    assert "Traceback" not in r.stderr and "BAD TERMINATION" not in r.stdout + r.stderr
    assert not list((tmp_path / "o").glob("*"))   # rank 0 made the folder, nobody wrote in it


@pytest.mark.mpi
def test_a_rank_that_stops_before_the_job_starts_does_not_leave_the_other_waiting(tmp_path):
    """Rank 1 is refused while it loads the scene (injected), before any collective; rank 0
    used to wait for it for ever at the job's first collective. It now stops at the meeting's
    timeout (5 s in the script) with exit 3, saying the other rank did not come."""
    r = _one_rank_cannot("scene", tmp_path)
    assert r.returncode != 0, r.stderr[-3000:]
    assert "scene file that can be read (injected by the test)" in r.stderr   # rank 1's own message
    assert ("wavecouple: rank 0: the other rank did not reach the start of the job within 5 s: it stopped "
            "before (its own message says why)") in r.stderr, r.stderr[-3000:]
    assert "Traceback" not in r.stderr and "BAD TERMINATION" not in r.stdout + r.stderr


@pytest.mark.mpi
@pytest.mark.parametrize("failure, code", [("refuse", 2), ("crash", 3)])
def test_an_sph_rank_failing_as_it_builds_stops_the_far_field_with_its_code(tmp_path, failure, code):
    """The SPH rank fails before its first step (injected: tests/coupler/mpi_scripts/
    sph_build_error.py). This job's 7 frames all fit in MPI's eager buffers and its window,
    so the far field's sends complete whatever the SPH rank does; it must still wait for
    the SPH rank's DONE or ERROR (it used to exit 0, and the SPH rank hung in
    MPI_Finalize on its undelivered error until the launcher killed it)."""
    script = ROOT / "tests" / "coupler" / "mpi_scripts" / "sph_build_error.py"
    cmd = [str(BIN / "mpiexec"), "-n", "2", sys.executable, str(script), failure, str(SCENE), "--out",
           str(tmp_path / "o"), "--set", "coupling.transport=mpi"] + QUICK
    t0 = time.perf_counter()
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert r.returncode == code, r.stdout[-2000:] + r.stderr[-3000:]
    assert "wavecouple[rank 0] (farfield): coupled job stopped: rank 1 (sph) failed:" in r.stderr
    assert "injected by the test" in r.stderr and "BAD TERMINATION" not in r.stdout + r.stderr
    assert time.perf_counter() - t0 < 60
    assert not (tmp_path / "o" / "mpi_farfield.json").exists()   # written only by a rank that ended well


@pytest.mark.mpi
def test_mpi_frames_above_the_eager_limit_end_the_job(tmp_path):
    """22 KB frames (coupling.interface_dx = 0.01) complete their send only when received:
    the far field's last frames, which the SPH never needs, used to hold it in its final
    wait for ever (60 s and exit 3 before the closing handshake). The SPH rank now drains
    them before its DONE."""
    out = tmp_path / "big"
    # the hang ended in the far field's 60 s timeout and exit 3: the exit code tells, not a
    # wall-clock bound (75 s on a loaded machine for a job of about 25 s)
    r = run_mpi(["--out", str(out), "--set", "coupling.transport=mpi", "--set", "coupling.interface_dx=0.01"]
                + QUICK, timeout=240)
    assert r.returncode == 0, r.stderr[-3000:]
    info = json.loads((out / "mpi_farfield.json").read_text())
    assert info["bytes_per_frame"] > 16 * 1024
    for role in ("farfield", "sph"):   # the waits are counted over the whole rank
        info = json.loads((out / f"mpi_{role}.json").read_text())
        assert info["wait_wall_s"] <= info["rank_wall_s"] and info["wall_time_s"] <= info["rank_wall_s"]


@pytest.mark.mpi
def test_ranks_started_on_different_scenes_stop_with_the_same_message(tmp_path):
    common = ["run", str(SCENE), "--out", str(tmp_path / "h"), "--set", "coupling.transport=mpi"] + QUICK
    cmd = [str(BIN / "mpiexec"), "-n", "1", str(BIN / "wavecouple")] + common + \
          [":", "-n", "1", str(BIN / "wavecouple")] + common + ["--set", "sph.alpha=0.02"]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert r.returncode != 0
    import re

    # whole messages, wherever mpiexec's forwarding interleaves the two ranks' lines
    msgs = re.findall(r"coupled job stopped: (handshake mismatch on .*? --set overrides)", r.stderr)
    assert len(msgs) == 2 and msgs[0] == msgs[1], r.stderr[-2000:]
    assert "handshake mismatch on 'scene_sha256'" in msgs[0]


def test_report_writes_figures_and_table(inprocess_run, tmp_path, capsys):
    figs = tmp_path / "figs"
    assert main(["report", str(inprocess_run), "--out", str(figs)]) == 0
    out = capsys.readouterr().out
    assert "amp err" in out and "summary.json" in out
    for name in ("gauges.png", "mass.png", "summary.json", f"displacement_{inprocess_run.name}.png"):
        assert (figs / name).exists(), name
    summary = json.loads((figs / "summary.json").read_text())
    assert all("_history" not in g for r in summary for g in r.get("gauges", []))   # arrays stay out
    assert main(["report", str(tmp_path / "missing")]) == 2


@pytest.mark.mpi
@pytest.mark.parametrize("exchange, sph_start, checkpoint", [(None, None, None), (0.13, None, None),
                                                             (0.13, 0.5, None), (None, None, 0.17)])
def test_mpi_far_field_frames_equal_the_in_process_ones_exactly(tmp_path, exchange, sph_start, checkpoint):
    """The in-process source once stepped dt - 1e-15 where the MPI rank's time loop steps
    dt, which reset the far field's solver history: frames differed by 6e-13 m by 0.6 s
    (1e-7 m later in the 20 s main job, and the SPH gauges by 1 mm). Far field only here
    (the wave reaches the inlet after 3 s). With exchanges every 0.13 s, which do not divide
    the 0.05 s outputs, both land a step on each output: the in-process far field wrote at
    the first exchange step past each output time until session 34 (0, 0.0867, 0.13, ...).
    With the SPH started at 0.5 s the in-process far field steps to its first frame in one
    call and must land on the frame times on the way too (a review of that change found
    1.7e-4 m there). Checkpoints every 0.17 s, off the output grid: the MPI rank's time loop
    lands a step on each, and until session 35 the in-process far field did not."""
    sets = ["--set", "sph.dp=0.05", "--set", "run.duration=0.6", "--quiet"]
    if checkpoint is not None:
        sets += ["--set", f"run.checkpoint_interval={checkpoint}"]
    if exchange is not None:
        sets += ["--set", f"coupling.exchange_interval={exchange}"]
    if sph_start is not None:
        sets += ["--set", f"coupling.sph_start={sph_start}"]
    assert main(["run", str(SCENE), "--out", str(tmp_path / "in")] + sets) == 0
    r = run_mpi(["--out", str(tmp_path / "mpi"), "--set", "coupling.transport=mpi"] + sets)
    assert r.returncode == 0, r.stderr[-3000:]
    # the advice a run in one process prints, once (rank 0), --quiet or not (none before session 34)
    if sph_start is None:
        assert r.stderr.count("wavecouple: advice: coupling.inlet_x = 13 m") == 1, r.stderr[-3000:]
        assert "so the SPH will not run" in r.stderr
    assert "builds:" not in r.stderr
    with xr.open_dataset(tmp_path / "mpi" / "kinematics.nc", engine="h5netcdf") as a, \
            xr.open_dataset(tmp_path / "in" / "kinematics.nc", engine="h5netcdf") as b:
        # the MPI rank steps on for the frames the SPH side may ask beyond the end, and writes
        # up to the end only, as the in-process far field does (it wrote on until session 35)
        np.testing.assert_array_equal(b.time.values, np.round(np.arange(13) * 0.05, 12))
        np.testing.assert_array_equal(a.time.values, b.time.values)
        for v in ("eta", "u", "w"):
            np.testing.assert_array_equal(a[v].values, b[v].values, err_msg=v)


@pytest.mark.mpi
def test_far_field_files_end_with_a_record_at_the_run_end_in_one_process_and_over_mpi(tmp_path):
    """A run end off the output grid (0.3 s against 1 s outputs): the far field's files hold
    the start and the end, as a far field run alone and the SPH's files do, in one process
    and over MPI alike. Until session 35 the in-process far field wrote t = 0 only and the
    MPI rank's files ended at its own later stop, 0.3588 s."""
    sets = ["--quiet", "--set", "sph.dp=0.05", "--set", "coupling.arrival_threshold=0",
            "--set", "run.duration=0.3", "--set", "run.output_interval=1"]
    assert main(["run", str(SCENE), "--out", str(tmp_path / "in")] + sets) == 0
    r = run_mpi(["--out", str(tmp_path / "mpi"), "--set", "coupling.transport=mpi"] + sets)
    assert r.returncode == 0, r.stderr[-3000:]
    for name in ("farfield.nc", "gauges.nc", "kinematics.nc", "diagnostics.nc", "sph_gauges.nc"):
        with xr.open_dataset(tmp_path / "mpi" / name, engine="h5netcdf") as a, \
                xr.open_dataset(tmp_path / "in" / name, engine="h5netcdf") as b:
            assert b.time.values.tolist() == [0.0, 0.3], name
            assert a.time.values.tolist() == [0.0, 0.3], name
            for v in b.data_vars:
                if "time" in b[v].dims:
                    np.testing.assert_array_equal(a[v].values, b[v].values, err_msg=f"{name}: {v}")


def test_inout_outlet_waits_until_the_far_field_wave_can_reach_it():
    """InOut U+'s outlet imposes its target wave only once the wave that enters at the inlet
    can have reached the outlet gauge. In a coupled scene the wave leaves the far field's
    generation zone at t = 0 and reaches the outlet after (inlet_x - zone edge + x_gauge) / c_g;
    before the fix the outlet ramped in from x_gauge / c_g, driving a developed wave into the
    still water of an SPH tank the wave had not reached (review of session 18)."""
    import math

    from coupler.coupled import attach_inlet, interface_grid_for, target_wave
    from coupler.scene import load_scene
    from coupler.sources import AnalyticSource
    from sph.inlets import build_flume

    scene = load_scene(SCENE, ["sph.inlet='inout_u_plus'", "sph.dp=0.1", "sph.buffer_width=0.5"])
    model = build_flume(scene.sph)
    wave = target_wave(scene)
    source = AnalyticSource(wave, interface_grid_for(scene), 0.02)
    attach_inlet(scene, model, None, source=source)
    inlet = model.boundary_conditions[-1]
    kh = wave.k * scene.wave.depth
    cg = 0.5 * wave.c * (1 + 2 * kh / math.sinh(2 * kh))     # linear group velocity, by hand
    lay = scene.farfield_layout()
    arrival = (lay["inlet_x"] - lay["generation"] + inlet.x_gauge_out) / cg
    ramp = scene.farfield.ramp_periods * wave.period
    assert inlet._ramp_out(arrival - 1e-6) == 0.0
    assert inlet._outlet_target(arrival - 1e-6)[0] == 0.0
    s = 0.5 * ramp
    assert inlet._ramp_out(arrival + s) == pytest.approx(0.5 * (1 - math.cos(math.pi * s / ramp)), rel=1e-9)
    assert inlet._ramp_out(arrival + ramp + 1e-6) == 1.0
    # the analytic source's own outlet (no far field) still ramps in from t = 0 at the inlet
    plain = load_scene(ROOT / "configs" / "stokes2_intermediate.toml", ["sph.inlet='inout_u_plus'", "sph.dp=0.1",
                                                                        "sph.buffer_width=0.5"])
    from coupler.coupled import outlet_ramps

    w = target_wave(plain)
    kh = w.k * plain.wave.depth
    cg = 0.5 * w.c * (1 + 2 * kh / math.sinh(2 * kh))
    (start, duration), = outlet_ramps(plain, 2.0)
    assert start == pytest.approx(2.0 / cg, rel=1e-9)
    assert duration == pytest.approx(plain.sph.ramp_periods * w.period, rel=1e-12)


@pytest.mark.parametrize("dp, gauge_offset", [(0.04, 6.0), (0.05, 3.0), (0.02, 8.0)])
def test_inout_target_eta_is_the_wave_at_its_gauge(dp, gauge_offset):
    """InOut U+ reads its target eta at the inlet gauge (gauge_offset dp inside the fluid) from
    the interface grid. The grid used to end a wave height and dp past the interface, and
    beyond its last column it clamps: at dp 0.04 and gauge_offset 6 the target was 5.9 mm
    (15 % of the amplitude) off (session 30's review). Reference: raschii's eta at the gauge."""
    from coupler.coupled import attach_inlet, interface_grid_for, target_wave, x_offset
    from coupler.scene import load_scene
    from coupler.sources import AnalyticSource
    from sph.inlets import build_flume

    scene = load_scene(ROOT / "configs" / "stokes2_intermediate.toml",
                       ["sph.inlet='inout_u_plus'", f"sph.dp={dp}", f"sph.gauge_offset={gauge_offset}"])
    model = build_flume(scene.sph)
    wave = target_wave(scene)
    grid = interface_grid_for(scene)
    attach_inlet(scene, model, None, source=AnalyticSource(wave, grid, 0.02))
    inlet = model.boundary_conditions[-1]
    x = inlet.x_gauge_in
    assert x == pytest.approx(gauge_offset * dp)
    a = 0.5 * scene.wave.height
    for t in np.linspace(0.0, wave.period, 9):
        got = float(np.ravel(inlet.kin.eta(np.array([x]), t))[0])
        exact = float(np.ravel(wave.eta(np.array([x + x_offset(scene)]), t))[0])
        # linear interpolation between columns L/64 apart: (k dx)^2 / 8 = 0.12 % of the amplitude
        assert abs(got - exact) < 0.005 * a, (t, got, exact)
