"""SPH throughput benchmark.

Cases: the dam break of configs/dam_break.toml (dp 0.01, 23,018 particles) simulated for
``--duration`` s (default 1.0) with 1 and 2 numba threads, and still-water tanks (4 m long,
1 m deep) of about 10k, 40k and 160k fluid particles for ``--steps`` steps.

Reports wall time, steps, particle-steps per second (all particles, boundary included,
as DualSPHysics counts them; and fluid only), particle-steps per CPU-second (summed over
threads: a load-independent figure on a shared machine), the bytes of particle and solver arrays per
particle and the process' peak resident memory. Prints a table and writes JSON to
benchmarks/results/sph_throughput.json.

    .venv/bin/python benchmarks/sph_throughput.py [--duration 1.0] [--steps 100] [--quick]
"""
from __future__ import annotations

import argparse
import resource
import sys
import time
from pathlib import Path

import numba

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from coupler.gathers import choose  # noqa: E402

GATHERS = choose()   # as the wavecouple command does, before numba compiles the SPH kernels
from coupler.scene import load_scene, scene_from_dict  # noqa: E402
from sph.model import SPHModel  # noqa: E402
from sph.particles import FLUID  # noqa: E402

sys.path.insert(0, str(ROOT / "benchmarks"))
from _common import write_json  # noqa: E402

# DualSPHysics 5.4, CPU build, 2 OpenMP threads on this kind of 2-core machine, the same
# dam break for 1.0 s (issue 3): 334 s, 35,359 Verlet steps; the target is 5x
DSPH_WALL_S = 334.0
DSPH_STEPS = 35359
TARGET_SPEEDUP = 5.0


def model_bytes(m: SPHModel) -> int:
    ps = m.particles
    arrays = [ps.get(n) for n in ps.names()] + [m.ar, m.ace, m.viscdt, m.cells.cell, m.cells.cell_start]
    if m.cells.pos_at_sort is not None:
        arrays.append(m.cells.pos_at_sort)
    return int(sum(a.nbytes for a in arrays))


def run_case(name, model, threads, duration=None, steps=None, float32=False):
    numba.set_num_threads(threads)
    model.step()                               # compile / warm up
    n = model.particles.n
    nf = model.particles.count(FLUID)
    it0, t_sim0 = model.iteration, model.time
    t0 = time.perf_counter()
    c0 = time.process_time()
    if duration is not None:
        model.run_until(t_sim0 + duration)
    else:
        for _ in range(steps):
            model.step()
    wall = time.perf_counter() - t0
    cpu = time.process_time() - c0
    nsteps = model.iteration - it0
    row = dict(case=name, threads=threads, particles=n, fluid=nf, steps=nsteps, wall_s=wall,
               simulated_s=model.time - t_sim0, particle_steps_per_s=n * nsteps / wall,
               fluid_particle_steps_per_s=nf * nsteps / wall, cpu_s=cpu,
               particle_steps_per_cpu_s=n * nsteps / cpu, bytes_per_particle=model_bytes(model) / n,
               sorts=model.cells.n_sorts, float32=float32)
    ratio = ""
    if name.startswith("dam_break") and duration == 1.0:
        row["speedup_vs_dualsphysics"] = DSPH_WALL_S / wall
        ratio = f" {row['speedup_vs_dualsphysics']:>6.2f}x"
    print(f"{name:<22} {threads:>3} {n:>8} {nsteps:>7} {wall:>9.2f} {row['particle_steps_per_s'] / 1e6:>9.2f} "
          f"{row['fluid_particle_steps_per_s'] / 1e6:>9.2f} {row['particle_steps_per_cpu_s'] / 1e6:>9.2f} "
          f"{row['bytes_per_particle']:>7.0f}{ratio}", flush=True)
    return row


def still_water(dp, float32=False):
    return SPHModel.from_scene(scene_from_dict({
        "run": {"duration": 1.0, "output_interval": 1.0},
        "sph": {"dp": dp, "tank_length": 4.0, "tank_height": 1.5, "water_depth": 1.0, "integrator": "verlet",
                "float32": float32}}))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=1.0, help="dam break simulated time [s]")
    ap.add_argument("--steps", type=int, default=100, help="steps per still-water case")
    ap.add_argument("--quick", action="store_true", help="0.05 s of dam break, 20 steps per tank")
    ap.add_argument("--float32", action="store_true", help="also run the float32 interaction")
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "sph_throughput.json"))
    args = ap.parse_args(argv)
    if args.quick:
        args.duration, args.steps = 0.05, 20
    max_threads = numba.config.NUMBA_NUM_THREADS
    print(f"{'case':<22} {'thr':>3} {'N':>8} {'steps':>7} {'wall [s]':>9} {'Mp-st/s':>9} {'Mfl-st/s':>9} {'Mp-st/cpu-s':>9} {'B/part':>7} {'vs DSPH':>7}")
    rows = []
    variants = [False, True] if args.float32 else [False]
    for f32 in variants:
        for threads in (1, 2):
            if threads > max_threads:
                continue
            scene = load_scene(ROOT / "configs" / "dam_break.toml", [f"sph.float32={'true' if f32 else 'false'}"])
            rows.append(run_case("dam_break_dp0.01" + ("_f32" if f32 else ""), SPHModel.from_scene(scene),
                                 threads, duration=args.duration, float32=f32))
        for dp, label in ((0.02, "10k"), (0.01, "40k"), (0.005, "160k")):
            rows.append(run_case(f"still_water_{label}" + ("_f32" if f32 else ""), still_water(dp, f32),
                                 min(2, max_threads), steps=args.steps, float32=f32))
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    write_json(Path(args.out), dict(rows=rows, peak_rss_bytes=peak, numba_threads_max=max_threads,
                                    numba_gathers=GATHERS.record(),
                                    numba=numba.__version__,
                                    target_particle_steps_per_s_2_threads=11e6, dualsphysics_wall_s=DSPH_WALL_S,
                                    dualsphysics_steps=DSPH_STEPS, target_speedup=TARGET_SPEEDUP))
    print(f"peak RSS {peak / 2**20:.0f} MiB; written {args.out}")


if __name__ == "__main__":
    main()
