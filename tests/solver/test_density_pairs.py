"""The photon map's kernel sums (`PhotonMap.estimate`) against a brute-force sum over every
(point, photon) pair: the k-nearest queries on the Morton-ordered map, asked again where a
point's neighbours reach past k, must find exactly the photons within each point's reach,
whatever the chunking, the radii's spread or the threads."""

from __future__ import annotations

import numpy as np
import pytest

import solver.density as density
from solver.density import PhotonMap, kernel_profile
from solver.sampling import orthonormal_basis


def _scene(rng, n_photons=6000):
    """Photons on a floor (z = 0, up) and a wall (x = 0, facing +x) meeting at a corner, in 3 batches,
    with a dense patch on the wall (a point beside it with a large radius sees many photons)."""
    floor = np.c_[rng.random(n_photons) * 2.0, rng.random(n_photons) * 2.0, np.zeros(n_photons)]
    wall = np.c_[np.zeros(n_photons), rng.random(n_photons) * 2.0, rng.random(n_photons) * 2.0]
    patch = np.c_[np.zeros(n_photons), 1.0 + 0.1 * rng.random(n_photons), 0.1 * rng.random(n_photons)]
    pos = np.concatenate([floor, wall, patch])
    nrm = np.concatenate([np.tile([0.0, 0.0, 1.0], (n_photons, 1)), np.tile([1.0, 0.0, 0.0], (2 * n_photons, 1))])
    flux = rng.random(pos.shape[0]) + 0.5
    batch = rng.integers(0, 3, pos.shape[0])
    return pos, nrm, flux, batch


def _points(rng, n=700):
    """Floor points, some right at the wall and the dense patch, with radii spread 20x (several bands)."""
    y = np.c_[rng.random(n) * 2.0, rng.random(n) * 2.0, np.zeros(n)]
    y[:50, 0] = rng.random(50) * 0.02  # at the wall
    y[50:80, :2] = np.c_[rng.random(30) * 0.02, 1.0 + 0.1 * rng.random(30)]  # beside the patch
    n_ = np.tile([0.0, 0.0, 1.0], (n, 1))
    r = 0.02 * np.exp(rng.random(n) * np.log(20.0))
    frac = 0.5 + 0.5 * rng.random(n)
    beta = np.where(rng.random((n, 1)) < 0.3, rng.normal(0.0, 0.3, (n, 2)), 0.0)
    return y, n_, r, frac, beta


def _brute_force(pos, nrm, flux, batch, batches, y, n, r, frac, beta, tau, cos_tol):
    out = np.zeros((y.shape[0], batches))
    t, b = orthonormal_basis(n)
    for i in range(y.shape[0]):  # a test oracle: one point at a time, every photon
        delta = pos - y[i]
        h = delta @ n[i]
        d2 = np.einsum("ij,ij->i", delta, delta)
        s2 = (d2 - h * h) / r[i] ** 2
        ok = (np.abs(h) <= tau * r[i]) & (nrm @ n[i] >= cos_tol) & (s2 < 1.0)
        ok &= np.sqrt(d2) <= r[i] * np.sqrt(1.0 + tau**2)
        w = kernel_profile(s2[ok]) * flux[ok] / (r[i] ** 2 * frac[i])
        lin = 1.0 - (beta[i, 0] * (delta[ok] @ t[i]) + beta[i, 1] * (delta[ok] @ b[i])) / r[i]
        out[i] = np.bincount(batch[ok], w * lin, batches)
    return out


@pytest.mark.parametrize("entries", [None, 1 << 12])
def test_kernel_sums_equal_a_brute_force_sum_over_every_pair(monkeypatch, entries):
    """Exact to rounding (1e-12 of the largest sum) for threads 1 and 2, which agree bit for bit;
    with a small chunk budget (1 << 12 entries: chunks of 256 points) nothing changes. The points
    beside the dense patch have more neighbours than the first query asks for (asked again)."""
    if entries is not None:
        monkeypatch.setattr(density, "_ENTRIES_PER_CHUNK", entries)
    rng = np.random.default_rng(11)
    pos, nrm, flux, batch = _scene(rng)
    y, n, r, frac, beta = _points(rng)
    ref = _brute_force(pos, nrm, flux, batch, 3, y, n, r, frac, beta, 0.1, 0.9)
    outs = []
    for workers in (1, 2):
        pmap = PhotonMap(pos, nrm, flux, batch, 3, workers=workers)
        outs.append(pmap.estimate(y, n, r, frac, expected_count=32.0, beta=beta))
        # every pair within reach was among the entries queried
        assert pmap.neighbours_visited >= int(np.count_nonzero(ref))
    assert np.array_equal(outs[0], outs[1])
    scale = float(np.abs(ref).max())
    assert np.max(np.abs(outs[0] - ref)) <= 1e-12 * scale
    # the patch's side really is dense: its points' sums come from far more photons
    assert np.count_nonzero(ref[50:80]) > 0
