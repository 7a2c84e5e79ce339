"""Optimise the paper's cycle for energy with the exact-positioning search, then load it back.

The exact formulation keeps every reachable point within `slack_m` and minimises eq. (4)'s energy
(the paper formulation's GA trades positioning error against it instead). The run writes best.json
(and its checkpoint and run record) into a temporary folder; the example loads that file like any
other solution and evaluates it beside the paper's energy cycle.

    python examples/02_optimize_exact.py            # 300 generations, a few seconds
    python examples/02_optimize_exact.py --quick    # 10 generations, about a second

The search settings are shrunk from the defaults (which spend minutes on a relaxation before the
first generation) so that a short run is short.
"""

import sys
import tempfile
from pathlib import Path

import gaik_sim
from gaik_sim.search.exact import SearchSettings

ROOT = Path(__file__).resolve().parents[1]
GENERATIONS = 10 if "--quick" in sys.argv[1:] else 300

robot = gaik_sim.load_robot()
points = gaik_sim.load_points()  # the paper's ten points (models/points-paper.toml)
search = SearchSettings(bank_size=64, restart_bank_size=128, relaxed_directions=0)
run = gaik_sim.RunSettings(
    objective="energy", formulation="exact", seed=1, generations=GENERATIONS, search=search
)

with tempfile.TemporaryDirectory(prefix="gaik-example-") as tmp:
    result = gaik_sim.optimize(robot, points, run, Path(tmp) / "best.json", progress=None)
    print(
        f"stopped by {result.stop} after {result.wall_time_s:.1f} s; files: "
        + ", ".join(sorted(p.name for p in Path(tmp).iterdir()))
    )
    ours = gaik_sim.load_solution(Path(tmp) / "best.json", robot)

paper = gaik_sim.load_solution(ROOT / "models" / "solutions" / "paper-energy.json", robot)
print(f"{'cycle':<22}{'D_tr [m]':>10}{'T [s]':>8}{'A [rad]':>9}{'E [W*s]':>9}")
for name, sol in (("paper, Table 7", paper), (f"exact, {GENERATIONS} generations", ours)):
    c = gaik_sim.evaluate_cycle(robot, sol.joints_rad, sol.points_m)
    print(f"{name:<22}{c.D_tr_m:10.4f}{c.T_s:8.3f}{c.A_rad:9.3f}{c.E_Ws:9.0f}")
