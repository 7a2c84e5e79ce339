"""Rank statistics: Spearman's rho, discordant pairs, a bootstrap interval, the agreement of two rankings."""

from __future__ import annotations

import numpy as np
from scipy.stats import rankdata


def spearman_rho(x: np.ndarray, y: np.ndarray) -> float:
    """Spearman's rank correlation of two samples (n,) (Pearson correlation of tie-averaged ranks);
    NaN if n < 2 or constant."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    if x.shape != y.shape or x.ndim != 1:
        raise ValueError(f"x.shape={x.shape} and y.shape={y.shape}, expected two equal (n,) arrays")
    if x.size < 2:
        return float("nan")
    rx, ry = (
        rankdata(x) - (x.size + 1) / 2.0,
        rankdata(y) - (y.size + 1) / 2.0,
    )  # ties share their average rank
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
    rho = np.array([spearman_rho(x[i], y[i]) for i in idx])
    rho = rho[np.isfinite(rho)]
    lo, hi = np.quantile(rho, [(1 - level) / 2, (1 + level) / 2])
    return float(lo), float(hi)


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
