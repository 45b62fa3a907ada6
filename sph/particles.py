"""Particle storage: structure of arrays, (N, dim) for vectors.

``idp`` is a lifelong identifier: it never changes when particles are sorted,
added or removed (new particles get ids above every id ever issued).
``ptype``: FLUID (0) particles are integrated; BOUNDARY (1) are fixed, their density
evolves (DBC) or is interpolated (mDBC); BUFFER (2) act as fluid neighbours but their
velocity and density are prescribed by an inlet object, only their position is
advanced (x += v dt).

Besides the core fields, integrators and boundary models attach per-particle arrays
with :meth:`ParticleSet.add_array`; every attached array follows sorting, selection
and appending.
"""
from __future__ import annotations

import numpy as np
from numba import njit, prange

FLUID = 0
BOUNDARY = 1
BUFFER = 2

CORE = ("idp", "ptype", "pos", "vel", "rho", "p", "mass")


class ParticleSet:
    def __init__(self, pos, vel=None, rho=None, ptype=None, mass=None, idp=None, p=None):
        pos = np.ascontiguousarray(pos, dtype=float)
        n, dim = pos.shape
        self.dim = dim
        self.pos = pos
        self.vel = np.zeros((n, dim)) if vel is None else np.ascontiguousarray(vel, dtype=float).reshape(n, dim)
        self.rho = np.zeros(n) if rho is None else np.ascontiguousarray(rho, dtype=float).reshape(n)
        self.p = np.zeros(n) if p is None else np.ascontiguousarray(p, dtype=float).reshape(n)
        self.ptype = (np.zeros(n, dtype=np.int8) if ptype is None
                      else np.ascontiguousarray(ptype, dtype=np.int8).reshape(n))
        self.mass = np.zeros(n) if mass is None else np.broadcast_to(np.asarray(mass, dtype=float), (n,)).copy()
        self.idp = (np.arange(n, dtype=np.int64) if idp is None
                    else np.ascontiguousarray(idp, dtype=np.int64).reshape(n))
        self.extra: dict[str, np.ndarray] = {}
        self.next_id = int(self.idp.max()) + 1 if n else 0

    # -- bookkeeping -------------------------------------------------------------
    def __len__(self) -> int:
        return self.pos.shape[0]

    @property
    def n(self) -> int:
        return self.pos.shape[0]

    def count(self, kind: int) -> int:
        return int(np.count_nonzero(self.ptype == kind))

    def names(self):
        return list(CORE) + list(self.extra)

    def get(self, name: str) -> np.ndarray:
        return getattr(self, name) if name in CORE else self.extra[name]

    def _set(self, name: str, arr: np.ndarray) -> None:
        if name in CORE:
            setattr(self, name, arr)
        else:
            self.extra[name] = arr

    def add_array(self, name: str, arr: np.ndarray) -> None:
        """Attach a per-particle array (first axis N) that follows every reordering."""
        if name in CORE:
            raise ValueError(f"{name} is a core field")
        arr = np.ascontiguousarray(arr)
        if arr.shape[0] != self.n:
            raise ValueError(f"{name}: {arr.shape[0]} rows for {self.n} particles")
        self.extra[name] = arr

    def permute(self, order: np.ndarray) -> None:
        """Reorder every array by ``order`` (new[i] = old[order[i]]); a parallel row
        gather (5x numpy's fancy indexing of the (N, dim) arrays on 2 threads)."""
        order = np.ascontiguousarray(order, dtype=np.int64)
        for name in self.names():
            src = self.get(name)
            dst = np.empty_like(src)
            gather_rows(src.reshape(src.shape[0], -1), order, dst.reshape(dst.shape[0], -1))
            self._set(name, dst)

    def select(self, keep: np.ndarray) -> None:
        """Keep only the rows where ``keep`` is true (ids are preserved)."""
        for name in self.names():
            self._set(name, np.ascontiguousarray(self.get(name)[keep]))

    def append(self, pos, vel, rho, ptype, mass, extra_defaults: dict | None = None) -> np.ndarray:
        """Append particles with fresh ids; returns the new ids. Attached arrays of the new
        rows take ``extra_defaults[name]`` or, for names also in the core, a copy of it
        (``vel_m1`` <- vel, ``rho_m1`` <- rho, ...), else zeros / NaN."""
        pos = np.atleast_2d(np.asarray(pos, dtype=float))
        m = pos.shape[0]
        new = {
            "pos": pos,
            "vel": np.broadcast_to(np.asarray(vel, dtype=float), (m, self.dim)).copy(),
            "rho": np.broadcast_to(np.asarray(rho, dtype=float), (m,)).copy(),
            "p": np.zeros(m),
            "ptype": np.broadcast_to(np.asarray(ptype, dtype=np.int8), (m,)).copy(),
            "mass": np.broadcast_to(np.asarray(mass, dtype=float), (m,)).copy(),
            "idp": np.arange(self.next_id, self.next_id + m, dtype=np.int64),
        }
        self.next_id += m
        extra_defaults = extra_defaults or {}
        for name, arr in self.extra.items():
            if name in extra_defaults:
                val = np.broadcast_to(np.asarray(extra_defaults[name], dtype=arr.dtype), (m,) + arr.shape[1:]).copy()
            else:
                base = name.split("_")[0]
                if base in new and new[base].shape[1:] == arr.shape[1:]:
                    val = new[base].astype(arr.dtype).copy()
                elif np.issubdtype(arr.dtype, np.floating):
                    val = np.full((m,) + arr.shape[1:], np.nan, dtype=arr.dtype)
                else:
                    val = np.zeros((m,) + arr.shape[1:], dtype=arr.dtype)
            new[name] = val
        for name in self.names():
            self._set(name, np.ascontiguousarray(np.concatenate([self.get(name), new[name]])))
        return new["idp"]

    def copy(self) -> "ParticleSet":
        out = ParticleSet(self.pos.copy(), self.vel.copy(), self.rho.copy(), self.ptype.copy(),
                          self.mass.copy(), self.idp.copy(), self.p.copy())
        out.extra = {k: v.copy() for k, v in self.extra.items()}
        out.next_id = self.next_id
        return out


@njit(parallel=True, cache=True)
def gather_rows(src, order, dst):
    """dst[i, :] = src[order[i], :] (NumPy twin: ``src[order]``)."""
    for i in prange(order.shape[0]):
        j = order[i]
        for k in range(src.shape[1]):
            dst[i, k] = src[j, k]
