"""One entry point for every caller (the add-on, `python -m solver`, batch runs, benchmarks).

    result = calculate(scene, CalculationSettings(method="local_estimation", photons=500_000))

Methods:
* "direct": direct light only (inverse-square law, shadows, luminaire splitting);
* "local_estimation": direct (exact) + multiple reflections by local estimations;
* "photon_map": photon maps with final gathering;
* "automatic": short pilots of both, then the one predicted to reach the target error first
  (solver/automatic.py; what it chose and why in stats["automatic"]).
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field

import numpy as np

from .control import RunControl, control_or_default
from .direct import direct_illuminance_at
from .luminaire_check import check_luminaires, near_spot_warnings
from .point_check import (
    inside_warnings,
    near_surface_warnings,
    points_inside_objects,
    points_near_other_surfaces,
)
from .raytrace import RayCaster
from .scene import Scene, SceneError
from .threads import resolve_threads, with_thread_limit

METHODS = ("direct", "local_estimation", "photon_map", "automatic")
#: fewer photons than this give no usable standard error (16 batches of ~60 photons)
MIN_PHOTONS = 1_000
#: Upper photon counts, from memory and time measured on the occluded room (rho 0.5, 2 cores,
#: 2e6 photons; benchmarks/real_scenes.py): local estimation holds one round of half its
#: photons' collisions in memory (~0.45 kB per photon at rho 0.5, more at higher rho; 0.95 GB
#: peak at 2e6) and spends ~20 us per photon, so 5e7 photons need ~11 GB and ~20 min; the photon
#: map traces in passes of bounded memory and spends ~11 us per photon, so 1e9 photons is ~3 h.
#: Beyond these a run exhausts a workstation's memory or runs for days: a typo, not a request.
MAX_PHOTONS = {"local_estimation": 50_000_000, "photon_map": 1_000_000_000}
_WHY_MAX = {
    "local_estimation": "one round of half the photons is held in memory, ~0.45 kB each (~11 GB at "
    "the limit), and each takes ~20 us (~20 min at the limit); for more use the photon map",
    "photon_map": "each photon takes ~11 us on two cores (~3 h at the limit)",
}


def check_photon_count(method: str, photons) -> int:
    """The photon count as an int, or a SceneError that gives the method's range and why."""
    try:
        value = float(photons)
    except (TypeError, ValueError):
        raise SceneError(f"photon count {photons!r} is not a number") from None
    if not np.isfinite(value) or value != np.floor(value):
        raise SceneError(f"photon count {photons!r} is not a whole number")
    if method == "automatic":  # the widest range here; the chosen method's limit applies to its run
        lo, hi = 10 * MIN_PHOTONS, max(MAX_PHOTONS.values())
        if not lo <= value <= hi:
            raise SceneError(
                f"photon count {value:,.0f} is outside {lo:,} .. {hi:,} for the automatic method (its pilots need "
                f"{lo:,}; the chosen method's own limit applies to its run: local estimation "
                f"{MAX_PHOTONS['local_estimation']:,}, photon map {MAX_PHOTONS['photon_map']:,})"
            )
        return int(value)
    hi = MAX_PHOTONS.get(method)
    if hi is None:
        return int(value)
    if not MIN_PHOTONS <= value <= hi:
        raise SceneError(
            f"photon count {value:,.0f} is outside {MIN_PHOTONS:,} .. {hi:,} for {method.replace('_', ' ')} "
            f"({_WHY_MAX[method]})"
        )
    return int(value)


@dataclass(frozen=True)
class CalculationSettings:
    method: str = "local_estimation"
    #: photons in total (the multiple-reflection methods); with a target error, the upper limit
    photons: int = 500_000
    seed: int = 0
    #: stop once every point's relative standard error is below this (e.g. 0.01); None: use all photons
    target_relative_error: float | None = None
    #: what the target applies to: "points" (every point) or "surface means" (each calculation
    #: surface's E_avg, by the standard error of that mean)
    target_applies_to: str = "points"
    #: stop after this wall time, seconds; None: no limit
    time_limit_s: float | None = None
    #: split a luminaire where a point is closer than this many luminaire sizes (paper: 5)
    split_factor: float = 10.0
    #: threads for rays, photons and point blocks (0: every core, os.cpu_count()); results do not
    #: depend on it (solver/threads.py)
    threads: int = 0
    #: method-specific extras (see the method's own settings class)
    extra: dict = field(default_factory=dict)

    def validated(self) -> "CalculationSettings":
        if self.method not in METHODS:
            raise SceneError(f"unknown method {self.method!r}; choose one of {', '.join(METHODS)}")
        check_photon_count(self.method, self.photons)
        if self.target_relative_error is not None and not (0.0 < self.target_relative_error < 1.0):
            raise SceneError(f"target relative error {self.target_relative_error} must lie in (0, 1)")
        if self.target_applies_to not in ("points", "surface means"):
            raise SceneError(f"target error applies to {self.target_applies_to!r}: choose points or surface means")
        if self.split_factor < 0:
            raise SceneError("split factor must be >= 0")
        if int(self.threads) != self.threads or self.threads < 0:
            raise SceneError(f"thread count {self.threads!r} must be a whole number >= 0 (0: all cores)")
        if "threads" in self.extra:
            raise SceneError("set threads in the calculation settings, not in extra")
        return self


@dataclass(frozen=True)
class CalculationResult:
    #: (P,) illuminance at the calculation points, lux
    illuminance_lux: np.ndarray
    #: (P,) the direct part, lux
    direct_lux: np.ndarray
    #: (P,) standard error of illuminance_lux, lux (0 for the exact direct method)
    standard_error_lux: np.ndarray
    method: str
    photons: int
    seed: int
    seconds: float
    stop_reason: str = "done"
    stats: dict = field(default_factory=dict)


def local_estimation_settings(s: CalculationSettings):
    """LocalEstimationSettings from the API's settings (`extra["batches"]`: batches, default 16)."""
    from .local_estimation import LocalEstimationSettings

    batches = int(s.extra.get("batches", 16))
    if batches < 2:
        raise SceneError(f"local estimation needs at least 2 batches (its standard error), got {batches}")
    return LocalEstimationSettings(
        photons_per_batch=max(1, s.photons // batches),
        min_batches=min(8, batches),
        max_batches=batches,
        target_relative_error=s.target_relative_error,
        target_applies_to=s.target_applies_to,
        time_limit_s=s.time_limit_s,
        split_factor=s.split_factor,
        seed=s.seed,
        threads=resolve_threads(s.threads),
        **{k: v for k, v in s.extra.items() if k != "batches"},
    )


def surface_means(scene: Scene, r) -> dict:
    """{calculation surface: {"mean": E_avg lx, "standard_error": lx}} of a local estimation run
    (the SE of each mean from the independent batches)."""
    means = {}
    for k, name in enumerate(scene.points.surface_names):
        on = scene.points.surface_id == k
        if np.any(on):
            means[name] = {"mean": float(r.illuminance_lux[on].mean()),
                           "standard_error": r.standard_error_of(on.astype(np.float64))}  # fmt: skip
    return means


def local_estimation_result(scene: Scene, s: CalculationSettings, r, start: float) -> CalculationResult:
    """The API's result of a local estimation run `r`, with each calculation surface's mean and
    the SE of that mean (from the independent batches: the points' errors are correlated, so it is
    not the per-point SE over sqrt(points))."""
    means = surface_means(scene, r)
    return CalculationResult(
        r.illuminance_lux, r.direct_lux, r.standard_error_lux, "local_estimation", r.photons, s.seed,
        time.perf_counter() - start, r.stop_reason,
        stats={"pairs": r.pairs, "shadow_rays": r.shadow_rays, "batches": r.batches,
               "pairs_per_second": r.pairs_per_second, "surface_means_lux": means,
               "batch_seconds": r.batch_seconds},
    )  # fmt: skip


@with_thread_limit
def calculate(scene: Scene, settings: CalculationSettings | None = None, control: RunControl | None = None):
    """Illuminance at the scene's calculation points by the chosen method."""
    s = (settings or CalculationSettings()).validated()
    control = control_or_default(control)
    if scene.points.count == 0:
        raise SceneError("the scene has no calculation points (add a calculation surface)")
    if not scene.luminaires:
        raise SceneError("the scene has no luminaires")
    if np.any(scene.points.quantity):  # cylindrical / semi-cylindrical points: solver/receivers.py
        from .receivers import calculate_with_receivers

        return calculate_with_receivers(scene, s, control, calculate)
    start = time.perf_counter()
    caster = RayCaster(scene.surfaces.triangles_m, threads=s.threads)
    # luminaires on a surface emit into its room side; buried ones are named (stats["warnings"])
    check = check_luminaires(scene, caster, seed=s.seed)
    scene = dataclasses.replace(scene, luminaires=check.luminaires)
    result = _calculate(scene, s, control, caster, start)
    stats = dict(result.stats)
    stats["warnings"] = list(stats.get("warnings", [])) + check.warnings
    if result.method == "photon_map":  # also when the automatic method chose it
        stats["warnings"] += near_spot_warnings(check)
    stats["warnings"] += inside_warnings(points_inside_objects(scene, caster))
    if result.method != "direct":  # exact direct light has no such tail
        stats["warnings"] += near_surface_warnings(points_near_other_surfaces(scene, caster))
    stats["luminaires_mounted_on"] = {
        lum.name: {"object": m[0], "distance_m": m[1]} for lum, m in zip(scene.luminaires, check.mounted_on, strict=True)
        if m is not None
    }
    return dataclasses.replace(result, stats=stats)


def _calculate(scene: Scene, s: CalculationSettings, control: RunControl, caster: RayCaster, start: float):
    if s.method == "automatic":
        from .automatic import calculate_automatic

        return calculate_automatic(scene, s, control, caster, start)
    if s.method == "direct":
        d = direct_illuminance_at(
            caster, scene.points.positions_m, scene.points.normals, scene.luminaires, s.split_factor,
            control=control, surfaces=scene.surfaces,
        )
        return CalculationResult(
            d.illuminance_lux, d.illuminance_lux, np.zeros_like(d.illuminance_lux), "direct", 0, s.seed,
            time.perf_counter() - start, stats={"shadow_rays": d.shadow_rays, "pairs": d.pairs},
        )
    if s.method == "local_estimation":
        from .local_estimation import local_estimation

        r = local_estimation(scene, local_estimation_settings(s), control, caster=caster)
        return local_estimation_result(scene, s, r, start)
    try:
        from . import photon_map
    except ImportError as exc:
        raise SceneError("the photon map method is not available in this version of Lucerna") from exc
    return photon_map.calculate(scene, s, control, caster=caster)
