# Installs the add-on from its zip and imports the sample takes: one empty per marker under an
# empty named after the take, a location key per frame where the marker was seen (gaps where it
# was not), positions equal to rigcast's own CSV output in metres after the axis change, scene
# rate and frame range from the take.
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import addon_test_util as u  # noqa: E402

import bpy  # noqa: E402

a = u.args()
u.install_addon(a)


def blender_from(up_axis, p):
    x, y, z = (v / 1000.0 for v in p)
    return (x, -z, y) if up_axis == "Y" else (x, y, z)


def check_take(path, up_axis, tmp):
    bpy.ops.wm.read_homefile(use_empty=True)
    summary, rows = u.take_csv(a, path, tmp)
    result = bpy.ops.import_scene.rigcast_take(filepath=path, up_axis=up_axis)
    u.check("FINISHED" in result, "import failed: %s" % result)
    name = os.path.splitext(os.path.basename(path))[0]
    root = bpy.data.objects.get(name)
    u.check(root is not None and root.type == "EMPTY", "no root empty named %s" % name)
    names = summary["markers"]
    u.check(len(bpy.data.objects) == len(names) + 1, "%d objects for %d markers"
            % (len(bpy.data.objects), len(names)))
    u.check(sorted(c.name for c in root.children) == sorted(names), "children are not the markers")
    first = summary["first_frame"]
    worst, keys_total, gaps = 0.0, 0, 0
    for n in names:
        obj = bpy.data.objects[n]
        u.check(obj.type == "EMPTY" and obj.parent == root, n + ": not an empty under the take")
        seen = [(first + j, blender_from(up_axis, r[n])) for j, r in enumerate(rows)
                if r[n] is not None]
        gaps += len(rows) - len(seen)
        fcs = {fc.array_index: fc for fc in obj.animation_data.action.fcurves
               if fc.data_path == "location"}
        u.check(sorted(fcs) == [0, 1, 2], n + ": location curves missing")
        for axis, fc in fcs.items():
            kps = fc.keyframe_points
            u.check(len(kps) == len(seen), "%s: %d keys, %d samples" % (n, len(kps), len(seen)))
            for kp, (frame, pos) in zip(kps, seen):
                u.check(kp.co[0] == frame, "%s: key at %g, sample at %d" % (n, kp.co[0], frame))
                worst = max(worst, abs(kp.co[1] - pos[axis]))
        keys_total += len(seen)
    scene = bpy.context.scene
    u.check(abs(scene.render.fps / scene.render.fps_base - summary["rate_hz"]) < 1e-9,
            "scene rate %g, take %g" % (scene.render.fps / scene.render.fps_base,
                                        summary["rate_hz"]))
    u.check((scene.frame_start, scene.frame_end) == (first, first + len(rows) - 1),
            "frame range %s" % ((scene.frame_start, scene.frame_end),))
    # A key is what Blender plays: evaluate one marker mid-take through the depsgraph too.
    mid = len(rows) // 2
    n = next(n for n in names if rows[mid][n] is not None)
    scene.frame_set(first + mid)
    got = bpy.data.objects[n].matrix_world.translation
    want = blender_from(up_axis, rows[mid][n])
    worst = max(worst, max(abs(g - w) for g, w in zip(got, want)))
    print("take_import_test: %s (%s up): %d markers, %d frames, %d keys, %d gaps, largest "
          "position difference %.3g m" % (name, up_axis, len(names), len(rows), keys_total, gaps,
                                          worst))
    u.check(worst < 1e-6, "positions differ by %g m" % worst)
    return gaps


with u.TempDir() as tmp:
    check_take(u.sample(a, "animface_cheeks.c3d"), "Y", tmp)
    check_take(u.sample(a, "animface_eyebrows.c3d"), "Z", tmp)
    # Gaps: blank some samples of a CSV take (a format rigcast reads) and import that.
    src = os.path.join(tmp, "gappy_src.csv")
    u.rigcast(a, "convert", u.sample(a, "animface_eyebrows.c3d"), src, "--frames", "0:200")
    with open(src) as f:
        lines = f.read().splitlines()
    for j in range(10, 60):  # marker 0 unseen on frames 9..58, marker 1 on odd frames
        fields = lines[j].split(",")
        fields[2:5] = ["", "", ""]
        if j % 2:
            fields[5:8] = ["", "", ""]
        lines[j] = ",".join(fields)
    gappy = os.path.join(tmp, "gappy.csv")
    with open(gappy, "w") as f:
        f.write("\n".join(lines) + "\n")
    before = check_take(src, "Y", tmp)
    gaps = check_take(gappy, "Y", tmp)
    u.check(gaps - before == 50 + 25, "%d more gaps, 75 blanked" % (gaps - before))
print("take_import_test: OK")
