"""The ranking study: random feasible candidate cycles simulated by the batch evaluator, ranked by eq. (4)
and by energy drawn; the solution files and the comparison of the two energy models' winners."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ...criteria.paper import OBJECTIVES, evaluate_cycle
from ...errors import InputError
from ...fileio import read_json
from ...kinematics.inverse import arm_ik, nearest_reachable
from ...model.robot import Robot
from ..render.fmt import change_text, kws
from .stats import rank_agreement, spearman_interval

NEAR_SPREAD_RAD = 0.5  # wrist offsets of the "near this cycle" candidates: uniform in +-0.5 rad
RANDOM_GROUP = "random feasible cycles"
NEAR_GROUP = "feasible cycles near this one"
POPULATION_GROUP = "final GA population"


def random_feasible_cycles(
    robot: Robot,
    points_m: np.ndarray,
    n: int,
    rng: np.random.Generator,
    *,
    around_rad: np.ndarray | None = None,
    spread_rad: float = 0.5,
    fallback_rad: np.ndarray | None = None,
    draws: int = 48,
) -> np.ndarray:
    """`n` random closed cycles (n, N, 6) [rad] whose every configuration is inside the joint ranges
    and reaches its point.

    Each configuration is a random wrist (phi, rho, epsilon) plus a random valid arm branch
    (`kinematics.inverse.arm_ik`). Wrists are uniform in their ranges, or, with `around_rad`
    (N, 6), the cycle's wrist angles plus a uniform offset of +-`spread_rad`. A point with no valid
    configuration after `draws` tries (a point out of reach, such as P9) takes its row of
    `fallback_rad` (N, 6), by default `around_rad`.
    """

    points = np.asarray(points_m, dtype=float)
    N = points.shape[0]
    lo, hi = robot.lower_rad[3:], robot.upper_rad[3:]
    if around_rad is None:
        wrist = rng.uniform(lo, hi, size=(draws, n, N, 3))
    else:
        base = np.asarray(around_rad, dtype=float)[None, None, :, 3:]
        wrist = np.clip(base + rng.uniform(-spread_rad, spread_rad, size=(draws, n, N, 3)), lo, hi)
    sol, valid = arm_ik(robot, points[None, None], wrist)  # (draws, n, N, 4, 6), (draws, n, N, 4)
    # A random valid (draw, branch) per configuration: random keys, invalid ones pushed last.
    keys = np.where(valid, rng.random(valid.shape), 2.0)
    keys = np.moveaxis(keys, 0, -2).reshape(n, N, -1)  # (n, N, draws * 4)
    flat = np.moveaxis(sol, 0, -3).reshape(n, N, -1, 6)
    pick = np.argmin(keys, axis=-1)
    cycles = np.take_along_axis(flat, pick[..., None, None], axis=-2)[..., 0, :]
    found = np.take_along_axis(keys, pick[..., None], axis=-1)[..., 0] < 2.0
    fallback = fallback_rad if fallback_rad is not None else around_rad
    if not found.all():
        if fallback is None:
            missing = sorted({int(j) + 1 for j in np.flatnonzero(~found.all(axis=0))})
            raise ValueError(f"no configuration reaches points {missing}; pass fallback_rad")
        cycles = np.where(found[..., None], cycles, np.asarray(fallback, dtype=float)[None])
    return cycles


def candidate_groups(
    robot: Robot,
    points_m: np.ndarray,
    joints_rad: np.ndarray,
    n: int,
    rng: np.random.Generator,
    population_rad: np.ndarray | None = None,
) -> dict[str, np.ndarray]:
    """The ranking studies' n candidate cycles (., N, 6) [rad] by group: `population_rad` (P, N, 6) if given (up
    to n // 3 of it), then random feasible cycles (wrist uniform) and cycles near `joints_rad` (wrist
    +-NEAR_SPREAD_RAD), half of the rest each."""
    groups: dict[str, np.ndarray] = {}
    if population_rad is not None and len(population_rad):
        groups[POPULATION_GROUP] = np.asarray(population_rad, dtype=float)[: max(1, n // 3)]
    rest = max(0, n - sum(len(g) for g in groups.values()))
    nearest_q, _, _ = nearest_reachable(robot, points_m, seeds=48, rng=0)
    groups[RANDOM_GROUP] = random_feasible_cycles(
        robot, points_m, rest // 2, rng, fallback_rad=nearest_q
    )
    groups[NEAR_GROUP] = random_feasible_cycles(
        robot, points_m, rest - rest // 2, rng, around_rad=joints_rad, spread_rad=NEAR_SPREAD_RAD
    )
    return groups


def candidate_study(
    robot: Robot,
    points_m: np.ndarray,
    joints_rad: np.ndarray,
    n: int,
    rng: np.random.Generator,
    batch,
    *,
    population_rad: np.ndarray | None = None,
    named: dict[str, np.ndarray] | None = None,
    groups: dict[str, np.ndarray] | None = None,
) -> dict:
    """Eq. (4) against simulated energy drawn over candidate cycles, all simulated by `batch` (a BatchSimulator).

    The candidates are `groups` or, by default, `candidate_groups(robot, points_m, joints_rad, n, rng,
    population_rad)`. `named` cycles (N, 6) are simulated alongside and reported as marks, not counted as
    candidates. The statistics are `study_statistics`, with a bootstrap interval of rho per group from `rng`.
    """

    if groups is None:
        groups = candidate_groups(robot, points_m, joints_rad, n, rng, population_rad)
    named = named or {}
    stack = np.concatenate([*groups.values(), *(np.asarray(q)[None] for q in named.values())])
    sim = batch.evaluate(stack)
    analytic = evaluate_cycle(robot, stack, points_m).E_Ws
    return {
        "evaluator": _evaluator_text(batch),
        **study_statistics({k: len(g) for k, g in groups.items()}, list(named), analytic, sim, rng),
    }


def study_statistics(
    sizes: dict[str, int],
    named: list[str],
    analytic_Ws: np.ndarray,
    sim: dict,
    rng: np.random.Generator | None,
) -> dict:
    """The study's figures from evaluated cycles: the candidates of each group (`sizes`, in order) then the
    `named` cycles, their eq. (4) energies `analytic_Ws` and BatchSimulator.evaluate results `sim`; without
    `rng` no bootstrap intervals (spearman_interval_95 NaN)."""
    analytic, drawn, ok = np.asarray(analytic_Ws, dtype=float), sim["energy_drawn_Ws"], sim["ok"]
    out_groups, start = {}, 0
    for label, size in sizes.items():
        sl = slice(start, start + size)
        start += size
        keep = ok[sl]
        out_groups[label] = {
            "n": int(size),
            "failed": int((~keep).sum()),
            "analytic_Ws": analytic[sl][keep].tolist(),
            "drawn_Ws": drawn[sl][keep].tolist(),
        }
    n_cand = start
    keep = ok[:n_cand]
    everything = rank_agreement(analytic[:n_cand][keep], drawn[:n_cand][keep])
    marks = {}
    for k, label in enumerate(named):
        i = n_cand + k
        if ok[i]:
            marks[label] = {
                "analytic_Ws": float(analytic[i]),
                "drawn_Ws": float(drawn[i]),
                "candidates_drawing_less": int(np.count_nonzero(drawn[:n_cand][keep] < drawn[i])),
            }
    interval = (
        (lambda a, d: spearman_interval(a, d, rng))
        if rng is not None
        else (lambda a, d: (np.nan, np.nan))
    )
    return {
        "groups": out_groups,
        "all": everything,
        "per_group": {
            label: {
                **rank_agreement(g["analytic_Ws"], g["drawn_Ws"]),
                "spearman_interval_95": interval(g["analytic_Ws"], g["drawn_Ws"]),
            }
            for label, g in out_groups.items()
            if len(g["drawn_Ws"]) >= 2
        },
        "best_analytic_Ws": float(analytic[:n_cand][keep][everything["analytic_best_index"]]),
        "best_drawn_Ws": float(drawn[:n_cand][keep][everything["simulated_best_index"]]),
        "drawn_of_analytic_best_Ws": float(drawn[:n_cand][keep][everything["analytic_best_index"]]),
        "marks": marks,
    }


def _evaluator_text(batch) -> str:
    """How a BatchSimulator obtains the energy drawn, in words for a caption."""
    if getattr(batch, "mode", "forward") == "inverse":
        return f"inverse dynamics along each ruckig motion on a {batch.energy_interval_s * 1e3:g} ms grid"
    return f"forward simulation at {batch.plant.dt * 1e3:g} ms"


def solution_files(solutions_dir, robot_name: str | None = None) -> list:
    """The paper's four solutions then ours (gaik-*.json), in objective order, from `solutions_dir`; with
    `robot_name`, only those found for that robot (the committed ones are the paper arm's)."""

    d = Path(solutions_dir)
    order = {name: i for i, name in enumerate(OBJECTIVES)}

    def key(p):
        return (
            order.get(p.stem.split("-")[1], len(order)) if "-" in p.stem else len(order),
            p.stem,
        )  # noqa: E731

    files = sorted(d.glob("paper-*.json"), key=key) + sorted(d.glob("gaik-*.json"), key=key)
    return [p for p in files if robot_name is None or _robot_of(p) in (robot_name, None)]


def _robot_of(path: Path) -> str | None:
    """The robot a solution file names, None if it cannot be read (its loader then names the defect)."""
    try:
        data = read_json(path, "solution file")
    except InputError:
        return None
    return data.get("robot") if isinstance(data, dict) else None


def energy_model_of(document: dict) -> str:
    """The energy model a solution was optimised with ('analytic' unless its optimizer record says 'simulated')."""
    return str(document.get("optimizer", {}).get("energy_model", "analytic"))


def uncertainty_of(document: dict) -> int:
    """How many parameter sets a solution's energy was averaged over (optimize-cycle --uncertainty; 0: nominal data)."""
    opt = document.get("optimizer", {})
    n = opt.get("uncertainty", opt.get("settings", {}).get("uncertainty", 0))
    return n if isinstance(n, int) and not isinstance(n, bool) and n > 0 else 0


def robust_pair(solutions: list[dict]) -> tuple[str, str] | None:
    """(label of an energy optimum over parameter sets, label of the optimum of the same energy model, objective
    and formulation on the nominal data), from the side-by-side solutions; None without both."""
    for s in solutions:
        if s["objective"] == "energy" and s.get("uncertainty"):
            twin = next(
                (
                    t
                    for t in solutions
                    if not t.get("uncertainty")
                    and t["objective"] == "energy"
                    and t["energy_model"] == s["energy_model"]
                    and t["formulation"] == s["formulation"]
                ),
                None,
            )
            if twin:
                return s["label"], twin["label"]
    return None


def energy_model_winners(solutions: list[dict], timestep_s: float) -> dict:
    """The eq. (4)-energy and the simulated-energy winners of our exact formulation (on the nominal data), if
    both files exist."""
    ours = [
        s
        for s in solutions
        if s["objective"] == "energy" and s["formulation"] == "exact" and not s.get("uncertainty")
    ]
    analytic = next((s for s in ours if s["energy_model"] == "analytic"), None)
    simulated = next((s for s in ours if s["energy_model"] == "simulated"), None)
    if analytic and simulated:
        drawn = change_text(analytic["E_drawn_Ws"], simulated["E_drawn_Ws"])
        rated = change_text(simulated["E_analytic_Ws"], analytic["E_analytic_Ws"])
        note = (
            f"Both cycles simulated like the reported one (forward, {timestep_s * 1e3:g} ms timestep). The "
            f"eq. (4) winner draws {drawn} energy than the simulated-energy winner "
            f"({kws(analytic['E_drawn_Ws'])} against {kws(simulated['E_drawn_Ws'])}); eq. (4) rates the "
            f"simulated-energy winner {rated} ({kws(simulated['E_analytic_Ws'])} against "
            f"{kws(analytic['E_analytic_Ws'])})."
        )
        if (
            simulated["E_drawn_Ws"] < analytic["E_drawn_Ws"]
            and analytic["E_analytic_Ws"] < simulated["E_analytic_Ws"]
        ):
            note += " Each model prefers its own optimum."
        elif simulated["E_drawn_Ws"] >= analytic["E_drawn_Ws"]:
            note += (
                " The simulated-energy search did not beat the eq. (4) optimum here: its own evaluator "
                "(the batch simulator) and this report's forward simulation differ, or it ran too briefly."
            )
        if analytic.get("E_electrical_Ws") and simulated.get("E_electrical_Ws"):
            note += (
                f" At the meter (assumed drive data) the eq. (4) winner takes "
                f"{change_text(analytic['E_electrical_Ws'], simulated['E_electrical_Ws'])} "
                f"({kws(analytic['E_electrical_Ws'])} against {kws(simulated['E_electrical_Ws'])}): copper "
                "losses and standby do not follow the mechanical work."
            )
        saturated = [
            s["label"] for s in (analytic, simulated) if s["peak_torque_ratio"] >= 1.0 - 1e-9
        ]
        if saturated:
            note += (
                f" {' and '.join(saturated)} reach{'es' if len(saturated) == 1 else ''} the torque limit somewhere "
                "(peak torque / limit = 1.00): the drive saturates and the arm briefly leaves the reference."
            )
    else:
        missing = " and no ".join(
            k
            for k, v in (("eq. (4)-energy", analytic), ("simulated-energy", simulated))
            if v is None
        )
        note = (
            f"Absent: the solution files hold no {missing} optimum of the exact formulation (optimizer.energy_model "
            "'analytic' / 'simulated', e.g. from optimize-cycle --objective energy --energy-model simulated)."
        )
    return {"analytic": analytic, "simulated": simulated, "note": note}
