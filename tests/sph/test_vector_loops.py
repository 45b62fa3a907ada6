"""The point-search loop of mDBC's ghost nodes and the inlets' mirrored density
(:func:`sph.boundaries.corrected_sums`) compiles to vector code.

A load under a condition (``mass[b] / rho[b] if keep else 0``) once kept that loop scalar for
AMD Zen 2: LLVM does not speculate such a load, and the ghost densities took as long as a
whole interaction there (docs/performance.md, "SPH step by part"). The loop is compiled in a
fresh process, tuned for each CPU model below on this CPU's own features, and its assembly must
hold packed square roots (vsqrtpd), as the candidate loop takes one per candidate.
"""
import os
import subprocess
import sys

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

_COMPILE = """
from numba import types as t
from sph.boundaries import corrected_sums
f8, i8 = t.float64, t.int64
sig = (f8, f8, t.float64[:, ::1], t.float64[::1], t.float64[::1], t.int8[::1], t.boolean, t.int64[::1],
       t.float64[::1], f8, i8, i8, i8, f8, f8, i8)
corrected_sums.compile(sig)
print(corrected_sums.inspect_asm(sig).count("vsqrtpd"))
"""


@pytest.mark.parametrize("cpu", ["znver2", "skylake-avx512"])
def test_corrected_sums_loop_is_vectorised(tmp_path, cpu):
    import llvmlite.binding as llvm

    if "+avx2" not in llvm.get_host_cpu_features().flatten():
        pytest.skip("no AVX2 on this CPU")
    env = dict(os.environ, NUMBA_CPU_NAME=cpu, NUMBA_CACHE_DIR=str(tmp_path))
    env.pop("NUMBA_CPU_FEATURES", None)
    r = subprocess.run([sys.executable, "-c", _COMPILE], capture_output=True, text=True, env=env, cwd=ROOT)
    assert r.returncode == 0, r.stderr[-2000:]
    assert int(r.stdout.split()[-1]) > 0
