"""Mirrored density of open-boundary (BUFFER) particles (Tafuni et al. 2018; DualSPHysics
JSphCpu_InOut, "extrapolated" density).

For a buffer particle a at r_a the ghost node g is its mirror image across the
interface plane x = x_if (x_g = 2 x_if - x_a, z_g = z_a), inside the fluid. The fluid
density and its gradient at g come from the first-order (Liu & Liu 2006) corrected
SPH interpolation over FLUID particles b only:

    [ S W        S x_bg W        S z_bg W       ] [rho_g    ]   [ S rho_b W       ]
    [ S W_x      S x_bg W_x      S z_bg W_x     ] [d rho/dx ] = [ S rho_b W_x     ]
    [ S W_z      S x_bg W_z      S z_bg W_z     ] [d rho/dz ]   [ S rho_b W_z     ]

(S = sum over fluid b of V_b = m_b / rho_b, x_bg = x_b - x_g, W_x = dW/dx_g), and the
value is extrapolated back to the particle: rho_a = rho_g + (r_a - r_g) . grad rho_g.
The correction reproduces a linear density field exactly, also where the kernel
support is truncated by the free surface or the interface. With ``gradient_factor`` 0
(``sph.buffer_density = "mirrored"``) the particle takes rho_g itself: the mirror image,
whose pressure field is even about the interface. The extrapolation carries a mean
pressure gradient of the fluid next to x0 across it, over up to 2 x 2h; see docs/long_runs.md,
"A mean circulation cell next to the inlet". Where the matrix is near
singular (det < ``DETERM_LIMIT``, as mDBC) the Shepard value S V rho W / S V W is used;
with no fluid around the ghost, ``rho_default``.

:func:`mirrored_density` (numba, over the model's cell list) and
:func:`mirrored_density_reference` (NumPy, brute force) are twins.
"""
from __future__ import annotations

import numpy as np
from numba import njit, prange

from sph.boundaries import DETERM_LIMIT, _solve3, corrected_sums, moment_system
from sph.particles import FLUID


@njit(parallel=True, cache=True)
def mirrored_density(targets, ghosts, pos, rho, mass, ptype, strip_start, lo, size, strips, ncx, ncz, slack, h,
                     kernel_id, rho_default, determ_limit, gradient_factor=1.0):
    """Density of particles ``targets`` (indices) from ghosts ``ghosts`` (n_t, 2).

    Returns (rho (n_t,), mode (n_t,) int8: 0 corrected, 1 Shepard, 2 default).
    """
    nt = targets.shape[0]
    out = np.empty(nt)
    mode = np.zeros(nt, dtype=np.int8)
    for i in prange(nt):
        a = targets[i]
        gx = ghosts[i, 0]
        gz = ghosts[i, 1]
        A, rhs = corrected_sums(gx, gz, pos, rho, mass, ptype, True, strip_start, lo, size, strips, ncx, ncz,
                                slack, h, kernel_id)
        det, rg, drx, drz = _solve3(A, rhs)
        if det >= determ_limit:
            out[i] = rg + gradient_factor * ((pos[a, 0] - gx) * drx + (pos[a, 1] - gz) * drz)
        elif A[0] > 0.0:
            out[i] = rhs[0] / A[0]
            mode[i] = 1
        else:
            out[i] = rho_default
            mode[i] = 2
    return out, mode


def mirrored_density_reference(targets, ghosts, pos, rho, mass, ptype, h, kernel_name, rho_default,
                               determ_limit=DETERM_LIMIT, gradient_factor=1.0):
    """NumPy twin of :func:`mirrored_density` (brute force over all FLUID particles)."""
    out = np.empty(len(targets))
    mode = np.zeros(len(targets), dtype=np.int8)
    fluid = ptype == FLUID
    for i, a in enumerate(targets):
        system = moment_system(pos, rho, mass, fluid, ghosts[i], h, kernel_name)
        if system is None:   # no fluid within the support
            out[i] = rho_default
            mode[i] = 2
            continue
        A, rhs = system
        if np.linalg.det(A) >= determ_limit:
            x = np.linalg.solve(A, rhs)
            out[i] = x[0] + gradient_factor * ((pos[a] - ghosts[i]) @ x[1:])
        elif A[0, 0] > 0:
            out[i] = rhs[0] / A[0, 0]
            mode[i] = 1
        else:
            out[i] = rho_default
            mode[i] = 2
    return out, mode


def mirror_ghosts(pos, targets, x_interface: float) -> np.ndarray:
    """Ghost nodes of ``targets``: mirror images across the plane x = x_interface."""
    g = pos[targets].copy()
    g[:, 0] = 2.0 * x_interface - g[:, 0]
    return np.ascontiguousarray(g)


def model_mirrored_density(model, targets, x_interface: float, gradient_factor: float = 1.0):
    """Mirrored density of particles ``targets`` of a (cell-sorted) SPHModel."""
    ps = model.particles
    c = model.cells
    targets = np.ascontiguousarray(targets, dtype=np.int64)
    if targets.size == 0:
        return np.zeros(0), np.zeros(0, dtype=np.int8)
    ghosts = mirror_ghosts(ps.pos, targets, x_interface)
    return mirrored_density(targets, ghosts, ps.pos, ps.rho, ps.mass, ps.ptype, *c.search_args(), model.h,
                            model.kernel_id, model.eos.rho0, DETERM_LIMIT, float(gradient_factor))
