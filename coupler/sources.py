"""Sources of interface kinematics for the SPH inlet (Inlet UW, Kanehira et al.).

A :class:`KinematicsSource` delivers *raw* :class:`~coupler.interface.InterfaceFrame`
s (NaN at the dummy nodes above the surface, with the surface velocities
u_surf, w_surf) on its :class:`~coupler.interface.InterfaceGrid` at the times
t0 + n * interval. Implementations:

* :class:`AnalyticSource`: a target wave (:mod:`potential_flow.waves`) sampled on
  the grid, optionally ramped;
* :class:`FileSource`: the records of a ``kinematics.nc`` written by an earlier
  far-field run (layout in its docstring; :func:`write_kinematics` writes it);
* :class:`InProcessSource`: a far-field model object stepped forward on demand;
* :class:`ReceivedSource`: frames that arrive from a transport (base of an MPI
  source: a subclass implements :meth:`ReceivedSource.receive`);
* :class:`RampedSource`: any of these blended in from rest from a start time
  (``coupling.sph_start`` with ``coupling.ramp_periods``).
"""
from __future__ import annotations

import math
from abc import ABC, abstractmethod

import numpy as np

from coupler.interface import InterfaceFrame, InterfaceGrid, extrapolate_profile
from coupler.output.conventions import cf
from coupler.schedules import step_toward


class KinematicsSource(ABC):
    """Raw interface frames on ``grid`` at the times ``time_of(n)``, n = 0, 1, ...
    (``t0 + n * interval``; a source with uneven times overrides ``time_of`` and
    ``index_of``, the fractional n of a time, as :class:`FileSource` does).

    ``t_end`` is the last time the source can deliver (``inf`` when unbounded).
    :meth:`frame` is asked only for schedule times (``time_of(n)``), in increasing
    order by :class:`~coupler.interface.InletKinematics`.
    """

    def __init__(self, grid: InterfaceGrid, interval: float, t0: float = 0.0, t_end: float = math.inf):
        if not interval > 0:
            raise ValueError(f"source interval must be > 0, got {interval}")
        self.grid, self.interval, self.t0, self.t_end = grid, float(interval), float(t0), float(t_end)

    @abstractmethod
    def frame(self, t: float) -> InterfaceFrame:
        """The raw frame at time t (NaN above the surface, u_surf/w_surf given)."""

    def time_of(self, n: int) -> float:
        return self.t0 + n * self.interval

    def index_of(self, t: float) -> float:
        return (float(t) - self.t0) / self.interval

    def _raw(self, t, eta, u, w, u_surf, w_surf) -> InterfaceFrame:
        g = self.grid
        dummy = g.dummy_mask(eta)
        return InterfaceFrame(t, g.x, g.z, eta, np.where(dummy, np.nan, u), np.where(dummy, np.nan, w),
                              u_surf, w_surf)


def _wave_eta(wave, x, t):
    try:
        return np.asarray(wave.eta(x, t), float)
    except ValueError:   # TargetWave before its time-grouping fix: raschii >= 2 reads t as a time axis
        return np.asarray(wave._model.surface_elevation(np.ravel(x), float(t), include_depth=False),
                          float).reshape(np.shape(x))


def _wave_velocity(wave, x, z, t):
    """(u, w) of a TargetWave at (x, z above SWL), scalar t, evaluated everywhere (all wet)."""
    x, z = np.broadcast_arrays(np.asarray(x, float), np.asarray(z, float))
    try:
        u, w = wave.velocity(x, z, t, all_points_wet=True)
        return np.asarray(u, float), np.asarray(w, float)
    except ValueError:   # as in _wave_eta
        uv = np.asarray(wave._model.velocity(x.ravel(), (z + wave.depth).ravel(), float(t),
                                             all_points_wet=True), float).reshape(-1, 2)
        return uv[:, 0].reshape(x.shape), uv[:, 1].reshape(x.shape)


class AnalyticSource(KinematicsSource):
    """A :class:`~potential_flow.waves.TargetWave` sampled on the grid (grid x = wave x).

    ``ramp`` > 0 multiplies eta and the velocities by r(t) = (1 - cos(pi t / ramp)) / 2
    for t < ramp (1 afterwards); the ramped surface r * eta sets the dummy nodes and
    the surface velocities are r * (u, w)(x, r * eta).
    """

    def __init__(self, wave, grid: InterfaceGrid, interval: float, ramp: float = 0.0, t0: float = 0.0):
        super().__init__(grid, interval, t0)
        self.wave, self.ramp = wave, float(ramp)

    def factor(self, t: float) -> float:
        return ramp_factor(t, 0.0, self.ramp)

    def frame(self, t: float) -> InterfaceFrame:
        r, g = self.factor(t), self.grid
        eta = r * _wave_eta(self.wave, g.x, t)
        X, Z = g.nodes()
        u, w = _wave_velocity(self.wave, X, Z, t)
        us, ws = _wave_velocity(self.wave, g.x, eta, t)
        return self._raw(t, eta, r * u, r * w, r * us, r * ws)


class FileSource(KinematicsSource):
    """Records of a ``kinematics.nc`` (netCDF4/HDF5; read with xarray, engine h5netcdf).

    Layout (what a far-field run writes; :func:`write_kinematics` writes it):

    * dimensions ``time``, ``x``, ``z``;
    * coordinates ``time(time)`` [s], strictly increasing (normally evenly spaced;
      ``interval`` is the mean spacing, uneven records are used as they are);
      ``x(x)`` [m], far-field frame, strictly increasing;
      ``z(z)`` [m above still water], strictly increasing, ``z[0] = -depth`` (bed),
      top level above the highest crest;
    * ``eta(time, x)`` [m above still water];
    * ``u(time, z, x)``, ``w(time, z, x)`` [m s-1] (written in CF's T, Z, Y, X order;
      files of version 0.1.0 before session 19 have (time, x, z)), float64, NaN (or any value: they
      are re-masked to NaN on reading) at the nodes above the surface, z > eta;
    * optional ``u_surf(time, x)``, ``w_surf(time, x)`` [m s-1]: the velocity at the
      free surface (x, eta). Without them the surface values are estimated by linear
      extrapolation of each column's top two wet nodes to z = eta (needed by the
      ``surface`` dummy mode).

    Any dimension order is accepted (transposed on reading). Records are read lazily,
    one per :meth:`frame`. ``frame(t)`` needs t to be a record time (within 1e-9
    interval); past the last record it raises ValueError naming both times.
    """

    def __init__(self, path):
        import xarray as xr

        self.path = str(path)
        self.ds = xr.open_dataset(self.path, engine="h5netcdf")
        missing = [v for v in ("eta", "u", "w") if v not in self.ds]
        if missing:
            raise ValueError(f"{self.path}: kinematics file lacks variable(s) {missing}")
        times = np.asarray(self.ds["time"].values)
        if np.issubdtype(times.dtype, np.timedelta64):
            times = times / np.timedelta64(1, "s")
        self.times = np.asarray(times, float)
        if self.times.size < 1:
            raise ValueError(f"{self.path}: no time records")
        dt = np.diff(self.times)
        if np.any(dt <= 0):
            raise ValueError(f"{self.path}: time records must be strictly increasing")
        grid = InterfaceGrid(self.ds["x"].values, self.ds["z"].values)
        super().__init__(grid, float(dt.mean()) if dt.size else 1.0, self.times[0], self.times[-1])
        self.has_surface = "u_surf" in self.ds and "w_surf" in self.ds

    def close(self) -> None:
        self.ds.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def time_of(self, n: int) -> float:
        return float(self.times[n]) if n < self.times.size else self.t_end + (n - self.times.size + 1) * self.interval

    def index_of(self, t: float) -> float:
        """Fractional record index of t (linear between records, ``interval`` outside)."""
        t, T = float(t), self.times
        if T.size > 1 and T[0] <= t <= T[-1]:
            return float(np.interp(t, T, np.arange(T.size)))
        return (t - T[0]) / self.interval if t < T[0] else T.size - 1 + (t - T[-1]) / self.interval

    def frame(self, t: float) -> InterfaceFrame:
        n = round(self.index_of(t))
        if n > self.times.size - 1 and t > self.times[-1]:
            raise ValueError(f"requested t={t} is past the last record t={self.times[-1]} of {self.path}")
        if n < 0 or n >= self.times.size or abs(self.times[n] - t) > 1e-9 * self.interval:
            raise ValueError(f"requested t={t} is not a record time of {self.path} "
                             f"({self.times[0]} .. {self.times[-1]} every {self.interval})")
        rec = self.ds.isel(time=n)
        get = lambda v, dims: np.asarray(rec[v].transpose(*dims).values, float)  # noqa: E731
        eta, u, w = get("eta", ("x",)), get("u", ("x", "z")), get("w", ("x", "z"))
        if self.has_surface:
            us, ws = get("u_surf", ("x",)), get("w_surf", ("x",))
        else:
            us, ws = _surface_by_extrapolation(self.grid.z, eta, u, w)
        return self._raw(float(self.times[n]), eta, u, w, us, ws)


def _surface_by_extrapolation(z, eta, u, w):
    """u, w at z = eta from the linear extrapolation of each column's top two wet nodes."""
    return tuple(extrapolate_profile(z, eta, f, eta[:, None])[:, 0] for f in (u, w))


def write_kinematics(path, frames, attrs: dict | None = None) -> None:
    """Write raw frames (one grid) as a ``kinematics.nc`` in the :class:`FileSource` layout."""
    import xarray as xr

    frames = list(frames)
    f0 = frames[0]
    data = {"eta": (("time", "x"), np.stack([f.eta for f in frames])),
            "u": (("time", "z", "x"), np.stack([f.u.T for f in frames])),
            "w": (("time", "z", "x"), np.stack([f.w.T for f in frames]))}
    if all(f.u_surf is not None for f in frames):
        data["u_surf"] = (("time", "x"), np.stack([f.u_surf for f in frames]))
        data["w_surf"] = (("time", "x"), np.stack([f.w_surf for f in frames]))
    ds = xr.Dataset(data, coords={"time": [f.time for f in frames], "x": f0.x, "z": f0.z},
                    attrs=attrs or {})
    for k in ds.variables:
        ds[k].attrs.update(cf(k))
    ds.to_netcdf(path, engine="h5netcdf")


class InProcessSource(KinematicsSource):
    """A far-field model in the same process, stepped forward on demand.

    The model has attributes ``time``, ``dt``, a method ``time_step(dt)`` and
    samplers ``eta_at(x)`` and ``velocity_at(x, z) -> (u, w)`` (z above SWL; points
    above the surface get the surface value). ``frame(t)`` steps the model with
    :func:`~coupler.schedules.step_toward` ``(model.dt, t - model.time)`` until it
    reaches t (so frames fall exactly on the schedule; with ``interval`` a multiple of
    dt no step is shortened) and samples it. ``interval`` defaults to ``model.dt``; t0
    is the model's time at construction.
    A time the model has already passed raises ValueError (the model cannot go back).
    """

    def __init__(self, model, grid: InterfaceGrid, interval: float | None = None):
        super().__init__(grid, model.dt if interval is None else interval, float(model.time))
        self.model = model

    def step_to(self, t: float) -> None:
        """Step the model to time t with the step rule of the time loop's far-field driver
        (FarfieldDriver.advance: a step of dt - 1e-15 here once made in-process frames
        differ from the MPI rank's by ~1e-7 m), landing on the outputs' times as that loop
        does where the model has writers (FarfieldWithOutputs.next_output_time)."""
        m, tol = self.model, 1e-9 * self.interval
        if t < m.time - tol:
            raise ValueError(f"requested t={t} is before the far-field model's time {m.time}")
        next_output = getattr(m, "next_output_time", None)
        while m.time < t - tol:
            # and on every frame time on the way, as an MPI rank's frame schedule lands on
            # them (a first frame asked for at a late SPH start steps there from t0)
            limit = min(t, self.time_of(math.floor(self.index_of(m.time) + 1e-9) + 1)) - m.time
            if next_output is not None:
                tn = next_output()
                if tn > m.time:
                    limit = min(limit, tn - m.time)
            m.time_step(step_toward(m.dt, limit))

    def frame(self, t: float) -> InterfaceFrame:
        m = self.model
        self.step_to(t)
        g = self.grid
        eta = np.asarray(m.eta_at(g.x), float)
        X, Z = g.nodes()
        u, w = (np.asarray(a, float).reshape(X.shape) for a in m.velocity_at(X.ravel(), Z.ravel()))
        us, ws = (np.asarray(a, float) for a in m.velocity_at(g.x, eta))
        return self._raw(t, eta, u, w, us, ws)


class ReceivedSource(KinematicsSource):
    """Frames that arrive from a transport, in increasing time (base for an MPI source).

    Subclasses implement :meth:`receive` (blocking; returns the next raw frame, e.g.
    ``InterfaceFrame.from_message(buf, grid.x, grid.z)`` after an MPI ``Recv`` of
    ``InterfaceFrame.message_size(nx, nz)`` float64). ``frame(t)`` receives until the
    frame at t has arrived; frames received ahead are kept until asked for.
    """

    def __init__(self, grid: InterfaceGrid, interval: float, t0: float = 0.0):
        super().__init__(grid, interval, t0)
        self._pending: dict[int, InterfaceFrame] = {}
        self._newest: float | None = None

    @abstractmethod
    def receive(self) -> InterfaceFrame:
        """Block until the next frame arrives and return it."""

    def frame(self, t: float) -> InterfaceFrame:
        n = round(self.index_of(t))
        while n not in self._pending:
            if self._newest is not None and self._newest > t + 1e-9 * self.interval:
                raise ValueError(f"frame t={t} was not received (newest received t={self._newest})")
            f = self.receive()
            self._newest = f.time
            self._pending[round(self.index_of(f.time))] = f
        return self._pending.pop(n)


def ramp_factor(t: float, start: float, ramp: float) -> float:
    """r(t) = (1 - cos(pi (t - start) / ramp)) / 2 on [start, start + ramp], 0 before,
    1 after (the ramp of :class:`AnalyticSource`, moved to ``start``)."""
    s = t - start
    if s <= 0.0:
        return 0.0 if ramp > 0 else 1.0
    if ramp <= 0 or s >= ramp:
        return 1.0
    return 0.5 * (1 - math.cos(math.pi * s / ramp))


class RampedSource(KinematicsSource):
    """Another source's frames blended in from rest: eta, u, w and the surface velocities
    are multiplied by :func:`ramp_factor` ``(t, start, ramp)``, as an analytic source
    ramps its wave from t = 0.

    A far field spun up to ``start`` then hands the SPH inlet its developed wave train
    with the same start-up as the analytic source's, instead of the wave front with its
    set-down precursor and dispersive tail. The ramped surface r * eta sets the dummy
    nodes. Nodes that it wets above the source's own surface (under a trough, where
    r * eta > eta) take r times the source's surface velocity: the source has no value
    there, and the surface value is what the ``surface`` dummy mode would give them.
    """

    def __init__(self, inner: KinematicsSource, start: float, ramp: float):
        super().__init__(inner.grid, inner.interval, inner.t0, inner.t_end)
        if not ramp > 0:
            raise ValueError(f"ramp must be > 0 s, got {ramp}")
        self.inner, self.start, self.ramp = inner, float(start), float(ramp)

    @property
    def model(self):
        """The in-process far field the wrapped source steps, if any (a stop names its time)."""
        return getattr(self.inner, "model", None)

    def time_of(self, n: int) -> float:
        return self.inner.time_of(n)

    def index_of(self, t: float) -> float:
        return self.inner.index_of(t)

    def frame(self, t: float) -> InterfaceFrame:
        f = self.inner.frame(t)
        r = ramp_factor(t, self.start, self.ramp)
        if r == 1.0:
            return f
        us, ws = f.u_surf, f.w_surf
        if us is None:
            us, ws = _surface_by_extrapolation(self.grid.z, f.eta, f.u, f.w)
        eta = r * f.eta
        u = np.where(np.isnan(f.u), us[:, None], f.u)
        w = np.where(np.isnan(f.w), ws[:, None], f.w)
        return self._raw(f.time, eta, r * u, r * w, r * us, r * ws)
