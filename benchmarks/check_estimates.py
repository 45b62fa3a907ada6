"""`wavecouple check`'s wall-time estimates against `wavecouple run`.

    python benchmarks/check_estimates.py [--repeat 3] [--scene configs/X.toml ...]
    python benchmarks/check_estimates.py --sph [--repeat 3]

For each far-field scene (default: the three bundled far-field-only scenes, plus a periodic
Fourier variant of the stream-function wave) it reads the estimate from
``wavecouple check --json`` and times ``wavecouple run --quiet`` as a whole process (start-up
included, as a user waits for it), ``--repeat`` times. Prints estimate, median measured and
their ratio, and writes ``benchmarks/results/check_estimates.json``.

``--sph`` compares the SPH estimate instead, with the SPH loop's own wall time
(``run_info.json``, start-up excluded) on shortened bundled scenes: the dam break, the
analytic-source Inlet UW flume at dp 0.04, and the coupled main-job scene in one process
with its SPH started at t = 0. Writes ``benchmarks/results/check_estimates_sph.json``.
The constants live in ``coupler/cost.py``; they are meant to hold within a factor of two.

Both tables also give ``check --measure``'s estimate (``probe_s``, ``coupler/measure.py``: a
short probe of the scene's own steps and writers on this machine) and its ratio to the same
median: for the far field a whole process, of which the probe leaves out the start-up (imports,
about 1.5 s); for the SPH the loop alone, as the probe's steps and writers are.
"""
from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
from _common import ROOT, print_table, run_cli, write_json, write_scene  # noqa: E402

SCENES = ("farfield_streamfunction", "farfield_stokes2", "dingemans_bar")
SPECTRAL = {"run": {"duration": 20.0, "output_interval": 0.1, "progress": False},
            "wave": {"theory": "fenton", "height": 0.3153, "wavelength": 6.283185307179586, "depth": 1.0},
            "farfield": {"boundary": "periodic", "initial": "wave", "points_per_wavelength": 64,
                         "x_derivatives": "spectral", "nz": 9, "courant": 0.5}}


def measure(scene: Path, repeat: int, out: Path) -> dict:
    chk = run_cli(["check", str(scene), "--json", "--measure"], whole_stdout=True)
    if chk["rc"] != 0:
        raise SystemExit(f"check failed on {scene}: {chk['stderr']}")
    ff = json.loads(chk["stdout"])["farfield"]
    probe = ff["measured"]["wall_s"]
    walls = []
    for i in range(repeat):
        r = run_cli(["run", str(scene), "--out", str(out / f"{scene.stem}_{i}"), "--quiet"])
        if r["rc"] != 0:
            raise SystemExit(f"run failed on {scene}: {r['stderr']}")
        walls.append(r["wall_s"])
    med = statistics.median(walls)
    return dict(scene=scene.stem, points=ff["points"], steps=ff["steps"], estimate_s=ff["wall_s"],
                measured_s=walls, median_s=med, ratio=ff["wall_s"] / med, probe_s=probe, probe_ratio=probe / med)


# (scene, --set overrides): a few thousand steps each, so that a repeat takes about a minute
SPH_CASES = (("dam_break", ["run.duration=0.3"]),
             ("stokes2_intermediate", ["sph.dp=0.04", "run.duration=1.5"]),
             ("coupled_stokes2", ["run.duration=1.5", "coupling.arrival_threshold=0"]))


def measure_sph(name: str, sets: list[str], repeat: int, out: Path) -> dict:
    scene = ROOT / "configs" / f"{name}.toml"
    flags = [a for kv in sets for a in ("--set", kv)]
    chk = run_cli(["check", str(scene), "--json", "--measure", *flags], whole_stdout=True)
    if chk["rc"] != 0:
        raise SystemExit(f"check failed on {scene}: {chk['stderr']}")
    est = json.loads(chk["stdout"])["sph"]
    probe = est["measured"]["wall_s"] - est["measured"]["build_s"]   # the loop's part, as run_info's
    walls, steps = [], []
    for i in range(repeat):
        run_dir = out / f"{name}_{i}"
        r = run_cli(["run", str(scene), "--out", str(run_dir), "--quiet", *flags])
        if r["rc"] != 0:
            raise SystemExit(f"run failed on {scene}: {r['stderr']}")
        info = json.loads((run_dir / "run_info.json").read_text())
        walls.append(info["wall_time_s"])
        steps.append(info["steps"])
    med = statistics.median(walls)
    return dict(scene=name, set=sets, particles=est["particles"]["total"], steps_estimate=est["steps"],
                steps=steps, estimate_s=est["wall_s"], measured_s=walls, median_s=med,
                ratio=est["wall_s"] / med, probe_s=probe, probe_ratio=probe / med)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--scene", action="append", default=None,
                    help="a far-field scene file (repeatable); default: the bundled far-field scenes")
    ap.add_argument("--sph", action="store_true",
                    help="compare the SPH estimate on shortened bundled scenes instead")
    args = ap.parse_args(argv)
    if args.repeat < 1:
        ap.error(f"--repeat must be at least 1, got {args.repeat}")
    if args.sph and args.scene:
        ap.error("--sph runs its own bundled cases; leave out --scene")
    if args.sph:
        tmp = Path(tempfile.mkdtemp(prefix="wc_estimates_sph_"))
        rows = [measure_sph(name, sets, args.repeat, tmp) for name, sets in SPH_CASES]
        print_table(rows, [("scene", "{}"), ("particles", "{:d}"), ("steps_estimate", "{:d}"),
                           ("estimate_s", "{:.1f}"), ("median_s", "{:.1f}"), ("ratio", "{:.2f}"),
                           ("probe_s", "{:.1f}"), ("probe_ratio", "{:.2f}")])
        print(f"wrote {write_json('check_estimates_sph', {'repeat': args.repeat, 'rows': rows})}")
        return 0
    if args.scene:
        from coupler.scene import load_scene
        from coupler.schema import SceneError

        scenes = [Path(s) for s in args.scene]
        for path in scenes:   # every scene checked before any run
            try:
                scene = load_scene(path)
            except SceneError as exc:
                ap.error(f"--scene {path}: {exc}")
            if scene.farfield is None or scene.sph is not None:
                ap.error(f"--scene {path}: a far-field scene without [sph] (the estimate compared is the "
                         "far field's)")
    tmp = Path(tempfile.mkdtemp(prefix="wc_estimates_"))
    if not args.scene:
        scenes = [ROOT / "configs" / f"{s}.toml" for s in SCENES]
        scenes.append(write_scene(SPECTRAL, tmp / "periodic_fenton_spectral_64ppw.toml"))
    rows = [measure(s, args.repeat, tmp) for s in scenes]
    print_table(rows, [("scene", "{}"), ("points", "{:d}"), ("steps", "{:d}"), ("estimate_s", "{:.2f}"),
                       ("median_s", "{:.2f}"), ("ratio", "{:.2f}"), ("probe_s", "{:.2f}"),
                       ("probe_ratio", "{:.2f}")])
    print(f"wrote {write_json('check_estimates', {'repeat': args.repeat, 'rows': rows})}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
