"""Thread count: every core by default, and results identical for a given seed whatever the count."""

import dataclasses
import os

import numpy as np
import pytest

from solver.api import CalculationSettings, calculate
from solver.buildings import office_floor
from solver.scene import SceneError
from solver.threads import resolve_threads


def test_zero_means_every_core():
    assert resolve_threads(0) == (os.cpu_count() or 1)
    assert resolve_threads(None) == (os.cpu_count() or 1)
    assert resolve_threads(3) == 3


def test_bad_thread_count_is_a_clear_error():
    with pytest.raises(SceneError, match="thread count"):
        CalculationSettings(threads=-1).validated()
    with pytest.raises(SceneError, match="not in extra"):
        CalculationSettings(extra={"threads": 2}).validated()


@pytest.mark.parametrize("method", ["local_estimation", "photon_map"])
def test_same_seed_same_result_for_1_2_and_3_threads(method):
    scene = office_floor(2)
    runs = [
        calculate(scene, CalculationSettings(method=method, photons=16_000, seed=5, threads=t))
        for t in (1, 2, 3)
    ]
    for other in runs[1:]:
        np.testing.assert_array_equal(other.illuminance_lux, runs[0].illuminance_lux)
        np.testing.assert_array_equal(other.standard_error_lux, runs[0].standard_error_lux)
    assert np.all(runs[0].illuminance_lux > 0)


def test_map_blocks_keeps_the_order_and_raises_a_piece_s_error():
    from solver.threads import in_block, map_blocks

    assert map_blocks(lambda k: (k * k, in_block()), range(7), 3) == [(k * k, True) for k in range(7)]
    assert map_blocks(lambda k: (k, in_block()), range(3), 1) == [(k, False) for k in range(3)]

    def bad(k):
        if k == 2:
            raise ValueError("piece 2")
        return k

    with pytest.raises(ValueError, match="piece 2"):
        map_blocks(bad, range(5), 2)


def test_calculate_caps_the_native_thread_pools(monkeypatch):
    """threads=1 means one core: OpenBLAS (numpy's and scipy's) runs one thread during the run;
    at threads=2 too (the solver's own two pieces each call BLAS: two threads each would be four)."""
    threadpoolctl = pytest.importorskip("threadpoolctl")
    import solver.api as api

    seen = []
    real = api._calculate

    def spy(*args, **kwargs):
        seen.append([p["num_threads"] for p in threadpoolctl.threadpool_info() if p["user_api"] == "blas"])
        return real(*args, **kwargs)

    monkeypatch.setattr(api, "_calculate", spy)
    before = [p["num_threads"] for p in threadpoolctl.threadpool_info() if p["user_api"] == "blas"]
    scene = office_floor(1)
    calculate(scene, CalculationSettings(method="direct", threads=1))
    calculate(scene, CalculationSettings(method="direct", threads=2))
    assert seen[0] and all(n == 1 for n in seen[0])
    assert seen[1] and all(n == 1 for n in seen[1])
    assert [p["num_threads"] for p in threadpoolctl.threadpool_info() if p["user_api"] == "blas"] == before


def test_luminaires_sharing_a_distribution_are_emitted_together_and_exactly():
    """One sampling call for the luminaires that share a distribution (photon_tracer._emit_group):
    each luminaire's photons carry exactly its flux x scale, start on its own opening and leave
    in its own frame with the distribution's directions."""
    from scipy.spatial.transform import Rotation

    from solver.photometry import TabulatedDistribution
    from solver.photon_tracer import _emit, _shared_samplers
    from solver.scene import Luminaire

    c, g = np.arange(0.0, 360.0, 45.0), np.array([0.0, 30.0, 60.0, 90.0, 120.0, 180.0])
    table = TabulatedDistribution(c, g, np.random.default_rng(4).uniform(10.0, 400.0, (c.size, g.size)))
    rots = Rotation.random(3, random_state=7).as_matrix()
    lums = (
        Luminaire("a", [0.0, 0.0, 2.0], table, rots[0], opening_m=[0.6, 0.3, 0.0], scale=0.8),
        Luminaire("b", [5.0, 1.0, 2.5], table, rots[1], opening_m=[0.4, 0.4, 0.0], opening_shape="disk"),
        Luminaire("c", [-3.0, 2.0, 1.0], table, rots[2], opening_m=[0.2, 0.1, 0.05], scale=1.3),
    )
    counts = np.array([40_000, 30_000, 50_000])
    assert [list(gr) for gr in _shared_samplers(lums, counts)] == [[0, 1, 2]]
    o, d, w, _ = _emit(lums, counts, counts, np.random.default_rng(1))
    ref, _ = table.sample_directions(np.random.default_rng(2), 200_000)
    first = np.concatenate([[0], np.cumsum(counts)])
    for k, lum in enumerate(lums):
        part = slice(first[k], first[k + 1])
        assert w[part].sum() == pytest.approx(lum.scale * table.flux_lm, rel=1e-9)  # I / pdf = flux, exactly
        local_o = (o[part] - lum.position_m) @ lum.rotation  # offsets in the luminaire's frame
        if lum.is_round:
            r = np.hypot(local_o[:, 0] / 0.2, local_o[:, 1] / 0.2)
            assert np.all(r <= 1.0 + 1e-9) and abs(np.mean(r * r) - 0.5) < 0.01  # uniform over the disc
        else:
            assert np.all(np.abs(local_o) <= 0.5 * lum.opening_m + 1e-12)
        local_d = d[part] @ lum.rotation
        se = ref.std(axis=0) * np.sqrt(1.0 / counts[k] + 1.0 / ref.shape[0])
        assert np.all(np.abs(local_d.mean(axis=0) - ref.mean(axis=0)) < 4.5 * se), (lum.name, local_d.mean(0))


def test_point_blocks_do_not_change_the_numbers(monkeypatch):
    """Density estimates, kNN radii and boundary probes cut into blocks (on threads) give the same
    values as one block on one thread, bit for bit."""
    import solver.density as density
    from solver.photon_map import PhotonMapSettings, photon_map

    scene = office_floor(1)
    s = PhotonMapSettings(photons=40_000, seed=3, threads=1)
    one = photon_map(scene, s)
    monkeypatch.setattr(density, "_ENTRIES_PER_CHUNK", 1 << 14)
    monkeypatch.setattr(density, "_POINTS_PER_CHUNK", 256)
    monkeypatch.setattr(density, "_PROBE_BLOCK", 300)
    for threads in (1, 2, 3):
        many = photon_map(scene, dataclasses.replace(s, threads=threads))
        np.testing.assert_array_equal(many.illuminance_lux, one.illuminance_lux)
        np.testing.assert_array_equal(many.standard_error_lux, one.standard_error_lux)
    assert np.all(one.illuminance_lux > 0)


def test_direct_light_in_point_blocks_is_the_same_on_any_thread_count():
    """Direct light cut into point blocks (run on threads) equals the one-block sum to rounding,
    and is identical for 1 and 2 threads."""
    import solver.direct as direct
    from solver.raytrace import RayCaster

    scene = office_floor(4)
    pts = scene.points
    caster = RayCaster(scene.surfaces.triangles_m, threads=1)
    whole = direct.direct_illuminance_at(caster, pts.positions_m, pts.normals, scene.luminaires,
                                         surfaces=scene.surfaces)  # fmt: skip
    assert pts.count > 4 * 64  # several blocks of 64 below
    old = direct._POINTS_PER_BLOCK
    direct._POINTS_PER_BLOCK = 64
    try:
        runs = [
            direct.direct_illuminance_at(RayCaster(scene.surfaces.triangles_m, threads=t), pts.positions_m,
                                         pts.normals, scene.luminaires, surfaces=scene.surfaces)
            for t in (1, 2)
        ]  # fmt: skip
    finally:
        direct._POINTS_PER_BLOCK = old
    np.testing.assert_array_equal(runs[0].illuminance_lux, runs[1].illuminance_lux)
    np.testing.assert_allclose(runs[0].illuminance_lux, whole.illuminance_lux, rtol=1e-12, atol=0.0)
    assert runs[0].pairs == whole.pairs and runs[0].shadow_rays == whole.shadow_rays


def test_without_threadpoolctl_nothing_is_capped(monkeypatch):
    import solver.threads as threads

    monkeypatch.setattr(threads, "_threadpool_limits", None)
    with threads.limit_threads(1):
        r = calculate(office_floor(1), CalculationSettings(method="direct", threads=1))
    assert np.all(r.illuminance_lux > 0)
