"""Batched ray casting over Embree (embreex): closest hits and occlusion.

One wrapper for every solver module. Contract:

* a scene-local frame: callers pass world coordinates (float64, metres); the
  caster keeps a float64 origin `origin_m` (the centre of the triangles'
  bounds) and hands Embree float32 offsets from it (triangles once, ray
  origins per call). Why: float32 carries ~7 digits, so world float32 at site
  coordinates (UTM: x ~ 5e5, y ~ 5e6 m) resolves only 6-50 cm, which moves
  shadows, lets rays through occluders and slows Embree down; offsets from
  the scene's centre resolve ~1e-7 of the scene's size wherever it sits.
  Distances along a ray do not change with the frame;
* embreex has tnear = 0, so a ray leaving a surface must start slightly off it:
  `offset_origins` moves an origin by `epsilon_m` along the surface normal to
  the side the ray leaves on. `epsilon_m` is relative to the scene's size only
  (not its position: the local frame), so 1 mm models, 1 km sites and models
  at UTM coordinates all work;
* large batches are split into contiguous slices run on a thread pool: embreex
  releases the GIL inside `run`, so both cores trace at once (inside a piece of
  `threads.map_blocks`, over that piece's share of the threads only).
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np
from embreex import rtcore_scene
from embreex.mesh_construction import TriangleMesh

from .bounds import column_bounds
from .threads import block_share, resolve_threads, shared_pool

# Relative size of the self-intersection offset: float32 resolves ~6e-8 of a
# local coordinate (at most half the scene's size from the origin), so 2e-6 of
# the scene's size is >= 30 float steps: safe, and far below any
# lighting-relevant distance (20 um in a 10 m room).
_RELATIVE_EPSILON = 2e-6
# Below this many rays one thread is faster than the pool's overhead.
_MIN_RAYS_PER_THREAD = 16384
#: default threads of a caster made without a count (every core; `threads.resolve_threads`)
_THREADS = max(1, os.cpu_count() or 1)


@dataclass(frozen=True)
class Hits:
    """Closest hits of a batch of rays. `triangle` is -1 where the ray escaped."""

    #: (N,) int64 triangle index, -1 for a miss
    triangle: np.ndarray
    #: (N,) float64 distance along the (unit) direction, metres; inf for a miss
    distance_m: np.ndarray

    @property
    def hit(self) -> np.ndarray:
        return self.triangle >= 0


def _f32(a: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=np.float32)


class RayCaster:
    """Closest-hit and occlusion queries against a fixed set of triangles."""

    def __init__(self, triangles_m: np.ndarray, threads: int | None = None):
        """`triangles_m` (T, 3, 3): world coordinates, metres (float64 for site coordinates);
        `threads`: slices of large ray batches traced at once (None or 0: every core)."""
        world = np.asarray(triangles_m).reshape(-1, 3, 3)
        self.triangle_count = int(world.shape[0])
        self.threads = resolve_threads(threads)
        if self.triangle_count:
            flat = world.reshape(-1, 3)
            lo, hi = column_bounds(flat)
            scale = float(np.max(hi - lo))
        else:
            lo = hi = np.zeros(3)
            scale = 1.0
        #: the local frame's origin (world, float64, metres): Embree sees coordinates minus this
        self.origin_m = 0.5 * (lo + hi)
        #: the scene's size (largest extent of its bounds), metres; its position plays no part
        self.scale_m = max(scale, 1e-9)
        #: offset that keeps a ray from re-hitting the surface it leaves, metres
        self.epsilon_m = _RELATIVE_EPSILON * self.scale_m
        self._scene = None
        if self.triangle_count:
            self._scene = rtcore_scene.EmbreeScene()
            local = np.empty(world.shape, np.float32)
            step = 1 << 18  # triangles per slice: bounds the float64 temporary
            for a in range(0, self.triangle_count, step):
                local[a : a + step] = world[a : a + step].astype(np.float64) - self.origin_m
            TriangleMesh(self._scene, local)

    def to_local(self, points_m: np.ndarray) -> np.ndarray:
        """World points (N, 3) -> float32 offsets from `origin_m` (what Embree traces)."""
        return _f32(np.asarray(points_m, np.float64) - self.origin_m)

    # -- internals -------------------------------------------------------
    def _parallel(self, one, n: int) -> list:
        """Run one(lo, hi) over contiguous slices of n rays, on several threads when large."""
        slices = 1
        # inside a piece of `threads.map_blocks` the other cores run other pieces already
        threads = block_share(self.threads)
        if threads > 1 and n >= 2 * _MIN_RAYS_PER_THREAD:
            slices = min(threads, n // _MIN_RAYS_PER_THREAD)
        if slices == 1:
            return [one(0, n)]
        edges = np.linspace(0, n, slices + 1).astype(int)
        futures = [shared_pool("rays", self.threads).submit(one, int(a), int(b)) for a, b in zip(edges[:-1], edges[1:], strict=True)]
        return [f.result() for f in futures]

    # -- public ----------------------------------------------------------
    def offset_origins(self, points: np.ndarray, normals: np.ndarray, directions: np.ndarray) -> np.ndarray:
        """Move points off their surface by epsilon, to the side `directions` leave on."""
        side = np.sign(np.einsum("ij,ij->i", normals, directions))
        side[side == 0.0] = 1.0
        return points + (self.epsilon_m * side)[:, None] * normals

    def closest_hit(self, origins: np.ndarray, directions: np.ndarray) -> Hits:
        """Closest hit of each ray; directions must be unit vectors."""
        n = int(np.asarray(origins).shape[0])
        if self._scene is None or n == 0:
            return Hits(np.full(n, -1, np.int64), np.full(n, np.inf))
        o, d = self.to_local(origins), _f32(directions)

        def one(lo: int, hi: int):
            # The full output (triangle and distance) costs no more than a bare query.
            out = self._scene.run(o[lo:hi], d[lo:hi], output=1)
            return out["primID"], out["tfar"]

        parts = self._parallel(one, n)
        tri = np.concatenate([p[0] for p in parts]).astype(np.int64)
        dist = np.concatenate([p[1] for p in parts]).astype(np.float64)
        dist[tri < 0] = np.inf
        return Hits(tri, dist)

    def occluded(self, origins: np.ndarray, directions: np.ndarray, distances_m: np.ndarray) -> np.ndarray:
        """True where something lies on the segment origin + t*direction, 0 < t < distance."""
        n = int(np.asarray(origins).shape[0])
        if self._scene is None or n == 0:
            return np.zeros(n, bool)
        dist = _f32(distances_m)
        # embreex rejects tfar <= 0; such segments are empty, hence unoccluded.
        empty = dist <= 0.0
        if np.any(empty):
            dist = dist.copy()
            dist[empty] = np.float32(1e-30)
        o, d = self.to_local(origins), _f32(directions)

        def one(lo: int, hi: int):
            return self._scene.run(o[lo:hi], d[lo:hi], dists=dist[lo:hi], query="OCCLUDED")

        blocked = np.concatenate(self._parallel(one, n)) >= 0
        blocked[empty] = False
        return blocked

    def visible_between(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """True where the open segment a -> b is free (endpoints already offset)."""
        delta = b - a
        dist = np.linalg.norm(delta, axis=1)
        safe = np.where(dist > 0.0, dist, 1.0)
        d = delta / safe[:, None]
        # Stop short of b by epsilon so a target on a surface does not occlude itself.
        return ~self.occluded(a, d, dist - self.epsilon_m)
