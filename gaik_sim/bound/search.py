"""Branch and bound over cells of reach directions: states per point, the ring bound, refinement, its state.

`BoundSearch(problem, limit, settings, reference)`; `step()` runs one iteration: every open cell of
every point becomes states (`point_states`: per arm branch and omega piece, the enclosure of the arm
joints over the cell and the point's tolerance ball), `ring.ring_bounds` gives the cheapest ring and
the cheapest ring through each state; cells whose every ring costs more than `limit` are closed, and
the open cells with the lowest rings are split in two. `bound` is the best bound so far, min(ring,
limit), maximised over iterations (each is valid).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..errors import ModelError
from ..kinematics.inverse import arm_layout
from ..problems.analytic import ExactProblem
from .ball import BALL_MARGIN_M
from .direction import bound_weights, initial_cells, point_states, split_cells
from .ring import ring_bounds
from .settings import BoundSettings
from .wrist import (
    initial_wrist_cells,
    moving_wrist_joints,
    split_wrist_cells,
    wrist_point_states,
    wrist_weights,
)

__all__ = [
    "CELL_FAMILIES",
    "BoundSearch",
    "CellFamily",
    "cell_slack",
    "node_costs",
    "shift_multipliers",
]


@dataclass(frozen=True)
class CellFamily:
    """What the branch and bound needs of a family of cells: numbers per cell (width), the objective's
    weights (problem -> (w, w_wrist, mode), `ring`), the first cells (robot, settings), their split (robot,
    cells, w, mode) and a point's states (robot, cells, centre_m, radius_m, settings -> lo, hi, c, R, cell, distance);
    `needs`: what the arm must have (robot -> None, or why not)."""

    width: int
    weights: Callable
    initial: Callable
    split: Callable
    states: Callable
    needs: Callable


def _paper_layout(robot) -> str | None:
    return None if robot.paper_lengths_m is not None else "the paper's chain layout"


def _closed_form(robot) -> str | None:
    return (
        None
        if arm_layout(robot) is not None
        else "joints 2 and 3 parallel (the closed-form arm solution)"
    )


def _split_wrist(robot, cells, w, mode):
    # the wrist joints' weights (the sum's and, for FF_combined, the max's too); a side left whole stays so
    weights = w[3:6] + w[9:12] if mode == 2 else w[3:6]
    return split_wrist_cells(cells, weights * moving_wrist_joints(robot))


CELL_FAMILIES = {
    "direction": CellFamily(
        width=4,
        weights=bound_weights,
        initial=lambda robot, settings: initial_cells(settings),
        split=lambda robot, cells, w, mode: split_cells(cells),
        states=point_states,
        needs=_paper_layout,
    ),
    "wrist": CellFamily(
        width=6,
        weights=wrist_weights,
        initial=lambda robot, settings: initial_wrist_cells(robot, settings.wrist_width_rad),
        split=_split_wrist,
        states=wrist_point_states,
        needs=_closed_form,
    ),
}


def cell_slack(lo, hi, radius, w, w_wrist, mode) -> np.ndarray:
    """How much the pair costs of states (lo, hi (S, nj) [rad], radius (S,) [rad]) may lie below those of the
    configurations they hold, per segment (S,) [objective's unit]: the weighted widths of the joint intervals
    and the wrist's weight times the radius, summed (mode 0), their max (mode 1), or both parts (mode 2)."""
    w, ww = np.asarray(w), np.atleast_1d(w_wrist)
    nj = lo.shape[1]
    width = (hi - lo) * w[:nj]
    if mode == 1:
        return np.maximum(width.max(axis=1), ww[0] * radius)
    slack = width.sum(axis=1) + ww[0] * radius
    if mode == 2:
        slack += np.maximum(((hi - lo) * w[nj:]).max(axis=1), ww[1] * radius)
    return slack


def shift_multipliers(lo, hi, prev, nxt, w, lower, upper) -> np.ndarray:
    """Multipliers (S, nj) of a point's states (lo, hi (S, nj) [rad]) for `ring.ring_bounds`: per joint w_i times
    the mean of two signed factors, one per neighbour of the point in a reference cycle (prev, nxt (nj,) [rad]:
    its configurations at the points before and after), each the sign of the move from that neighbour into
    the state (out of it, to nxt) scaled by clip(|d| / h - 1, 0, 1) (d the move from the neighbour's turn
    nearest the state within the joint's range lower..upper (nj,) [rad], h the state's half-width): full once
    the neighbour lies two half-widths away, 0 where it lies in the interval. A joint that passes the point
    one way then costs the DP no interval slack there (to first order); any multipliers with
    |lam_i| <= w_i keep the bound valid (the shifts of a ring's segments cancel)."""
    mid, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
    turns = 2 * np.pi * np.arange(-2, 3)[:, None]

    def factor(q):
        ends = q[None] + turns  # (5, nj): the neighbour at each turn, inf outside the range
        ends = np.where((ends >= lower) & (ends <= upper), ends, np.inf)
        d = mid[:, None, :] - ends[None]
        d = np.take_along_axis(d, np.argmin(np.abs(d), axis=1)[:, None], axis=1)[:, 0]
        with np.errstate(divide="ignore", invalid="ignore"):
            scale = np.clip(np.where(half > 0, np.abs(d) / half - 1.0, np.inf), 0.0, 1.0)
        return np.sign(d) * scale

    return 0.5 * np.asarray(w)[: lo.shape[1]] * (factor(prev) - factor(nxt))


def node_costs(problem: ExactProblem, distance_m: np.ndarray) -> np.ndarray:
    """FF_combined's node cost of states (S,): their distance bound [m] in the unit D is weighted in,
    rounded down (one rounding, within 2^-53 relative)."""
    return distance_m * problem.weights.D_scale * (1 - 1e-12)


class BoundSearch:
    """The branch and bound; `cells` (per point, (K, 4) or (K, 6): its family's) is its whole state besides the
    counters. ModelError where the arm lacks what the family of cells needs."""

    def __init__(
        self,
        problem: ExactProblem,
        limit: float,
        settings: BoundSettings | None = None,
        reference: np.ndarray | None = None,
    ):
        settings = BoundSettings() if settings is None else settings
        # the cycle (N, 6) [rad] the multipliers follow (`shift_multipliers`), with settings.shift
        if settings.shift and reference is None:
            raise ValueError("settings.shift needs a reference cycle (N, 6) for its multipliers")
        if settings.shift and problem.objective == "time":
            raise ValueError("settings.shift shifts the sums (A, E, FF_combined), not T's max")
        self.reference = None if reference is None else np.asarray(reference, dtype=float)
        self.problem, self.limit, self.settings = problem, float(limit), settings
        self.family = CELL_FAMILIES[settings.cells]
        missing = self.family.needs(problem.robot)
        if missing is not None:
            raise ModelError(
                f"{problem.robot.name}: the bound's {settings.cells} cells need {missing}; this arm lacks it"
            )
        self.w, self.w_wrist, self.mode = self.family.weights(problem)
        self.radius_m = problem.limit_m + BALL_MARGIN_M
        self.centre_m = problem.points_m
        self.cells = [self.family.initial(problem.robot, settings) for _ in range(problem.n_points)]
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
        lo, hi, v, r, c, dist = self.family.states(
            prob.robot, self.cells[j][n0:], self.centre_m[j], self.radius_m[j], self.settings
        )
        if cached is None:
            return (lo, hi, v, r, dist), c
        new = (lo, hi, v, r, dist)
        return (
            tuple(np.concatenate([a, b]) for a, b in zip(cached[:5], new, strict=True)),
            np.concatenate([cached[5], c + n0]),
        )

    def _multipliers(self, j: int, st) -> np.ndarray:
        """`shift_multipliers` of point j's states st, from the reference cycle's neighbours of j."""
        q, nj, robot = self.reference, st[0].shape[1], self.problem.robot
        return shift_multipliers(
            st[0],
            st[1],
            q[j - 1, :nj],
            q[(j + 1) % len(q), :nj],
            self.w,
            robot.lower_rad[:nj],
            robot.upper_rad[:nj],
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
        lam, scale = None, 0.0
        if s.shift:
            lam = [self._multipliers(j, st) for j, st in enumerate(states)]
            scale = sum(
                float(np.max(np.abs(m) @ np.ones(m.shape[1]), initial=0.0)) for m in lam
            ) * max(float(np.max(np.abs(np.concatenate([st[0], st[1]])))) for st in states)
        ring, through = ring_bounds(states, self.w, self.w_wrist, self.mode, self.limit, lam=lam)
        if lam is not None and (self.iteration == 0 or ring < self.bound):
            # coarse cells: multipliers that fit none of their rings yet may lower a ring below the unshifted
            # one (the UR10e's first: -2.75 against 1.96 rad), so both are taken while the shifted one lags
            plain, through0 = ring_bounds(states, self.w, self.w_wrist, self.mode, self.limit)
            ring = max(ring, plain)
            through = [np.maximum(a, b) for a, b in zip(through, through0, strict=True)]
        # Rounding of the DP's sums: at most N + 8 roundings of non-negative terms, far below 1e-12 relative;
        # the shifted terms' are of their size (scale: the multipliers times the joints' largest |q|).
        ring_valid = ring * (1 - 1e-12) - 1e-12 * (1 + scale) if np.isfinite(ring) else np.inf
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
            kids = self.family.split(prob.robot, self.cells[j][split], self.w, self.mode)
            self.cells[j] = np.concatenate([self.cells[j][stay], kids])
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
        width = self.family.width
        cells = [np.asarray(c, dtype=float).reshape(-1, width) for c in state["cells"]]
        if len(cells) != self.problem.n_points:
            raise ValueError(f"cells for {len(cells)} points, expected {self.problem.n_points}")
        for c in cells:
            if not np.all(np.isfinite(c)) or np.any(c[:, 0::2] > c[:, 1::2]):
                raise ValueError(
                    "a cell is not a finite box (each lower end at most its upper end)"
                )
        self.cells = cells
        self._cached = [None] * self.problem.n_points
        self.iteration, self.closed = int(state["iteration"]), int(state["closed"])
        self.bound = -np.inf if state["bound"] is None else float(state["bound"])
