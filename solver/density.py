"""Surface-bound photon density estimation on a kd-tree: irradiance from photon hits.

    E(y) ~ sum_j  Phi_j K_r(d_j) / F(y, r)

over the photons j on the same surface as y (unit normal n_y, the lit side):

* a photon counts when its normal (turned to the side it arrived from) agrees with
  n_y (n_j . n_y >= `cos_tolerance`) and it lies within the thin slab |(p_j - y) . n_y|
  <= `plane_tolerance` r of y's tangent plane: light on a wall never leaks into a floor
  point at the corner, nor light on the underside of a slab into its top;
* d_j is the distance projected on the tangent plane, K_r a normalised smooth kernel
  of support r on that plane (Epanechnikov by default: K_r = 2/(pi r^2) (1 - d^2/r^2);
  Silverman's biweight 3/(pi r^2) (1 - d^2/r^2)^2 on request). The tangent-plane disc
  pi r^2 is the paper's "projected area of the neighbourhood";
* F(y, r) is the part of the kernel's mass that lies on the surface (1 inside a face;
  1/2 at a straight edge; 1/4 in a right-angled corner): the boundary correction.
  Without it a point within r of a wall or an open edge reads low by up to 75 %.

`SurfaceBoundary` measures F with rays, once per estimation point: Q tangent rays at
a small height above the surface find walls and objects standing on it (concave edges;
exact up to the angular quadrature, with a random rotation per point, so unbiased);
downward probes along the same directions find open (convex) edges: one at the full radius,
then a bisection of the distance to the edge where that one finds no surface (resolution
r / 2^(steps + 1); only where the disc leaves the point's own triangle). F is then
(1/Q) sum_q c(min(t_q, r) / r), with c(u) the kernel mass within u r (Epanechnikov:
2u^2 - u^4), for any r up to the probed reach.

Two radius strategies (the paper's): fixed radius, and fixed count (the radius of the
k-th nearest same-surface photon: adaptive, no blur where photons are dense). With the
kernel vanishing at r, the k-nearest-neighbour estimate is unbiased for a locally
uniform density: E[(k - 1) / (lambda pi r_k^2)] = 1 for a Poisson process.

Everything is vectorised over points, in chunks of `_POINTS_PER_CHUNK` so the (points x
neighbours) arrays stay bounded (~100 MB).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from .morton import morton_keys, morton_order
from .raytrace import RayCaster
from .sampling import orthonormal_basis
from .threads import block_share, in_background, map_blocks

KERNELS = ("epanechnikov", "biweight")
_POINTS_PER_CHUNK = 16_384
#: (points x neighbours) entries of one chunk (one chunk in flight per thread)
_ENTRIES_PER_CHUNK = 1 << 20
#: points probed together by `probe_boundary` (one piece of work for a thread; results do not
#: depend on it: the rays of a point are the same whichever block it is in)
_PROBE_BLOCK = 8192
#: minimum boundary fraction used in the normalisation (a point in a sliver of surface)
MIN_FRACTION = 0.1


def _radius_chunks(order: np.ndarray, r: np.ndarray, step: int, key: np.ndarray, spread: float = 1.15):
    """Chunks of the points (sorted by radius) whose radii lie within a factor `spread`, at most
    `step` points each (so the kd-tree search bound fits every point of a chunk), each chunk in
    Morton order (neighbouring queries touch the same photons: cache locality)."""
    rs = r[order]
    lo = 0
    while lo < order.size:
        hi = min(order.size, lo + step, int(np.searchsorted(rs, rs[lo] * spread, side="right")))
        hi = max(hi, lo + 1)
        c = order[lo:hi]
        yield c[np.argsort(key[c], kind="stable")]
        lo = hi


def _chunk(neighbours: int) -> int:
    return max(256, min(_POINTS_PER_CHUNK, _ENTRIES_PER_CHUNK // max(1, neighbours)))


def kernel_profile(s2: np.ndarray, kind: str = "epanechnikov") -> np.ndarray:
    """r^2 K_r at squared normalised distance s2 = d^2 / r^2 (0 outside the support)."""
    inside = np.clip(1.0 - s2, 0.0, None)
    if kind == "epanechnikov":
        return (2.0 / np.pi) * inside
    if kind == "biweight":
        return (3.0 / np.pi) * inside * inside
    raise ValueError(f"unknown kernel {kind!r}; choose one of {', '.join(KERNELS)}")


def kernel_mass_within(u: np.ndarray, kind: str = "epanechnikov") -> np.ndarray:
    """Fraction of the kernel's mass within radius u r (u clipped to [0, 1])."""
    u2 = np.clip(u, 0.0, 1.0) ** 2
    if kind == "epanechnikov":
        return 2.0 * u2 - u2 * u2
    if kind == "biweight":
        return 1.0 - (1.0 - u2) ** 3
    raise ValueError(f"unknown kernel {kind!r}; choose one of {', '.join(KERNELS)}")


def kernel_radial_moments(u: np.ndarray, kind: str = "epanechnikov") -> tuple[np.ndarray, np.ndarray]:
    """2 pi Integral_0^u k(s) s^2 ds and 2 pi Integral_0^u k(s) s^3 ds for the unit-radius kernel k:
    the first and second moments of the kernel's mass along a direction, out to u r."""
    u = np.clip(u, 0.0, 1.0)
    u2 = u * u
    if kind == "epanechnikov":
        return 4.0 * u * u2 * (1.0 / 3.0 - u2 / 5.0), u2 * u2 * (1.0 - 2.0 * u2 / 3.0)
    if kind == "biweight":
        m1 = 6.0 * u * u2 * (1.0 / 3.0 - 2.0 * u2 / 5.0 + u2 * u2 / 7.0)
        m2 = 6.0 * u2 * u2 * (0.25 - u2 / 3.0 + u2 * u2 / 8.0)
        return m1, m2
    raise ValueError(f"unknown kernel {kind!r}; choose one of {', '.join(KERNELS)}")


def kernel_variance_factor(kind: str = "epanechnikov") -> float:
    """pi r^2 Integral K_r^2 dA: the relative variance of an estimate is this / (photons in the disc)."""
    return {"epanechnikov": 4.0 / 3.0, "biweight": 9.0 / 5.0}[kind]


@dataclass(frozen=True)
class SurfaceBoundary:
    """Where the surface around each estimation point ends, along Q tangent directions.

    `extent_m[i, q]` is the distance from point i to the first boundary along its q-th
    direction (inf: none within the probed reach).
    """

    extent_m: np.ndarray  # (N, Q) float32
    reach_m: np.ndarray  # (N,) the largest radius the probes cover
    rays: int
    #: (N, Q) the probe directions' angles in the frame `orthonormal_basis(normals)`
    phi: np.ndarray | None = None

    def fraction(self, radii_m: np.ndarray, kind: str = "epanechnikov", index=None) -> np.ndarray:
        """F(y, r): the part of the kernel's mass on the surface, for radii <= reach."""
        ext = self.extent_m if index is None else self.extent_m[index]
        r = np.asarray(radii_m, np.float64)
        u = np.minimum(ext, r[:, None]) / np.maximum(r, 1e-300)[:, None]
        return np.maximum(kernel_mass_within(u, kind).mean(axis=1), MIN_FRACTION)

    def linear_correction_blocks(self, radii_m: np.ndarray, kind: str = "epanechnikov", threads: int = 1):
        """`linear_correction` in blocks of points on up to `threads` threads (the same numbers:
        every point's fit is its own)."""
        r = np.asarray(radii_m, np.float64)
        n = r.size
        if threads <= 1 or n <= _PROBE_BLOCK:
            return self.linear_correction(r, kind)
        blocks = [slice(lo, lo + _PROBE_BLOCK) for lo in range(0, n, _PROBE_BLOCK)]
        parts = map_blocks(lambda sl: SurfaceBoundary(self.extent_m[sl], self.reach_m[sl], 0,
                                                      None if self.phi is None else self.phi[sl])
                           .linear_correction(r[sl], kind), blocks, threads)  # fmt: skip
        return np.concatenate([p[0] for p in parts]), np.concatenate([p[1] for p in parts])

    def linear_correction(self, radii_m: np.ndarray, kind: str = "epanechnikov"):
        """(F, beta): the local-linear boundary kernel K (1 - beta . u) / (F - beta . a1), u = offset / r.

        With a0 = F, a1 = Integral_in u K, A2 = Integral_in u u^T K over the part of the disc on
        the surface (from the probed extents), beta = A2^-1 a1 makes the estimate exact for a
        linearly varying irradiance (Jones 1993): the plain renormalisation by F leaves a
        first-order bias g . a1 / a0 (about 0.34 r times the gradient at a straight edge).
        Where the disc is whole a1 = 0 and this is the plain kernel. Returns the 2-D beta in the
        frame (t, b) of `orthonormal_basis(normals)` and the denominator F - beta . a1.
        """
        r = np.asarray(radii_m, np.float64)
        n = r.size
        if self.phi is None:
            return self.fraction(r, kind), np.zeros((n, 2))
        u = np.minimum(self.extent_m, r[:, None]) / np.maximum(r, 1e-300)[:, None]
        a0 = kernel_mass_within(u, kind).mean(axis=1)
        m1, m2 = kernel_radial_moments(u, kind)
        c, s = np.cos(self.phi), np.sin(self.phi)
        a1 = np.stack([(m1 * c).mean(axis=1), (m1 * s).mean(axis=1)], axis=1)
        axx, axy, ayy = (m2 * c * c).mean(axis=1), (m2 * c * s).mean(axis=1), (m2 * s * s).mean(axis=1)
        det = axx * ayy - axy * axy
        whole = np.all(np.isinf(self.extent_m) | (self.extent_m >= r[:, None]), axis=1)
        ok = ~whole & (det > 1e-6 * np.maximum(axx + ayy, 1e-300) ** 2) & (a0 > MIN_FRACTION)
        beta = np.zeros((n, 2))
        safe = np.where(ok, det, 1.0)
        beta[:, 0] = np.where(ok, (ayy * a1[:, 0] - axy * a1[:, 1]) / safe, 0.0)
        beta[:, 1] = np.where(ok, (axx * a1[:, 1] - axy * a1[:, 0]) / safe, 0.0)
        denom = a0 - np.einsum("ij,ij->i", beta, a1)
        bad = ~(denom > 0.25 * a0)  # an ill-conditioned fit: plain renormalisation instead
        beta[bad] = 0.0
        denom = np.where(bad, a0, denom)
        return np.maximum(denom, MIN_FRACTION), beta

    @staticmethod
    def none(n: int) -> "SurfaceBoundary":
        return SurfaceBoundary(np.full((n, 1), np.inf, np.float32), np.full(n, np.inf), 0)


def _inside_own_triangle(positions, triangles_m, tri_index, reach) -> np.ndarray:
    """True where the disc of radius `reach` about a point lies inside the point's own triangle."""
    ok = tri_index >= 0
    out = np.zeros(positions.shape[0], bool)
    if not np.any(ok):
        return out
    t = triangles_m[tri_index[ok]].astype(np.float64)
    p = positions[ok]
    n = np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0])
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)
    dmin = np.full(p.shape[0], np.inf)
    for a, b in ((0, 1), (1, 2), (2, 0)):
        e = t[:, b] - t[:, a]
        # signed distance to the edge line, positive inside (towards the third vertex)
        inward = np.cross(n, e)
        inward /= np.maximum(np.linalg.norm(inward, axis=1, keepdims=True), 1e-300)
        c = t[:, 3 - a - b]
        sign = np.sign(np.einsum("ij,ij->i", c - t[:, a], inward))
        dist = sign * np.einsum("ij,ij->i", p - t[:, a], inward)
        dmin = np.minimum(dmin, dist)
    out[ok] = dmin >= reach[ok]
    return out


def _on_surface(caster, positions, normals, u, height, pi, qi, s, tri_normals, cos_tolerance) -> np.ndarray:
    """Is there surface (parallel to the point's) under the point moved by s along direction qi?"""
    p = positions[pi] + s[:, None] * u[pi, qi] + height[pi, None] * normals[pi]
    h = caster.closest_hit(p, np.ascontiguousarray(-normals[pi]))
    on = h.hit & (h.distance_m <= 2.0 * height[pi])
    if tri_normals is not None:
        tn = tri_normals[np.maximum(h.triangle, 0)]
        on &= np.abs(np.einsum("ij,ij->i", tn, normals[pi])) >= cos_tolerance
    return on


def probe_boundary(
    caster: RayCaster,
    positions: np.ndarray,
    normals: np.ndarray,
    reach_m: np.ndarray,
    rng: np.random.Generator,
    *,
    triangles_m: np.ndarray | None = None,
    tri_index: np.ndarray | None = None,
    tri_normals: np.ndarray | None = None,
    plane_tolerance: float = 0.1,
    cos_tolerance: float = 0.9,
    directions: int = 16,
    open_probes: int = 4,
) -> SurfaceBoundary:
    """Probe, with rays, where the surface around each point ends (see the module docstring).

    `normals` point to the lit side. The tangent rays run at height plane_tolerance x reach
    (the slab the photons are taken from). With `tri_index` (the triangle each point lies
    on), points whose disc lies inside their own triangle skip the open-edge probes.
    """
    n = positions.shape[0]
    q = int(directions)
    if n == 0:
        return SurfaceBoundary(np.zeros((0, q), np.float32), np.zeros(0), 0)
    reach = np.asarray(reach_m, np.float64)
    phi = 2.0 * np.pi * (np.arange(q)[None, :] + rng.random((n, 1))) / q  # stratified, rotated per point
    # blocks of points are independent (the random rotations are drawn above): on threads
    args = (caster, positions, normals, reach, phi, triangles_m, tri_index, tri_normals, plane_tolerance,
            cos_tolerance, int(open_probes))  # fmt: skip
    blocks = [np.arange(lo, min(n, lo + _PROBE_BLOCK)) for lo in range(0, n, _PROBE_BLOCK)]
    parts = map_blocks(lambda idx: _probe_block(idx, *args), blocks, caster.threads)
    ext = np.concatenate([p[0] for p in parts])
    rays = sum(p[1] for p in parts)
    return SurfaceBoundary(ext.astype(np.float32), reach, rays, phi.astype(np.float32))


def _probe_block(idx, caster, positions, normals, reach, phi, triangles_m, tri_index, tri_normals,
                 plane_tolerance, cos_tolerance, open_probes):  # fmt: skip
    """`probe_boundary` for the points idx (a contiguous range): (their extents (len, Q), rays cast)."""
    positions, normals, reach, phi = positions[idx], normals[idx], reach[idx], phi[idx]
    if tri_index is not None:
        tri_index = tri_index[idx]
    n, q = idx.size, phi.shape[1]
    height = np.maximum(plane_tolerance * reach, 20.0 * caster.epsilon_m)
    t, b = orthonormal_basis(normals)
    u = np.cos(phi)[:, :, None] * t[:, None, :] + np.sin(phi)[:, :, None] * b[:, None, :]  # (n, q, 3)
    origin = positions + height[:, None] * normals
    o = np.repeat(origin, q, axis=0)
    d = u.reshape(-1, 3)
    hits = caster.closest_hit(o, d)
    ext = np.where(hits.distance_m <= np.repeat(reach, q), hits.distance_m, np.inf).reshape(n, q)
    rays = n * q
    if open_probes > 0:
        if triangles_m is not None and tri_index is not None:
            need = ~_inside_own_triangle(positions, triangles_m, tri_index, reach)
        else:
            need = np.ones(n, bool)
        idx = np.flatnonzero(need)
        if idx.size:
            # open edges: is there surface under the probe at the full reach? where not, bisect
            # the distance to the edge (`open_probes` halvings: resolution reach / 2^(steps+1))
            pi, qi = np.repeat(idx, q), np.tile(np.arange(q), idx.size)
            lo = np.zeros(pi.size)
            # up to the wall the tangent ray found (just short of it), else the full reach
            hi = np.minimum(reach[pi], 0.999 * ext[pi, qi])
            on = _on_surface(caster, positions, normals, u, height, pi, qi, hi, tri_normals, cos_tolerance)
            rays += pi.size
            open_ = ~on
            pi, qi, lo, hi = pi[open_], qi[open_], lo[open_], hi[open_]
            for _ in range(int(open_probes)):
                if pi.size == 0:
                    break
                mid = 0.5 * (lo + hi)
                on = _on_surface(caster, positions, normals, u, height, pi, qi, mid, tri_normals, cos_tolerance)
                rays += pi.size
                lo = np.where(on, mid, lo)
                hi = np.where(on, hi, mid)
            if pi.size:
                ext[pi, qi] = np.minimum(ext[pi, qi], 0.5 * (lo + hi))
    return ext, rays


def photon_tree(positions_m: np.ndarray) -> cKDTree:
    """The kd-tree of a photon map's hits."""
    return cKDTree(positions_m, leafsize=32, balanced_tree=False, compact_nodes=False)


def photon_rows(positions_m, normals, flux_lm, batch) -> tuple[np.ndarray, cKDTree | None]:
    """A photon map's packed rows (x, y, z, nx, ny, nz, flux, batch) in Morton order, and the
    kd-tree of their positions (its indices are rows of the pack). Also timed by the automatic
    method's probe, as a photon map pass's least cost."""
    pack = np.concatenate([positions_m, normals, flux_lm[:, None], batch[:, None].astype(np.float64)], axis=1)
    if pack.shape[0] == 0:
        return pack, None
    pack = pack[morton_order(pack[:, :3])]
    return pack, photon_tree(np.ascontiguousarray(pack[:, :3]))


class PhotonMap:
    """A kd-tree over a set of photon hits, with surface-bound kernel estimates."""

    def __init__(
        self,
        positions: np.ndarray,
        normals: np.ndarray,
        flux_lm: np.ndarray,
        batch: np.ndarray,
        batches: int,
        *,
        kernel: str = "epanechnikov",
        plane_tolerance: float = 0.1,
        cos_tolerance: float = 0.9,
        workers: int = 2,
        check=None,
        background: bool = False,
    ):
        """`check`: called between chunks of queries (a RunControl's `check`: raises on cancel).
        `background`: build the kd-tree (and the packed rows) on a background thread of the
        `workers` pool (`threads.in_background`); what needs them waits for it, the kNN radii of a random
        subsample (`knn_radius` with `rng`) do not (they build their own tree)."""
        if kernel not in KERNELS:
            raise ValueError(f"unknown kernel {kernel!r}; choose one of {', '.join(KERNELS)}")
        self.positions = np.ascontiguousarray(positions, np.float64)
        self.normals = np.ascontiguousarray(normals, np.float64)
        self.flux = np.ascontiguousarray(flux_lm, np.float64)
        self.batch = np.ascontiguousarray(batch, np.int64)
        self.batches = int(batches)
        self.kernel = kernel
        self.tau = float(plane_tolerance)
        self.cos_tol = float(cos_tolerance)
        self.count = int(self.flux.size)
        self.neighbours_visited = 0
        self.workers = max(1, int(workers))
        self.check = check or (lambda: None)
        self._built = in_background(self._build, self.workers if background else 1)

    def _build(self):
        """(the packed rows, the kd-tree): one row per photon (position, normal, flux, batch), so a
        neighbour costs a single gather. The rows are in Morton order and the tree is built on
        them (its indices are rows of the pack): a chunk of Morton-ordered queries then gathers
        from a compact range of memory (see `estimate`). The same whichever thread builds it."""
        t = time.perf_counter()
        pack, tree = photon_rows(self.positions, self.normals, self.flux, self.batch)
        self._build_s = time.perf_counter() - t
        return pack, tree

    @property
    def pack(self) -> np.ndarray:
        return self._built.result()[0]

    @property
    def tree(self) -> cKDTree | None:
        """The kd-tree of the photons (waits for a background build)."""
        return self._built.result()[1]

    @property
    def build_seconds(self) -> float:
        """Wall seconds the packed rows and the kd-tree took to build, on whichever thread (waits)."""
        self._built.result()
        return self._build_s

    # -- public ------------------------------------------------------------------------
    def knn_radius(
        self,
        y,
        n,
        k: int,
        max_radius_m: np.ndarray | float,
        min_radius_m: float = 0.0,
        rng: np.random.Generator | None = None,
        sample_k: int = 12,
    ):
        """Radius holding about k same-surface photons around each point (capped).

        Found as the radius of the `sample_k`-th nearest photon among a random subset of
        sample_k / k of the photons (the query's cost grows with the neighbours it keeps):
        the radius has a random error of ~1/sqrt(sample_k), which costs nothing in bias,
        since each estimate is then a fixed-radius one.
        """
        y = np.ascontiguousarray(y, np.float64)
        if rng is None or sample_k >= k:
            pack = self.pack  # the tree's indices are its rows
            return self._knn_radius(self.tree, pack[:, :3], pack[:, 3:6], y, n, k, max_radius_m, min_radius_m)
        take = np.flatnonzero(rng.random(self.count) < sample_k / k)
        pos = self.positions[take]
        order = morton_order(pos)
        pos, nrm = pos[order], self.normals[take[order]]  # in Morton order (see `_build`)
        if pos.shape[0] == 0:
            return np.maximum(np.broadcast_to(np.asarray(max_radius_m, np.float64), (y.shape[0],)), min_radius_m)
        tree = cKDTree(pos, leafsize=16, balanced_tree=False, compact_nodes=False)
        return self._knn_radius(tree, pos, nrm, y, n, int(sample_k), max_radius_m, min_radius_m)

    def _knn_radius(self, tree, positions, normals, y, n, k, max_radius_m, min_radius_m):
        n_pts = y.shape[0]
        count = positions.shape[0]
        cap = np.broadcast_to(np.asarray(max_radius_m, np.float64), (n_pts,)).copy()
        radius = cap.copy()
        if count == 0 or n_pts == 0:
            return np.maximum(radius, min_radius_m)
        todo = np.arange(n_pts)
        kq = 2 * k + 8
        for _round in range(3):
            if todo.size == 0:
                break
            step = _chunk(kq)
            kk = int(min(kq, count))
            chunks = [todo[lo : lo + step] for lo in range(0, todo.size, step)]

            def one(idx, kk=kk):
                return self._knn_chunk(tree, positions, normals, y, n, k, cap, idx, kk, count)

            again = []
            for idx, r, short, visited in map_blocks(one, chunks, self.workers):
                radius[idx] = r
                again.append(idx[short])
                self.neighbours_visited += visited
            todo = np.concatenate(again) if again else np.zeros(0, np.int64)
            kq *= 4
        return np.maximum(radius, min_radius_m)

    def _knn_chunk(self, tree, positions, normals, y, n, k, cap, idx, kk, count):
        """One chunk of `_knn_radius`: (idx, radii, rows to ask again with more neighbours, neighbours seen)."""
        bound = float(cap[idx].max()) * np.sqrt(1.0 + self.tau**2) * 1.0001
        self.check()
        d, i = tree.query(y[idx], k=kk, distance_upper_bound=bound, workers=block_share(self.workers))
        if kk == 1:
            d, i = d[:, None], i[:, None]
        ok = np.isfinite(d)
        j = np.where(ok, i, 0)
        delta = positions[j] - y[idx][:, None, :]
        h = np.einsum("ijk,ik->ij", delta, n[idx])
        # slab relative to the distance itself (the radius is what is being found)
        ok &= (np.abs(h) <= self.tau * np.where(ok, d, 0.0)) & (
            np.einsum("ijk,ik->ij", normals[j], n[idx]) >= self.cos_tol
        )
        dt = np.sqrt(np.sort(np.where(ok, np.maximum(d * d - h * h, 0.0), np.inf), axis=1))
        have = ok.sum(axis=1)
        kth = dt[:, k - 1] if dt.shape[1] >= k else np.full(idx.size, np.inf)
        complete = np.isinf(d[:, -1]) | (kk >= count)  # nothing missed within the cap
        r = np.where(have >= k, kth, np.where(complete, cap[idx], d[:, -1]))
        short = (have < k) & ~complete & (d[:, -1] < cap[idx])
        return idx, np.minimum(r, cap[idx]), short, int(d.size)

    def estimate(
        self,
        y: np.ndarray,
        n: np.ndarray,
        radii_m: np.ndarray,
        fraction: np.ndarray | None = None,
        expected_count: float = 64.0,
        beta: np.ndarray | None = None,
    ) -> np.ndarray:
        """(N, batches) irradiance estimates, lux: each batch's photons on their own (full flux each).

        `fraction` normalises each point's kernel (the boundary correction); with `beta` (N, 2)
        too, the kernel is the local-linear boundary kernel (see SurfaceBoundary.linear_correction).

        The neighbours come from k-nearest queries in chunks of points with radii within 15 %
        (one search bound fits the chunk), each chunk in Morton order, from a map whose rows are
        in Morton order (`_build`): 1.40 -> 1.11 s on the paper's room's gather hits, 1.25 ->
        1.18 s on the 16-room floor's. (A dual-tree search for exactly the pairs within reach,
        `cKDTree.sparse_distance_matrix` per chunk, was faster on the floor, 0.93 s, and slower
        on the room, 1.6-2.0 s, whatever the chunking: not used.)
        """
        y = np.ascontiguousarray(y, np.float64)
        n_pts = y.shape[0]
        out = np.zeros((n_pts, self.batches))
        if self.count == 0 or n_pts == 0:
            return out
        r = np.asarray(radii_m, np.float64)
        frac = np.ones(n_pts) if fraction is None else np.asarray(fraction, np.float64)
        kq = int(2.5 * expected_count + 16)
        key = morton_keys(y)
        todo = np.argsort(r, kind="stable")
        while todo.size:
            chunks = list(_radius_chunks(todo, r, _chunk(kq), key))
            # chunks are independent (a point's sum does not depend on its chunk): on threads
            parts = map_blocks(lambda idx, kq=kq: self._estimate_chunk(y, n, r, frac, beta, idx, kq), chunks,
                               self.workers)  # fmt: skip
            again = []
            for idx, keep, sums, truncated, visited in parts:
                out[idx[keep]] = sums[keep]
                again.append(idx[truncated])
                self.neighbours_visited += visited
            todo = np.concatenate(again) if again else np.zeros(0, np.int64)
            kq *= 4
        return out

    def _estimate_chunk(self, y, n, r, frac, beta, idx, kq: int):
        """One chunk of `estimate`: (idx, complete rows, their (len(idx), batches) sums, rows whose
        kq nearest photons did not reach their radius (asked again with more), neighbours seen)."""
        ri = r[idx]
        reach = ri * np.sqrt(1.0 + self.tau**2)  # radius r in the plane, tau r off it
        bound = float(reach.max()) * 1.0001
        self.check()
        d, i = self.tree.query(y[idx], k=int(min(kq, self.count)), distance_upper_bound=bound,
                               workers=block_share(self.workers))  # fmt: skip
        if d.ndim == 1:
            d, i = d[:, None], i[:, None]
        truncated = np.isfinite(d[:, -1]) & (d[:, -1] <= reach)
        if kq >= self.count:
            truncated[:] = False
        keep = ~truncated
        # only the neighbours within the point's own reach
        rows, cols = np.nonzero(d <= reach[:, None])
        q = self.pack[i[rows, cols]]
        nr = n[idx][rows]
        yn = np.einsum("ij,ij->i", y[idx], n[idx])
        h = np.einsum("ij,ij->i", q[:, :3], nr) - yn[rows]
        rr = ri[rows]
        dd = d[rows, cols]
        s2 = (dd * dd - h * h) / (rr * rr)
        ok = (np.abs(h) <= self.tau * rr) & (np.einsum("ij,ij->i", q[:, 3:6], nr) >= self.cos_tol) & (s2 < 1.0)
        w = np.where(ok, kernel_profile(s2, self.kernel) * q[:, 6] / (ri * ri * frac[idx])[rows], 0.0)
        if beta is not None:
            bi = beta[idx]
            lin = np.flatnonzero(np.any(bi != 0.0, axis=1))
            if lin.size:  # points near a boundary: the linear factor (1 - beta . u)
                t, b = orthonormal_basis(n[idx[lin]])
                sel = np.flatnonzero(np.isin(rows, lin))
                loc = np.searchsorted(lin, rows[sel])
                delta = q[sel, :3] - y[idx][rows[sel]]
                ut = np.einsum("ij,ij->i", delta, t[loc]) / rr[sel]
                ub = np.einsum("ij,ij->i", delta, b[loc]) / rr[sel]
                w[sel] *= 1.0 - (bi[lin[loc], 0] * ut + bi[lin[loc], 1] * ub)
        slot = rows * self.batches + q[:, 7].astype(np.int64)
        sums = np.bincount(slot, weights=w, minlength=idx.size * self.batches)
        return idx, keep, sums.reshape(idx.size, self.batches), truncated, int(d.size)
