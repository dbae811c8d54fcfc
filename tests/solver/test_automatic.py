"""Method "automatic" (solver/automatic.py): the choice on synthetic pilot numbers (pure logic),
and whole runs on Sobolev's planes against the exact solution (reference_solutions.sobolev).
No timing is asserted: the pilots measure the machine, which is shared."""

from __future__ import annotations

import dataclasses
import math
import time

import numpy as np
import pytest

from reference_solutions import sobolev
from solver import automatic as A
from solver.api import METHODS, CalculationSettings, calculate, check_photon_count
from solver.scene import SceneError
from solver.scenes import sobolev_planes

RADII = np.arange(0.0, 2.0001, 0.25)


def _le(v=1.0, fixed=0.2, t_a=0.02, t_b=0.32, trace=5e-6):
    return A.Pilot("local_estimation", 24_000, 1.0, fixed, trace, 0.0, v, 0.01, 0, (2000, 32_000), (t_a, t_b))


def _pm(v=4.0, fixed=0.1, per_photon=5e-6, per_pass=0.5, pass_photons=750_000):
    return A.Pilot("photon_map", 24_000, 1.0, fixed, per_photon, per_pass, v, 0.02, pass_photons)


LIMITS = {"local_estimation": 50_000_000, "photon_map": 1_000_000_000}


def test_le_prediction_is_the_least_regret_batch_layout():
    """SE^2 = v(n) / N: B(n, f) = f v(n) / (t^2 n) batches (at least 8, then steps of 4: the run's
    checks) for a need f x the prediction, each of the batch time t(n) (the power law through the two
    measured sizes); the batch size is the one of the least worst-case regret over NEED_FACTORS
    (checked here against a plain loop), the time is at PREDICT_FACTOR, the limit 8x the need."""
    p = _le(v=2.0)
    t = 0.005
    pred = A.predict(p, t, LIMITS["local_estimation"])
    batches = pred.extra["batches"]
    n_b = pred.photons_limit // batches
    need_batches = pred.photons_needed // n_b
    assert pred.photons_needed == need_batches * n_b and need_batches >= 8 and (need_batches - 8) % 4 == 0
    assert need_batches * n_b >= 2.0 / t**2 - n_b  # enough for the variance law (whole batches)
    assert batches == 8 * need_batches
    assert pred.relative_error == pytest.approx(math.sqrt(2.0 / pred.photons_needed), rel=1e-12)

    def cost(n, f):
        b = max(8, math.ceil(f * A.le_variance(p, n) / (t**2 * n)))
        return (8 + 4 * math.ceil((b - 8) / 4)) * A.le_batch_seconds(p, n)

    grid = np.unique(np.geomspace(32_000, LIMITS["local_estimation"] // 8, 64).astype(int))  # from the 2nd size
    best = {f: min(cost(n, f) for n in grid) for f in A.NEED_FACTORS}
    regret = {int(n): max(cost(n, f) / best[f] for f in A.NEED_FACTORS) for n in grid}
    assert regret[n_b] <= min(regret.values()) * (1 + 1e-9)
    assert pred.seconds == pytest.approx(0.2 + cost(n_b, A.PREDICT_FACTOR), rel=1e-9)
    # never below the second size's time plus the photons' tracing (timing noise at the two sizes)
    noisy = _le(t_a=0.05, t_b=0.04)
    assert A.le_batch_seconds(noisy, 132_000) == pytest.approx(0.04 + 5e-6 * 100_000)
    assert A.le_batch_seconds(noisy, 8000) == pytest.approx(0.05)


def test_le_plan_keeps_the_second_pilot_size_where_its_done_batches_make_it_the_least_regret():
    """The second pilot size is one more candidate of `predict`'s least-regret layout, with the
    batches it has done saved at every need factor (checked against a plain loop)."""
    p = dataclasses.replace(_le(v=2.0, fixed=0.0), batch_photons=(2000, 32_000), batch_seconds=(0.02, 0.32))
    t, lim = 0.005, LIMITS["local_estimation"]

    def cost(n, f, saved=0):
        b = max(8, math.ceil(f * A.le_variance(p, n) / (t**2 * n)))
        return (8 + 4 * math.ceil((b - 8) / 4) - saved) * A.le_batch_seconds(p, n)

    for done in (2, 7):
        plan = A.le_plan(p, t, lim, 32_000, done)
        grid = [(int(n), 0) for n in np.unique(np.geomspace(32_000, lim // 8, 64).astype(int))] + [(32_000, done)]
        best = {f: min(cost(n, f, d) for n, d in grid) for f in A.NEED_FACTORS}
        regret = {(n, d): max(cost(n, f, d) / best[f] for f in A.NEED_FACTORS) for n, d in grid}
        pick = min(regret, key=regret.get)
        n_b = plan.photons_limit // plan.extra["batches"]
        assert (n_b, done if plan.extra.get("reuse") else 0) == pick
        assert plan.seconds == pytest.approx(cost(*pick[:1], A.PREDICT_FACTOR, pick[1]))
    assert A.le_plan(p, t, lim, 32_000, 7).extra.get("reuse")  # 7 of 8 batches done: kept
    assert A.le_plan(p, t, lim, 32_000, 0) == A.predict(p, t, lim)


def test_noisy_worst_variance_is_the_stopping_rules_median_maximum():
    """P equal values v with d degrees of freedom: the largest of P estimates v chi2_d / d has the
    median x with F(x d)^P = 1/2 (F the chi2_d CDF). The function's median of 33 draws lies between
    the maximum's quartiles unless it is off (probability ~1e-3 for an honest sampler)."""
    from scipy.stats import chi2

    for points, d in ((21, 7), (1600, 7), (5000, 70)):
        got = A.noisy_worst_variance(np.full(points, 3.0), d, seed=1)
        q = {p: 3.0 * chi2.ppf(p ** (1.0 / points), d) / d for p in (0.25, 0.75)}
        assert q[0.25] <= got <= q[0.75], (points, d, got, q)
    # a pilot's single extreme value is clipped at the WORST_QUANTILE (mostly its own noise)
    v = np.ones(1000)
    v[7] = 1e3
    assert A.noisy_worst_variance(v, 7, 1) < 10.0


def test_pm_plan_counts_the_pppm_passes_after_the_first():
    """After pass 1 (m photons, every point at 1 % relative SE: v = 1e-4 m): the first P with
    v / (m P^2) sum_p 1 / s_p^2 <= t^2, and P - 1 more passes, each as long as the first."""
    m, e = 10_000, np.full(50, 100.0)
    info = {"passes": 1, "photons_per_pass": m, "max_passes": 1000, "setup_s": 0.1, "passes_s": 2.0,
            "illuminance_lux": e, "standard_error_lux": 0.01 * e, "surface_means_lux": {}}  # fmt: skip
    pred = A.pm_plan(info, 0.003, 10**9, seed=0)
    P = pred.photons_needed // m
    s2 = np.concatenate([[1.0], np.cumprod((np.arange(1, P) + 0.7) / (np.arange(1, P) + 1.0))])
    v = 1e-4 * m
    assert v / m * np.sum(1.0 / s2) / P**2 <= 0.003**2 < v / m * np.sum(1.0 / s2[:-1]) / (P - 1) ** 2
    assert pred.seconds == pytest.approx(2.0 * (P - 1)) and pred.reaches_target
    # a photon limit too small for the target: it says so
    assert not A.pm_plan(info, 0.003, 3 * m, seed=0).reaches_target


def test_photon_map_goes_on_only_when_predicted_faster_by_the_margin():
    le = A.Prediction("local_estimation", 10**6, 10**6, 10.0, 0.005, True)

    def pm(sec, reaches=True, err=0.005):
        return A.Prediction("photon_map", 10**6, 10**6, sec, err, reaches)

    assert A._pm_wins(le, pm(10.0 / 1.2), 0.005)
    assert not A._pm_wins(le, pm(10.0 / 1.05), 0.005)  # within TIE_MARGIN: local estimation kept
    assert not A._pm_wins(le, pm(1.0, reaches=False), 0.005)  # only local estimation reaches it
    assert A._pm_wins(dataclasses.replace(le, reaches_target=False), pm(50.0), 0.005)
    # neither within the photon limit: the lower predicted error at it, by the margin
    short = dataclasses.replace(le, reaches_target=False, extra={"error_at_limit": 0.008})
    assert A._pm_wins(short, pm(50.0, reaches=False, err=0.007), 0.005)
    assert not A._pm_wins(short, pm(1.0, reaches=False, err=0.0075), 0.005)
    # no target: accuracy per second at the budget
    assert A._pm_wins(le, pm(10.0, err=0.004), None) and not A._pm_wins(le, pm(10.0, err=0.0049), None)


def test_le_variance_follows_the_measured_ratio_between_the_two_batch_sizes():
    p = dataclasses.replace(_le(v=2.0), variance_ratio=0.5)
    assert A.le_variance(p, 2000) == pytest.approx(2.0)
    assert A.le_variance(p, 8000) == pytest.approx(2.0 * 0.5 ** math.log(4, 16))
    assert A.le_variance(p, 32_000) == pytest.approx(1.0)
    assert A.le_variance(p, 1e7) == pytest.approx(1.0)  # held beyond, not extrapolated
    # the need follows the variance at the batch size chosen
    p20 = dataclasses.replace(_le(v=40.0), variance_ratio=0.5)
    pred = A.predict(p20, 0.005, LIMITS["local_estimation"])
    n_b = pred.photons_limit // pred.extra["batches"]
    assert pred.relative_error == pytest.approx(math.sqrt(A.le_variance(p20, n_b) / pred.photons_needed), rel=1e-12)
    assert pred.relative_error <= 0.005


def test_le_photon_limit_caps_the_batches():
    pred = A.predict(_le(v=2.0), 0.005, 50_000)
    assert pred.photons_limit <= 50_000 and not pred.reaches_target


def test_pm_prediction_follows_the_pppm_radius_law():
    """One pass where it fits; else passes of the pass size: the first P with
    v / (m P^2) sum_p 1 / s_p^2 <= t^2, the radius factors s_p^2 = prod (i + 0.7) / (i + 1)."""
    one = A.predict(_pm(v=4.0), 0.01, LIMITS["photon_map"])
    assert one.photons_needed == pytest.approx(4.0 / 0.01**2, abs=A.PM_BATCHES)
    assert one.extra["photons_per_pass"] == one.photons_needed and one.extra["min_passes"] == 1
    many = A.predict(_pm(v=400.0, pass_photons=100_000), 0.01, LIMITS["photon_map"])
    m = many.extra["photons_per_pass"]
    assert m == 100_000
    passes = many.photons_needed // m
    s2 = np.concatenate([[1.0], np.cumprod((np.arange(1, passes) + 0.7) / (np.arange(1, passes) + 1.0))])
    err = math.sqrt(400.0 / m * np.sum(1.0 / s2) / passes**2)
    err_before = math.sqrt(400.0 / m * np.sum(1.0 / s2[:-1]) / (passes - 1) ** 2)
    assert err <= 0.01 < err_before
    assert many.relative_error == pytest.approx(err, rel=1e-12)
    assert many.photons_limit >= many.photons_needed + 2 * m


def test_api_knows_the_method_and_its_photon_range():
    assert "automatic" in METHODS
    assert check_photon_count("automatic", 2e8) == 200_000_000  # the photon map's range is the wider
    with pytest.raises(SceneError, match="automatic"):
        check_photon_count("automatic", 5_000)
    with pytest.raises(SceneError, match="do not apply to the automatic method"):
        calculate(sobolev_planes(radii_m=RADII), CalculationSettings(method="automatic", extra={"batches": 8}))


@pytest.fixture(scope="module")
def auto_runs():
    scene = sobolev_planes(radii_m=RADII)
    s = CalculationSettings(method="automatic", photons=4_000_000, target_relative_error=0.01, seed=3)
    return scene, calculate(scene, s), calculate(scene, s)


def test_automatic_picks_runs_and_says_why(auto_runs):
    _, r, _ = auto_runs
    info = r.stats["automatic"]
    assert r.method == info["chosen"] and r.method in ("local_estimation", "photon_map")
    assert A._NAME[info["chosen"]] in info["reason"]
    le = info["pilots"]["local_estimation"]
    n0 = A.pilot_photons(4_000_000)
    second = A.SECOND_BATCHES * A.SECOND_SIZE * (n0 // A.PILOT_BATCHES)
    assert le["photons"] == n0 + second and le["variance_per_photon"] > 0.0
    assert set(info["predictions"]) <= {"local_estimation", "photon_map"}
    assert info["predictions"][r.method]["photons_needed"] > 0
    assert r.seed == 3 and r.seconds >= info["final_seconds"]


def test_automatic_meets_the_target_and_the_exact_answer(auto_runs):
    """The target: every point's reported SE <= 1 % (the photon budget allows it); the answer:
    within 4 SE of Sobolev's exact solution at every point (local estimation is unbiased; the photon
    map's kernel bias on these flat planes is far below its SE at this error)."""
    _, r, _ = auto_runs
    assert r.stop_reason == "target error reached"
    assert np.all(r.standard_error_lux <= 0.01 * r.illuminance_lux)
    exact = sobolev.total_lux(RADII, 1, 0.9, 0.9, 0.5, 0.5, 1.0)
    z = (r.illuminance_lux - exact) / r.standard_error_lux
    assert np.all(np.abs(z) < 4.0), z


def test_automatic_is_deterministic_for_a_seed(auto_runs):
    """Same seed: the same pilots' photons, so the same variances; the method and the batch
    layout also depend on measured times (the pilots time the machine), so two runs may lay out
    their batches differently; where they chose the same, the results are identical."""
    scene, a, b = auto_runs
    assert a.method == b.method == "local_estimation"  # on Sobolev the photon map is not tried
    for m in a.stats["automatic"]["pilots"]:
        assert (a.stats["automatic"]["pilots"][m]["variance_per_photon"]
                == b.stats["automatic"]["pilots"][m]["variance_per_photon"])  # fmt: skip
    layout = [r.stats["automatic"]["predictions"]["local_estimation"]["photons_limit"] for r in (a, b)]
    if layout[0] == layout[1]:
        assert a.photons == b.photons
        np.testing.assert_array_equal(a.illuminance_lux, b.illuminance_lux)
        np.testing.assert_array_equal(a.standard_error_lux, b.standard_error_lux)


def test_automatic_says_when_the_photon_limit_stops_it_short_of_the_target():
    """A target the settings' photons cannot reach: the run stops at that limit, and its warning
    names the limit and, where the chosen method's need was predicted, that need."""
    scene = sobolev_planes(radii_m=RADII[::5])
    for photons, target in ((200_000, 5e-4), (1_000_000, 2e-4)):
        s = CalculationSettings(method="automatic", photons=photons, target_relative_error=target, seed=1)
        r = calculate(scene, s)
        assert r.stop_reason != "target error reached" and r.photons <= photons
        (w,) = [w for w in r.stats["warnings"] if w.startswith("automatic:")]
        assert f"(the photon limit, {photons:,}) before its standard error reached {100 * target:.3g} %" in w, w
        pred = r.stats["automatic"]["predictions"].get(r.method)
        if pred is not None:
            assert not pred["reaches_target"] and "predicted not to reach it within the photon limit" in w, w
        preds = r.stats["automatic"]["predictions"]
        if len(preds) == 2 and not any(p["reaches_target"] for p in preds.values()):
            assert r.stats["automatic"]["reason"].startswith("neither is predicted to reach"), r.stats["automatic"]
    # the photon map not tried: local estimation alone, its need beyond the limit said as such
    lim = A._le_layout(_le(v=2.0), 1e-4, 300_000)
    assert not lim.reaches_target
    assert A._reason("local_estimation", lim, None, 1e-4).endswith("more than the photon limit: it runs to the limit")


def test_photon_map_first_pass_is_not_begun_when_its_least_cost_is_past_its_budget(monkeypatch):
    """Once final gathering is set up, the first pass's least cost (`pm_first_pass_s`, from its
    sites) decides: past the pilot's budget the pass is not begun and the reason says so; within
    it the pass runs as the photon map's pilot. (The early check on the pass's photons alone is
    lifted here: on Sobolev's planes it keeps the photon map from being tried at all.)"""
    scene = sobolev_planes(radii_m=RADII[::4])
    s = CalculationSettings(method="automatic", photons=2_000_000, target_relative_error=0.05, seed=1)
    monkeypatch.setattr(A, "PM_PILOT_SHARE", 1e6)
    seen = []

    def least(pilot, photons_per_pass, sites, directions, cost):
        seen.append((photons_per_pass, sites, directions))
        return cost

    monkeypatch.setattr(A, "pm_first_pass_s", lambda *a: least(*a, math.inf))
    r = calculate(scene, s)
    info = r.stats["automatic"]
    (m, sites, directions), = seen
    assert r.method == "local_estimation" and "first pass was not begun" in info["reason"], info["reason"]
    assert f"{sites:,} sites" in info["reason"] and info["pilots"]["photon_map"]["sites"] == sites > 0
    assert "first_pass_s" not in info["pilots"]["photon_map"] and "photon_map" not in info["predictions"]
    seen.clear()
    extended = []
    real_extend = A._Budgeted.extend
    monkeypatch.setattr(A._Budgeted, "extend", lambda self, t: extended.append(t - time.perf_counter()) or real_extend(self, t))
    monkeypatch.setattr(A, "pm_first_pass_s", lambda *a: least(*a, 0.25))
    r = calculate(scene, s)
    info = r.stats["automatic"]
    # begun: it ended the run (its first pass met 5 %) or was decided on after it
    assert len(seen) == 1 and "not begun" not in info["reason"]
    assert r.method == "photon_map" or info["pilots"]["photon_map"]["first_pass_s"] > 0.0
    # and given PM_OVERRUN x its least cost before a stop
    (ahead,) = extended
    assert 0.0 < ahead <= A.PM_OVERRUN * 0.25 and ahead > A.PM_OVERRUN * 0.25 - 0.1


def test_pm_first_pass_least_cost_adds_the_sites_rays_and_queries():
    """Tracing and the kd-tree, plus per site a gather ray and the tangent probes at the tracer's
    cost per ray (its cost per photon over the rays a photon casts: 1 + hits a photon), and a
    k-nearest query."""
    p = dataclasses.replace(_le(trace=3e-6), per_pass_s=0.4, pass_photons=A.PM_HITS_PER_PASS // 2, per_site_s=7e-6)
    base = A.pm_first_pass_s(p, 1_000_000, 0, 16)
    assert base == pytest.approx(3.0 + 0.4, rel=1e-12)
    assert A.pm_first_pass_s(p, 1_000_000, 100_000, 16) - base == pytest.approx(1e5 * (17 * 1e-6 + 7e-6), rel=1e-12)
