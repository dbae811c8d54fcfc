"""The solver's thread count: one setting (0 = every core) for rays, photons and point blocks.

Results never depend on it: work is split into pieces whose random streams come from the seed
and the piece alone (photon waves, batches, point blocks), and Embree's answers do not depend
on how a batch of rays is sliced.

Honest counts: `threads=1` means one core. Besides the solver's own pools, numpy's matrix
products run on OpenBLAS's threads (every core by default). `limit_threads` caps those native
BLAS pools at one thread for the duration of a calculation, whatever its thread count, through
the optional `threadpoolctl` package (bundled with the Blender extension); without it nothing
is capped and `THREADPOOL_LIMITS` is False. One, not N: the solver's matrix products (local
estimation's pair kernels) run inside its own N pieces at once, so N BLAS threads each would
put N^2 threads on N cores, and OpenBLAS's idle threads spin on sched_yield between calls (on
the 16-room floor, two solver threads: 112,000 sched_yield calls a run, half the run's
system time).

`map_blocks` runs independent pieces of work (point blocks, photon waves) on a shared pool and
returns their results in order; inside such a piece `in_block()` is True and the ray caster
slices its batches only over the piece's share of the threads (`block_share`: 1 when there are
as many pieces as threads; no oversubscription of the cores).

`in_background` runs one piece in the background on the same pool (a kd-tree build, the direct light):
the caller goes on, and the pieces it then hands to `map_blocks` queue behind it, so the core the
background piece leaves free takes them; its result is fetched with `.result()`. With one
thread it runs at once, in the caller (the order of the 1-thread run is unchanged).
"""

from __future__ import annotations

import contextlib
import functools
import os
import threading
from concurrent.futures import ThreadPoolExecutor

try:  # optional: caps OpenBLAS / OpenMP pools (pure Python, bundled with the extension)
    from threadpoolctl import threadpool_info as _threadpool_info
    from threadpoolctl import threadpool_limits as _threadpool_limits
except ImportError:  # pragma: no cover - exercised where the package is missing
    _threadpool_info = _threadpool_limits = None

#: whether `limit_threads` can cap the native (BLAS, OpenMP) pools: threadpoolctl is importable
THREADPOOL_LIMITS = _threadpool_limits is not None

_POOLS: dict[tuple[str, int], ThreadPoolExecutor] = {}
_POOLS_LOCK = threading.Lock()
_LOCAL = threading.local()


def resolve_threads(threads: int | None) -> int:
    """The thread count to use: `threads`, or all cores (os.cpu_count()) for 0 / None."""
    if threads is None or int(threads) == 0:
        return max(1, os.cpu_count() or 1)
    if int(threads) < 0:
        raise ValueError(f"thread count {threads} must be >= 0 (0: all cores)")
    return int(threads)


@contextlib.contextmanager
def limit_threads(threads: int | None):
    """Cap the BLAS pools (OpenBLAS / MKL under numpy and scipy, whatever their threading layer,
    OpenMP included) at one thread while the block runs (`threads`, the solver's own count, is
    validated; see the module docstring for why one); restored afterwards.
    Without threadpoolctl: limits nothing.

    Only the BLAS libraries: the solver's stack uses no other OpenMP pool, and inside Blender a
    process-wide OpenMP cap would also slow Blender's own work while a calculation runs."""
    if _threadpool_limits is None:
        yield
        return
    resolve_threads(threads)
    caps = {p["prefix"]: 1 for p in _threadpool_info() if p.get("user_api") == "blas"}
    if not caps:
        yield
        return
    with _threadpool_limits(limits=caps):
        yield


def with_thread_limit(calculate):
    """Decorate an entry point `calculate(scene, settings, control)`: the native pools are capped
    at `settings.threads` (`limit_threads`) while it runs. An invalid count limits nothing (the
    settings' own validation names it)."""

    @functools.wraps(calculate)
    def limited(scene, settings=None, *args, **kwargs):
        threads = getattr(settings, "threads", 0) if settings is not None else 0
        try:
            count = resolve_threads(threads)
        except (TypeError, ValueError):
            return calculate(scene, settings, *args, **kwargs)
        with limit_threads(count):
            return calculate(scene, settings, *args, **kwargs)

    return limited


def in_block() -> bool:
    """True on a thread of `map_blocks` (work there is already spread over the cores)."""
    return getattr(_LOCAL, "share", 0) > 0


def block_share(threads: int) -> int:
    """The threads a piece of work may use itself: `threads` outside `map_blocks`; inside, its
    share of the pool's count (1 when there are at least as many pieces as threads)."""
    share = getattr(_LOCAL, "share", 0)
    return max(1, min(int(threads), share)) if share > 0 else max(1, int(threads))


def shared_pool(kind: str, workers: int) -> ThreadPoolExecutor:
    """One process-wide pool per (kind, thread count). Kinds are separate pools because work on
    one waits for work on another (a block of points waits for its ray slices): in one pool, the
    blocks could hold every thread while their slices queue behind them."""
    with _POOLS_LOCK:
        pool = _POOLS.get((kind, workers))
        if pool is None:
            pool = _POOLS[(kind, workers)] = ThreadPoolExecutor(max_workers=workers, thread_name_prefix=f"lucerna-{kind}")
        return pool


def map_blocks(fn, items, threads: int) -> list:
    """[fn(item) for item in items], on up to `threads` threads; results in the items' order.

    For pieces that spend their time in GIL-free code (NumPy on large arrays, Embree, scipy's
    kd-tree). With one thread, or one item, or when already inside a block: a plain loop.
    The first exception raised by a piece is raised here (after every piece has finished).
    """
    items = list(items)
    workers = min(int(threads), len(items))
    if workers <= 1 or in_block():
        return [fn(item) for item in items]

    share = max(1, int(threads) // workers)  # more threads than pieces: each piece slices its rays

    def run(item):
        _LOCAL.share = share
        try:
            return fn(item)
        finally:
            _LOCAL.share = 0

    futures = [shared_pool("blocks", workers).submit(run, item) for item in items]
    errors = [f.exception() for f in futures]
    for e in errors:
        if e is not None:
            raise e
    return [f.result() for f in futures]


class _Done:
    """The outcome of a piece run at once (`in_background` with one thread): `.result()` like a future's."""

    def __init__(self, fn):
        self._value = self._error = None
        try:
            self._value = fn()
        except BaseException as e:  # kept for `.result()`, as a future would
            self._error = e

    def result(self):
        if self._error is not None:
            raise self._error
        return self._value


def in_background(fn, threads: int):
    """Run fn() (no arguments) as one piece of `map_blocks` work in the background, on up to
    `threads` threads' pool: returns an object whose `.result()` waits for it and gives its result
    (or raises its exception). With one thread, or inside a piece already: run now, here.

    For a stage the next ones do not need at once (with its own random stream, or none): the
    pieces submitted after it queue behind it on the pool, so no core idles while it runs."""
    if int(threads) <= 1 or in_block():
        return _Done(fn)

    def run():
        _LOCAL.share = 1
        try:
            return fn()
        finally:
            _LOCAL.share = 0

    return shared_pool("blocks", int(threads)).submit(run)


def together(functions, threads: int) -> list:
    """Call independent functions (no arguments) at once, on up to `threads` threads: their
    results in order. For stages that do not need each other (each with its own random stream)."""
    return map_blocks(lambda f: f(), functions, threads)


__all__ = [
    "THREADPOOL_LIMITS", "block_share", "in_background", "in_block", "limit_threads", "map_blocks", "resolve_threads",
    "together", "with_thread_limit",
]
