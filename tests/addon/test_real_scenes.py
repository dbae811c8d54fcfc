"""Issue 12 on the Blender side: unit scale, light power, hidden grids, the scene check, bad transforms, mirrors.

Every reference is exact: the same scene in metres (unit scale), E = I cos / r^2 of an isotropic,
cone or Lambertian source with I from 683 lm/W x power (light power), the photometric file's own
intensities at R^T d with the mirrored frame (mirrors). Values are stored as float32 attributes:
1e-6 relative.
"""

import json
import math

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

K = 683.0  # lm/W
ASYMMETRIC = "street90_1995.ies"  # a point source (no opening) that C -> -C changes


def direct(scene=None):
    scene = scene or bpy.context.scene
    scene.lucerna.method = "DIRECT"
    assert bpy.ops.lucerna.calculate() == {"FINISHED"}


def calc_grid(build, name, xs, ys, z, unit=1.0, down=False):
    """A calculation surface through the points (x, y, z) x unit, normals +Z (or -Z when `down`)."""
    verts = [(x * unit, y * unit, z * unit) for y in ys for x in xs]
    nx = len(xs)
    faces = [
        (j * nx + i, j * nx + i + 1, (j + 1) * nx + i + 1, (j + 1) * nx + i)
        for j in range(len(ys) - 1)
        for i in range(nx - 1)
    ]
    if down:
        faces = [f[::-1] for f in faces]
    ob = build.mesh(name, verts, faces)
    ob.lucerna.calculation_surface = True
    return ob


def power_light(build, kind, name, location, energy, rotation=(0, 0, 0), scale=(1, 1, 1), **data):
    """A light with no photometric file and no entered flux (build.light always enters one)."""
    light = bpy.data.lights.new(name, kind)
    light.energy = energy
    for key, value in data.items():
        setattr(light, key, value)
    ob = bpy.data.objects.new(name, light)
    ob.location, ob.rotation_euler, ob.scale = location, rotation, scale
    return build.link(ob)


def run_info(build):
    return build.module("operators.calculate").LAST_RUN


# -- item 3: unit scale -----------------------------------------------------------------------------


def unit_room(build, unit):
    """The same room, 4 x 4 x 3 m with an occluder and four kinds of light, in Blender units of 1/unit m."""
    u = unit
    bpy.context.scene.unit_settings.system = "METRIC"
    bpy.context.scene.unit_settings.scale_length = 1.0 / u
    grey = build.material("grey", (0.5, 0.5, 0.5))
    room = build.room(size=(4 * u, 4 * u, 3 * u), material=grey)
    build.plane("occluder", size=1.0 * u, location=(2 * u, 2 * u, 2.0 * u), material=grey)
    build.light("POINT", "point", (1 * u, 1 * u, 2.75 * u), flux=1000.0)
    build.light("SPOT", "spot", (3 * u, 1 * u, 2.75 * u), flux=800.0, spot_size=math.radians(60))
    build.light("AREA", "area", (1 * u, 3 * u, 2.875 * u), flux=600.0, shape="RECTANGLE", size=0.5 * u,
                size_y=0.25 * u)
    build.light("POINT", "ies", (3 * u, 3 * u, 2.875 * u), ies=build.IES)
    power_light(build, "AREA", "power area", (2 * u, 3 * u, 2.5 * u), 20.0, size=0.5 * u)  # from its power
    xs = [0.25 + 0.5 * i for i in range(8)]
    return room, calc_grid(build, "grid", xs, xs, 0.75, unit=u)


def test_unit_scale_millimetres_and_metres_give_the_same_lux(build):
    _room, grid = unit_room(build, 1.0)
    direct()
    metres = build.values(grid)
    bpy.ops.wm.read_homefile(use_empty=True)
    _room, grid = unit_room(build, 1000.0)  # the same room modelled in millimetres, Unit Scale 0.001
    direct()
    millimetres = build.values(grid)
    assert metres.min() > 1.0 and metres.max() < 1e4
    np.testing.assert_allclose(millimetres, metres, rtol=1e-6, atol=0)
    run = run_info(build)
    assert run["exported"].unit_scale_m == pytest.approx(0.001)
    assert any("Unit Scale 0.001 applied" in c.message for c in run["checks"])
    # the result JSON is in metres: the batch and report coordinates do not depend on the unit either
    summary = build.module("operators.results").summary_from_run(run["exported"], run["result"])
    pos = np.array(summary["surfaces"]["grid"]["positions_m"])
    assert pos[:, 2] == pytest.approx(np.full(len(pos), 0.75)) and pos[:, 0].max() == pytest.approx(3.75)
    stored = build.module("operators.results").summary_from_attributes(bpy.context)
    np.testing.assert_allclose(stored["surfaces"]["grid"]["positions_m"], pos, atol=1e-6)


def test_unit_system_none_ignores_the_unit_scale_as_blender_does(build):
    build.light("POINT", "lamp", (0, 0, 2), flux=1000.0)
    grid = calc_grid(build, "grid", [0.0, 1.0], [0.0, 1.0], 0.0)
    bpy.context.scene.unit_settings.system = "NONE"
    bpy.context.scene.unit_settings.scale_length = 0.001
    direct()
    assert build.values(grid)[0] == pytest.approx(1000.0 / (4 * math.pi) / 4.0, rel=1e-6)
    assert any(c.severity == "WARNING" and "Unit System None" in c.message for c in run_info(build)["checks"])


# -- item 4: light power ----------------------------------------------------------------------------


@pytest.mark.parametrize("kind", ["POINT", "SPOT", "AREA"])
def test_flux_from_blender_power(build, kind):
    d = 2.0
    extra = {"spot_size": math.radians(60)} if kind == "SPOT" else {"size": 0.2} if kind == "AREA" else {}
    lamp = power_light(build, kind, "lamp", (0, 0, d), 1.0, **extra)
    grid = calc_grid(build, "grid", [0.0, 0.1], [0.0, 0.1], 0.0)
    assert lamp.data.lucerna.flux_source == "POWER"
    direct()
    e1 = build.values(grid)[0]
    # the exact value below the lamp: I / d^2 with I from 683 lm/W x 1 W
    if kind == "AREA":
        # a Lambertian square of side a, radiance L = flux / (pi a^2), on its axis: four corner
        # rectangles, each of configuration factor F(X, Y) (parallel rectangle, corner on the axis)
        a = 0.2
        x = y = a / 2 / d
        f = (x / math.sqrt(1 + x * x) * math.atan(y / math.sqrt(1 + x * x))
             + y / math.sqrt(1 + y * y) * math.atan(x / math.sqrt(1 + y * y))) / (2 * math.pi)
        exact = 4 * math.pi * (K / (math.pi * a * a)) * f
    else:
        exact = K / (4 * math.pi) / d**2  # point; spot: the point light of the same intensity
    assert e1 == pytest.approx(exact, rel=1e-6)
    lamp.data.energy = 100.0
    direct()
    assert build.values(grid)[0] / e1 == pytest.approx(100.0, rel=1e-6)
    src = run_info(build)["exported"].luminaire_sources[0]
    assert src["flux_source"] == "Blender power" and src["lm_per_w"] == K and src["power_w"] == pytest.approx(100.0)
    assert any(c.category == "light" and c.severity == "WARNING" and "Blender power" in c.message
               for c in run_info(build)["checks"])
    # exposure and colour, as Blender renders them: x 2^exposure x luminance of the colour. Blender 4.2's
    # lights have no exposure (measured: bpy 4.2.23 has none, 4.5.17 has it), so there only the colour.
    with_exposure = bpy.app.version >= (4, 5, 0)
    if with_exposure:
        lamp.data.exposure = 1.0
    lamp.data.color = (1.0, 0.0, 0.0)
    direct()
    assert build.values(grid)[0] / e1 == pytest.approx(100.0 * (2.0 if with_exposure else 1.0) * 0.2126, rel=1e-6)


def test_assigning_flux_lm_makes_it_the_flux_used(build):
    lamp = power_light(build, "POINT", "lamp", (0, 0, 2.0), 1.0)
    grid = calc_grid(build, "grid", [0.0, 0.1], [0.0, 0.1], 0.0)
    lamp.data.lucerna.flux_lm = 1000.0  # a script of before: it keeps working
    assert lamp.data.lucerna.flux_source == "ENTERED"
    direct()
    assert build.values(grid)[0] == pytest.approx(1000.0 / (4 * math.pi) / 4.0, rel=1e-6)
    assert run_info(build)["exported"].luminaire_sources[0]["flux_source"] == "entered flux"
    lamp.data.lucerna.flux_source = "POWER"  # back to the power, by the panel's switch
    direct()
    assert build.values(grid)[0] == pytest.approx(K / (4 * math.pi) / 4.0, rel=1e-6)


def test_file_saved_before_flux_source_existed_keeps_its_entered_flux(build):
    lamp = power_light(build, "POINT", "lamp", (0, 0, 2.0), 1.0)
    lamp.data.lucerna["flux_lm"] = 500.0  # stored without the update (as read from an older file)
    props = build.module("properties")
    assert not lamp.data.lucerna.is_property_set("flux_source") and props.flux_is_entered(lamp.data.lucerna)
    fresh = bpy.data.lights.new("fresh", "POINT")
    assert not props.flux_is_entered(fresh.lucerna)


def test_schedule_names_every_flux_source(build, tmp_path):
    power_light(build, "POINT", "power", (1, 1, 2.0), 10.0)
    build.light("POINT", "entered", (2, 1, 2.0), flux=900.0)
    build.light("POINT", "file", (3, 1, 2.0), ies=build.IES)
    calc_grid(build, "grid", [0.0, 4.0], [0.0, 2.0], 0.0)
    direct()
    assert bpy.ops.lucerna.export_report(directory=str(tmp_path), project="P") == {"FINISHED"}
    doc = json.loads((tmp_path / "report.json").read_text())
    rows = {r["flux_source"]: r for r in doc["luminaires"]["schedule"]}
    assert set(rows) == {"Blender power (683 lm/W)", "entered flux", "file"}
    assert rows["Blender power (683 lm/W)"]["flux_per_luminaire_lm"] == pytest.approx(6830.0)
    assert "flux_source" in (tmp_path / "luminaires.csv").read_text().splitlines()[0]


# -- item 5: hidden grids keep their results ---------------------------------------------------------


def results_panel_labels():
    labels = []

    class Layout:
        def __getattr__(self, name):
            if name == "label":
                return lambda text="", **_kw: labels.append(text)
            return lambda *a, **kw: self

    context = type("Ctx", (), {"scene": bpy.context.scene})()
    bpy.types.VIEW3D_PT_lucerna_results.draw(type("PanelStub", (), {"layout": Layout()})(), context)
    return labels


@pytest.mark.parametrize("how", ["eye", "viewport", "render", "excluded"])
def test_a_skipped_grid_keeps_its_results(build, how, tmp_path):
    lamp = build.light("POINT", "lamp", (1, 1, 2.0), flux=1000.0)
    a = calc_grid(build, "A", [0.0, 1.0], [0.0, 1.0], 0.0)
    b = calc_grid(build, "B", [1.5, 2.0], [0.0, 1.0], 0.0)
    direct()
    a_before, b_before = build.values(a), build.values(b)
    info_before = dict(b.data["lucerna_results"])
    if how == "eye":
        b.hide_set(True)
    elif how == "viewport":
        b.hide_viewport = True
    elif how == "render":
        b.hide_render = True
    else:
        coll = bpy.data.collections.new("off")
        bpy.context.scene.collection.children.link(coll)
        coll.objects.link(b)
        bpy.context.scene.collection.objects.unlink(b)
        bpy.context.view_layer.layer_collection.children["off"].exclude = True
    lamp.data.lucerna.flux_lm = 2000.0
    direct()
    np.testing.assert_allclose(build.values(a), 2.0 * a_before, rtol=1e-6)
    np.testing.assert_array_equal(build.values(b), b_before)  # kept, not deleted
    assert dict(b.data["lucerna_results"]) == info_before
    warnings = run_info(build)["warnings"]
    assert any("'B' skipped" in w and "previous results" in w and "kept" in w for w in warnings), warnings
    # the panel says B's results are older
    assert any(f"kept from {info_before['computed']}" in label for label in results_panel_labels())
    # the report is the run's: A, with B's skip in its scene check
    bpy.context.scene.lucerna.report_scene_image = False
    assert bpy.ops.lucerna.export_report(directory=str(tmp_path)) == {"FINISHED"}
    doc = json.loads((tmp_path / "report.json").read_text())
    assert list(doc["surfaces"]) == ["A"]
    assert any(w["name"] == "B" and "kept" in w["message"] for w in doc["warnings"])
    # Clear Results still clears everything
    bpy.ops.lucerna.clear_results()
    assert "illuminance_lux" not in b.data.attributes


# -- item 6: the scene check ------------------------------------------------------------------------


def emission_material(name):
    mat = bpy.data.materials.new(name)
    if bpy.app.version < (5, 0, 0):
        mat.use_nodes = True
    nodes = mat.node_tree.nodes
    nodes.clear()
    emission = nodes.new("ShaderNodeEmission")
    out = nodes.new("ShaderNodeOutputMaterial")
    mat.node_tree.links.new(emission.outputs["Emission"], out.inputs["Surface"])
    return mat


def check_scene_fixture(build):
    grey = build.material("grey", (0.5, 0.5, 0.5))
    build.room(size=(4, 4, 3), material=grey)
    build.plane("glowing", location=(1, 1, 1), material=emission_material("glow"))
    textured = build.material("textured")
    tex = textured.node_tree.nodes.new("ShaderNodeTexImage")
    bsdf = next(n for n in textured.node_tree.nodes if n.bl_idname == "ShaderNodeBsdfPrincipled")
    textured.node_tree.links.new(tex.outputs["Color"], bsdf.inputs["Base Color"])
    build.plane("poster", location=(2, 1, 1), material=textured)
    over = build.material("override")
    over.lucerna.override, over.lucerna.reflectance = True, 0.3
    build.plane("panel", location=(3, 1, 1), material=over)
    build.plane("bare", location=(1, 2, 1))
    build.mesh("sliver", [(0, 0, 1), (1, 0, 1), (2, 0, 1), (0, 1, 1)], [(0, 1, 2), (0, 1, 3)], material=grey)
    build.plane("hidden box", location=(2, 2, 1), material=grey).hide_set(True)
    power_light(build, "POINT", "power lamp", (1, 1, 2.5), 5.0)
    build.light("POINT", "entered lamp", (3, 3, 2.5), flux=1000.0)
    build.light("POINT", "ies lamp", (2, 3, 2.5), ies=build.IES)
    calc_grid(build, "desk", [0.5, 3.5], [0.5, 3.5], 0.75)
    calc_grid(build, "upside down", [0.5, 3.5], [0.5, 3.5], 0.5, down=True)


def find(records, severity, category, name, text):
    return [r for r in records if (r.severity, r.category, r.name) == (severity, category, name) and text in r.message]


def test_check_scene_lists_what_was_read_and_guessed(build):
    check_scene_fixture(build)
    assert bpy.ops.lucerna.check_scene() == {"FINISHED"}
    records = build.module("operators.check").LAST_CHECK[bpy.context.scene.name]
    assert find(records, "INFO", "material", "grey", "from the base colour of Principled BSDF 'Principled BSDF'")
    assert find(records, "INFO", "material", "override", "diffuse (0.3, 0.3, 0.3) from the Lucerna override")
    assert find(records, "WARNING", "material", "glow", "no Principled BSDF")
    assert find(records, "WARNING", "material", "textured", "linked")
    assert find(records, "WARNING", "object", "bare", "no material")
    assert find(records, "INFO", "object", "sliver", "1 faces of zero area left out")
    assert find(records, "INFO", "object", "poster", "2 triangles, materials: 'textured'")
    assert find(records, "WARNING", "object", "hidden box", "hidden in the viewport (eye icon)")
    assert find(records, "WARNING", "light", "power lamp", "from its Blender power (5 W x 683 lm/W")
    assert find(records, "INFO", "light", "entered lamp", "entered flux 1000.0 lm")
    assert find(records, "INFO", "light", "ies lamp", "photometric file")
    assert find(records, "WARNING", "grid", "upside down", "face away from every luminaire")
    assert not find(records, "WARNING", "grid", "desk", "face away")
    assert find(records, "INFO", "scene", "", "Unit Scale 1")
    assert all(r.severity in ("INFO", "WARNING") for r in records)


def test_check_scene_shows_an_export_error(build):
    build.plane("broken").location = (float("nan"), 0.0, 0.0)
    with pytest.raises(RuntimeError, match="'broken'"):
        bpy.ops.lucerna.check_scene()
    (record,) = build.module("operators.check").LAST_CHECK[bpy.context.scene.name]
    assert record.severity == "ERROR" and "'broken'" in record.message


def test_solver_warnings_join_the_check(build):
    calc = build.module("operators.calculate")
    api = build.module("solver.api")
    build.light("POINT", "lamp", (0, 0, 2.0), flux=1000.0)
    calc_grid(build, "grid", [0.0, 1.0], [0.0, 1.0], 0.0)
    bpy.context.scene.lucerna.method = "DIRECT"

    def with_warnings(scene, settings, control):
        result = api.calculate(scene, settings, control)
        result.stats["warnings"] = [{"luminaire": "lamp", "message": "buried 0.1 mm inside 'ceiling'"}, "plain"]
        return result

    session = calc.CalculationSession(bpy.context, calculate=with_warnings)
    session.run_blocking(bpy.context)
    _state, _summary, warnings = session.finish(bpy.context)
    checks = calc.LAST_RUN["checks"]
    assert find(checks, "WARNING", "solver", "lamp", "buried 0.1 mm")
    assert find(checks, "WARNING", "solver", "", "plain")
    assert any("buried" in w for w in warnings)
    # reported as warnings (Blender and batch.py say "Warning:"), so no severity of their own
    assert "solver 'lamp': buried 0.1 mm inside 'ceiling'" in warnings and "solver: plain" in warnings
    assert not [w for w in warnings if w.startswith("WARNING")]
    # and a solver without the list is fine
    session = calc.CalculationSession(bpy.context)
    session.run_blocking(bpy.context)
    session.finish(bpy.context)
    assert not [c for c in calc.LAST_RUN["checks"] if c.category == "solver"]


def test_batch_json_and_report_carry_the_check(build, tmp_path):
    import os
    import subprocess
    import sys

    check_scene_fixture(build)
    path = tmp_path / "check.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(path))
    env = {k: v for k, v in os.environ.items() if not k.startswith("BLENDER_")}
    r = subprocess.run(
        [sys.executable, str(build.ROOT / "batch.py"), str(path), "--method", "DIRECT", "--json",
         str(tmp_path / "s.json"), "--report", str(tmp_path / "report"), "--no-scene-image"],
        env=env, capture_output=True, text=True, timeout=300,
    )
    assert r.returncode == 0, r.stderr
    doc = json.loads((tmp_path / "s.json").read_text())
    warnings = doc["warnings"]
    assert {"severity", "category", "name", "message"} == set(warnings[0])
    assert any(w["name"] == "power lamp" and w["severity"] == "WARNING" for w in warnings)
    assert any(w["name"] == "upside down" and "face away" in w["message"] for w in warnings)
    report = json.loads((tmp_path / "report" / "report.json").read_text())
    assert report["warnings"] == warnings
    assert "power lamp" in (tmp_path / "report" / "scene_check.csv").read_text()


# -- item 7: bad transforms and mirrors ------------------------------------------------------------


@pytest.mark.parametrize("what", ["location", "scale", "light scale", "parent"])
def test_non_finite_transform_names_the_object_and_changes_nothing(build, what):
    lamp = build.light("POINT", "lamp", (0.5, 0.5, 2.0), flux=1000.0)
    box = build.plane("box", location=(0.5, 0.5, 1.0), size=0.2)
    grid = calc_grid(build, "grid", [0.0, 1.0], [0.0, 1.0], 0.0)
    direct()
    before = build.values(grid)
    name = "box"
    if what == "location":
        box.location = (float("nan"), 0.0, 1.0)
    elif what == "scale":
        box.scale = (1.0, float("inf"), 1.0)
    elif what == "light scale":
        lamp.scale = (float("nan"), 1.0, 1.0)
        name = "lamp"
    else:
        parent = bpy.data.objects.new("rig", None)
        build.link(parent)
        parent.scale = (float("nan"), 1.0, 1.0)
        box.parent = parent
    with pytest.raises(RuntimeError, match=rf"object '{name}' has a transform that is not a finite number") as err:
        bpy.ops.lucerna.calculate()
    assert "Traceback" not in str(err.value)
    if what == "parent":
        assert "parent" in str(err.value)
    np.testing.assert_array_equal(build.values(grid), before)
    assert "E_avg_lux" in grid.data["lucerna_results"]


@pytest.mark.parametrize("grid", [False, True])
def test_non_finite_vertices_name_the_object(build, grid):
    build.light("POINT", "lamp", (0.5, 0.5, 2.0), flux=1000.0)
    calc_grid(build, "grid", [0.0, 1.0], [0.0, 1.0], 0.0)
    ob = build.plane("bad mesh", location=(0.5, 0.5, 1.0), size=0.2)
    ob.data.vertices[0].co = (float("nan"), 0.0, 0.0)
    ob.lucerna.calculation_surface = grid
    with pytest.raises(RuntimeError, match=r"object 'bad mesh' has 1 vertices at coordinates that are not finite"):
        bpy.ops.lucerna.calculate()


@pytest.mark.parametrize("attr", ["size", "energy", "spot_size"])
def test_non_finite_light_settings_name_the_light(build, attr):
    kind = "SPOT" if attr == "spot_size" else "AREA"
    lamp = power_light(build, kind, "lamp", (0.5, 0.5, 2.0), 10.0)
    calc_grid(build, "grid", [0.0, 1.0], [0.0, 1.0], 0.0)
    setattr(lamp.data, attr, float("nan"))
    with pytest.raises(RuntimeError, match=rf"light 'lamp': its {attr} is not a finite number"):
        bpy.ops.lucerna.calculate()


def test_mirrored_isotropic_point_light_is_accepted(build):
    build.light("POINT", "lamp", (0, 0, 2.0), flux=1000.0, scale=(-1.0, 1.0, 1.0))
    grid = calc_grid(build, "grid", [0.0, 1.0], [0.0, 1.0], 0.0)
    direct()
    assert build.values(grid)[0] == pytest.approx(1000.0 / (4 * math.pi) / 4.0, rel=1e-6)


@pytest.mark.parametrize("scale", [(1.0, 1.0, 1.0), (1.0, -1.0, 1.0), (-1.0, 1.0, 1.0), (2.0, -0.5, 1.0)])
def test_mirrored_photometric_light_is_the_mirror_image_of_its_file(build, scale):
    from mathutils import Euler, Matrix

    photometry = build.module("solver.photometry")
    path = build.DATA / ASYMMETRIC
    rot = (0.25, -0.15, 0.6)
    pos = np.array([0.3, -0.2, 2.5])
    build.light("POINT", "lamp", tuple(pos), rotation=rot, scale=scale, ies=path)
    xs = [-1.5 + 0.5 * i for i in range(7)]
    grid = calc_grid(build, "grid", xs, xs, 0.0)
    direct()
    got = build.values(grid)
    # exact: the file's own intensity towards R^T d, R the mirrored frame (rotation x sign of the scale)
    frame = np.array(Matrix.LocRotScale(None, Euler(rot), None).to_3x3()) @ np.diag(np.sign(scale))
    assert np.linalg.det(frame) == pytest.approx(np.prod(np.sign(scale)))
    dist = photometry.read_photometry(path).distribution
    p = build.world_vertices(grid)
    v = p - pos
    r = np.linalg.norm(v, axis=1)
    d = v / r[:, None]
    expected = dist.intensity_cd(d @ frame) * (-d[:, 2]) / r**2
    assert expected.max() > 0
    np.testing.assert_allclose(got, expected, rtol=1e-6, atol=1e-6 * expected.max())


def test_mirrored_luminaire_with_an_opening_lights_the_mirror_image(build):
    """A world reflection y -> -y of a scene (luminaire with a 0.6 x 0.3 m opening, split into elements
    near the grid) is the scene with the light scaled (1, -1, 1) and its z rotation negated."""
    path = build.DATA / "batwing_isym0.ldt"
    xs = [-1.0 + 0.25 * i for i in range(9)]
    theta = 0.4
    build.light("POINT", "lamp", (0.2, 0.3, 1.2), rotation=(0, 0, theta), ies=path)
    grid = calc_grid(build, "grid", xs, xs, 0.0)
    direct()
    plain = build.values(grid).reshape(9, 9)  # [y index, x index]
    bpy.ops.wm.read_homefile(use_empty=True)
    build.light("POINT", "lamp", (0.2, -0.3, 1.2), rotation=(0, 0, -theta), scale=(1.0, -1.0, 1.0), ies=path)
    grid = calc_grid(build, "grid", xs, xs, 0.0)
    direct()
    mirrored = build.values(grid).reshape(9, 9)
    assert np.max(np.abs(plain - plain[::-1])) > 0.05 * plain.max()  # not symmetric by itself
    np.testing.assert_allclose(mirrored, plain[::-1], rtol=1e-6, atol=1e-6 * plain.max())
