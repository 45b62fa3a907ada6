"""Where an SPH step of the default scene goes: its numba parts timed one by one.

Builds the SPH model of ``configs/coupled_stokes2.toml`` (12,830 particles at dp 0.04, coefh
1.5, mDBC; the inlet's buffer particles stand still here: the coupler drives them in a run),
takes ``--warm`` steps and then times, on that state, with 1 and 2 numba threads, medians of
``--calls`` calls:

* ``interaction``: the fused pair loop (``sph.interaction.interact``), float64, twice a
  symplectic step;
* ``ghost_density``: mDBC's ghost-node densities (``sph.boundaries.ghost_density``), once a step;
* ``pressure``: the equation of state over all particles, twice a step;
* ``step``: a whole ``SPHModel.step`` (both interactions, mDBC, sorting, integration, damping,
  guards), each call advancing the state.

The share column is the part's time a step (interactions twice) over the whole step's.
JSON in ``benchmarks/results/sph_step_parts.json``.

    .venv/bin/python benchmarks/sph_step_parts.py [--calls 30] [--warm 20] [--set KEY=VALUE ...]
"""
from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from coupler.gathers import choose  # noqa: E402

GATHERS = choose()   # as the wavecouple command does, before numba compiles the SPH kernels
import numba  # noqa: E402
import numpy as np  # noqa: E402

from benchmarks._common import print_table, write_json  # noqa: E402

SCENE = ROOT / "configs" / "coupled_stokes2.toml"


def _median_ms(fn, calls: int) -> float:
    fn()   # compiled and warm
    times = []
    for _ in range(calls):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return 1e3 * statistics.median(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--calls", type=int, default=30)
    ap.add_argument("--warm", type=int, default=20)
    ap.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")
    args = ap.parse_args()
    for flag, value in (("--calls", args.calls), ("--warm", args.warm)):
        if value < 1:
            ap.error(f"{flag} {value}: allowed is a whole number >= 1")
    from coupler.scene import load_scene
    from coupler.schema import SceneError
    from sph.boundaries import ghost_density
    from sph.eos import pressure_nb
    from sph.interaction import interact
    from sph.model import SPHModel

    try:
        scene = load_scene(SCENE, args.overrides)
    except SceneError as exc:
        ap.error(f"--set: {exc}")
    m = SPHModel.from_scene(scene)
    for _ in range(args.warm):
        m.step()
    ps, c = m.particles, m.cells
    parts = {
        "interaction": (2, lambda: interact(ps, c, m.params, m.ar, m.ace, m.viscdt, dtype=np.float64)),
        "ghost_density": (1, lambda: ghost_density(ps.pos, ps.rho, ps.mass, ps.ptype, ps.extra["ghost"],
                                                   *c.search_args(), m.h, m.kernel_id, m.eos.rho0)),
        "pressure": (2, lambda: pressure_nb(ps.rho.copy(), m.eos.rho0, m.eos.B, m.eos.gamma, ps.p.copy())),
    }
    rows = []
    available = numba.get_num_threads()
    for threads in sorted({1, min(2, available)}):
        numba.set_num_threads(threads)
        times = {name: _median_ms(fn, args.calls) for name, (_, fn) in parts.items()}
        step_ms = _median_ms(m.step, args.calls)
        for name, (per_step, _) in parts.items():
            rows.append({"threads": threads, "part": name, "ms_per_call": times[name], "calls_per_step": per_step,
                         "share_of_step": per_step * times[name] / step_ms})
        rows.append({"threads": threads, "part": "step", "ms_per_call": step_ms, "calls_per_step": 1,
                     "share_of_step": 1.0})
    print(f"{ps.n} particles ({int(np.count_nonzero(ps.ptype == 1))} boundary), numba gathers: {GATHERS.gathers}")
    print_table(rows, [("threads", "{}"), ("part", "{}"), ("ms_per_call", "{:.3f}"), ("calls_per_step", "{}"),
                       ("share_of_step", "{:.2f}")])
    path = write_json("sph_step_parts", {"scene": str(SCENE.relative_to(ROOT)), "overrides": args.overrides,
                                         "particles": int(ps.n), "calls": args.calls, "warm": args.warm,
                                         "numba_gathers": GATHERS.gathers, "rows": rows})
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
