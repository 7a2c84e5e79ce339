"""Recompute the seed paper's tables from its own formulas and say, row by row, where they agree.

    python scripts/01_reproduce_paper.py [--out runs/paper/reproduction.md]

For each printed solution (Tables 3, 5, 7, 9): our positioning error per point and T/A/E per
segment beside the printed Tables 4, 6, 8, 10 (the one-row shift of the printed segment rows is
detected and undone), totals beside Table 11, and the nearest reachable tool point to every
operating point. Reads only the project's copy of the paper's numbers (models/paper).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import time
from pathlib import Path

import numpy as np

from gaik_sim.criteria.paper import WS_PER_WH, evaluate_cycle, segment_deltas
from gaik_sim.fileio import atomic_write_text
from gaik_sim.kinematics.forward import tool_points
from gaik_sim.kinematics.inverse import nearest_reachable
from gaik_sim.model.robot import Robot
from gaik_sim.model.robot_file import load_robot

ROOT = Path(__file__).resolve().parent.parent
PAPER_JSON = ROOT / "models" / "paper" / "irb6400fhd_paper.json"
TABLES = {"time": (3, 4), "angle": (5, 6), "energy": (7, 8), "combined": (9, 10)}
ROUNDING_RAD = 0.0005  # the joint tables are printed to 3 decimals


def tolerances(robot: Robot) -> dict[str, float]:
    """Largest difference that 3-decimal rounding of the angles and of the printed value can explain."""
    step = 2 * ROUNDING_RAD  # a delta of two rounded angles
    return {"T_s": step / robot.velocity_rad_s.min() + 0.0005, "A_rad": 6 * step + 0.0005}


def convention_check(robot: Robot, q: np.ndarray, points: np.ndarray) -> list[dict]:
    """D of Table 3 under every reading of eqs. (15)-(16): with or without J, tool offset on +-z, +-y or none."""
    rows = []
    for with_J in (True, False):
        for label, tool in (
            ("[0.3, 0, -0.1]", (0.3, 0, -0.1)),
            ("[0.3, 0, +0.1]", (0.3, 0, 0.1)),
            ("[0.3, +0.1, 0]", (0.3, 0.1, 0)),
            ("[0.3, -0.1, 0]", (0.3, -0.1, 0)),
            ("[0.3, 0, 0]", (0.3, 0, 0)),
        ):
            qq = q.copy()
            if not with_J:
                qq[:, 5] = 0.0
            D = np.linalg.norm(
                tool_points(dataclasses.replace(robot, tool_m=tool), qq) - points, axis=1
            )
            rows.append(
                {
                    "with_J": with_J,
                    "tool": label,
                    "D_tr_m": float(D.sum()),
                    "within_1cm": int((D < 0.01).sum()),
                }
            )
    return rows


def energy_law(dq_deg_shifted: np.ndarray, printed_E: np.ndarray) -> tuple[np.ndarray, float]:
    """Per-joint least-squares coefficients of the printed energy rows on |delta| [deg] (joints that move)."""
    moving = np.abs(dq_deg_shifted).sum(axis=0) > 0
    c = np.zeros(dq_deg_shifted.shape[1])
    c[moving] = np.linalg.lstsq(dq_deg_shifted[:, moving], printed_E, rcond=None)[0]
    return c, float(np.abs(dq_deg_shifted @ c - printed_E).max())


def reproduce(paper: dict, robot: Robot) -> dict:
    """Every comparison as plain data (the Markdown is rendered from it)."""
    points = np.array(paper["operating_points"], dtype=float)
    tol = tolerances(robot)
    q_near, p_near, d_near = nearest_reachable(robot, points)
    lower, upper = robot.lower_rad, robot.upper_rad
    reach = []
    for j in range(len(points)):
        at_limit = (
            [
                robot.joint_names[i]
                for i in range(6)
                if min(q_near[j, i] - lower[i], upper[i] - q_near[j, i]) < 1e-6
            ]
            if d_near[j] > 1e-6
            else []
        )
        reach.append(
            {
                "target_m": points[j].tolist(),
                "nearest_m": p_near[j].tolist(),
                "distance_m": float(d_near[j]),
                "at_limit": at_limit,
            }
        )
    out = {
        "tolerance": tol,
        "reach": reach,
        "convention": convention_check(
            robot, np.array(paper["solutions"]["time"]["joints_rad"]), points
        ),
        "solutions": {},
    }
    n = len(points)
    for name, (joint_table, seg_table) in TABLES.items():
        q = np.array(paper["solutions"][name]["joints_rad"])
        crit = evaluate_cycle(robot, q, points)
        printed = paper["segments_as_printed"][name]
        pT, pA, pE = (np.array(printed[k]) for k in ("T_s", "A_rad", "E_Ws"))
        # printed row r holds our segment (r - shift) mod n
        errs = {
            s: np.abs(np.roll(crit.T_seg_s, s) - pT).max()
            + np.abs(np.roll(crit.A_seg_rad, s) - pA).max()
            for s in (0, 1)
        }
        shift = min(errs, key=errs.get)
        ours_T, ours_A, ours_E = (
            np.roll(a, shift) for a in (crit.T_seg_s, crit.A_seg_rad, crit.E_seg_Ws)
        )
        rows = []
        for r in range(n):
            seg = (r - shift) % n
            rows.append(
                {
                    "printed_row": printed["rows"][r]
                    if "rows" in printed
                    else paper["segments_as_printed"]["rows"][r],
                    "our_segment": f"P{seg + 1}->P{(seg + 1) % n + 1}",
                    "printed": {"T_s": pT[r], "A_rad": pA[r], "E": pE[r]},
                    "ours": {"T_s": ours_T[r], "A_rad": ours_A[r], "E_Ws": ours_E[r]},
                    "T_match": bool(abs(ours_T[r] - pT[r]) <= tol["T_s"]),
                    "A_match": bool(abs(ours_A[r] - pA[r]) <= tol["A_rad"]),
                }
            )
        dq_shifted = np.roll(np.degrees(np.abs(segment_deltas(q))), shift, axis=0)
        law, law_err = energy_law(dq_shifted, pE)
        total = paper["table11_totals"][name]
        out["solutions"][name] = {
            "tables": (joint_table, seg_table),
            "D_m": crit.D_m.tolist(),
            "D_tr_m": float(crit.D_tr_m),
            "shift": shift,
            "rows": rows,
            "totals": {
                "printed": total,
                "ours": {
                    "T_s": float(crit.T_s),
                    "A_rad": float(crit.A_rad),
                    "E_Ws": float(crit.E_Ws),
                    "E_Wh": float(crit.E_Ws / WS_PER_WH),
                },
                "T_match": bool(abs(crit.T_s - total["T_s"]) <= n * tol["T_s"]),
                "A_match": bool(abs(crit.A_rad - total["A_rad"]) <= n * tol["A_rad"]),
            },
            "energy_law_coeff": law.tolist(),
            "energy_law_max_err": law_err,
        }
    return out


def _yes(flag: bool) -> str:
    return "yes" if flag else "**no**"


def render_markdown(result: dict, robot: Robot, seconds: float) -> str:
    """The reproduction as a Markdown page."""
    tol = result["tolerance"]
    L = [
        "# The seed paper's tables, recomputed",
        "",
        f"Generated by `scripts/01_reproduce_paper.py` in {seconds:.1f} s from the paper's printed numbers "
        "(models/paper/irb6400fhd_paper.json) and the robot data file (models/irb6400fhd.toml).",
        "T per segment is eq. (5) with |delta| [deg] / rated velocity [deg/s]; A is eq. (7) with |delta| [rad]; "
        "E is eq. (3) with |delta| [deg] x Table 1's W*s/deg. A row *matches* when the difference is within what "
        f"3-decimal rounding explains: T within {tol['T_s']:.4f} s, A within {tol['A_rad']:.4f} rad per row "
        "(ten times that for totals).",
        "",
        "## Kinematic convention",
        "",
        "Positioning error of Table 3 (time-optimal joints) under each reading of eqs. (15)-(16):",
        "",
        "| J in TM | tool point in flange frame | D_tr [m] | points within 1 cm |",
        "|---|---|---:|---:|",
    ]
    for row in result["convention"]:
        L.append(
            f"| {'yes' if row['with_J'] else 'no (eq. 15 as printed)'} | {row['tool']} "
            f"| {row['D_tr_m']:.3f} | {row['within_1cm']} |"
        )
    L += [
        "",
        "Only J included with the tool at [0.3, 0, -0.1] puts Table 3 on the points; gaik-sim uses that reading.",
        "",
        "## Operating points and the nearest reachable tool point",
        "",
        "| point | target [m] | nearest reachable [m] | distance [m] | limits that stop it |",
        "|---|---|---|---:|---|",
    ]
    for j, r in enumerate(result["reach"]):

        def fmt(v):
            return "[" + ", ".join(f"{x:.4f}" for x in v) + "]"

        L.append(
            f"| P{j + 1} | {fmt(r['target_m'])} | {fmt(r['nearest_m'])} | {r['distance_m']:.4f} "
            f"| {', '.join(r['at_limit']) or '-'} |"
        )
    floor = sum(r["distance_m"] for r in result["reach"])
    L += ["", f"The smallest positioning error any cycle can have is D_tr = {floor:.4f} m.", ""]
    for name, s in result["solutions"].items():
        jt, st = s["tables"]
        L += [f"## {name.capitalize()}-optimal solution: Tables {jt} and {st}", ""]
        L.append(
            "Positioning error per point (the paper prints none): "
            + ", ".join(f"P{j + 1} {d:.3f}" for j, d in enumerate(s["D_m"]))
            + f" m; D_tr = {s['D_tr_m']:.3f} m."
        )
        L.append("")
        matched = sum(r["T_match"] and r["A_match"] for r in s["rows"])
        if matched < len(s["rows"]) - 1:
            L += [
                f"Table {st} does not agree with Table {jt}, "
                "in the printed order or shifted by one row; the rows are shown "
                f"in the alignment that matches best ({'shifted by one' if s['shift'] else 'as printed'}).",
                "",
            ]
        elif s["shift"]:
            L += [
                f"The printed rows of Table {st} are shifted by one: the row printed as P1->P2 "
                "holds P10->P1, and so on. Each row below is compared with the segment it holds.",
                "",
            ]
        L += [
            "| printed row | holds | T printed | T ours [s] | T | A printed | A ours [rad] | A "
            '| E printed ["Ws"] | E eq. (4) [W*s] |',
            "|---|---|---:|---:|:-:|---:|---:|:-:|---:|---:|",
        ]
        for r in s["rows"]:
            p, o = r["printed"], r["ours"]
            L.append(
                f"| {r['printed_row']} | {r['our_segment']} | {p['T_s']:.3f} | {o['T_s']:.3f} "
                f"| {_yes(r['T_match'])} | {p['A_rad']:.3f} | {o['A_rad']:.3f} "
                f"| {_yes(r['A_match'])} | {p['E']:.3f} | {o['E_Ws']:.1f} |"
            )
        t = s["totals"]
        L += [
            "",
            f"Totals (Table 11): T printed {t['printed']['T_s']} s, "
            f"ours {t['ours']['T_s']:.4f} s ({_yes(t['T_match'])}); "
            f"A printed {t['printed']['A_rad']} rad, ours {t['ours']['A_rad']:.4f} rad ({_yes(t['A_match'])}); "
            f'E printed {t["printed"]["E_Ws"]} "Ws", eq. (4) gives {t["ours"]["E_Ws"]:.0f} W*s '
            f"= {t['ours']['E_Wh']:.2f} W*h.",
            "",
        ]
        L.append(f"{matched} of {len(s['rows'])} rows match in T and A.")
        if s["energy_law_max_err"] < 0.001:
            c = ", ".join(
                f"{robot.joint_names[i]} {v * 1000:.3f}"
                for i, v in enumerate(s["energy_law_coeff"])
                if v
            )
            L.append(
                f"The printed energy rows fit a per-joint linear law in |delta| [deg] to print precision "
                f"(max error {s['energy_law_max_err']:.4f}), coefficients x 1000: {c}; Table 1 gives "
                + ", ".join(f"{j.energy_Ws_per_deg}" for j in robot.joints[:5])
                + " W*s/deg: the printed energies do not come from eq. (4)."
            )
        else:
            L.append(
                "No per-joint linear law in |delta| fits the printed energy rows "
                f"(max error {s['energy_law_max_err']:.3f})."
            )
        L.append("")
    return "\n".join(L) + "\n"


def main(argv: list[str] | None = None) -> Path:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(ROOT / "runs" / "paper" / "reproduction.md"))
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    robot = load_robot()
    paper = json.loads(PAPER_JSON.read_text())
    result = reproduce(paper, robot)
    text = render_markdown(result, robot, time.perf_counter() - t0)
    path = atomic_write_text(args.out, text)
    reach = result["reach"]
    print("nearest reachable tool point per operating point:")
    for j, r in enumerate(reach):
        print(
            f"  P{j + 1}: distance {r['distance_m']:.4f} m"
            + (f" (at limit: {', '.join(r['at_limit'])})" if r["distance_m"] > 1e-6 else "")
        )
    for name, s in result["solutions"].items():
        matched = sum(r["T_match"] and r["A_match"] for r in s["rows"])
        print(
            f"{name:>9}: {matched}/10 rows match, shift {s['shift']}, "
            f"T {s['totals']['ours']['T_s']:.3f} s vs {s['totals']['printed']['T_s']}, "
            f"A {s['totals']['ours']['A_rad']:.3f} rad vs {s['totals']['printed']['A_rad']}, "
            f"E(eq.4) {s['totals']['ours']['E_Ws']:.0f} W*s"
        )
    print(f"wrote {path}")
    return path


if __name__ == "__main__":
    main()
