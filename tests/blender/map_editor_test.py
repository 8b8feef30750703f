# The correspondence editor. (1) A map made with the editor's operators (markers from the
# neutral take, vertices assigned by index, settings set in the panel) and the same map written
# by hand (the sample map's settings, every marker on the same vertex) give byte-identical
# `rigcast retarget` output. (2) Loading and saving the sample map keeps every field, unknown ones
# included, and the neutral take still names the same file.
import copy
import filecmp
import json
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import addon_test_util as u  # noqa: E402

import bpy  # noqa: E402

a = u.args()
u.install_addon(a)
character = u.sample(a, "characters", "rocketbox_male_08.glb")
sample_map = u.sample(a, "characters", "rocketbox_male_08.map.json")
take = u.sample(a, "animface_cheeks.c3d")
with open(sample_map) as f:
    sample = json.load(f)

u.check("FINISHED" in bpy.ops.import_scene.gltf(filepath=character), "character import failed")
obj = next(o for o in bpy.data.objects if o.type == "MESH" and o.data.name == sample["mesh"])
info = json.loads(u.rigcast(a, "info", character, "--json").stdout)
mesh_info = next(m for m in info["meshes"] if m["name"] == sample["mesh"])
print("map_editor_test: Blender mesh %s: %d vertices, %d faces; rigcast: %d vertices, %d triangles"
      % (obj.name, len(obj.data.vertices), len(obj.data.polygons), mesh_info["vertices"],
         mesh_info["triangles"]))

# Vertex i in Blender is vertex i for rigcast (counted across primitives): what "assign the
# selected vertex" relies on. The importer places a skinned mesh in its armature's frame, so
# compare after the best affine fit to the file's POSITION accessors: a reordering would leave
# residuals the size of the head; float noise leaves about 1e-7 of the mesh's size.
import numpy  # noqa: E402

doc, binary = u.read_glb(character)
gltf_mesh = next(m for m in doc["meshes"] if m["name"] == sample["mesh"])
file_positions = []
for prim in gltf_mesh["primitives"]:
    file_positions += u.accessor_floats(doc, binary, prim["attributes"]["POSITION"])
fp = numpy.array(file_positions).reshape(-1, 3)
bp = numpy.array([v.co[:] for v in obj.data.vertices])
u.check(fp.shape == bp.shape, "vertex counts differ")
A = numpy.c_[fp, numpy.ones(len(fp))]
fit = numpy.linalg.lstsq(A, bp, rcond=None)[0]
worst = float(numpy.abs(A @ fit - bp).max()) / float(numpy.ptp(bp, axis=0).max())
print("map_editor_test: Blender vertex i vs the file's vertex i (affine fit): largest residual "
      "%.3g of the mesh's size" % worst)
u.check(worst < 1e-5, "Blender's vertex order is not the file's")

# One vertex per sample marker: its vertex, or its surface point's strongest corner (Blender
# keeps the file's triangle order; any valid vertex would do, both maps use the same one).
polys = obj.data.polygons
vertex_of = {}
for m in sample["markers"]:
    if "vertex" in m:
        vertex_of[m["name"]] = m["vertex"]
    else:
        corners = polys[m["triangle"]].vertices
        b = m["barycentric"]
        vertex_of[m["name"]] = corners[max(range(3), key=lambda i: b[i])]

with u.TempDir() as tmp:
    # The neutral from an imported take at the scene's current frame (0-based in the map).
    bpy.ops.import_scene.rigcast_take(filepath=take)
    root = bpy.data.objects[os.path.splitext(os.path.basename(take))[0]]
    bpy.context.view_layer.objects.active = root.children[0]
    bpy.context.scene.frame_set(bpy.context.scene.frame_start + 5)
    u.check("FINISHED" in bpy.ops.rigcast.neutral_from_scene(), "neutral_from_scene")
    s = bpy.context.scene.rigcast
    u.check((os.path.normpath(s.neutral_take), s.neutral_frame) == (os.path.normpath(take), 5),
            "neutral %s frame %d" % (s.neutral_take, s.neutral_frame))

    # (1) The editor: new map from the neutral take and frame, mesh picked, vertices by index.
    r = bpy.ops.rigcast.map_new(neutral_take=take, frame=sample["neutral"]["frame"],
                                drop="Leye_.*|Reye_.*",
                                mesh_object=obj.name)
    u.check("FINISHED" in r, "map_new: %s" % r)
    s = bpy.context.scene.rigcast
    s.character = character  # lets the editor check Blender's vertex count against the file's
    names = [m.name for m in s.markers]
    u.check(names == [m["name"] for m in sample["markers"]],
            "markers from the take: %s" % names)
    # A Blender mesh whose vertices cannot be the file mesh's is refused, not silently used.
    tri = bpy.data.meshes.new("NotTheHead")
    tri.from_pydata([(0, 0, 0), (1, 0, 0), (0, 1, 0)], [], [(0, 1, 2)])
    other = bpy.data.objects.new("NotTheHead", tri)
    bpy.context.scene.collection.objects.link(other)
    s.mesh_object, s.mesh_name = other, sample["mesh"]
    try:
        bpy.ops.rigcast.assign_vertex(marker=names[0], vertex=0)
        raise AssertionError("assigned a vertex of %s as one of %s" % (other.name, obj.name))
    except RuntimeError as e:
        print("map_editor_test: wrong mesh refused: %s" % str(e).strip())
    s.mesh_object = obj
    bpy.data.objects.remove(other)
    for n in names:
        u.check("FINISHED" in bpy.ops.rigcast.assign_vertex(marker=n, vertex=vertex_of[n]),
                "assign " + n)
    # The interactive path: a vertex selected in Edit Mode, the marker chosen in the list.
    bpy.context.view_layer.objects.active = obj
    bpy.ops.object.mode_set(mode="EDIT")
    import bmesh
    bm = bmesh.from_edit_mesh(obj.data)
    bm.verts.ensure_lookup_table()
    for v in bm.verts:
        v.select = False
    pick = vertex_of[names[-1]]
    bm.verts[pick].select = True
    bmesh.update_edit_mesh(obj.data)
    s.markers[-1].vertex = -1
    s.active_marker = len(names) - 1
    u.check("FINISHED" in bpy.ops.rigcast.assign_vertex(), "assign the selected vertex")
    u.check(s.markers[-1].vertex == pick, "selected %d, assigned %d" % (pick, s.markers[-1].vertex))
    bpy.ops.object.mode_set(mode="OBJECT")
    s.mesh_unit_mm = sample["mesh_unit_mm"]
    s.stabilize = ",".join(sample["stabilize"])
    s.rbf_kernel = sample["rbf"]["kernel"]
    s.solver_type = sample["solver"]["type"]
    s.l2 = sample["solver"]["l2"]
    s.l1 = sample["solver"]["l1"]
    s.smoothing = sample["solver"]["smoothing"]
    os.makedirs(os.path.join(tmp, "editor"))
    os.makedirs(os.path.join(tmp, "hand"))
    editor_map = os.path.join(tmp, "editor", "map.json")
    u.check("FINISHED" in bpy.ops.rigcast.map_save(filepath=editor_map), "map_save")

    hand = copy.deepcopy(sample)
    hand["markers"] = [{"name": m["name"], "vertex": vertex_of[m["name"]]}
                       for m in sample["markers"]]
    hand["neutral"]["take"] = take
    hand_map = os.path.join(tmp, "hand", "map.json")
    with open(hand_map, "w") as f:
        json.dump(hand, f, indent=1)

    outs = []
    for m in (editor_map, hand_map):
        out = os.path.join(os.path.dirname(m), "out.glb")
        u.rigcast(a, "retarget", "--character", character, "--map", m, "--markers", take,
                  "--out", out)
        outs.append(out)
    same = filecmp.cmp(outs[0], outs[1], shallow=False)
    print("map_editor_test: editor map vs hand-written map: %d and %d bytes, %s"
          % (os.path.getsize(outs[0]), os.path.getsize(outs[1]),
             "identical" if same else "DIFFERENT"))
    u.check(same, "retarget output differs between the editor's map and the hand-written one")
    with open(editor_map) as f:
        written = json.load(f)
    u.check(os.path.normpath(os.path.join(tmp, "editor", written["neutral"]["take"])) ==
            os.path.normpath(take), "neutral take %s" % written["neutral"]["take"])

    # (2) Round trip: the sample map plus fields rigcast does not know, loaded and saved
    # elsewhere, comes back equal; only the neutral take's relative path is rewritten.
    extended = copy.deepcopy(sample)
    extended["x_studio"] = {"reviewed_by": "someone", "tags": [1, 2.5, None]}
    extended["markers"][0]["x_note"] = "checked"
    extended["markers"][1]["x_weight"] = 0.123456789012345
    extended["solver"]["x_future"] = {"mode": 3}
    extended["rbf"]["kernel"] = "x_future_kernel"  # a value the editor's list does not have
    extended["neutral"]["x_hint"] = True
    # Laid out as the sample is (map in characters/, take one folder up).
    src = os.path.join(tmp, "src", "characters", "map.json")
    os.makedirs(os.path.dirname(src))
    os.symlink(take, os.path.join(tmp, "src", os.path.basename(take)))
    with open(src, "w") as f:
        json.dump(extended, f)
    u.check("FINISHED" in bpy.ops.rigcast.map_load(filepath=src), "map_load")
    u.check(s.mesh_object == obj, "map_load did not pick the mesh %s" % sample["mesh"])
    saved = os.path.join(tmp, "roundtrip", "map.json")
    os.makedirs(os.path.dirname(saved))
    u.check("FINISHED" in bpy.ops.rigcast.map_save(filepath=saved), "map_save")
    with open(saved) as f:
        back = json.load(f)
    u.check(os.path.normpath(os.path.join(os.path.dirname(saved), back["neutral"]["take"])) ==
            os.path.normpath(os.path.join(os.path.dirname(src), sample["neutral"]["take"])),
            "neutral take %s" % back["neutral"]["take"])
    back["neutral"]["take"] = extended["neutral"]["take"]
    u.check(back == extended, "round trip changed the map:\n%s\n%s"
            % (json.dumps(back, sort_keys=True)[:2000],
               json.dumps(extended, sort_keys=True)[:2000]))
    # An edit keeps the marker's own unknown fields and drops only its old surface point.
    bpy.ops.rigcast.assign_vertex(marker=sample["markers"][1]["name"], vertex=7)
    u.check("FINISHED" in bpy.ops.rigcast.map_save(filepath=saved), "map_save")
    with open(saved) as f:
        edited = json.load(f)["markers"][1]
    u.check(edited == {"name": sample["markers"][1]["name"], "vertex": 7,
                       "x_weight": 0.123456789012345}, "edited marker: %s" % edited)
    # The side panels draw (no window here: against a stand-in layout), a marker without a
    # point is shown as such.
    bpy.ops.rigcast.clear_marker(marker=sample["markers"][2]["name"])
    drawn = u.draw_panels("VIEW3D_PT_rigcast_map", "VIEW3D_PT_rigcast_retarget")
    u.check(("label", "1 of %d markers without a point" % len(sample["markers"])) in drawn and
            ("label", "no point") in drawn, "unassigned marker not shown: %s" % drawn[:20])
    print("map_editor_test: round trip kept %d top-level fields and the unknown ones"
          % len(back))

    # Settings the next file lacks are the defaults, not the previous map's.
    def write(name, doc):
        p = os.path.join(tmp, name)
        with open(p, "w") as f:
            json.dump(doc, f)
        return p

    first = copy.deepcopy(sample)
    first["solver"]["type"], first["rbf"]["kernel"] = "hybrid", "cubic"
    first["neutral"]["take"] = take
    u.check("FINISHED" in bpy.ops.rigcast.map_load(filepath=write("first.json", first)), "load")
    u.check((s.solver_type, s.rbf_kernel) == ("hybrid", "cubic"), "first map's settings")
    second = copy.deepcopy(sample)
    del second["solver"]["type"], second["rbf"]["kernel"], second["stabilize"]
    second["solver"].pop("l1", None)
    second["neutral"]["take"] = take
    u.check("FINISHED" in bpy.ops.rigcast.map_load(filepath=write("second.json", second)), "load")
    u.check((s.solver_type, s.rbf_kernel, s.stabilize, s.l1) == ("blendshape", "linear", "", 0.0),
            "second map kept the first's settings: %s %s %r %g"
            % (s.solver_type, s.rbf_kernel, s.stabilize, s.l1))
    u.check("FINISHED" in bpy.ops.rigcast.map_save(filepath=os.path.join(tmp, "second_saved.json")),
            "save")
    with open(os.path.join(tmp, "second_saved.json")) as f:
        back2 = json.load(f)
    u.check("type" not in back2["solver"] and "kernel" not in back2.get("rbf", {}) and
            "stabilize" not in back2 and "l1" not in back2["solver"],
            "saved the previous map's settings: %s %s" % (back2["solver"], back2.get("rbf")))
    print("map_editor_test: a map without solver.type / rbf.kernel saves them absent")

    # A malformed map is refused with the file and field named; the editor is unchanged.
    def editor_state():
        return (s.document, s.map_path, s.mesh_name, s.mesh_object, s.solver_type, s.rbf_kernel,
                s.l2, s.stabilize, s.neutral_take, [(m.name, m.vertex, m.extra) for m in s.markers])

    kept = editor_state()
    for label, field, change in (
            ("rbf_number", '"rbf"', lambda d: d.__setitem__("rbf", 5)),
            ("marker_number", '"markers[1]"', lambda d: d["markers"].__setitem__(1, 3)),
            ("solver_list", '"solver"', lambda d: d.__setitem__("solver", [1])),
            ("l2_text", '"solver.l2"', lambda d: d["solver"].__setitem__("l2", "big")),
            ("vertex_text", '"markers[0]"', lambda d: d["markers"][0].__setitem__("vertex", "x"))):
        bad = copy.deepcopy(sample)
        bad["mesh"] = "SomeOtherMesh"
        change(bad)
        path = write(label + ".json", bad)
        try:
            bpy.ops.rigcast.map_load(filepath=path)
            raise AssertionError("%s: malformed map loaded" % label)
        except RuntimeError as e:
            shown = str(e)
        u.check(path in shown and field in shown, "%s: error %r" % (label, shown))
        u.check(editor_state() == kept, "%s: editor changed by a refused map" % label)
    print("map_editor_test: malformed maps refused, e.g. %s" % shown.strip())
    # No mesh of the scene matches the map's: the previous map's mesh is not kept.
    other_mesh = copy.deepcopy(second)
    other_mesh["mesh"] = "NoSuchMesh"
    u.check("FINISHED" in bpy.ops.rigcast.map_load(filepath=write("other.json", other_mesh)),
            "load")
    u.check(s.mesh_object is None and s.mesh_name == "NoSuchMesh",
            "mesh_object %s kept" % s.mesh_object)

    # A failed save leaves no path.tmp behind (here: the target is a folder).
    target = os.path.join(tmp, "a_folder")
    os.makedirs(os.path.join(target, "inside"))
    try:
        bpy.ops.rigcast.map_save(filepath=target)
        raise AssertionError("saved over a folder")
    except RuntimeError as e:
        print("map_editor_test: save failure reported: %s" % str(e).strip())
    u.check(not os.path.exists(target + ".tmp"), "failed save left %s.tmp" % target)

    # Fit from landmarks: the five landmark vertices assigned by hand, every other marker placed
    # as `rigcast map init` places it with the same landmarks (the bundled map adds the outer eye
    # corners, markers the editor's list leaves out).
    r = bpy.ops.rigcast.map_new(neutral_take=take, frame=0, drop="Leye_.*|Reye_.*",
                                mesh_object=obj.name)
    u.check("FINISHED" in r, "map_new: %s" % r)
    s.character = character
    s.stabilize = ",".join(sample["stabilize"])
    try:
        bpy.ops.rigcast.map_fit()
        raise AssertionError("fitted a map from no landmarks")
    except RuntimeError as e:
        u.check("assign at least 3 landmark vertices" in str(e), "fit without landmarks: %s" % e)
    landmarks = {"ForeHead_M": 3423, "Chin": 3441, "Mouth_Lend": 3874, "Mouth_Rend": 3406,
                 "NoseHead": 3418}
    for n, v in landmarks.items():
        u.check("FINISHED" in bpy.ops.rigcast.assign_vertex(marker=n, vertex=v), "assign " + n)
    u.check("FINISHED" in bpy.ops.rigcast.map_fit(), "map_fit")
    init = os.path.join(tmp, "init.map.json")
    u.rigcast(a, "map", "init", "--markers", take, "--character", character, "--stabilize",
              ",".join(sample["stabilize"]), "--drop", "Leye_.*|Reye_.*", "--out", init,
              *[x for n, v in landmarks.items() for x in ("--landmark", "%s=%d" % (n, v))])
    with open(init) as f:
        reference = json.load(f)
    u.check(s.mesh_object == obj, "the fit lost the mesh object")
    fitted = {m.name: m for m in s.markers}
    u.check(sorted(fitted) == sorted(m["name"] for m in reference["markers"]),
            "fitted markers: %s" % sorted(fitted))
    def point(vertex, triangle, bary):
        # On the surface, in Blender's mesh coordinates (the file's vertex order, checked above;
        # a point on an edge may name either triangle).
        if vertex >= 0:
            return obj.data.vertices[vertex].co.copy()
        corners = polys[triangle].vertices
        return sum((obj.data.vertices[c].co * w for c, w in zip(corners, bary)),
                   obj.data.vertices[corners[0]].co * 0)

    worst = 0.0
    for m in reference["markers"]:
        f = fitted[m["name"]]
        mine = point(f.vertex, f.triangle, json.loads(f.barycentric or "[]"))
        theirs = point(m.get("vertex", -1), m.get("triangle", -1), m.get("barycentric", []))
        worst = max(worst, (mine - theirs).length)
        u.check((mine - theirs).length < 1e-6, "%s: %s, map init %s" % (m["name"], mine, theirs))
    # Then a single marker corrected by hand, as before.
    u.check("FINISHED" in bpy.ops.rigcast.assign_vertex(marker="Chin_L1", vertex=7), "correct")
    u.check(fitted["Chin_L1"].vertex == 7, "correction not kept")
    print("map_editor_test: fit from 5 landmarks matches map init on all %d markers (%.2g m)"
          % (len(reference["markers"]), worst))

    # The imported take (from the first part) placed on the face through the map.
    import rigcast_blender.map_editor as me
    u.check("FINISHED" in bpy.ops.rigcast.map_load(filepath=sample_map), "map_load")
    u.check(s.mesh_object == obj, "map_load did not pick the mesh")

    def distances():
        scene = bpy.context.scene
        scene.frame_set(int(root["rigcast_first_frame"]) + s.neutral_frame)
        out = []
        for m in s.markers:
            c = next((c for c in root.children if c.name.split(".")[0] == m.name), None)
            p = me._point_world(obj, m)
            if c is not None and p is not None:
                out.append((c.matrix_world.translation - p).length)
        return out

    before = max(distances())
    u.check("FINISHED" in bpy.ops.rigcast.place_take(take=root.name), "place_take")
    after = distances()
    rms = (sum(d * d for d in after) / len(after)) ** 0.5
    u.check(len(after) == len(sample["markers"]), "%d markers compared" % len(after))
    u.check(rms < 0.012 and before > 20 * max(after),
            "placed take: %.1f mm RMS, largest %.1f mm (before %.0f mm)"
            % (1000 * rms, 1000 * max(after), 1000 * before))
    print("map_editor_test: take placed on the face: markers %.1f mm RMS (largest %.1f mm) from "
          "their points, %.0f mm before" % (1000 * rms, 1000 * max(after), 1000 * before))
print("map_editor_test: OK")
