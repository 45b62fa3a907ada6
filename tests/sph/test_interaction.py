"""The numba kernels against their NumPy twins on random particle sets (1e-12)."""
import numpy as np
import pytest

from sph import kernels
from sph.boundaries import ghost_density, ghost_density_reference
from sph.eos import TaitEOS
from sph.gauges import point_sums, point_sums_reference
from sph.interaction import (DDT_BOUND_CANCEL, DDT_BOUND_SKIP, DDT_FOURTAKAS, DDT_MOLTENI, DDT_NONE,
                             VISC_ARTIFICIAL, VISC_LAMINAR, InteractionParams, interact, interact_reference)
from sph.neighbours import CellList
from sph.particles import BOUNDARY, BUFFER, FLUID, ParticleSet

DP = 0.02
H = np.sqrt(2) * DP


def random_set(n=400, seed=0):
    rng = np.random.default_rng(seed)
    pos = rng.uniform(0, 12 * H, (n, 2))
    ptype = rng.choice([FLUID, BOUNDARY, BUFFER], size=n, p=[0.6, 0.3, 0.1])
    vel = rng.normal(0, 1.0, (n, 2))
    eos = TaitEOS.from_swl(1000.0, 20.0, 9.81, 1.0)
    rho = 1000 + rng.normal(0, 5, n)
    ps = ParticleSet(pos, vel, rho, ptype, mass=1000 * DP * DP * rng.uniform(0.9, 1.1, n))
    ps.p[:] = eos.pressure(ps.rho)
    ps.add_array("ghost", pos + rng.normal(0, H, (n, 2)))
    cells = CellList(pos.min(0) - 2 * H, pos.max(0) + 2 * H, 2 * H)
    order = cells.build(ps.pos)
    ps.permute(order)
    cells.finish(ps.pos, ps.ptype)
    # move particles a little (less than skin/2): the list must stay valid
    ps.pos += rng.uniform(-0.35, 0.35, ps.pos.shape) * cells.skin / np.sqrt(2)
    assert not cells.needs_rebuild(ps.pos)
    return ps, cells, eos


CASES = [
    ("wendland", VISC_ARTIFICIAL, DDT_FOURTAKAS, DDT_BOUND_CANCEL, True),
    ("wendland", VISC_LAMINAR, DDT_MOLTENI, DDT_BOUND_SKIP, True),
    ("cubic", VISC_ARTIFICIAL, DDT_MOLTENI, DDT_BOUND_CANCEL, True),
    ("cubic", VISC_LAMINAR, DDT_FOURTAKAS, DDT_BOUND_SKIP, False),
    ("wendland", VISC_ARTIFICIAL, DDT_NONE, DDT_BOUND_CANCEL, True),
]


@pytest.mark.parametrize("dtype", [np.float64, np.float32])
@pytest.mark.parametrize("kernel,visc,ddt,dbound,bcont", CASES)
def test_fused_interaction_equals_reference(kernel, visc, ddt, dbound, bcont, dtype):
    ps, cells, eos = random_set()
    prm = InteractionParams(h=H, kernel_id=kernels.KERNEL_IDS[kernel], c0=eos.c0, rho0=1000.0, gamma=7.0,
                            B=eos.B, gravity=9.81, visc_mode=visc, alpha=0.05, nu=1e-2, ddt_mode=ddt,
                            ddt_bound=dbound, delta=0.1, bound_continuity=bcont)
    assert cells.nl is not None
    ar, ace, vdt = interact(ps, cells, prm, dtype=dtype)
    tol = 1e-12 if dtype == np.float64 else 2e-4
    ar_r, ace_r, vdt_r = interact_reference(ps.pos, ps.vel, ps.rho, ps.p, ps.mass, ps.ptype, prm)
    for got, ref in ((ar, ar_r), (ace, ace_r), (vdt, vdt_r)):
        scale = np.abs(ref).max()
        assert scale > 0
        np.testing.assert_allclose(got, ref, rtol=tol, atol=tol * scale)
    assert np.all(ace[ps.ptype != FLUID] == 0) and np.all(ar[ps.ptype == BUFFER] == 0)


def test_ghost_density_equals_reference():
    ps, cells, eos = random_set(seed=3)
    # particles moved since the sort (random_set): the search window's slack must cover it
    out = ghost_density(ps.pos, ps.rho, ps.mass, ps.ptype, ps.extra["ghost"], *cells.search_args(), H, 0, 1000.0)
    ref = ghost_density_reference(ps.pos, ps.rho, ps.mass, ps.ptype, ps.extra["ghost"], H, "wendland", 1000.0)
    np.testing.assert_allclose(out, ref, rtol=1e-12, atol=0)
    assert not np.allclose(out[ps.ptype == BOUNDARY], ps.rho[ps.ptype == BOUNDARY])


def test_mdbc_recovers_linear_density_field():
    """First-order corrected interpolation is exact for a linear field."""
    from sph.geometry import lattice_box
    fl = lattice_box(0, 0.6, 0, 0.6, DP)
    bd = np.array([[0.3, -0.01], [0.3, -0.05], [-0.03, 0.3]])
    ghost = np.array([[0.3, 0.01], [0.3, 0.05], [0.03, 0.3]])
    pos = np.concatenate([fl, bd])
    rho = 1000 + 30 * pos[:, 0] - 50 * pos[:, 1]
    ptype = np.r_[np.zeros(len(fl)), np.ones(3)].astype(np.int8)
    mass = rho * DP * DP
    ref = ghost_density_reference(pos, rho, mass, ptype, np.concatenate([np.full_like(fl, np.nan), ghost]),
                                  H, "wendland", 1000.0)
    np.testing.assert_allclose(ref[-3:], rho[-3:], rtol=1e-12)


def test_point_sums_equal_reference():
    ps, cells, eos = random_set(seed=5)
    pts = np.random.default_rng(2).uniform(0, 12 * H, (50, 2))
    out = point_sums(pts, ps.pos, ps.vel, ps.rho, ps.mass, ps.ptype, cells.cell_start, cells.lo, cells.size,
                     int(cells.nc[0]), int(cells.nc[1]), H, 0)
    ref = point_sums_reference(pts, ps.pos, ps.vel, ps.rho, ps.mass, ps.ptype, H, "wendland")
    np.testing.assert_allclose(out, ref, rtol=1e-12, atol=1e-12 * np.abs(ref).max())


def test_fourtakas_diffusion_vanishes_on_hydrostatic_column():
    """Fourtakas et al. (2019) leave a hydrostatic density field alone; Molteni does not."""
    from sph.geometry import lattice_box
    eos = TaitEOS.from_swl(1000.0, 20.0, 9.81, 1.0)
    pos = lattice_box(0, 0.4, 0, 1.0, DP)
    rho = eos.hydrostatic_density(1.0 - pos[:, 1], 9.81)
    ps = ParticleSet(pos, rho=rho, mass=1000 * DP * DP)
    ps.p[:] = eos.pressure(rho)
    cells = CellList(pos.min(0) - 2 * H, pos.max(0) + 2 * H, 2 * H)
    ps.permute(cells.build(ps.pos))
    cells.finish(ps.pos)
    out = {}
    for mode in (DDT_NONE, DDT_MOLTENI, DDT_FOURTAKAS):
        prm = InteractionParams(h=H, kernel_id=0, c0=eos.c0, rho0=1000.0, gamma=7.0, B=eos.B, gravity=9.81,
                                alpha=0.0, ddt_mode=mode)
        out[mode] = interact(ps, cells, prm)[0].copy()
    molteni = np.abs(out[DDT_MOLTENI] - out[DDT_NONE]).max()
    fourtakas = np.abs(out[DDT_FOURTAKAS] - out[DDT_NONE]).max()
    assert molteni > 1.0          # kg m-3 s-1: Molteni diffuses the hydrostatic gradient (surface, bed)
    # residual: second-order EOS nonlinearity (~1.5 % at 1 m depth)
    assert fourtakas < 3e-2 * molteni


@pytest.mark.parametrize("shape", ["linear", "quadratic", "cosine"])
def test_damping_kernel_equals_reference(shape):
    from sph.damping import DampingZone
    ps, _, _ = random_set(seed=7)
    zone = DampingZone(x0=4 * H, length=5 * H, strength=10.0, shape=shape)
    ps.add_array("vel_m1", ps.vel * 0.5)
    v0 = ps.vel.copy()
    ref = ParticleSet(ps.pos.copy(), ps.vel.copy(), ps.rho.copy(), ps.ptype.copy(), mass=ps.mass.copy())
    ref.add_array("vel_m1", ps.extra["vel_m1"].copy())
    zone.apply(ps, 0.01, ("vel", "vel_m1"))
    zone.apply_reference(ref, 0.01, ("vel", "vel_m1"))
    for name in ("vel", "vel_m1"):
        np.testing.assert_allclose(ps.get(name), ref.get(name), rtol=1e-12, atol=0)
    damped = (ps.ptype == FLUID) & (ps.pos[:, 0] > zone.x0)
    assert damped.sum() > 10
    assert np.all(ps.vel[~damped] == v0[~damped])
    assert np.all(np.abs(ps.vel[damped]) < np.abs(v0[damped]))


def test_damping_kernel_single_array_equals_reference():
    from sph.damping import DampingZone
    ps, _, _ = random_set(seed=8)
    ref = ParticleSet(ps.pos.copy(), ps.vel.copy(), ps.rho.copy(), ps.ptype.copy(), mass=ps.mass.copy())
    zone = DampingZone(x0=4 * H, length=5 * H, strength=10.0, shape="quadratic")
    zone.apply(ps, 0.01)
    zone.apply_reference(ref, 0.01)
    np.testing.assert_allclose(ps.vel, ref.vel, rtol=1e-12, atol=0)


def _resort(ps, cells):
    cells.adapt_skin()
    order = cells.build(ps.pos)
    ps.permute(order)
    cells.finish(ps.pos, ps.ptype)


def test_adaptive_skin_shrinks_for_slow_motion_and_keeps_the_list_exact():
    """A slow drift (1e-6 m per check) sets the skin to its floor, 0.02 x 2h; a fast one
    (1e-3 m per check) to its ceiling, 0.1 x 2h; in between 2 x TARGET_CHECKS x the
    displacement per check. The interaction over a list built with the narrow skin,
    after a move of 0.35 skin, still equals the brute-force reference."""
    from sph.neighbours import MIN_SKIN_FRACTION, TARGET_CHECKS

    ps, cells, eos = random_set(seed=3)
    support = 2 * H
    assert cells.skin == pytest.approx(0.1 * support)
    _resort(ps, cells)
    for step, expected in ((1e-3, 0.1 * support), (2e-5, 2 * TARGET_CHECKS * 2e-5),
                           (1e-6, MIN_SKIN_FRACTION * support)):
        base = ps.pos.copy()
        k = 0
        while True:
            k += 1
            if cells.needs_rebuild(base + np.array([k * step, 0.0])):
                break
        assert (k - 1) * step <= 0.5 * cells.skin * (1 + 1e-9) and k * step > 0.5 * cells.skin * (1 - 1e-9)
        ps.pos[:] = base + np.array([k * step, 0.0])
        _resort(ps, cells)
        assert cells.skin == pytest.approx(expected, rel=1e-9)
    assert MIN_SKIN_FRACTION * support < 2 * TARGET_CHECKS * 2e-5 < 0.1 * support
    rng = np.random.default_rng(4)
    ps.pos += rng.uniform(-0.35, 0.35, ps.pos.shape) * cells.skin / np.sqrt(2)
    assert not cells.needs_rebuild(ps.pos)
    prm = InteractionParams(h=H, kernel_id=kernels.KERNEL_IDS["wendland"], c0=eos.c0, rho0=1000.0, gamma=7.0,
                            B=eos.B, gravity=9.81, visc_mode=VISC_LAMINAR, nu=1e-2, ddt_mode=DDT_FOURTAKAS,
                            ddt_bound=DDT_BOUND_SKIP, delta=0.1, bound_continuity=True)
    ar, ace, vdt = interact(ps, cells, prm)
    ar_r, ace_r, vdt_r = interact_reference(ps.pos, ps.vel, ps.rho, ps.p, ps.mass, ps.ptype, prm)
    for got, ref in ((ar, ar_r), (ace, ace_r), (vdt, vdt_r)):
        assert np.abs(got - ref).max() <= 1e-12 * np.abs(ref).max()
