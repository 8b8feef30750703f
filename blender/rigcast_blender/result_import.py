# File > Import > rigcast result: an animated glTF written by `rigcast retarget`, brought in by
# Blender's own glTF importer, then laid out for editing: one action per clip and animated
# datablock (shape keys, armature), as NLA strips one after another on a "rigcast" track.
import json
import os
import struct

import bpy
from bpy.props import StringProperty
from bpy_extras.io_utils import ImportHelper

from . import take_import

TRACK = "rigcast"


def gltf_json(path):
    """The glTF JSON of a .gltf or .glb (only the JSON chunk; no binary data is read)."""
    with open(path, "rb") as f:
        head = f.read(12)
        if head[:4] != b"glTF":
            f.seek(0)
            return json.loads(f.read().decode("utf-8"))
        length, kind = struct.unpack("<I4s", f.read(8))
        if kind != b"JSON":
            raise ValueError("%s: first GLB chunk is not JSON" % path)
        return json.loads(f.read(length).decode("utf-8"))


def round_rate(r):
    """Rates from float32 sample times carry rounding noise; 7 significant digits drop it (as
    rigcast's own readers do)."""
    if not (r > 0):
        return 0.0
    return float("%.7g" % r)


def clip_table(doc):
    """[(name, frames, rate_hz)] per animation, from the samplers' time accessors (count and
    max, which glTF requires on animation inputs)."""
    clips, taken = [], set()
    accessors = doc.get("accessors", [])
    for i, anim in enumerate(doc.get("animations", [])):
        frames, t_max = 0, 0.0
        for s in anim.get("samplers", []):
            acc = accessors[s["input"]]
            if acc["count"] > frames:
                frames = acc["count"]
                t_max = float(acc.get("max", [0.0])[0])
        rate = round_rate((frames - 1) / t_max) if frames > 1 and t_max > 0 else 0.0
        clips.append((_unused_name(taken, anim.get("name") or "Anim_%d" % i), frames, rate))
        taken.add(clips[-1][0])
    return clips


def _unused_name(taken, name):
    """The NLA track name Blender's importer gives an animation (unique, <= 63 bytes)."""
    stem, n = name, 0
    while True:
        cand = stem + ("" if n == 0 else ".%03d" % n)
        if len(cand.encode("utf-8")) > 63:
            stem = stem[:-1]
            continue
        if cand not in taken:
            return cand
        n += 1


def _animated_ids(objects):
    """The objects and shape-key datablocks among `objects` that have animation data."""
    ids = []
    for obj in objects:
        if obj.animation_data:
            ids.append(obj)
        keys = obj.data.shape_keys if obj.type == "MESH" and obj.data else None
        if keys is not None and keys.animation_data and keys not in ids:
            ids.append(keys)
    return ids


def arrange_nla(ids, clips, start_frame=1):
    """Replaces the importer's one-muted-track-per-animation with one track whose strips play the
    clips in file order. Returns [(clip name, first frame, last frame)]."""
    layout, cursor = [], start_frame
    for name, frames, _ in clips:
        layout.append((name, cursor, cursor + max(frames, 1) - 1))
        cursor += max(frames, 1)
    for idb in ids:
        ad = idb.animation_data
        by_track = {}
        for track in list(ad.nla_tracks):
            if track.name in (c[0] for c in clips) and track.strips:
                by_track[track.name] = track.strips[0].action
                ad.nla_tracks.remove(track)
        if not by_track:
            continue
        ad.action = None  # the NLA plays the clips; no active action on top
        track = ad.nla_tracks.new()
        track.name = TRACK
        for name, first, _last in layout:
            action = by_track.get(name)
            if action is None:
                continue
            # Clip time 0 is action frame 0; an action keyed later starts later in its slot.
            strip = track.strips.new(name, int(round(first + action.frame_range[0])), action)
            strip.name = name
    return layout


# The datablock kinds a glTF import can add; on failure the new ones are removed again.
_KINDS = ("objects", "actions", "meshes", "armatures", "materials", "images", "textures",
          "cameras", "lights", "collections", "shape_keys")


def _snapshot(scene):
    state = {"fps": scene.render.fps, "fps_base": scene.render.fps_base,
             "frame_start": scene.frame_start, "frame_end": scene.frame_end}
    for kind in _KINDS:
        coll = getattr(bpy.data, kind, None)
        if coll is not None:
            state[kind] = set(coll)
    return state


def _restore(scene, state):
    """Removes the datablocks added since `state` and puts the scene rate and range back."""
    for kind in _KINDS:  # objects first: they use the meshes, armatures, ...
        coll = getattr(bpy.data, kind, None)
        if coll is None or kind not in state or not hasattr(coll, "remove"):
            continue
        for idb in [d for d in coll if d not in state[kind]]:
            try:
                coll.remove(idb)
            except (RuntimeError, ReferenceError, TypeError):
                pass
    scene.render.fps = state["fps"]
    scene.render.fps_base = state["fps_base"]
    scene.frame_start = state["frame_start"]
    scene.frame_end = state["frame_end"]


def import_result(context, path):
    """Imports a rigcast glTF; returns (layout, new objects). Scene fps = the clips' rate.
    Any failure leaves the scene as it was (new datablocks removed, rate and range restored)
    and raises ImportFailed."""
    scene = context.scene
    state = _snapshot(scene)
    try:
        clips = clip_table(gltf_json(path))
        rates = {c[2] for c in clips if c[2] > 0}
        # The importer keys at time * scene fps: set the rate first so samples land on frames.
        if rates:
            take_import.set_scene_rate(scene, min(rates))
        from . import numpy_bool_shim

        numpy_bool_shim()  # in case another add-on or script removed it since register()
        result = bpy.ops.import_scene.gltf(filepath=path)
        if "FINISHED" not in result:
            raise RuntimeError("glTF import of %s failed" % path)
        new = [o for o in bpy.data.objects if o not in state["objects"]]
        layout = arrange_nla(_animated_ids(new), clips)
        if layout:
            scene.frame_start = layout[0][1]
            scene.frame_end = layout[-1][2]
        return layout, new, sorted(rates)
    except Exception as e:
        _restore(scene, state)
        if isinstance(e, (OSError, ValueError, RuntimeError)) and str(e):
            text = str(e)
        else:  # KeyError, IndexError, TypeError, ... from a malformed glTF
            text = "malformed glTF (%s: %s)" % (type(e).__name__, e)
        raise ImportFailed(text if path in text else "%s: %s" % (path, text)) from e


class ImportFailed(RuntimeError):
    """A rigcast result could not be imported; the scene is unchanged."""


class IMPORT_SCENE_OT_rigcast_result(bpy.types.Operator, ImportHelper):
    """Import an animated glTF written by rigcast retarget: one action per clip, as NLA strips"""

    bl_idname = "import_scene.rigcast_result"
    bl_label = "Import rigcast result"
    bl_options = {"REGISTER", "UNDO"}

    filename_ext = ".glb"
    filter_glob: StringProperty(default="*.glb;*.gltf", options={"HIDDEN"})

    def execute(self, context):
        try:
            layout, _, rates = import_result(context, self.filepath)
        except ImportFailed as e:
            self.report({"ERROR"}, str(e))
            return {"CANCELLED"}
        if len(rates) > 1:
            self.report({"WARNING"}, "clips have different rates %s; scene uses %g Hz"
                        % (rates, rates[0]))
        self.report({"INFO"}, "%s: %d clip(s)" % (os.path.basename(self.filepath), len(layout)))
        return {"FINISHED"}


def menu_func(self, context):
    self.layout.operator(IMPORT_SCENE_OT_rigcast_result.bl_idname,
                         text="rigcast result (.glb/.gltf)")


def register():
    bpy.utils.register_class(IMPORT_SCENE_OT_rigcast_result)
    bpy.types.TOPBAR_MT_file_import.append(menu_func)


def unregister():
    bpy.types.TOPBAR_MT_file_import.remove(menu_func)
    bpy.utils.unregister_class(IMPORT_SCENE_OT_rigcast_result)
