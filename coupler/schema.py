"""Declarative, validated scene sections.

A scene section is a frozen dataclass whose fields carry their own rules in
``dataclasses.field(metadata=...)``; :func:`option` builds such a field. Loading a
section from a TOML table checks, before any work starts,

* that every key is known (unknown keys are errors, with the allowed names),
* that every value has the declared type (``int`` is accepted where ``float`` is
  declared, ``bool`` never stands in for a number),
* that numbers lie in the declared range and strings in the declared choices.

Every failure raises :class:`SceneError`, which names the key, the value and what
is allowed; the CLI turns it into one message and exit code 2.
"""
from __future__ import annotations

import dataclasses
import math
import types
import typing
from typing import Any


class _Absent:
    """The value of a section the scene lacks (``SceneError(section, ABSENT, needed)``)."""

    def __repr__(self) -> str:
        return "(absent)"


ABSENT = _Absent()


class SceneError(ValueError):
    """A scene value that cannot be used: names the key, the value and what is allowed.
    With ``value`` = :data:`ABSENT` the key is a missing section and ``allowed`` says why
    the scene needs it."""

    def __init__(self, key: str, value: Any, allowed: str):
        self.key = key
        self.value = value
        self.allowed = allowed
        if value is ABSENT:
            super().__init__(f"scene section [{key}] is missing: {allowed}")
            return
        what = ("option" if key.startswith("-") else "argument" if key in ("scene", "report DIR")
                else "environment variable" if key.isupper() else "scene key")
        super().__init__(f"{what} '{key}' = {_shown(value)} is not allowed: {allowed}")


def _shown(value: Any) -> str:
    """``value`` as the message prints it: an integer of more than 16 digits (a float such
    as 1e300 given for an integer key) as that float, not as its 301 digits."""
    if isinstance(value, int) and not isinstance(value, bool) and abs(value) >= 10 ** 16:
        return repr(float(value))
    return repr(value)


def option(default: Any = dataclasses.MISSING, *, doc: str = "", units: str = "",
           ge: float | None = None, gt: float | None = None,
           le: float | None = None, lt: float | None = None,
           choices: tuple | None = None, min_len: int | None = None,
           max_len: int | None = None):
    """A section field with its validation rules and documentation."""
    meta = dict(doc=doc, units=units, ge=ge, gt=gt, le=le, lt=lt,
                choices=choices, min_len=min_len, max_len=max_len)
    if isinstance(default, (list, dict)):
        raise TypeError("use a tuple for sequence defaults")
    return dataclasses.field(default=default, metadata=meta)


def _type_name(tp) -> str:
    return getattr(tp, "__name__", str(tp)).replace("NoneType", "none")


def _describe_range(meta: dict) -> str:
    parts = []
    if meta.get("ge") is not None:
        parts.append(f">= {meta['ge']}")
    if meta.get("gt") is not None:
        parts.append(f"> {meta['gt']}")
    if meta.get("le") is not None:
        parts.append(f"<= {meta['le']}")
    if meta.get("lt") is not None:
        parts.append(f"< {meta['lt']}")
    return " and ".join(parts)


def _check_number(key: str, value: Any, want_int: bool, meta: dict) -> float | int:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise SceneError(key, value, f"a number ({'integer' if want_int else 'real'})"
                         + (f" {_describe_range(meta)}" if _describe_range(meta) else ""))
    if want_int and not isinstance(value, int):
        if float(value).is_integer():
            value = int(value)
        else:
            raise SceneError(key, value, "an integer" + (f" {_describe_range(meta)}"
                                                         if _describe_range(meta) else ""))
    if not want_int:
        value = float(value)
        if not math.isfinite(value):
            raise SceneError(key, value, "a finite number")
    rng = _describe_range(meta)
    ok = True
    if meta.get("ge") is not None and not value >= meta["ge"]:
        ok = False
    if meta.get("gt") is not None and not value > meta["gt"]:
        ok = False
    if meta.get("le") is not None and not value <= meta["le"]:
        ok = False
    if meta.get("lt") is not None and not value < meta["lt"]:
        ok = False
    if not ok:
        raise SceneError(key, value, f"a number {rng}")
    if meta.get("choices") is not None and value not in meta["choices"]:
        raise SceneError(key, value, f"one of {list(meta['choices'])}")
    return value


def _coerce(key: str, value: Any, tp, meta: dict) -> Any:
    origin = typing.get_origin(tp)
    args = typing.get_args(tp)
    # Optional[X] / X | None
    if origin in (typing.Union, types.UnionType):
        non_none = [a for a in args if a is not type(None)]
        if value is None and len(non_none) < len(args):
            return None
        errors = []
        for a in non_none:
            try:
                return _coerce(key, value, a, meta)
            except SceneError as exc:
                errors.append(exc)
        raise errors[-1]
    if tp is float or tp is int:
        return _check_number(key, value, tp is int, meta)
    if tp is bool:
        if not isinstance(value, bool):
            raise SceneError(key, value, "true or false")
        return value
    if tp is str:
        if not isinstance(value, str):
            raise SceneError(key, value, "a string" + (f", one of {list(meta['choices'])}"
                                                       if meta.get("choices") else ""))
        if meta.get("choices") is not None and value not in meta["choices"]:
            raise SceneError(key, value, f"one of {list(meta['choices'])}")
        return value
    if origin is tuple:
        if not isinstance(value, (list, tuple)):
            hint = f" in brackets, e.g. [{value!r}] (quoted on the command line: --set '{key}=[{value!r}]')" \
                if isinstance(value, (int, float)) and not isinstance(value, bool) else ""
            raise SceneError(key, value, "a list" + hint)
        n_min, n_max = meta.get("min_len"), meta.get("max_len")
        if n_min is not None and len(value) < n_min:
            raise SceneError(key, value, f"a list of at least {n_min} entries")
        if n_max is not None and len(value) > n_max:
            raise SceneError(key, value, f"a list of at most {n_max} entries")
        elem = args[0] if args else Any
        inner_meta = {k: meta.get(k) for k in ("ge", "gt", "le", "lt", "choices")}
        out = []
        for i, v in enumerate(value):
            out.append(_coerce(f"{key}[{i}]", v, elem, inner_meta) if elem is not Any else v)
        return tuple(out)
    raise TypeError(f"unsupported field type {tp!r} for {key}")


def did_you_mean(word: str, known, prefix: str = "") -> str:
    """' did you mean 'PREFIXmatch'?' for the known name closest to ``word`` (case folded;
    difflib's ratio >= 0.6), or '' when none is close."""
    import difflib

    folded = {k.lower(): k for k in known}
    match = difflib.get_close_matches(word.lower(), list(folded), n=1)
    return f" did you mean '{prefix}{folded[match[0]]}'?" if match else ""


def _two_d_note(key: str) -> str:
    """A note for keys of a third dimension (``farfield.ny``, ``sph.tank_width``)."""
    k = key.lower()
    third = k in ("y", "ny", "dy", "ly", "v", "width") or k.startswith(("y_", "ny_")) or k.endswith(("_y", "_width"))
    return " scenes are 2D (x, z) in this version, with no y direction;" if third else ""


class Section:
    """Mixin for frozen dataclass sections: loading from a TOML table, and back."""

    @classmethod
    def unknown_key(cls, name: str, key: str, value: Any) -> SceneError:
        """The error for ``key``, which section [``name``] does not have: a "did you mean" and
        the keys it knows."""
        fields = [f.name for f in dataclasses.fields(cls)]
        return SceneError(f"{name}.{key}", value, f"unknown key;{did_you_mean(key, fields, name + '.')}"
                                                  f"{_two_d_note(key)} [{name}] knows {sorted(fields)}")

    @classmethod
    def from_table(cls, name: str, table: Any):
        if not isinstance(table, dict):
            raise SceneError(name, table, f"a table [{name}]")
        hints = typing.get_type_hints(cls)
        fields = {f.name: f for f in dataclasses.fields(cls)}
        unknown = sorted(set(table) - set(fields))
        if unknown:
            raise cls.unknown_key(name, unknown[0], table[unknown[0]])
        kwargs = {}
        for fname, f in fields.items():
            key = f"{name}.{fname}"
            if fname in table:
                kwargs[fname] = _coerce(key, table[fname], hints[fname], dict(f.metadata))
            elif f.default is dataclasses.MISSING:
                raise SceneError(key, None, "a value is required")
        obj = cls(**kwargs)
        obj.validate(name)
        return obj

    def validate(self, name: str) -> None:
        """Cross-field checks of one section; override where needed."""

    def to_table(self) -> dict:
        out = {}
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if v is None:
                continue
            out[f.name] = list(v) if isinstance(v, tuple) else v
        return out

    @classmethod
    def describe(cls) -> list[tuple[str, str, str]]:
        """(key, default, doc) rows for documentation and ``check``."""
        rows = []
        for f in dataclasses.fields(cls):
            d = "required" if f.default is dataclasses.MISSING else repr(f.default)
            units = f.metadata.get("units", "")
            rows.append((f.name, d, (f.metadata.get("doc", "") + (f" [{units}]" if units else ""))))
        return rows
