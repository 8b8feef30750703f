# Retarget: runs `rigcast retarget` with the editor's map on marker takes (or PCA parameter
# files) and plays the result on the character in the scene (the map's mesh object), or imports
# it as a new copy when asked or when that mesh is not in the scene. Nothing in the scene changes
# until rigcast has succeeded; when it fails its message is shown as written.
import os
import shutil
import tempfile

import bpy
from bpy.props import CollectionProperty, EnumProperty, StringProperty

from . import map_editor, result_import, runner
from .map_editor import SOLVERS


def _paths(op_list, scene_list):
    chosen = op_list if len(op_list) else scene_list
    # Operator items are {"name": path}; the panel's lists hold RigcastPath.path.
    paths = [getattr(p, "path", "") or p.name for p in chosen]
    return [os.path.abspath(bpy.path.abspath(p)) for p in paths if p]


def retarget_args(character, map_path, takes, params, basis, speaker, solver, out, report):
    args = ["retarget", "--character", os.path.abspath(bpy.path.abspath(character)),
            "--map", map_path, "--out", out, "--report", report]
    for t in takes:
        args += ["--markers", t]
    for p in params:
        args += ["--params", p]
    if params:
        args += ["--basis", os.path.abspath(bpy.path.abspath(basis)), "--speaker", speaker]
    if solver and solver != "MAP":
        args += ["--solver", solver]
    return args


class RIGCAST_OT_retarget(bpy.types.Operator):
    """Run rigcast retarget with the current map and import the animated result"""

    bl_idname = "rigcast.retarget"
    bl_label = "Retarget"
    bl_options = {"REGISTER", "UNDO"}

    takes: CollectionProperty(type=bpy.types.OperatorFileListElement,
                              description="Marker takes, [{\"name\": path}, ...] "
                                          "(empty: the panel's)")
    params: CollectionProperty(type=bpy.types.OperatorFileListElement,
                               description="PCA parameter files (empty: the panel's)")
    basis: StringProperty(name="Basis", subtype="FILE_PATH", description="Empty: the panel's")
    speaker: StringProperty(name="Speaker", description="Empty: the panel's")
    map: StringProperty(name="Map", subtype="FILE_PATH",
                        description="A map file to use instead of the editor's current map")
    character: StringProperty(name="Character", subtype="FILE_PATH",
                              description="Empty: the panel's")
    solver: EnumProperty(name="Solver", items=[("PANEL", "Panel's", ""), ("MAP", "From map", "")]
                         + SOLVERS, default="PANEL")
    out: StringProperty(name="Output", subtype="FILE_PATH", description="Empty: the panel's")
    into: EnumProperty(name="Into", default="PANEL", items=[
        ("PANEL", "Panel's", ""),
        ("SCENE", "Scene's character", "Animate the map's mesh object (and its armature and the "
                  "meshes that move with it) already in the scene"),
        ("COPY", "A new copy", "Import the result as another character, the scene's untouched")])

    def _prepare(self, context):
        """(rigcast arguments, temp folder, output path); raises _Cancel."""
        s = map_editor.settings(context)
        character = self.character or s.character  # the scene is left as it is until success
        takes = _paths(self.takes, s.takes)
        params = _paths(self.params, s.params)
        if not character:
            raise _Cancel("choose the character file")
        if not takes and not params:
            raise _Cancel("choose marker takes or PCA parameter files")
        solver = s.solver_override if self.solver == "PANEL" else self.solver
        tmp = tempfile.mkdtemp(prefix="rigcast_retarget_")
        out = os.path.abspath(bpy.path.abspath(self.out or s.output or
                                               os.path.join(tmp, "result.glb")))
        if self.map:
            map_path = os.path.abspath(bpy.path.abspath(self.map))
        else:
            # The editor's map as it is now (its neutral take path is made relative to the
            # temp folder); the editor keeps pointing at the user's own file.
            map_path = os.path.join(tmp, "map.json")
            try:
                missing = map_editor.save_map(s, map_path, remember=False)
            except OSError as e:
                shutil.rmtree(tmp, ignore_errors=True)
                raise _Cancel(str(e))
            if missing:
                shutil.rmtree(tmp, ignore_errors=True)
                raise _Cancel("%d marker(s) without a point: %s"
                              % (len(missing), ", ".join(missing)))
        args = retarget_args(character, map_path, takes, params, self.basis or s.basis,
                             self.speaker or s.speaker, solver, out,
                             os.path.join(tmp, "report.json"))
        return args, tmp, out

    def _finish(self, context, tmp, out, stdout, stderr):
        """Imports the result after rigcast succeeded. The temp folder (map, report and, with
        the default output, the result itself once imported) is always removed; a chosen
        output file stays for the user."""
        s = map_editor.settings(context)
        copy = self.into == "COPY" or (self.into == "PANEL" and s.import_copy)
        target = None if copy else s.mesh_object
        if target is not None and context.scene.objects.get(target.name) != target:
            target = None  # the map's mesh was deleted or is in another scene
        try:
            if target is not None:
                layout, driven, _ = result_import.drive_scene(context, out, target)
                done = "drive %s" % ", ".join("'%s'" % o.name for o in driven)
            else:
                layout, _, _ = result_import.import_result(context, out)
                done = "imported as a new character" + (
                    "" if copy else " (the map's mesh is not in the scene)")
        except result_import.ImportFailed as e:  # the scene is as it was; names the file
            self.report({"ERROR"}, str(e))
            return {"CANCELLED"}
        finally:
            shutil.rmtree(tmp, ignore_errors=True)
        for line in runner.warnings(stderr):
            self.report({"WARNING"}, line)
        for line in runner.log_lines(stderr):  # per clip: frames, fit error, jitter
            self.report({"INFO"}, line)
        self.report({"INFO"}, "%d clip(s) from %s %s" % (len(layout), out, done))
        return {"FINISHED"}

    def _fail(self, tmp, message):
        shutil.rmtree(tmp, ignore_errors=True)
        self.report({"ERROR"}, message)
        return {"CANCELLED"}

    def execute(self, context):
        # Scripts (and redo): run rigcast to the end, then import.
        try:
            args, tmp, out = self._prepare(context)
        except _Cancel as e:
            self.report({"ERROR"}, str(e))
            return {"CANCELLED"}
        wm = context.window_manager
        wm.progress_begin(0, 100)
        try:
            stdout, stderr = runner.run(args, progress=runner.progress_ticker(wm, 90))
        except runner.RigcastError as e:
            return self._fail(tmp, str(e))
        finally:
            wm.progress_end()
        return self._finish(context, tmp, out, stdout, stderr)

    def invoke(self, context, event):
        # From the UI: rigcast runs in the background while Blender stays responsive; the status
        # bar shows the time it has been running.
        self._job = self._timer = None
        try:
            args, self._tmp, self._out = self._prepare(context)
        except _Cancel as e:
            self.report({"ERROR"}, str(e))
            return {"CANCELLED"}
        try:
            self._job = runner.Job(args)
        except runner.RigcastError as e:  # rigcast not found: the map's temp folder goes too
            return self._fail(self._tmp, str(e))
        wm = context.window_manager
        self._timer = wm.event_timer_add(0.2, window=context.window)
        wm.progress_begin(0, 100)
        wm.modal_handler_add(self)
        return {"RUNNING_MODAL"}

    def modal(self, context, event):
        if event.type == "ESC":
            self._job.kill()
            self._end_modal(context)
            return self._fail(self._tmp, "rigcast retarget cancelled")
        if event.type != "TIMER":
            return {"PASS_THROUGH"}
        wm = context.window_manager
        wm.progress_update(min(90, self._job.elapsed()))
        context.workspace.status_text_set("rigcast retarget: %.0f s (Esc cancels)"
                                          % self._job.elapsed())
        if self._job.running():
            return {"RUNNING_MODAL"}
        self._end_modal(context)
        try:
            stdout, stderr = self._job.result()
        except runner.RigcastError as e:
            return self._fail(self._tmp, str(e))
        return self._finish(context, self._tmp, self._out, stdout, stderr)

    def cancel(self, context):
        # Blender ends the modal operator itself (file load, window closed): stop rigcast and
        # clean up as Esc does.
        if self._job is not None and self._job.running():
            self._job.kill()
        self._end_modal(context)
        shutil.rmtree(self._tmp, ignore_errors=True)

    def _end_modal(self, context):
        wm = context.window_manager
        if self._timer is not None:
            try:
                wm.event_timer_remove(self._timer)
            except (ReferenceError, RuntimeError, ValueError):
                pass
            self._timer = None
            wm.progress_end()
        if context.workspace is not None:
            context.workspace.status_text_set(None)


class _Cancel(Exception):
    pass


class RIGCAST_OT_path_add(bpy.types.Operator):
    """Add a file to the list"""

    bl_idname = "rigcast.path_add"
    bl_label = "Add file"

    target: EnumProperty(items=[("takes", "Takes", ""), ("params", "PCA parameters", "")])
    filepath: StringProperty(subtype="FILE_PATH")

    def invoke(self, context, event):
        context.window_manager.fileselect_add(self)
        return {"RUNNING_MODAL"}

    def execute(self, context):
        item = getattr(map_editor.settings(context), self.target).add()
        item.path = self.filepath
        return {"FINISHED"}


class RIGCAST_OT_path_remove(bpy.types.Operator):
    """Remove the chosen file from the list"""

    bl_idname = "rigcast.path_remove"
    bl_label = "Remove file"

    target: EnumProperty(items=[("takes", "Takes", ""), ("params", "PCA parameters", "")])

    def execute(self, context):
        s = map_editor.settings(context)
        coll = getattr(s, self.target)
        index = s.active_take if self.target == "takes" else s.active_param
        if 0 <= index < len(coll):
            coll.remove(index)
        return {"FINISHED"}


class VIEW3D_PT_rigcast_retarget(bpy.types.Panel):
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "rigcast"
    bl_label = "Retarget"

    def draw(self, context):
        s = map_editor.settings(context)
        col = self.layout.column()
        col.prop(s, "character")
        for target, label, active in (("takes", "Marker takes", "active_take"),
                                      ("params", "PCA parameters", "active_param")):
            col.label(text=label)
            row = col.row()
            row.template_list("RIGCAST_UL_paths", target, s, target, s, active, rows=3)
            sub = row.column(align=True)
            sub.operator("rigcast.path_add", text="", icon="ADD").target = target
            sub.operator("rigcast.path_remove", text="", icon="REMOVE").target = target
        if len(s.params):
            col.prop(s, "basis")
            col.prop(s, "speaker")
        col.prop(s, "solver_override")
        col.prop(s, "output")
        col.prop(s, "import_copy")
        col.operator("rigcast.retarget", icon="PLAY")


classes = (RIGCAST_OT_retarget, RIGCAST_OT_path_add, RIGCAST_OT_path_remove,
           VIEW3D_PT_rigcast_retarget)


def register():
    for c in classes:
        bpy.utils.register_class(c)


def unregister():
    for c in reversed(classes):
        bpy.utils.unregister_class(c)
