"""Solid boundaries made of fixed boundary particles.

DBC (Crespo et al. 2007): boundary particles never move; their density evolves with
the continuity equation summed over fluid neighbours (computed in the fused
interaction) and their pressure follows the equation of state, so fluid approaching
a wall compresses them and is pushed back. As DualSPHysics (ComputeVerletVarsBound)
the boundary density is not allowed below rho0.

mDBC (English et al. 2022): each boundary particle a has a ghost node g mirrored into
the fluid across the wall. Before each interaction the fluid density and its gradient
at g are found with the first-order (Liu & Liu 2006) corrected SPH interpolation

    [ S W        S x_bg W        S z_bg W       ] [rho_g    ]   [ S rho_b W       ]
    [ S W_x      S x_bg W_x      S z_bg W_x     ] [d rho/dx ] = [ S rho_b W_x     ]
    [ S W_z      S x_bg W_z      S z_bg W_z     ] [d rho/dz ]   [ S rho_b W_z     ]

(S = sum over fluid and buffer b of V_b = m_b / rho_b, x_bg = x_b - x_g, W_x = dW/dx_g),
and extrapolated to the particle: rho_a = rho_g + (r_a - r_g) . grad rho_g. Where the
matrix is near singular (det < 1e-3) the Shepard value sum V rho W / sum V W is used;
with no fluid near the ghost rho_a = rho0. Boundary velocity is the wall's (zero).
DualSPHysics (JSphCpu_mdbc.cpp) takes the first-order value where |det| >= 1e-3, so the two
differ only at det <= -1e-3, which no sampled wall evaluation reached (session 38,
benchmarks/mdbc_determinant.py, every 100th refresh: 0 of 145,000 in a dam break with coefh
1.5, 0 of 132,000 with coefh 1, 0 of 677,000 on stokes2_intermediate at dp 0.04 with Inlet UW
and 0 of 211,000 with InOut U+; 1.3-3.8 % had |det| < 1e-3).

As with DBC, the wall density is then held at rho0 or above, so a wall never pulls fluid
towards it. DualSPHysics (JSphCpu_mdbc.cpp) keeps the extrapolated value in its ghost pass
and applies its rho0 floor only in the integrator, so its predictor interaction can feel
suction at a wall. Measured against that rule (session 31 review, 1 thread): in a
sloshing tank (mDBC, coefh 1.5, dp 0.02, 2 periods) 0.24 % of the wet wall evaluations
fell below rho0, by under 0.1 kg m-3, the period moved by 0.02 % and the amplitude by
about 0.1 % a period; in a dam break (0.4 m column, dp 0.02, 0.6 s) 5.4 % fell below,
down to 887 kg m-3, and the gauges moved by 1-4 mm. The wave scenes keep the floor.
"""
from __future__ import annotations

import numpy as np
from numba import njit, prange

from sph import kernels
from sph.particles import BOUNDARY

DETERM_LIMIT = 1e-3


class DBC:
    name = "dbc"
    evolves_density = True

    def prepare(self, model) -> None:
        """Nothing to do before the interaction: the density evolves by continuity."""

    def clamp(self, model, rho: np.ndarray) -> None:
        b = model.particles.ptype == BOUNDARY
        rho[b] = np.maximum(rho[b], model.eos.rho0)


class MDBC(DBC):
    name = "mdbc"
    evolves_density = False

    def prepare(self, model) -> None:
        ps = model.particles
        cells = model.cells
        rho_new = ghost_density(ps.pos, ps.rho, ps.mass, ps.ptype, ps.extra["ghost"], *cells.search_args(),
                                model.h, model.kernel_id, model.eos.rho0)
        b = ps.ptype == BOUNDARY
        ps.rho[b] = np.maximum(rho_new[b], model.eos.rho0)


@njit(inline="always", cache=True)
def _solve3(a, rhs):
    """Cramer's rule for the 3 x 3 system ``a x = rhs`` (``a`` a row-major 9-tuple):
    (det, x0, x1, x2); x = 0 where |det| < 1e-300."""
    a00, a01, a02, a10, a11, a12, a20, a21, a22 = a
    r0, r1, r2 = rhs
    det = (a00 * (a11 * a22 - a12 * a21) - a01 * (a10 * a22 - a12 * a20) + a02 * (a10 * a21 - a11 * a20))
    if abs(det) < 1e-300:
        return det, 0.0, 0.0, 0.0
    x0 = (r0 * (a11 * a22 - a12 * a21) - a01 * (r1 * a22 - a12 * r2) + a02 * (r1 * a21 - a11 * r2)) / det
    x1 = (a00 * (r1 * a22 - a12 * r2) - r0 * (a10 * a22 - a12 * a20) + a02 * (a10 * r2 - r1 * a20)) / det
    x2 = (a00 * (a11 * r2 - r1 * a21) - a01 * (a10 * r2 - r1 * a20) + r0 * (a10 * a21 - a11 * a20)) / det
    return det, x0, x1, x2


@njit(cache=True, error_model="numpy", fastmath={"reassoc", "contract", "nsz", "arcp"})
def corrected_sums(gx, gz, pos, rho, mass, ptype, fluid_only, strip_start, lo, size, strips, ncx, ncz, slack, h,
                   kernel_id):
    """Moment matrix A (a row-major 9-tuple) and right-hand side (a 3-tuple) of the
    first-order (Liu & Liu) corrected interpolation of density at the point (gx, gz) from
    its neighbours: boundary particles are skipped, and with ``fluid_only`` buffer
    particles too. Shared by the mDBC ghost nodes and the inlets' mirrored density.

    The cell grid is given as by :meth:`sph.neighbours.CellList.search_args`: only the
    rows and x-strips within 2h + ``slack`` of the point are scanned (``slack`` = how far
    a particle may have moved since the sort), about half the 3 x 3 cells.

    The candidate loop is branch-free (a candidate outside the support, or of a skipped
    type, gets a zero volume; selects instead of ifs), so that it vectorises: the ghost
    densities of the reference case at dp 0.02 (4,815 boundary particles) cost 1.3 ms
    instead of 2.0 ms per step on 2 threads (medians of 30)."""
    support2 = 4.0 * h * h
    reach = 2.0 * h + slack
    nsx = ncx * strips
    w = size / strips
    s0 = min(max(int(np.floor((gx - reach - lo[0]) / w)), 0), nsx - 1)
    s1 = min(max(int(np.floor((gx + reach - lo[0]) / w)), 0), nsx - 1)
    r0 = min(max(int(np.floor((gz - reach - lo[1]) / size)), 0), ncz - 1)
    r1 = min(max(int(np.floor((gz + reach - lo[1]) / size)), 0), ncz - 1)
    a00, a01, a02, a10, a11, a12, a20, a21, a22 = 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    b0, b1, b2 = 0.0, 0.0, 0.0
    for row in range(r0, r1 + 1):
        j0 = strip_start[row * nsx + s0]
        j1 = strip_start[row * nsx + s1 + 1]
        for b in range(j0, j1):
            t = ptype[b]
            dx = gx - pos[b, 0]
            dz = gz - pos[b, 1]
            r2 = dx * dx + dz * dz
            keep = (r2 < support2) & (t != 1) & ((t == 0) | (not fluid_only))
            r = np.sqrt(r2)
            rb = rho[b]
            v = mass[b] / rb       # loaded for every candidate: a load under the condition kept
            v = v if keep else 0.0  # the loop scalar on AMD Zen 2 (LLVM cannot speculate it)
            vw = v * kernels.w_nb(kernel_id, r, h)
            f = kernels.f_nb(kernel_id, r, h)
            fac = v * f if r2 >= 1e-18 else 0.0
            wx = fac * dx
            wz = fac * dz
            a00 += vw
            a01 -= vw * dx
            a02 -= vw * dz
            a10 += wx
            a11 -= wx * dx
            a12 -= wx * dz
            a20 += wz
            a21 -= wz * dx
            a22 -= wz * dz
            b0 += vw * rb
            b1 += wx * rb
            b2 += wz * rb
    return (a00, a01, a02, a10, a11, a12, a20, a21, a22), (b0, b1, b2)


@njit(parallel=True, cache=True)
def ghost_density(pos, rho, mass, ptype, ghost, strip_start, lo, size, strips, ncx, ncz, slack, h, kernel_id,
                  rho0):
    """Density of every BOUNDARY particle from its ghost node (corrected interpolation,
    Shepard where the moment matrix is singular, rho0 with no fluid around); other
    particles keep theirs. The loop runs over the boundary particles' indices: they lie
    in a few rows of cells (the bed), so a loop over all particles gave one thread
    nearly all the work."""
    out = rho.copy()
    targets = np.flatnonzero(ptype == 1)
    for i in prange(targets.shape[0]):
        a = targets[i]
        gx = ghost[a, 0]
        gz = ghost[a, 1]
        A, rhs = corrected_sums(gx, gz, pos, rho, mass, ptype, False, strip_start, lo, size, strips, ncx, ncz,
                                slack, h, kernel_id)
        det, rg, drx, drz = _solve3(A, rhs)
        if det >= 1e-3:
            out[a] = rg + (pos[a, 0] - gx) * drx + (pos[a, 1] - gz) * drz
        elif A[0] > 0.0:
            out[a] = rhs[0] / A[0]
        else:
            out[a] = rho0
    return out


def moment_system(pos, rho, mass, use, ghost_xz, h, kernel_name):
    """The corrected interpolation's 3x3 moment matrix A and right-hand side at one ghost
    node (module docstring), in NumPy over the particles where the mask ``use`` is true
    (the walls: fluid and buffer; an inlet's mirrored density: fluid); None where none lies
    within the support."""
    fl = use
    d = ghost_xz - pos[fl]
    r = np.hypot(d[:, 0], d[:, 1])
    s = r < 2.0 * h
    if not s.any():
        return None
    d, r, v, rb = d[s], r[s], (mass[fl] / rho[fl])[s], rho[fl][s]
    w = kernels.kernel_w(kernel_name, r, h)
    grad = kernels.kernel_f(kernel_name, r, h)[:, None] * d
    grad[r < 1e-9] = 0.0
    rel = -d
    A = np.empty((3, 3))
    A[0] = [np.sum(v * w), np.sum(v * rel[:, 0] * w), np.sum(v * rel[:, 1] * w)]
    for k in range(2):
        A[k + 1] = [np.sum(v * grad[:, k]), np.sum(v * rel[:, 0] * grad[:, k]), np.sum(v * rel[:, 1] * grad[:, k])]
    rhs = np.array([np.sum(v * rb * w), np.sum(v * rb * grad[:, 0]), np.sum(v * rb * grad[:, 1])])
    return A, rhs


def ghost_density_reference(pos, rho, mass, ptype, ghost, h, kernel_name, rho0):
    """NumPy twin of :func:`ghost_density` (brute force over all fluid particles)."""
    out = rho.copy()
    moving = ptype != BOUNDARY
    for a in np.nonzero(~moving)[0]:
        system = moment_system(pos, rho, mass, moving, ghost[a], h, kernel_name)
        if system is None:
            out[a] = rho0
            continue
        A, rhs = system
        if np.linalg.det(A) >= DETERM_LIMIT:
            x = np.linalg.solve(A, rhs)
            out[a] = x[0] + (pos[a] - ghost[a]) @ x[1:]
        elif A[0, 0] > 0:
            out[a] = rhs[0] / A[0, 0]
        else:
            out[a] = rho0
    return out


def make_boundary(name: str):
    return MDBC() if name == "mdbc" else DBC()
