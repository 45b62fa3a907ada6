"""Particle snapshots in the H5Part layout (ParaView and VisIt open it natively).

Layout: one group ``Step#N`` per snapshot, attribute ``TimeValue`` (s), datasets
``x, y, z, u, v, w, rho, p, id, type`` of equal length; in 2D ``y`` and ``v`` are
zeros. The file is opened and closed for each snapshot, so it stays readable.

A process killed outright (SIGKILL, a node failure) while it writes a snapshot can leave
HDF5's metadata half written (``benchmarks/kill_robustness.py``: 4 of 200 kills of a
process that only writes): the newest step does not open, or the root group's listing
fails ("free block size is zero") while every earlier step still opens by its name. The
readers here therefore look steps up by name, Step#0, Step#1, ..., and take every one that
opens (:func:`readable_steps`); a restart rewrites a damaged file with the readable steps
below its checkpoint's count (:meth:`H5PartWriter.truncate`), and
``python -m coupler.output.repair FILE`` does so with every readable step (for
ParaView and VisIt, which list the root group).
"""
from __future__ import annotations

from contextlib import contextmanager
from pathlib import Path

import h5py
import numpy as np

#: the datasets of every step
FIELDS = ("x", "y", "z", "u", "v", "w", "rho", "p", "id", "type")


class H5PartWriter:
    registry: list | None = None  # see TimeSeriesFile.registry
    resume: bool = False

    def __init__(self, path: str | Path, attrs: dict | None = None):
        self.path = Path(path)
        self.n = 0
        if H5PartWriter.registry is not None:
            H5PartWriter.registry.append(self)
        if H5PartWriter.resume and not self.path.exists():
            from coupler.schema import SceneError

            raise SceneError("--restart", str(self.path.parent), f"a run folder that still holds {self.path.name}: "
                             "the checkpoint counts its records, and a new file would start with that many "
                             "empty ones; copy it back from the run")
        if H5PartWriter.resume and self.path.exists():
            steps = readable_steps(self.path)[0]
            self.n = steps[-1] + 1 if steps else 0   # the checkpoint's count replaces it
            return
        self.path.parent.mkdir(parents=True, exist_ok=True)
        with h5py.File(self.path, "w") as f:
            for k, v in (attrs or {}).items():
                f.attrs[k] = v

    def truncate(self) -> None:
        """Delete snapshots numbered ``n`` and above (restart). A file a kill left damaged
        (:func:`readable_steps`) is rewritten with its readable steps below ``n`` instead,
        renumbered (``n`` becomes their count): deleting
        the damaged step fails ("len not positive after adjustment for EOA"), and appending
        to it could make that step's broken links point into the new data."""
        if readable_steps(self.path)[1] is not None:
            self.n = rebuild(self.path, self.n)
            return
        try:
            with h5py.File(self.path, "a", locking=False) as f:
                for k in list(f):
                    if k.startswith("Step#") and int(k.split("#")[1]) >= self.n:
                        del f[k]
        except (OSError, RuntimeError, KeyError):
            self.n = rebuild(self.path, self.n)

    def write(self, time: float, pos: np.ndarray, vel: np.ndarray, rho, p, idp, ptype) -> None:
        from coupler.output.space import ensure_space

        pos = np.asarray(pos, float)
        vel = np.asarray(vel, float)
        zeros = np.zeros(len(pos))
        ensure_space(self.path.parent, 2 * 10 * 8 * len(pos), f"snapshot {self.n} of {self.path.name}")
        with h5py.File(self.path, "a", locking=False) as f:
            g = f.create_group(f"Step#{self.n}")
            g.attrs["TimeValue"] = float(time)
            g["x"] = pos[:, 0]
            g["y"] = pos[:, 1] if pos.shape[1] == 3 else zeros
            g["z"] = pos[:, -1]
            g["u"] = vel[:, 0]
            g["v"] = vel[:, 1] if vel.shape[1] == 3 else zeros
            g["w"] = vel[:, -1]
            g["rho"] = np.asarray(rho, float)
            g["p"] = np.asarray(p, float)
            g["id"] = np.asarray(idp, np.int64)
            g["type"] = np.asarray(ptype, np.int32)
        self.n += 1


@contextmanager
def open_particles(path: str | Path):
    """The file opened for reading, its first lookup done: a damaged index fails the first
    lookup in an opened file and no later one (:func:`_open_step`)."""
    with h5py.File(path, "r") as f:
        _open_step(f, 0)
        yield f


def read_step(path: str | Path, n: int) -> dict:
    """One snapshot as a dict of arrays plus ``time``."""
    with open_particles(path) as f:
        g = f[f"Step#{n}"]
        out = {k: g[k][()] for k in g}
        out["time"] = float(g.attrs["TimeValue"])
    return out


def _open_step(f, n: int, tries: int = 2) -> tuple[str | None, str | None]:
    """(None, None) when Step#n opens whole (its group, TimeValue and every dataset's
    header); else (what failed, None) or, when a second try opened it, (None, what failed
    first): a damaged listing fails the first lookup in the file and no later one (HDF5
    2.0 through h5py 3.16, on a file a kill left)."""
    first = None
    for _ in range(tries):
        try:
            g = f[f"Step#{n}"]
            float(g.attrs["TimeValue"])
            for name in FIELDS:
                g[name].shape
            return None, first
        except (OSError, RuntimeError, KeyError, ValueError) as exc:
            first = first or f"{exc}"
    return f"Step#{n} does not open ({first})", None


#: names probed past the last step that opened, in a file whose listing fails, before it
#: is taken to end there (lookups of names past its end fail too, not only "doesn't exist")
PROBE_PAST = 16


#: readable_steps' answers by (path, modification time, size): it opens every step, about
#: 1.5 ms each (3 s for 2000 steps; session 37's review), and a report asks four times
_READABLE_CACHE: dict[tuple, tuple[list[int], str | None]] = {}


def readable_steps(path: str | Path) -> tuple[list[int], str | None]:
    """The numbers of the snapshots that open, looked up by name, and what is wrong with
    the file when something is (steps that do not open, a root group whose listing or
    first lookup fails); None when nothing is (module docstring: a kill during a write).
    A damaged listing also hides steps written after the damage: those names are probed
    up to :data:`PROBE_PAST` past the last that opened. Remembered until the file changes."""
    st = Path(path).stat()
    key = (str(Path(path).resolve()), st.st_mtime_ns, st.st_size)
    if key not in _READABLE_CACHE:
        if len(_READABLE_CACHE) > 16:
            _READABLE_CACHE.clear()
        _READABLE_CACHE[key] = _readable_steps(path)
    steps, problem = _READABLE_CACHE[key]
    return list(steps), problem


def _readable_steps(path: str | Path) -> tuple[list[int], str | None]:
    with h5py.File(path, "r") as f:
        _, first_failed = _open_step(f, 0)          # a damaged index fails the first lookup only
        try:
            listed = sorted(int(k.split("#")[1]) for k in f if k.startswith("Step#"))
            list_error = None
        except (OSError, RuntimeError) as exc:
            listed, list_error = None, f"{exc}"
        end = (listed[-1] + 1 if listed else 0) if listed is not None else None
        ok, bad, first_error, n, misses = [], [], None, 0, 0
        while n < end if end is not None else misses < PROBE_PAST:
            problem, _ = _open_step(f, n)
            if problem is None:
                ok.append(n)
                misses = 0
            else:
                misses += 1
                if "doesn't exist" not in problem:
                    bad.append(n)
                    first_error = first_error or problem
            n += 1
    top = ok[-1] if ok else -1
    bad = [k for k in bad if end is not None or k < top]   # past the last, a listing-less file just ends
    problems = []
    if bad:
        names = ", ".join(f"Step#{k}" for k in bad[:4]) + (f" and {len(bad) - 4} more" if len(bad) > 4 else "")
        problems.append(f"{names} {'does' if len(bad) == 1 else 'do'} not open ({first_error.split(' (', 1)[1]}")
    if list_error:
        problems.append(f"the list of its steps does not open ({list_error}); {len(ok)} steps open by name")
    elif first_failed:
        problems.append(f"the index of its steps fails its first lookup ({first_failed}); a retry opens them")
    return ok, "; ".join(problems) or None


def count_steps(path: str | Path) -> int:
    """The number of snapshots that open (:func:`readable_steps`)."""
    return len(readable_steps(path)[0])


def rebuild(path: str | Path, below: int | None = None) -> int:
    """Rewrite ``path`` with its readable steps numbered below ``below`` (all of them by
    default), renumbered Step#0.. in order (readers such as ParaView's take Step#0 to
    Step#N-1), and its attributes, through a new file renamed over it (never half a
    file); returns the number of steps kept."""
    from coupler.output.space import ensure_space

    path = Path(path)
    steps = [k for k in readable_steps(path)[0] if below is None or k < below]
    tmp = path.with_name(path.name + ".rebuild")
    # the copy needs the file's size again: on a full disk say so (DiskFullError) rather than
    # fail inside the copy and leave the part copied beside the file
    ensure_space(path.parent, path.stat().st_size, f"a rewrite of {path.name}")
    try:
        with open_particles(path) as src, h5py.File(tmp, "w") as dst:
            for k, v in src.attrs.items():
                dst.attrs[k] = v
            for i, k in enumerate(steps):
                src.copy(src[f"Step#{k}"], dst, name=f"Step#{i}")
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    tmp.replace(path)
    return len(steps)
