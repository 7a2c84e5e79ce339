"""Sweep files (`gaik-sim/sweep@1`, TOML): objectives x formulations x seeds x weight sets, read and
checked into the entries a sweep runs."""

from __future__ import annotations

import re
from dataclasses import asdict, dataclass, field, fields
from itertools import product
from pathlib import Path

from ..criteria.energy import DEFAULT_ENERGY_INTERVAL_S, MAX_ENERGY_INTERVAL_S
from ..criteria.paper import OBJECTIVES, Weights
from ..errors import InputError, shown
from ..fileio import (
    read_toml,
)
from ..problems.in_loop import ENERGY_MODELS
from ..search.ga import GASettings
from ..validate import choice_list, dataclass_fields, optional_table, positive, unknown_keys

__all__ = [
    "GA_NUMBER_MAX",
    "GENERATIONS_MAX",
    "POPULATION_MAX",
    "SEED_MAX",
    "SWEEP_FORMAT",
    "SWEEP_FORMULATIONS",
    "Sweep",
    "SweepEntry",
    "TIME_LIMIT_MAX_S",
    "WEIGHT_MAX",
    "load_sweep",
    "parse_sweep",
]

SWEEP_FORMAT = "gaik-sim/sweep@1"


SWEEP_FORMULATIONS = ("paper", "exact")


_TOP_KEYS = (
    "format",
    "objectives",
    "formulations",
    "seeds",
    "generations",
    "time_limit_s",
    "energy_model",
    "energy_interval_s",
    "points",
    "ga",
    "weights",
)


_NAME = re.compile(r"^[A-Za-z0-9_]+(?:-[A-Za-z0-9_]+)*$")


POPULATION_MAX = (
    10_000  # [ga] population_size: 40 x the paper's 240; larger ones only exhaust memory
)


SEED_MAX = 2**63 - 1


GA_NUMBER_MAX = 10.0  # [ga] rates, fractions, pressure and ranges are all of order 1


WEIGHT_MAX = 1e6  # [weights.*]: the paper's are 5 to 20


GENERATIONS_MAX = 10**9  # 1,333 x the paper's 750,000


TIME_LIMIT_MAX_S = 1e7  # 116 days


@dataclass(frozen=True)
class SweepEntry:
    """One optimisation run of a sweep; `as_dict()` is what result.json records and a re-run compares."""

    objective: str
    formulation: str
    weights_name: str
    seed: int
    weights: dict
    generations: int | None = None
    time_limit_s: float | None = None
    energy_model: str = "analytic"
    points_m: list | None = None
    ga: dict = field(default_factory=dict)
    energy_interval_s: float = DEFAULT_ENERGY_INTERVAL_S

    @property
    def name(self) -> str:
        return f"{self.objective}-{self.formulation}-{self.weights_name}-seed{self.seed}"

    def as_dict(self) -> dict:
        out = asdict(self)
        # at its default left out, so that the result.json of a sweep run before the key existed still matches
        if out["energy_interval_s"] == DEFAULT_ENERGY_INTERVAL_S:
            del out["energy_interval_s"]
        return out


@dataclass(frozen=True)
class Sweep:
    path: Path | None
    entries: tuple[SweepEntry, ...]


def _weight_sets(source: str, data: dict) -> dict[str, dict]:
    sets = optional_table(source, data, "weights") or {"paper": {}}
    allowed = tuple(f.name for f in fields(Weights))
    out = {}
    for name, values in sets.items():
        if not _NAME.match(name):
            raise InputError(
                f"{source}: weight set name {name!r} must be letters, digits, '_' and single '-'"
            )
        if not isinstance(values, dict):
            raise InputError(
                f"{source}: weights.{name} must be a table ([weights.{name}]), found {values!r}"
            )
        unknown_keys(source, f"in [weights.{name}] ", values, allowed)
        dataclass_fields(source, f"weights.{name}", values, Weights, {}, WEIGHT_MAX)
        try:
            out[name] = Weights(**values).as_dict()
        except (TypeError, ValueError) as exc:
            raise InputError(f"{source}: [weights.{name}]: {exc}") from None
    return out


def _ga_settings(source: str, data: dict) -> dict:
    values = optional_table(source, data, "ga")
    unknown_keys(source, "in [ga] ", values, tuple(f.name for f in fields(GASettings)))
    dataclass_fields(
        source, "ga", values, GASettings, {"population_size": (4, POPULATION_MAX)}, GA_NUMBER_MAX
    )
    try:
        GASettings(**values)
    except (TypeError, ValueError) as exc:
        raise InputError(f"{source}: [ga]: {exc}") from None
    return dict(values)


def _points(source: str, data: dict, base: Path | None) -> list | None:
    value = data.get("points")
    if value is None:
        return None
    if not isinstance(value, str):
        raise InputError(f"{source}: points = {value!r}, expected a path to a points file")
    from ..model.points import load_points

    path = Path(value) if base is None or Path(value).is_absolute() else base / value
    return load_points(path).tolist()


def parse_sweep(data: dict, source: str = "sweep", base: Path | None = None) -> Sweep:
    """Validate a parsed sweep table; every defect is one InputError naming the key and the choices."""
    if not isinstance(data, dict):
        raise InputError(f"{source}: expected a table, found {type(data).__name__}")
    unknown_keys(source, "", data, _TOP_KEYS)
    fmt = data.get("format", SWEEP_FORMAT)
    if fmt != SWEEP_FORMAT:
        raise InputError(f"{source}: format must be '{SWEEP_FORMAT}', found {fmt!r}")
    objectives = choice_list(source, data, "objectives", OBJECTIVES, None)
    formulations = choice_list(source, data, "formulations", SWEEP_FORMULATIONS, ["paper"])
    energy_model = data.get("energy_model", "analytic")
    if energy_model not in ENERGY_MODELS:
        raise InputError(
            f"{source}: energy_model = {energy_model!r}, expected one of {', '.join(ENERGY_MODELS)}"
        )
    if energy_model != "analytic" and objectives != ["energy"]:
        raise InputError(
            f'{source}: energy_model = {energy_model!r} needs objectives = ["energy"], found {objectives!r}'
        )
    interval_s = positive(source, data, "energy_interval_s", float, MAX_ENERGY_INTERVAL_S)
    if interval_s is not None and energy_model == "analytic":
        raise InputError(
            f'{source}: energy_interval_s needs energy_model = "simulated" or "electrical" '
            "(eq. (4) samples nothing)"
        )
    seeds = data.get("seeds", [0])
    if (
        not isinstance(seeds, list)
        or not seeds
        or any(
            isinstance(s, bool) or not isinstance(s, int) or not 0 <= s <= SEED_MAX for s in seeds
        )
    ):
        raise InputError(
            f"{source}: seeds = {shown(seeds)}, expected a non-empty list of non-negative integers below 2**63"
        )
    if len(set(seeds)) != len(seeds):
        raise InputError(f"{source}: 'seeds' lists a value twice: {seeds!r}")
    common = {
        "generations": positive(source, data, "generations", int, GENERATIONS_MAX),
        "time_limit_s": positive(source, data, "time_limit_s", float, TIME_LIMIT_MAX_S),
        "energy_model": energy_model,
        "energy_interval_s": DEFAULT_ENERGY_INTERVAL_S if interval_s is None else interval_s,
        "points_m": _points(source, data, base),
        "ga": _ga_settings(source, data),
    }
    weights = _weight_sets(source, data)
    entries = tuple(
        SweepEntry(objective=o, formulation=f, weights_name=w, seed=s, weights=weights[w], **common)
        for o, f, w, s in product(objectives, formulations, weights, seeds)
    )
    return Sweep(path=None, entries=entries)


def load_sweep(path: str | Path) -> Sweep:
    """Read and validate a sweep TOML file."""
    path = Path(path)
    data = read_toml(path, "sweep file")
    sweep = parse_sweep(data, str(path), path.parent)
    return Sweep(path=path, entries=sweep.entries)
