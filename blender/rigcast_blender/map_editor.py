# The correspondence editor: which vertex (or surface point) of the character each marker drives,
# in rigcast's map JSON (schema: retarget/correspondence_map.h). The file as loaded is kept as
# text and only the fields edited here are rewritten on save, so every other field (and every
# field rigcast adds later) survives the round trip.
import json
import os
import re
import shutil
import struct
import tempfile

import bpy
from bpy.props import (BoolProperty, CollectionProperty, EnumProperty, FloatProperty,
                       FloatVectorProperty, IntProperty, PointerProperty, StringProperty)

from . import runner

KERNELS = [(k, k, "") for k in ("linear", "cubic", "gaussian", "multiquadric")]

# The solvers and their settings as rigcast declares them (`rigcast map schema --json`, written
# into the add-on's folder as schema.json when the zip is built). Run from a source checkout
# without it, the add-on falls back to this copy of the settings it had before schema.json.
_FALLBACK_SCHEMA = {
    "format": "rigcast-map-schema", "version": 1,
    "solvers": [{"type": t, "description": "",
                 "settings": [{"name": n, "type": "number", "default": 0.0, "min": 0.0,
                               "max": None, "help": ""} for n in ("l2", "l1", "smoothing")]}
                for t in ("blendshape", "bone", "hybrid")]}


def load_schema(path=None):
    """The schema at `path` (default: schema.json next to this file); the built-in copy when
    there is no such file."""
    path = path or os.path.join(os.path.dirname(os.path.abspath(__file__)), "schema.json")
    try:
        with open(path, encoding="utf-8") as f:
            schema = json.load(f)
    except FileNotFoundError:
        return _FALLBACK_SCHEMA
    except ValueError as e:
        raise ValueError("%s: not valid JSON: %s" % (path, e))
    if (not isinstance(schema, dict) or schema.get("format") != "rigcast-map-schema" or
            schema.get("version") != 1 or not schema.get("solvers")):
        raise ValueError("%s: not a rigcast-map-schema version 1 with solvers" % path)
    return schema


def _number_settings(schema):
    """(every number setting across the solvers, each name once as first declared; the names of
    each solver type's number settings)."""
    numbers, by_type = {}, {}
    for solver in schema["solvers"]:
        names = []
        for st in solver.get("settings", []):
            if st.get("type") == "number":
                numbers.setdefault(st["name"], st)
                names.append(st["name"])
        by_type[solver["type"]] = names
    return list(numbers.values()), by_type


SCHEMA = load_schema()
SOLVERS = [(t["type"], t["type"], t.get("description", "")) for t in SCHEMA["solvers"]]
DEFAULT_SOLVER = "blendshape" if "blendshape" in {k[0] for k in SOLVERS} else SOLVERS[0][0]
NUMBER_SETTINGS, SOLVER_NUMBERS = _number_settings(SCHEMA)


def _f32(x):
    return struct.unpack("f", struct.pack("f", float(x)))[0]


def _number(old, value):
    """The number to write for a float property: the file's own value when the property still
    holds it (properties are float32), else the property as the decimal the user typed."""
    if isinstance(old, (int, float)) and not isinstance(old, bool) and _f32(old) == value:
        return old
    return float("%.7g" % value)


def _mesh_base_name(obj):
    # Blender suffixes duplicate names (Mesh.001); rigcast knows the file's name.
    return re.sub(r"\.\d{3}$", "", obj.data.name) if obj and obj.data else ""


def _mesh_object_update(self, context):
    if self.mesh_object is not None:
        self.mesh_name = _mesh_base_name(self.mesh_object)


def _is_mesh(self, obj):
    return obj.type == "MESH"


class RigcastMarker(bpy.types.PropertyGroup):
    # name: the marker's name (PropertyGroup's own)
    vertex: IntProperty(name="Vertex", default=-1, min=-1)
    triangle: IntProperty(name="Triangle", default=-1, min=-1)
    barycentric: StringProperty(name="Barycentric", default="")  # JSON text: exact doubles
    extra: StringProperty(default="{}")  # the marker's entry as loaded (unknown fields)


class RigcastPath(bpy.types.PropertyGroup):
    path: StringProperty(name="Path", subtype="FILE_PATH")


class RigcastSettings(bpy.types.PropertyGroup):
    document: StringProperty(default="{}")  # the map file as loaded
    map_path: StringProperty(name="Map", subtype="FILE_PATH")
    mesh_object: PointerProperty(name="Mesh", type=bpy.types.Object, poll=_is_mesh,
                                 update=_mesh_object_update)
    mesh_name: StringProperty(name="Mesh name", description="The mesh's name in the character file")
    mesh_unit_mm: FloatProperty(name="Mesh unit (mm)", default=1000.0, min=1e-9,
                                description="Millimetres per mesh unit (glTF: metres = 1000)")
    neutral_take: StringProperty(name="Neutral take", subtype="FILE_PATH")
    neutral_frame: IntProperty(name="Neutral frame", default=0, min=0,
                               description="0-based frame of the neutral take")
    stabilize: StringProperty(name="Stabilize", description="Comma-separated stable markers")
    rbf_kernel: EnumProperty(name="RBF kernel", items=KERNELS, default="linear")
    solver_type: EnumProperty(name="Solver", items=SOLVERS, default=DEFAULT_SOLVER)
    # The enums as loaded: a file value the enums do not list is kept unless the user picks one.
    loaded_kernel: StringProperty(options={"HIDDEN"})
    loaded_solver_type: StringProperty(options={"HIDDEN"})
    # The solvers' number settings (l2, l1, smoothing...): one FloatProperty each, added from
    # the schema below.
    markers: CollectionProperty(type=RigcastMarker)
    active_marker: IntProperty(default=0)
    # Retarget inputs (retarget.py).
    character: StringProperty(name="Character", subtype="FILE_PATH",
                              description="Character file rigcast retargets onto (.glb, .fbx...)")
    takes: CollectionProperty(type=RigcastPath)
    active_take: IntProperty(default=0)
    params: CollectionProperty(type=RigcastPath)
    active_param: IntProperty(default=0)
    basis: StringProperty(name="Basis", subtype="FILE_PATH")
    speaker: StringProperty(name="Speaker")
    solver_override: EnumProperty(name="Solver", items=[("MAP", "From map", "")] + SOLVERS,
                                  default="MAP")
    output: StringProperty(name="Output", subtype="FILE_PATH",
                           description="Where rigcast writes the result (empty: a temp file)")
    import_copy: BoolProperty(name="Import a copy", default=False,
                              description="Import the result as a new character instead of "
                                          "animating the map's mesh object in the scene")


def _add_number_properties(cls):
    """One FloatProperty per number setting of the schema, named as the setting (its help as
    the tooltip, its default and range), in `cls`'s annotations before it is registered."""
    ann = cls.__dict__.get("__annotations__", {})
    for st in NUMBER_SETTINGS:
        name = st["name"]
        if (not name.isidentifier() or name.startswith("_") or name in ann or
                hasattr(cls, name)):
            raise ValueError("schema.json: solver setting %r clashes with the editor's own "
                             "properties" % name)
        bounds = {k: float(st[k]) for k in ("min", "max") if st.get(k) is not None}
        ann[name] = FloatProperty(name=name.replace("_", " ").capitalize(),
                                  description=st.get("help", ""),
                                  default=float(st.get("default", 0.0)), precision=6, **bounds)
    cls.__annotations__ = ann


_add_number_properties(RigcastSettings)


def settings(context):
    return context.scene.rigcast


def find_marker(s, name):
    for m in s.markers:
        if m.name == name:
            return m
    return None


def _marker_fields(entry):
    return {"vertex": int(entry["vertex"]) if "vertex" in entry else -1,
            "triangle": int(entry["triangle"]) if "triangle" in entry else -1,
            "barycentric": json.dumps(entry["barycentric"]) if "barycentric" in entry else "",
            "extra": json.dumps(entry)}


def _set_marker(m, entry):
    for k, v in _marker_fields(entry).items():
        setattr(m, k, v)


class MapError(ValueError):
    """A map file the editor cannot load; the editor is left as it was."""


def _parse_map(path, doc):
    """Every editor-held setting from the map `doc` (defaults for the fields it lacks), or
    MapError naming the file and the field. Nothing is assigned here."""
    def fail(field, what):
        raise MapError("%s: field %s: %s" % (path, field, what))

    def obj(key):
        v = doc.get(key, {})
        if not isinstance(v, dict):
            fail('"%s"' % key, "expected a JSON object, got %s" % json.dumps(v)[:40])
        return v

    def num(d, key, field, default, cast=float):
        v = d.get(key, default)
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            fail(field, "expected a number, got %s" % json.dumps(v)[:40])
        return cast(v)

    if not isinstance(doc, dict):
        raise MapError("%s: expected a JSON object" % path)
    v = {"mesh_name": str(doc.get("mesh", "")),
         "mesh_unit_mm": num(doc, "mesh_unit_mm", '"mesh_unit_mm"', 1.0)}
    if not v["mesh_unit_mm"] > 0:
        fail('"mesh_unit_mm"', "must be positive")
    neutral = obj("neutral")
    if "take" in neutral:
        if not isinstance(neutral["take"], str):
            fail('"neutral.take"', "expected a path string")
        v["neutral_take"] = os.path.normpath(
            os.path.join(os.path.dirname(os.path.abspath(path)), neutral["take"]))
        v["neutral_frame"] = num(neutral, "frame", '"neutral.frame"', 0, int)
        if v["neutral_frame"] < 0:
            fail('"neutral.frame"', "must be >= 0")
    else:
        v["neutral_take"], v["neutral_frame"] = "", 0
    stab = doc.get("stabilize", [])
    if not isinstance(stab, list) or not all(isinstance(x, str) for x in stab):
        fail('"stabilize"', "expected a list of marker names")
    v["stabilize"] = ",".join(stab)
    rbf, solver = obj("rbf"), obj("solver")
    # Fields the file lacks get the defaults, never the previous map's values.
    kernel = rbf.get("kernel")
    v["rbf_kernel"] = kernel if kernel in {k[0] for k in KERNELS} else "linear"
    stype = solver.get("type")
    v["solver_type"] = stype if stype in {k[0] for k in SOLVERS} else DEFAULT_SOLVER
    for st in NUMBER_SETTINGS:
        key = st["name"]
        field = '"solver.%s"' % key
        v[key] = num(solver, key, field, st.get("default", 0.0))
        if st.get("min") is not None and v[key] < st["min"]:
            fail(field, "must be >= %g" % st["min"])
        if st.get("max") is not None and v[key] > st["max"]:
            fail(field, "must be <= %g" % st["max"])
    markers = doc.get("markers", [])
    if not isinstance(markers, list):
        fail('"markers"', "expected a list")
    v["markers"] = []
    for i, entry in enumerate(markers):
        field = '"markers[%d]"' % i
        if not isinstance(entry, dict):
            fail(field, "expected a JSON object, got %s" % json.dumps(entry)[:40])
        if not isinstance(entry.get("name", ""), str):
            fail(field + ".name", "expected a string")
        try:
            fields = _marker_fields(entry)
        except (TypeError, ValueError) as e:
            fail(field, str(e))
        if fields["vertex"] < -1 or fields["triangle"] < -1:
            fail(field, "negative index")
        v["markers"].append((entry.get("name", ""), fields))
    return v


def load_map(s, path, context=None):
    """Loads a map into the editor. The file is parsed and checked first; on any error
    (OSError, MapError) the editor is unchanged."""
    with open(path, encoding="utf-8") as f:
        try:
            doc = json.load(f)
        except ValueError as e:
            raise MapError("%s: not valid JSON: %s" % (path, e))
    v = _parse_map(path, doc)
    mesh_object = None
    if context is not None:
        for obj in context.scene.objects:
            if obj.type == "MESH" and _mesh_base_name(obj) == v["mesh_name"]:
                mesh_object = obj
                break
    s.document = json.dumps(doc)
    s.map_path = path
    s.mesh_object = mesh_object  # cleared when no mesh of the scene matches
    s.mesh_name = v["mesh_name"]  # after mesh_object: its update sets mesh_name
    for key in ["mesh_unit_mm", "neutral_take", "neutral_frame", "stabilize", "rbf_kernel",
                "solver_type"] + [st["name"] for st in NUMBER_SETTINGS]:
        setattr(s, key, v[key])
    s.loaded_kernel, s.loaded_solver_type = s.rbf_kernel, s.solver_type
    s.markers.clear()
    for name, fields in v["markers"]:
        m = s.markers.add()
        m.name = name
        for k, x in fields.items():
            setattr(m, k, x)
    s.active_marker = 0


def new_map(s, neutral_take, frame=0, drop=""):
    """A map with every marker of the neutral take (those matching `drop` left out), unassigned."""
    names = runner.info(neutral_take)["markers"]
    if drop:
        rx = re.compile(drop)
        names = [n for n in names if not rx.fullmatch(n)]
    s.document = json.dumps({"format": "rigcast-map", "version": 1})
    s.map_path = ""
    s.neutral_take = os.path.abspath(neutral_take)
    s.neutral_frame = frame
    s.stabilize = ""
    s.rbf_kernel, s.solver_type = "linear", DEFAULT_SOLVER
    s.loaded_kernel = s.loaded_solver_type = ""
    for st in NUMBER_SETTINGS:
        setattr(s, st["name"], float(st.get("default", 0.0)))
    s.markers.clear()
    for n in names:
        m = s.markers.add()
        m.name = n
    s.active_marker = 0


def _put(d, key, value, default):
    """Writes a setting when the file had it or it is not rigcast's default."""
    if key in d or value != default:
        d[key] = value


def map_document(s, map_dir):
    """The map to write into `map_dir`: the loaded document with the edited fields updated."""
    doc = json.loads(s.document or "{}")
    doc.setdefault("format", "rigcast-map")
    doc.setdefault("version", 1)
    if str(doc.get("mesh", "")) != s.mesh_name or "mesh" not in doc:
        doc["mesh"] = s.mesh_name
    doc["mesh_unit_mm"] = _number(doc.get("mesh_unit_mm"), s.mesh_unit_mm)
    markers = []
    for m in s.markers:
        entry = json.loads(m.extra or "{}")
        entry["name"] = m.name
        for k in ("vertex", "triangle", "barycentric"):
            entry.pop(k, None)
        if m.vertex >= 0:
            entry["vertex"] = m.vertex
        elif m.triangle >= 0:
            entry["triangle"] = m.triangle
            entry["barycentric"] = json.loads(m.barycentric)
        markers.append(entry)
    doc["markers"] = markers
    if s.neutral_take:
        take = os.path.abspath(bpy.path.abspath(s.neutral_take))
        neutral = doc.get("neutral") if isinstance(doc.get("neutral"), dict) else {}
        neutral.pop("positions", None)
        old = neutral.get("take")
        if not (isinstance(old, str) and
                os.path.normpath(os.path.join(map_dir, old)) == os.path.normpath(take)):
            neutral["take"] = os.path.relpath(take, map_dir).replace(os.sep, "/")
        neutral["frame"] = s.neutral_frame
        doc["neutral"] = neutral
    stab = [x.strip() for x in s.stabilize.split(",") if x.strip()]
    _put(doc, "stabilize", stab, [])
    rbf = dict(doc.get("rbf", {}))
    if not ("kernel" in rbf and s.rbf_kernel == s.loaded_kernel):
        _put(rbf, "kernel", s.rbf_kernel, "linear")
    if rbf:
        doc["rbf"] = rbf
    solver = dict(doc.get("solver", {}))
    if not ("type" in solver and s.solver_type == s.loaded_solver_type):
        _put(solver, "type", s.solver_type, DEFAULT_SOLVER)
    for st in NUMBER_SETTINGS:
        key, default = st["name"], st.get("default", 0.0)
        value = getattr(s, key)
        if key in solver:
            number = _number(solver[key], value)
        else:  # the default as declared when the property holds it (it is float32)
            number = default if _f32(default) == value else float("%.7g" % value)
        _put(solver, key, number, default)
    if solver:
        doc["solver"] = solver
    return doc


def save_map(s, path, remember=True):
    """Writes the map; returns the names of markers that have no point yet. `remember`: the
    editor now edits this file."""
    path = os.path.abspath(bpy.path.abspath(path))
    doc = map_document(s, os.path.dirname(path))
    tmp = path + ".tmp"
    try:
        with open(tmp, "w", encoding="utf-8") as f:
            json.dump(doc, f, indent=2)
            f.write("\n")
        os.replace(tmp, path)  # never a half-written map
    finally:
        if os.path.exists(tmp):  # a failed write leaves no path.tmp behind
            try:
                os.remove(tmp)
            except OSError:
                pass
    if remember:
        s.map_path = path
        s.document = json.dumps(doc)
    return [m.name for m in s.markers if m.vertex < 0 and m.triangle < 0]


def _selected_vertex(context, s):
    """The one selected vertex of the mesh in Edit Mode (the active one when several)."""
    import bmesh

    obj = context.edit_object
    if obj is None or obj.type != "MESH":
        raise ValueError("select a vertex of the character mesh in Edit Mode")
    if s.mesh_object is not None and obj != s.mesh_object:
        raise ValueError("the mesh in Edit Mode is not the map's mesh (%s)" % s.mesh_object.name)
    bm = bmesh.from_edit_mesh(obj.data)
    active = bm.select_history.active
    if isinstance(active, bmesh.types.BMVert):
        return active.index
    sel = [v.index for v in bm.verts if v.select]
    if len(sel) != 1:
        raise ValueError("select exactly one vertex (%d selected)" % len(sel))
    return sel[0]


_file_vertex_counts = {}  # (character path, mtime) -> {mesh name: vertices}, from rigcast info


def _check_vertex_numbering(s, obj):
    """Vertex numbers mean the file's: refuse when Blender's mesh cannot have the same ones
    (e.g. the importer dropped unused vertices). Needs the character file; silent without."""
    path = os.path.abspath(bpy.path.abspath(s.character)) if s.character else ""
    if not path or not os.path.isfile(path) or obj is None:
        return
    key = (path, os.path.getmtime(path))
    if key not in _file_vertex_counts:
        meshes = runner.info(path).get("meshes", [])
        _file_vertex_counts[key] = {m["name"]: m["vertices"] for m in meshes}
    counts = _file_vertex_counts[key]
    name = s.mesh_name
    if name.isdigit() and name not in counts and int(name) < len(counts):
        name = list(counts)[int(name)]
    if name in counts and counts[name] != len(obj.data.vertices):
        raise ValueError("%s has %d vertices in Blender, mesh '%s' of %s has %d: vertex numbers "
                         "would not match the file's" % (obj.name, len(obj.data.vertices), name,
                                                         os.path.basename(path), counts[name]))


def _marker_arg(s, name):
    if not name:
        if not (0 <= s.active_marker < len(s.markers)):
            raise ValueError("no marker chosen")
        return s.markers[s.active_marker]
    m = find_marker(s, name)
    if m is None:
        raise ValueError("the map has no marker '%s'" % name)
    return m


class RIGCAST_OT_map_new(bpy.types.Operator):
    """Start a map from the neutral take's markers (all unassigned)"""

    bl_idname = "rigcast.map_new"
    bl_label = "New map from take"
    bl_options = {"REGISTER", "UNDO"}

    neutral_take: StringProperty(name="Neutral take", subtype="FILE_PATH",
                                 description="Empty: the panel's neutral take")
    frame: IntProperty(name="Frame", default=-1, min=-1, description="-1: the panel's")
    drop: StringProperty(name="Drop", description="Leave out markers whose whole name matches")
    mesh_object: StringProperty(name="Mesh object", description="Empty: the panel's")

    def execute(self, context):
        s = settings(context)
        take = bpy.path.abspath(self.neutral_take or s.neutral_take)
        if not take:
            self.report({"ERROR"}, "choose a neutral take")
            return {"CANCELLED"}
        try:
            new_map(s, take, self.frame if self.frame >= 0 else s.neutral_frame, self.drop)
        except (runner.RigcastError, re.error) as e:
            self.report({"ERROR"}, str(e))
            return {"CANCELLED"}
        if self.mesh_object:
            obj = bpy.data.objects.get(self.mesh_object)
            if obj is None or obj.type != "MESH":
                self.report({"ERROR"}, "no mesh object '%s'" % self.mesh_object)
                return {"CANCELLED"}
            s.mesh_object = obj
        self.report({"INFO"}, "%d markers to place" % len(s.markers))
        return {"FINISHED"}


def fit_map(s, context=None):
    """`rigcast map init` from the editor: the markers with a vertex assigned (at least 3) are the
    landmarks, every other marker of the list is placed by the similarity fit and the landmark
    registration and snapped onto the surface; markers the list leaves out stay out. The result
    is loaded into the editor (a failure leaves it as it was) and its log lines returned."""
    landmarks = [(m.name, m.vertex) for m in s.markers if m.vertex >= 0]
    if len(landmarks) < 3:
        raise MapError("assign at least 3 landmark vertices first (nose tip, mouth corners, chin, "
                       "forehead: README, map init), found %d" % len(landmarks))
    if not s.character:
        raise MapError("choose the character file (Retarget panel): map init reads its mesh")
    take = bpy.path.abspath(s.neutral_take)
    if not take:
        raise MapError("choose the neutral take")
    names = set(runner.info(take)["markers"])
    keep = {m.name for m in s.markers}
    left_out = sorted(names - keep)
    tmp = tempfile.mkdtemp(prefix="rigcast_fit_")
    try:
        out = os.path.join(tmp, "map.json")
        args = ["map", "init", "--markers", take, "--frame", s.neutral_frame,
                "--character", os.path.abspath(bpy.path.abspath(s.character)),
                "--out", out]
        if s.mesh_name:
            args += ["--mesh", s.mesh_name]
        for name, vertex in landmarks:
            args += ["--landmark", "%s=%d" % (name, vertex)]
        if left_out:
            args += ["--drop", "|".join(re.escape(n) for n in left_out)]
        if s.stabilize.strip():
            args += ["--stabilize", s.stabilize.strip()]
        _, stderr = runner.run(args)
        mesh_object = s.mesh_object
        load_map(s, out, context)
        if mesh_object is not None:
            s.mesh_object = mesh_object
        s.map_path = ""  # a fitted map is the user's to save
        # neutral.take is relative to the temp folder: keep the absolute one.
        doc = json.loads(s.document)
        doc.setdefault("neutral", {})["take"] = take
        s.document = json.dumps(doc)
        s.neutral_take = take
        return runner.log_lines(stderr)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def _point_world(obj, m):
    """A marker's point on the mesh object, world coordinates (None when unassigned)."""
    from mathutils import Vector

    verts = obj.data.vertices
    if m.vertex >= 0:
        return obj.matrix_world @ verts[m.vertex].co
    if m.triangle >= 0:
        corners = obj.data.polygons[m.triangle].vertices
        b = json.loads(m.barycentric)
        local = sum((verts[c].co * w for c, w in zip(corners, b)), Vector((0, 0, 0)))
        return obj.matrix_world @ local
    return None


def place_take(s, root, scene):
    """Puts an imported take's root empty where the map says the face is: the similarity
    (Umeyama) from the markers at the neutral frame to their points on the mesh. Returns the RMS
    distance left, metres."""
    import numpy
    from mathutils import Matrix

    if s.mesh_object is None:
        raise MapError("choose the map's mesh object")
    frame = int(root.get("rigcast_first_frame", 1)) + s.neutral_frame
    children = {c.name.split(".")[0]: c for c in root.children}
    src, dst = [], []
    saved = scene.frame_current
    scene.frame_set(frame)
    for m in s.markers:
        p = _point_world(s.mesh_object, m)
        c = children.get(m.name)
        if p is None or c is None or not c.animation_data:
            continue
        src.append(tuple(c.location))
        dst.append(tuple(p))
    scene.frame_set(saved)
    if len(src) < 3:
        raise MapError("%s: fewer than 3 of its markers have a point in the map" % root.name)
    a, b = numpy.array(src).T, numpy.array(dst).T
    ma, mb = a.mean(axis=1, keepdims=True), b.mean(axis=1, keepdims=True)
    ca, cb = a - ma, b - mb
    u, sv, vt = numpy.linalg.svd(cb @ ca.T)
    d = numpy.diag([1.0, 1.0, numpy.sign(numpy.linalg.det(u @ vt))])
    r = u @ d @ vt
    scale = float(numpy.trace(numpy.diag(sv) @ d) / (ca * ca).sum())
    t = mb - scale * r @ ma
    mat = numpy.eye(4)
    mat[:3, :3] = scale * r
    mat[:3, 3] = t[:, 0]
    root.matrix_world = Matrix(mat.tolist())
    rest = scale * r @ a + t - b
    return float(numpy.sqrt((rest * rest).sum(axis=0).mean()))


class RIGCAST_OT_place_take(bpy.types.Operator):
    """Move an imported take onto the character's face: the similarity from its markers at the
    neutral frame to their points in the map"""

    bl_idname = "rigcast.place_take"
    bl_label = "Place take on face"
    bl_options = {"REGISTER", "UNDO"}

    take: StringProperty(name="Take", description="The take's root empty (empty: the active "
                         "object's take)")

    def execute(self, context):
        s = settings(context)
        root = bpy.data.objects.get(self.take) if self.take else context.active_object
        while root is not None and "rigcast_take" not in root:
            root = root.parent
        if root is None:
            self.report({"ERROR"}, "select an imported take (File > Import > rigcast marker take)")
            return {"CANCELLED"}
        try:
            rms = place_take(s, root, context.scene)
        except MapError as e:
            self.report({"ERROR"}, str(e))
            return {"CANCELLED"}
        self.report({"INFO"}, "%s placed on %s: markers %.1f mm RMS from their points"
                    % (root.name, s.mesh_object.name, 1000 * rms))
        return {"FINISHED"}


class RIGCAST_OT_map_fit(bpy.types.Operator):
    """Place every marker from the assigned landmarks (>= 3), as rigcast map init does; then
    correct single markers by hand"""

    bl_idname = "rigcast.map_fit"
    bl_label = "Fit from landmarks"
    bl_options = {"REGISTER", "UNDO"}

    def execute(self, context):
        s = settings(context)
        try:
            log = fit_map(s, context)
        except (MapError, OSError, runner.RigcastError) as e:
            self.report({"ERROR"}, str(e))
            return {"CANCELLED"}
        self.report({"INFO"}, log[-1] if log else "map fitted")
        return {"FINISHED"}


class RIGCAST_OT_neutral_from_scene(bpy.types.Operator):
    """Neutral take and frame from the active imported take (or one of its markers) at the
    current frame"""

    bl_idname = "rigcast.neutral_from_scene"
    bl_label = "Neutral from scene"
    bl_options = {"REGISTER", "UNDO"}

    def execute(self, context):
        obj = context.active_object
        while obj is not None and "rigcast_take" not in obj:
            obj = obj.parent
        if obj is None:
            self.report({"ERROR"}, "make a take imported with rigcast (or a marker) active")
            return {"CANCELLED"}
        s = settings(context)
        frame = context.scene.frame_current - int(obj.get("rigcast_first_frame", 1))
        if frame < 0:
            self.report({"ERROR"}, "frame %d is before the take's first frame"
                        % context.scene.frame_current)
            return {"CANCELLED"}
        s.neutral_take = obj["rigcast_take"]
        s.neutral_frame = frame  # 0-based in the map, as rigcast counts
        return {"FINISHED"}


class RIGCAST_OT_map_load(bpy.types.Operator):
    """Load a rigcast correspondence map (JSON)"""

    bl_idname = "rigcast.map_load"
    bl_label = "Load map"
    bl_options = {"REGISTER", "UNDO"}

    filepath: StringProperty(subtype="FILE_PATH")
    filter_glob: StringProperty(default="*.json", options={"HIDDEN"})

    def invoke(self, context, event):
        context.window_manager.fileselect_add(self)
        return {"RUNNING_MODAL"}

    def execute(self, context):
        try:
            load_map(settings(context), bpy.path.abspath(self.filepath), context)
        except MapError as e:  # names the file and the field
            self.report({"ERROR"}, str(e))
            return {"CANCELLED"}
        except OSError as e:
            self.report({"ERROR"}, "%s: %s" % (self.filepath, e))
            return {"CANCELLED"}
        return {"FINISHED"}


class RIGCAST_OT_map_save(bpy.types.Operator):
    """Save the correspondence map (fields not edited here are kept as loaded)"""

    bl_idname = "rigcast.map_save"
    bl_label = "Save map"

    filepath: StringProperty(subtype="FILE_PATH", description="Empty: where it was loaded from")
    filter_glob: StringProperty(default="*.json", options={"HIDDEN"})

    def invoke(self, context, event):
        s = settings(context)
        if s.map_path:
            self.filepath = s.map_path
            return self.execute(context)
        self.filepath = "map.json"
        context.window_manager.fileselect_add(self)
        return {"RUNNING_MODAL"}

    def execute(self, context):
        s = settings(context)
        path = self.filepath or s.map_path
        if not path:
            self.report({"ERROR"}, "choose where to save the map")
            return {"CANCELLED"}
        try:
            missing = save_map(s, path)
        except OSError as e:
            self.report({"ERROR"}, str(e))
            return {"CANCELLED"}
        if missing:
            self.report({"WARNING"}, "%d marker(s) without a point: %s"
                        % (len(missing), ", ".join(missing)))
        return {"FINISHED"}


class RIGCAST_OT_assign_vertex(bpy.types.Operator):
    """Place the chosen marker on the selected vertex (Edit Mode), or on `vertex` from a script"""

    bl_idname = "rigcast.assign_vertex"
    bl_label = "Assign vertex"
    bl_options = {"REGISTER", "UNDO"}

    marker: StringProperty(name="Marker", description="Empty: the marker chosen in the list")
    vertex: IntProperty(name="Vertex", default=-1, min=-1,
                        description="-1: the vertex selected in Edit Mode")

    def execute(self, context):
        s = settings(context)
        try:
            m = _marker_arg(s, self.marker)
            v = self.vertex if self.vertex >= 0 else _selected_vertex(context, s)
            _check_vertex_numbering(s, s.mesh_object)
        except (ValueError, runner.RigcastError) as e:
            self.report({"ERROR"}, str(e))
            return {"CANCELLED"}
        obj = s.mesh_object
        if obj is not None and v >= len(obj.data.vertices):
            self.report({"ERROR"}, "vertex %d: %s has %d vertices"
                        % (v, obj.name, len(obj.data.vertices)))
            return {"CANCELLED"}
        m.vertex, m.triangle, m.barycentric = v, -1, ""
        return {"FINISHED"}


class RIGCAST_OT_assign_surface_point(bpy.types.Operator):
    """Place a marker on a surface point: a triangle and barycentric weights"""

    bl_idname = "rigcast.assign_surface_point"
    bl_label = "Assign surface point"
    bl_options = {"REGISTER", "UNDO"}

    marker: StringProperty(name="Marker")
    triangle: IntProperty(name="Triangle", default=0, min=0)
    barycentric: FloatVectorProperty(name="Barycentric", size=3, default=(1 / 3, 1 / 3, 1 / 3))

    def execute(self, context):
        s = settings(context)
        try:
            m = _marker_arg(s, self.marker)
        except ValueError as e:
            self.report({"ERROR"}, str(e))
            return {"CANCELLED"}
        m.vertex, m.triangle = -1, self.triangle
        m.barycentric = json.dumps([float("%.7g" % b) for b in self.barycentric])
        return {"FINISHED"}


class RIGCAST_OT_clear_marker(bpy.types.Operator):
    """Remove the chosen marker's point"""

    bl_idname = "rigcast.clear_marker"
    bl_label = "Clear"
    bl_options = {"REGISTER", "UNDO"}

    marker: StringProperty(name="Marker")

    def execute(self, context):
        s = settings(context)
        try:
            m = _marker_arg(s, self.marker)
        except ValueError as e:
            self.report({"ERROR"}, str(e))
            return {"CANCELLED"}
        m.vertex, m.triangle, m.barycentric = -1, -1, ""
        return {"FINISHED"}


class RIGCAST_OT_select_marker_vertex(bpy.types.Operator):
    """Select the chosen marker's vertex in Edit Mode"""

    bl_idname = "rigcast.select_marker_vertex"
    bl_label = "Show vertex"

    def execute(self, context):
        import bmesh

        s = settings(context)
        obj = context.edit_object
        try:
            m = _marker_arg(s, "")
        except ValueError as e:
            self.report({"ERROR"}, str(e))
            return {"CANCELLED"}
        if obj is None or obj.type != "MESH" or m.vertex < 0:
            self.report({"ERROR"}, "needs Edit Mode on the mesh and a marker with a vertex")
            return {"CANCELLED"}
        bm = bmesh.from_edit_mesh(obj.data)
        bm.verts.ensure_lookup_table()
        if m.vertex >= len(bm.verts):
            self.report({"ERROR"}, "vertex %d out of range" % m.vertex)
            return {"CANCELLED"}
        for v in bm.verts:
            v.select = False
        bm.verts[m.vertex].select = True
        bm.select_flush(False)
        bmesh.update_edit_mesh(obj.data)
        return {"FINISHED"}


class RIGCAST_UL_markers(bpy.types.UIList):
    def draw_item(self, context, layout, data, item, icon, active_data, active_propname, index):
        row = layout.row()
        if item.vertex >= 0:
            row.label(text=item.name, icon="VERTEXSEL")
            row.label(text="vertex %d" % item.vertex)
        elif item.triangle >= 0:
            row.label(text=item.name, icon="FACESEL")
            row.label(text="triangle %d" % item.triangle)
        else:
            row.alert = True  # markers without a point stand out
            row.label(text=item.name, icon="ERROR")
            row.label(text="no point")


class RIGCAST_UL_paths(bpy.types.UIList):
    def draw_item(self, context, layout, data, item, icon, active_data, active_propname, index):
        layout.prop(item, "path", text="", emboss=False)


class VIEW3D_PT_rigcast_map(bpy.types.Panel):
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "rigcast"
    bl_label = "Correspondences"

    def draw(self, context):
        s = settings(context)
        col = self.layout.column()
        col.prop(s, "mesh_object")
        col.prop(s, "mesh_name")
        col.prop(s, "mesh_unit_mm")
        col.prop(s, "neutral_take")
        row = col.row(align=True)
        row.prop(s, "neutral_frame")
        row.operator("rigcast.neutral_from_scene", text="", icon="EYEDROPPER")
        row = col.row(align=True)
        row.operator("rigcast.map_new", icon="FILE_NEW")
        row.operator("rigcast.map_load", icon="FILEBROWSER")
        row.operator("rigcast.map_save", icon="FILE_TICK")
        row = col.row(align=True)
        row.operator("rigcast.map_fit", icon="SNAP_ON")
        row.operator("rigcast.place_take", icon="EMPTY_AXIS")
        if s.map_path:
            col.label(text=os.path.basename(s.map_path), icon="FILE")
        missing = sum(1 for m in s.markers if m.vertex < 0 and m.triangle < 0)
        if missing:
            r = col.row()
            r.alert = True
            r.label(text="%d of %d markers without a point" % (missing, len(s.markers)),
                    icon="ERROR")
        col.template_list("RIGCAST_UL_markers", "", s, "markers", s, "active_marker", rows=8)
        row = col.row(align=True)
        row.operator("rigcast.assign_vertex", text="Assign selected vertex")
        row.operator("rigcast.select_marker_vertex", text="", icon="RESTRICT_SELECT_OFF")
        row.operator("rigcast.clear_marker", text="", icon="X")
        box = col.box()
        box.label(text="Solve settings")
        box.prop(s, "stabilize")
        box.prop(s, "rbf_kernel")
        box.prop(s, "solver_type")
        for name in SOLVER_NUMBERS.get(s.solver_type, ()):  # the chosen solver's settings
            box.prop(s, name)


classes = (RigcastMarker, RigcastPath, RigcastSettings, RIGCAST_OT_map_new, RIGCAST_OT_map_fit,
           RIGCAST_OT_place_take,
           RIGCAST_OT_neutral_from_scene, RIGCAST_OT_map_load,
           RIGCAST_OT_map_save, RIGCAST_OT_assign_vertex, RIGCAST_OT_assign_surface_point,
           RIGCAST_OT_clear_marker, RIGCAST_OT_select_marker_vertex, RIGCAST_UL_markers,
           RIGCAST_UL_paths, VIEW3D_PT_rigcast_map)


def register():
    for c in classes:
        bpy.utils.register_class(c)
    bpy.types.Scene.rigcast = PointerProperty(type=RigcastSettings)


def unregister():
    del bpy.types.Scene.rigcast
    for c in reversed(classes):
        bpy.utils.unregister_class(c)
