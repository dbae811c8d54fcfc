"""The photon tracer: flux bookkeeping against exact sums, for every sampling mode.

In a closed enclosure of uniform reflectance rho every photon's chain is absorbed, so the
flux arriving at the k-th collisions totals Phi rho^k and all collisions together
Phi / (1 - rho) (the series behind the enclosure formula). Pure roulette, absorption
weighting with a floor, and quasi-random chains must all give these sums to within the
standard error of their independent batches.
"""

from __future__ import annotations

import numpy as np
import pytest

from solver import scenes
from solver.photometry import TabulatedDistribution
from solver.photon_tracer import PhotonTracer, sobol_rows
from solver.scene import Luminaire, SceneError

MODES = [(1.0, 0), (0.3, 0), (1.0, 8), (0.2, 12)]


def _batch_sums(col, batches, select=None):
    m = np.ones(col.count, bool) if select is None else select
    return np.bincount(col.batch[m], weights=col.flux_lm[m], minlength=batches)


@pytest.mark.parametrize("floor, qmc_bounces", MODES)
@pytest.mark.parametrize("rho", [0.5, 0.9])
def test_closed_box_collision_flux_is_the_reflection_series(floor, qmc_bounces, rho):
    scene, _ = scenes.closed_box(rho=rho, flux_lm=1000.0, cell_m=1.0)
    tracer = PhotonTracer(scene.surfaces, weight_floor=floor, qmc_bounces=qmc_bounces)
    b = 16
    col = tracer.trace(scene.luminaires, 4000, seed=3, batches=b)
    total = _batch_sums(col, b)
    # a ray may slip through a shared edge of two triangles (float32, not watertight): about
    # one in 10^7 of the flux does, far below what any estimate resolves
    assert col.escaped_lm < 1e-5 * total.sum()
    # primary hits carry exactly the emitted flux, batch by batch (isotropic: equal weights)
    np.testing.assert_allclose(_batch_sums(col, b, col.bounce == 0), 1000.0, rtol=1e-6)
    for k in (1, 2, 5):
        per = _batch_sums(col, b, col.bounce == k)
        se = per.std(ddof=1) / np.sqrt(b)
        assert abs(per.mean() - 1000.0 * rho**k) < 4.0 * se + 1e-9, (k, per.mean(), se)
    se = total.std(ddof=1) / np.sqrt(b)
    assert se > 0.0
    assert abs(total.mean() - 1000.0 / (1.0 - rho)) < 4.0 * se, (total.mean(), se)


def test_absorption_weighting_removes_the_chain_length_scatter():
    """Above the floor nothing is random in a photon's weight: the spread of the batch totals
    of the first bounces vanishes, while pure roulette leaves it."""
    scene, _ = scenes.closed_box(rho=0.8, cell_m=1.0)
    b = 12
    spread = {}
    for floor in (1.0, 0.3):
        col = PhotonTracer(scene.surfaces, weight_floor=floor).trace(scene.luminaires, 3000, seed=1, batches=b)
        spread[floor] = _batch_sums(col, b, col.bounce == 3).std()
    # 0.8^3 = 0.51 > 0.3: the third collisions all carry exactly 0.512 of the emitted weight
    assert spread[0.3] < 1e-9 * 1000.0 < spread[1.0]


def test_tabulated_emission_by_inversion_carries_the_flux():
    """Quasi-random emission draws a table's directions by inversion (unequal weights): the
    primary flux still averages the luminaire's flux, and each batch is close to it."""
    scene, _ = scenes.closed_box(rho=0.5, cell_m=1.0)
    c, g = np.arange(0.0, 360.0, 45.0), np.array([0.0, 30.0, 60.0, 90.0, 120.0, 180.0])
    table = TabulatedDistribution(c, g, np.random.default_rng(4).uniform(10.0, 400.0, (c.size, g.size)))
    lum = Luminaire("table", scene.luminaires[0].position_m, table)
    b = 16
    col = PhotonTracer(scene.surfaces, qmc_bounces=4).trace((lum,), 4096, seed=9, batches=b)
    per = _batch_sums(col, b, col.bounce == 0)
    se = per.std(ddof=1) / np.sqrt(b)
    assert abs(per.mean() - table.flux_lm) < 4.0 * se + 1e-9 * table.flux_lm
    assert per.std() < 0.01 * table.flux_lm  # stratified: far below the 1/sqrt(n) of random weights


def test_runs_are_deterministic_and_seeds_differ():
    scene, _ = scenes.closed_box(rho=0.7, cell_m=1.0)
    tracer = PhotonTracer(scene.surfaces, weight_floor=0.3, qmc_bounces=6)
    a = tracer.trace(scene.luminaires, 2000, seed=5, batches=3)
    b = tracer.trace(scene.luminaires, 2000, seed=5, batches=3)
    c = tracer.trace(scene.luminaires, 2000, seed=6, batches=3)
    np.testing.assert_array_equal(a.position_m, b.position_m)
    np.testing.assert_array_equal(a.flux_lm, b.flux_lm)
    assert a.count != c.count or not np.array_equal(a.position_m, c.position_m)


def test_sobol_rows_are_uniform_and_balanced():
    rows = sobol_rows(np.random.default_rng(0), 4096, 11)
    assert rows.shape == (4096, 11) and rows.min() >= 0.0 and rows.max() < 1.0
    # a power of two of a scrambled (0, m, s)-net: every dimension has one point per 1/4096 strip
    for k in range(11):
        assert np.all(np.bincount((rows[:, k] * 4096).astype(int), minlength=4096) == 1)
    assert sobol_rows(np.random.default_rng(0), 1000, 3).shape == (1000, 3)


@pytest.mark.parametrize("kwargs", [{"weight_floor": 0.0}, {"weight_floor": 1.5}, {"qmc_bounces": -1}])
def test_bad_settings_are_refused(kwargs):
    scene, _ = scenes.closed_box(cell_m=1.0)
    with pytest.raises(SceneError):
        PhotonTracer(scene.surfaces, **kwargs)
