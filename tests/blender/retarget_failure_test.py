# A failing retarget (the map names a marker the take lacks): the operator reports rigcast's own
# message as an error and the scene is left as it was (same objects, actions, meshes, rate and
# frame range), both with a map file and with the editor's current map.
# Also the background job behind the Retarget button. An import that fails after rigcast
# succeeded (broken clip table, a failure after Blender's importer ran) leaves the scene as it
# was too, and no run leaves a rigcast_retarget_* temp folder behind (success with the default
# output, rigcast failures, import failures, rigcast not found).
import copy
import json
import os
import sys
import tempfile

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import addon_test_util as u  # noqa: E402

import bpy  # noqa: E402

a = u.args()
u.install_addon(a)
character = u.sample(a, "characters", "rocketbox_male_08.glb")
take = u.sample(a, "animface_cheeks.c3d")
with open(u.sample(a, "characters", "rocketbox_male_08.map.json")) as f:
    sample = json.load(f)

with u.TempDir() as tmp:
    # The add-on's temp folders go here, so leftovers can be counted.
    tempfile.tempdir = os.path.join(tmp, "addon_tmp")
    os.makedirs(tempfile.tempdir)

    def leftovers():
        return sorted(os.listdir(tempfile.tempdir))

    bad = copy.deepcopy(sample)
    bad["markers"].append({"name": "NoSuchMarker", "vertex": 0})
    bad["neutral"]["take"] = take
    bad_map = os.path.join(tmp, "bad.json")
    with open(bad_map, "w") as f:
        json.dump(bad, f)
    # rigcast's message for this input, from rigcast itself.
    p = u.rigcast(a, "retarget", "--character", character, "--map", bad_map, "--markers", take,
                  "--out", os.path.join(tmp, "cli.glb"), expect_ok=False)
    u.check(p.returncode == 2, "rigcast exit code %d" % p.returncode)
    message = p.stderr.strip()
    u.check(message.startswith("rigcast: ") and "NoSuchMarker" in message, message)

    # Something in the scene to keep: a take and a character.
    bpy.ops.import_scene.rigcast_take(filepath=u.sample(a, "animface_eyebrows.c3d"))
    bpy.ops.import_scene.gltf(filepath=character)
    before = u.scene_counts()

    def expect_failure(label, expected, **kw):
        try:
            r = bpy.ops.rigcast.retarget(takes=[{"name": take}], character=character, **kw)
        except RuntimeError as e:  # an operator's ERROR report becomes this in a script
            shown = str(e)
        else:
            raise AssertionError("%s: retarget did not fail: %s" % (label, r))
        print("retarget_failure_test: %s: Blender shows %r" % (label, shown))
        u.check(expected in shown,
                "%s: rigcast said %r, Blender shows %r" % (label, expected, shown))
        after = u.scene_counts()
        u.check(after == before, "%s: scene changed:\n%s\n%s" % (label, before, after))
        u.check(not leftovers(), "%s: temp folders left: %s" % (label, leftovers()))

    expect_failure("map file", message, map=bad_map)
    # The editor's map is saved to a temp file for rigcast, so the message names that file;
    # the rest of it is rigcast's text as before.
    bpy.ops.rigcast.map_load(filepath=bad_map)
    before = u.scene_counts()
    expect_failure("editor map", message.split(bad_map, 1)[1])

    # rigcast succeeds, the import fails: nothing of the import stays, rate and range restored.
    from rigcast_blender import result_import

    good = copy.deepcopy(sample)
    good["neutral"]["take"] = take
    good_map = os.path.join(tmp, "good.json")
    with open(good_map, "w") as f:
        json.dump(good, f)
    scene = bpy.context.scene
    scene.render.fps, scene.render.fps_base = 24, 1.0
    scene.frame_start, scene.frame_end = 3, 77

    def full_state():
        return (u.scene_counts(), scene.render.fps_base,
                {k: sorted(x.name for x in getattr(bpy.data, k))
                 for k in ("objects", "actions", "meshes", "armatures", "materials", "images",
                           "shape_keys")})

    before = u.scene_counts()
    full = full_state()
    real_gltf_json, real_arrange = result_import.gltf_json, result_import.arrange_nla

    def broken_clip_table(path):  # a sampler input past the accessors: IndexError
        doc = real_gltf_json(path)
        doc["animations"][0]["samplers"][0]["input"] = len(doc["accessors"]) + 5
        return doc

    def missing_count(path):  # KeyError
        doc = real_gltf_json(path)
        del doc["accessors"][doc["animations"][0]["samplers"][0]["input"]]["count"]
        return doc

    def after_import(ids, clips, start_frame=1):  # fails once Blender's importer has run
        raise TypeError("simulated failure after the glTF import")

    for label, name, patch, expected in (
            ("broken clip table", "gltf_json", broken_clip_table, "IndexError"),
            ("missing count", "gltf_json", missing_count, "KeyError"),
            ("after import", "arrange_nla", after_import, "simulated failure")):
        setattr(result_import, name, patch)
        try:
            expect_failure(label, expected, map=good_map)
        finally:
            result_import.gltf_json, result_import.arrange_nla = real_gltf_json, real_arrange
        u.check(full_state() == full, "%s: scene changed:\n%s\n%s" % (label, full, full_state()))
    # A chosen output file is the user's: it stays after a failed import.
    kept_out = os.path.join(tmp, "kept.glb")
    result_import.arrange_nla = after_import
    try:
        expect_failure("chosen output", "simulated failure", map=good_map, out=kept_out)
    finally:
        result_import.arrange_nla = real_arrange
    u.check(os.path.exists(kept_out), "the chosen output was removed")

    # Success with the default output: imported, then its temp folder is removed.
    r = bpy.ops.rigcast.retarget(takes=[{"name": take}], character=character, map=good_map)
    u.check("FINISHED" in r, "retarget: %s" % r)
    u.check(len(bpy.data.actions) > len(before["actions"]), "nothing imported")
    u.check(not leftovers(), "success left temp folders: %s" % leftovers())
    print("retarget_failure_test: import failures leave the scene and no temp folder; success "
          "with the default output leaves no temp folder")

    # rigcast not found: the editor map's temp folder is removed (script and button paths).
    prefs = bpy.context.preferences.addons["rigcast_blender"].preferences
    prefs.rigcast_path = os.path.join(tmp, "no_such_rigcast")
    before = u.scene_counts()
    expect_failure("rigcast missing", "no_such_rigcast")
    try:
        bpy.ops.rigcast.retarget("INVOKE_DEFAULT", takes=[{"name": take}], character=character)
        raise AssertionError("invoke without rigcast did not fail")
    except RuntimeError as e:
        print("retarget_failure_test: button without rigcast: %s" % str(e).strip())
    u.check(not leftovers(), "invoke without rigcast left temp folders: %s" % leftovers())
    prefs.rigcast_path = a.rigcast

    # The background job the Retarget button polls (the modal path needs a window, which
    # headless Blender has not): the same message, and output as run() gives it.
    import time
    from rigcast_blender import runner

    job = runner.Job(["retarget", "--character", character, "--map", bad_map, "--markers", take,
                      "--out", os.path.join(tmp, "job.glb")])
    while job.running():
        time.sleep(0.05)
    try:
        job.result()
        raise AssertionError("the job did not fail")
    except runner.RigcastError as e:
        u.check(str(e) == message, "job: %r, rigcast: %r" % (str(e), message))
    job = runner.Job(["info", take, "--json"])
    while job.running():
        time.sleep(0.05)
    u.check(json.loads(job.result()[0])["markers"] == json.loads(
        u.rigcast(a, "info", take, "--json").stdout)["markers"], "job output")
    # A good run: what rigcast wrote comes as log lines (stderr), without progress lines;
    # stdout is empty.
    good_map = u.sample(a, "characters", "rocketbox_male_08.map.json")
    out, err = runner.run(["retarget", "--character", character, "--map", good_map, "--markers",
                           take, "--out",
                           os.path.join(tmp, "good.glb")])
    u.check(out == "", "retarget printed on stdout: %r" % out)
    u.check(any("good.glb" in line for line in runner.log_lines(err)),
            "no log line names the output: %r" % err)
    u.check(not any(w.startswith("rigcast:") for w in runner.warnings(err)), "warning prefix")
    u.check("frames/s" not in err, "progress lines reached the add-on: %r" % err)
print("retarget_failure_test: OK")
