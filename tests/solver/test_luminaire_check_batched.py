"""The luminaire checks' batched ray work gives what checking one luminaire at a time gave.

`check_luminaires` traces the probes of all luminaires in a few Embree batches (the mounting probes
in one, the flux probes in pieces of luminaires sharing a distribution, on the caster's threads)
and draws the probe directions of a floor's copies of one table in one vectorised pass
(`TabulatedDistribution.sample_directions_each`). The reference below is the per-luminaire
check it replaced (one small `closest_hit` per luminaire and probe set, each luminaire's stream
drawn as before): the results must be identical (deterministic code on the same random streams),
on a scene with a luminaire in each situation and on an office floor with tabulated downlights.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from solver.buildings import office_floor
from solver.luminaire_check import (
    BLOCK_DISTANCE_M,
    BLOCKED_WARNING_FRACTION,
    NEAR_SPOT_M,
    MountedDistribution,
    _back_flux_lm,
    _enclosed_warnings,
    _fibonacci_sphere,
    _mean_direction,
    check_luminaires,
)
from solver.photometry import Isotropic, Lambertian, read_photometry
from solver.photometry.table import TabulatedDistribution
from solver.raytrace import RayCaster
from solver.scene import CalculationPoints, Luminaire, Scene
from solver.scenes import _surfaces_from_faces, box_faces, grid_points, rectangle

DATA = Path(__file__).resolve().parents[1] / "data" / "photometry"


# -- the per-luminaire reference (the check before its ray work was batched) --------------------

def _ref_nearest_surface(caster, surf, normals, centre, tol):
    d = _fibonacci_sphere(256)
    back = 4.0 * caster.epsilon_m + tol
    hits = caster.closest_hit(centre - back * d, d)
    near = hits.hit & (hits.distance_m <= 2.0 * back + tol)
    if not np.any(near):
        return None
    tri = hits.triangle[near]
    h = np.einsum("ij,ij->i", centre - surf.triangles_m[tri, 0].astype(np.float64), normals[tri])
    k = int(np.argmin(np.abs(h)))
    return None if abs(h[k]) > tol else (int(tri[k]), float(h[k]))


def _ref_probes(lum, rng):
    d = lum.to_world(lum.distribution.sample_directions(rng, 2048)[0])
    o = lum.position_m + lum.emission_shift_m + lum.opening_offsets(rng.random((d.shape[0], 3))) @ lum.rotation.T
    return o, d


def _ref_blocked(caster, surf, normals, lum, points, rng):
    o, d = _ref_probes(lum, rng)
    h = caster.closest_hit(o, d)
    near = np.flatnonzero(h.hit & (h.distance_m < BLOCK_DISTANCE_M))
    if near.size == 0 or points.shape[0] == 0:
        return []
    tri = h.triangle[near]
    side = normals[tri] * -np.sign(np.einsum("ij,ij->i", normals[tri], d[near]))[:, None]
    hit_at = o[near] + h.distance_m[near][:, None] * d[near]
    facing = np.einsum("ij,kj->ik", side, points) - np.einsum("ij,ij->i", side, hit_at)[:, None] > 0.0
    lost = facing.mean(axis=1) < 0.5
    frac = float(lost.sum()) / d.shape[0]
    if frac <= BLOCKED_WARNING_FRACTION:
        return []
    worst = surf.object_names[int(np.bincount(surf.object_id[tri[lost]]).argmax())]
    return [f"luminaire {lum.name!r}: {100 * frac:.0f} % of its flux is blocked within "
            f"{BLOCK_DISTANCE_M * 1e3:.0f} mm of its opening (buried in {worst!r}?)"]


def _ref_near_spot(caster, surf, lum, rng):
    o, d = _ref_probes(lum, rng)
    h = caster.closest_hit(o, d)
    near = h.hit & (h.distance_m < NEAR_SPOT_M)
    if not np.any(near):
        return 0.0, ""
    return float(near.mean()), surf.object_names[int(np.bincount(surf.object_id[h.triangle[near]]).argmax())]


def _reference(scene, caster, seed):
    surf, lums, normals = scene.surfaces, scene.luminaires, scene.surfaces.normals()
    rng = np.random.default_rng(seed)
    tol = max(min(1e-3, 1e-3 * caster.scale_m), 10.0 * caster.epsilon_m)
    front = 10.0 * caster.epsilon_m
    pts = scene.points.positions_m
    sample = pts if pts.shape[0] <= 256 else pts[rng.choice(pts.shape[0], 256, replace=False)]
    streams = np.random.SeedSequence(seed).spawn(len(lums))
    out, warnings, mounted, spots = [], [], [], []
    for k, lum in enumerate(lums):
        rng_k, shift = np.random.default_rng(streams[k]), np.zeros(3)
        mount = _ref_nearest_surface(caster, surf, normals, lum.position_m, tol)
        mounted_on = None
        if mount is not None:
            tri, h = mount
            n = normals[tri]
            m = _mean_direction(lum, rng_k)
            side = np.sign(m @ n) if abs(m @ n) >= 0.1 else 0.0
            if side == 0.0 and pts.shape[0]:
                side = np.sign(np.sum(np.sign((pts - lum.position_m) @ n)))
            if side == 0.0:
                side = np.sign((caster.origin_m - lum.position_m) @ n) or 1.0
            u, ahead = side * n, side * h
            obj = surf.object_names[surf.object_id[tri]]
            if ahead < front:
                shift = (front - ahead) * u
            if ahead < -2.0 * caster.epsilon_m:
                warnings.append(f"luminaire {lum.name!r} is {-ahead * 1e3:.2f} mm behind {obj!r}: "
                                "treated as mounted on its room side")
            mounted_on = (obj, float(ahead))
            room_local = lum.to_local(u[None, :])[0]
            back, dist = _back_flux_lm(lum.distribution, room_local), lum.distribution
            if back > 1e-9 * float(dist.flux_lm):
                rho = float(surf.reflectance[tri])
                dist = MountedDistribution(dist, room_local, rho, back)
                warnings.append(f"luminaire {lum.name!r} sits on {obj!r}: "
                                f"{100 * back / float(lum.distribution.flux_lm):.0f} % of its flux goes into it "
                                f"and is reflected there at once (rho {rho:.2f})")
            lum = dataclasses.replace(lum, distribution=dist)
        placed = dataclasses.replace(lum, emission_shift_m=shift)
        warnings.extend(_ref_blocked(caster, surf, normals, placed, sample, rng_k))
        spots.append((0.0, "") if mount is not None else _ref_near_spot(caster, surf, placed, rng_k))
        out.append(placed)
        mounted.append(mounted_on)
    warnings.extend(_enclosed_warnings(caster, scene, out, rng))
    return out, warnings, mounted, spots


# -- scenes --------------------------------------------------------------------------------------

def _situations() -> Scene:
    """A 4 x 4 x 3 m room (its east wall a closed 20 cm slab), a panel at 2.2 m, and a luminaire in
    each situation: mounted (isotropic, in the ceiling plane), 0.1 mm behind the ceiling, buried
    3 mm above it, enclosed in the wall slab, free, 1 cm below the ceiling (a near spot), 1 cm
    above the panel (with an opening), a rotated wall washer on a wall, a second mounted lamp."""
    faces = {k: v for k, v in box_faces((4.0, 4.0, 3.0), 0.5).items() if k != "wall_x1"}
    slab = box_faces((0.2, 4.0, 3.0), inward=False)
    faces["Wall East"] = np.concatenate([w + np.array([4.0, 0.0, 0.0], np.float32) for w in slab.values()])
    faces["panel"] = rectangle([0.5, 0.5, 2.2], [1.0, 0, 0], [0, 1.0, 0])
    pos, nrm = grid_points((0, 4), (0, 4), 0.0, 8, 8)
    pts = CalculationPoints(pos, nrm, np.zeros(len(pos), np.int32), ("floor",))
    iso, lam = Isotropic.from_flux(1000.0), Lambertian.from_flux(1000.0)
    to_wall = np.array([[0, 0, 1], [0, 1, 0], [-1, 0, 0]], float)
    lums = (Luminaire("mounted", (2.0, 2.0, 3.0), iso), Luminaire("behind", (1.0, 3.0, 3.0001), lam),
            Luminaire("buried", (3.0, 1.0, 3.003), lam), Luminaire("enclosed", (4.05, 2.0, 1.5), iso),
            Luminaire("free", (2.0, 2.0, 1.5), iso), Luminaire("near", (1.0, 1.0, 2.99), iso),
            Luminaire("above panel", (1.0, 1.0, 2.21), lam, opening_m=(0.3, 0.3, 0.0)),
            Luminaire("wall washer", (0.0, 2.0, 2.0), lam, rotation=to_wall, opening_m=(0.2, 0.1, 0.0)),
            Luminaire("mounted 2", (3.0, 3.0, 3.0), iso))
    return Scene(_surfaces_from_faces(faces, 0.5), pts, lums)


def _floor_situations() -> Scene:
    """A 4-room office floor (one shared IES downlight object): per room one downlight in the
    ceiling plane, one 3 mm above it (buried), one turned up 3 cm below it (a near spot), one as
    built; every third with a 20 cm opening (other probe groups)."""
    scene = office_floor(4)
    up = np.diag([1.0, -1.0, -1.0])
    lums = []
    for k, lum in enumerate(scene.luminaires):
        p = lum.position_m.copy()
        p[2] = {0: 3.0, 1: 3.003, 2: 2.97}.get(k % 4, p[2])
        lums.append(dataclasses.replace(lum, position_m=p, rotation=up if k % 4 == 2 else lum.rotation,
                                        opening_m=(0.2, 0.2, 0.0) if k % 3 == 0 else lum.opening_m))
    return Scene(scene.surfaces, scene.points, tuple(lums))


def _assert_same(check, ref):
    out, warnings, mounted, spots = ref
    assert check.warnings == warnings
    assert check.mounted_on == mounted
    assert check.near_spot == spots
    for a, b in zip(check.luminaires, out, strict=True):
        assert a.name == b.name and np.array_equal(a.emission_shift_m, b.emission_shift_m)
        assert type(a.distribution) is type(b.distribution)
        if isinstance(a.distribution, MountedDistribution):
            assert (a.distribution.rho, a.distribution.back_flux_lm) == (b.distribution.rho, b.distribution.back_flux_lm)
            assert np.array_equal(a.distribution.room, b.distribution.room)


@pytest.mark.parametrize("make", [_situations, _floor_situations])
@pytest.mark.parametrize("seed", [0, 7])
def test_batched_checks_equal_the_per_luminaire_reference_on_any_thread_count(make, seed):
    scene = make()
    ref = _reference(scene, RayCaster(scene.surfaces.triangles_m, threads=1), seed)
    for threads in (1, 2):
        _assert_same(check_luminaires(scene, RayCaster(scene.surfaces.triangles_m, threads=threads), seed), ref)
    # every situation is there: the test compares warnings and spots that exist
    found = " ".join(ref[1])
    if make is _situations:
        for text in ("'mounted' sits on", "'behind' is 0.10 mm behind", "'buried':", "'enclosed' is inside"):
            assert text in found, ref[1]
        assert ref[3][5][0] > 0.3 and ref[3][6][0] > 0.9  # near the ceiling, above the panel
    else:
        assert "blocked within 5 mm" in found and any(frac > 0.9 for frac, _ in ref[3])
        assert sum(m is not None for m in ref[2]) == 4


def _type_b_table() -> TabulatedDistribution:
    rng = np.random.default_rng(4)
    h, v = np.linspace(-90.0, 90.0, 13), np.linspace(-90.0, 90.0, 19)
    return TabulatedDistribution.type_b(h, v, rng.uniform(5.0, 500.0, (h.size, v.size)))


@pytest.mark.parametrize("table", ["paper_room", "batwing_2002.ies", "type_b"])
@pytest.mark.parametrize("n", [1, 2048])
def test_sample_directions_each_is_sample_directions_per_stream(table, n):
    if table == "type_b":
        dist = _type_b_table()
    elif table == "paper_room":
        dist = office_floor(1).luminaires[0].distribution
    else:
        dist = read_photometry(DATA / table).distribution
    assert isinstance(dist, TabulatedDistribution)
    for short in (False, True):
        if short:  # a first round too small for every stream: each goes on as sample_directions does
            dist._batch_size = lambda need: max(1, need // 2)
        try:
            seeds = np.random.SeedSequence(11).spawn(9)
            ref = [dist.sample_directions(np.random.default_rng(s), n) for s in seeds]
            rngs = [np.random.default_rng(s) for s in seeds]
            d, pdf = dist.sample_directions_each(rngs, n)
            # each stream is left where sample_directions leaves it
            after = [np.random.default_rng(s) for s in seeds]
            for rng in after:
                dist.sample_directions(rng, n)
        finally:
            dist.__dict__.pop("_batch_size", None)
        assert np.array_equal(d, np.concatenate([r[0] for r in ref]))
        assert np.array_equal(pdf, np.concatenate([r[1] for r in ref]))
        assert [rng.random() for rng in rngs] == [rng.random() for rng in after]


def test_per_row_mode_is_bincount_argmax_per_row():
    """The object a luminaire's probes hit most (ties: the smallest index, as np.bincount().argmax())."""
    from solver.luminaire_check import _per_row_mode

    rng = np.random.default_rng(1)
    for _ in range(300):
        n_rows, n_values, m = int(rng.integers(1, 6)), int(rng.integers(1, 5)), int(rng.integers(0, 30))
        rows, values = rng.integers(0, n_rows, m), rng.integers(0, n_values, m)
        ref = [np.bincount(values[rows == i]).argmax() if np.any(rows == i) else 0 for i in range(n_rows)]
        assert _per_row_mode(rows, values, n_rows, n_values).tolist() == ref
