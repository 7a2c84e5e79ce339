"""The exact-positioning search: per-point banks of IK solutions, and the best closed cycle through them.

Every configuration that reaches a point is a wrist (phi, rho, epsilon) plus one of four arm branches
(`kinematics.inverse.arm_ik`); a point out of reach is met at its nearest point by a one-parameter wrist family
(`kinematics.inverse.wrist_family`). T, A, E and FF_combined are sums over segments of a cost of two consecutive
configurations (plus, for FF_combined, a cost per configuration). So each iteration
  1. fills a bank per point: the incumbent's configuration, its exact twins (wrist flip
     phi + pi / -rho / epsilon + pi, 2 pi shifts of phi and epsilon inside their +-300 deg), wrist
     samples around it (log-uniform step), copies of its neighbours' wrist angles, and wrists shared
     by every point (half of them from the out-of-reach point's family, so a cycle can keep its wrist
     still); every arm branch of each; a bank that comes out empty is refilled (`_fallback_bank`);
  2. finds the cheapest closed cycle through the banks, exactly, by dynamic programming over the
     ring (min-plus products, `_cycle_dp`, numba);
  3. keeps it if it is no worse (the incumbent is in the banks, so the cost never rises).
On a stall the incumbent is refined by sequential linear programming (`search.refine.refine_cycle`); when that
no longer pays the search restarts (from scratch, or as a kick of a few points of the best cycle).
For A and E the first iteration's banks come from the optimum of the wrist-direction relaxation
(`search.relaxation.relaxed_search`) instead: its arm joints with a grid of wrists each.
"""

from __future__ import annotations

import itertools
from dataclasses import asdict, dataclass

import numba
import numpy as np

from .. import kernel_cache  # noqa: F401 (stamps this module's cached kernels)
from ..kinematics.forward import tool_points
from ..kinematics.inverse import N_ARM_BRANCHES, arm_ik, wrap_angle, wrist_family
from ..problems.analytic import ExactProblem
from .checkpoint import count, restore_rng, vector
from .refine import refine_cycle
from .relaxation import RELAXED_OBJECTIVES, relaxed_search

__all__ = ["CycleSearch", "SearchSettings"]

TWO_PI = 2.0 * np.pi
RELAXED_OUT_OF_REACH_SAMPLES = 128  # configurations per point out of reach in the relaxation
# e.g. when every point is reachable and the relaxation's tables grow as directions^2
RELAXATION_BUDGET_BYTES = 2 * 2**30
TWIN_TOL_M = 1e-9  # a flipped wrist is a twin if it keeps the tool point this close [m]


def twin_table(robot) -> np.ndarray:
    """Rows (flip, shift of joints 1..6 in turns): the wrist flip (q4 + pi, -q5, q6 + pi) with and without,
    times 2 pi shifts of every joint whose range is wider than a turn (phi and epsilon for the paper's arm:
    18 rows; a UR's six +-360 deg joints give 1,458, of which about 2^6 lie in the ranges)."""
    wide = (robot.upper_rad - robot.lower_rad) > TWO_PI
    shifts = [(-1, 0, 1) if w else (0,) for w in wide]
    return np.array(list(itertools.product((0, 1), *shifts)), dtype=float)


# Non-empty subsets of the three wrist angles (phi, rho, epsilon) a neighbour-copy sample takes over.
_SUBSETS = np.array([[(m >> i) & 1 for i in range(3)] for m in range(1, 8)], dtype=bool)


@dataclass(frozen=True)
class SearchSettings:
    """bank_size: configurations per point per iteration (cap); restart_bank_size: the same for the
    first iteration of a restart (global samples only; point 1 keeps bank_size, which bounds the DP's
    cost at bank_size x N x restart_bank_size^2); local_samples / global_samples: wrist
    samples per point per iteration (each yields up to 4 configurations); sigma_min_rad / sigma_max_rad:
    range of the log-uniform local step; stall_iterations: iterations without a relative gain of
    1e-9 before the incumbent is refined by SLP (`search.refine.refine_cycle`, at most polish_lps linear
    programs); if that gains less than 1e-6 (relative) or the restart has run max_restart_iterations,
    the search restarts: from global banks, or every other time from the best cycle with a run of
    2..kick_points consecutive points kicked to global samples (0 = never kick). relaxed_directions: for
    the angle and energy objectives the first incumbent is the optimum of the wrist-direction relaxation
    on a grid of that many directions (`search.relaxation.relaxed_search`; 0 = start from global banks), its wrists
    chosen by the DP among relaxed_phi_samples values of phi per point (`kinematics.inverse.wrist_family`)."""

    bank_size: int = 192
    restart_bank_size: int = 768
    local_samples: int = 48
    global_samples: int = 24
    sigma_min_rad: float = 1e-5
    sigma_max_rad: float = 0.5
    stall_iterations: int = 40
    polish_lps: int = 60
    max_restart_iterations: int = 600
    kick_points: int = 4
    relaxed_directions: int = 20000
    relaxed_phi_samples: int = 96

    def __post_init__(self):
        if self.bank_size < 8 or self.local_samples < 1 or self.global_samples < 0:
            raise ValueError(
                f"{self}: expected bank_size >= 8, local_samples >= 1, global_samples >= 0"
            )
        if not 0 < self.sigma_min_rad < self.sigma_max_rad:
            raise ValueError(f"sigma range [{self.sigma_min_rad}, {self.sigma_max_rad}] is empty")
        if self.kick_points < 0 or self.kick_points == 1:
            raise ValueError(f"kick_points={self.kick_points}, expected 0 or >= 2")
        if self.relaxed_directions < 0 or self.relaxed_phi_samples < 1:
            raise ValueError(f"{self}: expected relaxed_directions >= 0, relaxed_phi_samples >= 1")
        if self.stall_iterations < 1 or self.polish_lps < 0 or self.max_restart_iterations < 1:
            raise ValueError(
                f"{self}: expected stall_iterations >= 1, polish_lps >= 0, max_restart_iterations >= 1"
            )

    def as_dict(self) -> dict:
        return asdict(self)


@numba.njit(cache=True, nogil=True)
def _segment_cost(a, b, w, vel_deg, ep):
    deg = 180.0 / np.pi
    t = 0.0
    s_rad = 0.0
    e = 0.0
    for i in range(6):
        dq = abs(b[i] - a[i])
        ti = dq * deg / vel_deg[i]
        t = max(t, ti)
        s_rad += dq
        e += dq * deg * ep[i]
    return w[0] * t + w[1] * s_rad + w[2] * e


@numba.njit(cache=True, nogil=True)
def _cycle_dp(bank, count, node_cost, w, vel_deg, ep, out_cost, out_path):
    """Cheapest ring through bank[j, :count[j]] for every start node of point 0."""
    N, K = bank.shape[0], bank.shape[1]
    C = np.full((N, K, K), np.inf)
    for jb in range(N * K):
        j, b = jb // K, jb % K
        k = (j + 1) % N
        if b < count[j]:
            for c in range(count[k]):
                C[j, b, c] = _segment_cost(bank[j, b], bank[k, c], w, vel_deg, ep) + node_cost[k, c]
    for a in range(count[0]):
        dist = np.full(K, np.inf)
        ptr = np.zeros((N, K), dtype=np.int64)
        for c in range(count[1 % N]):
            dist[c] = C[0, a, c]
        for j in range(1, N - 1):
            new = np.full(K, np.inf)
            for b in range(count[j]):
                db = dist[b]
                if db == np.inf:
                    continue
                for c in range(count[j + 1]):
                    v = db + C[j, b, c]
                    if v < new[c]:
                        new[c] = v
                        ptr[j + 1, c] = b
            dist = new
        best, arg = np.inf, 0
        for b in range(count[N - 1]):
            v = dist[b] + C[N - 1, b, a]
            if v < best:
                best, arg = v, b
        out_cost[a] = best + node_cost[0, a]
        out_path[a, N - 1] = arg
        for j in range(N - 1, 1, -1):
            out_path[a, j - 1] = ptr[j, out_path[a, j]]
        out_path[a, 0] = a


class CycleSearch:
    """The exact formulation's optimiser; same driver interface as the GA runner (`step`, `best_x`, ...).

    `generation` counts iterations (one DP each), `evaluations` configurations put in banks plus LPs.
    """

    def __init__(
        self, problem: ExactProblem, settings: SearchSettings = SearchSettings(), seed: int = 0
    ):
        self.problem, self.settings = problem, settings
        self.rng = np.random.default_rng(seed)
        self.generation = 0
        self.evaluations = 0
        self.restarts = 0
        self.bank_fallbacks = 0  # banks that came out empty and were refilled (`_fallback_bank`)
        self.best_x: np.ndarray | None = None  # (N*6,) best joint cycle so far [rad]
        self.best_fitness = np.inf
        self._cur_x: np.ndarray | None = None  # the current restart's incumbent
        self._cur_f = np.inf
        self._stall = 0
        self._age = 0
        self._free: np.ndarray | None = (
            None  # points kicked to global samples in the next iteration
        )
        robot = problem.robot
        self._lo, self._hi = robot.lower_rad, robot.upper_rad
        self._twin = twin_table(robot)
        # the closed-form wrist family and the wrist-direction relaxation are the paper layout's
        self._paper_layout = robot.paper_lengths_m is not None
        self._w = np.array(problem.segment_weights, dtype=float)

    @staticmethod
    def working_bytes(n_points: int, settings: SearchSettings = SearchSettings()) -> int:
        """Estimated peak memory [bytes] of an iteration: the DP's segment-cost table (N, K, K) doubles
        for K = the largest bank, and as much again for banks and temporaries."""
        k = max(settings.bank_size, settings.restart_bank_size)
        return 2 * n_points * k * k * 8

    # -- banks ------------------------------------------------------------------------------------
    def _twins(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Configurations (..., T, 6) reaching q's tool point (q (..., 6)): wrist flip and 2 pi shifts
        (`twin_table`); and which of them lie inside the joint ranges and, flipped, keep the tool point
        (a spherical wrist does; the UR's offset wrist does not) (..., T)."""
        t = self._twin
        flip = t[:, 0]
        out = q[..., None, :] + t[:, 1:] * TWO_PI
        out[..., 3] = wrap_angle(q[..., None, 3] + flip * np.pi) + t[:, 4] * TWO_PI
        out[..., 4] = np.where(flip, -q[..., None, 4], q[..., None, 4]) + t[:, 5] * TWO_PI
        out[..., 5] = wrap_angle(q[..., None, 5] + flip * np.pi) + t[:, 6] * TWO_PI
        ok = np.all((out >= self._lo) & (out <= self._hi), axis=-1)
        robot, flipped = self.problem.robot, flip == 1  # shifts keep the tool point exactly
        moved = np.linalg.norm(
            tool_points(robot, out[..., flipped, :]) - tool_points(robot, q)[..., None, :], axis=-1
        )
        ok[..., flipped] &= moved <= TWIN_TOL_M
        return out, ok

    def _family(self, q: np.ndarray, phi: np.ndarray) -> np.ndarray:
        """Configurations with q's arm joints and tool point for wrist angles phi
        (`kinematics.inverse.wrist_family`); for an arm of another layout, q and its twins."""
        if not self._paper_layout:
            twins, ok = self._twins(q)
            return np.concatenate([q[None], twins[ok]])
        sol, valid = wrist_family(self.problem.robot, q, phi)
        return sol[valid]

    def _banks(self, cycle: np.ndarray | None, free: np.ndarray | None = None) -> list[np.ndarray]:
        """Every point's bank: the incumbent, its twins, neighbour-copy and local samples, shared global wrists.
        Points in `free` (N,) bool get the global samples only (a kick away from the incumbent)."""
        s, rng, prob = self.settings, self.rng, self.problem
        N = prob.n_points
        lo3, hi3 = self._lo[3:], self._hi[3:]
        n_global = s.global_samples if cycle is not None else s.restart_bank_size
        shared = rng.uniform(lo3, hi3, size=(n_global, 3))  # the same wrists at every point
        out_of_reach = np.flatnonzero(~prob.reachable)
        if out_of_reach.size:
            # Half of them from the wrist family of a point out of reach, so a cycle can keep its wrist still.
            ref = prob.nearest_q_rad[out_of_reach[0]] if cycle is None else cycle[out_of_reach[0]]
            fam = self._family(ref, shared[: n_global // 2, 0])[:, 3:]
            shared = np.concatenate([fam, shared[: n_global - fam.shape[0]]])
        wrists = np.broadcast_to(shared, (N,) + shared.shape)
        parts: list[list[np.ndarray]] = [[] for _ in range(N)]
        if cycle is not None:
            sigma = np.exp(
                rng.uniform(
                    np.log(s.sigma_min_rad), np.log(s.sigma_max_rad), size=(N, s.local_samples, 1)
                )
            )
            noise = sigma * rng.standard_normal((N, s.local_samples, 6))
            inc3 = cycle[:, None, 3:]
            # Neighbour copies: some or all wrist angles of the previous / next point (no wrist motion there).
            # (N, 2, 3)
            nb = np.stack(
                [np.roll(cycle, 1, axis=0)[:, 3:], np.roll(cycle, -1, axis=0)[:, 3:]], axis=1
            )
            copies = np.where(_SUBSETS[None, None], nb[:, :, None, :], inc3[:, None]).reshape(
                N, -1, 3
            )
            wrists = np.concatenate(
                [copies, np.clip(inc3 + noise[..., 3:], lo3, hi3), wrists], axis=1
            )
            twins, twin_ok = self._twins(cycle)
            for j in range(N):
                if free is not None and free[j]:
                    continue
                parts[j] += [cycle[j][None], twins[j][twin_ok[j]]]
                if not prob.reachable[j]:
                    phi = cycle[j, 3] + noise[j, :, 3]
                    parts[j].append(self._family(cycle[j], np.concatenate([phi, shared[:, 0]])))
                    cand = np.clip(cycle[j] + 0.02 * noise[j], self._lo, self._hi)
                    parts[j].append(cand[prob.within_tolerance(j, cand)])
        sol, valid = arm_ik(prob.robot, prob.targets_m[:, None, :], wrists)
        n_own = wrists.shape[1] - shared.shape[0]
        banks = []
        for j in range(N):
            is_free = free is not None and free[j]
            if prob.reachable[j]:
                first = n_own if is_free else 0
                parts[j].append(sol[j, first:][valid[j, first:]])
            elif cycle is None or is_free:
                parts[j].append(self._family(prob.nearest_q_rad[j], shared[:, 0]))
            cap = s.bank_size if cycle is not None or j == 0 else s.restart_bank_size
            bank = np.concatenate(parts[j])[:cap]
            banks.append(bank if bank.shape[0] else self._fallback_bank(j)[:cap])
            self.evaluations += banks[-1].shape[0]
        return banks

    def _fallback_bank(self, j: int) -> np.ndarray:
        """A bank for point j when its own came out empty (a kicked point gets only the few shared wrists, and
        at P10 four in five wrists admit no arm solution): restart_bank_size fresh wrists, or if none of them
        fits either, the point's nearest configuration and its twins (never empty)."""
        prob = self.problem
        self.bank_fallbacks += 1
        wrists = self.rng.uniform(
            self._lo[3:], self._hi[3:], size=(self.settings.restart_bank_size, 3)
        )
        if prob.reachable[j]:
            sol, valid = arm_ik(prob.robot, prob.targets_m[j], wrists)
            found = sol[valid]
        else:
            found = self._family(prob.nearest_q_rad[j], wrists[:, 0])
        if found.shape[0] == 0:
            twins, ok = self._twins(prob.nearest_q_rad[j])
            found = np.concatenate([prob.nearest_q_rad[j][None], twins[ok]])
        return found

    def _relaxed_banks(self) -> list[np.ndarray] | None:
        """Banks from the relaxation's optimum (`search.relaxation.relaxed_search`): each point's arm
        joints and tool point with every phi of a grid (a wrist still across points that share a
        direction costs nothing). None if the grid holds no closed cycle, or the relaxation would
        need more than RELAXATION_BUDGET_BYTES (the search then starts from global banks)."""
        s, prob = self.settings, self.problem
        # relaxed_search keeps N + 1 tables of (states at a point) x (states at its start point) doubles:
        # the start is the point with the fewest states (128 samples when some point is out of reach,
        # else up to 4 branches x every direction). Beyond the budget, start from global banks instead.
        states = N_ARM_BRANCHES * s.relaxed_directions
        start_states = RELAXED_OUT_OF_REACH_SAMPLES if not np.all(prob.reachable) else states
        if (prob.n_points + 1) * states * start_states * 8 > RELAXATION_BUDGET_BYTES:
            return None
        value, seed = relaxed_search(
            prob, s.relaxed_directions, out_of_reach_samples=RELAXED_OUT_OF_REACH_SAMPLES
        )
        self.evaluations += s.relaxed_directions * self.problem.n_points
        if not np.isfinite(value):
            return None
        phi = np.linspace(-np.pi, np.pi, s.relaxed_phi_samples, endpoint=False)
        banks = [self._family(q, phi) for q in seed]
        self.evaluations += sum(b.shape[0] for b in banks)
        return banks if all(b.shape[0] for b in banks) else None

    def _dp(
        self, incumbent: np.ndarray | None, free: np.ndarray | None = None, banks=None
    ) -> np.ndarray:
        """The cheapest cycle (N*6,) through `banks`, or fresh ones around `incumbent` (N, 6) or global ones."""
        prob = self.problem
        N = prob.n_points
        banks = self._banks(incumbent, free) if banks is None else banks
        count = np.array([b.shape[0] for b in banks], dtype=np.int64)
        # only banks passed in (the relaxation's); `_banks` never leaves one empty
        if np.any(count == 0):
            raise RuntimeError(f"no IK solution found for points {np.flatnonzero(count == 0) + 1}")
        K = int(count.max())
        bank = np.zeros((N, K, 6))
        node_cost = np.zeros((N, K))
        for j, b in enumerate(banks):
            bank[j, : b.shape[0]] = b
            node_cost[j, : b.shape[0]] = prob.node_cost(j, b)
        cost = np.full(count[0], np.inf)
        path = np.zeros((count[0], N), dtype=np.int64)
        _cycle_dp(
            bank,
            count,
            node_cost,
            self._w,
            prob.robot.velocity_deg_s,
            prob.robot.energy_Ws_per_deg,
            cost,
            path,
        )
        a = int(np.argmin(cost))
        return bank[np.arange(N), path[a]].reshape(-1)

    # -- one iteration ----------------------------------------------------------------------------
    def step(self, limit: int = 1) -> None:
        """One iteration (whatever `limit`, the driver's most): a DP around the incumbent; SLP refinement
        on a stall; a restart when that is exhausted."""
        prob, s = self.problem, self.settings
        inc = None if self._cur_x is None else self._cur_x.reshape(prob.n_points, 6)
        relaxed = (
            self.generation == 0
            and s.relaxed_directions > 0
            and prob.objective in RELAXED_OBJECTIVES
            and self._paper_layout
        )
        x = self._dp(inc, self._free, self._relaxed_banks() if relaxed else None)
        self._free = None
        f = float(prob.evaluate(x[None])[0])
        gain = self._cur_f - f
        if self._cur_x is None or gain >= 0:
            self._cur_x, self._cur_f = x, f
        self._stall = 0 if gain > 1e-9 * abs(f) else self._stall + 1
        self._age += 1
        self.generation += 1
        if self._stall >= s.stall_iterations or self._age >= s.max_restart_iterations:
            before = self._cur_f
            if s.polish_lps:
                self._cur_x, self._cur_f, lps = refine_cycle(
                    prob, self._cur_x, iterations=s.polish_lps
                )
                self.evaluations += lps
            self._stall = 0
            self._keep_best()
            if before - self._cur_f < 1e-6 * abs(before) or self._age >= s.max_restart_iterations:
                self._restart()
        else:
            self._keep_best()

    def discard_step(self) -> None:
        """An interrupted iteration leaves nothing half-done that matters: the incumbent and best are
        only ever replaced whole."""

    def _restart(self) -> None:
        """From scratch, or (every other time, `kick_points` > 0) a kick: the best cycle with a random run
        of 2..kick_points consecutive points given global samples only."""
        s, N = self.settings, self.problem.n_points
        self.restarts += 1
        self._cur_f, self._age, self._stall = np.inf, 0, 0
        if s.kick_points >= 2 and self.restarts % 2 == 0 and self.best_x is not None:
            start, length = int(self.rng.integers(N)), int(self.rng.integers(2, s.kick_points + 1))
            self._free = np.zeros(N, dtype=bool)
            self._free[(start + np.arange(length)) % N] = True
            self._cur_x = self.best_x.copy()
        else:
            self._cur_x = None

    def _keep_best(self) -> None:
        if self._cur_x is not None and self._cur_f < self.best_fitness:
            self.best_x, self.best_fitness = self._cur_x.copy(), self._cur_f

    # -- checkpoint -------------------------------------------------------------------------------
    def state_dict(self) -> dict:
        def vec(v):
            return None if v is None else v.tolist()

        def num(v):
            return float(v) if np.isfinite(v) else None

        return {
            "generation": self.generation,
            "evaluations": self.evaluations,
            "restarts": self.restarts,
            "bank_fallbacks": self.bank_fallbacks,
            "best_x": vec(self.best_x),
            "best_fitness": num(self.best_fitness),
            "current_x": vec(self._cur_x),
            "current_fitness": num(self._cur_f),
            "stall": self._stall,
            "age": self._age,
            "free": None if self._free is None else self._free.tolist(),
            "rng": self.rng.bit_generator.state,
        }

    def load_state_dict(self, state: dict) -> None:
        """Restore `state_dict()` output; ValueError/KeyError/TypeError/OverflowError on a malformed one
        (shapes, non-finite or out-of-range joints, counts out of range, a fitness its cycle does not have)."""
        s, prob = self.settings, self.problem
        n = prob.n_points * 6
        best_x = vector(state["best_x"], (n,), "best_x", prob.lower, prob.upper)
        cur_x = vector(state["current_x"], (n,), "current_x", prob.lower, prob.upper)
        best_f = self._checked_fitness(best_x, state["best_fitness"], "best", required=True)
        cur_f = self._checked_fitness(cur_x, state["current_fitness"], "current", required=False)
        generation, evaluations = count(state, "generation"), count(state, "evaluations")
        if evaluations < generation:
            raise ValueError(
                f"generation {generation}, evaluations {evaluations}: not a state the search reaches"
            )
        restarts, fallbacks = count(state, "restarts"), count(state, "bank_fallbacks")
        # at most the thresholds themselves: an iteration that failed in its refinement leaves them there
        stall, age = (
            count(state, "stall", s.stall_iterations + 1),
            count(state, "age", s.max_restart_iterations + 1),
        )
        free = state["free"]
        if free is not None and (
            not isinstance(free, list)
            or len(free) != prob.n_points
            or not all(isinstance(v, bool) for v in free)
        ):
            raise ValueError(f"free is not a list of {prob.n_points} booleans")
        rng = restore_rng(state["rng"])
        self.best_x, self._cur_x, self.best_fitness, self._cur_f = best_x, cur_x, best_f, cur_f
        self.generation, self.evaluations, self.restarts, self._stall, self._age = (
            generation,
            evaluations,
            restarts,
            stall,
            age,
        )
        self.bank_fallbacks = fallbacks
        self._free = None if free is None else np.array(free, dtype=bool)
        self.rng = rng

    def _checked_fitness(self, x: np.ndarray | None, stored, what: str, required: bool) -> float:
        """The stored fitness of cycle x (inf for None), refused unless it is x's true, finite fitness
        (`required`: a cycle must carry one; otherwise None is allowed, as after a kick)."""
        f = np.inf if stored is None else float(stored)
        if x is None or (stored is None and not required):
            if x is None and stored is not None:
                raise ValueError(f"{what}_fitness = {f} without a cycle")
            return f
        true = float(self.problem.evaluate(x[None])[0])
        if not np.isfinite(true) or not abs(f - true) <= 1e-9 * abs(true):
            raise ValueError(f"{what}_fitness = {f}, but its cycle's fitness is {true:.9g}")
        return f
