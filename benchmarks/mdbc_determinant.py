"""How often mDBC's moment matrix has a negative determinant, where the two rules differ.

mDBC (English et al. 2022) solves a 3x3 moment system at each wall particle's ghost node
(sph/boundaries.py). DualSPHysics (JSphCpu_mdbc.cpp) takes the first-order solution where
|det A| >= 1e-3; sph.boundaries takes it where det A >= 1e-3 and the Shepard value
otherwise, so the runs can differ only at a ghost node with det A <= -1e-3. This script runs
scenes with mDBC walls and, every N-th refresh of the wall densities, classifies every wall
particle's matrix (NumPy, sph.boundaries.moment_system): det >= 1e-3, |det| < 1e-3,
det <= -1e-3, or no fluid in reach; for the negative ones it records how far the
first-order value (DualSPHysics' rule) lies from the Shepard value (ours). The inlets'
mirrored buffer density (sph/inlet_density.py) solves the same system at ghost nodes mirrored
across the interface, over the fluid alone, under the same rule (DualSPHysics' inlet/outlet
code also takes |det|); where the scene has an inlet, those are classified too, at every N-th
call. Prints a table and writes JSON to benchmarks/results/mdbc_determinant.json.

    .venv/bin/python benchmarks/mdbc_determinant.py [--every 100] [--scale 1.0]

``--scale`` multiplies each case's duration (1.0: the dam breaks over 1 s, the waves over 8 and 4 s;
about 17 min on one thread).
"""
from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from coupler.gathers import choose  # noqa: E402

GATHERS = choose()   # as the wavecouple command does, before numba compiles the SPH kernels
import sph.boundaries as boundaries  # noqa: E402
import sph.inlet_base as inlet_base  # noqa: E402
from coupler.cli import _run_scene  # noqa: E402
from coupler.scene import load_scene  # noqa: E402
from sph.inlet_density import mirror_ghosts  # noqa: E402
from sph.particles import BOUNDARY, FLUID  # noqa: E402

sys.path.insert(0, str(ROOT / "benchmarks"))
from _common import print_table, write_json  # noqa: E402

#: (name, scene, overrides, duration in s at --scale 1)
CASES = (
    ("dam break, mDBC, coefh 1.5, dp 0.02", "dam_break.toml",
     ["sph.boundary=mdbc", "sph.dp=0.02", "sph.coefh=1.5"], 1.0),
    ("dam break, mDBC, coefh 1, dp 0.02, float32", "dam_break.toml", ["sph.boundary=mdbc", "sph.dp=0.02"], 1.0),
    ("stokes2_intermediate, dp 0.04 (Inlet UW)", "stokes2_intermediate.toml", ["sph.dp=0.04"], 8.0),
    ("stokes2_intermediate, dp 0.04, InOut U+", "stokes2_intermediate.toml",
     ["sph.dp=0.04", "sph.inlet=inout_u_plus"], 4.0),
)


def _tally():
    return dict(positive=0, near_zero=0, negative=0, dry=0, first_minus_shepard=[], calls=0, sampled=0)


def classify(model, tally: dict, targets, ghosts, use) -> None:
    """Add the moment matrices at ``ghosts`` (one per particle in ``targets``) to ``tally``."""
    ps = model.particles
    kernel = model.cfg.kernel
    for a, ghost in zip(targets, ghosts):
        system = boundaries.moment_system(ps.pos, ps.rho, ps.mass, use, ghost, model.h, kernel)
        if system is None:
            tally["dry"] += 1
            continue
        A, rhs = system
        det = np.linalg.det(A)
        if det >= boundaries.DETERM_LIMIT:
            tally["positive"] += 1
        elif det > -boundaries.DETERM_LIMIT:
            tally["near_zero"] += 1
        else:
            tally["negative"] += 1
            x = np.linalg.solve(A, rhs)
            first_order = x[0] + (ps.pos[a] - ghost) @ x[1:]
            tally["first_minus_shepard"].append(float(first_order - rhs[0] / A[0, 0]))


def run_case(name, scene_file, overrides, duration, every) -> dict:
    walls, inlet = _tally(), _tally()
    prepare = boundaries.MDBC.prepare
    mirrored = inlet_base.model_mirrored_density

    def sampling_prepare(self, model):
        walls["calls"] += 1
        if walls["calls"] % every == 0:
            walls["sampled"] += 1
            wall = np.nonzero(model.particles.ptype == BOUNDARY)[0]
            classify(model, walls, wall, model.particles.extra["ghost"][wall], model.particles.ptype != BOUNDARY)
        prepare(self, model)

    def sampling_mirrored(model, targets, x_interface, gradient_factor=1.0):
        inlet["calls"] += 1
        if inlet["calls"] % every == 0 and len(targets):
            inlet["sampled"] += 1
            targets = np.asarray(targets, dtype=np.int64)
            classify(model, inlet, targets, mirror_ghosts(model.particles.pos, targets, x_interface),
                     model.particles.ptype == FLUID)
        return mirrored(model, targets, x_interface, gradient_factor)

    scene = load_scene(ROOT / "configs" / scene_file, overrides + [f"run.duration={duration}"])
    boundaries.MDBC.prepare = sampling_prepare
    inlet_base.model_mirrored_density = sampling_mirrored
    t0 = time.perf_counter()
    try:
        with tempfile.TemporaryDirectory() as out:
            _run_scene(scene, Path(out), False, quiet=True)
    finally:
        boundaries.MDBC.prepare = prepare
        inlet_base.model_mirrored_density = mirrored
    wall_s = time.perf_counter() - t0
    rows = []
    for where, tally in (("walls", walls), ("inlet", inlet)):
        if tally["calls"] == 0:
            continue
        diffs = tally.pop("first_minus_shepard")
        wet = tally["positive"] + tally["near_zero"] + tally["negative"]
        rows.append(dict(case=name, where=where, duration_s=duration, **tally, wet=wet,
                         negative_fraction=tally["negative"] / max(wet, 1),
                         max_abs_first_minus_shepard=max((abs(d) for d in diffs), default=None), wall_s=wall_s))
    return rows


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--every", type=int, default=100, help="sample every N-th wall-density refresh")
    ap.add_argument("--scale", type=float, default=1.0, help="multiply each case's duration")
    args = ap.parse_args(argv)
    if args.every < 1:
        ap.error(f"argument --every: {args.every} is not allowed: a whole number of refreshes >= 1")
    if not args.scale > 0:
        ap.error(f"argument --scale: {args.scale} is not allowed: a factor > 0")
    rows = [row for name, f, o, d in CASES for row in run_case(name, f, o, d * args.scale, args.every)]
    print_table(rows, [("case", "{}"), ("where", "{}"), ("duration_s", "{:.2f}"), ("sampled", "{:d}"), ("wet", "{:d}"),
                       ("positive", "{:d}"), ("near_zero", "{:d}"), ("negative", "{:d}"), ("dry", "{:d}"),
                       ("max_abs_first_minus_shepard", "{:.3g}"), ("wall_s", "{:.0f}")])
    path = write_json("mdbc_determinant", dict(every=args.every, scale=args.scale, rows=rows))
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
