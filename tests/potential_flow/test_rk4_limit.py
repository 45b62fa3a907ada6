"""The scene's RK4 rule (``coupler.scene_rules._rk4_steps_the_shortest_wave``) against the
model itself: the bound omega_N dt <= 2 sqrt(2) from linear theory of the grid's shortest wave
must not accept a step that blows up, and should not be far below the one that does.

Reference: RK4's stability interval on the imaginary axis, |lambda dt| <= 2 sqrt(2), with the
eigenvalues +-i omega(k) of the linearised free-surface equations; measured on
``farfield_stokes2`` (session 30): 0.30 s ran 40 s, 0.35 s stopped at 14 s, the bound is 0.291 s.
"""
from pathlib import Path

import pytest

from coupler.cost import farfield_cost
from coupler.scene import load_scene
from coupler.scene_rules import RK4_IMAGINARY_LIMIT, nyquist_frequency
from potential_flow.errors import InstabilityError
from potential_flow.model import PotentialFlowModel

SCENE = Path(__file__).resolve().parents[2] / "configs" / "farfield_stokes2.toml"


def _bound(scene):
    return RK4_IMAGINARY_LIMIT / nyquist_frequency(scene, farfield_cost(scene)["dx"])


def _runs(dt, duration=40.0):
    scene = load_scene(SCENE, ["run.output_interval=0.01"])
    model = PotentialFlowModel.from_scene(scene)
    try:
        while model.time < duration:
            model.time_step(dt)
    except InstabilityError:
        return False
    return True


def test_the_bound_is_stable_and_twenty_percent_past_it_is_not():
    scene = load_scene(SCENE, [])
    dt = _bound(scene)
    assert dt == pytest.approx(0.291, abs=0.001)       # omega_N = 9.72 1/s at dx = L / 16, h = 1 m
    assert _runs(dt)
    assert not _runs(1.2 * dt)


def test_the_scene_refuses_a_step_past_the_bound():
    from coupler.schema import SceneError

    dt = _bound(load_scene(SCENE, []))
    load_scene(SCENE, [f"farfield.dt={dt * 0.999!r}", "run.output_interval=1.0"])
    with pytest.raises(SceneError) as err:
        load_scene(SCENE, [f"farfield.dt={dt * 1.01!r}", "run.output_interval=1.0"])
    assert err.value.key == "farfield.dt"


def test_time_step_error_on_a_free_wave_is_rk4s_amplification_factor():
    """A linear wave in a periodic domain at 8 steps a period (Courant 2, 16 ppw) over 10
    periods: the model keeps |R|^80 of its amplitude and lags by 80 (arg R + omega dt), with R
    RK4's truncated exponential at -i omega dt (here from the polynomial itself). Measured at
    kh = 1.2 (session 31): 0.88605 against 0.88646 and 8.91 against 9.01 deg late (RK4 turns the
    wave by less than omega dt a step); the FD and Laplace
    errors at 16 ppw, order 6 are 1e-4 of the phase speed. ``check`` quotes this factor
    (time_step_advice), which the same scene must draw."""
    import math

    import numpy as np

    from coupler.build import time_step_advice
    from coupler.scene import scene_from_dict

    scene = scene_from_dict({"run": {"duration": 20.0, "output_interval": 1.0},
                             "wave": {"theory": "airy", "height": 0.01, "period": 2.0, "depth": 1.0},
                             "farfield": {"boundary": "periodic", "initial": "wave", "courant": 2.0}})
    m = PotentialFlowModel.from_scene(scene)
    n = 8
    m.dt = m.target.period / n
    for _ in range(10 * n):
        m.time_step()
    mode = lambda eta: np.sum(eta * np.exp(-1j * m.target.k * m.x))   # noqa: E731
    ratio = mode(m.eta) / mode(m.target.eta(m.x, 0.0))
    z = -2j * math.pi / n
    R = 1 + z + z ** 2 / 2 + z ** 3 / 6 + z ** 4 / 24
    assert abs(abs(ratio) / abs(R) ** (10 * n) - 1) < 0.002
    lag = math.degrees(10 * n * (np.angle(R) + 2 * math.pi / n))
    assert abs(abs(math.degrees(np.angle(ratio))) - lag) < 0.3 and lag > 8.0
    line, = time_step_advice(scene)
    assert "farfield.courant = 2" in line and "RK4 damps the wave by 1.2 %" in line


def test_shipped_far_fields_get_no_time_step_advice():
    from coupler.build import time_step_advice

    root = SCENE.parent
    for name in ("farfield_stokes2", "coupled_stokes2", "dingemans_bar", "farfield_streamfunction"):
        assert time_step_advice(load_scene(root / f"{name}.toml")) == [], name
