"""The branch and bound's settings (`BoundSettings`) and those `bound-cycle` runs with (`default_settings`)."""

from __future__ import annotations

from dataclasses import asdict, dataclass

__all__ = [
    "BOUND_OBJECTIVES",
    "CELL_FAMILY_NAMES",
    "BoundSettings",
    "default_settings",
    "wrist_settings",
]

BOUND_OBJECTIVES = ("time", "angle", "energy", "combined")
# reach directions (the paper's layout, the wrist relaxed) or boxes of joints 4-6 (any arm with the closed-form
# arm solution, every joint exact): `search.CELL_FAMILIES`
CELL_FAMILY_NAMES = ("direction", "wrist")


@dataclass(frozen=True)
class BoundSettings:
    """lat_cells x lon_cells: the first grid of cells over the sphere; p_side_factor: a tolerance ball is
    cut into boxes no wider than p_side_factor * L * (cell radius) [m] (at least min_p_side_m) so its
    enclosure shrinks with the cell; split_fraction: each iteration splits the open cells whose ring is
    below bound + split_fraction * (limit - bound), at most max_split of them (lowest first), a cell's ring
    lowered by slack_weight times its slack (`cell_slack` [objective's unit]: a cell so small that splitting
    it cannot raise its ring goes last; 0: by the ring alone). subcells: a
    cell's enclosure is the hull of those of subcells x subcells parts (interval arithmetic overestimates
    psi = s c - beta about 3 x on a whole cell, c and beta moving together; the hull of parts less), and
    ball_subcells x ball_subcells at a point whose ball is cut into boxes (its width is then mostly the
    boxes': the parts multiply their count). cells: the family of cells (`CELL_FAMILY_NAMES`); wrist cells
    start as a grid of boxes no wider than wrist_width_rad and cut a cell into subcells^3 parts. shift: the
    sums' pair costs shifted by multipliers that follow the best known cycle (`search.shift_multipliers`,
    `ring`; not T's max)."""

    lat_cells: int = 12
    lon_cells: int = 24
    p_side_factor: float = 1.0
    min_p_side_m: float = 2e-4
    split_fraction: float = 0.5
    max_split: int = 4000
    subcells: int = 4
    ball_subcells: int = 4
    slack_weight: float = 0.0
    cells: str = "direction"
    wrist_width_rad: float = 1.0
    shift: bool = False

    def __post_init__(self):
        if self.cells not in CELL_FAMILY_NAMES or not self.wrist_width_rad > 0:
            raise ValueError(
                f"{self}: expected cells in {CELL_FAMILY_NAMES} and wrist_width_rad > 0"
            )
        if (
            min(self.lat_cells, self.lon_cells, self.max_split, self.subcells, self.ball_subcells)
            < 1
        ):
            raise ValueError(
                f"{self}: expected lat_cells, lon_cells, max_split, subcells, ball_subcells >= 1"
            )
        if (
            not 0 < self.split_fraction <= 1
            or not self.p_side_factor > 0
            or not self.min_p_side_m > 0
            or not self.slack_weight >= 0
        ):
            raise ValueError(
                f"{self}: expected 0 < split_fraction <= 1, p_side_factor > 0, min_p_side_m > 0, "
                "slack_weight >= 0"
            )

    def as_dict(self) -> dict:
        """The fields; the wrist cells' only with them (the records of direction runs stay as they were)."""
        d = asdict(self)
        if self.cells == "direction":
            del d["cells"], d["wrist_width_rad"]
        if not self.shift:
            del d["shift"]
        return d


def default_settings(objective: str, robot=None) -> BoundSettings:
    """The settings `bound-cycle` runs with on `robot` (None: the paper's arm): reach-direction cells for an
    arm with the paper's layout, wrist cells for any other; the sums' costs shifted. FF_combined weighs P9's
    distance, which its boxes bound (about their diagonal below the true one), so it cuts P9's ball 10 x
    finer (p_side_factor 0.1)."""
    if robot is not None and robot.paper_lengths_m is None:
        return wrist_settings(objective)
    if objective == "combined":
        return BoundSettings(p_side_factor=0.1, shift=True)
    # P9's boxes half the cell's side and its parts 2 x 2: once the rest is tight its slack decides
    fine = {"p_side_factor": 0.5, "ball_subcells": 2}
    if objective == "time":
        return BoundSettings(**fine, slack_weight=1.0)
    return BoundSettings(**fine, shift=True)


def wrist_settings(objective: str) -> BoundSettings:
    """Wrist cells' settings: 2 x 2 x 2 parts (a third dimension multiplies their count), the ball's boxes
    no wider than a tenth of the reach box's side for FF_combined, and the split order less the slack for
    the max of T."""
    return BoundSettings(
        cells="wrist",
        subcells=2,
        ball_subcells=2,
        p_side_factor=0.1 if objective == "combined" else 0.5,
        slack_weight=1.0 if objective == "time" else 0.0,
        shift=objective != "time",
    )
