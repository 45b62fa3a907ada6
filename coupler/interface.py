"""Wave-kinematics interface between the far field and the SPH inlet (Inlet UW).

Method: Kanehira, Draycott, Rogers & Stansby, "An enhanced inlet boundary condition
for stable and accurate nonlinear wave simulations" (Inlet UW;
``/work/shared/reference/inlet_uw_paper.txt``, section II.B). Both the horizontal
and the vertical velocity of the far field are sampled on a fixed grid of columns
x_i by levels z_j, *bilinearly* interpolated to the inlet particles, and grid
nodes above the free surface eta(x_i) -- where the far field has no velocity --
get *dummy* values so that the interpolation does not underestimate the velocity
just below the surface (which would let the inlet particles detach from it).

Frame: x along the wave direction in the far-field frame, z **above still water**
(bed at z = -depth). A raw :class:`InterfaceFrame` is NaN at the dummy nodes
(z_j > eta_i); :meth:`InterfaceFrame.filled` applies one of the dummy modes of
:data:`FILL_MODES`.

Pipeline: a :class:`~coupler.sources.KinematicsSource` delivers raw frames at its
``interval``; :class:`InletKinematics` fills them, keeps them in a
:class:`FrameBuffer`, interpolates in time (linear or cubic Hermite) and then in
space (:func:`bilinear`) and maps coordinates to the SPH frame.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

FILL_MODES = ("surface", "extrapolate", "none")
TIME_MODES = ("linear", "hermite")


def _ro(a, ndim: int, name: str) -> np.ndarray:
    a = np.ascontiguousarray(a, dtype=np.float64)
    if a.ndim != ndim:
        raise ValueError(f"{name} must have {ndim} dimension(s), got shape {a.shape}")
    a.setflags(write=False)
    return a


def _increasing(a: np.ndarray, name: str) -> None:
    if a.size < 2 or not np.all(np.diff(a) > 0) or not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must hold >= 2 finite, strictly increasing values, got {a}")


@dataclass(frozen=True, eq=False)
class InterfaceGrid:
    """Columns ``x`` (far-field frame, increasing) by levels ``z`` (above SWL, increasing).

    ``z[0]`` is the bed (z = -depth); the top level lies above the highest crest.
    Nodes with z_j > eta(x_i) are dummy nodes (:meth:`dummy_mask`).
    """

    x: np.ndarray
    z: np.ndarray

    def __post_init__(self):
        object.__setattr__(self, "x", _ro(self.x, 1, "x"))
        object.__setattr__(self, "z", _ro(self.z, 1, "z"))
        _increasing(self.x, "InterfaceGrid.x")
        _increasing(self.z, "InterfaceGrid.z")

    @classmethod
    def for_buffer(cls, x0: float, x1: float, dx: float, depth: float, crest: float,
                   n_levels: int = 24) -> "InterfaceGrid":
        """Grid covering the inlet buffer [x0, x1] (far-field frame).

        Columns: ``linspace(x0, x1, n)`` with the fewest n >= 2 giving spacing <= dx.
        Levels: ``n_levels`` uniform levels from the bed z = -depth with spacing
        dz = (depth + crest) / (n_levels - 2), so that ``z[-2] == crest`` and the top
        level ``z[-1] = crest + dz`` lies above the highest crest.
        """
        if not x1 > x0 or not dx > 0 or not depth > 0 or not crest > 0 or n_levels < 3:
            raise ValueError(f"for_buffer needs x1 > x0, dx > 0, depth > 0, crest > 0, n_levels >= 3; "
                             f"got x0={x0}, x1={x1}, dx={dx}, depth={depth}, crest={crest}, n_levels={n_levels}")
        nx = max(2, math.ceil((x1 - x0) / dx - 1e-9) + 1)
        dz = (depth + crest) / (n_levels - 2)
        return cls(np.linspace(x0, x1, nx), -depth + dz * np.arange(n_levels))

    @property
    def shape(self) -> tuple[int, int]:
        return (self.x.size, self.z.size)

    @property
    def depth(self) -> float:
        return -float(self.z[0])

    def nodes(self) -> tuple[np.ndarray, np.ndarray]:
        """(X, Z), each of shape (column, level)."""
        return np.meshgrid(self.x, self.z, indexing="ij")

    def dummy_mask(self, eta) -> np.ndarray:
        """True at nodes above the surface, z_j > eta_i; shape (column, level)."""
        return self.z[None, :] > np.asarray(eta, float)[:, None]


@dataclass(frozen=True, eq=False)
class InterfaceFrame:
    """Far-field kinematics on the interface grid at one time.

    Arrays: ``x(column)``, ``z(level)``, ``eta(column)`` [m above SWL],
    ``u(column, level)``, ``w(column, level)`` [m/s], NaN at dummy nodes (z > eta)
    until :meth:`filled`; optional ``u_surf(column)``, ``w_surf(column)``: the velocity
    at the free surface (x_i, eta_i), needed by the ``surface`` dummy mode.
    ``fill`` is None for a raw frame, else the dummy mode applied.

    The same layout is one time record of ``kinematics.nc`` (see
    :class:`coupler.sources.FileSource`) and one MPI message (:meth:`to_message`).
    """

    time: float
    x: np.ndarray
    z: np.ndarray
    eta: np.ndarray
    u: np.ndarray
    w: np.ndarray
    u_surf: np.ndarray | None = None
    w_surf: np.ndarray | None = None
    fill: str | None = None

    def __post_init__(self):
        nx, nz = np.size(self.x), np.size(self.z)
        for name, nd in (("x", 1), ("z", 1), ("eta", 1), ("u", 2), ("w", 2), ("u_surf", 1), ("w_surf", 1)):
            if getattr(self, name) is not None:
                object.__setattr__(self, name, _ro(getattr(self, name), nd, name))
        object.__setattr__(self, "time", float(self.time))
        shapes = {"eta": (nx,), "u": (nx, nz), "w": (nx, nz), "u_surf": (nx,), "w_surf": (nx,)}
        for name, shape in shapes.items():
            a = getattr(self, name)
            if a is not None and a.shape != shape:
                raise ValueError(f"InterfaceFrame.{name} has shape {a.shape}, expected {shape} "
                                 f"for {nx} columns x {nz} levels")
        if (self.u_surf is None) != (self.w_surf is None):
            raise ValueError("give both u_surf and w_surf, or neither")
        if self.fill is not None and self.fill not in FILL_MODES:
            raise ValueError(f"fill {self.fill!r} not in {FILL_MODES}")

    @property
    def dummy(self) -> np.ndarray:
        """True at dummy nodes z_j > eta_i (column, level)."""
        return self.z[None, :] > self.eta[:, None]

    def filled(self, mode: str = "surface") -> "InterfaceFrame":
        """Copy with the dummy nodes set by :func:`fill_dummies` (``mode`` in FILL_MODES)."""
        if self.fill == mode:
            return self
        if self.fill is not None:
            raise ValueError(f"frame at t={self.time} is already filled with {self.fill!r}")
        u, w = fill_dummies(self.z, self.eta, self.u, self.w, mode, self.u_surf, self.w_surf)
        return replace(self, u=u, w=w, fill=mode)

    # -- one MPI message: contiguous float64 ------------------------------------------
    @staticmethod
    def message_size(nx: int, nz: int) -> int:
        """Length of :meth:`to_message` for nx columns and nz levels: 1 + 3 nx + 2 nx nz."""
        return 1 + 3 * nx + 2 * nx * nz

    def to_message(self) -> np.ndarray:
        """[time, eta(nx), u_surf(nx), w_surf(nx), u(nx*nz, C order), w(nx*nz)] as float64.

        Missing u_surf/w_surf are sent as NaN; x and z are not sent (fixed grid).
        """
        nan = np.full(self.x.size, np.nan)
        us = nan if self.u_surf is None else self.u_surf
        ws = nan if self.w_surf is None else self.w_surf
        return np.concatenate(([self.time], self.eta, us, ws, self.u.ravel(), self.w.ravel()))

    @classmethod
    def from_message(cls, buf, x, z, fill: str | None = None) -> "InterfaceFrame":
        """Inverse of :meth:`to_message` on the grid (x, z)."""
        buf = np.asarray(buf, np.float64)
        nx, nz = np.size(x), np.size(z)
        if buf.size != cls.message_size(nx, nz):
            raise ValueError(f"message of {buf.size} values, expected {cls.message_size(nx, nz)} "
                             f"for {nx} columns x {nz} levels")
        eta, us, ws = buf[1:1 + nx], buf[1 + nx:1 + 2 * nx], buf[1 + 2 * nx:1 + 3 * nx]
        u = buf[1 + 3 * nx:1 + 3 * nx + nx * nz].reshape(nx, nz)
        w = buf[1 + 3 * nx + nx * nz:].reshape(nx, nz)
        surf = not np.all(np.isnan(us))
        return cls(buf[0], x, z, eta, u, w, us if surf else None, ws if surf else None, fill)


def fill_dummies(z, eta, u, w, mode: str = "surface", u_surf=None, w_surf=None):
    """Dummy velocities at the nodes above the surface (Kanehira et al., Inlet UW, Fig. 2).

    Returns copies of u, w (column, level) with every node z_j > eta_i replaced by

    * ``surface`` (default): the column's free-surface velocity u_surf_i, w_surf_i
      (the far-field value at (x_i, eta_i)); the bilinear interpolation then sees a
      velocity profile continued at its surface value instead of falling to zero;
    * ``extrapolate``: linear extrapolation of the column's profile through its top
      two wet nodes (one wet node: that value; none: zero);
    * ``none``: zero -- the naive grid, whose bilinear interpolation underestimates
      u just below a crest (kept for comparison).

    Wet nodes (z_j <= eta_i) are returned unchanged. Wet nodes are contiguous from the
    bed because z increases.
    """
    if mode not in FILL_MODES:
        raise ValueError(f"dummy fill mode {mode!r} not in {FILL_MODES}")
    z, eta = np.asarray(z, float), np.asarray(eta, float)
    dummy = z[None, :] > eta[:, None]
    out = []
    if mode == "surface" and (u_surf is None or w_surf is None):
        raise ValueError("dummy mode 'surface' needs the surface velocities u_surf, w_surf "
                         "(from the frame or its source)")
    for f, fs in ((u, u_surf), (w, w_surf)):
        f = np.asarray(f, float)
        if mode == "none":
            d = 0.0
        elif mode == "surface":
            d = np.asarray(fs, float)[:, None]
        else:
            d = extrapolate_profile(z, eta, f, z[None, :])
        out.append(np.where(dummy, d, f))
    return out[0], out[1]


def extrapolate_profile(z, eta, f, zq):
    """Linear extrapolation of each column's profile f(column, level) through its top
    two wet nodes (z_j <= eta_i), evaluated at heights ``zq`` (column, ...).

    One wet node: its value; no wet node: zero.
    """
    z, eta, f = np.asarray(z, float), np.asarray(eta, float), np.asarray(f, float)
    nwet = np.sum(z[None, :] <= eta[:, None], axis=1)
    k, km = np.maximum(nwet - 1, 0), np.maximum(nwet - 2, 0)
    cols = np.arange(eta.size)
    fk, dz = f[cols, k], z[k] - z[km]
    slope = np.divide(fk - f[cols, km], dz, out=np.zeros_like(fk), where=dz > 0)
    ext = fk[:, None] + slope[:, None] * (np.asarray(zq, float) - z[k][:, None])
    return np.where((nwet > 0)[:, None], ext, 0.0)


def bilinear(xg, zg, fields, xp, zp):
    """Bilinear interpolation of node fields (column, level) to points (xp, zp).

    Vectorised over any shape of (xp, zp) (broadcast); ``fields`` is one array or a
    sequence of arrays sharing the grid, returned in the same form.
    Points outside the grid are clamped: x to [xg[0], xg[-1]] (nearest column), z below
    the bed to the bed level zg[0], z above the top level to the top level zg[-1].
    Exact for f = a + b x + c z + d x z.
    """
    xg, zg = np.asarray(xg, float), np.asarray(zg, float)
    xp, zp = np.broadcast_arrays(np.asarray(xp, float), np.asarray(zp, float))
    xc, zc = np.clip(xp, xg[0], xg[-1]), np.clip(zp, zg[0], zg[-1])
    i = np.clip(np.searchsorted(xg, xc, side="right") - 1, 0, xg.size - 2)
    j = np.clip(np.searchsorted(zg, zc, side="right") - 1, 0, zg.size - 2)
    tx = (xc - xg[i]) / (xg[i + 1] - xg[i])
    tz = (zc - zg[j]) / (zg[j + 1] - zg[j])
    single = isinstance(fields, np.ndarray)
    res = []
    for f in ([fields] if single else fields):
        f = np.asarray(f, float)
        res.append((1 - tx) * ((1 - tz) * f[i, j] + tz * f[i, j + 1])
                   + tx * ((1 - tz) * f[i + 1, j] + tz * f[i + 1, j + 1]))
    return res[0] if single else tuple(res)


def linear_x(xg, f, xp):
    """Linear interpolation of a column field f(column) to xp, clamped to [xg[0], xg[-1]]."""
    return np.interp(np.asarray(xp, float), xg, f)


def _derivative_weights(t: np.ndarray, t0: float) -> np.ndarray:
    """Finite-difference weights of d/dt at t0 from nodes t (exact for degree < len(t))."""
    s = (t - t0) / (t.max() - t.min())
    p = np.arange(t.size)
    rhs = np.zeros(t.size)
    rhs[1] = 1.0 / (t.max() - t.min())
    return np.linalg.solve(s[None, :] ** p[:, None], rhs)


class FrameBuffer:
    """Frames in increasing time as they arrive; interpolation between them in time.

    ``linear``: between the two frames bracketing t. ``hermite``: cubic Hermite
    between them with finite-difference slopes at each of the two frames from the
    (up to) five nearest frames (non-uniform times allowed, one-sided near the
    ends), exact for fields linear in time, 4th-order for smooth fields. The slopes
    of the newest frames change once a newer frame arrives (the stencil recentres),
    which :class:`InletKinematics` avoids by fetching two frames ahead.

    Never extrapolates: t after the newest (or before the oldest kept) frame raises
    ValueError naming the requested and the newest/oldest times. Frames are
    interpolated as pushed; push *filled* frames (NaN dummies would spread).
    At most ``maxlen`` frames are kept (the oldest are dropped).
    """

    def __init__(self, maxlen: int = 64):
        if maxlen < 2:
            raise ValueError(f"FrameBuffer maxlen must be >= 2, got {maxlen}")
        self.maxlen = maxlen
        self._frames: list[InterfaceFrame] = []

    def __len__(self) -> int:
        return len(self._frames)

    @property
    def times(self) -> np.ndarray:
        return np.array([f.time for f in self._frames])

    @property
    def newest(self) -> float | None:
        return self._frames[-1].time if self._frames else None

    @property
    def oldest(self) -> float | None:
        return self._frames[0].time if self._frames else None

    def push(self, frame: InterfaceFrame) -> None:
        if self._frames:
            last = self._frames[-1]
            if not frame.time > last.time:
                raise ValueError(f"frame at t={frame.time} does not follow the newest frame t={last.time}")
            if frame.u.shape != last.u.shape:
                raise ValueError(f"frame grid {frame.u.shape} differs from the buffer's {last.u.shape}")
        self._frames.append(frame)
        del self._frames[:-self.maxlen]

    def _tol(self) -> float:
        t = self.times
        return 1e-9 * (t[-1] - t[0]) / (t.size - 1) if t.size > 1 else 1e-12 * max(1.0, abs(t[0]))

    def interpolate(self, t: float, mode: str = "linear") -> InterfaceFrame:
        """Frame at time t (eta, u, w and u_surf/w_surf if present interpolated)."""
        if mode not in TIME_MODES:
            raise ValueError(f"time interpolation {mode!r} not in {TIME_MODES}")
        if not self._frames:
            raise ValueError(f"no frames in the buffer to interpolate at t={t}")
        times, tol, t = self.times, self._tol(), float(t)
        if t > times[-1] + tol:
            raise ValueError(f"requested t={t} is past the newest frame t={times[-1]}; "
                             "interface kinematics are never extrapolated in time")
        if t < times[0] - tol:
            raise ValueError(f"requested t={t} is before the oldest frame kept t={times[0]} "
                             f"(buffer of {self.maxlen} frames)")
        t = min(max(t, times[0]), times[-1])
        n = times.size
        if n == 1:
            return replace(self._frames[0], time=t)
        i = min(int(np.searchsorted(times, t, side="right")) - 1, n - 2)
        a, b = self._frames[i], self._frames[i + 1]
        h = b.time - a.time
        s = (t - a.time) / h
        if mode == "linear" or n == 2:
            ca, cb, da, db = 1 - s, s, 0.0, 0.0
            ma = mb = None
        else:
            ca, cb = 1 - s * s * (3 - 2 * s), s * s * (3 - 2 * s)
            da, db = h * s * (1 - s) ** 2, -h * s * s * (1 - s)
            ma, mb = (self._slope_stencil(j) for j in (i, i + 1))

        def combine(name):
            fa, fb = getattr(a, name), getattr(b, name)
            if fa is None or fb is None:
                return None
            out = ca * fa + cb * fb
            for coef, stencil in ((da, ma), (db, mb)):
                if stencil is not None:
                    out = out + coef * sum(wk * getattr(self._frames[k], name) for k, wk in zip(*stencil))
            return out

        names = ("eta", "u", "w", "u_surf", "w_surf")
        vals = {k: combine(k) for k in names}
        if (vals["u_surf"] is None) != (vals["w_surf"] is None):
            vals["u_surf"] = vals["w_surf"] = None
        return replace(a, time=t, **vals)

    def _slope_stencil(self, j: int):
        n = len(self._frames)
        m = min(5, n)
        lo = min(max(j - m // 2, 0), n - m)
        idx = range(lo, lo + m)
        times = np.array([self._frames[k].time for k in idx])
        return idx, _derivative_weights(times, self._frames[j].time)


class InletKinematics:
    """What the SPH inlet calls: u, w and eta at particle positions and time t.

    Given a :class:`~coupler.sources.KinematicsSource`, a dummy ``fill`` mode
    (:data:`FILL_MODES`) and a ``time_interpolation`` mode (:data:`TIME_MODES`):
    frames are pulled from the source at its schedule t0 + n * interval, filled,
    kept in a :class:`FrameBuffer`, interpolated in time, then bilinearly in space
    (Kanehira et al., Inlet UW). Hermite interpolation fetches two frames beyond t
    (when the source has them, ``source.t_end``) so that slopes use centred stencils.

    Coordinates (SPH frame): x_sph = x_wave - x0_offset, z_sph = z_wave + depth, i.e.
    the SPH bed is z_sph = 0; ``depth`` defaults to the grid's (-z[0]). ``eta`` is
    returned as the elevation above still water. Points outside the grid follow the
    clamping rule of :func:`bilinear`.
    """

    def __init__(self, source, fill: str = "surface", time_interpolation: str = "linear",
                 x0_offset: float = 0.0, depth: float | None = None, buffer_frames: int = 64):
        if fill not in FILL_MODES:
            raise ValueError(f"dummy fill mode {fill!r} not in {FILL_MODES}")
        if time_interpolation not in TIME_MODES:
            raise ValueError(f"time interpolation {time_interpolation!r} not in {TIME_MODES}")
        self.source, self.fill, self.time_interpolation = source, fill, time_interpolation
        self.x0_offset = float(x0_offset)
        self.depth = source.grid.depth if depth is None else float(depth)
        self.buffer = FrameBuffer(buffer_frames)
        self._cache: InterfaceFrame | None = None

    def _ensure(self, t: float) -> None:
        src = self.source
        s = src.index_of(t)
        if s < -1e-9:
            raise ValueError(f"requested t={t} is before the source's first frame t0={src.t0}")
        ahead = 2 if self.time_interpolation == "hermite" else 0
        behind = 2 if self.time_interpolation == "hermite" else 0
        n_hi = math.ceil(s - 1e-9)
        n_last = math.floor(src.index_of(src.t_end) + 1e-9) if math.isfinite(src.t_end) else None
        n_hi_ahead = n_hi + ahead if n_last is None else max(min(n_hi + ahead, n_last), n_hi)
        n_lo = max(math.floor(s + 1e-9) - behind, 0)
        newest = self.buffer.newest
        if newest is not None:
            n_lo = max(n_lo, round(src.index_of(newest)) + 1)
        for n in range(n_lo, n_hi_ahead + 1):
            self.buffer.push(src.frame(src.time_of(n)).filled(self.fill))

    def first_arrival(self, threshold: float, t_max: float) -> float:
        """Scan the source's frames from the first not yet buffered and return the time of
        the last frame before the one where |eta| at some column first reaches
        ``threshold`` [m] (the source's first frame if that one already does), or inf if
        none up to ``t_max`` does. (It returned the last frame time not after ``t_max``,
        which a ``t_max`` off the frames' grid put before it: a run of 2.03 s with frames
        every 0.05 s "started" its SPH at 2.0 s, the wave nowhere near.) Scanned frames stay
        in the buffer, so a source that cannot go back (a far field stepped in process,
        frames received over MPI) is read once."""
        src = self.source
        newest = self.buffer.newest
        n = 0 if newest is None else round(src.index_of(newest)) + 1
        n_end = math.floor(src.index_of(min(float(t_max), src.t_end)) + 1e-9)
        while n <= n_end:
            f = src.frame(src.time_of(n)).filled(self.fill)
            self.buffer.push(f)
            if float(np.max(np.abs(f.eta))) >= threshold:
                return src.time_of(max(n - 1, 0))
            n += 1
        return math.inf

    def frame_at(self, t: float) -> InterfaceFrame:
        """Filled frame interpolated to time t (cached for repeated calls at one t)."""
        t = float(t)
        if self._cache is None or self._cache.time != t:
            self._ensure(t)
            self._cache = replace(self.buffer.interpolate(t, self.time_interpolation), time=t)
        return self._cache

    def velocity(self, x, z, t):
        """(u, w) [m/s] at SPH positions (x, z) (arrays, broadcast) and time t."""
        f = self.frame_at(t)
        xw = np.asarray(x, float) + self.x0_offset
        zw = np.asarray(z, float) - self.depth
        return bilinear(f.x, f.z, (f.u, f.w), xw, zw)

    def eta(self, x, t):
        """Free-surface elevation above still water [m] at SPH x (linear in x, clamped)."""
        f = self.frame_at(t)
        return linear_x(f.x, f.eta, np.asarray(x, float) + self.x0_offset)
