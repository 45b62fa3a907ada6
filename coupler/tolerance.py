"""``wavecouple check --tolerance amplitude=0.05``: which settings meet a tolerance, at what cost.

The calibration is the JSON written by ``benchmarks/tradeoff.py`` (copied to
``coupler/data/tradeoff_calibration.json`` when the project's measurements are
refreshed): rows of settings (inlet, dp, coefh, far-field order and points per
wavelength) with measured errors (``amplitude``: first-harmonic amplitude error at
the gauges, relative; ``phase``: degrees; ``drift``: relative depth-averaged
buffer drift error) and wall time per simulated second with the numba threads it ran on
(``threads`` in ``run_info.json``). Settings that
meet every requested tolerance are listed cheapest first, in core-seconds per simulated
second (wall x threads, so that rows measured on 1 and on 2 threads compare), and those
measured with the scene's kind of wave source (``farfield=none``: an analytic inlet;
otherwise a far-field-fed one) before the others, which a note marks.
"""
from __future__ import annotations

import json
from pathlib import Path

from coupler.schema import SceneError

CALIBRATION = Path(__file__).parent / "data" / "tradeoff_calibration.json"
METRICS = ("amplitude", "phase", "drift")


def parse_tolerances(items: list[str]) -> dict[str, float]:
    out = {}
    for item in items:
        if "=" not in item:
            raise SceneError("--tolerance", item, f"METRIC=VALUE with METRIC in {list(METRICS)}")
        k, v = item.split("=", 1)
        k = k.strip()
        if k not in METRICS:
            raise SceneError("--tolerance", item, f"a metric among {list(METRICS)}")
        try:
            val = float(v)
        except ValueError:
            raise SceneError(f"--tolerance {k}", v, "a positive number") from None
        if not val > 0:
            raise SceneError(f"--tolerance {k}", val, "a positive number")
        out[k] = val
    return out


def load_calibration(path: Path = CALIBRATION) -> list[dict]:
    if not path.exists():
        return []
    data = json.loads(path.read_text())
    return data.get("rows", data) if isinstance(data, dict) else data


def suggest(scene, items: list[str], path: Path = CALIBRATION) -> list[str]:
    tol = parse_tolerances(items)
    if scene is not None and scene.sph is None:   # the table's rows are SPH settings, at SPH gauges
        return [f"the tolerance table {path.name} holds SPH settings measured at the SPH gauges, and this "
                "scene has no [sph]; for the far field, points per wavelength and order against accuracy "
                "and cost are measured by benchmarks/farfield_tradeoff.py (docs/farfield_accuracy.md)"]
    rows = load_calibration(path)
    if not rows:
        return [f"no calibration table at {path}: run benchmarks/tradeoff.py to measure one"]
    ok = []
    for r in rows:
        errs = r.get("errors", {})
        if all(k in errs and abs(errs[k]) <= v for k, v in tol.items()):
            ok.append(r)
    if not ok:   # the one measured setting nearest to all the tolerances at once, not each
        # metric's best from a different row (that read as a setting never measured)
        def shortfall(r):
            errs = r.get("errors", {})
            return max(abs(errs.get(k, float("inf"))) / v if v > 0 else float("inf") for k, v in tol.items())

        best = min(rows, key=shortfall)
        wanted = ", ".join(f"{k} <= {v:g}" for k, v in tol.items())
        got = ", ".join(f"{k} {abs(best.get('errors', {}).get(k, float('nan'))):.3g}" for k in tol)
        s = ", ".join(f"{k}={v}" for k, v in best["settings"].items())
        return [f"no measured setting meets {wanted}; the nearest is {s}: {got} "
                f"({shortfall(best):.2g} x the tolerance at worst)"]
    ok.sort(key=lambda r: (not same_source(r, scene), core_seconds(r)))
    # one line per setting: the table can hold a setting measured twice (another run length or
    # machine load); the cheaper measurement is listed, with how many there were
    seen: dict = {}
    for r in ok:
        seen.setdefault(frozenset((k, str(v)) for k, v in r["settings"].items()), []).append(r)
    lines, others = [], 0
    for same in list(seen.values())[:5]:
        r = same[0]
        others += not same_source(r, scene)
        s = ", ".join(f"{k}={v}" for k, v in r["settings"].items())
        e = ", ".join(f"{k} {abs(v):.3g}" for k, v in r["errors"].items())
        where = f"{r['threads']} thread(s)" if r.get("threads") else "this machine, threads not recorded"
        more = (f"; measured {len(same)} times, up to {max(x['wall_per_sim_s'] for x in same):.1f} s wall"
                if len(same) > 1 else "")
        lines.append(f"{s}: {e}; {r['wall_per_sim_s']:.1f} s wall per simulated second ({where}, "
                     f"{core_seconds(r):.1f} core-s){more}")
    if others:
        fed = scene.farfield is not None
        lines.append(f"{others} of these {'were' if others > 1 else 'was'} measured with "
                     + ("an analytic inlet (farfield=none), and this scene's inlet is fed by its far field, "
                        "which adds the far field's own error (docs/farfield_accuracy.md)" if fed else
                        "a far-field-fed inlet, and this scene's inlet is analytic (no [farfield])"))
    return lines


def core_seconds(row: dict) -> float:
    """Wall time per simulated second times the numba threads it ran on (1 where not recorded)."""
    return row["wall_per_sim_s"] * (row.get("threads") or 1)


def same_source(row: dict, scene) -> bool:
    """Whether ``row`` was measured with the wave source ``scene`` uses: an analytic inlet
    (settings farfield = 'none') or one fed by a far field. Any row matches ``scene`` None."""
    if scene is None or scene.sph is None:
        return True
    analytic_row = str(row.get("settings", {}).get("farfield", "none")) == "none"
    return analytic_row == (scene.farfield is None)
