"""Helpers shared by the benchmark scripts: scene variants, runs, tables, JSON."""
from __future__ import annotations

import json
import os
import platform
import subprocess
import sys
import time
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results"
BIN = Path(sys.executable).parent


def toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    raise TypeError(f"cannot write {v!r} as TOML")


def dump_toml(data: dict) -> str:
    """Flat scenes only: [section] key = value."""
    lines = []
    for sec, table in data.items():
        lines.append(f"[{sec}]")
        lines += [f"{k} = {toml_value(v)}" for k, v in table.items()]
        lines.append("")
    return "\n".join(lines)


def scene_variant(path: str | Path, drop: tuple[str, ...] = (), **sections) -> dict:
    """A scene dict from a file with sections dropped and keys updated (sections={'sph': {...}})."""
    data = tomllib.loads(Path(path).read_text())
    for s in drop:
        data.pop(s, None)
    for sec, table in sections.items():
        data.setdefault(sec, {}).update(table)
    return data


def write_scene(data: dict, path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(dump_toml(data))
    return path


def run_cli(args: list[str], mpi: int = 0, timeout: float | None = None, env: dict | None = None,
            whole_stdout: bool = False) -> dict:
    """Run ``wavecouple ARGS`` (under ``mpiexec -n MPI`` when MPI > 0); wall time and output
    (the last 4000 characters of each stream, or all of stdout with ``whole_stdout``: a JSON
    report to parse)."""
    cmd = [str(BIN / "wavecouple")] + args
    if mpi:
        cmd = [str(BIN / "mpiexec"), "-n", str(mpi)] + cmd
    t0 = time.perf_counter()
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, env={**os.environ, **(env or {})})
    return {"cmd": " ".join(cmd), "rc": r.returncode, "wall_s": time.perf_counter() - t0,
            "stdout": r.stdout if whole_stdout else r.stdout[-4000:], "stderr": r.stderr[-4000:]}


def source_version() -> str | None:
    """The git commit of the code that ran (with "-dirty" for uncommitted changes), or None
    outside a git checkout: a result file then names the code behind its numbers."""
    try:
        rev = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True,
                             text=True, timeout=10)
        if rev.returncode != 0:
            return None
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=ROOT,
                               capture_output=True, text=True, timeout=10).stdout.strip()
        return rev.stdout.strip() + ("-dirty" if dirty else "")
    except (OSError, subprocess.SubprocessError):
        return None


#: the commit when the script started: a long benchmark's code is what was checked out then,
#: not at its end, when its JSON is written (a commit made meanwhile would be named instead)
SOURCE_AT_START = source_version()


def machine() -> dict:
    """Where and from what a result was measured: written into every benchmark's JSON."""
    try:
        load = open("/proc/loadavg").read().split()[:3]
    except OSError:
        load = None
    import numpy

    cpu_model = platform.processor()
    try:
        cpu_model = next(line.split(":", 1)[1].strip() for line in open("/proc/cpuinfo")
                         if line.startswith("model name"))
    except (OSError, StopIteration):
        pass
    return {"python": platform.python_version(), "numpy": numpy.__version__, "cpu_model": cpu_model,
            "machine": platform.machine(), "platform": platform.platform(),
            "processor": platform.processor(), "cores": os.cpu_count(), "loadavg": load,
            "date": time.strftime("%Y-%m-%d %H:%M:%S"), "commit": SOURCE_AT_START}


def write_json(name: str | Path, payload: dict) -> Path:
    """``benchmarks/results/NAME.json`` (or the path given), with :func:`machine` first."""
    path = Path(name) if isinstance(name, Path) or str(name).endswith(".json") else RESULTS / f"{name}.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps({"machine": machine(), **payload}, indent=2, default=float))
    return path


def print_table(rows: list[dict], cols: list[tuple[str, str]]) -> None:
    """cols: (key, format) e.g. ('wall_s', '{:.1f}')."""
    heads = [k for k, _ in cols]
    cells = [[fmt.format(r.get(k, float("nan"))) if r.get(k) is not None else "-" for k, fmt in cols]
             for r in rows]
    widths = [max(len(h), *(len(c[i]) for c in cells)) if cells else len(h) for i, h in enumerate(heads)]
    print("  ".join(h.rjust(w) for h, w in zip(heads, widths)))
    print("  ".join("-" * w for w in widths))
    for c in cells:
        print("  ".join(v.rjust(w) for v, w in zip(c, widths)))
