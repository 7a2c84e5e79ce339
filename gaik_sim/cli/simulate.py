"""`simulate-cycle`: a solution's cycle through the MuJoCo model; writes runs/<name>/summary.json."""

from __future__ import annotations

import sys
from collections.abc import Sequence
from pathlib import Path

from ..fileio import staged_folder
from ..jobs.simulate import fresh_run_dir, simulate_run
from ..model.generated import check_shipped
from ..model.robot import MODELS_DIR
from ..sim.cycle import MOTIONS
from ..solution import load_solution, solution_robot
from .common import (
    MAX_CANDIDATES,
    MIN_RATE_HZ,
    MIN_TIMESTEP_S,
    ArgumentParser,
    add_robot_arguments,
    float_at_least,
    int_between,
    run,
)

PROG = "simulate-cycle"
MODEL_DIR = MODELS_DIR  # where the committed MJCF is checked for staleness


def build_parser() -> ArgumentParser:
    p = ArgumentParser(
        prog=PROG,
        description="Simulate a solution's closed cycle in MuJoCo (ruckig motions, inverse and "
        "forward dynamics) and compare with the paper's analytic criteria.",
    )
    p.add_argument("--solution", required=True, help="solution file (gaik-sim/solution@1)")
    p.add_argument(
        "--out", default=None, help="run folder (default: a fresh runs/sim-<solution>-NNN)"
    )
    p.add_argument(
        "--timestep",
        type=float_at_least(MIN_TIMESTEP_S, " s"),
        default=0.001,
        help="physics timestep [s] (default 0.001)",
    )
    p.add_argument(
        "--sample-rate",
        type=float_at_least(MIN_RATE_HZ, " Hz"),
        default=100.0,
        help="trace sample rate [Hz] (default 100)",
    )
    p.add_argument("--no-balancing", action="store_true", help="remove the axis-2 balancing spring")
    p.add_argument(
        "--motion",
        choices=MOTIONS,
        default="ruckig",
        help="reference motion: ruckig (jerk-limited, default) or topp (torque-limited time-optimal "
        "along the same straight joint-space lines)",
    )
    add_robot_arguments(p, from_solution=True)
    p.add_argument(
        "--no-mcap", action="store_true", help="do not write the Foxglove recording cycle.mcap"
    )
    p.add_argument(
        "--mcap-rate",
        type=float_at_least(MIN_RATE_HZ, " Hz"),
        default=100.0,
        metavar="HZ",
        help="cycle.mcap sample rate [Hz], must divide --sample-rate (default 100)",
    )
    p.add_argument(
        "--report",
        action="store_true",
        help="also write the energy report (report.html, energy-report) into the run folder",
    )
    p.add_argument(
        "--report-candidates",
        type=int_between(1, MAX_CANDIDATES),
        default=300,
        metavar="N",
        help="candidate cycles of the report's ranking study (default 300)",
    )
    return p


def _ratio(value: float | None) -> str:
    return f"{value:>7.2f}" if value is not None else f"{'-':>7}"


def format_table(summary: dict) -> str:
    """Per segment: analytic T and E beside ruckig's duration and the simulated energy and peak torque."""
    lines = [
        f"{'segment':<10} {'T_p2p [s]':>9} {'ruckig [s]':>10} {'x T_p2p':>7} {'E_paper [W*s]':>13} {'E_sim [W*s]':>11} "
        f"{'E_net [W*s]':>11} {'peak/lim':>8} {'D_sim [m]':>9}"
    ]
    for seg, pt in zip(
        summary["segments"], summary["points"][1:] + summary["points"][:1], strict=False
    ):
        sim = seg["simulated"]
        lines.append(
            f"{seg['label']:<10} {seg['analytic']['T_p2p_s']:>9.3f} {seg['ruckig']['duration_s']:>10.3f} "
            f"{_ratio(seg['ruckig']['ratio_to_T_p2p'])} {seg['analytic']['E_Ws']:>13.1f} "
            f"{sim['energy_drawn_Ws']:>11.1f} "
            f"{sim['energy_net_Ws']:>11.1f} {max(sim['peak_torque_ratio_joint']):>8.3f} {pt['D_simulated_m']:>9.4f}"
        )
    tot = summary["totals"]
    a, s, i = tot["analytic"], tot["simulated"], tot["inverse_dynamics"]
    lines.append(
        f"{'total':<10} {a['T_s']:>9.3f} {tot['ruckig']['duration_s']:>10.3f} {_ratio(tot['ruckig']['ratio_to_T'])} "
        f"{a['E_Ws']:>13.1f} {s['energy_drawn_Ws']:>11.1f} {s['energy_net_Ws']:>11.1f} {s['peak_torque_ratio']:>8.3f} "
        f"{s['D_tr_m']:>9.4f}"
    )
    lines.append(
        f"inverse dynamics drawn {i['energy_drawn_Ws']:.1f} W*s; "
        f"tracking error max {s['tracking_error_max_rad']:.2e} rad; "
        f"saturated {100 * s['saturated_fraction']:.1f} % of steps; "
        f"balancing {'on' if summary['model']['balancing'] else 'off'}"
    )
    lines.append(
        "E_paper: the paper's energy, eq. (3) per segment and eq. (4) in total; "
        "E_sim / E_net: simulated energy drawn / net"
    )
    if "topp" in tot:
        lines += [format_topp(summary)]
    return "\n".join(lines)


def format_topp(summary: dict) -> str:
    """Per segment: eq. (5), ruckig and torque-limited durations and the limits of the phases in order."""
    lines = [
        f"{'segment':<10} {'T_p2p [s]':>9} {'ruckig [s]':>10} {'topp [s]':>9} {'topp/ruckig':>11}  limited by"
    ]
    for seg in summary["segments"]:
        t = seg["topp"]
        ratio = (
            f"{t['ratio_to_ruckig']:>11.3f}" if t["ratio_to_ruckig"] is not None else f"{'-':>11}"
        )
        phases = (
            " > ".join(
                f"{'+' if p['sign'] >= 0 else '-'}{p['limit']} {p['joint']}" for p in t["phases"]
            )
            or "at rest"
        )
        lines.append(
            f"{seg['label']:<10} {seg['analytic']['T_p2p_s']:>9.3f} {seg['ruckig']['duration_s']:>10.3f} "
            f"{t['duration_s']:>9.3f} {ratio}  {phases}"
        )
    tot = summary["totals"]
    lines.append(
        f"{'total':<10} {tot['analytic']['T_s']:>9.3f} {tot['ruckig']['duration_s']:>10.3f} "
        f"{tot['topp']['duration_s']:>9.3f} {tot['topp']['ratio_to_ruckig']:>11.3f}"
    )
    lines.append(
        f"topp reference: inverse-dynamics peak torque / limit {tot['inverse_dynamics']['peak_torque_ratio']:.3f}; "
        f"forward run: peak {tot['simulated']['peak_torque_ratio']:.3f}, "
        f"tracking error max {tot['simulated']['tracking_error_max_rad']:.2e} rad"
    )
    return "\n".join(lines)


def _main(argv: Sequence[str] | None) -> int:
    args = build_parser().parse_args(argv)
    robot = solution_robot(args.solution, args.robot)
    if args.robot is None:
        check_shipped(robot, MODEL_DIR)
    solution = load_solution(args.solution, robot)
    run_dir = Path(args.out) if args.out else fresh_run_dir(Path(args.solution))
    # Written into a hidden staging folder that becomes the run folder at the end (fileio.staged_folder):
    # a run that fails or is killed leaves no partial run folder and no temporary files in one.
    with staged_folder(run_dir, last=("summary.json",)) as stage:
        result, names = simulate_run(
            robot,
            solution,
            args.solution,
            stage,
            timestep_s=args.timestep,
            sample_rate_hz=args.sample_rate,
            balancing=not args.no_balancing,
            motion=args.motion,
            mcap=not args.no_mcap,
            mcap_rate_hz=args.mcap_rate,
            report=args.report,
            report_candidates=args.report_candidates,
        )
    print(format_table(result.summary))
    for name in names:
        print(f"wrote {run_dir / name}")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    return run(_main, argv, PROG)


if __name__ == "__main__":
    sys.exit(main())
