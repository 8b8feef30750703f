# Shared by the add-on tests (run inside Blender by run_blender.sh): arguments, installing the
# add-on from its zip, running rigcast, and reading what rigcast wrote without the add-on's code.
import argparse
import csv
import json
import os
import shutil
import struct
import subprocess
import sys
import tempfile

import numpy

numpy.bool = bool  # Blender 3.4's glTF importer still uses the removed alias

import bpy  # noqa: E402


def args():
    p = argparse.ArgumentParser()
    p.add_argument("--zip", required=True)
    p.add_argument("--rigcast", required=True)
    p.add_argument("--source", required=True)
    return p.parse_args(sys.argv[sys.argv.index("--") + 1:])


def check(cond, msg):
    if not cond:
        raise AssertionError(msg)


class TempDir:
    def __enter__(self):
        self.path = tempfile.mkdtemp(prefix="rigcast_blender_test_")
        return self.path

    def __exit__(self, *exc):
        # With $RIGCAST_KEEP_GLTF, the glTF files written here are kept for the three.js test
        # (tests/three), under blender.<script>/.
        keep = os.environ.get("RIGCAST_KEEP_GLTF")
        if keep:
            script = sys.argv[sys.argv.index("--python") + 1] if "--python" in sys.argv else "x"
            to = os.path.join(keep, "blender." + os.path.splitext(os.path.basename(script))[0])
            for root, _, names in os.walk(self.path):
                for n in names:
                    if os.path.splitext(n)[1] in (".glb", ".gltf", ".bin"):
                        rel = os.path.relpath(os.path.join(root, n), self.path)
                        os.makedirs(os.path.dirname(os.path.join(to, rel)), exist_ok=True)
                        shutil.copyfile(os.path.join(root, n), os.path.join(to, rel))
        shutil.rmtree(self.path, ignore_errors=True)


def install_addon(a):
    """Installs and enables the add-on from the zip, as a user would, and points it at rigcast."""
    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.ops.preferences.addon_install(filepath=os.path.abspath(a.zip), overwrite=True)
    bpy.ops.preferences.addon_enable(module="rigcast_blender")
    check(hasattr(bpy.ops.rigcast, "assign_vertex"), "add-on did not register its operators")
    bpy.context.preferences.addons["rigcast_blender"].preferences.rigcast_path = a.rigcast


def sample(a, *parts):
    return os.path.join(a.source, "samples", *parts)


def rigcast(a, *argv, expect_ok=True):
    p = subprocess.run([a.rigcast] + [str(x) for x in argv], capture_output=True, text=True)
    if expect_ok:
        check(p.returncode == 0, "rigcast %s failed: %s" % (" ".join(map(str, argv)), p.stderr))
    return p


def take_csv(a, take, tmp):
    """(summary, rows) of a take through rigcast: info --json and a CSV written by rigcast convert
    (the shortest text that reads back to the same double). rows[j][marker] = (x, y, z) mm or
    None."""
    summary = json.loads(rigcast(a, "info", take, "--json").stdout)
    out = os.path.join(tmp, "reference.csv")
    rigcast(a, "convert", take, out)
    with open(out, newline="") as f:
        r = csv.reader(f)
        header = next(r)
        col = {h: i for i, h in enumerate(header)}
        rows = []
        for line in r:
            frame = {}
            for n in summary["markers"]:
                c = [line[col[n + s]] for s in ("_x", "_y", "_z")]
                frame[n] = None if "" in c else tuple(float(v) for v in c)
            rows.append(frame)
    return summary, rows


def read_glb(path):
    """(json, binary chunk) of a GLB."""
    with open(path, "rb") as f:
        data = f.read()
    check(data[:4] == b"glTF", path + ": not a GLB")
    jlen = struct.unpack_from("<I", data, 12)[0]
    doc = json.loads(data[20:20 + jlen])
    off = 20 + jlen
    blen = struct.unpack_from("<I", data, off)[0]
    return doc, data[off + 8:off + 8 + blen]


def accessor_floats(doc, binary, index):
    """An accessor's float32 values as a flat list (tightly packed, as rigcast writes them)."""
    acc = doc["accessors"][index]
    check(acc["componentType"] == 5126, "accessor %d is not float" % index)
    view = doc["bufferViews"][acc["bufferView"]]
    n = {"SCALAR": 1, "VEC3": 3, "VEC4": 4}[acc["type"]] * acc["count"]
    stride = view.get("byteStride", 0)
    check(stride in (0, 4 * n // acc["count"]), "strided accessor")
    start = view.get("byteOffset", 0) + acc.get("byteOffset", 0)
    return list(struct.unpack_from("<%df" % n, binary, start))


def scene_counts():
    return {"objects": sorted(o.name for o in bpy.data.objects),
            "actions": sorted(a.name for a in bpy.data.actions),
            "meshes": len(bpy.data.meshes), "fps": bpy.context.scene.render.fps,
            "frames": (bpy.context.scene.frame_start, bpy.context.scene.frame_end)}


class _Layout:
    """Stands in for UILayout when there is no window: checks that every property, operator
    and list a panel draws exists."""

    def __init__(self, log):
        self.log = log

    def __setattr__(self, k, v):
        object.__setattr__(self, k, v)

    def column(self, **kw):
        return _Layout(self.log)

    row = box = column

    def label(self, text="", icon="NONE"):
        self.log.append(("label", text))

    def prop(self, data, name, **kw):
        check(name in data.bl_rna.properties, "panel draws a missing property %s" % name)
        self.log.append(("prop", name))

    def operator(self, idname, **kw):
        mod, op = idname.split(".")
        check(hasattr(getattr(bpy.ops, mod), op), "panel draws a missing operator %s" % idname)
        self.log.append(("operator", idname))
        return _Layout(self.log)

    def template_list(self, list_type, list_id, data, prop, active_data, active_prop, **kw):
        ul = getattr(bpy.types, list_type)
        check(prop in data.bl_rna.properties and active_prop in active_data.bl_rna.properties,
              "template_list %s.%s" % (list_type, prop))
        for i, item in enumerate(getattr(data, prop)):
            ul.draw_item(ul, bpy.context, _Layout(self.log), data, item, 0, active_data,
                         active_prop, i)
        self.log.append(("list", list_type))


def draw_panels(*panel_names):
    """Runs the panels' draw() against _Layout; returns what they drew."""
    log = []
    for name in panel_names:
        cls = getattr(bpy.types, name)
        cls.draw(type("P", (), {"layout": _Layout(log)})(), bpy.context)
    return log
