"""An on-disk cache of raschii's Fenton stream-function waves.

raschii solves Fenton's (1988) nonlinear collocation equations by Newton iteration in
height steps: 0.35 s at N = 20 and 1-3 s at N = 40 on 2 cores, paid again by every
``wavecouple run`` or ``check`` of a scene (its validation and its far field each need the
wave; within one process ``waves.scene_wave`` already keeps it). The solved wave is
pickled together with the arguments raschii got and raschii's version, under a file name
hashed from them (floats in their exact ``repr``), and is used again only if the stored
arguments and version equal the new ones. (raschii does not keep a period it was given:
it recomputes it as L / c, about 1e-9 off, so the wave's own attributes cannot tell.)

Where: ``$WAVECOUPLE_WAVE_CACHE`` when it names a folder (``off`` solves every time), else
``$NUMBA_CACHE_DIR/waves`` when numba's cache is redirected (as the gathers verdict of
``coupler.gathers`` is), else ``$XDG_CACHE_HOME/wavecouple/waves`` or
``~/.cache/wavecouple/waves``. A folder that cannot be written is skipped silently (the wave
is solved as before). The files are pickles: like numba's cache, the folder is trusted.
"""
from __future__ import annotations

import hashlib
import json
import os
import pickle
import tempfile
from pathlib import Path

ENV = "WAVECOUPLE_WAVE_CACHE"
_OFF = ("off", "0", "no", "false")


def cache_dir() -> Path | None:
    """The cache folder, or None where ``WAVECOUPLE_WAVE_CACHE=off``."""
    chosen = os.environ.get(ENV, "").strip()
    if chosen.lower() in _OFF:
        return None
    if chosen:
        return Path(chosen)
    base = os.environ.get("NUMBA_CACHE_DIR") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache"), "wavecouple")
    return Path(base) / "waves"


def _normalised(args: dict) -> dict:
    """The arguments as plain Python numbers (NumPy scalars too): N an int, the rest floats."""
    return {k: int(v) if k == "N" else float(v) for k, v in args.items()}


def _version() -> str:
    import raschii

    return str(getattr(raschii, "__version__", "unknown"))


def _file_name(args: dict) -> str:
    text = json.dumps({"raschii": _version(), "wave": "FentonWave", **args}, sort_keys=True)
    return f"fenton_{hashlib.sha256(text.encode()).hexdigest()[:24]}.pkl"


def _load(path: Path, args: dict):
    """The stored wave if ``path`` holds one solved for exactly ``args`` by this raschii, else None."""
    try:
        with open(path, "rb") as f:
            entry = pickle.load(f)
    except Exception:   # missing, unreadable, truncated or not a pickle of ours: solve again
        return None
    if not (isinstance(entry, dict) and entry.get("args") == args
            and entry.get("raschii") == _version()):
        return None
    wave = entry.get("wave")
    cls = type(wave)
    if cls.__name__ != "FentonWave" or not cls.__module__.startswith("raschii"):
        return None
    return wave


def _store(folder: Path, path: Path, args: dict, wave) -> None:
    """Write atomically (a reader sees the old file or the whole new one); skip on any OSError."""
    tmp = None
    try:
        folder.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile("wb", dir=folder, prefix=path.stem + ".", suffix=".tmp",
                                         delete=False) as f:
            tmp = f.name
            pickle.dump({"args": args, "raschii": _version(), "wave": wave}, f,
                        protocol=pickle.HIGHEST_PROTOCOL)
        os.replace(tmp, path)
        tmp = None
    except OSError:
        pass
    finally:
        if tmp is not None:
            try:
                os.unlink(tmp)
            except OSError:
                pass


def fenton_wave(**args):
    """``raschii.FentonWave(**args)``, from the cache when it holds that wave, else solved
    and stored. ``args``: raschii's keyword arguments (height, depth, period or length, N,
    g), numbers only. A wave raschii cannot solve raises as raschii does, and nothing is
    stored."""
    import raschii

    args = _normalised(args)
    folder = cache_dir()
    if folder is None:
        return raschii.FentonWave(**args)
    path = folder / _file_name(args)
    wave = _load(path, args)
    if wave is None:
        wave = raschii.FentonWave(**args)
        _store(folder, path, args, wave)
    return wave
