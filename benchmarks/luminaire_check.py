"""Time of the luminaire check (`solver.luminaire_check.check_luminaires`) on the office floor.

    ./lucerna.sh python benchmarks/luminaire_check.py [--rooms 16,64] [--threads 1,2] [--repeat 5]

Per (rooms, threads): the median wall time of `check_luminaires` over --repeat runs (the ray
caster built once, outside the timing), and a fingerprint of its result (warnings, mounting,
near-spot fractions) that must not depend on the thread count. Wall times are for this
machine, whatever else runs on it: compare rows of one run.
"""

from __future__ import annotations

import argparse
import hashlib
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from solver.buildings import office_floor  # noqa: E402
from solver.luminaire_check import check_luminaires  # noqa: E402
from solver.raytrace import RayCaster  # noqa: E402


def _ints(text: str) -> list[int]:
    return [int(v) for v in text.split(",") if v.strip()]


def _fingerprint(check) -> str:
    h = hashlib.sha256()
    h.update(repr(check.warnings).encode())
    h.update(repr(check.mounted_on).encode())
    h.update(repr(check.near_spot).encode())
    for lum in check.luminaires:
        h.update(np.asarray(lum.emission_shift_m, np.float64).tobytes())
        h.update(type(lum.distribution).__name__.encode())
    return h.hexdigest()[:12]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rooms", default="16,64")
    ap.add_argument("--threads", default="1,2")
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args()
    print(f"{'rooms':>5} {'lums':>5} {'threads':>7} {'median s':>9} {'min s':>7} {'max s':>7}  result")
    for rooms in _ints(a.rooms):
        scene = office_floor(rooms)
        for threads in _ints(a.threads):
            caster = RayCaster(scene.surfaces.triangles_m, threads=threads)
            check_luminaires(scene, caster, seed=a.seed)  # warm-up (pools, caches)
            times, prints = [], set()
            for _ in range(a.repeat):
                t = time.perf_counter()
                check = check_luminaires(scene, caster, seed=a.seed)
                times.append(time.perf_counter() - t)
                prints.add(_fingerprint(check))
            print(f"{rooms:5d} {len(scene.luminaires):5d} {threads:7d} {np.median(times):9.3f} "
                  f"{min(times):7.3f} {max(times):7.3f}  {','.join(sorted(prints))}")


if __name__ == "__main__":
    main()
