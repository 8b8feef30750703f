#include "rigcast/rig/character_obj_folder.h"

#include <OpenMesh/Core/IO/MeshIO.hh>
#include <OpenMesh/Core/Mesh/TriMesh_ArrayKernelT.hh>
#include <OpenMesh/Core/System/omstream.hh>
#include <algorithm>
#include <charconv>
#include <filesystem>
#include <string_view>
#include <vector>

#include "rigcast/core/byte_source.h"

namespace rigcast {
namespace {

namespace fs = std::filesystem;

struct ObjTraits : OpenMesh::DefaultTraits {
  typedef OpenMesh::Vec3d Point;
};
using ObjMesh = OpenMesh::TriMesh_ArrayKernelT<ObjTraits>;

struct ObjData {
  std::vector<double> v;  // x y z per vertex
  std::vector<int> tris;  // only filled when faces are wanted
};

// The blanks of C's isspace, which OpenMesh's reader (operator>>) also splits on: with fewer, a
// line such as "f\v33v ..." was no face here but one there, and aborted OpenMesh (found by
// fuzz_obj_folder).
bool is_space(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f'; }

std::string_view next_token(std::string_view& s) {
  size_t i = 0;
  while (i < s.size() && is_space(s[i])) ++i;
  size_t j = i;
  while (j < s.size() && !is_space(s[j])) ++j;
  std::string_view t = s.substr(i, j - i);
  s.remove_prefix(j);
  return t;
}

// A small strict OBJ reader: `v x y z [w]` and, when `faces`, `f a[/b[/c]] ...` (fan
// triangulated, 1-based or negative indices). Other statements are ignored.
Status read_obj(const std::string& path, bool faces, ObjData* out) {
  auto src = open_file_source(path);
  if (!src.ok()) return src.status();
  auto text = read_all(**src);
  if (!text.ok()) return text.status();
  std::string_view all = *text;
  size_t line_no = 0;
  std::vector<int64_t> poly;
  while (!all.empty()) {
    const size_t nl = all.find('\n');
    std::string_view line = all.substr(0, nl);
    all.remove_prefix(nl == std::string_view::npos ? all.size() : nl + 1);
    ++line_no;
    std::string_view rest = line;
    const std::string_view key = next_token(rest);
    if (key == "v") {
      for (int k = 0; k < 3; ++k) {
        const std::string_view tok = next_token(rest);
        double d = 0;
        auto r = std::from_chars(tok.data(), tok.data() + tok.size(), d);
        if (tok.empty() || r.ec != std::errc() || r.ptr != tok.data() + tok.size())
          return InvalidInput(path + ": line " + std::to_string(line_no) +
                              ": expected 3 vertex coordinates, found '" +
                              std::string(line.substr(0, 60)) + "'");
        out->v.push_back(d);
      }
    } else if (key == "f" && faces) {
      poly.clear();
      const int64_t nv = static_cast<int64_t>(out->v.size() / 3);
      for (std::string_view tok = next_token(rest); !tok.empty(); tok = next_token(rest)) {
        const std::string_view first = tok.substr(0, tok.find('/'));
        int64_t idx = 0;
        auto r = std::from_chars(first.data(), first.data() + first.size(), idx);
        if (first.empty() || r.ec != std::errc() || r.ptr != first.data() + first.size() ||
            idx == 0)
          return InvalidInput(path + ": line " + std::to_string(line_no) +
                              ": expected a vertex index, found '" + std::string(tok) + "'");
        idx = idx > 0 ? idx - 1 : nv + idx;
        if (idx < 0 || idx >= nv)
          return InvalidInput(path + ": line " + std::to_string(line_no) +
                              ": expected a vertex index in [1, " + std::to_string(nv) +
                              "], found '" + std::string(first) + "'");
        poly.push_back(idx);
      }
      if (poly.size() < 3)
        return InvalidInput(path + ": line " + std::to_string(line_no) +
                            ": expected a face of at least 3 vertices, found " +
                            std::to_string(poly.size()));
      for (size_t i = 1; i + 1 < poly.size(); ++i) {
        out->tris.push_back(static_cast<int>(poly[0]));
        out->tris.push_back(static_cast<int>(poly[i]));
        out->tris.push_back(static_cast<int>(poly[i + 1]));
      }
    }
  }
  return Status::Ok();
}

bool is_obj(const fs::path& p) {
  std::string ext = p.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return std::tolower(c); });
  return ext == ".obj";
}

}  // namespace

Expected<Character> load_obj_folder_character(const std::string& dir, const std::string& neutral) {
  try {
    std::error_code ec;
    if (!fs::is_directory(dir, ec)) return IoError(dir + ": cannot open: not a directory");
    std::vector<fs::path> objs;
    for (const auto& e : fs::directory_iterator(dir, ec))
      if (e.is_regular_file() && is_obj(e.path())) objs.push_back(e.path());
    if (ec) return IoError(dir + ": cannot list: " + ec.message());
    std::sort(objs.begin(), objs.end());
    if (objs.empty())
      return InvalidInput(dir +
                          ": a folder without .obj files; expected a character: a glTF/GLB, "
                          "FBX, DAE or OBJ file, or a folder of OBJ shapes");
    fs::path neutral_path;
    if (!neutral.empty()) {
      neutral_path = fs::path(dir) / neutral;
      if (std::find(objs.begin(), objs.end(), neutral_path) == objs.end())
        return InvalidInput(dir + ": neutral: expected '" + neutral +
                            "' to be an .obj file in the folder, found no such file");
    } else if (std::find(objs.begin(), objs.end(), fs::path(dir) / "neutral.obj") != objs.end()) {
      neutral_path = fs::path(dir) / "neutral.obj";
    } else {
      std::vector<fs::path> cands;
      for (const auto& p : objs)
        if (p.filename().string().find("neutral") != std::string::npos) cands.push_back(p);
      if (cands.size() != 1)
        return InvalidInput(dir +
                            ": neutral: expected neutral.obj or one .obj named *neutral*, "
                            "found " +
                            std::to_string(cands.size()) +
                            " candidates (name it with option 'neutral')");
      neutral_path = cands[0];
    }

    // The neutral: faces through OpenMesh, positions from the v lines. The strict reader sees
    // every face first: Debian's OpenMesh 9 is built with assertions, and a face such as
    // `f /3/1` (no vertex index) aborts the process inside its OBJ reader (found by
    // fuzz_obj_folder).
    ObjData base;
    RIGCAST_RETURN_IF_ERROR(read_obj(neutral_path.string(), true, &base));
    const Eigen::Index v = static_cast<Eigen::Index>(base.v.size() / 3);
    if (v == 0) return InvalidInput(neutral_path.string() + ": expected vertices, found none");
    std::vector<int> tris;
    {
      ObjMesh om;
      OpenMesh::IO::Options opt;
      omerr().disable();
      omlog().disable();
      const bool ok = OpenMesh::IO::read_mesh(om, neutral_path.string(), opt);
      omerr().enable();
      omlog().enable();
      if (ok && static_cast<Eigen::Index>(om.n_vertices()) == v) {
        for (auto f : om.faces()) {
          for (auto fv : om.fv_range(f)) tris.push_back(fv.idx());
        }
      } else {
        tris = std::move(base.tris);  // OpenMesh changed the vertex set (or failed)
      }
    }

    Character c;
    c.file = dir;
    c.format = "obj-folder";
    CharacterMesh mesh;
    mesh.name = neutral_path.stem().string();
    mesh.neutral = Eigen::Map<const Eigen::Matrix3Xd>(base.v.data(), 3, v);
    mesh.primitive_offsets = {0};
    mesh.triangles = Eigen::Map<const Eigen::Matrix3Xi>(tris.data(), 3,
                                                        static_cast<Eigen::Index>(tris.size() / 3));
    for (const auto& p : objs) {
      if (p == neutral_path) continue;
      ObjData shape;
      RIGCAST_RETURN_IF_ERROR(read_obj(p.string(), false, &shape));
      const Eigen::Index sv = static_cast<Eigen::Index>(shape.v.size() / 3);
      if (sv != v)
        return InvalidInput(p.string() + ": expected " + std::to_string(v) +
                            " vertices as in the neutral " + neutral_path.filename().string() +
                            ", found " + std::to_string(sv));
      MorphTarget t;
      t.name = p.stem().string();
      t.deltas = Eigen::Map<const Eigen::Matrix3Xd>(shape.v.data(), 3, v) - mesh.neutral;
      mesh.targets.push_back(std::move(t));
    }
    mesh.nodes = {0};
    CharacterNode node;
    node.name = mesh.name;
    node.mesh = 0;
    c.nodes.push_back(std::move(node));
    c.meshes.push_back(std::move(mesh));
    if (Status s = c.Validate(); !s.ok()) return InvalidInput(dir + ": " + s.message());
    return c;
  } catch (const std::bad_alloc&) {
    return Internal(dir + ": out of memory while loading the OBJ folder");
  } catch (const std::exception& e) {
    return InvalidInput(dir + ": expected readable OBJ files, found: " + e.what());
  }
}

}  // namespace rigcast
