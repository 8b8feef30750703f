# Imports a glTF/GLB with Blender's own importer and dumps what came in as JSON: actions with
# their F-curves and keys, shape keys per mesh, armatures. Run headless:
#   blender -b --factory-startup --python-exit-code 1 --python blender_gltf_dump.py -- IN OUT.json
import json
import sys

import numpy

numpy.bool = bool  # Blender 3.4's glTF importer still uses the removed alias

import bpy  # noqa: E402

argv = sys.argv[sys.argv.index("--") + 1:]
src, out = argv[0], argv[1]

bpy.ops.wm.read_factory_settings(use_empty=True)
result = bpy.ops.import_scene.gltf(filepath=src)
if "FINISHED" not in result:
    raise RuntimeError("glTF import failed: %s" % (result,))

dump = {"fps": bpy.context.scene.render.fps, "actions": [], "meshes": [], "armatures": []}
for action in bpy.data.actions:
    curves = []
    for fc in action.fcurves:
        keys = [[kp.co[0], kp.co[1]] for kp in fc.keyframe_points]
        curves.append({"data_path": fc.data_path, "index": fc.array_index, "keys": keys})
    dump["actions"].append({"name": action.name, "frame_range": list(action.frame_range),
                            "fcurves": curves})
for obj in bpy.data.objects:
    if obj.type == "MESH":
        keys = obj.data.shape_keys
        dump["meshes"].append({
            "object": obj.name,
            "vertices": len(obj.data.vertices),
            "shape_keys": [k.name for k in keys.key_blocks] if keys else [],
            "shape_key_user": keys.user.name if keys else None,
            "shape_key_datablock": keys.name if keys else None,
        })
    elif obj.type == "ARMATURE":
        dump["armatures"].append({"object": obj.name,
                                  "bones": [b.name for b in obj.data.bones]})
with open(out, "w") as f:
    json.dump(dump, f)
print("blender_gltf_dump: %d actions, %d meshes, %d armatures" %
      (len(dump["actions"]), len(dump["meshes"]), len(dump["armatures"])))
