"""Photon maps with final gathering against exact solutions: the paper's Tables 1 and 2, and more.

    ./lucerna.sh python benchmarks/photon_map.py [--quick] [--only sobolev,room,...] [--repeats N]

Sections (each prints a table: variant, error, time):

* sobolev: Sobolev's planes (exact reflected illuminance, `reference_solutions.sobolev`), r = 0..2 m:
  mean relative error delta, RMS sigma (lx) and Pearson r of the reflected illuminance, as in
  the paper's Table 1; the three map variants; target: delta <= 1 % in <= 5 s.
* room: the paper's room (10 x 10 x 4 m, 100 downlights), 40 x 40 floor grid: floor average
  against the converged radiosity at every rho = 0..0.9 (Table 2; target: within 0.5 %) and the
  per-point RMS error at rho = 0.9 (target <= 2 % in <= 30 s), per variant.
* enclosures: closed box and sphere, rho up to 0.95, area average against Phi / (A (1 - rho)).
* convergence: error against photon count (1e5, 1e6, 1e7): the error must fall.
* options: radius strategy, kernel, boundary correction, cache, gather refresh, k, quasi-random
  chains and weight floor (room; Sobolev at 1e5 and 3e5 photons, mean of `--seeds` seeds).
* surface: values at every face corner of the room from the map (the false-colour view), per face
  mean against the converged radiosity.

Per-point reference for the room: the converged flux-conserving 0.25 m radiosity gathered at the
grid's cell centres (`reference_solutions.paper_room`, converged to 0.003 % in the floor mean); the
floor average reference is that solution's floor mean (reference_solutions/README.md).
Timings are wall-clock, best of `--repeats` runs (the machine is shared: compare ratios).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from reference_solutions import paper_room, sobolev  # noqa: E402
from solver import scenes  # noqa: E402
from solver.photometry import Isotropic  # noqa: E402
from solver.photon_map import PhotonMapSettings, photon_map, surface_illuminance  # noqa: E402
from solver.scene import CalculationPoints, Luminaire, Scene, Surfaces  # noqa: E402

VARIANTS = ("global", "indirect", "paper")


def table(title: str, header: list[str], rows: list[list]) -> None:
    print(f"\n{title}")
    cells = [header] + [[c if isinstance(c, str) else f"{c}" for c in r] for r in rows]
    width = [max(len(r[i]) for r in cells) for i in range(len(header))]
    line = "| " + " | ".join(h.ljust(w) for h, w in zip(header, width, strict=True)) + " |"
    print(line)
    print("|" + "|".join("-" * (w + 2) for w in width) + "|")
    for r in cells[1:]:
        print("| " + " | ".join(c.ljust(w) for c, w in zip(r, width, strict=True)) + " |")
    sys.stdout.flush()


def best_of(repeats: int, fn):
    """(result of the last run, best wall time)."""
    best, out = np.inf, None
    for _ in range(max(1, repeats)):
        t = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t)
    return out, best


# --- Sobolev ------------------------------------------------------------------------------------
def sobolev_case():
    scene = scenes.sobolev_planes()
    r = np.linalg.norm(scene.points.positions_m[:, :2], axis=1)
    exact = sobolev.reflected_lux(r, 1, 0.9, 0.9, 0.5, 0.5)
    direct = sobolev.direct_lux(r, 0.5)
    return scene, r, exact, direct


def sobolev_scores(res, exact, direct):
    refl = res.illuminance_lux - direct
    rel = (refl - exact) / exact
    return {
        "delta": float(np.mean(np.abs(rel))),
        "bias": float(np.mean(rel)),
        "sigma": float(np.sqrt(np.mean((refl - exact) ** 2))),
        "pearson": float(np.corrcoef(refl, exact)[0, 1]),
        "se": float(np.mean(res.standard_error_lux / exact)),
        "z2": float(np.mean(((refl - exact) / res.standard_error_lux) ** 2)),
    }


def bench_sobolev(args):
    scene, _, exact, direct = sobolev_case()
    rows = [
        ["paper: photon maps (2 s)", "-", "3.64 %", "0.0496", "0.9963", "-", "-"],
        ["paper: local estimations (2 s)", "-", "2.14 %", "0.0214", "0.9999", "-", "-"],
        ["DIALux evo (2 s)", "-", "4.97 %", "0.0717", "0.9931", "-", "-"],
    ]
    photons = (100_000, 300_000) if args.quick else (100_000, 300_000, 1_000_000)
    for variant in VARIANTS:
        for n in photons:
            scores = []
            times = []
            for seed in range(args.seeds):
                res, t = best_of(args.repeats if seed == 0 else 1,
                                 lambda n=n, v=variant, seed=seed: photon_map(
                                     scene, PhotonMapSettings(photons=n, variant=v, seed=seed)))  # fmt: skip
                scores.append(sobolev_scores(res, exact, direct))
                times.append(t)
            mean = {k: np.mean([s[k] for s in scores]) for k in scores[0]}
            rows.append([
                f"Lucerna {variant} {n:,} photons", f"{min(times):.2f} s", f"{100 * mean['delta']:.2f} %",
                f"{mean['sigma']:.4f}", f"{mean['pearson']:.5f}", f"{100 * mean['se']:.2f} %",
                f"{100 * mean['bias']:+.2f} % / {mean['z2']:.2f}",
            ])  # fmt: skip
    table(
        f"Sobolev's planes, reflected illuminance on plane 1, r = 0..2 m (21 points; mean of {args.seeds} seeds)",
        ["program", "time", "mean rel. error delta", "RMS sigma, lx", "Pearson r", "mean rel. SE",
         "mean signed error / mean z^2"],
        rows,
    )  # fmt: skip


# --- the paper's room ---------------------------------------------------------------------------
def room_reference(rho: float):
    """(per-point reference at the 40 x 40 cell centres, converged floor mean): reference_solutions.paper_room."""
    r = paper_room.room_reference(rho)
    return r.centre_grid, r.floor_mean


def room_scores(res, rho):
    point_ref, mean_ref = room_reference(rho)
    e = res.illuminance_lux
    rel = e / point_ref - 1.0
    grid = rel.reshape(40, 40)
    edge = np.concatenate([grid[0], grid[-1], grid[1:-1, 0], grid[1:-1, -1]])
    return {
        "mean_dev": float(np.mean(e) / mean_ref - 1.0),
        "rms": float(np.sqrt(np.mean(rel**2))),
        "edge_rms": float(np.sqrt(np.mean(edge**2))),
        "se": float(np.mean(res.standard_error_lux / point_ref)),
        "z2": float(np.mean(((e - point_ref) / np.maximum(res.standard_error_lux, 1e-12 * point_ref)) ** 2)),
        "mean": float(np.mean(e)),
        "mean_ref": float(mean_ref),
    }


def bench_room(args):
    photons = 300_000 if args.quick else 600_000
    rows = []
    scene = scenes.paper_room(0.9)
    for variant in VARIANTS:
        res, t = best_of(args.repeats, lambda v=variant: photon_map(scene, PhotonMapSettings(photons=photons, variant=v)))
        sc = room_scores(res, 0.9)
        rows.append([
            variant, f"{photons:,}", f"{t:.1f} s", f"{100 * sc['rms']:.2f} %", f"{100 * sc['edge_rms']:.2f} %",
            f"{100 * sc['mean_dev']:+.3f} %", f"{100 * sc['se']:.2f} % / {sc['z2']:.2f}",
            f"{res.stats['times_s']}",
        ])  # fmt: skip
    table(
        "The paper's room, rho = 0.9, 40 x 40 floor grid: the three map variants",
        ["variant", "photons", "time", "RMS error per point", "RMS at the edge rows", "floor mean vs converged",
         "mean rel. SE / mean z^2", "time split, s"],
        rows,
    )  # fmt: skip
    # Table 2: floor average against rho for the default variant
    paper = {0.9: 5777, 0.8: 3222, 0.7: 2372, 0.6: 1964, 0.5: 1728, 0.4: 1580, 0.3: 1483, 0.2: 1419, 0.1: 1379,
             0.0: 1356}  # fmt: skip
    rows = []
    rhos = (0.9, 0.5, 0.0) if args.quick else (0.9, 0.8, 0.7, 0.6, 0.5, 0.4, 0.3, 0.2, 0.1, 0.0)
    for rho in rhos:
        scene = scenes.paper_room(rho)
        res, t = best_of(1, lambda scene=scene: photon_map(scene, PhotonMapSettings(photons=photons)))
        sc = room_scores(res, rho)
        rows.append([
            f"{rho:.1f}", f"{sc['mean']:.1f}", f"{sc['mean_ref']:.1f}", f"{100 * sc['mean_dev']:+.3f} %",
            f"{100 * (paper[rho] / sc['mean_ref'] - 1):+.2f} %", f"{100 * sc['rms']:.2f} %", f"{t:.1f} s",
        ])  # fmt: skip
    table(
        f"The paper's room: floor average against rho (default settings, {photons:,} photons)",
        ["rho", "Lucerna, lx", "converged radiosity, lx", "Lucerna dev.", "paper's photon maps dev.",
         "RMS per point", "time"],
        rows,
    )  # fmt: skip


# --- enclosures ---------------------------------------------------------------------------------
def enclosure(kind: str, rho: float, flux: float = 1000.0):
    if kind == "box":
        tris = np.concatenate(list(scenes.box_faces((4.0, 3.0, 2.5), 0.25).values()))
        source = (1.3, 1.1, 1.7)
    else:
        tris = scenes.icosphere(1.5, 3)
        source = (0.3, -0.2, 0.1)
    surf = Surfaces(tris, np.full(len(tris), rho), np.zeros(len(tris), np.int32), ("enclosure",))
    t = tris.astype(np.float64)
    centroid = t.mean(axis=1)
    cross = np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0])
    area = 0.5 * np.linalg.norm(cross, axis=1)
    pts = CalculationPoints(centroid, cross / (2.0 * area[:, None]), np.zeros(len(t), np.int32), ("surface",))
    scene = Scene(surf, pts, (Luminaire("source", source, Isotropic.from_flux(flux)),))
    return scene, area, flux / (area.sum() * (1.0 - rho))


def bench_enclosures(args):
    rows = []
    photons = 200_000 if args.quick else 500_000
    for kind in ("box", "sphere"):
        for rho in (0.5, 0.9, 0.95):
            scene, area, exact = enclosure(kind, rho)
            for how in ("gather", "surface, exact direct", "surface, map direct"):
                s = PhotonMapSettings(photons=photons)
                t = time.perf_counter()
                if how == "gather":
                    res = photon_map(scene, s, averages={"area": area})
                else:
                    res = surface_illuminance(scene, scene.points.positions_m, scene.points.normals, s,
                                              triangles=np.arange(len(area)), direct=how.split(", ")[1].split()[0],
                                              averages={"area": area})  # fmt: skip
                t = time.perf_counter() - t
                v, se = res.averages["area"]
                rows.append([kind, f"{rho:.2f}", how, f"{exact:.3f}", f"{100 * (v / exact - 1):+.3f} %",
                             f"{100 * se / exact:.3f} %", f"{(v - exact) / se:+.2f}", f"{t:.1f} s"])  # fmt: skip
    table(
        f"Closed enclosures: area-average illuminance against Phi / (A (1 - rho)), {photons:,} photons",
        ["enclosure", "rho", "estimate", "exact, lx", "deviation", "SE", "z", "time"],
        rows,
    )


# --- convergence --------------------------------------------------------------------------------
def bench_convergence(args):
    scene, _, exact, direct = sobolev_case()
    counts = (100_000, 1_000_000) if args.quick else (100_000, 1_000_000, 10_000_000)
    rows = []
    for n in counts:
        res, t = best_of(1, lambda n=n: photon_map(scene, PhotonMapSettings(photons=n)))
        sc = sobolev_scores(res, exact, direct)
        rows.append([f"{n:,}", f"{res.passes}", f"{res.stats['final_radius_factor']:.3f}",
                     f"{100 * sc['delta']:.3f} %", f"{sc['sigma']:.5f}", f"{100 * sc['se']:.3f} %",
                     f"{100 * sc['bias']:+.3f} %", f"{t:.1f} s"])  # fmt: skip
    table(
        "Error against photon count: Sobolev's planes (reflected, 21 points), default settings",
        ["photons", "passes", "r_P / r_1", "mean rel. error", "RMS, lx", "mean rel. SE", "mean signed", "time"],
        rows,
    )
    rows = []
    counts = (100_000, 1_000_000) if args.quick else (100_000, 1_000_000, 10_000_000)
    scene = scenes.paper_room(0.9)
    for n in counts:
        res, t = best_of(1, lambda n=n: photon_map(scene, PhotonMapSettings(photons=n)))
        sc = room_scores(res, 0.9)
        rows.append([f"{n:,}", f"{res.passes}", f"{res.stats['final_radius_factor']:.3f}",
                     f"{100 * sc['rms']:.3f} %", f"{100 * sc['mean_dev']:+.3f} %", f"{100 * sc['se']:.3f} %",
                     f"{t:.1f} s"])  # fmt: skip
    table(
        "Error against photon count: the paper's room, rho = 0.9 (40 x 40 floor grid), default settings",
        ["photons", "passes", "r_P / r_1", "RMS per point", "floor mean dev.", "mean rel. SE", "time"],
        rows,
    )


# --- options ------------------------------------------------------------------------------------
def bench_options(args):
    photons = 300_000 if args.quick else 600_000
    options = [
        ("default", {}),
        ("strategy: fixed radius", {"strategy": "radius"}),
        ("kernel: biweight", {"kernel": "biweight"}),
        ("boundary: renormalise only", {"boundary_correction": "renormalise"}),
        ("no boundary correction", {"boundary_correction": "none"}),
        ("no irradiance cache", {"cache": False}),
        ("fixed gather rays (no refresh)", {"gather_refresh": False}),
        ("k = 48 at gather hits", {"photons_per_kernel": 48}),
        ("k = 192 at gather hits", {"photons_per_kernel": 192}),
        ("quasi-random chains (K=0)", {"qmc_bounces": 0}),
        ("quasi-random chains (K=4)", {"qmc_bounces": 4}),
        ("quasi-random chains (K=8)", {"qmc_bounces": 8}),
        ("quasi-random chains (K=8), weight floor 0.3", {"qmc_bounces": 8, "weight_floor": 0.3}),
    ]
    if args.options:
        keep = [o.strip() for o in args.options.split(",")]
        options = [o for o in options if any(k in o[0] for k in keep)]
    rows = []
    scene = scenes.paper_room(0.9)
    for name, kw in options:
        res, t = best_of(1, lambda kw=kw: photon_map(scene, PhotonMapSettings(photons=photons, **kw)))
        sc = room_scores(res, 0.9)
        rows.append([name, f"{t:.1f} s", f"{100 * sc['rms']:.2f} %", f"{100 * sc['edge_rms']:.2f} %",
                     f"{100 * sc['mean_dev']:+.3f} %", f"{100 * sc['se']:.2f} % / {sc['z2']:.2f}",
                     f"{res.stats.get('records')}"])  # fmt: skip
    table(
        f"Options, the paper's room at rho = 0.9 ({photons:,} photons)",
        ["option", "time", "RMS per point", "RMS edge rows", "floor mean dev.", "mean rel. SE / mean z^2",
         "records"],
        rows,
    )  # fmt: skip
    rows = []
    scene, _, exact, direct = sobolev_case()
    for n in (100_000, 300_000):
        for name, kw in options:
            scores, times = [], []
            for seed in range(args.seeds):
                res, t = best_of(1, lambda kw=kw, n=n, seed=seed: photon_map(
                    scene, PhotonMapSettings(photons=n, seed=seed, **kw)))  # fmt: skip
                scores.append(sobolev_scores(res, exact, direct))
                times.append(t)
            m = {k: np.mean([s[k] for s in scores]) for k in scores[0]}
            rows.append([f"{n:,}", name, f"{np.mean(times):.2f} s", f"{100 * m['delta']:.2f} %",
                         f"{100 * m['bias']:+.2f} %", f"{100 * m['se']:.2f} % / {m['z2']:.2f}"])  # fmt: skip
    table(f"Options, Sobolev's planes (reflected; mean of {args.seeds} seeds)",
          ["photons", "option", "time", "mean rel. error", "mean signed", "mean rel. SE / mean z^2"],
          rows)  # fmt: skip


# --- values on every surface -------------------------------------------------------------------
def bench_surface(args):
    """Face-corner values of the whole room from the map (no gathering), for the false-colour view.

    Per face, the reflected part of the corner values' area-weighted mean, (1/A) sum_corners
    (A_tri / 3) (E - E_direct), against the converged radiosity's reflected face mean (the
    reflected field is smooth, so the corner quadrature adds little; the direct part's own
    quadrature error on the scalloped walls would not say anything about the map). Every
    corner on a room edge or in a room corner relies on the boundary correction."""
    rows = []
    photons = 300_000 if args.quick else 1_000_000
    lums = paper_room.room_luminaires()
    for rho in (0.5, 0.9):
        scene = scenes.paper_room(rho, cell_m=0.5)
        surf = scene.surfaces
        tris = surf.triangles_m.astype(np.float64)
        corners = tris.reshape(-1, 3)
        tri_of = np.repeat(np.arange(surf.count), 3)
        normals = np.repeat(surf.normals(), 3, axis=0)  # inward: the lit side
        area = np.repeat(surf.areas_m2() / 3.0, 3)
        # exact direct light a hair inside each corner's face (as surface_illuminance moves them)
        inside = corners + 1e-3 * (np.repeat(tris.mean(axis=1), 3, axis=0) - corners)
        e_dir = np.zeros(corners.shape[0])
        for nvec in np.unique(normals.round(6), axis=0):
            sel = np.all(np.isclose(normals, nvec), axis=1)
            e_dir[sel] = lums.illuminance(inside[sel], nvec)
        box, _, direct_exitance, _ = paper_room.room_boxes()
        sol = box.solve(direct_exitance, rho)
        names = surf.object_names
        weights = {name: area * (surf.object_id[tri_of] == k) for k, name in enumerate(names)}
        for direct in ("map", "exact"):
            t = time.perf_counter()
            res = surface_illuminance(scene, corners, normals, PhotonMapSettings(photons=photons), triangles=tri_of,
                                      direct=direct, averages=weights)  # fmt: skip
            t = time.perf_counter() - t
            devs = []
            for name in names:
                w = weights[name] / weights[name].sum()
                v, se = res.averages[name]
                refl = v - float(w @ e_dir)
                ref = float(np.mean(sol[name] - sol["direct"][name]))
                devs.append(f"{name} {100 * (refl / ref - 1):+.2f} % ({(refl - ref) / se:+.1f})")
            rows.append([f"{rho:.1f}", direct, f"{corners.shape[0]:,}", f"{t:.1f} s", "; ".join(devs)])
    table(
        f"Values at every face corner of the room (0.5 m mesh), straight from the map, {photons:,} photons: "
        "reflected part of each face's mean against the converged radiosity (z in SE)",
        ["rho", "direct light", "points", "time", "deviation of each face's reflected mean (z)"],
        rows,
    )


SECTIONS = {
    "sobolev": bench_sobolev,
    "room": bench_room,
    "enclosures": bench_enclosures,
    "convergence": bench_convergence,
    "options": bench_options,
    "surface": bench_surface,
}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="fewer photons and cases")
    ap.add_argument("--only", default=",".join(SECTIONS), help="comma-separated sections")
    ap.add_argument("--repeats", type=int, default=2, help="timing repeats (best reported)")
    ap.add_argument("--seeds", type=int, default=3, help="seeds averaged in the Sobolev tables")
    ap.add_argument("--options", default="", help="options section: only the rows whose name contains one of "
                    "these comma-separated strings")
    args = ap.parse_args(argv)
    for name in args.only.split(","):
        start = time.perf_counter()
        SECTIONS[name.strip()](args)
        print(f"[{name}: {time.perf_counter() - start:.0f} s]")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
