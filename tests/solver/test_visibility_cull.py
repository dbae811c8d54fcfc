"""Visibility culling of local estimation (issue 15): unbiased against the un-culled estimator."""

import numpy as np
import pytest

from solver.buildings import office_floor
from solver.local_estimation import LocalEstimationSettings, local_estimation
from solver.morton import morton_order
from solver.visibility_cull import BatchCull, VisibilityTable, _ranges


class _Offset:
    """A stand-in generator whose `integers` returns a fixed offset (enumerates every outcome)."""

    def __init__(self, r):
        self.r = r

    def integers(self, n):
        return self.r


def test_ranges():
    np.testing.assert_array_equal(_ranges(np.array([2, 7, 7]), np.array([4, 7, 10])), [2, 3, 7, 8, 9])
    assert _ranges(np.array([3]), np.array([3])).size == 0


def test_morton_order_is_a_permutation_of_compact_runs():
    rng = np.random.default_rng(1)
    p = rng.random((1000, 3)) * [40.0, 30.0, 0.0]
    order = morton_order(p)
    np.testing.assert_array_equal(np.sort(order), np.arange(1000))
    # consecutive runs of 100 points span far less than the whole extent
    runs = p[order].reshape(10, 100, 3)
    assert np.all(np.ptp(runs[:, :, 0], axis=1) * np.ptp(runs[:, :, 1], axis=1) < 0.5 * 40 * 30)


def test_select_keeps_every_occluded_collision_with_probability_one_over_stride():
    # 3 keys; group 0 sees key 1 only; the collisions' columns include unknown keys (-1)
    table = VisibilityTable(np.zeros(3), 1.0, np.ones(3, np.int64), 4, np.array([0, 1, 2]),
                            np.array([[False, True, False]]), q=1 / 4)
    column = np.array([2, -1, 0, 1, 1, 0, 2, 2, 0, -1, 1, 2, 0])
    cull = BatchCull(table, column)
    total = np.zeros(column.size)
    for r in range(table.stride):  # every outcome of the offset, each of probability 1 / stride
        index, weight = cull.select(0, 4, _Offset(r))
        assert np.unique(index).size == index.size
        np.add.at(total, index, weight / table.stride)
    # expected weight of every collision is exactly 1: visible and unknown kept whole, the rest
    # kept once in `stride` outcomes with weight `stride`
    np.testing.assert_allclose(total, 1.0, rtol=0, atol=1e-12)


@pytest.fixture(scope="module")
def floor_runs():
    scene = office_floor(4)
    base = dict(photons_per_batch=5000 * len(scene.luminaires) // 16, min_batches=16, max_batches=16)
    culled = local_estimation(scene, LocalEstimationSettings(**base, seed=1))
    full = local_estimation(scene, LocalEstimationSettings(**base, seed=2, visibility_cull=False))
    return scene, culled, full


def test_culled_agrees_with_uncull_per_point_within_3_se(floor_runs):
    scene, culled, full = floor_runs
    assert culled.pairs < 0.9 * full.pairs  # something was culled
    d = culled.reflected_lux - full.reflected_lux
    se = np.hypot(culled.standard_error_lux, full.standard_error_lux)
    z = d / se
    # 320 points: ~0.9 expected beyond 3 SE by chance; 5 or more has probability ~0.2 %
    assert np.count_nonzero(np.abs(z) > 3.0) <= 4, np.sort(np.abs(z))[-8:]
    # the SE is honest: the mean z^2 of 320 (correlated) points near 1, neither inflated nor hiding bias
    assert 0.5 < float(np.mean(z**2)) < 1.6
    # the floor mean: the difference within 3 SE of the means (from the batches)
    w = np.ones(scene.points.count)
    se_mean = np.hypot(culled.standard_error_of(w), full.standard_error_of(w))
    assert abs(culled.reflected_lux.mean() - full.reflected_lux.mean()) < 3 * se_mean


def test_culled_se_is_no_worse(floor_runs):
    _, culled, full = floor_runs
    ratio = np.median(culled.standard_error_lux) / np.median(full.standard_error_lux)
    assert ratio < 1.25, ratio


def test_misclassified_keys_stay_unbiased(monkeypatch):
    """One probe per key misclassifies many partly visible keys as occluded: their collisions then
    arrive only through the re-weighted roulette, and the result must still agree (within 3 SE)."""
    import solver.visibility_cull as vc

    monkeypatch.setattr(vc, "PROBES", 1)
    scene = office_floor(4)
    base = dict(photons_per_batch=5000 * len(scene.luminaires) // 16, min_batches=16, max_batches=16)
    culled = local_estimation(scene, LocalEstimationSettings(**base, seed=3, cull_survival=0.25))
    full = local_estimation(scene, LocalEstimationSettings(**base, seed=4, visibility_cull=False))
    z = (culled.reflected_lux - full.reflected_lux) / np.hypot(culled.standard_error_lux, full.standard_error_lux)
    assert np.count_nonzero(np.abs(z) > 3.0) <= 4, np.sort(np.abs(z))[-8:]
    assert 0.5 < float(np.mean(z**2)) < 1.6
    w = np.ones(scene.points.count)
    se_mean = np.hypot(culled.standard_error_of(w), full.standard_error_of(w))
    assert abs(culled.reflected_lux.mean() - full.reflected_lux.mean()) < 3 * se_mean
