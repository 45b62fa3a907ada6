"""Damping zone at the downstream end (DualSPHysics JDamping, smooth form).

Across the zone x0 <= x <= x0 + L_d (x0 = tank_length - damping_length) the fluid
velocity is reduced every step by

    v <- v exp(-k f(s) dt),   s = (x - x0) / L_d in [0, 1],

with f(s) = s (linear), s^2 (quadratic) or (1 - cos(pi s)) / 2 (cosine) and k the
damping rate at the end of the zone (``damping_strength``, 1/s): the reduction is
continuous in x, zero at the zone's start, and independent of the step size.

Both velocities an integrator carries are damped (Verlet's v^n and v^(n-1)), so the rate
is k with either integrator, as ``sph.damping_reflection`` assumes. DualSPHysics
(JDsDamping) damps only the current velocity with v <- v max(0, 1 - k f dt): under
Verlet each of its two leapfrog chains is damped every other step, an effective rate of
k / 2 (5.00 1/s for k = 10, measured in the session-31 review). A DualSPHysics Verlet case
with rate R therefore matches ``damping_strength = R / 2`` here; with the symplectic
scheme the two agree to O((k dt)^2).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from sph.particles import FLUID

SHAPES = {"linear": 0, "quadratic": 1, "cosine": 2}


@njit(parallel=True, cache=True)
def damp_velocity(pos, ptype, vel, vel2, x0, length, strength, shape_id, dt):
    """v <- v exp(-k f(s) dt) for FLUID particles with x > x0, in place, in ``vel`` and
    ``vel2`` (both (n, dim); pass the same array twice to damp one), one factor per particle."""
    for i in prange(pos.shape[0]):
        x = pos[i, 0]
        if ptype[i] != 0 or x <= x0:
            continue
        s = (x - x0) / length
        s = 1.0 if s > 1.0 else s
        if shape_id == 0:
            f = s
        elif shape_id == 2:
            f = 0.5 * (1.0 - math.cos(math.pi * s))
        else:
            f = s * s
        fac = math.exp(-strength * f * dt)
        same = vel2 is vel
        for k in range(vel.shape[1]):
            vel[i, k] *= fac
            if not same:
                vel2[i, k] *= fac


class DampingZone:
    def __init__(self, x0: float, length: float, strength: float, shape: str = "quadratic"):
        self.x0, self.length, self.strength, self.shape = float(x0), float(length), float(strength), shape

    def profile(self, x):
        s = np.clip((np.asarray(x) - self.x0) / self.length, 0.0, 1.0)
        if self.shape == "linear":
            return s
        if self.shape == "cosine":
            return 0.5 * (1.0 - np.cos(np.pi * s))
        return s * s

    def factor(self, x, dt: float):
        return np.exp(-self.strength * self.profile(x) * dt)

    def apply(self, ps, dt: float, arrays=("vel",)) -> None:
        """Damp ``arrays`` of the FLUID particles in the zone (numba kernel)."""
        if len(arrays) not in (1, 2):
            raise ValueError(f"damping: one or two velocity arrays, got {arrays!r}")
        first = ps.get(arrays[0])
        second = ps.get(arrays[-1])
        damp_velocity(ps.pos, ps.ptype, first, second, self.x0, self.length, self.strength,
                      SHAPES[self.shape], dt)

    def apply_reference(self, ps, dt: float, arrays=("vel",)) -> None:
        """NumPy twin of :meth:`apply`."""
        sel = (ps.ptype == FLUID) & (ps.pos[:, 0] > self.x0)
        if not np.any(sel):
            return
        f = self.factor(ps.pos[sel, 0], dt)[:, None]
        for name in arrays:
            arr = ps.get(name)
            arr[sel] *= f
