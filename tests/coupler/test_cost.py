"""check's particle counts (coupler.cost, formulas) against the particles the models build."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from coupler.cost import sph_particle_counts
from coupler.scene import load_scene
from sph.particles import BOUNDARY, BUFFER, FLUID

CONFIGS = Path(__file__).resolve().parents[2] / "configs"


def built_counts(scene) -> dict:
    if scene.sph.inlet != "none":
        from sph.inlets import build_flume

        model = build_flume(scene.sph)
    else:
        from sph.model import SPHModel

        model = SPHModel.from_scene(scene)
    kind = model.particles.ptype
    counts = {name: int(np.count_nonzero(kind == k))
              for name, k in (("fluid", FLUID), ("boundary", BOUNDARY), ("buffer", BUFFER))}
    return {**counts, "total": int(model.particles.n)}


@pytest.mark.parametrize("name, sets", [
    ("dam_break", ["sph.dp=0.03"]),
    ("dam_break", ["sph.dp=0.025", "sph.boundary_layers=3"]),
    ("still_water", []),
    ("coupled_stokes2", []),
    ("stokes2_intermediate", ["sph.dp=0.05"]),
    ("stokes2_intermediate", ["sph.dp=0.035", "sph.inlet='u'", "sph.buffer_width=0.21"]),
    ("stokes2_intermediate", ["sph.dp=0.05", "sph.inlet='inout_u_plus'"]),
    ("stokes2_intermediate", ["sph.dp=0.045", "sph.inlet='inout_u_plus'", "sph.damping_length=0.1"]),
])
def test_estimated_counts_equal_the_built_particles(name, sets):
    scene = load_scene(CONFIGS / f"{name}.toml", sets)
    assert sph_particle_counts(scene.sph) == built_counts(scene)
