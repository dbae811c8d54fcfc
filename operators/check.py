"""``bpy.ops.lucerna.check_scene()``: the scene check (what the export reads and guesses), for the panel.

It exports the scene read-only (`export.export_scene`, without requiring lights or points)
and keeps its `scene_check.CheckRecord`s in `LAST_CHECK` (per scene, for this Blender
session; a calculation replaces them with its run's, the solver's warnings included). An
export error is shown as an ERROR record. Each WARNING is also reported by the operator.
"""

from __future__ import annotations

import bpy

from .export import ExportError, export_scene
from .scene_check import CheckRecord, counts

#: scene name -> list of CheckRecord of the last check or calculation in this session
LAST_CHECK: dict = {}


def check_scene(context) -> list[CheckRecord]:
    """The scene check of `context.scene` as records (the export's, or its error)."""
    try:
        exported = export_scene(context, require_points=False)
    except ExportError as exc:
        return [CheckRecord("ERROR", "scene", "", str(exc))]
    return list(exported.checks)


def remember(scene_name: str, records) -> None:
    LAST_CHECK[scene_name] = list(records)


class LUCERNA_OT_check_scene(bpy.types.Operator):
    """List what the export reads and what it assumes: materials, lights, hidden objects, grids, units"""

    bl_idname = "lucerna.check_scene"
    bl_label = "Check Scene"
    bl_options = {"REGISTER"}

    @classmethod
    def poll(cls, context):
        return context.scene is not None

    def execute(self, context):
        records = check_scene(context)
        remember(context.scene.name, records)
        for r in records:
            if r.severity == "WARNING":
                self.report({"WARNING"}, r.text())
        n = counts(records)
        if n["ERROR"]:
            self.report({"ERROR"}, next(r.message for r in records if r.severity == "ERROR"))
            return {"CANCELLED"}
        self.report({"INFO"}, f"Scene check: {n['WARNING']} warnings, {n['INFO']} notes")
        for area in context.screen.areas if context.screen else ():
            area.tag_redraw()
        return {"FINISHED"}


classes = (LUCERNA_OT_check_scene,)
