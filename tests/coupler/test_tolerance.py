import json

import pytest

from coupler.schema import SceneError
from coupler.tolerance import parse_tolerances, suggest


def test_parse_rejects_unknown_metric_and_bad_value():
    assert parse_tolerances(["amplitude=0.05", "phase=10"]) == {"amplitude": 0.05, "phase": 10.0}
    with pytest.raises(SceneError, match="metric"):
        parse_tolerances(["speed=1"])
    with pytest.raises(SceneError, match="positive"):
        parse_tolerances(["amplitude=-1"])


def test_suggest_lists_cheapest_setting_meeting_all_tolerances(tmp_path):
    rows = [
        {"settings": {"dp": 0.01}, "errors": {"amplitude": 0.02, "phase": 3.0}, "wall_per_sim_s": 900.0},
        {"settings": {"dp": 0.02}, "errors": {"amplitude": 0.04, "phase": 6.0}, "wall_per_sim_s": 120.0},
        {"settings": {"dp": 0.04}, "errors": {"amplitude": 0.12, "phase": 9.0}, "wall_per_sim_s": 15.0},
    ]
    p = tmp_path / "cal.json"
    p.write_text(json.dumps({"rows": rows}))
    lines = suggest(None, ["amplitude=0.05"], p)
    assert lines[0].startswith("dp=0.02") and len(lines) == 2
    assert "no measured setting" in suggest(None, ["amplitude=0.01"], p)[0]
    # the nearest single row, not each metric's best from another row (0.02 and 6.0 were never
    # measured together): dp 0.01 is 2x the amplitude tolerance, dp 0.02 is 4x and 3x
    line = suggest(None, ["amplitude=0.01", "phase=2"], p)[0]
    assert "the nearest is dp=0.01: amplitude 0.02, phase 3 (2 x the tolerance at worst)" in line


def test_a_setting_measured_twice_is_listed_once(tmp_path):
    rows = [{"settings": {"dp": 0.02, "coefh": 1.5}, "errors": {"amplitude": 0.03}, "wall_per_sim_s": 41.8},
            {"settings": {"coefh": 1.5, "dp": 0.02}, "errors": {"amplitude": 0.02}, "wall_per_sim_s": 22.4},
            {"settings": {"dp": 0.04, "coefh": 1.5}, "errors": {"amplitude": 0.04}, "wall_per_sim_s": 10.0}]
    p = tmp_path / "cal.json"
    p.write_text(json.dumps({"rows": rows}))
    lines = suggest(None, ["amplitude=0.05"], p)
    assert len(lines) == 2 and lines[0].startswith("dp=0.04")
    assert "22.4 s wall" in lines[1] and "measured 2 times, up to 41.8 s wall" in lines[1]


def test_a_scene_without_sph_is_not_offered_sph_settings():
    from pathlib import Path

    from coupler.scene import load_scene

    scene = load_scene(Path(__file__).resolve().parents[2] / "configs" / "farfield_stokes2.toml")
    lines = suggest(scene, ["amplitude=0.05"])
    assert len(lines) == 1 and "no [sph]" in lines[0] and "farfield_tradeoff" in lines[0]
    assert "H/dp" not in lines[0]


def test_rows_on_different_thread_counts_are_ordered_by_core_seconds_and_sources_are_told_apart(tmp_path):
    """A 2-thread row at 15 s wall costs 30 core-s, more than a 1-thread row at 20 s; for a
    far-field-fed scene, the far-field-fed row comes first and the analytic ones get a note."""
    from pathlib import Path

    from coupler.scene import load_scene

    rows = [{"settings": {"dp": 0.02, "farfield": "none"}, "errors": {"amplitude": 0.01},
             "wall_per_sim_s": 15.0, "threads": 2},
            {"settings": {"dp": 0.04, "farfield": "none"}, "errors": {"amplitude": 0.02},
             "wall_per_sim_s": 20.0, "threads": 1},
            {"settings": {"dp": 0.04, "farfield": "6:16"}, "errors": {"amplitude": 0.03},
             "wall_per_sim_s": 40.0, "threads": 1}]
    p = tmp_path / "cal.json"
    p.write_text(json.dumps({"rows": rows}))
    configs = Path(__file__).resolve().parents[2] / "configs"
    fed = suggest(load_scene(configs / "coupled_stokes2.toml"), ["amplitude=0.05"], p)
    assert [line.split(":")[0] for line in fed[:3]] == ["dp=0.04, farfield=6", "dp=0.04, farfield=none",
                                                         "dp=0.02, farfield=none"]
    assert "30.0 core-s" in fed[2]
    assert fed[3].startswith("2 of these were measured with an analytic inlet")
    analytic = suggest(load_scene(configs / "stokes2_intermediate.toml"), ["amplitude=0.05"], p)
    assert analytic[0].startswith("dp=0.04, farfield=none") and "farfield=6:16" in analytic[2]
    assert analytic[3].startswith("1 of these was measured with a far-field-fed inlet")
