"""What every command shares: a one-line-error argument parser and the error-to-exit-code wrapper."""

from __future__ import annotations

import argparse
import atexit
import gc
import signal
import sys
from collections.abc import Callable, Sequence

from ..errors import GaikError
from ..fileio import os_reason
from ..stopping import exit_code, signal_name, sigterm_interrupts

# At exit the interpreter's last collections walk the whole heap (numba, MuJoCo, matplotlib: 0.5 s after an
# energy report, measured) only to free what the process's end frees anyway.
atexit.register(gc.freeze)

__all__ = [
    "add_robot_arguments",
    "EXIT_INPUT",
    "EXIT_INTERRUPTED",
    "EXIT_TERMINATED",
    "MAX_CANDIDATES",
    "MIN_RATE_HZ",
    "MIN_TIMESTEP_S",
    "ArgumentParser",
    "float_at_least",
    "int_between",
    "one_line",
    "positive_float",
    "positive_int",
    "run",
]

EXIT_INPUT = 2
EXIT_INTERRUPTED = 130  # SIGINT (Ctrl-C): 128 + 2
EXIT_TERMINATED = 143  # SIGTERM: 128 + 15
MIN_TIMESTEP_S = 1e-5  # --timestep: 100 kHz physics; the simulation itself refuses steps above 2 ms
MIN_RATE_HZ = 1.0  # --sample-rate, --mcap-rate
MAX_CANDIDATES = 100_000  # the energy report's ranking study: about 10 ms each


class ArgumentParser(argparse.ArgumentParser):
    """argparse, but a usage error is one line on stderr and exit code 2."""

    def error(self, message: str):
        self.exit(EXIT_INPUT, f"{self.prog}: error: {one_line(message)} (see --help)\n")


ROBOT_HELP = (
    "robot data file (.toml), or a maker's .urdf / MJCF .xml with its .toml beside it "
    "(default: models/irb6400fhd.toml{extra}; docs/robots.md)"
)
POINTS_HELP = (
    "operating points file (default: models/points-<robot>.toml beside a shipped robot, "
    "else models/points-paper.toml)"
)


def add_robot_arguments(p, points: bool = False, from_solution: bool = False) -> None:
    """--robot (and --points): the same option, help and default on every command."""
    extra = ", or the one the solution names" if from_solution else ""
    p.add_argument("--robot", default=None, help=ROBOT_HELP.format(extra=extra))
    if points:
        p.add_argument("--points", default=None, help=POINTS_HELP)


def one_line(text: str) -> str:
    """`text` on one line: line breaks (a MuJoCo compiler message, a file name holding one) become ' | '."""
    return " | ".join(part.strip() for part in text.splitlines() if part.strip())


def positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, found {text!r}") from None
    if not value > 0 or value == float("inf"):
        raise argparse.ArgumentTypeError(f"expected a positive finite number, found {text!r}")
    return value


def positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, found {text!r}") from None
    if value <= 0:
        raise argparse.ArgumentTypeError(f"expected a positive integer, found {text!r}")
    return value


def _mujoco_warnings():
    """gaik_sim.model.mjcf's collected MuJoCo warnings, or an empty list if MuJoCo was never imported."""
    return getattr(sys.modules.get("gaik_sim.model.mjcf"), "MUJOCO_WARNINGS", [])


def float_at_least(low: float, unit: str = ""):
    """An argparse type: a finite number >= low (a positive number far below any sensible value, 1e-300 s
    or Hz, would otherwise reach the simulation and overflow an array size there)."""

    def number(text: str) -> float:
        value = positive_float(text)
        if value < low:
            raise argparse.ArgumentTypeError(f"expected at least {low:g}{unit}, found {text!r}")
        return value

    return number


def int_between(low: int, high: int):
    """An argparse type: an integer from low to high."""

    def integer(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected an integer, found {text!r}") from None
        if not low <= value <= high:
            raise argparse.ArgumentTypeError(
                f"expected an integer from {low} to {high:,}, found {text!r}"
            )
        return value

    return integer


def run(
    main: Callable[[Sequence[str] | None], int | None],
    argv: Sequence[str] | None = None,
    prog: str = "",
) -> int:
    """Run a command body; a GaikError becomes one stderr line and exit 2, and so does an OSError no layer
    below named (an output that cannot be written: fileio raises OutputError for its own writes). Ctrl-C exits
    130; SIGTERM is handled like it (gaik_sim.stopping) and exits 143. MuJoCo's warnings (collected by
    gaik_sim.model.mjcf) never reach stderr on their own: a run that succeeds despite them ends with one note line."""
    name = prog or "gaik-sim"
    _mujoco_warnings().clear()  # only this command's
    try:
        with sigterm_interrupts():
            code = int(main(argv) or 0)
        warned = _mujoco_warnings()
        if warned:
            print(
                f"{name}: note: MuJoCo warned {len(warned)} time(s), first: {warned[0]}",
                file=sys.stderr,
            )
            warned.clear()
        return code
    except GaikError as exc:
        print(f"{name}: error: {one_line(str(exc))}", file=sys.stderr)
        return EXIT_INPUT
    except OSError as exc:
        where = f"{exc.filename}: " if exc.filename else ""
        print(f"{name}: error: {one_line(where + os_reason(exc))}", file=sys.stderr)
        return EXIT_INPUT
    except KeyboardInterrupt as exc:
        signum, note = getattr(exc, "signum", signal.SIGINT), getattr(exc, "note", "")
        said = "interrupted" if signum == signal.SIGINT else f"stopped by {signal_name(signum)}"
        print(f"{name}: {said}{'; ' + note if note else ''}", file=sys.stderr)
        return exit_code(signum)
