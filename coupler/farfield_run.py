"""A standalone far-field run: the potential-flow model, its outputs and its schedules.

Outputs (all CF-annotated, resolved scene in the global attributes):
``farfield.nc`` eta(time, x), phi_s(time, x), h(x); ``gauges.nc`` eta(time, gauge)
with x(gauge) and eta_target(time, gauge) on flat beds; ``kinematics.nc``
eta(time, x), u(time, z, x), w(time, z, x) (CF's T, Z, Y, X order), u_surf(time, x), w_surf(time, x) on
the chosen columns and levels (NaN above the surface; the layout that
``coupler.sources.FileSource`` reads); ``diagnostics.nc`` volume, energy,
iterations, residual, dt.
"""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from coupler.output import TimeSeriesFile
from coupler.output.conventions import FARFIELD, FARFIELD_GAUGES
from coupler.schedules import TimeInterval, step_toward
from coupler.simulation import ModelDriver


class FarfieldDriver(ModelDriver):
    """Adapts a :class:`potential_flow.model.PotentialFlowModel` to the simulation loop."""

    def advance(self, dt_max: float) -> float:
        dt = step_toward(self.model.dt, dt_max)
        _injected_fault(self.model.iteration)
        self.model.time_step(dt)
        return dt

    def final_summary(self, wall: float, steps: int) -> str:
        pts = self.model.grid.nx * self.model.grid.nz
        rate = pts * steps / wall if wall > 0 else float("nan")
        return (f"far field: {self.model.grid.nx} x {self.model.grid.nz} nodes, {steps} steps, "
                f"wall {wall:.2f} s, {rate:.3g} grid-point-steps/s")

    def write_run_info(self, path: Path, sim, scene_hash: str) -> None:
        """run_info.json of a far-field run alone (what ``wavecouple report`` reads): grid, steps,
        wall time (the time loop, outputs included), grid-point-steps/s, mean GMRES iterations."""
        from coupler import run_status

        m = self.model
        pts = m.grid.nx * m.grid.nz
        info = {"nx": int(m.grid.nx), "nz": int(m.grid.nz), "steps": int(sim.steps),
                "wall_time_s": sim.wall_time,
                "grid_point_steps_per_s": pts * sim.steps / sim.wall_time if sim.wall_time else None,
                "mean_gmres_iterations": m.solver.total_iterations / max(m.solver.solves, 1),
                "scene_sha256": scene_hash}
        run_status.record(path.parent, info)


def _injected_fault(iteration: int) -> None:
    """Fault injection for the fault-handling tests: WAVECOUPLE_INJECT_FAULT=farfield_step:N."""
    spec = os.environ.get("WAVECOUPLE_INJECT_FAULT", "")
    if spec.startswith("farfield_step:") and iteration == int(spec.split(":")[1]):
        raise RuntimeError(f"injected far-field fault at step {iteration}")


def kinematics_columns(scene) -> tuple[np.ndarray, np.ndarray]:
    """Columns (far-field x) and levels (z above SWL) written to kinematics.nc."""
    k = scene.kinematics
    lay = scene.farfield_layout()
    depth = scene.wave.depth
    crest = scene.wave.height
    grid = None
    if scene.sph is not None and lay["inlet_x"] is not None:
        from coupler.coupled import interface_grid_for

        grid = interface_grid_for(scene)   # already in the far-field frame
    if k is not None and k.x:
        xs = np.asarray(k.x, float)
    elif grid is not None:
        xs = grid.x
    else:
        xs = np.asarray([], float)
    if k is not None and k.z:
        zs = np.asarray(k.z, float)
    elif grid is not None:
        zs = grid.z   # the in-process source's nodes: a file run replays its frames
    else:
        n = scene.coupling.interface_levels if scene.coupling is not None else 24
        zs = np.linspace(-depth, 1.5 * crest, n)
    return xs, zs


def farfield_outputs(driver: FarfieldDriver, scene, out: Path, interval: float):
    """Writers (schedule, f(model, t)) for the four far-field files, each record stamped ``t``."""
    m = driver.model
    attrs = scene.attrs()
    writers = []
    ff = TimeSeriesFile(out / "farfield.nc", coords={"x": m.x}, series={"eta": ("x",), "phi_s": ("x",)},
                        static={"h": (("x",), m.h)}, attrs=attrs, var_attrs=FARFIELD)
    writers.append((TimeInterval(interval), lambda mm, t: ff.append(t, eta=m.eta, phi_s=m.phi_s)))

    gx = np.asarray(scene.gauges.x if scene.gauges is not None else (), float)
    if gx.size:
        with_target = scene.bathymetry is None
        series = {"eta": ("gauge",)}
        if with_target:
            series["eta_target"] = ("gauge",)
        gf = TimeSeriesFile(out / "gauges.nc", coords={"gauge": np.arange(gx.size)}, series=series,
                            static={"x": (("gauge",), gx)}, attrs=attrs, var_attrs=FARFIELD_GAUGES)

        def write_gauges(mm, t):
            vals = {"eta": m.eta_at(gx)}
            if with_target:
                vals["eta_target"] = m.target.eta(gx, m.time)
            gf.append(t, **vals)

        writers.append((TimeInterval(interval), write_gauges))

    kx, kz = kinematics_columns(scene)
    if kx.size:
        kint = interval if scene.kinematics is None or scene.kinematics.interval is None else scene.kinematics.interval
        kf = TimeSeriesFile(out / "kinematics.nc", coords={"x": kx, "z": kz},
                            series={"eta": ("x",), "u": ("z", "x"), "w": ("z", "x"),
                                    "u_surf": ("x",), "w_surf": ("x",)}, attrs=attrs, var_attrs=FARFIELD)

        def write_kin(mm, t):
            frame = sample_frame(m, kx, kz)
            kf.append(t, **{**frame, "u": frame["u"].T, "w": frame["w"].T})

        writers.append((TimeInterval(kint), write_kin))

    df = TimeSeriesFile(out / "diagnostics.nc", coords={},
                        series={"volume": (), "energy": (), "iterations": (), "residual": (), "dt": ()},
                        attrs=attrs)

    def write_diag(mm, t):
        d = m.diagnostics()
        df.append(t, **{k: d.get(k, np.nan) for k in df.series})

    writers.append((TimeInterval(interval), write_diag))
    return writers


def sample_frame(model, xs: np.ndarray, zs: np.ndarray) -> dict:
    """eta, u, w (NaN above the surface), u_surf, w_surf of a far-field model on a grid."""
    eta = model.eta_at(xs)
    X, Z = np.meshgrid(xs, zs, indexing="ij")
    u, w = model.velocity_at(X.ravel(), Z.ravel())
    u = u.reshape(X.shape)
    w = w.reshape(X.shape)
    dry = Z > eta[:, None]
    u = np.where(dry, np.nan, u)
    w = np.where(dry, np.nan, w)
    us, ws = model.velocity_at(xs, eta)
    return dict(eta=eta, u=u, w=w, u_surf=us, w_surf=ws)
