"""The scene-key reference, ``docs/scene_keys.md``, generated from the schema.

Every section of :data:`coupler.scene.SECTIONS` with each key's default, units, allowed
values (range or choices, from the key's ``option``) and meaning (its ``doc``). Write it
with ``python -m coupler.keys_doc > docs/scene_keys.md``;
``tests/coupler/test_keys_doc.py`` fails when the file and the schema part.
"""
from __future__ import annotations

import dataclasses
import typing

from coupler.schema import _describe_range, _type_name

HEADER = """# Scene keys

Generated from the schema (`coupler/scene.py`) by `python -m coupler.keys_doc > docs/scene_keys.md`;
a test fails when this file falls behind. SI units throughout. Any key can be overridden on
the command line: `--set section.key=VALUE` (a TOML value: `--set gauges.x=[1.0,2.5]`,
`--set wave.theory=fenton`). A section the scene leaves out is not built (a scene without
`[sph]` runs no SPH); `[run]` is required (an empty one takes the defaults). Defaults
written `None` are resolved by a rule the meaning column gives; `wavecouple check SCENE`
prints the resolved values.
"""


def _allowed(f, hint) -> str:
    meta = f.metadata
    if meta.get("choices"):
        return ", ".join(f"`{c}`" for c in meta["choices"])
    return f"{_kind(hint)} {_describe_range(meta)}".strip()


def _kind(hint) -> str:
    """float, list of float (tuple[float, ...]), list of [float, float], float (float | None)."""
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if origin is None:
        return _type_name(hint)
    if origin is tuple and len(args) == 2 and args[1] is Ellipsis:
        return f"list of {_kind(args[0])}"
    if origin is tuple:
        return "[" + ", ".join(_kind(a) for a in args) + "]"
    return " or ".join(_kind(a) for a in args if a is not type(None))


def _default(f) -> str:
    if f.default is dataclasses.MISSING:
        return "required"
    v = f.default
    return f"`{list(v) if isinstance(v, tuple) else v!r}`"


def keys_markdown() -> str:
    from coupler.scene import SECTIONS

    out = [HEADER]
    for name, cls in SECTIONS.items():
        doc = (cls.__doc__ or "").strip().splitlines()
        out.append(f"\n## [{name}]\n")
        if doc and not doc[0].startswith(cls.__name__ + "("):
            out.append(f"{doc[0]}\n")
        out.append("| key | default | units | allowed | meaning |")
        out.append("|---|---|---|---|---|")
        hints = typing.get_type_hints(cls)
        for f in dataclasses.fields(cls):
            meaning = f.metadata.get("doc", "").replace("|", "\\|")
            out.append(f"| `{name}.{f.name}` | {_default(f)} | {f.metadata.get('units', '') or '-'} | "
                       f"{_allowed(f, hints[f.name]).replace('|', 'or')} | {meaning} |")
    return "\n".join(out) + "\n"


if __name__ == "__main__":
    print(keys_markdown(), end="")
