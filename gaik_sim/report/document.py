"""The report document (`report.json`: every number on the page) and `build_report`, which writes it with the
page and the figures."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import MotionError
from ..fileio import atomic_write_text, write_json
from ..model.parameters import DEFAULT_SET_CANDIDATES
from ..model.robot import MODELS_DIR, Robot
from ..motion.torque_limited import plan_topp
from ..sim.batch import BatchSimulator
from ..sim.cycle import simulate_cycle
from ..solution import load_solution
from .render.canvas import gc_frozen
from .render.figures import (
    plot_candidates,
    plot_durations,
    plot_electrical,
    plot_energy,
    plot_energy_cells,
    plot_sensitivity,
    plot_solutions,
    plot_time_series,
)
from .render.fmt import ratio_or_none
from .render.page import render_html, render_markdown
from .render.sections import page_blocks
from .render.uncertainty import robustness_verdict, uncertainty_blocks
from .render.verdict import explain_segment, verdict
from .studies.balance import electrical_breakdown, energy_breakdown, widest_gap
from .studies.bounds import energy_bound
from .studies.ranking import (
    NEAR_GROUP,
    candidate_groups,
    candidate_study,
    energy_model_of,
    energy_model_winners,
    robust_pair,
    solution_files,
    uncertainty_of,
)
from .studies.timing import cycle_times, time_study, time_verdict
from .studies.uncertainty import SHORT_LABELS, set_cycles, shown_parameters, uncertainty_study

REPORT_FORMAT = "gaik-sim/energy-report@1"
FIGURE_FILES = {
    "energy": "energy.png",
    "energy_cells": "energy_cells.png",
    "electrical": "electrical.png",
    "time_series": "time_series.png",
    "durations": "durations.png",
    "time_candidates": "time_candidates.png",
    "candidates": "candidates.png",
    "solutions": "solutions.png",
    "sensitivity": "sensitivity.png",
}


def energy_rows(eb: dict) -> dict:
    """Per-segment and per-joint totals [W*s] with the drawn / eq. (4) ratio."""
    A, D, N = (np.asarray(eb[k]) for k in ("analytic_Ws", "drawn_Ws", "net_Ws"))
    rows = lambda labels, a, d, n: [  # noqa: E731
        {
            "label": lab,
            "analytic_Ws": float(x),
            "drawn_Ws": float(y),
            "net_Ws": float(z),
            "ratio_drawn": ratio_or_none(y, x),
        }
        for lab, x, y, z in zip(labels, a, d, n, strict=False)
    ]
    return {
        "segments": rows(eb["segment_labels"], A.sum(1), D.sum(1), N.sum(1)),
        "joints": rows(eb["joint_names"], A.sum(0), D.sum(0), N.sum(0)),
        "total": {
            "analytic_Ws": float(A.sum()),
            "drawn_Ws": float(D.sum()),
            "net_Ws": float(N.sum()),
            "ratio_drawn": ratio_or_none(D.sum(), A.sum()),
        },
    }


def cycle_figures(summary: dict) -> dict:
    """One simulated cycle's headline figures from its summary: T, ruckig time, A, E by both models, D."""
    tot = summary["totals"]
    a, s = tot["analytic"], tot["simulated"]
    return {
        "T_analytic_s": a["T_s"],
        "T_ruckig_s": tot["ruckig"]["duration_s"],
        "A_rad": a["A_rad"],
        "E_analytic_Ws": a["E_Ws"],
        "E_drawn_Ws": s["energy_drawn_Ws"],
        "E_net_Ws": s["energy_net_Ws"],
        "D_analytic_m": a["D_tr_m"],
        "D_simulated_m": s["D_tr_m"],
        "peak_torque_ratio": s["peak_torque_ratio"],
        "saturated_fraction": s.get("saturated_fraction"),
        "tracking_error_max_rad": s.get("tracking_error_max_rad"),
        "E_drawn_inverse_Ws": tot.get("inverse_dynamics", {}).get("energy_drawn_Ws"),
        "E_electrical_Ws": tot.get("electrical", {}).get("energy_Ws"),
    }


def build_report(
    robot: Robot,
    result,
    joints_rad: np.ndarray,
    out_dir,
    *,
    label: str,
    solutions_dir=None,
    candidates: int = 300,
    seed: int = 0,
    population_rad: np.ndarray | None = None,
    population_source: str | None = None,
    batch=None,
    uncertainty: int = 0,
    uncertainty_seed: int = 0,
    uncertainty_candidates: int = DEFAULT_SET_CANDIDATES,
    progress=None,
) -> dict:
    """Write report.json, report.md, report.html and the PNG figures for one simulated cycle into `out_dir`.

    result: the cycle's SimulationResult (trace + summary); joints_rad (N, 6) [rad] its configurations;
    solutions_dir: where the paper's and our solution files are (default models/solutions); candidates:
    how many candidate cycles to simulate (0: no study); seed: their RNG seed; population_rad: a final GA
    population (P, N, 6), best first, to include (population_source: its file name, for the page); batch: a
    BatchSimulator (default: one in its default mode); uncertainty: how many parameter sets (0: no uncertainty
    study), seeded by uncertainty_seed, each simulating uncertainty_candidates of the study's candidates
    (bands.uncertainty_study; progress(done, n, elapsed_s) after every set).
    Returns the report document. Same inputs and seed give byte-identical files.
    """

    out_dir = Path(out_dir)
    summary, trace = result.summary, result.trace
    q = np.asarray(joints_rad, dtype=float)
    points = np.asarray(trace.points_m, dtype=float)
    settings = summary["settings"]
    balancing = bool(summary["model"]["balancing"])

    eb = energy_breakdown(robot, summary, trace, q)
    j_wide = widest_gap(eb)
    j_big = int(
        np.argmax(np.abs(np.sum(eb["analytic_Ws"], axis=1) - np.sum(eb["drawn_Ws"], axis=1)))
    )
    explanations = [
        {
            "segment": eb["segment_labels"][j_wide],
            "why": "widest ratio",
            "sentences": explain_segment(eb, j_wide),
        }
    ]
    if j_big != j_wide:
        explanations.append(
            {
                "segment": eb["segment_labels"][j_big],
                "why": "largest difference",
                "sentences": explain_segment(eb, j_big),
            }
        )
    energy = {
        **eb,
        **energy_rows(eb),
        "widest_segment": j_wide,
        "largest_gap_segment": j_big,
        "explanations": explanations,
    }
    batch = batch or BatchSimulator(robot, balancing=balancing)
    motion = settings.get("motion", "ruckig")
    topp_motion = topp_error = None
    if motion != "topp":
        try:
            topp_motion = plan_topp(batch.plant, q)
        except MotionError as exc:
            topp_error = str(exc)
    timing = {"cycle": cycle_times(summary, topp_motion, topp_error), "study": None}

    solutions, named = [], {}
    for path in solution_files(solutions_dir or MODELS_DIR / "solutions", robot.name):
        sol = load_solution(path, robot)
        qs = sol.joints_clipped(robot)
        res = simulate_cycle(
            robot,
            qs,
            sol.points_m,
            timestep_s=settings["timestep_s"],
            sample_rate_hz=settings["sample_rate_hz"],
            balancing=balancing,
        )
        solutions.append(
            {
                "label": path.stem,
                "file": path.name,
                "objective": sol.objective,
                "formulation": sol.formulation,
                "energy_model": energy_model_of(sol.document),
                "uncertainty": uncertainty_of(sol.document),
                **cycle_figures(res.summary),
            }
        )
        if np.allclose(sol.points_m, points):
            named[path.stem] = qs
    named.setdefault(label, q)

    study, groups = None, {}
    if candidates > 0:
        rng = np.random.default_rng(seed)
        groups = candidate_groups(robot, points, q, candidates, rng, population_rad)
        study = candidate_study(
            robot, points, q, candidates, rng, batch, named=named, groups=groups
        )
        timing["study"] = time_study(robot, points, groups, batch, rng, named=named)
    timing["verdict"] = time_verdict(timing)
    energy_models = energy_model_winners(solutions, settings["timestep_s"])
    bands = None
    if uncertainty > 0:
        winners = (
            tuple(energy_models[k]["label"] for k in ("analytic", "simulated"))
            if energy_models["analytic"] and energy_models["simulated"]
            else None
        )
        cycles = set_cycles(
            points,
            groups,
            named,
            label,
            winners,
            uncertainty_candidates,
            robust=robust_pair(solutions),
        )
        bands = uncertainty_study(
            robot,
            cycles,
            uncertainty,
            uncertainty_seed,
            balancing=balancing,
            nominal_batch=batch if batch.mode == "inverse" else None,
            progress=progress,
        )

    doc = {
        "format": REPORT_FORMAT,
        "label": label,
        "settings": {
            "timestep_s": settings["timestep_s"],
            "sample_rate_hz": settings["sample_rate_hz"],
            "balancing": balancing,
            "motion": motion,
            "candidates": int(candidates),
            "seed": int(seed),
            "population": population_source if population_rad is not None else None,
        },
        "cycle": cycle_figures(summary),
        "energy": energy,
        "electrical": electrical_breakdown(summary),
        "time": timing,
        "candidates": study,
        "solutions": solutions,
        "energy_models": energy_models,
        "uncertainty": bands,
        "energy_bound": energy_bound(solutions),
    }
    absent = {
        "candidates": not study,
        "time_candidates": not study,
        "solutions": not solutions,
        "electrical": not doc["electrical"],
        "sensitivity": not bands,
    }
    doc["figures"] = {k: v for k, v in FIGURE_FILES.items() if not absent.get(k)}
    doc["verdict"] = verdict(doc) + robustness_verdict(doc)

    write_figures(out_dir, doc, trace)
    blocks = page_blocks(doc) + uncertainty_blocks(doc)
    write_json(out_dir / "report.json", doc)
    atomic_write_text(out_dir / "report.md", render_markdown(blocks))
    atomic_write_text(out_dir / "report.html", render_html(blocks))
    return doc


def write_figures(out_dir, doc: dict, trace) -> None:
    """The PNG figures that `doc["figures"]` names, drawn from the document and the cycle's trace."""
    with gc_frozen():
        _draw_figures(Path(out_dir), doc, trace)


def _draw_figures(out_dir: Path, doc: dict, trace) -> None:
    e, timing, study, solutions, bands = (
        doc[k] for k in ("energy", "time", "candidates", "solutions", "uncertainty")
    )
    plot_energy(
        out_dir / FIGURE_FILES["energy"],
        e["segment_labels"],
        e["joint_names"],
        e["analytic_Ws"],
        e["drawn_Ws"],
        e["net_Ws"],
    )
    plot_energy_cells(
        out_dir / FIGURE_FILES["energy_cells"],
        e["segment_labels"],
        e["joint_names"],
        e["analytic_Ws"],
        e["drawn_Ws"],
    )
    if doc["electrical"]:
        plot_electrical(
            out_dir / FIGURE_FILES["electrical"],
            e["segment_labels"],
            doc["electrical"]["segments"],
            doc["electrical"]["total"],
        )
    plot_time_series(out_dir / FIGURE_FILES["time_series"], trace, e["joint_names"])
    rows = timing["cycle"]["segments"]
    plot_durations(
        out_dir / FIGURE_FILES["durations"],
        e["segment_labels"],
        [r["T_p2p_s"] for r in rows],
        [r["ruckig_s"] for r in rows],
        [r["topp_s"] for r in rows],
    )
    if study:
        groups = {k: (g["analytic_Ws"], g["drawn_Ws"]) for k, g in study["groups"].items()}
        marks = {k: (m["analytic_Ws"], m["drawn_Ws"]) for k, m in study["marks"].items()}
        plot_candidates(out_dir / FIGURE_FILES["candidates"], groups, marks)
        ts = timing["study"]
        plot_candidates(
            out_dir / FIGURE_FILES["time_candidates"],
            {k: (g["eq5_s"], g["topp_s"]) for k, g in ts["groups"].items()},
            {k: (m["eq5_s"], m["topp_s"]) for k, m in ts["marks"].items()},
            xlabel="cycle time by eq. (5) [s]",
            ylabel="torque-limited cycle time [s]",
            scale=1.0,
            zoom=NEAR_GROUP if NEAR_GROUP in ts["groups"] else None,
        )
    if solutions:
        cols = {
            k: [s[k] for s in solutions]
            for k in ("E_analytic_Ws", "E_drawn_Ws", "E_net_Ws", "T_analytic_s", "T_ruckig_s")
        }
        meter = [s["E_electrical_Ws"] for s in solutions]
        plot_solutions(
            out_dir / FIGURE_FILES["solutions"],
            [s["label"] for s in solutions],
            *cols.values(),
            meter_Ws=meter if all(m is not None for m in meter) else None,
        )
    if bands:
        shown = shown_parameters(bands)
        keys = list(bands["figures"])
        plot_sensitivity(
            out_dir / FIGURE_FILES["sensitivity"],
            [SHORT_LABELS[k] for k in keys],
            shown,
            [[bands["sensitivity"][k][p] for k in keys] for p in shown],
            [[p in bands["influential"][k] for k in keys] for p in shown],
        )
