"""A minimum spacing for Inlet UW's buffer particles (a wavecouple addition to the paper).

Buffer particles move with the imposed kinematics and feel no force: nothing keeps one from
walking into a fluid particle or into another buffer particle. Fluid particles are pushed
back by the buffer's pressure, but near the free surface that pressure is small, and the
Wendland kernel's gradient vanishes as r -> 0, so the push fades just where it is needed.
Where the SPH flow at x0 differs from the imposed one (a wave reflected back to the inlet),
buffer particles then cross x0 beside a fluid particle and the pair lives on in the fluid:
on a 0.6 m tank whose damping zone reflects half the wave (h 0.2 m, H 0.05 m, T 1 s,
dp 0.02), pairs 0.03 dp apart gathered at x0 until one blew up at 14.2 s (docs/stability.md).

Per step, after the conversions, every pair closer than ``d_min`` with a BUFFER particle in
it is moved apart along the line through the two: a buffer-fluid pair by moving the buffer
particle alone to ``d_min`` from the fluid one (the fluid's own motion is its dynamics'),
a buffer-buffer pair by moving each half the deficit (its midpoint stays). Coincident
particles part vertically; nothing is pushed below the bed's lattice row (dp / 2). The
corrections of one step are summed and applied together (one Jacobi pass); a particle left
short of ``d_min`` by a neighbour's move is met again in the next step. No particle is created or removed, so Inlet UW's exact mass stays exact.

Off by default (``sph.buffer_min_spacing = 0``): at 0.5 dp it keeps that scene stable and
moves the reference case at dp 0.02 by at most 0.08 points, but on steep waves it acts
all the time (621,018 separations on kh 1.2 at 90 % of breaking, dp 0.04) and the wave
at 0.5 L came out -13.6 % instead of -9.5 % (benchmarks/stability.py --part inlet, session 42;
docs/stability.md).
"""
from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from sph.particles import BUFFER, FLUID


def separate_buffer_pairs(ps, d_min: float, x_if: float, z_floor: float = -np.inf) -> int:
    """Move BUFFER particles of ``ps`` (in place) so that none is closer than ``d_min`` to
    another FLUID or BUFFER particle; fluid particles farther than ``d_min`` downstream of the
    interface ``x_if`` cannot be in such a pair and are not searched. No particle is pushed
    below ``z_floor`` (the bed's lattice row, dp / 2: the bed's particles are not searched)
    or, if it was already lower, below where it was. Returns the number of pairs moved apart."""
    bf = ps.ptype == BUFFER
    if d_min <= 0.0 or not bf.any():
        return 0
    cand = np.flatnonzero(bf | ((ps.ptype == FLUID) & (ps.pos[:, 0] < x_if + d_min)))
    pos = ps.pos[cand]
    pairs = cKDTree(pos).query_pairs(d_min, output_type="ndarray")
    if pairs.size == 0:
        return 0
    a, b = pairs[:, 0], pairs[:, 1]
    a_buf, b_buf = bf[cand[a]], bf[cand[b]]
    keep = a_buf | b_buf
    a, b, a_buf, b_buf = a[keep], b[keep], a_buf[keep], b_buf[keep]
    if a.size == 0:
        return 0
    d = pos[b] - pos[a]
    r = np.sqrt((d * d).sum(axis=1))
    # query_pairs includes r == d_min: a pair parted last step is not met again
    short = r < d_min * (1.0 - 1e-9)
    a, b, a_buf, b_buf, d, r = a[short], b[short], a_buf[short], b_buf[short], d[short], r[short]
    if a.size == 0:
        return 0
    coincident = r < 1e-9 * d_min
    d[coincident] = 0.0
    d[coincident, -1] = 1.0
    r[coincident] = 1.0
    unit = d / r[:, None]
    deficit = d_min - np.where(coincident, 0.0, r)
    both = a_buf & b_buf
    share_a = np.where(both, 0.5, a_buf.astype(float))
    share_b = np.where(both, 0.5, b_buf.astype(float))
    move = np.zeros_like(pos)
    np.add.at(move, a, -(share_a * deficit)[:, None] * unit)
    np.add.at(move, b, (share_b * deficit)[:, None] * unit)
    new = pos + move
    new[:, -1] = np.maximum(new[:, -1], np.minimum(pos[:, -1], z_floor))
    ps.pos[cand] = new
    return int(a.size)
