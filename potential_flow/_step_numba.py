"""A whole classical RK4 step of the far field in one compiled call.

The fast path of ``PotentialFlowModel.time_step`` where every stage has a compiled form:
finite differences in x with the fused GMRES (``_gmres_numba.fd_stage``) and, where there
are relaxation zones, their compiled blends (``_relax_numba``). It does what
``timestepping.rk_step`` does with ``PotentialFlowModel._rhs`` as the right-hand side and
the zones as the stage hook, in the same order of operations, so that its results equal
that path's to the last bit (``tests/potential_flow/test_model.py`` holds the two
together; the Python path stays the twin and the path for every other option).

Classical RK4 (Kutta 1901; Hairer, Norsett & Wanner, Solving ODEs I, table 1.2):

    Y_s = y_n + dt sum_j a_sj K_j,   K_s = F(t_n + c_s dt, R_s(Y_s)),
    y_n+1 = y_n + dt sum_s b_s K_s,

with R_s the relaxation blends at stages s = 2..4 (OceanWave3D, Runge_Kutta_4.f90), and
each stage's Laplace solve started from the previous stage's solution plus the increment
extrapolated from the last steps (``PotentialFlowModel._stage_guess``). On the
OceanWave3D-like flume the Python around the stages took 0.23 s of 1.26 s.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from ._gmres_numba import fd_stage
from ._relax_numba import relax_absorption, relax_generation

#: the RK4 tableau as ``timestepping.RK4`` holds it (a_sj row by row, b, c)
_A = ((0.0, 0.0, 0.0), (0.5, 0.0, 0.0), (0.0, 0.5, 0.0), (0.0, 0.0, 1.0))
_B = (1 / 6, 1 / 3, 1 / 3, 1 / 6)
_C = (0.0, 0.5, 0.5, 1.0)


@njit(cache=True, error_model="numpy")
def _relax(eta, phi_s, t, r, gen, absn):
    """The zones' blends at time t with ramp factor r (``RelaxationZones.apply`` with
    ``refresh=False``); ``gen`` and ``absn`` as ``RelaxationZones.generation_args`` and
    ``absorption_args`` build them, their first entry whether the zone blends."""
    if gen[0]:
        relax_generation(eta, phi_s, t, r, *gen[1:])
    if absn[0]:
        relax_absorption(eta, phi_s, t, r, *absn[1:])


@njit(cache=True, error_model="numpy")
def rk4_fd_step(eta0, phis0, t0, dt, ramps, x0_first, glast, hist, coeff, relax, gen, absn,
                stage_args, first):
    """One RK4 step from (eta0, phis0) at t0.

    ``ramps[s]``: the zones' ramp factor at stage s's time; ``x0_first``: stage 1's initial
    guess; ``glast``: the previous step's last stage solution (empty if none);
    ``hist`` (k, 4, n): the last k steps' stage increments, newest first, extrapolated
    with the weights ``coeff`` (k); ``relax``: blend the stages 2..4; ``stage_args``:
    ``fd_stage``'s arguments after its initial guess; ``first``: (whether stage 1 was solved
    ahead, its phi, eta_x, phi_s_x, w~, eta_t, phi_s_t, iterations, residual), used instead
    of solving it (``PotentialFlowModel._solve_first_stage``).

    Returns (eta, phi_s, stage solutions (4, n), their increments (4, n; the first only
    when ``glast`` is given), iterations (4), residuals (4), stage 1's eta_x, phi_s_x and
    w~, the last stage's eta, the stage whose w~ was not finite (-1 if none) and its node).
    On a non-finite w~ the step stops there and the returned state is the input's."""
    nx = eta0.size
    n = x0_first.size
    k_eta = np.zeros((4, nx))
    k_phi = np.zeros((4, nx))
    phis = np.zeros((4, n))
    incs = np.zeros((4, n))
    its = np.zeros(4, np.int64)
    res = np.zeros(4)
    ex0 = np.zeros(nx)
    px0 = np.zeros(nx)
    w0 = np.zeros(nx)
    ys_e = eta0.copy()
    k = hist.shape[0]
    for s in range(4):
        ys_e = eta0.copy()
        ys_p = phis0.copy()
        for j in range(s):
            a = _A[s][j]
            if a != 0.0:
                ad = a * dt
                for i in range(nx):
                    ys_e[i] += ad * k_eta[j, i]
                    ys_p[i] += ad * k_phi[j, i]
        ts = t0 + _C[s] * dt
        if relax and s > 0:
            _relax(ys_e, ys_p, ts, ramps[s], gen, absn)
        if s == 0:
            x0 = x0_first
        else:
            x0 = np.empty(n)
            last = phis[s - 1]
            if k == 0:
                x0[:] = last
            else:
                c0 = coeff[0]
                for i in range(n):
                    x0[i] = last[i] + c0 * hist[0, s, i]
                for m in range(1, k):
                    cm = coeff[m]
                    for i in range(n):
                        x0[i] += cm * hist[m, s, i]
        if s == 0 and first[0]:
            phi, eta_x, phis_x, w, eta_t, phis_t = first[1:7]
            it, r, bad = first[7], first[8], -1
        else:
            phi, it, r, eta_x, phis_x, w, eta_t, phis_t, bad = fd_stage(ys_e, ys_p, x0, *stage_args)
        phis[s] = phi
        its[s] = it
        res[s] = r
        if s > 0:
            incs[s] = phi - phis[s - 1]
        elif glast.size:
            incs[0] = phi - glast
        if bad >= 0:   # fresh arrays: returning the inputs would type the result as them (read-only)
            return eta0.copy(), phis0.copy(), phis, incs, its, res, ex0, px0, w0, ys_e, s, bad
        if s == 0:
            ex0 = eta_x
            px0 = phis_x
            w0 = w
        k_eta[s] = eta_t
        k_phi[s] = phis_t
    eta1 = eta0.copy()
    phis1 = phis0.copy()
    for s in range(4):
        bd = _B[s] * dt
        for i in range(nx):
            eta1[i] += bd * k_eta[s, i]
            phis1[i] += bd * k_phi[s, i]
    return eta1, phis1, phis, incs, its, res, ex0, px0, w0, ys_e, -1, -1
