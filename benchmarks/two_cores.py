"""The machine's own ceiling for a two-core speed-up: the same work in one process, then in two at once.

    ./lucerna.sh python benchmarks/two_cores.py [--repeat 3]

Issue 15 asks for >= 1.7x from two threads over one. On a shared virtual machine a core is not
a constant: with both busy, each may run slower (the host's hyperthread siblings, a shared cache
and memory bus), and no parallel code can beat 2 / (that slowdown). Here three kinds of work
(a pure-Python loop; streaming NumPy arithmetic; NumPy random gathers, as in the photon map's
density stage) run alone in a worker process, then in two worker processes at once (nothing
shared, no GIL): per kind the CPU seconds of one run alone and, medians over `--repeat`, the
CPU ratio (two at once / alone) and the ceiling 2 / ratio. Compare a method's "CPU ratio" in
benchmarks/office.py (its 2-thread run's CPU seconds over its 1-thread run's) with these.
"""

from __future__ import annotations

import argparse
import sys
import time
from multiprocessing import get_context
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from machine import describe  # noqa: E402


def _work(kind: str) -> float:
    """CPU seconds of one fixed piece of work of `kind`."""
    rng = np.random.default_rng(0)
    t0 = time.process_time()
    if kind == "python loop":
        x = 0
        for i in range(6_000_000):
            x += i * i
    elif kind == "numpy streaming":
        a = rng.random(8_000_000)
        for _ in range(40):
            a = np.sqrt(a * 1.0001 + 0.1)
    else:  # random gathers
        a = rng.random(4_000_000)
        j = rng.integers(0, a.size, a.size)
        for _ in range(15):
            a = a[j] + 1e-9
    return time.process_time() - t0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args(argv)
    m = describe()
    print(f"{m['date']}, {m['cpu']}, {m['nproc']} usable cores, load {m['load']}")
    print("| work | alone: CPU s | two at once: CPU ratio | ceiling of a 2-core speed-up |")
    print("|---|---|---|---|")
    with get_context("spawn").Pool(2) as pool:
        for kind in ("python loop", "numpy streaming", "random gathers"):
            ratios, alone = [], []
            for _ in range(args.repeat):
                one = pool.apply(_work, (kind,))
                two = pool.map(_work, [kind, kind], chunksize=1)
                alone.append(one)
                ratios.append(float(np.mean(two)) / one)
            r = float(np.median(ratios))
            print(f"| {kind} | {np.median(alone):.2f} | {r:.2f} | {2.0 / r:.2f}x |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
