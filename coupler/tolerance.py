"""``wavecouple check --tolerance amplitude=0.05``: which settings meet a tolerance, at what cost.

The calibration is the JSON written by ``benchmarks/tradeoff.py`` (copied to
``coupler/data/tradeoff_calibration.json`` when the project's measurements are
refreshed): rows of settings (inlet, dp, coefh, far-field order and points per
wavelength) with measured errors (``amplitude``: first-harmonic amplitude error at
the gauges, relative; ``phase``: degrees; ``drift``: relative depth-averaged
buffer drift error) and wall time per simulated second with the numba threads it ran on
(``threads`` in ``run_info.json``). Settings that
meet every requested tolerance are listed cheapest first.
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
                "and cost are measured by benchmarks/farfield_tradeoff.py (README, 'Far-field accuracy')"]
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
    ok.sort(key=lambda r: r["wall_per_sim_s"])
    # one line per setting: the table can hold a setting measured twice (another run length or
    # machine load); the cheaper measurement is listed, with how many there were
    seen: dict = {}
    for r in ok:
        seen.setdefault(frozenset((k, str(v)) for k, v in r["settings"].items()), []).append(r)
    lines = []
    for same in list(seen.values())[:5]:
        r = same[0]
        s = ", ".join(f"{k}={v}" for k, v in r["settings"].items())
        e = ", ".join(f"{k} {abs(v):.3g}" for k, v in r["errors"].items())
        where = f"{r['threads']} thread(s)" if r.get("threads") else "this machine, threads not recorded"
        more = (f"; measured {len(same)} times, up to {same[-1]['wall_per_sim_s']:.1f} s"
                if len(same) > 1 else "")
        lines.append(f"{s}: {e}; {r['wall_per_sim_s']:.1f} s wall per simulated second ({where}){more}")
    return lines
