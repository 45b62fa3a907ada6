"""Linear shoaling over a shelf: the far field's variable-bed terms against energy-flux
conservation.

A small Airy wave (H = 0.01 m, T = 2 s, kh = 1.2 over h0 = 1 m) climbs a plane slope to a
shelf 0.4 m deep and comes down again to h0 before the absorption zone (the zones stay over
the flat bed, where their target wave holds). On the shelf linear theory (energy flux E c_g
conserved, no reflection; e.g. Dean & Dalrymple 1991, sec. 4.7) gives the shoaling
coefficient K_s = a1 / a0 = sqrt(c_g(h0) / c_g(h1)) = 1.0773 and the wavenumber of
omega^2 = g k tanh(k h1); back over h0 the wave returns to a0. The wave is
nonlinear only at ak = 0.009 on the shelf (Ursell number 2), and a 1:10 slope, Dingemans'
back slope, reflects under 2 % (measured), so both references hold to a fraction of a
percent.

Measured (session 31, 24 ppw, Courant 0.5, first harmonic fitted over the last 8 of 20
periods as an incident and a reflected wave over the shelf's interior): a1 / a0 over K_s
-0.05 % (1:20) and -0.11 % (1:10), also -0.04 % at 16 and 32 ppw on 1:20 and -0.06 % on a
0.25 m shelf (K_s = 1.166); the shelf's wavenumber -0.07 % / -0.05 % off; behind the 1:10
shelf the wave is 0.9 % below a0. With the bed slope dropped from the operator
(``solver.h_x = 0``, the sigma transform's s_x and the bed condition's h_x phi_x) a1 / a0
is 0.68 on either slope instead of 1.077, and the test fails: it sees the bathymetry terms, which the Dingemans bar
(test_dingemans.py) also exercises but against data that lose energy potential flow keeps.
"""
from functools import lru_cache

import numpy as np
import pytest

from coupler.scene import scene_from_dict
from potential_flow.model import PotentialFlowModel
from potential_flow.waves import make_wave

H, T, H0, H1 = 0.01, 2.0, 1.0, 0.4


def group_velocity(w) -> float:
    kh = w.k * w.depth
    return 0.5 * (1.0 + 2.0 * kh / np.sinh(2.0 * kh)) * w.c


@lru_cache(maxsize=None)
def _shelf_run(slope: float, ppw: float = 24.0, periods: int = 20, window: int = 8):
    """(x, complex first-harmonic amplitude Z(x) over the last ``window`` periods, the
    breakpoints) of the shelf flume with a 1:``slope`` bed."""
    w0 = make_wave("airy", H, H0, period=T)
    w1 = make_wave("airy", H, H1, period=T)
    L0, L1 = w0.length, w1.length
    x_up = 3.5 * L0                       # 2 L generation zone, then 1.5 L of flat bed
    run = (H0 - H1) * slope
    x_shelf, x_down = x_up + run, x_up + run + 2.0 * L1
    x_back = x_down + run
    length = x_back + 1.5 * L0 + 2.0 * L0   # 1.5 L of flat bed, then the 2 L absorption zone
    scene = scene_from_dict({
        "run": {"duration": periods * T},
        "wave": {"theory": "airy", "height": H, "period": T, "depth": H0},
        "bathymetry": {"x": [0.0, x_up, x_shelf, x_down, x_back, length],
                       "h": [H0, H0, H1, H1, H0, H0]},
        "farfield": {"boundary": "relaxation", "points_per_wavelength": ppw, "courant": 0.5,
                     "length": length}})
    m = PotentialFlowModel.from_scene(scene)
    n = int(round(T / m.dt))
    m.dt = T / n
    ts, E = [], []
    for i in range(periods * n):
        m.time_step()
        if i >= (periods - window) * n:
            ts.append(m.time)
            E.append(m.eta.copy())
    ts, E = np.array(ts), np.array(E)
    om = 2.0 * np.pi / T
    c = np.linalg.lstsq(np.column_stack([np.ones_like(ts), np.cos(om * ts), np.sin(om * ts)]), E, rcond=None)[0]
    return m.x, c[1] + 1j * c[2], (w0, w1, x_up, x_shelf, x_down, x_back)


def _incident(x, Z, lo, hi, k):
    """Incident complex amplitude of Z = I exp(ikx) + R exp(-ikx) fitted on [lo, hi]."""
    s = (x >= lo) & (x <= hi)
    M = np.column_stack([np.exp(1j * k * x[s]), np.exp(-1j * k * x[s])])
    (inc, ref), *_ = np.linalg.lstsq(M, Z[s], rcond=None)
    return inc, ref


def _wavenumber(x, Z, lo, hi):
    s = (x >= lo) & (x <= hi)
    return abs(np.polyfit(x[s], np.unwrap(np.angle(Z[s])), 1)[0])


@pytest.mark.parametrize("slope", [20.0, 10.0])
def test_wave_shoals_onto_a_shelf_as_energy_flux_conservation_says(slope):
    x, Z, (w0, w1, x_up, x_shelf, x_down, x_back) = _shelf_run(slope)
    L0, L1 = w0.length, w1.length
    a0, _ = _incident(x, Z, 2.25 * L0, x_up - 0.25 * L0, w0.k)
    a1, r1 = _incident(x, Z, x_shelf + 0.25 * L1, x_down - 0.25 * L1, w1.k)
    Ks = np.sqrt(group_velocity(w0) / group_velocity(w1))
    assert abs(abs(a0) / (0.5 * H) - 1.0) < 0.01          # the generation zone's wave
    assert abs(abs(a1) / abs(a0) / Ks - 1.0) < 0.005, (abs(a1) / abs(a0), Ks)
    assert abs(r1 / a1) < 0.03
    k1 = _wavenumber(x, Z, x_shelf + 0.25 * L1, x_down - 0.25 * L1)
    assert abs(k1 / w1.k - 1.0) < 0.003, (k1, w1.k)


def test_wave_comes_back_to_its_height_behind_the_shelf():
    """Over the steeper (1:10) shelf the whole wave has passed the back slope within the
    window; the flux it carries back over h0 is the incident one less what the two slopes
    reflect."""
    x, Z, (w0, w1, x_up, x_shelf, x_down, x_back) = _shelf_run(10.0)
    L0 = w0.length
    a0, _ = _incident(x, Z, 2.25 * L0, x_up - 0.25 * L0, w0.k)
    a2, _ = _incident(x, Z, x_back + 0.25 * L0, x_back + 1.25 * L0, w0.k)
    assert abs(abs(a2) / abs(a0) - 1.0) < 0.02, abs(a2) / abs(a0)
