"""Rank statistics: Spearman's rho, discordant pairs, a bootstrap interval, the agreement of two rankings."""

from __future__ import annotations

import numpy as np


def rankdata(a: np.ndarray) -> np.ndarray:
    """Tie-averaged ranks (1-based) of each row of `a` (..., n), as scipy.stats.rankdata(a, axis=-1) gives them
    (the same values: whole and half numbers, exact), without importing scipy.stats (half a second)."""
    a = np.asarray(a, dtype=float)
    n = a.shape[-1]
    flat = a.reshape(-1, n)
    order = np.argsort(flat, axis=1, kind="mergesort")
    srt = np.take_along_axis(flat, order, axis=1)
    pos = np.broadcast_to(np.arange(n), flat.shape)
    new = np.ones(flat.shape, dtype=bool)  # the first of a run of equal values
    new[:, 1:] = srt[:, 1:] != srt[:, :-1]
    last = np.ones(flat.shape, dtype=bool)
    last[:, :-1] = new[:, 1:]
    first_pos = np.maximum.accumulate(np.where(new, pos, 0), axis=1)
    last_pos = np.flip(
        np.minimum.accumulate(np.flip(np.where(last, pos, n - 1), axis=1), axis=1), axis=1
    )
    ranks = np.empty(flat.shape)
    np.put_along_axis(ranks, order, (first_pos + last_pos) / 2.0 + 1.0, axis=1)
    return ranks.reshape(a.shape)


def spearman_rho(x: np.ndarray, y: np.ndarray) -> float:
    """Spearman's rank correlation of two samples (n,) (Pearson correlation of tie-averaged ranks);
    NaN if n < 2 or constant."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    if x.shape != y.shape or x.ndim != 1:
        raise ValueError(f"x.shape={x.shape} and y.shape={y.shape}, expected two equal (n,) arrays")
    if x.size < 2:
        return float("nan")
    # ties share their average rank
    rx, ry = (
        rankdata(x) - (x.size + 1) / 2.0,
        rankdata(y) - (y.size + 1) / 2.0,
    )
    den = np.sqrt((rx * rx).sum() * (ry * ry).sum())
    return float((rx * ry).sum() / den) if den > 0 else float("nan")


def discordant_pair_fraction(x: np.ndarray, y: np.ndarray) -> float:
    """Fraction of pairs (i < j) that `x` and `y` order in opposite directions.

    Pairs tied in either sample are left out of numerator and denominator; NaN if no pair is left.
    """
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    if x.shape != y.shape or x.ndim != 1:
        raise ValueError(f"x.shape={x.shape} and y.shape={y.shape}, expected two equal (n,) arrays")
    sx = np.sign(x[:, None] - x[None, :])
    sy = np.sign(y[:, None] - y[None, :])
    upper = np.triu(np.ones((x.size, x.size), dtype=bool), k=1)
    prod = (sx * sy)[upper]
    counted = np.count_nonzero(prod)
    return float(np.count_nonzero(prod < 0) / counted) if counted else float("nan")


def spearman_interval(
    x: np.ndarray,
    y: np.ndarray,
    rng: np.random.Generator,
    resamples: int = 1000,
    level: float = 0.95,
) -> tuple[float, float]:
    """Percentile bootstrap interval of Spearman's rho (pairs resampled with replacement); NaN if n < 3."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    if x.size < 3:
        return float("nan"), float("nan")
    idx = rng.integers(0, x.size, size=(resamples, x.size))
    rho = _spearman_rows(x[idx], y[idx])
    rho = rho[np.isfinite(rho)]
    lo, hi = np.quantile(rho, [(1 - level) / 2, (1 + level) / 2])
    return float(lo), float(hi)


def _spearman_rows(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """spearman_rho of each row pair of x, y (R, n), all at once: the same floats (each row reduced alone,
    by numpy's pairwise sum over its contiguous values, as spearman_rho reduces one sample)."""
    n = x.shape[1]
    rx = rankdata(x) - (n + 1) / 2.0
    ry = rankdata(y) - (n + 1) / 2.0
    den = np.sqrt((rx * rx).sum(axis=1) * (ry * ry).sum(axis=1))
    num = (rx * ry).sum(axis=1)
    return np.divide(num, den, out=np.full(x.shape[0], np.nan), where=den > 0)


def rank_agreement(analytic: np.ndarray, simulated: np.ndarray) -> dict:
    """How well `analytic` ranks cycles the way `simulated` does: rho, discordant fraction and the analytic pick.

    `analytic_best_sim_rank` is the 1-based rank, by `simulated`, of the cycle `analytic` rates lowest;
    `excess_over_sim_best` is how much more (as a fraction) that cycle costs by `simulated` than the
    cycle `simulated` rates lowest.
    """
    a, s = np.asarray(analytic, dtype=float), np.asarray(simulated, dtype=float)
    i_a, i_s = int(np.argmin(a)), int(np.argmin(s))
    return {
        "n": int(a.size),
        "spearman_rho": spearman_rho(a, s),
        "discordant_pair_fraction": discordant_pair_fraction(a, s),
        "analytic_best_index": i_a,
        "simulated_best_index": i_s,
        "analytic_best_sim_rank": int(np.count_nonzero(s < s[i_a]) + 1),
        "excess_over_sim_best": float(s[i_a] / s[i_s] - 1.0),
    }
