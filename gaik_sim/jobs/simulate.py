"""The run folder of `simulate-cycle`: a solution simulated, its summary.json, cycle.mcap and, if asked,
the energy report, written into a folder the caller stages (`fileio.staged_folder`)."""

from __future__ import annotations

import re
from pathlib import Path

from ..fileio import write_json
from ..model.robot import Robot
from ..record.writer import write_cycle_mcap
from ..sim.cycle import SimulationResult, simulate_cycle
from ..solution import Solution

__all__ = ["RUNS_DIR", "fresh_run_dir", "simulate_run", "write_run"]

RUNS_DIR = Path("runs")


def fresh_run_dir(solution_path: Path, runs_dir: Path = RUNS_DIR) -> Path:
    """runs/sim-<stem>-NNN with the first unused NNN."""
    stem = re.sub(r"[^A-Za-z0-9_.-]+", "_", solution_path.stem)
    n = 1
    while (runs_dir / f"sim-{stem}-{n:03d}").exists():
        n += 1
    return runs_dir / f"sim-{stem}-{n:03d}"


def write_run(run_dir: Path, result: SimulationResult) -> Path:
    """Write the run folder's summary.json (the last file of a run folder)."""
    return write_json(run_dir / "summary.json", result.summary)


def simulate_run(
    robot: Robot,
    solution: Solution,
    solution_path: str | Path,
    folder: Path,
    *,
    timestep_s: float = 0.001,
    sample_rate_hz: float = 100.0,
    balancing: bool = True,
    motion: str = "ruckig",
    mcap: bool = True,
    mcap_rate_hz: float = 100.0,
    report: bool = False,
    report_candidates: int = 300,
) -> tuple[SimulationResult, list[str]]:
    """Simulate `solution` and write its run into `folder`: cycle.mcap (unless not `mcap`), report.html
    and its files (if `report`), summary.json last. Returns the result and the names written, in order."""
    solution_path = Path(solution_path)
    joints = solution.joints_clipped(robot)
    result = simulate_cycle(
        robot,
        joints,
        solution.points_m,
        timestep_s=timestep_s,
        sample_rate_hz=sample_rate_hz,
        balancing=balancing,
        motion=motion,
    )
    result.summary["solution"] = str(solution_path)
    names = []
    if mcap:
        names.append(
            write_cycle_mcap(
                folder / "cycle.mcap",
                result.trace,
                robot=robot,
                solution=solution,
                rate_hz=mcap_rate_hz,
                settings=result.summary["settings"],
                summary=result.summary,
            ).name
        )
    if report:
        from ..report import build_report

        build_report(
            robot, result, joints, folder, label=solution_path.stem, candidates=report_candidates
        )
        names.append("report.html")
    names.append(write_run(folder, result).name)
    return result, names
