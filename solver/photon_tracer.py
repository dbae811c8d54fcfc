"""Photon tracing: emission by the intensity distributions, scattering by the materials, Russian roulette.

Shared by the two multiple-reflection methods (local estimations, photon maps).

* Emission: photons are shared among luminaires in proportion to their flux; a
  luminaire's directions are drawn from its intensity distribution
  (importance sampling), origins uniformly over its luminous opening. Each
  photon carries flux  w = scale * I(l) / (pdf(l) * n_l)  lm, which is
  Phi_l / n_l for an exact sampler.
* Materials (`materials.py`): at a hit the photon leaves by one lobe (diffuse
  reflection, mirror or glossy reflection, straight through a clear pane, diffuse
  transmission to the far side), chosen in proportion to the share of its flux the
  lobe takes. In a coloured scene a photon carries its flux per channel (R, G, B; a
  white source: equal channels) and w is their luminance (Rec. 709); the shares and
  the albedo are luminance-weighted and the channels are rescaled after the choice so
  that each stays unbiased. Below, rho is that albedo. A grey Lambertian scene takes
  the old path (no lobe choice, the same random numbers).
* Transport (the paper's Markov chain): at every hit the collision is recorded,
  then the photon leaves (a cosine-distributed direction on the side it arrived
  from, for diffuse reflection) carrying rho w (absorption weighting) while that stays above
  `weight_floor` times its emitted weight; below the floor Russian roulette
  decides: it survives with probability rho w / floor and then carries the
  floor. Unbiased, and there is no bounce cap: at rho = 0.9 a chain has on
  average 10 + ln(floor) / ln(rho) collisions and some have 100+.
  `weight_floor = 1` is pure roulette with survival rho (the paper's chain).
  Why a floor below 1: with pure roulette the number of collisions of a chain
  is geometric, and that fluctuation of the total reflected flux moves every
  point's estimate together (in Sobolev's problem at 1e5 photons it is most
  of the error); weighting removes it for the first bounces, which carry most
  of the flux, at the price of more (cheaper-to-use) collisions.
* Quasi-random chains (`qmc_bounces` = K > 0): each luminaire's photons of a
  piece take the rows of one scrambled Sobol' point set (Owen-type scrambling,
  so every row is uniform and the estimate stays unbiased, and independent
  sets make independent batches). Dimensions 0-1 give the emitted direction
  (by inversion, `directions_from_uniforms`), 2-4 the point on the opening,
  and 3 per bounce the roulette and the reflected direction of the first K
  bounces; later bounces use the pseudo-random stream. Why: the photons then
  cover the (direction, first reflections) space evenly, not only the emitted
  directions: in Sobolev's problem this cuts the variance of the reflected
  illuminance 2-3 times at equal cost.
* Wavefront: all live photons of a chunk advance one bounce per batched Embree
  call; chunks bound the memory; each chunk draws from its own random stream,
  so results depend only on the seed and the chunk size.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.stats import qmc

from .control import RunControl, control_or_default
from .materials import LUMINANCE_WEIGHTS, mirror, sample_glossy
from .raytrace import RayCaster
from .sampling import cosine_hemisphere_from
from .scene import Luminaire, SceneError, Surfaces
from .threads import map_blocks, resolve_threads

#: photons traced together in one wavefront (at most)
DEFAULT_CHUNK = 200_000
#: a photon is declared lost in a leak after this many bounces (never reached in a sane scene:
#: the survival probability after 10,000 bounces at rho = 0.99 is 2e-44)
_SAFETY_BOUNCES = 10_000


@dataclass(frozen=True)
class Collisions:
    """Every surface hit of a set of photon paths (primary hits included).

    `flux_lm` is the flux the photon brings to the surface (before reflection);
    `normal` is the unit geometric normal turned towards the side the photon
    came from.
    """

    position_m: np.ndarray  # (C, 3) float64
    normal: np.ndarray  # (C, 3) float64
    incoming: np.ndarray  # (C, 3) float64 unit direction of travel before the hit
    flux_lm: np.ndarray  # (C,) float64
    reflectance: np.ndarray  # (C,) float64: the diffuse reflectance in the photon's channel
    triangle: np.ndarray  # (C,) int64
    bounce: np.ndarray  # (C,) int32, 0 = the primary (direct) hit
    batch: np.ndarray  # (C,) int32, the independent batch of photons the collision belongs to
    photons: int  # photons emitted to make these collisions
    escaped_lm: float  # flux that left the scene without hitting anything
    #: (C,) float64 the diffuse transmittance for the photon's colour (re-emitted on the far side)
    diffuse_transmittance: np.ndarray = None
    #: (C,) float64 the specular reflectance for the photon's colour (with the triangle's roughness)
    specular: np.ndarray = None
    #: (C, 3) the photon's flux per channel (R, G, B), lm of a white source, whose luminance is
    #: flux_lm; (C, 0) in a grey scene, where every channel carries flux_lm
    flux_rgb: np.ndarray = None

    def __post_init__(self):
        n = self.flux_lm.size
        for f in ("diffuse_transmittance", "specular"):
            if getattr(self, f) is None:
                object.__setattr__(self, f, np.zeros(n))
        if self.flux_rgb is None:
            object.__setattr__(self, "flux_rgb", np.zeros((n, 0)))

    def channel_flux_lm(self) -> np.ndarray:
        """(C, 3) flux per channel (a grey scene's collisions: flux_lm in each)."""
        if self.flux_rgb.shape[1] == 3:
            return self.flux_rgb
        return np.repeat(self.flux_lm[:, None], 3, axis=1)

    @property
    def count(self) -> int:
        return int(self.flux_lm.size)

    def select(self, mask) -> "Collisions":
        """The collisions picked by a mask, index array or slice (photons, escaped flux kept)."""
        return Collisions(**{f: getattr(self, f)[mask] for f in _ARRAY_FIELDS},
                          photons=self.photons, escaped_lm=self.escaped_lm)

    @staticmethod
    def concatenate(parts: list["Collisions"], threads: int = 1) -> "Collisions":
        """The parts' collisions in order (the fields copied on up to `threads` threads: large
        copies release the GIL)."""
        if len(parts) == 1:
            return parts[0]
        arrays = map_blocks(lambda f: np.concatenate([getattr(p, f) for p in parts]), _ARRAY_FIELDS, threads)
        cat = dict(zip(_ARRAY_FIELDS, arrays, strict=True))
        return Collisions(
            **cat,
            photons=sum(p.photons for p in parts),
            escaped_lm=sum(p.escaped_lm for p in parts),
        )


_ARRAY_FIELDS = (
    "position_m", "normal", "incoming", "flux_lm", "reflectance", "triangle", "bounce", "batch",
    "diffuse_transmittance", "specular", "flux_rgb",
)  # fmt: skip


def diffuse_emitters(col: "Collisions"):
    """The collisions as Lambertian emitters: (position, normal of the side lit, re-emitted
    photopic flux lm, batch, index of the collision). Diffuse reflection re-emits
    flux x rho_d on the side the photon came from; diffuse transmission flux x tau_d on the far
    side (the same point, the normal flipped)."""
    a = col.flux_lm * col.reflectance
    through = np.flatnonzero(col.diffuse_transmittance > 0.0)
    if through.size == 0:
        return col.position_m, col.normal, a, col.batch, np.arange(a.size)
    return (
        np.concatenate([col.position_m, col.position_m[through]]),
        np.concatenate([col.normal, -col.normal[through]]),
        np.concatenate([a, col.flux_lm[through] * col.diffuse_transmittance[through]]),
        np.concatenate([col.batch, col.batch[through]]),
        np.concatenate([np.arange(a.size), through]),
    )


_EMPTY = Collisions(
    np.zeros((0, 3)), np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0), np.zeros(0),
    np.zeros(0, np.int64), np.zeros(0, np.int32), np.zeros(0, np.int32), 0, 0.0,
)  # fmt: skip


def allocate_photons(luminaires: tuple[Luminaire, ...], n_photons: int) -> np.ndarray:
    """Photons per luminaire, in proportion to flux (largest remainder; every lit luminaire gets >= 1)."""
    flux = np.array([lum.flux_lm for lum in luminaires], np.float64)
    if flux.size == 0 or flux.sum() <= 0.0:
        raise SceneError("no luminaire emits light: nothing to trace")
    share = n_photons * flux / flux.sum()
    n = np.floor(share).astype(np.int64)
    rest = int(n_photons - n.sum())
    if rest > 0:
        n[np.argsort(-(share - n), kind="stable")[:rest]] += 1
    n[(flux > 0) & (n == 0)] = 1
    return n


def _coloured(opt) -> bool:
    arrays = (opt.diffuse, opt.specular, opt.transmittance, opt.diffuse_transmittance)
    return any(np.any(a != a[:, :1]) for a in arrays)


def sobol_rows(rng: np.random.Generator, n: int, dims: int) -> np.ndarray:
    """n rows of a freshly scrambled Sobol' set in [0, 1)^dims (each row uniform on its own).

    The first n points of a 2^m set (m the smallest with 2^m >= n): any n is allowed, the
    set's balance is best when n is a power of 2.
    """
    m = max(0, int(np.ceil(np.log2(max(n, 1)))))
    return qmc.Sobol(dims, scramble=True, seed=rng).random_base2(m)[:n]


def _emit(luminaires, counts: np.ndarray, totals: np.ndarray, rng: np.random.Generator, qmc_bounces: int = 0):
    """Origins, directions (world), flux weights (lm) of `counts` photons per luminaire, and
    with qmc_bounces K > 0 their quasi-random uniforms for the first K bounces (n, 3K).

    `totals` is the number of photons each luminaire emits over the whole run (all chunks):
    the weights divide by it, so the run's photons together carry the luminaire's flux.
    """
    origins, directions, weights, bounce_u = [], [], [], []
    if qmc_bounces == 0:
        counts = np.asarray(counts).copy()
        for group in _shared_samplers(luminaires, counts):
            o, d, w = _emit_group([luminaires[k] for k in group], counts[group], totals[group], rng)
            origins.append(o)
            directions.append(d)
            weights.append(w)
            counts[group] = 0  # done: the loop below does the luminaires left
    if qmc_bounces > 0:
        # one scrambled set for the piece, consecutive rows to each luminaire (a fresh set per
        # luminaire costs ~3 ms to scramble: seconds for a hundred luminaires and many batches)
        all_rows = sobol_rows(rng, int(np.sum(counts)), 5 + 3 * qmc_bounces)
        first = np.concatenate([[0], np.cumsum(counts)])
        inverted = _inverted_rows(luminaires, counts, first, all_rows)
        d_inv, pdf_inv, cd_inv, done = inverted if inverted is not None else (None, None, None, None)
    for k, (lum, n, total) in enumerate(zip(luminaires, counts, totals, strict=True)):
        if n == 0:
            continue
        n = int(n)
        if qmc_bounces > 0:
            a, b = int(first[k]), int(first[k]) + n
            rows = all_rows[a:b]
            if done is not None and done[a]:
                d_local, pdf, intensity = d_inv[a:b], pdf_inv[a:b], cd_inv[a:b]
            else:  # a distribution that only samples: its own directions, the rows for the rest
                d_local, pdf = lum.distribution.sample_directions(rng, n)
                intensity = lum.distribution.intensity_cd(d_local)
            offsets = lum.opening_offsets(rows[:, 2:5])
            bounce_u.append(rows[:, 5:])
        else:
            # stratified where the distribution offers it (same density, evenly spread directions)
            sampler = getattr(lum.distribution, "sample_directions_stratified", lum.distribution.sample_directions)
            d_local, pdf = sampler(rng, n)
            offsets = lum.opening_offsets(rng.random((n, 3)))
            intensity = lum.distribution.intensity_cd(d_local)
        with np.errstate(divide="ignore", invalid="ignore"):
            w = np.where(pdf > 0.0, lum.scale * intensity / pdf, 0.0) / total
        # emission_shift_m: a luminaire on a surface starts its photons on the room side of it
        origins.append(lum.position_m + lum.emission_shift_m + offsets @ lum.rotation.T)
        directions.append(lum.to_world(d_local))
        weights.append(w)
    u = np.concatenate(bounce_u) if bounce_u else None
    return np.concatenate(origins), np.concatenate(directions), np.concatenate(weights), u


def _inverted_rows(luminaires, counts, first, rows):
    """Local directions, pdfs (1/sr) and intensities (cd) of the quasi-random `rows` of every
    luminaire whose distribution samples by inversion, one call per distribution object for all
    its luminaires' rows (luminaire k has rows first[k]:first[k] + counts[k]); and a mask of the
    rows done. Why: a floor has a hundred copies of one luminaire, and a call per luminaire and
    piece of photons is Python work under the GIL (half of a trace on the 16-room floor, and no
    second core helped). Inversion and intensity are functions of each row alone, so this is
    the per-luminaire calculation done at once. None where no distribution inverts."""
    groups = _distribution_groups(luminaires, counts, lambda d: getattr(d, "directions_from_uniforms", None))
    if not groups:
        return None
    total = int(first[-1])
    d_all, pdf_all, cd_all = np.zeros((total, 3)), np.zeros(total), np.zeros(total)
    done = np.zeros(total, bool)
    for group in groups:
        dist = luminaires[group[0]].distribution
        index = np.concatenate([np.arange(first[k], first[k] + counts[k]) for k in group])
        d, pdf = dist.directions_from_uniforms(rows[index, :2])
        d_all[index], pdf_all[index], cd_all[index] = d, pdf, dist.intensity_cd(d)
        done[index] = True
    return d_all, pdf_all, cd_all, done


def _shared_samplers(luminaires, counts) -> list[np.ndarray]:
    """Groups (index arrays) of luminaires that share one distribution object whose sampler draws
    independent directions (no stratified sampler): one call draws for the whole group.

    Why: a floor has a hundred copies of one luminaire, and a call per luminaire and piece of
    photons is Python work that holds the GIL (no second core helps). The group's directions are
    i.i.d. from the same density, so giving consecutive ones to each luminaire is the same
    sampling as drawing per luminaire. Stratified samplers stratify per luminaire: not grouped.
    """
    groups = _distribution_groups(luminaires, counts, lambda d: getattr(d, "sample_directions_stratified", None) is None)
    return [g for g in groups if g.size > 1]


def _distribution_groups(luminaires, counts, takes) -> list[np.ndarray]:
    """The luminaires with photons whose distribution `takes(distribution)` is true, as index
    arrays of those sharing one distribution object (in luminaire order)."""
    groups: dict[int, list[int]] = {}
    for k, lum in enumerate(luminaires):
        if counts[k] > 0 and takes(lum.distribution):
            groups.setdefault(id(lum.distribution), []).append(k)
    return [np.asarray(g, np.int64) for g in groups.values()]


def _emit_group(lums, counts, totals, rng):
    """Origins, world directions and weights (lm) of counts[j] photons from each luminaire lums[j]
    (one shared distribution, i.i.d. sampler; see `_shared_samplers`)."""
    dist = lums[0].distribution
    n = int(np.sum(counts))
    d_local, pdf = dist.sample_directions(rng, n)
    intensity = dist.intensity_cd(d_local)
    which = np.repeat(np.arange(len(lums)), counts)
    u = rng.random((n, 3))
    opening = np.stack([lum.opening_m for lum in lums])[which]
    offsets = (u - 0.5) * opening
    round_ = np.array([lum.is_round for lum in lums])[which]
    if np.any(round_):  # the ellipse by r = sqrt(u0), phi = 2 pi u1 (as `Luminaire.opening_offsets`)
        r, phi, half = np.sqrt(u[round_, 0]), 2.0 * np.pi * u[round_, 1], 0.5 * opening[round_]
        offsets[round_] = np.stack([half[:, 0] * r * np.cos(phi), half[:, 1] * r * np.sin(phi), np.zeros(r.size)], 1)
    rot = np.stack([lum.rotation for lum in lums])[which]
    base = np.stack([lum.position_m + lum.emission_shift_m for lum in lums])[which]
    per = np.array([lum.scale / float(t) for lum, t in zip(lums, totals, strict=True)])[which]
    with np.errstate(divide="ignore", invalid="ignore"):
        w = np.where(pdf > 0.0, per * intensity / pdf, 0.0)
    origins = base + np.einsum("nij,nj->ni", rot, offsets)
    return origins, np.einsum("nij,nj->ni", rot, d_local), w


class PhotonTracer:
    """Traces photon paths through diffuse surfaces (see the module docstring)."""

    def __init__(
        self,
        surfaces: Surfaces,
        caster: RayCaster | None = None,
        threads: int = 0,
        weight_floor: float = 1.0,
        qmc_bounces: int = 0,
    ):
        if not 0.0 < weight_floor <= 1.0:
            raise SceneError(f"the roulette weight floor must be in (0, 1], got {weight_floor}")
        if not 0 <= int(qmc_bounces) <= 64:
            raise SceneError(f"quasi-random bounces must be in 0..64, got {qmc_bounces}")
        self.weight_floor = float(weight_floor)
        self.qmc_bounces = int(qmc_bounces)
        self.surfaces = surfaces
        self.threads = resolve_threads(threads)
        self.caster = caster or RayCaster(surfaces.triangles_m)
        self.normals = surfaces.normals()
        self._anchor = surfaces.triangles_m[:, 0].astype(np.float64)
        self.optics = surfaces.optics
        #: every surface a Lambertian reflector: the old, faster transport
        self.lambertian = surfaces.optics.only_lambertian
        #: some material differs between channels: photons carry flux per channel
        self.coloured = bool(_coloured(surfaces.optics))
        o = surfaces.optics
        #: (T, 4, 3) per triangle: the albedos of the lobes diffuse, specular, clear, diffuse-through
        self._rgb_lobes = np.stack([o.diffuse, o.specular, o.transmittance, o.diffuse_transmittance], axis=1)
        self._grey_lobes = np.ascontiguousarray(self._rgb_lobes[:, :, 0])

    def trace(
        self,
        luminaires: tuple[Luminaire, ...],
        n_photons: int,
        seed: int = 0,
        chunk: int = DEFAULT_CHUNK,
        control: RunControl | None = None,
        batches: int = 1,
    ) -> Collisions:
        """Emit `batches` independent sets of n_photons each and follow them until absorbed or escaped.

        Every batch carries the luminaires' whole flux on its own (an independent estimate);
        `Collisions.batch` tells which batch a collision belongs to. Small batches share
        wavefronts (fewer, fuller Embree calls); the random streams depend only on the seed,
        the batch and the chunk size.
        """
        control = control_or_default(control)
        n_photons, batches = int(n_photons), int(batches)
        if n_photons <= 0 or batches <= 0:
            raise SceneError(f"photon count must be positive, got {n_photons} x {batches}")
        luminaires = tuple(luminaires)
        counts = allocate_photons(luminaires, n_photons)
        # pieces of at most `chunk` photons: (batch, photons per luminaire in this piece)
        n_pieces = max(1, -(-int(counts.sum()) // chunk))
        split = np.array([np.diff(np.linspace(0, c, n_pieces + 1).round().astype(np.int64)) for c in counts]).T
        # a piece may get no photon at all (fewer photons per luminaire than pieces): skip it
        pieces = [(b, split[k]) for b in range(batches) for k in range(n_pieces) if split[k].sum() > 0]
        # one stream per piece for emission and an independent one for its transport: reusing
        # a stream would correlate the emitted directions with the roulette (a bias)
        root = np.random.SeedSequence(int(seed))
        streams = root.spawn(len(pieces))
        transport = root.spawn(len(pieces))
        # consecutive pieces form wavefronts of about equal size: two when the photons fit one
        # chunk (and there are several batches), else twice as many as chunks (waves of at most
        # chunk / 2 photons: an odd count of large waves would leave a core idle at the end);
        # waves are independent (own random streams), so they run on parallel threads with
        # deterministic results: the waves depend on the photons, batches and chunk, never on
        # the thread count. (With more cores than waves, each wave's Embree calls are sliced
        # over the cores left: `threads.map_blocks`.)
        sizes = np.array([int(piece[1].sum()) for piece in pieces], np.int64)
        chunks = -(-int(sizes.sum()) // chunk)
        n_waves = int(min(len(pieces), max(1 if chunks == 1 else 2 * chunks, min(2, batches))))
        # wave k takes the pieces whose photon count so far falls in its k-th share of the total
        ends = np.concatenate([[0], np.cumsum(sizes)])
        mid = 0.5 * (ends[:-1] + ends[1:])
        wave_of = np.minimum((mid * n_waves / max(int(ends[-1]), 1)).astype(np.int64), n_waves - 1)
        items = list(zip(pieces, streams, transport, strict=True))
        waves = [[items[j] for j in np.flatnonzero(wave_of == k)] for k in range(n_waves)]
        waves = [w for w in waves if w]
        done = [0]

        def run(wave):
            rng = np.random.default_rng(wave[0][2])
            k = self.qmc_bounces
            emitted = [_emit(luminaires, sub, counts, np.random.default_rng(st), k) + (b,) for (b, sub), st, _ in wave]
            o, d, w = (np.concatenate([e[j] for e in emitted]) for j in range(3))
            u = np.concatenate([e[3] for e in emitted]) if k > 0 else None
            tag = np.concatenate([np.full(e[2].size, e[4], np.int32) for e in emitted])
            out = self._trace_chunk(o, d, w, tag, rng, int(w.size), u)
            done[0] += len(wave)
            control.report(done[0] / len(pieces), "tracing photons")
            return out

        parts = map_blocks(run, waves, self.threads)
        return Collisions.concatenate(parts, self.threads)

    def _trace_chunk(self, origins, dirs, w, tag, rng, photons: int, bounce_u=None) -> Collisions:
        """Follow one wavefront; bounce_u (n, 3K): the photons' quasi-random uniforms, bounces < K.

        `w` is each photon's photopic flux (lm); in a coloured scene a photon also carries its
        flux per channel `rgb` (a white source: equal channels, each the photopic flux), with
        w = luminance(rgb) kept throughout.
        """
        caster, opt = self.caster, self.optics
        floor = self.weight_floor * w  # each photon's roulette floor, lm
        row = np.arange(w.size)  # each photon's row of bounce_u
        k_qmc = 0 if bounce_u is None else bounce_u.shape[1] // 3
        rgb = np.repeat(w[:, None], 3, axis=1) if self.coloured else None
        out = {f: [] for f in _ARRAY_FIELDS}
        escaped = 0.0
        bounce = 0
        while origins.shape[0] and bounce < _SAFETY_BOUNCES:
            hits = caster.closest_hit(origins, dirs)
            hit = hits.hit
            if hit.all():  # closed rooms: skip six gathers per bounce
                tri, d, dist = hits.triangle, dirs, hits.distance_m
                p = origins + dist[:, None] * d
            else:
                escaped += float(w[~hit].sum())
                tri, d, dist = hits.triangle[hit], dirs[hit], hits.distance_m[hit]
                w, tag, floor, row = w[hit], tag[hit], floor[hit], row[hit]
                if rgb is not None:
                    rgb = rgb[hit]
                p = origins[hit] + dist[:, None] * d
            n = self.normals[tri]
            # Embree's distance is float32: put the hit back onto its triangle's plane, so a
            # collision is exactly coplanar with points on the same surface (zero kernel).
            p -= np.einsum("ij,ij->i", p - self._anchor[tri], n)[:, None] * n
            facing = np.einsum("ij,ij->i", n, d) > 0.0
            n = np.where(facing[:, None], -n, n)
            if rgb is None:  # grey: every channel alike, one albedo per lobe
                lobes = None if self.lambertian else self._grey_lobes[tri]
                rho = opt.diffuse[tri, 0] if lobes is None else lobes[:, 0]
            else:
                # each lobe's share of the photon's flux, luminance-weighted over its channels:
                # (the luminance of rgb x lobe albedo) / (the luminance of rgb)
                lobes = np.einsum("nkc,nc->nk", self._rgb_lobes[tri], rgb * LUMINANCE_WEIGHTS) / w[:, None]
                rho = lobes[:, 0]
            out["position_m"].append(p)
            out["normal"].append(n)
            out["incoming"].append(d)
            out["flux_lm"].append(w)
            out["reflectance"].append(rho)
            out["triangle"].append(tri)
            out["bounce"].append(np.full(tri.size, bounce, np.int32))
            out["batch"].append(tag)
            zeros = np.zeros(tri.size)
            out["diffuse_transmittance"].append(zeros if lobes is None else lobes[:, 3])
            out["specular"].append(zeros if lobes is None else lobes[:, 1])
            out["flux_rgb"].append(np.zeros((tri.size, 0)) if rgb is None else rgb)
            albedo = rho if lobes is None else lobes.sum(axis=1)
            # absorption weighting above the floor, roulette below it (floor 1: survival = albedo)
            w_in = w
            w = w * albedo
            low = w < floor
            qmc_now = bounce < k_qmc
            u = bounce_u[row, 3 * bounce : 3 * bounce + 3] if qmc_now else None
            survive = (u[:, 0] if qmc_now else rng.random(tri.size)) * floor < w
            survive |= ~low & (w > 0.0)
            w = np.where(low, floor, w)
            keep = survive
            p, n, w, tag, floor, row = p[keep], n[keep], w[keep], tag[keep], floor[keep], row[keep]
            u1, u2 = (u[keep, 1], u[keep, 2]) if qmc_now else (rng.random(p.shape[0]), rng.random(p.shape[0]))
            if self.lambertian:
                dirs = cosine_hemisphere_from(u1, u2, n)
                origins = p + caster.epsilon_m * n
                lobe = np.zeros(p.shape[0], np.int64)
            else:
                dirs, origins, lobe = self._scatter(p, n, d[keep], tri[keep], lobes[keep], albedo[keep], u1, u2, rng)
            if rgb is not None:
                # the chosen lobe's channels, rescaled so that the luminance is the new w:
                # unbiased per channel (lobe chosen with probability share / albedo)
                k_tri = tri[keep]
                share = lobes[keep][np.arange(lobe.size), lobe] * w_in[keep]
                rgb = rgb[keep] * self._rgb_lobes[k_tri, lobe] * (w / share)[:, None]
            bounce += 1
        if origins.shape[0]:
            escaped += float(w.sum())  # leaked through a gap a million times: count as lost
        if not out["flux_lm"]:
            out = {f: [getattr(_EMPTY, f)] for f in _ARRAY_FIELDS}
            out["flux_rgb"] = [np.zeros((0, 3 if self.coloured else 0))]
        arrays = {f: np.concatenate(v) for f, v in out.items()}
        return Collisions(**arrays, photons=photons, escaped_lm=escaped)

    def _scatter(self, p, n, d, tri, lobes, albedo, u1, u2, rng):
        """New directions and origins of surviving photons: one lobe each, chosen with probability
        lobe / albedo (the weight already carries the albedo, so it is unchanged by the choice).

        Lobes: 0 diffuse reflection, 1 specular (mirror at roughness 0, else the glossy lobe),
        2 regular transmission (straight on, no offset: a thin pane), 3 diffuse transmission.
        """
        eps = self.caster.epsilon_m
        cdf = np.cumsum(lobes, axis=1)
        pick = (rng.random(p.shape[0]) * albedo)[:, None]
        lobe = np.minimum(np.sum(cdf <= pick, axis=1), 3)
        dirs = np.empty_like(d)
        side = np.ones(p.shape[0])  # +1: leaves on the side it came from
        k = lobe == 0
        dirs[k] = cosine_hemisphere_from(u1[k], u2[k], n[k])
        k = lobe == 1
        if np.any(k):
            rough = self.optics.roughness[tri[k]]
            mirror_dir = mirror(d[k], n[k])
            g = rough > 0.0
            if np.any(g):
                mirror_dir[g] = sample_glossy(np.stack([u1[k][g], u2[k][g]], axis=1), d[k][g], n[k][g], rough[g])
            dirs[k] = mirror_dir
        k = lobe == 2
        dirs[k] = d[k]
        side[k] = -1.0
        k = lobe == 3
        dirs[k] = cosine_hemisphere_from(u1[k], u2[k], -n[k])
        side[k] = -1.0
        return dirs, p + (eps * side)[:, None] * n, lobe
