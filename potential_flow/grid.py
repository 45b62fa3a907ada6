"""The sigma-transformed computational grid of the far field (2D vertical x-z).

The physical domain -h(x) <= z <= eta(x, t), 0 <= x <= length, is mapped on the
fixed unit strip 0 <= sigma <= 1 by sigma = (z + h(x)) / (eta(x, t) + h(x))
(Engsig-Karup, Bingham & Lindberg 2009, J. Comput. Phys. 228, eq. 9; the
OceanWave3D transform). z is upward from still water; sigma = 0 at the bed and 1 at
the free surface.

Node arrays are shaped (nx, nz): x along axis 0, sigma along the last axis, so a y
axis can be inserted as axis 1 later.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .stencils import derivative_matrix, stencil_weights, x_boundary_order

CLUSTERINGS = ("cosine", "sine", "uniform")


def sigma_nodes(nz: int, clustering: str = "cosine") -> np.ndarray:
    """nz sigma levels from 0 (bed) to 1 (surface).

    * ``uniform``: sigma_j = s_j = j / (nz - 1)
    * ``cosine``: sigma_j = cos(pi/2 (1 - s_j)) -- clustered toward the surface only
      (the spacing shrinks like 1 - cos near sigma = 1; OceanWave3D's "cosine" stretching)
    * ``sine``: sigma_j = (1 - cos(pi s_j)) / 2 -- Chebyshev-Gauss-Lobatto points,
      clustered toward both the surface and the bed.
    """
    if nz < 2:
        raise ValueError("nz >= 2")
    s = np.linspace(0.0, 1.0, nz)
    if clustering == "uniform":
        out = s
    elif clustering == "cosine":
        out = np.cos(0.5 * np.pi * (1.0 - s))
    elif clustering == "sine":
        out = 0.5 * (1.0 - np.cos(np.pi * s))
    else:
        raise ValueError(f"clustering {clustering!r} not in {CLUSTERINGS}")
    out[0], out[-1] = 0.0, 1.0
    return out


def piecewise_linear_depth(x: np.ndarray, bx, bh) -> np.ndarray:
    """h(x) by linear interpolation between bathymetry breakpoints (constant beyond)."""
    return np.interp(np.asarray(x, float), np.asarray(bx, float), np.asarray(bh, float))


@dataclass
class SigmaGrid:
    """x nodes, sigma nodes and the still-water depth h(x) at the x nodes.

    ``periodic``: nx nodes x_i = i dx, dx = length / nx (x = length is x = 0);
    otherwise nx nodes from 0 to length inclusive, dx = length / (nx - 1).
    """

    x: np.ndarray
    sigma: np.ndarray
    h: np.ndarray
    length: float
    periodic: bool
    order: int = 6

    @classmethod
    def build(cls, length: float, dx_target: float, nz: int, clustering: str = "cosine",
              periodic: bool = False, depth: float | None = None, bathymetry=None,
              order: int = 6) -> "SigmaGrid":
        """Uniform x nodes with spacing close to ``dx_target``; h from ``depth`` or
        ``bathymetry = (x_breakpoints, h_breakpoints)``."""
        if periodic:
            nx = max(4, int(round(length / dx_target)))
            x = np.arange(nx) * (length / nx)
        else:
            nx = max(4, int(round(length / dx_target)) + 1)
            x = np.linspace(0.0, length, nx)
        if bathymetry is not None:
            h = piecewise_linear_depth(x, *bathymetry)
        else:
            h = np.full(nx, float(depth))
        return cls(x=x, sigma=sigma_nodes(nz, clustering), h=h, length=float(length),
                   periodic=periodic, order=order)

    @property
    def nx(self) -> int:
        return self.x.size

    @property
    def nz(self) -> int:
        return self.sigma.size

    @property
    def shape(self) -> tuple[int, int]:
        return (self.nx, self.nz)

    @property
    def dx(self) -> float:
        return self.length / self.nx if self.periodic else self.length / (self.nx - 1)

    def x_stencil_weights(self, order: int, deriv: int):
        """(indices, weights) of the order-``order`` x-stencils on this grid, closed at
        non-periodic ends with ``x_boundary_order`` (every x-derivative of the model uses
        these)."""
        return stencil_weights(self.x, order, deriv, self.periodic, self.length, x_boundary_order(order))

    def x_derivative_matrix(self, order: int, deriv: int):
        """Sparse x-derivative matrix of :meth:`x_stencil_weights`."""
        return derivative_matrix(self.x, order, deriv, self.periodic, self.length, x_boundary_order(order))

    def depth_derivatives(self, order: int | None = None):
        """(h_x, h_xx) by the same finite differences as the solver uses.

        For a piecewise-linear bed this smooths the slope breaks over one stencil.
        OceanWave3D does so only for a bathymetry read from a file
        (DetermineBottomGradients = 1); its built-in Dingemans bar (submergedbar2D.f90)
        takes the exact piecewise-constant h_x and h_xx = 0. On the shoaling test
        (tests/potential_flow/test_shoaling.py, 24 ppw) that gives +0.30 / +0.80 % of K_s
        on the 1:10 / 1:20 slope against -0.10 / -0.06 % here (session-31 review).
        """
        p = order or self.order
        return self.x_derivative_matrix(p, 1) @ self.h, self.x_derivative_matrix(p, 2) @ self.h

    def z_nodes(self, eta: np.ndarray) -> np.ndarray:
        """Physical z (above still water) of every node for the surface eta, shape (nx, nz)."""
        return -self.h[:, None] + self.sigma[None, :] * (eta + self.h)[:, None]
