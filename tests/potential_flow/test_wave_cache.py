"""The on-disk cache of raschii's Fenton waves (potential_flow/wave_cache.py): the wave it
returns is raschii's own solution, and a file that is not that wave is never used."""
import pickle

import numpy as np
import pytest
import raschii

from potential_flow import wave_cache
from potential_flow.waves import make_wave

ARGS = dict(height=0.08, depth=1.0, length=1.0, N=12, g=9.82)


@pytest.fixture
def cache(tmp_path, monkeypatch):
    folder = tmp_path / "waves"
    monkeypatch.setenv(wave_cache.ENV, str(folder))
    return folder


def _fail(**kw):
    raise AssertionError("raschii was asked to solve a wave the cache holds")


def _eta(w):
    x = np.linspace(0.0, w.length, 17)
    return w.surface_elevation(x)


@pytest.mark.parametrize("given", ["length", "period"])
def test_second_call_is_read_back_and_equals_raschii(cache, monkeypatch, given):
    """raschii recomputes a given period as L / c (1e-9 off): the cache must still find it."""
    args = ARGS if given == "length" else {**{k: v for k, v in ARGS.items() if k != "length"}, "period": 0.8}
    first = wave_cache.fenton_wave(**args)
    assert len(list(cache.glob("fenton_*.pkl"))) == 1
    fresh = raschii.FentonWave(**args)
    monkeypatch.setattr(raschii, "FentonWave", _fail)
    again = wave_cache.fenton_wave(**args)
    np.testing.assert_array_equal(_eta(again), _eta(fresh))
    np.testing.assert_array_equal(_eta(first), _eta(fresh))
    assert again.length == fresh.length and again.period == fresh.period


def test_numpy_scalars_name_the_same_wave(cache, monkeypatch):
    wave_cache.fenton_wave(**ARGS)
    monkeypatch.setattr(raschii, "FentonWave", _fail)
    w = wave_cache.fenton_wave(height=np.float64(0.08), depth=np.float64(1.0), length=1.0,
                               N=np.int64(12), g=9.82)
    assert w.height == 0.08


def test_through_make_wave(cache, monkeypatch):
    a = make_wave("fenton", 0.08, 1.0, period=0.8, order=12, g=9.82)
    monkeypatch.setattr(raschii, "FentonWave", _fail)
    b = make_wave("fenton", 0.08, 1.0, period=0.8, order=12, g=9.82)
    assert b.period == a.period == 0.8 and b.length == a.length
    x = np.linspace(0.0, 1.0, 9)
    np.testing.assert_array_equal(b.eta(x, 0.3), a.eta(x, 0.3))


def test_other_arguments_other_entry(cache):
    wave_cache.fenton_wave(**ARGS)
    wave_cache.fenton_wave(**{**ARGS, "height": 0.0800001})
    wave_cache.fenton_wave(**{k: v for k, v in ARGS.items() if k != "length"}, period=0.8)
    assert len(list(cache.glob("fenton_*.pkl"))) == 3


def test_a_file_that_is_not_this_wave_is_solved_again(cache):
    wave_cache.fenton_wave(**ARGS)
    (path,) = cache.glob("fenton_*.pkl")
    other = raschii.FentonWave(**{**ARGS, "height": 0.05})
    reference = _eta(raschii.FentonWave(**ARGS))
    for content in (pickle.dumps({"args": {**ARGS, "height": 0.05}, "raschii": wave_cache._version(),
                                  "wave": other}),        # as if two names collided
                    pickle.dumps({"args": ARGS, "raschii": "0.0", "wave": other}),   # another raschii
                    pickle.dumps(other),                   # a bare wave
                    b"not a pickle", b""):
        path.write_bytes(content)
        w = wave_cache.fenton_wave(**ARGS)
        assert w.height == 0.08
        np.testing.assert_array_equal(_eta(w), reference)
        assert pickle.loads(path.read_bytes())["args"] == ARGS   # rewritten
    assert not list(cache.glob("*.tmp"))


def test_a_wave_raschii_cannot_solve_is_not_stored(cache):
    with pytest.raises(Exception):
        wave_cache.fenton_wave(height=5.0, depth=1.0, length=1.0, N=12)   # far above the limit
    assert not list(cache.glob("fenton_*"))


def test_where_the_cache_lives(monkeypatch, tmp_path):
    monkeypatch.delenv(wave_cache.ENV, raising=False)
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert wave_cache.cache_dir() == tmp_path / "xdg" / "wavecouple" / "waves"
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "nb"))
    assert wave_cache.cache_dir() == tmp_path / "nb" / "waves"
    monkeypatch.setenv(wave_cache.ENV, str(tmp_path / "mine"))
    assert wave_cache.cache_dir() == tmp_path / "mine"
    monkeypatch.setenv(wave_cache.ENV, "off")
    assert wave_cache.cache_dir() is None


def test_off_switch_and_unwritable_folder(monkeypatch, tmp_path):
    monkeypatch.setenv(wave_cache.ENV, "off")
    assert wave_cache.fenton_wave(**ARGS).height == 0.08
    blocker = tmp_path / "file"
    blocker.write_text("")
    monkeypatch.setenv(wave_cache.ENV, str(blocker / "waves"))   # a file where a folder would go
    assert wave_cache.fenton_wave(**ARGS).height == 0.08
