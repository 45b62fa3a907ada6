"""Combinations of keys that cannot run are refused by ``load_scene`` with the key to change
(coupler/scene_rules.py, and the deep-water limit in coupler/scene.py). Each case below
gave a traceback, or was accepted and then ignored, before session 29's review."""
import math
import warnings
from pathlib import Path

import numpy as np
import pytest

from coupler.schema import SceneError
from coupler.scene import MAX_KH, load_scene

CONFIGS = Path(__file__).resolve().parents[2] / "configs"

REFUSED = [
    # (scene, overrides, key named); before: what happened
    ("farfield_stokes2", ["wave.depth=40.0", "wave.theory=fenton"], "wave.depth"),     # raschii traceback
    ("farfield_stokes2", ["wave.depth=11000.0"], "wave.depth"),                        # the key's old maximum
    ("coupled_stokes2", ["coupling.file=/tmp/absent.nc"], "coupling.file"),            # ignored silently
    ("stokes2_intermediate", ["sph.gravity=5.0"], "sph.gravity"),                      # two g for one wave
    ("dam_break", ["sph.gravity=0"], "sph.gravity"),                                   # ZeroDivisionError
    ("coupled_stokes2", ["farfield.boundary=periodic", "gauges.x=[]"], "farfield.boundary"),   # TypeError
    ("farfield_stokes2", ["farfield.smoothing_window=101"], "farfield.smoothing_window"),      # scipy, mid-run
    ("stokes2_intermediate", ["sph.inlet=inout_u_plus", "sph.buffer_width=20.0"], "sph.buffer_width"),
    ("farfield_stokes2", ["farfield.dt=10.0"], "farfield.dt"),                         # Courant 80
    ("dam_break", ["coupling.transport=file", "coupling.file=/tmp/absent.nc"], "sph.inlet"),   # AttributeError
    ("coupled_stokes2", ["sph.inlet=none"], "sph.inlet"),                              # [coupling] unused
    ("coupled_stokes2", ["coupling.interface_dx=1e-8"], "coupling.interface_dx"),      # 1 GB in check
    ("coupled_stokes2", ["coupling.interface_levels=1000000000"], "coupling.interface_levels"),
    ("coupled_stokes2", ["coupling.exchange_interval=1000.0"], "coupling.exchange_interval"),
    ("coupled_stokes2", ["coupling.transport=mpi", "coupling.farfield_rank=5"], "coupling.farfield_rank"),
    ("farfield_stokes2", ["farfield.generation_zone=0.0"], "farfield.generation_zone"),  # no wave at all
    ("farfield_stokes2", ["wave.period=2.0\nwave.height=5"], "wave.period"),           # 2nd line dropped
    ("dam_break", ["bathymetry.x=[0.0,100.0]", "bathymetry.h=[1.0,1.0]"], "bathymetry"),   # ignored
    ("dam_break", ["kinematics.x=[1.0]"], "kinematics"),                                # ignored
    ("farfield_stokes2", ["sph.dp=0.05", "sph.tank_length=1.0", "sph.water_depth=0.5", "sph.tank_height=0.8"],
     "sph.inlet"),                                  # the plan said "beside it"; the run built the tank only
    ("stokes2_intermediate", ["sph.column_width=1.0", "sph.column_height=0.5"], "sph.column_width"),
    # session 30: the InOut U+ gauge beyond the fluid (accepted; the gauge then saw no water)
    ("stokes2_intermediate", ["sph.inlet=inout_u_plus", "sph.gauge_offset=1e6"], "sph.gauge_offset"),
    ("stokes2_intermediate", ["sph.gamma=1000"], "sph.gamma"),                        # accepted
    # session 30's README review: a step past RK4's limit passed check, then "wave breaking" at 4 s
    ("farfield_stokes2", ["farfield.dt=1.0", "run.output_interval=1.0"], "farfield.dt"),
    ("farfield_stokes2", ["farfield.courant=8", "run.output_interval=4.0"], "farfield.courant"),
    # ... and a far field 0.6 m deep at the inlet fed a 1.0 m deep SPH tank (exit 0)
    ("coupled_stokes2", ["bathymetry.x=[0.0,10.0,12.0,40.0]", "bathymetry.h=[1.0,1.0,0.6,0.6]"], "bathymetry.h"),
    ("coupled_stokes2", ["bathymetry.x=[0.0,13.0,40.0]", "bathymetry.h=[1.0,1.0,0.9]"], "bathymetry.h"),
    # session 36's sweep: a far field added to an analytic-source scene, sized past the inlet's
    # rule position (no [coupling]): AttributeError naming the key's value instead of a refusal;
    # then refused naming coupling.inlet_x (None: unset), a bystander, until session 37's length_key
    ("stokes2_deep", ["farfield.absorption_zone=1e6"], "farfield.absorption_zone"),
    ("stokes2_intermediate", ["farfield.generation_zone=1e6"], "farfield.generation_zone"),
    # ... and with a [bathymetry] the flat-bed rule built the interface grid before the rule that
    # bounds its spacing and levels: OverflowError at 5e-324, ValueError (array too large) at
    # 1e-300 or 1e300 levels, and 1e9 levels allocated for minutes
    ("coupled_stokes2", ["bathymetry.x=[0.0,40.0]", "bathymetry.h=[1.0,1.0]", "coupling.interface_dx=5e-324"],
     "coupling.interface_dx"),
    ("coupled_stokes2", ["bathymetry.x=[0.0,40.0]", "bathymetry.h=[1.0,1.0]", "coupling.interface_dx=1e-300"],
     "coupling.interface_dx"),
    ("coupled_stokes2", ["bathymetry.x=[0.0,40.0]", "bathymetry.h=[1.0,1.0]", "coupling.interface_levels=1e300"],
     "coupling.interface_levels"),
]


@pytest.mark.parametrize("scene, sets, key", REFUSED, ids=[f"{c[0]}:{c[2]}" for c in REFUSED])
def test_refused_with_the_key_to_change(scene, sets, key):
    with pytest.raises(SceneError) as err:
        load_scene(CONFIGS / f"{scene}.toml", sets)
    assert err.value.key == key, str(err.value)
    assert "is not allowed" in str(err.value)


@pytest.mark.parametrize("scene, sets", [
    ("farfield_stokes2", ["farfield.smoothing_window=97"]),           # nx = 97: the whole grid is allowed
    ("farfield_stokes2", ["farfield.dt=0.29", "run.output_interval=0.29"]),   # omega_N dt = 2.82
    ("farfield_stokes2", ["farfield.points_per_wavelength=400", "farfield.dt=0.0499"]),   # Courant 9.98
    ("coupled_stokes2", ["bathymetry.x=[0.0,6.0,9.0,12.5,40.0]", "bathymetry.h=[1.0,1.0,0.7,1.0,1.0]"]),
    ("coupled_stokes2", ["coupling.exchange_interval=0.25"]),         # T / 8
    ("coupled_stokes2", ["coupling.interface_dx=0.004"]),             # dp / 10
    ("farfield_stokes2", ["wave.depth=29.0"]),                        # k h = 29.2
    ("stokes2_intermediate", ["sph.gamma=20"]),
])
def test_limits_themselves_are_allowed(scene, sets):
    load_scene(CONFIGS / f"{scene}.toml", sets)


def test_inout_gauges_may_meet_in_the_middle_of_the_fluid():
    """The largest gauge_offset puts both InOut U+ gauges on the fluid's midpoint, where the
    inlet builds them (sph.inlet_u.InOutUPlus: x_in = offset dp, x_out - offset dp)."""
    from sph.inlet_geometry import outlet_position

    base = load_scene(CONFIGS / "stokes2_intermediate.toml", ["sph.inlet=inout_u_plus"]).sph
    x_out = outlet_position(base)
    largest = 0.5 * x_out / base.dp
    sph = load_scene(CONFIGS / "stokes2_intermediate.toml",
                     ["sph.inlet=inout_u_plus", f"sph.gauge_offset={largest!r}"]).sph
    assert sph.gauge_offset * sph.dp == pytest.approx(x_out - sph.gauge_offset * sph.dp)
    with pytest.raises(SceneError):
        load_scene(CONFIGS / "stokes2_intermediate.toml", ["sph.inlet=inout_u_plus",
                                                           f"sph.gauge_offset={largest * 1.001!r}"])


def test_deep_water_limit_is_where_raschii_still_evaluates():
    """The limit's basis, from raschii itself: at k h = MAX_KH every theory gives finite
    velocities at the bed and the crest, in its own frame and in the closed flume's, for
    waves from 10 % to 80 % of the highest one (at k h = 40 the Fenton wave fails)."""
    from potential_flow.waves import limiting_height, make_wave

    T, g = 2.0, 9.81
    L = g * T * T / (2 * math.pi)
    depth = MAX_KH * L / (2 * math.pi)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for theory, fractions in (("airy", (None,)), ("stokes2", (0.1, 0.5)), ("stokes5", (0.1, 0.5, 0.8)),
                                  ("fenton", (0.1, 0.5, 0.8))):
            for frac in fractions:
                H = 0.01 * L if frac is None else frac * limiting_height(depth, L)
                for wave in (w := make_wave(theory, H, depth, period=T), w.zero_mass_flux("period")):
                    x = np.linspace(0.0, wave.length, 9)
                    for z in (np.full_like(x, -depth), wave.eta(x, 0.0)):
                        u, w_ = wave.velocity(x, z, 0.0)
                        assert np.all(np.isfinite(u)) and np.all(np.isfinite(w_)), (theory, frac)


@pytest.mark.parametrize("value", ["0", "-1", "abc"])
def test_numba_threads_refused_before_work(value, monkeypatch, tmp_path, capsys):
    from coupler.cli import main

    monkeypatch.setenv("NUMBA_NUM_THREADS", value)
    out = tmp_path / "out"
    assert main(["run", str(CONFIGS / "dam_break.toml"), "--out", str(out), "--quiet"]) == 2
    assert "environment variable 'NUMBA_NUM_THREADS'" in capsys.readouterr().err
    assert not out.exists()


def test_memory_refusal_names_boundary_layers():
    from coupler.cost import memory_refusal

    scene = load_scene(CONFIGS / "dam_break.toml", ["sph.boundary_layers=100000"])
    err = memory_refusal(scene)
    assert err is not None and err.key == "sph.boundary_layers"


def test_memory_refusal_of_a_far_field_beside_an_analytic_inlet_names_the_zone():
    """A far field added to an analytic-source scene takes the inlet's position by rule; the
    memory refusal named coupling.inlet_x and then failed reading it from the absent
    [coupling] section (AttributeError, session 36's sweep), then named it with the value
    None. The zone the scene set is what makes the far field large (session 37)."""
    from coupler.cost import memory_refusal

    scene = load_scene(CONFIGS / "stokes2_deep.toml", ["farfield.absorption_zone=1e5"])
    err = memory_refusal(scene, available_mb=1000.0)
    assert err is not None and err.key == "farfield.absorption_zone" and err.value == 1e5
    assert "far field" in str(err)


def test_a_shoal_the_wave_must_break_on_gets_advice():
    """Depth-limited breaking at H / h = 0.78 (McCowan): 0.03 m under H = 0.08 m gets the
    advice, the Dingemans bar (0.2 m under H = 0.04 m) does not."""
    from coupler.build import advice

    shoal = load_scene(CONFIGS / "farfield_stokes2.toml",
                       ["bathymetry.x=[0.0,20.0,30.0,100.0]", "bathymetry.h=[1.0,1.0,0.03,0.03]"])
    assert any(line.startswith("bathymetry.h: the shallowest depth, 0.03 m") for line in advice(shoal))
    assert not any("shallowest" in line for line in advice(load_scene(CONFIGS / "dingemans_bar.toml")))


@pytest.mark.parametrize("scene, key, value", [
    ("farfield_stokes2", "run.duration", "1e308"), ("farfield_stokes2", "farfield.length", "1e308"),
    ("farfield_stokes2", "farfield.points_per_wavelength", "1e308"), ("farfield_stokes2", "wave.height", "1e-8"),
    ("coupled_stokes2", "coupling.inlet_x", "1e308"), ("farfield_stokes2", "gauges.x", "[1e308]"),
    # a domain sized by its generation zone: the memory refusal took the key for bathymetry.x and
    # read it from a scene without [bathymetry] (AttributeError)
    ("farfield_stokes2", "farfield.generation_zone", "9e5"), ("stokes2_intermediate", "sph.tank_length", "1e300"),
    ("stokes2_intermediate", "sph.dp", "1e-300"), ("stokes2_intermediate", "sph.cfl", "1e-300"),
    ("stokes2_intermediate", "sph.coefsound", "1e300"), ("dam_break", "sph.gravity", "1e-300"),
])
def test_extreme_finite_values_are_refused_not_overflowed(scene, key, value, capsys):
    """Each of these overflowed an int() or divided by zero in the cost estimate (traceback,
    exit 1) before session 29; they are far outside any scene's use."""
    from coupler.cli import main

    assert main(["check", str(CONFIGS / f"{scene}.toml"), "--set", f"{key}={value}"]) == 2
    err = capsys.readouterr().err
    assert f"'{key}'" in err and "Traceback" not in err, err


def test_a_scene_saved_with_a_byte_order_mark_loads(tmp_path):
    """Windows editors save UTF-8 with a BOM, which tomllib refuses as an "invalid statement"
    at line 1 (the review's message did not say why); the file is read as utf-8-sig."""
    text = (CONFIGS / "farfield_stokes2.toml").read_text(encoding="utf-8")
    path = tmp_path / "bom.toml"
    path.write_bytes(b"\xef\xbb\xbf" + text.encode("utf-8"))
    assert load_scene(path).to_dict() == load_scene(CONFIGS / "farfield_stokes2.toml").to_dict()


def test_a_bed_that_changes_inside_a_relaxation_zone_gets_advice():
    """The zones blend toward the target wave of wave.depth (coupler.build.zone_bed_advice);
    the Dingemans bar keeps its zones over flat water and gets none."""
    from coupler.build import advice

    inside = load_scene(CONFIGS / "farfield_stokes2.toml", ["bathymetry.x=[0.0,2.0,4.0,8.0,10.0,40.0]",
                                                            "bathymetry.h=[1.0,1.0,0.7,0.7,1.0,1.0]"])
    lines = [line for line in advice(inside) if "the bed under the zone" in line]
    assert len(lines) == 1 and lines[0].startswith("farfield.generation_zone") and "0.7 m at x = 4 m" in lines[0]
    end = load_scene(CONFIGS / "farfield_stokes2.toml", ["bathymetry.x=[0.0,30.0,32.0,40.0]",
                                                         "bathymetry.h=[1.0,1.0,0.7,0.7]"])
    assert any(line.startswith("farfield.absorption_zone: the bed") for line in advice(end))
    assert not any("the bed under the zone" in line for line in advice(load_scene(CONFIGS / "dingemans_bar.toml")))
