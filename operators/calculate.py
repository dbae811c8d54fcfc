"""Calculate, cancel and clear: ``bpy.ops.lucerna.calculate()``, ``.cancel_calculation()``, ``.clear_results()``.

A `CalculationSession` is one calculation from export to stored results. It exports
on the main thread (read-only), runs the solver in a `job.CalculationJob` worker
thread and, only when that finished with a result, writes the results on the main
thread. A failed or cancelled run changes nothing but the status line.

* ``execute()`` (scripts, batch, ``bpy.ops.lucerna.calculate()``) runs a session to
  its end, waiting on the main thread (Ctrl+C cancels); errors are reported as
  ERROR, which ``bpy.ops`` turns into a RuntimeError naming the object or file.
* ``invoke()`` (the panel button) starts a session and returns to Blender: the
  modal handler polls it on a timer (progress in the panel bar and the status
  bar), ESC or the panel's Cancel button stops it. The undo step is pushed by
  Blender when the modal operator finishes (bl_options UNDO; no extra undo_push,
  which would make a second, identical step). While it runs, Blender stays usable;
  edits to objects, meshes, lights or materials during the run are detected and
  reported: the results are for the scene as it was when the run started.
"""

from __future__ import annotations

import bpy
from bpy.app.handlers import persistent

from ..solver.api import CalculationSettings
from ..solver.scene import SceneError
from . import observers, quantities
from .check import remember as remember_check
from .export import ExportError, export_scene
from .job import CalculationJob, JobState
from .results import clear_results, summary_from_run, write_results
from .scene_check import solver_records

#: the session running now (at most one), for the Cancel button and poll()
_ACTIVE: "CalculationSession | None" = None
#: the last finished run in this Blender session: {"scene", "exported", "result", "warnings", "checks"}
#: ("checks": the scene check's records of the export, then the solver's stats["warnings"])
LAST_RUN: dict = {}
#: optional callable(fraction, message), called on the main thread while execute() waits (batch.py)
progress_callback = None

_TIMER_S = 0.1


def active_session() -> "CalculationSession | None":
    return _ACTIVE


def solver_settings(settings) -> CalculationSettings:
    """The solver's settings from ``scene.lucerna`` (target_error 0 means no target)."""
    target = float(settings.target_error)
    s = CalculationSettings(
        method=settings.method.lower(),
        photons=int(settings.photons),
        seed=int(settings.seed),
        threads=int(getattr(settings, "threads", 0)),
        target_relative_error=target if target > 0.0 else None,
        target_applies_to="surface means" if settings.target_applies_to == "SURFACE_MEANS" else "points",
    )
    try:
        return s.validated()
    except SceneError as exc:
        raise ExportError(str(exc)) from None


def _tag_redraw(context) -> None:
    wm = context.window_manager
    for window in wm.windows if wm else ():
        for area in window.screen.areas:
            if area.type in ("VIEW_3D", "PROPERTIES", "STATUSBAR"):
                area.tag_redraw()


def _set_status_bar(context, text) -> None:
    workspace = getattr(context, "workspace", None)
    if workspace is not None:
        try:
            workspace.status_text_set(text)
        except (RuntimeError, TypeError):
            pass


class CalculationSession:
    """One calculation (see the module docstring); `calculate` replaces the solver (tests)."""

    def __init__(self, context, calculate=None):
        self.scene_name = context.scene.name
        self.settings = solver_settings(context.scene.lucerna)
        # observers' eyes ride along as extra points at the end (their indirect light is UGR's background)
        exported, self.own_normals = quantities.apply_quantities(context, export_scene(context))
        self.exported, self.eyes = observers.add_eye_points(context, exported)
        self.job = CalculationJob(self.exported.scene, self.settings, calculate=calculate)
        self.edited_during_run = False
        #: results were (partly) changed although the run failed: the operator must still push undo
        self.modified_data = False
        self._handler_installed = False

    # -- running ----------------------------------------------------------------------------------
    def start(self, context) -> None:
        global _ACTIVE
        if _ACTIVE is not None and _ACTIVE is not self:
            raise ExportError("a Lucerna calculation is already running: wait for it or cancel it")
        _ACTIVE = self
        s = context.scene.lucerna
        s.running, s.progress = True, 0.0
        s.status = f"Calculating {self.exported.scene.points.count} points ({self.settings.method})"
        bpy.app.handlers.depsgraph_update_post.append(_on_depsgraph_update)
        self._handler_installed = True
        self.job.start()

    def poll(self):
        return self.job.poll()

    def cancel(self) -> None:
        self.job.cancel()

    def show_progress(self, context, status=None) -> None:
        st = status or self.job.poll()
        scene = bpy.data.scenes.get(self.scene_name)
        if scene is not None:
            s = scene.lucerna
            s.progress = st.fraction
            s.status = f"{100.0 * st.fraction:.0f} %  {st.message}  ({st.elapsed_s:.0f} s)"
        _set_status_bar(context, f"Lucerna: {100.0 * st.fraction:.0f} % {st.message}   (Esc to cancel)")
        _tag_redraw(context)

    def run_blocking(self, context) -> None:
        """Start and wait for the end on this (main) thread; Ctrl+C cancels."""
        self.start(context)
        wm = context.window_manager
        wm.progress_begin(0, 1000)
        try:
            while not self.job.wait(_TIMER_S):
                st = self.job.poll()
                wm.progress_update(int(1000 * st.fraction))
                if progress_callback is not None:
                    progress_callback(st.fraction, st.message)
        except KeyboardInterrupt:
            self.job.cancel()
            self.job.wait()
        finally:
            wm.progress_end()

    # -- ending -----------------------------------------------------------------------------------
    def _release(self) -> None:
        global _ACTIVE
        if self._handler_installed:
            handlers = bpy.app.handlers.depsgraph_update_post
            while _on_depsgraph_update in handlers:
                handlers.remove(_on_depsgraph_update)
            self._handler_installed = False
        if _ACTIVE is self:
            _ACTIVE = None

    def finish(self, context) -> tuple[JobState, str, list[str]]:
        """Write the results if the job finished with one; (state, summary, warnings). Main thread only."""
        self._release()
        _set_status_bar(context, None)
        st = self.job.poll()
        scene = bpy.data.scenes.get(self.scene_name)
        if scene is None:
            return JobState.FAILED, f"the scene '{self.scene_name}' was deleted during the calculation", []
        s = scene.lucerna
        s.running = False
        if st.state is JobState.CANCELLED:
            s.status, s.progress = "Cancelled: nothing was changed", 0.0
            return st.state, "Calculation cancelled: nothing was changed", []
        if st.state is not JobState.DONE:
            message = self.job.error or "the calculation failed"
            s.status, s.progress = f"Failed: {message}", 0.0
            return JobState.FAILED, message, []
        result = self.job.result
        extra = list(self.exported.warnings)
        if self.edited_during_run:
            extra.append(
                "the scene was edited during the calculation: the results are for the scene as it was "
                "when Calculate was pressed; calculate again"
            )
        try:
            exported, mesh_result = observers.without_eye_points(self.exported, self.eyes, result)
            exported = quantities.with_normals(exported, self.own_normals)
            warnings = write_results(context, exported, mesh_result, extra, scene=scene)
            glare, glare_warnings = observers.evaluate_observers(self.exported, self.eyes, result)
            observers.store_observer_results(scene, glare)
            warnings += glare_warnings
        except Exception as exc:  # a bug: never leave a half-written mix of old and new results
            import traceback

            traceback.print_exc()
            clear_results(scene, keep=self.exported.kept_meshes)
            self.modified_data = True
            message = f"internal error while storing the results: {type(exc).__name__}: {exc}"
            s.status, s.progress = f"Failed: {message}", 0.0
            return JobState.FAILED, message, []
        solver_checks = solver_records(getattr(result, "stats", None))
        warnings = warnings + [r.text() for r in solver_checks]  # reported as warnings: no "WARNING:" of their own
        checks = list(self.exported.checks) + solver_checks
        LAST_RUN.clear()
        LAST_RUN.update(
            scene=self.scene_name, exported=exported, result=mesh_result, warnings=warnings, checks=checks,
            observers=glare,
        )
        remember_check(self.scene_name, checks)
        pts = exported.scene.points.count
        summary = f"{result.method.replace('_', ' ')}: {pts} points in {result.seconds:.1f} s"
        auto = (getattr(result, "stats", None) or {}).get("automatic")
        if auto:  # Method: Automatic: what it chose and why (solver/automatic.py)
            summary = f"automatic chose {summary} ({auto['reason']})"
        stats = [
            f"'{name}' E_avg {surf['E_avg_lux']:.0f} lx, U0 {surf['U0']:.2f}"
            for name, surf in summary_from_run(exported, mesh_result)["surfaces"].items()
        ]
        stats += [f"'{g['observer']}' UGR {g['ugr']:.1f}" for g in glare if g.get("ugr") is not None]
        if stats:
            summary += "; " + "; ".join(stats[:3]) + (" ..." if len(stats) > 3 else "")
        s.status, s.progress = f"Done: {summary}", 1.0
        return st.state, summary, warnings

    def abandon(self) -> None:
        """Cancel and forget (the file is being closed): nothing is written."""
        self.job.cancel()
        self._release()


def _on_depsgraph_update(scene, depsgraph):
    session = _ACTIVE
    if session is None or session.edited_during_run:
        return
    for update in depsgraph.updates:
        ident = update.id
        if isinstance(ident, bpy.types.Object):
            if update.is_updated_transform or update.is_updated_geometry:
                session.edited_during_run = True
        elif isinstance(ident, (bpy.types.Mesh, bpy.types.Light, bpy.types.Material, bpy.types.NodeTree)):
            session.edited_during_run = True
        if session.edited_during_run:
            return


@persistent
def _on_load_pre(*_args):
    if _ACTIVE is not None:
        _ACTIVE.abandon()
    LAST_RUN.clear()  # it belonged to the file being closed


@persistent
def _on_load_post(*_args):
    # A file saved during a run would otherwise show a run that is not there.
    for scene in bpy.data.scenes:
        if getattr(scene, "lucerna", None) is not None and scene.lucerna.running:
            scene.lucerna.running = False
            scene.lucerna.progress = 0.0


class LUCERNA_OT_calculate(bpy.types.Operator):
    """Compute illuminance at the calculation points (Esc cancels)"""

    bl_idname = "lucerna.calculate"
    bl_label = "Calculate"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        if context.scene is None:
            return False
        if _ACTIVE is not None:
            cls.poll_message_set("A Lucerna calculation is running")
            return False
        return True

    def _report(self, session, state, summary, warnings):
        for w in warnings:
            self.report({"WARNING"}, w)
        if state is JobState.DONE:
            self.report({"INFO"}, summary)
            return {"FINISHED"}
        if state is JobState.CANCELLED:
            self.report({"INFO"}, summary)
            return {"CANCELLED"}
        self.report({"ERROR"}, summary)
        # FINISHED (with the error) if data was touched, so that there is an undo step for it
        return {"FINISHED"} if session.modified_data else {"CANCELLED"}

    def _begin(self, context):
        try:
            return CalculationSession(context)
        except ExportError as exc:
            self.report({"ERROR"}, str(exc))
            context.scene.lucerna.status = f"Not calculated: {exc}"
            return None

    def execute(self, context):
        session = self._begin(context)
        if session is None:
            return {"CANCELLED"}
        try:
            session.run_blocking(context)
        except ExportError as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        return self._report(session, *session.finish(context))

    def invoke(self, context, event):
        session = self._begin(context)
        if session is None:
            return {"CANCELLED"}
        try:
            session.start(context)
        except ExportError as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        self._session = session
        wm = context.window_manager
        self._timer = wm.event_timer_add(_TIMER_S, window=context.window)
        wm.modal_handler_add(self)
        session.show_progress(context)
        return {"RUNNING_MODAL"}

    def _stop_timer(self, context):
        timer = getattr(self, "_timer", None)
        if timer is not None:
            context.window_manager.event_timer_remove(timer)
            self._timer = None

    def modal(self, context, event):
        session = self._session
        if event.type == "ESC" and event.value == "PRESS":
            session.cancel()
            session.show_progress(context)
            return {"RUNNING_MODAL"}
        if event.type != "TIMER":  # (any timer: polling once more is harmless)
            return {"PASS_THROUGH"}
        status = session.poll()
        if not status.state.finished:
            session.show_progress(context, status)
            return {"PASS_THROUGH"}
        self._stop_timer(context)
        result = self._report(session, *session.finish(context))
        _tag_redraw(context)
        return result

    def cancel(self, context):
        # Blender ends the operator (e.g. the window closes): stop the job, write nothing.
        self._stop_timer(context)
        session = getattr(self, "_session", None)
        if session is not None:
            session.abandon()
            context.scene.lucerna.running = False


class LUCERNA_OT_cancel_calculation(bpy.types.Operator):
    """Stop the running calculation; the scene stays as it was"""

    bl_idname = "lucerna.cancel_calculation"
    bl_label = "Cancel"
    bl_options = {"INTERNAL"}

    @classmethod
    def poll(cls, context):
        return _ACTIVE is not None

    def execute(self, context):
        if _ACTIVE is not None:
            _ACTIVE.cancel()
        return {"FINISHED"}


class LUCERNA_OT_clear_results(bpy.types.Operator):
    """Remove Lucerna's illuminance attributes and statistics from the scene's meshes"""

    bl_idname = "lucerna.clear_results"
    bl_label = "Clear Results"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        return context.scene is not None and _ACTIVE is None

    def execute(self, context):
        n = clear_results(context.scene)
        observers.store_observer_results(context.scene, [])  # the observers' UGR too
        context.scene.lucerna.status = f"Results cleared from {n} meshes" if n else ""
        self.report({"INFO"}, f"Cleared the results of {n} meshes")
        _tag_redraw(context)
        return {"FINISHED"}


classes = (LUCERNA_OT_calculate, LUCERNA_OT_cancel_calculation, LUCERNA_OT_clear_results)


def register_handlers():
    bpy.app.handlers.load_pre.append(_on_load_pre)
    bpy.app.handlers.load_post.append(_on_load_post)


def unregister_handlers():
    if _ACTIVE is not None:
        _ACTIVE.abandon()
    for handlers, fn in (
        (bpy.app.handlers.load_pre, _on_load_pre),
        (bpy.app.handlers.load_post, _on_load_post),
        (bpy.app.handlers.depsgraph_update_post, _on_depsgraph_update),
    ):
        while fn in handlers:
            handlers.remove(fn)
