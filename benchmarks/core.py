"""Core solver benchmarks: ray casting wrapper vs bare Embree, direct light, and the splitting rule's error.

    ./lucerna.sh python benchmarks/core.py [--quick]

Prints plain-text tables (paste them into a README):

(a) rays per second of `solver.raytrace.RayCaster` (closest_hit, occluded) against one bare embreex
    call (`EmbreeScene.run(o, d, output=1)` / `run(o, d, dists=t, query="OCCLUDED")` on float32
    arrays prepared beforehand) on a ~10k and a ~1M triangle scene: a geodesic sphere enclosing a
    random soup of small triangles, rays from inside in random directions (every ray hits).
    The wrapper gets float64 arrays, as its callers pass them (its conversion is part of its cost).
    Rows: the wrapper with 1 thread and with its default thread count; ratio = wrapper / bare.
(b) direct illuminance, 100 luminaires x 10,000 points (the paper's room, 100 x 100 floor grid,
    shadow rays against the room's walls): the paper's point downlights, and the same with a
    0.6 x 0.6 m luminous opening (splitting and 2 x 2 Gauss nodes per cell).
(c) the splitting rule: a 0.6 x 0.3 m Lambertian rectangle against the exact configuration factor
    at points on parallel and perpendicular planes (including planes that cut through the opening),
    max and mean relative error by distance band in luminaire sizes, at split factors 5 and 10:
    for the solver's rule, for one node per cell (centre) with cut cells clipped, and for the rule
    before December 2026 (centre only, cut cells not clipped), switched in the same run.

Timings are the best of 3 (the machine may be shared: compare ratios measured in the same run;
(b) also gives the process CPU time, less sensitive to other load). Runs in ~1-3 minutes.
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
for p in (ROOT, ROOT / "benchmarks"):
    if str(p) not in sys.path:
        sys.path.insert(0, str(p))

import machine  # noqa: E402
from embreex import rtcore_scene  # noqa: E402
from embreex.mesh_construction import TriangleMesh  # noqa: E402

import solver.direct as direct  # noqa: E402
from reference_solutions.configuration_factors import lambertian_rectangle_lux  # noqa: E402
from solver.photometry import Lambertian  # noqa: E402
from solver.raytrace import RayCaster  # noqa: E402
from solver.scene import Luminaire  # noqa: E402
from solver.scenes import icosphere, paper_room  # noqa: E402


def best_of(fn, repeats=3, cpu=False):
    """Best wall time of `repeats` calls (and, with cpu=True, the best CPU time of this process too)."""
    wall, proc = [], []
    for _ in range(repeats):
        t, c = time.perf_counter(), time.process_time()
        fn()
        wall.append(time.perf_counter() - t)
        proc.append(time.process_time() - c)
    return (min(wall), min(proc)) if cpu else min(wall)


def table(title, header, rows):
    widths = [max(len(str(x)) for x in col) for col in zip(header, *rows, strict=True)]
    line = "  ".join("-" * w for w in widths)
    out = [title, line, "  ".join(str(h).rjust(w) for h, w in zip(header, widths, strict=True)), line]
    out += ["  ".join(str(c).rjust(w) for c, w in zip(r, widths, strict=True)) for r in rows]
    out.append(line)
    print("\n".join(out) + "\n", flush=True)


def machine_info():
    m = machine.describe()
    import embreex

    print(f"date      {m['date']}")
    print(f"machine   {m['node']}  {m['cpu']}  nproc {m['nproc']} (os.cpu_count {os.cpu_count()})")
    print(f"load avg  {m['load']} (1, 5, 15 min) at start")
    print(f"python    {platform.python_version()}  numpy {np.__version__}  embreex {embreex.__version__}")
    print(f"wrapper   default threads {RayCaster(np.zeros((0, 3, 3))).threads}\n", flush=True)


# -- (a) ray casting -----------------------------------------------------------------------------


def soup_scene(triangles, rng):
    """A geodesic sphere of radius 10 (closed: every ray from inside hits) around a soup of small triangles."""
    sub = max(1, int(round(np.log(triangles / 2 / 20) / np.log(4))))
    sphere = icosphere(10.0, sub)
    n_soup = max(0, triangles - len(sphere))
    centre = rng.uniform(-6.0, 6.0, (n_soup, 1, 3))
    size = 0.6 * (1e4 / max(n_soup, 1)) ** (1 / 3)  # similar occupancy for both sizes
    soup = centre + rng.normal(scale=size, size=(n_soup, 3, 3))
    return np.concatenate([sphere, soup.astype(np.float32)])


def race(fns, repeats=3):
    """Best time of each function, the repeats interleaved (a load spike then hurts all alike)."""
    best = [np.inf] * len(fns)
    for _ in range(repeats):
        for i, fn in enumerate(fns):
            t = time.perf_counter()
            fn()
            best[i] = min(best[i], time.perf_counter() - t)
    return best


def bench_scene(label, tris, n_rays, rng, rows):
    o = rng.uniform(-5.0, 5.0, (n_rays, 3))
    d = rng.normal(size=(n_rays, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    t_build = time.perf_counter()
    bare = rtcore_scene.EmbreeScene()
    TriangleMesh(bare, np.ascontiguousarray(tris, np.float32))
    bare.run(np.zeros((1, 3), np.float32), np.array([[0, 0, 1]], np.float32))  # builds the BVH
    t_build = time.perf_counter() - t_build
    o32, d32 = np.ascontiguousarray(o, np.float32), np.ascontiguousarray(d, np.float32)
    hit = bare.run(o32, d32, output=1)
    dist = (0.5 * hit["tfar"]).astype(np.float64)  # half the segments end before the hit, half beyond
    dist[::2] = 2.0 * hit["tfar"][::2]
    dist32 = np.ascontiguousarray(dist, np.float32)
    single = RayCaster(tris, threads=1)
    default = RayCaster(tris)
    casters = {1: single, default.threads: default}
    for c in casters.values():
        c.closest_hit(o[:1], d[:1])  # builds the BVH
    queries = {
        "closest_hit": (lambda: bare.run(o32, d32, output=1), lambda c: c.closest_hit(o, d)),
        "occluded": (
            lambda: bare.run(o32, d32, dists=dist32, query="OCCLUDED"), lambda c: c.occluded(o, d, dist),
        ),
    }
    for query, (bare_fn, wrapped) in queries.items():
        fns = [bare_fn, *(lambda c=c, w=wrapped: w(c) for c in casters.values())]
        t_bare, *t_wrap = race(fns)
        for threads, t in zip(casters, t_wrap, strict=True):
            rows.append([
                f"{label} ({len(tris):,})", query, threads, f"{n_rays / t_bare / 1e6:.2f}",
                f"{n_rays / t / 1e6:.2f}", f"{t_bare / t:.2f}",
            ])
    print(f"  scene {label}: {len(tris):,} triangles, BVH build {t_build:.2f} s, "
          f"{n_rays:,} rays, {np.mean(hit['primID'] >= 0):.0%} hit", flush=True)


def bench_rays(quick):
    rng = np.random.default_rng(0)
    rows = []
    n_rays = 200_000 if quick else 1_000_000
    for label, n_tri in (("10k", 10_000), ("1M", 1_000_000)):
        bench_scene(label, soup_scene(n_tri, rng), n_rays, rng, rows)
    table(
        "(a) rays per second, millions (best of 3, interleaved): wrapper vs one bare embreex call",
        ["scene (triangles)", "query", "wrapper threads", "bare 1 call", "wrapper", "wrapper / bare"],
        rows,
    )


# -- (b) direct light ----------------------------------------------------------------------------


def bench_direct(quick):
    room = paper_room(grid_cells=100)
    caster = RayCaster(room.surfaces.triangles_m)
    p, n = room.points.positions_m, room.points.normals
    area = tuple(
        Luminaire(lum.name, lum.position_m, lum.distribution, opening_m=(0.6, 0.6, 0.0)) for lum in room.luminaires
    )
    rows = []
    for label, lums in (("point downlights", room.luminaires), ("0.6 x 0.6 m openings", area)):
        result = {}

        def run(lums=lums, result=result):
            result["r"] = direct.direct_illuminance_at(caster, p, n, lums, split_factor=10.0)

        t, cpu = best_of(run, 1 if quick else 3, cpu=True)
        r = result["r"]
        rows.append([
            label, f"{len(lums)} x {len(p):,}", f"{t:.2f}", f"{cpu:.2f}", f"{r.pairs:,}", f"{r.shadow_rays:,}",
            f"{r.pairs / t / 1e6:.2f}", f"{r.illuminance_lux.mean():.2f}",
        ])
    table(
        "(b) direct illuminance in the paper's room (10 x 10 x 4 m, floor grid 100 x 100), split factor 10, "
        "shadows on",
        ["luminaires", "luminaires x points", "wall s", "CPU s", "(point, cell) pairs", "shadow rays",
         "M pairs/s (wall)", "mean E (lx)"],
        rows,
    )


# -- (c) splitting rule --------------------------------------------------------------------------

A, B = 0.6, 0.3
SIZE = float(np.hypot(A, B))
BANDS = ((1, 2), (2, 5), (5, 10), (10, 20))


def split_points(rng):
    """Local points (source at 0, emitting towards -z) with normals: parallel planes z = -h, normal +z;
    perpendicular planes x = c / y = c (cutting through the opening and beside it), normals +-x / +-y."""
    ext = 20.0 * SIZE
    pts, nrm, cut = [], [], []
    for h in (0.05, 0.3, 1.0, 3.0):
        xy = rng.uniform(-ext, ext, (6000, 2))
        pts.append(np.c_[xy, np.full(len(xy), -h)])
        nrm.append(np.tile([0.0, 0.0, 1.0], (len(xy), 1)))
        cut.append(np.zeros(len(xy), bool))
    for axis, cs, half in ((0, (-1.5, -0.2, 0.0, 0.1, 0.5), A / 2), (1, (-1.0, 0.05, 0.4), B / 2)):
        for c in cs:
            for sign in (1.0, -1.0):
                m = 3000
                q = np.zeros((m, 3))
                q[:, axis] = c
                q[:, 1 - axis] = rng.uniform(-ext, ext, m)
                q[:, 2] = rng.uniform(-ext, 0.0, m)
                v = np.zeros(3)
                v[axis] = sign
                pts.append(q)
                nrm.append(np.tile(v, (m, 1)))
                cut.append(np.full(m, abs(c) < half))
    return np.concatenate(pts), np.concatenate(nrm), np.concatenate(cut)


def bench_split(quick):
    rng = np.random.default_rng(1)
    pl, nl, cut = split_points(rng)
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    rot = q * np.sign(np.diag(r))
    if np.linalg.det(rot) < 0:
        rot[:, 0] = -rot[:, 0]
    centre = np.array([0.3, -0.2, 2.0])
    lum = Luminaire("panel", centre, Lambertian.from_flux(1000.0), rotation=rot, opening_m=(A, B, 0.0))
    p, n = centre + pl @ rot.T, nl @ rot.T
    ref = lambertian_rectangle_lux(p, n, centre, rot[:, 0], rot[:, 1], A, B, 1000.0, emitting_side=-1)
    dist = np.linalg.norm(pl, axis=1) / SIZE
    empty = RayCaster(np.zeros((0, 3, 3)))
    rows = []
    saved_nodes, saved_clip = direct._GAUSS_NODES, direct._clipped_nodes

    def centre_only(s_centre, grad, half_m):  # the former rule: a cut cell is its centre, if in front
        return np.zeros((len(s_centre), 1, 3)), (s_centre > 0.0).astype(float)[:, None]

    rules = (
        ("solver: 2x2 Gauss per cell, cut cells clipped", saved_nodes, saved_clip),
        ("cell centre, cut cells clipped", 1, saved_clip),
        ("cell centre, not clipped (before)", 1, centre_only),
    )
    try:
        for rule, nodes, clip in rules:
            direct._GAUSS_NODES, direct._clipped_nodes = nodes, clip
            for factor in (5.0, 10.0):
                e = direct.direct_illuminance_at(empty, p, n, [lum], split_factor=factor).illuminance_lux
                rel = np.abs(e - ref) / np.where(ref > 0, ref, 1.0)
                for planes, sel in (("uncut planes", ~cut), ("cutting planes", cut)):
                    row = [rule, f"{factor:g}", planes]
                    for lo, hi in BANDS:
                        m = sel & (ref > 0) & (dist >= lo) & (dist < hi)
                        row.append(f"{100 * rel[m].max():.3f} / {100 * rel[m].mean():.4f}")
                    rows.append(row)
    finally:
        direct._GAUSS_NODES, direct._clipped_nodes = saved_nodes, saved_clip
    table(
        f"(c) Lambertian rectangle {A} x {B} m vs exact configuration factor: max / mean relative error, %, "
        f"by distance in luminaire sizes ({len(p):,} points, {int(cut.sum()):,} on planes cutting the opening)",
        ["rule", "split factor", "points", *(f"{lo}-{hi} sizes" for lo, hi in BANDS)],
        rows,
    )


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="fewer rays and repeats (a smoke run)")
    args = ap.parse_args()
    start = time.perf_counter()
    machine_info()
    bench_rays(args.quick)
    bench_direct(args.quick)
    bench_split(args.quick)
    print(f"total {time.perf_counter() - start:.0f} s")


if __name__ == "__main__":
    main()
