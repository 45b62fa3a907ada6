"""Time-series NetCDF files written record by record (h5netcdf, CF attributes).

Records are kept in memory and flushed in one open-write-close of the file at
least every ``FLUSH_SECONDS`` of wall time (and every ``FLUSH_RECORDS`` records,
at the end of a run, before a checkpoint and when a run stops), so the file on
disk is always a complete NetCDF file, readable by
``xarray.open_dataset(path, engine="h5netcdf")``, even if the run is killed: it
then lacks at most the last few seconds of records.
"""
from __future__ import annotations

import atexit
import json
import time as _time
import weakref
from pathlib import Path

import h5netcdf
import numpy as np

from coupler.output.conventions import cf


FLUSH_SECONDS = 2.0
FLUSH_RECORDS = 200
_OPEN: "weakref.WeakSet[TimeSeriesFile]" = weakref.WeakSet()


def flush_all() -> None:
    """Write every pending record of every file (end of run, stop, checkpoint)."""
    for f in list(_OPEN):
        f.flush()


atexit.register(flush_all)


class TimeSeriesFile:
    """A NetCDF file with fixed coordinates and variables that grow along ``time``.

    ``coords``: name -> 1-D array (static coordinates such as x or gauge).
    ``series``: name -> tuple of non-time dimensions (a variable (time, *dims)).
    ``static``: name -> (dims, array) written once (h(x), x(gauge) ...); integer arrays
    stay integer, others are written as float64.
    ``var_attrs``: name -> attributes replacing the :mod:`conventions` table's for that
    variable (a file whose ``x`` is not the table's coordinate x).
    """

    __checkpoint_exclude__ = ("_pending", "_last_flush", "_disk_full")
    _disk_full = False            # set once a flush found too little free space
    registry: list | None = None  # when set, every new file appends itself (checkpoints find them)
    resume: bool = False          # when set, files are reopened instead of created (restart)

    def __init__(self, path: str | Path, coords: dict, series: dict, static: dict | None = None,
                 attrs: dict | None = None, attrs_extra: dict | None = None, var_attrs: dict | None = None):
        self.path = Path(path)
        self.series = dict(series)
        self.n = 0
        self._pending: list = []
        self._last_flush = float("-inf")  # the first record goes to disk at once
        _OPEN.add(self)
        if TimeSeriesFile.registry is not None:
            TimeSeriesFile.registry.append(self)
        if TimeSeriesFile.resume and not self.path.exists():
            from coupler.schema import SceneError

            raise SceneError("--restart", str(self.path.parent), f"a run folder that still holds {self.path.name}: "
                             "the checkpoint counts its records, and a new file would start with that many "
                             "empty ones; copy it back from the run")
        if TimeSeriesFile.resume and self.path.exists():
            # records written before the checkpoint is loaded go after the existing ones; the
            # checkpoint then sets ``n`` and :meth:`truncate` drops every later record
            with h5netcdf.File(self.path, "r") as f:
                self.n = f.dimensions["time"].size
                for name, dims in self.series.items():
                    if name in f.variables and tuple(f[name].dimensions) != ("time", *dims):
                        from coupler.schema import SceneError

                        raise SceneError("--restart", str(self.path.parent), f"output files in this version's "
                                         f"layout: {self.path.name} has {name}{tuple(f[name].dimensions)}, this "
                                         f"version writes {name}{('time', *dims)} (restart with the version that "
                                         "wrote it)")
            return
        self.path.parent.mkdir(parents=True, exist_ok=True)
        with h5netcdf.File(self.path, "w") as f:
            dims = {"time": None}
            for name, values in coords.items():
                dims[name] = len(values)
            f.dimensions = dims
            var_attrs = var_attrs or {}
            for name, values in coords.items():
                v = f.create_variable(name, (name,), data=np.asarray(values))
                v.attrs.update(var_attrs.get(name, cf(name)))
            t = f.create_variable("time", ("time",), dtype="f8")
            t.attrs.update(cf("time"))
            static = static or {}
            for name, vdims in self.series.items():
                v = f.create_variable(name, ("time",) + tuple(vdims), dtype="f8", fillvalue=np.nan)
                v.attrs.update(var_attrs.get(name, cf(name)))
                # CF auxiliary coordinates: static 1-D variables on one of this variable's dimensions
                aux = [k for k, (sd, _) in static.items() if len(sd) == 1 and sd[0] in vdims]
                if aux:
                    v.attrs["coordinates"] = " ".join(aux)
            for name, (vdims, values) in static.items():
                values = np.asarray(values)
                values = values.astype("i8" if values.dtype.kind in "iu" else "f8")
                v = f.create_variable(name, tuple(vdims), data=values)
                v.attrs.update(var_attrs.get(name, cf(name)))
            for k, val in {**(attrs or {}), **(attrs_extra or {})}.items():
                f.attrs[k] = val if isinstance(val, (str, int, float)) else json.dumps(val)

    def truncate(self) -> None:
        """Drop records beyond ``n`` (a restart resumes after its checkpoint's last record)."""
        self._pending.clear()
        with h5netcdf.File(self.path, "a", locking=False) as f:
            if f.dimensions["time"].size > self.n:
                f.resize_dimension("time", self.n)

    def append(self, time: float, **values) -> None:
        unknown = set(values) - set(self.series)
        if unknown:
            raise KeyError(f"{self.path.name}: no series {sorted(unknown)}")
        self._pending.append((float(time), {k: np.array(v, dtype="f8") for k, v in values.items()}))
        self.n += 1
        if len(self._pending) >= FLUSH_RECORDS or _time.perf_counter() - self._last_flush >= FLUSH_SECONDS:
            self.flush()

    def flush(self) -> None:
        """Write the pending records (one open of the file). The file is opened without
        HDF5's file lock: the run is its only writer, and a user reading the file while the
        run goes on (xarray takes a lock) must not make the run fail."""
        self._last_flush = _time.perf_counter()
        if not self._pending or self._disk_full:
            return
        from coupler.output.space import DiskFullError, ensure_space

        need = sum(np.asarray(v).nbytes + 8 for _, vals in self._pending for v in vals.values() if v is not None)
        try:
            ensure_space(self.path.parent, 2 * need, f"{len(self._pending)} records of {self.path.name}")
        except DiskFullError:
            # the file stays as its last complete write left it: later flushes (the stop's,
            # the interpreter's exit hook) must not try again and print a second error
            self._disk_full = True
            self._pending = []
            raise
        pending, self._pending = self._pending, []
        first = self.n - len(pending)
        with h5netcdf.File(self.path, "a", locking=False) as f:
            f.resize_dimension("time", self.n)
            f["time"][first:self.n] = [t for t, _ in pending]
            for name in self.series:
                rows = [vals.get(name) for _, vals in pending]
                if all(r is None for r in rows):
                    continue
                shape = f[name].shape[1:]
                for r in rows:   # a 2-D record in another axis order would reshape silently
                    if r is not None and np.ndim(r) > 1 and np.shape(r) != shape:
                        raise ValueError(f"{self.path.name}: a {name} record of shape {np.shape(r)} for the "
                                         f"file's {shape}")
                block = np.stack([np.full(shape, np.nan) if r is None else r.reshape(shape) for r in rows])
                f[name][first:self.n, ...] = block

    def set_attrs(self, **attrs) -> None:
        with h5netcdf.File(self.path, "a", locking=False) as f:
            for k, val in attrs.items():
                f.attrs[k] = val if isinstance(val, (str, int, float)) else json.dumps(val)
