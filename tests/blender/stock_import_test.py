# Blender's own File > Import > glTF with the add-on enabled (issue 24): on NumPy >= 1.24 it
# works, where without the add-on Blender 3.4's importer fails on numpy.bool. Does not use
# addon_test_util, which restores the alias itself.
import os
import sys

import numpy

import bpy

argv = sys.argv[sys.argv.index("--") + 1:]
opts = dict(zip(argv[::2], argv[1::2]))
glb = os.path.join(opts["--source"], "samples", "characters", "rocketbox_male_08.glb")


def check(cond, msg):
    if not cond:
        raise AssertionError(msg)


def armatures():
    return [o for o in bpy.data.objects if o.type == "ARMATURE"]


bpy.ops.wm.read_factory_settings(use_empty=True)
if hasattr(numpy, "bool"):
    del numpy.bool  # as NumPy 1.24 ships (older NumPy only deprecates it)
try:
    failed = "FINISHED" not in bpy.ops.import_scene.gltf(filepath=glb)
except (RuntimeError, AttributeError) as e:
    failed = "bool" in str(e)
check(failed, "without the add-on Blender 3.4's glTF importer was expected to fail on numpy.bool")

bpy.ops.wm.read_factory_settings(use_empty=True)
bpy.ops.preferences.addon_install(filepath=os.path.abspath(opts["--zip"]), overwrite=True)
bpy.ops.preferences.addon_enable(module="rigcast_blender")
check(hasattr(numpy, "bool"), "enabling the add-on did not restore numpy.bool")
result = bpy.ops.import_scene.gltf(filepath=glb)
check("FINISHED" in result, "stock glTF import failed with the add-on enabled: %s" % result)
check(len(armatures()) == 1, "expected one armature, found %d" % len(armatures()))
meshes = [o for o in bpy.data.objects if o.type == "MESH"]
check(any(o.data.shape_keys and len(o.data.shape_keys.key_blocks) > 60 for o in meshes),
      "the character's 67 shape keys did not come in")
print("stock glTF import with the add-on: ok (%d objects)" % len(bpy.data.objects))
