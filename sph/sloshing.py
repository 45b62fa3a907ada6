"""Small-amplitude sloshing in a closed tank: the first standing mode, for validation.

The linear first mode of a tank of length L and depth d, eta = a cos(kx) sin(omega t),
k = pi / L, omega^2 = g k tanh(k d) (Lamb 1932, art. 257), is started from a flat surface
with its potential-flow velocity; the period and the amplitude decay rate come from a
damped-sine fit of the difference of two surface gauges at 0.1 L and 0.9 L (the
antisymmetric mode doubles in the difference). Used by tests/sph/test_sloshing.py and
benchmarks/sloshing.py.

Viscous reference: under a kinematic viscosity nu a standing wave's amplitude decays as
exp(-2 nu k^2 t) (Lamb 1932, art. 348), and artificial viscosity acts as
nu = alpha h c0 / 8 in 2D (Monaghan 2005, sec. 4).
"""
from __future__ import annotations

import math

import numpy as np
from scipy.optimize import curve_fit

from coupler.scene import scene_from_dict
from sph.model import SPHModel
from sph.particles import FLUID
from sph.physics import equivalent_viscosity


def sloshing_run(dp=0.02, L=1.0, depth=0.5, a=0.01, periods=4.0, boundary="dbc", coefh=1.0, kernel="wendland",
                 viscosity="artificial", alpha=0.01):
    """Run the first mode for ``periods`` periods; returns T_theory, T_sph, the fitted
    amplitude and decay rate [1/s], the viscous decay rate of linear theory (nu of the
    scene's viscosity, artificial or laminar) and the model."""
    g = 9.81
    k = math.pi / L
    omega = math.sqrt(g * k * math.tanh(k * depth))
    T = 2 * math.pi / omega
    xg = 0.1 * L
    sc = scene_from_dict({"run": {"duration": periods * T, "output_interval": T},
                          "sph": {"dp": dp, "tank_length": L, "tank_height": 2 * depth, "water_depth": depth,
                                  "integrator": "symplectic", "boundary": boundary, "coefh": coefh,
                                  "kernel": kernel, "viscosity": viscosity, "alpha": alpha,
                                  "gauges": [xg, L - xg]}})
    m = SPHModel.from_scene(sc)
    ps = m.particles
    fl = ps.ptype == FLUID
    x, z = ps.pos[fl, 0], ps.pos[fl, 1]
    # linear standing wave eta = a cos(kx) sin(omega t): velocity at t = 0 (flat surface)
    s = a * omega / math.sinh(k * depth)
    m.set_velocity(fl, np.column_stack([-s * np.sin(k * x) * np.cosh(k * z), s * np.cos(k * x) * np.sinh(k * z)]))
    ts, etas = [], []
    dt_s = T / 40
    while m.time < periods * T - 1e-9:
        m.run_until(min(m.time + dt_s, periods * T))
        e = m.gauges_eta()
        ts.append(m.time)
        etas.append(e[0] - e[1])          # antisymmetric mode: difference doubles the signal
    ts, etas = np.array(ts), np.array(etas)

    def model(t, A, w, ph, lam, c):
        return A * np.exp(-lam * t) * np.sin(w * t + ph) + c

    p, _ = curve_fit(model, ts, etas, p0=[2 * a * math.cos(k * xg), omega, 0.0, 0.0, 0.0])
    cfg = sc.sph
    nu = cfg.nu if cfg.viscosity == "laminar" else equivalent_viscosity(cfg.alpha, cfg.h, m.eos.c0)
    return dict(T_theory=T, T_sph=2 * math.pi / p[1], amp=p[0], decay=p[3], decay_viscous=2 * nu * k * k,
                nu=nu, model=m)
