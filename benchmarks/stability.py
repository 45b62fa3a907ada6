"""Stability at the extremes: where each method stops, and how it says so.

    python benchmarks/stability.py [--part farfield|sph|inlet|all] [--quick] [--kh 0.5 1.2 pi] [--set KEY=VALUE ...]
    python benchmarks/stability.py --part inlet [--kh ...] [--set ...] --reanalyse /tmp/wc_stability_XXXX

* far field, steepness: a Fenton stream-function wave (kh = 1, periodic) from
  ak = 0.05 up to H at 90 % of the breaking limit, 10 periods: stable (max error
  against the exact wave) or a clear stop naming the criterion (OceanWave3D's
  downward Lagrangian acceleration above ``breaking_acceleration`` g, or the bed);
* far field, time step: Courant 0.25 ... 1.5 on the same case: the largest stable
  value; beyond it the run stops with a message and no NaN in its outputs;
* SPH, time step: CFL 0.1 ... 0.4 and beyond (to 1.0) on still water: the largest stable
  value and the spurious velocity at each;
* inlet, depth and steepness: Inlet UW on kh from 0.5 to pi at 30 % and 90 % of the
  breaking height (runs of 2 developed periods at 1.0 L): stable or a stop naming the
  criterion, with the amplitude and phase error at 0.5 L and the amplitude error at
  0.25 L and 1.0 L.
Each case runs through the CLI, as a user would; the table lists exit code, the
stop message and the error. JSON in ``benchmarks/results/stability_PART[_quick][_kh-KH][_set_KEY-VALUE].json``.
``--reanalyse DIR`` measures that file's inlet rows again from the outputs of the run that wrote
it (the folder it ran in, kept under /tmp), without running anything.
"""
from __future__ import annotations

import argparse
import math
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from _common import print_table, run_cli, write_json, write_scene  # noqa: E402


def _scene_beside(data: dict, out: Path) -> str:
    """Write the scene as OUT.toml beside its output folder (not ``out.with_suffix``, which
    turns ``inlet_kh1.20_0.9`` into ``inlet_kh1.20_0.toml`` and lets cases overwrite each other)."""
    return str(write_scene(data, out.parent / f"{out.name}.toml"))


def _farfield_scene(height: float, length: float, depth: float, courant: float, periods: float, smoothing: bool):
    from potential_flow.waves import make_wave

    w = make_wave("fenton", height, depth, length=length)
    # a fixed dt at the requested Courant number (a Courant-derived dt would be shortened to divide
    # the output interval, which hides the large values)
    dt = courant * (length / 16) / w.c
    ff = {"points_per_wavelength": 16, "order": 6, "nz": 9, "courant": courant, "dt": dt, "boundary": "periodic",
          "initial": "wave", "breaking_acceleration": 0.5}
    if smoothing:
        ff.update(smoothing_window=7, smoothing_order=4, smoothing_every=10)
    return {"run": {"duration": periods * w.period, "output_interval": w.period / 8, "progress": False},
            "wave": {"theory": "fenton", "height": height, "wavelength": length, "depth": depth},
            "farfield": ff, "gauges": {"x": [0.0, 0.5 * length]}}, w


def _farfield_error(out: Path, wave) -> float:
    import xarray as xr

    with xr.open_dataset(out / "gauges.nc", engine="h5netcdf") as ds:
        err = np.abs(ds["eta"].values - ds["eta_target"].values)
    return float(np.nanmax(err) / wave.height)


def _stop_message(r: dict) -> str:
    lines = [ln for ln in r["stderr"].splitlines() if "stopped" in ln or "not allowed" in ln]
    return lines[-1].replace("wavecouple: ", "")[:160] if lines else ""


def farfield_cases(tmp: Path, quick: bool) -> list[dict]:
    from potential_flow.waves import breaking_height

    rows = []
    depth, length = 1.0, 2 * math.pi  # kh = 1
    hmax = breaking_height(depth, length)
    fractions = [0.05 * length / math.pi / hmax, 0.5, 0.7, 0.9] if not quick else [0.5, 0.9]
    for frac in fractions:
        H = frac * hmax
        for smooth in (False, True):
            data, w = _farfield_scene(H, length, depth, 0.5, 3 if quick else 10, smooth)
            out = tmp / f"steep_{frac:.2f}_{smooth}"
            r = run_cli(["run", _scene_beside(data, out), "--out", str(out), "--quiet"])
            rows.append({"case": "steepness", "H/H_break": frac, "ak": math.pi * H / length, "smoothing": smooth,
                         "rc": r["rc"], "max_err/H": _farfield_error(out, w) if r["rc"] == 0 else None,
                         "message": _stop_message(r), "wall_s": r["wall_s"]})
    for cr in ([0.25, 0.5, 0.75, 1.0, 1.25, 1.5] if not quick else [0.5, 1.5]):
        data, w = _farfield_scene(0.5 * hmax, length, depth, cr, 3 if quick else 10, False)
        out = tmp / f"courant_{cr}"
        r = run_cli(["run", _scene_beside(data, out), "--out", str(out), "--quiet"])
        rows.append({"case": "courant", "courant": cr, "rc": r["rc"],
                     "max_err/H": _farfield_error(out, w) if r["rc"] == 0 else None,
                     "message": _stop_message(r), "wall_s": r["wall_s"]})
    return rows


def _sph_max_speed(out: Path, after: float) -> float | None:
    import xarray as xr

    f = out / "sph_diagnostics.nc"
    if not f.exists():
        return None
    with xr.open_dataset(f, engine="h5netcdf") as ds:
        sel = ds["max_speed"].where(ds["time"] >= after, drop=True).values
    return float(np.nanmax(sel)) if sel.size else None


def sph_cases(tmp: Path, quick: bool) -> list[dict]:
    """Still water 1 m deep at dp 0.04: CFL 0.1 ... 0.4 (the issue's range) and beyond, to
    find where the variable time step stops being stable; max |u| after 0.5 s against
    0.5 % of sqrt(g h) (the still-water criterion)."""
    rows = []
    for cfl in ([0.1, 0.2, 0.3, 0.4, 0.6, 0.8, 1.0] if not quick else [0.2, 0.4]):
        data = {"run": {"duration": 1.0 if quick else 3.0, "output_interval": 0.1, "progress": False},
                "sph": {"dp": 0.04, "cfl": cfl, "tank_length": 1.0, "tank_height": 1.2, "water_depth": 1.0,
                        "gauges": [0.5]}}
        out = tmp / f"cfl_{cfl}"
        r = run_cli(["run", _scene_beside(data, out), "--out", str(out), "--quiet"])
        umax = _sph_max_speed(out, 0.5)
        rows.append({"case": "sph cfl", "cfl": cfl, "rc": r["rc"], "message": _stop_message(r), "wall_s": r["wall_s"],
                     "max_u/sqrt(gh)": None if umax is None else umax / math.sqrt(9.81 * 1.0)})
    return rows


INLET_DEPTHS = {0.5: 0.5, 1.2: 1.0, math.pi: 1.0}   # kh -> depth [m]: wavelengths of 2-6 m
GAUGE_FRACTIONS = [0.25, 0.5, 1.0]                   # inlet gauges, in wavelengths from the inlet (x = 0)


def _inlet_case(kh: float, frac: float, quick: bool) -> dict:
    """The scene of one inlet case and what its measurement needs: the wave, the gauges and
    each gauge's developed start (``coupler.report.developed_start`` plus the group-velocity
    travel to it)."""
    from coupler.drift import group_velocity
    from coupler.report import developed_start
    from potential_flow.waves import breaking_height, make_wave
    from sph.damping_reflection import best_strength

    depth = INLET_DEPTHS[kh]
    k = kh / depth
    L = 2 * math.pi / k
    T = 2 * math.pi / math.sqrt(9.81 * k * math.tanh(kh))
    H = round(frac * breaking_height(depth, L), 5)
    theory = "fenton" if kh < 0.8 else "stokes5"
    wave = make_wave(theory, H, depth, period=round(T, 5))
    # 0.5 L is the row's gauge; 0.25 L and 1.0 L show how the wave changes along the tank
    # (kh 0.5 at 90 %, session 42: +2 % at 0.1 L, +6 % at 0.5 L, +10 % at 1.0 L)
    x_gauges = [round(f * wave.length, 3) for f in GAUGE_FRACTIONS]
    t0, _ = developed_start({"sph": {"ramp_periods": 2.0}}, wave, sph_gauges=True)
    t_dev = [t0 + x / group_velocity(wave) for x in x_gauges]
    n_periods = 2 if not quick else 1
    duration = max(t_dev) + n_periods * wave.period + T / 40   # a record past each window's end
    zone = round(1.5 * wave.length, 3)
    rate, reflection = best_strength(wave.period, depth, zone)
    data = {"run": {"duration": round(duration, 3), "output_interval": round(T / 40, 5), "progress": False},
            "wave": {"theory": theory, "height": H, "period": round(T, 5), "depth": depth},
            # dp near 0.04 m that fills the depth with whole layers (0.5 m at 0.04 stood at 0.48 m
            # until session 35, when sph.dp began to be checked against it)
            "sph": {"inlet": "uw", "dp": round(depth / round(depth / 0.04), 9), "coefh": 1.5, "boundary": "mdbc",
                    "viscosity": "laminar", "tank_length": round(1.5 * wave.length + zone, 3),
                    "tank_height": round(depth + 1.6 * H + 0.1, 3), "water_depth": depth,
                    "damping_length": zone, "damping_strength": round(rate, 3), "buffer_width": 0.25,
                    "output_interval": round(duration, 3), "gauges": x_gauges}}
    return {"data": data, "wave": wave, "depth": depth, "x_gauges": x_gauges, "t_dev": t_dev,
            "n_periods": n_periods, "rate": rate, "reflection": reflection}


def _inlet_measure(out: Path, case: dict, rc: int) -> dict:
    """What one inlet run's outputs say: buffer separations, mass change, the buffer's
    particles at the start and at their fewest from the developed start at 0.5 L on, and at
    each gauge the first-harmonic amplitude / phase error and the mean level (minus the
    target's) over n whole periods of records from that gauge's developed start: the window
    ends at the first record at or past t_dev + n T, so it holds n periods of samples
    starting within one sample of t_dev. (Until session 42 the 90 % rows were fitted over
    one period, and the first runs of that session over [t_dev, t_dev + n T], which on a
    sample grid offset from t_dev spans n periods less one or two samples.)"""
    import xarray as xr

    from coupler.analysis import gauge_errors, window_whole_periods

    wave, t_dev, n_periods = case["wave"], case["t_dev"], case["n_periods"]
    t_developed = t_dev[GAUGE_FRACTIONS.index(0.5)]
    row = {}
    diag = out / "sph_diagnostics.nc"
    if diag.exists():
        with xr.open_dataset(diag, engine="h5netcdf") as ds:
            if "buffer_separations" in ds and ds.sizes["time"]:
                row["separations"] = int(ds["buffer_separations"].values[-1])
            if "total_mass" in ds and ds.sizes["time"]:
                # refill creates particles; in raschii's frame it feeds the Stokes drift's flux in
                m = ds["total_mass"].values
                row["mass_change"] = float(m[-1] / m[0] - 1.0)
            if "n_buffer" in ds and ds.sizes["time"]:
                # an inlet that drains (no refill) imposes the wave on few particles or none
                n = ds["n_buffer"].values
                late = ds["time"].values >= t_developed
                row["buffer_start"] = int(n[0])
                row["buffer_min_developed"] = int(n[late].min()) if late.any() else None
    g = out / "sph_gauges.nc"
    if rc == 0 and g.exists():
        with xr.open_dataset(g, engine="h5netcdf") as ds:
            tg, eta, tar = ds["time"].values, ds["eta"].values, ds["eta_target"].values
        by_x = {}
        for j, f in enumerate(GAUGE_FRACTIONS):
            k = min(int(np.searchsorted(tg, t_dev[j] + n_periods * wave.period - 1e-9)), tg.size - 1)
            t_end = float(tg[k])
            da, dphi = gauge_errors(tg, eta[:, j], tar[:, j], wave.omega, wave.period, t_start=t_dev[j], t_end=t_end)
            window = window_whole_periods(tg, t_dev[j], t_end, wave.period)   # NaN skipped, as the fit does
            level = np.nanmean(eta[window, j]) - np.nanmean(tar[window, j])
            by_x[f] = {"x": case["x_gauges"][j], "amp_err": da, "phase_deg": dphi, "level_mm": 1e3 * float(level),
                       "window_s": [float(tg[window][0]), t_end]}
        row.update({key: by_x[0.5][key] for key in ("amp_err", "phase_deg", "level_mm")})
        row.update({"amp_err_0.25L": by_x[0.25]["amp_err"], "amp_err_1L": by_x[1.0]["amp_err"], "gauges": by_x})
    return row


def inlet_cases(tmp: Path, quick: bool, khs: list[float] | None = None, sets: list[str] | None = None) -> list[dict]:
    """Inlet UW (analytic source, dp 0.04, coefh 1.5, mDBC, laminar viscosity) from shallow (kh 0.5) to deep
    (kh pi) water at 30 % and 90 % of the breaking height: stable, or a stop naming the
    criterion; the first-harmonic amplitude and phase error at 0.5 L over two developed
    periods (``coupler.report.developed_start``) against the raschii target, and the
    amplitude error at 0.25 L and 1.0 L over their own two developed periods
    (:func:`_inlet_measure`). Stokes 5th order where kh >= 0.8, Fenton stream function below
    (Stokes is outside its validity there). The depth shrinks with kh so every tank holds
    1.5 L of fluid ahead of a 1.5 L damping zone at the rate that reflects least by linear
    theory (``sph.damping_reflection.best_strength``: |R| under 0.2 %; until session 41 the
    zone was 0.5 L at 10 1/s, which reflects 17 / 11 / 4 % at kh 0.5 / 1.2 / pi, and its
    reflection was inside the 2-period window at 0.5 L). ``sets``: ``--set KEY=VALUE``
    overrides passed to every run (``sph.refill=true``, say). Each row counts the buffer
    spacing's separations and the buffer's particles at the start and at their fewest over
    the developed periods (sph_diagnostics.nc): without ``sph.refill`` an inlet can drain."""
    rows = []
    for kh, frac in [(kh, frac) for kh in (khs or ([0.5, 1.2, math.pi] if not quick else [1.2]))
                     for frac in ([0.3, 0.9] if not quick else [0.3])]:
        case = _inlet_case(kh, frac, quick)
        out = tmp / f"inlet_kh{kh:.2f}_{frac}"
        extra = [a for kv in (sets or []) for a in ("--set", kv)]
        r = run_cli(["run", _scene_beside(case["data"], out), "--out", str(out), "--quiet"] + extra)
        row = {"case": "inlet uw", "kh": kh, "depth": case["depth"], "H/H_break": frac,
               "ak": case["wave"].k * case["wave"].height / 2,
               "damping_rate": round(case["rate"], 3), "damping_R": case["reflection"],
               "rc": r["rc"], "message": _stop_message(r), "wall_s": r["wall_s"], "sets": list(sets or []),
               "outputs": str(out)}
        row.update(_inlet_measure(out, case, r["rc"]))
        rows.append(row)
        print(f"inlet kh {kh:.2f} H/H_break {frac}: rc {r['rc']}, amplitude {row.get('amp_err', float('nan')):+.3%}, "
              f"phase {row.get('phase_deg', float('nan')):+.1f} deg, {r['wall_s']:.0f} s", flush=True)
    return rows


def _differing_keys(a: dict, b: dict) -> list[str]:
    """SECTION.KEY where two resolved scenes (``Scene.to_dict``) differ."""
    out = []
    for sec in sorted(set(a) | set(b)):
        x, y = a.get(sec), b.get(sec)
        if isinstance(x, dict) and isinstance(y, dict):
            out += [f"{sec}.{k}" for k in sorted(set(x) | set(y)) if x.get(k) != y.get(k)]
        elif x != y:
            out.append(sec)
    return out


def reanalyse_inlet(rows: list[dict], tmp: Path, quick: bool) -> list[dict]:
    """Measure the inlet rows of an earlier run again from its outputs in ``tmp`` (the
    folder that run printed; it keeps ``inlet_kh*_*``), with this script's
    :func:`_inlet_measure`: the exit code, message and wall time stay the run's. A row
    whose outputs are gone, or whose scene differs from the one this script builds, is
    an error, not a silent skip: the scene stored in the outputs must be the one this script
    builds with the row's overrides."""
    import json

    import xarray as xr

    from coupler.scene import apply_overrides, scene_from_dict

    new = []
    for row in rows:
        if row.get("case") != "inlet uw":
            new.append(row)
            continue
        kh, frac = row["kh"], row["H/H_break"]
        case = _inlet_case(kh, frac, quick)
        out = tmp / f"inlet_kh{kh:.2f}_{frac}"
        # the scene as the run loaded it: its file is named after the folder, and so is the scene
        expected = json.loads(scene_from_dict(apply_overrides(case["data"], row.get("sets", [])),
                                              name=out.name).to_json())
        diag = out / "sph_diagnostics.nc"
        if not diag.exists():
            raise SystemExit(f"--reanalyse {tmp}: no {diag.relative_to(tmp)} (kh {kh:.2f}, H/H_break {frac})")
        with xr.open_dataset(diag, engine="h5netcdf") as ds:
            differ = _differing_keys(expected, json.loads(ds.attrs["scene"]))
        if differ:
            raise SystemExit(f"--reanalyse {tmp}: the run in {out.name} is not this script's scene for kh {kh:.2f}, "
                             f"H/H_break {frac} with --set {row.get('sets', [])}: {', '.join(differ[:4])} differ")
        keep = {key: v for key, v in row.items() if key not in ("separations", "mass_change", "buffer_start",
                                                               "buffer_min_developed", "amp_err", "phase_deg",
                                                               "level_mm", "amp_err_0.25L", "amp_err_1L", "gauges")}
        keep.update(_inlet_measure(out, case, row["rc"]))
        keep["outputs"] = str(out)
        new.append(keep)
    return new


def _key_value(text: str) -> str:
    """argparse type for --set: KEY=VALUE with a non-empty key."""
    if "=" not in text or not text.split("=", 1)[0].strip():
        raise argparse.ArgumentTypeError(f"--set {text!r}: expected KEY=VALUE, e.g. sph.refill=true")
    return text


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--part", default="all", choices=("farfield", "sph", "inlet", "all"))
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--kh", nargs="+", choices=("0.5", "1.2", "pi"),
                    help="the inlet cases' kh values (default all three; --quick: 1.2)")
    ap.add_argument("--set", dest="sets", action="append", default=[], metavar="KEY=VALUE", type=_key_value,
                    help="a scene override for the inlet cases (repeatable); the JSON then goes to "
                         "stability_inlet[_kh-KH]_set_KEY-VALUE.json (sph.refill=true: _set_refill-true), "
                         "beside the default cases' file")
    ap.add_argument("--reanalyse", metavar="DIR", type=Path,
                    help="--part inlet only: measure the inlet rows of the JSON file these flags name again, "
                         "from the outputs of that run in DIR (the wc_stability_* folder it ran in); "
                         "the exit codes and wall times stay the run's")
    args = ap.parse_args(argv)
    khs = [math.pi if k == "pi" else float(k) for k in args.kh] if args.kh else None
    # the overrides in the name, so runs with different ones keep their own files
    slug = "_".join(key.split(".")[-1] + "-" + value for key, _, value in (kv.partition("=") for kv in args.sets))
    name = ("stability_" + args.part + ("_quick" if args.quick else "")
            + (f"_kh-{'-'.join(args.kh)}" if args.kh else "") + (f"_set_{slug}" if args.sets else ""))
    if args.reanalyse is not None:
        import json

        from _common import RESULTS

        if args.part != "inlet":
            ap.error(f"--reanalyse needs --part inlet, got --part {args.part}")
        if not args.reanalyse.is_dir():
            ap.error(f"--reanalyse {args.reanalyse}: no such folder")
        path = RESULTS / f"{name}.json"
        if not path.exists():
            ap.error(f"--reanalyse: {path} does not exist (the flags name the JSON file to measure again)")
        old = json.loads(path.read_text())
        rows = reanalyse_inlet(old["rows"], args.reanalyse, args.quick)
        payload = {"rows": rows, "sets": old.get("sets", []), "run_machine": old.get("run_machine") or old.get("machine"),
                   "reanalysed_from": str(args.reanalyse)}
        _print_rows(rows)
        print(f"wrote {write_json(name, payload)}")
        return 0
    tmp = Path(tempfile.mkdtemp(prefix="wc_stability_"))
    rows = []
    if args.part in ("farfield", "all"):
        rows += farfield_cases(tmp, args.quick)
    if args.part in ("sph", "all"):
        rows += sph_cases(tmp, args.quick)
    if args.part in ("inlet", "all"):
        rows += inlet_cases(tmp, args.quick, khs, args.sets)
    _print_rows(rows)
    print(f"wrote {write_json(name, {'rows': rows, 'sets': args.sets})}")
    return 0


def _print_rows(rows: list[dict]) -> None:
    cols = [("case", "{}"), ("H/H_break", "{:.2f}"), ("ak", "{:.3f}"), ("smoothing", "{}"), ("courant", "{}"),
            ("cfl", "{}"), ("kh", "{:.2f}"), ("rc", "{}"), ("max_err/H", "{:.4f}"), ("max_u/sqrt(gh)", "{:.4f}"),
            ("amp_err_0.25L", "{:+.3f}"), ("amp_err", "{:+.3f}"), ("amp_err_1L", "{:+.3f}"), ("phase_deg", "{:+.1f}"), ("level_mm", "{:+.1f}"), ("mass_change", "{:+.3f}"),
            ("damping_R", "{:.4f}"), ("separations", "{}"),
            ("buffer_start", "{}"), ("buffer_min_developed", "{}"), ("wall_s", "{:.1f}")]
    print_table(rows, cols)
    for r in rows:
        if r.get("message"):
            print(f"  {r['case']}: {r['message']}")


if __name__ == "__main__":
    sys.exit(main())
