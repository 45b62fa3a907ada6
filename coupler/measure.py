"""``wavecouple check --measure``: time a few real steps of the scene's models on this machine.

``check``'s wall-time estimate (:mod:`coupler.cost`) divides the scene's work by
throughput constants calibrated on one machine; on a slower one it can be several times
low (docs/performance.md: 5.6-6.6x for the SPH on a 2.0 GHz VM). The probe here builds
the models the run builds, steps each for a short budget after two warm-up steps (numba's
kernels load, or compile on a first run, in those), times three calls of each output writer,
and scales both to the run::

    wall ~ build + steps x median(step) + sum over writers of calls x median(call)

The SPH probe starts from the scene's initial state, whose step costs what a later one does:
the step of ``stokes2_intermediate`` at dp 0.04 took 31.5 ms at rest and 29.7 ms at t = 4 s
(median of 40, 2 threads), and the main job's SPH ran 61 379 estimated steps (62 087 taken) in
1840 s, 29.6 ms a step. A far field that starts from rest is filled with its wave first
(:func:`fill_with_wave`).

The machine's own noise bounds what a probe of seconds can promise: on the 2-core VM of
sessions 20-25 the median step of ``dingemans_bar`` over successive 200-step windows of one
run went from 6.8 to 16.8 ms and back, and the same probe repeated a minute apart read 3.7 and
5.5 ms on ``farfield_stokes2``. ``benchmarks/check_estimates.py`` compares the probe with the
runs (``probe_ratio``).

The probe's output files go to a scratch folder that is removed afterwards. The SPH inlet is
fed from the scene's wave through raschii (an analytic source) whatever the scene's transport,
except for a kinematics file, which is read as the run reads it: the far field is timed on its
own, and each part's cost is that of its own steps.
"""
from __future__ import annotations

import contextlib
import math
import statistics
import tempfile
import time
from pathlib import Path

#: steps run before the timing (numba loading or compiling its kernels, first allocations)
WARMUP_STEPS = 2
#: at least this many timed steps (or the run's own count, where smaller), whatever the budget
MIN_STEPS = 5
#: seconds of timed stepping per part, beyond MIN_STEPS
BUDGET_S = 2.0


def time_steps(step, run_steps: int, budget_s: float = BUDGET_S, min_steps: int = MIN_STEPS) -> dict:
    """Call ``step()`` WARMUP_STEPS times, then until ``budget_s`` has passed and at least
    ``min_steps`` were timed, never more than ``run_steps`` in all. Returns the warm-up's
    seconds, the timed steps' count and their median and mean seconds."""
    warm = min(WARMUP_STEPS, max(run_steps - 1, 0))
    t0 = time.perf_counter()
    for _ in range(warm):
        step()
    warmup_s = time.perf_counter() - t0
    left = max(run_steps - warm, 1)
    times: list[float] = []
    start = time.perf_counter()
    while len(times) < left and (len(times) < min_steps or time.perf_counter() - start < budget_s):
        a = time.perf_counter()
        step()
        times.append(time.perf_counter() - a)
    return dict(warmup_steps=warm, warmup_s=warmup_s, steps_timed=len(times),
                step_s=statistics.median(times), mean_step_s=statistics.fmean(times))


def time_writers(writers, model, span_s: float, repeat: int = 3) -> dict:
    """Call each output writer (schedule, f(model, t)) ``repeat`` times at the model's time and
    scale its median call by the calls a run over ``span_s`` seconds makes (one at the start, one
    every ``schedule.interval``). A call computes its values (gauges, kinematics at columns,
    snapshots) and buffers or writes them; NetCDF records reach the file in batches
    (``coupler.output.netcdf``), whose writes are not timed here."""
    total, calls = 0.0, 0
    for sched, fn in writers:
        times = []
        for _ in range(repeat):
            a = time.perf_counter()
            fn(model, model.time)
            times.append(time.perf_counter() - a)
        n = math.floor(span_s / sched.interval + 1e-9) + 1
        total += n * statistics.median(times)
        calls += n
    return dict(outputs_s=total, output_calls=calls)


def _scaled(probe: dict, build_s: float, steps: int, outputs: dict) -> dict:
    return probe | outputs | dict(build_s=build_s, steps=steps,
                                  wall_s=build_s + steps * probe["step_s"] + outputs["outputs_s"])


@contextlib.contextmanager
def _scratch():
    """A scratch folder for the probe's output files, removed afterwards (their pending records
    are written first, so that no later flush writes into a removed folder)."""
    from coupler.output.netcdf import flush_all

    with tempfile.TemporaryDirectory(prefix="wavecouple-measure-") as tmp:
        try:
            yield Path(tmp)
        finally:
            flush_all()


def fill_with_wave(model, ramp_periods: float) -> None:
    """Put the target wave on the whole far field and move its clock past the ramp: a probe from
    rest would time the Laplace solves of a still tank, which GMRES meets in fewer iterations
    (its relative tolerance meets an absolute one). On ``dingemans_bar`` the probe's solves took
    1.5 iterations from rest and 2.1 from the filled tank; the whole run averages 2.7, as the wave
    shoals over the bar."""
    import numpy as np

    model.eta = np.asarray(model.target.eta(model.x, 0.0), float).copy()
    model.phi_s = np.asarray(model.target.model_surface_potential(model.x, 0.0), float).copy()
    model.time = ramp_periods * model.target.period


def measure_farfield(scene, steps: int, budget_s: float = BUDGET_S) -> dict:
    """Build the far field as the run does (``farfield_step`` aligns dt), with its output
    files in a scratch folder, and time its RK4 steps and its writers."""
    from coupler.farfield_run import FarfieldDriver

    with _scratch() as tmp:
        t0 = time.perf_counter()
        from coupler.coupled import build_farfield_for_coupling

        model, writers = build_farfield_for_coupling(scene, tmp)
        build_s = time.perf_counter() - t0
        if scene.farfield.initial == "rest":
            fill_with_wave(model, scene.farfield.ramp_periods)
        probe = time_steps(model.time_step, steps, budget_s)
        outputs = time_writers(writers, FarfieldDriver(model), scene.run.duration)
    return _scaled(probe, build_s, steps, outputs)


def _probe_source(scene, farfield_dt: float | None):
    """The kinematics source of the probe's inlet: the kinematics file where the scene reads one,
    else the scene's wave through raschii, ramped in as an analytic-source run ramps it, with
    frames as often as the far field's (``farfield_dt``) would come."""
    from coupler.coupled import analytic_source, interface_grid_for, make_source

    grid = interface_grid_for(scene)
    if scene.coupling is not None and scene.coupling.transport == "file":
        return make_source(scene, None, grid)
    return analytic_source(scene, grid, farfield_dt)


def measure_sph(scene, steps: int, threads: int, span_s: float, budget_s: float = BUDGET_S,
                farfield_dt: float | None = None) -> dict:
    """Build the SPH model as the run does (a flume with its inlet, or a tank), with its output
    files in a scratch folder, and time its steps on ``threads`` numba threads (the run's,
    :func:`coupler.cost.run_threads`) and its writers over the ``span_s`` seconds it runs.
    ``farfield_dt``: the far field's step (``coupler.cost.farfield_cost``), which sets how often
    a far field hands the inlet a frame."""
    import numba

    from coupler.sph_run import SPHDriver, sph_outputs

    before = numba.get_num_threads()
    numba.set_num_threads(threads)
    try:
        with _scratch() as tmp, contextlib.ExitStack() as stack:
            t0 = time.perf_counter()
            target = None
            if scene.sph.inlet != "none":
                from coupler.coupled import attach_inlet
                from sph.inlets import build_flume

                model = build_flume(scene.sph)
                source = _probe_source(scene, farfield_dt)
                if hasattr(source, "close"):   # a kinematics file
                    stack.callback(source.close)
                target, _, _ = attach_inlet(scene, model, None, source=source)
            else:
                from sph.model import SPHModel

                model = SPHModel.from_scene(scene)
            driver = SPHDriver(model)
            writers, _ = sph_outputs(driver, scene, tmp, target)
            build_s = time.perf_counter() - t0
            probe = time_steps(model.step, steps, budget_s)
            outputs = time_writers(writers, driver, span_s)
    finally:
        numba.set_num_threads(before)
    return _scaled(probe, build_s, steps, outputs) | dict(threads=threads, particles=int(model.particles.n))


def whole_job_s(scene, farfield: dict | None, sph: dict | None) -> tuple[float, str]:
    """The job's wall time from the parts' measured ones, and how they combine: two MPI ranks
    step side by side ("max": the slower one sets the pace), one process steps one part after
    the other ("sum"); "one" where a single part was measured."""
    parts = [p["wall_s"] for p in (farfield, sph) if p is not None]
    if len(parts) == 1:
        return parts[0], "one"
    if scene.coupling is not None and scene.coupling.transport == "mpi":
        return max(parts), "max"
    return math.fsum(parts), "sum"
