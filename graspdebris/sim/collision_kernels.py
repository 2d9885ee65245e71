"""The collision monitor's every-check float passes, compiled (graspdebris/jit.py): whether any
contact is between two agent bodies, and how far each body has moved since its last exact mesh
query (sim/collision.py: the usual case, while the agents hold the debris, is "nothing to report")."""

from __future__ import annotations

import math

from ..jit import kernel


@kernel
def moves(centres, last, half_margin, distance, moved, lower):
    """moved[i] = |centres[i] - last[i]| ((x0 x0 + x1 x1) + x2 x2, then the root), lower[i] =
    distance[i] - moved[i]; -> every moved[i] < half_margin[i] (False where one is NaN)."""
    clear = True
    for i in range(centres.shape[0]):
        d0, d1, d2 = centres[i, 0] - last[i, 0], centres[i, 1] - last[i, 1], centres[i, 2] - last[i, 2]
        m = math.sqrt((d0 * d0 + d1 * d1) + d2 * d2)
        moved[i] = m
        lower[i] = distance[i] - m
        if not m < half_margin[i]:
            clear = False
    return clear


@kernel
def all_at_least(values, limit):
    """Every value >= limit (False where one is NaN)."""
    for i in range(values.shape[0]):
        if not values[i] >= limit:
            return False
    return True


@kernel
def agent_pair(geom_pairs, geom2agent):
    """Whether any contact (nc, 2) geom pair joins two agent bodies (geom2agent >= 0 for both)."""
    for k in range(geom_pairs.shape[0]):
        if geom2agent[geom_pairs[k, 0]] >= 0 and geom2agent[geom_pairs[k, 1]] >= 0:
            return True
    return False
