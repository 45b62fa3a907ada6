import numpy as np
import pytest

from potential_flow.stencils import (derivative_matrix, fornberg_weights, lagrange_weights,
                                     stencil_indices, stencil_weights, x_boundary_order)


def test_fornberg_classical_weights():
    # textbook centred weights (Fornberg 1988, table 1)
    c = fornberg_weights(0.0, np.arange(-2, 3, dtype=float), 2)
    np.testing.assert_allclose(c[:, 1], [1 / 12, -2 / 3, 0, 2 / 3, -1 / 12], atol=1e-14)
    np.testing.assert_allclose(c[:, 2], [-1 / 12, 4 / 3, -5 / 2, 4 / 3, -1 / 12], atol=1e-13)
    # one-sided 2nd-order first derivative: (-3, 4, -1) / 2
    c = fornberg_weights(0.0, np.array([0.0, 1.0, 2.0]), 1)
    np.testing.assert_allclose(c[:, 1], [-1.5, 2.0, -0.5], atol=1e-14)


@pytest.mark.parametrize("order", [2, 4, 6, 8])
def test_polynomial_exactness_on_stretched_nodes(order):
    x = np.sin(0.5 * np.pi * np.linspace(0, 1, 13))  # non-uniform
    D1 = derivative_matrix(x, order, 1)
    D2 = derivative_matrix(x, order, 2)
    p = x ** order   # degree = order: exact for a stencil of order + 1 nodes
    np.testing.assert_allclose(D1 @ p, order * x ** (order - 1), atol=1e-9)
    np.testing.assert_allclose(D2 @ p, order * (order - 1) * x ** (order - 2), atol=1e-7)


@pytest.mark.parametrize("order", [2, 4, 6, 8])
def test_observed_order_centred_periodic(order):
    errs = []
    for n in (32, 64):
        L = 2 * np.pi
        x = np.arange(n) * L / n
        D = derivative_matrix(x, order, 1, periodic=True, length=L)
        errs.append(np.abs(D @ np.sin(3 * x) - 3 * np.cos(3 * x)).max())
    assert abs(np.log2(errs[0] / errs[1]) - order) < 0.3


def test_stencils_stay_inside():
    idx = stencil_indices(10, 7, periodic=False)
    assert idx.min() == 0 and idx.max() == 9 and idx.shape == (10, 7)


@pytest.mark.parametrize("periodic", [True, False])
@pytest.mark.parametrize("order,n", [(4, 23), (6, 40), (8, 9), (8, 31)])
def test_compiled_stencil_apply_equals_numpy(periodic, order, n):
    """``_gmres_numba.stencil_apply`` (the x-derivatives of the surface fields in the
    compiled stage, the compiled step and ``model._StencilDerivative``) against its NumPy
    twin out[i] = sum_a w[i, a] f[idx[i, a]] and the sparse matrix the NumPy path applies:
    first and second derivatives on every row (the wrapped rows of a periodic grid, the
    one-sided and lower-order boundary rows of a walled one), random data, stretched
    nodes, and a grid of a single stencil (n = order + 1)."""
    stencil_apply = pytest.importorskip("potential_flow._gmres_numba").stencil_apply
    rng = np.random.default_rng(order + n)
    length = 3.0
    x = (np.arange(n) * length / n if periodic
         else length * np.sin(0.5 * np.pi * np.linspace(0, 1, n)) ** 2)   # non-uniform, walls
    f = rng.standard_normal(n)
    bo = None if periodic else x_boundary_order(order)
    idx, w = stencil_weights(x, order, 2, periodic, length, bo)
    for deriv in (1, 2):
        wd = np.ascontiguousarray(w[deriv])
        got = stencil_apply(np.ascontiguousarray(idx, np.int64), wd, f, np.full(n, np.nan))
        np.testing.assert_allclose(got, (wd * f[idx]).sum(1), rtol=1e-12, atol=1e-12 * np.abs(wd).max())
        D = derivative_matrix(x, order, deriv, periodic, length, bo)
        np.testing.assert_allclose(got, D @ f, rtol=1e-12, atol=1e-12 * np.abs(wd).max())


def test_lagrange_interpolation():
    L = 3.0
    x = np.arange(24) * L / 24
    xq = np.array([0.01, 1.234, 2.99])
    idx, w = lagrange_weights(x, xq, 7, periodic=True, length=L)
    f = np.sin(2 * np.pi * x / L)
    np.testing.assert_allclose((w * f[idx]).sum(1), np.sin(2 * np.pi * xq / L), atol=1e-6)


def test_boundary_closure_is_exact_to_its_order_and_keeps_the_pattern():
    from potential_flow.stencils import stencil_weights
    x = np.linspace(0.0, 1.0, 21)
    idx, w = stencil_weights(x, 8, 2, boundary_order=6)
    idx8, w8 = stencil_weights(x, 8, 2)
    np.testing.assert_array_equal(idx, idx8)          # same sparse pattern
    np.testing.assert_allclose(w[:, 4:-4], w8[:, 4:-4])  # interior untouched
    for i in [*range(4), *range(17, 21)]:
        assert np.count_nonzero(w[1, i]) <= 7
        p = x[idx[i]] ** 6                               # degree 6: exact
        assert w[1, i] @ p == pytest.approx(6 * x[i] ** 5, abs=1e-8)
        assert w[2, i] @ p == pytest.approx(30 * x[i] ** 4, abs=1e-6)


def _wall_dtn_growth(order, nz=9, L=4.0, nx=65, h=1.0, g=9.81):
    """Largest growth rate Re(lambda) of the linearised free-surface system
    eta_t = D phi_s, phi_s_t = -g eta (lambda^2 = -g mu for the eigenvalues mu of the
    discrete Dirichlet-to-Neumann operator D) in a flume with walls at both ends."""
    from potential_flow.grid import SigmaGrid
    from potential_flow.laplace import LaplaceSolver
    grid = SigmaGrid.build(L, L / (nx - 1), nz, "cosine", periodic=False, depth=h, order=order)
    s = LaplaceSolver(grid, order, solver="direct", walls=True)
    z = np.zeros(grid.nx)
    s.set_surface(z, z, z)
    D = np.column_stack([s.surface_w(s.solve(e)) for e in np.eye(grid.nx)])
    mu = np.linalg.eigvals(D)
    return float(np.abs(np.sqrt(-g * mu.astype(complex)).real).max())


def test_walled_free_surface_operator_is_neutrally_stable(monkeypatch):
    """The exact problem has real, non-negative DtN eigenvalues (a neutral system). With
    one-sided order-8 stencils at the walls the discrete operator has complex ones and a wall
    mode grows (measured 1.4 /s on an 8 m flume of 129 nodes); the order-6 closure removes it."""
    import potential_flow.stencils as st
    for order in (4, 6, 8):
        assert _wall_dtn_growth(order) < 1e-3
    monkeypatch.setattr(st, "X_BOUNDARY_ORDER", {})
    assert _wall_dtn_growth(8) > 0.1
