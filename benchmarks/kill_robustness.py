"""Are the output files readable after a process is killed outright (SIGKILL) mid-write?

A signal the run handles (Ctrl-C, SIGTERM) lets every file finish its write; SIGKILL, the
out-of-memory killer or a node failure do not. Each trial starts a writer process that
does nothing but write (the worst case: a real run spends a small fraction of its wall time
writing), kills it with SIGKILL after a random 0.05-0.5 s, and then reads the file back with
the project's readers:

* ``netcdf``: :class:`coupler.output.netcdf.TimeSeriesFile` (a 200-column ``eta(time, x)``
  flushed after every record, one open-write-close each, as ``farfield.nc``'s every 2 s);
* ``h5part``: :class:`coupler.output.h5part.H5PartWriter` (5000 particles a snapshot, one
  open-write-close each, as ``particles.h5part``'s every ``sph.output_interval``).

A trial fails when the file cannot be opened, its records or steps cannot be listed, or one
of them cannot be read. Writes ``benchmarks/results/kill_robustness.json``; about 1 s a
trial.

    .venv/bin/python benchmarks/kill_robustness.py [--trials 100]
"""
from __future__ import annotations

import argparse
import random
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from benchmarks._common import print_table, write_json  # noqa: E402

WRITERS = {
    "netcdf": """
import sys, numpy as np
sys.path.insert(0, {root!r})
from coupler.output.netcdf import TimeSeriesFile
f = TimeSeriesFile(sys.argv[1], coords={{"x": np.linspace(0, 1, 200)}}, series={{"eta": ("x",)}})
print("ready", flush=True)
n = 0
while True:
    f.append(float(n), eta=np.random.rand(200))
    f.flush()
    n += 1
""",
    "h5part": """
import sys, numpy as np
sys.path.insert(0, {root!r})
from coupler.output.h5part import H5PartWriter
f = H5PartWriter(sys.argv[1], attrs={{"scene": "x" * 4000}})
print("ready", flush=True)
n, N = 0, 5000
while True:
    f.write(float(n), np.random.rand(N, 2), np.random.rand(N, 2), np.random.rand(N), np.random.rand(N),
            np.arange(N), np.zeros(N, int))
    n += 1
""",
}


def readable(kind: str, path: Path) -> tuple[bool, int, str]:
    """(every record or step reads, how many, the error)."""
    try:
        if kind == "netcdf":
            import xarray as xr

            with xr.open_dataset(path, engine="h5netcdf") as ds:
                ds["eta"].values
                return True, int(ds.sizes["time"]), ""
        import h5py

        # strictly, as ParaView lists and reads it: coupler.output.h5part's count_steps and
        # read_step pass over a damaged listing or step (readable_steps), so they would count
        # the files this measures as whole
        with h5py.File(path, "r") as f:
            names = [k for k in f if k.startswith("Step#")]
            for k in names:
                g = f[k]
                float(g.attrs["TimeValue"])
                for name in g:
                    g[name][()]
        return True, len(names), ""
    except Exception as exc:   # noqa: BLE001 - any failure to read is the measurement
        return False, 0, f"{type(exc).__name__}: {str(exc)[:120]}"


def trial(kind: str, folder: Path, rng: random.Random) -> dict:
    path = folder / f"{kind}.{'nc' if kind == 'netcdf' else 'h5part'}"
    path.unlink(missing_ok=True)
    proc = subprocess.Popen([sys.executable, "-c", WRITERS[kind].format(root=str(ROOT)), str(path)],
                            stdout=subprocess.PIPE, text=True)
    proc.stdout.readline()
    time.sleep(rng.uniform(0.05, 0.5))
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    ok, n, error = readable(kind, path)
    return {"ok": ok, "records": n, "error": error}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=100)
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args()
    rng = random.Random(args.seed)
    rows, detail = [], {}
    with tempfile.TemporaryDirectory() as tmp:
        for kind in WRITERS:
            t0 = time.perf_counter()
            results = [trial(kind, Path(tmp), rng) for _ in range(args.trials)]
            bad = [r for r in results if not r["ok"]]
            records = sorted(r["records"] for r in results if r["ok"])
            rows.append({"file": kind, "trials": args.trials, "unreadable": len(bad),
                         "median_records": records[len(records) // 2] if records else 0,
                         "wall_s": time.perf_counter() - t0})
            detail[kind] = sorted({r["error"] for r in bad})
    print_table(rows, [("file", "{}"), ("trials", "{:d}"), ("unreadable", "{:d}"),
                       ("median_records", "{:d}"), ("wall_s", "{:.0f}")])
    for kind, errors in detail.items():
        for e in errors:
            print(f"{kind}: {e}")
    path = write_json("kill_robustness", {"trials": args.trials, "seed": args.seed, "rows": rows, "errors": detail})
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
