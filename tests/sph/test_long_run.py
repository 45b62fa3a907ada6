"""Long run of the reference case: the gauge errors must not grow.

With the former 4 m, 10 1/s damping zone the zone reflected 5 % of the wave, the inlet
sent it back, and the phase error at 0.5-1.5 L drifted by -2.9 ... -4.2 deg per 10 periods
over 40 s at dp 0.04 (README, "Long runs"); with the scene's 6 m, 6 1/s zone it drifted by
-0.3 ... -0.6 deg, about what the Stokes-drift level rise of the semi-closed tank alone
gives (1 deg at 1.5 L by 40 s). The bounds below sit between the two.

Session 22 (README, "Long runs and the analytic source's frame"): this test failed. The amplitude
trend at 0.5 L was +1.69 points per 10 periods, with a standard error of 0.55 points from the
period-to-period scatter. The buffer's surface layer was inside the kernel support of x0 from about
25 s on, as the run's own advice said. This scene's 0.3 m buffer is narrower than the 0.45 m that
the advice asks for 40 s, and no rerun at that width has been made yet."""
from pathlib import Path

import pytest

MAX_PHASE_TREND_DEG = 1.5          # per 10 periods
MAX_AMPLITUDE_TREND = 0.015        # per 10 periods
MAX_AMPLITUDE_ERROR = 0.03
MAX_PHASE_ERROR_DEG = 3.0


def check_no_growing_error(run_dir: Path) -> list[str]:
    """What a long reference-case run in ``run_dir`` violates (empty when none)."""
    from coupler.report import run_summary

    s = run_summary(Path(run_dir))
    problems = []
    for g in s["gauges"]:
        trend = g["trend_per_10_periods"]
        if abs(trend["phase_error_deg"]) > MAX_PHASE_TREND_DEG:
            problems.append(f"x = {g['x']:g} m: phase trend {trend['phase_error_deg']:+.2f} deg / 10 periods")
        if abs(trend["amplitude_error"]) > MAX_AMPLITUDE_TREND:
            problems.append(f"x = {g['x']:g} m: amplitude trend {trend['amplitude_error']:+.4f} / 10 periods")
        if abs(g["amplitude_error"]) > MAX_AMPLITUDE_ERROR or abs(g["phase_error_deg"]) > MAX_PHASE_ERROR_DEG:
            problems.append(f"x = {g['x']:g} m: {g['amplitude_error']:+.3f}, {g['phase_error_deg']:+.2f} deg")
    if s["excluded"]:
        problems.append(f"{s['excluded']} particles excluded")
    return problems


@pytest.mark.slow
def test_reference_case_40s_errors_do_not_grow(tmp_path):
    """dp 0.04, 40 s (20 periods), Inlet UW, analytic source: about 15 minutes on 2 cores."""
    from coupler.cli import main

    out = tmp_path / "long"
    assert main(["run", "configs/stokes2_intermediate.toml", "--out", str(out), "--quiet",
                 "--set", "sph.dp=0.04", "--set", "run.duration=40.0", "--set", "sph.output_interval=10.0"]) == 0
    problems = check_no_growing_error(out)
    assert not problems, "; ".join(problems)
