"""Multiple reflections by photon maps with final gathering (the paper's method 1), made progressive.

One run:

1. Set-up: exact direct light at the points (`direct.py`, except in the "paper" variant);
   on dense point sets an irradiance cache (`final_gather.build_cache`) picks the records
   where gathering is done, every other point interpolates them (a fixed linear map).
2. Passes. Each pass traces a fresh set of photons (`photon_tracer`, `batches` independent
   batches), builds a kd-tree map of their hits (`density.PhotonMap`), casts fresh jittered
   gather rays from every record (a hemisphere of C cells of equal projected solid angle,
   one ray each) and estimates the irradiance E(y) at each gather hit by surface-bound
   kernel density estimation with a boundary correction. The gather gives the reflected
   illuminance  E_refl(x) = (1/C) sum_c rho_c E(y_c)  (L = rho E / pi at the hit).
3. Progressive radii (probabilistic progressive photon mapping, Knaus & Zwicker 2011):
   the pass-1 radius r_1 of a point comes from its k nearest same-surface photons (the
   paper's fixed-count strategy; "radius": one fixed radius), pass p uses
   r_p^2 = r_1^2 prod_{i<p} (i + alpha) / (i + 1) with alpha = 0.7, and the result is the
   mean of the passes. This is Hachisuka's PPM update (accumulated flux scaled by the
   radius ratio) in a form whose passes are independent: the variance falls like N^-alpha
   and the kernel bias like N^(alpha - 1), so there is no bias floor; and since the gather
   rays are fresh every pass, the gather's sampling error falls with the passes too.
4. Standard error per point: photon noise from the batches of every pass (same radius,
   independent photons; passes x (batches - 1) degrees of freedom) plus the gather's
   sampling variance (collapsed strata, an upper bound), both carried through the cache's
   linear map. Not in it: the remaining kernel bias and the cache's interpolation error.
   Weighted means (`averages`, by default the mean over each calculation surface) get
   their own standard errors.

Variants (`PhotonMapSettings.variant`): what the map holds, and where direct light comes from.

* "global" (default): the map holds every hit, primary included (as the paper stores it)
  and supplies the radiance at the gather hits; direct light at the points is exact.
* "indirect": the map holds reflected photons only (bounce >= 1); direct light is exact at
  the points and at every gather hit (rho (E_direct(y) + E_map(y)) / pi), so the direct
  part is never blurred or noisy; costs hits x luminaires shadow rays every pass.
* "paper": as the paper's core: the map (every hit) also gives the direct light at the
  points, from the density of the primary hits there. Points on no surface (a virtual work
  plane) take exact direct light: no photon lands there.

benchmarks/photon_map.py compares them: "global" is as accurate as "indirect" on Sobolev's
planes and the paper's room at a fraction of the cost with many luminaires; "paper" is
noisier (the direct part of a point then rests on the photons near it alone).

Materials (`materials.py`; grey Lambertian scenes take the path above unchanged): the map
used by the gather holds what each collision re-emits diffusely (flux x rho_d on its side,
flux x tau_d on the far side; per channel in batches b * 3 + c where coloured surfaces lie
on gather paths), so the gather adds it without the hit's reflectance; gather rays continue
through mirrors, glossy lobes and clear panes (`final_gather.trace_gather_paths`, both
branches at a pane), and a glossy lobe's reflection of the direct light is added by
next-event estimation. Only the "global" variant handles such scenes.

`surface_illuminance` gives the irradiance at points on the scene's surfaces (vertices or
face corners, for a false-colour view of the whole model) straight from the map, without
gathering.
"""

from __future__ import annotations

import threading
import time
import warnings
from dataclasses import dataclass, field, fields, replace

import numpy as np
from scipy.spatial import cKDTree

from .control import ForwardingControl, RunControl, control_or_default
from .density import KERNELS, PhotonMap, SurfaceBoundary, probe_boundary
from .direct import direct_illuminance_at
from .final_gather import (
    GatherHits,
    IrradianceCache,
    build_cache,
    cast_gather_rays,
    collapsed_strata_variance,
    harmonic_mean_distance,
    trace_gather_paths,
)
from .materials import LUMINANCE_WEIGHTS
from .photon_tracer import Collisions, PhotonTracer, diffuse_emitters
from .raytrace import RayCaster
from .scene import Scene, SceneError
from .threads import in_background, resolve_threads

VARIANTS = ("indirect", "global", "paper")
STRATEGIES = ("count", "radius")


@dataclass(frozen=True)
class PhotonMapSettings:
    #: photons in total (an upper limit with a target error or a time limit)
    photons: int = 1_000_000
    #: photons per pass (all batches); None: about `hits_per_pass` collisions per pass
    photons_per_pass: int | None = None
    hits_per_pass: int = 1_500_000
    #: independent photon batches per pass (>= 2): the error estimate has passes x (batches - 1)
    #: degrees of freedom
    batches: int = 8
    #: what the map holds and where direct light comes from (see the module docstring)
    variant: str = "global"
    #: "count": pass-1 radius of the k nearest photons; "radius": a fixed pass-1 radius
    strategy: str = "count"
    #: k for the gather hits (fixed count), all batches of a pass together
    photons_per_kernel: int = 96
    #: k for estimates at the points themselves (the paper variant's direct light, surface values)
    photons_per_kernel_points: int = 200
    #: the fixed pass-1 radius (strategy "radius"), metres; None: the radius holding about k photons
    radius_m: float | None = None
    #: largest kernel radius, metres; None: 10 % of the scene's mean free path
    max_radius_m: float | None = None
    #: PPPM radius reduction: r_{p+1}^2 = r_p^2 (p + alpha) / (p + 1)
    alpha: float = 0.7
    kernel: str = "epanechnikov"
    #: surface-bound test: photon normal . point normal >= cos_tolerance, |offset| <= plane_tolerance r
    cos_tolerance: float = 0.9
    plane_tolerance: float = 0.1
    #: boundary correction by probe rays (directions around each point; bisection steps at open
    #: edges): "linear" (local-linear boundary kernel: no first-order bias at edges), "renormalise"
    #: (divide by the part of the kernel on the surface), or "none"
    boundary_correction: str = "linear"
    boundary_directions: int = 16
    open_edge_probes: int = 4
    #: gather grid side: side^2 cells (rays) per gathering point and pass, even; None: as many
    #: as fit `gather_rays` per pass over the gathering points (records), between 8 and 48
    gather_side: int | None = None
    gather_rays: int = 40_000
    #: fresh jittered gather rays every pass (the gather's error then falls with the passes too)
    gather_refresh: bool = True
    #: irradiance cache: "auto" (when points x cells exceed `cache_min_rays`), True, False
    cache: bool | str = "auto"
    cache_min_rays: int = 150_000
    #: Ward's accuracy a: records cover a x (harmonic mean distance)
    cache_accuracy: float = 0.3
    #: pilot rays per point for the harmonic mean distance: side^2
    cache_pilot_side: int = 6
    #: stop once every point's relative standard error is below this (None: use all photons)
    target_relative_error: float | None = None
    #: what the target applies to: "points" or "surface means" (each `averages` entry's standard
    #: error, by default each calculation surface's E_avg)
    target_applies_to: str = "points"
    #: stop after this wall time, seconds (checked after each pass)
    time_limit_s: float | None = None
    min_passes: int = 2
    split_factor: float = 10.0
    #: photon weights: absorption weighting down to this fraction of the emitted weight, then
    #: roulette (1.0: pure roulette with survival rho; see photon_tracer)
    weight_floor: float = 1.0
    #: bounces whose roulette and reflected direction come from the photons' scrambled Sobol'
    #: rows, jointly with emission (0: pseudo-random chains, stratified emission; see photon_tracer).
    #: Measured (benchmarks/photon_map.py --only options): no gain here, K = 8 leaves the batch
    #: (photon) SE of the room at 1e6 photons at 0.27 % (K = 0: 0.28 %) and Sobolev's within ~10 %:
    #: a kernel estimate's noise is the count of its ~100 nearest photons, which a global
    #: stratification of the chains hardly evens out. The weight floor 0.3 lowers the SE 1.3x at
    #: ~1.6x the time (more hits per photon): about break-even at equal time.
    qmc_bounces: int = 0
    seed: int = 0
    #: threads (0: every core); results do not depend on it
    threads: int = 0

    def validated(self) -> "PhotonMapSettings":
        if self.variant not in VARIANTS:
            raise SceneError(f"unknown photon map variant {self.variant!r}; choose one of {', '.join(VARIANTS)}")
        if self.strategy not in STRATEGIES:
            raise SceneError(f"unknown radius strategy {self.strategy!r}; choose one of {', '.join(STRATEGIES)}")
        if self.kernel not in KERNELS:
            raise SceneError(f"unknown kernel {self.kernel!r}; choose one of {', '.join(KERNELS)}")
        if int(self.photons) < 1000:
            raise SceneError(f"photon count {self.photons} is too small (at least 1,000)")
        if int(self.batches) < 2:
            raise SceneError("photon maps need at least 2 batches per pass (the error estimate)")
        if not 0.0 < self.alpha <= 1.0:
            raise SceneError(f"alpha {self.alpha} must lie in (0, 1]")
        if self.gather_side is not None and (self.gather_side < 2 or self.gather_side % 2):
            raise SceneError(f"gather_side {self.gather_side} must be an even number >= 2")
        if self.photons_per_kernel < 2 or self.photons_per_kernel_points < 2:
            raise SceneError("photons per kernel must be at least 2")
        if self.strategy == "radius" and self.radius_m is not None and not self.radius_m > 0.0:
            raise SceneError("the fixed radius must be positive")
        if self.max_radius_m is not None and not self.max_radius_m > 0.0:
            raise SceneError("the largest kernel radius must be positive")
        if (self.photons_per_pass is not None and self.photons_per_pass < 1000) or self.hits_per_pass < 1000:
            raise SceneError("a pass needs at least 1,000 photons (and hits)")
        if self.target_applies_to not in ("points", "surface means"):
            raise SceneError(f"target error applies to {self.target_applies_to!r}: choose points or surface means")
        if self.boundary_correction not in ("linear", "renormalise", "none"):
            raise SceneError(f"boundary correction {self.boundary_correction!r}: linear, renormalise or none")
        if not self.cache_accuracy > 0.0 or self.gather_rays < 1 or self.boundary_directions < 1:
            raise SceneError("cache accuracy, gather rays and boundary directions must be positive")
        if not 0.0 < self.weight_floor <= 1.0:
            raise SceneError(f"the roulette weight floor {self.weight_floor} must lie in (0, 1]")
        if not 0 <= int(self.qmc_bounces) <= 64 or int(self.qmc_bounces) != self.qmc_bounces:
            raise SceneError(f"quasi-random bounces {self.qmc_bounces} must be an integer in 0..64")
        return self


@dataclass(frozen=True)
class PhotonMapResult:
    #: (P,) illuminance at the calculation points = direct + reflected, lux
    illuminance_lux: np.ndarray
    direct_lux: np.ndarray
    reflected_lux: np.ndarray
    #: (P,) standard error of illuminance_lux, lux (photon noise + gather sampling)
    standard_error_lux: np.ndarray
    photons: int
    passes: int
    stop_reason: str
    seconds: float
    stats: dict = field(default_factory=dict)
    #: {name: (weighted mean, its standard error)}, lux
    averages: dict = field(default_factory=dict)
    #: values at the `surface_points` asked for (same passes), else None
    surface: "SurfaceIlluminance | None" = None


@dataclass(frozen=True)
class SurfaceIlluminance:
    """Irradiance at points on the scene's surfaces, straight from the photon map (no gathering)."""

    illuminance_lux: np.ndarray
    direct_lux: np.ndarray
    standard_error_lux: np.ndarray
    #: False where the point lies on no surface (its values are NaN)
    on_surface: np.ndarray
    photons: int
    passes: int
    stop_reason: str
    seconds: float
    stats: dict = field(default_factory=dict)
    #: {name: (weighted mean, its standard error)} over the points on surfaces, lux
    averages: dict = field(default_factory=dict)


def _clock() -> tuple[float, float]:
    """(wall, process CPU) seconds now."""
    return time.perf_counter(), time.process_time()


class _CheckOnly(ForwardingControl):
    """A stage run in the background: cancel passes on, its progress is not shown (it would move
    the bar back)."""

    def report(self, fraction: float, message: str = "") -> None:
        self.parent.check()


def mean_free_path_m(scene: Scene) -> float:
    """4 V / S of the scene's bounding box and surfaces: the mean chord of an enclosure."""
    lo, hi = scene.surfaces.bounds_m()
    volume = float(np.prod(np.maximum(hi - lo, 0.0)))
    area = float(scene.surfaces.areas_m2().sum())
    if volume > 0.0 and area > 0.0:
        return 4.0 * volume / area
    return max(float(np.linalg.norm(hi - lo)), 1.0)


def radius_factors(passes: int, alpha: float) -> np.ndarray:
    """s_p = r_p / r_1 for p = 1..passes (PPPM: r_{i+1}^2 = r_i^2 (i + alpha) / (i + 1))."""
    i = np.arange(1, max(passes, 1))
    return np.sqrt(np.concatenate([[1.0], np.cumprod((i + alpha) / (i + 1.0))]))


def on_surface_mask(caster: RayCaster, tri_normals, positions, normals, cos_tolerance: float) -> np.ndarray:
    """True where a point lies on a surface (a short ray back along -n meets a parallel triangle)."""
    h = 50.0 * caster.epsilon_m
    o = positions + h * normals
    hits = caster.closest_hit(o, np.ascontiguousarray(-normals))
    ok = hits.hit & (hits.distance_m <= 2.0 * h)
    tn = tri_normals[np.maximum(hits.triangle, 0)]
    return ok & (np.abs(np.einsum("ij,ij->i", tn, normals)) >= cos_tolerance)


class _Run:
    """Shared state of one progressive run: the ray caster, the tracer, the random streams, timers."""

    def __init__(self, scene: Scene, s: PhotonMapSettings, control, caster: RayCaster | None = None):
        """`caster`: the caller's caster of these surfaces (one Embree build per run), else a new one."""
        self.scene, self.s, self.control = scene, s, control
        self.surfaces = scene.surfaces
        self.threads = resolve_threads(s.threads)
        if caster is None or caster.threads != self.threads or caster.triangle_count != scene.surfaces.count:
            caster = RayCaster(scene.surfaces.triangles_m, threads=self.threads)
        self.caster = caster
        # the scene's mean free path (areas, bounds) beside the tracer's set-up (normals): independent
        mfp = in_background(lambda: mean_free_path_m(scene), self.threads)
        self.tracer = PhotonTracer(
            scene.surfaces, self.caster, threads=self.threads, weight_floor=s.weight_floor, qmc_bounces=int(s.qmc_bounces)
        )
        optics = scene.surfaces.optics
        #: grey Lambertian surfaces everywhere: the map of arriving flux and rho at the gather hit
        #: (as before); otherwise a map of what each collision re-emits diffusely, and gather paths
        #: through mirrors, glossy lobes and panes (`final_gather.trace_gather_paths`)
        self.plain = self.tracer.lambertian and not self.tracer.coloured
        #: channels kept apart in the emitter map: 3 where coloured surfaces lie on gather paths
        self.channels = 3 if (self.tracer.coloured and not self.tracer.lambertian) else 1
        if not self.plain and s.variant != "global":
            raise SceneError(
                f"photon map variant {s.variant!r} handles grey Lambertian scenes only; this scene has "
                "coloured, specular or transmitting materials: use the 'global' variant"
            )
        self.optics = optics
        self.tri_normals = self.tracer.normals
        self.tri_anchor = scene.surfaces.triangles_m[:, 0].astype(np.float64)
        root = np.random.SeedSequence(int(s.seed))
        # streams: 0 photons (pilot, then one child per pass), 1 gather jitter, 2 boundary probes,
        # 3 cache, 4 radius subsamples
        self.streams = root.spawn(5)
        self.gather_rng = np.random.default_rng(self.streams[1])
        self.probe_rng = np.random.default_rng(self.streams[2])
        self.radius_rng = np.random.default_rng(self.streams[4])
        self.mfp = mfp.result()
        self.r_cap = s.max_radius_m if s.max_radius_m is not None else 0.1 * self.mfp
        self.r_min = 20.0 * self.caster.epsilon_m
        self.times = {"direct": 0.0, "gather": 0.0, "trace": 0.0, "maps": 0.0, "density": 0.0, "probes": 0.0}
        #: process CPU seconds per stage (all threads): cpu / wall is the cores a stage kept busy
        self.cpu = dict.fromkeys(self.times, 0.0)
        self.stats: dict = {"probe_rays": 0, "direct_pairs": 0}
        #: stages run beside each other (`threads.in_background`): their timers and counters add up under it
        self._lock = threading.Lock()

    def lap(self, stage: str, since: tuple[float, float]):
        """Add the wall and CPU time since `since` (a `_clock()`) to `stage`."""
        wall, cpu = _clock()
        with self._lock:
            self.times[stage] += wall - since[0]
            self.cpu[stage] += cpu - since[1]

    def count(self, key: str, n: int):
        with self._lock:
            self.stats[key] = self.stats.get(key, 0) + int(n)

    def direct_at(self, positions, normals, control=None) -> np.ndarray:
        if positions.shape[0] == 0:
            return np.zeros(0)
        t = _clock()
        d = direct_illuminance_at(
            self.caster, positions, normals, self.scene.luminaires, self.s.split_factor, control=control,
            surfaces=self.scene.surfaces,
        ).illuminance_lux
        self.lap("direct", t)
        self.count("direct_pairs", positions.shape[0] * len(self.scene.luminaires))
        return d

    def photons_per_pass(self) -> int:
        s = self.s
        total = int(s.photons)
        if s.photons_per_pass is not None:
            m = int(s.photons_per_pass)
        else:
            pilot_n = 4096
            col = self.tracer.trace(
                self.scene.luminaires, pilot_n, seed=int(self.streams[0].generate_state(1)[0]), batches=1
            )
            per_photon = max(col.count / pilot_n, 1e-3)
            m = int(s.hits_per_pass / per_photon)
            self.stats["hits_per_photon"] = round(per_photon, 3)
        m = max(s.batches * 1000, min(m, total))
        return int(m - m % s.batches)

    def build_maps(self, col: Collisions, need_direct_map: bool, need_flux_map: bool = True) -> dict:
        """The pass's maps; their kd-trees are built in the background (`PhotonMap(background=True)`):
        the gather rays, the subsample radii and the boundary probes need only the photons."""
        s = self.s
        t = _clock()
        kw = {
            "kernel": s.kernel, "plane_tolerance": s.plane_tolerance, "cos_tolerance": s.cos_tolerance,
            "workers": self.threads, "check": self.control.check, "background": True,
        }  # fmt: skip
        useful = col.flux_lm > 0.0
        sel = useful & (col.bounce >= 1) if s.variant == "indirect" else useful
        if sel.all():  # every collision: the arrays themselves (no copies on the critical path)
            sel = slice(None)
        maps = {}
        if self.plain or need_flux_map:  # the arriving flux (irradiance); else only the emitters
            maps["main"] = PhotonMap(col.position_m[sel], col.normal[sel], col.flux_lm[sel], col.batch[sel], s.batches, **kw)
        if not self.plain:
            maps["emitters"] = self.emitter_map(col, kw)
        if need_direct_map:
            sel = useful & (col.bounce == 0)
            maps["primary"] = PhotonMap(
                col.position_m[sel], col.normal[sel], col.flux_lm[sel], col.batch[sel], s.batches, **kw
            )
        self.lap("maps", t)
        return maps

    def emitter_map(self, col: Collisions, kw: dict) -> PhotonMap:
        """The map of what the collisions re-emit diffusely (photopic lm, or per channel in
        batches b * 3 + c, each channel's flux times its luminance weight)."""
        y, ny, a, batch, index = diffuse_emitters(col)
        if self.channels == 1:
            keep = a > 0.0
            return PhotonMap(y[keep], ny[keep], a[keep], batch[keep], self.s.batches, **kw)
        n_col = col.count
        rgb = col.channel_flux_lm()[index] * LUMINANCE_WEIGHTS
        lobe = np.where((np.arange(index.size) < n_col)[:, None], self.optics.diffuse[col.triangle[index]],
                        self.optics.diffuse_transmittance[col.triangle[index]])  # fmt: skip
        value = (rgb * lobe).ravel()
        slot = (batch[:, None] * 3 + np.arange(3)[None, :]).ravel()
        keep = value > 0.0
        rep = np.repeat(np.arange(index.size), 3)[keep]
        return PhotonMap(y[rep], ny[rep], value[keep], slot[keep], 3 * self.s.batches, **kw)

    def first_radius(self, positions, normals, k: int, pmap: PhotonMap, sample_k: int = 12) -> np.ndarray:
        s = self.s
        if s.strategy == "radius":
            if s.radius_m is not None:
                r = float(s.radius_m)
            else:
                # the radius at which a uniform field over all surfaces would hold k photons
                area = float(self.surfaces.areas_m2().sum())
                r = float(np.sqrt(k * area / (np.pi * max(pmap.count, 1))))
            return np.full(positions.shape[0], min(max(r, self.r_min), self.r_cap))
        t = _clock()
        r = pmap.knn_radius(positions, normals, k, self.r_cap, self.r_min, rng=self.radius_rng, sample_k=sample_k)
        self.lap("density", t)
        return r

    def probe(self, positions, normals, triangles, reach) -> SurfaceBoundary:
        s = self.s
        if s.boundary_correction == "none":
            return SurfaceBoundary.none(positions.shape[0])
        t = _clock()
        b = probe_boundary(
            self.caster, positions, normals, reach, self.probe_rng,
            triangles_m=self.surfaces.triangles_m, tri_index=triangles, tri_normals=self.tri_normals,
            plane_tolerance=s.plane_tolerance, cos_tolerance=s.cos_tolerance,
            directions=s.boundary_directions, open_probes=s.open_edge_probes,
        )  # fmt: skip
        self.lap("probes", t)
        self.count("probe_rays", b.rays)
        return b


@dataclass
class _Site:
    """Estimation points with their pass-1 radius and boundary (fixed for the run)."""

    positions: np.ndarray
    normals: np.ndarray
    triangle: np.ndarray
    k: int
    r1: np.ndarray | None = None
    boundary: SurfaceBoundary | None = None
    #: neighbours counted in the random subsample that sets the radius (its noise ~1/sqrt)
    sample_k: int = 48

    def prepare(self, run: _Run, pmap: PhotonMap, factor: float):
        """The pass-1 radius and the boundary probes (each once): they need the map's photons, not
        its kd-tree, so they run while that is built."""
        if self.r1 is None:
            # fixed points keep this radius for the whole run: a less noisy one is worth its cost
            self.r1 = run.first_radius(self.positions, self.normals, self.k, pmap, self.sample_k)
        if self.boundary is None:  # probed once, as far as the largest radius this site will use
            self.boundary = run.probe(self.positions, self.normals, self.triangle, np.maximum(self.r1 * factor, run.r_min))

    def estimate(self, run: _Run, pmap: PhotonMap, factor: float) -> np.ndarray:
        """(N, batches) irradiance at the points for a pass with radius r_1 x factor."""
        self.prepare(run, pmap, factor)
        r = np.maximum(self.r1 * factor, run.r_min)
        t = _clock()
        beta = None
        if run.s.boundary_correction == "linear":
            frac, beta = self.boundary.linear_correction_blocks(r, run.s.kernel, run.threads)
        else:
            frac = self.boundary.fraction(r, run.s.kernel)
        out = pmap.estimate(self.positions, self.normals, r, frac, expected_count=self.k * factor**2, beta=beta)
        run.lap("density", t)
        return out


class _Gather:
    """Final gathering at the cache records; fresh jittered rays every pass (or fixed ones)."""

    def __init__(self, run: _Run, control):
        s, scene = run.s, run.scene
        pts = scene.points
        t = _clock()
        use_cache = s.cache is True or (s.cache == "auto" and pts.count * 256 > s.cache_min_rays)
        if use_cache:
            rng_c = np.random.default_rng(run.streams[3])
            hmd = harmonic_mean_distance(run.caster, pts.positions_m, pts.normals, s.cache_pilot_side, rng_c)
            lo, hi = scene.surfaces.bounds_m()
            radius = np.minimum(s.cache_accuracy * hmd, 0.1 * float(np.linalg.norm(hi - lo)))
            self.cache = build_cache(pts.positions_m, pts.normals, pts.surface_id, radius, rng_c)
        else:
            self.cache = IrradianceCache.every_point(pts.count)
        self.records = self.cache.records
        self.side = s.gather_side or gather_side_for(self.records.size, s.gather_rays)
        self.cells = self.side * self.side
        self.run = run
        self.hits: GatherHits | None = None
        self.site: _Site | None = None
        self.hit_direct: np.ndarray | None = None
        #: pass 1's hits and radii: later passes' hits take the median radius of their nearest
        #: same-surface pass-1 hits (the photon density per pass does not change); [kd-tree (built
        #: when a second pass first needs it: a one-pass run never does), positions, normals, r1]
        self.radius_field: list | None = None
        run.lap("gather", t)
        with run._lock:
            run.stats.update(records=int(self.records.size), gather_side=self.side)

    def cast(self, control) -> bool:
        """New gather rays (every pass with `gather_refresh`, else once; False: none cast). Needs
        no photon map: runs beside the pass's kd-tree builds."""
        run, s = self.run, self.run.s
        if self.hits is not None and not s.gather_refresh:
            return False
        t = _clock()
        pts = run.scene.points
        rec = self.records
        if run.plain:
            self.hits = cast_gather_rays(
                run.caster, run.tri_normals, run.tri_anchor, run.surfaces.reflectance,
                pts.positions_m[rec], pts.normals[rec], self.side, run.gather_rng, check=control.check,
            )  # fmt: skip
        else:
            self.hits = trace_gather_paths(
                run.caster, run.tri_normals, run.tri_anchor, run.optics,
                pts.positions_m[rec], pts.normals[rec], self.side, run.gather_rng, check=control.check,
                luminaires=run.scene.luminaires,
            )  # fmt: skip
        run.lap("gather", t)
        run.count("gather_rays", self.hits.rays)
        self.site = _Site(self.hits.position_m, self.hits.normal, self.hits.triangle, s.photons_per_kernel, sample_k=12)
        if s.variant == "indirect":
            self.hit_direct = run.direct_at(self.hits.position_m, self.hits.normal, control)
        return True

    def fit_radius(self, pmap: PhotonMap):
        """Passes after the first: the new hits' radii from pass 1's (`radius_field`)."""
        if self.radius_field is not None:
            self.site.r1 = self._radius_from_field(self.site.positions, self.site.normals, pmap)

    def _radius_from_field(self, positions, normals, pmap: PhotonMap) -> np.ndarray:
        if self.radius_field[0] is None:
            self.radius_field[0] = cKDTree(self.radius_field[1])
        tree, _, nrm, r1 = self.radius_field
        k = int(min(8, r1.size))
        _, idx = tree.query(positions, k=k, workers=self.run.threads)
        idx = idx.reshape(positions.shape[0], k)
        agree = np.einsum("ijk,ik->ij", nrm[idx], normals) >= self.run.s.cos_tolerance
        vals = np.where(agree, r1[idx], np.nan)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN rows: handled below
            r = np.nanmedian(vals, axis=1)
        missing = ~np.isfinite(r)
        if np.any(missing):  # a surface pass 1 never gathered from: its own k nearest photons
            r[missing] = self.run.first_radius(positions[missing], normals[missing], self.run.s.photons_per_kernel, pmap)
        return r

    def prepare(self, pmap: PhotonMap, factor: float):
        """The hits' radii (and pass 1's radius field) and boundary probes: no kd-tree of the map needed."""
        # refreshed rays: the pass's own kNN radius (times the PPPM factor); fixed rays: pass 1's
        fresh = self.site.r1 is None
        self.site.prepare(self.run, pmap, factor)
        if fresh and self.run.s.strategy == "count":
            self.radius_field = [None, self.site.positions, self.site.normals, self.site.r1]

    def estimate(self, pmap: PhotonMap, factor: float):
        """Per-batch reflected illuminance at the records (R, B) and the pass's rho E per cell."""
        h = self.hits
        self.prepare(pmap, factor)
        e = self.site.estimate(self.run, pmap, factor)
        if self.hit_direct is not None:
            e = e + self.hit_direct[:, None]
        if self.run.plain:
            lval = h.reflectance[:, None] * e  # rho E = pi L, per batch
        elif self.run.channels == 1:  # the emitter map: pi L already; grey paths: Y(T) = 1
            lval = e * (h.throughput @ LUMINANCE_WEIGHTS)[:, None]
        else:  # per channel (batches b * 3 + c), weighted by the path's throughput in that channel
            e3 = e.reshape(e.shape[0], -1, 3)
            lval = np.einsum("hbc,hc->hb", e3, h.throughput)
        n_rec = self.records.size
        g = np.stack([np.bincount(h.point, lval[:, b], n_rec) for b in range(lval.shape[1])], axis=1) / h.cells
        # paths may leave several records per cell (bincount: the sums of np.add.at, far faster)
        cell = np.bincount(h.point * h.cells + h.cell, lval.mean(axis=1), n_rec * h.cells).reshape(n_rec, h.cells)
        if h.glossy_direct is not None:  # the same in every batch (no photons in it)
            gp, gc, gv = h.glossy_direct
            g += (np.bincount(gp, gv, n_rec) / h.cells)[:, None]
            np.add.at(cell, (gp, gc), gv)
        return g, cell


def _solve(scene: Scene, s: PhotonMapSettings, control, gather: bool, surface=None, averages=None,
           surface_averages=None, caster: RayCaster | None = None, direct_lux=None, checkpoint=None,
           setup_checkpoint=None):  # fmt: skip
    """The progressive loop shared by `photon_map` and `surface_illuminance`.

    `averages` / `surface_averages`: {name: weights over the calculation points / the surface
    points}; their weighted means get their own standard errors (not the points' combined).
    `direct_lux`: the exact direct light at the points, computed before (the automatic method's
    local estimation pilot did), else computed here. `checkpoint(info)`: called after every pass
    from `min_passes` on that does not end the run, with what the run has measured (the
    automatic method decides there whether to go on; it raises to stop the run).
    `setup_checkpoint(info)`: called once with final gathering, after its set-up and before pass
    1's photons, with the sites a pass estimates at (the automatic method predicts the first
    pass's cost from them; it raises to stop the run before that pass is paid for).
    """
    start = time.perf_counter()
    run = _Run(scene, s, control, caster)
    stats = run.stats
    B = s.batches
    pts = scene.points
    n_pts = pts.count if gather else 0
    # --- fixed parts: direct light at the points, the cache, estimation sites ---------------
    direct_x = np.zeros(n_pts)
    direct_job = gather_job = None
    on_surf_x = np.zeros(n_pts, bool)
    sites: dict[str, _Site] = {}
    g = None
    if gather:
        if s.variant == "paper":
            on_surf_x = on_surface_mask(run.caster, run.tri_normals, pts.positions_m, pts.normals, s.cos_tolerance)
            off = ~on_surf_x
            if np.any(off):
                direct_x[off] = run.direct_at(pts.positions_m[off], pts.normals[off], control.stage(0.0, 0.05))
            if np.any(on_surf_x):
                sel = np.flatnonzero(on_surf_x)
                sites["points"] = _Site(
                    pts.positions_m[sel], pts.normals[sel], np.full(sel.size, -1), s.photons_per_kernel_points
                )
            g = _Gather(run, control)
        else:
            # the cache (its own random stream) and the exact direct light at the points (needed
            # only when pass 1 is summed up; handed over by the automatic method's local estimation
            # pilot) in the background: the pilot, then pass 1's photons, queue behind them on the
            # cores they leave free (`threads.in_background`)
            gather_job = in_background(lambda: _Gather(run, control), run.threads)
            if direct_lux is not None:
                direct_x = np.asarray(direct_lux, np.float64).reshape(n_pts)
            else:
                direct_job = in_background(
                    lambda: run.direct_at(pts.positions_m, pts.normals, _CheckOnly(control)), run.threads
                )
        control.report(0.08, "final gather set-up")
    surf_direct = None
    if surface is not None:
        surf_pos, surf_nrm, surf_tri, surf_mode = surface
        sites["surface"] = _Site(surf_pos, surf_nrm, surf_tri, s.photons_per_kernel_points)
        if surf_mode == "exact":
            surf_direct = run.direct_at(surf_pos, surf_nrm, control.stage(0.05, 0.1))
    control.report(0.1, "photon passes")
    m = run.photons_per_pass()
    if gather_job is not None:
        g = gather_job.result()
    # whole passes of equal size that add up to (about) the photons asked for
    max_passes = max(1, int(round(int(s.photons) / m)))
    per_batch = max(1, int(s.photons) // (max_passes * B))
    m = per_batch * B
    factors = radius_factors(max_passes, s.alpha)
    pass_streams = run.streams[0].spawn(max_passes)  # pass p's photons: the same whatever the pass count
    n_rec = g.records.size if gather else 0
    if setup_checkpoint is not None and gather:
        point_sites = sites["points"].positions.shape[0] if "points" in sites else 0
        setup_checkpoint({
            "photons_per_pass": m, "records": int(n_rec), "sites": int(n_rec * g.cells + point_sites),
            "probe_directions": int(s.boundary_directions), "setup_s": time.perf_counter() - start,
        })  # fmt: skip
    acc = {
        "total": np.zeros(n_pts), "refl": np.zeros(n_pts), "dir": np.zeros(n_pts), "var": np.zeros(n_pts),
        "vg": np.zeros(n_rec), "cell": np.zeros((n_rec, g.cells)) if gather and not s.gather_refresh else None,
        "surf": np.zeros(0), "surf_var": np.zeros(0),
    }  # fmt: skip
    if surface is not None:
        acc["surf"] = np.zeros(surf_pos.shape[0])
        acc["surf_var"] = np.zeros(surf_pos.shape[0])
    def normalised(weights):
        return {k: np.asarray(w, np.float64) / max(float(np.sum(w)), 1e-300) for k, w in (weights or {}).items()}

    avg_w, savg_w = normalised(averages), normalised(surface_averages)
    acc["avg"], acc["avg_var"] = dict.fromkeys(avg_w, 0.0), dict.fromkeys(avg_w, 0.0)
    acc["savg"], acc["savg_var"] = dict.fromkeys(savg_w, 0.0), dict.fromkeys(savg_w, 0.0)
    reason = "photon limit"
    passes = 0
    stage = control.stage(0.1, 1.0)
    passes_start = time.perf_counter()
    for p in range(max_passes):
        sub = stage.stage(p / max_passes, (p + 1) / max_passes)
        t = _clock()
        col = run.tracer.trace(
            scene.luminaires, per_batch, seed=int(pass_streams[p].generate_state(1)[0]), batches=B,
            control=sub.stage(0.0, 0.5),
        )  # fmt: skip
        run.lap("trace", t)
        # the kd-trees are built in the background; meanwhile the pass's gather rays, their radii
        # (from a subsample's own tree) and the boundary probes, which need only the photons
        maps = run.build_maps(col, need_direct_map="points" in sites, need_flux_map=surface is not None)
        cast = g.cast(sub.stage(0.5, 0.6)) if gather else False
        stats["escaped_lm_per_batch"] = round(col.escaped_lm / B, 6)
        del col
        stats.setdefault("map_photons_per_pass", (maps["main"] if run.plain else maps["emitters"]).count)
        f = float(factors[p])
        if gather:
            gmap = maps["main"] if run.plain else maps["emitters"]
            if cast:
                g.fit_radius(gmap)
            g.prepare(gmap, f)
        if "points" in sites:
            sites["points"].prepare(run, maps["primary"], f)
        if surface is not None:
            sites["surface"].prepare(run, maps["main"], f)
        sub.report(0.6, "density estimation")
        if gather:
            g_b, cell = g.estimate(gmap, f)  # (R, B), (R, C)
            sub.report(0.9, "final gathering")
            if direct_job is not None:
                direct_x, direct_job = direct_job.result(), None
            refl_b = g.cache.weights @ g_b  # (P, B)
            dir_b = np.repeat(direct_x[:, None], B, axis=1)
            if "points" in sites:
                dir_b[on_surf_x] = sites["points"].estimate(run, maps["primary"], f)
            tot_b = dir_b + refl_b
            acc["total"] += tot_b.mean(axis=1)
            acc["refl"] += refl_b.mean(axis=1)
            acc["dir"] += dir_b.mean(axis=1)
            acc["var"] += tot_b.var(axis=1, ddof=1) / B
            for k, w in avg_w.items():
                v = w @ tot_b
                acc["avg"][k] += float(v.mean())
                acc["avg_var"][k] += float(v.var(ddof=1)) / B
            if s.gather_refresh:
                acc["vg"] += collapsed_strata_variance(cell, g.side)
            else:
                acc["cell"] += cell
        if surface is not None:
            e = sites["surface"].estimate(run, maps["main"], f)
            acc["surf"] += e.mean(axis=1)
            acc["surf_var"] += e.var(axis=1, ddof=1) / B
            for k, w in savg_w.items():
                v = w @ (e + (surf_direct[:, None] if surf_direct is not None else 0.0))
                acc["savg"][k] += float(v.mean())
                acc["savg_var"][k] += float(v.var(ddof=1)) / B
        passes = p + 1
        # the kd-tree builds (beside the gather rays, radii and probes on 2+ threads; in "maps" on one)
        stats["kd_tree_s"] = round(stats.get("kd_tree_s", 0.0) + sum(pm.build_seconds for pm in maps.values()), 3)
        stats["neighbours"] = stats.get("neighbours", 0) + sum(pm.neighbours_visited for pm in maps.values())
        sub.report(1.0, f"photon maps: {passes * m:,} photons")
        if passes < min(s.min_passes, max_passes):
            continue
        if s.target_relative_error is not None:
            if s.target_applies_to == "surface means":
                means = _averages(acc, passes, g, s, avg_w) if gather else {
                    k: (acc["savg"][k] / passes, float(np.sqrt(acc["savg_var"][k])) / passes) for k in savg_w
                }  # fmt: skip
                reached = bool(means) and all(e <= s.target_relative_error * max(v, 1e-30) for v, e in means.values())
            else:
                if gather:
                    est, se = _finish_gather(acc, passes, g, s)[0::3]
                else:
                    est = acc["surf"] / passes + (surf_direct if surf_direct is not None else 0.0)
                    se = np.sqrt(acc["surf_var"]) / passes
                floor = 1e-3 * max(float(np.mean(est)) if est.size else 0.0, 1e-30)
                reached = bool(np.all(se <= s.target_relative_error * np.maximum(est, floor)))
            if reached:
                reason = "target error reached"
                break
        if s.time_limit_s is not None and time.perf_counter() - start > s.time_limit_s:
            reason = "time limit"
            break
        if checkpoint is not None and passes < max_passes and gather:
            est, se = _finish_gather(acc, passes, g, s)[0::3]
            checkpoint({
                "passes": passes, "photons_per_pass": m, "max_passes": max_passes,
                "setup_s": passes_start - start, "passes_s": time.perf_counter() - passes_start,
                "illuminance_lux": est, "standard_error_lux": se,
                "surface_means_lux": _averages(acc, passes, g, s, avg_w), "times_s": dict(run.times),
            })  # fmt: skip
    stats.update(
        photons_per_pass=m, passes=passes, final_radius_factor=round(float(factors[passes - 1]), 4),
        times_s={k: round(v, 3) for k, v in run.times.items()},
        cpu_s={k: round(v, 3) for k, v in run.cpu.items()},
    )  # fmt: skip
    for name, site in list(sites.items()) + ([("hits", g.site)] if gather else []):
        if site is not None and site.r1 is not None and site.r1.size:
            stats[f"median_r1_{name}_m"] = round(float(np.median(site.r1)), 5)
    out = {"passes": passes, "photons": passes * m, "reason": reason, "stats": stats, "start": start}
    if gather:
        out["gather"] = _finish_gather(acc, passes, g, s)
    if surface is not None:
        out["surface"] = (acc["surf"] / passes, np.sqrt(acc["surf_var"]) / passes, surf_direct)
    out["averages"] = _averages(acc, passes, g, s, avg_w) if gather else {}
    out["surface_averages"] = {
        k: (acc["savg"][k] / passes, float(np.sqrt(acc["savg_var"][k])) / passes) for k in savg_w
    }
    return out


def gather_side_for(points: int, rays: int) -> int:
    """The even grid side whose side^2 cells per point fit `rays` in total (8 .. 48)."""
    side = int(np.sqrt(rays / max(points, 1)))
    return int(min(48, max(8, side - side % 2)))


def _averages(acc, passes: int, g: _Gather, s: PhotonMapSettings, weights: dict) -> dict:
    """{name: (weighted mean, its standard error)} after `passes` passes: photon noise of the
    mean from the batches, plus the records' gather variance through the cache's linear map."""
    v_gather = _gather_variance(acc, passes, g, s)
    out = {}
    for k, w in weights.items():
        var = acc["avg_var"][k] / passes**2 + float((g.cache.weights.T @ w) ** 2 @ v_gather)
        out[k] = (acc["avg"][k] / passes, float(np.sqrt(var)))
    return out


def _gather_variance(acc, passes: int, g: _Gather, s: PhotonMapSettings) -> np.ndarray:
    """Sampling variance of each record's gathered value (records' rays are independent)."""
    if s.gather_refresh:
        return acc["vg"] / passes**2  # independent jitter every pass
    return collapsed_strata_variance(acc["cell"] / passes, g.side)  # the same rays every pass


def _finish_gather(acc, passes: int, g: _Gather, s: PhotonMapSettings):
    """(total, reflected, direct, standard error) at the points after `passes` passes.

    Variance = photon noise (the batches of each pass) + the gather's sampling variance,
    carried through the cache's linear map (records are independent: sum_j W_xj^2 V_j).
    """
    total = acc["total"] / passes
    refl = acc["refl"] / passes
    direct = acc["dir"] / passes
    var_photon = acc["var"] / passes**2
    var_gather = g.cache.weights.power(2) @ _gather_variance(acc, passes, g, s)
    return total, refl, direct, np.sqrt(var_photon + var_gather)


def photon_map(
    scene: Scene,
    settings: PhotonMapSettings | None = None,
    control: RunControl | None = None,
    averages: dict[str, np.ndarray] | None = None,
    surface_points: tuple | None = None,
    surface_averages: dict[str, np.ndarray] | None = None,
    caster: RayCaster | None = None,
    direct_lux: np.ndarray | None = None,
    checkpoint=None,
    setup_checkpoint=None,
) -> PhotonMapResult:
    """Illuminance at the scene's calculation points by progressive photon maps with final gathering.

    `averages` = {name: weights over the points}: weighted means with their own standard
    errors in `result.averages` (default: the mean over each calculation surface).
    `surface_points` = (positions, normals[, triangles]): values on the scene's surfaces from
    the same passes (see `surface_illuminance`; direct light from the map, or exact in the
    indirect variant) in `result.surface`, with `surface_averages` over them. `caster`: a
    RayCaster of the scene's surfaces to reuse (else one is built). `direct_lux`, `checkpoint`,
    `setup_checkpoint`: see `_solve` (the automatic method's).
    """
    s = (settings or PhotonMapSettings()).validated()
    control = control_or_default(control)
    if scene.points.count == 0:
        raise SceneError("the scene has no calculation points (add a calculation surface)")
    if not scene.luminaires:
        raise SceneError("the scene has no luminaires")
    if averages is None:
        pts = scene.points
        averages = {
            name: (pts.surface_id == k).astype(np.float64)
            for k, name in enumerate(pts.surface_names)
            if np.any(pts.surface_id == k)
        }
    surface = prepared = None
    if surface_points is not None:
        mode = "exact" if s.variant == "indirect" else "map"
        prepared = _surface_points(scene, s, *surface_points)
        surface = prepared.site_args(mode)
        surface_averages = prepared.weights(surface_averages)
    out = _solve(scene, s, control, gather=True, surface=surface, averages=averages,
                 surface_averages=surface_averages, caster=caster, direct_lux=direct_lux, checkpoint=checkpoint,
                 setup_checkpoint=setup_checkpoint)  # fmt: skip
    total, refl, dirmap, se = out["gather"]
    seconds = time.perf_counter() - out["start"]
    return PhotonMapResult(
        illuminance_lux=total, direct_lux=dirmap, reflected_lux=refl, standard_error_lux=se,
        photons=out["photons"], passes=out["passes"], stop_reason=out["reason"],
        seconds=seconds, stats=out["stats"], averages=out["averages"],
        surface=None if prepared is None else prepared.result(out, seconds),
    )  # fmt: skip


@dataclass
class _SurfacePoints:
    positions: np.ndarray
    normals: np.ndarray
    triangles: np.ndarray
    on: np.ndarray
    mode: str = "map"

    def site_args(self, mode: str):
        self.mode = mode
        idx = np.flatnonzero(self.on)
        return self.positions[idx], self.normals[idx], self.triangles[idx], mode

    def weights(self, averages):
        idx = np.flatnonzero(self.on)
        return {k: np.asarray(w, np.float64).reshape(-1)[idx] for k, w in (averages or {}).items()}

    def result(self, out, seconds) -> SurfaceIlluminance:
        e, se, d = out["surface"]
        idx = np.flatnonzero(self.on)
        n = self.on.size
        full, full_se, full_d = np.full(n, np.nan), np.full(n, np.nan), np.full(n, np.nan)
        full[idx] = e + (d if d is not None else 0.0)
        full_se[idx] = se
        if d is not None:
            full_d[idx] = d
        return SurfaceIlluminance(
            illuminance_lux=full, direct_lux=full_d, standard_error_lux=full_se, on_surface=self.on,
            photons=out["photons"], passes=out["passes"], stop_reason=out["reason"], seconds=seconds,
            stats=out["stats"], averages=out["surface_averages"],
        )  # fmt: skip


def _surface_points(scene: Scene, s: PhotonMapSettings, positions_m, normals, triangles=None) -> _SurfacePoints:
    pos = np.ascontiguousarray(positions_m, np.float64).reshape(-1, 3)
    nrm = np.ascontiguousarray(normals, np.float64).reshape(-1, 3)
    if pos.shape != nrm.shape:
        raise SceneError(f"surface points: {pos.shape[0]} positions but {nrm.shape[0]} normals")
    length = np.linalg.norm(nrm, axis=1, keepdims=True)
    if np.any(length < 1e-12):
        raise SceneError("surface points: zero-length normal")
    nrm = nrm / length
    caster = RayCaster(scene.surfaces.triangles_m)
    tri = np.full(pos.shape[0], -1, np.int64)
    if triangles is not None:
        tri = np.asarray(triangles, np.int64).reshape(-1)
        if tri.shape[0] != pos.shape[0] or np.any((tri < 0) | (tri >= scene.surfaces.count)):
            raise SceneError("surface points: one valid triangle index per point expected")
        # a face corner sits on its face's edge: move it a hair into the face
        centroid = scene.surfaces.triangles_m[tri].astype(np.float64).mean(axis=1)
        towards = centroid - pos
        dist = np.linalg.norm(towards, axis=1)
        step = np.minimum(0.01 * dist, 50.0 * caster.epsilon_m)
        pos = pos + (step / np.maximum(dist, 1e-300))[:, None] * towards
    on = on_surface_mask(caster, scene.surfaces.normals(), pos, nrm, s.cos_tolerance)
    return _SurfacePoints(pos, nrm, tri, on)


def surface_illuminance(
    scene: Scene,
    positions_m: np.ndarray,
    normals: np.ndarray,
    settings: PhotonMapSettings | None = None,
    control: RunControl | None = None,
    triangles: np.ndarray | None = None,
    direct: str | None = None,
    averages: dict[str, np.ndarray] | None = None,
) -> SurfaceIlluminance:
    """Irradiance at points on the scene's surfaces (vertices, face corners), from the photon map.

    No gathering: each value is the map's kernel estimate at the point (with the boundary
    correction, so corners of a room read right), over progressive passes like `photon_map`.
    `normals` give the side the value is for; `triangles` (optional) the triangle each point
    belongs to (a face corner): the point is then moved a hair into the triangle, so a
    corner exactly on an edge is inside its face. `direct`: "exact" (`direct.py` at every
    point: as accurate as the calculation points, costs points x luminaires shadow rays) or
    "map" (the primary photons too: cheap, shadows blurred by the kernel; `direct_lux` is
    then NaN); None: "map" for the paper variant, else "exact". `averages` = {name: weights
    over the points} (e.g. areas): weighted means with their own standard errors.
    Points on no surface get NaN (`on_surface` False).
    """
    s = (settings or PhotonMapSettings()).validated()
    control = control_or_default(control)
    mode = direct or ("map" if s.variant == "paper" else "exact")
    if mode not in ("exact", "map"):
        raise SceneError(f"direct must be 'exact' or 'map', got {direct!r}")
    if not scene.luminaires:
        raise SceneError("the scene has no luminaires")
    prepared = _surface_points(scene, s, positions_m, normals, triangles)
    # the map: every hit for "map" direct light, the reflected photons only with exact direct light
    s_run = replace(s, variant="global" if mode == "map" else "indirect")
    out = _solve(scene, s_run, control, gather=False, surface=prepared.site_args(mode),
                 surface_averages=prepared.weights(averages))  # fmt: skip
    return prepared.result(out, time.perf_counter() - out["start"])


def settings_from(settings) -> PhotonMapSettings:
    """PhotonMapSettings from the API's CalculationSettings (its `extra` holds the method's own fields)."""
    names = {f.name for f in fields(PhotonMapSettings)}
    extra = dict(settings.extra or {})
    unknown = sorted(set(extra) - names)
    if unknown:
        raise SceneError(f"unknown photon map settings: {', '.join(unknown)}")
    twice = sorted(set(extra) & {"photons", "seed", "target_relative_error", "target_applies_to", "time_limit_s",
                                 "split_factor", "threads"})  # fmt: skip
    if twice:
        raise SceneError(f"set {', '.join(twice)} in the calculation settings, not in extra")
    return PhotonMapSettings(
        photons=int(settings.photons),
        seed=int(settings.seed),
        target_relative_error=settings.target_relative_error,
        target_applies_to=getattr(settings, "target_applies_to", "points"),
        time_limit_s=settings.time_limit_s,
        split_factor=float(settings.split_factor),
        threads=int(getattr(settings, "threads", 0)),
        **extra,
    )


def calculate(scene: Scene, settings, control: RunControl | None = None, caster: RayCaster | None = None,
              direct_lux: np.ndarray | None = None, checkpoint=None, setup_checkpoint=None):  # fmt: skip
    """The API's entry point: `api.calculate` with method "photon_map" calls this (with its caster;
    the automatic method with `direct_lux`, `checkpoint` and `setup_checkpoint`, see `_solve`)."""
    from .api import CalculationResult

    start = time.perf_counter()
    s = settings_from(settings)
    r = photon_map(scene, s, control, caster=caster, direct_lux=direct_lux, checkpoint=checkpoint,
                   setup_checkpoint=setup_checkpoint)
    return CalculationResult(
        r.illuminance_lux, r.direct_lux, r.standard_error_lux, "photon_map", r.photons, s.seed,
        time.perf_counter() - start, r.stop_reason,
        stats={**r.stats, "variant": s.variant, "passes": r.passes,
               "surface_means_lux": {k: {"mean": v, "standard_error": e} for k, (v, e) in r.averages.items()}},
    )  # fmt: skip


__all__ = [
    "PhotonMapResult",
    "PhotonMapSettings",
    "SurfaceIlluminance",
    "calculate",
    "photon_map",
    "surface_illuminance",
]
