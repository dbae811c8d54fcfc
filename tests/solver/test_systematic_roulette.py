"""Local estimation's Russian roulette on small pair contributions (`_systematic_roulette`):
each pair survives with probability min(1, c / t) of its row's threshold t and then counts
max(c, t), so every row's sum is unbiased. The rows are sampled from one running sum of the
whole array less the rows before it (a 1-D cumsum releases the GIL): the decisions of a row must
not depend on the rows around it."""

from __future__ import annotations

import numpy as np

from solver.local_estimation import _systematic_roulette


def _rows(seed: int, rows: int = 5, cols: int = 400) -> np.ndarray:
    g = np.random.default_rng(seed)
    c = g.pareto(1.5, size=(rows, cols))
    c[g.random(c.shape) < 0.3] = 0.0
    c[2] *= 1e4  # a row far brighter than the others: its running sum dwarfs theirs
    c[3] = 0.0  # an empty row
    return c


def test_each_pair_survives_with_probability_c_over_t_and_the_row_sums_are_unbiased():
    c = _rows(1)
    factor = 0.5
    t = factor * c.sum(axis=1) / np.maximum(np.count_nonzero(c, axis=1), 1)
    p = np.where(t[:, None] > 0.0, np.minimum(c / np.where(t > 0.0, t, 1.0)[:, None], 1.0), 0.0)
    draws = 4000
    kept = np.zeros(c.shape)
    sums = np.zeros((draws, c.shape[0]))
    rng = np.random.default_rng(7)
    for k in range(draws):
        v = c.copy()
        keep = _systematic_roulette(v, factor, rng)
        kept += keep
        sums[k] = np.where(keep, v, 0.0).sum(axis=1)
    freq = kept / draws
    # inclusion: binomial SE per pair (p = 0 or 1 exactly where certain), 5 SE
    se = np.sqrt(np.maximum(p * (1.0 - p), 1e-12) / draws)
    assert np.all(np.abs(freq - p) <= 5.0 * se + 1e-12), np.max(np.abs(freq - p) / se)
    assert np.all(kept[c == 0.0] == 0) and np.all(kept[p >= 1.0] == draws)
    # the row sums: the mean over draws within 5 of its SE of the true sums (row 3: exactly 0)
    mean, err = sums.mean(axis=0), sums.std(axis=0, ddof=1) / np.sqrt(draws)
    assert np.all(np.abs(mean - c.sum(axis=1)) <= 5.0 * err + 1e-9 * c.sum(axis=1)), (mean, c.sum(axis=1), err)
    assert sums[:, 3].max() == 0.0


def test_a_rows_decisions_do_not_depend_on_the_rows_around_it():
    """Row r of the array is decided as the same row alone with the same random offset."""
    c = _rows(2)
    u = np.random.default_rng(3).random((c.shape[0], 1))

    class Fixed:  # hands out the same offsets whatever the shape asked
        def __init__(self, values):
            self.values = values

        def random(self, shape):
            return self.values.reshape(shape)

    whole = c.copy()
    keep = _systematic_roulette(whole, 0.5, Fixed(u))
    for r in range(c.shape[0]):
        alone = c[r : r + 1].copy()
        k = _systematic_roulette(alone, 0.5, Fixed(u[r : r + 1]))
        np.testing.assert_array_equal(k[0], keep[r])
        np.testing.assert_array_equal(alone[0], whole[r])
