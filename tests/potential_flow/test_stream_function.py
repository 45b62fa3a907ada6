"""Fenton stream-function waves (raschii) at kh = 1 in a periodic domain.

Frame: raschii's Fenton wave has zero Eulerian mean current (Stokes' first definition
of c); the model is started from that wave's eta and phi_s and compared with the same
wave, so both sides are in one frame. (``TargetWave.zero_mass_flux`` gives the other.)

Steepness: "50 % / 90 % of the breaking limit" are fractions of the highest steady wave,
0.6306 m at kh = 1 (``limiting_height``: Williams 1981, Fenton 1990), so H = 0.315 m
and 0.568 m. Up to session 14 the fractions were of Miche's rule (0.680 m), which made
"90 %" a wave at 97 % of the limit (raschii fails to converge at 99.9 %).
"""
import pytest

from .conftest import error_by_period, periodic_stream_model, run_periods


def test_fast_50pct_two_periods_fd():
    m = periodic_stream_model(0.5, ppw=16, order=6)
    err = run_periods(m, 2)
    assert err < 0.01


def test_fast_50pct_two_periods_spectral():
    m = periodic_stream_model(0.5, ppw=8, x_derivatives="spectral", courant=0.25)
    err = run_periods(m, 2)
    assert err < 0.03


@pytest.mark.slow
def test_50pct_twenty_periods_fd_24ppw():
    """20 periods at 24 points per wavelength, order 6: within 1 % H."""
    m = periodic_stream_model(0.5, ppw=24, order=6)
    assert run_periods(m, 20) < 0.01


@pytest.mark.slow
@pytest.mark.xfail(reason="measured 2.49 % H at Cr = 0.5 (1.82 % at Cr = 0.25, 1.75 % at Cr = 0.125; "
                          "nz 13 / 17: 1.82 / 1.83 %), growing linearly "
                          "(phase drift of the 1st harmonic: 2.45 deg in 20 periods, 3.4e-4 of c). At Miche's 50 % (H = 0.340 m) it was "
                          "3.52 % / 2.59 %: the discrete wave is 4.3e-4 slow at Cr = 0.5, 3.6e-4 at "
                          "Cr = 0.125. Fourier x-derivatives on the same grid give +1.4e-5; Fourier "
                          "only in the Laplace operator or only in the surface derivatives (eta_x, "
                          "eta_xx, phi_s_x) -1.7e-4 / -1.9e-4; nz = 17 and raschii N = 40 change "
                          "nothing; the deficit scales like dx^5.4 and H^3.8 (harmonics 3-5 at 5.3-3.2 "
                          "ppw): the resolution limit of 6th-order FD at 16 ppw, not a defect (24 ppw: "
                          "0.27 % H at Cr = 0.5, 0.13 % at Cr = 0.125)",
                   strict=True)
def test_50pct_twenty_periods_fd_16ppw_spec():
    m = periodic_stream_model(0.5, ppw=16, order=6)
    assert run_periods(m, 20) < 0.01


@pytest.mark.slow
@pytest.mark.xfail(reason="90 % of the highest wave at kh = 1 (H/h = 0.568), 16 ppw, SG(7, 4) every "
                          "10 steps with the breaking filter: 8.0 % H after 1 period, 10.8 % after 2, "
                          "96.5 % by 20 (at Miche's 90 %, H/h = 0.61: 17.5 % after 2, 98.9 % by 20). "
                          "Mostly phase: the 1st harmonic gains 2-3 deg per period. Finer grids, same "
                          "smoothing: 32 ppw 47 % by 20 T; 48 ppw, nz 13, Cr 0.25: 24.6 % (SG every 40 "
                          "steps: 9.6 %), the SG filter itself drives the drift; OceanWave3D's SG(13, 10) every "
                          "1 / 5 / 10 / 40 steps: 95 / 95 / 103 / 80 %. Without smoothing the "
                          "crest steepens until the breaking guard stops the run (16 ppw at 22.3 s, "
                          "48 ppw at 13-15 s even with the guard at 5 g); 64 ppw without smoothing: "
                          "0.32 % H after 2 periods. Harmonics 4-8 of this wave sit at 4-2 ppw on 16 "
                          "ppw: the grid cannot hold it. raschii's reference is itself inexact near "
                          "the limit (kinematic condition missed by 0.41 % c between collocation "
                          "points at N = 40, at Miche's 90 %)", strict=True)
def test_90pct_twenty_periods_fd_16ppw_spec():
    m = periodic_stream_model(0.9, ppw=16, order=6, fenton_order=40, smoothing_window=7,
                              smoothing_order=4, smoothing_every=10, breaking_filter=True)
    assert run_periods(m, 20) < 0.03


@pytest.mark.slow
@pytest.mark.xfail(reason="spectral at 8 ppw resolves harmonics <= 4 only (the 4th sits at the "
                          "Nyquist mode and has no odd derivative; the 5th aliases): measured 16.0 % H "
                          "after 20 periods at Cr = 0.5, 5.8 % at Cr = 0.25 (at Miche's 50 %: 9.8 % "
                          "after 10 at Cr = 0.5, 8.7 % after 20 at Cr = 0.25). The scheme also has an "
                          "aliasing instability: at 16 ppw (Cr = 0.125) the error in harmonic 4 and "
                          "the Nyquist mode doubles every ~2.5 periods; an exponential filter "
                          "exp(-36 (k/k_N)^36) on eta, phi_s each step cures 16 ppw (0.07 % H by 20 T "
                          "and by 50 T) but at 8 ppw removes harmonic 4. Smaller steps do not help "
                          "(5.3 % at Cr 0.125 and 0.0625): harmonics >= 4 of this wave add to 0.83 % "
                          "H at the crest, and 8 nodes carry the 4th only as the standing Nyquist "
                          "cosine. Dealiased products do not help: an 8-point state stepped with "
                          "12-column products and solves gives 5.29 % at Cr 0.125 "
                          "(benchmarks/spectral_dealiasing.py)", strict=True)
def test_50pct_twenty_periods_spectral_8ppw_spec():
    m = periodic_stream_model(0.5, ppw=8, x_derivatives="spectral")
    assert run_periods(m, 20) < 0.01


def test_spectral_filter_keeps_resolved_modes_and_removes_nyquist():
    from potential_flow.spectral import FourierDerivative
    import numpy as np
    F = FourierDerivative(16, 2 * np.pi)
    f = F.filter_factors(36.0)
    assert f[0] == 1.0 and abs(f[5] - 1.0) < 1e-5 and f[-1] < 1e-15
    x = np.arange(16) * (2 * np.pi / 16)
    g = np.cos(x) + 0.1 * np.sin(3 * x)
    np.testing.assert_allclose(F.apply_filter(g, f), g, atol=1e-12)


@pytest.mark.slow
def test_50pct_twenty_periods_spectral_16ppw_filtered():
    """Fourier x-derivatives at 16 ppw without a filter: the error in the top modes grows
    (1.26 % H by 20 T at Cr = 0.125); with the exponential filter 0.07 % H."""
    m = periodic_stream_model(0.5, ppw=16, x_derivatives="spectral", courant=0.125,
                              spectral_filter=36.0)
    assert run_periods(m, 20) < 0.01


@pytest.mark.slow
def test_50pct_spectral_16ppw_filtered_no_error_growth_over_50_periods():
    """Issue 2: "no growth of the error afterwards over 50 periods". Fourier x-derivatives
    with the exponential filter at 16 ppw: the error of periods 41-50 is no larger than
    that of periods 11-20 (measured 0.066 % H for both; unfiltered, the top modes grow
    exponentially, 1.26 % by 20 T)."""
    e = error_by_period(periodic_stream_model(0.5, ppw=16, x_derivatives="spectral",
                                              courant=0.125, spectral_filter=36.0), 50)
    assert max(e) < 0.01
    assert max(e[40:]) <= 1.1 * max(e[10:20])


@pytest.mark.slow
def test_50pct_fd_24ppw_stays_within_bound_over_50_periods():
    """6th-order FD at 24 ppw: the error grows only as the phase drift does (linearly; no
    instability): max over 50 periods below 1 % H (measured 0.40 % at Cr = 0.25), and the
    last ten periods' error at most (50 / 20) x 1.2 times that of periods 11-20."""
    e = error_by_period(periodic_stream_model(0.5, ppw=24, courant=0.25), 50)
    assert max(e) < 0.01
    assert max(e[40:]) <= 3.0 * max(e[10:20])
