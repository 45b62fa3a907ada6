"""Schedules that decide when a writer or callback runs (Oceananigans style)."""
from __future__ import annotations

import math
import time as _time
from dataclasses import dataclass, field

STAMP_DIGITS = 12


def decimal_time(t: float) -> float:
    """``t`` rounded to :data:`STAMP_DIGITS` significant digits: the double nearest the decimal
    a user would type (0.3, not 0.30000000000000004, the sum of three steps of 0.1), so that
    ``ds.sel(time=0.3)`` finds the record."""
    return float(f"{float(t):.{STAMP_DIGITS}g}")


def step_toward(dt: float, dt_max: float) -> float:
    """The step a fixed-step model takes when at most ``dt_max`` is left to the next
    scheduled time: its own ``dt`` wherever ``dt_max`` equals it up to round-off
    (within 1e-9 dt), else ``dt_max``. A step of dt - 1e-15 would be a different step
    (the far field restarts its solver history on a new dt)."""
    return dt if dt_max >= dt * (1 - 1e-9) else dt_max


def aligned_dt(dt: float, interval: float) -> float:
    """The largest dt <= ``dt`` that divides ``interval`` into whole steps."""
    n = max(1, math.ceil(interval / dt - 1e-9))
    return interval / n


def farfield_step(scene, dt: float) -> float:
    """The far-field step a run takes: a fixed ``farfield.dt`` as given; a Courant step
    ``dt`` shortened to divide the interval its frames are due at (a standalone run: the
    output interval, or the kinematics interval where shorter; beside SPH: the coupling's
    exchange interval where set, else the output interval), so that every frame lands on a
    step. `wavecouple check` and the run both call this."""
    if scene.farfield.dt is not None:
        return float(scene.farfield.dt)
    return aligned_dt(dt, farfield_step_interval(scene)[0])


def farfield_step_interval(scene) -> tuple[float, str]:
    """The interval a Courant far-field step is shortened to divide (:func:`farfield_step`),
    and the key that sets it."""
    interval, key = scene.run.output_interval, "run.output_interval"
    if scene.sph is None:
        k = scene.kinematics
        if k is not None and k.interval is not None and k.interval < interval:
            interval, key = k.interval, "kinematics.interval"
    elif scene.coupling is not None and scene.coupling.exchange_interval is not None:
        interval, key = scene.coupling.exchange_interval, "coupling.exchange_interval"
    return interval, key


@dataclass
class TimeInterval:
    """Fires at t = 0, interval, 2 interval, ...; the loop shortens dt to land on them."""

    interval: float
    _next: int = 0
    last_fired: float = float("-inf")

    @property
    def tol(self) -> float:
        """How far from a schedule time a model time still counts as that time."""
        return 1e-9 * max(self.interval, 1.0)

    def next_time(self) -> float:
        return self._next * self.interval

    def due(self, t: float, iteration: int) -> bool:
        return t >= self.next_time() - self.tol

    def fired(self, t: float) -> None:
        self.last_fired = t
        while self.next_time() <= t + self.tol:
            self._next += 1

    def stamp(self, t: float) -> float:
        """The time a record taken at model time ``t`` is written with: its schedule time
        k * interval where ``t`` is within :attr:`tol` of one (the model's clock is a sum of
        steps, off by round-off: 4.000000000000002 for 4), else ``t`` itself (a record off
        the schedule: a fixed step that overshoots, the SPH's start time, a failed state);
        both as :func:`decimal_time`. Stateless, so a restarted run stamps as the first did."""
        k = round(t / self.interval)
        return decimal_time(k * self.interval if abs(t - k * self.interval) <= self.tol else t)


@dataclass
class IterationInterval:
    every: int

    def next_time(self) -> float:
        return float("inf")

    def due(self, t: float, iteration: int) -> bool:
        return iteration % self.every == 0

    def fired(self, t: float) -> None:
        pass

    def stamp(self, t: float) -> float:
        return decimal_time(t)


@dataclass
class WallTimeInterval:
    seconds: float
    _last: float = field(default_factory=_time.perf_counter)

    def next_time(self) -> float:
        return float("inf")

    def due(self, t: float, iteration: int) -> bool:
        return _time.perf_counter() - self._last >= self.seconds

    def fired(self, t: float) -> None:
        self._last = _time.perf_counter()

    def stamp(self, t: float) -> float:
        return decimal_time(t)
