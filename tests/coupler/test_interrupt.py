"""Ctrl-C stops a run with a message and exit code 130, and leaves its outputs readable."""
from __future__ import annotations

import signal
import subprocess
import sys
import time
from pathlib import Path

import xarray as xr

from coupler.exit_codes import EXIT_INTERRUPTED, interrupted

ROOT = Path(__file__).resolve().parents[2]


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


def test_sigint_mid_run_exits_130_with_readable_outputs(tmp_path):
    out = tmp_path / "run"
    cmd = [str(Path(sys.executable).parent / "wavecouple"), "run", str(ROOT / "configs" / "farfield_stokes2.toml"),
           "--out", str(out), "--quiet", "--set", "run.duration=2000"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 120
        while not (out / "gauges.nc").exists() and time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.2)
        time.sleep(2.0)                      # some steps and output frames into the run
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == EXIT_INTERRUPTED, err
    assert "interrupted at t =" in err and "Traceback" not in err
    t_stop = float(err.split("interrupted at t =")[1].split()[0])
    for name in ("farfield.nc", "gauges.nc", "diagnostics.nc"):
        with xr.open_dataset(out / name, engine="h5netcdf") as ds:
            assert ds.sizes["time"] > 1
            assert 0.0 < float(ds.time[-1]) <= t_stop + 1e-9
