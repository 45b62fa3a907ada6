"""The ``[sph]`` section of a scene: the SPH subdomain's settings.

SPH frame: x to the right with the left tank wall (or the inlet interface x0) at
x = 0, z upward with the bed at z = 0. Wave quantities (z above still water) are
obtained by z_wave = z - water_depth.
"""
from __future__ import annotations

import math

from dataclasses import dataclass

from coupler.schema import Section, SceneError, option


@dataclass(frozen=True)
class SPHSection(Section):
    dp: float = option(0.02, ge=1e-6, units="m",
                       doc="initial particle spacing; whole layers of it fill water_depth (or the column)")
    coefh: float = option(1.0, ge=0.5, le=3.0, doc="h = coefh * sqrt(dim) * dp")
    coefsound: float = option(20.0, ge=1.0, le=1000.0, doc="c0 = coefsound * sqrt(g * h_swl)")
    cfl: float = option(0.2, ge=1e-4, le=1.0, doc="CFL number of the variable time step")
    kernel: str = option("wendland", choices=("wendland", "cubic"), doc="smoothing kernel")
    viscosity: str = option("artificial", choices=("artificial", "laminar"), doc="viscosity model")
    alpha: float = option(0.01, ge=0.0, le=1.0, doc="artificial viscosity coefficient")
    nu: float = option(1e-6, ge=0.0, units="m2 s-1", doc="kinematic viscosity (laminar)")
    density_diffusion: float = option(0.1, ge=0.0, le=1.0, doc="delta-SPH coefficient (0 = off)")
    diffusion_scheme: str = option("fourtakas", choices=("fourtakas", "molteni"),
                                   doc="Fourtakas et al. 2019 (hydrostatic-corrected) or Molteni-Colagrossi")
    integrator: str = option("symplectic", choices=("verlet", "symplectic"), doc="time integrator")
    verlet_steps: int = option(40, ge=1, doc="Verlet: an Euler step every N steps")
    boundary: str = option("dbc", choices=("dbc", "mdbc"), doc="boundary particles: DBC or modified DBC")
    boundary_layers: int = option(0, ge=0, le=100_000, doc="layers of boundary particles (0 = enough for 2h)")
    mdbc_corrector: bool = option(False, doc="mDBC: also refresh the boundary density before the "
                                           "symplectic corrector's interaction (DualSPHysics' "
                                           "MdbcCorrector, default off there too: the corrector then "
                                           "uses the density found at t^n; measured 9.6 % less wall time on "
                                           "stokes2_intermediate at dp 0.04)")
    rho0: float = option(1000.0, gt=0.0, units="kg m-3", doc="reference density")
    gamma: float = option(7.0, ge=1.0, le=20.0,
                          doc="Tait exponent (7 for water, Monaghan 1994); the step is set by c0, while the "
                              "local sound speed c0 (rho/rho0)^((gamma-1)/2) at a 5 % compression is 1.16 c0 "
                              "at 7 and 1.59 c0 at 20")
    gravity: float = option(9.81, ge=1e-3, le=100.0, units="m s-2", doc="gravitational acceleration")
    tank_length: float = option(1.0, gt=0.0, le=1e4, units="m", doc="tank length (x from 0)")
    tank_height: float = option(1.5, gt=0.0, le=1e4, units="m", doc="tank wall height (z from the bed)")
    water_depth: float = option(1.0, gt=0.0, le=1e4, units="m", doc="still-water depth of the fluid layer")
    column_width: float | None = option(None, gt=0.0, units="m",
                                        doc="dam break: a column this wide at the left wall instead of a layer")
    column_height: float | None = option(None, gt=0.0, units="m", doc="dam break: column height")
    damping_length: float = option(0.0, ge=0.0, units="m", doc="damping zone at the downstream end (0 = off); with "
                                   "inlet = 'inout_u_plus' an outlet buffer takes its place and the fluid ends at "
                                   "tank_length - max(damping_length, buffer width)")
    damping_shape: str = option("quadratic", choices=("linear", "quadratic", "cosine"),
                                doc="velocity reduction profile across the damping zone")
    damping_strength: float = option(10.0, gt=0.0, units="s-1", doc="damping rate at the end of the zone "
                                      "(DualSPHysics' default; wavecouple check prints the zone's "
                                      "reflection and, above 2 %, the rate that reflects least)")
    inlet: str = option("none", choices=("none", "uw", "u", "inout_u_plus"),
                        doc="wave inlet at the upstream end")
    buffer_width: float | None = option(None, gt=0.0, le=1e4, units="m",
                                        doc="inlet buffer width W (default: kernel support + dp)")
    dummy_fill: str = option("surface", choices=("surface", "extrapolate", "none"),
                             doc="Inlet UW: values at interface nodes above the free surface")
    refill: bool = option(False, doc="Inlet UW: create a buffer particle where a gap opens at the left edge")
    buffer_min_spacing: float = option(0.0, ge=0.0, le=0.9,
                                       doc="Inlet UW: a buffer particle closer than this many dp to another "
                                           "fluid or buffer particle is moved apart (buffer particles feel "
                                           "no force; 0 = off, the paper's buffer; 0.5 kept a wave reflected "
                                           "back to the inlet stable but cost steep waves about 4 points of "
                                           "height at 90 % of breaking: docs/stability.md)")
    buffer_density: str = option("extrapolated", choices=("extrapolated", "mirrored", "wave_gradient"),
                                 doc="buffer density from the ghost node across x0: 'extrapolated' "
                                     "rho_g + (r - r_g) . grad rho_g (Tafuni et al. 2018, DualSPHysics), "
                                     "'mirrored' rho_g alone (the mirror image, no gradient term), "
                                     "'wave_gradient' (Inlet UW) p(rho_g) plus the pressure difference "
                                     "the imposed kinematics need, -rho (x - x_g) Du/Dt (Euler)")
    time_interpolation: str = option("linear", choices=("linear", "hermite"),
                                     doc="interpolation between kinematics frames")
    ramp_periods: float = option(2.0, ge=0.0, doc="analytic inlet source: wave ramped up over this many periods")
    analytic_frame: str = option("zero_current", choices=("zero_current", "zero_mass_flux"),
                                 doc="analytic inlet source: raschii's wave as it is (zero Eulerian mean "
                                     "current, the paper's set-up; its Stokes drift carries mass into the "
                                     "closed SPH tank) or the closed flume's zero-mass-flux wave of the same "
                                     "period (return current U = -M/h, no net inflow; a far-field source "
                                     "always delivers this one)")
    gauge_offset: float = option(3.0, gt=0.0, doc="InOut U+: eta_SPH gauge this many dp inside the fluid")
    rho_min: float = option(700.0, gt=0.0, units="kg m-3", doc="guard: lowest allowed density")
    rho_max: float = option(1300.0, gt=0.0, units="kg m-3", doc="guard: highest allowed density")
    max_excluded_fraction: float = option(0.01, ge=0.0, le=1.0,
                                          doc="guard: stop when more than this fraction is excluded")
    max_mach: float = option(0.3, gt=0.0, le=1.0,
                             doc="guard: stop when a fluid speed exceeds max_mach * c0 (weak "
                                 "compressibility needs Ma << 1; density errors grow like Ma^2)")
    max_energy_growth: float = option(0.02, ge=0.0,
                                      doc="guard, closed tanks (no inlet): stop when kinetic plus "
                                          "potential energy exceeds its initial value by this fraction "
                                          "of M g h_swl (0: off)")
    gauges: tuple[float, ...] = option((), doc="free-surface gauges, x in the SPH frame", units="m")
    probes: tuple[tuple[float, ...], ...] = option((), doc="velocity probes, [[x, z], ...]", units="m")
    track_ids: tuple[int, ...] = option((), doc="particle ids (idp) whose paths and velocities are written "
                                                "to tracks.nc (0 <= id < the particles the scene builds)")
    output_interval: float | None = option(None, ge=1e-6, units="s",
                                           doc="particle snapshot interval (default run.output_interval)")
    float32: bool = option(False, doc="float32 interaction arithmetic (faster, ~mm differences)")

    def validate(self, name: str) -> None:
        if self.buffer_density == "wave_gradient" and self.inlet != "uw":
            raise SceneError(f"{name}.buffer_density", self.buffer_density,
                             f"'extrapolated' or 'mirrored' with sph.inlet = {self.inlet!r} "
                             "('wave_gradient' needs Inlet UW's imposed u and w)")
        if self.rho_min >= self.rho0 or self.rho_max <= self.rho0:
            raise SceneError(f"{name}.rho_min", (self.rho_min, self.rho_max),
                             f"rho_min < rho0 = {self.rho0} < rho_max")
        if (self.column_width is None) != (self.column_height is None):
            raise SceneError(f"{name}.column_width", self.column_width,
                             "column_width and column_height given together")
        if self.tank_length < 4 * self.dp:
            raise SceneError(f"{name}.tank_length", self.tank_length,
                             f"at least 4 dp = {4 * self.dp:g} m (dp = {self.dp:g} m)")
        for i, p in enumerate(self.probes):
            if len(p) != 2:
                raise SceneError(f"{name}.probes[{i}]", list(p), "a pair [x, z]")
            if not (0.0 <= p[0] <= self.tank_length and 0.0 <= p[1] <= self.tank_height):
                raise SceneError(f"{name}.probes[{i}]", list(p),
                                 f"inside the tank, 0 <= x <= {self.tank_length:g} m and "
                                 f"0 <= z <= {self.tank_height:g} m (z above the bed)")
        if self.column_width is not None:
            if self.column_width > self.tank_length:
                raise SceneError(f"{name}.column_width", self.column_width,
                                 f"at most tank_length = {self.tank_length}")
            if self.column_height > self.tank_height:
                raise SceneError(f"{name}.column_height", self.column_height,
                                 f"at most tank_height = {self.tank_height}")
        elif self.water_depth > self.tank_height:
            raise SceneError(f"{name}.water_depth", self.water_depth,
                             f"at most tank_height = {self.tank_height}")
        if self.dp > 0.25 * self.water_depth:
            raise SceneError(f"{name}.dp", self.dp,
                             f"at most a quarter of the water depth ({0.25 * self.water_depth:g} m)")
        filled = ((("column_width", self.column_width), ("column_height", self.column_height))
                  if self.column_width is not None else (("water_depth", self.water_depth),))
        for key, extent in filled:
            # the fluid fills whole layers dp thick (geometry.lattice_box): 1.0 m at dp 0.08 stood
            # at 0.96 m, a still-water level 4 cm below the far field's, silently (session-35 review)
            layers = extent / self.dp
            if abs(layers - round(layers)) > 0.01:
                lo, hi = max(math.floor(layers), 1), math.ceil(layers)
                raise SceneError(f"{name}.dp", self.dp,
                                 f"a divisor of {name}.{key} = {extent:g} m: the fluid fills whole layers dp "
                                 f"thick, so {layers:.4g} layers would make it {round(layers) * self.dp:.4g} m; "
                                 f"e.g. {extent / hi:.6g} or {extent / lo:.6g} m")
        for i, pid in enumerate(self.track_ids):
            if pid < 0:   # the upper bound, the particles the scene builds: track_id_error
                raise SceneError(f"{name}.track_ids[{i}]", pid, "a particle id >= 0 (ids count from 0)")
        for i, x in enumerate(self.gauges):
            if not (0.0 <= x <= self.tank_length):
                raise SceneError(f"{name}.gauges[{i}]", x, f"inside the tank, 0 <= x <= {self.tank_length}")

    @property
    def h(self) -> float:
        """Smoothing length h = coefh * sqrt(2) * dp (2D)."""
        return self.coefh * 2 ** 0.5 * self.dp

    @property
    def support(self) -> float:
        """Kernel support radius 2h."""
        return 2.0 * self.h

    @property
    def resolved_buffer_width(self) -> float:
        return self.buffer_width if self.buffer_width is not None else self.support + self.dp


def track_id_error(ids, n_built: int) -> SceneError | None:
    """The refusal of the first of ``ids`` that names no particle of a scene that builds
    ``n_built`` (ids 0 .. n_built - 1), or None. The CLI calls it before any work with the
    count :func:`coupler.cost.sph_particle_counts` predicts; the model again as built."""
    for i, pid in enumerate(ids):
        if not 0 <= pid < n_built:
            return SceneError(f"sph.track_ids[{i}]", pid,
                              f"a particle id 0 <= id < {n_built}: this scene builds {n_built} particles, "
                              f"ids 0 to {n_built - 1} (particles an inlet creates during the run get "
                              "later ids, not known in advance)")
    return None
