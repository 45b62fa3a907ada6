"""Whether numba's vectorised loops read scattered data with gather instructions.

The SPH interaction (:mod:`sph.interaction`) reads 7 values of each neighbour's packed record,
and LLVM vectorises that loop with AVX2 / AVX-512 gathers. On Intel cores from Skylake to Tiger
Lake, the microcode that mitigates "Gather Data Sampling" (Downfall, CVE-2022-40982, 2023)
makes each gather several times slower. A virtual machine may still report "Not affected". LLVM
can build the same loops with scalar loads instead: the X86 tuning feature ``prefer-no-gather``,
which is what clang's ``-mno-gather`` sets. numba passes it on through its CPU feature string
(``NUMBA_CPU_FEATURES``).

The CPU's name does not tell whether gathers are slow, so the default measures it. Two short
subprocesses time the same record-gather loop, one built with gathers and one without. If the
loop ran at least 10 % faster without them (:data:`GAIN`), this process compiles without them.
The verdict is cached per machine, keyed on the CPU model, its microcode and the numba / LLVM
versions, so only a machine's first run pays the probe (about 4 s).

``WAVECOUPLE_GATHERS`` overrides the choice: ``auto`` (the default, as above), ``on`` (numba's own
choice), ``off`` (never gathers). A ``NUMBA_CPU_NAME`` or ``NUMBA_CPU_FEATURES`` set by the user
is left as it is.

Measured on the 2.0 GHz Skylake-SP VM of ``docs/performance.md`` (session 27): the probe loop
took 21 ns a pair with gathers and 3.3-4.7 without (one thread). The dam-break interaction took
0.52x (float32) and 0.41x (float64) of the time with gathers (``benchmarks/gather_cost.py``, one
thread). A 0.3 s dam-break run took 54-60 s against 80-88 s, and the README's main job 1342 s
against 2056 s (2 cores).
"""
from __future__ import annotations

import fcntl
import hashlib
import json
import os
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

SETTING_ENV = "WAVECOUPLE_GATHERS"
SETTINGS = ("auto", "on", "off")
#: LLVM's X86 tuning feature that makes its vectoriser use scalar loads in place of gathers
NO_GATHER_FEATURE = "+prefer-no-gather"
#: no gathers when the probe loop runs at least this fraction faster without them
GAIN = 0.10
#: the probe's loop: particles x neighbours, records of 8 float64 values (as sph.interaction)
PROBE_PARTICLES = 20_000
PROBE_NEIGHBOURS = 32
PROBE_CALLS = 7


@dataclass(frozen=True)
class GatherChoice:
    """What this process compiles with, and why (one line for ``check`` and ``run_info.json``)."""

    gathers: bool
    why: str
    probe: dict = field(default_factory=dict)

    def record(self) -> dict:
        return {"gathers": self.gathers, "why": self.why, **({"probe": self.probe} if self.probe else {})}


_chosen: GatherChoice | None = None


def setting() -> str:
    """``WAVECOUPLE_GATHERS``, checked before any work starts."""
    from coupler.schema import SceneError

    value = os.environ.get(SETTING_ENV, "auto")
    if value.strip().lower() not in SETTINGS:
        raise SceneError(SETTING_ENV, value, "one of " + ", ".join(SETTINGS) + " (auto measures which is faster "
                         "here; on: numba's own choice; off: no gather instructions)")
    return value.strip().lower()


def compiled_with_gathers() -> bool:
    """Whether numba compiles this process's kernels with gathers allowed (its CPU feature
    string does not carry :data:`NO_GATHER_FEATURE`)."""
    import numba

    return NO_GATHER_FEATURE not in (numba.config.CPU_FEATURES or "")


def _target_context_exists() -> bool:
    """numba fixes its CPU features when it creates its target machine (the first import of a
    module with compiled kernels); a feature set after that has no effect."""
    if "numba" not in sys.modules:
        return False
    from numba.core import registry

    return registry.cpu_target.__dict__.get("_toplevel_target_context") is not None


def host_features() -> str:
    """The host CPU's LLVM feature string (what numba compiles for by default)."""
    import llvmlite.binding as llvm

    return llvm.get_host_cpu_features().flatten()


def gather_instructions(dispatcher) -> int:
    """Gather instructions (``vgather*``) in the assembly of every signature a numba
    dispatcher has compiled in this process (not for one loaded from numba's cache, whose
    assembly numba does not keep)."""
    return sum(dispatcher.inspect_asm(sig).count("vgather") for sig in dispatcher.signatures)


def no_gather_features() -> str:
    """The host's feature string with :data:`NO_GATHER_FEATURE` (``NUMBA_CPU_FEATURES`` of a
    build without gathers)."""
    return host_features() + "," + NO_GATHER_FEATURE


def _apply_no_gathers() -> bool:
    """Make numba compile without gathers from now on; False where it is too late (numba's
    target machine exists already)."""
    if _target_context_exists():
        return False
    features = no_gather_features()
    os.environ["NUMBA_CPU_FEATURES"] = features   # for numba imported later, and child processes
    if "numba" in sys.modules:
        import numba

        numba.config.CPU_FEATURES = features
    return True


def fingerprint() -> dict:
    """What the probe's verdict depends on: the CPU model and microcode (a VM's host can change
    microcode under it), the LLVM CPU name and features, and the numba / llvmlite versions."""
    import llvmlite
    import llvmlite.binding as llvm
    import numba

    info = {"llvm_cpu": llvm.get_host_cpu_name(), "features": host_features(),
            "numba": numba.__version__, "llvmlite": llvmlite.__version__}
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                key, _, value = line.partition(":")
                key = key.strip()
                if key in ("model name", "microcode") and key not in info:
                    info[key] = value.strip()
                if not line.strip():   # the first core's block is enough
                    break
    except OSError:
        pass
    return info


def cache_file() -> Path:
    """Where verdicts are kept: beside numba's cache where ``NUMBA_CACHE_DIR`` is set, else in
    the user's cache folder (``XDG_CACHE_HOME`` or ``~/.cache``)."""
    base = os.environ.get("NUMBA_CACHE_DIR") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache"), "wavecouple")
    return Path(base) / "wavecouple_gathers.json"


def _worker() -> dict:
    """Time the probe loop in this process (run as a subprocess, one thread, no numba cache)."""
    import numpy as np
    from numba import njit

    @njit(fastmath={"reassoc", "contract", "nsz", "arcp"}, error_model="numpy")
    def record_loop(D, nl):
        # per pair, the 7 loads of sph.interaction's neighbour loop from an 8-value record
        s = 0.0
        for a in range(nl.shape[0]):
            a8 = a * 8
            xa = D[a8]
            za = D[a8 + 1]
            t = 0.0
            for k in range(nl.shape[1]):
                b8 = np.uint64(nl[a, k]) << np.uint64(3)
                dx = xa - D[b8]
                dz = za - D[b8 + np.uint64(1)]
                r2 = dx * dx + dz * dz
                t += ((D[b8 + np.uint64(2)] * dx + D[b8 + np.uint64(3)] * dz) * D[b8 + np.uint64(4)]
                      + D[b8 + np.uint64(5)] * D[b8 + np.uint64(6)]) / (r2 + 0.01)
            s += t
        return s

    rng = np.random.default_rng(7)
    n = PROBE_PARTICLES
    D = rng.random(8 * n)
    # cell-sorted neighbours lie near each other in memory, as after sph.neighbours' sort
    nl = np.clip(np.arange(n)[:, None] + rng.integers(-200, 201, (n, PROBE_NEIGHBOURS)), 0, n - 1).astype(np.int32)
    record_loop(D, nl[:4])
    times = []
    for _ in range(PROBE_CALLS):
        t0 = time.perf_counter()
        record_loop(D, nl)
        times.append(time.perf_counter() - t0)
    return {"ns_per_pair": 1e9 * min(times) / nl.size, "gather_instructions": gather_instructions(record_loop)}


def _run_worker(no_gathers: bool) -> dict:
    env = dict(os.environ, NUMBA_NUM_THREADS="1", NUMBA_DISABLE_JIT="0")
    env.pop("NUMBA_CPU_NAME", None)
    env.pop("NUMBA_CPU_FEATURES", None)
    if no_gathers:
        env["NUMBA_CPU_FEATURES"] = no_gather_features()
    r = subprocess.run([sys.executable, "-m", "coupler.gathers", "--worker"], capture_output=True, text=True,
                       env=env, timeout=120)
    if r.returncode != 0:
        raise RuntimeError(r.stderr.strip().splitlines()[-1] if r.stderr.strip() else f"exit {r.returncode}")
    return json.loads(r.stdout.strip().splitlines()[-1])


def probe() -> dict:
    """Both builds of the probe loop timed in subprocesses: ns per pair, gather instructions."""
    with_g = _run_worker(False)
    without = _run_worker(True)
    return {"with_ns_per_pair": round(with_g["ns_per_pair"], 3), "without_ns_per_pair": round(without["ns_per_pair"], 3),
            "gather_instructions": [with_g["gather_instructions"], without["gather_instructions"]]}


def verdict(p: dict) -> tuple[bool, str]:
    """(gathers, why) from a probe: no gathers only where the build without them has none and
    ran at least :data:`GAIN` faster."""
    g, ng = p["with_ns_per_pair"], p["without_ns_per_pair"]
    n_with, n_without = p["gather_instructions"]
    if n_with == 0:
        return True, "this CPU's build has no gather instructions to avoid"
    if n_without != 0:
        return True, f"this LLVM ignores {NO_GATHER_FEATURE[1:]}"
    return not ng < (1.0 - GAIN) * g, f"measured here: {g:.2f} ns a pair with gathers, {ng:.2f} without"


def _cached_probe(key: str) -> dict:
    """The probe for this machine, from the cache or measured (once, under a file lock, so two
    MPI ranks starting together measure it once)."""
    path = cache_file()
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        lock = open(path.with_suffix(".lock"), "a")
    except OSError:
        return probe()   # no writable cache: measure every time
    with lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        try:
            entries = json.loads(path.read_text()) if path.exists() else {}
        except (OSError, ValueError):
            entries = {}
        if key in entries:
            return entries[key]
        p = probe()
        entries[key] = p
        tmp = path.with_suffix(f".{os.getpid()}.tmp")
        try:
            tmp.write_text(json.dumps(entries, indent=2))
            os.replace(tmp, path)
        except OSError:
            pass
        return p


def choose() -> GatherChoice:
    """Decide, once per process and before numba creates its target machine, whether kernels
    compile with gathers, and apply it. Raises SceneError on a bad ``WAVECOUPLE_GATHERS``."""
    global _chosen
    if _chosen is None:
        _chosen = _decide(setting())
    return _chosen


def _decide(mode: str) -> GatherChoice:
    too_late = "numba's kernels were compiled before the choice"
    if os.environ.get("NUMBA_CPU_NAME") or os.environ.get("NUMBA_CPU_FEATURES"):
        return GatherChoice(compiled_with_gathers(), "NUMBA_CPU_NAME / NUMBA_CPU_FEATURES set by the user")
    if mode == "on":
        return GatherChoice(True, f"{SETTING_ENV}=on")
    if _target_context_exists():
        return GatherChoice(compiled_with_gathers(), too_late)
    p: dict = {}
    if mode == "off":
        gathers, why = False, f"{SETTING_ENV}=off"
    else:
        try:
            p = _cached_probe(hashlib.sha256(json.dumps(fingerprint(), sort_keys=True).encode()).hexdigest()[:16])
        except (OSError, RuntimeError, ValueError, subprocess.SubprocessError) as exc:
            return GatherChoice(True, f"the probe failed ({exc}); numba's own choice")
        gathers, why = verdict(p)
    if not gathers and not _apply_no_gathers():
        gathers, why = True, too_late
    return GatherChoice(gathers, why, p)


if __name__ == "__main__" and sys.argv[1:] == ["--worker"]:
    print(json.dumps(_worker()))
