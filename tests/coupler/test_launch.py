"""A one-process scene started under `mpiexec -n 2` is refused before any rank writes."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
BIN = Path(sys.executable).parent


def _run(args, env=None):
    clean = {k: v for k, v in os.environ.items() if not k.startswith(("PMI_", "OMPI_"))}
    return subprocess.run(args, capture_output=True, text=True, timeout=300, env={**clean, **(env or {})})


@pytest.mark.parametrize("scene, fix", [("farfield_stokes2", False), ("coupled_stokes2", True)])
def test_one_process_scene_under_two_ranks_is_refused(tmp_path, scene, fix):
    out = tmp_path / "run"
    r = _run([str(BIN / "mpiexec"), "-n", "2", str(BIN / "wavecouple"), "run",
              str(ROOT / "configs" / f"{scene}.toml"), "--out", str(out), "--quiet"])
    assert r.returncode == 2, r.stderr
    assert r.stderr.count("started on 2 MPI ranks") == 1          # rank 0 says it, once
    assert ("coupling.transport=mpi" in r.stderr) == fix
    assert not out.exists()


def test_launcher_environment_is_read_without_mpi(tmp_path):
    from coupler.cli import launched_ranks

    cmd = [str(BIN / "wavecouple"), "run", str(ROOT / "configs" / "farfield_stokes2.toml"),
           "--out", str(tmp_path / "run"), "--quiet"]
    r1 = _run(cmd, {"OMPI_COMM_WORLD_SIZE": "2", "OMPI_COMM_WORLD_RANK": "1"})
    assert r1.returncode == 2 and "MPI ranks" not in r1.stderr     # only rank 0 prints
    saved = {k: os.environ.pop(k) for k in list(os.environ) if k.startswith(("PMI_", "OMPI_"))}
    try:
        assert launched_ranks() == (1, 0)
        os.environ.update(PMI_SIZE="4", PMI_RANK="3")
        assert launched_ranks() == (4, 3)
    finally:
        for k in ("PMI_SIZE", "PMI_RANK"):
            os.environ.pop(k, None)
        os.environ.update(saved)


def test_an_mpi_run_over_an_unfinished_runs_checkpoints_is_refused_once(tmp_path):
    """Rank 0 reads the folder and both ranks act on its verdict: exit 2 on both, the
    message once, nothing in the folder touched (coupler.restart.clear_for_fresh_run)."""
    import json

    out = tmp_path / "run"
    out.mkdir()
    for role in ("farfield", "sph"):   # a time both ranks share: the job could continue
        (out / f"checkpoint_{role}_1.000000000.h5").write_bytes(b"an unfinished run's")
    (out / "run_info.json").write_text(json.dumps({"status": "interrupted", "stopped_at_s": 1.2}))
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    r = _run([str(BIN / "mpiexec"), "-n", "2", str(BIN / "wavecouple"), "run",
              str(ROOT / "configs" / "coupled_stokes2.toml"), "--set", "coupling.transport=mpi",
              "--set", "run.duration=0.2", "--out", str(out), "--quiet"])
    assert r.returncode == 2, r.stderr
    assert r.stderr.count("holds 2 of a run that did not complete (interrupted at t = 1.2 s)") == 1, r.stderr
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
