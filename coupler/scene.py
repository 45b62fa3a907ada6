"""Scene files: TOML loaded into frozen, validated dataclasses.

``load_scene(path, overrides)`` reads a TOML file, applies ``--set KEY=VALUE``
overrides, validates every section and the cross-section rules, and returns a
:class:`Scene`. Any problem raises :class:`coupler.schema.SceneError` naming the
key, the value and what is allowed, before any work starts.
"""
from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import re
import tomllib
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any

from coupler.scene_rules import check_combinations
from coupler.schema import ABSENT, Section, SceneError, did_you_mean, option
from potential_flow.config import FarfieldSection
from potential_flow.waves import (STOKES2_TRUNCATION_MAX, THEORIES, URSELL_STOKES_MAX, airy_wavelength,
                                  breaking_height, limiting_height, linear_phase_speed, ursell_number)
from sph.config import SPHSection



def _version() -> str:
    """The installed distribution's version (pyproject.toml is its one source)."""
    from importlib.metadata import PackageNotFoundError, version
    try:
        return version("wavecouple")
    except PackageNotFoundError:      # imported from a source tree that was never installed
        return "unknown (not installed)"


VERSION = _version()
#: deepest water, as k h, a wave may be given at: raschii's Fenton wave in the zero-mass-flux
#: frame fails to solve at k h = 40 and its Stokes waves at 200 (T = 2 s); every theory, at
#: 10-80 % of the highest wave, evaluates finitely in both frames at k h = 30
MAX_KH = 30.0
#: longest far-field domain (farfield.length's own limit), however it is sized
MAX_FARFIELD_LENGTH = 1e6
#: above this Ursell number a refused wave's message also suggests a shorter wave: raschii's
#: Fenton solver (N = 20, 40) fails at H = 0.08 m, h = 1 m, T = 100 s (Ur ~ 7800) and solves
#: T = 20 s (Ur ~ 310)
URSELL_NEAR_SOLITARY = 1000.0


@dataclass(frozen=True)
class WaveSection(Section):
    theory: str = option("stokes2", choices=THEORIES, doc="wave theory of the target wave")
    height: float = option(0.08, ge=1e-6, units="m", doc="wave height H (crest to trough)")
    period: float | None = option(None, gt=0.0, units="s", doc="wave period T (or give wavelength)")
    wavelength: float | None = option(None, gt=0.0, units="m", doc="wavelength L (or give period)")
    depth: float = option(1.0, gt=0.0, le=11000.0, units="m", doc="still-water depth h of the target wave "
                           "(at most the ocean's deepest, 11 km)")
    fenton_order: int = option(20, ge=2, le=64, doc="Fourier terms of the stream-function wave")
    gravity: float = option(9.81, ge=1e-3, le=100.0, units="m s-2", doc="gravitational acceleration")

    def validate(self, name: str) -> None:
        if (self.period is None) == (self.wavelength is None):
            raise SceneError(f"{name}.period", self.period,
                             "give one of wave.period and wave.wavelength, not both or neither (to switch "
                             "from one to the other: --set wave.wavelength=L --set wave.period=default)")

    @property
    def length_estimate(self) -> float:
        """Wavelength: given, or from linear dispersion (validation only)."""
        if self.wavelength is not None:
            return self.wavelength
        return airy_wavelength(self.depth, self.period, self.gravity)

    @property
    def period_estimate(self) -> float:
        """Period: given, or from linear dispersion, T = L / sqrt(g tanh(kh) / k) (validation
        and cost estimates; a run takes the nonlinear wave's own period from raschii)."""
        if self.period is not None:
            return self.period
        k = 2.0 * math.pi / self.wavelength
        return self.wavelength / linear_phase_speed(self.gravity, k, self.depth)


@dataclass(frozen=True)
class BathymetrySection(Section):
    x: tuple[float, ...] = option(doc="breakpoints (increasing)", units="m", min_len=2)
    h: tuple[float, ...] = option(doc="still-water depth at the breakpoints", units="m", min_len=2, gt=0.0)

    def validate(self, name: str) -> None:
        if len(self.x) != len(self.h):
            raise SceneError(f"{name}.h", list(self.h), f"as many entries as bathymetry.x ({len(self.x)})")
        for i in range(1, len(self.x)):
            if not self.x[i] > self.x[i - 1]:
                raise SceneError(f"{name}.x[{i}]", self.x[i], f"> bathymetry.x[{i - 1}] = {self.x[i - 1]}")

    def worst_departure(self, x0: float, x1: float, depth: float) -> tuple[float, float]:
        """(x, h) where the piecewise-linear bed over [x0, x1] departs most from ``depth``: the
        extremes of a piecewise-linear h lie at the ends or at breakpoints between them."""
        import numpy as np

        bx, bh = np.asarray(self.x, float), np.asarray(self.h, float)
        xs = np.concatenate(([x0, x1], bx[(bx > x0) & (bx < x1)]))
        h = np.interp(xs, bx, bh)
        worst = int(np.argmax(np.abs(h - depth)))
        return float(xs[worst]), float(h[worst])


@dataclass(frozen=True)
class RunSection(Section):
    duration: float = option(20.0, gt=0.0, le=1e6, units="s", doc="simulated time")
    output_interval: float = option(0.1, ge=1e-6, le=1e6, units="s", doc="interval between output frames")
    progress: bool = option(True, doc="progress bar on stderr (also --quiet)")
    threads: int = option(0, ge=0, doc="numba threads (0 = all cores)")
    checkpoint_interval: float | None = option(None, ge=1e-6, le=1e6, units="s",
                                               doc="write a restart checkpoint every ... (absent: off)")


@dataclass(frozen=True)
class GaugesSection(Section):
    x: tuple[float, ...] = option((), units="m", doc="far-field free-surface gauges (far-field frame)")


@dataclass(frozen=True)
class KinematicsSection(Section):
    x: tuple[float, ...] = option((), units="m", doc="far-field columns written to kinematics.nc (empty: the "
                                                     "SPH inlet's interface columns, or none without [sph])")
    z: tuple[float, ...] = option((), units="m", doc="levels (above still water) written to kinematics.nc "
                                                     "(empty: the interface levels with [sph], else "
                                                     "coupling.interface_levels from the bed to 1.5 H)")
    interval: float | None = option(None, ge=1e-6, units="s",
                                    doc="interval between kinematics frames (default run.output_interval)")


@dataclass(frozen=True)
class CouplingSection(Section):
    transport: str = option("inprocess", choices=("inprocess", "file", "mpi"),
                            doc="how far-field kinematics reach the SPH inlet")
    file: str | None = option(None, doc="transport = 'file': the kinematics.nc of an earlier far-field run")
    inlet_x: float | None = option(None, le=1e5, units="m",
                                   doc="far-field x of the SPH inlet interface x0 (default: 1 L after the "
                                       "generation zone; 0 with a file source and no [farfield])")
    exchange_interval: float | None = option(None, ge=1e-6, units="s",
                                             doc="interval between interface frames (default: far-field dt)")
    interface_dx: float | None = option(None, gt=0.0, units="m", doc="interface column spacing (default: far-field dx; L/64 for an analytic source)")
    interface_levels: int = option(24, ge=3, doc="interface levels from the bed to above the highest crest")
    window: int = option(16, ge=2, doc="MPI: frames in flight at most")
    farfield_rank: int = option(0, ge=0, le=1, doc="MPI: rank of the far field (the other runs SPH; 2 ranks)")
    fallback: bool = option(True, doc="MPI scene started on one rank: run in-process instead of failing")
    arrival_threshold: float = option(0.01, ge=0.0, lt=1.0,
                                      doc="far-field or file source: the SPH subdomain starts (at rest) "
                                          "when |eta| at the interface first reaches this fraction of H/2; "
                                          "0 starts it with the far field at t = 0")
    sph_start: float | None = option(None, ge=0.0, units="s",
                                     doc="far-field or file source: the SPH subdomain starts (at rest) at this "
                                         "time instead of on the wave's arrival (arrival_threshold)")
    ramp_periods: float = option(0.0, ge=0.0,
                                 doc="with sph_start: the interface kinematics blend in from rest over this "
                                     "many wave periods from sph_start, as an analytic source ramps its wave "
                                     "(sph.ramp_periods); 0 hands them over unramped")


SECTIONS: dict[str, type[Section]] = {
    "wave": WaveSection,
    "farfield": FarfieldSection,
    "bathymetry": BathymetrySection,
    "run": RunSection,
    "gauges": GaugesSection,
    "kinematics": KinematicsSection,
    "sph": SPHSection,
    "coupling": CouplingSection,
}
REQUIRED = ("run",)


@dataclass(frozen=True)
class Scene:
    """A whole validated scene; absent optional sections are ``None``."""

    run: RunSection
    wave: WaveSection | None = None
    farfield: FarfieldSection | None = None
    bathymetry: BathymetrySection | None = None
    gauges: GaugesSection | None = None
    kinematics: KinematicsSection | None = None
    sph: SPHSection | None = None
    coupling: CouplingSection | None = None
    name: str = "scene"

    def to_dict(self) -> dict:
        out = {}
        for key in SECTIONS:
            sec = getattr(self, key)
            if sec is not None:
                out[key] = sec.to_table()
        return out

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), sort_keys=True, separators=(",", ":"))

    @property
    def hash(self) -> str:
        """SHA-256 of the resolved scene (canonical JSON): two ranks compare it."""
        return hashlib.sha256(self.to_json().encode()).hexdigest()

    def attrs(self) -> dict:
        """Global attributes for every output file: the scene as given (defaults filled in)
        and, in ``scene_by_rule``, the values that keys left unset take by their rule (the
        far field's length, zones and dt, the inlet's position, ...: what ``check`` lists)."""
        return {"wavecouple_version": VERSION, "scene": self.to_json(), "scene_by_rule": _by_rule_json(self),
                "scene_name": self.name, "scene_sha256": self.hash, "Conventions": "CF-1.8"}

    @property
    def wavelength(self) -> float:
        return self.wave.length_estimate

    def farfield_layout(self) -> dict:
        """Far-field domain sized from the scene: zones, SPH inlet position, length [m]."""
        if self.farfield is None or self.wave is None:
            raise SceneError("farfield" if self.farfield is None else "wave", ABSENT,
                             "the far-field layout needs a [farfield] and a [wave] section")
        L = self.wavelength
        ff = self.farfield
        if ff.boundary == "periodic":
            length = ff.length if ff.length is not None else L
            return dict(length=length, generation=0.0, absorption=0.0, inlet_x=None, wavelength=L,
                        sized_by="farfield.length" if ff.length is not None else "one wavelength (periodic)")
        if ff.boundary == "walls":
            gen = ff.generation_zone if ff.generation_zone is not None else 0.0
            absz = ff.absorption_zone if ff.absorption_zone is not None else 0.0
        else:
            # 2 L: with 1 L the Jacobsen zone sends out a wave 1.8 % too high (paper's Stokes
            # wave, 16 ppw, order 6); 1.5 L: +0.7 %, 2 L: within 0.4 % (the reflection ripple)
            gen = ff.generation_zone if ff.generation_zone is not None else 2 * L
            absz = ff.absorption_zone if ff.absorption_zone is not None else 2 * L
        inlet_x = None
        # the working region between the zones: at least one wavelength, half a wavelength past
        # the last gauge and the SPH inlet, and up to the end of the bathymetry's breakpoints
        then = ", then the absorption zone"
        needs = [(gen + L, "one wavelength past the generation zone" + then)]
        if self.gauges is not None and self.gauges.x:
            needs.append((max(self.gauges.x) + 0.5 * L, "half a wavelength past the last gauge" + then))
        if self.sph is not None:
            inlet_x = (self.coupling.inlet_x if self.coupling is not None and self.coupling.inlet_x is not None
                       else gen + L)
            needs.append((inlet_x + 0.5 * L, "half a wavelength past the SPH inlet" + then))
        if self.bathymetry is not None:
            needs.append((self.bathymetry.x[-1] - absz, "the bathymetry's last breakpoint"))
        needed, why = max(needs, key=lambda n: n[0])
        if ff.length is not None:
            length, sized_by = ff.length, "farfield.length"
        else:
            length, sized_by = needed + absz, why
        return dict(length=length, generation=gen, absorption=absz, inlet_x=inlet_x, wavelength=L,
                    sized_by=sized_by)


def sizing_key(sized_by: str) -> str:
    """The key to change for a far-field domain sized by ``sized_by`` (``farfield_layout``)."""
    for word, key in (("gauge", "gauges.x"), ("inlet", "coupling.inlet_x"), ("bathymetry", "bathymetry.x"),
                      ("generation zone", "farfield.generation_zone")):
        if word in sized_by:
            return key
    return "farfield.length"


def length_key(scene: Scene, with_wavelength: bool = True) -> str:
    """The key behind the far field's length: the largest of the parts that add up to it
    (``Scene.farfield_layout``). ``sizing_key`` names the part that sized the working
    region, which misses the zones and the wavelength the layout adds to it: a huge
    ``farfield.absorption_zone`` was refused naming ``gauges.x``. A part the scene leaves
    to its rule (a zone of 2 L, half a wavelength past a gauge) names the wave's period
    (or wavelength); ``with_wavelength = False`` leaves the wavelength out (the length in
    wavelengths: a longer wave does not make more of them)."""
    lay, ff = scene.farfield_layout(), scene.farfield
    wave_key = "wave.period" if scene.wave.period is not None else "wave.wavelength"
    key = sizing_key(lay["sized_by"])
    if ff.length is None and ff.boundary == "periodic":
        return wave_key                          # one wavelength long
    if ff.length is not None:
        return key
    L = lay["wavelength"]
    gen_key = "farfield.generation_zone" if ff.generation_zone is not None else wave_key
    parts = [(lay["absorption"], "farfield.absorption_zone" if ff.absorption_zone is not None else wave_key)]
    if key == "bathymetry.x":
        return key
    if key == "farfield.generation_zone":       # the zone and one wavelength past it
        parts += [(lay["generation"], gen_key), (L, wave_key)]
    elif key == "coupling.inlet_x" and (scene.coupling is None or scene.coupling.inlet_x is None):
        parts += [(lay["generation"], gen_key), (1.5 * L, wave_key)]   # the inlet at gen + L, and L / 2
    else:                                        # a gauge or the inlet, and half a wavelength past it
        parts += [(lay["length"] - lay["absorption"] - 0.5 * L, key), (0.5 * L, wave_key)]
    if not with_wavelength:
        parts = [p for p in parts if p[1] != wave_key] or [(0.0, key)]
    return max(parts, key=lambda p: p[0])[1]


def key_value(scene: Scene, key: str) -> Any:
    """The scene's value of ``section.key`` (a list for a tuple), for a message."""
    section, name = key.split(".")
    if getattr(scene, section) is None:   # coupling.inlet_x of a scene without [coupling]: unset
        return None
    value = getattr(getattr(scene, section), name)
    return list(value) if isinstance(value, tuple) else value


_LOOSE_NUMBER = re.compile(r"[+-]?(\d+\.|\.\d+)([eE][+-]?\d+)?")


def _parse_value(text: str) -> Any:
    """A ``--set`` value as TOML; ``.5`` and ``5.``, which TOML refuses, are read as the
    numbers they mean; anything else TOML cannot read is a bare word (fenton)."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        if _LOOSE_NUMBER.fullmatch(text):
            return float(text)
        return text


#: the ``--set`` value that removes a key, so that it takes its default
DEFAULT_VALUE = "default"


def apply_overrides(data: dict, overrides: list[str] | tuple[str, ...]) -> dict:
    """Apply ``KEY=VALUE`` strings (``farfield.order=4``, ``gauges.x=[1.0,2.5]``); the value
    ``default`` removes the key, so it takes its default (``wave.period=default`` with
    ``wave.wavelength=5.0`` switches a scene from period to wavelength)."""
    data = json.loads(json.dumps(data))
    for item in overrides or ():
        if "=" not in item:
            raise SceneError(item, None, "an override of the form section.key=value")
        key, text = item.split("=", 1)
        key = key.strip()
        if "\n" in text or "\r" in text:   # TOML would read the first line and drop the rest
            raise SceneError(key, text, "a value on one line (one KEY=VALUE per --set)")
        parts = key.split(".")
        if len(parts) != 2 or parts[0] not in SECTIONS:
            hint = did_you_mean(parts[0], SECTIONS) if len(parts) == 2 else ""
            raise SceneError(key, text, f"section.key with a section among {sorted(SECTIONS)};"
                                        f"{hint}".rstrip(";"))
        section, name = parts
        if text.strip() == DEFAULT_VALUE:   # back to the key's default (wave.period: unset, for a wavelength)
            if name not in {f.name for f in dataclasses.fields(SECTIONS[section])}:   # as a value would be
                raise SECTIONS[section].unknown_key(section, name, text)
            if isinstance(data.get(section), dict):   # and no section created for it
                data[section].pop(name, None)
            continue
        table = data.setdefault(section, {})
        if not isinstance(table, dict):
            raise SceneError(section, table, "a table")
        table[name] = _parse_value(text.strip())
    return data


def sections_added_by(path: str | Path, overrides: list[str] | tuple[str, ...] = ()) -> list[str]:
    """Sections that ``--set`` overrides create because the scene file lacks them (so
    ``--set sph.dp=0.04`` on a far-field scene builds an SPH subdomain of default settings).
    Call after :func:`load_scene` has accepted the file and overrides."""
    raw = _read_toml(path)
    added = []
    for section, _, text in _accepted_overrides(overrides):
        if text == DEFAULT_VALUE:   # creates nothing (apply_overrides)
            continue
        if section not in raw and section not in added:
            added.append(section)
    return added


def _accepted_overrides(overrides) -> list[tuple[str, str, str]]:
    """(section, key, stripped value text) of ``KEY=VALUE`` overrides that
    :func:`apply_overrides` has accepted (so each splits as it does)."""
    out = []
    for item in overrides or ():
        key, text = item.split("=", 1)
        section, name = key.strip().split(".")
        out.append((section, name, text.strip()))
    return out


def key_origins(path: str | Path, overrides: list[str] | tuple[str, ...] = ()) -> dict[str, dict[str, str]]:
    """Who set each key: {section: {key: 'file' | '--set'}}; a key of neither takes its default.
    Call after :func:`load_scene` has accepted the file and overrides."""
    raw = _read_toml(path)
    out = {sec: {k: "file" for k in table} for sec, table in raw.items() if isinstance(table, dict)}
    for section, name, text in _accepted_overrides(overrides):
        if text == DEFAULT_VALUE:
            out.get(section, {}).pop(name, None)
        else:
            out.setdefault(section, {})[name] = "--set"
    return out


def _read_toml(path: str | Path) -> dict:
    """A scene file's tables: UTF-8, with the byte-order mark Windows editors write allowed
    (tomllib refuses it as an invalid statement at line 1)."""
    return tomllib.loads(Path(path).read_text(encoding="utf-8-sig"))


def load_scene(path: str | Path, overrides: list[str] | tuple[str, ...] = ()) -> Scene:
    """Read, override and validate a scene file."""
    path = Path(path)
    try:
        raw = _read_toml(path)
    except FileNotFoundError:
        raise SceneError("scene", str(path), "an existing TOML file") from None
    except tomllib.TOMLDecodeError as exc:
        raise SceneError("scene", str(path), f"valid TOML ({exc})") from None
    except IsADirectoryError:
        raise SceneError("scene", str(path), "a TOML file, not a folder (the bundled scenes are "
                                             "configs/*.toml)") from None
    except UnicodeDecodeError:
        raise SceneError("scene", str(path), "a UTF-8 text (TOML) file") from None
    except OSError as exc:
        raise SceneError("scene", str(path), f"a readable TOML file ({exc.strerror})") from None
    return scene_from_dict(apply_overrides(raw, overrides), name=path.stem)


@lru_cache(maxsize=8)
def _by_rule_json(scene: Scene) -> str:
    """``coupler.build.resolved_by_rule`` of the scene as JSON {section: {key: value}}, with
    the far-field step the run takes."""
    from coupler.build import resolved_by_rule
    from coupler.cost import farfield_cost

    dt = farfield_cost(scene)["dt"] if scene.farfield is not None and scene.wave is not None else None
    values = {section: {key: value for key, (value, _rule) in keys.items()}
              for section, keys in resolved_by_rule(scene, dt).items()}
    return json.dumps(values, sort_keys=True, separators=(",", ":"))


def scene_from_dict(data: dict, name: str = "scene") -> Scene:
    if not isinstance(data, dict):
        raise SceneError("scene", data, "a TOML document of tables")
    unknown = sorted(set(data) - set(SECTIONS))
    if unknown:
        raise SceneError(unknown[0] or '""', data[unknown[0]],
                         f"unknown section;{did_you_mean(unknown[0], SECTIONS)} allowed: {sorted(SECTIONS)}")
    for key in REQUIRED:
        if key not in data:
            keys = ", ".join(f.name for f in dataclasses.fields(SECTIONS[key]))
            raise SceneError(key, ABSENT, f"every scene needs one ({keys}); an empty one takes the defaults")
    sections = {key: cls.from_table(key, data[key]) for key, cls in SECTIONS.items() if key in data}
    scene = Scene(name=name, **sections)
    _validate_scene(scene)
    return scene


def _validate_scene(s: Scene) -> None:
    if s.farfield is not None and s.wave is None:
        raise SceneError("wave", ABSENT, "the far field needs a target wave (wave.theory, height, period or wavelength, depth)")
    if s.sph is not None and s.sph.inlet != "none" and s.wave is None:
        raise SceneError("wave", ABSENT, f"sph.inlet = '{s.sph.inlet}' needs a target wave (wave.theory, "
                                        "height, period or wavelength, depth)")
    if s.wave is not None:
        _validate_wave(s)
    if s.farfield is not None:
        _validate_farfield(s)
    elif s.gauges is not None and s.gauges.x:
        raise SceneError("gauges.x", list(s.gauges.x), "far-field gauges need a [farfield] section")
    if s.coupling is not None:
        c = s.coupling
        if c.transport == "file" and c.file is None:
            raise SceneError("coupling.file", None, "a kinematics.nc path when coupling.transport = 'file'")
        if s.sph is None:
            raise SceneError("coupling", s.coupling.to_table(), "a [coupling] section only with [sph]")
        if s.farfield is None and c.transport in ("inprocess", "mpi"):
            raise SceneError("coupling.transport", c.transport,
                             "'inprocess' and 'mpi' need a [farfield]; remove [coupling] for an analytic source")
        if c.ramp_periods > 0 and c.sph_start is None:
            raise SceneError("coupling.ramp_periods", c.ramp_periods,
                             "0 unless coupling.sph_start is set (the ramp starts there)")
        # the time loop takes a time within 1e-9 max(duration, 1) s of the end as the end
        if c.sph_start is not None and not c.sph_start < s.run.duration - 1e-9 * max(s.run.duration, 1.0):
            raise SceneError("coupling.sph_start", c.sph_start, f"< run.duration = {s.run.duration:g} s "
                             f"(by more than {1e-9 * max(s.run.duration, 1.0):.3g} s)")
        if c.sph_start is not None and s.farfield is None and c.transport != "file":
            raise SceneError("coupling.sph_start", c.sph_start,
                             "unset with an analytic source (it ramps from t = 0: sph.ramp_periods)")
    if s.sph is not None:
        _validate_sph(s)
    check_combinations(s)


def _raschii_length(w) -> float:
    """Wavelength of the scene's wave as raschii solves it, so that a wave raschii cannot
    solve is refused as bad input (not a traceback mid-build). ``scene_wave`` is cached:
    the model reuses this solution."""
    from numpy.linalg import LinAlgError
    from raschii.common import RaschiiError

    from potential_flow.waves import scene_wave
    try:
        return float(scene_wave(w, False).length)
    except (RaschiiError, ArithmeticError, ValueError, LinAlgError) as exc:
        L = w.length_estimate
        ur = ursell_number(w.height, w.depth, L)
        lever = (f"wave.fenton_order = {w.fenton_order}" if w.theory == "fenton"
                 else f"wave.theory = {w.theory!r}")
        long_wave = (f"; at Ursell number {ur:.3g} the wave is close to solitary: a shorter "
                     f"{'wave.period' if w.period is not None else 'wave.wavelength'} also helps"
                     if ur > URSELL_NEAR_SOLITARY else "")
        raise SceneError("wave.height", w.height,
                         f"a height raschii's {w.theory} solver can solve with {lever} (it failed: "
                         f"{type(exc).__name__}); the highest steady wave is about "
                         f"{limiting_height(w.depth, L):.4g} m at depth {w.depth} m and L = {L:.4g} m: "
                         "lower wave.height" + (" or raise wave.fenton_order" if w.theory == "fenton" else "")
                         + long_wave) from None


def _stokes2_truncation(w) -> float | None:
    """``potential_flow.waves.stokes2_truncation`` of the scene's wave; None where raschii's
    Stokes series cannot be evaluated (the height check then speaks)."""
    from potential_flow.waves import stokes2_truncation

    try:
        return stokes2_truncation(w.height, w.depth, period=w.period, length=w.wavelength, g=w.gravity)
    except (ArithmeticError, ValueError):
        return None


def limit_wavelength(w) -> float:
    """The wavelength the highest-steady-wave limit is taken at: as given, or, given the
    period, raschii's (nonlinear, up to ~9 % longer than the linear estimate; cached)."""
    return w.wavelength if w.wavelength is not None else _raschii_length(w)


def _validate_wave(s: Scene) -> None:
    w = s.wave
    try:
        L = w.length_estimate
        if not (math.isfinite(L) and L > 0.0):   # a subnormal period: omega = inf, Newton gives NaN
            raise ArithmeticError(L)
    except (ArithmeticError, ValueError):      # dispersion unsolvable in floating point
        key, value = ("wave.period", w.period) if w.period is not None else ("wave.wavelength", w.wavelength)
        raise SceneError(key, value, f"a value for which linear dispersion can be solved at depth "
                                     f"{w.depth} m and g = {w.gravity} m s-2") from None
    kh = 2.0 * math.pi * w.depth / L
    if kh > MAX_KH:
        raise SceneError("wave.depth", w.depth,
                         f"<= {MAX_KH * L / (2 * math.pi):.4g} m for this wave (k h <= {MAX_KH:g}; here "
                         f"{kh:.3g} at L = {L:.4g} m): the wave does not feel a bed deeper than about L / 2, "
                         "and past k h ~ 35 raschii's waves cannot be evaluated in floating point")
    hmax = breaking_height(w.depth, L)
    if w.height >= hmax:
        raise SceneError("wave.height", w.height,
                         f"below the breaking limit {hmax:.4g} m for depth {w.depth} m and L = {L:.4g} m")
    # the theory's validity first (linear L, no raschii solve): raschii's Stokes series fail
    # with arithmetic errors far outside it, which would read as a height problem
    if w.theory in ("stokes2", "stokes5"):
        ur = ursell_number(w.height, w.depth, L)
        if ur > URSELL_STOKES_MAX:
            raise SceneError("wave.theory", w.theory,
                             f"Stokes theory needs Ursell number H L^2/h^3 <= {URSELL_STOKES_MAX} "
                             f"(here {ur:.3g}); use 'fenton'")
    if w.theory == "airy" and w.height / L > 0.02:
        raise SceneError("wave.theory", w.theory,
                         f"Airy (linear) theory needs steepness H/L <= 0.02 (here {w.height / L:.3g}); "
                         "use 'stokes2', 'stokes5' or 'fenton'")
    # far above the limit at the linear L, no wave of this period is solved for its length
    L_wave = limit_wavelength(w) if w.height < 1.2 * limiting_height(w.depth, L) else L
    hlim = limiting_height(w.depth, L_wave)
    if w.height >= hlim:
        raise SceneError("wave.height", w.height,
                         f"below the highest steady wave {hlim:.4g} m for depth {w.depth} m and "
                         f"L = {L_wave:.4g} m (Williams 1981; the breaking rules allow {hmax:.4g} m, but "
                         "no steady wave exists above this)")
    if w.theory == "stokes2":   # the theory's own truncation, below the limit
        trunc = _stokes2_truncation(w)
        if trunc is not None and trunc > STOKES2_TRUNCATION_MAX:
            raise SceneError("wave.theory", w.theory,
                             f"a Stokes-2 wave whose profile is within {100 * STOKES2_TRUNCATION_MAX:g} % of H of "
                             f"the 5th-order one; at H = {w.height:g} m it is {100 * trunc:.1f} % off (too steep for "
                             "2nd order): use 'stokes5' or 'fenton'")
    if w.theory == "fenton":
        _raschii_length(w)      # cached; refuses a wave raschii cannot solve
    if s.bathymetry is not None:
        h0 = s.bathymetry.h[0]
        if abs(h0 - w.depth) > 1e-9 * w.depth:
            raise SceneError("bathymetry.h[0]", h0, f"equal to wave.depth = {w.depth} (the generation depth)")


def _validate_farfield(s: Scene) -> None:
    ff = s.farfield
    lay = s.farfield_layout()
    dx = lay["wavelength"] / ff.points_per_wavelength
    length = lay["length"]
    if not length <= MAX_FARFIELD_LENGTH:   # the domain grows to hold the gauges, the inlet, the bathymetry
        key = length_key(s)
        raise SceneError(key, key_value(s, key), f"a far field at most {MAX_FARFIELD_LENGTH:g} m long; sized by "
                                                 f"{lay['sized_by']}, it would be {length:.4g} m")
    if length < 4 * dx:
        raise SceneError("farfield.length", length, f">= 4 dx = {4 * dx:.4g} m")
    zones = lay["generation"] + lay["absorption"]
    if ff.boundary == "relaxation" and zones >= length:
        # name the key the scene set: the length, else a zone (a zone's rule, 2 L, is no key)
        key, value = (("farfield.length", ff.length) if ff.length is not None else
                      ("farfield.absorption_zone", ff.absorption_zone) if ff.absorption_zone is not None else
                      ("farfield.generation_zone", ff.generation_zone))
        raise SceneError(key, value, f"a domain longer than its relaxation zones: generation "
                                     f"{lay['generation']:.4g} m + absorption {lay['absorption']:.4g} m = "
                                     f"{zones:.4g} m against farfield.length {length:.4g} m")
    if s.gauges is not None:
        for i, x in enumerate(s.gauges.x):
            if x < 0.0 and ff.length is None and ff.boundary != "periodic":
                raise SceneError(f"gauges.x[{i}]", x, "x >= 0 (the far field starts at x = 0; without "
                                 "farfield.length it extends to hold every gauge)")
            if not (0.0 <= x <= length):
                raise SceneError(f"gauges.x[{i}]", x, f"inside the far-field domain, 0 <= x <= {length:.4g} m")
    if s.kinematics is not None:
        for i, x in enumerate(s.kinematics.x):
            if not (0.0 <= x <= length):
                raise SceneError(f"kinematics.x[{i}]", x, f"inside the far-field domain, 0 <= x <= {length:.4g} m")
        # levels below the bed of every written column have no water (above the crest a
        # level is dry by design and written as NaN)
        depth = s.wave.depth
        if s.bathymetry is not None and s.kinematics.x:
            import numpy as np

            depth = float(np.min(np.interp(s.kinematics.x, s.bathymetry.x, s.bathymetry.h)))
        for i, z in enumerate(s.kinematics.z):
            if z < -depth:
                where = " along kinematics.x" if s.bathymetry is not None else ""
                raise SceneError(f"kinematics.z[{i}]", z, f"at or above the bed, z >= {-depth:.4g} m "
                                 f"(the shallowest depth{where}; z is measured up from still water)")
    inlet_x = lay.get("inlet_x")
    if s.sph is not None and inlet_x is not None and (s.coupling is None or s.coupling.transport != "file"):
        lo = s.sph.resolved_buffer_width
        hi = length - lay["absorption"]
        if not (lo <= inlet_x <= hi):
            raise SceneError("coupling.inlet_x", inlet_x,
                             f"inside the far field with the SPH buffer ({lo:.4g} m wide) upstream of it and "
                             f"ahead of the absorption zone: {lo:.4g} <= x <= {hi:.4g} m")
    if s.bathymetry is not None:
        if s.bathymetry.x[0] > 0.0 or s.bathymetry.x[-1] < length:
            raise SceneError("bathymetry.x", list(s.bathymetry.x),
                             f"breakpoints covering the far-field domain [0, {length:.4g}] m")


def _validate_sph(s: Scene) -> None:
    sph = s.sph
    if sph.inlet != "none":
        W = sph.resolved_buffer_width
        if W < sph.support:
            raise SceneError("sph.buffer_width", W,
                             f">= the kernel support 2h = {sph.support:.4g} m (dp = {sph.dp}, coefh = {sph.coefh})")
        if s.wave is not None and abs(sph.water_depth - s.wave.depth) > 1e-9:
            raise SceneError("sph.water_depth", sph.water_depth, f"equal to wave.depth = {s.wave.depth}")
        if s.wave is not None:
            crest = s.wave.height
            if sph.water_depth + 1.5 * crest > sph.tank_height:
                raise SceneError("sph.tank_height", sph.tank_height,
                                 f">= water_depth + 1.5 H = {sph.water_depth + 1.5 * crest:.4g} m")
        if s.farfield is not None and s.bathymetry is not None:
            # the far-field depth under the inlet: coupler.scene_rules._flat_bed_under_the_inlet
            if sph.inlet == "inout_u_plus":
                raise SceneError("sph.inlet", sph.inlet,
                                 "'uw' or 'u' with a [bathymetry]: InOut U+'s outlet imposes the analytic "
                                 "target wave, which the far field's bathymetry changes before it reaches "
                                 "the SPH tank")
    if sph.damping_length >= sph.tank_length:
        raise SceneError("sph.damping_length", sph.damping_length, f"< sph.tank_length = {sph.tank_length}")
    if not math.isfinite(sph.dp):
        raise SceneError("sph.dp", sph.dp, "a finite spacing")
