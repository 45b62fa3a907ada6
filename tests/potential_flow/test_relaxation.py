"""Relaxation zones: weights, target evaluation, and the stokes2 flume scene."""
from functools import lru_cache
from pathlib import Path

import numpy as np
import pytest

from coupler.scene import load_scene
from potential_flow.model import PotentialFlowModel
from potential_flow.relaxation import PermanentWaveTable, gamma_weight, ramp
from potential_flow.waves import make_wave

from .harmonics import goda_suzuki, harmonics

SCENE = Path(__file__).resolve().parents[2] / "configs" / "farfield_stokes2.toml"


def test_gamma_weight_shape():
    chi = np.linspace(0, 1, 101)
    g = gamma_weight(chi)
    assert g[0] == pytest.approx(1.0) and g[-1] == pytest.approx(0.0, abs=1e-15)
    assert np.all(np.diff(g) <= 0)
    # Jacobsen et al. (2012) eq. 7 at chi = 0.5
    assert gamma_weight(0.5) == pytest.approx(1 - (np.exp(0.5 ** 3.5) - 1) / (np.e - 1))
    assert ramp(0.0, 2.0) == 0.0 and ramp(1.0, 2.0) == pytest.approx(0.5) and ramp(3.0, 2.0) == 1.0


@pytest.mark.parametrize("theory,kw", [("stokes2", dict(period=2.0)), ("fenton", dict(length=1.0))])
def test_permanent_wave_table_matches_target(theory, kw):
    w = make_wave(theory, 0.08, 1.0, **kw).zero_mass_flux()
    x = np.linspace(0.0, 2.0, 17)
    tab = PermanentWaveTable(w, x)
    for t in (0.0, 1.37):
        eta, phi = tab(t)
        np.testing.assert_allclose(eta, w.eta(x, t), atol=1e-8)
        np.testing.assert_allclose(phi, w.model_surface_potential(x, t), atol=1e-7)


def _run_stokes2(periods: float):
    scene = load_scene(SCENE)
    m = PotentialFlowModel.from_scene(scene)
    lay = scene.farfield_layout()
    T = m.target.period
    n = int(round(T / m.dt))
    m.dt = T / n
    L = lay["wavelength"]
    x_refl = np.array([lay["generation"] + 1.0 * L, lay["generation"] + 1.25 * L])
    xg = np.concatenate([np.array(scene.gauges.x), x_refl])
    ts, es = [], []
    for _ in range(int(round(periods * n))):
        m.time_step()
        ts.append(m.time)
        es.append(m.eta_at(xg))
    return m, xg, np.array(ts), np.array(es)


def _analyse(m, xg, ts, es, last_periods):
    T = m.target.period
    sel = ts >= ts[-1] - last_periods * T + 1e-9
    t = ts[sel]
    out = []
    for j, x in enumerate(xg):
        Zm = harmonics(t, es[sel, j], m.target.omega)[0]
        Zt = harmonics(t, m.target.eta(np.full(t.size, x), t), m.target.omega)[0]
        out.append((abs(Zm) / abs(Zt), np.degrees(np.angle(Zm / Zt)), Zm))
    return out


def test_stokes2_scene_short_run():
    m, xg, ts, es = _run_stokes2(8)
    res = _analyse(m, xg, ts, es, 2)
    ratio, dphase, _ = res[0]
    assert abs(ratio - 1) < 0.03 and abs(dphase) < 5.0


@pytest.mark.slow
def test_stokes2_scene_gauges_and_reflection():
    m, xg, ts, es = _run_stokes2(20)
    res = _analyse(m, xg, ts, es, 8)
    for ratio, dphase, _ in res[:3]:
        assert abs(ratio - 1) < 0.01
        assert abs(dphase) < 2.0
    aI, aR = goda_suzuki(res[3][2], res[4][2], xg[3], xg[4], m.target.k)
    assert abs(aR) / abs(aI) < 0.02


def _mean_flux(overrides, xs=(3.0, 4.0, 5.0), periods=6):
    """Time-mean volume flux int_{-h}^{eta} u dz (m2/s) at xs over the last ``periods``
    periods of the OceanWave3D-like flume (641 steps), and the target's Stokes flux M."""
    scene = load_scene(FLUME, ["farfield.return_current=imposed", *overrides])
    m = PotentialFlowModel.from_scene(scene)
    T = m.target.period
    xs = np.asarray(xs, float)
    s = np.linspace(0.0, 1.0, 41)
    steps = int(round(scene.run.duration / m.dt))
    first = steps - int(round(periods * T / m.dt))
    q = []
    for i in range(steps):
        m.time_step()
        if i >= first:
            d = m.eta_at(xs) + 1.0
            z = -1.0 + d[:, None] * s[None, :]
            u, _ = m.velocity_at(np.repeat(xs, s.size).reshape(z.shape), z)
            q.append(np.trapezoid(u, z, axis=1))
    return np.mean(q, axis=0), -m.target.current * m.target.depth


FLUME = Path(__file__).resolve().parents[2] / "configs" / "farfield_streamfunction.toml"


def test_closed_flume_carries_no_mean_flux():
    """Mass conservation in a closed flume: in the steady state the mean volume flux through
    every section is zero (the Stokes flux M of the wave is returned by the current).
    Measured at 3, 4, 5 m over 13.3-15.6 s: with the absorption zone's mean current taken
    from the wave that is left there, +1.5/+1.2/+1.7 % of M; with the target's uniform
    current forced up to the end wall the zone is a mass source, -7.8/-7.9/-7.0 % of M
    (-18 % by 20 s in a 12 m flume with a 6 m zone)."""
    q, M = _mean_flux(["farfield.absorption_current=wave"])
    assert np.all(np.abs(q) < 0.03 * M), q / M
    q_uniform, _ = _mean_flux(["farfield.absorption_current=uniform"])
    assert np.all(q_uniform < -0.05 * M), q_uniform / M


def test_cubic_weight_is_clamped():
    chi = np.linspace(0, 1, 11)
    g = gamma_weight(chi, "cubic")
    assert g[0] == 1.0 and g[-1] == 0.0
    s = 1 - chi
    np.testing.assert_allclose(g, 3 * s ** 2 - 2 * s ** 3)
    eps = 1e-6   # zero slope at both ends
    assert abs(gamma_weight(eps, "cubic") - 1) < 1e-10 and gamma_weight(1 - eps, "cubic") < 1e-10


def test_local_variance_ratio_follows_the_remaining_wave():
    """Independent check of the return-current weight r(x) = <eta'^2> / <eta_T'^2>: a
    linear wave whose amplitude decays as a(x) gives r = (a / a0)^2 (a box of one
    wavelength averages cos^2 to 1/2 exactly, up to the slow change of a)."""
    from potential_flow.relaxation import LocalVariance
    w = make_wave("airy", 0.02, 1.0, period=2.0)
    L, k = w.length, w.k
    x = np.linspace(0.0, 6 * L, 6 * 32 + 1)
    mask = x > 3 * L
    lv = LocalVariance(x, mask, w)
    a = np.where(x > 3 * L, 0.01 * np.exp(-0.05 * (x - 3 * L) / L), 0.01)
    eta = a * np.cos(k * x + 0.3) + 0.002          # a mean level must not count
    r = lv.ratio(eta)
    xz = x[mask]
    inner = xz < 6 * L - L / 2                      # away from the mirrored end
    np.testing.assert_allclose(r[inner], (a[mask][inner] / 0.01) ** 2, rtol=0.02)
    assert np.all(lv.ratio(np.zeros_like(x)) == 0.0)
    lv.update(eta)   # X(x) grows more slowly than x where the wave has decayed
    dX = np.diff(lv.coordinate) / np.diff(xz)
    assert np.all(dX <= 1.0 + 1e-12) and dX[-1] < dX[0]


@lru_cache(maxsize=None)   # two tests share the Courant 0.5 run (CI time)
def _absorption_reflection(courant: float, steps_per_period: float, periods: int = 24,
                           long_wave: bool = False, absorption_L: float = 2.0) -> tuple[float, float]:
    """|R / I| of the first harmonic in a flat relaxation flume (kh = 1, H/L = 1.6e-3, 16 ppw,
    a 1.5 L generation zone and a 2 L absorption zone), fitted over the last 6 periods on
    the interior [1.75 L, 3.75 L]; and |I| over the target amplitude."""
    from coupler.scene import scene_from_dict
    L = 2 * np.pi
    scene = scene_from_dict({
        "run": {"duration": periods * 3.0},
        "wave": {"theory": "airy", "height": 0.01, "wavelength": L, "depth": 1.0},
        "farfield": {"boundary": "relaxation", "points_per_wavelength": 16, "courant": courant,
                     "length": 6 * L, "generation_zone": 1.5 * L, "absorption_zone": absorption_L * L,
                     "relaxation_steps_per_period": steps_per_period,
                     "long_wave_absorption": long_wave}})
    m = PotentialFlowModel.from_scene(scene)
    T = m.target.period
    n = int(round(T / m.dt))
    m.dt = T / n
    ts, E = [], []
    for i in range(periods * n):
        m.time_step()
        if i >= (periods - 6) * n:
            ts.append(m.time)
            E.append(m.eta.copy())
    ts, E = np.array(ts), np.array(E)
    om = 2 * np.pi / T
    c = np.linalg.lstsq(np.column_stack([np.ones_like(ts), np.cos(om * ts), np.sin(om * ts)]), E, rcond=None)[0]
    Z = c[1] + 1j * c[2]
    s = (m.x > 1.75 * L) & (m.x < 3.75 * L)
    M = np.column_stack([np.exp(1j * m.target.k * m.x[s]), np.exp(-1j * m.target.k * m.x[s])])
    (I, R), *_ = np.linalg.lstsq(M, Z[s], rcond=None)
    return abs(R / I), abs(I) / (0.5 * m.target.height)


def test_absorption_zone_does_not_stiffen_as_the_time_step_shrinks():
    """An ideal absorber reflects nothing at any dt. Blending with Gamma(x) at every stage
    makes the zone stiffer the more often it blends: measured |R| 0.46 / 1.11 / 2.39 % at
    Cr 0.5 / 0.25 / 0.125 with ``relaxation_steps_per_period = 0`` (OceanWave3D's rule).
    With the weights scaled to the step (Gamma^(32 dt / T)): 0.46 / 0.52 / 0.55 %."""
    r_half, a_half = _absorption_reflection(0.5, 32.0)
    r_fine, a_fine = _absorption_reflection(0.125, 32.0)
    assert r_half < 0.01 and r_fine < 0.01
    assert abs(r_fine - r_half) < 0.002
    assert abs(a_half - 1) < 0.01 and abs(a_fine - 1) < 0.01


def test_long_wave_absorption_leaves_the_short_wave_reflection_alone():
    """The long-wave targets use one-period means, which hold none of the wave itself: the
    zones reflect the short wave as before (|R| = 0.46 % at Courant 0.5)."""
    r_off, a_off = _absorption_reflection(0.5, 32.0)
    r_on, a_on = _absorption_reflection(0.5, 32.0, long_wave=True)
    assert r_on < 0.01 and abs(r_on - r_off) < 0.001 and abs(a_on - a_off) < 0.001


def test_short_absorption_zones_reflect_as_the_advice_says():
    """``coupler.build.relaxation_zone_advice`` warns below 1.5 L, where |R| passes 2 %
    (issue 2's bound for the absorption zone); its table was measured on this flume."""
    from coupler.build import ABSORPTION_REFLECTION, SHORTEST_QUIET_ABSORPTION_L, relaxation_zone_advice
    from coupler.scene import scene_from_dict

    r_short, _ = _absorption_reflection(0.5, 32.0, absorption_L=1.0)
    r_quiet, _ = _absorption_reflection(0.5, 32.0, absorption_L=SHORTEST_QUIET_ABSORPTION_L)
    assert r_short > 0.05 and r_quiet < 0.02
    assert r_short == pytest.approx(ABSORPTION_REFLECTION[1.0], abs=0.005)

    def advised(zone_L):
        L = 2 * np.pi
        scene = scene_from_dict({"run": {"duration": 10.0},
                                 "wave": {"theory": "airy", "height": 0.01, "wavelength": L, "depth": 1.0},
                                 "farfield": {"boundary": "relaxation", "absorption_zone": zone_L * L}})
        return [line for line in relaxation_zone_advice(scene) if "absorption_zone" in line]

    assert advised(1.0) and not advised(2.0)


@pytest.mark.parametrize("case", ["zero_mass_flux_ramped", "zero_mass_flux_imposed_uniform",
                                  "no_current", "no_absorb_phi"])
def test_compiled_blends_equal_the_numpy_blends(case):
    """``RelaxationZones.apply`` through ``_relax_numba`` against its NumPy path
    (``use_numba = False``): the same eta and phi_s, during the ramp and after it, with and
    without the refresh of the absorption zone's return current, for the frames and options
    the model uses."""
    from potential_flow.relaxation import RelaxationZones
    w = make_wave("stokes2", 0.08, 1.0, period=2.0)
    target = w if case == "no_current" else w.zero_mass_flux(keep="period")
    x = np.linspace(0.0, 6 * w.length, 6 * 24 + 1)
    kw = dict(absorption_current="uniform" if "uniform" in case else "wave",
              absorb_phi=case != "no_absorb_phi", reference_interval=w.period / 32)
    zones = [RelaxationZones(x, x[-1], w.length, 1.5 * w.length, target, 2 * w.period, **kw)
             for _ in range(2)]
    for z in zones:
        z.ramp_current = "imposed" not in case
        z.use_time_step(w.period / 40)
    zones[1].use_numba = False
    if case != "no_current":
        assert zones[0]._U != 0.0
    rng = np.random.default_rng(7)
    for t, refresh in ((0.3, False), (1.7, True), (3.9, False), (9.1, True)):
        eta = 0.04 * rng.standard_normal(x.size)
        phi = 0.1 * rng.standard_normal(x.size)
        out = [(eta.copy(), phi.copy()) for _ in zones]
        for z, (e, p) in zip(zones, out):
            z.apply(t, e, p, refresh=refresh)
        assert not np.array_equal(out[0][0], eta)          # it blended
        np.testing.assert_allclose(out[0][0], out[1][0], rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(out[0][1], out[1][1], rtol=1e-12, atol=1e-15)
        if zones[0]._variance is not None:
            np.testing.assert_array_equal(zones[0]._variance.coordinate, zones[1]._variance.coordinate)


def test_model_with_compiled_blends_equals_numpy_blends():
    """farfield_stokes2 over 40 steps: the model's state with the compiled blends and with
    the NumPy ones agree to rounding."""
    scene = load_scene(SCENE, ["run.duration=2.0"])
    a, b = PotentialFlowModel.from_scene(scene), PotentialFlowModel.from_scene(scene)
    b.zones.use_numba = False
    for _ in range(40):
        a.time_step()
        b.time_step()
    np.testing.assert_allclose(a.eta, b.eta, rtol=1e-10, atol=1e-13)
    np.testing.assert_allclose(a.phi_s, b.phi_s, rtol=1e-10, atol=1e-13)
