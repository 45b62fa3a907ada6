"""Small-amplitude sloshing in a closed tank (sph.sloshing): first-mode period against
linear theory, omega^2 = g k tanh(k d), k = pi / L (L = 1 m, depth d = 0.5 m, a = 0.01 m,
4 periods, period from a damped-sine fit of the difference of two surface gauges at 0.1 L
and 0.9 L; the x position of the fluid's centre of mass gives the same period to
0.1-0.3 %). The amplitude decay per period against h/dp and alpha: benchmarks/sloshing.py.

Diagnosis (2026-12-14, periods T_sph / T_theory - 1, Wendland unless noted):

                        coefh 1.0             coefh 1.5    coefh 2.0
  DBC,  dp 0.05         -9.6 %                             -8.1 %
  DBC,  dp 0.02         -7.1 % (2 periods)
  DBC,  dp 0.01         -5.8 % (2 periods)
  mDBC, dp 0.05         -5.7 %                -1.5 %       -0.9 %
  mDBC, dp 0.025 (*)    -5.4 %                -1.3 %
  mDBC, dp 0.02         -5.3 % (earlier run)               -0.66 %
  (*) L = 2 m, d = 1 m at dp 0.05: the same case by Froude similarity.

Two separate errors:
1. DBC's wall offset, O(h): DBC walls repel at about h from the boundary particles, so
   the tank is effectively narrower and shallower. Linear theory with L_eff = L - 2(h - dp/2),
   d_eff = d - (h - dp/2) gives -4.7 % (dp 0.05), -2.3 % (0.025), -1.8 % (0.02); the measured
   DBC - mDBC differences are -3.9, -2.6, -1.8 %. mDBC puts the wall at the boundary surface.
2. A resolution-independent error set by h/dp: -5.3 ... -5.7 % with mDBC at coefh 1 for
   dp/L from 0.05 to 0.02, falling to -1.5 % at coefh 1.5 and -0.7 % at coefh 2.0 (cubic:
   -3.3 % at coefh 1). With h = sqrt(2) dp the Wendland support (2.83 dp) holds too few
   neighbours for the pressure-gradient / divergence sums of this slow, small-amplitude
   motion; refining dp at fixed coefh does not converge it. It does not depend on the
   amplitude (a = 0.002 m: -5.8 %), the time step (cfl 0.05: same to 0.01 %), the
   integrator (Verlet: same), the sound speed (coefsound 40: -10.0 %), viscosity or
   density diffusion; it grows in shallower water (mDBC coefh 1: -7.7 % at d = 0.25 m,
   -4.3 % at d = 1 m).

The requirement (1 % of linear theory) is met with mDBC and coefh = 2.0
(DualSPHysics' own advice for waves is coefh 1.2-1.5 or more). The default set-up
(DBC, coefh 1) does not meet it and is kept as a strict xfail with its measured error.
"""
import pytest

from sph.sloshing import sloshing_run


def _check(r, label):
    err = r["T_sph"] / r["T_theory"] - 1
    print(f"sloshing {label}: T_sph={r['T_sph']:.4f} s, T_theory={r['T_theory']:.4f} s, err={100 * err:+.2f} %, "
          f"amp={r['amp']:.4f} m, decay={r['decay']:.3f} 1/s")
    assert abs(err) < 0.01
    assert r["model"].excluded == 0


@pytest.mark.slow
def test_sloshing_first_mode_period_mdbc_coefh2():
    """mDBC (wall at the boundary surface) and h = 2 sqrt(2) dp: -0.66 % at dp 0.02
    (measured 2026-12-14, ~100 CPU-s)."""
    _check(sloshing_run(boundary="mdbc", coefh=2.0), "mdbc coefh 2")


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason="default DBC, coefh 1, dp 0.02: measured -7.3 % (4 periods); "
                                       "-1.8 % from DBC's wall offset, ~-5.3 % from h/dp = 1.41 (see module docstring)")
def test_sloshing_first_mode_period():
    _check(sloshing_run(), "dbc coefh 1")
