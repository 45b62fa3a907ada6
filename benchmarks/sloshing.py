"""Sloshing benchmark: period error and amplitude decay per period of the first standing
mode (sph.sloshing) against h/dp (coefh) and the viscosity, with mDBC walls.

For each run: the period against linear theory, the fitted amplitude decay per period
1 - exp(-lambda T), and beside it the decay that linear theory gives for the run's
viscosity, 1 - exp(-2 nu k^2 T) with nu = alpha h c0 / 8 for artificial viscosity
(Lamb 1932, art. 348; Monaghan 2005). Prints a table and writes JSON to
benchmarks/results/sloshing.json.

    .venv/bin/python benchmarks/sloshing.py [--dp 0.05 0.025] [--coefh 1.0 1.5 2.0] [--periods 4]
"""
from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from coupler.gathers import choose  # noqa: E402

GATHERS = choose()   # as the wavecouple command does, before numba compiles the SPH kernels
from coupler.schema import SceneError  # noqa: E402
from sph.sloshing import sloshing_run  # noqa: E402

sys.path.insert(0, str(ROOT / "benchmarks"))
from _common import write_json  # noqa: E402

VISCOSITIES = (("laminar", 0.0), ("artificial", 0.01), ("artificial", 0.02))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dp", type=float, nargs="+", default=[0.05, 0.025])
    ap.add_argument("--coefh", type=float, nargs="+", default=[1.0, 1.5, 2.0])
    ap.add_argument("--periods", type=float, default=4.0)
    ap.add_argument("--boundary", default="mdbc", choices=("mdbc", "dbc"))
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "sloshing.json"))
    args = ap.parse_args(argv)
    print(f"{'dp':>6} {'h/dp':>5} {'viscosity':>12} {'T err %':>8} {'decay/period %':>15} {'viscous theory %':>17} "
          f"{'wall s':>7}")
    rows = []
    for dp in args.dp:
        for coefh in args.coefh:
            for visc, alpha in VISCOSITIES:
                t0 = time.perf_counter()
                try:
                    r = sloshing_run(dp=dp, periods=args.periods, boundary=args.boundary, coefh=coefh,
                                     viscosity=visc, alpha=alpha if visc == "artificial" else 0.01)
                except SceneError as e:     # --dp / --coefh / --periods out of range
                    ap.exit(2, f"sloshing.py: {e}\n")
                wall = time.perf_counter() - t0
                T = r["T_theory"]
                row = dict(dp=dp, coefh=coefh, h_over_dp=coefh * math.sqrt(2), viscosity=visc,
                           alpha=alpha if visc == "artificial" else None, nu=r["nu"],
                           period_error=r["T_sph"] / T - 1, decay_rate=r["decay"],
                           decay_per_period=1 - math.exp(-r["decay"] * T),
                           viscous_decay_per_period=1 - math.exp(-r["decay_viscous"] * T),
                           excluded=r["model"].excluded, wall_s=wall, boundary=args.boundary,
                           periods=args.periods)
                rows.append(row)
                label = "laminar" if visc == "laminar" else f"alpha {alpha:g}"
                print(f"{dp:>6.3f} {row['h_over_dp']:>5.2f} {label:>12} {100 * row['period_error']:>8.2f} "
                      f"{100 * row['decay_per_period']:>15.2f} {100 * row['viscous_decay_per_period']:>17.2f} "
                      f"{wall:>7.1f}", flush=True)
    write_json(Path(args.out), dict(rows=rows, numba_gathers=GATHERS.record()))
    print(f"written {args.out}")


if __name__ == "__main__":
    main()
