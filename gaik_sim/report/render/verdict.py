"""The report's words: the verdict, the overview of the energy section, why a segment differs, what the
ranking statistics mean; every sentence derived from the document's numbers."""

from __future__ import annotations

import numpy as np

from ..studies.ranking import NEAR_GROUP, NEAR_SPREAD_RAD, POPULATION_GROUP, RANDOM_GROUP
from .fmt import change_text, fmt_ratio, kws, num, pct, ratio_or_none, torque_text

MAX_INTERVAL_WIDTH = (
    0.6  # a rank agreement is graded only when its 95 % interval of rho is narrower
)
TRACKING_SLACK_RAD = (
    0.05  # tracking error above which the simulated arm is said to leave the planned motion
)
POSITIONING_SLACK_M = (
    0.1  # summed error above which a cycle is said to miss its points (P9 alone costs 0.051 m)
)


def explain_segment(eb: dict, j: int) -> list[str]:
    """Plain sentences, derived from the numbers, on why eq. (4) and the simulation differ in segment j."""
    names = eb["joint_names"]
    A_j, D_j, N_j, S_j = (
        np.asarray(eb[key][j]) for key in ("analytic_Ws", "drawn_Ws", "net_Ws", "static_Ws")
    )
    rest, hold = np.asarray(eb["rest"][j]), np.asarray(eb["holding_Nm"][j])
    A, Dr, Ne, dPE = A_j.sum(), D_j.sum(), N_j.sum(), float(eb["potential_Ws"][j])
    out = [
        f"Eq. (4) charges {kws(A)}, the simulated motors draw {kws(Dr)} "
        f"({fmt_ratio(ratio_or_none(Dr, A))} times as much)."
    ]
    returned, losses = Dr - Ne, Ne - dPE
    flow = (
        f"Net, the motors put {kws(Ne)} into the arm: its potential energy (gravity and balancing spring) "
        f"{'rises' if dPE >= 0 else 'falls'} by {kws(abs(dPE))} and friction takes {kws(losses)}."
        if Ne >= 0
        else f"Net, the motors take {kws(-Ne)} out of the arm: its potential energy (gravity and balancing spring) "
        f"{'rises' if dPE >= 0 else 'falls'} by {kws(abs(dPE))} and friction takes {kws(losses)}."
    )
    out.append(
        f"The motors put in {kws(Dr)} and take back {kws(returned)} while braking or lowering the arm, "
        f"which a drive without recovery wastes. {flow}"
    )
    i_over = int(np.argmax(A_j - D_j))
    if A_j[i_over] - D_j[i_over] > 0.1 * A:
        lifts = S_j[i_over] > 0.5 * D_j[i_over]
        why = (
            "its motion does work against gravity, but less than the rate per degree assumes"
            if lifts
            else "gravity drives it here, so its motor brakes rather than lifts"
            if S_j[i_over] < 0
            else "its motion does almost no work against gravity, so it pays only for acceleration"
        )
        out.append(
            f"Eq. (4) overcharges {names[i_over]} most: {kws(A_j[i_over])} charged, {kws(D_j[i_over])} drawn; {why}."
        )
    i_under = int(np.argmax(D_j - A_j))
    if D_j[i_under] - A_j[i_under] > 0.1 * A:
        lift = max(S_j[i_under], 0.0)
        out.append(
            f"Eq. (4) undercharges {names[i_under]} most: {kws(A_j[i_under])} charged, {kws(D_j[i_under])} drawn, "
            f"of which {kws(lift)} is work against gravity; a fixed rate per degree cannot see the load a joint moves."
        )
    if rest.any():
        idle = [names[i] for i in np.flatnonzero(rest)]
        share = D_j[rest].sum() / Dr if Dr > 0 else 0.0
        out.append(
            f"{', '.join(idle)} barely move{'s' if len(idle) == 1 else ''} (eq. (4) charges "
            f"{kws(A_j[rest].sum())}) and draw{'s' if len(idle) == 1 else ''} {pct(share)} of the energy, while "
            f"holding up to {torque_text(hold[rest].max())} on average against gravity: holding costs no "
            "mechanical work, so neither model counts the current a real drive needs for it."
        )
    return out


def energy_overview(doc: dict) -> list[str]:
    """Sentences opening the energy section: joint by joint, and where the segments differ most."""
    out = []
    e = doc["energy"]
    tot = e["total"]
    ratios = sorted(
        (j["ratio_drawn"], j["label"])
        for j in e["joints"]
        if j["analytic_Ws"] > 0.02 * tot["analytic_Ws"] and j["ratio_drawn"] is not None
    )
    if len(ratios) >= 2:
        (lo, lo_name), (hi, hi_name) = ratios[0], ratios[-1]
        kind = (
            "overcharges every joint, unevenly"
            if hi < 1
            else "undercharges every joint, unevenly"
            if lo > 1
            else "overcharges some joints and undercharges others"
        )
        out.append(
            f"Joint by joint, eq. (4) {kind}: {lo_name} draws {lo:.2f} times its eq. (4) charge, {hi_name} "
            f"{hi:.2f} times. Energy follows the load a joint lifts and the inertia it swings, not its degrees."
        )
    seg, big = e["segments"][e["widest_segment"]], e["segments"][e["largest_gap_segment"]]
    text = f"The ratio is widest in {seg['label']} ({fmt_ratio(seg['ratio_drawn'])})"
    if big["label"] != seg["label"]:
        text += f", the difference largest in {big['label']} ({kws(abs(big['analytic_Ws'] - big['drawn_Ws']))})"
    out.append(text + ".")
    caution = _saturation(doc)
    if caution and not caution[1]:
        out.append(caution[0])
    return out


def _saturation(doc: dict) -> tuple[str, bool] | None:
    """(sentence, serious) on torque saturation of the reported cycle, None if its drives never saturate;
    serious: the arm leaves the planned motion by more than TRACKING_SLACK_RAD."""
    c = doc["cycle"]
    sat, err, inverse = (
        c.get("saturated_fraction"),
        c.get("tracking_error_max_rad"),
        c.get("E_drawn_inverse_Ws"),
    )
    if not sat:
        return None
    far = err is not None and err > TRACKING_SLACK_RAD
    text = (
        f"Caution: the drives of this cycle are at their torque limit in {pct(sat)} of the time steps "
        f"(tracking error up to {err:.3g} rad): the simulated arm "
        + (
            "leaves the planned motion, so the simulated figures describe a different motion"
            if far
            else "briefly lags the planned motion"
        )
        + (
            f"; the planned motion itself (inverse dynamics) would draw {kws(inverse)}."
            if inverse
            else "."
        )
    )
    return text, far


def verdict(doc: dict) -> list[str]:
    """The short verdict at the top of the page, from the document's numbers."""
    out = []
    tot = doc["energy"]["total"]
    err = doc["cycle"].get("tracking_error_max_rad")
    closed = err is None or err <= TRACKING_SLACK_RAD
    out.append(
        f"On this cycle eq. (4) charges {kws(tot['analytic_Ws'])}; the simulated motors draw {kws(tot['drawn_Ws'])} "
        f"without recovery ({fmt_ratio(tot['ratio_drawn'])} times eq. (4)) and {kws(tot['net_Ws'])} net"
        + (", which is all friction: the cycle ends where it started." if closed else ".")
    )
    el = doc.get("electrical")
    if el:
        t = el["total"]
        out.append(
            f"A meter would read {kws(t['electrical_Ws'])} per cycle ({t['mean_power_W'] / 1e3:.2f} kW mean, "
            f"{fmt_ratio(ratio_or_none(t['electrical_Ws'], t['analytic_Ws']))} times eq. (4)), of which copper losses "
            f"take {pct(t['copper_loss_Ws'] / t['electrical_Ws'])} and the cabinet's standby "
            f"{pct(t['standby_Ws'] / t['electrical_Ws'])}; the drive data behind it are assumed."
        )
    caution = _saturation(doc)
    if caution and caution[1]:
        out.append(caution[0])
    cand = doc.get("candidates")
    if cand:
        groups = cand["per_group"]
        wide, near = groups.get(RANDOM_GROUP), groups.get(NEAR_GROUP)
        if wide and near:
            out.append(
                f"Ranking cycles: over {wide['n']} random feasible cycles eq. (4) and the energy drawn agree with "
                f"Spearman's rho = {wide['spearman_rho']:.2f} ({_interval(wide)}; "
                f"{pct(wide['discordant_pair_fraction'])} of pairs misordered); among {near['n']} cycles close to "
                f"this one, rho = {near['spearman_rho']:.2f} ({_interval(near)}). "
                + _conclusion(wide, near)
            )
        mark = cand["marks"].get(doc["label"])
        if mark:
            n = sum(len(g["drawn_Ws"]) for g in cand["groups"].values())
            text = (
                f"{mark['candidates_drawing_less']} of the {n} feasible candidates "
                f"draw less energy than {doc['label']}"
            )
            D = doc["cycle"]["D_analytic_m"]
            if D > POSITIONING_SLACK_M:
                text += f", although they reach every point and {doc['label']} misses them by {D:.2f} m in total"
            out.append(text + ".")
    out += doc["time"]["verdict"]
    em = doc.get("energy_models", {})
    if em.get("analytic") and em.get("simulated"):
        a, s = em["analytic"], em["simulated"]
        excess = a["E_drawn_Ws"] / s["E_drawn_Ws"] - 1.0
        text = (
            f"Optimising simulated energy instead of eq. (4) finds a cycle drawing {kws(s['E_drawn_Ws'])} against "
            f"{kws(a['E_drawn_Ws'])} for the eq. (4) optimum, which eq. (4) in turn rates "
            f"{change_text(a['E_analytic_Ws'], s['E_analytic_Ws'])} ({kws(a['E_analytic_Ws'])} against "
            f"{kws(s['E_analytic_Ws'])})."
        )
        if 0 < excess < 0.05:
            text += (
                f" So once every point is reached, trusting eq. (4) costs {100 * excess:.1f} % more energy drawn than "
                "the best cycle the simulation-driven search found: the proxy's choice is close, not right."
            )
        elif excess >= 0.05:
            text += (
                f" Trusting eq. (4) costs {100 * excess:.0f} % more energy drawn than necessary."
            )
        if a.get("E_electrical_Ws") and s.get("E_electrical_Ws"):
            text += (
                f" At the meter (assumed drives) the eq. (4) optimum takes "
                f"{change_text(a['E_electrical_Ws'], s['E_electrical_Ws'])} ({kws(a['E_electrical_Ws'])} against "
                f"{kws(s['E_electrical_Ws'])})."
            )
        out.append(text)
    else:
        out.append(
            "The comparison with a GA that optimises simulated energy is absent (no such solution file yet)."
        )
    return out


def _interval(st: dict) -> str:
    lo, hi = st["spearman_interval_95"]
    return f"95 % interval {num(lo)} to {num(hi)}"


def _agreement(rho: float) -> str:
    return "well" if rho > 0.7 else "only roughly" if rho > 0.3 else "hardly at all"


def _too_few(st: dict) -> bool:
    """True when a group's 95 % interval of rho is too wide (or missing) to grade the agreement."""
    lo, hi = st["spearman_interval_95"]
    return (
        lo is None
        or hi is None
        or not (np.isfinite(lo) and np.isfinite(hi))
        or hi - lo > MAX_INTERVAL_WIDTH
    )


def _conclusion(wide: dict, near: dict) -> str:
    """What the global and local rank agreement mean for the paper's energy-optimal choice."""
    if _too_few(wide) or _too_few(near):
        return (
            "Too few candidates to tell how well eq. (4) ranks cycles (the intervals of rho are wider than "
            f"{MAX_INTERVAL_WIDTH:g}); rerun with more --candidates."
        )
    if wide["spearman_rho"] > 0.7:
        return "Eq. (4) is a usable proxy here: minimising it also lowers the energy drawn."
    text = (
        f"Eq. (4) predicts the ranking by energy drawn {_agreement(wide['spearman_rho'])} across the feasible space "
        f"and {_agreement(near['spearman_rho'])} between neighbours: among random feasible cycles, the one it rates "
        f"cheapest is number {wide['analytic_best_sim_rank']} of {wide['n']} by energy drawn. "
    )
    if near["spearman_rho"] > 0.7:
        text += "It can fine-tune a cycle once its arm configurations are chosen, but it cannot choose them. "
    return (
        text
        + "Minimising eq. (4), as the paper does, does not by itself minimise the energy a motor draws."
    )


def _pick(st: dict) -> str:
    """Where eq. (4)'s cheapest cycle of a group ranks by simulated energy."""
    if st["analytic_best_sim_rank"] == 1:
        return "its cheapest cycle is also the one that draws least"
    return (
        f"its cheapest cycle is number {st['analytic_best_sim_rank']} of {st['n']} by simulated energy and draws "
        f"{pct(st['excess_over_sim_best'])} more than the best"
    )


def meaning(cand: dict, label: str) -> list[str]:
    """Plain sentences on what the ranking statistics mean for an optimiser that trusts eq. (4)."""
    out = []
    groups = cand["per_group"]
    wide, near = groups.get(RANDOM_GROUP), groups.get(NEAR_GROUP)
    if wide:
        out.append(
            f"Over the whole feasible space ({wide['n']} random cycles that reach every point) eq. (4) ranks cycles "
            f"with Spearman's rho = {wide['spearman_rho']:.2f} against the simulated energy drawn and orders "
            f"{pct(wide['discordant_pair_fraction'])} of the pairs the wrong way; {_pick(wide)}."
        )
    if near:
        out.append(
            f"Close to {label} ({near['n']} cycles with the wrist angles moved by up to {NEAR_SPREAD_RAD:g} rad), "
            f"rho = {near['spearman_rho']:.2f} and {pct(near['discordant_pair_fraction'])} of pairs are misordered; "
            f"{_pick(near)}."
        )
    pop = groups.get(POPULATION_GROUP)
    if pop:
        out.append(
            f"Within the final GA population ({pop['n']} cycles) rho = {pop['spearman_rho']:.2f}; {_pick(pop)}."
        )
    mark = cand["marks"].get(label)
    if mark:
        n = sum(len(g["drawn_Ws"]) for g in cand["groups"].values())
        out.append(
            f"{label} draws {kws(mark['drawn_Ws'])} by the same evaluator; {mark['candidates_drawing_less']} "
            f"of the {n} candidates draw less."
        )
    if wide and near:
        out.append(_conclusion(wide, near))
    return out


def pooled_note(cand: dict) -> list[str]:
    """Why the pooled rho can exceed every group's: eq. (4) separates the groups, not the cycles within them."""
    rhos = [
        st["spearman_rho"] for st in cand["per_group"].values() if np.isfinite(st["spearman_rho"])
    ]
    pooled = cand["all"]["spearman_rho"]
    if len(rhos) < 2 or not np.isfinite(pooled) or pooled <= max(rhos):
        return []
    return [
        f"All groups together agree better (rho = {pooled:.2f}) than any group alone only because the groups lie "
        "apart: eq. (4) tells the large wrist motions of random cycles from the small ones near this cycle, a "
        "gross difference, not the choice an optimiser has to make between similar cycles."
    ]


def electrical_overview(doc: dict) -> list[str]:
    """Sentences on the energy at the meter: its parts, the DC bus, the dearest copper, and the plausibility line."""
    el = doc["electrical"]
    t, joints = el["total"], el["joints"]
    E = t["electrical_Ws"]
    out = [
        f"A meter would read {kws(E)} per cycle of {t['duration_s']:.2f} s ({t['mean_power_W'] / 1e3:.2f} kW mean): "
        f"{fmt_ratio(ratio_or_none(E, t['analytic_Ws']))} times eq. (4) and "
        f"{fmt_ratio(ratio_or_none(E, t['drawn_Ws']))} times the mechanical energy drawn. Copper losses take "
        f"{kws(t['copper_loss_Ws'])}, the cabinet's standby "
        f"{kws(t['standby_Ws'])}, the braking resistor {kws(t['dumped_Ws'])}, gear losses {kws(t['gear_loss_Ws'])}, "
        f"the inverters {kws(t['drive_loss_Ws'])}; "
        f"the mechanical work left in the arm is {kws(t['mechanical_net_Ws'])}."
    ]
    returned = sum(j["returned_Ws"] for j in joints)
    if returned > 0:
        shared = t["dc_bus"] == "shared"
        out.append(
            f"Braking axes return {kws(returned)} to the DC bus; "
            + (
                f"other axes use {pct(1 - t['dumped_Ws'] / returned)} of it on the shared bus, the rest goes to "
                "the braking resistor."
                if shared
                else "with a bus per axis, all of it goes to the braking resistors."
            )
        )
    i = int(np.argmax([j["copper_loss_Ws"] for j in joints]))
    out.append(
        f"{joints[i]['label']} costs most in copper ({kws(joints[i]['copper_loss_Ws'])}): a motor needs current to "
        "hold a load even at rest, which neither eq. (4) nor the mechanical energy counts."
    )
    out.append(
        f"As a plausibility line, not a test: running this cycle without pause for a year (8,760 h) would take "
        f"{el['annual_kWh']:,.0f} kWh, {pct(el['annual_kWh'] / el['published_annual_kWh'])} of the "
        f"{el['published_annual_kWh']:,.0f} kWh a year (about 2.5 kW mean) that published figures put an average "
        "industrial robot near (Energies 18(14):3858, 2025)."
    )
    return out
