"""Photon maps with final gathering: kernels, surface-bound density, gathering, cache, and exact scenes.

Tolerances are multiples of the estimator's own standard error (the SE of a mean over points
is computed from the points' SEs), so a bias of a few SE fails; the scene tests also check
the SE is honest (mean z^2 neither tiny nor large) and the brief's absolute targets.
Longer studies (1e7 photons, every rho, timings): benchmarks/photon_map.py.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from reference_solutions import sobolev
from solver import scenes
from solver.api import CalculationSettings, calculate
from solver.control import Cancelled, RunControl
from solver.density import (
    PhotonMap,
    kernel_mass_within,
    kernel_profile,
    kernel_variance_factor,
    probe_boundary,
)
from solver.final_gather import (
    build_cache,
    collapsed_strata_variance,
    concentric_disc,
    gather_directions,
)
from solver.photometry import Isotropic
from solver.photon_map import (
    PhotonMapSettings,
    photon_map,
    radius_factors,
    surface_illuminance,
)
from solver.raytrace import RayCaster
from solver.scene import CalculationPoints, Luminaire, Scene, SceneError, Surfaces


# --- kernels ------------------------------------------------------------------------------------
@pytest.mark.parametrize("kind", ["epanechnikov", "biweight"])
def test_kernel_is_normalised_on_the_tangent_disc(kind):
    """Integral of K_r over the disc of radius r is 1; c(u) is its mass within u r; Var factor."""
    x, w = np.polynomial.legendre.leggauss(64)
    u = 0.5 * (x + 1.0)
    w = 0.5 * w
    mass = np.sum(w * kernel_profile(u * u, kind) * 2.0 * np.pi * u)  # r = 1
    assert mass == pytest.approx(1.0, abs=1e-12)
    for top in (0.2, 0.5, 0.9):
        inner = np.sum(w * top * kernel_profile((u * top) ** 2, kind) * 2.0 * np.pi * u * top)
        assert kernel_mass_within(np.array([top]), kind)[0] == pytest.approx(inner, abs=1e-12)
    var = np.sum(w * np.pi * kernel_profile(u * u, kind) ** 2 * 2.0 * np.pi * u)
    assert var == pytest.approx(kernel_variance_factor(kind), abs=1e-12)


def test_radius_factors_follow_pppm():
    """r_{i+1}^2 = r_i^2 (i + alpha) / (i + 1), r_1 = 1, decreasing to 0."""
    f = radius_factors(2000, 0.7)
    assert f[0] == 1.0
    assert f[1] ** 2 == pytest.approx(0.85)
    assert f[2] ** 2 == pytest.approx(0.85 * 2.7 / 3.0)
    assert np.all(np.diff(f) < 0)
    # asymptotically r_p^2 ~ C p^(alpha - 1)
    assert (f[1999] / f[999]) ** 2 == pytest.approx(2.0 ** (0.7 - 1.0), rel=1e-3)


# --- surface-bound density with boundary correction --------------------------------------------
def _floor_and_walls(size=2.0, walls=True):
    """A square floor z = 0 of side `size`; walls (height 1 m) along x = 0 and y = 0 if asked."""
    tris = [scenes.rectangle([0, 0, 0], [size, 0, 0], [0, size, 0])]
    if walls:
        tris += [scenes.rectangle([0, 0, 0], [0, size, 0], [0, 0, 1]), scenes.rectangle([0, 0, 0], [0, 0, 1], [size, 0, 0])]
    return np.concatenate(tris)


def _uniform_photons(rng, n, size, flux_total, batches=2, wall_flux=0.0):
    """n photons per batch uniform on the floor (each batch carries flux_total), optionally bright walls."""
    pos, nrm, flux, batch = [], [], [], []
    for b in range(batches):
        p = np.c_[rng.random((n, 2)) * size, np.zeros(n)]
        pos.append(p)
        nrm.append(np.tile([0.0, 0.0, 1.0], (n, 1)))
        flux.append(np.full(n, flux_total / n))
        batch.append(np.full(n, b))
        if wall_flux > 0.0:
            for axis in (0, 1):  # wall x = 0 (normal +x) and wall y = 0 (normal +y)
                q = rng.random((n, 3)) * [size, size, 1.0]
                q[:, axis] = 0.0
                nn = np.zeros((n, 3))
                nn[:, axis] = 1.0
                pos.append(q)
                nrm.append(nn)
                flux.append(np.full(n, wall_flux / n))
                batch.append(np.full(n, b))
    return np.concatenate(pos), np.concatenate(nrm), np.concatenate(flux), np.concatenate(batch)


def _line_points(dist_x, dist_y, count, spacing):
    """Floor points at (dist_x, y) or (x, dist_y) spaced `spacing` apart (independent kernels)."""
    t = 0.3 + spacing * np.arange(count)
    x = np.full(count, dist_x) if dist_x is not None else t
    y = np.full(count, dist_y) if dist_y is not None else t
    return np.c_[x, y, np.zeros(count)], np.tile([0.0, 0.0, 1.0], (count, 1))


@pytest.mark.parametrize("k", [16, 64])
def test_density_is_unbiased_inside_at_walls_and_corners(k):
    """Uniform photons on a floor (E = Phi / A exactly) with walls: the mean estimate is Phi / A
    within 4 SE in the open, next to a wall and in the corner; bright wall photons do not leak
    into floor points; without the boundary correction the edge and corner read ~1/2 and ~1/4 low."""
    rng = np.random.default_rng(4)
    size, flux = 2.0, 400.0
    exact = flux / size**2
    pos, nrm, phi, batch = _uniform_photons(rng, 200_000, size, flux, wall_flux=40_000.0)
    pmap = PhotonMap(pos, nrm, phi, batch, 2)
    caster = RayCaster(_floor_and_walls(size))
    r_ref = float(np.sqrt(k / (np.pi * 200_000 * 2 / size**2)))
    cases = {
        "interior": _line_points(None, 1.0, 12, 3 * r_ref),
        "edge": _line_points(0.25 * r_ref, None, 12, 3 * r_ref),
        "corner": (np.array([[0.3, 0.3, 0.0]]) * r_ref, np.array([[0.0, 0.0, 1.0]])),
    }
    for name, (y, n) in cases.items():
        radius = pmap.knn_radius(y, n, k, 0.5, rng=rng)
        boundary = probe_boundary(caster, y, n, radius, rng, directions=64)
        frac = boundary.fraction(radius)
        est = pmap.estimate(y, n, radius, frac, expected_count=k)  # (P, 2)
        mean = est.mean()
        # per point, the two batches are independent: SE of the mean over points and batches
        se = est.std(ddof=1) / np.sqrt(est.size)
        assert abs(mean - exact) <= 4.0 * se, (name, mean, exact, se)
        expected_fraction = {"interior": 1.0, "edge": None, "corner": None}[name]
        if expected_fraction:
            assert np.allclose(frac, 1.0)
        raw = pmap.estimate(y, n, radius, None, expected_count=k).mean()
        if name == "edge":  # the wall at 0.25 r: c cut off -> roughly 40 % missing without the correction
            assert raw < 0.75 * exact
        if name == "corner":
            assert raw < 0.45 * exact


def test_open_edge_bisection_finds_the_edge():
    """A plane with open edges (no walls): the boundary fraction at a point 0.3 r from the edge
    matches the exact Epanechnikov mass of the disc cut by a chord (1/16 r resolution)."""
    rng = np.random.default_rng(1)
    caster = RayCaster(_floor_and_walls(2.0, walls=False))
    r = 0.2
    t = 0.3 * r
    y = np.array([[t, 1.0, 0.0]])
    n = np.array([[0.0, 0.0, 1.0]])
    b = probe_boundary(caster, y, n, np.array([r]), rng, directions=256, open_probes=6)
    # exact: kernel mass on the side x > 0 of a chord at distance t from the centre (numerical)
    g = np.linspace(-r, r, 2001)
    gx, gy = np.meshgrid(g, g)
    k = kernel_profile((gx**2 + gy**2) / r**2) / r**2
    exact = np.sum(k * (gx > -t)) / np.sum(k)
    assert b.fraction(np.array([r]))[0] == pytest.approx(exact, abs=0.01)


# --- gathering ----------------------------------------------------------------------------------
def test_gather_directions_are_cosine_stratified():
    """Unit directions in the upper hemisphere; every cell has cos-weighted measure 1/C, so
    mean(cos) = 2/3 and mean(cos^2) = 1/2 to the stratification's accuracy."""
    rng = np.random.default_rng(3)
    n = np.tile([0.0, 0.0, 1.0], (200, 1))
    d = gather_directions(n, 16, rng)
    assert np.allclose(np.linalg.norm(d, axis=2), 1.0)
    z = d[:, :, 2]
    assert np.all(z >= 0.0)
    assert z.mean() == pytest.approx(2.0 / 3.0, abs=1e-3)
    assert (z**2).mean() == pytest.approx(0.5, abs=1e-3)
    # the concentric map is area preserving: a uniform square maps to a uniform disc
    a, b = rng.random((2, 200_000)) * 2.0 - 1.0
    x, y = concentric_disc(a, b)
    r2 = x * x + y * y
    assert np.all(r2 <= 1.0 + 1e-12)
    assert np.mean(r2 < 0.25) == pytest.approx(0.25, abs=4 * np.sqrt(0.25 * 0.75 / r2.size))


def test_collapsed_strata_variance_bounds_the_true_variance():
    """For a smooth integrand the pair estimator is, on average, at least the true variance."""
    rng = np.random.default_rng(5)
    side = 8
    n = np.tile([0.0, 0.0, 1.0], (2000, 1))
    d = gather_directions(n, side, rng)
    f = np.exp(2.0 * d[:, :, 0]) * (1.0 + d[:, :, 2])  # one replication per row
    est = f.mean(axis=1)
    v_hat = collapsed_strata_variance(f, side)
    true_var = est.var(ddof=1)
    assert v_hat.mean() >= 0.9 * true_var
    assert v_hat.mean() <= 20.0 * true_var  # an upper bound, not a useless one


def test_irradiance_cache_reproduces_linear_fields():
    """Every point is covered; weights sum to 1; a linear field is interpolated exactly."""
    rng = np.random.default_rng(2)
    pos, nrm = scenes.grid_points((0, 10), (0, 10), 0.0, 40, 40)
    radius = 0.3 + 0.1 * pos[:, 0]  # denser records towards x = 0
    cache = build_cache(pos, nrm, np.zeros(len(pos), np.int32), radius, rng)
    assert 0 < cache.records.size < len(pos)
    w = cache.weights
    assert np.allclose(np.asarray(w.sum(axis=1)).ravel(), 1.0)
    field = 3.0 + 0.7 * pos[:, 0] - 0.2 * pos[:, 1]
    assert np.allclose(w @ field[cache.records], field, atol=1e-6)


# --- scenes with exact answers ------------------------------------------------------------------
def test_sobolev_reflected_illuminance():
    """Sobolev's planes (rho = 0.9): reflected illuminance on plane 1 over r = 0..2 m against the
    exact Hankel-transform solution. Per point within 4 SE; mean relative error <= 1 % (the
    paper's photon maps: 3.64 %); the SE is honest (0.1 < mean z^2 < 3)."""
    scene = scenes.sobolev_planes()
    r = np.linalg.norm(scene.points.positions_m[:, :2], axis=1)
    exact = sobolev.reflected_lux(r, 1, 0.9, 0.9, 0.5, 0.5)
    res = photon_map(scene, PhotonMapSettings(photons=150_000, seed=11))
    refl = res.illuminance_lux - sobolev.direct_lux(r, 0.5)
    z = (refl - exact) / res.standard_error_lux
    assert np.all(np.abs(z) < 4.0), z
    assert 0.1 < np.mean(z**2) < 3.0
    assert np.mean(np.abs(refl / exact - 1.0)) <= 0.01
    assert np.allclose(res.direct_lux, sobolev.direct_lux(r, 0.5), rtol=1e-9)


@pytest.mark.parametrize("rho", [0.9, 0.3])
def test_paper_room_floor(room_reference, rho):
    """The paper's room, 40 x 40 floor grid: floor mean within 4 SE (its own SE) and 0.5 % of the
    converged radiosity; per-point errors within 4.5 SE; RMS <= 2 % (rho = 0.9)."""
    point_ref, mean_ref = room_reference(rho)
    scene = scenes.paper_room(rho)
    res = photon_map(scene, PhotonMapSettings(photons=250_000 if rho > 0.5 else 150_000, seed=5))
    e = res.illuminance_lux
    mean, mean_se = res.averages["floor grid"]
    assert mean == pytest.approx(np.mean(e))
    # the grid mean of the reference differs from the area mean by the midpoint rule (0.01 %)
    assert abs(mean - point_ref.mean()) <= 4.0 * mean_se
    assert abs(mean / mean_ref - 1.0) <= 0.005
    z = (e - point_ref) / res.standard_error_lux
    assert np.all(np.abs(z) < 4.5), np.abs(z).max()
    assert 0.1 < np.mean(z**2) < 3.0
    assert np.sqrt(np.mean((e / point_ref - 1.0) ** 2)) <= 0.02


def _enclosure(kind, rho, flux=1000.0):
    if kind == "box":
        tris = np.concatenate(list(scenes.box_faces((4.0, 3.0, 2.5), 0.5).values()))
        source = (1.3, 1.1, 1.7)
    else:
        tris = scenes.icosphere(1.5, 2)
        source = (0.3, -0.2, 0.1)
    surf = Surfaces(tris, np.full(len(tris), rho), np.zeros(len(tris), np.int32), ("enclosure",))
    t = tris.astype(np.float64)
    cross = np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0])
    area = 0.5 * np.linalg.norm(cross, axis=1)
    pts = CalculationPoints(t.mean(axis=1), cross / (2 * area[:, None]), np.zeros(len(t), np.int32), ("s",))
    return Scene(surf, pts, (Luminaire("source", source, Isotropic.from_flux(flux)),)), area


@pytest.mark.parametrize("kind, rho", [("box", 0.95), ("sphere", 0.9)])
def test_closed_enclosure_area_average(kind, rho):
    """Closed box / sphere, isotropic source inside: the area-average illuminance is
    Phi / (A (1 - rho)) exactly. By final gathering at the facet centroids, and straight from
    the map at the same points (direct light from the map, and exact): within 4 SE of the
    average (its own SE) and within 1 %."""
    scene, area = _enclosure(kind, rho)
    exact = 1000.0 / (area.sum() * (1.0 - rho))
    s = PhotonMapSettings(photons=120_000, seed=2)
    pts = scene.points
    tri = np.arange(len(area))
    res = photon_map(scene, s, averages={"area": area}, surface_points=(pts.positions_m, pts.normals, tri),
                     surface_averages={"area": area})  # fmt: skip
    exact_direct = surface_illuminance(scene, pts.positions_m, pts.normals, s, triangles=tri, direct="exact",
                                       averages={"area": area})  # fmt: skip
    assert res.surface.on_surface.all() and exact_direct.on_surface.all()
    for name, (v, se) in {
        "gather": res.averages["area"], "map": res.surface.averages["area"], "exact": exact_direct.averages["area"]
    }.items():  # fmt: skip
        assert abs(v - exact) <= 4.0 * se, (name, v, exact, se)
        assert abs(v / exact - 1.0) <= 0.01, name


def test_sphere_reflected_light_is_uniform():
    """Inside a sphere the reflected illuminance is rho Phi / (A (1 - rho)) at every point
    (exact for the faceted sphere up to its flat facets): per facet within 4.5 SE."""
    rho = 0.5
    scene, area = _enclosure("sphere", rho)
    exact = rho * 1000.0 / (area.sum() * (1.0 - rho))
    res = photon_map(scene, PhotonMapSettings(photons=100_000, seed=3))
    z = (res.reflected_lux - exact) / res.standard_error_lux
    assert np.all(np.abs(z) < 4.5), np.abs(z).max()


# --- API, determinism, control ------------------------------------------------------------------
def _small_room():
    scene = scenes.paper_room(0.5, grid_cells=8)
    return Scene(scene.surfaces, scene.points, scene.luminaires[:9])


def test_calculate_api_and_determinism():
    """calculate(method="photon_map") returns a CalculationResult; equal seeds, equal results."""
    scene = _small_room()
    settings = CalculationSettings(method="photon_map", photons=20_000, seed=7, extra={"gather_side": 8})
    a = calculate(scene, settings)
    b = calculate(scene, settings)
    assert a.method == "photon_map" and a.photons >= 20_000 * 0.9
    assert a.illuminance_lux.shape == (scene.points.count,)
    assert np.array_equal(a.illuminance_lux, b.illuminance_lux)
    assert np.array_equal(a.standard_error_lux, b.standard_error_lux)
    assert np.all(a.standard_error_lux > 0.0)
    assert np.all(a.illuminance_lux >= a.direct_lux)
    with pytest.raises(SceneError, match="unknown photon map settings"):
        calculate(scene, CalculationSettings(method="photon_map", photons=20_000, extra={"nonsense": 1}))


def test_cancel_and_progress():
    """Progress rises to 1; a cancel raises Cancelled between chunks."""
    scene = _small_room()
    seen = []
    control = RunControl(lambda f, m: seen.append(f))
    photon_map(scene, PhotonMapSettings(photons=20_000, photons_per_pass=10_000, gather_side=8), control)
    assert seen[-1] == pytest.approx(1.0) and all(b >= a - 1e-12 for a, b in zip(seen, seen[1:], strict=False))

    def cancel_at_half(f, m):
        if f > 0.5:
            control2.cancel()

    control2 = RunControl(cancel_at_half)
    with pytest.raises(Cancelled):
        photon_map(scene, PhotonMapSettings(photons=40_000, photons_per_pass=10_000, gather_side=8), control2)


def test_virtual_work_plane_and_paper_variant():
    """Points in mid-air get exact direct light in the paper variant (no photon lands there);
    points on the floor get it from the primary photons (within 4.5 SE of the exact)."""
    base = _small_room()
    pos = base.points.positions_m.copy()
    pos[: pos.shape[0] // 2, 2] = 0.8  # half the grid is a work plane at 0.8 m
    scene = Scene(base.surfaces, CalculationPoints(pos, base.points.normals), base.luminaires)
    res = photon_map(scene, PhotonMapSettings(photons=60_000, variant="paper", gather_side=8, seed=1))
    from solver.direct import direct_illuminance_at

    exact = direct_illuminance_at(RayCaster(scene.surfaces.triangles_m), pos, scene.points.normals,
                                  scene.luminaires, 10.0).illuminance_lux  # fmt: skip
    half = pos.shape[0] // 2
    assert np.allclose(res.direct_lux[:half], exact[:half], rtol=1e-12)
    z = (res.direct_lux[half:] - exact[half:]) / res.standard_error_lux[half:]
    assert np.all(np.abs(z) < 4.5)


def test_settings_are_validated():
    with pytest.raises(SceneError):
        PhotonMapSettings(variant="nope").validated()
    with pytest.raises(SceneError):
        PhotonMapSettings(batches=1).validated()
    with pytest.raises(SceneError):
        PhotonMapSettings(gather_side=7).validated()
    for bad in ({"qmc_bounces": -1}, {"qmc_bounces": 65}, {"qmc_bounces": 2.5}, {"weight_floor": 0.0},
                {"weight_floor": 1.5}):  # fmt: skip
        with pytest.raises(SceneError):
            PhotonMapSettings(**bad).validated()


def test_quasi_random_chains_and_weight_floor_stay_unbiased():
    """The tracer options reach the tracer (the results change, weighting makes more hits per
    photon) and keep the estimate unbiased with an honest SE: closed box at rho = 0.95, the
    area average within 4 SE of Phi / (A (1 - rho)) (its own SE)."""
    rho = 0.95
    scene, area = _enclosure("box", rho)
    exact = 1000.0 / (area.sum() * (1.0 - rho))
    base = PhotonMapSettings(photons=100_000, seed=6)
    plain = photon_map(scene, base, averages={"area": area})
    for kw in ({"qmc_bounces": 8}, {"qmc_bounces": 8, "weight_floor": 0.3}):
        res = photon_map(scene, replace(base, **kw), averages={"area": area})
        assert not np.array_equal(res.illuminance_lux, plain.illuminance_lux), kw
        v, se = res.averages["area"]
        assert abs(v - exact) <= 4.0 * se, (kw, v, exact, se)
        if "weight_floor" in kw:
            assert res.stats["hits_per_photon"] > 1.2 * plain.stats["hits_per_photon"]


def test_surface_values_in_room_corners_and_off_surface():
    """Face-corner values straight from the map: points exactly in the room's corners and on its
    edges (boundary-corrected: a quarter / half disc) agree with the interior trend within 4.5 SE;
    a point in mid-air is NaN."""
    scene = scenes.paper_room(0.5, grid_cells=4)
    corner = np.array([[0.0, 0.0, 0.0], [10.0, 10.0, 0.0], [5.0, 0.0, 0.0], [0.0, 5.0, 0.0]])
    near = np.array([[0.3, 0.3, 0.0], [9.7, 9.7, 0.0], [5.0, 0.3, 0.0], [0.3, 5.0, 0.0]])
    floor = next(i for i, name in enumerate(scene.surfaces.object_names) if name == "floor")
    tri = np.flatnonzero(scene.surfaces.object_id == floor)
    # the floor triangle holding each point (its face corner)
    pos = np.concatenate([corner, near, [[5.0, 5.0, 2.0]]])
    nrm = np.tile([0.0, 0.0, 1.0], (len(pos), 1))
    t = scene.surfaces.triangles_m[tri].astype(np.float64)
    cen = t.mean(axis=1)
    owner = tri[np.argmin(np.linalg.norm(cen[None, :, :2] - pos[:, None, :2], axis=2), axis=1)]
    res = surface_illuminance(scene, pos, nrm, PhotonMapSettings(photons=200_000, seed=4), triangles=owner)
    assert res.on_surface[:8].all() and not res.on_surface[8]
    assert np.isnan(res.illuminance_lux[8])
    e, se = res.illuminance_lux[:8], res.standard_error_lux[:8]
    # direct light is exact at the points (moved a hair into their face: direct.py reads 0 at a
    # point exactly on the edge, shadowed by the adjacent wall's plane)
    from solver.direct import direct_illuminance_at

    inside = pos[:8] + 1e-3 * np.sign([5.0, 5.0, 0.0] - pos[:8]) * [1.0, 1.0, 0.0]
    exact_dir = direct_illuminance_at(RayCaster(scene.surfaces.triangles_m), inside, nrm[:8],
                                      scene.luminaires, 10.0).illuminance_lux  # fmt: skip
    assert np.allclose(res.direct_lux[:8], exact_dir, rtol=2e-3)
    # reflected light varies slowly over 0.3 m: corner / edge points match their neighbours
    refl = e - res.direct_lux[:8]
    diff = refl[:4] - refl[4:]
    assert np.all(np.abs(diff) < 4.5 * np.hypot(se[:4], se[4:]) + 0.03 * refl[4:]), (refl, se)


def test_target_error_on_each_surface_mean():
    """With target_applies_to="surface means" the passes stop once each calculation surface's
    mean has the target standard error (photon and gather parts), not every point."""
    scene = scenes.paper_room(0.7, grid_cells=10)
    s = PhotonMapSettings(photons=1_000_000, photons_per_pass=50_000, target_relative_error=0.003,
                          target_applies_to="surface means", seed=3)  # fmt: skip
    res = photon_map(scene, s)
    assert res.stop_reason == "target error reached" and res.passes < 20
    (mean, se), = res.averages.values()
    assert se <= 0.003 * mean
    assert np.max(res.standard_error_lux / res.illuminance_lux) > 0.003  # points are not there yet
    with pytest.raises(SceneError, match="surface means"):
        replace(s, target_applies_to="every point").validated()
    # through the API
    api = calculate(scene, CalculationSettings(method="photon_map", photons=1_000_000, seed=3,
                                                target_relative_error=0.003, target_applies_to="surface means",
                                                extra={"photons_per_pass": 50_000}))  # fmt: skip
    assert api.stop_reason == "target error reached" and api.photons == res.photons
