"""`energy-report`: the paper's per-degree energy model against the simulated motor torques, as a page.

    energy-report --run runs/NAME                  # a simulate-cycle run folder (summary.json + cycle.mcap)
    energy-report --solution X.json [--out DIR]    # simulate-cycle X into DIR first, then report on that run
    energy-report ... --uncertainty 64             # every headline figure as a band over 64 parameter sets

Writes report.html, report.md, report.json and the PNG figures into the run folder and prints where.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..fileio import staged_folder
from ..model.parameters import DEFAULT_SET_CANDIDATES
from ..model.robot import MODELS_DIR
from ..solution import load_solution, solution_robot
from .common import (
    MAX_CANDIDATES,
    MIN_TIMESTEP_S,
    ArgumentParser,
    add_robot_arguments,
    float_at_least,
    int_between,
    run,
)

PROG = "energy-report"
DEFAULT_CANDIDATES = 300
MAX_PARAMETER_SETS = 4096


def build_parser() -> ArgumentParser:
    p = ArgumentParser(
        prog=PROG,
        description="Compare the paper's per-degree energy model (eq. 4) with the energy the "
        "simulated motors draw, and write the comparison as a page.",
    )
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--run", help="simulate-cycle run folder (summary.json and cycle.mcap)")
    src.add_argument(
        "--solution", help="solution file to simulate and report on (gaik-sim/solution@1)"
    )
    p.add_argument(
        "--out",
        default=None,
        help="output folder (default: the run folder; with --solution a fresh runs/sim-<name>-NNN)",
    )
    p.add_argument(
        "--candidates",
        type=int_between(0, MAX_CANDIDATES),
        default=DEFAULT_CANDIDATES,
        help=f"candidate cycles simulated for the ranking study (default {DEFAULT_CANDIDATES}; 0 = none)",
    )
    p.add_argument(
        "--seed",
        type=int_between(0, 2**63 - 1),
        default=0,
        help="seed of the random candidate cycles (default 0)",
    )
    p.add_argument(
        "--solutions-dir",
        default=str(MODELS_DIR / "solutions"),
        help="folder of the paper's and our solution files compared side by side (default models/solutions)",
    )
    p.add_argument(
        "--population",
        default=None,
        metavar="CHECKPOINT",
        help="optimize-cycle checkpoint whose final GA population joins the candidates (default: the "
        "checkpoint beside the solution file, if it holds a population)",
    )
    p.add_argument(
        "--timestep",
        type=float_at_least(MIN_TIMESTEP_S, " s"),
        default=None,
        help="physics timestep with --solution [s] (default 0.001)",
    )
    p.add_argument(
        "--no-balancing",
        action="store_true",
        help="with --solution: remove the axis-2 balancing spring",
    )
    add_robot_arguments(p, from_solution=True)
    p.add_argument(
        "--uncertainty",
        type=int_between(0, MAX_PARAMETER_SETS),
        default=0,
        metavar="N",
        help="parameter sets (every [assumed] number within its stated range) over which each headline "
        "figure is given as a band (default 0: none)",
    )
    p.add_argument(
        "--uncertainty-seed",
        type=int_between(0, 2**63 - 1),
        default=0,
        help="seed of the parameter sets' Sobol design (default 0)",
    )
    p.add_argument(
        "--uncertainty-candidates",
        type=int_between(0, MAX_CANDIDATES),
        default=DEFAULT_SET_CANDIDATES,
        metavar="K",
        help=f"ranking-study candidates simulated per parameter set (default {DEFAULT_SET_CANDIDATES})",
    )
    return p


def _population(args, run_input, explicit, robot):
    """(population (P, N, 6) or None, its file name): --population (already loaded), else the checkpoint
    beside the solution file if it holds a GA population."""
    from ..report import checkpoint_beside, load_population

    if explicit is not None:
        return explicit, Path(args.population).name
    n = run_input.joints_rad.shape[0]
    solution = run_input.summary.get("solution")
    path = checkpoint_beside(solution) if solution else None
    if path is None:
        return None, None
    try:
        population = load_population(path, n)
    except InputError:  # a checkpoint without a GA population (exact formulation): nothing to add
        return None, None
    return _check_ranges(population, robot, str(path)), path.name


def _check_ranges(population, robot, name: str):
    """The population itself, if every angle lies within the robot's joint ranges; else one InputError."""
    bad = np.argwhere((population < robot.lower_rad) | (population > robot.upper_rad))
    if bad.size:
        p, j, c = bad[0]
        raise InputError(
            f"{name}: population cycle {p + 1} P{j + 1} joint {robot.joint_names[c]} = "
            f"{population[p, j, c]:.6g} rad is outside its range"
        )
    return population


def _progress(done: int, n: int, elapsed_s: float) -> None:
    """One line per eighth of the parameter sets (and the last)."""
    if done == n or done % max(1, n // 8) == 0:
        print(f"uncertainty: {done}/{n} parameter sets simulated in {elapsed_s:.1f} s", flush=True)


def _simulated(args, robot, folder: Path):
    """The run of --solution simulated into `folder` (empty), as simulate-cycle writes it, and in memory
    (report.RunInput): the report takes the simulated trace itself, as `simulate-cycle --report` does,
    not the recording's float32 copy read back (0.6 to 0.9 s of decoding and re-planning)."""
    from ..jobs.simulate import simulate_run
    from ..model.generated import check_shipped
    from ..report import RunInput

    if args.robot is None:
        check_shipped(robot)
    solution = load_solution(args.solution, robot)
    result, _ = simulate_run(
        robot,
        solution,
        args.solution,
        folder,
        timestep_s=args.timestep or 0.001,
        balancing=not args.no_balancing,
    )
    joints = solution.joints_clipped(robot)
    return RunInput(result.summary, result.trace, joints, Path(args.solution).stem)


def _main(argv: Sequence[str] | None) -> int:
    args = build_parser().parse_args(argv)
    started = time.perf_counter()
    from ..report import build_report, load_run
    from ..report.inputs import run_robot
    from ..report.render.canvas import gc_frozen

    if args.run and (args.timestep is not None or args.no_balancing):
        raise InputError(
            "--timestep and --no-balancing apply only with --solution: "
            "a run folder keeps the settings it was simulated with"
        )
    robot = (
        solution_robot(args.solution, args.robot)
        if args.solution
        else run_robot(args.run, args.robot)
    )
    if not Path(args.solutions_dir).is_dir():
        raise InputError(f"{args.solutions_dir}: solutions folder not found")
    explicit = None
    if args.population:  # checked before anything is simulated or written
        from ..report import load_population

        n = load_solution(args.solution, robot).n_points if args.solution else None
        explicit = _check_ranges(load_population(args.population, n), robot, args.population)
    if args.solution:
        from ..jobs.simulate import fresh_run_dir

        out = Path(args.out) if args.out else fresh_run_dir(Path(args.solution))
    else:
        out = Path(args.out) if args.out else Path(args.run)
    # One staged folder for the whole output (fileio.staged_folder): with --solution the run folder
    # and its report appear together or not at all, and the page lands last. The heap of the imports is
    # kept out of the collector's full passes (gc_frozen: 0.25 s of them, measured).
    with gc_frozen(), staged_folder(out, last=("summary.json", "report.html")) as stage:
        run_input = _simulated(args, robot, stage) if args.solution else load_run(args.run, robot)
        if explicit is not None and explicit.shape[1] != run_input.joints_rad.shape[0]:
            raise InputError(
                f"{args.population}: population cycles have {explicit.shape[1]} points, the run has "
                f"{run_input.joints_rad.shape[0]}"
            )
        population, source = _population(args, run_input, explicit, robot)
        doc = build_report(
            robot,
            run_input.result,
            run_input.joints_rad,
            stage,
            label=run_input.label,
            solutions_dir=args.solutions_dir,
            candidates=args.candidates,
            seed=args.seed,
            population_rad=population,
            population_source=source,
            uncertainty=args.uncertainty,
            uncertainty_seed=args.uncertainty_seed,
            uncertainty_candidates=args.uncertainty_candidates,
            progress=_progress if args.uncertainty else None,
        )
    for line in doc["verdict"]:
        print(f"- {line}")
    print(
        f"wrote {out / 'report.html'}, report.md, report.json and {len(doc['figures'])} figures "
        f"in {time.perf_counter() - started:.1f} s"
    )
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    return run(_main, argv, PROG)


if __name__ == "__main__":
    sys.exit(main())
