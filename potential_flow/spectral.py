"""Fourier x-derivatives on a periodic grid through pyfftw plans built once.

d^m f / dx^m = IFFT[(i k)^m FFT f], k = 2 pi n / length (n = 0 .. nx/2); the Nyquist
mode is dropped for odd m (it has no real derivative). Exact for trigonometric
polynomials of degree < nx/2 (spectral accuracy for smooth periodic fields).
Arrays carry x along axis 0: shape (nx,) or (nx, nz).
"""
from __future__ import annotations

import numpy as np

try:
    import pyfftw
    import pyfftw.builders as _b
except ImportError:  # pragma: no cover - pyfftw is a declared dependency
    pyfftw = None


class FourierDerivative:
    def __init__(self, nx: int, length: float, nz: int | None = None):
        self.nx, self.length = nx, length
        k = 2 * np.pi * np.fft.rfftfreq(nx, d=length / nx)
        self._ik = {}
        for m in (1, 2):
            f = (1j * k) ** m
            if m % 2 == 1 and nx % 2 == 0:
                f[-1] = 0.0
            self._ik[m] = f
        self._plans = {}
        shapes = [(nx,)] + ([(nx, nz)] if nz else [])
        for shp in shapes:
            self._plans[shp] = self._make(shp)

    def _make(self, shape):
        if pyfftw is None:
            return None
        a = pyfftw.empty_aligned(shape, dtype="float64")
        fwd = _b.rfft(a, axis=0, planner_effort="FFTW_ESTIMATE", threads=1)
        c = pyfftw.empty_aligned(fwd.output_shape, dtype="complex128")
        inv = _b.irfft(c, n=self.nx, axis=0, planner_effort="FFTW_ESTIMATE", threads=1)
        return fwd, inv

    def diff(self, f: np.ndarray, m: int = 1) -> np.ndarray:
        """m-th x-derivative (m = 1 or 2) of f, x along axis 0."""
        f = np.asarray(f, float)
        plan = self._plans.get(f.shape)
        if plan is None:
            plan = self._plans[f.shape] = self._make(f.shape)
        mult = self._ik[m].reshape((-1,) + (1,) * (f.ndim - 1))
        if plan is None:
            return np.fft.irfft(np.fft.rfft(f, axis=0) * mult, n=self.nx, axis=0)
        fwd, inv = plan
        fh = fwd(f) * mult
        return inv(fh).copy()

    def filter_factors(self, alpha: float, order: int = 36) -> np.ndarray:
        """exp(-alpha (n / n_Nyquist)^order) for the rfft modes n = 0 .. nx/2 (Hou & Li 2007,
        J. Comput. Phys. 226, 379-397: alpha = 36, order 36 keeps the lower 2/3 of the modes to
        within 1.65e-5 and removes the Nyquist mode)."""
        n = np.arange(self.nx // 2 + 1) / (self.nx / 2)
        return np.exp(-alpha * n ** order)

    def apply_filter(self, f: np.ndarray, factors: np.ndarray) -> np.ndarray:
        """f with its Fourier modes multiplied by ``factors`` (x along axis 0)."""
        f = np.asarray(f, float)
        mult = factors.reshape((-1,) + (1,) * (f.ndim - 1))
        return np.fft.irfft(np.fft.rfft(f, axis=0) * mult, n=self.nx, axis=0)
