"""SPHModel API: buffer particles, the boundary-condition hook, particle management,
guards, gauges/tracking, damping; numba update kernels against their NumPy twins."""
import numpy as np
import pytest

from coupler.scene import scene_from_dict
from sph.damping import DampingZone
from sph.eos import TaitEOS, pressure_nb
from sph.guards import GuardError, guard_scan
from sph.integrators import (symplectic_corrector, symplectic_predictor, symplectic_reference, verlet_update,
                             verlet_update_reference)
from sph.model import SPHModel
from sph.particles import BOUNDARY, BUFFER, FLUID, ParticleSet
from sph.timestep import add_gravity_and_limits, add_gravity_and_limits_reference, dt_variable


def small_model(**kw):
    sph = {"dp": 0.05, "tank_length": 1.0, "tank_height": 0.8, "water_depth": 0.5, "gauges": [0.5],
           "probes": [[0.5, 0.25]], "track_ids": [0, 7]}
    sph.update(kw)
    return SPHModel.from_scene(scene_from_dict({"run": {"duration": 1.0, "output_interval": 0.5}, "sph": sph}))


def rand_state(n=300, seed=0):
    rng = np.random.default_rng(seed)
    return dict(pos=rng.normal(size=(n, 2)), vel=rng.normal(size=(n, 2)), rho=1000 + rng.normal(0, 3, n),
                vel_m1=rng.normal(size=(n, 2)), rho_m1=1000 + rng.normal(0, 3, n), ace=rng.normal(size=(n, 2)),
                ar=rng.normal(0, 10, n), ptype=rng.choice([0, 1, 2], n).astype(np.int8))


@pytest.mark.parametrize("euler", [False, True])
@pytest.mark.parametrize("bound_rho", [False, True])
def test_verlet_kernel_equals_reference(euler, bound_rho):
    a, b = rand_state(), rand_state()
    verlet_update(a["pos"], a["vel"], a["rho"], a["vel_m1"], a["rho_m1"], a["ace"], a["ar"], a["ptype"],
                  1e-3, euler, bound_rho, 1000.0)
    verlet_update_reference(b["pos"], b["vel"], b["rho"], b["vel_m1"], b["rho_m1"], b["ace"], b["ar"],
                            b["ptype"], 1e-3, euler, bound_rho, 1000.0)
    for k in ("pos", "vel", "rho", "vel_m1", "rho_m1"):
        np.testing.assert_allclose(a[k], b[k], rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("bound_rho", [False, True])   # False: mDBC's walls (density not integrated)
def test_symplectic_kernels_equal_reference(bound_rho):
    a, b = rand_state(seed=1), rand_state(seed=1)

    def forces(pos, vel, rho):
        return -pos - 0.1 * vel, -0.01 * rho * pos[:, 0]

    dt = 1e-3
    ace, ar = forces(a["pos"], a["vel"], a["rho"])
    pre = [np.zeros_like(a["pos"]), np.zeros_like(a["vel"]), np.zeros_like(a["rho"])]
    symplectic_predictor(a["pos"], a["vel"], a["rho"], *pre, ace, ar, a["ptype"], dt, bound_rho, 1000.0)
    ace, ar = forces(a["pos"], a["vel"], a["rho"])
    symplectic_corrector(a["pos"], a["vel"], a["rho"], *pre, ace, ar, a["ptype"], dt, bound_rho, 1000.0)
    symplectic_reference(b["pos"], b["vel"], b["rho"], forces, b["ptype"], dt, bound_rho, 1000.0)
    for k in ("pos", "vel", "rho"):
        np.testing.assert_allclose(a[k], b[k], rtol=1e-12, atol=1e-12)


def test_small_kernels_equal_reference():
    s = rand_state(seed=2)
    for gamma in (7.0, 1.0, 3.5, 20.0):   # 7 by multiplications, any other (sph.gamma, 1..20) by a power
        eos = TaitEOS.from_swl(1000.0, 20.0, 9.81, 1.0, gamma=gamma)
        got = pressure_nb(s["rho"], 1000.0, eos.B, gamma, np.empty(300))
        np.testing.assert_allclose(got, eos.pressure(s["rho"]), rtol=1e-12, atol=1e-12 * eos.B)
        if gamma == 1.0:                   # the linear closure p = c0^2 (rho - rho0)
            np.testing.assert_allclose(got, eos.c0 ** 2 * (s["rho"] - 1000.0), rtol=1e-12, atol=1e-9 * eos.B)
    vd = np.abs(s["ar"])
    a1, a2 = s["ace"].copy(), s["ace"].copy()
    got = add_gravity_and_limits(a1, s["vel"], vd, s["ptype"], 9.81)
    ref = add_gravity_and_limits_reference(a2, s["vel"], vd, s["ptype"], 9.81)
    np.testing.assert_allclose(got, ref, rtol=1e-12)
    np.testing.assert_allclose(a1, a2, rtol=1e-12)
    pos = s["pos"].copy()
    pos[3] = [np.nan, 0]
    mask = np.empty(300, dtype=bool)
    nbad, nout = guard_scan(pos, s["vel"], s["rho"], s["ptype"], np.array([-1.0, -1.0]), np.array([1.0, 1.0]),
                            995.0, 1005.0, mask)
    moving = s["ptype"] != BOUNDARY
    ref_out = moving & ((pos < -1).any(1) | (pos > 1).any(1))
    ref_out |= (s["ptype"] == FLUID) & ((s["rho"] < 995) | (s["rho"] > 1005))
    assert nbad == 1 and nout == ref_out.sum() and np.array_equal(mask, ref_out)


def test_gravity_and_limits_kernel_edge_cases_equal_reference():
    """``add_gravity_and_limits`` against its twin where the random set of the test above
    does not reach: the largest viscdt on a boundary or buffer particle (viscdt counts over
    all particles, |a| and |v| over the fluid only), the fastest and most accelerated
    particles not fluid, no fluid at all (|a|, |v| = 0), a single fluid particle and no
    particles."""
    s = rand_state(n=60, seed=9)
    vd = np.abs(s["ar"])
    nf = np.flatnonzero(s["ptype"] != FLUID)
    vd[nf[0]] = 1e3                                        # the largest viscdt: not fluid
    s["vel"][nf[1]] = [50.0, 0.0]                          # the fastest: not fluid
    s["ace"][nf[2]] = [0.0, 500.0]                         # the largest acceleration: not fluid
    cases = [(s["ace"], s["vel"], vd, s["ptype"]),
             (s["ace"], s["vel"], vd, np.where(s["ptype"] == FLUID, BOUNDARY, s["ptype"]).astype(np.int8)),
             (np.array([[0.3, -0.4]]), np.array([[1.0, 2.0]]), np.array([0.7]), np.array([FLUID], np.int8)),
             (np.zeros((0, 2)), np.zeros((0, 2)), np.zeros(0), np.zeros(0, np.int8))]
    for ace, vel, visc, ptype in cases:
        a1, a2 = ace.copy(), ace.copy()
        got = add_gravity_and_limits(a1, vel, visc, ptype, 9.81)
        ref = add_gravity_and_limits_reference(a2, vel, visc, ptype, 9.81)
        np.testing.assert_allclose(got, ref, rtol=1e-12, atol=0)
        np.testing.assert_array_equal(a1, a2)
    assert add_gravity_and_limits(s["ace"].copy(), s["vel"], vd, s["ptype"], 9.81)[2] == 1e3


def test_dt_variable_formula():
    h, c0 = 0.02, 40.0
    assert dt_variable(h, c0, 0.2, 0.0, 0.0, 0.0) == pytest.approx(0.2 * h / c0)
    assert dt_variable(h, c0, 0.2, 1e6, 0.0, 0.0) == pytest.approx(0.2 * np.sqrt(h / 1e6))
    assert dt_variable(h, c0, 0.2, 0.0, 10.0, 100.0) == pytest.approx(0.2 * h / (100.0 + h * 100.0))


class Inlet:
    """A minimal boundary condition: prescribes the buffer velocity and density."""

    def __init__(self, ids, vel, rho):
        self.ids, self.vel, self.rho, self.calls = ids, np.asarray(vel), rho, []

    def apply(self, model, t, dt):
        self.calls.append((t, dt, model.iteration))
        sel = np.isin(model.particles.idp, self.ids)
        model.particles.vel[sel] = self.vel
        model.particles.rho[sel] = self.rho


def test_buffer_particles_and_boundary_condition_hook():
    m = small_model(integrator="verlet")
    n0 = m.particles.n
    pos = np.array([[0.3, 0.3], [0.35, 0.3]])
    pos_eval = pos + 0.0
    ids = m.add_particles(pos, vel=[0.2, 0.0], rho=1001.0, ptype=BUFFER)
    assert list(ids) == [n0, n0 + 1] and m.particles.count(BUFFER) == 2
    inlet = Inlet(ids, [0.2, 0.0], 1001.0)
    m.boundary_conditions.append(inlet)
    t_total = 0.0
    for _ in range(5):
        t_total += m.step()
    assert [c[2] for c in inlet.calls] == [0, 1, 2, 3, 4]
    assert inlet.calls[0][1] == 0.0 and inlet.calls[1][1] > 0
    ps = m.particles
    sel = np.isin(ps.idp, ids)
    np.testing.assert_allclose(ps.vel[sel], [[0.2, 0.0]] * 2)
    np.testing.assert_allclose(ps.rho[sel], 1001.0)
    got = ps.pos[sel][np.argsort(ps.idp[sel])]
    np.testing.assert_allclose(got, pos_eval + np.array([0.2, 0.0]) * t_total, rtol=1e-12)
    assert m.diagnostics()["n_buffer"] == 2
    # buffer particles act on fluid neighbours: a fluid particle next to them feels them
    removed = m.remove_particles(np.isin(m.particles.idp, ids))
    assert removed == 2 and m.particles.count(BUFFER) == 0
    new = m.add_particles([[0.5, 0.4]], ptype=FLUID)
    assert new[0] == n0 + 2          # ids are never reused
    m.step()


def test_ids_lifelong_and_tracking():
    m = small_model()
    p0 = m.tracked_positions().copy()
    for _ in range(3):
        m.step()
    ps = m.particles
    m.cells.pos_at_sort = None
    m.sort()                                   # reorder: tracking by idp still finds them
    np.testing.assert_allclose(m.tracked_positions(), p0, atol=1e-3)
    assert sorted(ps.idp.tolist()) == list(range(ps.n))
    pos, vel = m.tracked_state()
    rows = [int(np.flatnonzero(ps.idp == i)[0]) for i in (0, 7)]
    np.testing.assert_array_equal(pos, ps.pos[rows])
    np.testing.assert_array_equal(vel, ps.vel[rows])
    m.remove_particles(ps.idp == 7)            # gone (an inlet removed it): NaN, the other still found
    pos, vel = m.tracked_state()
    assert np.isnan(pos[1]).all() and np.isnan(vel[1]).all()
    np.testing.assert_array_equal(pos[0], m.particles.pos[m.particles.idp == 0][0])


def test_track_ids_beyond_the_built_particles_are_refused():
    from coupler.schema import SceneError

    n = small_model().particles.n
    small_model(track_ids=[n - 1])
    with pytest.raises(SceneError, match=rf"'sph.track_ids\[1\]' = {n} is not allowed: a particle id 0 <= id < {n}"):
        small_model(track_ids=[0, n])


def test_guards_exclude_and_raise():
    m = small_model()
    ps = m.particles
    i = np.nonzero(ps.ptype == FLUID)[0][0]
    ps.pos[i] = [5.0, 0.2]                     # far outside the tank
    m.step()
    assert m.excluded == 1 and m.diagnostics()["n_fluid"] == 199
    m.particles.rho[np.nonzero(m.particles.ptype == FLUID)[0][:5]] = 2000.0
    with pytest.raises(GuardError) as err:     # 6 of 200 > 1 %
        m.step()
    assert err.value.step >= 1 and "excluded" in err.value.cause
    # the message says which criterion removed them, where, and which key to change
    assert "5 this step density above sph.rho_max" in err.value.cause, err.value.cause
    assert "x = " in err.value.cause and "sph.coefsound" in err.value.cause
    m2 = small_model()
    m2.particles.vel[0] = [np.nan, 0.0]
    with pytest.raises(GuardError):
        m2.step()


def _grid_box(m):
    c = m.cells
    return c.lo, c.lo + c.nc * c.size


@pytest.mark.parametrize("where", ["left", "below", "above", "right"])
@pytest.mark.parametrize("kind", [FLUID, BUFFER])
def test_particles_outside_the_cell_grid_keep_every_pair(where, kind):
    """Particles just outside the cell grid (fixed at build time) are clamped into its edge
    cells: the neighbour list equals the brute-force one and the interaction its NumPy
    twin; at the step's end the guard excludes them and counts them."""
    from sph.interaction import interact_reference

    m = small_model()
    lo, hi = _grid_box(m)
    s = m.cfg.support
    ex, ez = {"left": (lo[0] - 0.01, 0.3), "below": (0.5, lo[1] - 0.01),
              "above": (0.5, hi[1] + 0.01), "right": (hi[0] + 0.01, 0.3)}[where]
    step = {"left": (-1, 0), "below": (0, -1), "above": (0, 1), "right": (1, 0)}[where]
    ps = m.particles
    k = np.flatnonzero(ps.ptype == FLUID)[:3]
    # one just outside, one further out and one inside, all within 2h of each other
    ps.pos[k[0]] = [ex, ez]
    ps.pos[k[1]] = [ex + 0.5 * s * step[0] + 0.02 * step[1], ez + 0.5 * s * step[1] + 0.02 * step[0]]
    ps.pos[k[2]] = [ex - 0.4 * s * step[0], ez - 0.4 * s * step[1]]
    ps.ptype[k[:2]] = kind
    ids = ps.idp[k[:2]].copy()
    m.compute_forces()
    ps, c = m.particles, m.cells
    d2 = ((ps.pos[:, None, :] - ps.pos[None, :, :]) ** 2).sum(-1)
    near = (d2 < (c.support + c.skin) ** 2) & ~np.eye(ps.n, dtype=bool) & (ps.ptype[:, None] != BUFFER)
    near &= ~((ps.ptype[:, None] == BOUNDARY) & (ps.ptype[None, :] == BOUNDARY))
    for a in range(ps.n):
        row = c.nl[a, :c.nl_count[a]]
        np.testing.assert_array_equal(np.sort(row[row < ps.n]), np.flatnonzero(near[a]))
    ar, ace, vdt = interact_reference(ps.pos, ps.vel, ps.rho, ps.p, ps.mass, ps.ptype, m.params)
    ace[:, 1] -= np.where(ps.ptype == FLUID, m.g, 0.0)
    np.testing.assert_allclose(m.ar, ar, rtol=1e-10, atol=1e-9)
    np.testing.assert_allclose(m.ace, ace, rtol=1e-10, atol=1e-9)
    m.guards.max_fraction = 1.0
    m.step()
    assert m.excluded >= 2 and not np.isin(ids, m.particles.idp).any()


@pytest.mark.parametrize("where", ["upstream", "above", "wall", "over_wall"])
def test_stop_for_particles_out_of_the_domain_names_type_side_id_and_cure(where):
    """A particle out of the domain is excluded; the stop says which particles left, where
    (type, side, the lowest id and its position) and the cure for that side: buffer
    particles past the end of a flume's bed (an Inlet UW buffer drifting upstream) are told
    to widen sph.buffer_width, not to raise sph.tank_height as an overtopping wave is."""
    from tests.sph.test_inlets import StubKinematics, sph_cfg
    from sph.inlets import build_flume, make_inlet

    if where == "upstream":
        cfg = sph_cfg("uw", dp=0.1, length=1.0, damping_length=0.3, buffer_width=0.3)
        m = build_flume(cfg)
        make_inlet(m, cfg, StubKinematics())
        kind = BUFFER
    else:
        m = small_model()
        kind = FLUID
    lo, hi = m.guards.lo, m.guards.hi
    ps = m.particles
    k = np.flatnonzero(ps.ptype == kind)[:3]          # 3 of 100 (200) fluid > 1 %
    x = {"upstream": lo[0] - 0.01, "above": 0.5, "wall": hi[0] + 0.01, "over_wall": hi[0] + 0.01}[where]
    # over_wall: a jet past the right wall above its top (0.8 m), below the box's top
    z = {"upstream": 0.05, "above": hi[1] + 0.01, "wall": 0.3, "over_wall": 0.9}[where]
    ps.pos[k] = np.column_stack([np.full(3, x), z + 0.1 * np.arange(3)])
    first = int(ps.idp[k].min())
    with pytest.raises(GuardError) as err:
        m.step()
    cause = err.value.cause
    assert f"particle id {first} at (x, z) = ({x:.4g}" in cause, cause
    if where == "upstream":
        assert "3 buffer" in cause and "past the end of the bed" in cause and "sph.buffer_width" in cause, cause
        assert "tank_height" not in cause, cause
    elif where == "above":
        assert "3 fluid" in cause and "above the tank" in cause and "sph.tank_height" in cause, cause
    elif where == "wall":
        assert "3 fluid" in cause and "through a wall or the bed" in cause and "sph.cfl" in cause, cause
        assert "tank_height" not in cause, cause
    else:
        assert "3 fluid" in cause and "over a wall" in cause and "sph.tank_height" in cause, cause
        assert "sph.cfl" not in cause, cause


def test_non_finite_stop_says_what_and_where():
    """A zero density (1 / rho in the compiled kernels, which divide as NumPy does in
    their parallel loops) stops the step with a GuardError naming the particles' type,
    the fields and where they were at the start of the step, not a ZeroDivisionError."""
    m = small_model()
    ps = m.particles
    i = np.nonzero(ps.ptype == FLUID)[0][3]
    x0, z0 = ps.pos[i]
    ps.rho[i] = 0.0
    with pytest.raises(GuardError) as err:
        m.step()
    cause = err.value.cause
    assert "fluid) with non-finite" in cause and "density" in cause and "sph.cfl" in cause, cause
    lo_x, hi_x = (float(v) for v in cause.split(" at x = ")[1].split(" m,")[0].split(".."))
    assert lo_x <= x0 <= hi_x, cause
    m2 = small_model()
    j = np.nonzero(m2.particles.ptype == BOUNDARY)[0][0]
    m2.particles.vel[j] = [np.nan, 0.0]
    with pytest.raises(GuardError, match=r"particles \(.*boundary\) with non-finite velocity"):
        m2.step()


def test_mach_guard_names_speed_place_and_limit():
    m = small_model(max_mach=0.3)
    c0 = m.eos.c0
    ps = m.particles
    i = np.nonzero(ps.ptype == FLUID)[0][3]
    ps.vel[i] = [0.29 * c0, 0.0]                # below the limit: runs
    m.step()
    j = np.nonzero(m.particles.ptype == FLUID)[0][3]
    m.particles.vel[j] = [0.0, -0.5 * c0]        # Mach 0.5 > 0.3
    with pytest.raises(GuardError) as err:       # measured at a force evaluation of the step
        m.step()
        m.step()
    assert "Mach" in err.value.cause and "max_mach" in err.value.cause and "(x, z)" in err.value.cause


def test_mach_guard_counts_nearly_coincident_particles():
    """Pairs 0.6 mm apart at dp 0.02 blew up a small Inlet UW scene (session 38); the Mach
    guard's message now counts the pairs of moving particles closer than a quarter of dp and
    names the one nearest the fastest particle, and says nothing of them otherwise."""
    from sph.guards import COINCIDENT_DP, Guards

    for offset_dp, named in ((0.03, True), (0.9, False)):
        m = small_model(max_mach=0.3)
        ps = m.particles
        fl = np.nonzero(ps.ptype == FLUID)[0]
        i, j, k = fl[10], fl[11], fl[40]
        ps.pos[j] = ps.pos[i] + [offset_dp * m.dp, 0.0]   # j next to i, wherever j was
        ps.vel[k] = [0.5 * m.eos.c0, 0.0]                  # the fastest is another particle
        m.last_speed = 0.5 * m.eos.c0
        with pytest.raises(GuardError) as err:
            Guards._check_mach(m.guards, m)
        cause = err.value.cause
        assert ("pairs of particles lie closer than" in cause) == named, cause
        if named:
            mid = 0.5 * (ps.pos[i] + ps.pos[j])
            assert f"1 pairs of particles lie closer than {COINCIDENT_DP:g} dp" in cause, cause
            assert f"{1e3 * offset_dp * m.dp:.2g} mm apart at (x, z) = ({mid[0]:.4g}, {mid[1]:.4g}) m" in cause
            assert "0 with a buffer particle" in cause and "inlet" not in cause   # no inlet in this tank
    assert COINCIDENT_DP < 0.5


def test_energy_guard_only_in_closed_tanks():
    m = small_model(max_energy_growth=0.02)
    for _ in range(m.guards.ENERGY_EVERY):
        m.step()
    assert m.guards.energy0 is not None
    fl = m.particles.ptype == FLUID
    m.particles.vel[fl, 0] = 1.0                 # KE = 0.5 M > 0.02 M g h_swl = 0.098 M
    with pytest.raises(GuardError) as err:
        for _ in range(m.guards.ENERGY_EVERY):
            m.step()
    assert "energy grew" in err.value.cause
    m2 = small_model(max_energy_growth=0.02)
    m2.boundary_conditions.append(type("Open", (), {"apply": lambda self, *a: None})())
    m2.particles.vel[m2.particles.ptype == FLUID, 0] = 1.0
    for _ in range(2 * m2.guards.ENERGY_EVERY):   # an open boundary may add energy
        m2.step()


def test_gauges_probes_diagnostics_at_rest():
    m = small_model()
    assert abs(m.gauges_eta()[0] - 0.5) < 0.5 * 0.05
    assert np.abs(m.probes_velocity()).max() == 0.0
    # a probe in the air (0.25 m above the water, beyond the 2h = 0.14 m support) reads NaN,
    # not the 0 of still water
    dry = small_model(probes=[[0.5, 0.25], [0.5, 0.75]]).probes_velocity()
    assert np.all(dry[0] == 0.0) and np.all(np.isnan(dry[1]))
    d = m.diagnostics()
    assert d["fluid_mass"] == pytest.approx(1000 * 1.0 * 0.5)
    assert d["n_fluid"] == 200 and d["n_boundary"] > 0 and d["excluded"] == 0


def test_dry_probe_next_to_the_bed_reads_nan():
    """A probe on a dry bed (dam break: the column at the left wall, the probe far from it,
    0.02 m above the bed, within 2h of the bed particles) reads NaN like a probe in the air:
    the bed particles, which count in the Shepard sum with zero velocity, made its sum
    positive, so it read 0 m/s, still water where there is none. A wet probe at the bed
    still reads (0, 0) at rest."""
    m = small_model(column_width=0.3, column_height=0.5, probes=[[0.9, 0.02], [0.9, 0.0], [0.1, 0.02]])
    v = m.probes_velocity()
    assert np.all(np.isnan(v[:2])), v
    assert np.all(v[2] == 0.0), v


def test_damping_profile_and_reduction():
    z = DampingZone(3.0, 1.0, 10.0, "quadratic")
    assert z.profile(2.5) == 0.0 and z.profile(4.0) == 1.0 and z.profile(3.5) == pytest.approx(0.25)
    assert DampingZone(3.0, 1.0, 10.0, "cosine").profile(3.5) == pytest.approx(0.5)
    ps = ParticleSet(np.array([[2.0, 0.1], [3.5, 0.1], [4.0, 0.1]]), vel=np.ones((3, 2)))
    z.apply(ps, 0.01)
    np.testing.assert_allclose(ps.vel[:, 0], [1.0, np.exp(-0.025), np.exp(-0.1)])


def test_set_velocity_survives_first_verlet_step():
    m = small_model(integrator="verlet")
    fl = m.particles.ptype == FLUID
    m.set_velocity(fl, [0.1, 0.0])
    m.step()
    u = m.particles.vel[m.particles.ptype == FLUID, 0]
    assert abs(np.median(u) - 0.1) < 0.02


def test_type_change_refreshes_neighbour_list():
    """A BUFFER particle turned FLUID between sorts gets its neighbours at once."""
    m = small_model()
    ids = m.add_particles([[0.5, 0.3]], vel=0.0, rho=m.eos.hydrostatic_density(0.2, 9.81), ptype=BUFFER)
    m.step()
    ps = m.particles
    i = int(np.nonzero(ps.idp == ids[0])[0][0])
    ps.ptype[i] = FLUID
    m.compute_forces()
    i = int(np.nonzero(m.particles.idp == ids[0])[0][0])
    assert m.cells.nl_count[i] > 10
    assert abs(m.ace[i, 1]) < 5.0          # pressure balances gravity roughly (not free fall -9.81)


def test_sort_and_bookkeeping_kernels_equal_numpy():
    """Counting sort, row gather, displacement, type comparison and fluid energies (numba)
    against their NumPy twins."""
    from sph.model import fluid_energy_sums
    from sph.neighbours import STRIPS, CellList, differs, max_displacement2
    from sph.particles import gather_rows
    rng = np.random.default_rng(5)
    pos = rng.uniform(-0.1, 1.1, (500, 2))          # some outside the box: clamped to edge cells
    cells = CellList(np.zeros(2), np.ones(2), 0.07)
    order = cells.build(pos)
    c = np.clip(np.floor(pos / cells.size).astype(int), 0, cells.nc - 1)
    sx = np.clip(np.floor(pos[:, 0] / (cells.size / STRIPS)).astype(int), 0, cells.nc[0] * STRIPS - 1)
    strip = c[:, 1] * cells.nc[0] * STRIPS + sx
    np.testing.assert_array_equal(order, np.argsort(strip, kind="stable"))
    np.testing.assert_array_equal(cells.cell, c[order])
    idx = c[:, 1] * cells.nc[0] + c[:, 0]
    np.testing.assert_array_equal(cells.cell_start, np.searchsorted(idx[order], np.arange(cells.ncells + 1)))
    assert np.all(np.diff(idx[order]) >= 0)           # cells stay contiguous
    for src in (pos, rng.integers(0, 3, 500).astype(np.int8)):
        dst = np.empty_like(src)
        gather_rows(src.reshape(500, -1), order, dst.reshape(500, -1))
        np.testing.assert_array_equal(dst, src[order])
    ref = pos + rng.normal(0, 0.01, pos.shape)
    assert max_displacement2(pos, ref) == pytest.approx(((pos - ref) ** 2).sum(1).max(), rel=1e-14)
    ref[7, 0] = np.nan
    assert max_displacement2(pos, ref) > 1e100          # a NaN position forces a re-sort
    t = rng.integers(0, 3, 500).astype(np.int8)
    t2 = t.copy()
    assert not differs(t, t2)
    t2[499] = (t2[499] + 1) % 3
    assert differs(t, t2)
    vel = rng.normal(0, 1, pos.shape)
    mass = rng.uniform(0.5, 1.5, 500)
    fl = t == FLUID
    ke, pe = fluid_energy_sums(pos, vel, mass, t, 9.81)
    assert ke == pytest.approx(0.5 * np.sum(mass[fl] * (vel[fl] ** 2).sum(1)), rel=1e-12)
    assert pe == pytest.approx(np.sum(mass[fl] * 9.81 * pos[fl, 1]), rel=1e-12)


@pytest.mark.parametrize("corrector,expected", [(False, 1), (True, 2)])
def test_mdbc_ghost_density_refreshed_per_symplectic_stage_only_when_asked(corrector, expected):
    """DualSPHysics' MdbcCorrector: off, the corrector reuses the boundary density of
    t^n (one ghost-node pass per step); on, it is found again at the half step."""
    m = small_model(boundary="mdbc", integrator="symplectic", mdbc_corrector=corrector)
    calls = []
    prepare = m.boundary.prepare
    m.boundary.prepare = lambda model: (calls.append(model.time), prepare(model))
    m.step()
    assert len(calls) == expected


@pytest.mark.parametrize("integrator", ["symplectic", "verlet"])
def test_diagnostics_dt_is_the_cfl_step_not_the_shortened_one(integrator):
    """A step shortened to land on an output time (dt_max) is not the time step: the
    diagnostics' dt stays the CFL step of still water, cfl h / c0 (no flow, so
    c0 + h |nu| bounds it), while last_dt is the shortened one. Before session 29 the
    diagnostics recorded the shortened step (1.3e-7 s against a 3e-5 s step in a dam break)."""
    m = small_model(integrator=integrator)
    m.step(dt_max=1e-9)
    assert m.last_dt == 1e-9
    cfl_still = m.cfg.cfl * m.h / m.eos.c0
    assert m.diagnostics()["dt"] == pytest.approx(cfl_still, rel=0.05)


@pytest.mark.parametrize("coefh", [1.0, 1.5, 2.0])
def test_surface_gauges_on_and_next_to_a_side_wall_read_the_still_water_level(coefh):
    """A gauge on a closed tank's wall read 0.034 m of 1 m of still water (the kernel's part
    beyond the wall held no counted particle, so S never reached 0.5 above the bed), and one
    dp / 2 from it 0.3-1.2 dp low (session-35 review). With the fluid's images across the
    wall every gauge reads the lattice's level, dp / 2 above the top row's centres."""
    dp = 0.02
    xs = [0.0, 0.25 * dp, 0.5 * dp, dp, 3 * dp, 0.5, 1.0 - 3 * dp, 1.0 - 0.5 * dp, 1.0]
    m = small_model(dp=dp, coefh=coefh, tank_length=1.0, tank_height=1.5, water_depth=1.0, gauges=xs,
                    probes=[], track_ids=[])
    np.testing.assert_allclose(m.gauges_eta(), 1.0, atol=0.01 * dp)


def test_a_flume_gauge_next_to_its_right_wall_and_by_its_inlet_buffer_reads_the_level():
    """A flume's right wall has the images; its inlet's BUFFER particles (water below the
    imposed surface) count in S, as DualSPHysics counts its inout particles: gauges at the
    inlet interface, x = 0, and at the wall read the still-water level."""
    from sph.inlets import build_flume

    sc = scene_from_dict({"run": {"duration": 1.0, "output_interval": 0.5},
                          "wave": {"theory": "stokes2", "height": 0.08, "period": 2.0, "depth": 1.0},
                          "sph": {"inlet": "uw", "dp": 0.05, "coefh": 1.5, "tank_length": 4.0, "tank_height": 1.4,
                                  "water_depth": 1.0, "damping_length": 1.0, "gauges": [0.0, 0.1, 2.0, 4.0]}})
    m = build_flume(sc.sph)
    np.testing.assert_allclose(m.gauges_eta(), 1.0, atol=0.01 * 0.05)
