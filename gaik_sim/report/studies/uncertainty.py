"""The uncertainty study: the report's headline figures recomputed for N parameter sets (every [assumed] number
of the robot data file drawn within its stated range, `model.parameters.parameter_sets`), each set a full robot
with its own BatchSimulator; per figure the median and 5-95 % band, per conclusion the fraction of sets in
which it holds, per figure the rank correlation of every parameter with it (sensitivity) and the parameters
that move it beyond chance (`influential`).

Every set simulates the same cycles: the reported one, the solution files and a subset of the ranking
study's candidates (the first of each group, in proportion). The statistics are the nominal study's
(`report.studies.ranking.study_statistics`); the nominal column is the same computation with the nominal robot, so with
every range of zero width each band collapses onto it.
"""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ...criteria.electrical import candidate_figures
from ...criteria.paper import evaluate_cycle
from ...model.parameters import parameter_sets
from ...model.robot import Robot
from ...sim.batch import BatchSimulator
from ...sim.plant import FEEDFORWARD_INTERVAL_S
from .ranking import NEAR_GROUP, RANDOM_GROUP, study_statistics
from .stats import rankdata, spearman_rho

BAND_PERCENTILES = (5.0, 50.0, 95.0)
ROBUST_SHARE = 0.9  # a conclusion holding in at least this share of the sets is robust
SATURATION_RATIO = 1.0  # peak torque / limit above which the arm cannot follow the reported cycle
USABLE_PROXY_RHO = 0.7  # rho above which verdict._conclusion calls eq. (4) a usable proxy
SETS_AHEAD = (
    2  # parameter sets on the batch workers while this process takes the figures of an earlier one
)

# name: what it is, for the page (the order of the bands table)
FIGURES = {
    "energy_drawn_Ws": "energy drawn [kW·s]",
    "energy_electrical_Ws": "energy at the meter [kW·s]",
    "drawn_over_eq4": "drawn / eq. (4)",
    "electrical_over_eq4": "meter / eq. (4)",
    "rho_wide": "Spearman's rho, random feasible cycles",
    "rho_near": "Spearman's rho, cycles near this one",
    "eq4_pick_rank_wide": "rank of eq. (4)'s cheapest random cycle by energy drawn",
    "eq4_pick_rank_near": "rank of eq. (4)'s cheapest nearby cycle by energy drawn",
    "ruckig_over_eq5": "ruckig / eq. (5) cycle time",
    "simulated_winner_saving": "simulated-energy optimum's saving over the eq. (4) optimum, drawn",
    "simulated_winner_saving_electrical": "simulated-energy optimum's saving over the eq. (4) optimum, at the meter",
    "robust_winner_saving": "optimum over parameter sets: its saving over the nominal-data optimum, drawn",
    "robust_winner_saving_electrical": (
        "optimum over parameter sets: its saving over the nominal-data optimum, at the meter"
    ),
    "peak_torque_ratio": "peak torque / limit",
}

SHORT_LABELS = {  # the sensitivity figure's columns
    "energy_drawn_Ws": "drawn",
    "energy_electrical_Ws": "meter",
    "drawn_over_eq4": "drawn / eq. (4)",
    "electrical_over_eq4": "meter / eq. (4)",
    "rho_wide": "rho, wide",
    "rho_near": "rho, near",
    "eq4_pick_rank_wide": "eq. (4) pick's rank, wide",
    "eq4_pick_rank_near": "eq. (4) pick's rank, near",
    "ruckig_over_eq5": "ruckig / eq. (5)",
    "simulated_winner_saving": "sim. optimum's saving",
    "simulated_winner_saving_electrical": "its saving at the meter",
    "robust_winner_saving": "robust optimum's saving",
    "robust_winner_saving_electrical": "robust, at the meter",
    "peak_torque_ratio": "peak torque / limit",
}

# name: (figure, holds when the figure is "<", "<=" or ">" the threshold, the statement)
CONCLUSIONS = {
    "eq4_overcharges": (
        "drawn_over_eq4",
        "<",
        1.0,
        "eq. (4) charges this cycle more than the simulated motors draw",
    ),
    "meter_below_eq4": (
        "electrical_over_eq4",
        "<",
        1.0,
        "a meter would read less than eq. (4) charges",
    ),
    "eq4_no_usable_proxy": (
        "rho_wide",
        "<=",
        USABLE_PROXY_RHO,
        f"eq. (4) is no usable proxy across the feasible space (rho <= {USABLE_PROXY_RHO:g})",
    ),
    "eq4_pick_not_cheapest": (
        "eq4_pick_rank_wide",
        ">",
        1.0,
        "eq. (4)'s cheapest random feasible cycle is not the one that draws least",
    ),
    "ruckig_slower_than_eq5": (
        "ruckig_over_eq5",
        ">",
        1.0,
        "the ruckig motion takes longer than eq. (5) says",
    ),
    "simulated_winner_saves": (
        "simulated_winner_saving",
        ">",
        0.0,
        "the simulated-energy optimum draws less than the eq. (4) optimum",
    ),
    "robust_winner_saves": (
        "robust_winner_saving",
        ">",
        0.0,
        "the energy optimum over parameter sets draws less than the optimum on the nominal data",
    ),
    "within_torque_limits": (
        "peak_torque_ratio",
        "<=",
        SATURATION_RATIO,
        "the arm can follow this cycle (peak torque within every limit)",
    ),
}
_TESTS = {"<": np.less, "<=": np.less_equal, ">": np.greater}


@dataclass(frozen=True)
class SetCycles:
    """The cycles every parameter set simulates: `stack` (C, N, 6) [rad] holds the study candidates group
    after group (`sizes`, in order), then the `named` cycles; `label` is the reported cycle, `winners` the
    eq. (4)-energy and simulated-energy optima (both among `named`) or None, `robust` an energy optimum over
    parameter sets and its nominal-data twin (study.robust_pair, both among `named`) or None; `requested` how
    many candidates were asked for."""

    points_m: np.ndarray
    stack: np.ndarray
    sizes: dict[str, int]
    named: tuple[str, ...]
    label: str
    winners: tuple[str, str] | None
    requested: int
    robust: tuple[str, str] | None = None


def set_cycles(
    points_m: np.ndarray,
    groups: dict[str, np.ndarray],
    named: dict[str, np.ndarray],
    label: str,
    winners: tuple[str, str] | None,
    candidates: int,
    *,
    robust: tuple[str, str] | None = None,
) -> SetCycles:
    """SetCycles of about `candidates` study candidates (the first of each group of `groups`, in proportion to
    its size) and the `named` cycles (N, 6), `label` among them."""
    total = sum(len(g) for g in groups.values())
    take = {
        k: min(len(g), round(candidates * len(g) / total)) if total else 0
        for k, g in groups.items()
    }
    parts = [np.asarray(g, dtype=float)[: take[k]] for k, g in groups.items()]
    parts += [np.asarray(q, dtype=float)[None] for q in named.values()]
    if label not in named:
        raise ValueError(f"label {label!r} is not among the named cycles")
    winners, robust = (
        pair if pair is not None and set(pair) <= set(named) else None for pair in (winners, robust)
    )
    return SetCycles(
        points_m=np.asarray(points_m, dtype=float),
        stack=np.concatenate(parts),
        sizes=take,
        named=tuple(named),
        label=label,
        winners=winners,
        requested=int(candidates),
        robust=robust,
    )


def set_figures(
    robot: Robot, batch: BatchSimulator, cycles: SetCycles, sim: dict | None = None
) -> dict:
    """The headline figures (FIGURES, NaN where they cannot be had) and per named cycle its energy drawn [W*s]
    and peak torque / limit, for one robot simulated by `batch` (inverse dynamics); `sim`: its
    `evaluate(cycles.stack)` if already had."""
    if sim is None:
        sim = batch.evaluate(cycles.stack)
    crit = evaluate_cycle(robot, cycles.stack, cycles.points_m)
    n_cand = sum(cycles.sizes.values())
    at = {name: n_cand + k for k, name in enumerate(cycles.named)}
    r = at[cycles.label]
    drawn, peak = sim["energy_drawn_Ws"], sim["peak_torque_ratio"]
    fig = dict.fromkeys(FIGURES, np.nan)
    fig.update(
        energy_drawn_Ws=drawn[r],
        drawn_over_eq4=drawn[r] / crit.E_Ws[r],
        peak_torque_ratio=peak[r],
        ruckig_over_eq5=sim["motion_time_s"][r] / crit.T_s[r],
    )
    if n_cand and sim["ok"][:n_cand].any():
        groups = study_statistics(cycles.sizes, [], crit.E_Ws, sim, None)["per_group"]
        for key, group in (("wide", RANDOM_GROUP), ("near", NEAR_GROUP)):
            if group in groups:
                fig[f"rho_{key}"] = groups[group]["spearman_rho"]
                fig[f"eq4_pick_rank_{key}"] = groups[group]["analytic_best_sim_rank"]
    meter = _meter_Ws(robot, batch, cycles, at)
    if cycles.label in meter:
        fig["energy_electrical_Ws"] = meter[cycles.label]
        fig["electrical_over_eq4"] = meter[cycles.label] / crit.E_Ws[r]
    for key, pair in (
        ("simulated_winner_saving", cycles.winners),
        ("robust_winner_saving", cycles.robust),
    ):
        if pair:
            ref, new = pair if key == "simulated_winner_saving" else pair[::-1]
            fig[key] = 1.0 - drawn[at[new]] / drawn[at[ref]]
            if ref in meter and new in meter:
                fig[f"{key}_electrical"] = 1.0 - meter[new] / meter[ref]
    named = {
        name: {"energy_drawn_Ws": float(drawn[i]), "peak_torque_ratio": float(peak[i])}
        for name, i in at.items()
    }
    return {"figures": {k: float(v) for k, v in fig.items()}, "named": named}


def _meter_Ws(
    robot: Robot, batch: BatchSimulator, cycles: SetCycles, at: dict[str, int]
) -> dict[str, float]:
    """Energy at the meter [W*s] (gaik_sim.criteria.electrical) of the reported cycle and the compared optima, from the
    batch's per-sample inverse dynamics; empty for a robot without drive data."""
    if robot.cabinet is None or not robot.drives:
        return {}
    names = list(dict.fromkeys([cycles.label, *(cycles.winners or ()), *(cycles.robust or ())]))
    ref = batch.reference_samples(cycles.stack[[at[n] for n in names]])
    energy = candidate_figures(robot, ref)["energy_Ws"]
    return {name: float(energy[k]) for k, name in enumerate(names) if ref.ok[k]}


def band(x: np.ndarray) -> dict:
    """Median and 5-95 % band of the finite values of x (None where there are none), and how many they are."""
    x = np.asarray(x, dtype=float)
    x = x[np.isfinite(x)]
    if not x.size:
        return {"median": None, "p05": None, "p95": None, "sets": 0}
    p05, median, p95 = (float(v) for v in np.percentile(x, BAND_PERCENTILES))
    return {"median": median, "p05": p05, "p95": p95, "sets": int(x.size)}


def sensitivity(values: np.ndarray, widths: np.ndarray, figure: np.ndarray) -> np.ndarray:
    """Spearman's rho of each parameter (values (n, P)) with a figure (n,) over the sets where it is finite;
    0 for a parameter of zero width (`widths` (P,): it is constant, so it cannot move the figure) and where
    rho is undefined (a constant figure)."""
    values, figure = np.asarray(values, dtype=float), np.asarray(figure, dtype=float)
    keep = np.isfinite(figure)
    out = np.zeros(values.shape[1])
    for k in np.flatnonzero(np.asarray(widths) > 0):
        rho = spearman_rho(values[keep, k], figure[keep])
        out[k] = rho if np.isfinite(rho) else 0.0
    return out


def chance_rho(n: int, parameters: int) -> float:
    """|rho| that none of `parameters` independent parameters exceeds by chance over n sets, with about 95 %
    probability (Bonferroni: the two-sided 5 % / parameters quantile of rho's normal approximation, sd
    1 / sqrt(n - 1)); inf below 3 sets."""
    if n < 3 or parameters < 1:
        return float("inf")
    from scipy.stats import norm  # here: scipy.stats takes half a second to import

    return float(norm.ppf(1.0 - 0.025 / parameters) / np.sqrt(n - 1))


def influential(
    values: np.ndarray, widths: np.ndarray, figure: np.ndarray, noise: float, most: int = 3
) -> list[int]:
    """Up to `most` parameters (column indices of values (n, P)) that move a figure (n,), strongest first, by
    stepwise rank regression: the parameter whose ranks correlate most with what the parameters already
    chosen leave unexplained of the figure's ranks, while that |rho| exceeds `noise` (chance_rho). The
    stepping keeps a parameter whose design column happens to correlate with a chosen one from being credited
    with its effect; zero-width parameters are never candidates."""
    figure = np.asarray(figure, dtype=float)
    keep = np.isfinite(figure)
    cand = np.flatnonzero(np.asarray(widths) > 0).tolist()
    if keep.sum() < 3 or not cand:
        return []
    y = rankdata(figure[keep]) - (keep.sum() + 1) / 2.0
    X = np.column_stack([rankdata(values[keep, k]) for k in cand]) - (keep.sum() + 1) / 2.0
    chosen: list[int] = []
    resid = y
    for _ in range(most):
        den = np.sqrt((X * X).sum(axis=0) * (resid @ resid))
        rho = np.divide(X.T @ resid, den, out=np.zeros(len(cand)), where=den > 0)
        rho[chosen] = 0.0
        best = int(np.argmax(np.abs(rho)))
        if not abs(rho[best]) > noise:
            break
        chosen.append(best)
        A = X[:, chosen]
        resid = y - A @ np.linalg.lstsq(A, y, rcond=None)[0]
    return [int(cand[k]) for k in chosen]


def shown_parameters(u: dict, most: int = 20) -> list[str]:
    """The parameters the sensitivity figure shows: those named as moving some figure (`influential`), else
    the 8 correlating most with any, strongest first; never one of zero width."""
    wide = [p["name"] for p in u["sets"]["parameters"] if p["high"] > p["low"]]
    strength = {p: max((abs(s[p]) for s in u["sensitivity"].values()), default=0.0) for p in wide}
    ranked = sorted(wide, key=lambda p: (-strength[p], p))
    named = {p for ps in u["influential"].values() for p in ps}
    return ([p for p in ranked if p in named] or [p for p in ranked if strength[p] > 0][:8])[:most]


def uncertainty_study(
    robot: Robot,
    cycles: SetCycles,
    n: int,
    seed: int,
    *,
    balancing: bool = True,
    nominal_batch: BatchSimulator | None = None,
    progress: Callable[[int, int, float], None] | None = None,
) -> dict:
    """The report's `uncertainty` block over n parameter sets seeded by `seed` (see the module docstring);
    `progress(done, n, elapsed_s)` is called after every set."""
    values, robots = parameter_sets(robot, n, seed)
    started = time.perf_counter()
    # Each robot's cycles go to the batch worker processes SETS_AHEAD sets before its figures are taken,
    # so this process builds the next simulators and takes figures while the workers simulate.
    first = nominal_batch or BatchSimulator(robot, balancing=balancing)
    queued = deque([(robot, first, first.submit(cycles.stack))])
    figures_of: list[dict] = []  # the nominal robot's, then each set's

    def take(ahead: int) -> None:
        while len(queued) > ahead:
            r, b, result = queued.popleft()
            figures_of.append(set_figures(r, b, cycles, result()))
            if progress and len(figures_of) > 1:
                progress(len(figures_of) - 1, n, time.perf_counter() - started)

    for r in robots:
        b = BatchSimulator(r, balancing=balancing)
        queued.append((r, b, b.submit(cycles.stack)))
        take(SETS_AHEAD)
    take(0)
    nominal, per_set = figures_of[0], figures_of[1:]
    names = [p.name for p in robot.ranges]
    widths = np.array([p.high - p.low for p in robot.ranges])
    table = {f: np.array([s["figures"][f] for s in per_set]) for f in FIGURES}
    figures = {
        f: {"nominal": _finite(nominal["figures"][f]), **band(x)}
        for f, x in table.items()
        if np.isfinite(x).any() or np.isfinite(nominal["figures"][f])
    }
    sens = {
        f: dict(zip(names, sensitivity(values, widths, table[f]).tolist(), strict=False))
        for f in figures
    }
    noise = chance_rho(n, int(np.count_nonzero(widths > 0)))
    moving = {f: [names[k] for k in influential(values, widths, table[f], noise)] for f in figures}
    conclusions, statements = {}, {}
    for key, (f, op, threshold, text) in CONCLUSIONS.items():
        x = table[f][np.isfinite(table[f])]
        if f not in figures or not x.size:
            continue
        conclusions[key] = float(np.mean(_TESTS[op](x, threshold)))
        nom = nominal["figures"][f]
        statements[key] = {
            "text": text,
            "figure": f,
            "sets": int(x.size),
            "holds": int(np.sum(_TESTS[op](x, threshold))),
            "holds_nominally": bool(_TESTS[op](nom, threshold)) if np.isfinite(nom) else None,
            "depends_on": moving[f],
        }
    peak = table["peak_torque_ratio"]
    saturated = np.flatnonzero(peak > SATURATION_RATIO)
    named = {
        name: {
            k: {
                "nominal": _finite(nominal["named"][name][k]),
                **band([s["named"][name][k] for s in per_set]),
            }
            for k in ("energy_drawn_Ws", "peak_torque_ratio")
        }
        | {
            "saturated_sets": int(
                sum(s["named"][name]["peak_torque_ratio"] > SATURATION_RATIO for s in per_set)
            )
        }
        for name in cycles.named
    }
    return {
        "sets": {
            "n": int(n),
            "seed": int(seed),
            "design": "Latin hypercube (scipy.stats.qmc)",
            "parameters": [
                {"name": p.name, "nominal": p.nominal, "low": p.low, "high": p.high}
                for p in robot.ranges
            ],
            "varied": int(np.count_nonzero(widths > 0)),
            "values": values.tolist(),
        },
        "cycles": {
            "label": cycles.label,
            "candidates": dict(cycles.sizes),
            "candidates_requested": cycles.requested,
            "named": list(cycles.named),
            "winners": list(cycles.winners) if cycles.winners else None,
            "robust": list(cycles.robust) if cycles.robust else None,
            "evaluator": f"inverse dynamics along each ruckig motion on a {FEEDFORWARD_INTERVAL_S * 1e3:g} ms grid "
            "(BatchSimulator), one per parameter set",
        },
        "figures": figures,
        "per_set": {f: table[f].tolist() for f in figures},
        "conclusions": conclusions,
        "statements": statements,
        "sensitivity": sens,
        "sensitivity_noise": float(noise) if np.isfinite(noise) else None,
        "influential": moving,
        "saturated": {
            "count": int(saturated.size),
            "sets": saturated.tolist(),
            "ratio_above": SATURATION_RATIO,
            "depends_on": moving.get("peak_torque_ratio", []),
        },
        "named": named,
    }


def _finite(x: float) -> float | None:
    return float(x) if np.isfinite(x) else None
