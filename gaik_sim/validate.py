"""The checks every loader of gaik-sim makes of the values it reads from a file: one clear error line
naming the file, the key and what was expected (an InputError unless the caller names another GaikError)."""

from __future__ import annotations

import difflib
import math
import re
from dataclasses import fields

import numpy as np

from .errors import GaikError, InputError, shown

__all__ = [
    "choice_list",
    "dataclass_fields",
    "kind",
    "matrix",
    "number",
    "optional_table",
    "positive",
    "string",
    "table",
    "tables",
    "unknown_keys",
    "vector",
]


def kind(value) -> str:
    """What a value found in a file is, for an error message."""
    return (
        "a table"
        if isinstance(value, dict)
        else "a list"
        if isinstance(value, list)
        else shown(value)
    )


def number(
    table: dict,
    key: str,
    where: str,
    low: float = -math.inf,
    high: float = math.inf,
    low_open: bool = False,
    default: float | None = None,
    error: type[GaikError] = InputError,
) -> float:
    """table[key] as a float within [low, high] (low excluded if low_open); absent: `default`, or refused if None."""
    if key not in table:
        if default is None:
            raise error(f"{where}: missing key '{key}'")
        return default
    value = table[key]
    try:
        number = (
            float(value)
            if isinstance(value, (int, float)) and not isinstance(value, bool)
            else math.nan
        )
    except OverflowError:
        number = math.nan
    if not math.isfinite(number):
        raise error(f"{where}.{key}: expected a finite number, found {shown(value)}")
    if number < low or (low_open and number == low):
        raise error(
            f"{where}.{key}: expected {'>' if low_open else '>='} {low:g}, found {number:g}"
        )
    if number > high:
        raise error(f"{where}.{key}: expected <= {high:g}, found {number:g}")
    return number


def vector(
    table: dict,
    key: str,
    where: str,
    length: int = 3,
    low: float = -math.inf,
    high: float = math.inf,
    low_open: bool = False,
    error: type[GaikError] = InputError,
) -> tuple[float, ...]:
    """table[key] as `length` floats, each within the bounds of `number`."""
    if key not in table:
        raise error(f"{where}: missing key '{key}'")
    value = table[key]
    if not isinstance(value, list) or len(value) != length:
        raise error(f"{where}.{key}: expected a list of {length} numbers, found {shown(value)}")
    return tuple(
        number({f"{key}[{i}]": v}, f"{key}[{i}]", where, low, high, low_open, error=error)
        for i, v in enumerate(value)
    )


def string(
    table: dict,
    key: str,
    where: str,
    choices: tuple[str, ...] | None = None,
    default: str | None = None,
    pattern: re.Pattern | None = None,
    error: type[GaikError] = InputError,
) -> str:
    """table[key] as a non-empty string, one of `choices` or matching `pattern` if given."""
    if key not in table and default is not None:
        return default
    if key not in table:
        raise error(f"{where}: missing key '{key}'")
    value = table[key]
    if not isinstance(value, str) or not value:
        raise error(f"{where}.{key}: expected a non-empty string, found {shown(value)}")
    if choices is not None and value not in choices:
        raise error(
            f"{where}.{key}: expected {', '.join(repr(c) for c in choices)}, found {shown(value)}"
        )
    if pattern is not None and not pattern.fullmatch(value):
        raise error(
            f"{where}.{key}: {shown(value)} is not a plain identifier (expected {pattern.pattern})"
        )
    return value


def table(table: dict, key: str, where: str, error: type[GaikError] = InputError) -> dict:
    """table[key], which must be a table ([key])."""
    value = table.get(key)
    if not isinstance(value, dict):
        found = "it is missing" if value is None else f"found {kind(value)}"
        raise error(f"{where}: expected a table [{key}], {found}")
    return value


def tables(
    table: dict, key: str, where: str, count: int, error: type[GaikError] = InputError
) -> list[dict]:
    """table[key] as `count` tables ([[key]] entries)."""
    value = table.get(key)
    if (
        not isinstance(value, list)
        or len(value) != count
        or not all(isinstance(v, dict) for v in value)
    ):
        found = (
            "none"
            if value is None
            else f"{len(value)} entries"
            if isinstance(value, list)
            else kind(value)
        )
        if isinstance(value, list) and len(value) == count:
            found = "entries that are not tables"
        raise error(f"{where}: expected {count} [[{key}]] tables, found {found}")
    return value


def matrix(
    value, name: str, where: str, cols: int, labels: tuple[str, ...], bound: float = math.inf
) -> np.ndarray:
    """A non-empty list of rows of `cols` finite numbers, each of magnitude <= bound, as an (N, cols) array."""
    if not isinstance(value, list) or not value:
        raise InputError(f"{where}: '{name}' must be a non-empty list of rows of {cols} numbers")
    out = np.empty((len(value), cols))
    for r, row in enumerate(value):
        if not isinstance(row, list) or len(row) != cols:
            got = f"{len(row)} values" if isinstance(row, list) else type(row).__name__
            raise InputError(f"{where}: {name} P{r + 1} has {got}, expected {cols}")
        for c, v in enumerate(row):
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise InputError(
                    f"{where}: {name} P{r + 1} {labels[c]} is {shown(v)}, expected a number"
                )
            try:
                x = float(v)
            except OverflowError:
                x = math.inf
            if not math.isfinite(x):
                raise InputError(
                    f"{where}: {name} P{r + 1} {labels[c]} is {x}, expected a finite number"
                )
            if abs(x) > bound:
                raise InputError(
                    f"{where}: {name} P{r + 1} {labels[c]} is {x:g}, expected within +-{bound:g}"
                )
            out[r, c] = x
    return out


def unknown_keys(source: str, table: str, keys, allowed) -> None:
    extra = sorted(set(keys) - set(allowed))
    if not extra:
        return
    key = extra[0]
    close = difflib.get_close_matches(key, allowed, n=1)
    hint = f" (did you mean '{close[0]}'?)" if close else ""
    raise InputError(f"{source}: unknown key {table}{key!r}{hint}; allowed: {', '.join(allowed)}")


def choice_list(
    source: str, data: dict, key: str, allowed: tuple[str, ...], default: list | None
) -> list[str]:
    value = data.get(key, default)
    if value is None:
        raise InputError(f"{source}: '{key}' is missing, expected a list of {', '.join(allowed)}")
    if isinstance(value, str):
        value = [value]
    if not isinstance(value, list) or not value:
        raise InputError(f"{source}: '{key}' must be a non-empty list, found {value!r}")
    for i, v in enumerate(value):
        if v not in allowed:
            raise InputError(f"{source}: {key}[{i}] = {v!r}, expected one of {', '.join(allowed)}")
    if len(set(value)) != len(value):
        raise InputError(f"{source}: '{key}' lists a value twice: {value!r}")
    return value


def positive(source: str, data: dict, key: str, kind: type, high: float) -> float | int | None:
    value = data.get(key)
    if value is None:
        return None
    ok_type = isinstance(value, int) if kind is int else isinstance(value, (int, float))
    if isinstance(value, bool) or not ok_type or not 0 < value <= high:
        expected = "a positive integer" if kind is int else "a positive finite number"
        raise InputError(
            f"{source}: {key} = {shown(value, 40)}, expected {expected} up to {high:g}"
        )
    return kind(value)


def optional_table(source: str, data: dict, key: str) -> dict:
    """data[key] if it is a table, {} if absent."""
    value = data.get(key, {})
    if not isinstance(value, dict):
        raise InputError(
            f"{source}: '{key}' must be a table ([{key}]), found {type(value).__name__}"
        )
    return value


def dataclass_fields(
    source: str, where: str, values: dict, cls, int_ranges: dict[str, tuple[int, int]], high: float
) -> None:
    """Each given field of dataclass `cls` has its default's type: a string, a number in [0, high], or an
    integer within `int_ranges` (fields defaulting to None). Raises one InputError naming the key."""
    for f in fields(cls):
        if f.name not in values:
            continue
        value, found = values[f.name], shown(values[f.name], 40)
        if f.name in int_ranges:
            lo, hi = int_ranges[f.name]
            if isinstance(value, bool) or not isinstance(value, int) or not lo <= value <= hi:
                raise InputError(
                    f"{source}: [{where}] {f.name} = {found}, expected an integer from {lo} to {hi}"
                )
        elif isinstance(f.default, str):
            if not isinstance(value, str):
                raise InputError(f"{source}: [{where}] {f.name} = {found}, expected a string")
        elif (
            isinstance(value, bool) or not isinstance(value, (int, float)) or not 0 <= value <= high
        ):
            raise InputError(
                f"{source}: [{where}] {f.name} = {found}, expected a finite number from 0 to {high:g}"
            )
