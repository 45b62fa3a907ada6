"""The time loop lands on every output time, whatever the stop time (coupler.simulation)."""
from __future__ import annotations

import pytest

from coupler.schedules import TimeInterval
from coupler.simulation import Simulation


class FixedStep:
    """A model stepping dt (or less, when the loop asks) from t = 0."""

    def __init__(self, dt: float):
        self.dt, self.time, self.iteration, self.steps = dt, 0.0, 0, []

    def advance(self, dt_max: float) -> float:
        dt = min(self.dt, dt_max)
        self.time += dt
        self.iteration += 1
        self.steps.append(dt)
        return dt

    def final_summary(self, *args) -> str:
        return ""


def _run(dt: float, stop: float, interval: float = 0.05):
    m, written = FixedStep(dt), []
    Simulation(m, stop, writers=[(TimeInterval(interval), lambda mm: written.append(mm.time))],
               progress=False).run()
    return m, written


@pytest.mark.parametrize("stop", [0.2, 40.0, 100.0])
@pytest.mark.parametrize("short", [6e-8, 3e-8])
def test_outputs_land_on_their_times_when_a_step_ends_just_short_of_one(stop, short):
    """A natural step ending 3e-8 or 6e-8 s short of an output time: beyond the schedule's
    tolerance (1e-9 s), inside the stop time's margin (1e-9 stop) for stop = 100 (6e-8 and
    3e-8) and 40 (3e-8). The loop must still land on the output time."""
    m, written = _run(0.05 - short, stop)
    assert written[:5] == pytest.approx([0.0, 0.05, 0.1, 0.15, 0.2], abs=1e-12)
    # the run ends within the stop time's margin, 1e-9 stop, with the last output there
    assert abs(written[-1] - stop) <= 1e-9 * stop and len(written) == round(stop / 0.05) + 1


def test_the_step_sequence_does_not_depend_on_the_stop_time():
    a, _ = _run(0.05 - 6e-8, 0.2)
    c, _ = _run(0.05 - 6e-8, 100.0)
    assert c.steps[:len(a.steps)] == a.steps
