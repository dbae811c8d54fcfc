"""Method "automatic" against the two fixed methods, at a stated target error (issue 15).

    ./lucerna.sh python benchmarks/automatic.py [--scenes room,sobolev,floor64]
        [--seeds room=0-2,sobolev=0-8,floor64=0-2]
        [--targets room=0.005,sobolev=0.002,floor64=0.005] [--on points]

Per scene and target (relative SE at every point by default, the methods' own stopping rule):

* local estimation and the photon map, each with the target and the photon limit an expert
  would give it: from an untimed calibration run (200,000 photons; 1,280,000 on the floor) the
  photons it needs, v / t^2 for local estimation, the PPPM pass law for the photon map
  (solver.automatic.predict on the calibration's variance). Local estimation then runs 32
  batches of need / 8 (its first check, at 8 batches, at the need); the photon map passes of its
  usual size (or of the need) with min_passes 1, limit 3x. These are the fixed methods at a photon
  count that a user without the pilots would have to guess. The photon map runs second with a
  time limit of 1.5x local estimation's time (at least 20 s): stopped there ("time limit"), it is
  not the better method and its row is a lower bound;
* the automatic method with the target (pilots included in its time), photon limit 5e7.

Every run is repeated for each seed (the calibration too): a run that stops by its SE stops at a
random time (Sobolev's fixed local estimation took 1.7, 3.2, 6.2, 2.3, 3.0 and 4.4 s for seeds
0-5), so one seed compares luck, not methods. Printed: per run and seed, wall time, photons, stop
reason and the worst relative SE reached (<= target when reached), then per scene the median
time over the seeds of each and the ratio median(automatic) / min(median(fixed)) (issue 15:
<= 1.3). The machine's load is printed: the times are this machine's while it ran them (compare
rows of one run).
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from solver import automatic as A  # noqa: E402
from solver.api import CalculationSettings, calculate  # noqa: E402
from solver.buildings import office_floor  # noqa: E402
from solver.scenes import paper_room, sobolev_planes  # noqa: E402

SCENES = {
    "room": ("the paper's room (1,600 points, 100 luminaires)", paper_room, 200_000),
    "sobolev": ("Sobolev's planes (21 points, rho 0.9)", sobolev_planes, 200_000),
    "floor64": ("office floor, 64 rooms (5,120 points, 256 luminaires)", lambda: office_floor(64), 1_280_000),
}
DEFAULT_TARGETS = {"room": 0.005, "sobolev": 0.002, "floor64": 0.005}


def worst(r, on: str) -> float:
    if on == "surface means":
        return max(m["standard_error"] / m["mean"] for m in r.stats["surface_means_lux"].values())
    e = r.illuminance_lux
    return float(np.max(r.standard_error_lux / np.maximum(e, 1e-3 * e.mean())))


def timed(scene, s: CalculationSettings):
    t0 = time.perf_counter()
    r = calculate(scene, s)
    return r, time.perf_counter() - t0


def expert_settings(scene, method: str, target: float, on: str, photons: int, seed: int) -> CalculationSettings:
    """The fixed method with the target and the photon limit for its need, from a calibration run."""
    extra = {"batches": 16} if method == "local_estimation" else {}
    cal, _ = timed(scene, CalculationSettings(method=method, photons=photons, seed=seed + 1000, extra=extra))
    v = worst(cal, on) ** 2 * cal.photons
    pilot = A.Pilot(method, cal.photons, 0.0, 0.0, 0.0, 0.0, v, 0.0,
                    int(A.PM_HITS_PER_PASS / max(cal.stats.get("hits_per_photon", 1.0), 1e-3)), (1, 2), (0.0, 0.0))  # fmt: skip
    if method == "local_estimation":  # 32 batches of need / 8: the first check (8 batches) at the need
        need = int(np.ceil(v / target**2))
        photons, extra = 32 * max(need // 8, 100), {"batches": 32}
    else:
        pred = A.predict(pilot, target, 50_000_000)
        photons, extra = pred.photons_limit, dict(pred.extra)
    return CalculationSettings(method=method, photons=photons, seed=seed, target_relative_error=target,
                               target_applies_to=on, extra=extra)  # fmt: skip


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenes", default="room,sobolev,floor64")
    ap.add_argument("--targets", default=",".join(f"{k}={v}" for k, v in DEFAULT_TARGETS.items()))
    ap.add_argument("--on", default="points", choices=("points", "surface means"))
    ap.add_argument("--seeds", default="room=0-2,sobolev=0-8,floor64=0-2",
                    help="per scene: name=first-last (or one list for every scene: 0,1,2)")
    args = ap.parse_args(argv)

    def seed_list(text):
        if "-" in text:
            lo, hi = text.split("-")
            return list(range(int(lo), int(hi) + 1))
        return [int(x) for x in text.split(",") if x]

    if "=" in args.seeds:
        per_scene = {}
        for item in args.seeds.split(","):
            if "=" in item:
                k, v = item.split("=")
                per_scene[k] = seed_list(v)
    else:
        per_scene = dict.fromkeys(SCENES, seed_list(args.seeds))
    targets = {k: float(v) for k, v in (item.split("=") for item in args.targets.split(",") if item)}
    print(f"cpu_count {os.cpu_count()}, load average {os.getloadavg()[0]:.2f} (1 min); target on {args.on}; "
          f"seeds {per_scene}")  # fmt: skip
    calculate(sobolev_planes(), CalculationSettings(method="automatic", photons=100_000))  # warm-up
    header = "| scene | target | seed | run | method | time s | photons | stop | worst rel. SE % | reached |"
    rows, ratios = [header, "|---" * (header.count("|") - 1) + "|"], []
    for key in [k for k in args.scenes.split(",") if k]:
        title, build, cal_photons = SCENES[key]
        scene, target = build(), targets[key]
        times = {"local_estimation": [], "photon_map": [], "automatic": []}
        chosen = []
        seeds = per_scene.get(key, [0])
        for seed in seeds:
            first = None
            for method in ("local_estimation", "photon_map"):
                s = expert_settings(scene, method, target, args.on, cal_photons, seed)
                if first is not None:  # the second method: once past 1.5x the first, it is not the better one
                    s = dataclasses.replace(s, time_limit_s=max(1.5 * first, 20.0))
                r, sec = timed(scene, s)
                first = sec if first is None else first
                times[method].append(sec)
                w = worst(r, args.on)
                rows.append(f"| {title} | {100 * target:g} % | {seed} | {method.replace('_', ' ')} (limit {s.photons:,}) | "
                            f"{r.method} | {sec:.2f} | {r.photons:,} | {r.stop_reason} | {100 * w:.3f} | "
                            f"{'yes' if w <= target else 'no'} |")  # fmt: skip
                print(rows[-1], flush=True)
            s = CalculationSettings(method="automatic", photons=50_000_000, seed=seed, target_relative_error=target,
                                    target_applies_to=args.on)  # fmt: skip
            r, sec = timed(scene, s)
            info = r.stats["automatic"]
            times["automatic"].append(sec)
            chosen.append(info)
            w = worst(r, args.on)
            rows.append(f"| {title} | {100 * target:g} % | {seed} | automatic (pilots {info['pilot_seconds']:.2f} s) | "
                        f"{r.method} | {sec:.2f} | {r.photons:,} | {r.stop_reason} | {100 * w:.3f} | "
                        f"{'yes' if w <= target else 'no'} |")  # fmt: skip
            print(rows[-1], flush=True)
        med = {m: float(np.median(t)) for m, t in times.items()}
        ratios.append((title, target, med, chosen, seeds))
    print()
    print("\n".join(rows))
    print()
    print("| scene | target | median s: local estimation | photon map | automatic | automatic / better fixed | chose (per seed) |")
    print("|---|---|---|---|---|---|---|")
    for title, target, med, chosen, _ in ratios:
        ratio = med["automatic"] / min(med["local_estimation"], med["photon_map"])
        picks = ", ".join(c["chosen"].replace("_", " ") for c in chosen)
        print(f"| {title} | {100 * target:g} % | {med['local_estimation']:.2f} | {med['photon_map']:.2f} | "
              f"{med['automatic']:.2f} | {ratio:.2f} | {picks} |")  # fmt: skip
    print()
    print("Why (the automatic method's own words, per seed):")
    for title, _, _, chosen, seeds in ratios:
        for seed, c in zip(seeds, chosen, strict=True):
            print(f"- {title}, seed {seed}: {c['reason']}")
    return 0


if __name__ == "__main__":
    np.seterr(all="ignore")
    sys.exit(main())
