"""coupler.gathers: the gather / no-gather choice for numba's kernels.

The verdict rule and the settings are checked on made-up probe results; that the choice
reaches the compiled SPH interaction is checked in fresh subprocesses (numba fixes its CPU
features once per process), by counting gather instructions in the interaction's assembly.
"""
import json
import os
import subprocess
import sys

import pytest

from coupler import gathers
from coupler.cli import main
from coupler.schema import SceneError

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def _probe(with_ns, without_ns, n_with=35, n_without=0):
    return {"with_ns_per_pair": with_ns, "without_ns_per_pair": without_ns,
            "gather_instructions": [n_with, n_without]}


def test_verdict_keeps_gathers_unless_clearly_faster_without():
    assert gathers.verdict(_probe(21.0, 3.3))[0] is False
    assert gathers.verdict(_probe(10.0, 9.5))[0] is True      # 5 %: within noise, numba's own choice
    assert gathers.verdict(_probe(10.0, 8.9))[0] is False     # 11 %
    assert gathers.verdict(_probe(5.0, 7.0))[0] is True
    assert gathers.verdict(_probe(21.0, 3.3, n_with=0))[0] is True     # nothing to avoid
    assert gathers.verdict(_probe(21.0, 3.3, n_without=35))[0] is True  # feature ignored by this LLVM


@pytest.mark.parametrize("value", ["maybe", "", "0"])
def test_bad_setting_names_the_variable(monkeypatch, value):
    monkeypatch.setenv("WAVECOUPLE_GATHERS", value)
    with pytest.raises(SceneError) as exc:
        gathers.setting()
    assert "WAVECOUPLE_GATHERS" in str(exc.value) and "auto, on, off" in str(exc.value)
    assert "environment variable" in str(exc.value)


def test_cli_refuses_a_bad_setting_before_work(monkeypatch, capsys, tmp_path):
    monkeypatch.setenv("WAVECOUPLE_GATHERS", "fast")
    out = tmp_path / "never"
    assert main(["run", os.path.join(ROOT, "configs", "dam_break.toml"), "--out", str(out)]) == 2
    assert "WAVECOUPLE_GATHERS" in capsys.readouterr().err
    assert not out.exists()


def test_cache_is_keyed_and_reused(monkeypatch, tmp_path):
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    calls = []
    monkeypatch.setattr(gathers, "probe", lambda: calls.append(1) or _probe(20.0, 4.0))
    assert gathers._cached_probe("a")["without_ns_per_pair"] == 4.0
    assert gathers._cached_probe("a")["without_ns_per_pair"] == 4.0
    assert len(calls) == 1
    gathers._cached_probe("b")   # another machine fingerprint: measured again
    assert len(calls) == 2
    assert set(json.loads((tmp_path / "wavecouple_gathers.json").read_text())) == {"a", "b"}


_COUNT = """
import os, sys
from coupler.gathers import choose, gather_instructions
c = choose()
if len(sys.argv) > 1:   # tune for another CPU after the choice, which keeps its feature string
    import numba
    os.environ["NUMBA_CPU_NAME"] = numba.config.CPU_NAME = sys.argv[1]
from numba import types as t
from sph.interaction import DDT_FOURTAKAS, VISC_LAMINAR, _interact_packed
loop = _interact_packed(0, VISC_LAMINAR, DDT_FOURTAKAS)   # Wendland, laminar: as configs/coupled_stokes2.toml
f, i1 = t.float64[::1], t.int32[::1]
loop.compile((f, t.int8[::1], t.int64[::1], i1, t.int32[:, ::1], t.int64, f, f, t.float64[:, ::1], f))
print(c.gathers, gather_instructions(loop))
"""


def _interaction_gathers(setting, tmp_path, tuned_for=None):
    """(chosen, gather instructions in the compiled interaction) of a fresh process; with
    ``tuned_for``, LLVM tunes for that CPU model (on this CPU's features) after the choice."""
    env = dict(os.environ, WAVECOUPLE_GATHERS=setting, NUMBA_CACHE_DIR=str(tmp_path / f"{setting}{tuned_for}"))
    env.pop("NUMBA_CPU_FEATURES", None)
    env.pop("NUMBA_CPU_NAME", None)
    r = subprocess.run([sys.executable, "-c", _COUNT, *([tuned_for] if tuned_for else [])],
                       capture_output=True, text=True, env=env, cwd=ROOT)
    assert r.returncode == 0, r.stderr[-2000:]
    chosen, count = r.stdout.split()[-2:]
    return chosen == "True", int(count)


def test_off_compiles_the_interaction_without_gathers_and_on_with_them(tmp_path):
    """Whether LLVM gathers at all depends on the CPU model it tunes for: it does for Skylake
    and later Intel cores, not for AMD Zen 2 (whose build has none to avoid). Tuned for
    skylake-avx512 on this CPU's features, ``on`` must keep its gathers and ``off`` must
    remove them, whatever this CPU is."""
    import llvmlite.binding as llvm

    chosen, count = _interaction_gathers("off", tmp_path)
    assert chosen is False and count == 0
    assert _interaction_gathers("on", tmp_path)[0] is True
    if "+avx2" not in llvm.get_host_cpu_features().flatten():
        pytest.skip("no AVX2 on this CPU: no gather instructions to compile")
    chosen, count = _interaction_gathers("on", tmp_path, "skylake-avx512")
    assert chosen is True and count > 0
    chosen, count = _interaction_gathers("off", tmp_path, "skylake-avx512")
    assert chosen is False and count == 0


def _fresh_choice(monkeypatch, **env):
    monkeypatch.setattr(gathers, "_chosen", None)
    for k in ("NUMBA_CPU_NAME", "NUMBA_CPU_FEATURES", "WAVECOUPLE_GATHERS"):
        monkeypatch.delenv(k, raising=False)
    for k, v in env.items():
        monkeypatch.setenv(k, v)
    monkeypatch.setattr(gathers, "probe", lambda: pytest.fail("probed where it should not"))
    return gathers.choose()


def test_a_users_numba_target_and_on_are_left_alone(monkeypatch):
    assert "by the user" in _fresh_choice(monkeypatch, NUMBA_CPU_NAME="haswell").why
    assert "by the user" in _fresh_choice(monkeypatch, NUMBA_CPU_FEATURES="+avx2").why
    c = _fresh_choice(monkeypatch, WAVECOUPLE_GATHERS="on")
    assert c.gathers is True and "=on" in c.why


def test_too_late_once_numba_has_compiled(monkeypatch):
    # this test process compiled kernels already: auto and off cannot change its build
    import importlib

    importlib.import_module("sph.kernels")   # creates numba's target machine

    for setting in ("auto", "off"):
        c = _fresh_choice(monkeypatch, WAVECOUPLE_GATHERS=setting)
        assert "compiled before the choice" in c.why
        assert c.gathers is gathers.compiled_with_gathers()
