"""The Dingemans (1994) bar, model against measurement window by window.

``tests/potential_flow/test_dingemans.py`` compares harmonic amplitudes over the last 10
periods of each series. This script asks whether that window is the steady state of the wave
the model simulates. It runs ``configs/dingemans_bar.toml`` (as the test does, dt a whole
fraction of T) and fits the first harmonic over sliding two-period windows (one period
apart) of both series. The data's time origin is not the model's, so the model's window is
moved by an offset: the median, over the six gauges, of the delay between the two series'
half-rise times (when the envelope, a one-period fit, first reaches half its largest
value). The script prints:

* per window, the model / measured first-harmonic ratio at each gauge;
* per window, the free-wave energy flux sum_n g a_n^2 c_g(n omega) / 2 (harmonics 1-5, linear
  c_g at the flat 0.8 m depth, where gauges 1, 2 and 6 stand) at gauge 6 over gauge 1, measured
  and modelled;
* the onset per gauge: the first window after the one-period envelope reached half its largest
  value from which the ratio stays more than ``--band`` (3 %) off its value in the first
  window after that arrival (a change in one series that the other does not share).

A wave travelling upstream that enters the data but not the model (a reflection from the
flume's far end, which the model absorbs) shows as onsets in downstream-to-upstream order,
spaced by the group-velocity travel time between gauges. Writes
``benchmarks/results/dingemans_windows.json``.

    .venv/bin/python benchmarks/dingemans_windows.py [--set KEY=VALUE ...] [--band 0.03]
"""
from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

from benchmarks._common import print_table, write_json  # noqa: E402

SCENE = ROOT / "configs" / "dingemans_bar.toml"
DATA = ROOT / "tests" / "data" / "dingemans1994_gauges.csv"
FLAT_DEPTH = 0.8     # m, the flume's depth before and after the bar
MEAN_LEVEL = 0.8     # m, the data's still-water reading (tests/data/README.md)


def run_model(scene):
    """(t, eta[time, gauge], period, gauge x in the experiment's frame) of the scene's far field."""
    from potential_flow.model import PotentialFlowModel

    m = PotentialFlowModel.from_scene(scene)
    period = scene.wave.period
    m.dt = period / int(round(period / m.dt))
    xg = np.array(scene.gauges.x)
    series = []
    m.run(scene.run.duration, callback=lambda model: series.append((model.time, model.eta_at(xg))))
    return np.array([t for t, _ in series]), np.array([e for _, e in series]), period, xg


def amplitudes(t, y, t0: float, width: float, omega: float, n: int = 5) -> np.ndarray:
    from coupler.analysis import harmonic_fit

    sel = (t >= t0) & (t < t0 + width)
    return harmonic_fit(t[sel], y[sel], omega, n)[1]


def half_rise(t, y, period: float, omega: float) -> float:
    """First time the one-period first-harmonic envelope reaches half its largest value."""
    centres = np.arange(t[0] + period / 2, t[-1] - period / 2, period / 20)
    env = np.array([amplitudes(t, y, c - period / 2, period, omega, 1)[0] for c in centres])
    return float(centres[np.argmax(env >= 0.5 * env.max())])


def flux(a: np.ndarray, omega: float, g: float = 9.81) -> float:
    """Free-wave energy flux / rho of harmonics with amplitudes a (linear c_g at FLAT_DEPTH)."""
    from potential_flow.waves import airy_wavelength, linear_group_velocity

    total = 0.0
    for n, an in enumerate(a, start=1):
        k = 2 * math.pi / airy_wavelength(FLAT_DEPTH, 2 * math.pi / (n * omega), g)
        total += 0.5 * g * an ** 2 * linear_group_velocity(n * omega / k, k * FLAT_DEPTH)
    return total


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument("--band", type=float, default=0.03)
    args = ap.parse_args()
    if not 0 < args.band < 1:
        ap.error(f"--band {args.band}: allowed is a fraction between 0 and 1")
    from coupler.scene import load_scene
    from coupler.schema import SceneError

    try:
        scene = load_scene(SCENE, args.overrides)
    except SceneError as exc:
        ap.error(f"--set: {exc}")
    tm, em, period, _ = run_model(scene)
    omega = 2 * math.pi / period
    d = np.loadtxt(DATA, delimiter=",", skiprows=1)
    td, ed = d[:, 0], d[:, 1:] - MEAN_LEVEL
    ngauge = ed.shape[1]
    rises = [(half_rise(tm, em[:, j], period, omega), half_rise(td, ed[:, j], period, omega)) for j in range(ngauge)]
    offset = float(np.median([r_d - r_m for r_m, r_d in rises]))
    width = 2 * period
    starts = np.arange(td[0], min(td[-1], tm[-1] + offset) - width + 1e-9, period)
    rows = []
    for t0 in starts:
        if t0 - offset < tm[0]:
            continue
        am = [amplitudes(tm, em[:, j], t0 - offset, width, omega) for j in range(ngauge)]
        ad = [amplitudes(td, ed[:, j], t0, width, omega) for j in range(ngauge)]
        row = {"data_window_s": float(t0)}
        for j in range(ngauge):
            row[f"g{j + 1}"] = float(am[j][0] / ad[j][0])
        row["flux61_data"] = flux(ad[-1], omega) / flux(ad[0], omega)
        row["flux61_model"] = flux(am[-1], omega) / flux(am[0], omega)
        rows.append(row)
    onsets = []
    for j in range(ngauge):
        arrived = [r for r in rows if r["data_window_s"] >= rises[j][1]]
        if not arrived:
            onsets.append(None)
            continue
        ref = arrived[0][f"g{j + 1}"]
        off = [abs(r[f"g{j + 1}"] / ref - 1) > args.band for r in arrived]
        onset = next((arrived[i]["data_window_s"] for i in range(len(off)) if all(off[i:])), None)
        onsets.append(onset)
    print(f"time offset data - model: {offset:.2f} s (half-rise delays "
          + ", ".join(f"{r_d - r_m:.2f}" for r_m, r_d in rises) + " s)")
    print_table(rows, [("data_window_s", "{:.1f}")] + [(f"g{j + 1}", "{:.3f}") for j in range(ngauge)]
                + [("flux61_data", "{:.3f}"), ("flux61_model", "{:.3f}")])
    print("onset of a lasting change (> {:.0f} % from the first window after arrival), data time: ".format(
        100 * args.band) + ", ".join(f"g{j + 1} {'-' if o is None else f'{o:.1f} s'}" for j, o in enumerate(onsets)))
    path = write_json("dingemans_windows", {"overrides": args.overrides, "band": args.band, "offset_s": offset,
                                            "half_rise_s": rises, "window_s": width, "rows": rows,
                                            "onset_s": onsets})
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
