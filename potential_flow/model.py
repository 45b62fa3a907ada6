"""The far-field model: fully nonlinear potential flow on a sigma grid, RK4 in time.

State: eta(x, t) and phi_s(x, t); each Runge-Kutta stage solves the sigma-transformed
Laplace problem (``laplace``) for w~ and evaluates the Zakharov conditions
(``free_surface``). The relaxation zones (``relaxation``) are applied to every
intermediate RK stage state and to the new state, as OceanWave3D does
(Runge_Kutta_4.f90). After each step: optional Savitzky-Golay smoothing and the
breaking check (``filters``), finiteness checks (``errors``).

Frames: with ``boundary = 'periodic'`` the target is raschii's wave as it is (zero
Eulerian mean current); with relaxation zones or walls the target is its zero-mass-flux
version (``TargetWave.zero_mass_flux``), which is what a closed flume carries. This is the scheme of OceanWave3D (Engsig-Karup, Bingham & Lindberg 2009,
J. Comput. Phys. 228, 2100-2118) in 2D.
"""
from __future__ import annotations


import numpy as np

from .errors import InstabilityError, check_finite
from .filters import handle_breaking, lagrangian_vertical_acceleration, breaking_nodes, smooth
from .free_surface import surface_velocity, zakharov_rhs
from .grid import SigmaGrid
from .kinematics import interpolate, node_velocities
from .laplace import LaplaceSolver
from .long_wave import LongWaveAbsorber, edge_flux, travel_memory, zone_edges
from .relaxation import RelaxationZones, ramp
from .stencils import lagrange_weights
from .timestepping import RK4, rk_step
from .waves import TargetWave, linear_phase_speed, scene_wave  # noqa: F401 (re-export)

try:
    from ._step_numba import rk4_fd_step as _rk4_fd_step
except ImportError:   # numba missing: the stage-by-stage path
    _rk4_fd_step = None


class _StencilDerivative:
    """x-derivative of the scheme's order: a compiled stencil loop for 1D fields (the
    surface quantities, several per RK stage), the sparse matrix otherwise."""

    def __init__(self, grid, order, deriv, matrix, use_numba=True):
        self.matrix = matrix
        self._kernel = None
        if use_numba:
            try:
                from ._gmres_numba import stencil_apply
            except ImportError:
                stencil_apply = None
            if stencil_apply is not None:
                idx, w = grid.x_stencil_weights(order, deriv)
                self._idx = np.ascontiguousarray(idx, np.int64)
                self._w = np.ascontiguousarray(w[deriv])
                self._kernel = stencil_apply

    def __call__(self, f):
        f = np.asarray(f)
        if self._kernel is not None and f.ndim == 1 and f.dtype == np.float64:
            return self._kernel(self._idx, self._w, np.ascontiguousarray(f), np.empty(f.size))
        return self.matrix @ f


class PotentialFlowModel:
    """2D (x-z) fully nonlinear potential-flow wave model.

    Build it from a scene with :meth:`from_scene`, or directly from a grid and a target.
    """

    def __init__(self, grid: SigmaGrid, target: TargetWave, *, order: int = 6,
                 boundary: str = "periodic", x_derivatives: str = "fd", solver: str = "gmres",
                 rtol: float = 1e-8, atol: float = 1e-6, dt: float | None = None,
                 courant: float = 0.5, generation: float = 0.0, absorption: float = 0.0,
                 ramp_periods: float = 2.0, initial: str = "rest", g: float | None = None,
                 smoothing_window: int = 0, smoothing_order: int = 4, smoothing_every: int = 10,
                 breaking_filter: bool = False, breaking_acceleration: float = 0.5,
                 order_sigma: int | None = None, use_numba: bool = True,
                 return_current: str = "ramped", spectral_filter: float = 0.0,
                 generation_weight: str = "jacobsen", absorption_current: str = "wave",
                 long_wave_absorption: bool = False,
                 relaxation_steps_per_period: float = 32.0):
        self.grid = grid
        self.target = target
        self.g = float(g if g is not None else target.g)
        self.order = order
        self.boundary = boundary
        self.x_derivatives = x_derivatives
        self.x = grid.x
        self.h = grid.h
        self.dx = grid.dx
        periodic = grid.periodic
        if (boundary == "periodic") != periodic:
            raise ValueError("boundary 'periodic' needs a periodic grid and vice versa")
        self.solver = LaplaceSolver(grid, order, order_sigma, solver=solver, rtol=rtol, atol=atol,
                                    walls=not periodic, x_derivatives=x_derivatives,
                                    use_numba=use_numba)
        self._filter = None
        if spectral_filter and x_derivatives != "spectral":
            raise ValueError("spectral_filter needs x_derivatives = 'spectral'")
        if x_derivatives == "spectral":
            sp_ = self.solver.spectral
            if spectral_filter:
                self._filter = sp_.filter_factors(spectral_filter)
            self._dx = lambda f: sp_.diff(f, 1)
            self._dxx = lambda f: sp_.diff(f, 2)
        else:
            Dx = grid.x_derivative_matrix(order, 1)
            Dxx = grid.x_derivative_matrix(order, 2)
            self._dx = _StencilDerivative(grid, order, 1, Dx, use_numba)
            self._dxx = _StencilDerivative(grid, order, 2, Dxx, use_numba)
        #: the x-stencils of a stage compiled whole (``LaplaceSolver.solve_fd_stage``), or
        #: None: the stage's steps one call each
        self._compiled_stage = None
        if (x_derivatives != "spectral" and self.solver.compiled_stage
                and self._dx._kernel is not None and self._dxx._kernel is not None):
            self._compiled_stage = ((self._dx._idx, self._dx._w), (self._dxx._idx, self._dxx._w))
        c_lin = linear_phase_speed(self.g, target.k, target.depth)
        self.c_linear = c_lin
        self.dt = float(dt) if dt is not None else courant * self.dx / c_lin
        self.time = 0.0
        self.iteration = 0
        if initial == "wave":
            self.eta = np.asarray(target.eta(self.x, 0.0), float).copy()
            self.phi_s = np.asarray(target.model_surface_potential(self.x, 0.0), float).copy()
        else:
            self.eta = np.zeros(grid.nx)
            self.phi_s = np.zeros(grid.nx)
        self.zones = None
        if boundary == "relaxation" and (generation > 0 or absorption > 0):
            self.zones = RelaxationZones(self.x, grid.length, generation, absorption, target,
                                         ramp_periods * target.period, weight=generation_weight,
                                         absorption_current=absorption_current,
                                         reference_interval=(target.period / relaxation_steps_per_period
                                                             if relaxation_steps_per_period > 0 else None))
            if return_current == "imposed":
                self.zones.ramp_current = False
                if initial == "rest":   # at rest relative to the return current
                    self.phi_s = self.zones.mean_potential(self.x, 0.0)
        self.long_wave = None
        if long_wave_absorption and self.zones is not None:
            edges = zone_edges(self.zones.gen_mask, self.zones.abs_mask)
            idx = [i for i, _ in edges]
            self.long_wave = LongWaveAbsorber(edges, grid.h[idx], self.g, target.period,
                                              travel_memory(max(generation, absorption), float(grid.h.min()),
                                                            self.g))
            masks = [m for m in (self.zones.gen_mask, self.zones.abs_mask) if m.any()]   # the order of edges
            self.zones.long_wave = self.long_wave
            self.zones._lw_distance = [np.abs(self.x[m] - self.x[i]) for i, m in zip(idx, masks)]
            self._lw_dx_rows = self._dx.matrix.tocsr()[idx].toarray()
        self.relax_stages = True   # relax every RK stage as OceanWave3D does
        self.smoothing = (smoothing_window, smoothing_order, smoothing_every)
        self.breaking_filter = breaking_filter
        self.breaking_acceleration = breaking_acceleration
        self.breaking_events = 0
        self._phi_cache = None         # (iteration, eta, phi_s, phi): phi at that state
        # the next step's first stage, solved ahead for an output at the current state
        # (:meth:`_solve_first_stage`), with what it was solved from
        self._first_stage = None
        self._reused = None             # that stage while a step reuses it
        self._stage0 = None
        # (time, W, U W_x, eta, phi_s) at the start of the last step, for the breaking check
        # one step later; None where the state since then was not the step's own
        self._surface_prev = None
        self.surface_acceleration = None   # DW/Dt at the surface nodes over the last checked step
        self.wall_time_solve = 0.0
        self._stage = None      # RK stage being evaluated (None outside time_step)
        self._gcur = []         # this step's stage solutions (flat)
        self._ginc = []         # and their increments d_{n,s}
        self._ghist = []        # the last steps' increments
        self._glast = None      # the last stage solution of the previous step
        self._ghist_dt = None

    # ------------------------------------------------------------------ building
    @classmethod
    def from_scene(cls, scene) -> "PotentialFlowModel":
        """Model from a validated :class:`coupler.scene.Scene` ([wave], [farfield],
        optional [bathymetry]); the domain comes from ``scene.farfield_layout()``."""
        ff, w = scene.farfield, scene.wave
        lay = scene.farfield_layout()
        periodic = ff.boundary == "periodic"
        # a closed flume carries no net mass flux; a period is the wavemaker's, kept
        target = scene_wave(w, not periodic)
        length = lay["length"]
        if periodic and ff.length is None:
            length = target.length  # exactly one (nonlinear) wavelength
        bathy = None
        if scene.bathymetry is not None:
            bathy = (scene.bathymetry.x, scene.bathymetry.h)
        dx_target = target.length / ff.points_per_wavelength
        grid = SigmaGrid.build(length, dx_target, ff.nz, ff.clustering, periodic=periodic,
                               depth=w.depth, bathymetry=bathy, order=ff.order)
        return cls(grid, target, order=ff.order, boundary=ff.boundary,
                   x_derivatives=ff.x_derivatives, solver=ff.solver, rtol=ff.rtol, atol=ff.atol,
                   dt=ff.dt, courant=ff.courant, generation=lay["generation"],
                   absorption=lay["absorption"], ramp_periods=ff.ramp_periods,
                   initial=ff.initial, g=w.gravity, smoothing_window=ff.smoothing_window,
                   smoothing_order=ff.smoothing_order, smoothing_every=ff.smoothing_every,
                   breaking_filter=ff.breaking_filter,
                   breaking_acceleration=ff.breaking_acceleration,
                   return_current=ff.return_current, spectral_filter=ff.spectral_filter,
                   generation_weight=ff.generation_weight,
                   absorption_current=ff.absorption_current,
                   relaxation_steps_per_period=ff.relaxation_steps_per_period,
                   long_wave_absorption=ff.long_wave_absorption)

    # ------------------------------------------------------------------ dynamics
    def _solve(self, eta, phi_s, t, x0=None):
        eta_x = self._dx(eta)
        self.solver.set_surface(eta, eta_x, self._dxx(eta))
        phi = self.solver.solve(phi_s, t, x0=x0)
        return phi, eta_x

    # Initial guesses of the RK stages (stage-level extrapolation). The solutions of the
    # stages of step n, phi_{n,1..4}, are each close to the previous solution; the
    # increments d_{n,s} = phi_{n,s} - phi_{n,s-1} (phi_{n,0} = phi_{n-1,4}) vary smoothly
    # with n, so stage s starts from phi_{n,s-1} plus d_{n,s} extrapolated over the last
    # GUESS_ORDER steps. On the OceanWave3D-like flume this gives an initial error ~3x
    # smaller than a time extrapolation through the stage solutions and saves ~1.5 GMRES
    # iterations per solve.
    GUESS_ORDER = 2
    _EXTRAP = {1: (1.0,), 2: (2.0, -1.0), 3: (3.0, -3.0, 1.0), 4: (4.0, -6.0, 4.0, -1.0)}

    def _stage_guess(self, s):
        hist = self._ghist
        last = self._gcur[-1] if self._gcur else (self._glast if hist else None)
        if last is None:
            return None
        pts = [h[s] for h in hist[-self.GUESS_ORDER:]][::-1]
        if not pts:
            return last.copy()
        c = self._EXTRAP[len(pts)]
        out = last + c[0] * pts[0]
        for ci, p in zip(c[1:], pts[1:]):
            out += ci * p
        return out

    def _rhs(self, t, y):
        eta, phi_s = y
        s = self._stage
        x0 = self._stage_guess(s) if s is not None else None
        fast = self._fd_stage
        pre = self._reused if s == 0 else None
        if pre is not None:    # solved ahead for an output at this state (_solve_first_stage)
            phi, eta_x, phis_x, w, eta_t, phis_t = pre[:6]
            phi = phi.reshape(self.grid.shape)
            rhs = (eta_t, phis_t)
        elif fast is not None:   # the steps below in one compiled call (sums may round apart)
            phi, eta_x, phis_x, w, rhs = self.solver.solve_fd_stage(eta, phi_s, t, x0, self.g, *fast)
        else:
            phi, eta_x = self._solve(eta, phi_s, t, x0)
        if s is not None:
            flat = phi.ravel().copy()
            prev = self._gcur[-1] if self._gcur else self._glast
            self._gcur.append(flat)
            self._ginc.append(None if prev is None else flat - prev)
            self._stage = s + 1
        if fast is None:
            w = self.solver.surface_w(phi)
            check_finite("w (Laplace solution)", w, self.x, t)
            phis_x = self._dx(phi_s)
            rhs = zakharov_rhs(eta_x, phis_x, eta, w, self.g)
        if self._stage0 is None:
            self._stage0 = (phi, eta_x, phis_x, w)
        return rhs

    @property
    def _fd_stage(self):
        """The x-stencils of the compiled stage while the solver takes it, else None."""
        return self._compiled_stage if self.solver.compiled_stage else None

    def _solver_key(self):
        sv = self.solver
        return (sv.solver, sv.rtol, sv.atol, sv.restart, sv.maxiter, self.g)

    def _solve_first_stage(self):
        """phi at the current state, solved as the next step's first stage will solve it (its
        initial guess, the compiled stage), and kept with that stage's right-hand side, so
        that the step reuses it instead of solving the same problem again. An output between
        steps (diagnostics, kinematics, the coupler's frames) then costs no extra Laplace
        solve, and a run's trajectory and iteration counts do not depend on its outputs."""
        sv = self.solver
        if self._first_stage is not None:   # superseded (the state changed since): undo its history
            sv._history = [tuple(h) for h in self._first_stage[0][7]]
        x0 = self._stage_guess(0)
        # new tuples, not the solver's own: a checkpoint writes an object it meets twice only once
        history = [(t, p) for t, p in sv._history]
        phi, eta_x, phis_x, w, (eta_t, phis_t) = sv.solve_fd_stage(
            self.eta, self.phi_s, self.time, x0, self.g, *self._compiled_stage)
        self._first_stage = ((self.iteration, self.time, self._ghist_dt, bool(self._ghist),
                              self._solver_key(), self.eta.copy(), self.phi_s.copy(), history),
                             (phi.ravel(), eta_x, phis_x, w, eta_t, phis_t, sv.iterations, sv.residual))
        return phi

    def _take_first_stage(self, t0, dt):
        """The first stage solved ahead (:meth:`_solve_first_stage`) if it is the one this
        step would solve: the same state (by value), time, solver settings and initial
        guess (the stage guesses' history is kept when dt is unchanged, or was empty), and
        the compiled stage still in use; else None. Taken once."""
        got, self._first_stage = self._first_stage, None
        if got is None:
            return None
        (it, t, gdt, had_hist, key, eta, phi_s, history), stage = got
        if (self._fd_stage is None or it != self.iteration
                or t != t0 or (had_hist and gdt != dt) or tuple(key) != self._solver_key()
                or not np.array_equal(eta, self.eta) or not np.array_equal(phi_s, self.phi_s)):
            # not reused: the solver's guess history as if the solve ahead had not been
            # made (a first stage without stage guesses starts from that history)
            self.solver._history = [tuple(h) for h in history]
            return None
        return stage

    #: take a step in one compiled call (``_step_numba.rk4_fd_step``) where every stage has
    #: a compiled form; False: stage by stage (``rk_step`` over :meth:`_rhs`), its twin
    use_compiled_step = True

    def _compiled_step_args(self):
        """(relax, generation, absorption, fd_stage arguments) for ``rk4_fd_step``, or
        None where a step needs the stage-by-stage path (spectral x-derivatives, the
        NumPy or direct solver, long-wave absorption, numba missing)."""
        if not (self.use_compiled_step and _rk4_fd_step is not None and self._fd_stage is not None
                and self.eta.dtype == np.float64 and self.phi_s.dtype == np.float64):
            return None
        relax = self.zones is not None and self.relax_stages
        blends = self.zones.compiled_blend_args() if relax else None
        if relax and blends is None:
            return None
        if blends is None:
            blends = RelaxationZones.idle_blend_args()
        return (relax, *blends, self.solver.fd_stage_args(self.g, *self._compiled_stage))

    def _compiled_rk4(self, t0, dt, args):
        """The RK4 step of :meth:`time_step` in one compiled call: the same stages, stage
        guesses, blends and solver bookkeeping as ``rk_step`` over :meth:`_rhs`."""
        relax, gen, absn, stage_args = args
        sv = self.solver
        nx, nz = self.grid.shape
        n = nx * nz
        pre = self._reused
        if pre is None:
            x0 = self._stage_guess(0)
            if x0 is None:
                x0 = sv._guess(t0, n)
            first = (False, np.zeros(n), np.zeros(nx), np.zeros(nx), np.zeros(nx), np.zeros(nx),
                     np.zeros(nx), 0, 0.0)
        else:
            x0 = pre[0]
            first = (True, *pre[:6], int(pre[6]), float(pre[7]))
        recent = self._ghist[-self.GUESS_ORDER:][::-1]
        if recent:
            hist = np.array(recent, float)
            coeff = np.array(self._EXTRAP[len(recent)], float)
        else:
            hist, coeff = np.zeros((0, 4, n)), np.zeros(0)
        ts = [t0 + c * dt for c in RK4.c]
        ramps = np.array([ramp(t, self.zones.ramp_time) if relax else 1.0 for t in ts])
        glast = self._glast if self._glast is not None else np.zeros(0)
        (eta, phi_s, phis, incs, its, res, eta_x0, phis_x0, w0, eta_last, bad_stage,
         bad_node) = _rk4_fd_step(np.require(self.eta, float, "CW"),
                                  np.require(self.phi_s, float, "CW"), float(t0), float(dt),
                                  ramps, np.ascontiguousarray(x0, float).ravel(),
                                  np.ascontiguousarray(glast, float), hist, coeff, relax, gen,
                                  absn, stage_args, first)
        done = 4 if bad_stage < 0 else bad_stage + 1
        for s in range(0 if pre is None else 1, done):   # a reused first stage is recorded
            sv.record_stage(ts[s], eta_last, phis[s], its[s], res[s])
        if bad_stage >= 0:
            raise InstabilityError("non-finite w (Laplace solution)", time=ts[bad_stage],
                                   x=float(self.x[bad_node]))
        self._gcur = list(phis)
        self._ginc = [incs[0] if self._glast is not None else None, *incs[1:]]
        self._stage0 = (phis[0].reshape(nx, nz), eta_x0, phis_x0, w0)
        return eta, phi_s

    def time_step(self, dt: float | None = None) -> None:
        """Advance one classical RK4 step of ``dt`` (default ``self.dt``).

        Raises :class:`InstabilityError` on non-finite values or detected breaking."""
        dt = self.dt if dt is None else float(dt)
        t0 = self.time
        self._stage0 = None
        hook = None
        self._reused = self._take_first_stage(t0, dt)
        if self._ghist_dt != dt:   # the extrapolation assumes equal steps
            self._ghist, self._ghist_dt, self._glast = [], dt, None
        self._stage, self._gcur, self._ginc = 0, [], []
        if self.zones is not None:
            self.zones.use_time_step(dt)
            if self.relax_stages:
                hook = lambda ts, ys: self.zones.apply(ts, ys[0], ys[1], refresh=False)  # noqa: E731
        fast = self._compiled_step_args()
        try:
            if fast is not None:
                eta, phi_s = self._compiled_rk4(t0, dt, fast)
            else:
                eta, phi_s = rk_step(self._rhs, t0, (self.eta, self.phi_s), dt, RK4, stage_hook=hook)
        finally:
            self._stage, self._reused = None, None
        if len(self._gcur) == 4:
            if all(d is not None for d in self._ginc):
                self._ghist = self._ghist[-3:] + [self._ginc]
            self._glast = self._gcur[-1]
        self._gcur, self._ginc = [], []
        phi0, eta_x0, phis_x0, w0 = self._stage0
        self._phi_cache = (self.iteration, self.eta.copy(), self.phi_s.copy(), phi0)
        if self.long_wave is not None:   # eta and Q at the zones' edges at t0 (the stage-0 solution)
            idx = self.long_wave.index
            q = edge_flux(self.grid, phi0, self.eta, eta_x0, self.solver.h_x, self._lw_dx_rows, self.solver.Dz, idx)
            self.long_wave.record(t0, self.eta[idx], q)
        # breaking check over the previous step, from its start and this step's start (the
        # state at t0): both ends of a step the RK4 update made, second order in dt
        U, W = surface_velocity(eta_x0, phis_x0, w0)
        now = (t0, W, U * self._dx(W), self.eta, self.phi_s)
        prev, self._surface_prev = self._surface_prev, now
        # by value, so that a restart from a checkpoint (which stores copies) checks as the run would
        if (prev is not None and t0 > prev[0] and np.array_equal(prev[3], self.eta)
                and np.array_equal(prev[4], self.phi_s)):
            acc = lagrangian_vertical_acceleration(W, prev[1], now[2], prev[2], t0 - prev[0])
            self.surface_acceleration = acc
            idx = breaking_nodes(acc, self.g, self.breaking_acceleration)
            if self.zones is not None and len(idx):  # relaxed nodes are not free
                free = ~(self.zones.gen_mask | self.zones.abs_mask)
                idx = idx[free[idx]]
            if len(idx):
                win, ordr, _ = self.smoothing
                self.breaking_events += 1
                if handle_breaking(idx, self.x, 0.5 * (t0 + prev[0]), eta, phi_s, self.breaking_filter,
                                   win, ordr, self.grid.periodic):
                    now = None   # the next start is the filter's, not the step's
        t1 = t0 + dt
        if self.zones is not None:
            self.zones.apply(t1, eta, phi_s)
        win, ordr, every = self.smoothing
        if win and (self.iteration + 1) % every == 0:
            eta = smooth(eta, win, ordr, self.grid.periodic)
            phi_s = smooth(phi_s, win, ordr, self.grid.periodic)
            now = None
        if self._filter is not None:   # against the aliasing instability of the top modes
            sp_ = self.solver.spectral
            eta = sp_.apply_filter(eta, self._filter)
            phi_s = sp_.apply_filter(phi_s, self._filter)
        check_finite("eta", eta, self.x, t1)
        check_finite("phi_s", phi_s, self.x, t1)
        if np.any(eta + self.h <= 0.0):
            i = int(np.argmin(eta + self.h))
            raise InstabilityError("the surface reached the bed", time=t1, x=float(self.x[i]))
        self.eta, self.phi_s = eta, phi_s
        # the next step's check pairs its start with this one only if the state it starts
        # from is this step's result (not smoothed, not set from outside: compared by value)
        self._surface_prev = None if now is None else now[:3] + (eta, phi_s)
        self.time = t1
        self.iteration += 1

    def run(self, duration: float, callback=None) -> None:
        """Step with ``self.dt`` until ``time >= duration`` (callback(model) after each)."""
        n = int(round((duration - self.time) / self.dt))
        for _ in range(n):
            self.time_step()
            if callback is not None:
                callback(self)

    # ------------------------------------------------------------------ output
    def _current_phi(self):
        c = self._phi_cache   # by value: a state changed since (from outside, a repair) is solved again
        if (c is not None and len(c) == 4 and c[0] == self.iteration and np.array_equal(c[1], self.eta)
                and np.array_equal(c[2], self.phi_s)):
            return c[3]
        if self._fd_stage is not None:
            phi = self._solve_first_stage().reshape(self.grid.shape)
            self._phi_cache = (self.iteration, self.eta.copy(), self.phi_s.copy(), phi)
            return phi
        history = list(self.solver._history)   # an output leaves the guesses as they were
        phi, _ = self._solve(self.eta, self.phi_s, self.time)
        self.solver._history = history
        self._phi_cache = (self.iteration, self.eta.copy(), self.phi_s.copy(), phi)
        return phi

    def eta_at(self, x) -> np.ndarray:
        """eta at positions x by Lagrange interpolation of the scheme's order (order + 1 nodes)."""
        x = np.asarray(x, float)
        idx, w = lagrange_weights(self.x, x.ravel(), self.order + 1, self.grid.periodic,
                                  self.grid.length)
        return (w * self.eta[idx]).sum(axis=1).reshape(x.shape)

    def velocity_at(self, x, z):
        """(u, w) at points (x, z above still water); above eta: the surface value."""
        x = np.asarray(x, float)
        z = np.broadcast_to(np.asarray(z, float), x.shape)
        phi = self._current_phi()
        eta_x = self._dx(self.eta)
        u, w = node_velocities(self.grid, phi, self.eta, eta_x, self.solver.h_x, self._dx,
                               self.solver.Dz)
        uq, wq = interpolate(self.grid, (u, w), self.eta, x, z, self.order + 1)
        return uq.reshape(x.shape), wq.reshape(x.shape)

    def _integral(self, f):
        if self.grid.periodic:
            return float(np.sum(f) * self.dx)
        return float(np.trapezoid(f, self.x))

    def diagnostics(self) -> dict:
        """volume = int eta dx; energy = potential (g/2 int eta^2) + kinetic
        (1/2 int phi_s eta_t dx, Zakharov's Hamiltonian); last GMRES iterations and
        residual; dt."""
        phi = self._current_phi()
        eta_x = self._dx(self.eta)
        w = self.solver.surface_w(phi)
        eta_t, _ = zakharov_rhs(eta_x, self._dx(self.phi_s), self.eta, w, self.g)
        ep = 0.5 * self.g * self._integral(self.eta ** 2)
        ek = 0.5 * self._integral(self.phi_s * eta_t)
        return dict(time=self.time, iteration=self.iteration, volume=self._integral(self.eta),
                    energy=ep + ek, potential_energy=ep, kinetic_energy=ek,
                    iterations=self.solver.iterations, residual=self.solver.residual,
                    mean_iterations=self.solver.total_iterations / max(self.solver.solves, 1),
                    dt=self.dt, breaking_events=self.breaking_events)
