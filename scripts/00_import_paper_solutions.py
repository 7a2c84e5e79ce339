"""Write the paper's four printed joint tables (Tables 3, 5, 7, 9) as solution files.

    python scripts/00_import_paper_solutions.py [--out models/solutions]

Source: models/paper/irb6400fhd_paper.json (the paper's tables as printed). The values are kept as
printed, to 3 decimals; the files state the rounding tolerance (half a unit of the last digit) that
lets psi = -0.489 rad, 0.0003 rad below the -28 deg limit, load.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from gaik_sim.model.robot_file import load_robot
from gaik_sim.solution import PAPER_ROUNDING_TOL_RAD, save_solution, solution_document

ROOT = Path(__file__).resolve().parent.parent
PAPER_JSON = ROOT / "models" / "paper" / "irb6400fhd_paper.json"


def paper_documents(paper: dict) -> dict[str, dict]:
    """The four solution documents keyed by objective."""
    robot = load_robot()
    docs = {}
    for objective, entry in paper["solutions"].items():
        docs[objective] = solution_document(
            robot,
            entry["joints_rad"],
            paper["operating_points"],
            objective=objective,
            formulation="printed",
            optimizer={
                "name": "paper-ga",
                "source": f"seed paper, Table {entry['table']}",
                "generations": paper["ga"]["generations"],
            },
            joint_range_tolerance_rad=PAPER_ROUNDING_TOL_RAD,
            notes=(
                f"Joint angles as printed in Table {entry['table']} (3 decimals, +-0.0005 rad rounding). "
                "Criteria recomputed by gaik-sim from eqs. (3)-(9); the paper's printed totals are in "
                "Table 11 and runs/paper/reproduction.md compares them."
            ),
        )
    return docs


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(ROOT / "models" / "solutions"))
    args = ap.parse_args(argv)
    paper = json.loads(PAPER_JSON.read_text())
    for objective, doc in paper_documents(paper).items():
        path = save_solution(Path(args.out) / f"paper-{objective}.json", doc)
        print(f"wrote {path}")


if __name__ == "__main__":
    main()
