"""The energy report from Python: eq. (4)'s analytic energy beside the simulated and electrical one.

`build_report` takes a simulated cycle and writes report.json, report.md, report.html and the PNG
figures into a folder (here a temporary one); it returns the report document, whose "verdict" is the
list of sentences at the top of the page. `candidates` random and nearby feasible cycles are
simulated to see whether eq. (4) ranks cycles as the simulation does: more candidates, tighter
intervals.

    python examples/04_energy_report.py            # 40 candidates
    python examples/04_energy_report.py --quick    # 8 candidates (the figures still take seconds)
"""

import sys
import tempfile
from pathlib import Path

import gaik_sim

ROOT = Path(__file__).resolve().parents[1]
CANDIDATES = 8 if "--quick" in sys.argv[1:] else 40

robot = gaik_sim.load_robot()
sol = gaik_sim.load_solution(ROOT / "models" / "solutions" / "paper-energy.json", robot)
joints = sol.joints_clipped(robot)
result = gaik_sim.simulate_cycle(robot, joints, sol.points_m)

with tempfile.TemporaryDirectory(prefix="gaik-example-") as tmp:
    doc = gaik_sim.build_report(
        robot, result, joints, Path(tmp), label="paper-energy", candidates=CANDIDATES, seed=0
    )
    print(
        f"report of {doc['label']!r} with {CANDIDATES} candidates: "
        + ", ".join(sorted(p.name for p in Path(tmp).iterdir()))
    )

totals = result.summary["totals"]
print(
    f"eq. (4): {totals['analytic']['E_Ws']:,.0f} W*s; "
    f"simulated, drawn: {totals['simulated']['energy_drawn_Ws']:,.0f} W*s; "
    f"at the meter: {totals['electrical']['energy_Ws']:,.0f} W*s"
)
print("Verdict:")
for line in doc["verdict"]:
    print(" -", line)
