"""Numba-compiled left-preconditioned restarted GMRES with a sparse-LU preconditioner.

The same algorithm, operation for operation, as :func:`potential_flow.laplace.gmres_left`
(Saad 2003, Alg. 9.4; modified Gram-Schmidt, Givens rotations), stopping when
|M^-1 r_k| < rtol |M^-1 r_0| + atol. The operator is a CSR matrix; M^-1 applies the
SuperLU factors of scipy (Pr A Pc = L U, so A^-1 b = Pc U^-1 L^-1 Pr b) by two
triangular sweeps over CSR copies of L and U.

Also compiled here: the per-node transform coefficients (twin of
``laplace.transform_coefficients``) and the fixed-pattern value update from the small
stencil tables (twin of ``FixedPatternOperator.update``'s NumPy path). The fast path
(``gmres_mf_lu`` and ``fd_stage``, below) is the same algorithm again with the operator
applied matrix-free and its sums allowed to reassociate: equal to the CSR twin to rounding,
not operation for operation.

Every kernel divides as NumPy does (``error_model="numpy"``: x / 0 is inf or nan, not a
ZeroDivisionError), so that a surface that reaches the bed ends in the non-finite check
with its time and place, as on the NumPy path.
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from numba import njit


@njit(cache=True, error_model="numpy")
def _matvec(data, indices, indptr, x, out):
    n = indptr.size - 1
    for i in range(n):
        s = 0.0
        for p in range(indptr[i], indptr[i + 1]):
            s += data[p] * x[indices[p]]
        out[i] = s


@njit(cache=True, error_model="numpy")
def _lu_solve(Ld, Li, Lp, Ud, Ui, Up, perm_r, perm_c, b, out, y):
    n = b.size
    for k in range(n):
        y[perm_r[k]] = b[k]
    for i in range(n):               # L unit lower triangular (diagonal stored)
        s = y[i]
        diag = 1.0
        for p in range(Lp[i], Lp[i + 1]):
            j = Li[p]
            if j < i:
                s -= Ld[p] * y[j]
            elif j == i:
                diag = Ld[p]
        y[i] = s / diag
    for i in range(n - 1, -1, -1):   # U upper triangular
        s = y[i]
        diag = 1.0
        for p in range(Up[i], Up[i + 1]):
            j = Ui[p]
            if j > i:
                s -= Ud[p] * y[j]
            elif j == i:
                diag = Ud[p]
        y[i] = s / diag
    for k in range(n):
        out[k] = y[perm_c[k]]


@njit(cache=True, error_model="numpy")
def gmres_csr_lu(data, indices, indptr, Ld, Li, Lp, Ud, Ui, Up, perm_r, perm_c,
                 b, x0, rtol, atol, restart, maxiter):
    n = b.size
    x = x0.copy()
    tmp = np.empty(n)
    tmp2 = np.empty(n)
    ywork = np.empty(n)
    r = np.empty(n)
    _matvec(data, indices, indptr, x, tmp)
    for i in range(n):
        tmp[i] = b[i] - tmp[i]
    _lu_solve(Ld, Li, Lp, Ud, Ui, Up, perm_r, perm_c, tmp, r, ywork)
    beta = np.sqrt(np.dot(r, r))
    tol = rtol * beta + atol
    it = 0
    res = beta
    m = restart
    V = np.zeros((m + 1, n))
    H = np.zeros((m + 1, m))
    cs = np.zeros(m)
    sn = np.zeros(m)
    g = np.zeros(m + 1)
    w = np.empty(n)
    while res > tol and it < maxiter:
        V[:, :] = 0.0
        H[:, :] = 0.0
        g[:] = 0.0
        g[0] = beta
        for i in range(n):
            V[0, i] = r[i] / beta
        k_used = 0
        for k in range(m):
            _matvec(data, indices, indptr, V[k], tmp)
            _lu_solve(Ld, Li, Lp, Ud, Ui, Up, perm_r, perm_c, tmp, w, ywork)
            for l in range(k + 1):
                hlk = np.dot(w, V[l])
                H[l, k] = hlk
                for i in range(n):
                    w[i] -= hlk * V[l, i]
            hn = np.sqrt(np.dot(w, w))
            H[k + 1, k] = hn
            if hn > 0:
                for i in range(n):
                    V[k + 1, i] = w[i] / hn
            for l in range(k):
                t = cs[l] * H[l, k] + sn[l] * H[l + 1, k]
                H[l + 1, k] = -sn[l] * H[l, k] + cs[l] * H[l + 1, k]
                H[l, k] = t
            den = np.hypot(H[k, k], H[k + 1, k])
            if den == 0.0:
                cs[k] = 1.0
                sn[k] = 0.0
            else:
                cs[k] = H[k, k] / den
                sn[k] = H[k + 1, k] / den
            H[k, k] = cs[k] * H[k, k] + sn[k] * H[k + 1, k]
            H[k + 1, k] = 0.0
            g[k + 1] = -sn[k] * g[k]
            g[k] = cs[k] * g[k]
            it += 1
            k_used = k + 1
            res = abs(g[k + 1])
            if res <= tol or it >= maxiter:
                break
        # back substitution H y = g
        y = np.zeros(k_used)
        for i in range(k_used - 1, -1, -1):
            s = g[i]
            for j in range(i + 1, k_used):
                s -= H[i, j] * y[j]
            y[i] = s / H[i, i]
        for j in range(k_used):
            for i in range(n):
                x[i] += y[j] * V[j, i]
        if res <= tol or it >= maxiter:
            break          # converged: the Givens estimate is the residual norm
        _matvec(data, indices, indptr, x, tmp)
        for i in range(n):
            tmp2[i] = b[i] - tmp[i]
        _lu_solve(Ld, Li, Lp, Ud, Ui, Up, perm_r, perm_c, tmp2, r, ywork)
        beta = np.sqrt(np.dot(r, r))
        res = beta
    return x, it, res


class NumbaGMRES:
    """Holds CSR copies of the LU factors and the operator pattern for the compiled GMRES."""

    def __init__(self, lu, op):
        L = lu.L.tocsr()
        U = lu.U.tocsr()
        L.sort_indices()
        U.sort_indices()
        self.L = (L.data.copy(), L.indices.astype(np.int32), L.indptr.astype(np.int32))
        self.U = (U.data.copy(), U.indices.astype(np.int32), U.indptr.astype(np.int32))
        self.perm_r = lu.perm_r.astype(np.int64)
        self.perm_c = lu.perm_c.astype(np.int64)
        self.indices = op.cols.astype(np.int32)
        self.indptr = op.indptr.astype(np.int32)

    def precond(self, b):
        out = np.empty_like(b)
        _lu_solve(*self.L, *self.U, self.perm_r, self.perm_c, b, out, np.empty_like(b))
        return out

    def solve(self, data, b, x0, rtol, atol, restart, maxiter):
        return gmres_csr_lu(data, self.indices, self.indptr, *self.L, *self.U, self.perm_r,
                            self.perm_c, np.ascontiguousarray(b, float),
                            np.ascontiguousarray(x0, float), float(rtol), float(atol),
                            int(restart), int(maxiter))


@njit(cache=True, error_model="numpy")
def transform_coefficients_nb(sigma, h, h_x, h_xx, eta, eta_x, eta_xx, walls, out):
    """Numba twin of ``laplace.transform_coefficients``: out[m, i*nz + j] for
    m = (id, xx, x, ss, s, xs)."""
    nx = h.size
    nz = sigma.size
    out[:, :] = 0.0
    for i in range(nx):
        d = h[i] + eta[i]
        dx = h_x[i] + eta_x[i]
        dxx = h_xx[i] + eta_xx[i]
        wall = walls and (i == 0 or i == nx - 1)
        for j in range(nz):
            r = i * nz + j
            s = sigma[j]
            sx = (h_x[i] - s * dx) / d
            sxx = (h_xx[i] - s * dxx - 2.0 * sx * dx) / d
            sz = 1.0 / d
            if j == nz - 1:
                out[0, r] = 1.0
            elif j == 0:
                out[2, r] = h_x[i]
                out[4, r] = h_x[i] * sx + sz
            elif wall:
                out[2, r] = 1.0
                out[4, r] = sx
            else:
                out[1, r] = 1.0
                out[3, r] = sx * sx + sz * sz
                out[4, r] = sxx
                out[5, r] = 2.0 * sx


@njit(cache=True, error_model="numpy")
def assemble_from_stencils(indptr, ea, eb, nz, wx, wz, selfx, selfz, coef, out):
    """Fixed-pattern values from the small stencil tables (no per-entry weight arrays).

    Entry p of row r = i nz + j couples stencil positions a = ea[p] (x) and b = eb[p]
    (sigma): value = c_id [a=i][b=j] + (c_xx wx2[i,a] + c_x wx1[i,a]) [b=j]
    + [a=i] (c_ss wz2[j,b] + c_s wz1[j,b]) + c_xs wx1[i,a] wz1[j,b];
    ``coef`` is (6, n) in the order (id, xx, x, ss, s, xs).
    """
    n = indptr.size - 1
    for r in range(n):
        i = r // nz
        j = r - i * nz
        c0 = coef[0, r]
        c1 = coef[1, r]
        c2 = coef[2, r]
        c3 = coef[3, r]
        c4 = coef[4, r]
        c5 = coef[5, r]
        sxi = selfx[i]
        szj = selfz[j]
        for p in range(indptr[r], indptr[r + 1]):
            a = ea[p]
            b = eb[p]
            v = c5 * wx[1, i, a] * wz[1, j, b]
            if b == szj:
                v += c1 * wx[2, i, a] + c2 * wx[1, i, a]
                if a == sxi:
                    v += c0
            if a == sxi:
                v += c3 * wz[2, j, b] + c4 * wz[1, j, b]
            out[p] = v


# ---------------------------------------------------------------------- fused fast path
# The operator applied matrix-free from the per-node coefficients and the small stencil
# tables (no assembly, no CSR traversal), and the LU preconditioner with the diagonals
# split off and inverted (no branch per stored entry). Same mathematics as the
# assembled fixed-pattern matrix and ``_lu_solve``; only the rounding order differs.

# reductions may be reassociated (summed in vector lanes) and multiply-adds fused: the
# fast path's sums then round differently from the assembled twin's, to ~1e-16 relative
_FAST = {"reassoc", "contract"}


@njit(cache=True, fastmath=_FAST, error_model="numpy")
def apply_operator_mf(coef, phi, ix, wx, iz, wz, nx, nz, ps, out):
    """out = A phi, A the transformed Laplacian given by ``coef`` (6, n) in the order
    (id, xx, x, ss, s, xs): c_id phi + c_xx D_xx phi + c_x D_x phi + c_ss D_ss phi
    + c_s D_s phi + c_xs D_x D_s phi. ``ps`` is an n-work array (D_s phi).

    Two sweeps: the sigma derivatives column by column (with the identity, c_ss and c_s
    terms), then the x-stencils added stencil point by stencil point, so that the inner
    loop runs over a column's contiguous sigma nodes (rows whose c_xx, c_x, c_xs are zero
    add zero products: the same value while phi is finite)."""
    sx = ix.shape[1]
    sz = iz.shape[1]
    for i in range(nx):
        base = i * nz
        for j in range(nz):
            a1 = 0.0
            a2 = 0.0
            for b in range(sz):
                p = phi[base + iz[j, b]]
                a1 += wz[1, j, b] * p
                a2 += wz[2, j, b] * p
            r = base + j
            ps[r] = a1
            out[r] = coef[0, r] * phi[r] + coef[3, r] * a2 + coef[4, r] * a1
    for i in range(nx):
        base = i * nz
        for a in range(sx):
            q0 = ix[i, a] * nz
            w1 = wx[1, i, a]
            w2 = wx[2, i, a]
            for j in range(nz):
                r = base + j
                out[r] += ((coef[1, r] * w2 + coef[2, r] * w1) * phi[q0 + j]
                           + coef[5, r] * w1 * ps[q0 + j])


@njit(cache=True, error_model="numpy")
def _triangular_sweeps(LD, LI, Lx, Lxi, Lxp, Linv, UD, UI, Ux, Uxi, Uxp, Uinv, b, y):
    """y = U^-1 L^-1 b; y may be b itself. Each factor's strict part is stored padded to
    a fixed width (``LD``, ``LI``: (n, width), ELLPACK) with the few longer rows' excess in
    CSR (``Lx``, ``Lxi``, ``Lxp``), and its diagonal inverted (``Linv``). A fixed trip count
    keeps the CPU's branch prediction right from row to row (the CSR rows' varying
    lengths cost a misprediction a row: 33 -> 25 us a solve on the OceanWave3D-like flume,
    115 -> 81 us on the Dingemans bar). The entry nearest the diagonal, which needs the
    row just solved, sits in L's last slot and U's first (:func:`_split_triangular`) and is
    added after the others, so that a row waits on the one before for a single
    multiply-add (23.6 against 28.1 us on the flume). Padding entries are zeros pointing at
    the row itself, which is zeroed before its sum and written after it."""
    n = b.size
    w = LD.shape[1]
    for i in range(n):
        s = b[i]              # before the row is zeroed: y may be b
        y[i] = 0.0
        a = 0.0
        for k in range(w - 1):
            a += LD[i, k] * y[LI[i, k]]
        for p in range(Lxp[i], Lxp[i + 1]):
            a += Lx[p] * y[Lxi[p]]
        s -= a
        if w > 0:
            s -= LD[i, w - 1] * y[LI[i, w - 1]]
        y[i] = s * Linv[i]
    w = UD.shape[1]
    for i in range(n - 1, -1, -1):
        s = y[i]
        y[i] = 0.0
        a = 0.0
        for k in range(1, w):
            a += UD[i, k] * y[UI[i, k]]
        for p in range(Uxp[i], Uxp[i + 1]):
            a += Ux[p] * y[Uxi[p]]
        s -= a
        if w > 0:
            s -= UD[i, 0] * y[UI[i, 0]]
        y[i] = s * Uinv[i]


@njit(cache=True, error_model="numpy")
def _lu_solve_split(LD, LI, Lx, Lxi, Lxp, Linv, UD, UI, Ux, Uxi, Uxp, Uinv, perm_r, perm_c,
                    b, out, y):
    """M^-1 b with the factors' strict parts as in :func:`_triangular_sweeps`. Empty
    ``perm_r`` and ``perm_c`` stand for the identity (the natural-order factorisation):
    the sweeps then run in ``out`` with no permuted copies (``b`` and ``out`` distinct)."""
    if perm_r.size == 0:
        _triangular_sweeps(LD, LI, Lx, Lxi, Lxp, Linv, UD, UI, Ux, Uxi, Uxp, Uinv, b, out)
        return
    n = b.size
    for k in range(n):
        y[perm_r[k]] = b[k]
    _triangular_sweeps(LD, LI, Lx, Lxi, Lxp, Linv, UD, UI, Ux, Uxi, Uxp, Uinv, y, y)
    for k in range(n):
        out[k] = y[perm_c[k]]


@njit(cache=True, fastmath=_FAST, error_model="numpy")
def gmres_mf_lu(coef, ix, wx, iz, wz, nx, nz, LD, LI, Lx, Lxi, Lxp, Linv, UD, UI, Ux, Uxi, Uxp,
                Uinv, perm_r, perm_c, b, x0, rtol, atol, restart, maxiter, V, H, work):
    """:func:`gmres_csr_lu` with the matrix-free operator and the split LU solve; the
    Krylov basis V (restart + 1, n), H (restart + 1, restart) and ``work`` (5, n) are
    caller-owned workspaces (no allocation per solve)."""
    n = b.size
    x = x0.copy()
    tmp = work[0]
    ps = work[1]
    ywork = work[2]
    r = work[3]
    w = work[4]
    apply_operator_mf(coef, x, ix, wx, iz, wz, nx, nz, ps, tmp)
    for i in range(n):
        tmp[i] = b[i] - tmp[i]
    _lu_solve_split(LD, LI, Lx, Lxi, Lxp, Linv, UD, UI, Ux, Uxi, Uxp, Uinv, perm_r,
                    perm_c, tmp, r, ywork)
    beta = np.sqrt(np.dot(r, r))
    tol = rtol * beta + atol
    it = 0
    res = beta
    m = restart
    cs = np.zeros(m)
    sn = np.zeros(m)
    g = np.zeros(m + 1)
    y = np.zeros(m)
    while res > tol and it < maxiter:
        g[:] = 0.0
        g[0] = beta
        inv = 1.0 / beta
        for i in range(n):
            V[0, i] = r[i] * inv
        k_used = 0
        for k in range(m):
            apply_operator_mf(coef, V[k], ix, wx, iz, wz, nx, nz, ps, tmp)
            _lu_solve_split(LD, LI, Lx, Lxi, Lxp, Linv, UD, UI, Ux, Uxi, Uxp, Uinv, perm_r,
                            perm_c, tmp, w, ywork)
            for l in range(k + 1):
                hlk = 0.0
                for i in range(n):
                    hlk += w[i] * V[l, i]
                H[l, k] = hlk
                for i in range(n):
                    w[i] -= hlk * V[l, i]
            hn = np.sqrt(np.dot(w, w))
            H[k + 1, k] = hn
            if hn > 0:
                inv = 1.0 / hn
                for i in range(n):
                    V[k + 1, i] = w[i] * inv
            for l in range(k):
                t = cs[l] * H[l, k] + sn[l] * H[l + 1, k]
                H[l + 1, k] = -sn[l] * H[l, k] + cs[l] * H[l + 1, k]
                H[l, k] = t
            den = np.hypot(H[k, k], H[k + 1, k])
            if den == 0.0:
                cs[k] = 1.0
                sn[k] = 0.0
            else:
                cs[k] = H[k, k] / den
                sn[k] = H[k + 1, k] / den
            H[k, k] = cs[k] * H[k, k] + sn[k] * H[k + 1, k]
            H[k + 1, k] = 0.0
            g[k + 1] = -sn[k] * g[k]
            g[k] = cs[k] * g[k]
            it += 1
            k_used = k + 1
            res = abs(g[k + 1])
            if res <= tol or it >= maxiter:
                break
        for i in range(k_used - 1, -1, -1):
            s = g[i]
            for j in range(i + 1, k_used):
                s -= H[i, j] * y[j]
            y[i] = s / H[i, i]
        for j in range(k_used):
            yj = y[j]
            for i in range(n):
                x[i] += yj * V[j, i]
        if res <= tol or it >= maxiter:
            break
        apply_operator_mf(coef, x, ix, wx, iz, wz, nx, nz, ps, tmp)
        for i in range(n):
            tmp[i] = b[i] - tmp[i]
        _lu_solve_split(LD, LI, Lx, Lxi, Lxp, Linv, UD, UI, Ux, Uxi, Uxp, Uinv, perm_r,
                        perm_c, tmp, r, ywork)
        beta = np.sqrt(np.dot(r, r))
        res = beta
    return x, it, res


def _split_triangular(T, lower: bool, cover: float = 0.98):
    """A triangular factor's strict part for :func:`_triangular_sweeps`: (padded data,
    padded column indices, overflow data, overflow indices, overflow row pointers, inverse
    diagonal). The padded width is the smallest row length that ``cover`` of the rows fit;
    the entries farthest from the diagonal overflow (in CSR) where a row is longer."""
    T = T.tocsr()
    T.sort_indices()
    diag = T.diagonal()
    if np.any(diag == 0.0):
        raise ValueError("singular triangular factor")
    S = (sp.tril(T, -1) if lower else sp.triu(T, 1)).tocsr()
    S.sort_indices()
    n = S.shape[0]
    lengths = np.diff(S.indptr)
    width = int(np.sort(lengths)[min(n - 1, max(0, int(np.ceil(cover * n)) - 1))]) if n else 0
    D = np.zeros((n, width))
    I = np.repeat(np.arange(n, dtype=np.int32)[:, None], width, axis=1)   # padding: the row itself
    k = np.minimum(lengths, width)
    row = np.repeat(np.arange(n), lengths)
    # place in its row, counted from the diagonal: 0 is the entry nearest it (the sorted
    # row's last in L, first in U), which goes to L's last slot and U's first; the others
    # fill the remaining slots outward and overflow past the width
    rank = np.arange(S.nnz) - np.repeat(S.indptr[:-1], lengths)
    if lower:
        rank = np.repeat(lengths, lengths) - 1 - rank
    inside = rank < width
    slot = np.where(rank == 0, width - 1 if lower else 0, rank - 1 if lower else rank)
    D[row[inside], slot[inside]] = S.data[inside]
    I[row[inside], slot[inside]] = S.indices[inside]
    extra = lengths - k
    xp = np.zeros(n + 1, np.int32)
    np.cumsum(extra, out=xp[1:])
    return (D, I, S.data[~inside].copy(), S.indices[~inside].astype(np.int32), xp, 1.0 / diag)


class FusedGMRES:
    """The matrix-free fast path: GMRES on the per-node coefficients ``coef`` (6, n)
    with the split LU preconditioner, workspaces allocated once."""

    #: scratch space, not state: a checkpoint need not carry it
    __checkpoint_exclude__ = ("V", "H", "work")

    def __init__(self, lu, ix, wx, iz, wz, nx, nz, restart=30):
        lower = _split_triangular(lu.L, True)
        upper = _split_triangular(lu.U, False)
        pr, pc = lu.perm_r.astype(np.int64), lu.perm_c.astype(np.int64)
        ident = np.arange(pr.size)
        if np.array_equal(pr, ident) and np.array_equal(pc, ident):   # no permuted copies
            pr = pc = np.zeros(0, np.int64)
        self.lu_args = (*lower, *upper, pr, pc)
        self.st = (np.ascontiguousarray(ix, np.int64), np.ascontiguousarray(wx, float),
                   np.ascontiguousarray(iz, np.int64), np.ascontiguousarray(wz, float),
                   int(nx), int(nz))
        n = nx * nz
        self.n = n
        self._alloc(restart)
        self.work = np.empty((5, n))

    def _alloc(self, restart):
        self.restart = restart
        self.V = np.empty((restart + 1, self.n))
        self.H = np.zeros((restart + 1, restart))

    def ensure_workspace(self, restart):
        """Size the Krylov workspaces for ``restart`` (by their shape: a checkpoint restores
        ``restart`` but not the excluded V and H)."""
        if self.V.shape != (restart + 1, self.n) or self.H.shape != (restart + 1, restart):
            self._alloc(restart)

    def matvec(self, coef, v):
        out = np.empty(self.n)
        apply_operator_mf(coef, np.ascontiguousarray(v, float), *self.st, self.work[1], out)
        return out

    def precond(self, v):
        out = np.empty(self.n)
        _lu_solve_split(*self.lu_args, np.ascontiguousarray(v, float), out, self.work[2])
        return out

    def solve(self, coef, b, x0, rtol, atol, restart, maxiter):
        self.ensure_workspace(restart)
        return gmres_mf_lu(coef, *self.st, *self.lu_args, np.ascontiguousarray(b, float),
                           np.ascontiguousarray(x0, float), float(rtol), float(atol),
                           int(restart), int(maxiter), self.V, self.H, self.work)


@njit(cache=True, error_model="numpy")
def stencil_apply(idx, w, f, out):
    """out[i] = sum_a w[i, a] f[idx[i, a]] (a 1D finite-difference derivative)."""
    for i in range(idx.shape[0]):
        s = 0.0
        for a in range(idx.shape[1]):
            s += w[i, a] * f[idx[i, a]]
        out[i] = s
    return out


@njit(cache=True, fastmath=_FAST, error_model="numpy")
def fd_stage(eta, phi_s, x0, dx_idx, dx_w, dxx_idx, dxx_w, sigma, h, h_x, h_xx, walls, dz_top,
             g, coef, ix, wx, iz, wz, nx, nz, LD, LI, Lx, Lxi, Lxp, Linv, UD, UI, Ux, Uxi, Uxp,
             Uinv, perm_r, perm_c, rtol, atol, restart, maxiter, V, H, work):
    """One Runge-Kutta stage's right-hand side with finite differences in x, compiled
    whole (the fast path of ``PotentialFlowModel._rhs``: the same steps, with sums that
    may round in another order than NumPy's): eta_x and eta_xx by the x-stencils, the
    transform coefficients into ``coef``, the Laplace solve for phi with phi = phi_s at
    sigma = 1 (:func:`gmres_mf_lu` from ``x0``), w~ = (D_sigma phi)(sigma = 1) / (h + eta),
    phi_s_x, and the Zakharov conditions (``free_surface.zakharov_rhs``):

        eta_t = -eta_x phi_s_x + w~ (1 + eta_x^2),
        phi_s_t = -g eta - phi_s_x^2 / 2 + w~^2 (1 + eta_x^2) / 2.

    Returns (phi flat, iterations, residual, eta_x, phis_x, w, eta_t, phis_t, bad): ``bad`` the first node whose w~ is not finite, or -1."""
    n = nx * nz
    eta_x = stencil_apply(dx_idx, dx_w, eta, np.empty(nx))
    eta_xx = stencil_apply(dxx_idx, dxx_w, eta, np.empty(nx))
    transform_coefficients_nb(sigma, h, h_x, h_xx, eta, eta_x, eta_xx, walls, coef)
    b = np.zeros(n)
    for i in range(nx):
        b[i * nz + nz - 1] = phi_s[i]
    phi, it, res = gmres_mf_lu(coef, ix, wx, iz, wz, nx, nz, LD, LI, Lx, Lxi, Lxp, Linv, UD,
                               UI, Ux, Uxi, Uxp, Uinv, perm_r, perm_c, b, x0, rtol, atol,
                               restart, maxiter, V, H, work)
    w = np.empty(nx)
    bad = -1
    for i in range(nx):
        s = 0.0
        for j in range(nz):
            s += phi[i * nz + j] * dz_top[j]
        w[i] = s / (h[i] + eta[i])
        if bad < 0 and not np.isfinite(w[i]):
            bad = i
    phis_x = stencil_apply(dx_idx, dx_w, phi_s, np.empty(nx))
    eta_t = np.empty(nx)
    phis_t = np.empty(nx)
    for i in range(nx):
        ex = eta_x[i]
        px = phis_x[i]
        s = 1.0 + ex * ex
        eta_t[i] = -ex * px + w[i] * s
        phis_t[i] = -g * eta[i] - 0.5 * px * px + 0.5 * w[i] * w[i] * s
    return phi, it, res, eta_x, phis_x, w, eta_t, phis_t, bad
