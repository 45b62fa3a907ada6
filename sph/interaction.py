"""Particle interaction: one fused gather loop (numba) and its NumPy reference twin.

For every particle a (sorted by cell, see :mod:`sph.neighbours`) the loop visits its
neighbours once, from the Verlet list of radius 2h + skin built at each cell sort, and
accumulates, in one pass,

* FLUID a, all neighbours b (fluid, buffer, boundary):
    continuity            sum m_b (rho_a/rho_b) v_ab . grad W          (physics.continuity)
    density diffusion     Molteni-Colagrossi / Fourtakas                (physics.diffusion)
    pressure gradient     - sum m_b (p_a + p_b)/(rho_a rho_b) grad W    (physics.momentum)
    viscosity             artificial (Monaghan) or laminar (Lo & Shao)  (physics.viscosity)
    viscous dt term       max v_ab . r_ab / (r^2 + eta^2)               (timestep)
* BOUNDARY a (DBC), fluid and buffer neighbours only: continuity and the dt term.
* BUFFER a: nothing (the inlet prescribes velocity and density).

No atomics: each particle writes only its own outputs (gather, not scatter). Gravity
is added afterwards (physics.gravity; fused with the dt limits in timestep).

One implementation, ``_interact_packed``, in float64 (default) or float32, compiled
per (kernel, viscosity, diffusion) model and checked against :func:`interact_reference`
(brute-force pairs, NumPy). The particle state is first packed into one flat array of
8-value records (one cache line in float64); the inner loop is branch-free and
vectorises with gathers. On the dam break (23,018 particles, 2 threads) one interaction
costs 0.86 ms in float32 (1.1 ms in float64). What mattered, measured on that state:
the per-particle part of the loop (set-up, the horizontal sums after the vector loop,
the latency of the first neighbours) cost more than the neighbours themselves (8 of the
28 neighbours: 1.3 ms of 2.3 ms single-threaded), so the gains came from shortening it:
one model per compiled loop (-20 %), unsigned flat record offsets (-11 %: no run-time
stride multiply, no negative-index select), one acceleration accumulator per axis
(-13 %). Removing a gather (p from rho) or a division changed nothing measurable.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from numba import njit, prange, types
from numba.extending import intrinsic

from sph import kernels
from sph.particles import BOUNDARY, BUFFER, FLUID
from sph.physics import (artificial_viscosity_pairs, continuity_pairs, diffusion_pairs,
                         hydrostatic_density_difference, laminar_viscosity_pairs, pressure_pairs,
                         visc_dt_pairs)

DDT_NONE, DDT_MOLTENI, DDT_FOURTAKAS = 0, 1, 2
DDT_BOUND_CANCEL, DDT_BOUND_SKIP = 0, 1
VISC_ARTIFICIAL, VISC_LAMINAR = 0, 1


@dataclass(frozen=True)
class InteractionParams:
    h: float
    kernel_id: int
    c0: float
    rho0: float
    gamma: float
    B: float
    gravity: float
    visc_mode: int = VISC_ARTIFICIAL
    alpha: float = 0.01
    nu: float = 1e-6
    ddt_mode: int = DDT_FOURTAKAS
    ddt_bound: int = DDT_BOUND_CANCEL
    delta: float = 0.1
    bound_continuity: bool = True

    @property
    def eta2(self) -> float:
        return (0.1 * self.h) ** 2

    @property
    def support2(self) -> float:
        return (2.0 * self.h) ** 2

    @property
    def ddtgz(self) -> float:
        return self.rho0 * self.gravity / self.B


# constants packed in the interaction dtype (float64, or float32 with cfg.float32) so that
# no float64 literal promotes the float32 arithmetic
C_ZERO, C_ONE, C_HALF, C_SUP2, C_INVH, C_CW, C_CC, C_ETA2, C_AVC2, C_NU4, C_KHC0, C_RHO0, C_DDTGZ, \
    C_S1, C_S2, C_S3, C_S4, C_S5, C_TINY, C_THREE, C_225, C_075, C_TWO = range(23)


def _constants(prm: "InteractionParams", dtype):
    h = prm.h
    a = 1.0 / prm.gamma
    s1 = a
    s2 = s1 * (a - 1.0) * 0.5
    s3 = s2 * (a - 2.0) / 3.0
    s4 = s3 * (a - 3.0) * 0.25
    s5 = s4 * (a - 4.0) * 0.2
    c = [0.0, 1.0, 0.5, prm.support2, 1.0 / h, -5.0 * 7.0 / (4.0 * np.pi) / h ** 4, 10.0 / (7.0 * np.pi * h * h),
         prm.eta2, 2.0 * prm.alpha * prm.c0 * h, 4.0 * prm.nu, 2.0 * prm.delta * h * prm.c0, prm.rho0, prm.ddtgz,
         s1, s2, s3, s4, s5, 1e-18, 3.0, 2.25, 0.75, 2.0]
    return np.array(c, dtype=dtype)


@njit(inline="always", cache=True)
def _fac_c(kernel_id, r, q, cst):
    if kernel_id == 0:
        t = cst[C_ONE] - cst[C_HALF] * q
        return cst[C_CW] * t * t * t
    ih = cst[C_INVH]
    t = cst[C_TWO] - q
    inner = cst[C_CC] * (cst[C_225] * q - cst[C_THREE]) * ih * ih
    outer = -cst[C_075] * cst[C_CC] * t * t * ih / r
    return inner if q < cst[C_ONE] else outer


@intrinsic
def _float_bits(typingctx, x):
    """Reinterpret a float32 / float64 as int32 / int64 (same bits)."""
    if x == types.float32:
        it = types.int32
    elif x == types.float64:
        it = types.int64
    else:
        return None

    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], context.get_value_type(it))
    return it(x), codegen


@intrinsic
def _bits_float(typingctx, i, like):
    """Inverse of :func:`_float_bits` (``like`` gives the float type)."""
    if like not in (types.float32, types.float64):
        return None

    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], context.get_value_type(like))
    return like(i, like), codegen


# packed particle record: one row of 8 values (one 64-byte cache line in float64) per
# particle, so that each neighbour costs one gather of a line; the volume V = m / rho is
# stored rather than the mass (one division per particle instead of one per pair), with
# a negative sign on boundary particles (one gather fewer than a separate flag); the last
# value of the record is padding
P_X, P_Z, P_VX, P_VZ, P_RHO, P_P, P_V, P_FREE = range(8)
# the same offsets unsigned, for the flat record array: unsigned indices carry no
# negative-index wraparound, and 8 b is a shift (a multiply by a run-time row stride
# sat on every neighbour's critical path)
U_X, U_Z, U_VX, U_VZ, U_RHO, U_P, U_V = (np.uint64(k) for k in range(7))


@njit(inline="always", cache=True)
def _pair(D, b8, xa, za, kernel_id, cst):
    """Separation of a and the record at ``b8 = 8 b`` and the kernel factor F (grad W = F r_ab), zero
    beyond the support (a select, so that the neighbour loops stay branch-free)."""
    dx = xa - D[b8 + U_X]
    dz = za - D[b8 + U_Z]
    r2 = dx * dx + dz * dz
    inside = r2 < cst[C_SUP2]
    r = np.sqrt(r2)
    fac = _fac_c(kernel_id, r, r * cst[C_INVH], cst)
    return dx, dz, r2, inside, (fac if inside else cst[C_ZERO])


@njit(parallel=True, cache=True)
def _pack(pos, vel, rho, p, mass, ptype, out, bound_continuity, ar, ace, viscdt):
    """Fill ``out[i] = (x, z, vx, vz, rho, p, +-m / rho, 0)`` (volume negative on boundary
    particles) in the dtype of ``out``, and zero the outputs of the particles the
    interaction skips (BUFFER; BOUNDARY without ``bound_continuity``). The extra last row
    is the sentinel of the padded neighbour rows: massless, at rest, far beyond every
    support (x = 1e4 m), so each of its terms is exactly zero."""
    n = pos.shape[0]
    out[n, P_X] = 1.0e4
    out[n, P_Z] = 0.0
    out[n, P_VX] = 0.0
    out[n, P_VZ] = 0.0
    out[n, P_RHO] = 1000.0
    out[n, P_P] = 0.0
    out[n, P_V] = 0.0
    out[n, P_FREE] = 0.0
    for i in prange(n):
        out[i, P_X] = pos[i, 0]
        out[i, P_Z] = pos[i, 1]
        out[i, P_VX] = vel[i, 0]
        out[i, P_VZ] = vel[i, 1]
        out[i, P_RHO] = rho[i]
        out[i, P_P] = p[i]
        vol = mass[i] / rho[i]
        out[i, P_V] = -vol if ptype[i] == 1 else vol
        if ptype[i] == 2 or (ptype[i] == 1 and not bound_continuity):
            ar[i] = 0.0
            ace[i, 0] = 0.0
            ace[i, 1] = 0.0
            viscdt[i] = 0.0
        out[i, P_FREE] = 0.0


@lru_cache(maxsize=None)
def _interact_packed(kernel_id: int, visc_mode: int, ddt_mode: int):
    """The fused loop compiled for one kernel, viscosity and density-diffusion model.

    The three choices are closure constants, so each combination a scene uses is
    compiled once (and cached on disk: numba keys the cache on the closure values) with
    the other models' branches removed from the vector loop: fewer live registers and
    no computed-and-discarded division (the cubic spline's 1/r).
    """
    lam = visc_mode == VISC_LAMINAR
    use_ddt = ddt_mode != DDT_NONE
    fourtakas = ddt_mode == DDT_FOURTAKAS

    @njit(parallel=True, cache=True, error_model="numpy", fastmath={"reassoc", "contract", "nsz", "arcp"})
    def loop(D, ptype, rows, nl_count, nl, ddt_bound, cst, ar, ace, viscdt):
        """The fused gather loop over the Verlet list on packed records ``D`` (float64 or
        float32: all pair arithmetic in D's dtype, constants from ``cst`` in the same dtype).

        The inner loops are branch-free (pairs beyond the support get a zero kernel gradient;
        selects instead of ifs) so that LLVM vectorises them with gathers (AVX2/AVX-512);
        sums may be reassociated (fastmath reassoc/contract, no nnan/ninf: guards rely on
        NaN propagating). The boundary rows of the list hold no boundary neighbours.
        """
        zero = cst[C_ZERO]
        one = cst[C_ONE]
        eta2 = cst[C_ETA2]
        avc2 = cst[C_AVC2]
        nu4 = cst[C_NU4]
        rho0 = cst[C_RHO0]
        ddtgz = cst[C_DDTGZ]
        s1 = cst[C_S1]
        s2 = cst[C_S2]
        s3 = cst[C_S3]
        s4 = cst[C_S4]
        s5 = cst[C_S5]
        # over the particles with work only (``rows``, see CellList.build_list): the
        # boundary particles sit together in the bed's rows of cells, and a loop over all
        # particles handed them to one thread
        for i in prange(rows.shape[0]):
            a = rows[i]
            ta = ptype[a]
            a8 = np.uint64(a) << np.uint64(3)
            xa = D[a8 + U_X]
            za = D[a8 + U_Z]
            vxa = D[a8 + U_VX]
            vza = D[a8 + U_VZ]
            rhoa = D[a8 + U_RHO]
            pa = D[a8 + U_P]
            kn = nl_count[a]
            ar_a = zero
            # branch-free running max: non-negative floats order like their bit patterns,
            # and an integer max reduction vectorises (a float max does not)
            vbits = _float_bits(zero)
            if ta == 1:
                # boundary particle (DBC): continuity and the dt term, fluid / buffer neighbours
                for k in range(kn):
                    b8 = np.uint64(nl[a, k]) << np.uint64(3)
                    dx, dz, r2, inside, fac = _pair(D, b8, xa, za, kernel_id, cst)
                    dvx = vxa - D[b8 + U_VX]
                    dvz = vza - D[b8 + U_VZ]
                    dot = dx * dvx + dz * dvz
                    ar_a += abs(D[b8 + U_V]) * dot * fac
                    d = dot / (r2 + eta2)
                    d = d if (inside and d > zero) else zero
                    ib = _float_bits(d)
                    vbits = ib if ib > vbits else vbits
                ar[a] = ar_a * rhoa
                ace[a, 0] = 0.0
                ace[a, 1] = 0.0
                viscdt[a] = _bits_float(vbits, zero)
                continue
            # pressure and viscous terms summed into one acceleration accumulator per
            # axis (fewer horizontal reductions after the vector loop)
            ax = zero
            az = zero
            dd = zero
            nb = zero
            m_inv_rhoa = -one / rhoa
            for k in range(kn):
                b8 = np.uint64(nl[a, k]) << np.uint64(3)
                dx, dz, r2, inside, fac = _pair(D, b8, xa, za, kernel_id, cst)
                frx = fac * dx
                frz = fac * dz
                rhob = D[b8 + U_RHO]
                vs = D[b8 + U_V]
                vb = abs(vs)
                isb = one if vs < zero else zero
                mb = vb * rhob
                dvx = vxa - D[b8 + U_VX]
                dvz = vza - D[b8 + U_VZ]
                ar_a += vb * (dvx * frx + dvz * frz)
                # one division for both 1/(r^2 + eta^2) and 1/(rho_a + rho_b)
                r2e = r2 + eta2
                rsum = rhoa + rhob
                inv_both = one / (r2e * rsum)
                inv_r2e = inv_both * rsum
                inv_rsum = inv_both * r2e
                dot = dx * dvx + dz * dvz
                drr = dot * inv_r2e
                dpos = drr if (inside and drr > zero) else zero
                ib = _float_bits(dpos)
                vbits = ib if ib > vbits else vbits
                # pressure: -(1/rho_a) sum m_b (p_a + p_b)/rho_b grad W
                pr = vb * (pa + D[b8 + U_P]) * m_inv_rhoa
                if lam:
                    # Lo & Shao: sum 4 nu m_b (r . grad W) v_ab / ((rho_a + rho_b)(r^2 + eta^2))
                    tmp = nu4 * mb * (dx * frx + dz * frz) * inv_both
                    ax += pr * frx + tmp * dvx
                    az += pr * frz + tmp * dvz
                else:
                    # Pi_ab = -alpha c0 h (v.r/(r^2+eta^2)) / rho_bar: a -= sum m_b Pi_ab grad W
                    piv = drr * mb * inv_rsum
                    g = pr + avc2 * (piv if dot < zero else zero)
                    ax += g * frx
                    az += g * frz
                if use_ddt:
                    nb += isb if inside else zero
                    psi = rhob - rhoa
                    if fourtakas:
                        e = ddtgz * dz
                        psi -= rho0 * (e * (s1 + e * (s2 + e * (s3 + e * (s4 + e * s5)))))
                    dd += psi * (one - isb) * (dx * frx + dz * frz) * inv_r2e * vb
            ace[a, 0] = ax
            ace[a, 1] = az
            res = ar_a * rhoa
            if use_ddt and (ddt_bound == 1 or nb == zero):
                res -= cst[C_KHC0] * dd
            ar[a] = res
            viscdt[a] = _bits_float(vbits, zero)

    return loop


def packed_buffer(work, n: int, dtype) -> np.ndarray:
    """``work`` if it is the (n + 1, 8) record array of ``dtype`` that :func:`interact`
    packs into (n particles and the sentinel), else a new one."""
    if work is None or work.shape != (n + 1, 8) or work.dtype != dtype:
        work = np.empty((n + 1, 8), dtype=dtype)
    return work


def _outputs(n, ar, ace, viscdt):
    ar = np.empty(n) if ar is None or ar.shape[0] != n else ar
    ace = np.empty((n, 2)) if ace is None or ace.shape[0] != n else ace
    viscdt = np.empty(n) if viscdt is None or viscdt.shape[0] != n else viscdt
    return ar, ace, viscdt


def interact(ps, cells, prm: InteractionParams, ar=None, ace=None, viscdt=None, dtype=np.float64, work=None):
    """Fused numba interaction on a cell-sorted particle set over the Verlet neighbour
    list of ``cells`` (radius 2h + skin, rebuilt with every sort; built here if missing).
    Pair arithmetic in ``dtype`` (float64 default; float32 for cfg.float32). ``work`` is
    an optional (n + 1, 8) array of that dtype for the packed records (the last row is
    the sentinel that pads the neighbour rows).

    Returns (ar = d rho/dt, ace = dv/dt without gravity, viscdt = per-particle
    max v_ab.r_ab/(r^2+eta^2))."""
    n = ps.n
    ar, ace, viscdt = _outputs(n, ar, ace, viscdt)
    if cells.nl is None or cells.nl.shape[0] != n:
        cells.build_list(ps.pos, ps.ptype)
    work = packed_buffer(work, n, dtype)
    _pack(ps.pos, ps.vel, ps.rho, ps.p, ps.mass, ps.ptype, work, prm.bound_continuity, ar, ace, viscdt)
    loop = _interact_packed(prm.kernel_id, prm.visc_mode, prm.ddt_mode)
    rows = cells.rows_fluid_boundary if prm.bound_continuity else cells.rows_fluid
    loop(work.reshape(-1), ps.ptype, rows, cells.nl_count, cells.nl, prm.ddt_bound, _constants(prm, dtype),
         ar, ace, viscdt)
    return ar, ace, viscdt


def interact_reference(pos, vel, rho, p, mass, ptype, prm: InteractionParams):
    """NumPy twin of :func:`interact`: brute-force pairs, summed physics terms."""
    n = pos.shape[0]
    ia, ib = np.nonzero(np.ones((n, n), dtype=bool))
    r_ab = pos[ia] - pos[ib]
    r2 = np.einsum("ij,ij->i", r_ab, r_ab)
    keep = (r2 < prm.support2) & (r2 >= 1e-18)
    ta, tb = ptype[ia], ptype[ib]
    keep &= (ta != BUFFER)
    keep &= ~((ta == BOUNDARY) & (tb == BOUNDARY))
    if not prm.bound_continuity:
        keep &= ta != BOUNDARY
    ia, ib, r_ab, r2 = ia[keep], ib[keep], r_ab[keep], r2[keep]
    ta, tb = ptype[ia], ptype[ib]
    r = np.sqrt(r2)
    name = "wendland" if prm.kernel_id == kernels.WENDLAND else "cubic"
    gradw = kernels.kernel_f(name, r, prm.h)[:, None] * r_ab
    v_ab = vel[ia] - vel[ib]
    mb, rhoa, rhob = mass[ib], rho[ia], rho[ib]
    ar = np.zeros(n)
    ace = np.zeros((n, 2))
    np.add.at(ar, ia, continuity_pairs(mb, rhoa, rhob, v_ab, gradw))
    vdt = visc_dt_pairs(r_ab, v_ab, prm.eta2)
    viscdt = np.zeros(n)
    np.maximum.at(viscdt, ia, vdt)
    fl = ta == FLUID
    acc = pressure_pairs(mb, p[ia], p[ib], rhoa, rhob, gradw)
    if prm.visc_mode == VISC_ARTIFICIAL:
        acc += artificial_viscosity_pairs(mb, rhoa, rhob, r_ab, v_ab, gradw, prm.h, prm.c0, prm.alpha, prm.eta2)
    else:
        acc += laminar_viscosity_pairs(mb, rhoa, rhob, r_ab, v_ab, gradw, prm.nu, prm.eta2)
    np.add.at(ace, ia[fl], acc[fl])
    if prm.ddt_mode != DDT_NONE:
        psi = rhob - rhoa
        if prm.ddt_mode == DDT_FOURTAKAS:
            psi = psi - hydrostatic_density_difference(r_ab[:, -1], prm.rho0, prm.gravity, prm.B, prm.gamma)
        d = diffusion_pairs(psi, r_ab, gradw, mb, rhob, prm.h, prm.c0, prm.delta, prm.eta2)
        sel = fl & (tb != BOUNDARY)
        dd = np.zeros(n)
        np.add.at(dd, ia[sel], d[sel])
        if prm.ddt_bound == DDT_BOUND_CANCEL:
            hasb = np.zeros(n, dtype=bool)
            hasb[ia[fl & (tb == BOUNDARY)]] = True
            dd[hasb] = 0.0
        ar += dd
    return ar, ace, viscdt
