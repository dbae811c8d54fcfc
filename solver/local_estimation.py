"""Multiple reflections by local estimations: values at the calculation points themselves.

The paper's method 2. Photon chains (`photon_tracer`) give collisions y_j with
arriving flux w_j, reflectance rho_j and normal n_j. The light reflected by all
of them reaches a point x with normal n_x as the local estimate

    E_refl(x) = sum_j  w_j rho_j / pi * cos(theta_x) cos(theta_j) / r_j^2 * V(x, y_j),

an unbiased estimate of the illuminance AT x (no cell averaging). Direct light
comes exactly from `direct.py`; the collision sum holds every order of
reflection, because every collision (first hits included) re-emits rho w.

Materials (`materials.py`): each collision is a Lambertian emitter of its diffuse
reflection (and of its diffuse transmission, on the far side); its glossy lobe adds
a_j p(w_o | w_i) cos(theta_x) / r_j^2 (`_ReflectedEstimator.glossy_arrays`). A delta
lobe has no kernel: light reaching x by way of a plane mirror is summed at the mirror
images of the points (`_ImageEstimator`, the path checked through the reflection point
on the mirror); pairs see each other through clear panes attenuated by their
transmittance. Coloured panes and mirrors are refused (one channel per pair).

Where a collision lies within `near_threshold` of x, the kernel is replaced by
its exact average over a disc of radius eps about x (`near_field`), the paper's
epsilon-neighbourhood: bounded, so points in a concave corner are neither biased
by a clamp nor heavy-tailed.

Cost control, all unbiased:
* each point uses M collisions drawn uniformly (with replacement) from the
  pool, each re-weighted by pool / M (random collision subsets);
* Russian roulette on small contributions: a contribution c below the point's
  threshold t survives with probability c / t and then counts t; only survivors
  cost a shadow ray;
* visibility culling (`visibility_cull`): per group of points, collisions in cells that look
  occluded (probe rays, once per run) are kept 1 in 64 with weight 64, so a point in a building
  pays for what it can see; the exact shadow ray still decides every kept pair;
* batches run on `threads` threads (0: every core; NumPy and Embree release the GIL), or on
  local processes or a Ray cluster (`backend`, solver/backends): each batch is a function of
  the job (scene, settings, the driver's visibility tables) and its index alone.

The run is a sequence of independent batches (rounds of photons, each with
its own random streams); the batch means give the standard error per point,
and a target relative error can stop the run early.
"""

from __future__ import annotations

import copy
import dataclasses
import threading
import time
import uuid
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from .backends import BACKENDS, open_session
from .control import ForwardingControl, RunControl, control_or_default
from .direct import direct_illuminance_at
from .materials import glossy_intensity
from .morton import morton_order
from .near_field import disc_kernel
from .photon_tracer import PhotonTracer, diffuse_emitters
from .raytrace import RayCaster
from .scene import CalculationPoints, Scene, SceneError
from .threads import resolve_threads
from .transmission import MirrorPlane, has_panes, image_transmittance, mirror_planes, segment_transmittance
from .visibility_cull import CELL_FACTOR, BatchCull, build_table

_PAIRS_PER_BLOCK = 1 << 20
#: plane mirrors (and glass planes) local estimation follows by images; each is one more estimate
MAX_MIRROR_PLANES = 64
#: what a target error may apply to (LocalEstimationSettings.target_applies_to)
TARGET_MODES = ("points", "surface means")
#: pairs in one slice of `_block`'s arithmetic (a block's collisions in slices of about this many
#: pairs); see the comment there
_PAIRS_IN_SLICE = 1 << 18
#: collisions of the pilot that sets the far-collision roulette threshold (see _cull_far)
_PILOT = 512
#: collisions per point and batch, at least, when visibility culling (the subset comes from what a
#: point block sees; measured on the 64-room office floor: 4096 -> 8192 lowers the median SE
#: 0.26 -> 0.18 % for ~10 % more time)
_CULLED_SUBSET = 8192


@dataclass(frozen=True)
class LocalEstimationSettings:
    #: photons per batch (one independent round)
    photons_per_batch: int = 50_000
    #: batches run at least (the standard error needs several) and at most
    min_batches: int = 8
    max_batches: int = 16
    #: stop once every point's relative standard error is below this (None: run max_batches)
    target_relative_error: float | None = None
    #: what the target applies to: "points" (every point) or "surface means" (the standard
    #: error of each calculation surface's mean, E_avg: a designer's "1 %" on a grid whose
    #: wall-adjacent points would keep the run going to its photon limit)
    target_applies_to: str = "points"
    #: stop after this wall time, seconds (None: no limit)
    time_limit_s: float | None = None
    #: collisions used per point and batch (None: all of them, up to pairs_per_batch / points)
    collisions_per_point: int | None = None
    #: with collisions_per_point None: the (point, collision) pairs one batch may evaluate
    pairs_per_batch: int = 16_000_000
    #: roulette threshold as a multiple of the point's mean contribution in a block (0: off)
    roulette: float = 16.0
    #: disc radius of the near-field average, metres (None: 0.5% of the scene's mean free path)
    epsilon_m: float | None = None
    #: collisions closer than this many eps use the disc average
    near_factor: float = 2.0
    #: with collision subsets, every collision within this radius of a point is still used
    #: (the kernel is large there), metres (None: 10% of the scene's mean free path)
    exhaustive_radius_m: float | None = None
    split_factor: float = 10.0
    #: photon weights: absorption weighting down to this fraction of the emitted weight, then
    #: roulette (1.0: pure roulette with survival rho; see photon_tracer)
    weight_floor: float = 1.0
    #: bounces whose roulette and reflected direction come from the photons' scrambled Sobol'
    #: rows, jointly with emission (0: pseudo-random chains, lattice emission; see photon_tracer);
    #: measured: Sobolev's per-batch variance 1.5x lower, the room's RMS 0.59 -> 0.51 % at no cost
    qmc_bounces: int = 8
    seed: int = 0
    #: threads (0: every core); results do not depend on it
    threads: int = 0
    #: visibility culling (solver/visibility_cull.py): collisions in cells that look occluded from
    #: a point group survive with probability cull_survival and weight 1 / cull_survival (unbiased)
    visibility_cull: bool = True
    cull_survival: float = 1.0 / 64.0
    #: where the batches run (solver/backends): "threads" (the default; the only one inside
    #: Blender), "processes" (local worker processes, `threads` of them) or "ray" (a Ray
    #: cluster at `address`, or a local Ray runtime with `threads` CPUs); results do not depend on it
    backend: str = "threads"
    address: str | None = None


@dataclass(frozen=True)
class LocalEstimationResult:
    #: (P,) total illuminance = direct + reflected, lux
    illuminance_lux: np.ndarray
    direct_lux: np.ndarray
    reflected_lux: np.ndarray
    #: (P,) standard error of the illuminance (from the batches), lux
    standard_error_lux: np.ndarray
    photons: int
    batches: int
    #: why the run stopped: "target error reached", "time limit", "batch limit"
    stop_reason: str
    pairs: int
    shadow_rays: int
    seconds: float
    #: (batches, P) the independent batch estimates of the reflected illuminance, lux
    batch_reflected_lux: np.ndarray | None = None
    #: wall seconds of the batches (from their start to the last one's result; the set-up before
    #: them is the rest of `seconds`): the method "automatic" times a batch by it
    batch_seconds: float = 0.0
    #: {index: what each batch returned} (a later stage of a prepared run can go on from them)
    batch_values: dict | None = None
    #: wall seconds the batches spent tracing photons (summed over batches), and their collisions
    trace_seconds: float = 0.0
    collisions: int = 0

    def standard_error_of(self, weights: np.ndarray) -> float:
        """Standard error (lux) of a weighted average of the points (e.g. an area average)."""
        w = np.asarray(weights, np.float64) / np.sum(weights)
        per_batch = self.batch_reflected_lux @ w
        return float(np.std(per_batch, ddof=1) / np.sqrt(per_batch.size))

    @property
    def pairs_per_second(self) -> float:
        return self.pairs / max(self.seconds, 1e-9)


def _systematic_roulette(c: np.ndarray, factor: float, rng: np.random.Generator) -> np.ndarray:
    """Russian roulette on small contributions, by systematic sampling along each row.

    Row i gets a threshold t_i = factor x its mean non-zero contribution; a pair is
    kept with probability p = min(1, c / t_i) and then counts c / p = max(c, t_i),
    so the sum stays unbiased. Inclusion is decided by one random offset per row
    (kept where floor(u + cumsum(p)) steps up), which costs no random number per
    pair and spreads the survivors evenly (less variance than independent coins).
    `c` is overwritten with the values the kept pairs count; returns the kept mask.
    """
    t = factor * c.sum(axis=1) / np.maximum(np.count_nonzero(c, axis=1), 1)
    safe_t = np.where(t > 0.0, t, 1.0)[:, None]
    p = np.minimum(c / safe_t, 1.0)
    # Each row's running sum, from one running sum of the whole array (a 1-D cumsum releases the
    # GIL; one along axis 1 holds it: py-spy --gil put 27 % of a 2-thread run's GIL time there)
    # less the rows before. Rounding: the slice's total is at most its pairs, so the levels keep
    # 1e-11 of their digits, and a floor step moves only where a level is that close to an integer.
    level = np.cumsum(p.ravel()).reshape(p.shape)
    if level.shape[0] > 1:
        level[1:] -= level[:-1, -1:].copy()
    level += rng.random((c.shape[0], 1))
    np.floor(level, out=level)
    keep = np.empty(c.shape, bool)
    keep[:, 0] = level[:, 0] >= 1.0
    np.greater(level[:, 1:], level[:, :-1], out=keep[:, 1:])
    keep &= c > 0.0
    np.maximum(c, t[:, None], out=c)
    return keep


def mean_free_path_m(scene: Scene) -> float:
    """4 V / S of the scene's bounding box and surfaces: the mean chord of an enclosure."""
    lo, hi = scene.surfaces.bounds_m()
    volume = float(np.prod(np.maximum(hi - lo, 0.0)))
    area = float(scene.surfaces.areas_m2().sum())
    if volume > 0.0 and area > 0.0:
        return 4.0 * volume / area
    return max(float(np.linalg.norm(hi - lo)), 1.0)


class _ReflectedEstimator:
    """Collision sums at a fixed set of points, one batch of collisions at a time."""

    def __init__(
        self, caster: RayCaster, positions, normals, settings: LocalEstimationSettings, eps: float, radius: float,
        optics=None,
    ):
        self.caster, self.x, self.nx, self.s = caster, positions, normals, settings
        #: the materials, where clear panes let light through (else None: plain visibility)
        self.optics = optics if has_panes(optics) else None
        self.eps = eps
        self.near2 = (settings.near_factor * eps) ** 2
        # collisions this close to a point's plane are on its own surface (rounding apart)
        self.coplanar = caster.epsilon_m
        self.radius = radius
        self._lock = threading.Lock()
        #: threads over point blocks within one batch (1 when batches themselves run in parallel)
        self.inner_threads = 1
        self._points_tree = cKDTree(positions)
        # A flat calculation surface sees nothing in or behind its own plane: such collisions
        # (most of the floor's, for a floor grid) are dropped once per batch.
        self.plane = None
        n0 = normals[0]
        if np.allclose(normals, n0, atol=1e-9, rtol=0.0):
            offsets = positions @ n0
            if np.ptp(offsets) <= 1e-9 * max(1.0, float(np.abs(offsets).max())):
                self.plane = (n0, float(offsets.mean()))
        self.pairs = 0
        self.rays = 0
        #: the visibility table of these points (visibility_cull.VisibilityTable), or None
        self.cull = None

    def _close_pairs(self, y, ny, a, rng: np.random.Generator, threshold: np.ndarray) -> np.ndarray:
        """Exact sum over every (point, collision) pair closer than `radius`; see `batch_arrays`."""
        found = self._points_tree.sparse_distance_matrix(cKDTree(y), self.radius, output_type="ndarray")
        out = np.zeros(self.x.shape[0])
        i_all, j_all = found["i"].astype(np.int64), found["j"].astype(np.int64)
        for lo in range(0, i_all.size, _PAIRS_PER_BLOCK):
            i, j = i_all[lo : lo + _PAIRS_PER_BLOCK], j_all[lo : lo + _PAIRS_PER_BLOCK]
            d = y[j] - self.x[i]
            r2 = np.einsum("ij,ij->i", d, d)
            cos_x = np.einsum("ij,ij->i", d, self.nx[i])
            cos_y = -np.einsum("ij,ij->i", d, ny[j])
            ok = (cos_x > 0.0) & (cos_y > 0.0) & (r2 < self.radius**2)
            i, j, r2, cos_x, cos_y = i[ok], j[ok], r2[ok], cos_x[ok], cos_y[ok]
            c = a[j] * cos_x * cos_y / (r2 * r2)
            near = r2 < self.near2
            if np.any(near):
                c[near] = a[j[near]] * disc_kernel(
                    y[j[near]], ny[j[near]], self.x[i[near]], self.nx[i[near]], self.eps, coplanar_m=self.coplanar
                )
            if self.s.roulette > 0.0:
                # the far pairs' roulette threshold of each point (independent coins: these pairs
                # are few): the large close terms are all kept, while a point surrounded by
                # ordinary close collisions (a curved wall) does not pay a ray for each
                ti = threshold[i]
                keep = rng.random(c.size) * ti < c
                i, j, c = i[keep], j[keep], np.maximum(c[keep], ti[keep])
            target = y[j] + self.caster.epsilon_m * ny[j]
            origin = self.caster.offset_origins(self.x[i], self.nx[i], target - self.x[i])
            out += np.bincount(i, weights=c * self.transmission(origin, target, self.nx[i]), minlength=out.size)
            with self._lock:
                self.pairs += int(d.shape[0])
                self.rays += int(i.size)
        return out

    def glossy_arrays(self, y, ny, d, rough, a, rng_seed: np.random.SeedSequence) -> np.ndarray:
        """One batch's estimate of the light the glossy lobes of its collisions send to the points.

        Collision j (flux a_j = w_j rho_s, arriving along d_j) sends the intensity
        a_j p(w_o | d_j) towards w_o (`materials.glossy_intensity`, normalised over the
        hemisphere), so it adds a_j p(w_o) cos(theta_x) / r^2 at x. Each block of points uses
        a random subset of the collisions (re-weighted), then roulette on small terms and one
        shadow ray per survivor: unbiased. (No disc average near a point: without the
        collision's cosine the kernel stays bounded by p_max / r^2 and has no coplanar part.)
        """
        p_count = self.x.shape[0]
        useful = a > 0.0
        if self.plane is not None:
            useful &= y @ self.plane[0] > self.plane[1] + self.caster.epsilon_m
        y, ny, d, rough, a = y[useful], ny[useful], d[useful], rough[useful], a[useful]
        pool = a.size
        out = np.zeros(p_count)
        if pool == 0 or p_count == 0:
            return out
        rng = np.random.default_rng(rng_seed)
        m = min(pool, max(1024, (self.s.pairs_per_batch // 4) // p_count))
        chunk = max(1, min(p_count, _PAIRS_PER_BLOCK // 4 // m))
        for lo in range(0, p_count, chunk):
            hi = min(p_count, lo + chunk)
            j = rng.integers(0, pool, size=m) if m < pool else np.arange(pool)
            scale = pool / j.size
            b = hi - lo
            pi_ = np.repeat(np.arange(lo, hi), j.size)
            jj = np.tile(j, b)
            delta = self.x[pi_] - y[jj]
            r2 = np.maximum(np.einsum("ij,ij->i", delta, delta), 1e-300)
            r = np.sqrt(r2)
            wo = delta / r[:, None]
            cos_x = -np.einsum("ij,ij->i", wo, self.nx[pi_])
            ok = (cos_x > 0.0) & (np.einsum("ij,ij->i", wo, ny[jj]) > 0.0)
            pi_, jj, wo, cos_x, r2 = pi_[ok], jj[ok], wo[ok], cos_x[ok], r2[ok]
            c = a[jj] * scale * glossy_intensity(d[jj], ny[jj], rough[jj], wo) * cos_x / r2
            if self.s.roulette > 0.0 and c.size:
                sums = np.bincount(pi_ - lo, weights=c, minlength=b)
                counts = np.bincount(pi_ - lo, weights=(c > 0.0).astype(np.float64), minlength=b)
                t = (self.s.roulette * sums / np.maximum(counts, 1.0))[pi_ - lo]
                keep = (c > 0.0) & (rng.random(c.size) * t < c)
                pi_, jj, c = pi_[keep], jj[keep], np.maximum(c[keep], t[keep])
            else:
                keep = c > 0.0
                pi_, jj, c = pi_[keep], jj[keep], c[keep]
            if c.size == 0:
                continue
            target = y[jj] + self.caster.epsilon_m * ny[jj]
            origin = self.caster.offset_origins(self.x[pi_], self.nx[pi_], target - self.x[pi_])
            seen = self.transmission(origin, target, self.nx[pi_])
            out += np.bincount(pi_, weights=c * seen, minlength=p_count)
            with self._lock:
                self.pairs += int(b * j.size)
                self.rays += int(c.size)
        return out

    def transmission(self, origin, target, normals) -> np.ndarray:
        """What of the light travelling target -> origin arrives (1 free, 0 blocked, tau through a
        clear pane); `normals`: the points' normals. Panes and mirrors here are grey (checked)."""
        if self.optics is None:
            return self.caster.visible_between(origin, target).astype(np.float64)
        return segment_transmittance(self.caster, self.optics, origin, target)[:, 0]

    def batch_arrays(self, y, ny, a, rng_seed: np.random.SeedSequence) -> np.ndarray:
        """One independent estimate of the reflected illuminance at every point, from one batch's
        collisions: positions, normals (towards the side they were hit from), re-emitted flux / pi (lm)."""
        p_count = self.x.shape[0]
        useful = a > 0.0
        if self.plane is not None:
            useful &= y @ self.plane[0] > self.plane[1] + self.caster.epsilon_m
        if not useful.all():
            y, ny, a = y[useful], ny[useful], a[useful]
        pool = a.size
        if pool == 0 or p_count == 0:
            return np.zeros(p_count)
        cull = None
        if self.cull is not None:  # sorted by visibility key (the order of a sum does not matter)
            cull = BatchCull(self.cull, self.cull.index_of(y, ny))
            y, ny, a = y[cull.order], ny[cull.order], a[cull.order]
        if self.s.collisions_per_point is None:
            # culled, a subset is drawn from what the block sees: more of it pays
            m = min(pool, max(_CULLED_SUBSET if cull is not None else 4096, self.s.pairs_per_batch // p_count))
        else:
            m = min(pool, int(self.s.collisions_per_point))
        # With subsets, the pairs closer than `radius` (where the kernel is large) are summed in
        # full and excluded from the subsets, whose re-weighting then covers the far pairs only:
        # unbiased, and the heavy near-wall terms no longer depend on the luck of the draw.
        close_rng = np.random.default_rng(rng_seed.spawn(1)[0])
        chunk = max(1, min(p_count, _PAIRS_PER_BLOCK // m))
        if cull is not None:  # blocks no larger than a visibility group
            chunk = min(chunk, self.cull.group_size)
        starts = list(range(0, p_count, chunk))
        rngs = [np.random.default_rng(s) for s in rng_seed.spawn(len(starts))]
        out = np.zeros(p_count)
        threshold = np.zeros(p_count)
        counts = np.zeros((len(starts), 2), np.int64)

        def work(k: int):
            lo = starts[k]
            hi = min(p_count, lo + chunk)
            out[lo:hi], threshold[lo:hi], counts[k] = self._block(lo, hi, y, ny, a, m, rngs[k], m < pool, cull)

        if self.inner_threads > 1 and len(starts) > 1:
            with ThreadPoolExecutor(self.inner_threads, thread_name_prefix="lucerna-le-points") as ex:
                list(ex.map(work, range(len(starts))))
        else:
            for k in range(len(starts)):
                work(k)
        with self._lock:
            self.pairs += int(counts[:, 0].sum())
            self.rays += int(counts[:, 1].sum())
        if m < pool:
            out += self._close_pairs(y, ny, a, close_rng, threshold)
        return out

    def _cull_far(self, x, nx, y, ny, a, rng):
        """Russian roulette on whole collisions that are far from every point of the block.

        No pair of collision j can contribute more than a_j / d_j^2 (cosines <= 1), d_j its
        distance to the block's bounding box. With T the smallest per-point roulette threshold
        (from a random pilot of collisions, kept whole), j survives with p = min(1, bound / T)
        and then carries a_j / p: unbiased, and since a surviving far pair is then still at most
        T, the pair roulette that follows keeps it with probability c / t and counts t, as it
        would have without this step. What is saved is the pair arithmetic of the collisions
        that die, most of the pool when the points are compact and the collisions spread
        (Sobolev's 400 m planes: the points span 2 m).
        """
        n = a.size
        pilot = rng.choice(n, _PILOT, replace=False)
        d = y[pilot][None, :, :] - x[:, None, :]
        r2 = np.maximum(np.einsum("ijk,ijk->ij", d, d), 1e-300)
        c = np.maximum(np.einsum("ijk,ik->ij", d, nx), 0.0) * np.maximum(-np.einsum("ijk,jk->ij", d, ny[pilot]), 0.0)
        c *= a[pilot][None, :]
        c /= r2  # twice, not by r2^2: that underflows for a collision on a point (0 / 0)
        c /= r2
        count = np.count_nonzero(c, axis=1)
        t = self.s.roulette * c.sum(axis=1) / np.maximum(count, 1)
        if not np.any(count > 0):
            return y, ny, a
        big_t = float(t[count > 0].min())
        if not (np.isfinite(big_t) and big_t > 0.0):  # no usable threshold: keep every collision
            return y, ny, a
        lo_box, hi_box = x.min(axis=0), x.max(axis=0)
        gap = np.maximum(lo_box - y, 0.0) + np.maximum(y - hi_box, 0.0)
        bound = a / np.maximum(np.einsum("ij,ij->i", gap, gap), 1e-300)
        rest = np.ones(n, bool)
        rest[pilot] = False
        keep = ~rest | (rng.random(n) * big_t < bound)
        scale = np.where(rest, np.maximum(1.0, big_t / bound), 1.0)
        return y[keep], ny[keep], (a * scale)[keep]

    def _block(
        self, lo, hi, y, ny, a, m, rng, exclude_close: bool, cull: BatchCull | None = None,
    ) -> tuple[np.ndarray, np.ndarray, tuple[int, int]]:
        """Reflected illuminance at points lo:hi from m collisions (all, or a random subset).

        `exclude_close`: the pairs closer than `radius` are summed by _close_pairs. `cull`: the
        batch's visibility culling (first, before any subset: the collisions that look occluded
        from these points survive at random, re-weighted).
        Also returns each point's roulette threshold (roulette x its mean non-zero far
        contribution), which the close pairs reuse.
        """
        x, nx = self.x[lo:hi], self.nx[lo:hi]
        b = hi - lo
        index, weight = cull.select(lo, hi, rng) if cull is not None else (None, 1.0)
        pool = a.size if index is None else index.size
        if m < pool:
            # One subset for this block, systematic along the collisions (sorted by visibility key
            # when culled: stratified in space): a random start in [0, pool / m), then every
            # (pool / m)-th, so each collision is in it with probability m / pool exactly and
            # carries pool / m: unbiased. The picks increase, so gathering them streams through
            # memory, where m random draws were a gather from the whole pool (and, culled, a copy
            # of the block's whole pool first): Sobolev's 21 points, a block each, 21 x 762,000
            # collisions, most of a 256,000-photon batch's 5.5 s.
            step = pool / m
            pick = np.floor(rng.random() * step + np.arange(m) * step).astype(np.int64)
            if index is not None:
                pick, weight = index[pick], weight[pick]
            y, ny, a = y[pick], ny[pick], a[pick] * (weight * step)
        elif index is not None:
            y, ny, a = y[index], ny[index], a[index] * weight
        if self.s.roulette > 0.0 and a.size > 4 * _PILOT:
            y, ny, a = self._cull_far(x, nx, y, ny, a, rng)
        if a.size == 0:
            return np.zeros(b), np.zeros(b), (0, 0)
        # Centre on the block so the expansion of r^2 below keeps its digits in site coordinates.
        centre = x.mean(axis=0)
        xc = x - centre
        x2 = np.einsum("ij,ij->i", xc, xc)[:, None]
        nx_x = np.einsum("ij,ij->i", nx, xc)[:, None]
        # Collisions in slices of ~262,000 pairs (2 MB a temporary). Much larger, fresh
        # temporaries cost more in page faults than the arithmetic; much smaller, each of the
        # slice's ~25 NumPy calls is short, and on N threads every call hands the GIL over: at
        # 32,768 pairs (the earlier size) the 16-room floor ran 4.54 s on one thread and 2.94 s
        # on two, at 262,144 pairs 4.28 s and 2.57 s (medians of 3; docs/buildings.md, session 7).
        step = max(256, _PAIRS_IN_SLICE // b)
        kept_p, kept_m, kept_v = [], [], []
        row_sum, row_count = np.zeros(b), np.zeros(b)
        for c0 in range(0, a.size, step):
            c1 = min(a.size, c0 + step)
            yc = y[c0:c1] - centre
            nyc = ny[c0:c1]
            # Pair geometry by matrix products, no (b, m, 3) temporaries.
            r2 = xc @ yc.T
            r2 *= -2.0
            r2 += x2
            r2 += np.einsum("ij,ij->i", yc, yc)[None, :]
            np.maximum(r2, 1e-300, out=r2)
            c = nx @ yc.T  # r cos(theta_x)
            c -= nx_x
            np.maximum(c, 0.0, out=c)
            cos_y = xc @ nyc.T  # r cos(theta_y)
            cos_y -= np.einsum("ij,ij->i", nyc, yc)[None, :]
            np.maximum(cos_y, 0.0, out=cos_y)
            c *= cos_y
            c *= a[None, c0:c1]
            c /= r2
            c /= r2
            if exclude_close:
                c[r2 < self.radius**2] = 0.0  # summed in full by _close_pairs
            near = r2 < self.near2
            if near.any():
                pi_, mi_ = np.nonzero(near & (c > 0.0))
                j = mi_ + c0
                c[pi_, mi_] = a[j] * disc_kernel(y[j], ny[j], x[pi_], nx[pi_], self.eps, coplanar_m=self.coplanar)
            row_sum += c.sum(axis=1)
            row_count += np.count_nonzero(c, axis=1)
            if self.s.roulette > 0.0:
                keep = _systematic_roulette(c, self.s.roulette, rng)
            else:
                keep = c > 0.0
            pi_, mi_ = np.nonzero(keep)
            kept_p.append(pi_)
            kept_m.append(mi_ + c0)
            kept_v.append(c[pi_, mi_])
        pi_, mi_, value = np.concatenate(kept_p), np.concatenate(kept_m), np.concatenate(kept_v)
        pairs = b * a.size
        threshold = self.s.roulette * row_sum / np.maximum(row_count, 1)
        if pi_.size == 0:
            return np.zeros(b), threshold, (pairs, 0)
        target = y[mi_] + self.caster.epsilon_m * ny[mi_]
        origin = self.caster.offset_origins(x[pi_], nx[pi_], target - x[pi_])
        value = value * self.transmission(origin, target, nx[pi_])
        return np.bincount(pi_, weights=value, minlength=b), threshold, (pairs, pi_.size)


class _ImageEstimator(_ReflectedEstimator):
    """The light reaching the points by one reflection in a plane mirror: the same collision
    sums at the points' mirror images (normals reflected), with the path checked through the
    reflection point on the mirror (`transmission.image_transmittance`: both legs free or
    through panes, times the mirror's specular reflectance)."""

    def __init__(self, caster, positions, normals, settings, eps, radius, optics, plane: MirrorPlane):
        super().__init__(
            caster, plane.reflect_points(positions), plane.reflect_directions(normals), settings, eps, radius, optics
        )
        self.full_optics = optics
        self.mirror = plane

    def transmission(self, origin, target, normals) -> np.ndarray:
        # origin: offset from an image point; back to the real point and its real normal
        x = self.mirror.reflect_points(origin)
        n = self.mirror.reflect_directions(normals)
        return image_transmittance(self.caster, self.full_optics, self.mirror, x, target, n)[:, 0]


def _attach_visibility(estimators, tracer: PhotonTracer, scene: Scene, s: LocalEstimationSettings, mfp: float):
    """Visibility tables for the estimators, from a pilot of collisions of their own photons
    (independent of every batch, so each batch stays unbiased and the batches independent)."""
    if not 0.0 < s.cull_survival <= 1.0:
        raise SceneError(f"cull survival probability {s.cull_survival} must be in (0, 1]")
    seed = int(np.random.SeedSequence([s.seed, 0x5EE]).generate_state(1)[0])
    col = tracer.trace(scene.luminaires, max(20_000, s.photons_per_batch // 2), seed=seed)
    y, ny, a, _, _ = diffuse_emitters(col)
    rng = np.random.default_rng(np.random.SeedSequence([s.seed, 0xC011]))
    for _, est in estimators:
        useful = a > 0.0
        if est.plane is not None:
            useful &= y @ est.plane[0] > est.plane[1] + est.caster.epsilon_m
        if np.count_nonzero(useful) == 0:
            continue
        est.cull = build_table(est.caster, est.x, est.nx, y[useful], ny[useful], CELL_FACTOR * mfp, s.cull_survival, rng)
        est.rays += est.cull.probe_rays


def _check_grey_paths(scene: Scene) -> None:
    """Local estimation follows panes and mirrors per pair in one channel: they must be grey."""
    o = scene.surfaces.optics
    for what, arr in (("clear transmittance", o.transmittance), ("mirror reflectance", o.specular * (o.roughness == 0.0)[:, None])):
        odd = np.flatnonzero(np.any(arr != arr[:, :1], axis=1))
        if odd.size:
            name = scene.surfaces.object_names[scene.surfaces.object_id[odd[0]]]
            raise SceneError(
                f"object {name!r}: a coloured {what} {tuple(np.round(arr[odd[0]], 4))} is not supported by local "
                "estimation yet (its shadow rays carry one channel); use the photon map method or a grey value"
            )


def _make_estimators(caster, scene: Scene, s: LocalEstimationSettings, eps, radius, groups, planes) -> list:
    """(point indices, estimator) per calculation surface, and per mirror plane and surface."""
    pts, optics = scene.points, scene.surfaces.optics
    estimators = [
        (g, _ReflectedEstimator(caster, pts.positions_m[g], pts.normals[g], s, eps, radius, optics)) for g in groups
    ]
    return estimators + [
        (g, _ImageEstimator(caster, pts.positions_m[g], pts.normals[g], s, eps, radius, optics, plane))
        for plane in planes
        for g in groups
    ]


class _CancelOnly(ForwardingControl):
    """A control that passes a cancel on but shows no progress (work beside the batches)."""

    def report(self, fraction: float, message: str = "") -> None:
        self.parent.check()

    def stage(self, start: float, stop: float) -> "_CancelOnly":
        return self


@dataclass
class _BatchState:
    """A worker's prepared job: its ray caster, photon tracer and estimators."""

    caster: RayCaster
    tracer: PhotonTracer
    estimators: list


@dataclass
class _SceneBase:
    """The scene and settings of a run: what a worker prepares (its ray caster and photon
    tracer) while the driver still computes direct light and the visibility tables."""

    key: str
    scene: Scene
    settings: LocalEstimationSettings

    def prepare(self, threads: int) -> tuple[RayCaster, PhotonTracer]:
        caster = RayCaster(self.scene.surfaces.triangles_m, threads=threads)
        return caster, self.tracer(caster, threads)

    def tracer(self, caster: RayCaster, threads: int) -> PhotonTracer:
        s = self.settings
        return PhotonTracer(
            self.scene.surfaces, caster, threads=threads, weight_floor=s.weight_floor, qmc_bounces=s.qmc_bounces
        )


@dataclass
class _BatchJob:
    """What one batch needs, picklable (shipped once per worker by the process and Ray backends):
    the scene and settings (`base`) and what the driver computed once for the run (disc radius,
    the exhaustive radius, the point groups, mirror planes and the visibility tables)."""

    key: str
    base: _SceneBase
    eps: float
    radius: float
    groups: list
    planes: list
    tables: list

    def prepare(self, threads: int, base_state: tuple | None = None) -> _BatchState:
        """`base_state`: what `base.prepare` gave (a worker that got the base early), else built."""
        caster, tracer = base_state if base_state is not None else self.base.prepare(threads)
        b = self.base
        estimators = _make_estimators(caster, b.scene, b.settings, self.eps, self.radius, self.groups, self.planes)
        for (_, est), table in zip(estimators, self.tables, strict=True):
            est.cull = table
        return _BatchState(caster, tracer, estimators)

    def local_state(self, caster: RayCaster, tracer: PhotonTracer, estimators: list, threads: int) -> _BatchState:
        """The driver's own state: its caster, estimators and tracer (a copy on `threads`)."""
        tracer = copy.copy(tracer)
        tracer.threads = threads
        return _BatchState(caster, tracer, estimators)

    def run(self, state: _BatchState, b: int) -> tuple[np.ndarray, int, int, float, int]:
        """Batch b: its own photons and estimates; returns ((P,) reflected lux, pairs, shadow rays,
        the wall seconds of its photon tracing, its collisions)."""
        s, scene = self.base.settings, self.base.scene
        stream = np.random.SeedSequence(s.seed, spawn_key=(b,))
        t0 = time.perf_counter()
        col = state.tracer.trace(scene.luminaires, s.photons_per_batch, seed=int(stream.generate_state(1)[0]))
        trace_s, hits = time.perf_counter() - t0, col.count
        # the collisions as Lambertian emitters (diffuse reflection, and diffuse transmission
        # on the far side), re-emitted flux / pi, lm
        y, ny, a, _, _ = diffuse_emitters(col)
        kept = a > 0.0
        y, ny, a = y[kept], ny[kept], a[kept] / np.pi
        glossy = None
        if np.any(scene.surfaces.optics.glossy):
            # the glossy lobes of the collisions (the light of mirrors: images, not kernels)
            rough = scene.surfaces.optics.roughness[col.triangle]
            g = np.flatnonzero((col.specular > 0.0) & (rough > 0.0))
            glossy = (col.position_m[g], col.normal[g], col.incoming[g], rough[g], col.flux_lm[g] * col.specular[g])
        del col
        estimate = np.zeros(scene.points.count)
        pairs = rays = 0
        for (g, shared), sub in zip(state.estimators, stream.spawn(len(state.estimators)), strict=True):
            estimator = copy.copy(shared)  # own counters: batches may run at once on one estimator
            estimator.pairs = estimator.rays = 0
            estimator._lock = threading.Lock()
            estimate[g] += estimator.batch_arrays(y, ny, a, sub)
            if glossy is not None:
                estimate[g] += estimator.glossy_arrays(*glossy, sub.spawn(1)[0])
            pairs += estimator.pairs
            rays += estimator.rays
        return estimate, pairs, rays, trace_s, hits

    def with_settings(self, settings: LocalEstimationSettings) -> "_BatchJob":
        """The same prepared job (tables, groups) for other batch sizes, seeds or stopping rules:
        its batches are then those of `settings` (the automatic method's stages)."""
        if settings == self.base.settings:
            return self
        base = _SceneBase(uuid.uuid4().hex, self.base.scene, settings)
        return _BatchJob(uuid.uuid4().hex, base, self.eps, self.radius, self.groups, self.planes, self.tables)


def local_estimation(
    scene: Scene,
    settings: LocalEstimationSettings | None = None,
    control: RunControl | None = None,
    caster: RayCaster | None = None,
    session_options: dict | None = None,
) -> LocalEstimationResult:
    """Direct (exact) + reflected (local estimates) illuminance at the scene's calculation points.

    `caster`: a RayCaster of `scene.surfaces` already built (the API's; building one for 300k
    triangles takes ~0.5 s), else one is built here. `session_options`: passed to the
    backend's session (`solver.backends`; tests: the ray backend's `kill_once`)."""
    s = settings or LocalEstimationSettings()
    control = control_or_default(control)
    start = time.perf_counter()
    with PreparedLocalEstimation(scene, s, control, caster, session_options) as prepared:
        return prepared.run(s, control, start)


def _validate(s: LocalEstimationSettings) -> None:
    if s.photons_per_batch <= 0 or s.max_batches <= 0:
        raise SceneError("photons per batch and batch count must be positive")
    if s.target_applies_to not in TARGET_MODES:
        raise SceneError(f"target error applies to {s.target_applies_to!r}: choose {' or '.join(TARGET_MODES)}")
    if s.backend not in BACKENDS:
        raise SceneError(f"unknown backend {s.backend!r}; choose one of {', '.join(BACKENDS)}")
    if s.photons_per_batch * s.max_batches > 2_000_000_000:
        raise SceneError(f"{s.photons_per_batch * s.max_batches:.3g} photons is beyond any sensible run")


#: the settings a prepared run's stages may change (the rest shapes its tables and estimators)
STAGE_FIELDS = ("photons_per_batch", "min_batches", "max_batches", "target_relative_error", "target_applies_to",
                "time_limit_s", "seed")  # fmt: skip


class PreparedLocalEstimation:
    """A local estimation's fixed part, done once: the backend's workers, the ray caster, the
    estimators with their visibility tables, and the exact direct light (on a thread of its
    own). Its batches then run in stages, each with its own batch size, seed and stopping rule
    (`STAGE_FIELDS`): `local_estimation` runs one; the automatic method runs its pilots and its
    final run on one prepared run, so the fixed part is paid once. A context manager: closing it
    stops the workers and waits for the direct light's thread."""

    def __init__(self, scene: Scene, s: LocalEstimationSettings, control, caster: RayCaster | None = None,
                 session_options: dict | None = None):  # fmt: skip
        _validate(s)
        self.settings = s
        threads = resolve_threads(s.threads)
        # The backend first (its workers start, get the scene and build their ray casters while
        # this process computes direct light and the visibility tables), closed whatever happens.
        base = _SceneBase(uuid.uuid4().hex, scene, s)
        self.session = open_session(s.backend, threads, s.address, **(session_options or {}))
        self.direct_job = None
        try:
            self.session.warm(base)
            self._prepare(scene, s, control, caster, base, threads)
        except BaseException:
            self.close()
            raise

    def _prepare(self, scene: Scene, s: LocalEstimationSettings, control, caster, base: _SceneBase, threads: int):
        if caster is None or caster.triangle_count != scene.surfaces.count:
            caster = RayCaster(scene.surfaces.triangles_m, threads=threads)
        pts = scene.points
        mfp = mean_free_path_m(scene)
        eps = s.epsilon_m if s.epsilon_m is not None else 0.005 * mfp
        eps = max(eps, 10.0 * caster.epsilon_m)
        tracer = PhotonTracer(
            scene.surfaces, caster, threads=threads, weight_floor=s.weight_floor, qmc_bounces=s.qmc_bounces
        )
        optics = scene.surfaces.optics
        radius = s.exhaustive_radius_m if s.exhaustive_radius_m is not None else 0.2 * mfp
        radius = max(radius, 2 * s.near_factor * eps)
        # one estimator per calculation surface: each filters the collisions its plane cannot see
        groups = [np.flatnonzero(pts.surface_id == k) for k in np.unique(pts.surface_id)]
        _check_grey_paths(scene)
        planes = mirror_planes(scene.surfaces.triangles_m, scene.surfaces.normals(), optics)
        # plane mirrors: the images of the points see the collisions by way of the mirror
        if len(planes) > MAX_MIRROR_PLANES:
            raise SceneError(
                f"{len(planes)} mirror or glass planes (curved mirrors or glass?): local estimation follows plane "
                f"mirrors by their images, at most {MAX_MIRROR_PLANES} (each costs a full estimate); use the photon "
                "map method, or give curved shiny surfaces a rough (glossy) or diffuse material"
            )
        cull = s.visibility_cull and not planes and not has_panes(optics)
        if cull:  # spatially compact point blocks (results go back through g)
            groups = [g[morton_order(pts.positions_m[g])] for g in groups]
        estimators = _make_estimators(caster, scene, s, eps, radius, groups, planes)
        if cull:
            _attach_visibility(estimators, tracer, scene, s, mfp)
        # Every batch is a function of the job and its index alone (its photons, its random streams):
        # whichever backend, worker or thread computes it, and in whatever order, it is the same.
        self.job = _BatchJob(uuid.uuid4().hex, base, eps, radius, groups, planes, [e.cull for _, e in estimators])
        self.local = self.job.local_state(caster, tracer, estimators, 1 if threads > 1 else threads)
        self.estimators, self.caster, self.scene = estimators, caster, scene
        # Direct light (exact; needed only for the target error and the result) on a thread of its
        # own while the batches run: it then costs no wall time of its own when cores are free.
        # Its progress is not shown (the batches' is), a cancel still reaches it.
        # (With one thread it runs first, here: a 1-thread run uses one thread.)
        direct_thread = ThreadPoolExecutor(1, thread_name_prefix="lucerna-direct")
        self.direct_job = direct_thread.submit(
            direct_illuminance_at, caster, pts.positions_m, pts.normals, scene.luminaires, s.split_factor,
            control=_CancelOnly(control), surfaces=scene.surfaces,
        )
        direct_thread.shutdown(wait=threads <= 1)

    def direct_lux(self) -> np.ndarray:
        """(P,) the exact direct light at the points, lux (waits for its thread)."""
        return self.direct_job.result().illuminance_lux

    def run(self, stage: LocalEstimationSettings, control, start: float | None = None,
            known: dict | None = None) -> LocalEstimationResult:  # fmt: skip
        """Batches of `stage` (the prepared settings with other `STAGE_FIELDS`) until its stopping
        rule. `known`: {index: batch value} of this very stage computed before (a stage run again
        with a higher batch limit goes on from them). `start`: the clock its time limit counts from."""
        _validate(stage)
        changed = {f.name for f in dataclasses.fields(stage) if getattr(stage, f.name) != getattr(self.settings, f.name)}
        if changed - set(STAGE_FIELDS):
            raise ValueError(f"a stage may change only {', '.join(STAGE_FIELDS)}, not {', '.join(sorted(changed))}")
        job = self.job.with_settings(stage)
        self.session.start(job, self.local)
        start = time.perf_counter() if start is None else start
        return _batch_rounds(stage, control, self.session, self.estimators, self.direct_job, start, known)

    def close(self) -> None:
        try:
            if self.direct_job is not None:
                self.direct_job.cancel()
                if not self.direct_job.cancelled():
                    self.direct_job.exception()  # waits: the caster outlives no thread using it
        finally:
            self.session.close()

    def __enter__(self) -> "PreparedLocalEstimation":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _batch_rounds(s: LocalEstimationSettings, control, session, estimators, direct_job, start: float,
                  known: dict | None = None):  # fmt: skip
    batches_start = time.perf_counter()
    values: dict[int, tuple] = dict(known or {})
    batch_pairs = batch_rays = 0
    batches: list[np.ndarray] = []
    reason = "batch limit"
    stage = control.stage(0.05, 1.0)
    # Rounds: without a target error or time limit every batch at once; else the first
    # min_batches, then a few at a time until the target error, the time limit or max_batches.
    early_stop = s.target_relative_error is not None or s.time_limit_s is not None
    b = 0
    while b < s.max_batches:
        if not early_stop:
            size = s.max_batches - b
        else:
            size = s.min_batches if b == 0 else min(s.max_batches - b, max(1, s.min_batches // 2))
        todo = [k for k in range(b, b + size) if k not in values]
        for k, value in session.results(todo):
            values[k] = value
            stage.report(len(values) / s.max_batches,
                         f"local estimations: {len(values) * s.photons_per_batch:,} photons")
        b += size
        batches = [values[k][0] for k in range(b)]
        if len(batches) >= s.min_batches:
            est = np.mean(batches, axis=0)
            se = np.std(batches, axis=0, ddof=1) / np.sqrt(len(batches))
            if s.target_relative_error is not None:
                total = direct_job.result().illuminance_lux + est
                if s.target_applies_to == "surface means":
                    stack = np.asarray(batches)
                    reached = all(
                        np.std(stack[:, g].mean(axis=1), ddof=1) / np.sqrt(len(batches))
                        <= s.target_relative_error * max(float(total[g].mean()), 1e-30)
                        for g, _ in estimators
                    )
                else:
                    floor = 1e-3 * max(float(np.mean(total)), 1e-30)
                    reached = bool(np.all(se <= s.target_relative_error * np.maximum(total, floor)))
                if reached:
                    reason = "target error reached"
                    break
            if s.time_limit_s is not None and time.perf_counter() - start > s.time_limit_s:
                reason = "time limit"
                break
    used = [values[k] for k in range(b)]
    batch_pairs = sum(v[1] for v in used)
    batch_rays = sum(v[2] for v in used)
    direct = direct_job.result().illuminance_lux
    stack = np.array(batches)
    reflected = stack.mean(axis=0)
    se = stack.std(axis=0, ddof=1) / np.sqrt(len(batches)) if len(batches) > 1 else np.full(len(reflected), np.inf)
    return LocalEstimationResult(
        illuminance_lux=direct + reflected,
        direct_lux=direct,
        reflected_lux=reflected,
        standard_error_lux=se,
        photons=s.photons_per_batch * len(batches),
        batches=len(batches),
        stop_reason=reason,
        pairs=batch_pairs + sum(e.pairs for _, e in estimators),
        shadow_rays=batch_rays + sum(e.rays for _, e in estimators),
        seconds=time.perf_counter() - start,
        batch_reflected_lux=stack,
        batch_seconds=time.perf_counter() - batches_start,
        batch_values={k: values[k] for k in range(b)},
        trace_seconds=float(sum(v[3] for v in used)),
        collisions=int(sum(v[4] for v in used)),
    )


@dataclass(frozen=True)
class LuminanceResult:
    #: (N,) luminance seen from each origin along its direction, cd/m^2 (0 where the ray escapes)
    luminance_cd_m2: np.ndarray
    standard_error_cd_m2: np.ndarray
    #: (N, 3) the surface point seen, metres (NaN where the ray escapes)
    surface_point_m: np.ndarray
    #: the illuminance estimate at the seen points (direct + reflected), lux
    illuminance: LocalEstimationResult


def luminance(
    scene: Scene,
    origins_m: np.ndarray,
    directions: np.ndarray,
    settings: LocalEstimationSettings | None = None,
    control: RunControl | None = None,
) -> LuminanceResult:
    """Double local estimation: luminance L(x, w) at any point x (on a surface or in the volume).

    The ray from x along w meets the surface at y*. The photon collisions y_i make a
    first local estimate at y* (kernel y_i -> y*), and the reflection at y* towards x
    a second one (the BRDF at y* for the direction from y_i and the direction to x):

        L(x, w) = sum_i Q_i k(y_i -> y*) f(y*; y_i -> y* -> x)  (+ the direct light at y*).

    For the diffuse surfaces of this model f = rho / pi for every pair, so the
    estimate is rho(y*) E(y*) / pi with E(y*) the local estimate of illuminance at
    y* on the side facing x (direct light exact). Luminaires are not geometry, so a
    ray never sees one (their luminance is not reported).
    """
    o = scene.surfaces.optics
    if not o.only_lambertian or np.any(o.diffuse != o.diffuse[:, :1]):
        raise SceneError(
            "luminance by double local estimation handles grey Lambertian surfaces only (rho E / pi at the "
            "surface seen); this scene has coloured, specular or transmitting materials"
        )
    origins = np.asarray(origins_m, np.float64).reshape(-1, 3)
    dirs = np.asarray(directions, np.float64).reshape(-1, 3)
    dirs = dirs / np.linalg.norm(dirs, axis=1, keepdims=True)
    caster = RayCaster(scene.surfaces.triangles_m)
    hits = caster.closest_hit(origins, dirs)
    seen = hits.hit
    y = origins[seen] + hits.distance_m[seen][:, None] * dirs[seen]
    n = scene.surfaces.normals()[hits.triangle[seen]]
    n = np.where((np.einsum("ij,ij->i", n, dirs[seen]) > 0.0)[:, None], -n, n)
    n_out = np.zeros(origins.shape[0])
    point = np.full(origins.shape, np.nan)
    point[seen] = y
    if not np.any(seen):
        empty = np.zeros(0)
        res = LocalEstimationResult(empty, empty, empty, empty, 0, 0, "nothing seen", 0, 0, 0.0)
        return LuminanceResult(n_out, n_out.copy(), point, res)
    sub = Scene(scene.surfaces, CalculationPoints(y, n), scene.luminaires)
    res = local_estimation(sub, settings, control)
    rho = scene.surfaces.reflectance[hits.triangle[seen]]
    lum = n_out.copy()
    se = n_out.copy()
    lum[seen] = rho * res.illuminance_lux / np.pi
    se[seen] = rho * res.standard_error_lux / np.pi
    return LuminanceResult(lum, se, point, res)


__all__ = [
    "LocalEstimationResult",
    "LocalEstimationSettings",
    "LuminanceResult",
    "local_estimation",
    "luminance",
]
