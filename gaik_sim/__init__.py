"""gaik-sim: a robot arm's closed work cycle optimised for time, joint rotation or energy (the seed
paper's GA inverse kinematics, and an exact-positioning search), checked in a MuJoCo simulation,
recorded to MCAP for Foxglove, and reported with the paper's analytic energy model beside the
simulated one.

The public face (each name loads its stage on first use, so `import gaik_sim` stays light):
    load_robot, Robot            the robot data file (models/irb6400fhd.toml by default)
    load_points, load_solution   the operating points and a solution file; save_solution, solution_document
    evaluate_cycle, Weights      the paper's criteria of a cycle (D, T, A, E) and the objective weights
    objective_value              FF_time, FF_angle, FF_energy or FF_combined of a cycle
    RunSettings, optimize        an optimisation run (paper GA or exact search) to a solution file;
                                 GASettings, SearchSettings tune its search
    load_sweep, run_sweep        many runs (objectives x formulations x seeds), serial or on Ray
    simulate_cycle               one cycle through the MuJoCo model (ruckig or torque-limited motion)
    write_cycle_mcap, read_cycle the Foxglove recording of a simulated cycle, and reading it back
    build_report                 the analytic-versus-simulated energy report of a simulated cycle
    GaikError                    the root of every error gaik-sim raises (InputError, ModelError, ...)

The pipeline, one subpackage per stage: model -> kinematics -> criteria -> problems -> search ->
motion -> sim -> record -> report, with parallel (executors, worker pool), bound (certified lower
bounds), jobs (the drivers behind the commands) and cli (the commands).
"""

from importlib import import_module

from .errors import GaikError, InputError, ModelError
from .version import __version__

_LAZY = {
    "Robot": "model.robot",
    "load_robot": "model.robot_file",
    "load_points": "model.points",
    "load_solution": "solution",
    "save_solution": "solution",
    "solution_document": "solution",
    "Solution": "solution",
    "CycleCriteria": "criteria.paper",
    "Weights": "criteria.paper",
    "evaluate_cycle": "criteria.paper",
    "objective_value": "criteria.paper",
    "RunSettings": "jobs.settings",
    "GASettings": "search.ga",
    "SearchSettings": "search.exact",
    "load_sweep": "jobs.sweep_file",
    "run_sweep": "jobs.sweep",
    "optimize": "jobs.optimize",
    "simulate_cycle": "sim.cycle",
    "write_cycle_mcap": "record.writer",
    "read_cycle": "record.reader",
    "build_report": "report.document",
}

__all__ = [
    "CycleCriteria",
    "GASettings",
    "GaikError",
    "InputError",
    "ModelError",
    "Robot",
    "RunSettings",
    "SearchSettings",
    "Solution",
    "Weights",
    "__version__",
    "build_report",
    "evaluate_cycle",
    "load_points",
    "load_robot",
    "load_solution",
    "load_sweep",
    "objective_value",
    "optimize",
    "read_cycle",
    "run_sweep",
    "save_solution",
    "simulate_cycle",
    "solution_document",
    "write_cycle_mcap",
]


def __getattr__(name: str):
    if name in _LAZY:
        value = getattr(import_module(f".{_LAZY[name]}", __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))
