"""The photon map's stages run beside each other on threads (kd-trees in the background while the
gather rays, radii and probes run; the cache and the direct light beside the photons): the numbers
stay the same, bit for bit, on 1, 2 and 3 threads, in every path that uses a background stage."""

from __future__ import annotations

import threading
from dataclasses import replace

import numpy as np
import pytest

from solver import scenes
from solver.materials import Material
from solver.photon_map import PhotonMapSettings, photon_map, surface_illuminance
from solver.scene import CalculationPoints, Scene, Surfaces
from solver.threads import in_background, in_block, map_blocks


def test_in_background_runs_beside_the_caller_and_hands_back_its_result_or_error():
    # one thread: at once, in the caller (so a 1-thread run keeps its order)
    here = threading.get_ident()
    assert in_background(lambda: (threading.get_ident(), in_block()), 1).result() == (here, False)
    # several: on the pool, as a piece of work (nested map_blocks run in it, inline)
    job = in_background(lambda: (threading.get_ident() != here, in_block(), map_blocks(lambda k: k * k, range(4), 2)), 2)
    # pieces handed to map_blocks meanwhile queue on the same pool and still come back in order
    assert map_blocks(lambda k: k + 1, range(9), 2) == list(range(1, 10))
    assert job.result() == (True, True, [0, 1, 4, 9])

    def bad():
        raise ValueError("background piece")

    for threads in (1, 2):
        failed = in_background(bad, threads)
        with pytest.raises(ValueError, match="background piece"):
            failed.result()


def _room():
    base = scenes.paper_room(0.5, grid_cells=8)
    pos = base.points.positions_m.copy()
    pos[: pos.shape[0] // 4, 2] = 0.8  # a quarter of the grid in mid-air (exact direct light, paper variant)
    return Scene(base.surfaces, CalculationPoints(pos, base.points.normals), base.luminaires[:9])


def _same(runs, *fields):
    for other in runs[1:]:
        for f in fields:
            np.testing.assert_array_equal(f(other), f(runs[0]))


@pytest.mark.parametrize("variant", ["global", "paper", "indirect"])
def test_variants_over_several_passes_are_the_same_on_1_2_and_3_threads(variant):
    """Three passes: pass 1's radius field (its tree built when pass 2 first needs it), the maps'
    trees in the background every pass; the paper variant's map of primary photons and its points'
    site; the indirect variant's exact direct light at the gather hits; surface values beside."""
    scene = _room()
    s = PhotonMapSettings(photons=30_000, photons_per_pass=10_000, gather_side=8, seed=11, variant=variant)
    floor = np.flatnonzero(scene.surfaces.object_id == scene.surfaces.object_names.index("floor"))
    cen = scene.surfaces.triangles_m[floor].astype(np.float64).mean(axis=1)
    surface = (cen, np.tile([0.0, 0.0, 1.0], (cen.shape[0], 1)), floor)
    runs = [photon_map(scene, replace(s, threads=t), surface_points=surface) for t in (1, 2, 3)]
    assert runs[0].passes == 3
    _same(runs, lambda r: r.illuminance_lux, lambda r: r.standard_error_lux, lambda r: r.direct_lux,
          lambda r: r.surface.illuminance_lux, lambda r: r.surface.standard_error_lux)  # fmt: skip
    assert np.all(runs[0].illuminance_lux > 0.0) and np.all(runs[0].surface.illuminance_lux > 0.0)
    for k, v in runs[0].averages.items():
        assert all(r.averages[k] == v for r in runs[1:])


def test_coloured_glossy_scene_and_surface_values_are_the_same_on_1_2_and_3_threads():
    """The emitter map (per channel) of a coloured, glossy scene, and `surface_illuminance` (no
    gathering, direct light from the map too: its sites are prepared while the trees are built)."""
    base = scenes.paper_room(0.5, grid_cells=6)
    mats = (Material("red", diffuse_reflectance=(0.7, 0.2, 0.1)),
            Material("glossy", diffuse_reflectance=0.3, specular_reflectance=0.4, roughness=0.3))  # fmt: skip
    mid = (base.surfaces.object_id % 2).astype(np.int64)
    surf = Surfaces(base.surfaces.triangles_m, None, base.surfaces.object_id, base.surfaces.object_names, mats, mid)
    scene = Scene(surf, base.points, base.luminaires[:9])
    s = PhotonMapSettings(photons=20_000, photons_per_pass=10_000, gather_side=8, seed=2)
    runs = [photon_map(scene, replace(s, threads=t)) for t in (1, 2, 3)]
    _same(runs, lambda r: r.illuminance_lux, lambda r: r.standard_error_lux)
    assert np.all(runs[0].illuminance_lux > 0.0)
    pts = scene.points
    vals = [surface_illuminance(scene, pts.positions_m, pts.normals, replace(s, threads=t), direct="map")
            for t in (1, 2, 3)]  # fmt: skip
    _same(vals, lambda r: r.illuminance_lux, lambda r: r.standard_error_lux)
