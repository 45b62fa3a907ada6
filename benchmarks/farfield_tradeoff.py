"""Far-field accuracy / cost trade-off.

1. Orders {2, 4, 6, 8} x points per wavelength {8, 12, 16, 24, 32} on the periodic
   stream-function wave (raschii Fenton, kh = 1, H = 50 % of the highest steady wave,
   ``limiting_height`` = 0.6306 m, Cr = 0.5, nz = 9 cosine; the case of
   tests/potential_flow/test_stream_function.py): max|eta - eta_exact| / H over ``--periods`` periods,
   wall time per simulated period, grid-point-steps per second (nx * nz * steps / wall).
2. The OceanWave3D-like flume ``configs/farfield_streamfunction.toml`` (8 m, 129 x 9,
   order 6, dt = 0.024334 s, 641 RK4 steps from rest): time-stepping wall time and
   max|eta - exact| / H over 2 m <= x <= 6 m at the end, the exact solution being the
   zero-mass-flux stream-function wave (c = 1.2842 m/s).

Prints a table and writes benchmarks/results/farfield_tradeoff.json.
Usage: python benchmarks/farfield_tradeoff.py [--periods 20] [--quick]
       python benchmarks/farfield_tradeoff.py --flume-only [--repeat 7]
(the flume alone, the scene's start, ``--repeat`` runs, their median; writes
benchmarks/results/farfield_flume.json unless ``--out`` says otherwise)
Timings: wall clock and process CPU time (they differ on a shared, loaded machine).
"""
from __future__ import annotations

import os

if __name__ == "__main__":   # run as a script: single-threaded BLAS/FFTW/numba for fair timing
    # (not when a test imports it: numba's threads may be running by then, and a changed
    # NUMBA_NUM_THREADS makes every later compilation in that process raise)
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

from coupler.scene import load_scene, scene_from_dict
from potential_flow.model import PotentialFlowModel
from potential_flow.waves import limiting_height

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))
from _common import write_json  # noqa: E402


def stream_case(order: int, ppw: int, periods: int) -> dict:
    L = 2 * math.pi
    scene = scene_from_dict({
        "run": {"duration": 1.0},
        "wave": {"theory": "fenton", "height": 0.5 * limiting_height(1.0, L), "wavelength": L,
                 "depth": 1.0},
        "farfield": {"boundary": "periodic", "initial": "wave", "points_per_wavelength": ppw,
                     "order": order, "nz": 9, "courant": 0.5}})
    m = PotentialFlowModel.from_scene(scene)
    T = m.target.period
    n = int(round(T / m.dt))
    m.dt = T / n
    m.time_step()            # warm-up (numba compilation, caches)
    m2 = PotentialFlowModel.from_scene(scene)
    m2.dt = m.dt
    err, wall, cpu = 0.0, 0.0, 0.0
    for _ in range(periods * n):
        t0, c0 = time.perf_counter(), time.process_time()
        m2.time_step()
        wall += time.perf_counter() - t0
        cpu += time.process_time() - c0
        err = max(err, float(np.abs(m2.eta - m2.target.eta(m2.x, m2.time)).max()))
    steps = periods * n
    return dict(order=order, ppw=ppw, nx=m2.grid.nx, nz=m2.grid.nz, steps=steps,
                err_over_H=err / m2.target.height, wall_per_period_s=wall / periods,
                cpu_per_period_s=cpu / periods,
                point_steps_per_s=m2.grid.nx * m2.grid.nz * steps / wall,
                mean_gmres_iterations=m2.diagnostics()["mean_iterations"])


def oceanwave3d_case(overrides=()) -> dict:
    scene = load_scene(ROOT / "configs" / "farfield_streamfunction.toml", list(overrides))
    m = PotentialFlowModel.from_scene(scene)
    steps = int(round(scene.run.duration / m.dt))
    warm = PotentialFlowModel.from_scene(scene)
    warm.time_step()
    t0, c0 = time.perf_counter(), time.process_time()
    for _ in range(steps):
        m.time_step()
    wall = time.perf_counter() - t0
    cpu = time.process_time() - c0
    sel = (m.x >= 2.0) & (m.x <= 6.0)
    diff = (m.eta - m.target.eta(m.x, m.time))[sel]
    err = float(np.abs(diff).max())
    return dict(overrides=list(overrides), nx=m.grid.nx, nz=m.grid.nz, steps=steps, dt=m.dt, t_end=m.time,
                err_rms_over_H_2to6m=float(np.sqrt(np.mean(diff ** 2))) / m.target.height,
                t_over_T=m.time / m.target.period, phase_speed=m.target.c,
                err_over_H_2to6m=err / m.target.height, wall_s=wall, cpu_s=cpu,
                point_steps_per_s=m.grid.nx * m.grid.nz * steps / wall,
                mean_gmres_iterations=m.diagnostics()["mean_iterations"])


def flume_only(repeat: int, out: Path) -> None:
    """The shipped flume ``repeat`` times in one process: wall and CPU time of its time
    stepping (setup and numba compilation excluded), their medians, and its error."""
    runs = []
    print(f"{'run':>3} {'wall [s]':>9} {'cpu [s]':>8} {'err/H (2-6 m)':>14} {'GMRES it':>8}")
    for i in range(repeat):
        r = oceanwave3d_case()
        runs.append(r)
        print(f"{i:3d} {r['wall_s']:9.3f} {r['cpu_s']:8.3f} {r['err_over_H_2to6m']:14.4f} "
              f"{r['mean_gmres_iterations']:8.2f}", flush=True)
    wall = [r["wall_s"] for r in runs]
    cpu = [r["cpu_s"] for r in runs]
    print(f"median: {np.median(wall):.3f} s wall ({min(wall):.3f}-{max(wall):.3f}), "
          f"{np.median(cpu):.3f} s CPU, for {runs[0]['steps']} RK4 steps; target 1.3 s")
    write_json(out, dict(repeat=repeat, median_wall_s=float(np.median(wall)),
                         median_cpu_s=float(np.median(cpu)), runs=runs))
    print(f"wrote {out}")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--periods", type=int, default=20)
    ap.add_argument("--quick", action="store_true", help="orders {2, 6}, ppw {8, 16} only")
    ap.add_argument("--flume-only", action="store_true",
                    help="only the OceanWave3D-like flume (the scene as shipped), --repeat times")
    ap.add_argument("--repeat", type=int, default=7, help="runs of the flume with --flume-only")
    ap.add_argument("--out", default=None, help="JSON path (default benchmarks/results/"
                    "farfield_tradeoff.json, or farfield_flume.json with --flume-only)")
    a = ap.parse_args(argv)
    if a.repeat < 1:
        ap.error(f"--repeat must be at least 1, not {a.repeat}")
    results = ROOT / "benchmarks" / "results"
    if a.flume_only:
        return flume_only(a.repeat, Path(a.out) if a.out else results / "farfield_flume.json")
    a.out = a.out or str(results / "farfield_tradeoff.json")
    orders = (2, 6) if a.quick else (2, 4, 6, 8)
    ppws = (8, 16) if a.quick else (8, 12, 16, 24, 32)
    rows = []
    print(f"{'order':>5} {'ppw':>4} {'nx':>4} {'err/H':>10} {'wall/T [s]':>11} {'cpu/T [s]':>10} "
          f"{'pt-steps/s':>11} {'GMRES it':>8}")
    for p in orders:
        for ppw in ppws:
            r = stream_case(p, ppw, a.periods)
            rows.append(r)
            print(f"{p:5d} {ppw:4d} {r['nx']:4d} {r['err_over_H']:10.3e} "
                  f"{r['wall_per_period_s']:11.4f} {r['cpu_per_period_s']:10.4f} "
                  f"{r['point_steps_per_s']:11.3e} {r['mean_gmres_iterations']:8.2f}", flush=True)
    ows = {}
    for label, ov in (("at rest relative to the return current (the scene)", ()),
                      ("literally from rest (return current ramped)", ("farfield.return_current=ramped",)),
                      ("scene, uniform absorption current, Jacobsen blend (before)",
                       ("farfield.absorption_current=uniform", "farfield.generation_weight=jacobsen"))):
        ow = oceanwave3d_case(ov)
        ows[label] = ow
        print(f"\nOceanWave3D-like flume, {label}: {ow['nx']} x {ow['nz']}, {ow['steps']} RK4 steps, "
              f"t = {ow['t_over_T']:.2f} T: max|eta - exact|/H (2-6 m) = {ow['err_over_H_2to6m']:.4f} "
              f"(rms {ow['err_rms_over_H_2to6m']:.4f}), "
              f"time stepping {ow['wall_s']:.2f} s wall, {ow['cpu_s']:.2f} s CPU "
              f"({ow['point_steps_per_s']:.3e} point-steps/s, "
              f"{ow['mean_gmres_iterations']:.2f} GMRES iterations per solve)")
    write_json(Path(a.out), dict(periods=a.periods, stream_function_kh1_50pct=rows, oceanwave3d_like=ows))
    print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
