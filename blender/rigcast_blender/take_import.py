# File > Import > rigcast marker take: one empty per marker, keyed per frame, under an empty named
# after the take. rigcast reads the take (C3D, TRC, CSV) and writes it as a wide CSV with the
# shortest text that reads back to the same double, so the values here are exactly rigcast's.
import csv
import os
import tempfile

import bpy
from bpy.props import EnumProperty, FloatProperty, StringProperty
from bpy_extras.io_utils import ImportHelper

from . import runner

AXES = [
    ("Y", "Y up", "The take is Y-up (as glTF): x, y, z -> Blender x, -z, y"),
    ("Z", "Z up", "The take is Z-up (as Blender): coordinates are kept"),
]


def to_blender(up_axis):
    """Maps a take position (metres) to Blender's Z-up frame."""
    if up_axis == "Y":
        return lambda x, y, z: (x, -z, y)
    return lambda x, y, z: (x, y, z)


def set_scene_rate(scene, rate_hz):
    """fps is an integer in Blender; fps_base carries the rest (59.94 Hz = 60 / 1.001)."""
    if not (rate_hz > 0):
        return
    fps = max(1, int(round(rate_hz)))
    scene.render.fps = fps
    scene.render.fps_base = fps / rate_hz


def read_take(path):
    """(summary, rows): rigcast's info --json summary and, per frame, one (x, y, z) tuple in mm or
    None per marker."""
    summary = runner.info(path)
    with tempfile.TemporaryDirectory(prefix="rigcast_take_") as tmp:
        csv_path = os.path.join(tmp, "take.csv")
        runner.run(["convert", path, csv_path])
        with open(csv_path, newline="", encoding="utf-8") as f:
            reader = csv.reader(f)
            header = next(reader)
            names = summary["markers"]
            # frame,time,<m>_x,<m>_y,<m>_z,... in the summary's marker order (io/wide_csv.h).
            expected = ["frame", "time"] + [n + s for n in names for s in ("_x", "_y", "_z")]
            if header != expected:
                raise runner.RigcastError("%s: unexpected CSV header from rigcast convert" % path)
            rows = []
            for r in reader:
                frame = []
                for i in range(len(names)):
                    c = r[2 + 3 * i: 5 + 3 * i]
                    frame.append(None if "" in c else (float(c[0]), float(c[1]), float(c[2])))
                rows.append(frame)
    return summary, rows


def import_take(context, path, up_axis="Y", marker_size=0.005):
    """Creates the take's empties and keys; returns the root empty."""
    summary, rows = read_take(path)
    names = summary["markers"]
    first = int(summary.get("first_frame", 1))
    axis = to_blender(up_axis)
    take_name = os.path.splitext(os.path.basename(path))[0]
    collection = context.collection or context.scene.collection

    root = bpy.data.objects.new(take_name, None)
    root.empty_display_type = "PLAIN_AXES"
    root.empty_display_size = 0.05
    root["rigcast_take"] = os.path.abspath(path)
    root["rigcast_up_axis"] = up_axis
    root["rigcast_first_frame"] = first
    collection.objects.link(root)

    for i, name in enumerate(names):
        empty = bpy.data.objects.new(name, None)
        empty.empty_display_type = "SPHERE"
        empty.empty_display_size = marker_size
        empty.parent = root
        collection.objects.link(empty)
        # Missing samples get no key (a gap), never a zero position.
        keys = [(first + j, axis(*(v / 1000.0 for v in frame[i])))
                for j, frame in enumerate(rows) if frame[i] is not None]
        if not keys:
            continue
        empty.location = keys[0][1]
        action = bpy.data.actions.new(take_name + "_" + name)
        empty.animation_data_create().action = action
        for a in range(3):
            if hasattr(action, "fcurve_ensure_for_datablock"):  # 4.4+: slotted actions
                fc = action.fcurve_ensure_for_datablock(empty, "location", index=a,
                                                        group_name=name)
            else:
                fc = action.fcurves.new("location", index=a, action_group=name)
            fc.keyframe_points.add(len(keys))
            co = [0.0] * (2 * len(keys))
            co[0::2] = [k[0] for k in keys]
            co[1::2] = [k[1][a] for k in keys]
            fc.keyframe_points.foreach_set("co", co)
            # Samples, not poses: straight lines between them, no bezier overshoot.
            for kp in fc.keyframe_points:
                kp.interpolation = "LINEAR"
            fc.update()

    scene = context.scene
    set_scene_rate(scene, float(summary.get("rate_hz", 0)))
    if rows:
        scene.frame_start = first
        scene.frame_end = first + len(rows) - 1
    return root


class IMPORT_SCENE_OT_rigcast_take(bpy.types.Operator, ImportHelper):
    """Import a marker take (C3D, TRC or CSV) as keyed empties, read by rigcast"""

    bl_idname = "import_scene.rigcast_take"
    bl_label = "Import rigcast marker take"
    bl_options = {"REGISTER", "UNDO"}

    filename_ext = ".c3d"
    filter_glob: StringProperty(default="*.c3d;*.trc;*.csv", options={"HIDDEN"})
    up_axis: EnumProperty(name="Up axis", items=AXES, default="Y")
    marker_size: FloatProperty(name="Marker size", default=0.005, min=0.0001, unit="LENGTH")

    def execute(self, context):
        try:
            root = import_take(context, self.filepath, self.up_axis, self.marker_size)
        except runner.RigcastError as e:
            self.report({"ERROR"}, str(e))
            return {"CANCELLED"}
        self.report({"INFO"}, "%s: %d markers" % (root.name, len(root.children)))
        return {"FINISHED"}


def menu_func(self, context):
    self.layout.operator(IMPORT_SCENE_OT_rigcast_take.bl_idname,
                         text="rigcast marker take (.c3d/.trc/.csv)")


def register():
    bpy.utils.register_class(IMPORT_SCENE_OT_rigcast_take)
    bpy.types.TOPBAR_MT_file_import.append(menu_func)


def unregister():
    bpy.types.TOPBAR_MT_file_import.remove(menu_func)
    bpy.utils.unregister_class(IMPORT_SCENE_OT_rigcast_take)

