"""benchmarks/check_estimates.py: bad flags exit 2 naming the flag, before any run."""
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SCRIPT = ROOT / "benchmarks" / "check_estimates.py"


@pytest.mark.parametrize("args, fragment", [
    (["--scene", "missing.toml"], "--scene missing.toml"),
    (["--scene", str(ROOT / "configs" / "dam_break.toml")], "a far-field scene without [sph]"),
    (["--scene", str(ROOT / "configs" / "coupled_stokes2.toml")], "a far-field scene without [sph]"),
    (["--repeat", "0"], "--repeat"),
    (["--sph", "--scene", str(ROOT / "configs" / "farfield_stokes2.toml")], "leave out --scene"),
])
def test_bad_flags_exit_2_before_any_run(args, fragment):
    r = subprocess.run([sys.executable, str(SCRIPT)] + args, capture_output=True, text=True, timeout=120)
    assert r.returncode == 2, r.stderr
    assert fragment in r.stderr
    assert "Traceback" not in r.stderr
