"""Local estimations against exact solutions, with tolerances from the estimator's own standard error.

Exact solutions: Sobolev's two planes (reference_solutions.sobolev), closed enclosures
(<E> = Phi / (A (1 - rho)); in a sphere the reflected part is uniform,
rho Phi / (A (1 - rho)), at every point), the paper's room (converged radiosity,
reference_solutions.radiosity).
"""

from __future__ import annotations

import numpy as np
import pytest

from reference_solutions import sobolev
from solver.direct import direct_illuminance_at
from solver.local_estimation import LocalEstimationSettings, local_estimation, luminance
from solver.raytrace import RayCaster
from solver.scene import CalculationPoints, Scene
from solver.scenes import closed_box, closed_sphere, sobolev_planes

RADII = np.arange(0.0, 2.0001, 0.1)


def _settings(photons, batches=8, **kw):
    return LocalEstimationSettings(photons_per_batch=photons, min_batches=batches, max_batches=batches, **kw)


@pytest.fixture(scope="module")
def sobolev_run():
    scene = sobolev_planes(radii_m=RADII)
    res = local_estimation(scene, _settings(6000, 10, seed=11))
    exact = sobolev.reflected_lux(RADII, 1, 0.9, 0.9, 0.5, 0.5, 1.0)
    return res, exact


def test_sobolev_direct_is_exact(sobolev_run):
    res, _ = sobolev_run
    np.testing.assert_allclose(res.direct_lux, sobolev.direct_lux(RADII, 0.5, 1.0), rtol=1e-9)


def test_sobolev_reflected_within_standard_errors(sobolev_run):
    res, exact = sobolev_run
    z = (res.reflected_lux - exact) / res.standard_error_lux
    assert np.all(np.abs(z) < 4.0), z
    # the mean relative error is of the order of the relative standard error
    rel_se = float(np.mean(res.standard_error_lux / exact))
    assert np.mean(np.abs(res.reflected_lux / exact - 1.0)) < 3.0 * rel_se
    assert rel_se < 0.01


def test_sobolev_seed_scatter_matches_reported_standard_error():
    """Over 20 seeds: the mean is within 3 standard errors of the exact value at every point,
    and the reported standard error matches the observed scatter within 30%.

    Points far apart on both planes (0 .. 20 m), so their errors are nearly independent and
    the pooled 20-seed scatter is a precise yardstick (a single point's 20-seed standard
    deviation is itself uncertain by 16%)."""
    r = np.array([0.0, 2.5, 5.0, 7.5, 10.0, 15.0, 20.0])
    base = sobolev_planes(radii_m=r)
    pos = np.concatenate([base.points.positions_m, base.points.positions_m * [1, 1, -1]])
    nrm = np.concatenate([base.points.normals, -base.points.normals])
    scene = Scene(base.surfaces, CalculationPoints(pos, nrm), base.luminaires)
    exact = np.concatenate([sobolev.reflected_lux(r, p, 0.9, 0.9, 0.5, 0.5, 1.0) for p in (1, 2)])
    runs = [local_estimation(scene, _settings(1500, 8, seed=s)) for s in range(20)]
    est = np.array([run.reflected_lux for run in runs])
    se = np.array([run.standard_error_lux for run in runs])
    se_mean = est.std(axis=0, ddof=1) / np.sqrt(len(runs))
    assert np.all(np.abs(est.mean(axis=0) - exact) < 3.0 * se_mean), (est.mean(axis=0) - exact) / se_mean
    observed = est.std(axis=0, ddof=1)
    reported = np.sqrt(np.mean(se**2, axis=0))
    ratio = float(np.sqrt(np.mean((reported / observed) ** 2)))
    assert 0.7 < ratio < 1.3, (ratio, reported / observed)


def _uniform_surface_points(scene: Scene, count: int, seed: int) -> CalculationPoints:
    """Points uniformly distributed over the scene's surface area (with their triangles' normals)."""
    tri = scene.surfaces.triangles_m.astype(np.float64)
    areas = scene.surfaces.areas_m2()
    rng = np.random.default_rng(seed)
    k = rng.choice(len(tri), count, p=areas / areas.sum())
    u = rng.random((count, 2))
    flip = u.sum(axis=1) > 1.0
    u[flip] = 1.0 - u[flip]
    p = tri[k, 0] + u[:, :1] * (tri[k, 1] - tri[k, 0]) + u[:, 1:] * (tri[k, 2] - tri[k, 0])
    return CalculationPoints(p, scene.surfaces.normals()[k])


def _area_average_check(res, exact: float) -> None:
    """Mean over uniform random points vs the exact area average; SE = photon + spatial parts."""
    count = res.reflected_lux.size
    se = np.hypot(res.standard_error_of(np.ones(count)), res.reflected_lux.std(ddof=1) / np.sqrt(count))
    estimate = float(res.reflected_lux.mean())
    assert abs(estimate - exact) < 3.0 * se, (estimate / exact - 1.0, se / exact)


@pytest.mark.parametrize("rho", [0.5, 0.9, 0.95])
def test_sphere_reflected_is_uniform_at_every_point(rho):
    """Sphere: rho Phi / (A (1 - rho)) at every point; points uniform over the surface (edges
    and corners of facets included). The source is at the centre: a polyhedron's reflected
    field is uniform only where its radiosity is (a point off its facet's centre sees the rest
    through a tilted plane), and with an off-centre source the 5120-facet sphere departs from
    the uniform value by ~0.2 % of the reflected part point to point (the same pattern for
    every seed; benchmarks/local_estimation.py, "Sphere, every point"); centred, ~0.02 %, far
    below this run's SE. The area average is exact for any source (next tests)."""
    base, area = closed_sphere(rho=rho, subdivisions=4, source_m=(0.0, 0.0, 0.0))
    scene = Scene(base.surfaces, _uniform_surface_points(base, 120, seed=1), base.luminaires)
    res = local_estimation(scene, _settings(3000, 10, seed=3))
    exact_reflected = rho * 1000.0 / (area.sum() * (1.0 - rho))
    z = (res.reflected_lux - exact_reflected) / res.standard_error_lux
    assert np.all(np.abs(z) < 4.5), float(np.abs(z).max())
    _area_average_check(res, exact_reflected)


@pytest.mark.parametrize("rho", [0.5, 0.9, 0.95])
def test_box_area_average_equals_enclosure_formula(rho):
    """Random points uniform over the box's surface: their mean reflected illuminance
    estimates the area average rho Phi / (A (1 - rho)) without quadrature error."""
    base, _ = closed_box(rho=rho, cell_m=1.0)
    scene = Scene(base.surfaces, _uniform_surface_points(base, 400, seed=7), base.luminaires)
    res = local_estimation(scene, _settings(3000, 10, seed=5))
    a = base.surfaces.areas_m2().sum()
    _area_average_check(res, rho * 1000.0 / (a * (1.0 - rho)))


def test_double_local_estimate_of_luminance_in_a_sphere():
    """L(x, w) at the surface point seen from inside equals rho E / pi (E exact in a sphere
    with a centred source: see the test above)."""
    rho = 0.6
    scene, area = closed_sphere(rho=rho, subdivisions=4, source_m=(0.0, 0.0, 0.0))
    rng = np.random.default_rng(2)
    origins = rng.uniform(-0.4, 0.4, (60, 3))
    directions = rng.normal(size=(60, 3))
    res = luminance(scene, origins, directions, _settings(3000, 10, seed=9))
    y = res.surface_point_m
    tri = RayCaster(scene.surfaces.triangles_m).closest_hit(origins, directions / np.linalg.norm(directions, axis=1)[:, None])
    n = scene.surfaces.normals()[tri.triangle]
    caster = RayCaster(scene.surfaces.triangles_m)
    e_direct = direct_illuminance_at(caster, y, n, scene.luminaires).illuminance_lux
    e_exact = e_direct + rho * 1000.0 / (area.sum() * (1.0 - rho))
    z = (res.luminance_cd_m2 - rho * e_exact / np.pi) / res.standard_error_cd_m2
    assert np.all(np.abs(z) < 4.5), float(np.abs(z).max())


def test_stopping_rule_reaches_target_error():
    scene = sobolev_planes(radii_m=RADII[::5])
    res = local_estimation(
        scene, LocalEstimationSettings(photons_per_batch=2000, min_batches=8, max_batches=64, target_relative_error=0.01)
    )
    assert res.stop_reason == "target error reached"
    assert np.all(res.standard_error_lux <= 0.01 * res.illuminance_lux)
    assert res.batches < 64
    capped = local_estimation(
        scene, LocalEstimationSettings(photons_per_batch=2000, min_batches=8, max_batches=8, target_relative_error=1e-4)
    )
    assert capped.stop_reason == "batch limit" and capped.batches == 8


def test_runs_are_deterministic_for_a_seed():
    scene = sobolev_planes(radii_m=RADII[::5])
    a = local_estimation(scene, _settings(2000, 8, seed=4))
    b = local_estimation(scene, _settings(2000, 8, seed=4))
    c = local_estimation(scene, _settings(2000, 8, seed=5))
    np.testing.assert_array_equal(a.illuminance_lux, b.illuminance_lux)
    assert not np.array_equal(a.illuminance_lux, c.illuminance_lux)


def test_api_reports_each_surface_mean_with_the_standard_error_of_that_mean():
    """`calculate` gives per calculation surface its mean and the SE of the mean from the
    independent batches; Sobolev's points on both planes: each plane's mean reflected part
    lies within 4 SE of the exact mean, and that SE is the batch scatter of the mean (not
    the per-point SE over sqrt(points): the points' errors are correlated)."""
    from solver.api import CalculationSettings, calculate

    base = sobolev_planes(radii_m=RADII)
    pos = np.concatenate([base.points.positions_m, base.points.positions_m * [1, 1, -1]])
    nrm = np.concatenate([base.points.normals, -base.points.normals])
    sid = np.repeat(np.arange(2, dtype=np.int32), RADII.size)
    scene = Scene(base.surfaces, CalculationPoints(pos, nrm, sid, ("plane 1", "plane 2")), base.luminaires)
    # 20 batches: the SE of a mean from few batches has heavy (Student-t) tails
    settings = CalculationSettings(photons=4000 * 20, seed=4, extra={"batches": 20})
    res = calculate(scene, settings)
    # the same run as the API's (8 batches traced together, then the rest), batch by batch
    direct = local_estimation(scene, LocalEstimationSettings(photons_per_batch=4000, min_batches=8, max_batches=20, seed=4))
    means = res.stats["surface_means_lux"]
    for k, name in enumerate(("plane 1", "plane 2")):
        on = sid == k
        per_batch = direct.batch_reflected_lux[:, on].mean(axis=1)
        se = per_batch.std(ddof=1) / np.sqrt(per_batch.size)
        assert means[name]["mean"] == pytest.approx(res.illuminance_lux[on].mean(), rel=1e-12)
        assert means[name]["standard_error"] == pytest.approx(se, rel=1e-9)
        assert se <= res.standard_error_lux[on].mean() * (1 + 1e-12)  # never above the mean per-point SE
        exact = sobolev.reflected_lux(RADII, k + 1, 0.9, 0.9, 0.5, 0.5, 1.0).mean()
        refl = means[name]["mean"] - res.direct_lux[on].mean()
        assert abs(refl - exact) < 4.0 * se, (name, refl / exact - 1.0, se / exact)
    # and the result JSON (reports, batch runs) carries it per surface
    from solver.summary import result_to_json

    doc = result_to_json(scene.points, res)
    for name in ("plane 1", "plane 2"):
        assert doc["surfaces"][name]["E_avg_standard_error_lux"] == pytest.approx(means[name]["standard_error"], abs=1e-4)


@pytest.mark.parametrize("rho", [0.9, 0.3])
def test_paper_room_floor(room_reference, rho):
    """The paper's room (100 IES downlights: tables sampled by inversion in the quasi-random
    chains), 40 x 40 floor grid, against the converged radiosity: the floor mean within 4 of
    its own SEs and 0.3 %; per-point z^2 averages near 1 (20 batches: Student-t tails, so the
    largest of 1600 |z| is only bounded loosely); RMS <= 1 % at rho = 0.9."""
    from solver.scenes import paper_room

    point_ref, mean_ref = room_reference(rho)
    res = local_estimation(paper_room(rho), _settings(8192, 20, seed=6))
    e = res.illuminance_lux
    mean_se = res.standard_error_of(np.ones(e.size))
    # the grid mean of the reference differs from the patch mean by the midpoint rule (0.01 %)
    assert abs(e.mean() - point_ref.mean()) <= 4.0 * mean_se, ((e.mean() / point_ref.mean() - 1), mean_se)
    assert abs(e.mean() / mean_ref - 1.0) <= 0.003
    z = (e - point_ref) / res.standard_error_lux
    assert 0.6 < np.mean(z**2) < 1.6, np.mean(z**2)
    assert np.abs(z).max() < 6.5
    assert np.sqrt(np.mean((e / point_ref - 1.0) ** 2)) <= 0.01


def test_target_error_on_each_surface_mean():
    """`target_applies_to="surface means"`: the run stops once the standard error of each
    calculation surface's mean (E_avg) is below the target, although points next to the walls
    are far from it; with "points" the same target runs to the batch limit."""
    from solver.scene import SceneError
    from solver.scenes import paper_room

    scene = paper_room(0.7, grid_cells=10)
    common = dict(photons_per_batch=4096, min_batches=4, max_batches=24, target_relative_error=0.002, seed=3)
    res = local_estimation(scene, LocalEstimationSettings(target_applies_to="surface means", **common))
    assert res.stop_reason == "target error reached" and res.batches < 24
    e = res.illuminance_lux
    assert res.standard_error_of(np.ones(e.size)) <= 0.002 * e.mean()
    assert np.max(res.standard_error_lux / e) > 0.002  # the every-point rule would not have stopped
    every = local_estimation(scene, LocalEstimationSettings(target_applies_to="points", **common))
    assert every.stop_reason == "batch limit" and every.batches == 24
    with pytest.raises(SceneError, match="surface means"):
        local_estimation(scene, LocalEstimationSettings(target_applies_to="mean", **common))


@pytest.mark.parametrize("cull", [True, False])
def test_collision_subsets_are_unbiased_with_honest_errors(cull):
    """With few pairs a batch, each block of points pairs with a systematic subset of the batch's
    collisions (culled: of those its visibility keeps), re-weighted: over 4 seeds the mean is
    within 4 standard errors of Sobolev's exact value at every point."""
    scene = sobolev_planes(radii_m=RADII)
    exact = sobolev.reflected_lux(RADII, 1, 0.9, 0.9, 0.5, 0.5, 1.0)
    runs = [local_estimation(scene, _settings(6000, 10, seed=40 + k, pairs_per_batch=1, visibility_cull=cull))
            for k in range(4)]  # fmt: skip
    # the subsets were used: at most m = 8192 (culled) / 4096 collisions a point and batch
    assert all(r.pairs <= 10 * RADII.size * (8192 if cull else 4096) for r in runs)
    mean = np.mean([r.reflected_lux for r in runs], axis=0)
    se = np.sqrt(np.sum([r.standard_error_lux**2 for r in runs], axis=0)) / len(runs)
    z = (mean - exact) / se
    assert np.all(np.abs(z) < 4.0), z
