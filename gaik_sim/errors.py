"""The one exception root of gaik-sim: every error a user can cause derives from GaikError."""

__all__ = [
    "DynamicsError",
    "ExecutorError",
    "GaikError",
    "InputError",
    "Interrupted",
    "ModelError",
    "MotionError",
    "OutputError",
    "SearchFailed",
    "SimulationError",
    "shown",
]


class GaikError(Exception):
    """Root of every gaik-sim error; the CLI prints its message on one line and exits 2."""


class InputError(GaikError):
    """A user-supplied file or option is missing, malformed or out of range."""


class OutputError(GaikError):
    """An output cannot be written (no space, quota, file too large, I/O error, too many open files); names
    the file and the reason. The file's previous complete version, if any, is left in place."""

    def __init__(self, message: str, path=None, reason: str | None = None):
        super().__init__(message)
        self.path = path
        self.reason = reason


class ModelError(GaikError):
    """The robot data file or a generated model is invalid or stale."""


class SimulationError(GaikError):
    """The simulation went unstable (NaN, MuJoCo warning) or cannot be set up; names the segment."""


class SearchFailed(GaikError):
    """The search raised mid-run; the best cycle so far and a resumable checkpoint were saved (exit 1).

    `result` is the run's `jobs.output.RunResult` (stop "failed"), or None if no feasible cycle had been found yet."""

    def __init__(self, message: str, result=None):
        super().__init__(message)
        self.result = result


class ExecutorError(GaikError):
    """An evaluation backend cannot start (no Ray, unreachable address) or lost a worker for good."""


class DynamicsError(GaikError):
    """Pinocchio's model of the MJCF does not reproduce MuJoCo's inverse dynamics."""


class MotionError(GaikError):
    """Ruckig cannot compute a segment's motion (the message names the segment)."""


class Interrupted(KeyboardInterrupt):
    """A stop request by signal (SIGINT or SIGTERM), raised where the run stops at once; `signum` is the signal.

    Not a GaikError on purpose: like KeyboardInterrupt (which it is) it passes every `except Exception`, so
    cleanup runs and the CLI exits 128 + signum (130 for SIGINT, 143 for SIGTERM)."""

    def __init__(self, signum: int, note: str = ""):
        super().__init__(signum)
        self.signum = int(signum)
        self.note = note  # what was kept, for the CLI's one line


def shown(value, limit: int = 60) -> str:
    """repr of a value found in a file, shortened so that an error about it stays one readable line."""
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."
