"""Dingemans (1994) submerged bar against the measured gauge series (tests/data)."""
import math
from pathlib import Path

import numpy as np
import pytest

from coupler.scene import load_scene
from potential_flow.model import PotentialFlowModel

from .harmonics import harmonics

ROOT = Path(__file__).resolve().parents[2]
SCENE = ROOT / "configs" / "dingemans_bar.toml"
DATA = ROOT / "tests" / "data" / "dingemans1994_gauges.csv"


def test_scene_geometry_matches_the_experiment():
    scene = load_scene(SCENE)
    m = PotentialFlowModel.from_scene(scene)
    x0 = 15.0  # experiment x = 0 in the far-field frame
    h = lambda xe: np.interp(xe + x0, m.x, m.h)  # noqa: E731
    assert h(5.0) == pytest.approx(0.8)
    assert h(25.0) == pytest.approx(0.2, abs=1e-3)
    assert h(17.0) == pytest.approx(0.8 - (17.0 - 11.01) / 20, abs=2e-3)
    assert h(30.0) == pytest.approx(0.2 + (30.0 - 27.04) / 10, abs=2e-3)
    np.testing.assert_allclose(np.array(scene.gauges.x) - x0, [3.04, 9.44, 20.04, 26.04, 30.44, 37.04])
    d = np.loadtxt(DATA, delimiter=",", skiprows=1)
    assert d.shape[1] == 7 and abs(np.mean(d[:, 1:]) - 0.8) < 0.01


def _harmonic_ratios():
    scene = load_scene(SCENE)
    m = PotentialFlowModel.from_scene(scene)
    T = scene.wave.period
    om = 2 * math.pi / T
    n = int(round(T / m.dt))
    m.dt = T / n
    xg = np.array(scene.gauges.x)
    ts, es = [], []
    for _ in range(int(round(scene.run.duration / m.dt))):
        m.time_step()
        ts.append(m.time)
        es.append(m.eta_at(xg))
    ts, es = np.array(ts), np.array(es)
    sel = ts >= ts[-1] - 10 * T + 1e-9
    d = np.loadtxt(DATA, delimiter=",", skiprows=1)
    sd = d[:, 0] >= d[-1, 0] - 10 * T
    r = []
    for j in range(6):
        hm = np.abs(harmonics(ts[sel], es[sel, j], om, 3))
        hd = np.abs(harmonics(d[sd, 0], d[sd, j + 1] - 0.8, om, 3))
        r.append((hm[0] / hd[0], hm[1] / hd[1]))
    return np.array(r)


@pytest.fixture(scope="module")
def ratios():
    return _harmonic_ratios()


@pytest.mark.slow
def test_dingemans_upwave_and_crest_gauges(ratios):
    """Gauges 1, 2 (before the bar) and 4 (bar crest): 1st harmonic within 5 %, 2nd within
    15 %; 2nd harmonic within 15 % at gauges 1-5."""
    for j in (0, 1, 3):
        assert abs(ratios[j, 0] - 1) < 0.05
    for j in range(5):
        assert abs(ratios[j, 1] - 1) < 0.15


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason="the converged model misses gauges 3, 5 and 6: 1st-harmonic "
                   "ratios 0.949 (gauge 3), 1.164 and 1.134 (gauges 5, 6, lee side), 2nd 1.163 (gauge 6) "
                   "at 36 ppw, Cr = 0.5, nz = 9; 72 ppw: 0.949, 1.150, 1.115 (2nd 1.115); 144 ppw: "
                   "0.949, 1.150, 1.114 (2nd 1.112); Cr = 0.25 changes nothing (the relaxation zones "
                   "scale their weights to dt; with OceanWave3D's per-blend weights 144 ppw gave 1.185 "
                   "and 1.251 at Cr 0.5 / 0.25, as the absorption zone reflected 5-10 %). nz = 17, sine "
                   "clustering and order 8 change nothing either. Energy budget (free-wave flux "
                   "sum_n g a_n^2 c_g(n omega) / 2 over harmonics 1-5, last 10 T, depth 0.8 m at gauges "
                   "1, 2, 6): the measured flux at gauge 6 is 71 % of that at gauge 1 and 79 % of the "
                   "model's, while the model keeps 93 %; before the bar (gauge 2) data and model agree "
                   "within 2 %. The flume lost about a fifth of the wave's energy over the bar and the "
                   "inviscid model cannot: sqrt(0.93 / 0.71) = 1.14 is the lee-side excess. The data "
                   "are not stationary either (1st harmonic at gauge 5: 13.7-14.0 mm at 27-33 s, "
                   "12.0 mm after 44 s; gauges 1 and 2 drift +7 / -5 % after 45 s, a reflected wave "
                   "arriving).")
def test_dingemans_all_gauges_spec(ratios):
    assert np.all(np.abs(ratios[:, 0] - 1) < 0.05)
    assert np.all(np.abs(ratios[:, 1] - 1) < 0.15)
