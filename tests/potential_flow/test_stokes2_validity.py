"""Where 2nd-order Stokes theory stops describing a wave: its profile against the 5th-order
one (potential_flow.waves.stokes2_truncation), checked against the fully nonlinear
stream-function wave (raschii Fenton, an independent solution)."""
import numpy as np
import pytest

from potential_flow.waves import make_wave, stokes2_truncation


@pytest.mark.parametrize("height", [0.2, 0.4])
def test_the_truncation_estimate_matches_the_fully_nonlinear_wave(height):
    """h = 1 m, T = 2 s: max |eta_2 - eta_Fenton| / H against max |eta_2 - eta_5| / H."""
    second = make_wave("stokes2", height, 1.0, period=2.0)
    fenton = make_wave("fenton", height, 1.0, period=2.0, order=30)
    phase = np.linspace(0.0, 1.0, 400, endpoint=False)
    exact = np.abs(second.eta(phase * second.length, 0.0) - fenton.eta(phase * fenton.length, 0.0)).max() / height
    assert exact > 0.01   # a wave where 2nd order is visibly off
    assert abs(stokes2_truncation(height, 1.0, period=2.0) - exact) < 0.1 * exact


def test_a_stokes2_wave_too_steep_for_its_theory_is_refused_and_a_milder_one_advised():
    """The user review's wave: H = 0.6 m on h = 1 m, T = 2 s (97 % of the highest wave) passed
    the Ursell test (21 <= 26) as 2nd-order Stokes."""
    from coupler.build import advice
    from coupler.scene import scene_from_dict
    from coupler.schema import SceneError

    def scene(height):
        return scene_from_dict({"run": {"duration": 10.0},
                                "wave": {"theory": "stokes2", "height": height, "period": 2.0, "depth": 1.0},
                                "farfield": {}})

    for height in (0.5, 0.6):
        with pytest.raises(SceneError) as info:
            scene(height)
        assert info.value.key == "wave.theory" and "'stokes5' or 'fenton'" in str(info.value)
    assert any("5th-order" in line for line in advice(scene(0.4)))
    assert not any("5th-order" in line for line in advice(scene(0.08)))
    scene_from_dict({"run": {"duration": 10.0},   # the same wave in a theory that holds it
                     "wave": {"theory": "stokes5", "height": 0.5, "period": 2.0, "depth": 1.0}, "farfield": {}})
