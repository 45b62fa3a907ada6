"""coupler.numba_cache against caches that numba itself wrote.

A tiny package with one ``cache=True`` kernel is compiled in a subprocess (numba fixes its
target once per process); the index files it leaves must count for this process's target,
and stop counting for another CPU feature string or once the source changes, as numba's own
loader decides (it compiles again in both cases).
"""
import os
import subprocess
import sys
from pathlib import Path

import pytest

from coupler import cost, numba_cache
from coupler.scene import load_scene

CONFIGS = Path(__file__).resolve().parents[2] / "configs"

KERNEL = "import numba\n\n\n@numba.njit(cache=True)\ndef add_one(x):\n    return x + 1.0\n"


def _package(root, name="tinykernels"):
    pkg = root / name
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "kernels.py").write_text(KERNEL)
    return pkg


def _compile(root, name="tinykernels", env=None):
    code = f"import sys; sys.path.insert(0, {str(root)!r}); from {name}.kernels import add_one; add_one(1.0)"
    subprocess.run([sys.executable, "-c", code], check=True, env=env)


@pytest.mark.parametrize("cache_dir", [True, False], ids=["NUMBA_CACHE_DIR", "__pycache__"])
def test_a_cache_numba_wrote_counts_for_its_own_target_only(tmp_path, monkeypatch, cache_dir):
    if cache_dir:
        monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "cache"))
    else:
        monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    monkeypatch.syspath_prepend(str(tmp_path))
    pkg = _package(tmp_path)
    assert not numba_cache.holds_kernels("tinykernels")
    _compile(tmp_path, env=dict(os.environ))
    name, features = numba_cache.target()
    assert numba_cache.holds_kernels("tinykernels")
    assert not numba_cache.holds_kernels("tinykernels", (name, features + ",+prefer-no-gather"))
    assert not numba_cache.holds_kernels("tinykernels", ("generic", features))
    (pkg / "kernels.py").write_text(KERNEL + "# edited\n")   # numba's source stamp no longer matches
    assert not numba_cache.holds_kernels("tinykernels")


def test_the_user_wide_folder_of_a_read_only_install_counts(tmp_path, monkeypatch):
    """Where a package's __pycache__ is not writable numba caches in its user-wide folder,
    under the same sub-folder name as under NUMBA_CACHE_DIR (tested above against numba)."""
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.syspath_prepend(str(tmp_path))
    pkg = _package(tmp_path)
    _compile(tmp_path, env=dict(os.environ))
    monkeypatch.delenv("NUMBA_CACHE_DIR")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert not numba_cache.holds_kernels("tinykernels")
    (tmp_path / "xdg").mkdir()
    (tmp_path / "cache").rename(tmp_path / "xdg" / "numba")
    assert numba_cache.cache_dirs_of(pkg)[1].is_dir()
    assert numba_cache.holds_kernels("tinykernels")


def test_a_foreign_or_truncated_index_does_not_count(tmp_path, monkeypatch):
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.syspath_prepend(str(tmp_path))
    pkg = _package(tmp_path)
    cache = numba_cache.cache_dirs_of(pkg)[0]
    cache.mkdir(parents=True)
    (cache / "kernels.add_one-5.py311.nbi").write_bytes(b"")
    assert not numba_cache.holds_kernels("tinykernels")
    (cache / "kernels.add_one-5.py311.nbi").write_bytes(b"\x80\x04not a pickle")
    assert not numba_cache.holds_kernels("tinykernels")


def test_the_build_without_gathers_is_a_first_run_of_its_own(tmp_path, monkeypatch):
    """check's first-run estimate asks for the kernels of the build it will run (the numba
    target after coupler.gathers' choice), not for any kernels."""
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.syspath_prepend(str(tmp_path))
    _package(tmp_path)
    env = dict(os.environ)
    env.pop("NUMBA_CPU_FEATURES", None)
    _compile(tmp_path, env=env)   # the default build (gathers allowed)
    name = numba_cache.target()[0]
    from coupler.gathers import host_features, no_gather_features

    assert numba_cache.holds_kernels("tinykernels", (name, host_features()))
    assert not numba_cache.holds_kernels("tinykernels", (name, no_gather_features()))


def test_first_run_compile_time_follows_the_numba_cache(monkeypatch):
    scene = load_scene(CONFIGS / "coupled_stokes2.toml")
    cached = set()
    monkeypatch.setattr(numba_cache, "holds_kernels", lambda package: package in cached)
    assert cost.first_run_compile_s(scene) == cost.COMPILE_S["sph"] + cost.COMPILE_S["potential_flow"]
    cached.add("sph")
    assert cost.first_run_compile_s(scene) == cost.COMPILE_S["potential_flow"]
    assert cost.first_run_compile_s(load_scene(CONFIGS / "dam_break.toml")) == 0.0
