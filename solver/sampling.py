"""Sampling helpers shared by the photon methods: frames, cosine lobes, random streams."""

from __future__ import annotations

import numpy as np


def orthonormal_basis(n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit tangents (t, b) with (t, b, n) right-handed, for unit normals n (N, 3).

    Branchless construction of Duff et al. (2017), "Building an orthonormal
    basis, revisited": continuous everywhere except the sign switch at n_z = 0.
    """
    sign = np.where(n[:, 2] >= 0.0, 1.0, -1.0)
    a = -1.0 / (sign + n[:, 2])
    b = n[:, 0] * n[:, 1] * a
    t = np.stack([1.0 + sign * n[:, 0] ** 2 * a, sign * b, -sign * n[:, 0]], axis=1)
    bt = np.stack([b, sign + n[:, 1] ** 2 * a, -n[:, 1]], axis=1)
    return t, bt


def cosine_hemisphere(rng: np.random.Generator, normals: np.ndarray) -> np.ndarray:
    """Unit directions with density cos(theta)/pi about each unit normal (N, 3)."""
    n = normals.shape[0]
    return cosine_hemisphere_from(rng.random(n), rng.random(n), normals)


def cosine_hemisphere_from(u1: np.ndarray, u2: np.ndarray, normals: np.ndarray) -> np.ndarray:
    """`cosine_hemisphere` from given uniforms (Malley's method: a uniform disc point lifted).

    The direction x t + y b + z n in the frame of `orthonormal_basis`, written out per
    component: the tracer calls this once per bounce for every live photon, and the
    (N, 3) temporaries of the plain form cost more than the arithmetic.
    """
    r = np.sqrt(u1)
    phi = 2.0 * np.pi * u2
    x, y = r * np.cos(phi), r * np.sin(phi)
    z = np.sqrt(np.maximum(0.0, 1.0 - u1))
    nx, ny, nz = normals[:, 0], normals[:, 1], normals[:, 2]
    sign = np.where(nz >= 0.0, 1.0, -1.0)
    a = -1.0 / (sign + nz)
    b = nx * ny * a
    out = np.empty((normals.shape[0], 3))
    out[:, 0] = x * (1.0 + sign * nx * nx * a) + y * b + z * nx
    out[:, 1] = x * (sign * b) + y * (sign + ny * ny * a) + z * ny
    out[:, 2] = z * nz - sign * x * nx - y * ny
    return out


def spawn_generators(seed: int, count: int) -> list[np.random.Generator]:
    """Independent, reproducible streams: stream k is the same whatever the total count."""
    root = np.random.SeedSequence(int(seed))
    return [np.random.default_rng(s) for s in root.spawn(count)]
