"""PotentialFlowModel API, kinematics against the exact wave, error handling."""
import math

import numpy as np
import pytest

from coupler.scene import scene_from_dict
from potential_flow.errors import InstabilityError
from potential_flow.model import PotentialFlowModel

from .conftest import periodic_stream_model


def test_from_scene_resolves_grid_and_dt():
    scene = scene_from_dict({"run": {"duration": 1.0},
                             "wave": {"theory": "stokes2", "height": 0.05, "period": 2.0, "depth": 1.0},
                             "farfield": {"points_per_wavelength": 16, "courant": 0.5}})
    m = PotentialFlowModel.from_scene(scene)
    lay = scene.farfield_layout()
    assert m.x[0] == 0.0 and m.x[-1] == pytest.approx(lay["length"])
    assert m.dx == pytest.approx(m.target.length / 16, rel=0.05)
    c_lin = math.sqrt(9.81 * math.tanh(m.target.k) / m.target.k)
    assert m.dt == pytest.approx(0.5 * m.dx / c_lin)
    assert m.eta.shape == m.phi_s.shape == m.x.shape == m.h.shape
    # explicit dt wins
    scene2 = scene_from_dict({**scene.to_dict(), "farfield": {**scene.farfield.to_table(), "dt": 0.01}})
    assert PotentialFlowModel.from_scene(scene2).dt == 0.01
    d = m.diagnostics()
    for key in ("volume", "energy", "iterations", "residual", "dt"):
        assert key in d


def test_time_step_advances_and_records_solver():
    m = periodic_stream_model(0.3)
    m.time_step()
    assert m.iteration == 1 and m.time == pytest.approx(m.dt)
    d = m.diagnostics()
    assert d["iterations"] >= 1 and d["residual"] < 1e-5


def test_eta_at_interpolates():
    m = periodic_stream_model(0.5, ppw=32)
    xq = np.array([0.1, 1.234, 5.0, 6.2])
    np.testing.assert_allclose(m.eta_at(xq), m.target.eta(xq, 0.0), atol=1e-4 * m.target.height)


def test_velocity_at_matches_exact_stream_function_wave():
    m = periodic_stream_model(0.5, ppw=32, nz=13)
    H = m.target.height
    xq = np.array([0.3, 1.7, 3.1, 4.4, 5.9])
    assert m.eta.min() > -0.2
    for zrel in (-0.9, -0.5, -0.2):   # below the trough
        zq = np.full(xq.shape, zrel)
        u, w = m.velocity_at(xq, zq)
        ue, we = m.target.velocity(xq, zq, 0.0)
        scale = np.abs(m.target.velocity(0.0, 0.0, 0.0)[0])
        assert np.abs(u - ue).max() < 2e-3 * scale
        assert np.abs(w - we).max() < 2e-3 * scale
    # above the surface: surface value
    eta = m.eta_at(xq)
    u_top, _ = m.velocity_at(xq, eta + 0.5 * H)
    u_s, _ = m.velocity_at(xq, eta)
    np.testing.assert_allclose(u_top, u_s)


def test_nonfinite_raises_instability_with_time_and_x():
    m = periodic_stream_model(0.3)
    m.phi_s[5] = np.nan
    with pytest.raises(InstabilityError) as exc:
        m.time_step()
    assert exc.value.time is not None and exc.value.x is not None
    assert "non-finite" in str(exc.value)


def test_breaking_detection_raises():
    # far too steep an initial hump (not a wave solution): violent downward acceleration
    m = periodic_stream_model(0.3, ppw=32, breaking_acceleration=0.5)
    m.eta = m.eta + 0.35 * np.exp(-((m.x - 3.0) / 0.15) ** 2)
    with pytest.raises(InstabilityError) as exc:
        for _ in range(200):
            m.time_step()
    assert "breaking" in str(exc.value) and exc.value.x is not None


def test_breaking_filter_keeps_running():
    m = periodic_stream_model(0.3, ppw=32, breaking_acceleration=0.5, breaking_filter=True,
                              smoothing_window=7, smoothing_order=4)
    m.eta = m.eta + 0.35 * np.exp(-((m.x - 3.0) / 0.15) ** 2)
    try:
        for _ in range(40):
            m.time_step()
    except InstabilityError as exc:  # only a non-finite blow-up may still stop it
        assert "breaking" not in str(exc)
    assert m.breaking_events > 0


def _exact_crest_acceleration(wave) -> float:
    """Dw/Dt at the crest of raschii's steady wave, (u - c) w_x + w w_z at the surface, by
    central differences of its velocity field (independent of the model)."""
    x = np.linspace(-0.05, 0.05, 101)
    z = wave.eta(x, 0.0) - 1e-7
    d = 1e-5
    u, w = (np.asarray(a) for a in wave.velocity(x, z, 0.0))
    w_x = (np.asarray(wave.velocity(x + d, z, 0.0)[1]) - np.asarray(wave.velocity(x - d, z, 0.0)[1])) / (2 * d)
    w_z = (w - np.asarray(wave.velocity(x, z - 2 * d, 0.0)[1])) / (2 * d)
    return float(((u - wave.c) * w_x + w * w_z).min())


@pytest.mark.parametrize("courant", [0.5, 1.0, 1.33])
def test_breaking_guard_reads_the_crest_acceleration_at_any_step(courant):
    """The guard's DW/Dt on a steady Fenton wave at 80 % of the highest (32 ppw) is the
    wave's own crest acceleration (raschii: -0.299 g) at any step RK4 takes. Measured
    -0.290 / -0.291 / -0.304 g at Courant 0.5 / 1 / 1.33; the former estimate (first and
    last RK4 stage of one step) read -0.301 / -0.341 / -0.375 g, 14 % and 25 % high at the
    longer steps, and at 16 ppw stopped this wave as breaking at Courant 1.33."""
    m = periodic_stream_model(0.8, ppw=32, courant=courant)
    exact = _exact_crest_acceleration(m.target)
    m.time_step()
    assert m.surface_acceleration is None       # one end of a step only
    m.time_step()
    est = float(m.surface_acceleration.min())
    assert abs(est / exact - 1.0) < 0.08, (est / 9.81, exact / 9.81)


def test_breaking_guard_after_a_restart_and_after_an_outside_change(tmp_path):
    """The guard pairs a step's start with the last one's: a model restored from a checkpoint
    (which stores copies of the arrays) checks its next step as the uninterrupted run does,
    and a state set from outside between steps is not paired with the step before it."""
    import h5py

    from coupler.output.checkpoint import load_state, save_state

    run = periodic_stream_model(0.5)
    run.time_step()
    run.time_step()
    with h5py.File(tmp_path / "ck.h5", "w") as f:
        save_state(run, f.create_group("m"))
    restored = periodic_stream_model(0.5)
    with h5py.File(tmp_path / "ck.h5", "r") as f:
        load_state(restored, f["m"])
    run.time_step()
    restored.time_step()
    assert np.array_equal(run.surface_acceleration, restored.surface_acceleration)
    moved = periodic_stream_model(0.5)
    moved.time_step()
    moved.eta = moved.eta + 0.01 * np.cos(3 * moved.x)
    moved.time_step()
    assert moved.surface_acceleration is None


@pytest.mark.parametrize("case", ["periodic", "flume_over_a_slope"])
def test_compiled_stage_equals_the_stage_step_by_step(case):
    """The fast path (a Runge-Kutta stage's derivatives, coefficients, GMRES, w~ and Zakharov
    right-hand side in one compiled call) against the same stage done one call at a time
    (``_compiled_stage = None``): the same state after 30 steps to rounding, the same
    GMRES iterations."""
    if case == "periodic":
        make = lambda: periodic_stream_model(0.5, ppw=16, order=6)   # noqa: E731
    else:
        scene = scene_from_dict({
            "run": {"duration": 1.0},
            "wave": {"theory": "stokes2", "height": 0.05, "period": 1.5, "depth": 0.6},
            "farfield": {"points_per_wavelength": 16, "order": 4, "nz": 7, "boundary": "relaxation",
                         "length": 12.0, "generation_zone": 3.0, "absorption_zone": 3.0},
            "bathymetry": {"x": [0.0, 5.0, 8.0, 12.0], "h": [0.6, 0.6, 0.4, 0.4]}})
        make = lambda: PotentialFlowModel.from_scene(scene)   # noqa: E731
    fast, slow = make(), make()
    assert fast._compiled_stage is not None, "the compiled stage is not in use"
    slow._compiled_stage = None
    for _ in range(30):
        fast.time_step()
        slow.time_step()
    scale = max(float(np.abs(slow.eta).max()), 1e-3)
    assert np.abs(fast.eta - slow.eta).max() < 1e-10 * scale
    np.testing.assert_allclose(fast.phi_s, slow.phi_s, rtol=1e-10, atol=1e-12)
    assert abs(fast.solver.total_iterations - slow.solver.total_iterations) <= 2
    assert fast.solver.solves == slow.solver.solves
    # the solver is left as the one-call-at-a-time stage leaves it (compared before the
    # diagnostics below solve again)
    np.testing.assert_allclose(fast.solver.op.data, slow.solver.op.data, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(fast.solver.eta, slow.solver.eta, rtol=1e-12, atol=1e-14)
    assert [t for t, _ in fast.solver._history] == [t for t, _ in slow.solver._history]
    for (_, a), (_, b) in zip(fast.solver._history, slow.solver._history):
        np.testing.assert_allclose(a, b, rtol=1e-10, atol=1e-12)
    # the diagnostics solve phi at the current state from different initial guesses (the
    # compiled stage's from the next step's stage guess, for that step to reuse), so they
    # agree to GMRES's tolerance, not to rounding: solve both to 1e-12 to compare closely
    for m in (fast, slow):
        m.solver.rtol, m.solver.atol = 1e-12, 1e-14
    np.testing.assert_allclose(fast.diagnostics()["energy"], slow.diagnostics()["energy"], rtol=1e-10)


def test_compiled_stage_follows_the_solver_settings_and_a_restored_workspace():
    """A solver switched to the direct solve after construction is obeyed (no GMRES
    iterations); a GMRES restart longer than the workspace a restored checkpoint rebuilt
    (V and H are not checkpointed) resizes it instead of writing past it."""
    m = periodic_stream_model(0.3)
    m.time_step()
    assert m.solver.iterations > 0
    m.solver.restart = 45
    m.solver._fused._alloc(30)     # what a restore leaves: restart restored, V and H the defaults
    m.solver._fused.restart = 45
    m.time_step()
    assert m.solver._fused.V.shape[0] == 46 and m.solver.residual < 1e-5
    m.solver.solver = "direct"
    m.time_step()
    assert m.solver.iterations == 0 and not m.solver.compiled_stage


def test_compiled_stage_names_where_w_is_not_finite():
    """An infinite surface elevation: the compiled stage stops where and when the stage
    done one call at a time does (at the second stage, where the first one's NaN arrives)."""
    errors = []
    for compiled in (True, False):
        m = periodic_stream_model(0.3)
        assert m._compiled_stage is not None
        if not compiled:
            m._compiled_stage = None
        m.eta[7] = np.inf
        with pytest.raises(InstabilityError, match="non-finite w") as exc:
            with np.errstate(invalid="ignore"):
                m.time_step()
        errors.append(exc.value)
    assert errors[0].x is not None and errors[0].time is not None
    assert (errors[0].time, errors[0].x) == (errors[1].time, errors[1].x)


def _flume_scene(**farfield):
    ff = {"points_per_wavelength": 16, "order": 6, "nz": 9, "boundary": "relaxation",
          "length": 12.0, "generation_zone": 3.0, "absorption_zone": 3.0}
    ff.update(farfield)
    return scene_from_dict({
        "run": {"duration": 1.0},
        "wave": {"theory": "fenton", "height": 0.06, "period": 1.5, "depth": 0.6},
        "farfield": ff,
        "bathymetry": {"x": [0.0, 5.0, 8.0, 12.0], "h": [0.6, 0.6, 0.45, 0.45]}})


def _numpy_flume(m):
    """The flume of ``_flume_scene`` built on ``m``'s grid and target without numba (its
    own Laplace solves, NumPy blends)."""
    return PotentialFlowModel(m.grid, m.target, order=6, boundary="relaxation", generation=3.0,
                              absorption=3.0, dt=m.dt, use_numba=False)


@pytest.mark.parametrize("case", ["periodic", "flume", "flume_imposed_current", "flume_unrelaxed_stages",
                                  "steep_smoothed_changing_dt"])
def test_compiled_step_equals_the_step_stage_by_stage(case):
    """The whole RK4 step in one compiled call (``_step_numba.rk4_fd_step``) against
    ``rk_step`` over the compiled stages (``use_compiled_step = False``): the same state,
    solver history, iterations and stage-1 fields after 40 steps, to rounding (they are
    meant to be equal bit for bit: the same operations in the same order). The flumes
    step through the ramp, with the generation and absorption blends at every stage."""
    if case == "periodic":
        make = lambda: periodic_stream_model(0.5, ppw=16, order=6)   # noqa: E731
    elif case == "steep_smoothed_changing_dt":   # smoothing, the breaking filter, dt changed
        make = lambda: periodic_stream_model(0.9, smoothing_window=7, smoothing_every=3,   # noqa: E731
                                             breaking_filter=True, breaking_acceleration=0.26)
    elif case == "flume_imposed_current":
        make = lambda: PotentialFlowModel.from_scene(   # noqa: E731
            _flume_scene(return_current="imposed", generation_weight="cubic"))
    else:
        make = lambda: PotentialFlowModel.from_scene(_flume_scene())   # noqa: E731
    fast, slow = make(), make()
    slow.use_compiled_step = False
    if case == "flume_unrelaxed_stages":
        fast.relax_stages = slow.relax_stages = False
    assert fast._compiled_step_args() is not None, "the compiled step is not in use"
    for i in range(40):
        dt = fast.dt * (0.8 if case == "steep_smoothed_changing_dt" and 10 <= i < 25 else 1.0)
        fast.time_step(dt)
        slow.time_step(dt)
    if case == "steep_smoothed_changing_dt":
        assert slow.breaking_events > 0, "the breaking filter did not act: the case tests less"
        assert fast.breaking_events == slow.breaking_events
    scale = float(np.abs(slow.eta).max())
    assert scale > 1e-3, "the wave has not arrived: the test would compare still water"
    assert np.abs(fast.eta - slow.eta).max() <= 1e-13 * scale
    np.testing.assert_allclose(fast.phi_s, slow.phi_s, rtol=1e-13, atol=1e-15)
    assert fast.solver.total_iterations == slow.solver.total_iterations
    assert fast.solver.solves == slow.solver.solves
    assert (fast.solver.iterations, fast.solver.residual) == (slow.solver.iterations, slow.solver.residual)
    np.testing.assert_array_equal(fast.solver.eta, slow.solver.eta)
    assert [t for t, _ in fast.solver._history] == [t for t, _ in slow.solver._history]
    for (_, a), (_, b) in zip(fast.solver._history, slow.solver._history):
        np.testing.assert_allclose(a, b, rtol=1e-13, atol=1e-15)
    for a, b in zip(fast._stage0, slow._stage0):
        np.testing.assert_allclose(a, b, rtol=1e-13, atol=1e-15)
    assert len(fast._ghist) == len(slow._ghist)
    np.testing.assert_allclose(np.array(fast._ghist), np.array(slow._ghist), rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(fast.surface_acceleration, slow.surface_acceleration, rtol=1e-10, atol=1e-12)


def test_compiled_step_is_left_for_options_it_does_not_cover():
    """Long-wave absorption, the direct solver and spectral x-derivatives step stage by
    stage (the compiled step would not blend, solve or differentiate as they ask)."""
    assert PotentialFlowModel.from_scene(_flume_scene())._compiled_step_args() is not None
    lw = PotentialFlowModel.from_scene(_flume_scene(long_wave_absorption=True))
    assert lw._compiled_step_args() is None
    direct = PotentialFlowModel.from_scene(_flume_scene(solver="direct"))
    assert direct._compiled_step_args() is None
    assert periodic_stream_model(0.3, x_derivatives="spectral")._compiled_step_args() is None


def test_compiled_step_stops_where_the_stages_do():
    """An infinite surface elevation: the compiled step raises at the stage time and node
    where the stage-by-stage step does, and leaves the state as it was."""
    errors = []
    for compiled in (True, False):
        m = periodic_stream_model(0.3)
        m.use_compiled_step = compiled
        m.eta[7] = np.inf
        before = m.phi_s.copy()
        with pytest.raises(InstabilityError, match="non-finite w") as exc:
            with np.errstate(invalid="ignore"):
                m.time_step()
        assert np.array_equal(m.phi_s, before) and m.time == 0.0
        errors.append(exc.value)
    assert errors[0].x is not None
    assert (errors[0].time, errors[0].x) == (errors[1].time, errors[1].x)


def test_compiled_step_takes_a_read_only_state_and_keeps_float32_on_the_stage_path():
    """A state array set read-only from outside: both paths step on, to the same result,
    and the new state is writable (review of the compiled step: the kernel once typed
    its result as its read-only input). A float32 state is left to the stage path,
    which keeps it."""
    fast, slow = PotentialFlowModel.from_scene(_flume_scene()), PotentialFlowModel.from_scene(_flume_scene())
    slow.use_compiled_step = False
    for m in (fast, slow):
        for _ in range(30):
            m.time_step()
        m.eta = m.eta.copy()
        m.eta.flags.writeable = False
        for _ in range(3):
            m.time_step()
        assert m.eta.flags.writeable and m.phi_s.flags.writeable
    np.testing.assert_allclose(fast.eta, slow.eta, rtol=1e-13, atol=1e-15)
    m32 = periodic_stream_model(0.3)
    m32.eta = m32.eta.astype(np.float32)
    assert m32._compiled_step_args() is None


@pytest.mark.parametrize("path", ["compiled step", "compiled stage", "numpy"])
def test_a_surface_at_the_bed_stops_with_time_and_place_on_every_path(path):
    """eta = -h at one node (a water depth of zero): every path stops with the
    non-finite-w InstabilityError at the same time and x (the compiled kernels divide as
    NumPy does; they raised a bare ZeroDivisionError before)."""
    m = periodic_stream_model(0.3)
    if path == "numpy":
        m = PotentialFlowModel(m.grid, m.target, order=6, boundary="periodic", initial="wave",
                               use_numba=False)
    if path == "compiled stage":
        m.use_compiled_step = False
    i = m.x.size // 2
    m.eta[i] = -m.h[i]
    with pytest.raises(InstabilityError, match="non-finite w") as exc:
        with np.errstate(all="ignore"):
            m.time_step()
    assert exc.value.time == 0.0 and exc.value.x == pytest.approx(m.x[i])


@pytest.mark.parametrize("compiled_step", [True, False])
def test_outputs_between_steps_do_not_change_the_run(compiled_step):
    """An output between steps (``diagnostics``, ``velocity_at``) solves phi at the current
    state as the next step's first stage would, and that step reuses it
    (``_solve_first_stage``): the run with outputs every second step equals the run
    without, bit for bit, with the same GMRES iterations and solves, through a ramp, a dt
    changed for four steps, and an outside change of eta after an output. Where the step
    cannot reuse the solve ahead (the outputs before steps 10 and 14, whose dt differs from
    the one the stage guesses were built for, and before step 20, whose eta was changed
    after it) it solves again, from the guesses it would have had without the output."""
    runs = []
    for outputs in (True, False):
        m = PotentialFlowModel.from_scene(_flume_scene())
        m.use_compiled_step = compiled_step
        diags, counts = [], None
        for i in range(36):
            if outputs and i % 2 == 0:
                diags.append(m.diagnostics()["energy"])
                m.velocity_at(np.array([4.0]), np.array([-0.1]))
            if i == 20:
                m.eta[40] += 1e-4          # from outside, after the output of step 20
            m.time_step(m.dt * (0.9 if 10 <= i < 14 else 1.0))
            if i == 9:
                counts = (m.solver.total_iterations, m.solver.solves)
        runs.append((m, diags, counts))
    (a, diags, counts_a), (b, _, counts_b) = runs
    np.testing.assert_array_equal(a.eta, b.eta)
    np.testing.assert_array_equal(a.phi_s, b.phi_s)
    assert counts_a == counts_b                       # every solve ahead reused
    assert a.solver.solves == b.solver.solves + 3     # the three that could not be
    assert len(diags) == 18 and np.all(np.isfinite(diags))


def test_output_solve_ahead_gives_the_diagnostics_of_the_numpy_path():
    """The diagnostics read from the first stage solved ahead equal those of the path
    without numba (its own solve at the current state) to the solver's tolerance."""
    fast = PotentialFlowModel.from_scene(_flume_scene())
    slow = _numpy_flume(fast)
    for _ in range(25):
        fast.time_step()
        slow.time_step()
    slow.eta, slow.phi_s = fast.eta.copy(), fast.phi_s.copy()   # one state (the paths round apart)
    for m in (fast, slow):       # solved to 1e-12, so that the two guesses do not show
        m.solver.rtol, m.solver.atol = 1e-12, 1e-14
    d_fast, d_slow = fast.diagnostics(), slow.diagnostics()
    assert fast._first_stage is not None and slow._first_stage is None
    np.testing.assert_allclose(d_fast["energy"], d_slow["energy"], rtol=1e-10)
    xq, zq = np.array([2.0, 6.0, 9.0]), np.array([-0.05, -0.2, -0.4])
    for a, b in zip(fast.velocity_at(xq, zq), slow.velocity_at(xq, zq)):
        np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("next_dt", [1.0, 0.9])
def test_a_solve_ahead_survives_a_checkpoint(tmp_path, next_dt):
    """A checkpoint written after an output (a first stage solved ahead, not yet reused):
    the restored model continues as the uninterrupted run, state and solve counts alike,
    whether the next step reuses it or (another dt) puts the solver's guess history back
    (helper-27's review: that history once shared its tuples with the solver's, which the
    checkpoint writes once, and the restored run failed)."""
    import h5py

    from coupler.output.checkpoint import load_state, save_state

    run = PotentialFlowModel.from_scene(_flume_scene())
    for _ in range(12):
        run.time_step()
    run.diagnostics()
    assert run._first_stage is not None
    with h5py.File(tmp_path / "ck.h5", "w") as f:
        save_state(run, f.create_group("m"))
    restored = PotentialFlowModel.from_scene(_flume_scene())
    with h5py.File(tmp_path / "ck.h5", "r") as f:
        load_state(restored, f["m"])
    for i in range(6):
        run.time_step(run.dt * (next_dt if i == 0 else 1.0))
        restored.time_step(restored.dt * (next_dt if i == 0 else 1.0))
    np.testing.assert_array_equal(restored.eta, run.eta)
    np.testing.assert_array_equal(restored.phi_s, run.phi_s)
    assert (restored.solver.solves, restored.solver.total_iterations) == (run.solver.solves,
                                                                         run.solver.total_iterations)


@pytest.mark.parametrize("compiled", [True, False])
def test_an_output_after_the_state_changed_reads_the_new_state(compiled):
    """diagnostics() at one step count, the state changed (phi_s halved), diagnostics() again:
    the energy is the new state's, that of a model given this state afresh (the phi an output
    reads was keyed on the step count alone; helper-27's review); and the next step is the
    one the model given the new state afresh takes."""
    def make():
        m = PotentialFlowModel.from_scene(_flume_scene())
        return m if compiled else _numpy_flume(m)
    m, fresh = make(), make()
    for _ in range(20):
        m.time_step()
        fresh.time_step()
    before = m.diagnostics()["energy"]
    m.phi_s = 0.5 * m.phi_s
    fresh.phi_s = 0.5 * fresh.phi_s
    for x in (m, fresh):
        x.solver.rtol, x.solver.atol = 1e-12, 1e-14
    after = m.diagnostics()["energy"]
    assert abs(after - before) > 0.1 * abs(before)
    np.testing.assert_allclose(after, fresh.diagnostics()["energy"], rtol=1e-10)
    m.time_step()
    fresh.time_step()
    np.testing.assert_array_equal(m.eta, fresh.eta)
    np.testing.assert_array_equal(m.phi_s, fresh.phi_s)
