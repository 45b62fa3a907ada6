"""Reflection coefficient of a velocity damping zone, from linear wave theory.

The SPH damping zone (``sph.damping``) reduces the velocity as dv/dt = -beta(x) v with
beta(x) = k_d f(s). For a small-amplitude wave of angular frequency omega
(time factor exp(-i omega t)) the linearised momentum equation then gives
v = -grad p / (rho (beta - i omega)), and continuity div v = 0 becomes

    d/dx (a dp/dx) + a d2p/dz2 = 0,    a(x) = 1 / (beta(x) - i omega),

with p the dynamic pressure. At the still-water level the kinematic condition
-i omega eta = w and the dynamic one p = rho g eta combine into

    dp/dz = (omega^2 + i omega beta) p / g        (z = 0),

and dp/dz = 0 at the flat bed z = -h, dp/dx = 0 at the tank's end wall. Without
damping these are the equations of linear water waves (Dean & Dalrymple 1991, ch. 3);
with constant beta the damping acts like a complex frequency, which is the sponge
layer analysis of Israeli & Orszag (1981) applied to free-surface waves.

The problem is solved once on a second-order finite-difference grid (scipy sparse
LU), forced at x = 0 by the propagating mode. In the undamped part of the tank the
surface pressure is fitted to I exp(i k x) + R exp(-i k x), with the discrete
wavenumber k fitted too, and |R / I| is returned. It costs a fraction of a second, so
``wavecouple check`` can report the reflection of a scene's zone before an SPH run.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from scipy.optimize import minimize_scalar

from potential_flow.waves import airy_wavelength


@dataclass(frozen=True)
class ReflectionResult:
    """|R| (reflected over incident amplitude), its phase at x = 0, and the wavenumber used."""

    coefficient: float
    phase_rad: float
    k: float


def _solve_pressure(x, z, beta, omega, g, k_forcing):
    """Pressure p[i, j] at nodes (x_i, z_j) for the damping rate beta(x_i), forced at x_0
    by the propagating mode of wavenumber ``k_forcing``. Second-order differences; ghost
    nodes give the bed (mirror), the end wall (mirror) and the surface (Robin)."""
    nx, nz = x.size, z.size
    dx, dz = x[1] - x[0], z[1] - z[0]
    a = 1.0 / (beta - 1j * omega)
    a_half = 0.5 * (a[1:] + a[:-1])                       # a at i + 1/2
    west = np.concatenate([[0.0], a_half])                 # a_{i-1/2}
    east = np.concatenate([a_half, [0.0]])                 # a_{i+1/2}
    west[-1] *= 2.0                                        # wall: ghost p_n = p_{n-2}
    Dx = sp.diags([west[1:], -(west + east), east[:-1]], [-1, 0, 1]) / dx**2
    lower = np.ones(nz - 1)
    lower[-1] = 2.0                                        # surface ghost
    upper = np.ones(nz - 1)
    upper[0] = 2.0                                         # bed ghost
    Dzz = sp.diags([lower, -2.0 * np.ones(nz), upper], [-1, 0, 1]) / dz**2
    top = sp.csr_matrix(([1.0], ([nz - 1], [nz - 1])), shape=(nz, nz))
    gamma = (omega**2 + 1j * omega * beta) / g
    A = (sp.kron(Dx, sp.identity(nz)) + sp.kron(sp.diags(a), Dzz)
         + sp.kron(sp.diags(a * 2.0 * gamma / dz), top)).tolil()
    h = -z[0]
    A[:nz, :] = 0.0                                        # x = 0: Dirichlet forcing
    A[np.arange(nz), np.arange(nz)] = 1.0
    rhs = np.zeros(nx * nz, complex)
    rhs[:nz] = np.cosh(k_forcing * (z + h)) / np.cosh(k_forcing * h)
    return spla.spsolve(A.tocsc(), rhs).reshape(nx, nz)


def fit_incident_reflected(x, p_surface, k_guess):
    """Least-squares I, R, k with p ~ I exp(i k x) + R exp(-i k x): the separation of
    ``coupler.analysis.separate_incident_reflected`` at each k, k searched near k_guess
    for the smallest residual (the discrete wavenumber differs slightly from k_guess)."""
    from coupler.analysis import separate_incident_reflected

    def residual(k):
        I, R = separate_incident_reflected(x, p_surface, k)
        return np.linalg.norm(I * np.exp(1j * k * x) + R * np.exp(-1j * k * x) - p_surface)

    best = minimize_scalar(residual, bounds=(0.9 * k_guess, 1.1 * k_guess),
                           method="bounded", options={"xatol": 1e-10 * k_guess})
    I, R = separate_incident_reflected(x, p_surface, best.x)
    return I, R, float(best.x)


def damping_reflection(period: float, depth: float, zone_start: float, zone_length: float,
                       profile, strength: float, g: float = 9.81,
                       points_per_wavelength: int = 80, nz: int = 41) -> ReflectionResult:
    """|R| of the damping zone beta(x) = strength * profile(x) that starts at ``zone_start``
    (m from the forcing) and ends at a wall after ``zone_length``; ``profile`` maps x (m)
    to [0, 1] (``DampingZone.profile``). The fit uses the undamped stretch from 0.25 L to
    the zone's start, which must be at least half a wavelength long."""
    omega = 2 * math.pi / period
    L = airy_wavelength(depth, period, g)
    k0 = 2 * math.pi / L
    if zone_start < 0.75 * L:
        raise ValueError(f"damping_reflection: zone_start = {zone_start:g} m, need >= 0.75 L = "
                         f"{0.75 * L:.3g} m of undamped water to separate the waves")
    dx = L / points_per_wavelength
    nx = int(round((zone_start + zone_length) / dx)) + 1
    x = np.linspace(0.0, zone_start + zone_length, nx)
    z = np.linspace(-depth, 0.0, nz)
    beta = strength * np.asarray(profile(x), float)
    p = _solve_pressure(x, z, beta, omega, g, k0)
    sel = (x >= 0.25 * L) & (x <= zone_start)
    I, R, k = fit_incident_reflected(x[sel], p[sel, -1], k0)
    ratio = R / I
    return ReflectionResult(float(abs(ratio)), float(np.angle(ratio)), k)


def zone_reflection(zone, period: float, depth: float, g: float = 9.81, **grid) -> ReflectionResult:
    """|R| of an ``sph.damping.DampingZone`` (x0, length, strength, shape) for a wave of
    ``period`` in ``depth``; the water ahead of the zone is taken as 1.5 wavelengths."""
    L = airy_wavelength(depth, period, g)
    start = 1.5 * L
    shifted = lambda x: zone.profile(np.asarray(x) - start + zone.x0)  # noqa: E731
    return damping_reflection(period, depth, start, zone.length, shifted, zone.strength, g, **grid)


def best_strength(period: float, depth: float, length: float, shape: str = "quadratic",
                  g: float = 9.81, bounds=(0.5, 30.0), **grid) -> tuple[float, float]:
    """(strength, |R|) minimising the linear reflection of a zone of this length and shape.
    The coarse default grid (40 points per wavelength) is within about 1 % of converged |R|."""
    from sph.damping import DampingZone

    grid = {"points_per_wavelength": 40, "nz": 21} | grid

    def refl(s):
        return zone_reflection(DampingZone(0.0, length, s, shape), period, depth, g, **grid).coefficient

    # |R|(strength) has local minima: scan, then refine around the best sample
    samples = np.geomspace(bounds[0], bounds[1], 12)
    values = [refl(s) for s in samples]
    j = int(np.argmin(values))
    lo, hi = samples[max(j - 1, 0)], samples[min(j + 1, samples.size - 1)]
    res = minimize_scalar(refl, bounds=(lo, hi), method="bounded", options={"xatol": 0.05})
    return (float(res.x), float(res.fun)) if res.fun < values[j] else (float(samples[j]), float(values[j]))
