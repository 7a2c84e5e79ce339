"""The uncertainty section's words and blocks: each conclusion worded by how often it holds over the parameter
sets (robust in at least ROBUST_SHARE of them, else it depends, and on what), the bands table, the
saturated sets and the sensitivity figure; everything from the document's `uncertainty` block."""

from __future__ import annotations

from ..studies.ranking import NEAR_GROUP, RANDOM_GROUP
from ..studies.uncertainty import CONCLUSIONS, FIGURES, ROBUST_SHARE
from .fmt import num, pct
from .page import Block

_KWS = {"energy_drawn_Ws", "energy_electrical_Ws"}
_SHARES = {
    "simulated_winner_saving",
    "simulated_winner_saving_electrical",
    "robust_winner_saving",
    "robust_winner_saving_electrical",
}
_RANKS = {"eq4_pick_rank_wide", "eq4_pick_rank_near"}


def figure_text(name: str, x: float | None) -> str:
    """A band value as the page writes it: kW*s, a percentage with one decimal, a rank, or two decimals."""
    if x is None:
        return "-"
    if name in _KWS:
        return f"{x / 1e3:.2f}"
    if name in _SHARES:
        return f"{100 * x:.1f} %"
    if name in _RANKS:
        return f"{x:g}"
    return f"{x:.2f}"


def _band_text(u: dict, name: str) -> str:
    f = u["figures"][name]
    return f"median {figure_text(name, f['median'])}, 5-95 % {_range_text(name, f)}"


def _range_text(name: str, b: dict) -> str:
    return f"{figure_text(name, b['p05'])} to {figure_text(name, b['p95'])}"


def _robust(share: float) -> bool:
    """A conclusion holding, or failing, in at least ROBUST_SHARE of the sets."""
    return max(share, 1.0 - share) >= ROBUST_SHARE


def _on(u: dict, params: list[tuple[str, str]]) -> str:
    """'most on A (rho = +0.81), B (rho = -0.45) and C (...)' for (parameter, figure) pairs (rho: their rank
    correlation), or that none stands out."""
    if not params:
        return "on no single parameter beyond chance correlation"
    parts = [f"{p} (rho = {u['sensitivity'][f][p]:+.2f})" for p, f in params]
    return "most on " + (
        ", ".join(parts[:-1]) + " and " + parts[-1] if len(parts) > 1 else parts[0]
    )


def conclusion_sentence(u: dict, key: str) -> str:
    """One conclusion worded by how often it holds over the sets."""
    st = u["statements"][key]
    f, k, n = st["figure"], st["holds"], st["sets"]
    share = k / n
    band = f"{FIGURES[f]}: {_band_text(u, f)}"
    if _robust(share) and share >= 0.5:
        return f"Robust: {st['text']}, in {k} of {n} parameter sets ({band})."
    if _robust(share):
        return f"Robust, the other way: {st['text']} in only {k} of {n} parameter sets ({band})."
    return (
        f"Depends: {st['text']} in {k} of {n} parameter sets ({pct(share)}; {band}); it depends "
        + _on(u, [(p, f) for p in st["depends_on"]])
        + "."
    )


def robustness_verdict(doc: dict) -> list[str]:
    """The verdict's line on the uncertainty study (nothing without one)."""
    u = doc.get("uncertainty")
    if not u:
        return []
    keys = [k for k in CONCLUSIONS if k in u["statements"]]
    robust = [k for k in keys if _robust(u["conclusions"][k])]
    fragile = [k for k in keys if k not in robust]
    n = u["sets"]["n"]
    text = (
        f"Over {n} parameter sets (each [assumed] number of the robot data within its stated range), "
        f"{len(robust)} of the {len(keys)} conclusions hold, or fail, in at least {pct(ROBUST_SHARE)} of the sets"
    )
    if fragile:
        text += "; " + "; ".join(
            f"whether {u['statements'][k]['text']} depends on the data ({pct(u['conclusions'][k])} "
            f"of the sets), {_on(u, [(p, u['statements'][k]['figure']) for p in u['statements'][k]['depends_on'][:1]])}"
            for k in fragile
        )
    sat = u["saturated"]["count"]
    text += (
        f". In {sat} of the {n} sets the drives cannot follow this cycle (peak torque above a limit); they are "
        "kept in the bands and counted."
        if sat
        else ". In every set the drives can follow this cycle."
    )
    return [text]


def _subset_note(doc: dict) -> list[Block]:
    """How the subset's nominal rho compares with the whole study's: its sampling error, the same in every set."""
    u, cand = doc["uncertainty"], doc.get("candidates")
    groups = {
        k: v
        for k, v in (("wide", RANDOM_GROUP), ("near", NEAR_GROUP))
        if f"rho_{k}" in u["figures"] and cand and v in cand["per_group"]
    }
    if not groups:
        return []
    parts = [
        f"{num(u['figures'][f'rho_{k}']['nominal'])} ({k}, {u['cycles']['candidates'][g]} candidates) against "
        f"{num(cand['per_group'][g]['spearman_rho'])} over the study's {cand['per_group'][g]['n']}"
        for k, g in groups.items()
    ]
    return [
        Block(
            "note",
            "Nominal rho on the subset: "
            + "; ".join(parts)
            + ". The difference is the subset's sampling "
            "error, the same in every set: the bands show how far the parameters move the rank figures "
            "of these candidates.",
        )
    ]


def uncertainty_blocks(doc: dict) -> list[Block]:
    """The uncertainty section of the page (nothing without an uncertainty study)."""
    u = doc.get("uncertainty")
    if not u:
        return []
    s, c, n = u["sets"], u["cycles"], u["sets"]["n"]
    cand = sum(c["candidates"].values())
    rows = tuple(
        (
            FIGURES[k],
            figure_text(k, f["nominal"]),
            figure_text(k, f["median"]),
            figure_text(k, f["p05"]),
            figure_text(k, f["p95"]),
            str(f["sets"]),
        )
        for k in FIGURES
        if k in u["figures"]
        for f in [u["figures"][k]]
    )
    concl = tuple(
        (
            u["statements"][k]["text"],
            f"{u['statements'][k]['holds']} of {u['statements'][k]['sets']}",
            pct(u["conclusions"][k]),
            "robust" if _robust(u["conclusions"][k]) else "depends",
            ", ".join(u["statements"][k]["depends_on"]) or "-",
        )
        for k in CONCLUSIONS
        if k in u["statements"]
    )
    sat = u["saturated"]
    named = tuple(
        (
            name,
            *(
                x
                for k in ("energy_drawn_Ws", "peak_torque_ratio")
                for x in (
                    figure_text(k, u["named"][name][k]["median"]),
                    _range_text(k, u["named"][name][k]),
                )
            ),
            str(u["named"][name]["saturated_sets"]),
        )
        for name in c["named"]
    )
    noise = u["sensitivity_noise"]
    out = [
        Block("h2", f"How robust the figures are: {n} parameter sets"),
        Block(
            "p",
            f"Every [assumed] number of the robot data file with a stated range ({s['varied']} of "
            f"{len(s['parameters'])} ranges are wider than zero) is drawn from a {s['design']} design over its "
            f"range, seed {s['seed']}; each set is a full robot (its MJCF generated like generate-model's) "
            f"simulated by its own evaluator: {c['evaluator']}. Every set simulates the same cycles: "
            f"{len(c['named'])} named cycles ({c['label']} and the solution files with its points) and {cand} of "
            "the ranking study's candidates (the first of each group). "
            "The nominal column is the same evaluator with the "
            "nominal data, so it can differ slightly from the forward-simulated figures above, and the rank "
            "figures describe this subset of candidates.",
        ),
        *_subset_note(doc),
        Block("table", header=("figure", "nominal", "median", "5 %", "95 %", "sets"), rows=rows),
        Block("h3", "Which conclusions hold"),
        *(Block("p", conclusion_sentence(u, k)) for k in CONCLUSIONS if k in u["statements"]),
        Block(
            "table",
            header=("conclusion", "holds in", "share", "verdict", "depends most on"),
            rows=concl,
        ),
        Block(
            "p",
            f"Saturation: in {sat['count']} of the {n} sets the inverse dynamics of {c['label']} needs more than "
            f"a torque limit (peak torque / limit > {sat['ratio_above']:g}), so the arm cannot follow its ruckig "
            "motion there; those sets stay in the bands and the shares above (their figures describe the planned "
            "motion, not what the saturated drives would do)"
            + (
                f"; saturation depends {_on(u, [(p, 'peak_torque_ratio') for p in sat['depends_on']])}."
                if sat["count"]
                else "."
            ),
        ),
        Block(
            "table",
            header=(
                "cycle",
                "drawn, median [kW·s]",
                "drawn, 5-95 % [kW·s]",
                "peak torque / limit, median",
                "5-95 %",
                "saturated sets",
            ),
            rows=named,
        ),
        Block(
            "figure",
            f"Figure 9. Sensitivity: Spearman's rank correlation of each parameter with each figure over the "
            f"{n} sets. In bold, the parameters that move a figure: chosen one by one by stepwise rank "
            "regression while their correlation with what is left unexplained exceeds chance (|rho| > "
            + (f"{noise:.2f}" if noise is not None else "-")
            + f", Bonferroni over the {s['varied']} varied parameters); the figure shows those (else the "
            "strongest correlations). A parameter of zero width is constant and never shown. Where a "
            "measurement on a real arm pays most.",
            image=doc["figures"]["sensitivity"],
        ),
    ]
    return out
