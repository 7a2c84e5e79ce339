"""`optimize-cycle`: the paper's GA (--formulation paper) or the exact-positioning search (--formulation exact)."""

from __future__ import annotations

import contextlib
import functools
import signal
import sys
from collections.abc import Sequence
from pathlib import Path

from ..criteria.energy import DEFAULT_ENERGY_INTERVAL_S, MAX_ENERGY_INTERVAL_S
from ..criteria.paper import OBJECTIVES
from ..errors import SearchFailed
from ..jobs.optimize import optimize
from ..jobs.output import sidecar_paths
from ..jobs.settings import FORMULATIONS, RunSettings, build_problem
from ..jobs.sweep import format_summary, run_sweep
from ..jobs.sweep_file import load_sweep
from ..model.points import load_points, points_path_for
from ..model.robot_file import load_robot
from ..parallel.executors import EXECUTORS, make_executor
from ..problems.in_loop import ENERGY_MODELS, MAX_UNCERTAINTY_SETS, TIME_MODELS
from ..stopping import exit_code, graceful_stop
from .common import ArgumentParser, add_robot_arguments, positive_float, positive_int, run

PROG = "optimize-cycle"
EXIT_FAILED = (
    1  # the search broke mid-run (its best so far and checkpoint are saved); 2 is bad input
)


def build_parser() -> ArgumentParser:
    p = ArgumentParser(
        prog=PROG,
        description=(
            "Optimise the joint angles of the closed cycle. --formulation paper: the paper's GA on FF_<objective> "
            "(eqs. 10-13, weights on D in mm and E in W*h); --formulation exact: every reachable point reached, the "
            "points out of reach within 0.9 mm (shared) of their nearest reachable point, the criterion minimised. "
            "Writes OUT, OUT's .checkpoint.json and .run.json."
        ),
    )
    p.add_argument(
        "--objective",
        choices=OBJECTIVES,
        help="criterion: time, angle, energy or combined (required without --sweep)",
    )
    p.add_argument(
        "--formulation",
        default="paper",
        choices=FORMULATIONS,
        help="paper (weighted FF, GA) or exact (default: paper)",
    )
    p.add_argument(
        "--generations",
        type=positive_int,
        default=None,
        help="stop after N generations (default: paper 750000, exact none)",
    )
    p.add_argument(
        "--time-limit",
        type=positive_float,
        default=None,
        metavar="SEC",
        help="stop after SEC seconds of wall time (default: exact 300, paper none)",
    )
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument("--resume", action="store_true", help="continue from OUT's checkpoint")
    add_robot_arguments(p, points=True)
    p.add_argument(
        "--out",
        required=True,
        help="output solution file, e.g. runs/NAME/best.json (with --sweep: a folder)",
    )
    p.add_argument(
        "--energy-model",
        default="analytic",
        choices=ENERGY_MODELS,
        help="energy objective only: analytic (eq. 4), simulated (motor energy drawn, MuJoCo) or electrical "
        "(energy at the meter: drives, losses, standby)",
    )
    p.add_argument(
        "--time-model",
        default="analytic",
        choices=TIME_MODELS,
        help="time objective only: analytic (eq. 5), ruckig (jerk-limited motions) or topp (torque-limited "
        "time-optimal motions, about 50 ms a cycle)",
    )
    p.add_argument(
        "--uncertainty",
        type=int,
        default=0,
        metavar="N",
        help=f"with --energy-model simulated/electrical: minimise the mean over N parameter sets drawn "
        f"with --seed from the data file's ranges (0 = the nominal robot, at most {MAX_UNCERTAINTY_SETS})",
    )
    p.add_argument(
        "--energy-interval-s",
        type=float,
        default=DEFAULT_ENERGY_INTERVAL_S,
        metavar="S",
        help=f"with --energy-model simulated/electrical: the inverse-dynamics grid along each motion "
        f"(default {DEFAULT_ENERGY_INTERVAL_S:g} s; 0.04 s is about 3 x faster and within 0.09 %% of the "
        f"energy drawn, at most {MAX_ENERGY_INTERVAL_S:g} s)",
    )
    p.add_argument("--quiet", action="store_true", help="no progress line")
    p.add_argument(
        "--executor",
        choices=EXECUTORS,
        default="serial",
        help="where populations (with --sweep: entries) are evaluated: serial, threads or ray (default serial)",
    )
    p.add_argument(
        "--workers", type=positive_int, default=2, help="threads or Ray actors/tasks (default 2)"
    )
    p.add_argument(
        "--ray-address",
        default=None,
        metavar="ADDR",
        help="Ray cluster to join: auto, host:port or ray://host:10001 (default: start a local one)",
    )
    p.add_argument(
        "--sweep",
        default=None,
        metavar="SWEEP.toml",
        help="run every entry of a sweep file (objectives x formulations x weights x seeds) into --out/<entry>/",
    )
    return p


def _sweep_main(args) -> int:
    sweep = load_sweep(args.sweep)
    say = (
        (lambda line: None)
        if args.quiet
        else (lambda line: print(line, file=sys.stderr, flush=True))
    )
    with graceful_stop() as request:  # shared with run_sweep's: which signal stopped it
        outcomes = run_sweep(
            sweep,
            args.out,
            executor=args.executor,
            workers=args.workers,
            ray_address=args.ray_address,
            progress=say,
        )
    sys.stdout.write(format_summary(outcomes))
    failed = [o.entry.name for o in outcomes if o.status == "failed"]
    if failed:
        print(
            f"{PROG}: {len(failed)} of {len(outcomes)} sweep entries failed: {', '.join(failed)}",
            file=sys.stderr,
        )
    if request.requested:
        count = {k: sum(o.status == k for o in outcomes) for k in ("done", "kept", "interrupted")}
        print(
            f"{PROG}: sweep interrupted by {request.name}: {count['done'] + count['kept']} entries finished, "
            f"{count['interrupted']} interrupted (best so far and checkpoint kept), "
            f"{len(sweep.entries) - len(outcomes)} not started; summary.json written, a re-run continues",
            file=sys.stderr,
        )
        return request.exit_code
    return 1 if failed else 0


def _main(argv: Sequence[str] | None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.sweep is not None:
        given = [
            f"--{k.replace('_', '-')}"
            for k in ("objective", "generations", "time_limit", "points", "robot")
            if getattr(args, k) is not None
        ] + (["--resume"] if args.resume else [])
        given += [
            f"--{k.replace('_', '-')}"
            for k, default in (
                ("energy_model", "analytic"),
                ("time_model", "analytic"),
                ("uncertainty", 0),
                ("energy_interval_s", DEFAULT_ENERGY_INTERVAL_S),
            )
            if getattr(args, k) != default
        ]
        if given:
            parser.error(f"--sweep takes its settings from the sweep file; drop {', '.join(given)}")
        return _sweep_main(args)
    if args.objective is None:
        parser.error("the following arguments are required: --objective (or --sweep)")
    if args.executor == "serial" and args.ray_address is not None:
        parser.error("--ray-address needs --executor ray")
    if args.executor != "serial" and args.formulation != "paper":
        parser.error(
            "--executor threads/ray serves the paper formulation's GA populations; the exact search "
            "evaluates one cycle at a time (spread exact runs with --sweep)"
        )
    robot = load_robot(args.robot)
    points = load_points(args.points or points_path_for(args.robot))
    settings = RunSettings(
        objective=args.objective,
        formulation=args.formulation,
        seed=args.seed,
        generations=args.generations,
        time_limit_s=args.time_limit,
        energy_model=args.energy_model,
        time_model=args.time_model,
        uncertainty=args.uncertainty,
        energy_interval_s=args.energy_interval_s,
    )
    progress = None if args.quiet else sys.stderr
    executor = (
        contextlib.nullcontext()
        if args.executor == "serial"
        else make_executor(
            args.executor,
            functools.partial(build_problem, robot, points, settings),
            workers=args.workers,
            ray_address=args.ray_address,
        )
    )
    try:
        with executor as ex:  # None for serial: the problem evaluates in this process
            result = optimize(
                robot,
                points,
                settings,
                args.out,
                resume=args.resume,
                progress=progress,
                executor=ex,
            )
    except SearchFailed as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return EXIT_FAILED
    print(
        f"{PROG}: {result.message}; checkpoint {sidecar_paths(Path(args.out))[0].name}",
        file=sys.stderr,
    )
    return exit_code(result.signal or signal.SIGINT) if result.stop == "interrupted" else 0


def main(argv: Sequence[str] | None = None) -> int:
    return run(_main, argv, PROG)


if __name__ == "__main__":
    sys.exit(main())
