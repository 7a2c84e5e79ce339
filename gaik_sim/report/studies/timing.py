"""The report's time section: the paper's time (eq. 5), ruckig's and the torque-limited (topp) time per segment and
for the cycle, and the time ranking study: does eq. (5) rank the energy study's candidates as the torque-limited
time does, and where does its fastest candidate rank?"""

from __future__ import annotations

from dataclasses import asdict

import numpy as np

from ...criteria.paper import evaluate_cycle
from ...model.robot import Robot
from ...motion.jerk_limited import plan_cycles
from ...motion.torque_limited import GRID_INTERVALS, plan_topp_durations
from ..render.fmt import pct
from ..render.verdict import MAX_INTERVAL_WIDTH
from .ranking import NEAR_GROUP, NEAR_SPREAD_RAD, RANDOM_GROUP
from .stats import rank_agreement, spearman_interval

FASTEST_SLACK = (
    0.01  # eq. (5)'s fastest candidate "nearly" the fastest: within 1 % of its torque-limited time
)
TIME_MODELS = ("eq5", "ruckig")  # the time models ranked against the torque-limited time


def cycle_times(summary: dict, topp_motion=None, topp_error: str | None = None) -> dict:
    """Per segment and for the cycle: eq. (5)'s T_p2p, ruckig's and the torque-limited duration [s], their
    ratios, and the limits that set the torque-limited motion's pace.

    The torque-limited figures are the summary's `topp` blocks in a --motion topp run, or, for a ruckig run,
    those of `topp_motion` (the `motion.torque_limited.PathMotion` of the run's cycle); None with
    `topp_error` (why the cycle has no motion within the limits): NaN."""
    segs, tot = summary["segments"], summary["totals"]
    if summary["settings"].get("motion", "ruckig") == "topp":
        topp_s = [s["topp"]["duration_s"] for s in segs]
        phases = [s["topp"]["phases"] for s in segs]
        source, grid = "the run (--motion topp)", tot["topp"]["grid_intervals"]
    elif topp_motion is not None:
        topp_s = [float(d) for d in topp_motion.duration_seg_s]
        phases = [
            [asdict(p) for p in topp_motion.phases if p.segment == j] for j in range(len(segs))
        ]
        source, grid = (
            "planned for this report (topp.plan_topp on the run's model)",
            int(topp_motion.sdd_1_s2.shape[1]),
        )
    else:
        topp_s, phases = [float("nan")] * len(segs), [[] for _ in segs]
        source, grid = f"no motion within the limits: {topp_error}", None
    rows = [
        _row(
            seg["label"],
            seg["analytic"]["T_p2p_s"],
            seg["ruckig"]["duration_s"],
            topp_s[j],
            phases[j],
        )
        for j, seg in enumerate(segs)
    ]
    total = _row(
        "cycle",
        tot["analytic"]["T_s"],
        tot["ruckig"]["duration_s"],
        float(np.sum(topp_s)),
        [p for ph in phases for p in ph],
    )
    return {"source": source, "grid_intervals": grid, "segments": rows, "total": total}


def _row(label: str, T_p2p_s: float, ruckig_s: float, topp_s: float, phases: list[dict]) -> dict:
    """One line of the time table; `limits` ranks the (limit, joint) pairs by the share of the time they set."""
    share: dict[str, float] = {}
    for p in phases if topp_s > 0 else ():
        key = f"{p['limit']} {p['joint']}"
        share[key] = share.get(key, 0.0) + (p["end_s"] - p["start_s"]) / topp_s
    torque = sum(v for k, v in share.items() if k.startswith("torque"))

    def ratio(x, y):
        return float(x / y) if y > 0 and np.isfinite(x) else None

    return {
        "label": label,
        "T_p2p_s": float(T_p2p_s),
        "ruckig_s": float(ruckig_s),
        "topp_s": float(topp_s),
        "topp_over_T_p2p": ratio(topp_s, T_p2p_s),
        "topp_over_ruckig": ratio(topp_s, ruckig_s),
        "ruckig_over_T_p2p": ratio(ruckig_s, T_p2p_s),
        "torque_limited_share": float(torque),
        "limits": [
            {"limit": k, "share": float(v)} for k, v in sorted(share.items(), key=lambda kv: -kv[1])
        ],
    }


def time_study(
    robot: Robot,
    points_m: np.ndarray,
    groups: dict[str, np.ndarray],
    batch,
    rng: np.random.Generator,
    named: dict[str, np.ndarray] | None = None,
    resamples: int = 1000,
) -> dict:
    """Eq. (5) and ruckig's time against the torque-limited time over the candidate `groups` (label -> (n, N, 6)
    [rad], the energy study's), planned by `motion.torque_limited.plan_topp_durations` with `batch`'s
    limits and inverse dynamics (a BatchSimulator: Pinocchio in inverse mode). `named` cycles (N, 6)
    are reported as marks, not counted as candidates, and planned with MuJoCo's mj_inverse as
    simulate-cycle --motion topp plans them (it adds a joint limit's constraint force where a cycle
    sits on a limit, as the paper's cycles do). `resamples`: bootstrap resamples of each interval of
    rho."""
    named = named or {}
    cand = np.concatenate(list(groups.values()))
    marked = np.array([np.asarray(q, dtype=float) for q in named.values()]).reshape(
        -1, *cand.shape[1:]
    )
    stack = np.concatenate([cand, marked])
    limits = {
        "velocity_rad_s": robot.velocity_rad_s,
        "torque_limit_Nm": batch.plant.limit_Nm,
        "damping_Nms_per_rad": batch.plant.model.dof_damping,
    }
    dynamics = batch.dynamics.torque if batch.dynamics is not None else batch.plant.inverse_dynamics
    topp = np.concatenate(
        [
            plan_topp_durations(cand, inverse_dynamics=dynamics, **limits),
            plan_topp_durations(marked, inverse_dynamics=batch.plant.inverse_dynamics, **limits),
        ]
    )
    ruckig_batch = plan_cycles(robot, stack)
    times = {
        "eq5": evaluate_cycle(robot, stack, points_m).T_s,
        "ruckig": np.where(ruckig_batch.ok, ruckig_batch.duration_s, np.nan),
        "topp": topp,
    }
    ok = np.isfinite(times["topp"]) & np.isfinite(times["ruckig"])
    out_groups, start = {}, 0
    for label, cycles in groups.items():
        sl = slice(start, start + len(cycles))
        start += len(cycles)
        keep = ok[sl]
        out_groups[label] = {
            "n": len(cycles),
            "failed": int((~keep).sum()),
            **{f"{k}_s": v[sl][keep].tolist() for k, v in times.items()},
        }
    n_cand = start
    keep = ok[:n_cand]
    cand = {k: v[:n_cand][keep] for k, v in times.items()}
    per_group = {}
    for label, g in out_groups.items():
        if len(g["topp_s"]) >= 2:
            per_group[label] = {
                m: {
                    **rank_agreement(g[f"{m}_s"], g["topp_s"]),
                    "spearman_interval_95": spearman_interval(
                        g[f"{m}_s"], g["topp_s"], rng, resamples
                    ),
                }
                for m in TIME_MODELS
            }
    marks = {}
    for k, label in enumerate(named):
        i = n_cand + k
        if ok[i]:
            marks[label] = {
                **{f"{m}_s": float(v[i]) for m, v in times.items()},
                "candidates_faster": int(np.count_nonzero(cand["topp"] < times["topp"][i])),
            }
    return {
        "evaluator": f"topp.plan_topp_durations ({GRID_INTERVALS} pieces per segment) with the batch evaluator's "
        "inverse dynamics"
        + (" (Pinocchio)" if batch.dynamics is not None else " (mj_inverse)")
        + ", the solution files with MuJoCo's mj_inverse as simulate-cycle --motion topp",
        "groups": out_groups,
        "all": {m: rank_agreement(cand[m], cand["topp"]) for m in TIME_MODELS}
        if keep.sum() >= 2
        else None,
        "per_group": per_group,
        "marks": marks,
    }


def _too_few(st: dict) -> bool:
    lo, hi = st["spearman_interval_95"]
    return not (np.isfinite(lo) and np.isfinite(hi)) or hi - lo > MAX_INTERVAL_WIDTH


def _pick(st: dict, n: int) -> str:
    if st["analytic_best_sim_rank"] == 1:
        return "its fastest is the fastest"
    return (
        f"its fastest ranks {st['analytic_best_sim_rank']} of {n}, {100 * st['excess_over_sim_best']:.1f} % slower "
        "than the fastest"
    )


def _group_text(st: dict, n: int) -> str:
    lo, hi = st["spearman_interval_95"]
    return (
        f"rho = {st['spearman_rho']:.2f} (95 % interval {lo:.2f} to {hi:.2f}), "
        f"{pct(st['discordant_pair_fraction'])} of pairs misordered; {_pick(st, n)}"
    )


def answer(study: dict | None) -> str:
    """'Does the paper's time model pick the fastest cycles?' answered from the wide and near groups'
    eq. (5) ranking."""
    groups = (study or {}).get("per_group", {})
    wide, near = groups.get(RANDOM_GROUP), groups.get(NEAR_GROUP)
    if not (wide and near):
        why = (
            "no candidates"
            if study is None
            else "too few candidates have a motion within the torque limits"
        )
        return f"Does eq. (5) pick the fastest cycles? Not studied here ({why})."
    w, n_ = wide["eq5"], near["eq5"]
    nw, nn = (
        len(study["groups"][RANDOM_GROUP]["topp_s"]),
        len(study["groups"][NEAR_GROUP]["topp_s"]),
    )
    head = "Does eq. (5) pick the fastest cycles? "
    body = (
        f"Over {nw} random feasible cycles {_group_text(w, nw)}; over {nn} cycles near this one (wrists moved by up "
        f"to {NEAR_SPREAD_RAD:g} rad) {_group_text(n_, nn)}."
    )
    if _too_few(w) or _too_few(n_):
        return head + (
            f"Too few candidates to tell (an interval of rho is wider than {MAX_INTERVAL_WIDTH:g}). "
            + body
        )
    worst = max(w["excess_over_sim_best"], n_["excess_over_sim_best"])
    if w["analytic_best_sim_rank"] == 1 and n_["analytic_best_sim_rank"] == 1:
        grade = "Yes, in these samples: its fastest candidate is the fastest in both groups. "
    elif worst <= FASTEST_SLACK:
        grade = f"Nearly: its pick is within {100 * worst:.1f} % of the fastest torque-limited candidate. "
    else:
        grade = f"No: its pick is up to {100 * worst:.1f} % slower than the fastest torque-limited candidate. "
    return head + grade + body


def time_verdict(time_doc: dict) -> list[str]:
    """The verdict's lines on time: this cycle's three times, and the answer of the ranking study."""
    t = time_doc["cycle"]["total"]
    if t["topp_over_T_p2p"] is None:
        first = (
            f"Time: eq. (5) gives {t['T_p2p_s']:.2f} s for this cycle, ruckig's motion {t['ruckig_s']:.2f} s; no "
            f"motion within the torque limits exists ({time_doc['cycle']['source'].split(': ', 1)[-1]})."
        )
        return [first, answer(time_doc.get("study"))]
    first = (
        f"Time: eq. (5) gives {t['T_p2p_s']:.2f} s for this cycle; the fastest motion the torque and velocity "
        f"limits allow along the same path takes {t['topp_s']:.2f} s ({t['topp_over_T_p2p']:.2f} times eq. (5), "
        f"torque-limited {pct(t['torque_limited_share'])} of the time), ruckig's motion with guessed acceleration "
        f"limits {t['ruckig_s']:.2f} s ({t['ruckig_over_T_p2p']:.2f} times)."
    )
    return [first, answer(time_doc.get("study"))]


def ruckig_text(study: dict) -> str | None:
    """How ruckig's time ranks the candidates beside eq. (5), on the near group (where the choice is made)."""
    near = study["per_group"].get(NEAR_GROUP)
    if not near:
        return None
    n = len(study["groups"][NEAR_GROUP]["topp_s"])
    e, r = near["eq5"], near["ruckig"]
    better = "a better" if r["spearman_rho"] > e["spearman_rho"] else "a worse"
    return (
        f"Ruckig's time (guessed acceleration and jerk limits) is {better} proxy than eq. (5) near this cycle: "
        f"{_group_text(r, n)}."
    )
