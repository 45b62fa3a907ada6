"""Ctrl-C stops a run with a message and exit code 130, and leaves its outputs readable."""
from __future__ import annotations

import json
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import xarray as xr

from coupler.exit_codes import EXIT_INTERRUPTED, EXIT_TERMINATED, interrupted

ROOT = Path(__file__).resolve().parents[2]


def _interrupt(cmd: list[str], ready: Path, after_s: float, sig=signal.SIGINT) -> tuple[int, str]:
    """Start ``cmd``, send ``sig`` ``after_s`` seconds after ``ready`` appears; (exit code, stderr)."""
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 180
        while not ready.exists() and time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.2)
        time.sleep(after_s)                  # some steps and output frames into the run
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    return proc.returncode, err


def test_interrupted_sees_ctrl_c_through_a_compiled_kernel():
    # numba turns a KeyboardInterrupt inside a dispatcher call into a SystemError caused by it
    try:
        try:
            raise KeyboardInterrupt
        except KeyboardInterrupt as ki:
            raise SystemError("CPUDispatcher returned a result with an exception set") from ki
    except SystemError as exc:
        assert interrupted(exc)
    assert interrupted(KeyboardInterrupt())
    assert not interrupted(ValueError("not an interrupt"))
    a, b = ValueError("a"), ValueError("b")
    a.__context__, b.__context__ = b, a          # a cycle must not loop
    assert not interrupted(a)


@pytest.mark.parametrize("sig, code, said", [(signal.SIGINT, EXIT_INTERRUPTED, "interrupted at t ="),
                                             (signal.SIGTERM, EXIT_TERMINATED, "terminated (SIGTERM) at t =")])
def test_a_signal_mid_run_stops_it_with_readable_outputs(tmp_path, sig, code, said):
    """Ctrl-C, and SIGTERM (a batch scheduler's time limit; it killed the process outright
    before 2026-12-16, exit -15 and no message)."""
    out = tmp_path / "run"
    cmd = [str(Path(sys.executable).parent / "wavecouple"), "run", str(ROOT / "configs" / "farfield_stokes2.toml"),
           "--out", str(out), "--quiet", "--set", "run.duration=2000"]
    out.mkdir()   # an earlier, completed run of another scene in the folder
    (out / "run_info.json").write_text(json.dumps({"scene_sha256": "0" * 64, "wall_time_s": 0.5}))
    rc, err = _interrupt(cmd, out / "gauges.nc", 2.0, sig)
    assert rc == code, err
    assert said in err and "Traceback" not in err
    t_stop = float(err.split(said)[1].split()[0])
    # run_info.json is this run's and says how it ended; report keeps its files (before
    # session 29 the old run_info.json stayed, and report ignored the new files as stale)
    info = json.loads((out / "run_info.json").read_text())
    assert info["status"] == "interrupted" and info["stopped_at_s"] == pytest.approx(t_stop, abs=1e-4)
    assert "wall_time_s" not in info
    from coupler.report import stale_outputs

    assert stale_outputs(out) == []
    ends = set()
    for name in ("farfield.nc", "gauges.nc", "diagnostics.nc"):
        with xr.open_dataset(out / name, engine="h5netcdf") as ds:
            assert ds.sizes["time"] > 1
            assert 0.0 < float(ds.time[-1]) <= t_stop + 1e-9
            ends.add((ds.sizes["time"], float(ds.time[-1])))
    # the signal waits for the writes of the output time it lands in: all files end on one record
    # (a SIGTERM between two writers once left farfield.nc 719 records, gauges.nc 718)
    assert len(ends) == 1, ends


def test_ctrl_c_to_mpiexec_stops_both_ranks_with_readable_outputs(tmp_path):
    """mpiexec forwards Ctrl-C to both ranks; each says it was interrupted and exits, the files
    each wrote open."""
    out = tmp_path / "mpi"
    bin_ = Path(sys.executable).parent
    cmd = [str(bin_ / "mpiexec"), "-n", "2", str(bin_ / "wavecouple"), "run",
           str(ROOT / "configs" / "coupled_stokes2.toml"), "--out", str(out), "--quiet",
           "--set", "coupling.transport=mpi", "--set", "sph.dp=0.05",
           "--set", "coupling.arrival_threshold=0", "--set", "run.duration=200"]
    rc, err = _interrupt(cmd, out / "sph_gauges.nc", 3.0)
    assert "(farfield): interrupted" in err and "(sph): interrupted" in err, err
    assert "Traceback" not in err
    assert "pending" not in err       # no request left posted at MPI_Finalize
    assert rc == EXIT_INTERRUPTED     # mpiexec passes the ranks' 130 on
    info = json.loads((out / "run_info.json").read_text())   # the SPH rank's time it stopped at
    assert info["status"] == "interrupted" and info["stopped_at_s"] > 0.0
    said = dict(re.findall(r"\((farfield|sph)\): interrupted[^\n]* at t = ([0-9.]+) s", err))
    assert set(said) == {"farfield", "sph"}, err            # each rank names the time it stopped at
    assert float(said["sph"]) == pytest.approx(info["stopped_at_s"], abs=1e-4)
    for name in ("farfield.nc", "kinematics.nc", "sph_gauges.nc", "sph_diagnostics.nc"):
        with xr.open_dataset(out / name, engine="h5netcdf") as ds:
            assert ds.sizes["time"] >= 1


@pytest.mark.mpi
def test_sigterm_to_the_far_field_rank_alone_interrupts_the_sph_rank_cleanly(tmp_path):
    """SIGTERM to the far-field rank only: the SPH rank hears of it from its peer and stops as
    interrupted, adding no failed-state record (it wrote one at its stop time, off the output
    grid, and marked the run 'stopped', until session 34)."""
    import numpy as np

    out = tmp_path / "mpi"
    bin_ = Path(sys.executable).parent
    cmd = [str(bin_ / "mpiexec"), "-n", "2", str(bin_ / "wavecouple"), "run",
           str(ROOT / "configs" / "coupled_stokes2.toml"), "--out", str(out), "--quiet",
           "--set", "coupling.transport=mpi", "--set", "sph.dp=0.05", "--set", "coupling.window=2",
           "--set", "coupling.arrival_threshold=0", "--set", "run.duration=200"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 180
        while not (out / "sph_gauges.nc").exists() and time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.2)
        time.sleep(3.0)
        pids = subprocess.run(["pgrep", "-f", str(out)], capture_output=True, text=True).stdout.split()
        farfield = None
        for pid in (int(x) for x in pids if int(x) != proc.pid):
            try:
                env = Path(f"/proc/{pid}/environ").read_bytes().split(b"\0")
            except OSError:
                continue
            if b"PMI_RANK=0" in env and b"wavecouple" in Path(f"/proc/{pid}/cmdline").read_bytes():
                farfield = pid
        assert farfield is not None, pids
        import os

        os.kill(farfield, signal.SIGTERM)
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert "(farfield): terminated (SIGTERM)" in err, err
    assert "(sph): coupled job stopped: rank 0 (farfield) was terminated (SIGTERM)" in err, err
    info = json.loads((out / "run_info.json").read_text())
    assert info["status"] == "interrupted", info
    with xr.open_dataset(out / "sph_diagnostics.nc", engine="h5netcdf") as ds:
        t = ds["time"].values
    assert t.size >= 2 and np.allclose(t / 0.05, np.round(t / 0.05), atol=1e-9), t[-3:]


def test_stop_errors_name_the_real_classes():
    """The CLI recognises stops by class name (no numba import); a renamed class must fail here."""
    from coupler.exit_codes import STOP_ERRORS, stopped
    from coupler.output.space import DiskFullError
    from coupler.transport import CouplingError
    from potential_flow.errors import InstabilityError
    from sph.guards import GuardError

    classes = (InstabilityError, GuardError, CouplingError, DiskFullError)
    assert {c.__name__ for c in classes} == STOP_ERRORS
    assert stopped(InstabilityError("x", time=1.0)) and stopped(CouplingError("x"))
    assert stopped(GuardError(10, 1.0, "a particle left the domain"))
    assert stopped(type("FreeSurfaceBlowUp", (InstabilityError,), {})("x"))
    assert not stopped(RuntimeError("x")) and not stopped(KeyboardInterrupt())
