"""TabulatedDistribution: interpolation, exact flux, exact sampling, serialisation (type C and B)."""

from __future__ import annotations

import numpy as np
import pytest

from solver.photometry import (
    Cone,
    Distribution,
    Isotropic,
    Lambertian,
    PhotometryError,
    TabulatedDistribution,
    angles_to_directions,
    directions_to_angles,
    distribution_from_arrays,
)
from solver.scene import Luminaire


def _random_table(rng, c, g, lo=10.0, hi=1000.0):
    return rng.uniform(lo, hi, size=(len(c), len(g)))


def _cellwise_integral(func, plane_nodes, polar_nodes, direction):
    """Integral of func(direction) over the sphere, cell by cell of a (plane, polar) grid.

    Inside each cell the interpolant is bilinear, so Gauss-Legendre (4 points in the plane
    angle, 12 in the polar angle, where sin(polar) is smooth) is exact to rounding: an
    independent check of `flux_lm`, through `intensity_cd` only.
    """
    xp, wp = np.polynomial.legendre.leggauss(4)
    xt, wt = np.polynomial.legendre.leggauss(12)
    p_edges = np.unique(np.concatenate([plane_nodes, [plane_nodes[0] + 360.0]]))
    t_edges = np.unique(np.concatenate([[0.0, 180.0], polar_nodes]))
    pa, pb = p_edges[:-1, None], p_edges[1:, None]
    ta, tb = t_edges[:-1, None], t_edges[1:, None]
    p = (pa + (pb - pa) * (xp + 1) / 2).ravel()
    t = (ta + (tb - ta) * (xt + 1) / 2).ravel()
    w_p = ((pb - pa) / 2 * wp).ravel()
    w_t = ((tb - ta) / 2 * wt).ravel() * np.sin(np.radians(t))
    P, T = np.meshgrid(p, t, indexing="ij")
    vals = func(direction(P.ravel(), T.ravel())).reshape(P.shape)
    return float(np.radians(1.0) ** 2 * w_p @ vals @ w_t)


def _c_integral(func, t):
    return _cellwise_integral(func, t.c_deg, t.gamma_deg, angles_to_directions)


def _b_integral(func, t):
    # the type B web is a C-like grid of plane angle V and polar angle 90 - H about local -Y
    return _cellwise_integral(func, t.v_deg, 90.0 - t.h_deg, lambda v, th: _b_dir(90.0 - th, v))


@pytest.fixture
def asym_table():
    rng = np.random.default_rng(7)
    c = np.array([0.0, 20.0, 45.0, 90.0, 150.0, 200.0, 270.0, 330.0])
    g = np.array([0.0, 10.0, 25.0, 45.0, 70.0, 90.0, 120.0, 180.0])
    return TabulatedDistribution(c, g, _random_table(rng, c, g))


def test_is_a_distribution(asym_table):
    assert isinstance(asym_table, Distribution)
    lum = Luminaire("t", np.zeros(3), asym_table)
    assert lum.flux_lm == pytest.approx(asym_table.flux_lm)


def test_constant_table_flux_is_exact():
    t = TabulatedDistribution([0.0], [0.0, 33.0, 90.0, 180.0], np.full((1, 4), 250.0))
    assert t.flux_lm == pytest.approx(4.0 * np.pi * 250.0, rel=1e-13)


def test_linear_in_gamma_zone_flux_is_exact():
    # I = gamma (radians) on [0, 90]: integral 2 pi int_0^{pi/2} g sin g dg = 2 pi
    g = np.array([0.0, 90.0])
    t = TabulatedDistribution([0.0], g, np.radians(g)[None, :])
    assert t.flux_lm == pytest.approx(2.0 * np.pi, rel=1e-13)


def test_flux_is_the_integral_of_the_interpolant(asym_table):
    assert asym_table.flux_lm == pytest.approx(_c_integral(asym_table.intensity_cd, asym_table), rel=1e-12)


def test_nodes_are_reproduced_and_interpolation_is_bilinear(asym_table):
    t = asym_table
    C, G = np.meshgrid(t.c_deg, t.gamma_deg[1:-1], indexing="ij")  # poles are averaged
    I = t.intensity_cd(angles_to_directions(C.ravel(), G.ravel()))
    np.testing.assert_allclose(I, t.candela_cd[:, 1:-1].ravel(), rtol=1e-12)
    # middle of a cell: the mean of its four corners
    i, j = 2, 3
    c_mid = 0.5 * (t.c_deg[i] + t.c_deg[i + 1])
    g_mid = 0.5 * (t.gamma_deg[j] + t.gamma_deg[j + 1])
    want = t.candela_cd[i : i + 2, j : j + 2].mean()
    assert t.intensity_cd(angles_to_directions([c_mid], [g_mid]))[0] == pytest.approx(want, rel=1e-12)


def test_continuous_across_c_360(asym_table):
    t = asym_table
    g = np.array([30.0, 60.0, 100.0])
    below = t.intensity_cd(angles_to_directions(np.full(3, 360.0 - 1e-9), g))
    above = t.intensity_cd(angles_to_directions(np.full(3, 1e-9), g))
    np.testing.assert_allclose(below, above, rtol=1e-9)
    # between the last plane (330) and 360 the interpolation runs towards the C0 plane
    half = t.intensity_cd(angles_to_directions([345.0], [45.0]))[0]
    assert half == pytest.approx(0.5 * (t.candela_cd[-1, 3] + t.candela_cd[0, 3]), rel=1e-12)


def test_poles_are_single_valued():
    rng = np.random.default_rng(3)
    c = np.array([0.0, 60.0, 90.0, 200.0])
    g = np.array([0.0, 30.0, 180.0])
    vals = _random_table(rng, c, g)
    t = TabulatedDistribution(c, g, vals)
    for j in (0, 2):
        # trapezoid mean over the circle: the mean of the piecewise-linear function of C
        ext = np.append(vals[:, j], vals[0, j])
        dc = np.diff(np.append(c, 360.0))
        mean = np.sum(dc * (ext[:-1] + ext[1:]) / 2.0) / 360.0
        np.testing.assert_allclose(t.candela_cd[:, j], mean, rtol=1e-12)
    near = t.intensity_cd(angles_to_directions(np.linspace(0, 359, 7), np.full(7, 1e-7)))
    np.testing.assert_allclose(near, near[0], rtol=1e-6)
    assert t.intensity_cd(np.array([[0.0, 0.0, -1.0]]))[0] == pytest.approx(t.candela_cd[0, 0])
    assert t.intensity_cd(np.array([[0.0, 0.0, 1.0]]))[0] == pytest.approx(t.candela_cd[0, 2])


def test_zero_outside_the_measured_gamma_range():
    down = TabulatedDistribution([0.0], [0.0, 45.0, 90.0], [[100.0, 80.0, 40.0]])
    g = np.array([89.999, 90.0, 90.0 + 1e-9, 95.0, 180.0])
    I = down.intensity_cd(angles_to_directions(np.zeros(5), g))
    assert I[0] > 39.0 and I[1] == pytest.approx(40.0)
    assert np.all(I[2:] == 0.0)
    up = TabulatedDistribution([0.0], [90.0, 135.0, 180.0], [[40.0, 80.0, 100.0]])
    I = up.intensity_cd(angles_to_directions(np.zeros(4), [0.0, 45.0, 90.0 - 1e-9, 90.0]))
    assert np.all(I[:3] == 0.0) and I[3] == pytest.approx(40.0)
    assert up.flux_lm == pytest.approx(_c_integral(up.intensity_cd, up), rel=1e-12)


def test_brighter_at_c90_peaks_towards_local_plus_y():
    c = np.arange(0.0, 360.0, 30.0)
    g = np.arange(0.0, 181.0, 10.0)
    C, G = np.meshgrid(c, g, indexing="ij")
    vals = 100.0 + 900.0 * np.exp(-(((G - 60.0) / 15.0) ** 2)) * (1.0 + np.sin(np.radians(C))) / 2.0
    t = TabulatedDistribution(c, g, vals)
    rng = np.random.default_rng(1)
    d = rng.normal(size=(20000, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    peak = d[np.argmax(t.intensity_cd(d))]
    assert peak[1] > 0.8 and abs(peak[0]) < 0.2  # +Y, about 60 deg from the nadir
    assert np.degrees(np.arccos(-peak[2])) == pytest.approx(60.0, abs=3.0)


# -- sampling -----------------------------------------------------------------------------------


def _cell_index(t, d):
    c, g = directions_to_angles(d)
    i = np.clip(np.searchsorted(np.append(t.c_deg, 360.0), c, side="right") - 1, 0, t.c_deg.size - 1)
    j = np.clip(np.searchsorted(t.gamma_deg, g, side="right") - 1, 0, t.gamma_deg.size - 2)
    return i * (t.gamma_deg.size - 1) + j


def _chi2_bound(df):
    # chi-square with df degrees of freedom: mean df, sd sqrt(2 df); 6 sd is never reached by chance
    return df + 6.0 * np.sqrt(2.0 * df)


def test_sampling_follows_the_cell_fluxes(asym_table):
    t = asym_table
    n = 400_000
    d, pdf = t.sample_directions(np.random.default_rng(11), n)
    np.testing.assert_allclose(np.linalg.norm(d, axis=1), 1.0, atol=1e-12)
    np.testing.assert_allclose(pdf, t.intensity_cd(d) / t.flux_lm, rtol=1e-10)
    counts = np.bincount(_cell_index(t, d), minlength=t._cell_flux.size)
    expected = n * t._cell_flux.ravel() / t.flux_lm
    x2 = np.sum((counts - expected) ** 2 / expected)
    assert x2 < _chi2_bound(expected.size - 1)
    # and no bin is off by more than 5 Poisson standard errors
    assert np.all(np.abs(counts - expected) < 5.0 * np.sqrt(expected) + 1.0)


def test_sampling_is_exact_inside_a_cell():
    # one steep cell: intensity 1 .. 50 across C and 5 .. 200 across gamma
    c = np.array([0.0, 180.0])
    g = np.array([20.0, 80.0])
    t = TabulatedDistribution(c, g, [[1.0, 200.0], [50.0, 5.0]])
    n = 300_000
    d, _ = t.sample_directions(np.random.default_rng(5), n)
    cc, gg = directions_to_angles(d)
    # the sample lies in the two cells C in [0, 180) and [180, 360)
    assert np.all((gg >= 20.0 - 1e-9) & (gg <= 80.0 + 1e-9))
    edges_c = np.linspace(0.0, 360.0, 9)
    edges_mu = np.cos(np.radians(np.linspace(20.0, 80.0, 7)))[::-1]
    counts, _, _ = np.histogram2d(cc, np.cos(np.radians(gg)), bins=[edges_c, edges_mu])
    # expected probability of each sub-bin: fine midpoint quadrature of I over its solid angle
    m = 64
    expected = np.empty_like(counts)
    for a in range(8):
        for b in range(6):
            cs = edges_c[a] + (np.arange(m) + 0.5) / m * (edges_c[a + 1] - edges_c[a])
            mus = edges_mu[b] + (np.arange(m) + 0.5) / m * (edges_mu[b + 1] - edges_mu[b])
            C, MU = np.meshgrid(cs, mus, indexing="ij")
            I = t.intensity_cd(angles_to_directions(C.ravel(), np.degrees(np.arccos(MU.ravel()))))
            omega = np.radians(edges_c[a + 1] - edges_c[a]) * (edges_mu[b + 1] - edges_mu[b])
            expected[a, b] = I.mean() * omega
    expected *= n / t.flux_lm
    assert expected.sum() == pytest.approx(n, rel=1e-4)
    x2 = np.sum((counts - expected) ** 2 / expected)
    assert x2 < _chi2_bound(expected.size - 1)


def test_sampling_is_deterministic_and_pdf_integrates_to_one(asym_table):
    t = asym_table
    a, pa = t.sample_directions(np.random.default_rng(42), 1000)
    b, pb = t.sample_directions(np.random.default_rng(42), 1000)
    np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(pa, pb)
    assert _c_integral(t.pdf_per_sr, t) == pytest.approx(1.0, rel=1e-12)
    assert t.sample_directions(np.random.default_rng(0), 0)[0].shape == (0, 3)


# -- type B -------------------------------------------------------------------------------------


def _b_dir(h, v):
    h, v = np.radians(h), np.radians(v)
    return np.stack([np.cos(h) * np.sin(v), -np.sin(h), -np.cos(h) * np.cos(v)], axis=-1)


@pytest.fixture
def b_table():
    rng = np.random.default_rng(9)
    h = np.array([-90.0, -40.0, -10.0, 0.0, 15.0, 50.0, 90.0])
    v = np.array([-90.0, -30.0, 0.0, 20.0, 45.0, 90.0])
    return TabulatedDistribution.type_b(h, v, rng.uniform(5.0, 500.0, (h.size, v.size)))


def test_type_b_nodes_and_axes(b_table):
    t = b_table
    H, V = np.meshgrid(t.h_deg[1:-1], t.v_deg, indexing="ij")  # H = +-90 are the poles (+-Y)
    I = t.intensity_cd(_b_dir(H.ravel(), V.ravel()))
    np.testing.assert_allclose(I, t.candela_cd[1:-1].ravel(), rtol=1e-12)
    # H = V = 0 is the nadir; V = 90 at H = 0 is local +X (C0); H = 90 is local -Y (the polar axis)
    i0, j0 = list(t.h_deg).index(0.0), list(t.v_deg).index(0.0)
    assert t.intensity_cd(np.array([[0.0, 0.0, -1.0]]))[0] == pytest.approx(t.candela_cd[i0, j0])
    assert t.intensity_cd(np.array([[1.0, 0.0, 0.0]]))[0] == pytest.approx(t.candela_cd[i0, -1])
    np.testing.assert_allclose(t.candela_cd[-1], t.candela_cd[-1, 0])  # the -Y pole row is single-valued
    assert t.intensity_cd(np.array([[0.0, -1.0, 0.0]]))[0] == pytest.approx(t.candela_cd[-1, 0])
    assert t.intensity_cd(np.array([[0.0, 1.0, 0.0]]))[0] == pytest.approx(t.candela_cd[0, 0])
    # nothing above the horizon: V is bounded to [-90, 90]
    assert np.all(t.intensity_cd(np.array([[0.0, 0.0, 1.0], [0.3, 0.2, 0.5]])) == 0.0)


def test_type_b_flux_and_sampling(b_table):
    t = b_table
    assert t.flux_lm == pytest.approx(_b_integral(t.intensity_cd, t), rel=1e-12)
    d, pdf = t.sample_directions(np.random.default_rng(2), 200_000)
    assert np.all(d[:, 2] <= 1e-12)
    np.testing.assert_allclose(pdf, t.intensity_cd(d) / t.flux_lm, rtol=1e-10)
    # binned in the table's own cells (V, 90 - H): expected = cell flux / total
    h = np.degrees(np.arcsin(np.clip(-d[:, 1], -1, 1)))  # sin H = -d_y
    v = np.degrees(np.arctan2(d[:, 0], -d[:, 2]))
    i = np.clip(np.searchsorted(t.v_deg, v, side="right") - 1, 0, t.v_deg.size - 2)
    polar = (90.0 - t.h_deg)[::-1]
    j = np.clip(np.searchsorted(polar, 90.0 - h, side="right") - 1, 0, polar.size - 2)
    counts = np.bincount(i * (polar.size - 1) + j, minlength=t._cell_flux.size)
    expected = d.shape[0] * t._cell_flux.ravel() / t.flux_lm
    assert np.sum((counts - expected) ** 2 / expected) < _chi2_bound(expected.size - 1)


def test_type_b_periodic_in_v():
    h = np.array([-90.0, 0.0, 90.0])
    v = np.array([-180.0, -90.0, 0.0, 90.0, 180.0])
    vals = np.full((3, 5), 10.0)
    t = TabulatedDistribution.type_b(h, v, vals)
    assert t.flux_lm == pytest.approx(4.0 * np.pi * 10.0, rel=1e-12)
    vals[1, -1] = 11.0
    with pytest.raises(PhotometryError, match="V = -180 and V = 180"):
        TabulatedDistribution.type_b(h, v, vals)


# -- serialisation and validation ---------------------------------------------------------------


@pytest.mark.parametrize("which", ["asym_table", "b_table"])
def test_round_trip_through_arrays(which, request, tmp_path):
    t = request.getfixturevalue(which)
    arrays = t.to_arrays()
    assert str(arrays["kind"]) == "table"
    # through an .npz file as the scene package stores it: plain arrays, no pickle
    np.savez(tmp_path / "d.npz", **arrays)
    with np.load(tmp_path / "d.npz", allow_pickle=False) as data:
        u = distribution_from_arrays({k: data[k] for k in data.files})
    rng = np.random.default_rng(0)
    d = rng.normal(size=(2000, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    np.testing.assert_array_equal(t.intensity_cd(d), u.intensity_cd(d))
    assert u.flux_lm == t.flux_lm


@pytest.mark.parametrize(
    "args, message",
    [
        (([0.0, 90.0], [0.0, 90.0], [[1.0, 2.0], [3.0, -1.0]]), "negative"),
        (([0.0, 90.0], [0.0, 90.0], [[1.0, 2.0]]), "shape"),
        (([90.0, 0.0], [0.0, 90.0], np.ones((2, 2))), "strictly increasing"),
        (([0.0, 360.0], [0.0, 90.0], np.ones((2, 2))), r"\[0, 360\)"),
        (([0.0], [0.0, 200.0], np.ones((1, 2))), r"\[0, 180\]"),
        (([0.0], [0.0, 90.0], np.zeros((1, 2))), "no light"),
        (([0.0], [0.0, 90.0], [[1.0, np.nan]]), "NaN"),
        (([0.0], [45.0], [[1.0]]), "at least"),
    ],
)
def test_invalid_tables_are_refused(args, message):
    with pytest.raises(PhotometryError, match=message):
        TabulatedDistribution(*args)


# -- inversion sampling (directions_from_uniforms: the photon tracer's quasi-random emission) -----


def _moments_by_uniforms(t, n, seed):
    """Monte Carlo E[f(d) I(d) / pdf(d)] for f = 1, d_x, d_y, d_z, d_z^2 with uniform u: each
    must equal the integral of f I over the sphere. Returns (means, standard errors)."""
    d, pdf = t.directions_from_uniforms(np.random.default_rng(seed).random((n, 2)))
    assert np.all(pdf > 0.0)
    w = t.intensity_cd(d) / pdf
    f = np.stack([np.ones(n), d[:, 0], d[:, 1], d[:, 2], d[:, 2] ** 2], axis=1) * w[:, None]
    return f.mean(axis=0), f.std(axis=0, ddof=1) / np.sqrt(n), d


@pytest.mark.parametrize("which", ["asym_table", "b_table"])
def test_inversion_sampling_is_unbiased_for_every_moment(which, request):
    t = request.getfixturevalue(which)
    integral = _c_integral if which == "asym_table" else _b_integral
    exact = [integral(lambda d, k=k: t.intensity_cd(d) * (np.ones(len(d)) if k < 0 else d[:, k]), t) for k in (-1, 0, 1, 2)]
    exact.append(integral(lambda d: t.intensity_cd(d) * d[:, 2] ** 2, t))
    mean, se, d = _moments_by_uniforms(t, 400_000, 3)
    np.testing.assert_allclose(np.linalg.norm(d, axis=1), 1.0, atol=1e-12)
    assert np.all(np.abs(mean - np.array(exact)) < 4.5 * se + 1e-9 * t.flux_lm), (mean, exact, se)


def test_inversion_sampling_picks_cells_by_flux_and_is_uniform_inside(asym_table):
    t = asym_table
    n = 200_000
    # a stratified grid of u: each cell gets its flux share to within the grid resolution
    k = int(np.sqrt(n))
    g = (np.arange(k) + 0.5) / k
    u = np.stack(np.meshgrid(g, g, indexing="ij"), axis=-1).reshape(-1, 2)
    d, pdf = t.directions_from_uniforms(u)
    counts = np.bincount(_cell_index(t, d), minlength=t._cell_flux.size)
    expected = u.shape[0] * t._cell_flux.ravel() / t.flux_lm
    assert np.all(np.abs(counts - expected) <= k + 1)  # one grid column of u per cell edge
    # the pdf is the cell's share over its solid angle: integrates to one
    cell = _cell_index(t, d)
    omega = t._omega[cell]
    np.testing.assert_allclose(pdf * omega, t._cell_flux.ravel()[cell] / t.flux_lm, rtol=1e-12)


@pytest.mark.parametrize("dist", [Isotropic(3.0), Lambertian(2.0), Cone(5.0, 35.0)], ids=["iso", "lambert", "cone"])
def test_analytic_inversion_is_exact(dist):
    u = np.random.default_rng(1).random((50_000, 2))
    d, pdf = dist.directions_from_uniforms(u)
    np.testing.assert_allclose(pdf, dist.intensity_cd(d) / dist.flux_lm, rtol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(d, axis=1), 1.0, atol=1e-12)
