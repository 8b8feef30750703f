# File > Import > rigcast result: an animated glTF written by `rigcast retarget`, brought in by
# Blender's own glTF importer, then laid out for editing: one action per clip and animated
# datablock (shape keys, armature), as NLA strips one after another on a "rigcast" track.
import json
import os
import re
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


def _remove_added(state, keep=()):
    """Removes the datablocks added since `state`, but those in `keep`."""
    for kind in _KINDS:  # objects first: they use the meshes, armatures, ...
        coll = getattr(bpy.data, kind, None)
        if coll is None or kind not in state or not hasattr(coll, "remove"):
            continue
        for idb in [d for d in coll if d not in state[kind] and d not in keep]:
            try:
                coll.remove(idb)
            except (RuntimeError, ReferenceError, TypeError):
                pass


def _restore(scene, state):
    """Removes the datablocks added since `state` and puts the scene rate and range back."""
    _remove_added(state)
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


def _base(name):
    # Blender suffixes duplicate names (Face.001): the copy's objects carry the scene's names so.
    return re.sub(r"\.\d{3}$", "", name)


def _armature_of(obj):
    """The armature object that deforms `obj` (modifier first, else parent), or None."""
    for m in getattr(obj, "modifiers", []):
        if m.type == "ARMATURE" and m.object is not None:
            return m.object
    return obj.parent if obj.parent is not None and obj.parent.type == "ARMATURE" else None


def _counterpart(copy, mesh_object, scene_objects):
    """The scene object that plays `copy`'s part (an object the result's import made): the map's
    mesh for the copy of its mesh, its armature for the copy's armature, else the object of the
    same name (without Blender's .001) and kind: same vertex count for meshes, every bone for
    armatures. None when there is none."""
    if copy.type == "MESH" and mesh_object is not None and \
            _base(copy.data.name) == _base(mesh_object.data.name):
        return mesh_object
    if copy.type == "ARMATURE" and mesh_object is not None:
        arm = _armature_of(mesh_object)
        if arm is not None and _base(arm.name) == _base(copy.name):
            return arm
    for obj in scene_objects:
        if obj.type != copy.type or _base(obj.name) != _base(copy.name):
            continue
        if copy.type == "MESH" and len(obj.data.vertices) != len(copy.data.vertices):
            continue
        if copy.type == "ARMATURE" and \
                not {b.name for b in copy.data.bones} <= {b.name for b in obj.data.bones}:
            continue
        return obj
    return None


def _missing_paths(action, idb):
    """The channels of `action` that `idb` lacks (shape keys or bones by name)."""
    missing = []
    for fc in action.fcurves:
        m = re.match(r'(key_blocks|pose\.bones)\["(.+?)"\]', fc.data_path)
        if not m:
            continue
        have = idb.key_blocks if m.group(1) == "key_blocks" else idb.pose.bones
        if m.group(2) not in have and m.group(2) not in missing:
            missing.append(m.group(2))
    return missing


def _move_track(source, target):
    """`source`'s rigcast track (its clips as strips) onto `target`, replacing the track an
    earlier result left there (its actions are removed when nothing else uses them)."""
    ad = target.animation_data or target.animation_data_create()
    for track in [t for t in ad.nla_tracks if t.name == TRACK]:
        old = [st.action for st in track.strips if st.action is not None]
        ad.nla_tracks.remove(track)
        for action in old:
            if action.users == 0:
                bpy.data.actions.remove(action)
    ad.action = None
    track = ad.nla_tracks.new()
    track.name = TRACK
    for st in source.animation_data.nla_tracks[TRACK].strips:
        new = track.strips.new(st.name, int(round(st.frame_start)), st.action)
        new.name = st.name


def drive_scene(context, path, mesh_object):
    """Plays a rigcast result on the character already in the scene (the map's mesh object, the
    meshes that move with it, its armature) instead of adding a copy: the result is imported,
    its clips moved onto the scene's objects as they are (one "rigcast" NLA track each, which a
    later result replaces), and the imported copy removed. Returns (layout, driven objects,
    rates). Raises ImportFailed, the scene unchanged, when an animated part of the result has no
    counterpart in the scene or lacks a shape key or bone the result drives."""
    scene = context.scene
    state = _snapshot(scene)
    layout, new, rates = import_result(context, path)
    try:
        scene_objects = [o for o in scene.objects if o not in new]
        moves = []
        for copy in new:
            ids = [(copy, copy)] if copy.animation_data else []
            keys = copy.data.shape_keys if copy.type == "MESH" and copy.data else None
            if keys is not None and keys.animation_data:
                ids.append((copy, keys))
            for owner, idb in ids:
                if TRACK not in idb.animation_data.nla_tracks:
                    continue
                target = _counterpart(owner, mesh_object, scene_objects)
                if target is None:
                    raise RuntimeError("the result drives %s '%s', which is not in the scene "
                                       "(import the character first, or choose Import a copy)"
                                       % (owner.type.lower(), _base(owner.name)))
                tid = target if idb is owner else target.data.shape_keys
                if tid is None:
                    raise RuntimeError("'%s' has no shape keys; the result drives %d"
                                       % (target.name, len(idb.key_blocks) - 1))
                for st in idb.animation_data.nla_tracks[TRACK].strips:
                    missing = _missing_paths(st.action, tid)
                    if missing:
                        raise RuntimeError("'%s' lacks %d of the result's %s: %s" % (
                            target.name, len(missing),
                            "shape keys" if idb is not owner else "bones",
                            ", ".join(missing[:5]) + (" ..." if len(missing) > 5 else "")))
                moves.append((idb, tid, target))
        for idb, tid, _ in moves:
            _move_track(idb, tid)
        driven = []
        for _, _, target in moves:
            if target not in driven:
                driven.append(target)
        # The copy goes; the actions its clips became stay (the scene's objects play them).
        kept = {st.action for idb, _, _ in moves
                for st in idb.animation_data.nla_tracks[TRACK].strips}
        _remove_added(state, kept)
        return layout, driven, rates
    except Exception as e:
        _restore(scene, state)
        raise ImportFailed("%s: %s" % (path, e)) from e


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
