"""Wave inlets of the SPH flume: the entry points the coupler uses.

* :func:`build_flume` (sph.inlet_geometry): the flume of an inlet scene, buffer
  [-W, 0], fluid downstream, bed, right wall (or outlet zone for InOut U+);
* :func:`make_inlet`: the inlet of ``cfg.inlet`` put on ``model.boundary_conditions``:

  ``uw``            :class:`sph.inlet_uw.InletUW` (Kanehira et al., the paper's method)
  ``u``             :class:`sph.inlet_u.InletU` (Tafuni et al. 2018)
  ``inout_u_plus``  :class:`sph.inlet_u.InOutUPlus` (Verbrugghe et al. 2019)

Every inlet keeps cumulative ``converted_mass`` (net buffer -> fluid), ``created``,
``removed``, a ``diagnostics()`` dict and ``model_diagnostics(model)``, which
:meth:`sph.model.SPHModel.diagnostics` merges into the model's own (``total_mass``
= fluid + buffer, ``buffer_mass``, ``converted_mass``, ``created``, ``removed``: what
coupler/sph_run.py writes to sph_diagnostics.nc).
"""
from __future__ import annotations

from sph.inlet_geometry import buffer_width, build_flume, flume_layout
from sph.inlet_u import InletU, InOutUPlus
from sph.inlet_uw import InletUW

__all__ = ["INLETS", "buffer_width", "build_flume", "flume_layout", "make_inlet"]

INLETS = {"uw": InletUW, "u": InletU, "inout_u_plus": InOutUPlus}


def make_inlet(model, cfg, kinematics, wave=None):
    """Build the inlet of ``cfg.inlet``, append it to ``model.boundary_conditions``, return it."""
    if cfg.inlet not in INLETS:
        raise ValueError(f"sph.inlet {cfg.inlet!r} has no inlet; one of {sorted(INLETS)}")
    inlet = INLETS[cfg.inlet](model, cfg, kinematics, wave)
    model.boundary_conditions.append(inlet)
    return inlet
