"""Long run of the reference case: the gauge errors must not grow.

With the former 4 m, 10 1/s damping zone the zone reflected 5 % of the wave, the inlet
sent it back, and the phase error at 0.5-1.5 L drifted by -2.9 ... -4.2 deg per 10 periods
over 40 s at dp 0.04 (docs/long_runs.md); with the scene's 6 m, 6 1/s zone it drifted by
-0.3 ... -0.6 deg, about what the Stokes-drift level rise of the semi-closed tank alone
gives (1 deg at 1.5 L by 40 s). The bounds below sit between the two.

Session 22 (docs/long_runs.md): with the scene's 0.3 m buffer
this test failed. The amplitude trend at 0.5 L was +1.69 points per 10 periods, with a standard
error of 0.55 points from the period-to-period scatter, and the buffer's surface layer was inside
the kernel support of x0 from about 25 s on, as the run's own advice said. The run therefore uses
the width that advice names for 40 s at dp 0.04 (0.48 m, whole lattice columns), and the test
first checks that its scene draws no buffer advice. Session 23's run at 0.48 m: trends +0.85 /
+0.56 / +0.69 points (standard errors 0.6-0.7) and +0.1 / -0.3 / -0.3 deg per 10 periods; the
surface layer's upstream edge was still 0.23 m upstream of x0 at 40 s."""
from pathlib import Path

import pytest

MAX_PHASE_TREND_DEG = 1.5          # per 10 periods
MAX_AMPLITUDE_TREND = 0.015        # per 10 periods
MAX_AMPLITUDE_ERROR = 0.03
MAX_PHASE_ERROR_DEG = 3.0
BUFFER_WIDTH = 0.48                # m: 12 columns at dp 0.04, what the buffer advice asks for 40 s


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
    """dp 0.04, 40 s (20 periods), Inlet UW, analytic source, 0.48 m buffer: 15 minutes on 2 cores
    of a fast machine, 70-80 minutes on the slow one of sessions 20-24 (passed in 4207 s, session 24)."""
    from coupler.build import buffer_advice
    from coupler.cli import main
    from coupler.scene import load_scene

    scene = str(Path(__file__).resolve().parents[2] / "configs" / "stokes2_intermediate.toml")
    sets = ["sph.dp=0.04", "run.duration=40.0", "sph.output_interval=10.0", f"sph.buffer_width={BUFFER_WIDTH}"]
    assert buffer_advice(load_scene(scene, sets)) == [], "the buffer's gap would reach x0: widen BUFFER_WIDTH"
    out = tmp_path / "long"
    assert main(["run", scene, "--out", str(out), "--quiet"] + [a for s in sets for a in ("--set", s)]) == 0
    problems = check_no_growing_error(out)
    assert not problems, "; ".join(problems)
