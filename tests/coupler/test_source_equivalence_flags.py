"""benchmarks/source_equivalence.py: a bad --set is refused (exit 2, naming the key) before
any run folder is made or any run started."""
import pytest


@pytest.mark.parametrize("override, key", [("nosection.key=1", "nosection.key"),
                                           ("farfield.order=5", "farfield.order")])
def test_bad_set_exits_2_naming_the_key_before_any_run(tmp_path, capsys, override, key, benchmark_script):
    keep = tmp_path / "kept"
    assert benchmark_script("source_equivalence").main(["--set", override, "--keep", str(keep)]) == 2
    assert key in capsys.readouterr().err
    assert not keep.exists()
