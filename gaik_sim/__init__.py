"""gaik-sim: the paper's GA inverse kinematics for the ABB IRB 6400FHD, checked in MuJoCo."""

from .criteria.paper import CycleCriteria, Weights, evaluate_cycle, objective_value
from .errors import GaikError, InputError, ModelError
from .kinematics.forward import link_frames, tool_points
from .model.robot import Robot, load_robot
from .solution import Solution, load_points, load_solution, save_solution, solution_document

__version__ = "0.1.0"

__all__ = [
    "CycleCriteria",
    "GaikError",
    "InputError",
    "ModelError",
    "Robot",
    "Solution",
    "Weights",
    "__version__",
    "evaluate_cycle",
    "link_frames",
    "load_points",
    "load_robot",
    "load_solution",
    "objective_value",
    "save_solution",
    "solution_document",
    "tool_points",
]
