"""Test-session set-up: the same numba build as the ``wavecouple`` command.

The CLI chooses, before numba compiles anything, whether kernels use gather instructions
(:mod:`coupler.gathers`); the tests run on the build a user's run gets on this machine.
``WAVECOUPLE_GATHERS=on`` (or ``off``) pins it.

raschii's Fenton waves, which ``potential_flow.wave_cache`` keeps on disk, go to a folder of
this test session (removed at its end) unless ``WAVECOUPLE_WAVE_CACHE`` is set: the tests
neither read a user's cached waves nor leave theirs behind.

The ``benchmark_script`` fixture loads a script of ``benchmarks/`` (scripts, not a package)
as a module, for the tests of the benchmarks' helpers and flags.
"""
import importlib.util
import os
import shutil
import tempfile
from pathlib import Path

import pytest

BENCHMARKS = Path(__file__).resolve().parents[1] / "benchmarks"

_wave_cache_dir = None


def pytest_configure(config):
    global _wave_cache_dir
    from coupler.gathers import choose
    from potential_flow.wave_cache import ENV

    if not os.environ.get(ENV):
        _wave_cache_dir = tempfile.mkdtemp(prefix="wavecouple-test-waves-")
        os.environ[ENV] = _wave_cache_dir   # subprocesses (the CLI, mpiexec) inherit it
    choose()


def load_benchmark_script(name: str):
    """``benchmarks/NAME.py`` executed as a module (a fresh one on each call)."""
    spec = importlib.util.spec_from_file_location(name, BENCHMARKS / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture
def benchmark_script():
    """``benchmark_script("stability")``: :func:`load_benchmark_script`."""
    return load_benchmark_script


def pytest_unconfigure(config):
    if _wave_cache_dir is not None:
        shutil.rmtree(_wave_cache_dir, ignore_errors=True)
