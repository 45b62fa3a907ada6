"""The sigma-transformed Laplace operator against exact harmonic functions."""
import numpy as np
import scipy.sparse.linalg as spla
import pytest

from potential_flow.grid import SigmaGrid, sigma_nodes
from potential_flow.laplace import FixedPatternOperator, LaplaceSolver, gmres_left, transform_coefficients
from potential_flow.stencils import derivative_matrix


def test_sigma_nodes():
    for c in ("uniform", "cosine", "sine"):
        s = sigma_nodes(9, c)
        assert s[0] == 0.0 and s[-1] == 1.0 and np.all(np.diff(s) > 0)
    s = sigma_nodes(9, "cosine")
    assert s[-1] - s[-2] < s[1] - s[0]  # clustered toward the surface


def _wavy(ppw, nz=17, order=6, solver="direct", **kw):
    h, k = 1.0, 1.0
    L = 2 * np.pi / k
    g = SigmaGrid.build(L, L / ppw, nz, "cosine", periodic=True, depth=h, order=order)
    eta = 0.1 * np.cos(k * g.x) + 0.03 * np.sin(2 * k * g.x)
    Dx = derivative_matrix(g.x, order, 1, True, L)
    Dxx = derivative_matrix(g.x, order, 2, True, L)
    s = LaplaceSolver(g, order, solver=solver, **kw)
    s.set_surface(eta, Dx @ eta, Dxx @ eta)
    exact = lambda x, z: np.cosh(k * (z + h)) * np.cos(k * x)  # noqa: E731
    phi = s.solve(exact(g.x, eta))
    w_exact = k * np.sinh(k * (eta + h)) * np.cos(k * g.x)
    return s, phi, np.abs(s.surface_w(phi) - w_exact).max(), \
        np.abs(phi - exact(g.x[:, None], g.z_nodes(eta))).max()


def test_solution_on_wavy_surface_converges():
    e1 = _wavy(16)[2]
    e2 = _wavy(32)[2]
    assert e2 < 2e-5
    assert e1 / e2 > 2 ** 4.5  # ~ 6th order


@pytest.mark.parametrize("use_numba", [False, True])
def test_gmres_matches_direct(use_numba):
    s, phi_d, ew_d, _ = _wavy(32)
    s2, phi_g, ew_g, _ = _wavy(32, solver="gmres", rtol=1e-12, atol=1e-13, use_numba=use_numba)
    assert np.abs(phi_g - phi_d).max() < 1e-10
    assert 0 < s2.iterations < 40


def test_numba_and_numpy_gmres_agree():
    s, _, _, _ = _wavy(24, solver="gmres", use_numba=True)
    n = s.op.n
    rng = np.random.default_rng(1)
    b = rng.standard_normal(n)
    x0 = np.zeros(n)
    if s._numba is None:
        pytest.skip("numba not available")
    xn, itn, rn = s._numba.solve(s.op.data, b, x0, 1e-10, 0.0, 30, 300)
    xp, itp, rp = gmres_left(s.matvec, s.precond, b, x0, 1e-10, 0.0, 30, 300)
    assert itn == itp
    np.testing.assert_allclose(xn, xp, rtol=1e-8, atol=1e-10)


def test_sloping_bed_operator_is_consistent():
    """phi = (x + 1) z is harmonic and satisfies dphi/dn = 0 on the bed h^2 = (x+1)^2 + 1/2:
    the discrete operator applied to it vanishes at interior and bed rows as dx -> 0."""
    res = []
    for nx in (21, 41):
        g = SigmaGrid.build(1.0, 1.0 / (nx - 1), 17, "uniform", periodic=False, depth=1.0)
        g.h = np.sqrt((g.x + 1) ** 2 + 0.5)
        s = LaplaceSolver(g, 4, solver="direct", walls=True)
        eta = 0.05 * np.sin(3 * g.x)
        Dx = derivative_matrix(g.x, 4, 1)
        Dxx = derivative_matrix(g.x, 4, 2)
        s.set_surface(eta, Dx @ eta, Dxx @ eta)
        phi = ((g.x[:, None] + 1) * g.z_nodes(eta)).ravel()
        r = (s.op.matrix() @ phi).reshape(g.shape)
        # rows away from the walls (the wall condition phi_x = 0 does not hold here)
        res.append(np.abs(r[3:-3, :-1]).max())
    assert res[1] < res[0] / 4 and res[1] < 1e-2


def test_walls_standing_mode():
    """cos(kx) cosh(k(z+h)) with k L = pi satisfies the wall and bed conditions."""
    h = 0.5
    L = 2.0
    k = np.pi / L
    g = SigmaGrid.build(L, L / 40, 13, "cosine", periodic=False, depth=h, order=6)
    s = LaplaceSolver(g, 6, solver="gmres", rtol=1e-12, atol=1e-14)
    z = np.zeros(g.nx)
    s.set_surface(z, z, z)
    phi = s.solve(np.cos(k * g.x) * np.cosh(k * h))
    np.testing.assert_allclose(s.surface_w(phi), k * np.sinh(k * h) * np.cos(k * g.x), atol=2e-5)


def test_numba_coefficients_and_assembly_match_numpy():
    g = SigmaGrid.build(3.0, 0.1, 9, "cosine", periodic=False, depth=0.7, order=6)
    g.h = 0.7 - 0.1 * np.sin(g.x)
    eta = 0.05 * np.cos(2 * g.x)
    Dx = derivative_matrix(g.x, 6, 1)
    Dxx = derivative_matrix(g.x, 6, 2)
    a = LaplaceSolver(g, 6, solver="gmres", use_numba=True)
    b = LaplaceSolver(g, 6, solver="gmres", use_numba=False)
    for s in (a, b):
        s.set_surface(eta, Dx @ eta, Dxx @ eta)
    for ca, cb in zip(a.coeffs, b.coeffs):
        np.testing.assert_allclose(ca, cb, rtol=1e-13, atol=1e-13)
    np.testing.assert_allclose(a.op.data, b.op.data, rtol=1e-12, atol=1e-10)


@pytest.mark.parametrize("periodic", [True, False])
def test_matrix_free_operator_and_fused_gmres_match_assembled(periodic):
    """The fused fast path (matrix-free operator, split LU) is the assembled operator and
    its LU, to rounding; the fused GMRES converges to the same solution."""
    g = SigmaGrid.build(3.0, 0.1, 9, "cosine", periodic=periodic, depth=0.7, order=6)
    if not periodic:
        g.h = 0.7 - 0.1 * np.sin(g.x)
    eta = 0.05 * np.cos(2 * np.pi * g.x / 3.0)
    Dx = derivative_matrix(g.x, 6, 1, periodic, 3.0)
    Dxx = derivative_matrix(g.x, 6, 2, periodic, 3.0)
    s = LaplaceSolver(g, 6, solver="gmres", use_numba=True, rtol=1e-12, atol=0.0)
    if s._fused is None:
        pytest.skip("numba not available")
    s.set_surface(eta, Dx @ eta, Dxx @ eta)
    rng = np.random.default_rng(3)
    v = rng.standard_normal(s.op.n)
    A = s.op.matrix()
    np.testing.assert_allclose(s._fused.matvec(s._cbuf, v), A @ v, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(s._fused.precond(v), s.lu.solve(v), rtol=1e-10, atol=1e-10)
    b = rng.standard_normal(s.op.n)
    x, it, res = s._fused.solve(s._cbuf, b, np.zeros_like(b), 1e-12, 0.0, 30, 300)
    np.testing.assert_allclose(x, spla.spsolve(A.tocsc(), b), rtol=1e-8, atol=1e-8)
    _, it2, _ = s._numba.solve(s.op.data, b, np.zeros_like(b), 1e-12, 0.0, 30, 300)
    assert abs(it - it2) <= 1


@pytest.mark.parametrize("permc", ["NATURAL", "COLAMD"])
def test_split_lu_solve_with_and_without_permutations(permc):
    """The fused path's M^-1: the natural-order factors run in place (no permuted copies),
    others through their row and column permutations; both equal SuperLU's own solve."""
    g = SigmaGrid.build(3.0, 0.1, 9, "cosine", periodic=False, depth=0.7, order=6)
    s = LaplaceSolver(g, 6, solver="gmres", use_numba=True)
    if s._fused is None:
        pytest.skip("numba not available")
    from potential_flow._gmres_numba import FusedGMRES
    pre = FixedPatternOperator(g, 2, 2, True)
    z = np.zeros(g.nx)
    hx, hxx = g.depth_derivatives(2)
    pre.update(transform_coefficients(g, z, z, z, hx, hxx, True))
    opts = dict(permc_spec="NATURAL", diag_pivot_thresh=0.0) if permc == "NATURAL" else dict(permc_spec="COLAMD")
    lu = spla.splu(pre.matrix().tocsc(), **opts)
    op = s.op
    F = FusedGMRES(lu, op.ix, op.wx, op.iz, op.wz, g.nx, g.nz)
    assert (F.lu_args[-2].size == 0) == (permc == "NATURAL")   # perm_r
    v = np.random.default_rng(4).standard_normal(op.n)
    np.testing.assert_allclose(F.precond(v), lu.solve(v), rtol=1e-10, atol=1e-12)


def test_coefficients_can_be_set_as_an_old_checkpoint_restores_them():
    """Checkpoints written before ``coeffs`` became a property hold it as an attribute."""
    g = SigmaGrid.build(3.0, 0.1, 9, "cosine", periodic=True, depth=0.7, order=6)
    s = LaplaceSolver(g, 6, solver="gmres", use_numba=True)
    z = np.zeros(g.nx)
    s.set_surface(z, z, z)
    old = tuple(np.array(c) for c in s.coeffs)
    s.coeffs = old
    assert s.coeffs is old


@pytest.mark.parametrize("cover", [0.0, 0.5, 0.98, 1.0])
def test_padded_triangular_sweeps_equal_scipy(cover):
    """The fused path's triangular factors, padded to a width that ``cover`` of the rows fit
    with the rest in CSR (all rows overflowing at 0, none at 1), solve as SciPy's
    triangular solves do, with ``y`` distinct from ``b`` or the same array."""
    from scipy.sparse.linalg import spsolve_triangular
    from potential_flow._gmres_numba import _split_triangular, _triangular_sweeps
    g = SigmaGrid.build(3.0, 0.1, 9, "cosine", periodic=False, depth=0.7, order=6)
    pre = FixedPatternOperator(g, 2, 2, True)
    z = np.zeros(g.nx)
    hx, hxx = g.depth_derivatives(2)
    pre.update(transform_coefficients(g, z, z, z, hx, hxx, True))
    lu = spla.splu(pre.matrix().tocsc(), permc_spec="NATURAL", diag_pivot_thresh=0.0)
    lower = _split_triangular(lu.L, True, cover)
    upper = _split_triangular(lu.U, False, cover)
    lengths = np.diff(lu.L.tocsr().indptr) - 1          # strict part: the diagonal off
    width = lower[0].shape[1]
    assert np.mean(lengths <= width) >= cover
    assert lower[2].size == np.maximum(lengths - width, 0).sum()   # the excess, in CSR
    if cover == 1.0:
        assert width == lengths.max() and lower[2].size == 0
    b = np.random.default_rng(5).standard_normal(pre.n)
    ref = spsolve_triangular(lu.U.tocsr(), spsolve_triangular(lu.L.tocsr(), b, lower=True), lower=False)
    y = np.full_like(b, np.nan)            # what the padding reads must not leak in
    _triangular_sweeps(*lower, *upper, b, y)
    np.testing.assert_allclose(y, ref, rtol=1e-10, atol=1e-12)
    same = b.copy()
    _triangular_sweeps(*lower, *upper, same, same)
    np.testing.assert_allclose(same, ref, rtol=1e-10, atol=1e-12)
