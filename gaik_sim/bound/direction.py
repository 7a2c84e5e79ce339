"""Cells of reach directions, for arms with the paper's layout: the objective's weights, the first grid, splits
and a point's states (the argument: the package docstring, steps 1 to 4)."""

from __future__ import annotations

import numpy as np

from ..kinematics.inverse import reach_length_m
from ..problems.analytic import ExactProblem
from ..search.relaxation import cap_rad, wrist_turn_factor
from .ball import MAX_BOX_ROWS, ball_rows
from .enclose import arm_enclosure, cell_directions, direction_box, omega_pieces
from .polar import polar_weights
from .settings import BOUND_OBJECTIVES, BoundSettings

__all__ = ["bound_weights", "initial_cells", "point_states", "split_cells"]


def bound_weights(problem: ExactProblem) -> tuple[np.ndarray, float | np.ndarray, int]:
    """(arm weights, wrist weight(s), DP mode) of the objective: A is a sum (mode 0) of w_i |d q_i|
    [per rad] plus w_wrist * angle(v_a, v_b); E (mode 3) the same sum with the larger of that wrist term
    (w_wrist[0]) and the polar bound (`polar.polar_cost`, weights w_wrist[1:5]); T (mode 1) a max of
    |d q_i| / velocity_i and angle / v_wrist; FF_combined's segment part (mode 2) both: arm weights (6,)
    and wrist weights (2,), the sum's (w_E e_i + w_A, the wrist's least per rad of v, min_k (w_E e_k +
    w_A) / s_k) then the max's (w_T / velocity_i, w_T / v_wrist), in the paper's mixed units per rad
    (`criteria.paper.Weights`)."""
    robot, s = problem.robot, wrist_turn_factor(problem.robot)
    vel = np.radians(robot.velocity_deg_s)
    v_wrist = vel[3] + vel[4] + s * vel[5]  # v turns at most this fast [rad/s]
    if problem.objective == "combined":
        wt = problem.weights
        per_rad = wt.combined_E * wt.E_scale * robot.energy_Ws_per_deg * (180.0 / np.pi)
        per_rad = per_rad + wt.combined_A
        turn = min(per_rad[3], per_rad[4], per_rad[5] / s)
        arm = np.concatenate([per_rad[:3], wt.combined_T / vel[:3]])
        return arm * (1 - 1e-12), np.array([turn, wt.combined_T / v_wrist]) * (1 - 1e-12), 2
    if problem.objective == "angle":
        return np.ones(3), min(1.0, 1.0 / s) * (1 - 1e-12), 0
    if problem.objective == "energy":
        e = robot.energy_Ws_per_deg * (180.0 / np.pi)
        turn = min(e[3], e[4], e[5] / s) * (1 - 1e-12)
        rho_max = max(abs(robot.lower_rad[4]), abs(robot.upper_rad[4]))
        if rho_max + np.arcsin(s) >= np.pi * (1 - 1e-9):  # rho = zeta0 - zeta could wrap: turn only
            return e[:3] * (1 - 1e-12), turn, 0
        return e[:3] * (1 - 1e-12), np.concatenate([[turn], polar_weights(e[3:], s)]), 3
    if problem.objective == "time":
        return (1.0 / vel[:3]) * (1 - 1e-12), (1.0 / v_wrist) * (1 - 1e-12), 1
    raise ValueError(
        f"objective={problem.objective!r}, expected one of {', '.join(BOUND_OBJECTIVES)}"
    )


def _states_from_boxes(robot, n_cells, lo, hi, ok, cells, dist):
    """States from per-row enclosures (rows of cells `cells` of n_cells, their boxes `dist` [m] from the
    point): hull per (cell, branch, omega piece), and the least distance of its rows' boxes."""
    out_lo, out_hi, out_cell, out_dist = [], [], [], []
    for b in range(4):
        for plo, phi, pok in omega_pieces(
            (lo[:, b, 0], hi[:, b, 0]), robot.lower_rad[0], robot.upper_rad[0]
        ):
            keep = ok[:, b] & pok
            if not keep.any():
                continue
            rows, cell = np.flatnonzero(keep), cells[keep]
            hlo = np.full((n_cells, 3), np.inf)
            hhi = np.full((n_cells, 3), -np.inf)
            row_lo = np.column_stack([plo[rows], lo[rows, b, 1], lo[rows, b, 2]])
            row_hi = np.column_stack([phi[rows], hi[rows, b, 1], hi[rows, b, 2]])
            hd = np.full(n_cells, np.inf)
            np.minimum.at(hlo, cell, row_lo)
            np.maximum.at(hhi, cell, row_hi)
            np.minimum.at(hd, cell, dist[rows])
            hit = np.unique(cell)
            out_lo.append(hlo[hit])
            out_hi.append(hhi[hit])
            out_cell.append(hit)
            out_dist.append(hd[hit])
    if not out_cell:
        return np.empty((0, 3)), np.empty((0, 3)), np.empty(0, dtype=np.int64), np.empty(0)
    cell = np.concatenate(out_cell)
    order = np.argsort(cell, kind="stable")
    return (
        np.concatenate(out_lo)[order],
        np.concatenate(out_hi)[order],
        cell[order],
        np.concatenate(out_dist)[order],
    )


def point_states(
    robot, cells: np.ndarray, centre_m: np.ndarray, radius_m: float, settings: BoundSettings
):
    """States of one point: cells (K, 4) [lat_lo, lat_hi, lon_lo, lon_hi] [rad], the tolerance ball
    (centre_m (3,), radius_m). Returns (lo (S, 3), hi (S, 3), centre directions (S, 3), radii (S,),
    cell index (S,), distance [m] (S,)): one state per cell, arm branch and omega piece that holds a
    configuration; the distance is a lower bound of the tool point's from centre_m over the state.
    The ball's bounding cube is cut into 8 boxes, recursively, until a box is no wider than the cell's
    p-side; boxes outside the ball or with no configuration in any branch are dropped on the way. The
    cells are taken in chunks of about MAX_BOX_ROWS boxes (estimated), each hulled before the next."""
    lat_all, lon_all = (cells[:, 0], cells[:, 1]), (cells[:, 2], cells[:, 3])
    v, radius = cell_directions(lat_all, lon_all)
    vx = direction_box(lat_all, lon_all)[0]
    in_cap = vx[1] >= np.cos(cap_rad(robot)) - 1e-12  # rho's range keeps v within the cap
    target = np.maximum(
        settings.p_side_factor * reach_length_m(robot) * radius, settings.min_p_side_m
    )
    n = settings.subcells if 2 * radius_m <= settings.min_p_side_m else settings.ball_subcells
    kept = np.flatnonzero(in_cap)
    # boxes of a part: about the ball's cross-section over the box side squared (they meet a thin shell)
    boxes = n * n * np.maximum(1.0, (2.0 * radius_m / target[kept]) ** 2)
    chunk = np.floor(np.cumsum(boxes) / MAX_BOX_ROWS)
    found = [
        _chunk_states(robot, cells, kept[chunk == c], centre_m, radius_m, target, n)
        for c in np.unique(chunk)
    ]
    if not found:  # no cell in the cap
        return (
            np.empty((0, 3)),
            np.empty((0, 3)),
            np.empty((0, 3)),
            np.empty(0),
            np.empty(0, dtype=np.int64),
            np.empty(0),
        )
    lo, hi, cell_of, dist = (np.concatenate(x) for x in zip(*found, strict=True))
    return lo, hi, v[cell_of], radius[cell_of], cell_of, dist


def _chunk_states(robot, cells, kept, centre_m, radius_m, target, n):
    """`point_states`' (lo, hi, cell index, distance) of the cells `kept` (indices into cells)."""
    # Parts: n x n subcells of every cell (their rows keep the cell's index).
    t = np.arange(n + 1) / n
    i, k = np.divmod(np.arange(n * n), n)
    lat_p = cells[kept, 0:1] + (cells[kept, 1:2] - cells[kept, 0:1]) * t[None]
    lon_p = cells[kept, 2:3] + (cells[kept, 3:4] - cells[kept, 2:3]) * t[None]
    lat_p[:, -1], lon_p[:, -1] = cells[kept, 1], cells[kept, 3]  # the parts cover the cell exactly
    parts = np.stack([lat_p[:, i], lat_p[:, i + 1], lon_p[:, k], lon_p[:, k + 1]], -1).reshape(
        -1, 4
    )
    part_of = np.repeat(kept, n * n)

    def enclose(rows, p_lo, p_hi):
        return arm_enclosure(
            robot, (parts[rows, 0], parts[rows, 1]), (parts[rows, 2], parts[rows, 3]), p_lo, p_hi
        )

    return _states_from_boxes(
        robot, len(cells), *ball_rows(enclose, part_of, centre_m, radius_m, target[part_of])
    )


def initial_cells(settings: BoundSettings) -> np.ndarray:
    """The first grid (K, 4): lat_cells x lon_cells boxes over lat [-pi/2, pi/2] x lon [-pi, pi]."""
    lat = np.linspace(-np.pi / 2, np.pi / 2, settings.lat_cells + 1)
    lon = np.linspace(-np.pi, np.pi, settings.lon_cells + 1)
    la, lo = np.meshgrid(
        np.arange(settings.lat_cells), np.arange(settings.lon_cells), indexing="ij"
    )
    la, lo = la.ravel(), lo.ravel()
    return np.column_stack([lat[la], lat[la + 1], lon[lo], lon[lo + 1]])


def split_cells(cells: np.ndarray) -> np.ndarray:
    """Each cell (K, 4) cut in two across its longer side (lon measured at its widest latitude): (2K, 4)."""
    lat0, lat1, lon0, lon1 = cells.T
    cosmax = np.where((lat0 <= 0) & (lat1 >= 0), 1.0, np.maximum(np.cos(lat0), np.cos(lat1)))
    by_lat = (lat1 - lat0) >= cosmax * (lon1 - lon0)
    mlat, mlon = 0.5 * (lat0 + lat1), 0.5 * (lon0 + lon1)
    a = np.where(
        by_lat[:, None],
        np.column_stack([lat0, mlat, lon0, lon1]),
        np.column_stack([lat0, lat1, lon0, mlon]),
    )
    b = np.where(
        by_lat[:, None],
        np.column_stack([mlat, lat1, lon0, lon1]),
        np.column_stack([lat0, lat1, mlon, lon1]),
    )
    return np.stack([a, b], axis=1).reshape(-1, 4)
