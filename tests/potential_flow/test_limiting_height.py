"""The highest steady wave (Fenton's 1990 fit to Williams 1981) against independent limits:
Michell's deep-water steepness, the highest solitary wave, and where raschii's own
stream-function solver stops converging."""
import math

import pytest

from potential_flow.waves import breaking_height, limiting_height


def test_deep_water_limit_is_michells_steepness():
    # Michell (1893) / Schwartz (1974): H/L = 0.1412 for the highest deep-water wave
    assert limiting_height(1.0, 0.05) / 0.05 == pytest.approx(0.1412, rel=2e-3)


def test_long_wave_limit_is_the_highest_solitary_wave():
    # Hunter & Vanden-Broeck (1983), Williams (1981): H/h = 0.8332 for the highest solitary wave
    assert limiting_height(1.0, 1e4) == pytest.approx(0.8332, rel=2e-3)
    assert math.isfinite(limiting_height(1.0, 1e300))


def test_miche_rule_lies_above_it_at_intermediate_depth():
    assert breaking_height(1.0, 2 * math.pi) / limiting_height(1.0, 2 * math.pi) == pytest.approx(
        1.0775, abs=1e-3)


# 10 s each on a slow machine: kh = 1 (the stream-function cases' depth) in CI, the others slow
@pytest.mark.parametrize("length", [pytest.param(math.pi, marks=pytest.mark.slow), 2 * math.pi,
                                    pytest.param(4 * math.pi, marks=pytest.mark.slow)])
def test_raschii_converges_below_and_fails_above(length):
    """raschii's Fenton solver (N = 40) solves 95 % of the limit and fails at 101 %: the
    fit is where the stream-function solutions end."""
    import raschii
    from raschii.common import NonConvergenceError

    H = limiting_height(1.0, length)
    w = raschii.FentonWave(height=0.95 * H, depth=1.0, length=length, N=40)
    assert w.c > 0
    with pytest.raises((NonConvergenceError, OverflowError)):
        raschii.FentonWave(height=1.01 * H, depth=1.0, length=length, N=40)
