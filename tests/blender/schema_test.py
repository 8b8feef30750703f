# The solvers and their settings come from rigcast's own declaration: the zip carries
# schema.json exactly as `rigcast map schema --json` prints it, the editor's solver enums list
# its solver types, every number setting is a property with the schema's default, range and
# help, the panel shows the chosen solver's settings, and a map outside a setting's range is
# refused with the file and the field named. Without schema.json (a source checkout) the editor
# falls back to its built-in settings.
import copy
import json
import os
import subprocess
import sys
import zipfile

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import addon_test_util as u  # noqa: E402

import bpy  # noqa: E402

a = u.args()
printed = subprocess.run([a.rigcast, "map", "schema", "--json"], capture_output=True, check=True)
with zipfile.ZipFile(a.zip) as z:
    u.check("rigcast_blender/schema.json" in z.namelist(), "the zip has no schema.json: %s"
            % z.namelist())
    zipped = z.read("rigcast_blender/schema.json")
u.check(zipped == printed.stdout, "the zip's schema.json is not what rigcast prints")
schema = json.loads(printed.stdout)
types = [t["type"] for t in schema["solvers"]]
numbers = {}  # every number setting, each name once (as first declared)
for t in schema["solvers"]:
    for st in t["settings"]:
        if st["type"] == "number":
            numbers.setdefault(st["name"], st)
print("schema_test: schema.json (%d bytes) matches rigcast; solvers %s, number settings %s"
      % (len(zipped), types, list(numbers)))

u.install_addon(a)
me = sys.modules["rigcast_blender.map_editor"]
u.check(me.SCHEMA == schema, "the add-on did not load the zip's schema.json")
props = bpy.types.Scene.bl_rna.properties["rigcast"].fixed_type.bl_rna.properties


def enum_items(prop):
    return [(i.identifier, i.description) for i in prop.enum_items]


described = [(t["type"], t["description"]) for t in schema["solvers"]]
u.check(enum_items(props["solver_type"]) == described,
        "solver_type lists %s" % enum_items(props["solver_type"]))
u.check(enum_items(props["solver_override"])[1:] == described and
        props["solver_override"].enum_items[0].identifier == "MAP",
        "solver_override lists %s" % enum_items(props["solver_override"]))
op_solver = bpy.ops.rigcast.retarget.get_rna_type().properties["solver"]
u.check([i.identifier for i in op_solver.enum_items] == ["PANEL", "MAP"] + types,
        "the retarget operator's solver lists %s" % enum_items(op_solver))

FLT_MAX = 3.4028234663852886e38  # Blender's bound when the schema gives none
floats = sorted(k for k, p in props.items() if p.type == "FLOAT" and k != "mesh_unit_mm")
u.check(floats == sorted(numbers), "number properties %s, schema %s" % (floats, list(numbers)))
for name, st in numbers.items():
    p = props[name]
    want = (me._f32(st["default"]),
            -FLT_MAX if st["min"] is None else me._f32(st["min"]),
            FLT_MAX if st["max"] is None else me._f32(st["max"]), st["help"])
    got = (p.default, p.hard_min, p.hard_max, p.description)
    u.check(got == want, "%s: (default, min, max, help) %s, schema %s" % (name, got, want))

# The panel shows the chosen solver's number settings, in the schema's order.
s = bpy.context.scene.rigcast
for t in schema["solvers"]:
    s.solver_type = t["type"]
    drawn = [x[1] for x in u.draw_panels("VIEW3D_PT_rigcast_map") if x[0] == "prop"]
    shown = drawn[drawn.index("solver_type") + 1:]
    want = [st["name"] for st in t["settings"] if st["type"] == "number"]
    u.check(shown == want, "%s: panel shows %s, schema %s" % (t["type"], shown, want))
print("schema_test: enums, %d number properties and the panel follow the schema" % len(numbers))

# Out of range: refused, with the file and the field named; at the bound: loads, and a map
# saved unedited writes the same numbers back.
with open(u.sample(a, "characters", "rocketbox_male_08.map.json")) as f:
    sample = json.load(f)
sample["neutral"]["take"] = u.sample(a, "animface_cheeks.c3d")
with u.TempDir() as tmp:
    def write(name, doc):
        p = os.path.join(tmp, name)
        with open(p, "w") as f:
            json.dump(doc, f)
        return p

    refused = 0
    for name, st in numbers.items():
        for bound, side, step in (("min", ">=", -1), ("max", "<=", 1)):
            if st[bound] is None:
                continue
            bad = copy.deepcopy(sample)
            bad["solver"][name] = st[bound] + step * max(1.0, abs(st[bound]))
            path = write("%s_%s.json" % (name, bound), bad)
            try:
                bpy.ops.rigcast.map_load(filepath=path)
                raise AssertionError("%s = %r loaded" % (name, bad["solver"][name]))
            except RuntimeError as e:
                shown = str(e)
            u.check(path in shown and '"solver.%s"' % name in shown and
                    "must be %s" % side in shown, "%s %s: error %r" % (name, bound, shown))
            refused += 1
            edge = copy.deepcopy(sample)
            edge["solver"][name] = st[bound]
            u.check("FINISHED" in bpy.ops.rigcast.map_load(filepath=write("edge.json", edge)),
                    "%s at its %s did not load" % (name, bound))
            saved = os.path.join(tmp, "edge_saved.json")
            u.check("FINISHED" in bpy.ops.rigcast.map_save(filepath=saved), "save")
            with open(saved) as f:
                back = json.load(f)["solver"]
            u.check(back[name] == st[bound], "%s saved as %r" % (name, back[name]))
    print("schema_test: %d out-of-range settings refused, e.g. %s" % (refused, shown.strip()))

    # Settings a map lacks take the schema's defaults and are saved absent.
    lean = copy.deepcopy(sample)
    for name in numbers:
        lean["solver"].pop(name, None)
    u.check("FINISHED" in bpy.ops.rigcast.map_load(filepath=write("lean.json", lean)), "load")
    for name, st in numbers.items():
        u.check(getattr(s, name) == me._f32(st["default"]), "%s = %g" % (name, getattr(s, name)))
    saved = os.path.join(tmp, "lean_saved.json")
    u.check("FINISHED" in bpy.ops.rigcast.map_save(filepath=saved), "save")
    with open(saved) as f:
        back = json.load(f)["solver"]
    u.check(not set(numbers) & set(back), "defaults saved: %s" % back)

# Without schema.json: the built-in settings (every solver: l2, l1, smoothing >= 0, default 0).
fallback = me.load_schema(os.path.join(os.path.dirname(me.__file__), "no_such_schema.json"))
settings, by_type = me._number_settings(fallback)
u.check([st["name"] for st in settings] == ["l2", "l1", "smoothing"] and
        all((st["default"], st["min"], st["max"]) == (0.0, 0.0, None) for st in settings) and
        by_type == {t: ["l2", "l1", "smoothing"] for t in ("blendshape", "bone", "hybrid")},
        "fallback settings %s %s" % (settings, by_type))
print("schema_test: OK")
