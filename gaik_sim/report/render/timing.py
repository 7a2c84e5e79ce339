"""The report page's time section as blocks: eq. (5), ruckig and the torque-limited time."""

from __future__ import annotations

import numpy as np

from ..studies.timing import ruckig_text
from .fmt import fmt_ratio, num, pct
from .page import Block

__all__ = ["MOTION_NOTE", "MOTION_TEXT", "time_blocks"]

MOTION_TEXT = {
    "ruckig": "jerk-limited ruckig motion with guessed acceleration limits",
    "topp": "torque-limited time-optimal motion of simulate-cycle --motion topp",
}


MOTION_NOTE = {
    "topp": " This run follows the torque-limited motion: the energy figures of this cycle (Figures 1 to 4) "
    "describe it, while the candidates (Figure 7) and the solution files (Figure 8) are simulated "
    "along ruckig motions, so compare those with each other, not with this cycle's energy (a "
    "faster motion draws more)."
}


def time_blocks(doc: dict) -> list[Block]:
    """The time section: eq. (5), ruckig and torque-limited time per segment, and the time ranking study."""
    tm = doc["time"]
    c = tm["cycle"]
    f = lambda x: num(x) if x is None or not np.isfinite(x) else f"{x:.3f}"  # noqa: E731
    limits = lambda r: ", ".join(f"{x['limit']} {pct(x['share'])}" for x in r["limits"][:2]) or "-"  # noqa: E731
    rows = tuple(
        (
            r["label"],
            f(r["T_p2p_s"]),
            f(r["ruckig_s"]),
            f(r["topp_s"]),
            fmt_ratio(r["ruckig_over_T_p2p"]),
            fmt_ratio(r["topp_over_T_p2p"]),
            fmt_ratio(r["topp_over_ruckig"]),
            pct(r["torque_limited_share"]) if r["topp_over_T_p2p"] is not None else "-",
            limits(r),
        )
        for r in c["segments"] + [c["total"]]
    )
    grid = f", {c['grid_intervals']} pieces per segment" if c["grid_intervals"] else ""
    out = [
        Block("h2", "Cycle time: eq. (5), ruckig and the torque-limited motion"),
        Block(
            "p",
            "Eq. (5) charges each segment its largest joint angle over that joint's rated speed and ignores "
            "acceleration. Ruckig's motion is jerk-limited with guessed acceleration and jerk limits (ABB publishes "
            "none). The torque-limited motion is the fastest rest-to-rest motion along each segment's straight "
            "joint-space line that the joint velocity limits (Table 1) and the model's peak torques allow (inverse "
            f"dynamics with armature, friction and the balancing spring; {c['source']}{grid}).",
        ),
        Block(
            "figure",
            "Figure 5. Per segment, the paper's T_p2p (eq. 5) beside the duration of the ruckig motion and "
            "of the torque-limited motion [s].",
            image=doc["figures"]["durations"],
        ),
        Block(
            "table",
            header=(
                "segment",
                "T_p2p [s]",
                "ruckig [s]",
                "torque-limited [s]",
                "ruckig / T_p2p",
                "torque-limited / T_p2p",
                "torque-limited / ruckig",
                "torque limit binds",
                "limits setting the pace (share of the time)",
            ),
            rows=rows,
            text_cols=1,
        ),
        Block("h3", "Does the paper's time model pick the fastest cycles?"),
    ]
    st = tm.get("study")
    if not st:
        return out + [Block("p", "No candidate study in this report (--candidates 0).")]
    n = sum(len(g["topp_s"]) for g in st["groups"].values())
    names = {"eq5": "eq. (5)", "ruckig": "ruckig"}
    rank_rows = []
    for label, per in st["per_group"].items():
        for m, a in per.items():
            lo, hi = a["spearman_interval_95"]
            rank_rows.append(
                (
                    label,
                    names[m],
                    str(a["n"]),
                    f"{num(a['spearman_rho'])} ({num(lo)} to {num(hi)})",
                    pct(a["discordant_pair_fraction"]),
                    str(a["analytic_best_sim_rank"]),
                    f"{100 * a['excess_over_sim_best']:.1f} %",
                )
            )
    out += [
        Block(
            "figure",
            f"Figure 6. Torque-limited cycle time against eq. (5) [s] for the {n} candidate cycles of the "
            "energy ranking study below (all of them; the same cycles), on the right the cycles near this one "
            "alone; open markers: the solution files. A perfect proxy would put the points on a rising "
            "curve.",
            image=doc["figures"]["time_candidates"],
        ),
        Block(
            "table",
            header=(
                "candidates",
                "time model",
                "n",
                "Spearman rho against torque-limited (95 % bootstrap)",
                "pairs misordered",
                "torque-limited rank of its fastest",
                "its extra time",
            ),
            rows=tuple(rank_rows),
            text_cols=2,
        ),
        Block("p", tm["verdict"][-1]),
    ]
    extra = ruckig_text(st)
    if extra:
        out.append(Block("p", extra))
    if st["marks"]:
        out.append(
            Block(
                "table",
                header=(
                    "solution",
                    "eq. (5) [s]",
                    "ruckig [s]",
                    "torque-limited [s]",
                    f"candidates faster (of {n})",
                ),
                rows=tuple(
                    (
                        k,
                        f(m["eq5_s"]),
                        f(m["ruckig_s"]),
                        f(m["topp_s"]),
                        str(m["candidates_faster"]),
                    )
                    for k, m in st["marks"].items()
                ),
            )
        )
    failed = sum(g["failed"] for g in st["groups"].values())
    out.append(
        Block(
            "note",
            f"Torque-limited times from {st['evaluator']}"
            + (
                f"; {failed} candidates have no motion within the limits and are left out"
                if failed
                else ""
            )
            + ". Ruckig's motions leave the straight line (each joint has its own profile), so the "
            "torque-limited motion's path is the straight line only.",
        )
    )
    return out
