"""Still water at rest stays at rest: velocity, bed pressure, free surface, no exclusions.

Diagnosis of the dp 0.02 velocity excess (2026-12-14, 1 m deep, Verlet, DBC, max |u| of
fluid particles): the motion is not a wall effect. At L = 0.5 m and L = 2 m alike it
grows exponentially from ~1e-3 m/s at t = 1 s (e-folding ~0.15 s) to ~1e-2 m/s by 1.75 s,
starting at mid depth (z ~ 0.45 m, ~0.1 m from the walls at L = 2 m, x = 0.39 of 0.5 m at
L = 0.5 m), then saturates: a rearrangement of the initial square lattice under
hydrostatic compression. Unchanged (to 3 digits at t <= 2 s) with density diffusion kept
next to walls (DDT_BOUND_SKIP) and with the symplectic integrator; coefh 1.2 makes it much
worse (4.5e-2 m/s, from t = 0.5 s); dp 0.05 does not show it (2.8e-3 m/s). A staggered
(hexagonal) fill with the square-lattice bed starts with a large transient at the bed
(6e-2 m/s at coefh 1, 1.8e-2 at coefh 1.2, decaying), so it is no fix as it stands.
mDBC (short variant): the motion starts at once at the wall / free-surface corner
(3.6e-2 m/s at t = 0.25 s, x = 0.98, z = 0.92 at dp 0.05).

Artificial viscosity damps the rearrangement (dp 0.02, 2 m x 1 m, 10 s, DBC, measured
2026-12-14; max |u| after 1 s, the limit is 0.5 % sqrt(g h) = 1.566e-2 m/s):
alpha 0.01: 1.917e-2 (Verlet); alpha 0.02: 1.454e-2 (Verlet), 1.451e-2 (symplectic);
alpha 0.03: 1.143e-2 (Verlet). Bed pressure 1.0154-1.0156 rho g h and the surface within
0.47 mm of its level in every case, nothing excluded. ``configs/still_water.toml`` uses
alpha 0.02, the DualSPHysics dam-break value; the slow test runs that scene's settings."""
import math

import numpy as np
import pytest

from coupler.scene import scene_from_dict
from sph.model import SPHModel
from sph.particles import FLUID


def run_still_water(dp, depth, length, duration, integrator="symplectic", boundary="dbc", **sph):
    sc = scene_from_dict({"run": {"duration": duration, "output_interval": duration},
                          "sph": {"dp": dp, "tank_length": length, "tank_height": 1.5 * depth,
                                  "water_depth": depth, "integrator": integrator, "boundary": boundary,
                                  "gauges": [0.25 * length, 0.5 * length, 0.75 * length], **sph}})
    m = SPHModel.from_scene(sc)
    eta0 = m.gauges_eta()
    umax = 0.0
    samples = []
    t_next = 1.0
    while m.time < duration - 1e-12:
        m.step(dt_max=duration - m.time)
        if m.time >= 1.0:
            umax = max(umax, m.max_speed())
        if m.time >= t_next - 1e-12:
            samples.append(m.gauges_eta())
            t_next += 0.5
    ps = m.particles
    fl = ps.ptype == FLUID
    bottom = fl & (ps.pos[:, 1] < dp) & (np.abs(ps.pos[:, 0] - 0.5 * length) < 0.25 * length)
    p_bed = ps.p[bottom].mean()
    p_ref = 1000.0 * 9.81 * (depth - ps.pos[bottom, 1].mean())
    return dict(model=m, umax=umax, p_bed=p_bed, p_ref=p_ref, eta0=eta0, eta=np.array(samples))


def check(res, dp, depth):
    g = 9.81
    assert res["umax"] < 0.005 * math.sqrt(g * depth), res["umax"]
    assert abs(res["p_bed"] / res["p_ref"] - 1.0) < 0.02, (res["p_bed"], res["p_ref"])
    assert res["model"].excluded == 0
    assert np.abs(res["eta0"] - depth).max() < 0.5 * dp
    assert np.abs(res["eta"] - depth).max() < 0.5 * dp, np.abs(res["eta"] - depth).max()


def test_still_water_coarse():
    """Short variant: dp 0.05, 2 s, Verlet (one interaction per step)."""
    dp, depth = 0.05, 1.0
    res = run_still_water(dp, depth, 1.0, 2.0, integrator="verlet")
    check(res, dp, depth)


@pytest.mark.slow
def test_still_water_dp002_10s():
    """The issue's case with ``configs/still_water.toml`` (alpha 0.02, symplectic, DBC)."""
    import tomllib
    from pathlib import Path

    cfg = tomllib.loads((Path(__file__).resolve().parents[2] / "configs" / "still_water.toml").read_text())["sph"]
    dp, depth = cfg["dp"], cfg["water_depth"]
    assert (dp, depth, cfg["tank_length"]) == (0.02, 1.0, 2.0)
    res = run_still_water(dp, depth, cfg["tank_length"], 10.0, integrator=cfg["integrator"],
                          boundary=cfg["boundary"], alpha=cfg["alpha"], coefh=cfg["coefh"])
    print(f"umax={res['umax']:.3e} p_bed/p_ref={res['p_bed'] / res['p_ref']:.4f} "
          f"eta err={np.abs(res['eta'] - depth).max():.2e}")
    check(res, dp, depth)


@pytest.fixture(scope="module")
def mdbc_coarse():
    dp, depth = 0.05, 1.0
    res = run_still_water(dp, depth, 1.0, 2.0, integrator="verlet", boundary="mdbc")
    print(f"mdbc: umax={res['umax']:.3e} p_bed/p_ref={res['p_bed'] / res['p_ref']:.4f}")
    return res, dp, depth


def test_still_water_mdbc_coarse(mdbc_coarse):
    """mDBC at rest (dp 0.05, 2 s): bed pressure and level as required, nothing excluded."""
    res, dp, depth = mdbc_coarse
    assert abs(res["p_bed"] / res["p_ref"] - 1.0) < 0.02
    assert res["model"].excluded == 0
    assert np.abs(res["eta"] - depth).max() < 0.5 * dp


@pytest.mark.xfail(strict=True, reason="mDBC at rest: the wall / free-surface corner moves, max|u| ~2.7e-2 m/s "
                   "after 1 s (dp 0.05) against the required 0.5 % of sqrt(g h) = 1.57e-2 m/s")
def test_still_water_mdbc_coarse_velocity(mdbc_coarse):
    res, dp, depth = mdbc_coarse
    assert res["umax"] < 0.005 * math.sqrt(9.81 * depth)
