"""Luminaires on, just behind or inside geometry: where their light goes, and a warning when it cannot.

A recessed luminaire is placed in the ceiling plane (z = 3.0 in a 3 m room); a snapped one may end
up a hair behind it. The ray caster's surfaces are two-sided and Embree has tnear = 0, so a photon
emitted from exactly on a surface hits it at t ~ 0 from the wrong side (a downlight's photons then
reflect up, out of the room: -17 % on the floor) or slips through it, and a shadow ray to a
luminaire 0.1 mm behind the ceiling is blocked (0 lx). Physically the luminaire emits into the room
its opening faces, as it does 1 cm lower. So, per luminaire (`check_luminaires`):

* Mounting. A surface within `mount_tolerance_m` (1 mm, at most 1e-3 of the scene's size, at least
  10 ray offsets) of the luminaire's centre is the surface it is mounted on. The room side is the
  side its flux goes to (the flux-weighted mean emitted direction; a downlight: below a ceiling);
  for a distribution without a side (an isotropic lamp) the side most calculation points are on
  (else the side of the scene's centre). The luminaire gets `emission_shift_m`: photon origins and
  direct-light shadow-ray ends start `_FRONT_OFFSETS` ray offsets (80 um in a 4 m room) in front of
  that surface, on the room side. Intensities, distances and directions keep the photometric
  centre (the shift changes no inverse-square term by more than ~(80 um / R)). Light emitted
  towards the mounting surface (an isotropic lamp's upper half) then hits it at once from the room
  side and is reflected into the room, as from a lamp just below the ceiling. Why here and not a
  tolerance on hit distances in the estimators: it is one geometric fact about the luminaire, the
  same for the tracer's emission and the direct light's shadow rays, and every hit after the
  emission stays exact.
* Light sent into the mounting surface. An isotropic lamp on a ceiling sends half its flux into
  it; from 1 cm below, that half lights a spot of ~1 cm around the lamp, which reflects rho of it
  diffusely into the room. In the limit of distance 0 the spot is a point: a Lambertian emitter at
  the luminaire facing the room with rho x that flux (the rest is absorbed). The mounted luminaire
  gets that distribution (`MountedDistribution`: its own intensity on the room side plus
  rho Phi_back cos / pi), so direct light, photons and both estimators see no singular hot spot
  (final gathering cannot sample a spot of ~1 cm seen from 3 m: the photon map read 22 % low with
  the lamp 1 cm below the ceiling). The light reflected there is counted as direct light.
* Warnings (the luminaire named; plain strings for the run's stats and the exporter's list):
  - half-mounted: "luminaire 'X' sits on 'Ceiling': 50 % of its flux goes into it and is reflected
    there at once (rho 0.50)";
  - moved through a surface: "luminaire 'X' is 0.10 mm behind 'Ceiling': treated as mounted on its
    room side";
  - blocked at once: "luminaire 'X': 37 % of its flux is blocked within 5 mm of its opening (buried
    in 'Wall'?)" (probe rays drawn from its distribution, from the shifted origin; only hits on a
    side of a surface that faces away from most calculation points count: light meeting the
    mounting surface, or a ceiling 1 cm above a lamp, from the room side is reflected into the room);
  - enclosed: the luminaire is inside a closed object (odd number of crossings of that object along
    nearly every probe direction) that holds fewer than half of the calculation points: "luminaire
    'X' is inside the closed object 'Wall' (5.0 cm from its surface): its light cannot reach the
    calculation points".

The ray work is batched (issue 15: it was 3 small Embree calls and 2 sampling calls per
luminaire, ~0.2 s of GIL-bound work on a 64-luminaire floor): one call finds every luminaire's
mounting surface; the flux probes are drawn and traced in pieces of up to 16 luminaires that
share a distribution object (a floor's copies of one downlight: one vectorised sampling pass,
`sample_directions_each` where the distribution has it), on the caster's threads; the counts are
split by luminaire with bincounts. Each luminaire keeps its own random stream (from the seed and
its index), drawn in the same order as one luminaire at a time: the same results as that, whatever
the thread count (tests/solver/test_luminaire_check_batched.py).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from .point_check import crossing_parity
from .raytrace import Hits, RayCaster
from .scene import Luminaire, Scene
from .threads import map_blocks

#: the mounting tolerance's upper bound, metres (1 mm: a snapped luminaire is far closer)
MOUNT_TOLERANCE_M = 1e-3
#: the shifted emission point lies this many ray offsets (`RayCaster.epsilon_m`) in front of the
#: mounting surface: 10 x the self-intersection offset, so no emitted ray starts inside it
_FRONT_OFFSETS = 10.0
#: light whose first hit is this close to the opening, on a side facing away from the calculation
#: points, is "blocked" (a luminaire a few mm behind a surface, inside a thin panel)
BLOCK_DISTANCE_M = 5e-3
#: "blocked" is reported above this fraction of the flux
BLOCKED_WARNING_FRACTION = 0.01
#: a luminaire near (not on) a surface lights a bright spot there: light landing this close to it
NEAR_SPOT_M = 0.1
#: ... is worth a warning for the photon map above this fraction of the flux
NEAR_SPOT_WARNING_FRACTION = 0.05
_PROBES_MOUNT = 256  # Fibonacci directions that find the nearest surface
_PROBES_FLUX = 2048  # directions drawn from the distribution (flux fractions to ~1 %)
_PROBES_PARITY = 24  # directions of the inside-a-closed-object test
#: luminaires whose probes one piece of work draws and traces (up to 16 x 4,096 rays)
_LUMINAIRES_PER_PIECE = 16
#: luminaires whose mounting probes one Embree call traces (1,024 x 256 rays: ~40 MB of arrays)
_MOUNT_CHUNK = 1024


class MountedDistribution:
    """A distribution on a surface: its own intensity on the room side (local unit `room`), plus the
    light it sends into the surface, reflected there at once: rho Phi_back cos(l, room) / pi.

    Sampling folds the base's samples onto the room side (mirror in the surface's plane): the
    density is p(d) + p(mirror(d)), exact and positive wherever the intensity is.
    """

    def __init__(self, base, room_local: np.ndarray, rho: float, back_flux_lm: float):
        self.base, self.room, self.rho, self.back_flux_lm = base, np.asarray(room_local, np.float64), float(rho), float(back_flux_lm)
        self.flux_lm = float(base.flux_lm) - self.back_flux_lm + self.rho * self.back_flux_lm

    def _mirror(self, d):
        return d - 2.0 * (d @ self.room)[:, None] * self.room

    def intensity_cd(self, directions_local):
        d = np.asarray(directions_local, np.float64)
        c = d @ self.room
        own = np.where(c > 0.0, self.base.intensity_cd(d), 0.0)
        return own + self.rho * self.back_flux_lm / np.pi * np.maximum(c, 0.0)

    def pdf_per_sr(self, directions_local):
        d = np.asarray(directions_local, np.float64)
        p = self.base.pdf_per_sr(d) + self.base.pdf_per_sr(self._mirror(d))
        return np.where(d @ self.room > 0.0, p, 0.0)

    def _folded(self, d, _pdf):
        d = np.where((d @ self.room)[:, None] < 0.0, self._mirror(d), d)
        return d, self.base.pdf_per_sr(d) + self.base.pdf_per_sr(self._mirror(d))

    def sample_directions(self, rng, n):
        return self._folded(*self.base.sample_directions(rng, n))

    def sample_directions_stratified(self, rng, n):
        sampler = getattr(self.base, "sample_directions_stratified", self.base.sample_directions)
        return self._folded(*sampler(rng, n))

    def to_arrays(self):
        return self.base.to_arrays()  # the package stores the luminaire as exported


def _back_flux_lm(dist, room_local: np.ndarray) -> float:
    """Flux of `dist` into the half-space opposite `room_local` (Gauss-Legendre x uniform azimuth)."""
    x, w = np.polynomial.legendre.leggauss(128)
    cos_t, w = 0.5 * (x + 1.0), 0.5 * w  # cos of the angle to -room, in (0, 1)
    phi = (np.arange(256) + 0.5) * (2.0 * np.pi / 256)
    e1 = np.cross(room_local, [1.0, 0.0, 0.0] if abs(room_local[0]) < 0.9 else [0.0, 1.0, 0.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(room_local, e1)
    ct, ph = np.meshgrid(cos_t, phi, indexing="ij")
    st = np.sqrt(1.0 - ct * ct)
    d = (-ct[..., None] * room_local + st[..., None] * (np.cos(ph)[..., None] * e1 + np.sin(ph)[..., None] * e2))
    i = dist.intensity_cd(d.reshape(-1, 3)).reshape(ct.shape)
    return float(np.einsum("i,ij->", w, i) * (2.0 * np.pi / 256))


@dataclass(frozen=True)
class LuminaireCheck:
    #: the luminaires with `emission_shift_m` set where they sit on a surface
    luminaires: tuple[Luminaire, ...]
    #: one line per problem, naming the luminaire
    warnings: list[str]
    #: per luminaire: None, or (object name, signed distance to it on the room side, m)
    mounted_on: list
    #: per luminaire: (fraction of its flux whose first hit lies within NEAR_SPOT_M, the object hit
    #: most), for luminaires not mounted; see `near_spot_warnings`
    near_spot: list = dataclasses.field(default_factory=list)


def _fibonacci_sphere(n: int) -> np.ndarray:
    k = np.arange(n) + 0.5
    z = 1.0 - 2.0 * k / n
    phi = np.pi * (1.0 + 5.0**0.5) * k
    s = np.sqrt(1.0 - z * z)
    return np.stack([s * np.cos(phi), s * np.sin(phi), z], axis=1)


def _mean_direction(lum: Luminaire, rng: np.random.Generator) -> np.ndarray:
    """The flux-weighted mean emitted direction (world): the side a luminaire's light goes to."""
    d, pdf = lum.distribution.sample_directions(rng, 4096)
    with np.errstate(divide="ignore", invalid="ignore"):
        w = np.where(pdf > 0, lum.distribution.intensity_cd(d) / pdf, 0.0)
    if w.sum() <= 0:
        return np.zeros(3)
    return lum.to_world((w[:, None] * d).sum(axis=0)[None, :] / w.sum())[0]


def _normals_of(surf, tri: np.ndarray) -> np.ndarray:
    """(N, 3) unit normals of triangles `tri`: `Surfaces.normals()` for those rows only (the
    checks need the few triangles their probes hit, not all of a floor's)."""
    t = surf.triangles_m[tri].astype(np.float64)
    n = np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0])
    length = np.linalg.norm(n, axis=1, keepdims=True)
    return n / np.where(length > 0.0, length, 1.0)


def _per_row_mode(rows: np.ndarray, values: np.ndarray, n_rows: int, n_values: int) -> np.ndarray:
    """(n_rows,) per row the most frequent value (the smallest of a tie: `np.bincount().argmax()`
    per row); rows without a value get 0. Memory by the pairs given, not rows x values (a scene
    of thousands of objects)."""
    pairs, count = np.unique(np.asarray(rows, np.int64) * n_values + values, return_counts=True)
    row, value = pairs // n_values, pairs % n_values
    order = np.lexsort((value, -count, row))  # by row, the most frequent first, then the smallest
    first = order[np.r_[True, row[order][1:] != row[order][:-1]]] if order.size else order
    out = np.zeros(n_rows, np.int64)
    out[row[first]] = value[first]
    return out


def _nearest_surfaces(caster: RayCaster, surf, centres: np.ndarray, tol: float):
    """Per centre (L, 3): (triangle, signed distance along its normal) of the nearest surface
    within tol, else None. One batch of L x _PROBES_MOUNT rays (Fibonacci directions), in chunks
    of _MOUNT_CHUNK centres (memory)."""
    if centres.shape[0] > _MOUNT_CHUNK:
        return [m for a in range(0, centres.shape[0], _MOUNT_CHUNK)
                for m in _nearest_surfaces(caster, surf, centres[a : a + _MOUNT_CHUNK], tol)]
    d = _fibonacci_sphere(_PROBES_MOUNT)
    n_l, n_d = centres.shape[0], d.shape[0]
    back = 4.0 * caster.epsilon_m + tol  # start behind the centre: a plane through it is found too
    hits = caster.closest_hit((centres[:, None, :] - back * d[None, :, :]).reshape(-1, 3), np.tile(d, (n_l, 1)))
    near = np.flatnonzero(hits.hit & (hits.distance_m <= 2.0 * back + tol))
    tri = hits.triangle[near]
    anchor = surf.triangles_m[tri, 0].astype(np.float64)
    h = np.einsum("ij,ij->i", centres[near // n_d] - anchor, _normals_of(surf, tri))
    abs_h = np.full(n_l * n_d, np.inf)
    abs_h[near] = np.abs(h)
    abs_h = abs_h.reshape(n_l, n_d)
    k = np.argmin(abs_h, axis=1)  # the first of equal distances, as in probe order
    h_all = np.zeros(n_l * n_d)
    h_all[near] = h
    out = []
    for i in range(n_l):
        j = i * n_d + int(k[i])
        out.append((int(hits.triangle[j]), float(h_all[j])) if abs_h[i, k[i]] <= tol else None)
    return out


def _probe_groups(lums) -> list[list[int]]:
    """Luminaires that share their distribution object, opening and orientation (a floor's copies
    of one downlight): one sampling pass and one set of array operations draws their probes."""
    groups: dict = {}
    for k, lum in enumerate(lums):
        key = (id(lum.distribution), lum.opening_m.tobytes(), lum.opening_shape, lum.rotation.tobytes())
        groups.setdefault(key, []).append(k)
    return list(groups.values())


def _probe_rays(lums, rngs):
    """(origins, directions) of _PROBES_FLUX rays a luminaire, luminaire after luminaire, for
    luminaires of one `_probe_groups` group: drawn from the distribution with each luminaire's own
    stream (its `sample_directions`, then uniforms over its opening), from around its emission
    origin (its photometric centre when not mounted: the shift is zero)."""
    first, n = lums[0], _PROBES_FLUX
    each = getattr(first.distribution, "sample_directions_each", None)
    if each is not None:  # the same directions as one call per stream
        d_local = each(rngs, n)[0]
    else:
        d_local = np.concatenate([first.distribution.sample_directions(rng, n)[0] for rng in rngs])
    u = np.concatenate([rng.random((n, 3)) for rng in rngs])
    base = np.repeat(np.array([lum.position_m + lum.emission_shift_m for lum in lums]), n, axis=0)
    return base + first.opening_offsets(u) @ first.rotation.T, first.to_world(d_local)


def check_luminaires(scene: Scene, caster: RayCaster | None = None, seed: int = 0) -> LuminaireCheck:
    """Mount luminaires that sit on (or within 1 mm behind) a surface; warn about buried ones.

    The ray work is batched (one Embree call finds every luminaire's mounting surface; the flux
    probes are drawn and traced in pieces of up to _LUMINAIRES_PER_PIECE luminaires, see the
    module docstring); per luminaire only its mounting (no rays) and its warnings' text."""
    surf = scene.surfaces
    lums = tuple(scene.luminaires)
    if not lums or surf.count == 0:
        return LuminaireCheck(lums, [], [None] * len(lums), [(0.0, "")] * len(lums))
    caster = caster or RayCaster(surf.triangles_m)
    rng = np.random.default_rng(seed)
    tol = max(min(MOUNT_TOLERANCE_M, 1e-3 * caster.scale_m), 10.0 * caster.epsilon_m)
    front = _FRONT_OFFSETS * caster.epsilon_m
    pts = scene.points.positions_m
    sample = pts if pts.shape[0] <= 256 else pts[rng.choice(pts.shape[0], 256, replace=False)]
    names = surf.object_names
    # one random stream per luminaire (from the seed and its index): the same probes whatever the
    # thread count and however the rays are batched
    rngs = [np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(len(lums))]
    mounts = _nearest_surfaces(caster, surf, np.array([lum.position_m for lum in lums]), tol)
    back_flux: dict = {}  # (distribution, room side) -> flux into the surface: equal luminaires share it
    out, found, mounted = [], [], []
    for lum, rng_k, mount in zip(lums, rngs, mounts, strict=True):
        notes: list[str] = []
        shift = np.zeros(3)
        mounted_on = None
        if mount is not None:
            tri, h = mount
            n = _normals_of(surf, np.array([tri]))[0]
            m = _mean_direction(lum, rng_k)
            side = np.sign(m @ n) if abs(m @ n) >= 0.1 else 0.0
            if side == 0.0 and pts.shape[0]:
                side = np.sign(np.sum(np.sign((pts - lum.position_m) @ n)))
            if side == 0.0:
                side = np.sign((caster.origin_m - lum.position_m) @ n) or 1.0
            u = side * n  # towards the room
            ahead = side * h  # the centre's distance in front of the surface (< 0: behind it)
            obj = names[surf.object_id[tri]]
            if ahead < front:
                shift = (front - ahead) * u
            if ahead < -2.0 * caster.epsilon_m:
                notes.append(
                    f"luminaire {lum.name!r} is {-ahead * 1e3:.2f} mm behind {obj!r}: treated as mounted on its room side"
                )
            mounted_on = (obj, float(ahead))
            room_local = lum.to_local(u[None, :])[0]
            key = (id(lum.distribution), room_local.tobytes())
            if key not in back_flux:
                back_flux[key] = _back_flux_lm(lum.distribution, room_local)
            back = back_flux[key]
            dist = lum.distribution
            if back > 1e-9 * float(dist.flux_lm):
                rho = float(surf.reflectance[tri])
                dist = MountedDistribution(dist, room_local, rho, back)
                notes.append(
                    f"luminaire {lum.name!r} sits on {obj!r}: {100 * back / float(lum.distribution.flux_lm):.0f} % "
                    f"of its flux goes into it and is reflected there at once (rho {rho:.2f})"
                )
            lum = dataclasses.replace(lum, distribution=dist, emission_shift_m=shift)
        elif np.any(lum.emission_shift_m != 0.0):  # a shift from an earlier check: not on a surface now
            lum = dataclasses.replace(lum, emission_shift_m=shift)
        out.append(lum)  # (a replace re-validates the luminaire: ~0.2 ms each, serial, for nothing)
        found.append(notes)
        mounted.append(mounted_on)
    # every luminaire's probes, drawn in the order of its stream (the blocked-light probes, then,
    # not mounted, the near-spot probes) and traced: pieces of up to _LUMINAIRES_PER_PIECE
    # luminaires of one `_probe_groups` group, on the caster's threads (large NumPy arrays and
    # Embree batches: GIL-free); the same probes whatever the thread count
    pieces = [group[a : a + _LUMINAIRES_PER_PIECE] for group in _probe_groups(out)
              for a in range(0, len(group), _LUMINAIRES_PER_PIECE)]

    def trace(idx):
        """(luminaire, triangle) of the probes whose light is lost at once (blocked), and of
        the near-spot probes' hits within NEAR_SPOT_M, for the luminaires idx of one piece."""
        o, d = _probe_rays([out[k] for k in idx], [rngs[k] for k in idx])
        h = caster.closest_hit(o, d)
        lost = _lost_light(surf, sample, o, d, h)
        owner = np.repeat(np.asarray(idx, np.int64), _PROBES_FLUX)
        blocked = (owner[lost], h.triangle[lost])
        free = [k for k in idx if mounts[k] is None]
        if not free:
            return blocked, (owner[:0], h.triangle[:0])
        o, d = _probe_rays([out[k] for k in free], [rngs[k] for k in free])
        h = caster.closest_hit(o, d)
        near = h.hit & (h.distance_m < NEAR_SPOT_M)
        return blocked, (np.repeat(np.asarray(free, np.int64), _PROBES_FLUX)[near], h.triangle[near])

    traced = map_blocks(trace, pieces, caster.threads)
    lost_frac, lost_obj = _fractions(surf, len(out), *(np.concatenate([t[0][i] for t in traced]) for i in (0, 1)))
    spot_frac, spot_obj = _fractions(surf, len(out), *(np.concatenate([t[1][i] for t in traced]) for i in (0, 1)))
    blocked_notes = [
        [f"luminaire {out[k].name!r}: {100 * lost_frac[k]:.0f} % of its flux is blocked within "
         f"{BLOCK_DISTANCE_M * 1e3:.0f} mm of its opening (buried in {names[lost_obj[k]]!r}?)"]
        if lost_frac[k] > BLOCKED_WARNING_FRACTION else [] for k in range(len(out))
    ]
    near = [(float(spot_frac[k]), names[spot_obj[k]]) if mounts[k] is None and spot_frac[k] > 0.0 else (0.0, "")
            for k in range(len(out))]
    warnings = [w for k in range(len(out)) for w in found[k] + blocked_notes[k]]
    warnings.extend(_enclosed_warnings(caster, scene, out, rng))
    return LuminaireCheck(tuple(out), warnings, mounted, near)


def _fractions(surf, n_lums: int, owner, triangle) -> tuple[np.ndarray, np.ndarray]:
    """Per luminaire: the fraction of its _PROBES_FLUX probes among (owner, triangle) (probe
    hits of one kind, each with its luminaire), and the object they hit most (the smallest index
    of a tie; 0 where none)."""
    count = np.bincount(owner, minlength=n_lums)
    return count / _PROBES_FLUX, _per_row_mode(owner, surf.object_id[triangle], n_lums, len(surf.object_names))


def near_spot_warnings(check: LuminaireCheck) -> list[str]:
    """Warnings for the photon map: a lamp a few cm from a surface (not mounted on it) puts much of
    its flux into a spot of a few cm there. Final gathering from points metres away rarely samples
    that spot (a gather ray hits a 10 cm disc 3 m away with probability ~1e-3), so the reflected
    light it sends is a heavy-tailed estimate: measured, an isotropic lamp 1 cm below a ceiling gave
    a floor mean with 18 % standard error (5 cm: 3.6 %, 10 cm: 1.6 %, 30 cm: 0.4 %; local estimation 0.3 % at
    every height, its collisions in the spot are summed exactly)."""
    out = []
    for lum, (frac, obj) in zip(check.luminaires, check.near_spot, strict=True):
        if frac > NEAR_SPOT_WARNING_FRACTION:
            out.append(
                f"luminaire {lum.name!r}: {100 * frac:.0f} % of its flux lands within "
                f"{NEAR_SPOT_M * 100:.0f} cm of it on {obj!r}; the photon map samples that bright spot "
                "poorly (large, uneven standard error): use local estimation, or mount the luminaire on the surface"
            )
    return out


def _lost_light(surf, points, o, d, hits: Hits) -> np.ndarray:
    """(N,) bool: probe ray o + t d (drawn from a luminaire's distribution) has its first hit
    within BLOCK_DISTANCE_M of the opening on a side of a surface that faces away from the
    calculation points `points` (light sent there cannot reach them).

    Light that meets a surface at once on the side facing the points (the mounting surface from the
    room side, a ceiling 1 cm above a lamp) is reflected towards them: not counted."""
    lost = np.zeros(o.shape[0], bool)
    near = np.flatnonzero(hits.hit & (hits.distance_m < BLOCK_DISTANCE_M))
    if points.shape[0] == 0:
        return lost
    step = max(1, (1 << 21) // points.shape[0])  # hits per chunk: a (step, points) table of ~16 MB
    for a in range(0, near.size, step):
        sel = near[a : a + step]
        nrm = _normals_of(surf, hits.triangle[sel])
        side = nrm * -np.sign(np.einsum("ij,ij->i", nrm, d[sel]))[:, None]  # towards the lamp
        hit_at = o[sel] + hits.distance_m[sel][:, None] * d[sel]
        facing = np.einsum("ij,kj->ik", side, points) - np.einsum("ij,ij->i", side, hit_at)[:, None] > 0.0
        lost[sel] = facing.mean(axis=1) < 0.5
    return lost


def _enclosed_warnings(caster, scene: Scene, lums, rng) -> list[str]:
    """Luminaires inside a closed object that holds fewer than half of the calculation points."""
    surf = scene.surfaces
    n_obj = len(surf.object_names)
    dirs = _fibonacci_sphere(_PROBES_PARITY)
    dirs = dirs @ np.linalg.qr(rng.normal(size=(3, 3)))[0]  # no direction along an axis (grazing a box)
    centres = np.array([lum.position_m + lum.emission_shift_m for lum in lums])
    k = centres.shape[0]
    odd = crossing_parity(caster, surf.object_id, np.repeat(centres, len(dirs), axis=0),
                           np.tile(dirs, (k, 1)), n_obj).reshape(k, len(dirs), n_obj)
    inside = odd.mean(axis=1) >= 0.9  # (L, O); a closed mesh gives odd parity along every ray
    if not np.any(inside):
        return []
    pts = scene.points.positions_m
    if pts.shape[0] > 64:
        pts = pts[rng.choice(pts.shape[0], 64, replace=False)]
    pdirs = dirs[:6]
    podd = crossing_parity(caster, surf.object_id, np.repeat(pts, len(pdirs), axis=0),
                            np.tile(pdirs, (pts.shape[0], 1)), n_obj).reshape(pts.shape[0], len(pdirs), n_obj)
    points_inside = (podd.mean(axis=1) > 0.5).mean(axis=0) if pts.shape[0] else np.zeros(n_obj)  # (O,)
    enclosed = inside & (points_inside < 0.5)[None, :]  # (L, O)
    which = np.flatnonzero(enclosed.any(axis=1))
    if which.size == 0:
        return []
    # the distance to the enclosing object's nearest face, to ~1 % (7 degree gaps): one batch
    fine = _fibonacci_sphere(_PROBES_MOUNT)
    h = caster.closest_hit(np.repeat(centres[which], len(fine), axis=0), np.tile(fine, (which.size, 1)))
    tri = h.triangle.reshape(which.size, len(fine))
    t = h.distance_m.reshape(which.size, len(fine))
    hit_obj = np.where(tri >= 0, surf.object_id[np.maximum(tri, 0)], -1)
    out = []
    for row, i in enumerate(which):
        for obj in np.flatnonzero(enclosed[i]):
            on_obj = hit_obj[row] == obj
            dist = float(t[row][on_obj].min()) if np.any(on_obj) else float("nan")
            out.append(f"luminaire {lums[i].name!r} is inside the closed object {surf.object_names[obj]!r} "
                       f"({100 * dist:.1f} cm from its surface): its light cannot reach the calculation points")
    return out
