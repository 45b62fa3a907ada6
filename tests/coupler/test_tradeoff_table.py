"""benchmarks/tradeoff.py: collected rows merge into the calibration table."""


def test_merge_replaces_same_run_keeps_others_and_marks_old_rows_float64(benchmark_script):
    mod = benchmark_script("tradeoff")
    old = [{"run": "a", "settings": {"dp": 0.02}, "wall_per_sim_s": 1.0},
           {"run": "b", "settings": {"dp": 0.04}, "wall_per_sim_s": 2.0}]
    new = [{"run": "b", "settings": {"dp": 0.04, "precision": "float32"}, "wall_per_sim_s": 3.0},
           {"run": "c", "settings": {"dp": 0.01, "precision": "float32"}, "wall_per_sim_s": 4.0}]
    out = mod.merge_rows(old, new)
    assert [r["run"] for r in out] == ["a", "b", "c"]
    assert out[0]["settings"]["precision"] == "float64"
    assert out[1]["wall_per_sim_s"] == 3.0 and out[1]["settings"]["precision"] == "float32"


def test_settings_record_precision(benchmark_script):
    mod = benchmark_script("tradeoff")
    s = mod.settings_of({"dp": 0.04, "inlet": "uw", "float32": True}, 2.0, "none")
    assert s["precision"] == "float32"
    assert mod.settings_of({"dp": 0.04, "inlet": "uw"}, 2.0, "none")["precision"] == "float64"
