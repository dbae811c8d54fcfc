"""Morton (Z-order) keys and orders of points: neighbours in space become neighbours in memory.

Used to lay out photon maps and chunks of estimation points (density), and the points of
visibility culling (visibility_cull); 10 bits an axis over the points' bounding box.
"""

from __future__ import annotations

import numpy as np

from .bounds import column_bounds


def _spread_bits(x: np.ndarray) -> np.ndarray:
    """10-bit integers with two zero bits inserted between their bits (uint32)."""
    x = x.astype(np.uint32)
    x = (x | (x << np.uint32(16))) & np.uint32(0x030000FF)
    x = (x | (x << np.uint32(8))) & np.uint32(0x0300F00F)
    x = (x | (x << np.uint32(4))) & np.uint32(0x030C30C3)
    return (x | (x << np.uint32(2))) & np.uint32(0x09249249)


_SPREAD_10 = _spread_bits(np.arange(1024))


def morton_keys(points: np.ndarray) -> np.ndarray:
    """30-bit Morton (Z-order) keys (uint32) of points in their bounding box: a space-filling-curve
    order. Column by column with a table of spread bits (a reduction along axis 0 of an (N, 3)
    array, and bit twiddling on N x 3 uint64s, took 60 ms for the 16-room floor's 500,000 photons)."""
    points = np.asarray(points, np.float64)
    key = np.zeros(points.shape[0], np.uint32)
    if points.shape[0] == 0:
        return key
    lo, hi = column_bounds(points)
    for axis in range(3):
        q = ((points[:, axis] - lo[axis]) / max(hi[axis] - lo[axis], 1e-300) * 1023.0).astype(np.intp)
        key |= _SPREAD_10[np.clip(q, 0, 1023)] << np.uint32(axis)
    return key


def morton_order(points: np.ndarray) -> np.ndarray:
    """The permutation sorting points by Morton key: two stable 16-bit passes (NumPy sorts 16-bit
    integers by radix, 3x faster than a 32-bit sort); the same order as a stable sort of the keys."""
    if points.shape[0] < 2:
        return np.arange(points.shape[0])
    key = morton_keys(points)
    order = np.argsort((key & np.uint32(0xFFFF)).astype(np.uint16), kind="stable")
    return order[np.argsort((key[order] >> np.uint32(16)).astype(np.uint16), kind="stable")]
