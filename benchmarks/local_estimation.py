"""Local estimations against the paper's two problems and closed enclosures: error and wall time.

    ./lucerna.sh python benchmarks/local_estimation.py [--quick]

Prints tables like the paper's Table 1 (Sobolev) and Table 2 (the room), plus enclosures (area
averages, and every point of a sphere), 20 seeds against the reported standard error, the double
local estimate and the stopping rule. References: reference_solutions
(Sobolev's Hankel integral; converged flux-conserving radiosity of the room at 0.25 m
patches; Phi / (A (1 - rho)) for enclosures). Wall times are for this machine, whatever
else it is doing: compare rows of one run.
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
sys.path.insert(0, str(ROOT))

from reference_solutions import paper_room as converged_room  # noqa: E402
from reference_solutions import sobolev  # noqa: E402
from solver.local_estimation import LocalEstimationSettings, local_estimation, luminance  # noqa: E402
from solver.scene import CalculationPoints, Scene  # noqa: E402
from solver.scenes import closed_box, closed_sphere, paper_room, sobolev_planes  # noqa: E402

PAPER_TABLE1 = [  # the paper's published figures (NOTES.md): method, delta %, sigma lx, r, time
    ("paper: photon maps", 3.64, 0.0496, 0.9963, "2 s"),
    ("paper: local estimations", 2.14, 0.0214, 0.9999, "2 s"),
    ("DIALux evo", 4.97, 0.0717, 0.9931, "2 s"),
    ("Lightscape 3.2 (radiosity)", 5.55, 0.0552, 0.9995, "10 s"),
]
PAPER_TABLE2 = {  # rho: (photon maps, local est., DIALux, Lightscape, three-surface balance)
    0.9: (5777, 5610, 4272, 3870, 5621), 0.8: (3222, 3141, 2803, 2707, 3140),
    0.7: (2372, 2331, 2203, 2169, 2326), 0.6: (1964, 1945, 1881, 1867, 1931),
    0.5: (1728, 1715, 1688, 1680, 1704), 0.4: (1580, 1571, 1555, 1555, 1561),
    0.3: (1483, 1474, 1470, 1470, 1469), 0.2: (1419, 1413, 1411, 1413, 1408),
    0.1: (1379, 1378, 1374, 1375, 1370), 0.0: (1356, 1356, 1353, 1353, 1348),
}  # fmt: skip


def sobolev_table(photon_counts, seeds=(0, 1, 2)) -> None:
    r = np.arange(0.0, 2.0001, 0.1)
    exact = sobolev.reflected_lux(r, 1, 0.9, 0.9, 0.5, 0.5, 1.0)
    scene = sobolev_planes(radii_m=r)
    print("Table 1. Sobolev's problem (rho1 = rho2 = 0.9, h1 = h2 = 0.5 m, I = 1 cd; planes 400 x 400 m):")
    print("reflected illuminance on plane 1, r = 0 .. 2 m (21 points)\n")
    print(f"{'method':44s} {'delta %':>8s} {'max %':>7s} {'RMS lx':>8s} {'Pearson r':>10s} {'SE %':>6s} {'wall s':>7s}")
    for name, d, s, p, t in PAPER_TABLE1:
        print(f"{name:44s} {d:8.2f} {'':>7s} {s:8.4f} {p:10.4f} {'':>6s} {t:>7s}")
    for n in photon_counts:
        # batches of a power of two: the quasi-random chains' Sobol' sets are balanced then
        per_batch = 1 << int(round(np.log2(n / 10)))
        n = per_batch * 10
        for seed in seeds:
            res = local_estimation(scene, LocalEstimationSettings(
                photons_per_batch=per_batch, min_batches=10, max_batches=10, seed=seed))
            rel = res.reflected_lux / exact - 1.0
            rms = float(np.sqrt(np.mean((res.reflected_lux - exact) ** 2)))
            pearson = float(np.corrcoef(res.reflected_lux, exact)[0, 1])
            print(f"{f'Lucerna local est., {n:,} photons, seed {seed}':44s} {100 * np.mean(np.abs(rel)):8.3f} "
                  f"{100 * np.max(np.abs(rel)):7.3f} {rms:8.5f} {pearson:10.6f} "
                  f"{100 * np.mean(res.standard_error_lux / exact):6.3f} {res.seconds:7.2f}")
    print()


def room_table(rhos, photons_per_batch: int, batches: int) -> None:

    print("Table 2. The paper's room (10 x 10 x 4 m, 100 x 1800 lm): floor average illuminance, lx")
    print("reference: converged flux-conserving radiosity (0.25 m patches) at the cell centres, reference_solutions.paper_room;")
    print(f"Lucerna: {photons_per_batch * batches:,} photons ({batches} batches), 40 x 40 cell-centre floor grid\n")
    print(f"{'rho':>4s} {'converged':>9s} {'JSON':>8s} {'Lucerna':>8s} {'error %':>8s} {'SE %':>6s} {'RMS %':>6s} "
          f"{'wall s':>6s} | {'paper PM':>8s} {'paper LE':>8s} {'DIALux':>7s} {'Lightsc.':>8s} {'3-surf.':>7s}")
    for rho in rhos:
        ref = converged_room.room_reference(rho)
        floor_ref, grid_ref = ref.floor_mean, ref.centre_grid
        scene = paper_room(rho)
        res = local_estimation(scene, LocalEstimationSettings(
            photons_per_batch=photons_per_batch, min_batches=batches, max_batches=batches, seed=1))
        e = res.illuminance_lux
        avg = float(e.mean())
        se_avg = res.standard_error_of(np.ones(e.size))
        rms = float(np.sqrt(np.mean((e / grid_ref - 1.0) ** 2)))
        p = PAPER_TABLE2[round(rho, 1)]
        print(f"{rho:4.1f} {floor_ref:9.1f} {ref.json_mean:8.1f} {avg:8.1f} "
              f"{100 * (avg / floor_ref - 1):+8.3f} {100 * se_avg / avg:6.3f} {100 * rms:6.2f} {res.seconds:6.1f} | "
              f"{p[0]:8d} {p[1]:8d} {p[2]:7d} {p[3]:8d} {p[4]:7d}")
    print("(paper columns: the paper's published values; its max deviation 0.725% for local estimations)\n")


def enclosure_table(photons_per_batch: int) -> None:
    print("Closed enclosures: area-average illuminance against Phi / (A (1 - rho)), 1000 lm isotropic source")
    print(f"{'enclosure':24s} {'rho':>5s} {'exact lx':>9s} {'Lucerna':>9s} {'error %':>8s} {'SE %':>6s} {'wall s':>6s}")
    for name, build in (("box 4 x 3 x 2.5 m", lambda rho: closed_box(rho=rho, cell_m=1.0)[0]),
                        ("sphere R = 1 m (5120 tri)", lambda rho: closed_sphere(rho=rho, subdivisions=4)[0])):
        for rho in (0.5, 0.7, 0.9, 0.95):
            base = build(rho)
            tri = base.surfaces.triangles_m.astype(np.float64)
            areas = base.surfaces.areas_m2()
            rng = np.random.default_rng(11)
            k = rng.choice(len(tri), 400, p=areas / areas.sum())
            u = rng.random((400, 2))
            u[u.sum(1) > 1] = 1.0 - u[u.sum(1) > 1]
            pts = tri[k, 0] + u[:, :1] * (tri[k, 1] - tri[k, 0]) + u[:, 1:] * (tri[k, 2] - tri[k, 0])
            scene = Scene(base.surfaces, CalculationPoints(pts, base.surfaces.normals()[k]), base.luminaires)
            res = local_estimation(scene, LocalEstimationSettings(
                photons_per_batch=photons_per_batch, min_batches=10, max_batches=10, seed=2))
            a = areas.sum()
            exact_refl = rho * 1000.0 / (a * (1.0 - rho))
            est = float(res.reflected_lux.mean())
            se = float(np.hypot(res.standard_error_of(np.ones(400)), res.reflected_lux.std(ddof=1) / 20.0))
            # total = exact mean direct (Phi / A) + the estimated reflected mean
            print(f"{name:24s} {rho:5.2f} {1000 / (a * (1 - rho)):9.2f} {1000 / a + est:9.2f} "
                  f"{100 * (est - exact_refl) / (1000 / (a * (1 - rho))):+8.3f} "
                  f"{100 * se / (1000 / (a * (1 - rho))):6.3f} {res.seconds:6.1f}")
    print("(random points uniform over the surface; SE includes the spatial sampling of the average)\n")


def sphere_points_table() -> None:
    """Every point of a sphere against rho Phi / (A (1 - rho)): z of each point's reflected
    illuminance. A polyhedron is uniform point by point only as far as its radiosity is (a point
    off its facet's centre sees the rest through a tilted plane): with an off-centre source the
    5120-facet sphere shows its own ~0.2 % pattern, centred ~0.02 %, halved again at 20,480."""
    print("Sphere, every point: 120 points uniform over a geodesic sphere (rho 0.5), 10 batches x 30,000 photons")
    print(f"{'facets, source, seed':28s} {'within 3 SE':>11s} {'RMS z':>6s} {'max |z|':>7s} {'mean |err| %':>12s} "
          f"{'mean SE %':>9s}")  # fmt: skip
    centre, off = (0.0, 0.0, 0.0), (0.3, -0.2, 0.1)
    for subdivisions, label, source, seed in ((5, "centre", centre, 3), (5, "centre", centre, 4),
                                              (4, "centre", centre, 3), (4, "off-centre", off, 3)):  # fmt: skip
        base, area = closed_sphere(rho=0.5, subdivisions=subdivisions, source_m=source)
        tri = base.surfaces.triangles_m.astype(np.float64)
        rng = np.random.default_rng(1)
        k = rng.choice(len(tri), 120, p=area / area.sum())
        u = rng.random((120, 2))
        u[u.sum(1) > 1] = 1.0 - u[u.sum(1) > 1]
        pts = tri[k, 0] + u[:, :1] * (tri[k, 1] - tri[k, 0]) + u[:, 1:] * (tri[k, 2] - tri[k, 0])
        scene = Scene(base.surfaces, CalculationPoints(pts, base.surfaces.normals()[k]), base.luminaires)
        res = local_estimation(scene, LocalEstimationSettings(photons_per_batch=30_000, min_batches=10,
                                                              max_batches=10, seed=seed))
        exact = 0.5 * 1000.0 / (area.sum() * 0.5)
        z = (res.reflected_lux - exact) / res.standard_error_lux
        print(f"{f'{len(area):,}, {label}, {seed}':28s} {100 * np.mean(np.abs(z) < 3):10.1f}% {np.sqrt(np.mean(z**2)):6.2f} {np.abs(z).max():7.2f} "
              f"{100 * np.mean(np.abs(res.reflected_lux / exact - 1)):12.3f} "
              f"{100 * np.mean(res.standard_error_lux / exact):9.3f}")
    print("(10 batches: z follows Student's t with 9 degrees of freedom: RMS 1.13, 98.5 % of points within 3 SE)\n")


def seeds_table() -> None:
    """20 independent runs on Sobolev's planes (both planes, 42 points): is the mean unbiased, and
    does the reported standard error match the scatter between runs?"""
    r = np.arange(0.0, 2.0001, 0.1)
    base = sobolev_planes(radii_m=r)
    pos = np.concatenate([base.points.positions_m, base.points.positions_m * [1, 1, -1]])
    nrm = np.concatenate([base.points.normals, -base.points.normals])
    scene = Scene(base.surfaces, CalculationPoints(pos, nrm), base.luminaires)
    exact = np.concatenate([sobolev.reflected_lux(r, p, 0.9, 0.9, 0.5, 0.5, 1.0) for p in (1, 2)])
    runs = [local_estimation(scene, LocalEstimationSettings(photons_per_batch=1500, min_batches=8, max_batches=8,
                                                            seed=s)) for s in range(20)]  # fmt: skip
    est = np.array([run.reflected_lux for run in runs])
    se = np.array([run.standard_error_lux for run in runs])
    z_mean = (est.mean(axis=0) - exact) / (est.std(axis=0, ddof=1) / np.sqrt(len(runs)))
    ratio = np.sqrt(np.mean(se**2, axis=0)) / est.std(axis=0, ddof=1)
    print("20 seeds, Sobolev's planes (42 points, 8 batches x 1,500 photons each run)")
    print(f"mean of the 20 runs vs exact: max |z| = {np.abs(z_mean).max():.2f} over 42 points (target 3); "
          f"reported / observed SE: RMS {np.sqrt(np.mean(ratio**2)):.3f}, range {ratio.min():.2f}-{ratio.max():.2f} "
          "(target within 30 %)\n")


def luminance_table() -> None:
    rho = 0.6
    # centred source: the sphere's reflected field is then uniform point by point (sphere_points_table)
    scene, area = closed_sphere(rho=rho, subdivisions=4, source_m=(0.0, 0.0, 0.0))
    rng = np.random.default_rng(2)
    origins = rng.uniform(-0.4, 0.4, (200, 3))
    dirs = rng.normal(size=(200, 3))
    res = luminance(scene, origins, dirs, LocalEstimationSettings(photons_per_batch=3000, min_batches=10,
                                                                  max_batches=10))
    e = res.illuminance
    exact = rho * (e.direct_lux + rho * 1000.0 / (area.sum() * (1 - rho))) / np.pi
    z = (res.luminance_cd_m2 - exact) / res.standard_error_cd_m2
    print("Double local estimate: luminance of 200 surface points of a sphere (rho 0.6) seen from inside")
    print(f"mean |L / (rho E / pi) - 1| = {100 * np.mean(np.abs(res.luminance_cd_m2 / exact - 1)):.3f} %, "
          f"RMS z = {np.sqrt(np.mean(z**2)):.2f}, max |z| = {np.abs(z).max():.2f}, {e.seconds:.1f} s\n")


def stopping_table() -> None:
    scene = paper_room(0.7)
    print("Stopping rule: the room at rho = 0.7, target 1% relative standard error at every grid point")
    res = local_estimation(scene, LocalEstimationSettings(photons_per_batch=10000, min_batches=8,
                                                          max_batches=64, target_relative_error=0.01))
    rel = res.standard_error_lux / res.illuminance_lux
    print(f"stopped: {res.stop_reason} after {res.photons:,} photons ({res.batches} batches), "
          f"max SE {100 * rel.max():.2f} %, {res.seconds:.1f} s, {res.pairs_per_second / 1e6:.1f} M pairs/s, "
          f"{res.shadow_rays:,} shadow rays\n")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="fewer cases (a smoke run)")
    args = ap.parse_args()
    print(f"Lucerna local estimations benchmark, {time.strftime('%Y-%m-%d %H:%M')}, {platform.machine()}, "
          f"{os.cpu_count()} cores, Python {platform.python_version()}\n")
    start = time.perf_counter()
    sobolev_table((80_000, 160_000) if not args.quick else (160_000,), seeds=tuple(range(6)) if not args.quick else (0,))
    room_table((0.0, 0.3, 0.5, 0.7, 0.9) if args.quick else tuple(np.round(np.arange(0.0, 0.91, 0.1), 1)),
               16_384, 16)
    enclosure_table(3000)
    sphere_points_table()
    seeds_table()
    luminance_table()
    stopping_table()
    print(f"total {time.perf_counter() - start:.0f} s")


if __name__ == "__main__":
    main()
