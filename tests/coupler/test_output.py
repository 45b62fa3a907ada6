"""Output files: readable by xarray after every record, CF attributes, H5Part layout."""
from __future__ import annotations

from pathlib import Path

import h5py
import numpy as np
import pytest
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


KILLED = sorted((Path(__file__).parents[1] / "data").glob("h5part_killed_mid_write_*.h5part"))


def test_the_killed_writers_files_are_there():
    """The parametrised tests below would pass on no file at all (tests/data/README.md)."""
    assert [p.stem.rsplit("_", 1)[1] for p in KILLED] == ["index", "newest", "node"]


@pytest.mark.parametrize("path", KILLED, ids=[p.stem for p in KILLED])
def test_a_particles_file_a_kill_left_damaged_reads_to_the_damage(path, tmp_path):
    """Files a SIGKILL left damaged mid-write (tests/data/README.md): listing the steps
    failed (or the newest step did not open), and count_steps, the drift's snapshot list and
    the report raised. Every step before the damage reads by name, with its time."""
    from coupler.drift import _snapshots
    from coupler.output.h5part import readable_steps

    readable, problem = readable_steps(path)
    assert len(readable) >= 2 and problem is not None
    assert count_steps(path) == len(readable)
    steps, times = _snapshots(path)
    assert steps == readable
    np.testing.assert_allclose(times, 0.1 * np.array(readable))
    for k in readable:
        s = read_step(path, k)
        assert s["x"].shape == (40,) and s["time"] == pytest.approx(0.1 * k)


@pytest.mark.parametrize("path", KILLED, ids=[p.stem for p in KILLED])
def test_the_kill_benchmark_counts_a_damaged_file_as_unreadable(path):
    """benchmarks/kill_robustness.py read the file back with count_steps and read_step, which
    now pass over the damage: two of the three kinds it found counted as readable."""
    from benchmarks.kill_robustness import readable

    assert readable("h5part", path)[0] is False


@pytest.mark.parametrize("path", KILLED, ids=[p.stem for p in KILLED])
def test_a_damaged_particles_file_is_rewritten_by_repair_and_by_a_restart(path, tmp_path, capsys):
    """`python -m coupler.output.repair` keeps every readable step; a restart's truncate
    keeps the checkpoint's count (deleting the damaged step itself failed); both leave a
    file that lists whole in a fresh process (as ParaView reads it) and takes new steps."""
    import shutil
    import subprocess
    import sys

    from coupler.output import repair
    from coupler.output.h5part import readable_steps

    readable, _ = readable_steps(path)
    n = len(readable)
    fixed = tmp_path / "repaired.h5part"
    shutil.copy(path, fixed)
    assert repair.main([str(fixed)]) == 0
    assert f"rewritten with its {n} readable steps" in capsys.readouterr().out
    listed = subprocess.run([sys.executable, "-c", "import h5py, sys; print(len(list(h5py.File(sys.argv[1], 'r'))))",
                             str(fixed)], capture_output=True, text=True)
    assert listed.stdout.strip() == str(n), listed.stderr
    assert readable_steps(fixed) == (list(range(n)), None)
    np.testing.assert_allclose([read_step(fixed, i)["time"] for i in range(n)], 0.1 * np.array(readable))

    restarted = tmp_path / "restarted.h5part"
    shutil.copy(path, restarted)
    H5PartWriter.resume = True
    try:
        w = H5PartWriter(restarted)
    finally:
        H5PartWriter.resume = False
    w.n = readable[-1]               # the checkpoint's count: every readable step but the last
    w.truncate()
    assert w.n == n - 1
    a = np.ones((40, 2))
    w.write(9.9, a, a, a[:, 0], a[:, 0], np.arange(40), np.zeros(40, int))
    assert readable_steps(restarted) == (list(range(n)), None)
    np.testing.assert_array_equal(read_step(restarted, n - 1)["x"], 1.0)


def test_repair_says_why_a_file_it_cannot_open_is_not_repaired(tmp_path, capsys):
    """An empty file (a process killed while creating it), a missing one or one that is not
    HDF5: `python -m coupler.output.repair` stopped with a traceback; now one line, exit 2 (bad
    input, as the CLI's)."""
    from coupler.output import repair

    empty = tmp_path / "particles.h5part"
    empty.write_bytes(b"")
    for path in (empty, tmp_path / "missing.h5part"):
        assert repair.main([str(path)]) == 2
        err = capsys.readouterr().err
        assert err.startswith(f"{path}: does not open as HDF5") and "nothing to repair from" in err


def test_the_report_says_nothing_of_the_damage_in_another_scenes_particles_file(tmp_path):
    """A damaged particles.h5part that another scene left in the folder is named and skipped as
    stale (report.stale_outputs); the damage line said the report read its steps."""
    import json
    import shutil

    from coupler.report import damaged_particles, stale_outputs

    shutil.copy(KILLED[1], tmp_path / "particles.h5part")      # scene_sha256 = 0...0
    assert "Step#10 does not open" in damaged_particles(tmp_path)
    (tmp_path / "run_info.json").write_text(json.dumps({"status": "completed", "scene_sha256": "1" * 64}))
    assert stale_outputs(tmp_path) == ["particles.h5part"]
    assert damaged_particles(tmp_path) is None


def test_rewriting_a_damaged_file_on_a_full_disk_stops_with_the_disk_full_error(tmp_path, monkeypatch):
    """rebuild (a restart's truncate, repair) copies the file: on a full disk it failed inside
    the copy with h5py's error and left the part it had copied beside the file. Now
    DiskFullError, naming the rewrite, before it starts, the file as it was; repair says it
    in a line (exit 3, a full disk as a run's)."""
    import shutil

    from coupler.output import space
    from coupler.output.h5part import rebuild

    path = tmp_path / "particles.h5part"
    shutil.copy(KILLED[1], path)
    before = path.read_bytes()
    monkeypatch.setattr(space, "free_bytes", lambda folder: 0)
    with pytest.raises(space.DiskFullError, match="a rewrite of particles.h5part"):
        rebuild(path)
    assert path.read_bytes() == before and sorted(p.name for p in tmp_path.iterdir()) == ["particles.h5part"]
    from coupler.output import repair

    assert repair.main([str(path)]) == 3 and path.read_bytes() == before   # a full disk, as a run's


def test_a_full_disk_while_starting_up_is_one_line_and_exit_3(tmp_path, monkeypatch, capsys):
    """A restart rewrites a damaged particles file before its time loop (H5PartWriter.truncate);
    a full disk there raised DiskFullError through the CLI as a traceback (cli._main re-raised
    startup errors). Now one line and exit 3, as a full disk in the loop."""
    from pathlib import Path as P

    from coupler import cli
    from coupler.output.space import DiskFullError

    def full(*a, **k):
        raise DiskFullError("too little free space for a rewrite of particles.h5part")

    monkeypatch.setattr(cli, "_run_scene", full)
    scene = P(__file__).parents[2] / "configs" / "farfield_streamfunction.toml"
    assert cli.main(["run", str(scene), "--out", str(tmp_path / "o"), "--quiet"]) == 3
    err = capsys.readouterr().err
    assert "too little free space for a rewrite of particles.h5part" in err and "Traceback" not in err
