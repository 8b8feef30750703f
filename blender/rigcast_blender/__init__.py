# rigcast for Blender: look at marker takes, place a character's correspondences, run
# `rigcast retarget` and get each clip back as an action on the NLA. Every file is read and
# every solve is done by the rigcast executable (one implementation of each format and solver);
# results come in through Blender's own glTF importer.

bl_info = {
    "name": "rigcast",
    "author": "rigcast contributors",
    "version": (0, 1, 0),
    "blender": (3, 4, 0),
    "location": "File > Import > rigcast marker take / rigcast result; View3D > Sidebar > rigcast",
    "description": "Facial marker takes, correspondence maps and retargeting with rigcast",
    "doc_url": "",
    "category": "Animation",
}

if "bpy" in locals():  # script reload (F8 / addon_utils): pick up edited modules
    import importlib

    for _m in (runner, take_import, result_import, map_editor, retarget):  # noqa: F821
        importlib.reload(_m)

import bpy  # noqa: E402
from bpy.props import StringProperty  # noqa: E402

from . import map_editor, result_import, retarget, runner, take_import  # noqa: E402,F401


class RigcastPreferences(bpy.types.AddonPreferences):
    bl_idname = __package__

    rigcast_path: StringProperty(
        name="rigcast executable",
        description="Path to the rigcast program (empty: the one on PATH)",
        subtype="FILE_PATH",
        default="",
    )

    def draw(self, context):
        self.layout.prop(self, "rigcast_path")


_modules = (take_import, result_import, map_editor, retarget)


def numpy_bool_shim():
    """Blender 3.4's own glTF importer uses numpy.bool, an alias NumPy 1.24 (Debian 12) removed:
    File > Import > glTF then fails with "module 'numpy' has no attribute 'bool'" and leaves a
    stray armature. With the add-on enabled the alias is back, for every importer."""
    try:
        import numpy
    except ImportError:
        return
    if not hasattr(numpy, "bool"):
        numpy.bool = bool


def register():
    numpy_bool_shim()
    bpy.utils.register_class(RigcastPreferences)
    for m in _modules:
        m.register()


def unregister():
    for m in reversed(_modules):
        m.unregister()
    bpy.utils.unregister_class(RigcastPreferences)
