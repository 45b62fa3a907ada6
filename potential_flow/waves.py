"""Target waves from ``raschii``: Airy, Stokes (2nd and 5th order), Fenton stream function.

Frame: x along the wave direction, z **upward from the still-water level** (z = 0 at
rest, bed at z = -depth); raschii itself measures z from the bed, the conversion is
done here once. All quantities SI.

Breaking limit: the smallest of the three criteria raschii checks
(``raschii.check_breaking_criteria``): H < 0.14 L (Miche, deep water),
H < 0.78 h (solitary limit), H < 0.142 tanh(kh) L (Miche's combined criterion).
These are engineering rules; the highest *steady* wave (:func:`limiting_height`,
Williams 1981 as fitted by Fenton 1990) lies below Miche's rule at intermediate depth
(7.2 % below it at kh = 1), and no theory has a wave above it.

Validity: Stokes expansions need a small Ursell number Ur = H L^2 / h^3; we refuse
Stokes theories for Ur > 26 (Hedges 1995; Le Mehaute 1976 puts the Stokes/cnoidal
border near there) and point the user to the stream-function (``fenton``) theory,
which is valid at any depth below breaking.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from functools import cached_property, lru_cache

import numpy as np

THEORIES = ("airy", "stokes2", "stokes5", "fenton")
URSELL_STOKES_MAX = 26.0
#: Stokes-2 waves whose profile differs from the 5th-order one by more than this share of H
#: are refused (outside the theory's validity), and by more than the advice share advised
STOKES2_TRUNCATION_MAX = 0.10
STOKES2_TRUNCATION_ADVICE = 0.03
G_DEFAULT = 9.81


def breaking_height(depth: float, length: float) -> float:
    """Largest wave height allowed by the three breaking criteria of raschii [m]."""
    return min(0.14 * length, 0.78 * depth,
               0.142 * math.tanh(2 * math.pi * depth / length) * length)


def limiting_height(depth: float, length: float) -> float:
    """Height of the highest steady (limiting, 120-degree-crest) wave of length L on
    depth h [m]: Fenton's (1990, "Nonlinear wave theories", The Sea 9A) rational
    fit to Williams' (1981) computed limiting waves,

        H_max / h = (0.141063 r + 0.0095721 r^2 + 0.0077829 r^3)
                    / (1 + 0.0788340 r + 0.0317567 r^2 + 0.0093407 r^3),   r = L / h,

    which tends to 0.1412 L in deep water (Michell 1893) and to 0.833 h for long waves
    (the highest solitary wave). A stream-function solution exists only below it; this is
    the "breaking limit" against which steady-wave tests quote their steepness (Fenton's
    own Fourier program reports H as a percentage of it).
    """
    r = length / depth
    if r <= 1.0:
        num = 0.141063 * r + 0.0095721 * r ** 2 + 0.0077829 * r ** 3
        den = 1.0 + 0.0788340 * r + 0.0317567 * r ** 2 + 0.0093407 * r ** 3
    else:                      # the same ratio divided through by r^3: no overflow for long waves
        q = 1.0 / r
        num = 0.141063 * q * q + 0.0095721 * q + 0.0077829
        den = q ** 3 + 0.0788340 * q * q + 0.0317567 * q + 0.0093407
    return depth * num / den


def linear_phase_speed(g: float, k: float, h: float) -> float:
    """c = sqrt(g tanh(kh) / k) (Airy)."""
    return math.sqrt(g * math.tanh(k * h) / k)


def linear_group_velocity(c: float, kh: float) -> float:
    """c_g = c (1 + 2kh / sinh 2kh) / 2 (Airy); c / 2 in deep water (kh >= 350, where sinh
    overflows)."""
    return 0.5 * c * (1.0 + (2.0 * kh / math.sinh(2.0 * kh) if kh < 350 else 0.0))


def airy_wavelength(depth: float, period: float, g: float = G_DEFAULT) -> float:
    """Linear dispersion omega^2 = g k tanh(k h) solved for L by Newton iteration."""
    omega = 2 * math.pi / period
    k = omega ** 2 / g  # deep-water guess
    k = max(k, omega / math.sqrt(g * depth))
    for _ in range(100):
        f = g * k * math.tanh(k * depth) - omega ** 2
        th = math.tanh(k * depth)   # sech^2 = 1 - tanh^2: no cosh overflow in deep water
        df = g * th + g * k * depth * (1.0 - th * th)
        dk = f / df
        k -= dk
        if abs(dk) < 1e-15 * k:
            break
    return 2 * math.pi / k


def _time_groups(t: np.ndarray):
    """(time, flat index array) for each distinct time in t (raschii evaluates all
    points at every time it is given, so points are grouped by time)."""
    tf = np.asarray(t, float).ravel()
    if tf.size == 0:
        return []
    if np.all(tf == tf[0]):
        return [(float(tf[0]), slice(None))]
    vals, inv = np.unique(tf, return_inverse=True)
    return [(float(v), np.nonzero(inv == i)[0]) for i, v in enumerate(vals)]


@dataclass(frozen=True)
class TargetWave:
    """A periodic wave of permanent form, evaluated in the SWL frame."""

    theory: str
    height: float
    depth: float
    period: float
    length: float
    g: float = G_DEFAULT
    _model: object = field(default=None, repr=False, compare=False)
    #: uniform current U added to raschii's solution (which has zero Eulerian mean
    #: current): u -> u + U, phi -> phi + U x, x -> x - U t. See :meth:`zero_mass_flux`.
    current: float = 0.0
    #: Fourier terms of a Fenton wave (None for the other theories)
    order: int | None = None

    @property
    def amplitude(self) -> float:
        return 0.5 * self.height

    @property
    def k(self) -> float:
        return 2 * math.pi / self.length

    @property
    def omega(self) -> float:
        return 2 * math.pi / self.period

    @property
    def c(self) -> float:
        return self.length / self.period

    def eta(self, x, t) -> np.ndarray:
        """Free-surface elevation above still water [m] at positions x, times t (broadcast)."""
        x, t = np.broadcast_arrays(np.asarray(x, float), np.asarray(t, float))
        xs = x - self.current * t
        out = np.empty(x.size)
        for tv, sel in _time_groups(t):
            out[sel] = np.asarray(self._model.surface_elevation(xs.ravel()[sel], t=tv,
                                                                include_depth=False), float).ravel()
        return out.reshape(x.shape)

    def velocity(self, x, z, t, all_points_wet: bool = True):
        """(u, w) [m/s] at (x, z) with z above still water, at time(s) t (broadcast).

        With ``all_points_wet`` the series is evaluated above the surface too (its
        analytic continuation), which is what dummy-node tests compare against.
        """
        x, z, t = np.broadcast_arrays(np.asarray(x, float), np.asarray(z, float),
                                      np.asarray(t, float))
        xs = x - self.current * t
        uv = np.empty((x.size, 2))
        for tv, sel in _time_groups(t):
            uv[sel] = np.asarray(self._model.velocity(xs.ravel()[sel], (z + self.depth).ravel()[sel],
                                                      np.array([tv]), all_points_wet=all_points_wet),
                                 float).reshape(-1, 2)
        return uv[:, 0].reshape(x.shape) + self.current, uv[:, 1].reshape(x.shape)

    def potential(self, x, z, t) -> np.ndarray:
        """Velocity potential phi [m^2/s] at (x, z above SWL), t."""
        x, z, t = np.broadcast_arrays(np.asarray(x, float), np.asarray(z, float),
                                      np.asarray(t, float))
        xs = x - self.current * t
        phi = np.empty(x.size)
        for tv, sel in _time_groups(t):
            phi[sel] = np.asarray(self._model.velocity_potential(
                xs.ravel()[sel], (z + self.depth).ravel()[sel], np.array([tv])), float).ravel()
        return phi.reshape(x.shape) + self.current * x

    def surface_potential(self, x, t) -> np.ndarray:
        """phi at the free surface, phi_s(x, t) = phi(x, eta(x, t), t)."""
        eta = self.eta(x, t)
        return self.potential(x, eta, t)

    # -- added for the far-field solver -------------------------------------------
    def mean_mass_flux(self, nx: int = 64, nz: int = 32) -> float:
        """Time-mean mass flux per unit width M = <int_{-h}^{eta} u dz> [m^2/s] (quadrature)."""
        x = np.arange(nx) * (self.length / nx)
        eta = self.eta(x, 0.0)
        s, w = np.polynomial.legendre.leggauss(nz)
        zq = -self.depth + (eta[:, None] + self.depth) * 0.5 * (s[None, :] + 1.0)
        u, _ = self.velocity(np.broadcast_to(x[:, None], zq.shape), zq, 0.0)
        cols = (u * w[None, :]).sum(axis=1) * 0.5 * (eta + self.depth)
        return float(cols.mean())

    def zero_mass_flux(self, keep: str = "length") -> "TargetWave":
        """This wave in the frame of zero mean mass flux (Stokes' second definition of the
        phase speed): a return current U = -M / h is added and the phase speed becomes
        c + U (for the Fenton wave c + U = Q / h, Rienecker & Fenton 1981). Such a wave is
        what a closed flume started from rest carries.

        ``keep = "length"``: the same wavelength, period L / (c + U) (a wave specified by
        its length, as OceanWave3D's stream-function test). ``keep = "period"``: the same
        period, as a wavemaker imposes: the wavelength L' is solved (secant) so that
        L' / (c(L') + U(L')) = T, c(L') being raschii's zero-current phase speed for
        that length. At the paper's Stokes wave (H 0.08 m, T 2 s, h 1 m) U = -3.1 mm/s and
        keeping the length instead would lengthen the period by U / c = 1.2e-3, a phase
        drift of 2.6 degrees per 10 s against the scene's T."""
        if keep not in ("length", "period"):
            raise ValueError(f"keep must be 'length' or 'period', got {keep!r}")
        U = self.current - self.mean_mass_flux() / self.depth
        zmf = replace(self, current=U, period=self.length / (self.c - self.current + U))
        if keep == "length":
            return zmf
        T = self.period

        def at_length(L):
            w = make_wave(self.theory, self.height, self.depth, length=L, order=self.order, g=self.g)
            return w.zero_mass_flux("length")

        L0, w0 = self.length, zmf
        L1 = L0 * T / w0.period
        w1 = at_length(L1)
        for _ in range(30):
            f0, f1 = w0.period - T, w1.period - T
            if abs(f1) <= 1e-12 * T:
                return w1
            if f1 == f0:
                break
            L0, w0, L1 = L1, w1, L1 - f1 * (L1 - L0) / (f1 - f0)
            w1 = at_length(L1)
        raise RuntimeError(f"zero-mass-flux wave of period {T} s: no convergence (L = {L1} m)")

    @cached_property
    def bernoulli_constant(self) -> float:
        """C = phi_t + |u|^2 / 2 + g eta on the surface of this wave (constant along it).

        raschii's potential carries no term linear in t, so it satisfies Bernoulli's
        equation with this C; the far-field model uses C = 0."""
        x = np.arange(64) * (self.length / 64)
        eta = self.eta(x, 0.0)
        dt = 1e-4 * self.period
        phi_t = (self.potential(x, eta, dt) - self.potential(x, eta, -dt)) / (2 * dt)
        u, w = self.velocity(x, eta, 0.0)
        return float(np.mean(phi_t + 0.5 * (u * u + w * w) + self.g * eta))

    def model_surface_potential(self, x, t) -> np.ndarray:
        """phi_s for a zero Bernoulli constant: surface_potential(x, t) - C t."""
        return self.surface_potential(x, t) - self.bernoulli_constant * np.asarray(t, float)

    def stokes_drift(self, z) -> np.ndarray:
        """Second-order Stokes drift u_SD(z) = c (ak)^2 cosh(2k(h+z)) / (2 sinh^2 kh).

        Kanehira et al. (inlet_uw paper) eq. (2); Ursell (1953). z above SWL.
        """
        a, k, h = self.amplitude, self.k, self.depth
        z = np.asarray(z, float)
        return self.c * (a * k) ** 2 * np.cosh(2 * k * (h + z)) / (2 * math.sinh(k * h) ** 2)


def make_wave(theory: str, height: float, depth: float, period: float | None = None,
              length: float | None = None, order: int | None = None,
              g: float = G_DEFAULT) -> TargetWave:
    """Build a :class:`TargetWave` from height, depth and period (or wavelength).

    ``order`` is the number of Fourier terms of the Fenton stream function
    (default 20); it is ignored for the other theories.
    """
    import raschii

    if theory not in THEORIES:
        raise ValueError(f"wave theory {theory!r} not in {THEORIES}")
    if (period is None) == (length is None):
        raise ValueError("give exactly one of period and length")
    kw = dict(height=height, depth=depth, g=g)
    if length is not None:
        kw["length"] = length
    else:
        kw["period"] = period
    # raschii's period-to-length iteration divides by zero for an absurd period (1e23 s)
    # and warns; the scene's rules refuse such a wave by the length it returns
    with np.errstate(divide="ignore", over="ignore", invalid="ignore"):
        if theory == "airy":
            model = raschii.AiryWave(**kw)
        elif theory == "stokes2":
            model = raschii.StokesWave(N=2, **kw)
        elif theory == "stokes5":
            model = raschii.StokesWave(N=5, **kw)
        else:
            from .wave_cache import fenton_wave   # solved once per machine (on disk)
            model = fenton_wave(N=order or 20, **kw)
    L = float(model.length)
    T = float(model.period) if period is None else float(period)
    return TargetWave(theory=theory, height=height, depth=depth, period=T, length=L, g=g,
                      _model=model, order=(order or 20) if theory == "fenton" else None)


@lru_cache(maxsize=32)
def scene_wave(wave_section, closed_flume: bool) -> TargetWave:
    """The target wave of a scene's ``[wave]`` section (a frozen, hashable dataclass):
    raschii's wave, or in a closed flume its zero-mass-flux version, keeping the period
    when the scene gives one (a wavemaker's) and the wavelength otherwise. Cached: the
    far field and the coupler ask for the same wave, and the period-keeping version is
    a secant solve over raschii waves."""
    w = wave_section
    if closed_flume:    # from the cached raschii wave (the scene's validation solved it already)
        return scene_wave(w, False).zero_mass_flux(keep="period" if w.period is not None else "length")
    return make_wave(w.theory, w.height, w.depth, period=w.period, length=w.wavelength,
                     order=w.fenton_order, g=w.gravity)


def ursell_number(height: float, depth: float, length: float) -> float:
    """Ur = H L^2 / h^3, computed as (H / h) (L / h)^2; inf where that overflows."""
    try:
        return (height / depth) * (length / depth) ** 2
    except OverflowError:
        return math.inf


@lru_cache(maxsize=64)
def stokes2_truncation(height: float, depth: float, period: float | None = None,
                       length: float | None = None, g: float = G_DEFAULT) -> float:
    """max |eta_2 - eta_5| / H over one wavelength: how far the 2nd-order Stokes profile is
    from the 5th-order one of the same height and period (or length), each on its own
    wavelength with the crest at x = 0 (Fenton 1985, J. Waterway Port Coastal Ocean Eng.
    111, 216-234). It estimates what 2nd order leaves out: on h = 1 m, T = 2 s it gives
    0.20 / 3.3 / 6.3 / 10.8 % at H = 0.08 / 0.3 / 0.4 / 0.5 m, where the fully nonlinear
    (raschii Fenton, N = 30) wave differs from the 2nd-order one by 0.20 / 3.3 / 6.4 / 11.2 %.
    Valid where Stokes theory is (Ursell number <= URSELL_STOKES_MAX); a millisecond, where a
    Fenton solve takes seconds."""
    second = make_wave("stokes2", height, depth, period=period, length=length, g=g)
    fifth = make_wave("stokes5", height, depth, period=period, length=length, g=g)
    phase = np.linspace(0.0, 1.0, 400, endpoint=False)
    diff = second.eta(phase * second.length, 0.0) - fifth.eta(phase * fifth.length, 0.0)
    return float(np.abs(diff).max() / height)
