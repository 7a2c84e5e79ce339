"""A point's tolerance ball cut into boxes of tool points, each enclosed with every part of a cell (`ball_rows`).

The ball's bounding cube is cut into 8 boxes, recursively, until a box is no wider than its part's target
side; boxes that miss the ball, or hold no configuration of any branch for the part, are dropped on the
way (the enclosures are rigorous, so a box holding a configuration is kept in its branch).
"""

from __future__ import annotations

import numpy as np

__all__ = ["BALL_MARGIN_M", "MAX_BOX_ROWS", "ball_rows", "box_distance_m"]

# boxes a point's states are enclosed over at once (arm_enclosure holds about 0.8 kB a box at its peak)
MAX_BOX_ROWS = 2**18

BALL_MARGIN_M = (
    1e-9  # the feasibility test allows D <= limit + 1e-12 (and rounds); the balls take 1e-9 more
)


def box_distance_m(centre_m: np.ndarray, lo_m: np.ndarray, hi_m: np.ndarray) -> np.ndarray:
    """A lower bound (M,) [m] of the distance from centre_m (3,) to every point of the boxes lo_m..hi_m (M, 3):
    each gap, square, sum and the root are rounded once (at most 6 roundings, each within 2^-53
    relative), so the factor 1 - 1e-12 (and 1e-300 for underflow) keeps it below."""
    gap = np.maximum(np.maximum(lo_m - centre_m, centre_m - hi_m), 0.0)
    return np.maximum(np.sqrt(np.sum(gap * gap, axis=1)) * (1 - 1e-12) - 1e-300, 0.0)


def ball_rows(enclose, part_cell, centre_m, radius_m, target_m):
    """Rows (lo, hi, ok, cell index, distance [m]) of the enclosures `enclose(parts, p_lo, p_hi)` -> (lo, hi, ok)
    of parts (indices into part_cell, the cell of each part) over the boxes of the ball (centre_m (3,),
    radius_m) no wider than the part's target_m; the distance is a lower bound of the box's from centre_m."""
    part = np.arange(len(part_cell))
    side = 2.0 * radius_m
    box_lo = np.broadcast_to(np.asarray(centre_m, float) - radius_m, (part.size, 3)).copy()
    rows_lo, rows_hi, rows_ok, rows_cell, rows_dist = [], [], [], [], []
    offsets = np.array([[(k >> i) & 1 for i in range(3)] for k in range(8)], dtype=float)
    while part.size:
        p_lo, p_hi = box_lo - 1e-12, box_lo + side + 1e-12  # no rounding gap between boxes
        lo, hi, ok = enclose(part, p_lo, p_hi)
        alive = ok.any(axis=1)
        done = alive & (side <= target_m[part])
        rows_lo.append(lo[done])
        rows_hi.append(hi[done])
        rows_ok.append(ok[done])
        rows_cell.append(part_cell[part[done]])
        rows_dist.append(box_distance_m(centre_m, p_lo[done], p_hi[done]))
        more = alive & ~done
        if not more.any():
            break
        side *= 0.5
        part = np.repeat(part[more], 8)
        box_lo = (box_lo[more][:, None, :] + side * offsets[None]).reshape(-1, 3)
        # Keep the boxes that meet the ball (distance from the centre to the box, rounded outward).
        gap = np.maximum(np.maximum(box_lo - centre_m, centre_m - (box_lo + side)), 0.0)
        meet = np.sum(gap * gap, axis=1) * (1 - 1e-12) <= radius_m * radius_m
        part, box_lo = part[meet], box_lo[meet]
    return tuple(np.concatenate(x) for x in (rows_lo, rows_hi, rows_ok, rows_cell, rows_dist))
