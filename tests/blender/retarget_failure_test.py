# A failing retarget (the map names a marker the take lacks): the operator reports rigcast's own
# message as an error and the scene is left as it was (same objects, actions, meshes, rate and
# frame range), both with a map file and with the editor's current map.
# Also the background job behind the Retarget button.
import copy
import json
import os
import sys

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

    expect_failure("map file", message, map=bad_map)
    # The editor's map is saved to a temp file for rigcast, so the message names that file;
    # the rest of it is rigcast's text as before.
    bpy.ops.rigcast.map_load(filepath=bad_map)
    before = u.scene_counts()
    expect_failure("editor map", message.split(bad_map, 1)[1])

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
print("retarget_failure_test: OK")
