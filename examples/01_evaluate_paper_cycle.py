"""Evaluate the paper's energy-optimal cycle: the criteria D, T, A, E and the four objectives.

The cycle is the seed paper's Table 7 (models/solutions/paper-energy.json). `evaluate_cycle` applies
the paper's equations: D the positioning error summed over the points, T the cycle time of eq. (5),
A the total joint rotation, E the energy of eq. (4). `objective_value` combines them into FF_time,
FF_angle, FF_energy and FF_combined (eqs. 10-13) with the paper's weights (D in mm, E in W*h).

    python examples/01_evaluate_paper_cycle.py

It takes no budget (it runs in well under a second); --quick is accepted and changes nothing.
"""

from pathlib import Path

import gaik_sim

ROOT = Path(__file__).resolve().parents[1]

robot = gaik_sim.load_robot()
sol = gaik_sim.load_solution(ROOT / "models" / "solutions" / "paper-energy.json", robot)
crit = gaik_sim.evaluate_cycle(robot, sol.joints_rad, sol.points_m)

print(f"{sol.n_points} points, found for objective {sol.objective!r} ({sol.formulation})")
print(f"D_tr = {crit.D_tr_m:.4f} m    (positioning error summed over the points)")
print(f"T    = {crit.T_s:.3f} s     (eq. 5)")
print(f"A    = {crit.A_rad:.3f} rad  (total joint rotation)")
print(f"E    = {crit.E_Ws:,.0f} W*s = {crit.E_Ws / 3600:.2f} W*h  (eq. 4)")
print(
    f"per-point error: {crit.D_m.min() * 1e3:.0f} to {crit.D_m.max() * 1e3:.0f} mm "
    "(the paper's GA trades positioning error against the objective)"
)

weights = gaik_sim.Weights()  # the paper's: beta 20, gamma 15, delta 20; D in mm, E in W*h
for objective in ("time", "angle", "energy", "combined"):
    value = gaik_sim.objective_value(crit, objective, weights)
    print(f"FF_{objective:<8} = {float(value):9.1f}")
