"""Photon emission with quasi-random rows: one inversion per shared distribution gives what a
call per luminaire gave (`photon_tracer._emit`, `_inverted_rows`).

A floor's hundred copies of one table used to cost a Python call per luminaire and piece of
photons (half of a trace under the GIL); the directions, pdfs and intensities are functions of
each row alone, so grouping the rows by distribution must not change a bit. The reference is the
per-luminaire loop it replaced, on luminaires that share a table, share an analytic
distribution, have one of their own, and one that can only sample (its rng draws keep their
order).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from solver import photon_tracer as PT
from solver.luminaire_check import MountedDistribution
from solver.photometry import Isotropic, Lambertian, read_photometry
from solver.scene import Luminaire

DATA = Path(__file__).resolve().parents[1] / "data" / "photometry"


def _reference(luminaires, counts, totals, rng, k):
    """The per-luminaire emission (the loop before the grouping)."""
    rows_all = PT.sobol_rows(rng, int(np.sum(counts)), 5 + 3 * k)
    first = np.concatenate([[0], np.cumsum(counts)])
    out = [[], [], [], []]
    for i, (lum, n, total) in enumerate(zip(luminaires, counts, totals, strict=True)):
        if n == 0:
            continue
        rows = rows_all[first[i] : first[i] + n]
        inversion = getattr(lum.distribution, "directions_from_uniforms", None)
        d_local, pdf = inversion(rows[:, :2]) if inversion is not None else lum.distribution.sample_directions(rng, int(n))
        intensity = lum.distribution.intensity_cd(d_local)
        with np.errstate(divide="ignore", invalid="ignore"):
            w = np.where(pdf > 0.0, lum.scale * intensity / pdf, 0.0) / total
        out[0].append(lum.position_m + lum.emission_shift_m + lum.opening_offsets(rows[:, 2:5]) @ lum.rotation.T)
        out[1].append(lum.to_world(d_local))
        out[2].append(w)
        out[3].append(rows[:, 5:])
    return tuple(np.concatenate(a) for a in out)


def _luminaires():
    table = read_photometry(DATA / "batwing_2002.ies").distribution
    iso, lam = Isotropic(1000.0), Lambertian(800.0)
    rot = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    base = Luminaire("L0", np.array([1.0, 2.0, 3.0]), table)
    lums = [
        base,
        dataclasses.replace(base, name="L1", position_m=np.array([4.0, 2.0, 3.0]), rotation=rot, scale=0.5),
        dataclasses.replace(base, name="L2", distribution=iso, opening_m=np.array([0.3, 0.2, 0.0])),
        dataclasses.replace(base, name="L3", position_m=np.array([7.0, 1.0, 2.9]), distribution=lam),
        dataclasses.replace(base, name="L4", distribution=MountedDistribution(iso, np.array([0.0, 0.0, -1.0]), 0.5, 0.5 * iso.flux_lm)),
        dataclasses.replace(base, name="L5", position_m=np.array([9.0, 9.0, 3.0]), distribution=table),
        dataclasses.replace(base, name="L6", distribution=iso, position_m=np.array([0.0, 5.0, 2.0])),
    ]
    return lums


@pytest.mark.parametrize("seed", [0, 5])
def test_grouped_emission_is_the_per_luminaire_emission_bit_for_bit(seed):
    lums = _luminaires()
    counts = np.array([700, 513, 0, 301, 257, 640, 128])
    totals = 8 * np.maximum(counts, 1)
    got = PT._emit(lums, counts, totals, np.random.default_rng(seed), 8)
    want = _reference(lums, counts, totals, np.random.default_rng(seed), 8)
    for g, w in zip(got, want, strict=True):
        np.testing.assert_array_equal(g, w)
