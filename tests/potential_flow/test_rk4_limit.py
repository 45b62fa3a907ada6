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
