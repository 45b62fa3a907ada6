"""An on-disk cache of raschii's Fenton stream-function waves.

raschii solves Fenton's (1988) nonlinear collocation equations by Newton iteration in
height steps: 0.37 s at N = 20 and about 1 s at N = 40 on 2 cores, paid again by every
``wavecouple run`` or ``check`` of a scene (its validation and its far field each need the
wave; within one process ``waves.scene_wave`` already keeps it). The solved wave is
pickled under a key made of every argument raschii got (floats in their exact ``repr``)
and raschii's version, and is used again only if its own parameters equal those
arguments.

Where: ``$NUMBA_CACHE_DIR`` when set (beside numba's cache, as the gathers verdict of
``coupler.gathers``), else ``$XDG_CACHE_HOME/wavecouple`` or ``~/.cache/wavecouple``, in
``waves/``. ``WAVECOUPLE_WAVE_CACHE=off`` solves every time; a folder that cannot be
written is skipped silently (the wave is solved as before).
"""
from __future__ import annotations

import hashlib
import json
import os
import pickle
from pathlib import Path

ENV = "WAVECOUPLE_WAVE_CACHE"


def cache_dir() -> Path | None:
    """The cache folder, or None where ``WAVECOUPLE_WAVE_CACHE=off``."""
    if os.environ.get(ENV, "").strip().lower() in ("off", "0", "no", "false"):
        return None
    base = os.environ.get("NUMBA_CACHE_DIR") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache"), "wavecouple")
    return Path(base) / "waves"


def _key(args: dict) -> str:
    import raschii

    version = getattr(raschii, "__version__", "unknown")
    text = json.dumps({"raschii": version, "wave": "FentonWave", **args}, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:24]


def _matches(wave, args: dict) -> bool:
    """Whether a loaded wave is the one these arguments ask for (its parameters, exactly;
    the period or wavelength that was not given is raschii's result, not compared)."""
    cls = type(wave)
    if cls.__name__ != "FentonWave" or not cls.__module__.startswith("raschii"):
        return False
    try:
        return all(float(getattr(wave, {"N": "order"}.get(k, k))) == float(v) for k, v in args.items())
    except (AttributeError, TypeError, ValueError):
        return False


def fenton_wave(**args):
    """``raschii.FentonWave(**args)``, from the cache when it holds that wave, else solved
    and stored. ``args``: raschii's keyword arguments (height, depth, period or length, N,
    g), numbers only."""
    import raschii

    folder = cache_dir()
    if folder is None:
        return raschii.FentonWave(**args)
    path = folder / f"fenton_{_key(args)}.pkl"
    try:
        with open(path, "rb") as f:
            wave = pickle.load(f)
        if _matches(wave, args):
            return wave
    except (OSError, pickle.UnpicklingError, EOFError, AttributeError, ImportError, TypeError, ValueError):
        pass
    wave = raschii.FentonWave(**args)
    tmp = path.with_suffix(f".{os.getpid()}.tmp")
    try:
        folder.mkdir(parents=True, exist_ok=True)
        with open(tmp, "wb") as f:
            pickle.dump(wave, f, protocol=pickle.HIGHEST_PROTOCOL)
        os.replace(tmp, path)   # atomic: a reader sees the old file or the whole new one
    except OSError:
        try:
            tmp.unlink()
        except OSError:
            pass
    return wave
