"""The ``[farfield]`` section of a scene: the potential-flow solver's settings."""
from __future__ import annotations

from dataclasses import dataclass

from coupler.schema import Section, SceneError, option


@dataclass(frozen=True)
class FarfieldSection(Section):
    points_per_wavelength: float = option(16.0, ge=6.0, le=1e4, doc="grid points per target wavelength (dx = L / ppw)")
    order: int = option(6, choices=(2, 4, 6, 8), doc="finite-difference order in x and sigma")
    nz: int = option(9, ge=3, le=65, doc="vertical sigma nodes, surface included")
    courant: float = option(0.5, ge=1e-6, le=10.0, doc="Cr = c dt / dx on the linear phase speed")
    dt: float | None = option(None, ge=1e-6, units="s", doc="fixed time step; overrides courant")
    clustering: str = option("cosine", choices=("cosine", "sine", "uniform"),
                             doc="vertical node distribution (cosine clusters toward the surface)")
    x_derivatives: str = option("fd", choices=("fd", "spectral"),
                                doc="finite differences, or Fourier (periodic domains only)")
    spectral_filter: float = option(0.0, ge=0.0, doc="Fourier x-derivatives only: strength alpha of the "
                                    "exponential filter exp(-alpha (k/k_Nyquist)^36) applied to eta and "
                                    "phi_s after every step against the aliasing instability of the top "
                                    "modes; 0 = off, 36 = Hou & Li (2007)")
    solver: str = option("gmres", choices=("gmres", "direct"),
                         doc="preconditioned GMRES, or a sparse direct solve")
    rtol: float = option(1e-8, gt=0.0, lt=1.0, doc="GMRES relative tolerance (preconditioned residual)")
    atol: float = option(1e-6, ge=0.0, doc="GMRES absolute tolerance")
    boundary: str = option("relaxation", choices=("relaxation", "periodic", "walls"),
                           doc="relaxation zones at both ends, periodic, or plain reflective walls")
    length: float | None = option(None, gt=0.0, le=1e6, units="m",
                                  doc="domain length; default sized from the zones, gauges and SPH inlet")
    generation_zone: float | None = option(None, ge=0.0, units="m",
                                           doc="length of the generation zone at x = 0 (default 2 L)")
    absorption_zone: float | None = option(None, ge=0.0, units="m",
                                           doc="length of the absorption zone at the far end (default 2 L)")
    ramp_periods: float = option(2.0, ge=0.0, doc="generation ramped up over this many periods")
    initial: str = option("rest", choices=("rest", "wave"),
                          doc="start from rest, or from the target wave (periodic domains)")
    smoothing_window: int = option(0, ge=0, doc="Savitzky-Golay window (odd, >= 5), 0 = off")
    smoothing_order: int = option(4, ge=1, doc="Savitzky-Golay polynomial order")
    smoothing_every: int = option(10, ge=1, doc="apply the smoothing every N steps")
    breaking_filter: bool = option(False, doc="locally smooth where breaking is detected instead of stopping")
    breaking_acceleration: float = option(0.5, gt=0.0, doc="breaking when the downward Lagrangian "
                                          "acceleration exceeds this fraction of g")

    return_current: str = option("ramped", choices=("ramped", "imposed"),
                                 doc="relaxation domains: the target's return current (zero-mass-flux "
                                 "frame) is ramped in with the wave, or imposed everywhere from t = 0 "
                                 "(then only the wave is ramped; avoids a start-up seiche)")

    generation_weight: str = option("jacobsen", choices=("jacobsen", "cubic", "oceanwave3d"),
                                    doc="generation-zone blend: Jacobsen et al. (2012) exponential, "
                                    "the clamped cubic 3s^2 - 2s^3 (OceanWave3D's type 10), or "
                                    "OceanWave3D's mirrored exponential (type 11)")
    relaxation_steps_per_period: float = option(32.0, ge=0.0,
                                                doc="relaxation zones: the weights Gamma(x) blend as given at "
                                                "this many steps per wave period (16 ppw at Courant 0.5); at "
                                                "another dt each blend uses Gamma^(N dt / T), so what the "
                                                "zones absorb does not depend on the time step (0: Gamma "
                                                "per blend at any dt, as OceanWave3D, whose zones stiffen "
                                                "and reflect more as dt shrinks)")
    absorption_current: str = option("wave", choices=("wave", "uniform"),
                                     doc="relaxation domains: mean current in the absorption zone, the "
                                     "return current of the wave left there (zero mean flux, default) "
                                     "or the target's uniform current up to the end wall (a mass "
                                     "source that drives a through-flow; potential_flow.relaxation)")

    long_wave_absorption: bool = option(False, doc="relaxation domains: each zone also relaxes toward the "
                                        "long wave leaving through it (one-period means of eta and of the "
                                        "volume flux at its edge, split by shallow-water theory), so that "
                                        "start-up set-down and seiches leave instead of reflecting "
                                        "(potential_flow.long_wave)")

    def validate(self, name: str) -> None:
        if self.smoothing_window:
            if self.smoothing_window < 5 or self.smoothing_window % 2 == 0:
                raise SceneError(f"{name}.smoothing_window", self.smoothing_window,
                                 "0 (off) or an odd integer >= 5")
            if self.smoothing_order >= self.smoothing_window:
                raise SceneError(f"{name}.smoothing_order", self.smoothing_order,
                                 f"an integer below smoothing_window = {self.smoothing_window}")
        if self.spectral_filter and self.x_derivatives != "spectral":
            raise SceneError(f"{name}.spectral_filter", self.spectral_filter,
                             "0 unless farfield.x_derivatives = 'spectral'")
        if self.x_derivatives == "spectral" and self.boundary != "periodic":
            raise SceneError(f"{name}.x_derivatives", self.x_derivatives,
                             "'spectral' only with farfield.boundary = 'periodic'; use 'fd'")
        if self.long_wave_absorption and self.return_current == "imposed":
            raise SceneError(f"{name}.long_wave_absorption", self.long_wave_absorption,
                             "false with farfield.return_current = 'imposed' (the imposed current's flux "
                             "would read as a long wave at the zones' edges); use return_current = 'ramped'")
        if self.initial == "wave" and self.boundary != "periodic":
            raise SceneError(f"{name}.initial", self.initial,
                             "'wave' only with farfield.boundary = 'periodic'; use 'rest'")
