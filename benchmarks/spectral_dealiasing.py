"""Would dealiasing let the spectral option meet issue 2's bound at 8 points per wavelength?

The case: raschii's Fenton wave at kh = 1 and 50 % of the highest steady wave, one
wavelength, periodic, Fourier x-derivatives, 20 periods; the bound is max |eta - eta_exact|
below 1 % of H. Plain Fourier derivatives at 8 ppw give 16 % at Courant 0.5 and 5.3 % at
0.125 (docs/farfield_accuracy.md).

Orszag's (1971) 3/2 rule evaluates the quadratic products of a state of N modes on 3N/2
points and truncates back, so that no product aliases onto a kept mode. This script gives
that an upper bound of what it could do: it steps the 12-ppw spectral model (every product
and the whole Laplace solve on 12 columns, more than a 3/2-rule evaluation of an 8-column
solve resolves) and truncates eta and phi_s after every step to the modes an 8-point grid
holds. Three truncations:

* ``m<=3``: modes 0-3, the 8-point Nyquist mode dropped (the usual dealiased state);
* ``m<=4, cos``: mode 4 kept as a cosine only, as an 8-point grid holds its Nyquist mode;
* ``m<=4``: mode 4 kept whole (9 degrees of freedom, more than 8 points hold), a control.

Courant numbers are those of the 8-ppw grid (the step is the same as 8 ppw's; the 12-ppw
model runs at 1.5 times that). The error is taken at the 12 nodes and at the 8 nodes of an
8-point grid (the truncated series evaluated there). Writes
``benchmarks/results/spectral_dealiasing.json``; about 30 s.

    .venv/bin/python benchmarks/spectral_dealiasing.py [--periods 20]
"""
from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

from benchmarks._common import print_table, write_json  # noqa: E402
from coupler.scene import scene_from_dict  # noqa: E402
from potential_flow.model import PotentialFlowModel  # noqa: E402
from potential_flow.waves import limiting_height  # noqa: E402

LENGTH = 2 * math.pi          # kh = 1 at h = 1 m
TRUNCATIONS = {"m<=3": (3, False), "m<=4, cos": (4, True), "m<=4": (4, False)}


def truncate(f: np.ndarray, modes: int, nyquist_cosine: bool) -> np.ndarray:
    """f with its Fourier modes above ``modes`` removed (mode ``modes`` reduced to its cosine)."""
    F = np.fft.rfft(f)
    F[modes + 1:] = 0.0
    if nyquist_cosine:
        F[modes] = F[modes].real
    return np.fft.irfft(F, n=f.size)


def series_at(f: np.ndarray, x: np.ndarray, length: float) -> np.ndarray:
    """The trigonometric interpolant of the periodic samples f (uniform, from x = 0) at x."""
    n = f.size
    F = np.fft.rfft(f) / n
    k = 2 * np.pi / length * np.arange(F.size)
    weight = np.where((np.arange(F.size) == 0) | ((n % 2 == 0) & (np.arange(F.size) == n // 2)), 1.0, 2.0)
    return (weight[None] * (F[None] * np.exp(1j * k[None] * x[:, None]))).real.sum(1)


def run_case(name: str, courant8: float, periods: int) -> dict:
    modes, cosine = TRUNCATIONS[name]
    scene = scene_from_dict({
        "run": {"duration": 1.0},
        "wave": {"theory": "fenton", "height": 0.5 * limiting_height(1.0, LENGTH), "wavelength": LENGTH,
                 "depth": 1.0, "fenton_order": 20},
        "farfield": {"boundary": "periodic", "initial": "wave", "points_per_wavelength": 12,
                     "x_derivatives": "spectral", "nz": 9, "courant": 1.5 * courant8}})
    m = PotentialFlowModel.from_scene(scene)
    T, H = m.target.period, m.target.height
    n = int(round(T / m.dt))
    m.dt = T / n
    x8 = np.arange(8) * LENGTH / 8
    m.eta[:] = truncate(m.eta, modes, cosine)
    m.phi_s[:] = truncate(m.phi_s, modes, cosine)
    e12, e8 = [], []
    t0 = time.perf_counter()
    for _ in range(periods):
        a = b = 0.0
        for _ in range(n):
            m.time_step()
            m.eta[:] = truncate(m.eta, modes, cosine)
            m.phi_s[:] = truncate(m.phi_s, modes, cosine)
            a = max(a, float(np.abs(m.eta - m.target.eta(m.x, m.time)).max()))
            b = max(b, float(np.abs(series_at(m.eta, x8, LENGTH) - m.target.eta(x8, m.time)).max()))
        e12.append(a / H)
        e8.append(b / H)
    return {"truncation": name, "courant_8ppw": courant8, "steps_per_period": n,
            "first_period_pct": 100 * e12[0], "last_period_pct": 100 * e12[-1], "max_pct": 100 * max(e12),
            "max_at_8_nodes_pct": 100 * max(e8), "wall_s": time.perf_counter() - t0,
            "by_period_pct": [100 * e for e in e12]}


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--periods", type=int, default=20)
    args = ap.parse_args(argv)
    if args.periods < 1:
        ap.error(f"--periods = {args.periods} is not allowed: a whole number of periods >= 1")
    rows = [run_case(name, cr, args.periods) for name in TRUNCATIONS for cr in (0.5, 0.125)]
    print_table(rows, [("truncation", "{}"), ("courant_8ppw", "{:g}"), ("first_period_pct", "{:.2f}"),
                       ("last_period_pct", "{:.2f}"), ("max_pct", "{:.2f}"), ("max_at_8_nodes_pct", "{:.2f}"),
                       ("wall_s", "{:.1f}")])
    path = write_json("spectral_dealiasing", {"periods": args.periods, "bound_pct": 1.0, "rows": rows})
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
