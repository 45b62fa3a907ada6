"""Flexible-order finite-difference weights (Fornberg 1988) and stencils on 1D node sets.

Fornberg, B. (1988), "Generation of finite difference formulas on arbitrarily spaced
grids", Math. Comp. 51, 699-706: the weights c[k, m] such that
f^(m)(z) ~ sum_k c[k, m] f(x_k) for any node set x_k.

A stencil of ``order`` p uses p + 1 nodes (centred where possible, shifted inward
-- off-centred, same size -- near non-periodic boundaries; OceanWave3D does the same).
The centred first and second derivatives are then accurate to O(dx^p); the
off-centred second derivative at a boundary is O(dx^(p-1)).

Boundary closure in x: with walls, the one-sided 9-node stencils of order 8 make the
discrete Dirichlet-to-Neumann operator of the sigma-transformed Laplace problem
non-normal, with complex eigenvalues mu (|Im mu| up to 4.3 m^-1 on an 8 m flume, 129
nodes): a free-surface mode at the wall then grows as exp(1.4 t) (1/s), whatever nz.
Orders 2, 4, 6 give real, non-negative eigenvalues. So order 8 closes with order-6
stencils on the nodes within four of a wall (``x_boundary_order``, the same window of 9
nodes with two zero weights, so the sparse pattern does not change): the eigenvalues are
then real (growth below 1e-6 /s), at the accuracy of order 6 next to the wall (the common
remedy for high-order one-sided closures; Carpenter, Gottlieb & Abarbanel 1993,
J. Comput. Phys. 108, 272-295). tests/potential_flow/test_stencils.py checks both.

The wall itself is closed by these one-sided stencils: its Laplace row becomes
phi_x + s_x phi_s = 0, and eta_x, eta_xx and phi_s,x at the wall node come from the same
one-sided stencils. OceanWave3D (BuildLinearSystem.f90, UpdateGhostLayerX) carries a ghost
column instead and imposes eta_x = phi_s,x = 0 there, a symmetry plane. On a standing
mode in a tank one wavelength long (ka = 0.03, kh = 1.57, nz 9, Courant 0.5, 5 periods,
against the same mode on a periodic grid) the one-sided closure is 0.75 / 0.61 / 0.62 %
of the amplitude off at 16 ppw (orders 4 / 6 / 8) and 0.036 / 0.009 / 0.008 % at 32 ppw
(session-31 review). Only ``farfield.boundary = "walls"`` meets it; in the relaxation
flumes the walls lie inside the zones.
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp

ORDERS = (2, 4, 6, 8)
#: the order of the stencils next to a non-periodic end in x (module docstring)
X_BOUNDARY_ORDER = {8: 6}


def x_boundary_order(order: int) -> int:
    return X_BOUNDARY_ORDER.get(order, order)


def fornberg_weights(z: float, x: np.ndarray, m: int) -> np.ndarray:
    """Weights c[k, d] for the d-th derivative (d = 0..m) at z from values at nodes x[k]."""
    x = np.asarray(x, float)
    n = x.size
    c = np.zeros((n, m + 1))
    c1 = 1.0
    c4 = x[0] - z
    c[0, 0] = 1.0
    for i in range(1, n):
        mn = min(i, m)
        c2 = 1.0
        c5 = c4
        c4 = x[i] - z
        for j in range(i):
            c3 = x[i] - x[j]
            c2 *= c3
            if j == i - 1:
                for d in range(mn, 0, -1):
                    c[i, d] = c1 * (d * c[i - 1, d - 1] - c5 * c[i - 1, d]) / c2
                c[i, 0] = -c1 * c5 * c[i - 1, 0] / c2
            for d in range(mn, 0, -1):
                c[j, d] = (c4 * c[j, d] - d * c[j, d - 1]) / c3
            c[j, 0] = c4 * c[j, 0] / c3
        c1 = c2
    return c


def stencil_indices(n: int, size: int, periodic: bool) -> np.ndarray:
    """(n, size) node indices of the stencil of each node: centred, shifted inward at ends."""
    size = min(size, n)
    r = size // 2
    i = np.arange(n)[:, None]
    k = np.arange(size)[None, :]
    if periodic:
        return (i - r + k) % n
    start = np.clip(np.arange(n) - r, 0, n - size)
    return start[:, None] + k


def stencil_weights(nodes: np.ndarray, order: int, derivs: int = 2, periodic: bool = False,
                    length: float | None = None, boundary_order: int | None = None):
    """Stencil indices (n, s) and weights (derivs + 1, n, s) at every node.

    ``nodes`` increasing; for ``periodic`` the period ``length`` unwraps the stencil.
    ``boundary_order`` (non-periodic, below ``order``): the nodes within order/2 of either
    end use the boundary_order + 1 nodes of their window nearest that end (zero weights on
    the others), i.e. centred or off-centred stencils of that lower order.
    """
    nodes = np.asarray(nodes, float)
    n = nodes.size
    idx = stencil_indices(n, order + 1, periodic)
    s = idx.shape[1]
    w = np.zeros((derivs + 1, n, s))
    for i in range(n):  # one small Fornberg call per node set position (setup only)
        xs = nodes[idx[i]].copy()
        if periodic:
            r = s // 2
            offs = np.arange(s) - r
            xs = nodes[i] + offs * (length / n)  # uniform periodic grid
        w[:, i, :] = fornberg_weights(nodes[i], xs, derivs).T
    if not periodic and boundary_order is not None and boundary_order < order and n > s:
        r, m = order // 2, boundary_order + 1
        for i in [*range(r), *range(n - r, n)]:
            sub = np.arange(m) if i < r else np.arange(s - m, s)
            w[:, i, :] = 0.0
            w[:, i, sub] = fornberg_weights(nodes[i], nodes[idx[i, sub]], derivs).T
    return idx, w


def derivative_matrix(nodes: np.ndarray, order: int, deriv: int, periodic: bool = False,
                      length: float | None = None, boundary_order: int | None = None) -> sp.csr_matrix:
    """Sparse (n, n) matrix of the ``deriv``-th derivative of the given order."""
    idx, w = stencil_weights(nodes, order, deriv, periodic, length, boundary_order)
    n, s = idx.shape
    rows = np.repeat(np.arange(n), s)
    return sp.csr_matrix((w[deriv].ravel(), (rows, idx.ravel())), shape=(n, n))


def lagrange_weights(nodes: np.ndarray, xq: np.ndarray, size: int, periodic: bool = False,
                     length: float | None = None):
    """Interpolation stencils (nq, s) and Lagrange weights (nq, s) at query points xq.

    Vectorised over the query points; the stencil of ``size`` nodes is centred on the
    interval holding each point (shifted inward at non-periodic ends).
    """
    nodes = np.asarray(nodes, float)
    xq = np.atleast_1d(np.asarray(xq, float))
    n = nodes.size
    size = min(size, n)
    if periodic:
        dx = length / n
        xr = np.mod(xq - nodes[0], length)
        left = np.floor(xr / dx).astype(int)
        start = left - (size - 1) // 2
        k = np.arange(size)
        idx = (start[:, None] + k) % n
        pos = nodes[0] + (start[:, None] + k) * dx
        xx = nodes[0] + xr
    else:
        left = np.clip(np.searchsorted(nodes, xq, side="right") - 1, 0, n - 2)
        start = np.clip(left - (size - 1) // 2, 0, n - size)
        idx = start[:, None] + np.arange(size)
        pos = nodes[idx]
        xx = xq
    w = np.ones_like(pos)
    for k in range(size):
        for m in range(size):
            if m != k:
                w[:, k] *= (xx - pos[:, m]) / (pos[:, k] - pos[:, m])
    return idx, w
