"""The energy a meter would read for each solution file, beside eq. (4) and the mechanical energy.

    python scripts/42_electrical_energy.py [SOLUTION.json ...]

Default: every solution in models/solutions (the paper's four, then ours). Each is simulated like
`simulate-cycle` (1 ms, balancing on); the columns come from its summary's totals.electrical (shared
DC bus), plus what the same motion would draw with a DC bus per axis (gaik_sim.criteria.electrical on the
100 Hz trace). Every drive number behind it is [assumed] in models/irb6400fhd.toml.
"""

from __future__ import annotations

import sys
from pathlib import Path

from gaik_sim.criteria.electrical import cycle_electrical
from gaik_sim.model.robot import MODELS_DIR
from gaik_sim.model.robot_file import load_robot
from gaik_sim.report import solution_files
from gaik_sim.sim.cycle import simulate_cycle
from gaik_sim.solution import load_solution

COLUMNS = ("eq4", "drawn", "net", "meter", "copper", "gear", "inverter", "resistor", "standby")


def electrical_row(robot, path: Path) -> dict:
    """One solution's energies [kW*s] and mean power [kW] at the meter."""
    sol = load_solution(path, robot)
    res = simulate_cycle(robot, sol.joints_clipped(robot), sol.points_m)
    tot = res.summary["totals"]
    el = tot["electrical"]
    per_axis = cycle_electrical(
        robot, res.trace.torque_Nm, res.trace.qd_rad_s, res.trace.sample_dt_s, shared_bus=False
    )
    values = (
        tot["analytic"]["E_Ws"],
        tot["simulated"]["energy_drawn_Ws"],
        tot["simulated"]["energy_net_Ws"],
        el["energy_Ws"],
        el["copper_loss_Ws"],
        el["gear_loss_Ws"],
        el["drive_loss_Ws"],
        el["dumped_Ws"],
        el["standby_Ws"],
    )
    return {
        "name": path.stem,
        **{k: v / 1e3 for k, v in zip(COLUMNS, values, strict=False)},
        "mean_kW": el["mean_power_W"] / 1e3,
        "per_axis_bus": float(per_axis["energy_Ws"]) / 1e3,
    }


def format_table(rows: list[dict]) -> str:
    head = (
        f"{'solution [kW*s]':24s}"
        + "".join(f"{c:>9s}" for c in COLUMNS)
        + f"{'mean [kW]':>10s}{'bus/axis':>10s}"
    )
    lines = [head] + [
        f"{r['name']:24s}" + "".join(f"{r[c]:9.2f}" for c in COLUMNS) + f"{r['mean_kW']:10.2f}"
        f"{r['per_axis_bus']:10.2f}"
        for r in rows
    ]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    robot = load_robot()
    paths = [Path(a) for a in args] or solution_files(MODELS_DIR / "solutions")
    print(format_table([electrical_row(robot, p) for p in paths]))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
