"""Cost model for ``wavecouple check``: grid points, particles, steps, wall time, memory.

The throughput constants are calibrated on this project's benchmarks
(``benchmarks/farfield_tradeoff.py``, ``benchmarks/sph_throughput.py``) on a
2-core machine; they are estimates, quoted with a factor-of-two uncertainty on that machine. They
do not measure the machine they run on (a slower one took 5.6-6.6x the SPH estimates, docs/performance.md): ``wavecouple check --measure`` times the scene's own steps there
(:mod:`coupler.measure`).
"""
from __future__ import annotations

import math

# Far field: wall = start-up + steps (per-step overhead + points / rate), one core. Until
# 2026-12-16 a single rate of 1.3e5 point-steps/s (2026-12-14, before the compiled GMRES), which
# put the Dingemans bar at 44 s for an 11-12 s run. Measured 2026-12-16 (benchmarks/check_estimates.py
# prints the comparison): a whole `wavecouple run` of a 0.2 s scene takes 2.2-2.7 s (imports with
# the numba cache 1.5 s, raschii, the LU factors, the output files); finite differences step in
# 0.38 / 0.68 / 1.64 / 2.84 ms at 144 / 576 / 2304 / 4608 points (periodic, Courant 0.5), 1.95 ms
# on farfield_streamfunction (1161 points, 6.4 GMRES iterations) and 5.9 ms on dingemans_bar
# (3474 points, with its outputs); Fourier x-derivatives (Python-level GMRES, FFTs) 1.9 / 1.7 /
# 3.1 / 6.5 ms at the same periodic sizes.
# scipy.signal then became a lazy import (~0.8 s of import; in alternating pairs the whole process
# of farfield_streamfunction fell from a median 3.39 to 3.08 s on a busy machine), and a rerun of
# benchmarks/check_estimates.py on a quieter machine measured 2.44 / 2.17 / 10.3 / 3.75 s: hence
# 1.5 s of start-up and 1.1 ms a step for the Fourier path.
# Refitted the same day, once check counted the steps the run takes (a Courant step shortened
# to land on the output frames: dingemans_bar 2600 steps, not 1639; farfield_stokes2 800, not
# 640): the fit above had absorbed the missing steps into the per-point rate. Whole processes,
# median of 5 (benchmarks/check_estimates.py): farfield_stokes2 2.52 s (800 x 873), dingemans_bar
# 10.8 s (2600 x 3474), farfield_streamfunction 3.5 s on a busy machine (2.4 s quiet; 641 x
# 1161, 6.4 GMRES iterations a solve against 2.7-3.8 in the other two); its time stepping alone,
# from run_info.json: 3.8 / 1.8 / 2.4-3.2 ms a step.
FARFIELD_START_S = 1.5
FARFIELD_STEP_OVERHEAD_S = {"fd": 0.5e-3, "spectral": 1.1e-3}
FARFIELD_POINT_STEPS_PER_S = {"fd": 1.0e6, "spectral": 9.0e5}
# particle-interactions per second of the SPH solver at coefh 1, float64, 2 threads (a
# Verlet step is one interaction, a symplectic step two; neighbour_factor scales to other
# coefh). Until 2026-12-14: 1.1e7 (11.75e6 on the dam break, Verlet, DBC; 10.5e6 on
# coupled_stokes2). Session 10 (adaptive skin, branch-free ghost densities): stokes2_intermediate
# at dp 0.04, zero_mass_flux frame, 100 s, symplectic float64, 2 threads alone, took 1606 s where
# 1.1e7 gave 1956 s: 1.1e7 x 1956 / 1606 = 1.34e7.
# 2026-12-16, benchmarks/check_estimates.py --sph (2 threads, the SPH loop's own wall time): with
# 1.34e7 the estimate was 0.75 / 0.86 / 0.95 of the measured 18.3 / 27.6 / 25.1 s (median of 3) on
# the dam break (0.3 s), stokes2_intermediate at dp 0.04 and coupled_stokes2 (1.5 s each), and 265 s
# against 286-399 s (median 327 s) of SPH in seven runs of the main job; 1.34e7 x 0.85 = 1.15e7.
# A second set of three half an hour later ran 20-40 % slower (20.3 / 36.3 / 35.5 s); over all six
# runs 1.15e7 gives 0.86 / 0.93 / 0.96 of the medians.
SPH_PARTICLE_INTERACTIONS_PER_S = 1.15e7
# the threads the rate above was measured on; other thread counts scale it linearly (one
# thread measured about 2x the 2-thread time, docs review 2026-12-16; more than 2 is untested)
SPH_CALIBRATION_THREADS = 2
# first run on a machine, numba's cache empty (2026-12-16, NUMBA_CACHE_DIR emptied): a 0.1 s
# coupled_stokes2 at dp 0.05 took 32.6 s cold against 3.7 s warm, farfield_streamfunction
# 6.0 s against 2.9 s; the dam break 40.6 against 11.2 s (docs review)
COMPILE_S = {"potential_flow": 3.0, "sph": 30.0}
# float32 pair arithmetic (sph.float32): 69.6 / 52.6 s = 1.32x on the dam break, 1.10x on
# coupled_stokes2 (where mDBC, the inlet and the far field take a larger share), 1.28x on
# stokes2_intermediate at dp 0.02 (32.2 / 25.1 s, 0.3 s, 2 threads, 2026-12-15)
SPH_FLOAT32_SPEEDUP = 1.2
INTERACTIONS_PER_STEP = {"verlet": 1, "symplectic": 2}
# A Verlet step does one interaction but the same per-step work besides (mDBC ghost
# densities, the inlet's kinematics and mirrored densities, sort checks, outputs). On
# stokes2_intermediate at dp 0.02 (46,515 particles, 2 threads, 0.3 s, 2026-12-15) a symplectic step
# took 1.64x a Verlet one (32.2 / 19.6 s), not 2x: with mDBC or an inlet a Verlet step counts
# as 2 / 1.64 = 1.22 interactions. The dam break (DBC, no inlet) calibrated the 1.
VERLET_STEP_WITH_OVERHEAD = 1.22
# resident memory of a `wavecouple run` process beside its grid or particles (Python,
# numpy/scipy, numba with its loaded kernels, xarray, h5py), measured 2026-12-16: a 0.05 s dam
# break peaks at 215 MB, farfield_streamfunction at 231 MB, dingemans_bar at 250 MB
PROCESS_BASE_MB = 220.0
# far field per grid point (operator pattern and weights, LU factors, Krylov basis, RK stages):
# building the model and 5 steps added 52.9 MB for 1161 points and 68.5 MB for 3474, of which a
# fixed part is numba loading its kernels; the difference is 6.7 kB per point (2026-12-16; until
# then 2500 B, which read 3 MB for farfield_streamfunction)
FARFIELD_BYTES_PER_POINT = 6700.0
# SPH per particle: the dam break built and stepped 20 times added 63.9 MB at 6,518 particles and
# 71.9 MB at 23,018 (a fixed part being numba's kernels): 485 B per particle (2026-12-16; was 400)
SPH_BYTES_PER_PARTICLE = 500.0
# Larger flumes run slower per particle-step (memory traffic). Until 2026-12-14 the exponent was
# 0.2, fitted to three runs on a partly shared machine (22 s per simulated second at 12,830
# particles, 191 s at 46,515, 1,014 s at 108,975). Session 10, both runs alone on 2 threads: the
# dp 0.04 run above (12,830) and Inlet UW at dp 0.01 (104,775 particles, 9.6 m tank, 10 s, Verlet +
# float32: 2846 s). With 1.34e7 the exponent that fits the second is 0.034: in these runs, nearly no
# size penalty is left. Checked against a third run (H/dp 6, see docs/performance.md).
SPH_SIZE_REFERENCE = 12830
SPH_SIZE_EXPONENT = 0.034


def interactions_per_step(sph) -> float:
    """Interaction-equivalents of one step of ``sph.integrator`` (see VERLET_STEP_WITH_OVERHEAD)."""
    if sph.integrator == "verlet" and (sph.boundary == "mdbc" or sph.inlet != "none"):
        return VERLET_STEP_WITH_OVERHEAD
    return float(INTERACTIONS_PER_STEP[sph.integrator])


def farfield_wall_s(points: int, steps: int, x_derivatives: str = "fd") -> float:
    """Expected wall time of a far-field run: start-up plus steps x (overhead + points / rate)."""
    return FARFIELD_START_S + steps * (FARFIELD_STEP_OVERHEAD_S[x_derivatives]
                                       + points / FARFIELD_POINT_STEPS_PER_S[x_derivatives])


def farfield_cost(scene) -> dict:
    """Grid, step and cost of the scene's far field, laid out as ``PotentialFlowModel.from_scene``
    and ``SigmaGrid.build`` lay it out, with the step the run takes (``farfield_step``)."""
    from coupler.schedules import farfield_step
    from potential_flow.waves import linear_phase_speed, scene_wave

    lay = scene.farfield_layout()
    ff = scene.farfield
    periodic = ff.boundary == "periodic"
    target = scene_wave(scene.wave, not periodic)
    length = target.length if periodic and ff.length is None else lay["length"]
    nx = max(4, int(round(length / (target.length / ff.points_per_wavelength))))
    if not periodic:
        nx += 1
    dx = length / (nx if periodic else nx - 1)
    c = linear_phase_speed(scene.wave.gravity, target.k, scene.wave.depth)   # as the model's
    dt = farfield_step(scene, ff.courant * dx / c)
    steps = math.ceil(scene.run.duration / dt - 1e-9)
    points = nx * ff.nz
    return dict(nx=nx, nz=ff.nz, dx=dx, dt=dt, c=c, steps=steps, points=points,
                wall_s=farfield_wall_s(points, steps, ff.x_derivatives),
                memory_mb=points * FARFIELD_BYTES_PER_POINT / 1e6)


def sph_particle_counts(sph) -> dict:
    """Particles by type, counted as ``sph.geometry`` (tanks) and ``sph.inlet_geometry``
    (flumes) lay them out, without building them (those modules load numba).
    tests/coupler/test_cost.py compares the counts with built models."""
    dp = sph.dp
    layers = sph.boundary_layers or math.ceil(sph.support / dp - 1e-9)
    n_depth = round(sph.water_depth / dp)
    wall = layers * (layers + math.ceil(sph.tank_height / dp - 1e-9))   # one side wall, corner included
    n_buffer = 0
    if sph.inlet == "none":
        if sph.column_width is not None:
            n_fluid = round(sph.column_width / dp) * round(sph.column_height / dp)
        else:
            n_fluid = round(sph.tank_length / dp) * n_depth
        n_bound = 2 * wall + layers * round(sph.tank_length / dp)
    else:
        cols = max(round(sph.resolved_buffer_width / dp), math.ceil(sph.support / dp - 1e-9))
        if sph.inlet == "inout_u_plus":   # outlet buffer instead of a damping zone and right wall
            nx = round((sph.tank_length - max(sph.damping_length, cols * dp)) / dp)
            n_buffer = 2 * cols * n_depth
            n_bound = layers * (nx + 4 * cols)
        else:
            nx = round(sph.tank_length / dp)
            n_buffer = cols * n_depth
            n_bound = layers * (nx + 2 * cols) + wall
        n_fluid = nx * n_depth
    return dict(fluid=n_fluid, boundary=n_bound, buffer=n_buffer, total=n_fluid + n_bound + n_buffer)


def neighbour_factor(sph) -> float:
    """Cost of an interaction relative to the calibration (coefh = 1): the neighbour count
    grows like the support area, (coefh)^2 (x 2.25 at coefh 1.5; the dt grows like h, so a
    simulated second costs about coefh times more)."""
    return sph.coefh ** 2


def estimated_sph_start(scene) -> float:
    """When an SPH subdomain that waits for the far field's wave (``coupling.arrival_threshold``)
    should start: half the far-field ramp plus the travel from the generation zone's end to
    the inlet at the linear group velocity, c_g = c (1 + 2kh / sinh 2kh) / 2
    (``coupling.sph_start`` where the scene sets it). On
    ``coupled_stokes2`` this gives 3.4 s; the run measured 3.25 s (1 % of H/2 at the
    interface). Zero where the SPH does not wait or the far field's layout is unknown."""
    from coupler.coupled import fixed_sph_start, waits_for_arrival

    if not waits_for_arrival(scene):
        return 0.0
    fixed = fixed_sph_start(scene)
    if fixed is not None:
        return fixed
    t = linear_arrival_time(scene)
    return 0.0 if t is None else min(t, scene.run.duration)


def linear_arrival_time(scene) -> float | None:
    """Half the far-field ramp plus the travel from the generation zone's end to the SPH
    inlet at the linear group velocity (:func:`estimated_sph_start`, not clipped to the run);
    None without a non-periodic far field and an inlet."""
    if scene.farfield is None or scene.farfield.boundary == "periodic" or scene.wave is None:
        return None
    lay = scene.farfield_layout()
    T = scene.wave.period_estimate
    if lay["inlet_x"] is None:
        return None
    return 0.5 * scene.farfield.ramp_periods * T + max(lay["inlet_x"] - lay["generation"], 0.0) \
        / scene_group_velocity(scene)


def scene_group_velocity(scene) -> float:
    """Linear group velocity of the scene's wave at the layout's wavelength and the linear period."""
    from potential_flow.waves import linear_group_velocity

    L, T = scene.farfield_layout()["wavelength"], scene.wave.period_estimate
    return linear_group_velocity(L / T, 2 * math.pi * scene.wave.depth / L)


def run_threads(scene) -> int:
    """The numba threads a run gets: ``run.threads``, at most numba's thread count, which is
    ``NUMBA_NUM_THREADS`` where set, else the cores this process may run on (its affinity
    mask, as numba counts them), without importing numba."""
    import os

    try:
        cores = int(os.environ["NUMBA_NUM_THREADS"])
    except (KeyError, ValueError):
        cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    cores = max(cores, 1)
    return min(scene.run.threads, cores) if scene.run.threads else cores


def numba_cache_present(package: str) -> bool:
    """Whether numba's on-disk cache holds compiled kernels of ``package`` (``sph``,
    ``potential_flow``) that a run in this process would load: fresh against the source and
    built for the CPU features numba compiles for now (:func:`coupler.numba_cache.holds_kernels`;
    the build without gathers, for one, compiles apart from the default one)."""
    from coupler.numba_cache import holds_kernels

    return holds_kernels(package)


def first_run_compile_s(scene) -> float:
    """Seconds of numba compilation a run adds when the cache of a package it builds is
    empty (the first run after an install or an update), from COMPILE_S."""
    parts = (["potential_flow"] if scene.farfield is not None else []) + (["sph"] if scene.sph is not None else [])
    return sum(COMPILE_S[p] for p in parts if not numba_cache_present(p))


def sph_cost(scene) -> dict:
    sph = scene.sph
    counts = sph_particle_counts(sph)
    if sph.column_width is not None:
        hswl = sph.column_height
    else:
        hswl = sph.water_depth
    c0 = sph.coefsound * math.sqrt(sph.gravity * hswl)
    dt = sph.cfl * sph.h / c0
    start = estimated_sph_start(scene)
    steps = math.ceil((scene.run.duration - start) / dt)
    size = max(1.0, counts["total"] / SPH_SIZE_REFERENCE) ** SPH_SIZE_EXPONENT
    threads = run_threads(scene)
    return dict(particles=counts, h=sph.h, c0=c0, dt=dt, start_s=start, steps=steps, threads=threads,
                wall_s=counts["total"] * steps * interactions_per_step(sph) * neighbour_factor(sph)
                * size * SPH_CALIBRATION_THREADS / threads
                / (SPH_PARTICLE_INTERACTIONS_PER_S * (SPH_FLOAT32_SPEEDUP if sph.float32 else 1.0)),
                memory_mb=counts["total"] * SPH_BYTES_PER_PARTICLE / 1e6)


def physical_memory_mb() -> float | None:
    """This machine's physical memory in MB (None where the OS does not say)."""
    import os

    try:
        return os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE") / 1e6
    except (ValueError, OSError, AttributeError):
        return None


def memory_refusal(scene, available_mb: float | None = None):
    """A :class:`~coupler.schema.SceneError` when the scene's memory estimate (what
    ``wavecouple check`` prints) exceeds the machine's physical memory, naming the key that
    sizes the larger model; None when it fits (or the memory is unknown). The run refuses it
    before any work instead of dying in an allocation."""
    from coupler.schema import SceneError

    available_mb = physical_memory_mb() if available_mb is None else available_mb
    if available_mb is None:
        return None
    parts = []
    if scene.farfield is not None:
        lay = scene.farfield_layout()
        ff = scene.farfield
        # the larger of the two factors of nx = (length / L) x points_per_wavelength names the key
        if lay["length"] / lay["wavelength"] < ff.points_per_wavelength:
            key = "farfield.points_per_wavelength"
        else:
            from coupler.scene import length_key

            key = length_key(scene, with_wavelength=False)
        what = (f"the far field ({lay['length']:.4g} m long, {ff.points_per_wavelength:g} points per "
                f"wavelength, nz = {ff.nz})")
        parts.append((farfield_cost(scene)["memory_mb"], key, what))
    if scene.sph is not None:
        counts = sph_particle_counts(scene.sph)
        # boundary layers asked for beyond what the kernel needs can outweigh the water
        key = ("sph.boundary_layers" if scene.sph.boundary_layers and 2 * counts["boundary"] > counts["total"]
               else "sph.dp")
        parts.append((sph_cost(scene)["memory_mb"], key, "the SPH particles"))
    if not parts:
        return None
    need = sum(p[0] for p in parts) + PROCESS_BASE_MB
    if need <= available_mb:
        return None
    from coupler.scene import key_value

    mb, key, what = max(parts)
    return SceneError(key, key_value(scene, key), f"a scene that fits in this machine's {available_mb:,.0f} MB of memory: it "
                                  f"needs about {need:,.0f} MB, {mb:,.0f} MB of it for {what}")
