"""`bound-cycle`: a certified lower bound on the exact formulation's optimum, beside the best known cycle."""

from __future__ import annotations

import sys
from collections.abc import Sequence

from ..bound.settings import BOUND_OBJECTIVES
from ..jobs.bound import UNITS, BoundRun, bound_cycle
from ..model.points import load_points, points_path_for
from ..model.robot_file import load_robot
from ..stopping import graceful_stop
from .common import (
    EXIT_INTERRUPTED,
    ArgumentParser,
    add_robot_arguments,
    positive_float,
    positive_int,
    run,
)

PROG = "bound-cycle"


def build_parser() -> ArgumentParser:
    p = ArgumentParser(
        prog=PROG,
        description=(
            "A certified lower bound on the optimum of optimize-cycle --formulation exact (same feasible set), by "
            "branch and bound over cells of reach directions (the paper's arm) or of wrist joints (any arm whose "
            "joints 2 and 3 are parallel); printed beside the best known cycle as the gap "
            "(best - bound) / best. Writes OUT (gaik-sim/bound@1) after every iteration."
        ),
    )
    p.add_argument(
        "--objective",
        required=True,
        choices=BOUND_OBJECTIVES,
        help="criterion: time, angle, energy or combined (FF_combined, in the paper's units: D mm, E W*h)",
    )
    add_robot_arguments(p, points=True)
    p.add_argument(
        "--solution",
        default=None,
        metavar="S.json",
        help="best known cycle (default: models/solutions/gaik-<objective>.json, models/solutions/<arm>/ for "
        "another shipped arm); cells above it are closed",
    )
    p.add_argument(
        "--time-limit",
        type=positive_float,
        default=None,
        metavar="SEC",
        help="stop after SEC seconds of wall time, checked between iterations (default 600 without --iterations)",
    )
    p.add_argument(
        "--iterations", type=positive_int, default=None, help="stop after N more iterations"
    )
    p.add_argument("--out", default="bound.json", help="bound file (default: bound.json)")
    p.add_argument("--resume", action="store_true", help="continue the bound in OUT")
    p.add_argument("--quiet", action="store_true", help="no progress line")
    return p


def _main(argv: Sequence[str] | None) -> int:
    args = build_parser().parse_args(argv)
    robot = load_robot(args.robot)
    points = load_points(args.points or points_path_for(args.robot))
    settings = BoundRun(
        objective=args.objective, time_limit_s=args.time_limit, iterations=args.iterations
    )
    with graceful_stop() as request:  # shared with bound_cycle's: which signal stopped it
        doc = bound_cycle(
            robot,
            points,
            settings,
            args.out,
            solution=args.solution,
            resume=args.resume,
            progress=None if args.quiet else sys.stderr,
        )
    unit = UNITS[args.objective]
    best = doc["best_known"]
    bound = "no bound yet" if doc["bound"] is None else f"bound {doc['bound']:.6g} {unit}"
    gap = "" if doc["gap"] is None else f", gap {100 * doc['gap']:.3f} %"
    print(
        f"{args.objective}: {bound}, best known {best['value']:.6g} {unit} ({best['solution']}){gap}"
    )
    print(
        f"{doc['iterations']} iterations, {doc['open_cells']:,} open cells, {doc['time']['wall_s']:.0f} s wall, "
        f"{doc['time']['cpu_s']:.0f} s CPU, stop: {doc['stop']}; written to {args.out}"
    )
    if doc["stop"] == "interrupted":
        print(
            f"{PROG}: interrupted by {request.name or 'SIGINT'}: {args.out} keeps iteration {doc['iterations']} "
            f"({bound}{gap}, {doc['open_cells']:,} open cells); continue with --resume",
            file=sys.stderr,
        )
        return request.exit_code or EXIT_INTERRUPTED
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    return run(_main, argv, PROG)


if __name__ == "__main__":
    sys.exit(main())
