"""The on-disk cache of raschii's Fenton waves (potential_flow/wave_cache.py): the wave it
returns is raschii's own solution, and a file that is not that wave is never used."""
import os
import pickle

import numpy as np
import pytest
import raschii

from potential_flow import wave_cache
from potential_flow.waves import make_wave

ARGS = dict(height=0.08, depth=1.0, length=1.0, N=12, g=9.82)


@pytest.fixture
def cache(tmp_path, monkeypatch):
    if os.environ.get("NUMBA_CACHE_DIR"):
        pytest.skip("NUMBA_CACHE_DIR is set: the wave cache would live there")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    monkeypatch.delenv(wave_cache.ENV, raising=False)
    return tmp_path / "wavecouple" / "waves"


def _fail(**kw):
    raise AssertionError("raschii was asked to solve a wave the cache holds")


def _eta(w):
    x = np.linspace(0.0, w.length, 17)
    return w.surface_elevation(x)


def test_second_call_is_read_back_and_equals_raschii(cache, monkeypatch):
    first = wave_cache.fenton_wave(**ARGS)
    files = list(cache.glob("fenton_*.pkl"))
    assert len(files) == 1
    fresh = raschii.FentonWave(**ARGS)
    monkeypatch.setattr(raschii, "FentonWave", _fail)
    again = wave_cache.fenton_wave(**ARGS)
    np.testing.assert_array_equal(_eta(again), _eta(fresh))
    np.testing.assert_array_equal(_eta(first), _eta(fresh))
    assert again.length == fresh.length and again.period == fresh.period


def test_through_make_wave(cache, monkeypatch):
    a = make_wave("fenton", 0.08, 1.0, length=1.0, order=12, g=9.82)
    monkeypatch.setattr(raschii, "FentonWave", _fail)
    b = make_wave("fenton", 0.08, 1.0, length=1.0, order=12, g=9.82)
    assert b.period == a.period
    x = np.linspace(0.0, 1.0, 9)
    np.testing.assert_array_equal(b.eta(x, 0.3), a.eta(x, 0.3))


def test_other_arguments_other_entry(cache):
    wave_cache.fenton_wave(**ARGS)
    wave_cache.fenton_wave(**{**ARGS, "height": 0.0800001})
    wave_cache.fenton_wave(**{k: v for k, v in ARGS.items() if k != "length"}, period=0.8)
    assert len(list(cache.glob("fenton_*.pkl"))) == 3


def test_a_file_that_is_another_wave_or_broken_is_solved_again(cache):
    wave_cache.fenton_wave(**ARGS)
    (path,) = cache.glob("fenton_*.pkl")
    other = raschii.FentonWave(**{**ARGS, "height": 0.05})
    path.write_bytes(pickle.dumps(other))           # as if two keys collided
    w = wave_cache.fenton_wave(**ARGS)
    assert w.height == 0.08
    np.testing.assert_array_equal(_eta(w), _eta(raschii.FentonWave(**ARGS)))
    path.write_bytes(b"not a pickle")
    assert wave_cache.fenton_wave(**ARGS).height == 0.08
    assert pickle.loads(path.read_bytes()).height == 0.08   # rewritten


def test_off_switch_and_unwritable_folder(cache, monkeypatch, tmp_path):
    monkeypatch.setenv(wave_cache.ENV, "off")
    assert wave_cache.cache_dir() is None
    assert wave_cache.fenton_wave(**ARGS).height == 0.08
    assert not cache.exists()
    monkeypatch.delenv(wave_cache.ENV)
    blocker = tmp_path / "file"
    blocker.write_text("")
    monkeypatch.setenv("XDG_CACHE_HOME", str(blocker))   # a file where the folder would go
    assert wave_cache.fenton_wave(**ARGS).height == 0.08
