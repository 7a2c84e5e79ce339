"""The page: one list of blocks built from the report document, rendered to HTML and to Markdown."""

from __future__ import annotations

from dataclasses import dataclass
from html import escape

import numpy as np

from ..studies.timing import ruckig_text
from .fmt import fmt_ratio, num, pct
from .verdict import electrical_overview, energy_overview, meaning, pooled_note

_MOTION_TEXT = {
    "ruckig": "jerk-limited ruckig motion with guessed acceleration limits",
    "topp": "torque-limited time-optimal motion of simulate-cycle --motion topp",
}
_MOTION_NOTE = {
    "topp": " This run follows the torque-limited motion: the energy figures of this cycle (Figures 1 to 4) "
    "describe it, while the candidates (Figure 7) and the solution files (Figure 8) are simulated "
    "along ruckig motions, so compare those with each other, not with this cycle's energy (a "
    "faster motion draws more)."
}


@dataclass(frozen=True)
class Block:
    """One element of the page: kind is 'h1', 'h2', 'h3', 'p', 'verdict', 'table', 'figure' or 'note'."""

    kind: str
    text: str = ""
    header: tuple[str, ...] = ()
    rows: tuple[tuple[str, ...], ...] = ()
    image: str = ""
    items: tuple[str, ...] = ()
    text_cols: int = 1  # leading table columns holding text (left-aligned); the rest are numbers


_HTML_STYLE = """
body { font-family: "DejaVu Sans", Helvetica, Arial, sans-serif; max-width: 1120px; margin: 2em auto; color: #222;
       line-height: 1.45; }
h1 { font-size: 1.6em; margin-bottom: 0.2em; } \
h2 { font-size: 1.25em; margin-top: 1.8em; border-bottom: 1px solid #ddd; }
h3 { font-size: 1.05em; margin: 1.2em 0 0.3em; }
.verdict { background: #f4f6fa; border-left: 4px solid #4c72b0; padding: 0.6em 1.2em; }
.verdict li { margin: 0.35em 0; }
table { border-collapse: collapse; margin: 0.8em 0; font-size: 0.92em; }
th, td { padding: 0.25em 0.7em; border-bottom: 1px solid #e4e4e4; text-align: right; }
th.text, td.text { text-align: left; white-space: nowrap; }
th { background: #fafafa; }
figure { margin: 1em 0; } figure img { max-width: 100%; }
figcaption { font-size: 0.9em; color: #444; margin-top: 0.3em; }
.note { font-size: 0.85em; color: #555; }
"""


def render_html(blocks: list[Block]) -> str:
    """A self-contained HTML page (figures by relative file name)."""
    out = ["<!DOCTYPE html>", '<html lang="en"><head><meta charset="utf-8">']
    title = next((b.text for b in blocks if b.kind == "h1"), "Energy report")
    out += [f"<title>{escape(title)}</title>", f"<style>{_HTML_STYLE}</style>", "</head><body>"]
    for b in blocks:
        if b.kind in ("h1", "h2", "h3"):
            out.append(f"<{b.kind}>{escape(b.text)}</{b.kind}>")
        elif b.kind == "p":
            out.append(f"<p>{escape(b.text)}</p>")
        elif b.kind == "note":
            out.append(f'<p class="note">{escape(b.text)}</p>')
        elif b.kind == "verdict":
            items = "".join(f"<li>{escape(i)}</li>" for i in b.items)
            out.append(
                f'<div class="verdict"><strong>{escape(b.text)}</strong><ul>{items}</ul></div>'
            )
        elif b.kind == "table":
            left = ' class="text"'
            head = "".join(
                f"<th{left if i < b.text_cols else ''}>{escape(h)}</th>"
                for i, h in enumerate(b.header)
            )
            body = "".join(
                "<tr>"
                + "".join(
                    f"<td{left if i < b.text_cols else ''}>{escape(c)}</td>"
                    for i, c in enumerate(row)
                )
                + "</tr>"
                for row in b.rows
            )
            out.append(f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>")
        elif b.kind == "figure":
            out.append(
                f'<figure><img src="{escape(b.image)}" alt="{escape(b.text)}">'
                f"<figcaption>{escape(b.text)}</figcaption></figure>"
            )
        else:
            raise ValueError(f"block kind {b.kind!r}")
    out.append("</body></html>")
    return "\n".join(out) + "\n"


def _md_cell(text: str) -> str:
    return text.replace("|", "\\|")


def render_markdown(blocks: list[Block]) -> str:
    """The same page as Markdown (GitHub flavour: pipe tables, images by relative file name)."""
    out: list[str] = []
    for b in blocks:
        if b.kind == "h1":
            out.append(f"# {b.text}")
        elif b.kind == "h2":
            out.append(f"## {b.text}")
        elif b.kind == "h3":
            out.append(f"### {b.text}")
        elif b.kind in ("p", "note"):
            out.append(b.text if b.kind == "p" else f"*{b.text}*")
        elif b.kind == "verdict":
            out.append(f"**{b.text}**\n\n" + "\n".join(f"- {i}" for i in b.items))
        elif b.kind == "table":
            rule = (
                "|"
                + "|".join(["---"] * b.text_cols + ["---:"] * (len(b.header) - b.text_cols))
                + "|"
            )
            lines = ["| " + " | ".join(map(_md_cell, b.header)) + " |", rule]
            lines += ["| " + " | ".join(map(_md_cell, row)) + " |" for row in b.rows]
            out.append("\n".join(lines))
        elif b.kind == "figure":
            out.append(f"![{b.text}]({b.image})\n\n*{b.text}*")
        else:
            raise ValueError(f"block kind {b.kind!r}")
    return "\n\n".join(out) + "\n"


def page_blocks(doc: dict) -> list[Block]:
    """The page as blocks, verdict first, from a report document."""
    e, fig = doc["energy"], doc["figures"]
    seg_rows = tuple(
        (
            r["label"],
            f"{r['analytic_Ws'] / 1e3:.2f}",
            f"{r['drawn_Ws'] / 1e3:.2f}",
            f"{r['net_Ws'] / 1e3:.2f}",
            fmt_ratio(r["ratio_drawn"]),
            f"{p / 1e3:.2f}",
        )
        for r, p in zip(e["segments"], e["potential_Ws"], strict=False)
    )
    tot = e["total"]
    seg_rows += (
        (
            "cycle",
            f"{tot['analytic_Ws'] / 1e3:.2f}",
            f"{tot['drawn_Ws'] / 1e3:.2f}",
            f"{tot['net_Ws'] / 1e3:.2f}",
            fmt_ratio(tot["ratio_drawn"]),
            f"{np.sum(e['potential_Ws']) / 1e3:.2f}",
        ),
    )
    joint_rows = tuple(
        (
            r["label"],
            f"{r['analytic_Ws'] / 1e3:.2f}",
            f"{r['drawn_Ws'] / 1e3:.2f}",
            f"{r['net_Ws'] / 1e3:.2f}",
            fmt_ratio(r["ratio_drawn"]),
        )
        for r in e["joints"]
    )
    energy_header = ("segment", "eq. (4) [kW·s]", "drawn [kW·s]", "net [kW·s]", "drawn / eq. (4)")
    s = doc["settings"]
    blocks = [
        Block("h1", f"Energy report: {doc['label']}"),
        Block(
            "note",
            f"The paper's per-degree energy model (eq. 4: every joint charged a fixed W·s per degree) against "
            f"the motor torques of a MuJoCo simulation of the {_MOTION_TEXT[s.get('motion', 'ruckig')]} "
            f"({s['timestep_s'] * 1e3:g} ms physics, balancing {'on' if s['balancing'] else 'off'}). Drawn: "
            "integral of the positive part of torque x joint velocity (no recovery); net: integral of torque x "
            "velocity (full recovery)." + _MOTION_NOTE.get(s.get("motion", "ruckig"), ""),
        ),
        Block("verdict", "Verdict", items=tuple(doc["verdict"])),
        Block("h2", "Energy per segment and per joint"),
        Block(
            "figure",
            "Figure 1. Energy by eq. (4) against the simulated energy drawn and net [kW·s], per segment "
            "(top) and per joint over the whole cycle (bottom). Negative net: the motors brake a descending arm.",
            image=fig["energy"],
        ),
        Block("table", header=energy_header + ("potential change [kW·s]",), rows=seg_rows),
        Block("table", header=("joint",) + energy_header[1:], rows=joint_rows),
        Block(
            "figure",
            "Figure 2. Per segment and joint, the simulated energy drawn minus eq. (4) [kW·s]: blue where "
            "eq. (4) overcharges, red where it undercharges.",
            image=fig["energy_cells"],
        ),
        Block("h2", "Where the models differ most, and why"),
        *(Block("p", line) for line in energy_overview(doc)),
        *(
            b
            for x in e["explanations"]
            for b in [
                Block("h3", f"{x['segment']}, {x['why']}"),
                *(Block("p", line) for line in x["sentences"]),
            ]
        ),
        *_electrical_blocks(doc),
        Block("h2", "The whole cycle against time"),
        Block(
            "figure",
            "Figure 4. Simulated joint angle [deg], velocity [deg/s], motor torque [kN·m] and mechanical "
            "power [kW] over the cycle; dashed lines mark when the tool is due at each operating point.",
            image=fig["time_series"],
        ),
    ]
    blocks += _time_blocks(doc)
    blocks += _candidate_blocks(doc)
    blocks += _solution_blocks(doc)
    return blocks


def _candidate_blocks(doc: dict) -> list[Block]:
    cand = doc.get("candidates")
    out = [Block("h2", "Does eq. (4) rank cycles the way physics does?")]
    if not cand:
        return out + [Block("p", "No candidate study in this report (--candidates 0).")]
    rows = [
        (
            "all groups together",
            str(cand["all"]["n"]),
            num(cand["all"]["spearman_rho"]),
            pct(cand["all"]["discordant_pair_fraction"]),
            f"{cand['all']['analytic_best_sim_rank']}",
            pct(cand["all"]["excess_over_sim_best"]),
        )
    ]
    for label, st in cand["per_group"].items():
        lo, hi = st["spearman_interval_95"]
        rows.append(
            (
                label,
                str(st["n"]),
                f"{num(st['spearman_rho'])} ({num(lo)} to {num(hi)})",
                pct(st["discordant_pair_fraction"]),
                f"{st['analytic_best_sim_rank']}",
                pct(st["excess_over_sim_best"]),
            )
        )
    failed = sum(g["failed"] for g in cand["groups"].values())
    out += [
        Block(
            "figure",
            f"Figure 7. Simulated energy drawn against eq. (4) [kW·s] for {cand['all']['n']} feasible "
            "candidate cycles (random and nearby ones reach every point, P9 its nearest reachable point"
            + (
                f"; the GA population from {doc['settings']['population']} as the GA left it"
                if doc["settings"].get("population")
                else ""
            )
            + "); energy drawn "
            f"from {cand['evaluator']}; open markers: the solution files (legend). A perfect proxy would put the "
            "points on a rising curve.",
            image=doc["figures"]["candidates"],
        ),
        Block(
            "table",
            header=(
                "candidates",
                "n",
                "Spearman rho (95 % bootstrap)",
                "pairs misordered",
                "rank of eq. (4)'s pick",
                "its extra energy",
            ),
            rows=tuple(rows),
        ),
        *(Block("p", line) for line in meaning(cand, doc["label"]) + pooled_note(cand)),
    ]
    if failed:
        out.append(Block("note", f"{failed} candidates could not be simulated and are left out."))
    return out


def _solution_blocks(doc: dict) -> list[Block]:
    sols = doc.get("solutions") or []
    out = [Block("h2", "The paper's solutions and ours, side by side")]
    if not sols:
        return out + [Block("p", "No solution files found.")]
    rows = tuple(
        (
            s["label"],
            f"{s['T_analytic_s']:.2f}",
            f"{s['T_ruckig_s']:.2f}",
            f"{s['A_rad']:.2f}",
            f"{s['E_analytic_Ws'] / 1e3:.2f}",
            f"{s['E_drawn_Ws'] / 1e3:.2f}",
            f"{s['E_net_Ws'] / 1e3:.2f}",
            num(s["E_electrical_Ws"] / 1e3 if s.get("E_electrical_Ws") is not None else None),
            f"{s['D_analytic_m']:.3f}",
            f"{s['D_simulated_m']:.3f}",
        )
        for s in sols
    )
    out += [
        Block(
            "figure",
            "Figure 8. Energy by eq. (4), simulated (mechanical, drawn and net) and at the meter "
            "[kW·s] (left) and cycle time by eq. (5) and ruckig [s] (right) for every solution file.",
            image=doc["figures"]["solutions"],
        ),
        Block(
            "table",
            header=(
                "solution",
                "T eq. (5) [s]",
                "T ruckig [s]",
                "rotation [rad]",
                "E eq. (4) [kW·s]",
                "E drawn [kW·s]",
                "E net [kW·s]",
                "E meter [kW·s]",
                "D_tr analytic [m]",
                "D_tr simulated [m]",
            ),
            rows=rows,
        ),
        Block(
            "note",
            "D_tr: summed distance of the tool from the ten operating points, from the joint angles (analytic) "
            "and from the simulated tool at each arrival (simulated). P9 is out of reach: no cycle goes below "
            "0.051 m. The paper's solutions miss several points, so their energy is not for the same task.",
        ),
    ]
    eb = doc.get("energy_bound")
    if eb:
        far = "; ".join(f"{label} {100 * d:+.1f} %" for label, d in eb["distance"].items())
        out.append(
            Block(
                "note",
                f"Certified lower bound on eq. (4) energy of every cycle that reaches the points (bound-cycle, "
                f"{eb['file']}): {eb['bound_Ws']:,.0f} W·s, {100 * eb['gap']:.2f} % below the best known "
                f"{eb['best_known_Ws']:,.0f} W·s. Each solution's E eq. (4) above it: {far} (below zero: "
                "the cycle misses the points).",
            )
        )
    em = doc.get("energy_models", {})
    out.append(Block("h2", "Optimising simulated energy instead of eq. (4)"))
    if em.get("analytic") and em.get("simulated"):
        rows = tuple(
            (
                label,
                s["label"],
                f"{s['E_analytic_Ws'] / 1e3:.2f}",
                f"{s['E_drawn_Ws'] / 1e3:.2f}",
                f"{s['E_net_Ws'] / 1e3:.2f}",
                num(s["E_electrical_Ws"] / 1e3 if s.get("E_electrical_Ws") else None),
                f"{s['T_ruckig_s']:.2f}",
                f"{s['D_analytic_m']:.3f}",
                f"{s['peak_torque_ratio']:.2f}",
            )
            for label, s in (
                ("eq. (4) energy", em["analytic"]),
                ("simulated energy", em["simulated"]),
            )
        )
        out.append(
            Block(
                "table",
                header=(
                    "optimised for",
                    "solution",
                    "E eq. (4) [kW·s]",
                    "E drawn [kW·s]",
                    "E net [kW·s]",
                    "E meter [kW·s]",
                    "T ruckig [s]",
                    "D_tr [m]",
                    "peak torque / limit",
                ),
                rows=rows,
                text_cols=2,
            )
        )
    out.append(Block("p", em.get("note", "")))
    return out


def _electrical_blocks(doc: dict) -> list[Block]:
    out = [Block("h2", "What a meter would read")]
    el = doc.get("electrical")
    if not el:
        return out + [
            Block(
                "p",
                "Absent: this run's summary.json holds no electrical record (it predates the drive "
                "model); rerun simulate-cycle.",
            )
        ]
    k = lambda x: f"{x / 1e3:.2f}"  # noqa: E731
    parts = ("copper_loss_Ws", "gear_loss_Ws", "drive_loss_Ws", "dumped_Ws", "standby_Ws")
    seg_rows = tuple(
        (
            r["label"],
            k(r["analytic_Ws"]),
            k(r["drawn_Ws"]),
            k(r["net_Ws"]),
            k(r["electrical_Ws"]),
            *(k(r[p]) for p in parts),
        )
        for r in el["segments"] + [el["total"]]
    )
    joint_rows = tuple(
        (
            j["label"],
            k(m["analytic_Ws"]),
            k(m["drawn_Ws"]),
            k(m["net_Ws"]),
            k(j["energy_Ws"]),
            k(j["returned_Ws"]),
            k(j["copper_loss_Ws"]),
            k(j["gear_loss_Ws"]),
            k(j["drive_loss_Ws"]),
        )
        for j, m in zip(el["joints"], doc["energy"]["joints"], strict=False)
    )
    bus = (
        "one DC bus shared by the six inverters"
        if el["total"]["dc_bus"] == "shared"
        else "a DC bus per axis"
    )
    return out + [
        *(Block("p", line) for line in electrical_overview(doc)),
        Block(
            "figure",
            "Figure 3. The energy the cabinet draws from the grid [kW·s], by part (they add up to it): the "
            "mechanical work left in the arm (net), gear, copper and inverter losses, what the braking "
            "resistor burns and the cabinet's standby; per segment (top; dots: the meter) and for the cycle "
            "beside eq. (4) and the mechanical energy drawn and net (bottom).",
            image=doc["figures"]["electrical"],
        ),
        Block(
            "table",
            header=(
                "segment",
                "eq. (4) [kW·s]",
                "mech. drawn [kW·s]",
                "mech. net [kW·s]",
                "meter [kW·s]",
                "copper [kW·s]",
                "gear [kW·s]",
                "inverter [kW·s]",
                "braking resistor [kW·s]",
                "standby [kW·s]",
            ),
            rows=seg_rows,
        ),
        Block(
            "table",
            header=(
                "joint",
                "eq. (4) [kW·s]",
                "mech. drawn [kW·s]",
                "mech. net [kW·s]",
                "from the bus [kW·s]",
                "back to the bus [kW·s]",
                "copper [kW·s]",
                "gear [kW·s]",
                "inverter [kW·s]",
            ),
            rows=joint_rows,
        ),
        Block(
            "note",
            f"Electrical model (gaik_sim.criteria.electrical): per axis, mechanical power plus "
            f"gear loss in the direction "
            f"the power flows plus copper loss R (motor torque / k_t)^2, through the inverter, onto {bus}; the "
            "grid supplies the positive part of the bus power, a braking resistor takes what is left negative, "
            "and the cabinet draws its standby power throughout. Every drive number is assumed (sized in "
            "models/irb6400fhd.toml, no published data for the IRB 6400's motors): read these figures as an "
            "estimate of the order of magnitude and of the split, not as a measurement.",
        ),
    ]


def _time_blocks(doc: dict) -> list[Block]:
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
