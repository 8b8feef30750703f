# The retarget operator on the two sample takes with the sample map: rigcast writes a 2-clip
# glTF, the add-on imports it as 2 actions on 2 NLA strips played one after the other, and what
# Blender evaluates on the shape keys equals the weights in the file (read here with json +
# struct, not by the add-on or Blender's importer). Then bones (hybrid) and PCA parameters.
import json
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import addon_test_util as u  # noqa: E402

import bpy  # noqa: E402

a = u.args()
u.install_addon(a)
takes = [u.sample(a, "animface_cheeks.c3d"), u.sample(a, "animface_eyebrows.c3d")]
with open(u.sample(a, "characters", "rocketbox_male_08.map.json")) as f:
    sample_map = json.load(f)

with u.TempDir() as tmp:
    out = os.path.join(tmp, "result.glb")
    result = bpy.ops.rigcast.retarget(
        takes=[{"name": t} for t in takes],
        map=u.sample(a, "characters", "rocketbox_male_08.map.json"),
        character=u.sample(a, "characters", "rocketbox_male_08.glb"), out=out)
    u.check("FINISHED" in result, "retarget failed: %s" % result)

    doc, binary = u.read_glb(out)
    u.check(len(doc["animations"]) == 2, "%d animations written" % len(doc["animations"]))
    # Per clip: its frames and, per (mesh, target name), the written weight of every frame.
    clips = []
    for anim in doc["animations"]:
        weights, frames, rate = {}, 0, 0.0
        for ch in anim["channels"]:
            if ch["target"]["path"] != "weights":
                continue
            s = anim["samplers"][ch["sampler"]]
            times = u.accessor_floats(doc, binary, s["input"])
            values = u.accessor_floats(doc, binary, s["output"])
            mesh = doc["meshes"][doc["nodes"][ch["target"]["node"]]["mesh"]]
            names = mesh["extras"]["targetNames"]
            k = len(names)
            u.check(len(values) == k * len(times), "weights: %d values" % len(values))
            for t, name in enumerate(names):
                weights[(mesh["name"], name)] = values[t::k]
            frames = len(times)
            rate = (len(times) - 1) / times[-1]
        clips.append((anim["name"], frames, rate, weights))

    actions = list(bpy.data.actions)
    u.check(len(actions) == 2, "%d actions: %s" % (len(actions), [x.name for x in actions]))
    keyed = [o for o in bpy.data.objects if o.type == "MESH" and o.data.shape_keys and
             o.data.shape_keys.animation_data]
    u.check(len(keyed) == 1, "%d meshes with animated shape keys" % len(keyed))
    obj = keyed[0]
    ad = obj.data.shape_keys.animation_data
    u.check(ad.action is None, "an active action is left over the NLA")
    strips = [s for tr in ad.nla_tracks for s in tr.strips]
    u.check(len(ad.nla_tracks) == 1 and len(strips) == 2,
            "%d tracks, %d strips" % (len(ad.nla_tracks), len(strips)))
    scene = bpy.context.scene
    u.check(abs(scene.render.fps / scene.render.fps_base - clips[0][2]) < 1e-3,
            "scene at %g fps, clips at %g Hz" % (scene.render.fps / scene.render.fps_base,
                                                 clips[0][2]))
    start, worst, checked, largest = 1, 0.0, 0, 0.0
    for strip, (name, frames, _rate, weights) in zip(strips, clips):
        u.check(strip.action.name.startswith(name), "strip %s plays %s" % (name, strip.action.name))
        u.check((strip.frame_start, strip.frame_end) == (start, start + frames - 1),
                "%s: strip %g..%g, expected %d..%d" % (name, strip.frame_start, strip.frame_end,
                                                       start, start + frames - 1))
        # Every 7th frame and the last: the NLA's value of every shape key of the mesh.
        for f in list(range(0, frames, 7)) + [frames - 1]:
            scene.frame_set(start + f)
            for (mesh, target), w in weights.items():
                u.check(mesh == obj.data.name.split(".")[0], "weights for mesh %s" % mesh)
                got = obj.data.shape_keys.key_blocks[target].value
                worst = max(worst, abs(got - w[f]))
                largest = max(largest, abs(w[f]))
                checked += 1
        start += frames
    u.check((scene.frame_start, scene.frame_end) == (1, start - 1),
            "scene frames %d..%d" % (scene.frame_start, scene.frame_end))
    print("result_import_test: 2 clips (%s), %d weights compared (largest %.3g), largest "
          "difference %.3g" % (", ".join("%s %d frames" % (c[0], c[1]) for c in clips), checked,
                               largest, worst))
    u.check(largest > 0.05, "the clips barely move the face (largest weight %g)" % largest)
    u.check(worst < 1e-4, "weights differ by %g" % worst)

    # Bones driven too (hybrid: the jaw, then shapes): per clip an armature action and a
    # shape-key action, each datablock with one track whose strips have the same frame ranges.
    bpy.ops.wm.read_homefile(use_empty=True)
    result = bpy.ops.rigcast.retarget(
        takes=[{"name": t} for t in takes],
        map=u.sample(a, "characters", "rocketbox_male_08.map.json"),
        character=u.sample(a, "characters", "rocketbox_male_08.glb"), solver="hybrid",
        out=os.path.join(tmp, "hybrid.glb"))
    u.check("FINISHED" in result, "hybrid retarget failed: %s" % result)
    u.check(len(bpy.data.actions) == 4, "hybrid: %s" % [x.name for x in bpy.data.actions])
    arm = next(o for o in bpy.data.objects if o.type == "ARMATURE")
    mesh = next(o for o in bpy.data.objects if o.type == "MESH" and o.data.shape_keys and
                o.data.shape_keys.animation_data)
    ranges = []
    for idb in (arm, mesh.data.shape_keys):
        ad = idb.animation_data
        u.check(ad.action is None and len(ad.nla_tracks) == 1, "%s: tracks" % idb.name)
        ranges.append([(st.name, st.frame_start, st.frame_end) for st in ad.nla_tracks[0].strips])
    want = [(c[0], float(b), float(b + c[1] - 1)) for c, b in zip(clips, (1, 1 + clips[0][1]))]
    u.check(ranges == [want, want], "hybrid strips %s, expected %s" % (ranges, want))
    print("result_import_test: hybrid: armature and shape-key strips %s" % want)

    # PCA parameters (the synthesizer path): a basis from both takes, the cheeks take projected,
    # retargeted from the parameters with the basis and a speaker's mean.
    basis, params = os.path.join(tmp, "basis.json"), os.path.join(tmp, "cheeks_k33.f32")
    u.rigcast(a, "pca", "fit", "--speaker", "cheeks=" + takes[0], "--speaker",
              "eyebrows=" + takes[1], "--stabilize", ",".join(sample_map["stabilize"]),
              "--drop", "Leye_.*|Reye_.*", "--out", basis)
    u.rigcast(a, "pca", "project", "--basis", basis, "--markers", takes[0], "--k", "33",
              "--out", params)
    bpy.ops.wm.read_homefile(use_empty=True)
    out = os.path.join(tmp, "pca.glb")
    result = bpy.ops.rigcast.retarget(
        params=[{"name": params}], basis=basis, speaker="cheeks",
        map=u.sample(a, "characters", "rocketbox_male_08.map.json"),
        character=u.sample(a, "characters", "rocketbox_male_08.glb"), out=out)
    u.check("FINISHED" in result, "retarget from parameters failed: %s" % result)
    pdoc = u.read_glb(out)[0]
    frames = pdoc["accessors"][pdoc["animations"][0]["samplers"][0]["input"]]["count"]
    strips = [st for o in bpy.data.shape_keys if o.animation_data
              for tr in o.animation_data.nla_tracks for st in tr.strips]
    u.check(len(bpy.data.actions) == 1 and [(st.frame_start, st.frame_end) for st in strips] ==
            [(1, frames)], "from parameters: %s" % [(st.name, st.frame_start, st.frame_end)
                                                     for st in strips])
    print("result_import_test: from PCA parameters: 1 clip, %d frames" % frames)
print("result_import_test: OK")
