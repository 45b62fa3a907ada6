"""Particle snapshots in the H5Part layout (ParaView and VisIt open it natively).

Layout: one group ``Step#N`` per snapshot, attribute ``TimeValue`` (s), datasets
``x, y, z, u, v, w, rho, p, id, type`` of equal length; in 2D ``y`` and ``v`` are
zeros. The file is opened and closed for each snapshot, so it stays readable.
"""
from __future__ import annotations

from pathlib import Path

import h5py
import numpy as np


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
            with h5py.File(self.path, "r") as f:
                self.n = 1 + max((int(k.split("#")[1]) for k in f if k.startswith("Step#")), default=-1)
            return
        self.path.parent.mkdir(parents=True, exist_ok=True)
        with h5py.File(self.path, "w") as f:
            for k, v in (attrs or {}).items():
                f.attrs[k] = v

    def truncate(self) -> None:
        """Delete snapshots numbered ``n`` and above (restart)."""
        with h5py.File(self.path, "a", locking=False) as f:
            for k in list(f):
                if k.startswith("Step#") and int(k.split("#")[1]) >= self.n:
                    del f[k]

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


def read_step(path: str | Path, n: int) -> dict:
    """One snapshot as a dict of arrays plus ``time``."""
    with h5py.File(path, "r") as f:
        g = f[f"Step#{n}"]
        out = {k: g[k][()] for k in g}
        out["time"] = float(g.attrs["TimeValue"])
    return out


def count_steps(path: str | Path) -> int:
    with h5py.File(path, "r") as f:
        return sum(1 for k in f if k.startswith("Step#"))
