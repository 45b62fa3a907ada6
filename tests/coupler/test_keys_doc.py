"""docs/scene_keys.md is the schema's own reference: regenerated, it must equal the file."""
from pathlib import Path

from coupler.keys_doc import keys_markdown
from coupler.scene import SECTIONS

DOC = Path(__file__).resolve().parents[2] / "docs" / "scene_keys.md"


def test_the_key_reference_is_current():
    assert DOC.read_text() == keys_markdown(), \
        "docs/scene_keys.md is behind the schema: python -m coupler.keys_doc > docs/scene_keys.md"


def test_every_key_is_in_the_reference_with_a_meaning():
    import dataclasses

    text = DOC.read_text()
    for name, cls in SECTIONS.items():
        for f in dataclasses.fields(cls):
            assert f"| `{name}.{f.name}` |" in text
            assert f.metadata.get("doc", "").strip(), f"{name}.{f.name} has no doc"
