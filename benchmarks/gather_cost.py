"""What a vectorised gather costs on this machine, against scalar loads, and what that does to
the SPH interaction.

The fused SPH interaction (:mod:`sph.interaction`) is written so that LLVM vectorises its
neighbour loop with gather instructions. On most CPUs a gather of 4-16 values beats as many
scalar loads. On some machines it does not: microcode that mitigates the "Gather Data Sampling"
(Downfall, CVE-2022-40982) flaw of Intel Skylake to Tiger Lake cores makes each gather several
times slower, and a virtual machine may not say so (its ``lscpu`` can report "Not affected").
On such a machine the SPH slows down far more than code without gathers (the far field).

numba compiles for the CPU that ``NUMBA_CPU_NAME`` names (default: the host's), for the whole
process, so each target runs in its own subprocess with its own numba cache:

* ``host``: the default build (AVX-512 gathers on an AVX-512 CPU);
* ``haswell``: AVX2, 256-bit gathers;
* ``generic``: baseline x86-64 (SSE2), no gather instruction: scalar loads;
* ``host-nogather``: the host's ISA with LLVM's ``prefer-no-gather`` tuning feature: the same
  vector width, scalar loads in place of gathers (what :mod:`coupler.gathers` chooses for a run
  where its probe finds gathers slow).

Each worker measures, on one thread, (1) a fastmath sum over ``a[idx[k]]`` with random indices
into a 64 KiB table (ns per element; the loop vectorises with gathers where the target has
them) and (2) the interaction on the dam break of ``configs/dam_break.toml`` (23,018
particles, after 3 steps) in float32 and float64, median over ``--calls`` calls. Targets run
interleaved ``--repeat`` times, because a shared machine's speed drifts within minutes; the
table gives medians and each target's ratio to ``host``, and how many gather instructions
each target's compiled interaction holds. JSON in ``benchmarks/results/gather_cost.json``
(``--out``).

    .venv/bin/python benchmarks/gather_cost.py [--repeat 3] [--calls 40] [--out PATH]

To run a scene with another target: ``NUMBA_CPU_NAME=haswell wavecouple run SCENE`` (numba keys
its cache on the target, so the first run compiles again).
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from _common import print_table, write_json  # noqa: E402

TARGETS = ("host", "haswell", "generic", "host-nogather")


def _worker(calls: int) -> dict:
    """Measurements in this process (its numba target is fixed by the environment)."""
    import numba
    import numpy as np
    from numba import njit

    from coupler.gathers import compiled_with_gathers, gather_instructions
    from coupler.measure import WARMUP_STEPS, time_steps
    from coupler.scene import load_scene
    from sph.interaction import interact
    from sph.model import SPHModel

    numba.set_num_threads(1)

    @njit(fastmath=True)
    def gather_sum(a, idx):
        s = 0.0
        for k in range(idx.shape[0]):
            s += a[idx[k]] * 1.0001
        return s

    rng = np.random.default_rng(1)
    a = rng.random(1 << 13)
    idx = rng.integers(0, a.size, 10_000_000).astype(np.int32)
    gather_sum(a, idx[:16])
    g = []
    for _ in range(5):
        t0 = time.perf_counter()
        gather_sum(a, idx)
        g.append(time.perf_counter() - t0)
    # "gathers": false where the build carries LLVM's prefer-no-gather (host-nogather)
    out = {"gather_ns": 1e9 * min(g) / idx.size, "cpu": numba.config.CPU_NAME or "host",
           "gathers": compiled_with_gathers()}
    m = SPHModel.from_scene(load_scene(ROOT / "configs" / "dam_break.toml"))
    for _ in range(3):
        m.step()
    for name, dtype in (("f32", np.float32), ("f64", np.float64)):
        def call(dtype=dtype):
            interact(m.particles, m.cells, m.params, m.ar, m.ace, m.viscdt, dtype=dtype)
        # check --measure's step timer: warm-up calls, then the median of ``calls`` timed ones
        timed = time_steps(call, WARMUP_STEPS + calls, budget_s=0.0, min_steps=calls)
        out[f"interact_{name}_ms"] = 1e3 * timed["step_s"]
    out["pairs"] = int(m.cells.nl_count.sum())
    # what the compiled interaction holds: a host build may have no gathers at all (LLVM tunes them
    # away for AMD Zen 2, for one), whatever "gathers" says about the feature string
    from sph.interaction import _interact_packed

    out["gather_instructions"] = gather_instructions(_interact_packed(m.params.kernel_id, m.params.visc_mode,
                                                                      m.params.ddt_mode))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--calls", type=int, default=40)
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "gather_cost.json"))
    ap.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    for flag, value in (("--repeat", args.repeat), ("--calls", args.calls)):
        if value < 1:
            ap.error(f"{flag} {value}: allowed is a whole number >= 1")
    if args.worker:
        print(json.dumps(_worker(args.calls)))
        return
    runs = {t: [] for t in TARGETS}
    with tempfile.TemporaryDirectory(prefix="gather_cost_") as tmp:
        for rep in range(args.repeat):
            for target in TARGETS:
                env = dict(os.environ, NUMBA_CACHE_DIR=str(Path(tmp) / target))
                env.pop("NUMBA_CPU_NAME", None)
                env.pop("NUMBA_CPU_FEATURES", None)
                if target == "host-nogather":
                    from coupler.gathers import no_gather_features

                    env["NUMBA_CPU_FEATURES"] = no_gather_features()
                elif target != "host":
                    env["NUMBA_CPU_NAME"] = target
                r = subprocess.run([sys.executable, __file__, "--worker", "--calls", str(args.calls)],
                                   capture_output=True, text=True, env=env, cwd=ROOT)
                if r.returncode != 0:
                    sys.exit(f"worker for {target} failed:\n{r.stderr[-2000:]}")
                runs[target].append(json.loads(r.stdout.strip().splitlines()[-1]))
                print(f"repeat {rep + 1}/{args.repeat} {target}: {runs[target][-1]}", file=sys.stderr)
    keys = ("gather_ns", "interact_f32_ms", "interact_f64_ms")
    med = {t: {k: statistics.median(r[k] for r in runs[t]) for k in keys} for t in TARGETS}
    rows = []
    for t in TARGETS:
        row = {"target": t, "gather_instructions": runs[t][-1]["gather_instructions"], **med[t]}
        for k in keys:
            row[k.replace("_ns", "").replace("_ms", "") + "_vs_host"] = med[t][k] / med["host"][k]
        rows.append(row)
    print_table(rows, [("target", "{}"), ("gather_instructions", "{}"), ("gather_ns", "{:.2f}"),
                       ("gather_vs_host", "{:.2f}"), ("interact_f32_ms", "{:.2f}"), ("interact_f32_vs_host", "{:.2f}"),
                       ("interact_f64_ms", "{:.2f}"), ("interact_f64_vs_host", "{:.2f}")])
    import llvmlite.binding as llvm

    path = write_json(Path(args.out), {"llvm_host_cpu": llvm.get_host_cpu_name(), "repeat": args.repeat,
                                       "calls": args.calls, "threads": 1,
                                       "case": "dam_break, 23,018 particles, after 3 steps",
                                       "medians": rows, "runs": runs})
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
