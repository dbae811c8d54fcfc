"""bpy.ops.lucerna.calculate() end to end: values, stored results, save/reload, replace, clear, cancel, undo."""

import math
import time

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")
from mathutils import Euler  # noqa: E402

ROOM = (6.0, 4.0, 3.0)


def ies_table(path):
    """(gamma, candela) of a one-plane IES type C file, read here independently of the solver."""
    lines = path.read_text().splitlines()
    k = next(i for i, line in enumerate(lines) if line.startswith("TILT="))
    tok = " ".join(lines[k + 1 :]).split()
    n_vert, n_horiz = int(tok[3]), int(tok[4])
    multiplier = float(tok[2])
    values = [float(t) for t in tok[13:]]
    gamma = np.array(values[:n_vert])
    cd = np.array(values[n_vert + n_horiz : n_vert + n_horiz + n_vert]) * multiplier
    assert n_horiz == 1
    return gamma, cd


def analytic_room(build):
    """A room, a working-plane grid, and point, spot, area and IES lights in free view of the grid."""
    room = build.room(ROOM, material=build.material("grey", (0.5, 0.5, 0.5)))
    room.select_set(True)
    bpy.context.view_layer.objects.active = room
    assert bpy.ops.lucerna.add_calculation_grid(height=0.8, wall_band=0.5) == {"FINISHED"}
    grid = bpy.context.view_layer.objects.active
    build.light("POINT", "point", (1.5, 1.0, 2.5), flux=1000.0, mf=0.9)
    build.light("SPOT", "spot", (4.5, 2.0, 2.6), rotation=(0.2, -0.1, 0.0), flux=800.0, spot_size=math.radians(70))
    build.light("AREA", "area", (3.0, 3.0, 2.9), rotation=(0.15, 0.0, 0.4), flux=500.0, shape="SQUARE", size=0.04)
    build.light("POINT", "downlight", (2.0, 3.0, 2.8), rotation=(0.3, 0.0, 0.5), ies=build.IES, mf=0.8)
    return grid


def expected_direct(build, grid):
    """E = I cos(theta) / r^2 summed over the lights, computed here from first principles.

    The point, spot and IES lights are points (no opening); the area light is integrated
    over its opening (40 x 40 elements), as a Lambertian area source is, not a point.
    """
    p = build.world_vertices(grid)
    n = np.array([0.0, 0.0, 1.0])
    total = np.zeros(len(p))

    def add(location, rotation, intensity_of_gamma):
        r_vec = p - np.array(location)
        r = np.linalg.norm(r_vec, axis=1)
        d = r_vec / r[:, None]
        nadir = np.array(Euler(rotation).to_matrix()) @ np.array([0.0, 0.0, -1.0])
        gamma = np.degrees(np.arccos(np.clip(d @ nadir, -1, 1)))
        cos_theta = np.maximum(0.0, -(d @ n))
        return intensity_of_gamma(gamma) * cos_theta / r**2, gamma

    e, _ = add((1.5, 1.0, 2.5), (0, 0, 0), lambda g: 0.9 * 1000.0 / (4 * math.pi) + 0 * g)
    total += e
    half = 35.0
    i_spot = 800.0 / (2 * math.pi * (1 - math.cos(math.radians(half))))
    e, g = add((4.5, 2.0, 2.6), (0.2, -0.1, 0.0), lambda g: np.where(g <= half, i_spot, 0.0))
    edge = np.abs(g - half) < 0.05  # a point on the cone's edge could go either way
    total += e
    # the area light: a uniform Lambertian square (luminance I0 / A), integrated over its 4 cm opening
    m = 40
    u = (np.arange(m) + 0.5) / m * 0.04 - 0.02
    rot = np.array(Euler((0.15, 0.0, 0.4)).to_matrix())
    for x in u:
        for y in u:
            centre = np.array([3.0, 3.0, 2.9]) + rot @ np.array([x, y, 0.0])
            e, _ = add(tuple(centre), (0.15, 0.0, 0.4),
                       lambda g: 500.0 / math.pi / m**2 * np.cos(np.radians(np.minimum(g, 90))))
            total += e
    gamma_t, cd_t = ies_table(build.IES)
    e, _ = add((2.0, 3.0, 2.8), (0.3, 0.0, 0.5), lambda g: 0.8 * np.interp(g, gamma_t, cd_t))
    total += e
    return total, edge


def test_direct_values_equal_solver_and_analytic(build):
    grid = analytic_room(build)
    scene = bpy.context.scene
    scene.lucerna.method = "DIRECT"
    assert bpy.ops.lucerna.calculate() == {"FINISHED"}
    lux = build.values(grid)
    assert len(lux) == len(grid.data.vertices) == 9 * 5  # EN 12464-1 grid over 5 x 3 m
    assert grid.data.attributes["illuminance_lux"].domain == "POINT"

    # the solver run directly on the exported arrays gives the same values
    exported = build.module("operators.export").export_scene(bpy.context)
    api = build.module("solver.api")
    direct = api.calculate(exported.scene, api.CalculationSettings(method="direct"))
    np.testing.assert_allclose(lux, direct.illuminance_lux, rtol=1e-6)

    # and they are the inverse-square law, computed here independently
    expected, edge = expected_direct(build, grid)
    assert lux.min() > 1.0
    np.testing.assert_allclose(lux[~edge], expected[~edge], rtol=2e-5)
    np.testing.assert_array_equal(build.values(grid, "illuminance_standard_error_lux"), 0.0)

    info = grid.data["lucerna_results"].to_dict()
    assert info["method"] == "direct" and info["points"] == 45
    assert info["E_avg_lux"] == pytest.approx(direct.illuminance_lux.mean())
    assert info["E_min_lux"] == pytest.approx(direct.illuminance_lux.min())
    assert info["U0"] == pytest.approx(direct.illuminance_lux.min() / direct.illuminance_lux.mean())
    s = scene.lucerna
    assert s.has_results and not s.running and s.status.startswith("Done")
    assert s.result_min_lux == pytest.approx(lux.min(), rel=1e-6)


def test_false_colours_are_shown(build):
    grid = analytic_room(build)
    bpy.context.scene.lucerna.method = "DIRECT"
    bpy.ops.lucerna.calculate()
    me = grid.data
    colour = me.attributes["illuminance_false_colour"]
    assert (colour.data_type, colour.domain) == ("FLOAT_COLOR", "POINT")
    assert me.color_attributes.active_color_name == "illuminance_false_colour"
    rgba = build.values(grid, "illuminance_false_colour").reshape(-1, 4)
    cs = build.module("operators.results").colour_scale(bpy.context.scene)[0]
    np.testing.assert_allclose(rgba, cs.rgba_linear(build.values(grid)), atol=1e-6)
    space = next(a.spaces[0] for a in bpy.context.screen.areas if a.type == "VIEW_3D")
    assert (space.shading.type, space.shading.color_type) == ("SOLID", "VERTEX")
    # changing the scale recolours
    bpy.context.scene.lucerna.colour_map = "GREYSCALE"
    grey = build.values(grid, "illuminance_false_colour").reshape(-1, 4)
    np.testing.assert_allclose(grey[:, 0], grey[:, 1], atol=1e-6)


def test_all_surfaces_corner_values(build):
    room = build.room(ROOM, material=build.material("grey", (0.5, 0.5, 0.5)))
    build.light("POINT", "point", (3.0, 1.0, 2.0), flux=2000.0)
    scene = bpy.context.scene
    scene.lucerna.method, scene.lucerna.targets = "DIRECT", "ALL_SURFACES"
    assert bpy.ops.lucerna.calculate() == {"FINISHED"}
    me = room.data
    attr = me.attributes["illuminance_lux"]
    assert attr.domain == "CORNER" and len(attr.data) == 24
    lux = build.values(room).reshape(6, 4)  # 6 faces x 4 corners
    # at the shared vertex (0, 0, 0) each face has its own value: the floor (normal +Z) and the
    # wall y = 0 (normal +Y) see the light I = 2000 / 4 pi cd at (3, 1, 2) under different angles
    i = 2000.0 / (4 * math.pi)
    r = math.sqrt(3.0**2 + 1.0**2 + 2.0**2)
    corner_vert = np.array([lp.vertex_index for lp in me.loops]).reshape(6, 4)
    floor_at_0 = lux[0][corner_vert[0] == 0][0]
    wall_at_0 = lux[2][corner_vert[2] == 0][0]
    assert floor_at_0 == pytest.approx(i * 2.0 / r**3, rel=2e-3)  # the 1 mm nudge changes it a little
    assert wall_at_0 == pytest.approx(i * 1.0 / r**3, rel=2e-3)
    # and the solver on the exported corner points gives the stored values
    exported = build.module("operators.export").export_scene(bpy.context)
    api = build.module("solver.api")
    direct = api.calculate(exported.scene, api.CalculationSettings(method="direct"))
    np.testing.assert_allclose(build.values(room), direct.illuminance_lux, rtol=1e-6)
    assert "E_avg_lux" not in me["lucerna_results"].to_dict()  # statistics are for calculation surfaces


def test_results_survive_save_and_reload(build, tmp_path):
    grid = analytic_room(build)
    bpy.context.scene.lucerna.method = "DIRECT"
    bpy.ops.lucerna.calculate()
    before = build.values(grid)
    path = tmp_path / "lit.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(path))
    bpy.ops.wm.read_homefile(use_empty=True)
    assert "Calculation Grid" not in bpy.data.objects
    bpy.ops.wm.open_mainfile(filepath=str(path))
    grid = bpy.data.objects["Calculation Grid"]
    np.testing.assert_array_equal(build.values(grid), before)
    assert grid.lucerna.calculation_surface
    assert grid.data["lucerna_results"]["method"] == "direct"
    assert bpy.context.scene.lucerna.has_results
    assert bpy.data.lights["downlight"].lucerna.photometry_file == str(build.IES)


def test_second_calculation_replaces_and_clear_removes(build):
    grid = analytic_room(build)
    other = build.grid("second grid", x=(1, 2), y=(1, 2), height=0.5, spacing=0.5)
    scene = bpy.context.scene
    scene.lucerna.method = "DIRECT"
    bpy.ops.lucerna.calculate()
    first = build.values(grid)
    assert "illuminance_lux" in other.data.attributes
    for light in bpy.data.lights:
        light.lucerna.maintenance_factor *= 0.5
    other.lucerna.calculation_surface = False  # no longer a target: its old values must go
    bpy.ops.lucerna.calculate()
    np.testing.assert_allclose(build.values(grid), 0.5 * first, rtol=1e-5)
    assert "illuminance_lux" not in other.data.attributes
    assert "lucerna_results" not in other.data

    assert bpy.ops.lucerna.clear_results() == {"FINISHED"}
    for name in ("illuminance_lux", "illuminance_standard_error_lux", "illuminance_false_colour"):
        assert name not in grid.data.attributes
    assert "lucerna_results" not in grid.data and not scene.lucerna.has_results


def test_clear_restores_the_previous_active_colour(build):
    grid = build.grid("grid", spacing=0.5)
    grid.data.color_attributes.new("paint", "BYTE_COLOR", "CORNER")
    grid.data.color_attributes.active_color_name = "paint"
    build.light("POINT", "l", (0.5, 0.5, 2.0))
    bpy.context.scene.lucerna.method = "DIRECT"
    bpy.ops.lucerna.calculate()
    assert grid.data.color_attributes.active_color_name == "illuminance_false_colour"
    bpy.ops.lucerna.calculate()  # again: still remembers "paint"
    bpy.ops.lucerna.clear_results()
    assert grid.data.color_attributes.active_color_name == "paint"
    assert "paint" in grid.data.color_attributes


def snapshot(build):
    """Everything a run could change in the user's data (results, geometry, settings)."""
    out = {}
    for me in bpy.data.meshes:
        attrs = {}
        for a in me.attributes:
            if a.name.startswith("."):
                continue
            n = len(a.data)
            field = {"FLOAT_COLOR": "color", "FLOAT_VECTOR": "vector"}.get(a.data_type, "value")
            width = {"FLOAT_COLOR": 4, "FLOAT_VECTOR": 3}.get(a.data_type, 1)
            buf = np.empty(n * width, np.float32 if a.data_type.startswith("FLOAT") else np.int32)
            try:
                a.data.foreach_get(field, buf)
            except TypeError:
                continue
            attrs[a.name] = (a.domain, a.data_type, buf.tobytes())
        out[me.name] = (attrs, {k: (v.to_dict() if hasattr(v, "to_dict") else v) for k, v in me.items()},
                        me.color_attributes.active_color_name)
    out["objects"] = sorted(o.name for o in bpy.data.objects)
    out["meshes"] = sorted(m.name for m in bpy.data.meshes)
    s = bpy.context.scene.lucerna
    out["scene"] = (s.has_results, s.result_min_lux, s.result_max_lux, s.method, s.photons)
    return out


def slow_solver(steps=100_000):
    def calculate(scene, settings, control):
        for k in range(steps):
            time.sleep(0.001)
            control.report(k / steps, "working")
        raise AssertionError("not cancelled")

    return calculate


def test_cancelled_run_leaves_the_scene_unchanged(build):
    calc = build.module("operators.calculate")
    job_mod = build.module("operators.job")
    grid = analytic_room(build)
    bpy.context.scene.lucerna.method = "DIRECT"
    bpy.ops.lucerna.calculate()  # earlier results, which must survive
    before = snapshot(build)
    session = calc.CalculationSession(bpy.context, calculate=slow_solver())
    session.start(bpy.context)
    assert bpy.context.scene.lucerna.running and calc.active_session() is session
    assert not bpy.ops.lucerna.calculate.poll()  # one at a time
    time.sleep(0.05)
    assert bpy.ops.lucerna.cancel_calculation() == {"FINISHED"}  # the panel's Cancel button
    assert session.job.wait(5)
    state, message, warnings = session.finish(bpy.context)
    assert state is job_mod.JobState.CANCELLED and "nothing was changed" in message
    assert snapshot(build) == before
    assert not bpy.context.scene.lucerna.running and calc.active_session() is None
    assert "Cancelled" in bpy.context.scene.lucerna.status
    assert "illuminance_lux" in grid.data.attributes


def test_failed_run_leaves_the_scene_unchanged(build):
    calc = build.module("operators.calculate")
    job_mod = build.module("operators.job")
    SceneError = build.module("solver.scene").SceneError
    analytic_room(build)
    bpy.context.scene.lucerna.method = "DIRECT"
    bpy.ops.lucerna.calculate()
    before = snapshot(build)

    def failing(scene, settings, control):
        control.report(0.3, "half way")
        raise SceneError("luminaire 'spot': something the solver refuses")

    session = calc.CalculationSession(bpy.context, calculate=failing)
    session.run_blocking(bpy.context)
    state, message, _ = session.finish(bpy.context)
    assert state is job_mod.JobState.FAILED and message == "luminaire 'spot': something the solver refuses"
    assert snapshot(build) == before
    assert bpy.context.scene.lucerna.status.startswith("Failed: luminaire 'spot'")


def test_operator_errors_name_the_object_and_keep_the_scene(build):
    analytic_room(build)
    bpy.context.scene.lucerna.method = "DIRECT"
    bpy.ops.lucerna.calculate()
    before = snapshot(build)
    bpy.data.lights["downlight"].lucerna.photometry_file = str(build.DATA / "broken" / "truncated.ies")
    with pytest.raises(RuntimeError, match=r"light 'downlight': photometric file: .*truncated\.ies"):
        bpy.ops.lucerna.calculate()
    after = snapshot(build)
    assert after == before
    assert "truncated.ies" in bpy.context.scene.lucerna.status


def test_photon_map_not_available_is_a_clear_error(build):
    analytic_room(build)
    bpy.context.scene.lucerna.method = "PHOTON_MAP"
    bpy.context.scene.lucerna.photons = 1000
    try:
        result = bpy.ops.lucerna.calculate()
    except RuntimeError as exc:
        assert "photon map" in str(exc)
    else:  # the solver has it by now
        assert result == {"FINISHED"}


def test_edits_during_the_run_are_reported(build):
    calc = build.module("operators.calculate")
    grid = analytic_room(build)
    bpy.context.scene.lucerna.method = "DIRECT"
    api = build.module("solver.api")
    gate = {"go": False}

    def waiting(scene, settings, control):
        while not gate["go"]:
            time.sleep(0.005)
        return api.calculate(scene, settings, control)

    session = calc.CalculationSession(bpy.context, calculate=waiting)
    session.start(bpy.context)
    session.show_progress(bpy.context)  # the add-on's own status writes are not edits
    bpy.context.view_layer.update()
    assert not session.edited_during_run
    bpy.data.objects["point"].location.x += 0.5
    bpy.context.view_layer.update()  # the depsgraph sees the edit
    gate["go"] = True
    session.job.wait(10)
    state, _message, warnings = session.finish(bpy.context)
    assert state.value == "done"
    assert any("edited during the calculation" in w for w in warnings)
    assert "illuminance_lux" in grid.data.attributes


def test_undo_restores_the_previous_state(build):
    """Calculate and Clear are undoable (bl_options UNDO).

    bpy.ops calls from Python push no undo step unless asked to (Blender's rule for scripts);
    a button in the UI always does. ('EXEC_DEFAULT', True) is the script form of the button.
    """
    grid = analytic_room(build)
    assert "UNDO" in bpy.types.LUCERNA_OT_calculate.bl_options
    bpy.context.scene.lucerna.method = "DIRECT"
    bpy.ops.ed.undo_push(message="scene built")
    bpy.ops.ed.undo_push(message="scene built, again")  # ed.undo needs a step to go back to
    assert bpy.ops.lucerna.calculate("EXEC_DEFAULT", True) == {"FINISHED"}
    assert "illuminance_lux" in bpy.data.objects[grid.name].data.attributes
    bpy.ops.ed.undo()
    g = bpy.data.objects["Calculation Grid"]
    assert "illuminance_lux" not in g.data.attributes and "lucerna_results" not in g.data
    assert not bpy.context.scene.lucerna.has_results
    assert "downlight" in bpy.data.objects  # only the calculation was undone
    bpy.ops.ed.redo()
    assert "illuminance_lux" in bpy.data.objects["Calculation Grid"].data.attributes
    # Clear is undoable too
    assert bpy.ops.lucerna.clear_results("EXEC_DEFAULT", True) == {"FINISHED"}
    assert "illuminance_lux" not in bpy.data.objects["Calculation Grid"].data.attributes
    bpy.ops.ed.undo()
    assert "illuminance_lux" in bpy.data.objects["Calculation Grid"].data.attributes


def test_invoke_falls_back_to_execute_headless(build):
    grid = analytic_room(build)
    bpy.context.scene.lucerna.method = "DIRECT"
    result = bpy.ops.lucerna.calculate("INVOKE_DEFAULT")
    if result == {"RUNNING_MODAL"}:  # a build with a real event loop: let the session finish
        calc = build.module("operators.calculate")
        session = calc.active_session()
        session.job.wait(30)
        session.finish(bpy.context)
    assert "illuminance_lux" in grid.data.attributes


def test_legend_draw_handler_is_registered(build):
    legend = build.module("ui.legend_draw")
    assert legend.is_registered()


class FakeModalOperator:
    """Stands in for the running operator instance: headless, Blender never calls modal() itself."""

    def __init__(self, op_class, session):
        import types

        self._session, self._timer, self.reports = session, None, []
        self._report = types.MethodType(op_class._report, self)
        self._stop_timer = types.MethodType(op_class._stop_timer, self)

    def report(self, kind, message):
        self.reports.append((set(kind), message))


def event(kind, value="NOTHING"):
    return type("Event", (), {"type": kind, "value": value})()


def test_modal_handler_finishes_on_timer_events(build):
    calc = build.module("operators.calculate")
    op = bpy.types.LUCERNA_OT_calculate
    grid = analytic_room(build)
    bpy.context.scene.lucerna.method = "DIRECT"
    session = calc.CalculationSession(bpy.context)
    session.start(bpy.context)
    fake = FakeModalOperator(op, session)
    assert op.modal(fake, bpy.context, event("MOUSEMOVE")) == {"PASS_THROUGH"}
    for _ in range(500):
        result = op.modal(fake, bpy.context, event("TIMER"))
        if result != {"PASS_THROUGH"}:
            break
        time.sleep(0.01)
    assert result == {"FINISHED"}
    assert "illuminance_lux" in grid.data.attributes
    assert fake.reports[-1][0] == {"INFO"} and "points" in fake.reports[-1][1]
    assert calc.active_session() is None and not bpy.context.scene.lucerna.running


def test_modal_handler_escape_cancels_and_changes_nothing(build):
    calc = build.module("operators.calculate")
    op = bpy.types.LUCERNA_OT_calculate
    analytic_room(build)
    bpy.context.scene.lucerna.method = "DIRECT"
    before = snapshot(build)
    session = calc.CalculationSession(bpy.context, calculate=slow_solver())
    session.start(bpy.context)
    fake = FakeModalOperator(op, session)
    assert op.modal(fake, bpy.context, event("TIMER")) == {"PASS_THROUGH"}
    s = bpy.context.scene.lucerna
    assert s.running and s.status.endswith("s)")  # "<n> %  working  (<t> s)"
    assert op.modal(fake, bpy.context, event("ESC", "PRESS")) == {"RUNNING_MODAL"}
    for _ in range(500):
        result = op.modal(fake, bpy.context, event("TIMER"))
        if result != {"PASS_THROUGH"}:
            break
        time.sleep(0.01)
    assert result == {"CANCELLED"}
    assert snapshot(build) == before
    assert "cancelled" in fake.reports[-1][1]


def test_local_estimation_stores_the_standard_error_of_e_avg(build):
    """A Monte Carlo run stores, per calculation surface, the run's own SE of E_avg (from its
    batches) beside E_avg: the same number the solver gives on the exported arrays, below the
    mean of the points' SEs (their errors are correlated, so it is not that over sqrt(N)),
    and it reaches the report summary rebuilt from the stored attributes."""
    grid = analytic_room(build)
    scene = bpy.context.scene
    scene.lucerna.method = "LOCAL_ESTIMATION"
    scene.lucerna.photons = 8000
    scene.lucerna.seed = 5
    assert bpy.ops.lucerna.calculate() == {"FINISHED"}
    info = grid.data["lucerna_results"].to_dict()
    exported = build.module("operators.export").export_scene(bpy.context)
    api = build.module("solver.api")
    ref = api.calculate(exported.scene, api.CalculationSettings(method="local_estimation", photons=8000, seed=5))
    (name, mean), = ref.stats["surface_means_lux"].items()
    assert name == "Calculation Grid"
    assert info["E_avg_standard_error_lux"] == pytest.approx(mean["standard_error"], rel=1e-9)
    assert 0.0 < info["E_avg_standard_error_lux"] <= build.values(grid, "illuminance_standard_error_lux").mean()
    # the Results panel shows it beside E_avg (drawn into a recording layout: no window headless)
    labels = []

    class Layout:
        def label(self, text="", **_kw):
            labels.append(text)

        def box(self, **_kw):
            return self

        grid_flow = row = column = box

    bpy.types.VIEW3D_PT_lucerna_results.draw(type("Stub", (), {"layout": Layout()})(), bpy.context)
    se_text = f"\u00b1 {info['E_avg_standard_error_lux']:.2g} lx"
    assert any(label.startswith("E_avg") and label.endswith(se_text) for label in labels), labels
    summary = build.module("operators.results").summary_from_attributes(bpy.context)
    assert summary["surfaces"]["Calculation Grid"]["E_avg_standard_error_lux"] == pytest.approx(
        mean["standard_error"], abs=1e-4)
