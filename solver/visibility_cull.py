"""Visibility culling for local estimation: a point block pairs mostly with collisions it can see.

In a building most collisions lie in rooms a point can never see; without culling every
point still pays the kernel arithmetic for them, and with random collision subsets they
dilute the subset (the error grows with the building). Here, once per run:

* space is cut into cells of `cell_m` (about half the mean free path) and each collision
  gets a key: its cell and the dominant axis of its normal (6 bins), so the two faces of a
  wall fall in different keys;
* the calculation points are put in Morton (Z-curve) order by the caller and cut into
  groups of `group_size` consecutive points (spatially compact);
* a pilot set of collisions (its own photons, independent of every batch) gives targets:
  for every (group, key) `probes` shadow rays from random points of the group to random
  pilot collisions of the key decide "looks visible" (any ray free, or the key's cell
  touches the group's bounding box) or "looks occluded" (all rays blocked).

Then, in every batch, a collision in a key that looks occluded from the block's group is
kept with probability q (`BatchCull.select`: systematic sampling, every 1/q-th of the batch's
collisions sorted by key, from one random offset) and carries weight 1 / q; all others are kept with
weight 1. This is Russian roulette with reweighting: for a fixed visibility table (built
from the pilot, independent of the batches) each batch stays an unbiased estimate, the
batches stay independent, so the standard error from their spread stays honest. Nothing
is decided by the table alone: every surviving pair still has its exact shadow ray. A key
the pilot never saw counts as visible.

Cost: groups x keys x probes rays once (quadratic in the building, ~1 M rays at 64 rooms),
and per block O(visible + q pool) work; the pairs per point then follow what it sees (with
collision subsets: a subset drawn from what it sees).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .raytrace import RayCaster

#: cell size as a multiple of the scene's mean free path
CELL_FACTOR = 0.5
#: points per visibility group (and the largest point block when culling)
GROUP_SIZE = 128
#: probe rays per (group, key)
PROBES = 16
#: rays per Embree call while probing (bounds memory)
_RAYS_PER_CALL = 1 << 20


@dataclass
class VisibilityTable:
    """Which collision keys look visible from each group of (Morton-ordered) points."""

    origin_m: np.ndarray
    cell_m: float
    dims: np.ndarray
    group_size: int
    #: sorted keys the pilot saw
    keys: np.ndarray
    #: (groups, keys) bool: looks visible
    visible: np.ndarray
    #: survival probability of a collision in a key that looks occluded (used as 1 / round(1 / q))
    q: float
    probe_rays: int = 0

    def key_of(self, y: np.ndarray, ny: np.ndarray) -> np.ndarray:
        cell = np.floor((y - self.origin_m) / self.cell_m).astype(np.int64)
        cell = np.clip(cell, 0, self.dims - 1)
        axis = np.argmax(np.abs(ny), axis=1)
        sign = np.take_along_axis(ny, axis[:, None], axis=1)[:, 0] > 0.0
        lin = (cell[:, 0] * self.dims[1] + cell[:, 1]) * self.dims[2] + cell[:, 2]
        return lin * 6 + axis * 2 + sign

    def index_of(self, y: np.ndarray, ny: np.ndarray) -> np.ndarray:
        """(N,) the column of each collision's key in `visible`, -1 for a key the pilot never saw."""
        k = self.key_of(y, ny)
        if self.keys.size == 0:
            return np.full(k.size, -1, np.int64)
        i = np.minimum(np.searchsorted(self.keys, k), self.keys.size - 1)
        return np.where(self.keys[i] == k, i, -1)

    @property
    def stride(self) -> int:
        """1 / q as a whole number: systematic sampling keeps every stride-th occluded collision."""
        return max(1, round(1.0 / self.q))


def _ranges(starts: np.ndarray, ends: np.ndarray) -> np.ndarray:
    """The concatenation of arange(s, e) for every (s, e), vectorised."""
    lengths = ends - starts
    total = int(lengths.sum())
    if total == 0:
        return np.zeros(0, np.int64)
    offsets = np.repeat(starts - np.cumsum(lengths) + lengths, lengths)
    return offsets + np.arange(total)


class BatchCull:
    """One batch's collisions sorted by key column (the caller reorders them by `order`), and
    per point block the collisions it keeps, with their weights."""

    def __init__(self, table: VisibilityTable, column: np.ndarray):
        self.table = table
        #: the permutation that sorts the batch's collisions by column (unknown keys, -1, first)
        self.order = np.argsort(column, kind="stable")
        self.column = column[self.order]
        self.edges = np.searchsorted(self.column, np.arange(table.keys.size + 1))

    def select(self, lo: int, hi: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        """(indices into the sorted collisions, weights) kept for the points lo:hi.

        Keys that look visible from the block's groups (and unknown keys) are kept whole,
        weight 1. Among the rest, systematic sampling along the sorted array (one random
        offset, every `stride`-th collision) keeps each with probability exactly 1 / stride,
        weight stride: unbiased, and it costs O(visible + pool / stride), not O(pool).
        """
        t = self.table
        g = t.group_size
        seen = t.visible[lo // g : (hi - 1) // g + 1].any(axis=0)
        cols = np.flatnonzero(seen)
        whole = np.concatenate([np.arange(self.edges[0]), _ranges(self.edges[cols], self.edges[cols + 1])])
        n, stride = self.column.size, t.stride
        if stride == 1:
            return np.arange(n), np.ones(n)
        sample = np.arange(int(rng.integers(stride)), n, stride)
        c = self.column[sample]
        sample = sample[(c >= 0) & ~seen[np.maximum(c, 0)]]
        index = np.concatenate([whole, sample])
        weight = np.concatenate([np.ones(whole.size), np.full(sample.size, float(stride))])
        return index, weight


def build_table(
    caster: RayCaster, x: np.ndarray, nx: np.ndarray, y: np.ndarray, ny: np.ndarray, cell_m: float, q: float,
    rng: np.random.Generator, group_size: int | None = None, probes: int | None = None,
) -> VisibilityTable:
    """Probe the visibility of every pilot key from every group of the points x (already ordered)."""
    group_size = int(group_size or GROUP_SIZE)
    probes = int(probes or PROBES)
    lo, hi = np.minimum(y.min(axis=0), x.min(axis=0)), np.maximum(y.max(axis=0), x.max(axis=0))
    # at most ~2^20 cells: a district keeps a bounded table
    extent = np.maximum(hi - lo, 1e-9)
    cell_m = max(float(cell_m), float(np.prod(extent) / (1 << 20)) ** (1.0 / 3.0), 1e-6)
    dims = np.maximum(np.ceil(extent / cell_m).astype(np.int64), 1)
    table = VisibilityTable(lo, cell_m, dims, group_size, np.zeros(0, np.int64), np.zeros((0, 0), bool), q)
    key = table.key_of(y, ny)
    order = np.argsort(key, kind="stable")
    keys, start, count = np.unique(key[order], return_index=True, return_counts=True)
    table.keys = keys
    n_groups = -(-x.shape[0] // group_size)
    visible = np.zeros((n_groups, keys.size), bool)
    # the cells' boxes: a key whose cell touches a group's bounding box is visible without probing
    lin = keys // 6
    cell = np.stack([lin // (dims[1] * dims[2]), (lin // dims[2]) % dims[1], lin % dims[2]], axis=1)
    c_lo = lo + cell * cell_m
    c_hi = c_lo + cell_m
    pending: list[tuple] = []  # (group, key columns, origins, targets) awaiting one large Embree call

    def flush():
        if not pending:
            return
        g_all = np.concatenate([np.full(p[1].size, p[0]) for p in pending])
        k_all = np.concatenate([p[1] for p in pending])
        free = caster.visible_between(np.concatenate([p[2] for p in pending]), np.concatenate([p[3] for p in pending]))
        np.logical_or.at(visible, (g_all, k_all), free)
        table.probe_rays += int(k_all.size)
        pending.clear()

    waiting = 0
    for g in range(n_groups):
        xs, ns = x[g * group_size : (g + 1) * group_size], nx[g * group_size : (g + 1) * group_size]
        g_lo, g_hi = xs.min(axis=0), xs.max(axis=0)
        near = np.all((c_lo <= g_hi) & (c_hi >= g_lo), axis=1)
        visible[g, near] = True
        far = np.flatnonzero(~near)
        if far.size == 0:
            continue
        kk = np.repeat(far, probes)
        member = order[start[kk] + (rng.random(kk.size) * count[kk]).astype(np.int64)]
        src = rng.integers(0, xs.shape[0], kk.size)
        target = y[member] + caster.epsilon_m * ny[member]
        origin = caster.offset_origins(xs[src], ns[src], target - xs[src])
        pending.append((g, kk, origin, target))
        waiting += kk.size
        if waiting >= _RAYS_PER_CALL:  # large calls: Embree slices them over the threads
            flush()
            waiting = 0
    flush()
    table.visible = visible
    return table


__all__ = ["CELL_FACTOR", "GROUP_SIZE", "BatchCull", "PROBES", "VisibilityTable", "build_table"]
