"""Scene loading: unknown keys, types, ranges, overrides, cross-section rules, fuzzing."""
from __future__ import annotations

import json
import string

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from coupler.scene import SECTIONS, apply_overrides, scene_from_dict
from coupler.schema import SceneError

BASE = {
    "run": {"duration": 10.0, "output_interval": 0.1},
    "wave": {"theory": "stokes2", "height": 0.08, "period": 2.0, "depth": 1.0},
    "farfield": {"points_per_wavelength": 16, "order": 6, "nz": 9, "courant": 0.5},
    "gauges": {"x": [7.8, 10.4]},
}


def load(**changes):
    data = json.loads(json.dumps(BASE))
    for key, value in changes.items():
        sec, name = key.split("__")
        if value is None:
            data[sec].pop(name, None)
        else:
            data.setdefault(sec, {})[name] = value
    return scene_from_dict(data)


def error_of(**changes) -> SceneError:
    with pytest.raises(SceneError) as info:
        load(**changes)
    return info.value


def test_base_scene_loads_and_is_frozen():
    s = load()
    assert s.farfield.order == 6 and s.gauges.x == (7.8, 10.4)
    with pytest.raises(Exception):
        s.farfield.order = 4  # frozen


@pytest.mark.parametrize("changes, key, fragment", [
    ({"farfield__ordre": 4}, "farfield.ordre", "unknown key"),
    ({"farfield__order": 5}, "farfield.order", "[2, 4, 6, 8]"),
    ({"farfield__nz": 2}, "farfield.nz", ">= 3"),
    ({"farfield__courant": 0.0}, "farfield.courant", ">= 1e-06"),
    ({"farfield__courant": -1}, "farfield.courant", ">= 1e-06"),
    ({"farfield__order": "six"}, "farfield.order", "integer"),
    ({"farfield__order": True}, "farfield.order", "integer"),
    ({"farfield__points_per_wavelength": 5}, "farfield.points_per_wavelength", ">= 6"),
    ({"wave__height": 0.9}, "wave.height", "breaking limit"),
    ({"wave__theory": "cnoidal"}, "wave.theory", "one of"),
    ({"gauges__x": [-1.0]}, "gauges.x[0]", "x >= 0 (the far field starts at x = 0"),
    ({"gauges__x": [1.0, 30.0], "farfield__length": 25.0}, "gauges.x[1]", "0 <= x <= 25 m"),
    ({"gauges__x": ["a"]}, "gauges.x[0]", "number"),
    ({"gauges__x": 15.0}, "gauges.x", "e.g. [15.0]"),      # one gauge without brackets (README review)
    ({"wave__theory": "airy", "wave__height": 0.15}, "wave.theory", "steepness"),
    # the key the user set, not the absorption zone's 2 L rule (user review)
    ({"farfield__length": 10.0}, "farfield.length", "longer than its relaxation zones"),
])
def test_bad_values_name_key_value_and_range(changes, key, fragment):
    err = error_of(**changes)
    assert err.key == key
    assert fragment in str(err)
    assert repr(list(changes.values())[0]) in str(err) or key.endswith("]")


def test_gauge_beyond_a_given_domain_length_is_refused():
    err = error_of(farfield__length=25.0, gauges__x=[30.0])
    assert err.key == "gauges.x[0]" and "<= 25" in str(err)


def test_stokes_outside_validity_is_refused():
    # shallow water: Ursell number ~ 0.05*30^2/0.5^3 >> 26
    err = error_of(wave__depth=0.5, wave__height=0.05, wave__period=6.0)
    assert err.key == "wave.theory" and "Ursell" in str(err)


@pytest.mark.parametrize("period", [1e4, 1e9])
def test_stokes_far_outside_validity_names_the_theory_not_the_height(period):
    # raschii's Stokes series fail with arithmetic errors at these periods; the refusal must
    # still be the theory's validity (Ursell number), not a height raschii cannot solve
    err = error_of(wave__period=period)
    assert err.key == "wave.theory" and "Ursell" in str(err)


def test_fenton_too_long_to_solve_suggests_a_shorter_period():
    # T = 100 s at h = 1 m: L ~ 313 m, Ursell number ~ 7.8e3; raschii N = 20 does not converge
    err = error_of(wave__theory="fenton", wave__period=100.0)
    assert err.key == "wave.height" and "close to solitary" in str(err) and "wave.period" in str(err)


def test_overrides_parse_toml_values_and_bare_words():
    data = apply_overrides(BASE, ["farfield.order=4", "gauges.x=[1.0,2.5]", "wave.theory=fenton"])
    s = scene_from_dict(data)
    assert s.farfield.order == 4 and s.gauges.x == (1.0, 2.5) and s.wave.theory == "fenton"
    with pytest.raises(SceneError) as info:
        apply_overrides(BASE, ["nosection.key=1"])
    assert "section" in str(info.value)


def test_unknown_section_and_missing_run():
    with pytest.raises(SceneError, match="unknown section"):
        scene_from_dict({**BASE, "extra": {}})
    with pytest.raises(SceneError, match=r"\[run\]"):
        scene_from_dict({k: v for k, v in BASE.items() if k != "run"})


def test_hash_changes_with_any_value():
    a = load()
    b = load(farfield__order=4)
    assert a.hash != b.hash and a.hash == load().hash


def test_sph_buffer_thinner_than_support_is_refused():
    data = {"run": {"duration": 1.0, "output_interval": 0.1},
            "wave": {"theory": "stokes2", "height": 0.08, "period": 2.0, "depth": 1.0},
            "sph": {"dp": 0.02, "inlet": "uw", "buffer_width": 0.03, "tank_length": 12.0, "tank_height": 1.5}}
    with pytest.raises(SceneError) as info:
        scene_from_dict(data)
    assert info.value.key == "sph.buffer_width" and "kernel support" in str(info.value)


_values = st.recursive(
    st.none() | st.booleans() | st.integers(-10**6, 10**6) | st.floats(allow_nan=True)
    | st.text(string.printable, max_size=8),
    lambda inner: st.lists(inner, max_size=3) | st.dictionaries(st.text(string.ascii_lowercase, max_size=6),
                                                               inner, max_size=3),
    max_leaves=6)


def _known_key_tables():
    tables = {}
    for name, cls in SECTIONS.items():
        keys = [f.name for f in __import__("dataclasses").fields(cls)]
        tables[name] = st.dictionaries(st.sampled_from(keys) | st.text(string.ascii_lowercase, max_size=5),
                                       _values, max_size=4)
    return st.fixed_dictionaries({}, optional=tables)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=_known_key_tables() | st.dictionaries(st.text(max_size=5), _values, max_size=3))
def test_fuzzed_scenes_load_or_fail_with_a_named_key(data):
    try:
        scene_from_dict(data)
    except SceneError as exc:
        assert exc.key and isinstance(exc.key, str)
        assert "not allowed" in str(exc) or str(exc).startswith(f"scene section [{exc.key}] is missing: ")


@settings(max_examples=150, deadline=None)
@given(key=st.sampled_from(["farfield.order", "farfield.nz", "farfield.courant", "wave.height",
                            "wave.depth", "run.duration", "gauges.x", "farfield.clustering"]),
       value=_values)
def test_fuzzed_overrides_of_a_valid_scene(key, value):
    sec, name = key.split(".")
    data = json.loads(json.dumps(BASE))
    data[sec][name] = value
    try:
        scene_from_dict(data)
    except SceneError as exc:
        assert exc.key.startswith(key.split("[")[0].split(".")[0])


@pytest.mark.parametrize("key,value", [("depth", 5.643803094122362e102), ("period", 1e-300),
                                       ("gravity", 1e308), ("wavelength", 1e308)])
def test_extreme_wave_values_are_refused_not_overflowed(key, value):
    """Found by the fuzzer: these overflowed in the dispersion or Ursell checks."""
    wave = {"theory": "stokes2", "height": 0.08, "period": 2.0, "depth": 1.0, key: value}
    if key == "wavelength":
        wave.pop("period")
    with pytest.raises(SceneError, match="wave."):
        scene_from_dict({"wave": wave, "run": {"duration": 1.0}})


def test_stream_function_wave_above_the_highest_steady_wave_is_refused():
    """At kh = 1 Miche's rule allows H < 0.680 m; no steady wave is higher than
    Williams' (1981) limiting wave, 0.631 m (Fenton's 1990 fit)."""
    err = error_of(wave__theory="fenton", wave__height=0.65, wave__period=None,
                   wave__wavelength=6.283185307179586)
    assert err.key == "wave.height" and "highest steady wave 0.6306 m" in str(err)


def test_stream_function_wave_raschii_cannot_solve_is_refused_before_work():
    """0.63 m lies 0.1 % under the limit; raschii's solver does not converge there, and
    the scene says so (key, value, what to change) instead of a traceback at build time."""
    err = error_of(wave__theory="fenton", wave__height=0.63, wave__period=None,
                   wave__wavelength=6.283185307179586)
    assert err.key == "wave.height" and "wave.fenton_order = 20" in str(err)
    assert "0.63" in str(err)


def test_stream_function_wave_given_by_period_is_limited_by_its_own_length():
    """Given T, the limit is taken at raschii's (nonlinear) wavelength, and a wave raschii
    cannot solve from T is refused naming wave.height (T = 2 s, h = 1 m: H = 0.60 m)."""
    err = error_of(wave__theory="fenton", wave__height=0.60)
    assert err.key == "wave.height" and "wave.fenton_order = 20" in str(err)
    # 0.59 m: above the limit at the linear L (0.583 m at 5.215 m), below it at raschii's
    # Stokes-5 wavelength (0.617 m at 5.93 m) and below Miche's rule (0.618 m)
    assert load(wave__theory="stokes5", wave__height=0.59).wave.height == 0.59


_SPH = {"dp": 0.02, "inlet": "uw", "buffer_width": 0.3, "tank_length": 12.0, "tank_height": 1.5}


@pytest.mark.parametrize("changes, key, fragment", [
    ({"coupling": {"inlet_x": -5.0}}, "coupling.inlet_x", "0.3 <= x <="),
    ({"coupling": {"inlet_x": 0.1}}, "coupling.inlet_x", "0.3 <= x <="),
    ({"coupling": {"inlet_x": 30.0}, "farfield": {"length": 25.0}}, "coupling.inlet_x", "<= 14.57 m"),   # 25 m - a 2 L zone, L = 5.215 m
    ({"sph": {"probes": [[5.0, 9.0]]}}, "sph.probes[0]", "0 <= z <= 1.5 m"),
    ({"sph": {"probes": [[-0.1, 0.5]]}}, "sph.probes[0]", "0 <= x <= 12 m"),
    ({"sph": {"tank_length": 1e-3}}, "sph.tank_length", "at least 4 dp = 0.08 m"),
    ({"kinematics": {"x": [8.0], "z": [0.0, -3.0]}}, "kinematics.z[1]", "z >= -1 m"),
    ({"bathymetry": {"x": [0.0, 8.0, 60.0], "h": [1.0, 0.4, 0.4]}, "kinematics": {"x": [9.0], "z": [-0.5]}},
     "kinematics.z[0]", "z >= -0.4 m (the shallowest depth along kinematics.x"),
    ({"bathymetry": {"x": [0.0, 60.0], "h": [1.0, 1.0]}, "sph": {"inlet": "inout_u_plus"}},
     "sph.inlet", "'uw' or 'u' with a [bathymetry]"),
])
def test_positions_outside_what_the_scene_builds_are_refused(changes, key, fragment):
    """Where a position or an option can hold no water or no wave, the scene names the key
    and the range: an SPH inlet outside the far field, a probe outside the tank, a
    kinematics level below the bed, a tank shorter than four particles."""
    data = json.loads(json.dumps(BASE))
    data["sph"] = dict(_SPH)
    for sec, table in changes.items():
        data.setdefault(sec, {}).update(table)
    with pytest.raises(SceneError) as info:
        scene_from_dict(data)
    assert info.value.key == key
    assert fragment in str(info.value), str(info.value)


@pytest.mark.parametrize("sph, fragment", [
    ({"dp": 0.08}, "sph.water_depth = 1 m: the fluid fills whole layers dp thick, so 12.5 layers would make it "
                   "0.96 m; e.g. 0.0769231 or 0.0833333 m"),
    ({"dp": 0.03, "column_width": 1.0, "column_height": 2.0}, "sph.column_width = 1 m"),
    ({"dp": 0.025, "column_width": 1.0, "column_height": 1.99}, "sph.column_height = 1.99 m"),
])
def test_a_dp_that_does_not_divide_the_water_is_refused(sph, fragment):
    """The SPH fluid fills whole layers dp thick: at dp 0.08 a 1 m depth stood at 0.96 m, 4 cm
    below the far field's still water (the SPH gauges read -0.04 m at rest), without a word
    (session-35 review). The depth (or the dam-break column) must be a whole number of dp."""
    data = json.loads(json.dumps(BASE))
    data["sph"] = {**_SPH, "tank_height": 2.5, **sph}
    with pytest.raises(SceneError) as info:
        scene_from_dict(data)
    assert info.value.key == "sph.dp" and fragment in str(info.value), str(info.value)
    # dividing values pass, and a dp within round-off of a divisor (benchmarks type H / 6 to 6 digits)
    for dp in (0.05, 0.0769231, round(0.08 / 6, 6)):
        scene_from_dict({**data, "sph": {**_SPH, "dp": dp}})


def test_the_built_still_water_stands_at_the_scene_depth():
    """The SPH fluid's top layer sits dp / 2 below sph.water_depth, as the far field's level."""
    from sph.inlets import build_flume
    from sph.particles import FLUID

    for dp in (0.05, 0.0769231):
        data = json.loads(json.dumps(BASE))
        data["sph"] = {**_SPH, "dp": dp}
        m = build_flume(scene_from_dict(data).sph)
        top = m.particles.pos[m.particles.ptype == FLUID, 1].max()
        assert top + 0.5 * dp == pytest.approx(1.0, abs=0.01 * dp)


def test_an_override_to_default_removes_the_key():
    """A scene giving wave.period could not be switched to wave.wavelength from the command
    line: both set is refused, and no value unset the period (user review)."""
    data = apply_overrides(BASE, ["wave.wavelength=5.0", "wave.period=default", "sph.dp=default"])
    s = scene_from_dict(data)
    assert s.wave.period is None and s.wave.wavelength == 5.0
    assert s.sph is None   # "default" creates no section
    with pytest.raises(SceneError, match="wave.period=default"):
        scene_from_dict(apply_overrides(BASE, ["wave.wavelength=5.0"]))
    with pytest.raises(SceneError, match="unknown key; did you mean 'farfield.order'") as info:
        apply_overrides(BASE, ["farfield.ordre=default"])   # a misspelt key is not silently dropped
    assert info.value.key == "farfield.ordre"


@pytest.mark.parametrize("key", ["farfield.courant", "farfield.dt", "run.output_interval",
                                 "run.checkpoint_interval", "kinematics.interval", "coupling.exchange_interval",
                                 "sph.output_interval"])
def test_vanishing_steps_and_intervals_are_refused_not_overflowed(key):
    """Found by the fuzzer: courant = 1.1e-308 passed `> 0` and the cost estimate then
    overflowed on ceil(duration / dt). Steps and intervals are bounded below by 1e-6 s
    (or 1e-6 for a Courant number), so a count of steps or frames is always finite."""
    scene = _bundled("coupled_stokes2")
    sec, name = key.split(".")
    scene.setdefault(sec, {})[name] = 5e-324
    with pytest.raises(SceneError) as info:
        scene_from_dict(scene)
    assert info.value.key == key and ">= 1e-06" in str(info.value)


def _bundled(name: str) -> dict:
    import pathlib, tomllib
    return tomllib.loads((pathlib.Path(__file__).parents[2] / "configs" / f"{name}.toml").read_text())


@pytest.mark.parametrize("scene", ["farfield_stokes2", "stokes2_intermediate"])
@pytest.mark.parametrize("period", [5e-324, 1e-310])
def test_subnormal_wave_periods_are_refused_not_nan(scene, period):
    """Found by session 36's sweep: at a subnormal period omega = 2 pi / T is inf and the
    dispersion solve returned NaN without raising, so every later check passed on NaN: the
    far field was refused naming farfield.generation_zone with a domain of "nan m", and an
    analytic-source scene passed check's validation and failed in raschii (ZeroDivisionError)."""
    data = _bundled(scene)
    data["wave"]["period"] = period
    with pytest.raises(SceneError) as info:
        scene_from_dict(data)
    assert info.value.key == "wave.period" and "linear dispersion" in str(info.value)
    assert "nan" not in str(info.value)


def test_huge_boundary_layer_counts_are_refused_not_overflowed():
    """Found by session 36's sweep: sph.boundary_layers = 1e300 (an integer-valued float, taken
    as the integer 10**300) passed `>= 0`, and the cost estimate then overflowed dividing the
    particle count (OverflowError in check). The count is bounded, loosely (2h needs at most 9
    layers; 100000 still reaches the memory refusal, test_scene_rules)."""
    data = _bundled("dam_break")
    data["sph"]["boundary_layers"] = 1e300
    with pytest.raises(SceneError) as info:
        scene_from_dict(data)
    assert info.value.key == "sph.boundary_layers" and "<= 100000" in str(info.value)
    data["sph"]["boundary_layers"] = 100_000
    assert scene_from_dict(data).sph.boundary_layers == 100_000


def _numeric_keys(section_cls) -> list[str]:
    import dataclasses
    import typing

    hints = typing.get_type_hints(section_cls)
    out = []
    for f in dataclasses.fields(section_cls):
        t = hints[f.name]
        args = set(typing.get_args(t)) or {t}
        if args & {int, float} and bool not in args:
            out.append(f.name)
    return out


def _all_finite(value) -> bool:
    import math

    if isinstance(value, dict):
        return all(_all_finite(v) for v in value.values())
    if isinstance(value, (list, tuple)):
        return all(_all_finite(v) for v in value)
    if isinstance(value, float):
        return math.isfinite(value)
    return True


@pytest.mark.parametrize("scene_file", ["coupled_stokes2", "stokes2_intermediate", "farfield_stokes2", "dam_break"])
def test_every_numeric_key_at_an_extreme_is_refused_or_gives_a_finite_estimate(scene_file):
    """A deterministic sweep of what the fuzz test samples (session 36 found 11 crashes this
    way with courant, dt and output_interval, then helper-37 found boundary_layers = 1e300,
    a subnormal period, a far field added to an analytic scene, and interface sizes checked
    too late): every numeric key of every section, also of a section the scene lacks, at
    each extreme either loads, with a finite cost estimate, or is refused with a SceneError
    that names a key. Anything else (OverflowError, ZeroDivisionError, NaN) fails."""
    import copy

    from coupler.cost import farfield_cost, sph_cost

    base = _bundled(scene_file)
    crashes = []
    for sec, cls in SECTIONS.items():
        for name in _numeric_keys(cls):
            for value in (0, -1.0, 5e-324, 1e-300, 1e300, -1e300, float("nan"), float("inf")):
                data = copy.deepcopy(base)
                data.setdefault(sec, {})[name] = value
                try:
                    scene = scene_from_dict(data)
                    costs = [farfield_cost(scene) if scene.farfield is not None else {},
                             sph_cost(scene) if scene.sph is not None else {}]
                    if not _all_finite(costs):
                        crashes.append(f"{sec}.{name} = {value}: a non-finite estimate")
                except SceneError as exc:
                    if not exc.key:
                        crashes.append(f"{sec}.{name} = {value}: a SceneError naming no key")
                except Exception as exc:    # noqa: BLE001 - any other exception is the defect
                    crashes.append(f"{sec}.{name} = {value}: {type(exc).__name__}: {exc}")
    assert not crashes, "\n".join(crashes[:20])


@pytest.mark.parametrize("value", [1e300, -1e300, 1e20])
def test_a_huge_integer_valued_float_is_printed_as_given(value):
    """An integer key given 1e300 is read as the integer 10**300; its refusal printed all
    301 digits. It prints the float now (session 36 left it)."""
    data = _bundled("farfield_stokes2")
    data["farfield"]["nz"] = value
    with pytest.raises(SceneError) as info:
        scene_from_dict(data)
    assert f"'farfield.nz' = {value!r} is not allowed" in str(info.value)
    assert len(str(info.value)) < 120


def test_an_absurd_period_is_refused_without_raschiis_warning():
    """raschii's Airy period-to-length iteration divides by zero at T = 1e23 s and printed a
    RuntimeWarning before the scene's refusal (session 36 left it); now only the refusal."""
    import warnings

    data = _bundled("farfield_stokes2")
    data["wave"].update(period=1e23, theory="airy")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(SceneError):
            scene_from_dict(data)


@pytest.mark.parametrize("section, key, value", [
    ("farfield", "absorption_zone", 1e300),      # was refused naming gauges.x (session 36's sweep)
    ("farfield", "absorption_zone", 5e6),
    ("farfield", "generation_zone", 2e6),
    ("gauges", "x", [5e6]),
    ("wave", "period", 1e23),                    # was refused naming farfield.generation_zone
])
def test_a_far_field_too_long_is_refused_naming_the_part_that_makes_it_so(section, key, value):
    data = _bundled("farfield_stokes2")
    data[section][key] = value
    if key == "period":
        data["wave"]["theory"] = "airy"
    with pytest.raises(SceneError) as info:
        scene_from_dict(data)
    assert info.value.key == f"{section}.{key}" and "a far field at most 1e+06 m long" in str(info.value)


def test_a_periodic_far_field_too_long_names_the_wave():
    """A periodic far field without farfield.length is one wavelength long: an absurd period
    was refused naming `farfield.length = None`, a key the scene left out."""
    data = _bundled("farfield_stokes2")
    data["farfield"]["boundary"] = "periodic"
    data["wave"].update(period=1e23, theory="airy")
    with pytest.raises(SceneError) as info:
        scene_from_dict(data)
    assert info.value.key == "wave.period" and "a far field at most 1e+06 m long" in str(info.value)
