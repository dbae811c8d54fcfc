"""Method "automatic": local estimation's pilot, the photon map's first pass, then the faster one.

The paper's future work asks for calculation parameters chosen by the machine. Here they are
chosen from measurements on this scene, on this machine, now (docs/automatic.md). Nothing a
pilot computes is thrown away that the final run could use:

1. Local estimation is prepared once (`local_estimation.PreparedLocalEstimation`: the ray
   caster, the estimators and their visibility tables, the exact direct light on a thread of its
   own); its pilots and its final run are stages on it, so its fixed part is paid once.
   * Its first pilot: `PILOT_BATCHES` batches of `pilot_photons` / `PILOT_BATCHES` (own seed):
     variance per photon and the time of a batch; timed photon traces (`trace_probe`, every
     thread) give the tracing rate, and where the photon map may be tried (`map_probe`) the
     kd-tree time of a pass and a site's neighbour query on the traces' hits.
   * Its second pilot (only where local estimation runs, after step 2): `SECOND_BATCHES`
     batches of 16x the first size (a batch's time and mean variance at a second size:
     `le_batch_seconds`, `le_variance`), seeded as the final run's
     if it keeps that size (they are then its first batches). Then its layout (`_le_layout`):
     the batch size of the least worst-case regret over needs of `NEED_FACTORS` x the
     prediction (measured needs were 0.2x to 6x the pilot's: a batch's variance is
     heavy-tailed where visibility culling re-weights, and a few points' worst one is noisy),
     the photon limit 8x the prediction.
2. The photon map's first pass is its pilot and the start of its final run (`checkpoint`, with
   local estimation's direct light handed over). It is not tried where one pass's least cost
   (tracing its photons, the kd-tree of their hits) is more than `PM_PILOT_SHARE` of local
   estimation's optimistic time at the pilot's need (the first pilot's, a batch's time growing
   by its tracing alone), and it is stopped at that share of the time at `PREDICT_FACTOR` x
   the need (`_Budgeted`). After the pass, `pm_plan` predicts the passes still to come
   (the PPPM law, pass p's variance v / (m s_p^2), v from the pass's points pooled over 8
   neighbours), each as long as the first. Once final gathering is set up (its sites known),
   a first pass whose least cost (`pm_first_pass_s`: photons, kd-tree, a gather ray, the
   tangent boundary probes and a k-nearest query at every site) would run past that share is
   not begun (on the 64-room floor that saved the 3.3 s a first pass stopped at its budget
   cost), and one begun may run to `PM_OVERRUN` x that least cost where that is longer than
   the share (the paper's room: a pass stopped at 1.75 s left local estimation to run 20.5 s
   where the photon map took 13.3 s). It goes on if predicted faster than local
   estimation by more than `TIE_MARGIN` (remaining seconds: what the pilots cost is spent
   either way), local estimation taken at its largest need factor; else it stops.
3. Otherwise local estimation's final run on the prepared run, with the target, stopping once
   its reported SE meets it (checks after 8 batches, then every 4).
4. Variance per photon at the quantity the target applies to: v = (SE / E)^2 x photons at the
   points (E floored as the methods floor it) or the calculation surfaces' means; for local
   estimation the stopping rule's own noise is in it (`noisy_worst_variance`: the median, over
   draws, of the largest of the points' estimates at its first check's 7 degrees of freedom).

What the target means: the SE the method reports. For local estimation that is its whole
error (unbiased); the photon map's kernel bias (shrinking with its passes) is not in it.

Everything measured is in `result.stats["automatic"]`: the pilots' numbers, the predicted photons
and times, the choice and a one-sentence reason. The pilots' variances are functions of the seed;
the method and local estimation's batch layout also depend on measured times: on a shared machine
two runs can choose differently where the methods or layouts are close.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass

import numpy as np

from .control import ForwardingControl
from .scene import SceneError

#: photons of local estimation's first pilot (fewer when the settings' photon limit is small)
PILOT_PHOTONS = 16_000
#: its batches (their wall time over their count times a batch)
PILOT_BATCHES = 8
# no target error is invented when none is set: the photon budget decides then (accuracy per
# second at the budget, `_pm_wins`)
#: the pilots' "worst point": this quantile of the points' relative SE (see noisy_worst_variance)
WORST_QUANTILE = 0.995
#: local estimation is kept unless the photon map is predicted faster by more than this fraction
TIE_MARGIN = 0.10
#: local estimation's final run: its photon limit (and batches) as a multiple of the prediction
LE_LIMIT_FACTOR = 8.0
#: the photon map's final photon limit as a multiple of the prediction (passes stop it early)
PM_LIMIT_FACTOR = 3.0
#: the photon map's collisions per pass (PhotonMapSettings.hits_per_pass) and batches
PM_HITS_PER_PASS = 1_500_000
PM_BATCHES = 8
PM_ALPHA = 0.7

METHODS = ("local_estimation", "photon_map")
_NAME = {"local_estimation": "local estimation", "photon_map": "the photon map"}
#: local estimation's second pilot: SECOND_BATCHES batches of SECOND_SIZE x the first's photons
#: (4: their mean variance against the first's had 1 degree of freedom a point with 2, and
#: ranged 0.25 - 1.8 over three seeds on Sobolev's 21 points)
SECOND_SIZE = 16
SECOND_BATCHES = 4
#: the photon map's first pass may take at most this share of local estimation's optimistic
#: time (it is stopped there, or not tried where tracing its photons alone would take longer):
#: lost where local estimation wins, so it bounds what the choice costs
PM_PILOT_SHARE = 0.25
#: a first pass begun (its least cost within that share) may run to this multiple of its least
#: cost (`pm_first_pass_s`) before it is stopped, where that is past the share
PM_OVERRUN = 2.0
#: local estimation's need, as multiples of the pilot's prediction, its batch size is chosen for:
#: the needs of the fixed runs were 0.2x to 3x the pilot's on Sobolev's 21 points (9 seeds; a
#: rare large term in 8 small batches makes the worst point's variance high) and 2x to 6x on
#: the room and the office floor
NEED_FACTORS = (0.25, 0.5, 1.0, 2.0, 4.0)
#: local estimation's time is predicted at this need factor (the photon map is compared with it
#: at the largest; its pass's least cost, with the time at the pilot's need, factor 1)
PREDICT_FACTOR = 2.0
#: photons (x 2 batches) of the timed photon trace
TRACE_PROBE = 16_000
#: sites of the timed k-nearest query (map_probe)
SITE_PROBE = 2_000
#: draws of the stopping rule's noise (noisy_worst_variance)
SIM_DRAWS = 33


@dataclass(frozen=True)
class Pilot:
    """One pilot's measured numbers (seconds of this machine, now)."""

    method: str
    photons: int
    seconds: float
    #: the part of the run that does not grow with photons: set-up, direct light, tables, s
    fixed_s: float
    #: seconds per photon traced (local estimation: the photon map pilot's trace and map time)
    per_photon_s: float
    #: the photon map's cost of a pass apart from its photons (local estimation's pilot: the
    #: least of it, the kd-tree of a pass's hits, timed), s
    per_pass_s: float
    #: (relative SE)^2 x photons at the worst point or surface mean (the target's quantity)
    variance_per_photon: float
    #: the worst relative SE the pilot itself reached
    relative_error: float
    #: the photon map's photons per pass in a full run (from its hits per photon), else 0
    pass_photons: int = 0
    #: local estimation: seconds of one batch at two batch sizes (photons): a batch's cost grows
    #: much slower than its photons (collision subsets, far-collision roulette, per-batch set-up)
    batch_photons: tuple = ()
    batch_seconds: tuple = ()
    #: local estimation: the points' mean variance per photon at the second batch size over the
    #: first's (bigger batches can be more efficient per photon: quasi-random chains, a finer
    #: visibility table; or less: collision subsets); 1 = the same
    variance_ratio: float = 1.0
    #: local estimation's pilot: seconds a site of a k-nearest query with the photon map's k for
    #: gather hits (every thread), timed on the trace probe's hits: the least of a site's density
    #: estimate
    per_site_s: float = 0.0


@dataclass(frozen=True)
class Prediction:
    method: str
    #: photons the final run is asked for (its limit) and those it is predicted to need
    photons_limit: int
    photons_needed: int
    #: predicted wall time of the final run, s
    seconds: float
    #: predicted relative SE where the run is predicted to stop
    relative_error: float
    #: False when the photon limit does not allow the target
    reaches_target: bool
    #: the final run's method settings (batches; photons per pass, minimum passes)
    extra: dict = dataclasses.field(default_factory=dict)


def _radius_variance_sum(passes: int) -> np.ndarray:
    """cumulative sum_p 1 / s_p^2 over passes 1..P (pass p's variance is pass 1's / s_p^2)."""
    i = np.arange(1, max(passes, 1))
    s2 = np.concatenate([[1.0], np.cumprod((i + PM_ALPHA) / (i + 1.0))])
    return np.cumsum(1.0 / s2)


def le_batch_seconds(pilot: Pilot, photons_per_batch: float) -> float:
    """One local estimation batch of `photons_per_batch`: the power law through the two measured
    batch sizes, t_a (n / n_a)^beta with beta in [0, 1] (a batch's cost grows more slowly than its
    photons: per-batch set-up, collision subsets), and beyond the second size at least its time
    plus the photons' tracing (`per_photon_s`, timed). Tried before: a straight line through the
    two sizes over-predicted a 886,000-photon batch of the office floor 4x, a knee at the subset
    cap under-predicted the room's 1 M-photon batch 4x."""
    (n_a, n_b), (t_a, t_b) = pilot.batch_photons, pilot.batch_seconds
    n = max(float(photons_per_batch), float(n_a))
    if t_a <= 0.0 or t_b <= 0.0:
        return max(t_a, t_b) + pilot.per_photon_s * (n - n_a)
    beta = min(max(math.log(t_b / t_a) / math.log(n_b / n_a), 0.0), 1.0)
    power = t_a * (n / n_a) ** beta
    return max(power, t_b + pilot.per_photon_s * (n - n_b)) if n > n_b else power


def le_variance(pilot: Pilot, photons_per_batch: float) -> float:
    """Local estimation's variance per photon at a batch size: the first pilot's, times the
    measured ratio at the second size, interpolated in log batch size between the two sizes and
    held beyond them (never extrapolated)."""
    (n_a, n_b) = pilot.batch_photons or (1, 2)
    f = math.log(max(photons_per_batch, n_a) / n_a) / math.log(max(n_b / n_a, 1.0 + 1e-9))
    return pilot.variance_per_photon * pilot.variance_ratio ** min(max(f, 0.0), 1.0)


def _le(pilot: Pilot, need: int, ask: int, batches: int) -> tuple[int, float, float]:
    """(photons, seconds, relative SE) where a local estimation run of `ask` photons in `batches`
    batches stops: its first check (8 batches, then every 4) with `need` photons or more."""
    n_b = max(1, ask // batches)
    b = 8
    while b < batches and b * n_b < need:
        b += 4
    b = min(b, batches)
    photons = b * n_b
    sec = pilot.fixed_s + b * le_batch_seconds(pilot, n_b)
    return photons, sec, math.sqrt(le_variance(pilot, n_b) / photons)


def _pm(pilot: Pilot, passes: int, per_pass: int) -> tuple[float, float]:
    """(seconds, relative SE) of `passes` photon map passes of `per_pass` photons."""
    sec = pilot.fixed_s + passes * (pilot.per_pass_s + pilot.per_photon_s * per_pass)
    err = math.sqrt(pilot.variance_per_photon / per_pass * _radius_variance_sum(passes)[-1] / passes**2)
    return sec, err


def _whole_batches(n: float) -> int:
    n = max(PM_BATCHES * 1000, int(math.ceil(n)))
    return n + (-n) % PM_BATCHES


def _le_layout(pilot: Pilot, target: float, limit: int, reuse: tuple[int, int] | None = None) -> Prediction:
    """Local estimation's batch layout for `target` (see `predict`); `reuse` = (photons per batch,
    batches done): a further candidate size whose done batches are saved (`le_plan`)."""
    # no batch smaller than the second pilot's: a small batch's estimate is heavy-tailed, so its
    # pilot's variance is low (Sobolev: the 32,000-photon batches' mean variance per photon came
    # out 1.3-4x the 2,000-photon batches' over 4 seeds), and a layout of small batches then runs
    # far past its need at a high cost per batch (264 batches of 2,000 photons: 13.8 s, where the
    # fixed run took 2.0 s)
    lo = max(pilot.batch_photons[-1] if pilot.batch_photons else 100, 100)
    grid = np.unique(np.geomspace(min(lo, max(limit // 8, 200)), max(limit // 8, 200), 64).astype(int))
    saved = np.zeros(grid.size)
    if reuse is not None and reuse[0] <= limit // 8:
        grid = np.append(grid, int(reuse[0]))
        saved = np.append(saved, float(reuse[1]))
    t_n = np.array([le_batch_seconds(pilot, n) for n in grid])
    v_n = np.array([le_variance(pilot, n) for n in grid])

    def batches_for(factor):
        b = np.maximum(8, np.ceil(factor * v_n / (target**2 * grid)))
        return 8 + 4 * np.ceil((b - 8) / 4)

    costs = np.array([(batches_for(f) - saved) * t_n for f in NEED_FACTORS])  # (factors, grid)
    regret = np.max(costs / np.maximum(costs.min(axis=1, keepdims=True), 1e-300), axis=0)
    mid = NEED_FACTORS.index(PREDICT_FACTOR)
    k = int(np.argmin(regret + 1e-9 * costs[mid] / max(costs.max(), 1e-300)))
    n_b = int(grid[k])
    b = int(batches_for(1.0)[k])
    need = b * n_b
    batches = max(2, min(max(16, int(LE_LIMIT_FACTOR * b)), limit // n_b))
    err = math.sqrt(le_variance(pilot, n_b) / need)
    # the time at the largest need factor: what the photon map must beat (the measured needs)
    extra = {"batches": batches, "seconds_high": pilot.fixed_s + float(costs[-1, k]),
             "seconds_at_need": pilot.fixed_s + float(costs[NEED_FACTORS.index(1.0), k]),
             "error_at_limit": math.sqrt(le_variance(pilot, n_b) / (batches * n_b))}  # fmt: skip
    extra |= {"reuse": True} if saved[k] > 0 else {}
    return Prediction(pilot.method, batches * n_b, need, pilot.fixed_s + float(costs[mid, k]), err, need <= limit, extra)


def predict(pilot: Pilot, target: float | None, limit: int) -> Prediction:
    """Photons needed for `target` (relative SE), the final run's photon limit, settings and time.

    Without a target: the budget `limit`. `limit`: the settings' photons within the method's range.
    Local estimation: SE^2 = v / N over its independent batches. The photon map: one pass of the
    photons needed where that fits a pass (`pass_photons`), else passes of `pass_photons` until
    the PPPM sum reaches the target; either way the run may go on (more passes) if it falls short."""
    v = pilot.variance_per_photon
    if pilot.method == "local_estimation":
        if target is None:
            photons, sec, err = _le(pilot, limit, limit, 16)
            return Prediction(pilot.method, limit, limit, sec, err, True)
        # The batch size n: B(n) = v(n) / (t^2 n) batches (the checks at 8, 12, ...), each of the
        # batch time t(n), over a geometric grid from the first pilot's size. The need is uncertain:
        # measured 2x (the room), 3x (Sobolev) and 4x (the 64-room floor, whose visibility
        # culling makes a batch heavy-tailed) above the pilot's prediction; where a batch's time
        # grows slowly with its photons, too large a batch costs little and too small a lot. So n
        # is the one of the least worst-case regret over needs of NEED_FACTORS x the prediction
        # (its time over the best layout's for that need), and the time predicted is at the middle
        # factor. (Tried before: batches held below the collision-subset cap took the room 213 s
        # for 0.5 % in 450 small batches; a sixteenth of the need lost on Sobolev.)
        return _le_layout(pilot, target, limit)
    m_full = _whole_batches(pilot.pass_photons)
    if target is None:
        passes = max(1, int(round(limit / m_full)))
        per_pass = _whole_batches(limit / passes) if limit >= PM_BATCHES * 1000 else limit
        sec, err = _pm(pilot, passes, per_pass)
        return Prediction(pilot.method, limit, limit, sec, err, True)
    single = v / target**2
    if single <= m_full:
        per_pass = _whole_batches(single)
        passes = 1
    else:
        per_pass = m_full
        sums = _radius_variance_sum(100_000)
        p = np.arange(1, sums.size + 1)
        ok = np.flatnonzero(v / per_pass * sums / p**2 <= target**2)
        passes = int(p[ok[0]]) if ok.size else int(sums.size)
    need = passes * per_pass
    ask = int(min(limit, max(need * PM_LIMIT_FACTOR, need + 2 * per_pass)))
    sec, err = _pm(pilot, passes, per_pass)
    extra = {"photons_per_pass": per_pass, "min_passes": 1}
    return Prediction(pilot.method, ask, need, sec, err, need <= limit, extra)


def pm_first_pass_s(pilot: Pilot, photons_per_pass: int, sites: int, probe_directions: int) -> float:
    """The least a photon map's first pass costs once its final gathering is set up (seconds):
    tracing its photons, the kd-tree of their hits (`per_pass_s`), and at each of its `sites`
    (gather hits and points) a gather ray, `probe_directions` tangent boundary probes, each a
    ray at the tracer's cost per ray (`per_photon_s` / (1 + hits a photon)), and a k-nearest
    query (`per_site_s`). Not in it: the boundary probes at open edges and the rest of the
    density estimate. Measured: on the 64-room floor (327,680 sites) the probes took 3.3 s and
    the density stage 2.4 s, on the paper's room (37,872 sites) 0.16 s and 1.1 s."""
    hits_per_photon = PM_HITS_PER_PASS / max(pilot.pass_photons, 1)
    ray_s = pilot.per_photon_s / (1.0 + hits_per_photon)
    trace = pilot.per_photon_s * photons_per_pass + pilot.per_pass_s
    return trace + float(sites) * (ray_s * (1 + int(probe_directions)) + pilot.per_site_s)


def noisy_worst_variance(variance_per_photon: np.ndarray, dof: int, seed: int) -> float:
    """The variance per photon v at which a run's stopping rule is met at about N = v / t^2.

    The rule asks every point (or surface mean) to have its *estimated* SE below the target; each
    estimate has `dof` degrees of freedom (local estimation's first check: 8 batches, 7; the
    photon map: 7 per pass), so SE_est^2 = SE^2 chi2_dof / dof, and with many points near the
    worst the largest estimate is well above the largest true SE: a 1,600-point room needed 2x
    the photons the worst point's own variance gave. v is the median, over draws, of
    max_k v_k chi2_dof / dof, with v_k the pilot's values clipped at their `WORST_QUANTILE` (a
    pilot's own most extreme estimates are mostly its noise). Only the largest 10,000 values
    take part (the rest cannot be the maximum but by chance)."""
    v = np.asarray(variance_per_photon, np.float64)
    v = v[np.isfinite(v)]
    if v.size == 0:
        return 0.0
    v = np.minimum(v, np.quantile(v, WORST_QUANTILE))
    if v.size > 10_000:
        v = np.partition(v, v.size - 10_000)[-10_000:]
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), 0xD0F]))
    draws = rng.chisquare(max(int(dof), 1), size=(SIM_DRAWS, v.size)) / max(int(dof), 1)
    return float(np.median(np.max(draws * v[None, :], axis=1)))


def variances_per_photon(illuminance, standard_error, photons: int, target_applies_to: str, means=None) -> np.ndarray:
    """(relative SE)^2 x photons of every point (E floored at 1e-3 of the mean, as the methods'
    stopping rules floor it), or of every calculation surface's mean."""
    if target_applies_to == "surface means":
        m = means or {}
        rel = [v["standard_error"] / max(v["mean"], 1e-30) for v in m.values()]
        return np.asarray(rel, np.float64) ** 2 * photons
    e = np.asarray(illuminance, np.float64)
    floor = 1e-3 * max(float(np.mean(e)), 1e-30) if e.size else 1.0
    return (np.asarray(standard_error, np.float64) / np.maximum(e, floor)) ** 2 * photons


def _pilot_seed(seed: int, which: int) -> int:
    return int(np.random.SeedSequence([int(seed), 0xA070, which]).generate_state(1)[0]) % (2**31)


class _Deadline(Exception):
    """The photon map's first pass ran past its time budget (not the user's cancel)."""


class _Abandon(Exception):
    """The photon map, after its first pass, is predicted slower than local estimation."""


class _Budgeted(ForwardingControl):
    """A control that stops the run (at the method's next progress check) after `budget_s`, until
    `lift()` (the photon map chosen: its run goes on as the final one)."""

    def __init__(self, parent, budget_s: float):
        super().__init__(parent)
        self.deadline = time.perf_counter() + budget_s

    def lift(self) -> None:
        self.deadline = math.inf

    def extend(self, deadline: float) -> None:
        """Stop no sooner than `deadline` (a perf_counter time)."""
        self.deadline = max(self.deadline, deadline)

    def check(self) -> None:
        self.parent.check()
        if time.perf_counter() > self.deadline:
            raise _Deadline()

    def report(self, fraction: float, message: str = "") -> None:
        self.parent.report(fraction, message)
        self.check()


def pilot_photons(photons: int) -> int:
    """Photons of the first pilot stage: PILOT_PHOTONS, or a tenth of a smaller photon limit."""
    n0 = int(min(PILOT_PHOTONS, max(PILOT_BATCHES * 100, int(photons) // 10)))
    return n0 - n0 % PILOT_BATCHES


def _le_stage(prepared, control, photons_per_batch: int, batches: int, seed: int, **rule):
    st = dataclasses.replace(prepared.settings, photons_per_batch=int(photons_per_batch), min_batches=min(8, batches),
                             max_batches=int(batches), seed=int(seed), target_relative_error=None,
                             time_limit_s=None, **rule)  # fmt: skip
    return st, prepared.run(st, control)


def local_estimation_pilot(prepared, s, control, threads: int) -> tuple[Pilot, object, object]:
    """Local estimation's first pilot stage on a prepared run (its fixed part already paid, and
    shared with the final run): `PILOT_BATCHES` batches of `pilot_photons` / `PILOT_BATCHES`,
    their variance and the time of a batch. The batch time at larger sizes is not measured yet:
    the pilot holds the least it can be (the first size's time plus the photons' tracing), so
    its prediction is local estimation's most optimistic one (`refine_pilot` measures it).
    Returns (the pilot, the stage's result, the trace probe's collisions for `map_probe`); the
    pilot's photon map costs (`per_pass_s`, `per_site_s`) are 0 until `map_probe` times them."""
    n0 = pilot_photons(s.photons)
    n_a = n0 // PILOT_BATCHES
    _, r = _le_stage(prepared, control, n_a, PILOT_BATCHES, _pilot_seed(s.seed, 0))
    t_a = r.batch_seconds / max(r.batches, 1)
    v_k = variances_per_photon(r.illuminance_lux, r.standard_error_lux, r.photons, s.target_applies_to,
                               _surface_means(prepared.scene, r))  # fmt: skip
    worst = float(np.sqrt(np.quantile(v_k, WORST_QUANTILE) / max(r.photons, 1))) if v_k.size else 0.0
    v = noisy_worst_variance(v_k, 7, s.seed)
    # tracing throughput, timed on its own with every thread (the small batches' own tracing
    # times are mostly their per-call set-up: 64 us a photon on the office floor)
    pass_photons = int(PM_HITS_PER_PASS / max(r.collisions / max(r.photons, 1), 1e-3))
    trace_s, probe = trace_probe(prepared.scene, s, prepared.caster)
    n_b = SECOND_SIZE * n_a
    return Pilot(
        "local_estimation", r.photons, r.seconds, 0.0, trace_s, 0.0, v, worst, pass_photons,
        (n_a, n_b), (t_a, t_a + trace_s * (n_b - n_a)), 1.0, 0.0,
    ), r, probe  # fmt: skip


def refine_pilot(prepared, s, control, pilot: Pilot, first) -> tuple[Pilot, object, object]:
    """Local estimation's second pilot stage: SECOND_BATCHES batches of 16x the first size, whose time and
    mean variance per photon (against the first stage's) give the batch law (`le_batch_seconds`,
    `le_variance`); their seed is the one the final run takes if it keeps that batch size (they
    are then its first two batches). Returns (the pilot, the stage's settings, its result)."""
    n_b = pilot.batch_photons[1]
    st_b, r2 = _le_stage(prepared, control, n_b, SECOND_BATCHES, _pilot_seed(s.seed, 2))
    t_b = r2.batch_seconds / SECOND_BATCHES
    # the points' mean variance per photon at both sizes (the second has 1 degree of freedom per
    # point: only its mean over the points is used), clipped to 1/4 .. 4
    ratio = float(np.clip(_mean_variance(r2) / max(_mean_variance(first), 1e-300), 0.25, 4.0))
    # a batch's growth per photon beyond the second size: the measured slope between the two sizes
    # (a batch traces its photons and pairs their collisions: 3 us a photon on the office floor,
    # which a 486,000-photon batch then kept), at least the tracing rate
    n_a, t_a = pilot.batch_photons[0], pilot.batch_seconds[0]
    slope = max((t_b - t_a) / max(n_b - n_a, 1), pilot.per_photon_s)
    refined = dataclasses.replace(pilot, photons=pilot.photons + r2.photons, seconds=pilot.seconds + r2.seconds,
                                  per_photon_s=slope, batch_seconds=(t_a, t_b),
                                  variance_ratio=ratio)  # fmt: skip
    return refined, st_b, r2


def trace_probe(scene, s, caster) -> tuple[float, object]:
    """(seconds per photon of the photon tracer on this scene, every thread; the second trace's
    collisions, for `map_probe`), timed: the least a local estimation batch grows by per photon,
    and with `map_probe`'s numbers a photon map pass's least cost.

    The rate is the slope between traces of 2 x TRACE_PROBE / 4 and 2 x TRACE_PROBE photons: one
    trace's time over its photons carries its per-call set-up (on the paper's room 2.6 us a
    photon, the slope 1.05 us, the photon map's passes of 735,000 photons 0.70 us; on the
    office floor one trace gave 4.1 us against its passes' 0.85 us)."""
    from .photon_tracer import PhotonTracer
    from .threads import resolve_threads

    tracer = PhotonTracer(scene.surfaces, caster, threads=resolve_threads(s.threads), qmc_bounces=8)
    small = TRACE_PROBE // 4
    t0 = time.perf_counter()
    tracer.trace(scene.luminaires, small, seed=_pilot_seed(s.seed, 3), batches=2)
    t1 = time.perf_counter()
    col = tracer.trace(scene.luminaires, TRACE_PROBE, seed=_pilot_seed(s.seed, 4), batches=2)
    t2 = time.perf_counter()
    rate = max(((t2 - t1) - (t1 - t0)) / (2 * (TRACE_PROBE - small)), 0.25 * (t2 - t1) / (2 * TRACE_PROBE))
    return rate, col


def map_probe(col, s, hits_per_pass: int) -> tuple[float, float]:
    """(seconds of the kd-tree of a photon map pass's `hits_per_pass` hits; seconds a site of a
    k-nearest query), timed on the trace probe's collisions `col`: with the tracing rate, a photon
    map pass's least cost (`pm_first_pass_s`). Timed only where the photon map may be tried: on
    Sobolev's planes (10 hits a photon) they took 0.15-0.19 s of a 3 s run that never tries it.

    The kd-tree and packed rows (`density.photon_rows`, the photon map's own) are scaled by
    n log n: on Sobolev's planes they are more of a pass than the trace."""
    from .density import photon_rows
    from .photon_map import PhotonMapSettings
    from .threads import resolve_threads

    h = int(col.position_m.shape[0])
    if h < 2:
        return 0.0, 0.0
    t3 = time.perf_counter()
    pack, tree = photon_rows(col.position_m, col.normal, col.flux_lm, col.batch)
    kd = time.perf_counter() - t3
    big = max(int(hits_per_pass), h)
    # the k nearest of hits themselves (sites of a pass lie on surfaces, as hits do): on 50,000-
    # 64,000 hits 7 us a site on two threads, where the density stage's own cost was 7 us (the
    # 64-room floor) to 27 us (the paper's room) a site
    k = min(PhotonMapSettings.photons_per_kernel, h)
    q = pack[:: max(1, h // SITE_PROBE), :3][:SITE_PROBE]
    t4 = time.perf_counter()
    tree.query(q, k=k, workers=resolve_threads(s.threads))
    site = (time.perf_counter() - t4) / max(q.shape[0], 1)
    return kd * (big / h) * math.log(big) / math.log(h), site


def _surface_means(scene, r) -> dict:
    from .api import surface_means  # the api imports this module

    return surface_means(scene, r)


def _mean_variance(result) -> float:
    """Mean over the points of (SE / E)^2 x photons (E floored as the methods floor it)."""
    v = variances_per_photon(result.illuminance_lux, result.standard_error_lux, result.photons, "points")
    return float(np.mean(v))


def le_plan(pilot: Pilot, target: float | None, limit: int, reuse_photons: int, reuse_batches: int) -> Prediction:
    """Local estimation's final run after the pilots (their fixed part paid: `pilot.fixed_s` 0):
    `predict`'s layout, with the second pilot size as one more candidate whose `reuse_batches`
    batches, already done, are saved (they are then the run's first batches)."""
    if target is None or reuse_batches <= 0:
        return predict(pilot, target, limit)
    return _le_layout(pilot, target, limit, (int(reuse_photons), int(reuse_batches)))


def pm_plan(info: dict, target: float | None, limit: int, seed: int) -> Prediction:
    """The photon map's run after its first pass (`info`: the run's checkpoint), predicted: the
    passes the PPPM law needs (pass p's variance v / (m s_p^2)), v from the pass's points, and the seconds
    of the passes still to come, each as long as the first (later ones are faster: no set-up)."""
    m, done = int(info["photons_per_pass"]), int(info["passes"])
    t_pass = float(info["passes_s"]) / max(done, 1)
    # v: (SE / E)^2 x m after the first pass (the decision is taken there: done = 1)
    v_k = variances_per_photon(info["illuminance_lux"], info["standard_error_lux"], m,
                               info.get("target_applies_to", "points"),
                               {k: {"mean": a, "standard_error": e} for k, (a, e) in info["surface_means_lux"].items()})  # fmt: skip
    max_passes = max(1, min(int(info["max_passes"]), limit // max(m, 1)))
    sums = _radius_variance_sum(max_passes)
    p = np.arange(1, max_passes + 1)
    passes = max_passes
    # the run's own SE has 7 degrees of freedom a pass (many, by its end): its stopping rule adds
    # little noise, while the first pass's 7 make its worst points' values high already, so
    # v is their WORST_QUANTILE without `noisy_worst_variance`'s draws (a conservative choice)
    if info.get("target_applies_to", "points") == "points" and v_k.size >= 64:
        # pooled in groups of 8 consecutive points (a grid's neighbours, whose variances differ
        # little): 56 degrees of freedom a value, so the quantile is the worst points', not the
        # first pass's noise (unpooled, the 64-room floor was predicted 17 passes; it needed 10)
        v_k = v_k[: v_k.size - v_k.size % 8].reshape(-1, 8).mean(axis=1)
    v = float(np.quantile(v_k, WORST_QUANTILE)) if v_k.size else 0.0
    if target is not None:
        ok = np.flatnonzero(v / m * sums / p**2 <= target**2)
        passes = int(p[ok[0]]) if ok.size else max_passes
    err = math.sqrt(v / m * sums[passes - 1] / passes**2)
    sec = max(passes - done, 0) * t_pass
    reaches = target is None or err <= target * (1 + 1e-9)
    return Prediction("photon_map", passes * m, passes * m, sec, err, reaches, {"photons_per_pass": m})


def _plain(v):
    """A JSON-safe number (no inf: the subset cap of a scene that never reaches it is None)."""
    if isinstance(v, float):
        return round(v, 9) if math.isfinite(v) else None
    if isinstance(v, tuple):
        return [_plain(x) for x in v]
    return v


def calculate_automatic(scene, s, control, caster, start):
    """The API's method "automatic" (see the module docstring): local estimation's pilot on a
    prepared run, the photon map's first pass as its pilot, then the final run of the one
    predicted to finish first, going on from what its pilot did."""
    from . import photon_map as pm_module
    from .api import (
        MAX_PHOTONS,
        MIN_PHOTONS,
        CalculationSettings,
        local_estimation_result,
        local_estimation_settings,
    )
    from .local_estimation import PreparedLocalEstimation
    from .threads import resolve_threads

    if s.extra:
        raise SceneError(
            f"method-specific settings ({', '.join(sorted(s.extra))}) do not apply to the automatic method: "
            "choose local estimation or the photon map to set them"
        )
    if int(s.photons) < 10 * MIN_PHOTONS:
        raise SceneError(f"the automatic method needs a photon limit of at least {10 * MIN_PHOTONS:,} (its pilots)")
    t0 = time.perf_counter()
    threads = resolve_threads(s.threads)
    target = s.target_relative_error
    limits = {m: int(min(int(s.photons), MAX_PHOTONS[m])) for m in METHODS}
    le_api = dataclasses.replace(s, method="local_estimation", photons=pilot_photons(s.photons),
                                 extra={"batches": PILOT_BATCHES}, target_relative_error=None, time_limit_s=None)  # fmt: skip
    with PreparedLocalEstimation(scene, local_estimation_settings(le_api), control.stage(0.0, 0.05), caster) as prep:
        le_pilot, first, probe = local_estimation_pilot(prep, s, control.stage(0.0, 0.1), threads)
        # local estimation at its most optimistic (a batch's time grows by its tracing alone): the
        # photon map is compared with it (its second pilot, the batch law at a second size, is
        # measured only if it goes on: on the paper's room that saved 2 s of a 15 s run)
        le_pred = predict(le_pilot, target, limits["local_estimation"])
        pilots = {"local_estimation": le_pilot}
        preds = {"local_estimation": le_pred}
        # the photon map's first pass is its pilot, and the start of its final run
        # its first pass's least cost: tracing a pass of photons and the kd-tree of their hits
        # (timed, with a site's neighbour query, only where tracing alone leaves it a chance)
        at_need = float(le_pred.extra.get("seconds_at_need", le_pred.seconds))
        lower, what = le_pilot.pass_photons * le_pilot.per_photon_s, ""
        if lower <= PM_PILOT_SHARE * at_need:
            kd_s, site_s = map_probe(probe, s, PM_HITS_PER_PASS)
            le_pilot = dataclasses.replace(le_pilot, per_pass_s=kd_s, per_site_s=site_s)
            pilots["local_estimation"] = le_pilot
            lower, what = lower + kd_s, " and the kd-tree of their hits"
        del probe
        budget = PM_PILOT_SHARE * le_pred.seconds
        pm_result, note, pm_pilot_s = None, "", 0.0
        if lower > PM_PILOT_SHARE * at_need:
            note = (f"the photon map was not tried: its first pass alone (tracing {le_pilot.pass_photons:,} photons"
                    f"{what}, at least {lower:.2g} s) would take more than "
                    f"{100 * PM_PILOT_SHARE:.0f} % of local estimation's {at_need:.3g} s at the pilot's need")  # fmt: skip
        else:
            left = None if s.time_limit_s is None else max(float(s.time_limit_s) - (time.perf_counter() - start), 0.0)
            pm_api = CalculationSettings(
                method="photon_map", photons=limits["photon_map"], seed=s.seed, target_relative_error=target,
                target_applies_to=s.target_applies_to, time_limit_s=left, split_factor=s.split_factor,
                threads=s.threads, extra={"min_passes": 1},
            )  # fmt: skip
            guard = _Budgeted(control.stage(0.1, 1.0), budget)
            pm_t0 = time.perf_counter()

            def setup(info):
                # final gathering's set-up is done: its sites are known, so is the first pass's
                # least cost (`pm_first_pass_s`); one predicted past its budget is not begun
                nonlocal note
                least = pm_first_pass_s(le_pilot, info["photons_per_pass"], info["sites"], info["probe_directions"])
                spent = time.perf_counter() - pm_t0
                pilots["photon_map"] = {"sites": int(info["sites"]), "setup_s": round(spent, 3),
                                        "first_pass_least_s": round(least, 3)}  # fmt: skip
                if spent + least > budget:
                    note = (f"the photon map's first pass was not begun: at least {least:.3g} s (its photons, the "
                            f"kd-tree, and gather rays, boundary probes and neighbour queries at {int(info['sites']):,} sites) after "
                            f"{spent:.2g} s of set-up, past {budget:.3g} s ({100 * PM_PILOT_SHARE:.0f} % of local "
                            f"estimation's predicted {le_pred.seconds:.3g} s at best)")  # fmt: skip
                    raise _Abandon()
                # begun: it may run to PM_OVERRUN x its least cost, past the budget if need be (the
                # room's passes took 1.2-1.7x theirs; stopped at a budget it was predicted to fit,
                # a pass is all lost, and the choice is then made without it)
                guard.extend(time.perf_counter() + PM_OVERRUN * least)

            def decide(info):
                nonlocal pm_pilot_s
                if "photon_map" in preds:  # decided at the first pass
                    return
                pm_pilot_s = time.perf_counter() - pm_t0
                info = dict(info, target_applies_to=s.target_applies_to)
                pred = pm_plan(info, target, limits["photon_map"], s.seed)
                pilots["photon_map"] = dict(pilots.get("photon_map", {}), first_pass_s=round(float(info["passes_s"]), 3),
                                            setup_s=round(float(info["setup_s"]), 3),
                                            photons_per_pass=int(info["photons_per_pass"]))  # fmt: skip
                preds["photon_map"] = pred
                if _pm_wins(le_pred, pred, target):
                    guard.lift()
                    return
                raise _Abandon()

            try:
                pm_result = pm_module.calculate(scene, pm_api, guard, caster=caster, direct_lux=prep.direct_lux(),
                                                checkpoint=decide, setup_checkpoint=setup)  # fmt: skip
            except _Deadline:
                pm_pilot_s = time.perf_counter() - pm_t0
                over = "" if guard.deadline <= pm_t0 + budget + 1e-9 else f", or {PM_OVERRUN:g}x its least cost"
                note = (f"the photon map's first pass ran past {guard.deadline - pm_t0:.3g} s ({100 * PM_PILOT_SHARE:.0f} % "
                        f"of local estimation's predicted {le_pred.seconds:.3g} s at best{over}) and was stopped")  # fmt: skip
            except _Abandon:
                pass
            pm_s = time.perf_counter() - pm_t0
        if pm_result is None:  # local estimation: its batch law at a second size, its layout
            le_pilot, st_b, r_b = refine_pilot(prep, s, control.stage(0.1, 0.15), le_pilot, first)
            pilots["local_estimation"] = le_pilot
            le_pred = le_plan(le_pilot, target, limits["local_estimation"], st_b.photons_per_batch, r_b.batches)
            preds["local_estimation"] = le_pred
        choice_s = (time.perf_counter() - t0) if pm_result is None else (pm_t0 - t0 + pm_pilot_s)
        if pm_result is not None:
            method, r = "photon_map", pm_result
            pm_pred = preds.get("photon_map")
            if pm_pred is None:  # its first pass already met the target (or the photon limit)
                reason = (f"the photon map's run ended at its first pass ({pm_s:.3g} s, {r.stop_reason}); local "
                          f"estimation was predicted to need {le_pred.seconds:.3g} s more")  # fmt: skip
            else:
                reason = _reason("photon_map", le_pred, pm_pred, target)
            final_s = time.perf_counter() - pm_t0
        else:
            method = "local_estimation"
            reason = _reason("local_estimation", le_pred, preds.get("photon_map"), target)
            reason = f"{note}; {reason}" if note else reason
            left = None if s.time_limit_s is None else max(float(s.time_limit_s) - (time.perf_counter() - start), 0.0)
            # batches of the chosen size with the target (the second pilot's, going on from its batches)
            reuse = bool(le_pred.extra.get("reuse"))
            rule = {"min_batches": 8, "max_batches": int(le_pred.extra.get("batches", 16)),
                    "target_relative_error": target, "target_applies_to": s.target_applies_to, "time_limit_s": left}  # fmt: skip
            stage = dataclasses.replace(st_b, **rule) if reuse else dataclasses.replace(
                prep.settings, photons_per_batch=int(le_pred.photons_limit) // rule["max_batches"], seed=s.seed,
                **rule)  # fmt: skip
            t1 = time.perf_counter()
            le_r = prep.run(stage, control.stage(0.15, 1.0), t1, r_b.batch_values if reuse else None)
            r = local_estimation_result(scene, s, le_r, t1)
            final_s = time.perf_counter() - t1
    stats = dict(r.stats)
    chosen_pred = preds.get(method)
    stats["automatic"] = {
        "chosen": method,
        "reason": reason,
        "target_relative_error": target,
        "target_applies_to": s.target_applies_to,
        "pilot_seconds": round(choice_s, 3),
        "final_seconds": round(final_s, 3),
        "pilots": {m: ({k: _plain(v) for k, v in dataclasses.asdict(p).items()} if isinstance(p, Pilot) else p)
                   for m, p in pilots.items()},
        "predictions": {m: dataclasses.asdict(p) for m, p in preds.items()},
    }  # fmt: skip
    if target is not None and r.stop_reason != "target error reached":
        stats.setdefault("warnings", [])
        # whole batches or passes end a hair below the settings' photons
        why = f"the photon limit, {int(s.photons):,}" if r.photons >= 0.95 * limits[method] else r.stop_reason
        if chosen_pred is None:  # the photon map's run ended at its first pass: nothing was predicted
            need = ""
        elif not chosen_pred.reaches_target:
            need = " (predicted not to reach it within the photon limit: raise the limit)"
        else:
            need = f" (predicted {chosen_pred.photons_needed:,} photons)"
        stats["warnings"] = list(stats["warnings"]) + [
            f"automatic: {_NAME[method]} stopped at {r.photons:,} photons ({why}) "
            f"before its standard error reached {100 * target:.3g} %{need}"
        ]
    return _api_result(r, s, start, stats)


def _api_result(r, s, start, stats):
    from .api import CalculationResult

    return CalculationResult(
        r.illuminance_lux, r.direct_lux, r.standard_error_lux, r.method, r.photons, s.seed,
        time.perf_counter() - start, r.stop_reason, stats,
    )  # fmt: skip


def _pm_wins(le: Prediction, pm: Prediction, target: float | None) -> bool:
    """The photon map goes on when predicted to finish first by more than TIE_MARGIN (remaining
    seconds: what both pilots cost is spent either way); without a target, by accuracy per second
    at the photon budget."""
    if target is None:
        eff = {k: 1.0 / max(p.relative_error**2 * max(p.seconds, 1e-9), 1e-300) for k, p in (("le", le), ("pm", pm))}
        return eff["pm"] > (1.0 + TIE_MARGIN) * eff["le"]
    if le.reaches_target != pm.reaches_target:
        return pm.reaches_target
    if not le.reaches_target:  # neither within the photon limit: the lower error at it
        return pm.relative_error * (1.0 + TIE_MARGIN) < le.extra.get("error_at_limit", le.relative_error)
    # local estimation's need was 2x (the room) to 6x (the 64-room floor) its pilot's prediction:
    # the photon map, whose first pass predicts its own well (7 of 8 passes on the room, 10 of 10
    # on the floor), is compared with local estimation at the largest need factor
    return pm.seconds * (1.0 + TIE_MARGIN) < le.extra.get("seconds_high", le.seconds)


def _reason(method: str, le: Prediction, pm: Prediction | None, target: float | None) -> str:
    what = f"{100 * target:.3g} %" if target is not None else "its error at the photon budget"
    le_txt = f"local estimation {le.seconds:.3g} s more ({le.photons_needed:,} photons)"
    if pm is None:
        if target is not None and not le.reaches_target:
            return (f"local estimation is predicted to need {le.photons_needed:,} photons for {what}, more than the "
                    "photon limit: it runs to the limit")  # fmt: skip
        return f"local estimation is predicted to reach {what} in {le.seconds:.3g} s ({le.photons_needed:,} photons)"
    pm_txt = f"the photon map {pm.seconds:.3g} s more ({pm.photons_needed:,} photons)"
    if target is not None and not le.reaches_target and not pm.reaches_target:
        errs = (f"local estimation {100 * le.extra.get('error_at_limit', le.relative_error):.3g} %, "
                f"the photon map {100 * pm.relative_error:.3g} %")  # fmt: skip
        return (f"neither is predicted to reach {what} within the photon limit (the error there: {errs}): "
                f"{_NAME[method]}, the lower, runs to the limit")  # fmt: skip
    if method == "photon_map":
        return f"after its first pass, the photon map is predicted to reach {what} first: {pm_txt}, against {le_txt}"
    if target is not None and le.reaches_target and pm.seconds < le.seconds:
        return (f"both reach {what} in about the same time ({pm_txt}, {le_txt}, within {100 * TIE_MARGIN:.0f} %): "
                "local estimation is kept (no kernel bias)")  # fmt: skip
    return f"after the photon map's first pass, local estimation is predicted to reach {what} first: {le_txt}, against {pm_txt}"


__all__ = ["Pilot", "Prediction", "calculate_automatic", "le_plan", "noisy_worst_variance", "map_probe", "pm_first_pass_s", "pm_plan",
           "predict"]
