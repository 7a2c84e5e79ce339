"""Reading a search state back from a checkpoint: strict counts, finite vectors inside bounds, the RNG.

A checkpoint is JSON written by the searches' `state_dict()`; on resume every value is checked before it
is used, so a damaged or edited file (NaN in a population, a negative or absurd count, a huge integer)
is refused with a ValueError (TypeError for a wrong type) naming the field rather than resumed as if it were real.
"""

from __future__ import annotations

import numpy as np

__all__ = ["MAX_COUNT", "count", "restore_rng", "vector"]

MAX_COUNT = 2**62  # far beyond any real run; keeps counts inside numpy's int64


def count(state: dict, key: str, upper: int = MAX_COUNT) -> int:
    """state[key] as an int in [0, upper) (bools, floats and strings refused)."""
    v = state[key]
    if isinstance(v, bool) or not isinstance(v, int):
        raise TypeError(f"{key} = {str(v)[:40]!r}, expected an integer")
    if not 0 <= v < upper:
        raise ValueError(f"{key} = {str(v)[:40]}, expected in [0, {upper})")
    return v


def vector(value, shape: tuple[int, ...], key: str, lower=None, upper=None) -> np.ndarray | None:
    """value (None or nested lists of numbers) as a finite float array of `shape`, inside [lower, upper]."""
    if value is None:
        return None
    if not isinstance(value, list):
        raise TypeError(f"{key} is a {type(value).__name__}, expected a list")
    # OverflowError for a huge integer, ValueError for ragged lists
    a = np.asarray(value, dtype=float)
    if a.shape != shape:
        raise ValueError(f"{key} has shape {a.shape}, expected {shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{key} holds non-finite values")
    if lower is not None and not np.all((a >= lower) & (a <= upper)):
        raise ValueError(f"{key} holds values outside the bounds")
    return a


def restore_rng(state) -> np.random.Generator:
    """A numpy Generator with the bit generator state `state` (PCG64 only, as `default_rng` makes)."""
    if not isinstance(state, dict) or state.get("bit_generator") != "PCG64":
        raise ValueError("rng is not a PCG64 state")
    rng = np.random.default_rng()
    rng.bit_generator.state = state
    return rng
