"""Parameter sets for the uncertainty study: every [assumed] number with a stated range in the robot data
file (`<key>_range`, robot.ranges) sampled by a seeded Latin hypercube design (scipy.stats.qmc), each set
turned into a full Robot by the loader that reads the data file (robot.robot_from_data), so its MJCF comes
from the same `model.mjcf.robot_mjcf` as `generate-model`'s. A range of zero width keeps its nominal value and
takes no dimension of the design: it cannot move any figure, and adding one leaves the other values as
they were.

Why Latin hypercube and not scrambled Sobol: with the 65 wide ranges of the IRB 6400 data file, the columns of
a 64-point scrambled Sobol design correlate up to |rho| = 0.77 to 0.94 (five seeds; 0.94 to 1.0 at 16
points), so a rank correlation with one parameter would also be credited to another; a Latin hypercube's
columns correlate no more than independent random ones (0.41 to 0.50 at 64 points), and every range is
covered in n strata.
"""

from __future__ import annotations

import copy

import numpy as np

from .robot import ParameterRange, Robot
from .robot_file import read_robot_data, robot_from_data

__all__ = ["DEFAULT_SET_CANDIDATES", "parameter_design", "parameter_sets", "perturbed_robot"]

DEFAULT_SET_CANDIDATES = (
    32  # energy-report: ranking-study candidates simulated per parameter set (README: why)
)


def parameter_design(ranges: tuple[ParameterRange, ...], n: int, seed: int) -> np.ndarray:
    """n parameter sets (n, len(ranges)): Latin hypercube points of the ranges wider than zero, seeded by `seed`
    (same seed, same sets); zero-width ranges at their nominal value."""
    if n < 0:
        raise ValueError(f"n={n}, expected a number of parameter sets >= 0")
    values = np.tile([r.nominal for r in ranges], (n, 1)).astype(float)
    wide = [i for i, r in enumerate(ranges) if r.high > r.low]
    if wide and n:
        from scipy.stats import qmc  # here: scipy.stats takes half a second to import

        u = qmc.LatinHypercube(d=len(wide), rng=np.random.default_rng(seed)).random(n)
        low, high = (np.array([getattr(ranges[i], k) for i in wide]) for k in ("low", "high"))
        values[:, wide] = low + u * (high - low)
    return values


def perturbed_robot(robot: Robot, values: np.ndarray) -> Robot:
    """The robot of robot.source with the numbers of robot.ranges set to `values` (len(ranges),), validated by
    the same loader (a value outside its range or one breaking a check raises ModelError)."""
    values = np.asarray(values, dtype=float)
    if values.shape != (len(robot.ranges),):
        raise ValueError(
            f"values.shape={values.shape}, expected ({len(robot.ranges)},) for the robot's ranges"
        )
    data = copy.deepcopy(read_robot_data(robot.source))
    for r, v in zip(robot.ranges, values, strict=False):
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
