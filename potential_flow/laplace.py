"""The sigma-transformed Laplace problem for the potential (OceanWave3D approach).

With sigma = (z + h) / d, d = eta + h (Engsig-Karup et al. 2009, J. Comput. Phys. 228,
2100-2118, eqs. 9-12) the Laplace equation phi_xx + phi_zz = 0 becomes, at fixed sigma,

    phi_xx + 2 s_x phi_xs + (s_x^2 + s_z^2) phi_ss + s_xx phi_s = 0,

    s_x  = (h_x - sigma d_x) / d,
    s_xx = (h_xx - sigma d_xx - 2 s_x d_x) / d,     s_z = 1 / d,

(subscript s: d/dsigma). Boundary conditions:

* surface sigma = 1: Dirichlet phi = phi_s;
* bed sigma = 0 (z = -h(x)): dphi/dn = 0, i.e. h_x (phi_x + s_x phi_s) + s_z phi_s = 0;
* walls x = 0, length (non-periodic domains): phi_x + s_x phi_s = 0.

The discrete operator is assembled once on a FIXED sparse pattern (the tensor product of
the x and sigma stencils of every node); each stage only the per-row coefficients
(1, s_x, s_xx, ...) change and the values are recomputed by a few vectorised products
of those coefficients with precomputed stencil weights -- no per-node Python loop.

Solvers: ``direct`` (sparse LU of the full operator every solve) or ``gmres``: GMRES
preconditioned from the left with the LU factorisation of the 2nd-order operator
linearised about still water (eta = 0), factorised once (Engsig-Karup et al. 2009,
sec. 4; OceanWave3D). Stopping rule: |M^-1 r_k| < rtol |M^-1 r_0| + atol.
The initial guess is passed in by the caller (``PotentialFlowModel`` extrapolates it per
Runge-Kutta stage) or else extrapolated in time through the last solutions.
The GMRES exists three times: :func:`gmres_left` in NumPy (the reference),
``potential_flow._gmres_numba.gmres_csr_lu`` compiled with numba on the assembled CSR
matrix (its operation-for-operation twin), and the fast path
``_gmres_numba.gmres_mf_lu``: the operator applied matrix-free from the per-node
coefficients and the stencil tables (so a stage needs no assembly: the CSR values are
built lazily, only if something asks for ``op.data``), the triangular solves with split,
inverted diagonals (in place, with no permuted copies, for natural-order factors), and
caller-owned workspaces. The preconditioner is factorised in the
natural banded order without pivoting when that is accurate (``factor_preconditioner``).
With finite differences in x, :meth:`LaplaceSolver.solve_fd_stage` runs a whole
Runge-Kutta stage (surface derivatives, coefficients, this GMRES, w~ and the Zakharov
right-hand side) in one compiled call, ``_gmres_numba.fd_stage``; the model's stage done
one call at a time is its twin.
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from scipy.linalg import solve_triangular

from .errors import InstabilityError
from .grid import SigmaGrid
from .stencils import derivative_matrix, stencil_weights

try:
    from ._gmres_numba import assemble_from_stencils as _assemble
    from ._gmres_numba import transform_coefficients_nb as _coeffs_nb
except ImportError:  # numba missing: NumPy path
    _assemble = None
    _coeffs_nb = None


# ---------------------------------------------------------------------- coefficients
def transform_coefficients(grid: SigmaGrid, eta, eta_x, eta_xx, h_x, h_xx, walls: bool):
    """Per-node coefficients (c_id, c_xx, c_x, c_ss, c_s, c_xs), each (nx, nz), of

        c_id phi + c_xx phi_xx + c_x phi_x + c_ss phi_ss + c_s phi_s + c_xs phi_xs

    for the interior (transformed Laplacian), bed, wall and surface rows.
    """
    nx, nz = grid.shape
    sig = grid.sigma[None, :]
    h = grid.h[:, None]
    d = h + np.asarray(eta)[:, None]
    d_x = (h_x + eta_x)[:, None]
    d_xx = (h_xx + eta_xx)[:, None]
    hx = np.broadcast_to(h_x[:, None], (nx, nz))
    s_x = (hx - sig * d_x) / d
    s_xx = (h_xx[:, None] - sig * d_xx - 2.0 * s_x * d_x) / d
    s_z = np.broadcast_to(1.0 / d, (nx, nz))
    z = np.zeros((nx, nz))
    c_id, c_x = z.copy(), z.copy()
    c_xx = np.ones((nx, nz))
    c_ss = s_x ** 2 + s_z ** 2
    c_s = s_xx.copy()
    c_xs = 2.0 * s_x
    # walls (sigma interior rows at x = 0 and x = length)
    if walls and not grid.periodic:
        for i in (0, nx - 1):
            c_xx[i], c_ss[i], c_xs[i] = 0.0, 0.0, 0.0
            c_x[i] = 1.0
            c_s[i] = s_x[i]
    # bed (corners included)
    c_xx[:, 0], c_ss[:, 0], c_xs[:, 0] = 0.0, 0.0, 0.0
    c_x[:, 0] = hx[:, 0]
    c_s[:, 0] = hx[:, 0] * s_x[:, 0] + s_z[:, 0]
    # surface: Dirichlet
    for c in (c_xx, c_x, c_ss, c_s, c_xs):
        c[:, -1] = 0.0
    c_id[:, -1] = 1.0
    return c_id, c_xx, c_x, c_ss, c_s, c_xs


class FixedPatternOperator:
    """The discrete transformed Laplacian as a CSR matrix with a fixed pattern.

    values = sum_m c_m[row] * W_m[entry], m over (id, xx, x, ss, s, xs), with the
    stencil weights W_m precomputed per nonzero in CSR order.
    """

    def __init__(self, grid: SigmaGrid, order_x: int, order_sigma: int, walls: bool = True):
        nx, nz = grid.shape
        ix, wx = grid.x_stencil_weights(order_x, 2)
        iz, wz = stencil_weights(grid.sigma, order_sigma, 2)
        sx, sz = ix.shape[1], iz.shape[1]
        selfx = (ix == np.arange(nx)[:, None]).astype(float)      # (nx, sx)
        selfz = (iz == np.arange(nz)[:, None]).astype(float)      # (nz, sz)
        I = np.arange(nx)[:, None, None, None]
        J = np.arange(nz)[None, :, None, None]
        shape4 = (nx, nz, sx, sz)
        rows = np.broadcast_to(I * nz + J, shape4)
        cols = ix[:, None, :, None] * nz + iz[None, :, None, :]
        A_loc = np.broadcast_to(np.arange(sx)[None, None, :, None], shape4).ravel()
        B_loc = np.broadcast_to(np.arange(sz)[None, None, None, :], shape4).ravel()
        ax = lambda a: a[:, None, :, None]          # noqa: E731  (nx, 1, sx, 1)
        az = lambda a: a[None, :, None, :]          # noqa: E731  (1, nz, 1, sz)
        W = {
            "id": ax(selfx) * az(selfz),
            "xx": ax(wx[2]) * az(selfz),
            "x": ax(wx[1]) * az(selfz),
            "ss": ax(selfx) * az(wz[2]),
            "s": ax(selfx) * az(wz[1]),
            "xs": ax(wx[1]) * az(wz[1]),
        }
        W = {k: np.broadcast_to(v, shape4).ravel() for k, v in W.items()}
        rows, cols = rows.ravel(), np.broadcast_to(cols, shape4).ravel()
        # surface rows keep only their diagonal entry
        keep = (rows % nz != nz - 1) | (W["id"] != 0.0)
        jrow = rows % nz
        irow = rows // nz
        bed = jrow == 0
        wall = (~bed) & (jrow != nz - 1) & ((irow == 0) | (irow == nx - 1)) & (walls and not grid.periodic)
        # bed and wall rows use only phi_x and phi_sigma: the mixed/second-derivative
        # entries off the two lines through the node are structurally zero there
        line = (W["x"] != 0.0) | (W["s"] != 0.0) | (W["id"] != 0.0)
        keep &= ~((bed | wall) & ~line)
        rows, cols = rows[keep], cols[keep]
        A_loc, B_loc = A_loc[keep], B_loc[keep]
        W = {k: v[keep] for k, v in W.items()}
        order = np.lexsort((cols, rows))
        self.ix, self.iz = ix, iz
        self.ea = A_loc[order].astype(np.int32)
        self.eb = B_loc[order].astype(np.int32)
        self.nz = nz
        self.wx = np.ascontiguousarray(wx)
        self.wz = np.ascontiguousarray(wz)
        self.selfx = np.argmax(selfx, axis=1).astype(np.int32)
        self.selfz = np.argmax(selfz, axis=1).astype(np.int32)
        self.rows = rows[order]
        self.cols = cols[order].astype(np.int32)
        self.W = {k: np.ascontiguousarray(v[order]) for k, v in W.items()}
        n = nx * nz
        self.n = n
        self.indptr = np.zeros(n + 1, np.int32)
        np.cumsum(np.bincount(self.rows, minlength=n), out=self.indptr[1:])
        self._data = np.zeros(self.rows.size)
        self._pending = None

    @property
    def data(self) -> np.ndarray:
        """The CSR values (assembled on first use after a :meth:`defer`)."""
        if self._pending is not None:
            coeffs, self._pending = self._pending, None
            self.update(coeffs)
        return self._data

    @data.setter
    def data(self, value):
        self._pending = None
        self._data = value

    def defer(self, coef: np.ndarray) -> None:
        """Record new coefficients (6, n) without assembling: the matrix-free GMRES
        needs no values, the CSR values are built only if something asks for them.
        ``coef`` is referenced, not copied."""
        self._pending = coef

    def update(self, coeffs, use_numba: bool = True) -> np.ndarray:
        """Recompute the values from the per-node coefficients (each (nx, nz))."""
        self._pending = None
        if use_numba and _assemble is not None:
            if self._data.size != self.rows.size:
                self._data = np.zeros(self.rows.size)
            if isinstance(coeffs, np.ndarray) and coeffs.shape == (6, self.n):
                coef = coeffs
            else:
                coef = np.empty((6, self.n))
                for m, c in enumerate(coeffs):
                    coef[m] = np.asarray(c, float).ravel()
            _assemble(self.indptr, self.ea, self.eb, self.nz, self.wx, self.wz, self.selfx,
                      self.selfz, coef, self._data)
            return self._data
        r = self.rows
        names = ("id", "xx", "x", "ss", "s", "xs")
        data = np.zeros(r.size)
        for name, c in zip(names, coeffs):
            cf = np.asarray(c).ravel()
            if np.any(cf):
                data += cf[r] * self.W[name]
        self.data = data
        return data

    def matrix(self) -> sp.csr_matrix:
        return sp.csr_matrix((self.data, self.cols, self.indptr), shape=(self.n, self.n))


# ---------------------------------------------------------------------- GMRES (NumPy)
def gmres_left(matvec, precond, b, x0, rtol=1e-8, atol=1e-6, restart=30, maxiter=300):
    """Restarted GMRES, left-preconditioned (Saad 2003, Alg. 9.4), modified Gram-Schmidt
    with Givens rotations. Stops when |M^-1 (b - A x_k)| < rtol |M^-1 (b - A x_0)| + atol.

    Returns (x, iterations, final preconditioned residual norm).
    """
    x = np.array(x0, float, copy=True)
    r = precond(b - matvec(x))
    beta = np.linalg.norm(r)
    tol = rtol * beta + atol
    it = 0
    res = beta
    n = b.size
    while res > tol and it < maxiter:
        m = restart
        V = np.zeros((m + 1, n))
        H = np.zeros((m + 1, m))
        cs, sn = np.zeros(m), np.zeros(m)
        g = np.zeros(m + 1)
        g[0] = beta
        V[0] = r / beta
        k_used = 0
        for k in range(m):
            w = precond(matvec(V[k]))
            for l in range(k + 1):
                H[l, k] = w @ V[l]
                w -= H[l, k] * V[l]
            H[k + 1, k] = np.linalg.norm(w)
            if H[k + 1, k] > 0:
                V[k + 1] = w / H[k + 1, k]
            for l in range(k):
                t = cs[l] * H[l, k] + sn[l] * H[l + 1, k]
                H[l + 1, k] = -sn[l] * H[l, k] + cs[l] * H[l + 1, k]
                H[l, k] = t
            den = np.hypot(H[k, k], H[k + 1, k])
            cs[k], sn[k] = (1.0, 0.0) if den == 0 else (H[k, k] / den, H[k + 1, k] / den)
            H[k, k] = cs[k] * H[k, k] + sn[k] * H[k + 1, k]
            H[k + 1, k] = 0.0
            g[k + 1] = -sn[k] * g[k]
            g[k] = cs[k] * g[k]
            it += 1
            k_used = k + 1
            res = abs(g[k + 1])
            if res <= tol or it >= maxiter:
                break
        y = solve_triangular(H[:k_used, :k_used], g[:k_used])
        x += V[:k_used].T @ y
        if res <= tol or it >= maxiter:
            break          # converged: the Givens estimate is the residual norm
        r = precond(b - matvec(x))
        beta = np.linalg.norm(r)
        res = beta
    return x, it, res


def factor_preconditioner(A: sp.csc_matrix):
    """Sparse LU of the preconditioner matrix.

    First in the natural (x-major, sigma-minor) order without pivoting: the matrix is
    banded (half-bandwidth nz + 1) and close to an M-matrix, and this gives about 25 %
    fewer factor entries than COLAMD with partial pivoting (cheaper triangular solves).
    Accepted only if the factors are finite and solve A x = v to 1e-10 relative;
    otherwise COLAMD with threshold pivoting."""
    try:
        lu = spla.splu(A, permc_spec="NATURAL", diag_pivot_thresh=0.0,
                       options=dict(SymmetricMode=True))
        v = np.random.default_rng(0).standard_normal(A.shape[0])
        xv = lu.solve(v)
        if (np.all(np.isfinite(lu.L.data)) and np.all(np.isfinite(lu.U.data))
                and np.linalg.norm(A @ xv - v) <= 1e-10 * np.linalg.norm(v)):
            return lu
    except RuntimeError:   # exactly singular pivot
        pass
    return spla.splu(A, permc_spec="COLAMD")


# ---------------------------------------------------------------------- the solver
class LaplaceSolver:
    """Solve the sigma-transformed Laplace problem for phi on all nodes.

    ``x_derivatives='spectral'`` (periodic only) applies the operator matrix-free with
    Fourier x-derivatives (``spectral.FourierDerivative``) and always uses GMRES with
    the same 2nd-order FD LU preconditioner.
    """

    def __init__(self, grid: SigmaGrid, order: int = 6, order_sigma: int | None = None,
                 solver: str = "gmres", rtol: float = 1e-8, atol: float = 1e-6,
                 walls: bool = True, x_derivatives: str = "fd", use_numba: bool = True,
                 restart: int = 30, maxiter: int = 300, preconditioner_order: int = 2):
        self.grid = grid
        self.order = order
        self.order_sigma = order_sigma or order
        self.solver = solver
        self.rtol, self.atol = rtol, atol
        self.walls = walls and not grid.periodic
        self.x_derivatives = x_derivatives
        self.restart, self.maxiter = restart, maxiter
        #: FD order of the still-water operator whose LU preconditions GMRES (2 as in
        #: OceanWave3D)
        self.preconditioner_order = preconditioner_order
        nx, nz = grid.shape
        self.h_x, self.h_xx = grid.depth_derivatives(order)
        self.op = FixedPatternOperator(grid, order, self.order_sigma, self.walls)
        # preconditioner: 2nd-order operator at eta = 0, factorised once
        po = self.preconditioner_order
        pre = FixedPatternOperator(grid, po, min(po, self.order_sigma), self.walls)
        hx2, hxx2 = grid.depth_derivatives(po)
        zero = np.zeros(nx)
        pre.update(transform_coefficients(grid, zero, zero, zero, hx2, hxx2, self.walls))
        self.lu = factor_preconditioner(pre.matrix().tocsc())
        self.Dz = derivative_matrix(grid.sigma, self.order_sigma, 1).toarray()
        self.Dzz = derivative_matrix(grid.sigma, self.order_sigma, 2).toarray()
        self.spectral = None
        if x_derivatives == "spectral":
            if not grid.periodic:
                raise ValueError("spectral x-derivatives need a periodic grid")
            from .spectral import FourierDerivative
            self.spectral = FourierDerivative(nx, grid.length, nz)
            self.solver = "gmres"
        self.use_numba = use_numba
        self._cbuf = None
        self._numba = None
        #: the fast path: matrix-free fused GMRES (``_gmres_numba.FusedGMRES``) on the
        #: coefficients, no assembly; ``_numba`` (assembled CSR) stays as its reference
        self._fused = None
        if use_numba and self.solver == "gmres" and self.spectral is None:
            try:
                from ._gmres_numba import FusedGMRES, NumbaGMRES
                self._numba = NumbaGMRES(self.lu, self.op)
                op = self.op
                self._fused = FusedGMRES(self.lu, op.ix, op.wx, op.iz, op.wz, nx, nz, restart)
            except ImportError:  # numba missing: NumPy twin
                self._numba = None
                self._fused = None
        self._history: list[tuple[float, np.ndarray]] = []
        self.extrapolation = 3    # points of the time extrapolation of the initial guess
        self.iterations = 0
        self.residual = 0.0
        self.total_iterations = 0
        self.solves = 0
        self._coeffs = None
        self._dz_top = np.ascontiguousarray(self.Dz[-1])

    # -- operator ----------------------------------------------------------
    @property
    def coeffs(self):
        """The per-node coefficients (c_id, c_xx, c_x, c_ss, c_s, c_xs), each (nx, nz), of
        the surface last set (views into the compiled path's buffer)."""
        if self._coeffs is None and self._cbuf is not None:
            nx, nz = self.grid.shape
            return tuple(c.reshape(nx, nz) for c in self._cbuf)
        return self._coeffs

    @coeffs.setter
    def coeffs(self, value):   # a checkpoint written before the property restores through it
        self._coeffs = value

    def set_surface(self, eta, eta_x, eta_xx):
        """Update the operator for the current surface (values only, fixed pattern)."""
        self.eta = np.asarray(eta, float)
        if self.use_numba and _coeffs_nb is not None:
            nx, nz = self.grid.shape
            if self._cbuf is None:
                self._cbuf = np.zeros((6, nx * nz))
            _coeffs_nb(self.grid.sigma, self.grid.h, self.h_x, self.h_xx, self.eta,
                       np.ascontiguousarray(eta_x, float), np.ascontiguousarray(eta_xx, float),
                       self.walls, self._cbuf)
            self._coeffs = None
        else:
            self._coeffs = transform_coefficients(self.grid, eta, eta_x, eta_xx, self.h_x,
                                                 self.h_xx, self.walls)
        if self.spectral is None:
            if self._fused is not None and _coeffs_nb is not None:
                self.op.defer(self._cbuf)   # assembled only on demand
            else:
                src = self._cbuf if (self.use_numba and _coeffs_nb is not None) else self.coeffs
                self.op.update(src, use_numba=self.use_numba)

    def matvec(self, v: np.ndarray) -> np.ndarray:
        if self.spectral is None:
            return self.op.matrix() @ v
        nx, nz = self.grid.shape
        phi = v.reshape(nx, nz)
        c_id, c_xx, c_x, c_ss, c_s, c_xs = self.coeffs
        p_s = phi @ self.Dz.T
        out = (c_id * phi + c_xx * self.spectral.diff(phi, 2) + c_x * self.spectral.diff(phi, 1)
               + c_ss * (phi @ self.Dzz.T)
               + c_s * p_s + c_xs * self.spectral.diff(p_s, 1))
        return out.ravel()

    def precond(self, v: np.ndarray) -> np.ndarray:
        return self.lu.solve(v)

    # -- solve -------------------------------------------------------------
    def _guess(self, t: float | None, n: int) -> np.ndarray:
        """Initial guess: Lagrange extrapolation in time through the last (up to
        ``self.extrapolation``) solutions at distinct times (OceanWave3D extrapolates the
        same way, Runge_Kutta_4.f90)."""
        hist = self._history
        if not hist:
            return np.zeros(n)
        if t is None or len(hist) == 1:
            return hist[-1][1].copy()
        for tk, pk in hist:
            if tk == t:
                return pk.copy()
        ts = [h[0] for h in hist]
        out = np.zeros(n)
        for i, (ti, pi) in enumerate(hist):
            li = 1.0
            for j, tj in enumerate(ts):
                if j != i:
                    li *= (t - tj) / (ti - tj)
            out += li * pi
        return out

    def _remember(self, t: float, phi: np.ndarray) -> None:
        hist = [h for h in self._history if h[0] != t]
        hist.append((t, phi.copy()))
        self._history = hist[-self.extrapolation:]

    def solve(self, phi_s: np.ndarray, t: float | None = None, numpy_twin: bool = False,
              x0: np.ndarray | None = None) -> np.ndarray:
        """phi at all nodes, shape (nx, nz), for the surface set by :meth:`set_surface`.

        ``x0``: initial guess (flat, n); default the time extrapolation of :meth:`_guess`."""
        nx, nz = self.grid.shape
        n = nx * nz
        b = np.zeros((nx, nz))
        b[:, -1] = phi_s
        b = b.ravel()
        if self.solver == "direct":
            phi = spla.spsolve(self.op.matrix().tocsc(), b)
            self.iterations = 0
            self.residual = float(np.linalg.norm(self.op.matrix() @ phi - b))
        else:
            x0 = self._guess(t, n) if x0 is None else np.ascontiguousarray(x0, float).ravel()
            if self._fused is not None and self._cbuf is not None and not numpy_twin:
                phi, it, res = self._fused.solve(self._cbuf, b, x0, self.rtol, self.atol,
                                                 self.restart, self.maxiter)
            elif self._numba is not None and not numpy_twin:
                phi, it, res = self._numba.solve(self.op.data, b, x0, self.rtol, self.atol,
                                                 self.restart, self.maxiter)
            else:
                phi, it, res = gmres_left(self.matvec, self.precond, b, x0, self.rtol, self.atol,
                                          self.restart, self.maxiter)
            self.iterations, self.residual = int(it), float(res)
        self._count(t, phi)
        return phi.reshape(nx, nz)

    def _count(self, t, phi) -> None:
        """A solve's bookkeeping (``iterations`` set): the totals and the time history."""
        self.total_iterations += self.iterations
        self.solves += 1
        if t is not None:
            self._remember(t, phi)

    @property
    def compiled_stage(self) -> bool:
        """Whether :meth:`solve_fd_stage` (the whole stage compiled) is available: GMRES
        on the matrix-free fast path, finite differences in x."""
        return (self._fused is not None and _coeffs_nb is not None and self.solver == "gmres"
                and self.spectral is None and self.use_numba)

    def solve_fd_stage(self, eta, phi_s, t, x0, g, dx_stencil, dxx_stencil):
        """A Runge-Kutta stage in one compiled call (``_gmres_numba.fd_stage``): the
        surface derivatives, :meth:`set_surface`, :meth:`solve` and :meth:`surface_w` with
        the Zakharov right-hand side. ``dx_stencil``, ``dxx_stencil``: (indices, weights)
        of the model's x-derivatives. Returns (phi (nx, nz), eta_x, phis_x, w, (eta_t,
        phis_t)); the solver's state (surface, iterations, history) is left as those
        calls leave it."""
        from ._gmres_numba import fd_stage
        nx, nz = self.grid.shape
        n = nx * nz
        args = self.fd_stage_args(g, dx_stencil, dxx_stencil)
        eta = np.ascontiguousarray(eta, float)
        phi_s = np.ascontiguousarray(phi_s, float)
        x0 = self._guess(t, n) if x0 is None else np.ascontiguousarray(x0, float).ravel()
        phi, it, res, eta_x, phis_x, w, eta_t, phis_t, bad = fd_stage(eta, phi_s, x0, *args)
        self.record_stage(t, eta, phi, it, res)
        if bad >= 0:
            raise InstabilityError("non-finite w (Laplace solution)", time=t, x=float(self.grid.x[bad]))
        return phi.reshape(nx, nz), eta_x, phis_x, w, (eta_t, phis_t)

    def fd_stage_args(self, g, dx_stencil, dxx_stencil) -> tuple:
        """``_gmres_numba.fd_stage``'s arguments after its initial guess (workspaces sized
        for the current ``restart``)."""
        if self._cbuf is None:
            self._cbuf = np.zeros((6, self.grid.nx * self.grid.nz))
        F = self._fused
        F.ensure_workspace(self.restart)
        return (*dx_stencil, *dxx_stencil, self.grid.sigma, self.grid.h, self.h_x, self.h_xx,
                self.walls, self._dz_top, float(g), self._cbuf, *F.st, *F.lu_args,
                float(self.rtol), float(self.atol), int(self.restart), int(self.maxiter), F.V,
                F.H, F.work)

    def record_stage(self, t, eta, phi, iterations, residual) -> None:
        """The solver's state after a compiled stage solved phi (flat) on the surface eta:
        what :meth:`set_surface` and :meth:`solve` leave (the coefficients are those in
        the stage buffer, applied to the operator when it is next needed)."""
        self.eta = eta
        self._coeffs = None
        self.op.defer(self._cbuf)
        self.iterations, self.residual = int(iterations), float(residual)
        self._count(t, phi)

    def reset_history(self):
        self._history = []

    def vertical_derivative(self, phi: np.ndarray) -> np.ndarray:
        """d phi / d sigma at every node (nx, nz)."""
        return phi @ self.Dz.T

    def surface_w(self, phi: np.ndarray) -> np.ndarray:
        """w~ = phi_z at the surface = (d phi/d sigma) / d at sigma = 1."""
        d = self.grid.h + self.eta
        return (phi @ self.Dz[-1]) / d
