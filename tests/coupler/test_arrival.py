"""An SPH subdomain that waits for the far field's wave (``coupling.arrival_threshold``).

The scan (:meth:`InletKinematics.first_arrival`) is checked against the closed-form
first crossing of a surface that rises linearly in time, on a source that, like a
far field stepped in process or frames received over MPI, cannot be read twice.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from coupler.interface import InletKinematics, InterfaceGrid
from coupler.sources import KinematicsSource

GRID = InterfaceGrid.for_buffer(0.0, 0.4, 0.1, depth=1.0, crest=0.08, n_levels=8)


class RisingSurface(KinematicsSource):
    """eta = rate * t over the columns (the column at x carries (1 + x) times that), u = 0.3 eta,
    w = 0; raises if a frame is asked for twice or out of order."""

    def __init__(self, rate: float, interval: float, one_way: bool = True):
        super().__init__(GRID, interval)
        self.rate, self.one_way, self.served = rate, one_way, []

    def frame(self, t):
        if self.one_way and self.served and t <= self.served[-1] + 1e-12:
            raise ValueError(f"frame t={t} asked again (last served {self.served[-1]})")
        self.served.append(t)
        eta = self.rate * t * (1.0 + self.grid.x)
        X, _ = self.grid.nodes()
        u = 0.3 * self.rate * t * (1.0 + X)
        return self._raw(t, eta, u, np.zeros_like(u), 0.3 * eta, np.zeros_like(eta))


@pytest.mark.parametrize("threshold", [0.0013, 0.004, 0.0171])
def test_first_arrival_is_the_frame_before_the_closed_form_crossing(threshold):
    rate, dt = 0.002, 0.05
    kin = InletKinematics(RisingSurface(rate, dt))
    # the column at x = 0.4 rises fastest: |eta| = 1.4 rate n dt reaches the threshold at
    # the first n >= threshold / (1.4 rate dt)
    n_cross = math.ceil(threshold / (1.4 * rate * dt) - 1e-9)
    assert kin.first_arrival(threshold, t_max=100.0) == pytest.approx((n_cross - 1) * dt, abs=1e-12)


def test_first_arrival_at_the_first_frame_and_never():
    kin = InletKinematics(RisingSurface(0.002, 0.05))
    assert kin.first_arrival(0.0, t_max=10.0) == 0.0
    kin = InletKinematics(RisingSurface(0.002, 0.05))
    assert kin.first_arrival(1.0, t_max=2.02) == math.inf   # never: not the last frame before t_max (2.0)
    assert kin.buffer.newest == pytest.approx(2.0)          # every frame up to t_max scanned and kept


@pytest.mark.parametrize("mode", ["linear", "hermite"])
def test_kinematics_after_the_scan_equal_those_of_a_run_that_never_waited(mode):
    """The scanned frames stay in the buffer: a one-way source is never asked again, and
    u, w, eta at later times are those of an inlet that read every frame as it went."""
    rate, dt = 0.002, 0.05
    waited = InletKinematics(RisingSurface(rate, dt, one_way=True), time_interpolation=mode)
    t0 = waited.first_arrival(0.004, t_max=10.0)
    plain = InletKinematics(RisingSurface(rate, dt, one_way=False), time_interpolation=mode)
    for t in np.arange(0.0, t0, 0.0173):
        plain.velocity(0.1, 0.9, t)
    xs, zs = np.array([0.05, 0.21, 0.37]), np.array([0.5, 0.9, 1.02])
    for t in t0 + np.array([0.0, 0.013, 0.05, 0.31, 0.7]):
        for a, b in zip(waited.velocity(xs, zs, t), plain.velocity(xs, zs, t)):
            np.testing.assert_array_equal(a, b)
        np.testing.assert_array_equal(waited.eta(xs, t), plain.eta(xs, t))
    # and the values are the field's own (linear in time, so both modes are exact)
    t = t0 + 0.31
    np.testing.assert_allclose(waited.eta(np.array([0.0]), t), [rate * t], rtol=1e-12)
