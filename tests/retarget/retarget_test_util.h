// Shared by the retarget tests: a small synthetic face written as an OBJ folder, and reading
// the weights of a written glTF animation back with tinygltf.
#pragma once

#include <tiny_gltf.h>

#include <Eigen/Core>
#include <cmath>
#include <fstream>
#include <string>
#include <vector>

#include "rigcast/retarget/correspondence_map.h"
#include "test_util.h"

namespace rigcast::test {

// A 12 x 12 vertex curved sheet (cm) with 4 smooth, independent shapes; written as
// neutral.obj + one OBJ per shape into `dir`. Returns the neutral (3 x V) and the deltas.
struct SheetFace {
  Eigen::Matrix3Xd neutral;
  std::vector<std::string> names{"jawOpen", "smile", "pucker", "browUp"};
  std::vector<Eigen::Matrix3Xd> deltas;
};

inline SheetFace write_sheet_face(const std::string& dir) {
  const int n = 12;
  SheetFace face;
  face.neutral.resize(3, n * n);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      const double x = (i - 5.5) * 1.5, y = (j - 5.5) * 1.5;
      face.neutral.col(i * n + j) << x, y, 5 - 0.02 * (x * x + y * y);
    }
  for (int k = 0; k < 4; ++k) {
    Eigen::Matrix3Xd d(3, n * n);
    for (int v = 0; v < n * n; ++v) {
      const double x = face.neutral(0, v), y = face.neutral(1, v);
      switch (k) {
        case 0:
          d.col(v) << 0, -0.8 * std::exp(-(y + 5) * (y + 5) / 8), 0.1;
          break;
        case 1:
          d.col(v) << 0.3 * x / 8, 0.4 * std::exp(-x * x / 30), 0;
          break;
        case 2:
          d.col(v) << -0.2 * x / 8, 0, 0.6 * std::exp(-(x * x + y * y) / 10);
          break;
        default:
          d.col(v) << 0, 0.5 * std::max(0.0, y / 8), 0.05 * x / 8;
          break;
      }
    }
    face.deltas.push_back(d);
  }
  auto write = [&](const std::string& file, const Eigen::Matrix3Xd& v) {
    std::ofstream f(dir + "/" + file);
    f.precision(17);
    for (int c = 0; c < v.cols(); ++c)
      f << "v " << v(0, c) << " " << v(1, c) << " " << v(2, c) << "\n";
    for (int i = 0; i + 1 < n; ++i)
      for (int j = 0; j + 1 < n; ++j) {
        const int a = i * n + j + 1, b = a + 1, c = a + n, d = c + 1;  // 1-based
        f << "f " << a << " " << c << " " << b << "\n"
          << "f " << b << " " << c << " " << d << "\n";
      }
  };
  write("neutral.obj", face.neutral);
  for (int k = 0; k < 4; ++k) write(face.names[k] + ".obj", face.neutral + face.deltas[k]);
  return face;
}

// A map whose neutral markers are the mesh points in mm (mesh in cm): the RBF is then an exact
// scaling, so the solve sees the rig's own motion.
inline CorrespondenceMap identity_map(const Eigen::Matrix3Xd& mesh_neutral,
                                      const std::vector<int>& verts, double mm_per_unit) {
  CorrespondenceMap m;
  m.mesh_unit_mm = mm_per_unit;
  for (size_t i = 0; i < verts.size(); ++i) {
    MarkerCorrespondence c;
    c.name = "M" + std::to_string(i);
    c.vertex = verts[i];
    m.markers.push_back(c);
    m.neutral_positions[c.name] = mm_per_unit * mesh_neutral.col(verts[i]);
  }
  return m;
}

// The rotation samples (x, y, z, w per column) of node `node` in animation `name`.
inline Eigen::Matrix4Xd read_rotations(const std::string& path, const std::string& name, int node) {
  tinygltf::TinyGLTF loader;
  tinygltf::Model m;
  std::string err, warn;
  EXPECT_TRUE(loader.LoadBinaryFromFile(&m, &err, &warn, path)) << err;
  for (const auto& anim : m.animations) {
    if (anim.name != name) continue;
    for (const auto& ch : anim.channels) {
      if (ch.target_path != "rotation" || ch.target_node != node) continue;
      const tinygltf::Accessor& a = m.accessors[anim.samplers[ch.sampler].output];
      const tinygltf::BufferView& v = m.bufferViews[a.bufferView];
      const auto* f = reinterpret_cast<const float*>(m.buffers[v.buffer].data.data() +
                                                     v.byteOffset + a.byteOffset);
      Eigen::Matrix4Xd out(4, a.count);
      for (size_t i = 0; i < 4 * a.count; ++i) out(i % 4, i / 4) = f[i];
      return out;
    }
  }
  ADD_FAILURE() << "no rotation channel for node " << node << " in " << name;
  return {};
}

// The weights animation `name` of a written glTF: K x T for the first weights channel.
inline Eigen::MatrixXd read_weights(const std::string& path, const std::string& name,
                                    std::vector<double>* times = nullptr) {
  tinygltf::TinyGLTF loader;
  tinygltf::Model m;
  std::string err, warn;
  const bool binary = path.size() > 4 && path.substr(path.size() - 4) == ".glb";
  const bool ok = binary ? loader.LoadBinaryFromFile(&m, &err, &warn, path)
                         : loader.LoadASCIIFromFile(&m, &err, &warn, path);
  EXPECT_TRUE(ok) << err;
  if (!ok) return {};
  auto floats = [&](int accessor) {
    const tinygltf::Accessor& a = m.accessors[accessor];
    const tinygltf::BufferView& v = m.bufferViews[a.bufferView];
    const int comps = tinygltf::GetNumComponentsInType(a.type);
    std::vector<double> out(a.count * comps);
    const auto* p = reinterpret_cast<const float*>(m.buffers[v.buffer].data.data() + v.byteOffset +
                                                   a.byteOffset);
    for (size_t i = 0; i < out.size(); ++i) out[i] = p[i];
    return out;
  };
  for (const auto& anim : m.animations) {
    if (anim.name != name) continue;
    for (const auto& ch : anim.channels) {
      if (ch.target_path != "weights") continue;
      const auto& s = anim.samplers[ch.sampler];
      const std::vector<double> t = floats(s.input), w = floats(s.output);
      if (times) *times = t;
      const size_t k = w.size() / t.size();
      Eigen::MatrixXd out(k, t.size());
      for (size_t i = 0; i < w.size(); ++i) out(i % k, i / k) = w[i];
      return out;
    }
  }
  ADD_FAILURE() << path << ": no weights animation named " << name;
  return {};
}

}  // namespace rigcast::test
