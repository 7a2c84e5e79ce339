"""Time `energy-report --solution models/solutions/paper-energy.json --uncertainty 64` and what one parameter
set costs, and print the bands. Target: the whole command within 60 s.

    python scripts/43_uncertainty_report.py [--sets 64] [--set-candidates K] [--profile-sets 8] [--out DIR]

Part 1 runs the command in a fresh process (imports, simulation, the nominal report and the N parameter
sets, figures and page) and prints its wall time and CPU time (user + system of the child, both OpenMP
threads included); then the same without --uncertainty, so the difference is what the sets cost. Part 2
times, in this process, the parts of one parameter set over --profile-sets sets: building the robot
(parameter_sets), the BatchSimulator, the batch evaluation, the rank statistics and the energy at the meter.
The machine's load average is printed beside the figures: on shared cores wall time exceeds CPU time.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
SOLUTION = ROOT / "models" / "solutions" / "paper-energy.json"


def run_report(out_dir: Path, sets: int, set_candidates: int | None) -> dict:
    """energy-report --solution paper-energy into out_dir in a new process: wall and CPU time [s], the document."""
    argv = [
        sys.executable,
        "-m",
        "gaik_sim.cli.report",
        "--solution",
        str(SOLUTION),
        "--out",
        str(out_dir),
        "--uncertainty",
        str(sets),
    ]
    if set_candidates is not None:
        argv += ["--uncertainty-candidates", str(set_candidates)]
    env = {**os.environ, "PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", "")}
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    started = time.perf_counter()
    proc = subprocess.run(argv, check=False, cwd=ROOT, env=env, capture_output=True, text=True)
    wall_s = time.perf_counter() - started
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if proc.returncode != 0:
        raise SystemExit(f"energy-report failed (exit {proc.returncode}): {proc.stderr.strip()}")
    cpu_s = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return {
        "wall_s": wall_s,
        "cpu_s": cpu_s,
        "doc": json.loads((out_dir / "report.json").read_text()),
    }


def profile_sets(n: int, set_candidates: int) -> dict[str, float]:
    """CPU time [ms] per parameter set of each part of the uncertainty study, over n sets of paper-energy."""
    from gaik_sim.criteria.paper import evaluate_cycle
    from gaik_sim.model.parameters import parameter_sets
    from gaik_sim.model.robot_file import load_robot
    from gaik_sim.report.studies.ranking import candidate_groups, solution_files, study_statistics
    from gaik_sim.report.studies.uncertainty import _meter_Ws, set_cycles
    from gaik_sim.sim.batch import BatchSimulator
    from gaik_sim.solution import load_solution

    robot = load_robot()
    sol = load_solution(SOLUTION, robot)
    q, points = sol.joints_clipped(robot), sol.points_m
    groups = candidate_groups(robot, points, q, 300, np.random.default_rng(0))
    named = {
        p.stem: load_solution(p, robot).joints_clipped(robot)
        for p in solution_files(ROOT / "models" / "solutions")
    }
    winners = ("gaik-energy", "gaik-energy-simulated")
    cycles = set_cycles(points, groups, named, SOLUTION.stem, winners, set_candidates)
    at = {name: sum(cycles.sizes.values()) + k for k, name in enumerate(cycles.named)}
    cpu: dict[str, float] = {}

    def timed(key, f, *args):
        t = time.process_time()
        out = f(*args)
        cpu[key] = cpu.get(key, 0.0) + time.process_time() - t
        return out

    _, robots = timed("robot (parameter_sets)", parameter_sets, robot, n, 0)
    for r in robots:
        batch = timed("BatchSimulator(robot)", BatchSimulator, r)
        sim = timed(f"evaluate ({len(cycles.stack)} cycles)", batch.evaluate, cycles.stack)
        crit = timed("eq. (4), eq. (5)", evaluate_cycle, r, cycles.stack, points)
        timed("rank statistics", study_statistics, cycles.sizes, [], crit.E_Ws, sim, None)
        timed("meter (3 cycles)", _meter_Ws, r, batch, cycles, at)
    return {k: 1e3 * v / n for k, v in cpu.items()}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--sets", type=int, default=64)
    p.add_argument(
        "--set-candidates",
        type=int,
        default=None,
        help="--uncertainty-candidates (default: the command's)",
    )
    p.add_argument(
        "--profile-sets", type=int, default=8, help="parameter sets profiled in part 2 (0: skip)"
    )
    p.add_argument(
        "--out", type=Path, default=None, help="where the reports go (default: a temporary folder)"
    )
    args = p.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="uncertainty-report-") as tmp:
        root = args.out or Path(tmp)
        load = os.getloadavg()[0]
        full = run_report(root / "with-sets", args.sets, args.set_candidates)
        base = run_report(root / "without", 0, None)
        u = full["doc"]["uncertainty"]
        k = sum(u["cycles"]["candidates"].values())
        print(
            f"energy-report --solution {SOLUTION.relative_to(ROOT)} --uncertainty {args.sets} "
            f"({k} candidates + {len(u['cycles']['named'])} solution files per set): "
            f"{full['wall_s']:.1f} s wall, {full['cpu_s']:.1f} s CPU (target: 60 s)"
        )
        print(
            f"the same without --uncertainty: {base['wall_s']:.1f} s wall, {base['cpu_s']:.1f} s CPU; "
            f"the sets: {(full['wall_s'] - base['wall_s']) / max(args.sets, 1):.3f} s wall, "
            f"{(full['cpu_s'] - base['cpu_s']) / max(args.sets, 1):.3f} s CPU each"
        )
        print(f"load average {load:.2f} before, {os.getloadavg()[0]:.2f} after")
        print(f"{'figure':<36} {'nominal':>10} {'median':>10} {'5 %':>10} {'95 %':>10}")
        for name, b in u["figures"].items():
            cells = (
                "-" if b[x] is None else f"{b[x]:.4g}" for x in ("nominal", "median", "p05", "p95")
            )
            print(f"{name:<36} " + " ".join(f"{c:>10}" for c in cells))
        for name, share in u["conclusions"].items():
            print(
                f"conclusion {name}: holds in {share:.0%} of the sets; depends most on "
                f"{', '.join(u['statements'][name]['depends_on']) or '-'}"
            )
        print(f"saturated sets: {u['saturated']['count']} of {args.sets}")
    if args.profile_sets:
        parts = profile_sets(
            args.profile_sets, args.set_candidates or u["cycles"]["candidates_requested"]
        )
        print(
            f"per parameter set, CPU [ms] (mean of {args.profile_sets}): "
            + ", ".join(f"{k} {v:.1f}" for k, v in parts.items())
            + f"; total {sum(parts.values()):.1f}"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
