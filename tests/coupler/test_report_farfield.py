"""`wavecouple report` on a far-field run alone: gauge errors and wall time, no SPH columns or panels."""
from __future__ import annotations

import json
from pathlib import Path

import matplotlib.image as mpimg

from coupler.cli import main

ROOT = Path(__file__).resolve().parents[2]


def test_report_of_a_farfield_run_has_no_sph_quantities(tmp_path, capsys):
    run = tmp_path / "ff"
    assert main(["run", str(ROOT / "configs" / "farfield_stokes2.toml"), "--out", str(run), "--quiet",
                 "--set", "run.duration=24"]) == 0
    capsys.readouterr()
    assert main(["report", str(run)]) == 0
    table = [ln for ln in capsys.readouterr().out.splitlines() if ln.startswith("ff ")][0]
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
