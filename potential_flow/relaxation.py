"""Relaxation zones for wave generation and absorption.

After each Runge-Kutta stage and after each step (as OceanWave3D, Runge_Kutta_4.f90)
the state q in (eta, phi_s) is blended with a target q_T,

    q <- Gamma(x) q + (1 - Gamma(x)) q_T,

with the smooth weight of Jacobsen, Fuhrman & Fredsoe (2012, Int. J. Numer. Meth.
Fluids 70, eq. 7) (OceanWave3D's GammaFunctions.f90 type 11 is the mirrored exponential,
``gamma_weight(kind='oceanwave3d')``; it gave larger errors here, see the tests' notes):

    Gamma(chi) = 1 - (exp(chi^3.5) - 1) / (exp(1) - 1),

chi = 0 at the inner edge of the zone (Gamma = 1: the computed solution) and chi = 1 at
the boundary (Gamma = 0: the target). Blending at every stage makes the zones stiffer the
more often they blend: per unit time the state relaxes like Gamma^(blends), so as dt
shrinks the zone acts more and more like a step at its inner edge and reflects. Measured
in a flat flume at kh = 1, 16 ppw: |R| = 0.46 / 1.11 / 2.39 % at Courant 0.5 / 0.25 / 0.125,
and on the Dingemans bar the wave reflected by the absorption zone grew from 2.4 to 10 %
of the transmitted one from 36 to 144 ppw. So the weights apply as given at a reference
step tau = T / N (``relaxation_steps_per_period`` N = 32: 16 ppw at Courant 0.5, where
OceanWave3D's own cases run) and as Gamma^(dt / tau) at a step dt, the discrete form of the
rate equation dq/dt = ln(Gamma) (q - q_T) / tau; then |R| = 0.46 / 0.52 / 0.55 %
(N = 0 keeps OceanWave3D's per-blend rule). Generation zone at x = 0: the target is the
incident wave, ramped in over ``ramp_periods`` by R(t) = (1 - cos(pi t / T_ramp)) / 2
(then 1; OceanWave3D ramps linearly); absorption zone at x = length: the target is the
wave-free mean flow of the incident wave, eta = 0 and phi_s = R(t) (p0 - C t + U X(x)), U the
target's uniform current (the return current of a zero-mass-flux wave,
``TargetWave.zero_mass_flux``), p0 the phase-mean of the target phi_s - U x and C its
Bernoulli constant. With U = 0 this is relaxation to still water. Keeping U in the
absorption zone lets the interior carry the same return current as the generated wave;
relaxing phi_s to 0 there instead would pin the interior mean current to zero and the waves
would travel in the zero-Eulerian-current frame.

The mean current inside the absorption zone (``absorption_current``):

- ``"wave"`` (default): the return current of the wave that is left. In a closed flume the
  mean flux through every section is zero, so the Eulerian mean current is
  u(x) = -M(x) / h, with the wave's mass flux M = g <eta'^2> / c (linear theory; Dean &
  Dalrymple 1991, ch. 10). That is U r(x), r = <eta'^2> / <eta_T'^2> the local wave
  variance (a one-wavelength moving average, mirrored at the end wall) over the target's,
  clipped to [0, 1]; X(x) = x_a + int_{x_a}^x r dx' from the zone's inner edge x_a.
- ``"uniform"``: X = x, the target's U right up to the end wall, where no wave is left
  to need it. That forces a current against the wall, and the zone becomes a mass source.
  On the OceanWave3D-like flume (``configs/farfield_streamfunction.toml``) it drove a steady
  through-flow of -1.1e-3 m2/s (18 % of M) across the interior. The through-flow
  Doppler-shifted the wave (delta k / k = -delta U / c_g) and made its phase lag grow by
  0.8 deg per metre (1.9 deg over 2-6 m at 20 T). With ``"wave"`` it is below 1.5e-4 m2/s.
"""
from __future__ import annotations

import math

import numpy as np

try:
    from ._relax_numba import relax_absorption, relax_generation
    _numba_blends = (relax_generation, relax_absorption)
except ImportError:   # numba missing: the NumPy path
    _numba_blends = None


def gamma_weight(chi: np.ndarray, kind: str = "jacobsen", p: float = 3.5) -> np.ndarray:
    """Weight of the computed solution; chi = 0 at the zone's inner edge, 1 at the boundary.

    ``jacobsen``: 1 - (exp(chi^p) - 1) / (e - 1) (Jacobsen et al. 2012, eq. 7);
    ``oceanwave3d``: (exp(xi^p) - 1) / (e - 1) with xi = 1 - chi the distance from the
    boundary (OceanWave3D GammaFunctions.f90, type 11), which relaxes much more strongly
    inside the zone; ``cubic``: 3 xi^2 - 2 xi^3, the clamped cubic (OceanWave3D's type 10,
    the inner blend of its stream-function example), zero slope at both ends.
    """
    chi = np.clip(np.asarray(chi, float), 0.0, 1.0)
    if kind == "cubic":
        s = 1.0 - chi
        return s * s * (3.0 - 2.0 * s)
    if kind == "oceanwave3d":
        return (np.exp((1.0 - chi) ** p) - 1.0) / (math.e - 1.0)
    return 1.0 - (np.exp(chi ** p) - 1.0) / (math.e - 1.0)


def ramp(t: float, t_ramp: float) -> float:
    if t_ramp <= 0.0 or t >= t_ramp:
        return 1.0
    if t <= 0.0:
        return 0.0
    return 0.5 * (1.0 - math.cos(math.pi * t / t_ramp))


class PermanentWaveTable:
    """Fast evaluation of a permanent-form target wave at fixed points.

    For a wave of permanent form, eta_T(x, t) = E(x - c t) and
    phi_s,T(x, t) = P(x - c t) + U x - C t with E, P L-periodic (U: uniform current,
    C: Bernoulli constant). E and P are sampled once at ``samples`` phases, turned into
    truncated Fourier series, and evaluated at the fixed points x as
    Re sum_n e_n exp(i n k x) exp(-i n k c t): a small complex mat-vec per call instead
    of a raschii series evaluation.
    """

    def __init__(self, target, x: np.ndarray, samples: int = 128, modes: int = 48):
        L = target.length
        xi = np.arange(samples) * (L / samples)
        U = float(getattr(target, "current", 0.0))
        E = np.asarray(target.eta(xi, 0.0), float)
        P = np.asarray(target.model_surface_potential(xi, 0.0), float) - U * xi
        modes = min(modes, samples // 2)
        self.n = np.arange(modes)
        scale = np.where(self.n == 0, 1.0, 2.0) / samples
        self.Ehat = np.fft.rfft(E)[:modes] * scale
        self.Phat = np.fft.rfft(P)[:modes] * scale
        self.k, self.c, self.U = target.k, target.c, U
        self.C = float(target.bernoulli_constant)
        self.x = np.asarray(x, float)
        self.basis = np.exp(1j * np.outer(self.x, self.n * self.k))
        self.omega_n = np.asarray(self.n * self.k * self.c, float)   # n k c: the compiled blend's

    def __call__(self, t: float):
        ph = np.exp(-1j * self.n * self.k * self.c * t)
        eta = (self.basis @ (self.Ehat * ph)).real
        phi = (self.basis @ (self.Phat * ph)).real + self.U * self.x - self.C * t
        return eta, phi


class RelaxationZones:
    """Generation zone [0, gen] and absorption zone [length - absorb, length]."""

    def __init__(self, x: np.ndarray, length: float, generation: float, absorption: float,
                 target=None, ramp_time: float = 0.0, absorb_phi: bool = True,
                 weight: str = "jacobsen", absorption_current: str = "wave",
                 reference_interval: float | None = None):
        """``weight``: the generation-zone weight kind of :func:`gamma_weight` (the
        absorption zone always uses Jacobsen's; OceanWave3D's steeper weight there made
        the OceanWave3D-like flume unstable). ``reference_interval`` tau: the weights
        apply as given when the model steps by tau; at a step dt each blend uses
        Gamma^(dt / tau) (:meth:`use_time_step`), the discrete form of the relaxation
        rate dq/dt = ln(Gamma) (q - q_T) / tau, so the zones absorb the same at any dt.
        None: Gamma per blend whatever dt (OceanWave3D)."""
        self.x = np.asarray(x, float)
        self.gen_mask = (self.x < generation) if generation > 0 else np.zeros(x.size, bool)
        self.abs_mask = (self.x > length - absorption) if absorption > 0 else np.zeros(x.size, bool)
        self.gamma_gen = np.ones(x.size)
        self.gamma_abs = np.ones(x.size)
        if generation > 0:
            self.gamma_gen[self.gen_mask] = gamma_weight((generation - self.x[self.gen_mask]) / generation,
                                                         weight)
        if absorption > 0:
            xa = length - absorption
            self.gamma_abs[self.abs_mask] = gamma_weight((self.x[self.abs_mask] - xa) / absorption,
                                                         "jacobsen")
        self._gamma_gen0, self._gamma_abs0 = self.gamma_gen.copy(), self.gamma_abs.copy()
        # the zones are runs of nodes at the two ends of x: blend through slices (views),
        # not boolean masks (copies), and keep each zone's weights on its own nodes
        self._gen = _as_slice(self.gen_mask)
        self._abs = _as_slice(self.abs_mask)
        self._zone_weights()
        self.reference_interval = reference_interval
        self._dt = None
        self.target = target
        self.ramp_time = ramp_time
        self._xg = self.x[self.gen_mask]
        self._table = None
        if target is not None and self.gen_mask.any():
            self._table = PermanentWaveTable(target, self._xg)
        self._xa = self.x[self.abs_mask]
        self.absorb_phi = absorb_phi
        #: ramp the target's mean current with the wave (True), or impose it from t = 0
        #: (False; the model then starts with phi_s = U x + p0, see ``initial_mean_flow``)
        self.ramp_current = True
        self._U = float(getattr(target, "current", 0.0)) if target is not None else 0.0
        self._p0 = 0.0
        self._C = 0.0
        if target is not None and self._U != 0.0:
            xl = np.arange(32) * (target.length / 32)
            self._p0 = float(np.mean(target.model_surface_potential(xl, 0.0) - self._U * xl))
            self._C = float(target.bernoulli_constant)
        if absorption_current not in ("wave", "uniform"):
            raise ValueError(f"absorption_current must be 'wave' or 'uniform', not {absorption_current!r}")
        #: a :class:`~potential_flow.long_wave.LongWaveAbsorber` (set by the model), with each
        #: zone's node distances from its edge
        self.long_wave = None
        self._lw_distance: list[np.ndarray] = []
        self._variance = None
        if absorption_current == "wave" and self._U != 0.0 and self.abs_mask.any():
            self._variance = LocalVariance(self.x, self.abs_mask, target)

    def use_time_step(self, dt: float) -> None:
        """Scale the weights to the step dt: Gamma_dt = Gamma^(dt / tau) (no-op without a
        reference interval or when dt is unchanged)."""
        if self.reference_interval is None or dt == self._dt:
            return
        a = float(dt) / self.reference_interval
        self.gamma_gen = self._gamma_gen0 ** a
        self.gamma_abs = self._gamma_abs0 ** a
        self._dt = dt
        self._zone_weights()

    def _zone_weights(self) -> None:
        self._gm = self.gamma_gen[self._gen] if self._gen is not None else None
        self._ga = self.gamma_abs[self._abs] if self._abs is not None else None

    def mean_potential(self, x, t):
        """The wave-free mean-flow potential U x + p0 - C t of the target."""
        return self._U * np.asarray(x, float) + self._p0 - self._C * t

    #: blend through the compiled kernels of ``_relax_numba`` where they apply (no long-wave
    #: absorption); False: the NumPy path below, their twin
    use_numba = True

    def apply(self, t: float, eta: np.ndarray, phi_s: np.ndarray, refresh: bool = True) -> None:
        """Blend eta and phi_s in place at time t. ``refresh``: re-estimate the absorption
        zone's return current from this eta (the model does it once per step, not per stage:
        the wave variance there changes over periods, not stages)."""
        if (self.use_numba and self.long_wave is None and _numba_blends is not None
                and eta.dtype == np.float64 and phi_s.dtype == np.float64):
            self._apply_compiled(t, eta, phi_s, refresh)
            return
        if self._gen is not None and self.target is not None:
            r = ramp(t, self.ramp_time)
            m = self._gen
            eta_T, phi_T = self._table(t)
            if self.ramp_current:
                eta_T, phi_T = r * eta_T, r * phi_T
            else:  # ramp the wave only; the mean flow U x + p0 - C t is there from t = 0
                mean = self.mean_potential(self._xg, t)
                eta_T, phi_T = r * eta_T, mean + r * (phi_T - mean)
            if self.long_wave is not None:   # the long wave leaving toward x = 0
                e_l, p_l = self.long_wave.target(0, t, self._lw_distance[0])
                eta_T, phi_T = eta_T + e_l, phi_T + p_l
            _blend(eta[m], self._gm, eta_T)
            _blend(phi_s[m], self._gm, phi_T)
        if self._abs is not None:
            m = self._abs
            ga = self._ga
            if self._variance is not None and refresh:   # the wave left, before it is damped
                self._variance.update(eta)
            e_l = p_l = 0.0
            if self.long_wave is not None:   # the long wave leaving toward the end wall
                e_l, p_l = self.long_wave.target(len(self._lw_distance) - 1, t, self._lw_distance[-1])
            _blend(eta[m], ga, e_l)
            if not self.absorb_phi:
                pass
            elif self._U != 0.0:
                r = ramp(t, self.ramp_time)
                xa = self._xa if self._variance is None else self._variance.coordinate
                phi_T = self.mean_potential(xa, t)
                if self.ramp_current:
                    phi_T = r * phi_T
                _blend(phi_s[m], ga, phi_T + p_l)
            else:
                _blend(phi_s[m], ga, p_l)

    @staticmethod
    def idle_blend_args():
        """:meth:`compiled_blend_args` for no zones (typed alike, nothing blends)."""
        e, z = np.zeros(0), np.zeros(0, np.complex128)
        return ((False, 0, e, np.zeros((0, 0), np.complex128), z, z, e, 0.0, 0.0, e, False,
                 0.0, 0.0, 0.0),
                (False, 0, e, False, False, e, False, 0.0, 0.0, 0.0))

    def generation_args(self) -> tuple:
        """(whether the generation zone blends, then ``_relax_numba.relax_generation``'s
        arguments after t and r)."""
        if self._gen is None or self.target is None:
            return self.idle_blend_args()[0]
        tab = self._table
        return (True, int(self._gen.start), self._gm, tab.basis, tab.Ehat, tab.Phat, tab.omega_n,
                float(tab.U), float(tab.C), self._xg, bool(self.ramp_current), self._U, self._p0,
                self._C)

    def absorption_args(self) -> tuple:
        """(whether the absorption zone blends, then ``_relax_numba.relax_absorption``'s
        arguments after t and r), at the return-current coordinate of the last refresh."""
        if self._abs is None:
            return self.idle_blend_args()[1]
        xa = self._xa if self._variance is None else self._variance.coordinate
        return (True, int(self._abs.start), self._ga, bool(self.absorb_phi), self._U != 0.0,
                np.ascontiguousarray(xa, float), bool(self.ramp_current), self._U, self._p0,
                self._C)

    def compiled_blend_args(self):
        """The zones' blends as ``_step_numba.rk4_fd_step`` takes them: (generation_args,
        absorption_args), or None where :meth:`apply` would not take the compiled path. The
        stages do not refresh the absorption zone's return-current coordinate."""
        if not (self.use_numba and self.long_wave is None and _numba_blends is not None):
            return None
        return self.generation_args(), self.absorption_args()

    def _apply_compiled(self, t, eta, phi_s, refresh):
        """:meth:`apply` without long-wave absorption, one compiled call per zone."""
        relax_generation, relax_absorption = _numba_blends
        r = ramp(t, self.ramp_time)
        gen = self.generation_args()
        if gen[0]:
            relax_generation(eta, phi_s, float(t), r, *gen[1:])
        if self._abs is not None:
            if self._variance is not None and refresh:   # the wave left, before it is damped
                self._variance.update(eta)
            relax_absorption(eta, phi_s, float(t), r, *self.absorption_args()[1:])


def _as_slice(mask: np.ndarray) -> slice | None:
    """The nodes of a zone as a slice (None for an empty zone); a zone is one run of nodes."""
    idx = np.flatnonzero(mask)
    if idx.size == 0:
        return None
    if idx[-1] - idx[0] + 1 != idx.size:
        raise ValueError("a relaxation zone must be one run of consecutive nodes")
    return slice(int(idx[0]), int(idx[-1]) + 1)


def _blend(q: np.ndarray, gamma: np.ndarray, target) -> None:
    """q <- gamma q + (1 - gamma) q_T in place (q a view into the state), written as
    q_T + gamma (q - q_T)."""
    q -= target
    q *= gamma
    q += target


class LocalVariance:
    """The return-current coordinate X(x) of an absorption zone (module docstring).

    ``update(eta)`` estimates the local wave variance over the zone by a one-wavelength
    trapezoidal moving average of eta and eta^2 (a box of one wavelength removes every
    harmonic of the wave), mirrored at the end wall, and sets
    ``coordinate`` = x_a + int_{x_a}^x r dx' on the zone's nodes, r = var / var_target.
    """

    def __init__(self, x: np.ndarray, mask: np.ndarray, target):
        self.x = np.asarray(x, float)
        self.idx = np.flatnonzero(mask)
        if self.idx[-1] != self.x.size - 1:
            raise ValueError("the absorption zone must end at the last node")
        self.dx = float(self.x[1] - self.x[0])
        self.half = max(1, int(round(target.length / self.dx)) // 2)
        n = 2 * self.half
        w = np.ones(n + 1)
        w[0] = w[-1] = 0.5
        self.w = w / n
        self.first = max(0, int(self.idx[0]) - self.half)
        xs = np.arange(64) * (target.length / 64)
        self.var_target = float(np.var(target.eta(xs, 0.0)))
        self.coordinate = self.x[self.idx].copy()

    def ratio(self, eta: np.ndarray) -> np.ndarray:
        """r = local variance / target variance on the zone's nodes, clipped to [0, 1]."""
        h = self.half
        seg = np.asarray(eta, float)[self.first:]
        ext = np.concatenate([seg, seg[-2:-h - 2:-1]])        # mirror at the end wall
        lead = int(self.idx[0]) - self.first                    # nodes before the zone
        if lead < h:                                            # a zone that starts near x = 0
            ext = np.concatenate([np.full(h - lead, seg[0]), ext])
        mean = np.convolve(ext, self.w, mode="valid")
        mean2 = np.convolve(ext * ext, self.w, mode="valid")
        var = (mean2 - mean * mean)[: self.idx.size]
        return np.clip(var / self.var_target, 0.0, 1.0)

    def update(self, eta: np.ndarray) -> None:
        x = self.x[self.idx]
        f = np.concatenate([[1.0], self.ratio(eta)])
        xx = np.concatenate([[x[0] - self.dx], x])
        # the trapezoidal rule's running sum (scipy's cumulative_trapezoid, without its
        # per-call overhead: this runs once per time step)
        self.coordinate = xx[0] + np.cumsum(0.5 * (f[1:] + f[:-1]) * np.diff(xx))
