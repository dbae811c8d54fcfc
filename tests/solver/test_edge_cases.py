"""Edge cases of the photon tracer, table inversion, far-collision roulette and the API statistics.

Written during a review of the quasi-random chains (`qmc_bounces`), `directions_from_uniforms`,
`_ReflectedEstimator._cull_far` and `stats["surface_means_lux"]`. Exact checks where the weights
are deterministic; statistical ones use the estimator's own standard error (4 SE). Two of them
found bugs, since fixed: a piece of the trace without photons crashed, and a pilot collision
exactly on a point made the far-collision threshold NaN (every other collision dropped).
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from solver import scenes
from solver.local_estimation import LocalEstimationSettings, _ReflectedEstimator, local_estimation
from solver.photometry import Isotropic, TabulatedDistribution
from solver.photometry.analytic import Cone, Lambertian
from solver.photon_tracer import PhotonTracer, _emit
from solver.raytrace import RayCaster
from solver.scene import CalculationPoints, Luminaire, Scene, Surfaces


def _per_batch(col, batches, select=None):
    m = np.ones(col.count, bool) if select is None else select
    return np.bincount(col.batch[m], weights=col.flux_lm[m], minlength=batches)


def _open_floor(rho: float) -> Surfaces:
    """One 4 x 4 m floor at z = 0 (normal up): nothing can be hit twice."""
    tris = scenes.rectangle([-2.0, -2.0, 0.0], [4.0, 0.0, 0.0], [0.0, 4.0, 0.0])
    return Surfaces(tris, np.full(len(tris), rho), np.zeros(len(tris), np.int32), ("floor",))


# -- photon tracer --------------------------------------------------------------------------------


@pytest.mark.parametrize("qmc_bounces", [0, 4])
def test_a_piece_without_photons_does_not_crash(qmc_bounces):
    scene, _ = scenes.closed_box(rho=0.5, cell_m=1.0)
    pos = scene.luminaires[0].position_m
    lums = tuple(Luminaire(f"l{i}", pos, Isotropic(10.0)) for i in range(3))
    # counts [1, 1, 1], 2 pieces: linspace(0, 1, 3).round() = [0, 0, 1] -> piece 0 is empty
    col = PhotonTracer(scene.surfaces, qmc_bounces=qmc_bounces).trace(lums, 3, seed=0, chunk=2)
    np.testing.assert_allclose(col.flux_lm[col.bounce == 0].sum(), 3 * lums[0].flux_lm, rtol=1e-9)


@pytest.mark.parametrize("qmc_bounces", [0, 3])
def test_one_photon_pieces_and_a_zero_flux_luminaire(qmc_bounces):
    """Pieces of a single photon (a one-point Sobol' set), next to a luminaire allocated 0
    photons: every batch's primary hits carry exactly the lit luminaire's flux."""
    scene, _ = scenes.closed_box(rho=0.5, flux_lm=1000.0, cell_m=1.0)
    lit = scene.luminaires[0]
    dark = Luminaire("dark", lit.position_m, Isotropic(0.0))
    b = 3
    col = PhotonTracer(scene.surfaces, qmc_bounces=qmc_bounces).trace(
        (dark, lit), 3, seed=1, chunk=1, batches=b
    )
    np.testing.assert_allclose(_per_batch(col, b, col.bounce == 0), 1000.0, rtol=1e-9)
    assert np.all(col.flux_lm > 0.0)


class _SamplerOnly:
    """A distribution with no `directions_from_uniforms`: the quasi-random path must fall back."""

    def __init__(self, flux_lm: float):
        self._iso = Isotropic.from_flux(flux_lm)
        self.flux_lm = self._iso.flux_lm

    def intensity_cd(self, d):
        return self._iso.intensity_cd(d)

    def pdf_per_sr(self, d):
        return self._iso.pdf_per_sr(d)

    def sample_directions(self, rng, n):
        return self._iso.sample_directions(rng, n)

    def to_arrays(self):
        return self._iso.to_arrays()


def test_quasi_random_chains_with_a_distribution_that_only_samples():
    scene, _ = scenes.closed_box(rho=0.6, flux_lm=1000.0, cell_m=1.0)
    lum = Luminaire("sampler", scene.luminaires[0].position_m, _SamplerOnly(1000.0))
    b = 16
    col = PhotonTracer(scene.surfaces, qmc_bounces=4).trace((lum,), 2000, seed=2, batches=b)
    np.testing.assert_allclose(_per_batch(col, b, col.bounce == 0), 1000.0, rtol=1e-9)
    for k in (1, 3, 6):  # inside and beyond the quasi-random bounces
        per = _per_batch(col, b, col.bounce == k)
        se = per.std(ddof=1) / np.sqrt(b)
        assert abs(per.mean() - 1000.0 * 0.6**k) < 4.0 * se, (k, per.mean(), se)


@pytest.mark.parametrize("half_angle_deg", [0.5, 0.01])
def test_narrow_cone_emission_by_inversion(half_angle_deg):
    cone = Cone.from_flux(500.0, half_angle_deg)
    rot = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])  # nadir along world +Y
    lum = Luminaire("spot", (0.0, 0.0, 0.0), cone, rotation=rot)
    o, d, w, u = _emit((lum,), np.array([1000]), np.array([1000]), np.random.default_rng(3), 2)
    assert u.shape == (1000, 6)
    np.testing.assert_allclose(w.sum(), 500.0, rtol=1e-9)
    nadir = lum.to_world(np.array([[0.0, 0.0, -1.0]]))[0]
    assert np.all(d @ nadir >= np.cos(np.radians(half_angle_deg)) - 1e-12)


def test_area_light_offsets_from_sobol_rows_cover_the_opening():
    """Lambertian area light with an opening, rotated: origins uniform over the opening
    (mean and variance of a uniform box, to 4 SE), every photon carrying flux / n."""
    rot = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    lum = Luminaire(
        "panel", (1.0, 2.0, 3.0), Lambertian.from_flux(1200.0), rotation=rot, opening_m=(0.6, 0.2, 0.0)
    )
    n = 4096
    o, d, w, _ = _emit((lum,), np.array([n]), np.array([n]), np.random.default_rng(4), 1)
    np.testing.assert_allclose(w, 1200.0 / n, rtol=1e-9)
    local = (o - lum.position_m) @ lum.rotation  # back to the luminaire's axes
    half = np.array([0.3, 0.1, 0.0])
    assert np.all(np.abs(local) <= half + 1e-12)
    for k in (0, 1):
        x = local[:, k]
        se = x.std(ddof=1) / np.sqrt(n)
        assert abs(x.mean()) < 4.0 * se
        assert x.var() == pytest.approx((2 * half[k]) ** 2 / 12.0, rel=0.02)
    assert np.all(d[:, 2] <= 0.0)  # facing local -Z = world -Z


@pytest.mark.parametrize("qmc_bounces", [0, 4])
def test_escapes_at_bounce_zero_and_a_black_floor(qmc_bounces):
    """Open scene, black floor: half the photons escape unhit, the rest stop at the floor.
    Flux is conserved exactly (isotropic weights are equal)."""
    lum = Luminaire("bulb", (0.0, 0.0, 1.0), Isotropic.from_flux(100.0))
    b = 4
    col = PhotonTracer(_open_floor(0.0), qmc_bounces=qmc_bounces).trace((lum,), 2000, seed=5, batches=b)
    assert np.all(col.bounce == 0)
    assert col.escaped_lm > 0.3 * 100.0 * b
    np.testing.assert_allclose(col.flux_lm.sum() + col.escaped_lm, 100.0 * b, rtol=1e-9)


@pytest.mark.parametrize("qmc_bounces", [0, 4])
def test_a_white_floor_reflects_everything_with_absorption_weighting(qmc_bounces):
    """rho = 0.99 above a 0.3 floor: no roulette, so everything the floor receives leaves with
    rho w and escapes (a plane cannot see itself): escaped flux is exact."""
    lum = Luminaire("bulb", (0.0, 0.0, 1.0), Isotropic.from_flux(100.0))
    b = 4
    tracer = PhotonTracer(_open_floor(0.99), weight_floor=0.3, qmc_bounces=qmc_bounces)
    col = tracer.trace((lum,), 2000, seed=6, batches=b)
    assert np.all(col.bounce == 0)
    primary = col.flux_lm.sum()
    np.testing.assert_allclose(col.escaped_lm, 100.0 * b - primary + 0.99 * primary, rtol=1e-9)


# -- tabulated inversion ----------------------------------------------------------------------------


def _sphere_moments(dist, n=800):
    """Integral of I (1, d) over the sphere by a fine midpoint rule in (phi, cos theta)."""
    phi = (np.arange(2 * n) + 0.5) * np.pi / n
    z = (np.arange(n) + 0.5) / n * 2.0 - 1.0
    p, zz = np.meshgrid(phi, z, indexing="ij")
    s = np.sqrt(1.0 - zz**2)
    d = np.stack([s * np.cos(p), s * np.sin(p), zz], -1).reshape(-1, 3)
    f = np.column_stack([np.ones(len(d)), d])
    return (dist.intensity_cd(d)[:, None] * f).sum(0) * (np.pi / n) * (2.0 / n)


def _inversion_moments(dist, n0=4096, n1=96):
    u0, u1 = (np.arange(n0) + 0.5) / n0, (np.arange(n1) + 0.5) / n1
    u = np.stack(np.meshgrid(u0, u1, indexing="ij"), -1).reshape(-1, 2)
    d, pdf = dist.directions_from_uniforms(u)
    assert np.all(pdf > 0.0) and np.all(np.isfinite(pdf))
    np.testing.assert_allclose(np.linalg.norm(d, axis=1), 1.0, atol=1e-12)
    w = dist.intensity_cd(d) / pdf
    return (w[:, None] * np.column_stack([np.ones(len(d)), d])).mean(0)


def _tables():
    rng = np.random.default_rng(0)
    c, g = np.arange(0.0, 360.0, 30.0), np.linspace(0.0, 180.0, 7)
    down = rng.uniform(0.0, 300.0, (c.size, g.size))
    down[:, g > 90.0] = 0.0  # zero cells, and the last cells of the flux CDF are empty
    h = np.linspace(-90.0, 90.0, 7)
    v_bounded = np.linspace(-40.0, 60.0, 6)
    v_full = np.linspace(-180.0, 180.0, 9)
    periodic = rng.uniform(1.0, 300.0, (h.size, v_full.size))
    periodic[:, -1] = periodic[:, 0]
    return {
        "C downlight": TabulatedDistribution(c, g, down),
        "C one plane, partial gamma": TabulatedDistribution([0.0], [20.0, 45.0, 70.0], [[100.0, 80.0, 10.0]]),
        "B bounded V": TabulatedDistribution.type_b(
            h, v_bounded, rng.uniform(1.0, 300.0, (h.size, v_bounded.size))
        ),
        "B periodic V": TabulatedDistribution.type_b(h, v_full, periodic),
    }


@pytest.mark.parametrize("name", list(_tables()))
def test_table_inversion_integrates_the_interpolant(name):
    """E[I / pdf (1, d)] over stratified u equals the integral of I (1, d): the pdf is the true
    density of the map (type B rotation, bounded planes and empty cells included)."""
    dist = _tables()[name]
    ref = _sphere_moments(dist)
    got = _inversion_moments(dist)
    # both sides are midpoint rules over piecewise-bilinear data with jumps at a bounded range:
    # errors of a few 1e-4 of the flux
    assert ref[0] == pytest.approx(dist.flux_lm, rel=2e-3)
    np.testing.assert_allclose(got, ref, atol=2e-3 * dist.flux_lm)


def test_table_inversion_at_the_edges_of_the_unit_square():
    """u = 0 and the largest doubles below 1: a cell of positive flux (the downlight's last cells
    of the flux CDF are empty), never above gamma = 120 (the first all-zero zone)."""
    dist = _tables()["C downlight"]
    top = 1.0 - 2.0**-53
    u = np.array([[0.0, 0.0], [0.0, top], [top, 0.0], [top, top], [0.5, 0.0], [0.5, top]])
    d, pdf = dist.directions_from_uniforms(u)
    assert np.all(np.isfinite(d)) and np.all(pdf > 0.0) and np.all(np.isfinite(pdf))
    assert np.all(d[:, 2] <= 0.5 + 1e-12)


# -- far-collision roulette ---------------------------------------------------------------------------


def _pair_sum(x, nx, y, ny, a):
    d = y[None] - x[:, None]
    r2 = (d**2).sum(-1)
    cos_x = np.maximum((d * nx[:, None]).sum(-1), 0.0)
    cos_y = np.maximum(-(d * ny[None]).sum(-1), 0.0)
    return (a[None] * cos_x * cos_y / r2**2).sum(1)


@pytest.fixture(scope="module")
def far_setup():
    scene = scenes.sobolev_planes()
    caster = RayCaster(scene.surfaces.triangles_m)
    x, nx = scene.points.positions_m[:5], scene.points.normals[:5]
    est = _ReflectedEstimator(caster, x, nx, LocalEstimationSettings(), 0.01, 1.0)
    rng = np.random.default_rng(0)
    n = 4000
    y = np.column_stack([rng.uniform(-20.0, 20.0, n), rng.uniform(-20.0, 20.0, n), np.full(n, 0.5)])
    ny = np.tile([0.0, 0.0, -1.0], (n, 1))
    a = rng.uniform(0.5, 1.5, n)
    return est, x, nx, y, ny, a


def test_cull_far_is_unbiased(far_setup):
    est, x, nx, y, ny, a = far_setup
    exact = _pair_sum(x, nx, y, ny, a)
    reps = np.array(
        [_pair_sum(x, nx, *est._cull_far(x, nx, y, ny, a, np.random.default_rng(s))) for s in range(200)]
    )
    se = reps.std(0, ddof=1) / np.sqrt(len(reps))
    assert np.all(se > 0.0)
    assert np.all(np.abs(reps.mean(0) - exact) < 4.0 * se), (reps.mean(0) / exact - 1.0, se / exact)


def test_cull_far_with_a_collision_on_a_point(far_setup):
    est, x, nx, y, ny, a = far_setup
    y = y.copy()
    y[:1000] = x[0]  # some collisions coincide with point 0 (the pilot of 512 is sure to hold one)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        sums = np.array(
            [est._cull_far(x, nx, y, ny, a, np.random.default_rng(s))[2].sum() for s in range(20)]
        )
    # every collision's kept weight a / p has expectation a: the sum is unbiased
    se = sums.std(ddof=1) / np.sqrt(sums.size)
    assert abs(sums.mean() - a.sum()) < 4.0 * se + 1e-9 * a.sum()


# -- local estimation and API -------------------------------------------------------------------------


def test_single_calculation_point_in_a_sphere():
    """One point (one block, a degenerate bounding box, pool > 4 pilots so the far cull runs):
    the reflected part is rho Phi / (A (1 - rho)) everywhere in a sphere."""
    scene, area = scenes.closed_sphere(rho=0.5, subdivisions=3)
    one = Scene(scene.surfaces, scene.points.subset(np.array([7])), scene.luminaires)
    res = local_estimation(
        one, LocalEstimationSettings(photons_per_batch=4000, min_batches=12, max_batches=12, seed=2)
    )
    exact = 0.5 * 1000.0 / (area.sum() * 0.5)
    assert abs(res.reflected_lux[0] - exact) < 4.0 * res.standard_error_lux[0], (res.reflected_lux, exact)


def test_api_surface_means_of_an_empty_surface_and_too_few_batches():
    """A surface name without points gets no entry; fewer than 2 batches (no standard error
    possible) is refused with a clear error instead of a NaN or a division by zero."""
    from solver.api import CalculationSettings, calculate
    from solver.scene import SceneError
    from solver.summary import result_to_json

    scene, _ = scenes.closed_box(rho=0.5, cell_m=1.0)
    pts = scene.points
    sid = (np.arange(pts.count) % 2).astype(np.int32)
    points = CalculationPoints(pts.positions_m, pts.normals, sid, ("even", "odd", "empty"))
    scene = Scene(scene.surfaces, points, scene.luminaires)
    for batches in (0, 1):
        with pytest.raises(SceneError, match="at least 2 batches"):
            calculate(scene, CalculationSettings(photons=2000, seed=1, extra={"batches": batches}))
    res = calculate(scene, CalculationSettings(photons=2000, seed=1, extra={"batches": 2}))
    means = res.stats["surface_means_lux"]
    assert set(means) == {"even", "odd"}
    for k, name in enumerate(("even", "odd")):
        assert means[name]["mean"] == pytest.approx(res.illuminance_lux[sid == k].mean(), rel=1e-12)
        assert np.isfinite(means[name]["standard_error"]) and means[name]["standard_error"] > 0.0
    doc = result_to_json(points, res)
    assert set(doc["surfaces"]) == {"even", "odd", "empty"}
    assert "E_avg_standard_error_lux" not in doc["surfaces"]["empty"]
