"""Branch and bound over cells of reach directions: states per point, the ring bound, refinement, its state.

`BoundSearch(problem, objective, limit, settings)`; `step()` runs one iteration: every open cell of
every point becomes states (`point_states`: per arm branch and omega piece, the enclosure of the arm
joints over the cell and the point's tolerance ball), `ring.ring_bounds` gives the cheapest ring and
the cheapest ring through each state; cells whose every ring costs more than `limit` are closed, and
the open cells with the lowest rings are split in two. `bound` is the best bound so far, min(ring,
limit), maximised over iterations (each is valid).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from ..kinematics.inverse import reach_length_m
from ..problems.analytic import ExactProblem
from ..search.relaxation import cap_rad, wrist_turn_factor
from .ball import BALL_MARGIN_M, ball_rows
from .enclose import arm_enclosure, cell_directions, direction_box, omega_pieces
from .polar import polar_weights
from .ring import ring_bounds

__all__ = [
    "BOUND_OBJECTIVES",
    "BoundSearch",
    "BoundSettings",
    "bound_weights",
    "cell_slack",
    "default_settings",
    "node_costs",
    "point_states",
]

BOUND_OBJECTIVES = ("time", "angle", "energy", "combined")
# boxes enclosed at once (arm_enclosure holds about 0.8 kB a box at its peak)
MAX_BOX_ROWS = 2**18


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


@dataclass(frozen=True)
class BoundSettings:
    """lat_cells x lon_cells: the first grid of cells over the sphere; p_side_factor: a tolerance ball is
    cut into boxes no wider than p_side_factor * L * (cell radius) [m] (at least min_p_side_m) so its
    enclosure shrinks with the cell; split_fraction: each iteration splits the open cells whose ring is
    below bound + split_fraction * (limit - bound), at most max_split of them (lowest first), a cell's ring
    lowered by slack_weight times its slack (`cell_slack` [objective's unit]: a cell so small that splitting
    it cannot raise its ring goes last; 0: by the ring alone). subcells: a
    cell's enclosure is the hull of those of subcells x subcells parts (interval arithmetic overestimates
    psi = s c - beta about 3 x on a whole cell, c and beta moving together; the hull of parts less), and
    ball_subcells x ball_subcells at a point whose ball is cut into boxes (its width is then mostly the
    boxes': the parts multiply their count)."""

    lat_cells: int = 12
    lon_cells: int = 24
    p_side_factor: float = 1.0
    min_p_side_m: float = 2e-4
    split_fraction: float = 0.5
    max_split: int = 4000
    subcells: int = 4
    ball_subcells: int = 4
    slack_weight: float = 0.0

    def __post_init__(self):
        if (
            min(self.lat_cells, self.lon_cells, self.max_split, self.subcells, self.ball_subcells)
            < 1
        ):
            raise ValueError(
                f"{self}: expected lat_cells, lon_cells, max_split, subcells, ball_subcells >= 1"
            )
        if (
            not 0 < self.split_fraction <= 1
            or not self.p_side_factor > 0
            or not self.min_p_side_m > 0
            or not self.slack_weight >= 0
        ):
            raise ValueError(
                f"{self}: expected 0 < split_fraction <= 1, p_side_factor > 0, min_p_side_m > 0, "
                "slack_weight >= 0"
            )

    def as_dict(self) -> dict:
        return asdict(self)


def default_settings(objective: str) -> BoundSettings:
    """The settings `bound-cycle` runs with: FF_combined weighs P9's distance, which its boxes bound (about
    their diagonal below the true one), so it cuts P9's ball 10 x finer (p_side_factor 0.1)."""
    if objective == "combined":
        return BoundSettings(p_side_factor=0.1)
    if objective == "time":
        return BoundSettings(p_side_factor=0.5, ball_subcells=2, slack_weight=1.0)
    return BoundSettings()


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


def cell_slack(lo, hi, radius, w, w_wrist, mode) -> np.ndarray:
    """How much the pair costs of states (lo, hi (S, 3) [rad], radius (S,) [rad]) may lie below those of the
    configurations they hold, per segment (S,) [objective's unit]: the weighted widths of the arm intervals
    and the wrist's weight times the radius, summed (mode 0), their max (mode 1), or both parts (mode 2)."""
    w, ww = np.asarray(w), np.atleast_1d(w_wrist)
    width = (hi - lo) * w[:3]
    if mode == 1:
        return np.maximum(width.max(axis=1), ww[0] * radius)
    slack = width.sum(axis=1) + ww[0] * radius
    if mode == 2:
        slack += np.maximum(((hi - lo) * w[3:]).max(axis=1), ww[1] * radius)
    return slack


def node_costs(problem: ExactProblem, distance_m: np.ndarray) -> np.ndarray:
    """FF_combined's node cost of states (S,): their distance bound [m] in the unit D is weighted in,
    rounded down (one rounding, within 2^-53 relative)."""
    return distance_m * problem.weights.D_scale * (1 - 1e-12)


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


class BoundSearch:
    """The branch and bound; `cells` (per point, (K, 4)) is its whole state besides the counters."""

    def __init__(
        self, problem: ExactProblem, limit: float, settings: BoundSettings = BoundSettings()
    ):
        self.problem, self.limit, self.settings = problem, float(limit), settings
        self.w, self.w_wrist, self.mode = bound_weights(problem)
        self.radius_m = problem.limit_m + BALL_MARGIN_M
        self.centre_m = problem.points_m
        self.cells = [initial_cells(settings) for _ in range(problem.n_points)]
        self.iteration = 0
        self.bound = -np.inf  # best valid bound so far
        self.last_ring = -np.inf
        self.closed = (
            0  # cells closed (every ring through them above the limit), summed over iterations
        )
        self.states_per_point: list[int] = []
        # per point: the states of its first cells, kept from the last step
        self._cached = [None] * problem.n_points

    def _point_states(self, j: int):
        """point_states of point j's cells, computing only those not cached (a cell's states depend on it alone):
        ((lo, hi, v, r, distance), cell index)."""
        prob = self.problem
        cached = self._cached[j]
        n0 = 0 if cached is None else int(cached[6])
        lo, hi, v, r, c, dist = point_states(
            prob.robot, self.cells[j][n0:], self.centre_m[j], self.radius_m[j], self.settings
        )
        if cached is None:
            return (lo, hi, v, r, dist), c
        new = (lo, hi, v, r, dist)
        return (
            tuple(np.concatenate([a, b]) for a, b in zip(cached[:5], new, strict=True)),
            np.concatenate([cached[5], c + n0]),
        )

    def step(self) -> None:
        """One iteration: states, ring bound, close cells above the limit, split the lowest open cells."""
        prob, s = self.problem, self.settings
        found, states, cell_of = [], [], []
        for j in range(prob.n_points):
            st, c = self._point_states(j)
            found.append(st)
            node = (node_costs(prob, st[4]),) if self.mode == 2 else ()
            states.append((*st[:4], *node))
            cell_of.append(c)
        ring, through = ring_bounds(states, self.w, self.w_wrist, self.mode, self.limit)
        # Rounding of the DP's sums: at most N + 8 roundings of non-negative terms, far below 1e-12 relative.
        ring_valid = ring * (1 - 1e-12) - 1e-12 if np.isfinite(ring) else np.inf
        self.last_ring = ring_valid
        self.bound = max(self.bound, min(ring_valid, self.limit))
        self.states_per_point = [len(st[0]) for st in states]
        cell_lb, cell_key = [], []
        for j in range(prob.n_points):
            lb = np.full(self.cells[j].shape[0], np.inf)
            np.minimum.at(lb, cell_of[j], through[j])
            cell_lb.append(lb)
            key = lb
            if s.slack_weight > 0:
                slack = np.zeros_like(lb)
                lo, hi, _, r = found[j][:4]
                np.maximum.at(
                    slack, cell_of[j], cell_slack(lo, hi, r, self.w, self.w_wrist, self.mode)
                )
                key = lb - s.slack_weight * slack
            cell_key.append(key)
        open_key = np.concatenate(cell_key)[np.concatenate(cell_lb) <= self.limit]
        if open_key.size:
            tau = ring + s.split_fraction * (self.limit - ring)
            cand = np.sort(open_key[open_key <= tau])
            if cand.size > s.max_split:
                tau = cand[s.max_split - 1]
        for j in range(prob.n_points):
            lb = cell_lb[j]
            keep = lb <= self.limit
            self.closed += int((~keep).sum())
            split = keep & (cell_key[j] <= tau) if open_key.size else np.zeros_like(keep)
            stay = keep & ~split
            self.cells[j] = np.concatenate([self.cells[j][stay], split_cells(self.cells[j][split])])
            rows = stay[cell_of[j]]  # the states of the cells that stay, renumbered
            self._cached[j] = (
                *(x[rows] for x in found[j]),
                (np.cumsum(stay) - 1)[cell_of[j][rows]],
                int(stay.sum()),
            )
        self.iteration += 1

    @property
    def open_cells(self) -> int:
        return int(sum(c.shape[0] for c in self.cells))

    def state_dict(self) -> dict:
        return {
            "iteration": self.iteration,
            "bound": self.bound if np.isfinite(self.bound) else None,
            "closed": self.closed,
            "cells": [c.tolist() for c in self.cells],
        }

    def load_state_dict(self, state: dict) -> None:
        """Restore `state_dict()` output (ValueError/KeyError/TypeError on a malformed one)."""
        cells = [np.asarray(c, dtype=float).reshape(-1, 4) for c in state["cells"]]
        if len(cells) != self.problem.n_points:
            raise ValueError(f"cells for {len(cells)} points, expected {self.problem.n_points}")
        for c in cells:
            if not np.all(np.isfinite(c)) or np.any(c[:, 0] > c[:, 1]) or np.any(c[:, 2] > c[:, 3]):
                raise ValueError("a cell is not a finite (lat_lo <= lat_hi, lon_lo <= lon_hi) box")
        self.cells = cells
        self._cached = [None] * self.problem.n_points
        self.iteration, self.closed = int(state["iteration"]), int(state["closed"])
        self.bound = -np.inf if state["bound"] is None else float(state["bound"])
