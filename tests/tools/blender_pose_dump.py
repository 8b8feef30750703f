# Imports a glTF/GLB with Blender's own importer and dumps, for one bone, what the armature's
# action does: the rotation F-curves of the pose bone (data path, key count) and, at every
# `stride`-th key, the bone's world rotation relative to its rest world rotation (w, x, y, z,
# Blender's Z-up world), evaluated by Blender from those F-curves. Run headless:
#   blender -b --factory-startup --python-exit-code 1 --python blender_pose_dump.py -- \
#       IN BONE STRIDE OUT.json
import json
import sys

import numpy

numpy.bool = bool  # Blender 3.4's glTF importer still uses the removed alias

import bpy  # noqa: E402

argv = sys.argv[sys.argv.index("--") + 1:]
src, bone_name, stride, out = argv[0], argv[1], int(argv[2]), argv[3]

bpy.ops.wm.read_factory_settings(use_empty=True)
result = bpy.ops.import_scene.gltf(filepath=src)
if "FINISHED" not in result:
    raise RuntimeError("glTF import failed: %s" % (result,))

arm = next(o for o in bpy.data.objects if o.type == "ARMATURE")
if bone_name not in arm.pose.bones:
    raise RuntimeError("no bone %r in %s" % (bone_name, [b.name for b in arm.data.bones]))
path = 'pose.bones["%s"].rotation_quaternion' % bone_name
action = None
for a in bpy.data.actions:
    if any(fc.data_path == path for fc in a.fcurves):
        action = a
if action is None:
    raise RuntimeError("no action animates %s" % path)
arm.animation_data_create()
arm.animation_data.action = action
curves = [fc for fc in action.fcurves if fc.data_path == path]
curves.sort(key=lambda fc: fc.array_index)
frames = [kp.co[0] for kp in curves[0].keyframe_points]

pb = arm.pose.bones[bone_name]
rest = (arm.matrix_world @ pb.bone.matrix_local).to_quaternion()
samples = []
scene = bpy.context.scene
for i in range(0, len(frames), stride):
    f = frames[i]
    scene.frame_set(int(f), subframe=f - int(f))
    world = (arm.matrix_world @ pb.matrix).to_quaternion()
    rel = world @ rest.inverted()
    samples.append({"key": i, "frame": f, "relative": [rel.w, rel.x, rel.y, rel.z]})
dump = {"action": action.name, "fps": scene.render.fps, "armature": arm.name,
        "fcurves": [{"data_path": fc.data_path, "index": fc.array_index,
                     "keys": len(fc.keyframe_points)} for fc in curves],
        "samples": samples}
with open(out, "w") as fh:
    json.dump(dump, fh)
print("blender_pose_dump: %s, %d keys, %d samples" % (action.name, len(frames), len(samples)))
