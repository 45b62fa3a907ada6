"""Cross-section rules of a scene: combinations of keys, each valid alone, that cannot run
or would silently do something else than the scene says.

Each rule raises :class:`coupler.schema.SceneError` naming the key to change, its value and
what is allowed; :func:`check_combinations` runs them all (``coupler.scene`` calls it once
the sections have been validated one by one).
"""
from __future__ import annotations

import math

from coupler.schema import SceneError

#: fewest interface frames per wave period: linear interpolation in time between frames
#: dt apart loses up to 1 - cos(pi dt / T) ~ (pi dt / T)^2 / 2 of the amplitude, 7.6 % at T / 8
MIN_FRAMES_PER_PERIOD = 8
#: finest interface columns and levels, in particle spacings: the inlet samples the grid at
#: buffer particles dp apart, so a finer grid adds memory and work but no information
MIN_INTERFACE_SPACING_DP = 0.1
#: the far field's Courant limit (``farfield.courant``'s own range)
MAX_COURANT = 10.0
#: RK4's stability limit on the imaginary axis, |omega dt| <= 2 sqrt(2): the linearised
#: free-surface equations have eigenvalues +-i omega(k) (Zakharov; e.g. Engsig-Karup et al. 2009)
RK4_IMAGINARY_LIMIT = 2.0 * math.sqrt(2.0)


def check_combinations(s) -> None:
    """Every rule below, in the order a user would fix them."""
    for rule in (_sections_need_their_model, _one_gravity, _coupling_needs_an_inlet, _file_only_with_file_transport,
                 _periodic_far_field_has_no_inlet, _relaxation_needs_a_generation_zone,
                 _fixed_dt_within_courant_limit, _rk4_steps_the_shortest_wave, _smoothing_window_fits_the_grid,
                 _outlet_leaves_fluid, _surface_gauges_in_the_fluid,
                 # before the flat-bed rule, which builds the interface grid these size
                 _interface_not_finer_than_particles, _flat_bed_under_the_inlet,
                 _frames_resolve_the_period):
        rule(s)


def _sections_need_their_model(s) -> None:
    """Keys that only the far field, or only a closed SPH tank, reads are refused where
    nothing would read them (they were accepted and ignored)."""
    if s.farfield is None:
        for name in ("bathymetry", "kinematics"):
            if getattr(s, name) is not None:
                raise SceneError(name, getattr(s, name).to_table(),
                                 f"a [{name}] section only with a [farfield] (nothing else reads it)")
    sph = s.sph
    if s.farfield is not None and sph is not None and sph.inlet == "none":
        # the run built only the tank, while check's plan said the far field ran beside it
        raise SceneError("sph.inlet", sph.inlet, "'uw', 'u' or 'inout_u_plus' with a [farfield] (the far field "
                                                 "feeds an SPH inlet; nothing runs it beside a closed tank: run "
                                                 "the far field as a scene of its own)")
    if sph is not None and sph.inlet != "none" and sph.column_width is not None:
        raise SceneError("sph.column_width", sph.column_width,
                         f"unset with sph.inlet = {sph.inlet!r} (a dam-break column is for a closed tank)")


def _one_gravity(s) -> None:
    """The wave (raschii, far field) and the SPH must feel the same g: the inlet imposes a
    wave of one dispersion relation on particles that obey another."""
    if s.wave is not None and s.sph is not None and s.sph.gravity != s.wave.gravity:
        raise SceneError("sph.gravity", s.sph.gravity, f"equal to wave.gravity = {s.wave.gravity} m s-2 "
                                                       "(one g for the wave and the SPH)")


def _coupling_needs_an_inlet(s) -> None:
    if s.coupling is not None and s.sph is not None and s.sph.inlet == "none":
        raise SceneError("sph.inlet", s.sph.inlet, "'uw', 'u' or 'inout_u_plus' with a [coupling] section (the "
                                                   "interface feeds an inlet; a closed tank takes no [coupling])")


def _file_only_with_file_transport(s) -> None:
    c = s.coupling
    if c is not None and c.file is not None and c.transport != "file":
        raise SceneError("coupling.file", c.file, f"unset unless coupling.transport = 'file' (it is "
                                                  f"{c.transport!r}, which ignores the file): add "
                                                  "--set coupling.transport=file")


def _periodic_far_field_has_no_inlet(s) -> None:
    if (s.farfield is not None and s.farfield.boundary == "periodic" and s.sph is not None
            and s.sph.inlet != "none" and (s.coupling is None or s.coupling.transport != "file")):
        raise SceneError("farfield.boundary", s.farfield.boundary,
                         "'relaxation' or 'walls' with an SPH inlet: the inlet sits in a flume downstream "
                         "of a generation zone, which a periodic domain has not")


def _relaxation_needs_a_generation_zone(s) -> None:
    ff = s.farfield
    if ff is not None and ff.boundary == "relaxation" and ff.generation_zone == 0.0:
        raise SceneError("farfield.generation_zone", ff.generation_zone,
                         "> 0 with farfield.boundary = 'relaxation' (the zone generates the wave; unset it for "
                         "the default 2 L, or use boundary = 'walls' for a tank without one)")


def _fixed_dt_within_courant_limit(s) -> None:
    from coupler.cost import farfield_cost

    ff = s.farfield
    if ff is None or ff.dt is None:
        return
    grid = farfield_cost(s)   # the model's grid and its linear phase speed
    c, dx = grid["c"], grid["dx"]
    dt_max = MAX_COURANT * dx / c
    if ff.dt > dt_max:
        raise SceneError("farfield.dt", ff.dt, f"<= {dt_max:.4g} s, Courant number c dt / dx <= {MAX_COURANT:g} "
                                               f"(here {c * ff.dt / dx:.3g}; c = {c:.4g} m/s, dx = {dx:.4g} m)")


def nyquist_frequency(s, dx: float) -> float:
    """omega_N = sqrt(g k_N tanh(k_N h_max)), k_N = pi / dx: the linear frequency of the grid's
    shortest wave over the deepest water of the far field, the largest |eigenvalue| of the
    linearised free-surface equations. Finite differences see k_N as a smaller modified
    wavenumber, so for them this is an upper bound (measured on ``farfield_stokes2``: the limit
    it gives, dt = 0.291 s, against stable at 0.30 s and unstable at 0.35 s over 40 s)."""
    depth = s.wave.depth
    if s.bathymetry is not None:
        depth = max(depth, max(s.bathymetry.h))
    k = math.pi / dx
    return math.sqrt(s.wave.gravity * k * math.tanh(k * depth))


def _rk4_steps_the_shortest_wave(s) -> None:
    """The step the run takes (``farfield.dt``, or the Courant step shortened to divide the
    output interval) within RK4's stability limit for the grid's shortest wave: beyond it that
    wave grows from round-off, and the run stopped with "wave breaking" a few periods in."""
    from coupler.cost import farfield_cost

    ff = s.farfield
    if ff is None or s.wave is None:
        return
    grid = farfield_cost(s)
    dt, dx, c = grid["dt"], grid["dx"], grid["c"]
    omega = nyquist_frequency(s, dx)
    dt_max = RK4_IMAGINARY_LIMIT / omega
    if dt <= dt_max * (1 + 1e-9):
        return
    why = (f"RK4 is stable for omega dt <= 2 sqrt(2), and the grid's shortest wave (2 dx = {2 * dx:.4g} m) has "
           f"omega = {omega:.4g} 1/s here")
    if ff.dt is not None:
        raise SceneError("farfield.dt", ff.dt, f"<= {dt_max:.4g} s: {why}")
    raise SceneError("farfield.courant", ff.courant, f"<= {dt_max * c / dx:.3g} (a step of at most {dt_max:.4g} s; "
                                                     f"this one takes {dt:.4g} s): {why}")


def _smoothing_window_fits_the_grid(s) -> None:
    from coupler.cost import farfield_cost

    ff = s.farfield
    if ff is None or not ff.smoothing_window:
        return
    nx = farfield_cost(s)["nx"]
    if ff.smoothing_window > nx:
        largest = nx if nx % 2 else nx - 1
        raise SceneError("farfield.smoothing_window", ff.smoothing_window,
                         f"an odd window of at most {largest} points, the far field's nx = {nx}")


def _outlet_leaves_fluid(s) -> None:
    """InOut U+: the fluid ends at tank_length - max(damping_length, buffer width)."""
    sph = s.sph
    if sph is None or sph.inlet != "inout_u_plus":
        return
    W = sph.resolved_buffer_width
    fluid = sph.tank_length - max(sph.damping_length, W)
    if fluid < sph.support:
        key, value = ("sph.buffer_width", W) if W >= sph.damping_length else ("sph.damping_length",
                                                                               sph.damping_length)
        raise SceneError(key, value, f"short enough to leave at least the kernel support 2h = {sph.support:.4g} m "
                                     f"of fluid in the {sph.tank_length:g} m tank (InOut U+'s outlet takes "
                                     f"max(damping_length, buffer width) at its end; {fluid:.4g} m left)")


def _surface_gauges_in_the_fluid(s) -> None:
    """InOut U+ measures eta_SPH ``gauge_offset`` dp inside the fluid from the inlet (and from
    the outlet): both gauges must lie in the fluid [0, x_out], each on its own half, where
    the inlet and the outlet use them (``sph.inlet_u.InOutUPlus``)."""
    sph = s.sph
    if sph is None or sph.inlet != "inout_u_plus":
        return
    from sph.inlet_geometry import outlet_position

    x_out = outlet_position(sph)
    largest = 0.5 * x_out / sph.dp
    if sph.gauge_offset > largest:
        raise SceneError("sph.gauge_offset", sph.gauge_offset,
                         f"at most {largest:.4g} (dp): the gauges sit gauge_offset dp inside the fluid from the "
                         f"inlet and from the outlet, each on its own half of the {x_out:.4g} m of fluid")


def _flat_bed_under_the_inlet(s) -> None:
    """The SPH tank has a flat bed at ``sph.water_depth``; a far-field bathymetry must be at that
    depth under every interface column, or the inlet imposes the kinematics of other water
    (a 0.6 m deep far field at the inlet fed a 1.0 m deep tank, extrapolated below its bed)."""
    if s.sph is None or s.sph.inlet == "none" or s.farfield is None or s.bathymetry is None:
        return
    from coupler.coupled import interface_grid_for

    grid = interface_grid_for(s)
    x0, x1 = float(grid.x[0]), float(grid.x[-1])
    x, h = s.bathymetry.worst_departure(x0, x1, s.sph.water_depth)
    if abs(h - s.sph.water_depth) > 1e-6 * s.sph.water_depth:
        raise SceneError("bathymetry.h", list(s.bathymetry.h),
                         f"a depth of sph.water_depth = {s.sph.water_depth:g} m under the SPH inlet's interface "
                         f"columns, x = {x0:.4g} .. {x1:.4g} m (the SPH tank's bed is flat); it is "
                         f"{h:.4g} m at x = {x:.4g} m")


def _frames_resolve_the_period(s) -> None:
    c = s.coupling
    if c is None or c.exchange_interval is None or s.wave is None:
        return
    T = s.wave.period_estimate
    if c.exchange_interval > T / MIN_FRAMES_PER_PERIOD:
        raise SceneError("coupling.exchange_interval", c.exchange_interval,
                         f"<= T / {MIN_FRAMES_PER_PERIOD} = {T / MIN_FRAMES_PER_PERIOD:.4g} s: the inlet "
                         "interpolates between frames in time, which loses up to (pi dt / T)^2 / 2 of the "
                         f"amplitude, {100 * (1 - math.cos(math.pi / MIN_FRAMES_PER_PERIOD)):.1f} % at that "
                         "limit (unset, it is the far-field step)")


def _interface_not_finer_than_particles(s) -> None:
    c = s.coupling
    if c is None or s.sph is None:
        return
    finest = MIN_INTERFACE_SPACING_DP * s.sph.dp
    if c.interface_dx is not None and c.interface_dx < finest:
        raise SceneError("coupling.interface_dx", c.interface_dx,
                         f">= {finest:.4g} m, a tenth of sph.dp (the buffer particles sample the columns dp "
                         "apart: finer columns cost memory and add nothing)")
    if s.wave is not None:
        span = s.sph.water_depth + 1.5 * s.wave.height
        most = max(3, math.floor(span / finest))
        if c.interface_levels > most:
            raise SceneError("coupling.interface_levels", c.interface_levels,
                             f"3 to {most}: levels from the bed to 1.5 H above still water ({span:.4g} m) at "
                             f"least a tenth of sph.dp apart (finer levels cost memory and add nothing)")
