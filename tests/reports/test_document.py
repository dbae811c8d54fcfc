"""The report document: frames, grid detection, statistics, isolux levels, the EN 12464-1 check, the schedule."""

import math

import numpy as np
import pytest


@pytest.fixture(scope="module")
def dm(mod):
    return mod("reports.document")


@pytest.fixture(scope="module")
def sch(mod):
    return mod("reports.schedule")


def test_plan_frame_is_world_xy(dm):
    f = dm.plane_frame([[1.0, 2.0, 0.8], [3.0, 4.0, 0.8]], [[0, 0, 1], [0, 0, 1]])
    assert f.kind == "PLAN" and (f.u_label, f.v_label) == ("x (m)", "y (m)")
    np.testing.assert_allclose(f.project([[1.0, 2.0, 0.8]]), [[1.0, 2.0]])
    # a ceiling grid (normals down) is a plan too, seen from above
    assert dm.plane_frame([[0, 0, 3]], [[0, 0, -1]]).kind == "PLAN"


def test_wall_frame_faces_the_normal_side(dm):
    # a wall in the plane y = 0 whose normals point into the room (+y)
    pos = np.array([[x, 0.0, z] for x in (1.0, 2.0, 3.0) for z in (0.5, 1.5)])
    f = dm.plane_frame(pos, np.tile([0.0, 1.0, 0.0], (len(pos), 1)))
    assert f.kind == "PLANE" and f.v_label == "height z (m)"
    # seen from inside the room (looking towards -y) +x is on the viewer's left: u runs along -x
    np.testing.assert_allclose(f.u_axis, [-1.0, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(f.v_axis, [0.0, 0.0, 1.0], atol=1e-12)
    uv = f.project(pos)
    assert uv[:, 0].min() == pytest.approx(0.0) and uv[:, 0].max() == pytest.approx(2.0)
    np.testing.assert_allclose(uv[:, 1], pos[:, 2])  # v is the height
    tilted = dm.plane_frame(pos, np.tile([0.0, 0.6, 0.8], (len(pos), 1)))
    assert tilted.kind == "PLANE" and tilted.v_label == "up the surface (m)"


def test_grid_detection_any_order(dm, docs):
    s = docs.floor_grid(nx=7, ny=5, spacing=(0.5, 0.4), seed=1)
    uv = np.asarray(s["positions_m"])[:, :2]
    g = dm.detect_grid(uv)
    assert (g.nx, g.ny) == (7, 5) and g.uniform
    np.testing.assert_allclose(g.spacing_m, (0.5, 0.4))
    np.testing.assert_allclose(uv[g.index][..., 0], np.broadcast_to(g.xs[:, None], (7, 5)))
    np.testing.assert_allclose(uv[g.index][..., 1], np.broadcast_to(g.ys[None, :], (7, 5)))
    # a missing point, or scattered points: not a grid
    assert dm.detect_grid(uv[1:]) is None
    assert dm.detect_grid(np.random.default_rng(0).random((30, 2))) is None


def test_statistics_and_standard_error(dm, docs):
    s = docs.surface_doc([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]], [[0, 0, 1]] * 4,
                         [100.0, 200.0, 300.0, 0.0], [2.0, 4.0, 3.0, 1.0])
    st = dm.surface_statistics(s)
    assert st["E_avg_lux"] == pytest.approx(150.0) and st["U0"] == 0.0 and st["E_min_over_E_max"] == 0.0
    se = dm.standard_error_statistics(s)
    assert se["mean_lux"] == pytest.approx(2.5) and se["max_lux"] == 4.0
    # relative to each lit point's own value; the point at 0 lx is left out of the percentages
    assert se["mean_percent"] == pytest.approx(100 * (0.02 + 0.02 + 0.01) / 3)
    assert se["max_percent"] == pytest.approx(2.0)
    assert se["at_E_min_lux"] == 1.0
    # without the run's own SE of the mean, its upper bound (the mean of the points' SEs)
    assert se["of_E_avg_lux"] == pytest.approx(2.5) and se["of_E_avg_is_bound"]
    own = dm.standard_error_statistics({**s, "E_avg_standard_error_lux": 0.7})
    assert own["of_E_avg_lux"] == 0.7 and not own["of_E_avg_is_bound"]


@pytest.mark.parametrize(
    ("values", "mode", "expected"),
    [
        ([509.6, 1753.4], "LINEAR", [750.0, 1000.0, 1250.0, 1500.0, 1750.0]),
        ([100.0, 500.0], "LINEAR", [200.0, 300.0, 400.0]),
        ([0.0, 42.0], "LINEAR", [10.0, 20.0, 30.0, 40.0]),
        ([3.0, 700.0], "LOG", [5.0, 10.0, 20.0, 50.0, 100.0, 200.0, 500.0]),
        ([300.0, 300.0], "LINEAR", []),
    ],
)
def test_isolux_levels_are_round_and_inside(dm, values, mode, expected):
    levels = dm.isolux_levels(values, mode)
    assert levels == expected
    assert all(min(values) < v < max(values) for v in levels)


def _check(dm, avg, lo, req_e, req_u0, se_mean=0.0, se_min=0.0, mf=0.8):
    stats = {"E_avg_lux": avg, "E_min_lux": lo, "E_max_lux": 2 * avg, "U0": lo / avg}
    se = {"mean_lux": se_mean, "at_E_min_lux": se_min}
    return dm.en12464_check(stats, se, {"E_m_lux": req_e, "U0": req_u0}, {"max": mf})


def test_en12464_check(dm):
    assert _check(dm, 500.0, 300.0, 500.0, 0.6)["status"] == "PASS"  # equality passes
    c = _check(dm, 520.0, 300.0, 500.0, 0.6)
    assert (c["status"], c["E_avg_ok"], c["U0_ok"]) == ("FAIL", True, False)
    c = _check(dm, 499.9, 400.0, 500.0, None)
    assert (c["status"], c["E_avg_ok"], c["U0_ok"]) == ("FAIL", False, None)
    assert _check(dm, 499.9, 400.0, 0.0, 0.0)["status"] == "NOT STATED"
    # a verdict inside two standard errors is flagged
    assert any("not certain" in n for n in _check(dm, 505.0, 400.0, 500.0, None, se_mean=4.0)["notes"])
    assert not _check(dm, 520.0, 400.0, 500.0, None, se_mean=4.0)["notes"]
    assert any("new-installation" in n for n in _check(dm, 520.0, 400.0, 500.0, None, mf=1.0)["notes"])
    # the run's own SE of E_avg decides when there is one: 505 lx +- 1 lx is a certain pass
    stats = {"E_avg_lux": 505.0, "E_min_lux": 400.0, "E_max_lux": 1010.0, "U0": 400.0 / 505.0}
    se = {"mean_lux": 4.0, "at_E_min_lux": 0.0, "of_E_avg_lux": 1.0}
    assert not dm.en12464_check(stats, se, {"E_m_lux": 500.0, "U0": None}, {"max": 0.8})["notes"]


def test_check_lines_never_contradict_the_verdict(dm, docs):
    s = docs.floor_grid(nx=4, ny=4)
    summary = docs.summary_doc({"desk": s})
    cs = dm.ColourScale(0.0, 1000.0)
    u0 = s["U0"]
    # a requirement a hair above the result: printed with enough decimals to show it is below
    doc = dm.build_document(summary, cs, requirements={"desk": {"E_m_lux": s["E_avg_lux"] + 0.01, "U0": u0 + 1e-4}})
    status, lines = dm.check_lines(doc, "desk")
    assert status == "FAIL"
    e_line, u_line = lines[0], lines[1]
    shown = dm.parse_numbers(e_line)
    assert shown[0] < shown[1] and "NOT met" in e_line
    shown = dm.parse_numbers(u_line.removeprefix("U0"))
    assert shown[0] < shown[1] and "NOT met" in u_line


def test_luminaire_types_from_real_files(sch, mod, docs):
    read = mod("solver.photometry").read_photometry
    root = mod("reports").__file__.rsplit("/reports/", 1)[0]
    ies = read(f"{root}/assets/photometry/paper_room_downlight.ies")
    ldt = read(f"{root}/tests/data/photometry/led_absolute.ldt")
    lums = [
        {"name": "a", "kind": "FILE", "file": ies.path, "format": ies.format, "keywords": ies.keywords,
         "flux_lm": ies.flux_lm, "maintenance_factor": 0.8, "position_m": [0, 0, 3]},
        {"name": "b", "kind": "FILE", "file": ldt.path, "format": ldt.format, "keywords": ldt.keywords,
         "flux_lm": ldt.flux_lm, "maintenance_factor": 0.8, "position_m": [1, 0, 3]},
        {"name": "c", "kind": "POINT", "flux_lm": 1000.0, "maintenance_factor": 1.0, "position_m": [0, 1, 3]},
        {"name": "d", "kind": "SPOT", "spot_angle_deg": 45.0, "flux_lm": 800.0, "maintenance_factor": 1.0,
         "position_m": [0, 2, 3]},
        {"name": "e", "kind": "AREA", "size_m": [0.6, 0.3], "flux_lm": 3000.0, "maintenance_factor": 0.9,
         "position_m": [0, 3, 3]},
    ]
    types_ = [sch.luminaire_type(lum) for lum in lums]
    assert types_[0] == ("PAPER-ROOM-DOWNLIGHT I=I0*cos^5.83(gamma), 1800 lm", "Lucerna reference data")
    assert types_[1] == ("luminaire [LUM-1]", "Lucerna test data")
    assert types_[2:] == [("Isotropic point", ""), ("Spot (45 deg cone)", ""), ("Area (0.60 x 0.30 m)", "")]


def test_schedule_groups_identical_luminaires(sch, docs):
    lums = docs.downlights(nx=3, ny=2, mf=0.8) + docs.downlights(nx=1, ny=1, mf=0.7)
    lums.append({"name": "spot", "kind": "SPOT", "spot_angle_deg": 30.0, "flux_lm": 500.0,
                 "maintenance_factor": 1.0, "position_m": [0, 0, 2]})
    rows = sch.schedule_rows(sch.luminaire_entries(lums))
    assert [(r["type"], r["count"], r["maintenance_factor"]) for r in rows] == [
        ("Downlight DL 20 [DL-20-830]", 6, 0.8), ("Downlight DL 20 [DL-20-830]", 1, 0.7),
        ("Spot (30 deg cone)", 1, 1.0),
    ]
    assert rows[0]["manufacturer"] == "Acme Lighting" and rows[0]["file"] == "dl20.ies"
    assert rows[0]["total_flux_lm"] == 12000.0 and rows[0]["total_maintained_flux_lm"] == pytest.approx(9600.0)
    assert sch.format_cell("maintenance_factor", 0.8) == "0.80"
    assert sch.format_cell("maintenance_factor", 0.875) == "0.875"


def test_document_numbers(dm, docs):
    s = docs.floor_grid(se_rel=0.01)
    summary = docs.summary_doc({"desk": s, "scene": docs.floor_grid(nx=3, ny=3)})
    cs = dm.ColourScale(0.0, 1200.0, "LINEAR", "CIVIDIS")
    doc = dm.build_document(summary, cs, "Office 3", "2025-06-01", docs.downlights(),
                            {"desk": {"E_m_lux": 500.0, "U0": 0.4}})
    d = doc["surfaces"]["desk"]
    for key in ("E_avg_lux", "E_min_lux", "E_max_lux", "U0"):
        assert d[key] == s[key]  # the solver's own float64 statistics, not recomputed from rounded values
    assert d["E_min_over_E_max"] == pytest.approx(s["E_min_lux"] / s["E_max_lux"])
    assert d["grid"] == {"nx": 24, "ny": 16, "spacing_m": [pytest.approx(0.25), pytest.approx(0.3)], "uniform": True}
    assert d["check"]["status"] == ("PASS" if s["E_avg_lux"] >= 500 and s["U0"] >= 0.4 else "FAIL")
    assert doc["surfaces"]["scene"]["check"]["status"] == "NOT STATED"
    assert doc["passed"] is (d["check"]["status"] == "PASS")
    # a surface named like one of the report's own files gets another file name
    assert doc["surfaces"]["scene"]["files"] == {"sheet": "scene_.png", "csv": "scene_.csv"}
    assert (doc["project"], doc["date"], doc["colour_scale"]["colour_map"]) == ("Office 3", "2025-06-01", "CIVIDIS")
    assert doc["luminaires"]["count"] == 6 and doc["luminaires"]["total_flux_lm"] == 12000.0
    assert doc["maintenance_factor"]["text"] == "0.80"
    assert d["luminaires_in_view"] == 6
    assert math.isclose(d["standard_error"]["max_percent"], 1.0, rel_tol=1e-3)
