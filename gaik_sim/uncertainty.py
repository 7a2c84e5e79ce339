"""Parameter sets for the uncertainty study: every [assumed] number with a stated range in the robot data
file (`<key>_range`, robot.ranges) sampled by a seeded, scrambled Sobol design (scipy.stats.qmc), each set
turned into a full Robot by the loader that reads the data file (robot.robot_from_data), so its MJCF comes
from the same `mjcf.robot_mjcf` as `generate-model`'s. A range of zero width keeps its nominal value and
takes no dimension of the design: it cannot move any figure, and adding one leaves the other values as
they were.
"""

from __future__ import annotations

import copy
import warnings

import numpy as np
from scipy.stats import qmc

from .robot import ParameterRange, Robot, read_robot_data, robot_from_data

__all__ = ["parameter_design", "perturbed_robot", "parameter_sets"]


def parameter_design(ranges: tuple[ParameterRange, ...], n: int, seed: int) -> np.ndarray:
    """n parameter sets (n, len(ranges)): scrambled Sobol points of the ranges wider than zero, seeded by `seed`
    (same seed, same sets); zero-width ranges at their nominal value."""
    if n < 0:
        raise ValueError(f"n={n}, expected a number of parameter sets >= 0")
    values = np.tile([r.nominal for r in ranges], (n, 1)).astype(float)
    wide = [i for i, r in enumerate(ranges) if r.high > r.low]
    if wide and n:
        with warnings.catch_warnings():  # scipy asks for powers of 2 for balance; any n is a valid design
            warnings.simplefilter("ignore", UserWarning)
            u = qmc.Sobol(d=len(wide), scramble=True, rng=np.random.default_rng(seed)).random(n)
        low, high = (np.array([getattr(ranges[i], k) for i in wide]) for k in ("low", "high"))
        values[:, wide] = low + u * (high - low)
    return values


def perturbed_robot(robot: Robot, values: np.ndarray) -> Robot:
    """The robot of robot.source with the numbers of robot.ranges set to `values` (len(ranges),), validated by
    the same loader (a value outside its range or one breaking a check raises ModelError)."""
    values = np.asarray(values, dtype=float)
    if values.shape != (len(robot.ranges),):
        raise ValueError(f"values.shape={values.shape}, expected ({len(robot.ranges)},) for the robot's ranges")
    data = copy.deepcopy(read_robot_data(robot.source))
    for r, v in zip(robot.ranges, values):
        *where, last = r.path
        table = data
        for key in where:
            table = table[key]
        table[last] = float(v)
    return robot_from_data(data, robot.source)


def parameter_sets(robot: Robot, n: int, seed: int) -> tuple[np.ndarray, list[Robot]]:
    """n seeded parameter sets of `robot` (parameter_design over robot.ranges) and their robots."""
    values = parameter_design(robot.ranges, n, seed)
    return values, [perturbed_robot(robot, v) for v in values]
