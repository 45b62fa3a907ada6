"""Explicit Runge-Kutta time stepping from a Butcher tableau (classical RK4 by default).

Classical fourth-order Runge-Kutta (Kutta 1901; Hairer, Norsett & Wanner, Solving ODEs I,
table 1.2): c = (0, 1/2, 1/2, 1), b = (1/6, 1/3, 1/3, 1/6), a21 = a32 = 1/2, a43 = 1.
"""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class ButcherTableau:
    a: tuple
    b: tuple
    c: tuple

    @property
    def stages(self) -> int:
        return len(self.b)


RK4 = ButcherTableau(
    a=((), (0.5,), (0.0, 0.5), (0.0, 0.0, 1.0)),
    b=(1 / 6, 1 / 3, 1 / 3, 1 / 6),
    c=(0.0, 0.5, 0.5, 1.0),
)


def rk_step(rhs, t: float, y: tuple, dt: float, tableau: ButcherTableau = RK4,
            stage_hook=None) -> tuple:
    """One explicit RK step for a state given as a tuple of arrays.

    ``rhs(t, y) -> tuple`` of the same structure. Returns the new state.
    ``stage_hook(t_stage, y_stage)``, if given, may modify each intermediate stage state in
    place before its right-hand side is evaluated (OceanWave3D applies the relaxation
    zones there, Runge_Kutta_4.f90); it is not applied to the final state.
    """
    ks = []
    for s in range(tableau.stages):
        ys = tuple(yi.copy() for yi in y)
        for j, a in enumerate(tableau.a[s]):
            if a != 0.0:
                for yi, kj in zip(ys, ks[j]):
                    yi += (a * dt) * kj
        if stage_hook is not None and s > 0:
            stage_hook(t + tableau.c[s] * dt, ys)
        ks.append(rhs(t + tableau.c[s] * dt, ys))
    out = tuple(yi.copy() for yi in y)
    for bs, k in zip(tableau.b, ks):
        for yi, ki in zip(out, k):
            yi += (bs * dt) * ki
    return out
