"""Reflection of the SPH damping zone: measured in SPH against the linear model.

Runs the reference case (configs/stokes2_intermediate.toml, Inlet UW, analytic source)
once per damping zone (length, strength, shape) with a row of gauges in front of the
zone, separates the first harmonic at those gauges into incident and reflected waves
(least squares, Mansard & Funke 1980) over a window after the reflected wave has come
back, and prints |R| beside the linear-theory value of ``sph.damping_reflection``. The
reflected wave is what makes gauge errors change after a first round trip (gauges half a
wavelength apart all see the same modulation, so the paper's 0.5/1.0/1.5 L gauges
cannot show it). Writes benchmarks/results/damping_reflection.json.

    .venv/bin/python benchmarks/damping_reflection.py [--dp 0.04] [--zones 4:10 6:6] [--keep DIR]
    .venv/bin/python benchmarks/damping_reflection.py --compare DIR    # re-measure kept runs
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

from benchmarks._common import print_table, run_cli, scene_variant, write_json, write_scene  # noqa: E402

SCENE = ROOT / "configs" / "stokes2_intermediate.toml"
_BASE = scene_variant(SCENE)
PERIOD, DEPTH = _BASE["wave"]["period"], _BASE["wave"]["depth"]
FLUID_LENGTH = _BASE["sph"]["tank_length"] - _BASE["sph"]["damping_length"]   # 2 L ahead of the zone
GAUGES = [6.0, 6.7, 7.4, 8.1, 8.8, 9.5, 10.2]


def zone_label(length, strength, shape):
    return f"L{length:g}_k{strength:g}_{shape}"


def parse_zone(text: str):
    parts = text.split(":")
    if len(parts) not in (2, 3):
        raise argparse.ArgumentTypeError(f"--zones: '{text}' is not LENGTH:STRENGTH[:SHAPE]")
    try:
        length, strength = float(parts[0]), float(parts[1])
    except ValueError:
        raise argparse.ArgumentTypeError(f"--zones: '{text}' is not LENGTH:STRENGTH[:SHAPE]") from None
    from sph.damping import SHAPES

    shape = parts[2] if len(parts) == 3 else "quadratic"
    if length <= 0 or strength <= 0 or shape not in SHAPES:
        raise argparse.ArgumentTypeError(f"--zones: '{text}': LENGTH > 0 m, STRENGTH > 0 1/s, SHAPE one of "
                                         f"{', '.join(SHAPES)}")
    return length, strength, shape


def measure(run_dir: Path, t_start: float):
    """(|R|, |I|, window) of the gauges in ``run_dir`` over whole periods from t_start."""
    import xarray as xr

    from coupler.analysis import harmonic_fit, separate_incident_reflected, window_whole_periods
    from potential_flow.waves import airy_wavelength

    with xr.open_dataset(run_dir / "sph_gauges.nc") as ds:
        t = ds.time.values
        eta = ds.eta.values
        xg = ds.x.values
    k = 2 * math.pi / airy_wavelength(DEPTH, PERIOD)
    m = window_whole_periods(t, t_start, t[-1], PERIOD)
    Z = []
    for j in range(xg.size):
        _, A, p = harmonic_fit(t[m], eta[m, j], 2 * math.pi / PERIOD, 3)
        Z.append(A[0] * np.exp(1j * p[0]))
    I, R = separate_incident_reflected(xg, Z, k)
    return abs(R / I), abs(I), (float(t[m][0]), float(t[m][-1]))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dp", type=float, default=0.04)
    ap.add_argument("--duration", type=float, default=24.0)
    ap.add_argument("--zones", type=parse_zone, nargs="+", default=[(4.0, 10.0, "quadratic"),
                                                                     (6.0, 6.0, "quadratic")],
                    help="LENGTH:STRENGTH[:SHAPE], metres and 1/s")
    ap.add_argument("--window-start", type=float, default=14.0,
                    help="start of the fit window, s (after the reflection is back at the gauges)")
    ap.add_argument("--keep", default=str(ROOT / "runs" / "damping_reflection"))
    ap.add_argument("--compare", default=None, help="re-measure the runs kept in this folder")
    args = ap.parse_args(argv)

    from sph.damping import DampingZone
    from sph.damping_reflection import zone_reflection

    keep = Path(args.compare or args.keep)
    rows = []
    for length, strength, shape in args.zones:
        label = zone_label(length, strength, shape)
        run_dir = keep / label
        wall = None
        if args.compare is None:
            data = scene_variant(SCENE, sph=dict(dp=args.dp, tank_length=FLUID_LENGTH + length,
                                                 damping_length=length, damping_strength=strength,
                                                 damping_shape=shape, gauges=GAUGES, output_interval=1e3),
                                 run=dict(duration=args.duration))
            scene = write_scene(data, keep / f"{label}.toml")
            r = run_cli(["run", str(scene), "--out", str(run_dir), "--quiet"])
            if r["rc"] != 0:
                print(f"{label}: run failed (rc {r['rc']})\n{r['stderr']}", file=sys.stderr)
                return 1
            wall = r["wall_s"]
        elif not (run_dir / "sph_gauges.nc").exists():
            ap.exit(2, f"damping_reflection.py: --compare {keep}: no {run_dir / 'sph_gauges.nc'}\n")
        else:
            info = run_dir / "run_info.json"
            wall = json.loads(info.read_text()).get("wall_time_s") if info.exists() else None
        R, I, window = measure(run_dir, args.window_start)
        theory = zone_reflection(DampingZone(0.0, length, strength, shape), PERIOD, DEPTH).coefficient
        rows.append(dict(zone=label, length_m=length, strength=strength, shape=shape, dp=args.dp,
                         R_sph=R, R_linear=theory, incident_amplitude=I, window=window, wall_s=wall))
    print_table(rows, [("zone", "{}"), ("R_sph", "{:.3f}"), ("R_linear", "{:.3f}"),
                       ("incident_amplitude", "{:.4f}"), ("wall_s", "{:.0f}")])
    path = write_json("damping_reflection", {"scene": str(SCENE), "gauges": GAUGES, "rows": rows})
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
