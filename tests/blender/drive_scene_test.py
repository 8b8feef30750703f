# Retarget drives the character already in the scene (issue 24): the user imports the character
# with Blender's own glTF importer, loads the map (its mesh object is found in the scene), and
# Retarget animates that mesh and its armature: no second copy, no new meshes, armatures,
# materials or images; a second run replaces the first's track (and its actions). What the
# scene's objects play equals what a copy imported from the same result plays (shape keys from
# the file's weights, the jaw bone from the copy), and a scene mesh that lacks one of the
# result's shape keys is refused with its name, the scene unchanged.
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import addon_test_util as u  # noqa: E402

import bpy  # noqa: E402

a = u.args()
u.install_addon(a)
glb = u.sample(a, "characters", "rocketbox_male_08.glb")
takes = [u.sample(a, "animface_cheeks.c3d"), u.sample(a, "animface_eyebrows.c3d")]
KINDS = ("objects", "meshes", "armatures", "materials", "images")


def counts():
    return {k: len(getattr(bpy.data, k)) for k in KINDS}


def tracks(idb):
    ad = idb.animation_data
    return [(t.name, [(st.name, st.frame_start, st.frame_end) for st in t.strips])
            for t in (ad.nla_tracks if ad else [])]


def retarget(out, **kw):
    return bpy.ops.rigcast.retarget(takes=[{"name": t} for t in takes], solver="hybrid",
                                    out=out, **kw)


u.check("FINISHED" in bpy.ops.import_scene.gltf(filepath=glb), "stock import")
s = bpy.context.scene.rigcast
u.check("FINISHED" in bpy.ops.rigcast.map_load(
    filepath=u.sample(a, "characters", "rocketbox_male_08.map.json")), "map_load")
face = s.mesh_object
u.check(face is not None, "the map's mesh was not found in the scene")
arm = next(o for o in bpy.context.scene.objects if o.type == "ARMATURE")
s.character = glb
before = counts()

with u.TempDir() as tmp:
    out = os.path.join(tmp, "r.glb")
    u.check("FINISHED" in retarget(out), "retarget into the scene failed")
    u.check(counts() == before, "the scene grew: %s, was %s" % (counts(), before))
    first = tracks(face.data.shape_keys)
    u.check(len(first) == 1 and first[0][0] == "rigcast" and len(first[0][1]) == 2,
            "shape-key tracks %s" % first)
    u.check(tracks(arm) == first, "armature tracks %s, shape keys %s" % (tracks(arm), first))
    u.check(len(bpy.data.actions) == 4, "actions %s" % [x.name for x in bpy.data.actions])

    # The weights Blender evaluates on the scene's mesh are the file's (json + struct here).
    doc, binary = u.read_glb(out)
    worst, checked, start = 0.0, 0, 1
    for anim in doc["animations"]:
        for ch in anim["channels"]:
            node = doc["nodes"][ch["target"]["node"]]
            if ch["target"]["path"] != "weights" or \
                    doc["meshes"][node["mesh"]]["name"] != s.mesh_name:
                continue
            smp = anim["samplers"][ch["sampler"]]
            times = u.accessor_floats(doc, binary, smp["input"])
            values = u.accessor_floats(doc, binary, smp["output"])
            names = doc["meshes"][node["mesh"]]["extras"]["targetNames"]
            for f in list(range(0, len(times), 37)) + [len(times) - 1]:
                bpy.context.scene.frame_set(start + f)
                for j, name in enumerate(names):
                    got = face.data.shape_keys.key_blocks[name].value
                    worst = max(worst, abs(got - values[f * len(names) + j]))
                    checked += 1
            frames = len(times)
        start += frames
    u.check(checked > 1000 and worst < 1e-4, "%d weights, worst %g" % (checked, worst))

    # A second run replaces the first: one track, its old actions gone.
    u.check("FINISHED" in retarget(out), "second retarget failed")
    u.check(tracks(face.data.shape_keys) == first and len(bpy.data.actions) == 4,
            "after a second run: %s, actions %s" % (tracks(face.data.shape_keys),
                                                   [x.name for x in bpy.data.actions]))

    # The old behaviour on request: a copy, which plays what the scene's objects play.
    u.check("FINISHED" in retarget(out, into="COPY"), "retarget as a copy failed")
    added = {k: counts()[k] - before[k] for k in KINDS}
    u.check(added["armatures"] == 1 and added["meshes"] >= 1, "the copy added %s" % added)
    copy_arm = next(o for o in bpy.data.objects if o.type == "ARMATURE" and o != arm)
    jaw = next(b.name for b in arm.pose.bones if "jaw" in b.name.lower())
    copy_face = next(o for o in bpy.data.objects if o.type == "MESH" and o != face and
                     o.data.shape_keys and o.data.shape_keys.animation_data)
    turn, diff = 0.0, 0.0
    for f in range(1, start, 53):
        bpy.context.scene.frame_set(f)
        m, c = arm.pose.bones[jaw].matrix_basis, copy_arm.pose.bones[jaw].matrix_basis
        turn = max(turn, m.to_quaternion().angle)
        diff = max(diff, max(abs(m[i][j] - c[i][j]) for i in range(4) for j in range(4)))
        for kb in face.data.shape_keys.key_blocks:
            diff = max(diff, abs(kb.value - copy_face.data.shape_keys.key_blocks[kb.name].value))
    u.check(turn > 0.02 and diff < 1e-5, "jaw turns %g rad; scene vs copy differ by %g"
            % (turn, diff))
    print("drive_scene_test: %d weights match the file (worst %.2g); jaw %s turns up to %.3f rad, "
          "scene and copy agree to %.2g" % (checked, worst, jaw, turn, diff))

    # A scene mesh without one of the result's shape keys: refused by name, scene unchanged.
    bpy.data.objects.remove(copy_face)
    bpy.data.objects.remove(copy_arm)
    kb = face.data.shape_keys.key_blocks[1]
    renamed, kb.name = kb.name, "renamed_by_user"
    state = (counts(), tracks(face.data.shape_keys), len(bpy.data.actions))
    try:
        retarget(out)
        raise AssertionError("a mesh lacking a shape key was driven")
    except RuntimeError as e:
        u.check(renamed in str(e) and "lacks 1" in str(e), "message: %s" % e)
        print("drive_scene_test: refused: %s" % str(e).strip())
    u.check((counts(), tracks(face.data.shape_keys), len(bpy.data.actions)) == state,
            "a refused result changed the scene")
print("drive_scene_test: OK")
