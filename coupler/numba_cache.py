"""Whether numba's on-disk cache already holds a package's kernels for this process's target.

numba (``cache=True``) keeps, per function, an index file ``<module>.<function>-<line>.py311.nbi``
beside compiled ``.nbc`` files: in ``NUMBA_CACHE_DIR/<dir>_<sha1 of dir>`` when that variable is
set, else in the source folder's ``__pycache__`` (or a user-wide folder where that is read-only).
The index is a pickled numba version, then a pickled ``(source stamp, overloads)``. The stamp is
the SHA-256 of the source file (numba 0.68, ``numba/core/caching.py``; earlier versions stored its
``(st_mtime, st_size)``), and each overload's key carries the codegen's "magic tuple" ``(triple,
CPU name, feature string)``. A kernel compiled for other CPU features (such as the build without
gathers that :mod:`coupler.gathers` chooses) or from an older source is compiled again. This
module reads the same files so that ``wavecouple check`` can say when a run compiles.
"""
from __future__ import annotations

import hashlib
import importlib.util
import os
import pickle
from pathlib import Path


def target() -> tuple[str, str]:
    """(CPU name, feature string) that numba compiles for in this process now: numba's own
    ``config.CPU_NAME`` / ``config.CPU_FEATURES`` where set (``NUMBA_CPU_NAME`` /
    ``NUMBA_CPU_FEATURES``, or :mod:`coupler.gathers`' choice), else the host's."""
    import llvmlite.binding as llvm
    import numba
    from numba.core.codegen import get_host_cpu_features

    name = numba.config.CPU_NAME or llvm.get_host_cpu_name()
    features = numba.config.CPU_FEATURES
    return name, features if features is not None else get_host_cpu_features()


def _source_dirs(package: str) -> list[Path]:
    spec = importlib.util.find_spec(package)
    if spec is None or not spec.submodule_search_locations:
        return []
    roots = [Path(p) for p in spec.submodule_search_locations]
    return [d for root in roots for d in [root, *sorted(p for p in root.rglob("*") if p.is_dir()
                                                         and p.name != "__pycache__")]]


def _subpath(source_dir: Path) -> str:
    """numba's ``_CacheLocator.get_suitable_cache_subpath``: the folder's name and the SHA-1
    of its absolute path."""
    path = os.path.abspath(source_dir)
    return f"{os.path.basename(path)}_{hashlib.sha1(path.encode()).hexdigest()}"


def cache_dirs_of(source_dir: Path) -> list[Path]:
    """Where numba keeps the cache of the functions defined in ``source_dir``: under
    ``NUMBA_CACHE_DIR`` when that is set, else in the folder's ``__pycache__`` or, where that
    is not writable (a system-wide install), in numba's user-wide cache folder."""
    root = os.environ.get("NUMBA_CACHE_DIR")
    if root:
        return [Path(root) / _subpath(source_dir)]
    from numba.misc.appdirs import AppDirs

    user_wide = Path(AppDirs(appname="numba", appauthor=False).user_cache_dir)
    return [source_dir / "__pycache__", user_wide / _subpath(source_dir)]


def index_matches(index: Path, stamps: set, cpu: tuple[str, str]) -> bool:
    """Whether one ``.nbi`` index is fresh (its source stamp among ``stamps``) and holds an
    overload compiled for ``cpu`` = (CPU name, feature string) by this numba version. An
    unreadable index does not match."""
    import numba

    try:
        with open(index, "rb") as f:
            if pickle.load(f) != numba.__version__:
                return False
            stamp, overloads = pickle.loads(f.read())
        return stamp in stamps and any(tuple(key[1][1:]) == tuple(cpu) for key in overloads)
    except Exception:   # noqa: BLE001 - a foreign, truncated or other-layout file: numba would not use it
        return False


def holds_kernels(package: str, cpu: tuple[str, str] | None = None) -> bool:
    """Whether numba's cache holds compiled kernels of ``package`` (``sph``,
    ``potential_flow``) that this process would load rather than compile: fresh against the
    package's current source and compiled for ``cpu`` (default :func:`target`). One such
    kernel counts for the package (a scene may still compile a variant it has not used)."""
    cpu = target() if cpu is None else cpu
    for source_dir in _source_dirs(package):
        indexes = [i for d in cache_dirs_of(source_dir) for i in d.glob("*.nbi")]
        if not indexes:
            continue
        stamps = set()
        for source in source_dir.glob("*.py"):
            st = source.stat()
            stamps |= {hashlib.sha256(source.read_bytes()).digest(), (st.st_mtime, st.st_size)}
        if any(index_matches(index, stamps, cpu) for index in indexes):
            return True
    return False
