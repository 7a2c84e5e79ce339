"""Simulate the paper's energy cycle in MuJoCo, record it to MCAP for Foxglove, and read it back.

`simulate_cycle` runs the cycle through the MuJoCo model (jerk-limited ruckig reference, servo on
each joint) and returns the sampled trace and a summary. `write_cycle_mcap` records it with the
simulated model attached (open the file in Foxglove with foxglove/layout.json); `read_cycle`
decodes every channel back into arrays. The recording's running energy (/joint_metrics, 4
significant digits) and the end-of-cycle event are compared with the summary's figure.

    python examples/03_simulate_and_replay.py            # 1 ms physics step
    python examples/03_simulate_and_replay.py --quick    # 2 ms physics step
"""

import sys
import tempfile
from pathlib import Path

import gaik_sim

ROOT = Path(__file__).resolve().parents[1]
TIMESTEP_S = 0.002 if "--quick" in sys.argv[1:] else 0.001
path = ROOT / "models" / "solutions" / "paper-energy.json"

robot = gaik_sim.load_robot()
sol = gaik_sim.load_solution(path, robot)
result = gaik_sim.simulate_cycle(
    robot, sol.joints_clipped(robot), sol.points_m, timestep_s=TIMESTEP_S
)
totals = result.summary["totals"]
print(
    f"simulated {totals['ruckig']['duration_s']:.3f} s of motion at a "
    f"{TIMESTEP_S * 1e3:.0f} ms step (eq. 5 says {totals['analytic']['T_s']:.3f} s)"
)

with tempfile.TemporaryDirectory(prefix="gaik-example-") as tmp:
    mcap = gaik_sim.write_cycle_mcap(
        Path(tmp) / "cycle.mcap",
        result.trace,
        robot=robot,
        solution=sol,  # the model it ran on is attached, as simulate-cycle does
        settings=result.summary["settings"],
        summary=result.summary,
    )
    print(f"wrote {mcap.name}: {mcap.stat().st_size / 1e6:.2f} MB")
    rec = gaik_sim.read_cycle(mcap)

print(
    f"read back {len(rec.time_s)} samples over {rec.time_s[-1]:.2f} s; "
    f"messages: {sum(rec.message_counts.values())} on {len(rec.message_counts)} topics"
)
summary_Ws = totals["simulated"]["energy_drawn_Ws"]
recorded_Ws = float(rec.total_energy_drawn_Ws[-1])
print(f"energy drawn, summary.json:    {summary_Ws:9.1f} W*s")
print(
    f"energy drawn, /joint_metrics:  {recorded_Ws:9.1f} W*s "
    f"({(recorded_Ws / summary_Ws - 1) * 100:+.3f} %)"
)
print("end-of-cycle event:", next(m for _, _, m in reversed(rec.events) if "energy drawn" in m))
tool_error_mm = totals["simulated"]["tool_error_max_m"] * 1e3
print(f"largest tool error on the simulated path: {tool_error_mm:.3f} mm")
