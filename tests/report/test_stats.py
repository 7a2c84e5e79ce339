"""The report's rank statistics (report.studies.stats): its ranks are scipy's, its bootstrap the loop's."""

import numpy as np
import pytest
import scipy.stats

from gaik_sim.report.studies.stats import rankdata, spearman_interval, spearman_rho


def test_ranks_are_scipys_ties_included(rng):
    """The hand-written rankdata (it spares the report scipy.stats' import) gives scipy's tie-averaged
    ranks exactly, row by row, on samples full of ties and on continuous ones."""
    for values in (rng.integers(0, 6, (200, 31)).astype(float), rng.normal(size=(50, 17))):
        np.testing.assert_array_equal(rankdata(values), scipy.stats.rankdata(values, axis=-1))
        np.testing.assert_array_equal(rankdata(values[0]), scipy.stats.rankdata(values[0]))


@pytest.mark.parametrize("ties", [False, True])
@pytest.mark.parametrize("n", [5, 40, 150])
def test_bootstrap_interval_equals_the_loop_over_resamples(rng, ties, n):
    """All resamples at once give the same floats as spearman_rho on each resample in turn."""
    x = rng.normal(size=n)
    y = x + rng.normal(size=n)
    if ties:
        x, y = np.round(x), np.round(y)
    resamples = 300
    got = spearman_interval(x, y, np.random.default_rng(7), resamples=resamples)
    idx = np.random.default_rng(7).integers(0, x.size, size=(resamples, x.size))
    rho = np.array([spearman_rho(x[i], y[i]) for i in idx])
    rho = rho[np.isfinite(rho)]
    assert got == tuple(float(q) for q in np.quantile(rho, [(1 - 0.95) / 2, (1 + 0.95) / 2]))
