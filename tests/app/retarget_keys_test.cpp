// retarget --max-error: the written file, played back as glTF plays it (lerp for weights,
// slerp for rotations) and sampled at every original frame, stays within the bound of the
// unreduced output on every channel (jaw and head joints, the face's weights); the report
// gives the keys and the deviation measured.
#include <gtest/gtest.h>
#include <tiny_gltf.h>

#include <Eigen/Geometry>
#include <nlohmann/json.hpp>

#include "rigcast/app/retarget_command.h"
#include "rigcast/app/take_convert.h"
#include "test_util.h"

namespace rigcast {
namespace {

struct Channel {
  std::string key;  // node/path
  std::vector<float> times, values;
  int width = 0;
};

std::vector<Channel> channels_of(const std::string& glb) {
  tinygltf::TinyGLTF loader;
  tinygltf::Model m;
  std::string err, warn;
  EXPECT_TRUE(loader.LoadBinaryFromFile(&m, &err, &warn, glb)) << err;
  auto floats = [&](int index) {
    const tinygltf::Accessor& a = m.accessors[index];
    const tinygltf::BufferView& v = m.bufferViews[a.bufferView];
    const int n = tinygltf::GetNumComponentsInType(a.type);
    const auto* p = reinterpret_cast<const float*>(m.buffers[v.buffer].data.data() + v.byteOffset +
                                                   a.byteOffset);
    return std::vector<float>(p, p + a.count * n);
  };
  std::vector<Channel> out;
  for (const auto& anim : m.animations)
    for (const auto& ch : anim.channels) {
      const auto& s = anim.samplers[ch.sampler];
      Channel c;
      c.key = anim.name + "/" + std::to_string(ch.target_node) + "/" + ch.target_path;
      c.times = floats(s.input);
      c.values = floats(s.output);
      c.width = static_cast<int>(c.values.size() / c.times.size());
      out.push_back(std::move(c));
    }
  return out;
}

// Channel `r` (reduced) played at time t, as a glTF player does it.
Eigen::VectorXd play(const Channel& r, float t, bool rotation) {
  size_t i = 1;
  while (i + 1 < r.times.size() && r.times[i] < t) ++i;
  const double a = std::clamp((t - r.times[i - 1]) / double(r.times[i] - r.times[i - 1]), 0.0, 1.0);
  auto at = [&](size_t k) {
    return Eigen::Map<const Eigen::VectorXf>(r.values.data() + k * r.width, r.width)
        .cast<double>()
        .eval();
  };
  if (!rotation) return (1 - a) * at(i - 1) + a * at(i);
  const Eigen::VectorXd p = at(i - 1), q = at(i);
  const Eigen::Quaterniond qa(p[3], p[0], p[1], p[2]), qb(q[3], q[0], q[1], q[2]);
  const Eigen::Quaterniond s = qa.slerp(a, qb);
  return Eigen::Vector4d(s.x(), s.y(), s.z(), s.w());
}

TEST(RetargetKeys, PlaybackStaysWithinTheBoundOnEveryChannel) {
  test::TempDir dir;
  const std::string s = std::string(RIGCAST_SOURCE_DIR) + "/samples/";
  TakeConvertOptions cut;
  cut.input = s + "animface_cheeks.c3d";
  cut.output = dir.file("cheeks.c3d");
  cut.first = 200;
  cut.end = 600;
  ASSERT_TRUE(take_convert(cut, nullptr).ok());
  RetargetOptions o;
  o.character = s + "characters/rocketbox_male_08.glb";
  o.map = s + "characters/rocketbox_male_08.map.json";
  o.takes = {dir.file("cheeks.c3d")};
  o.solver = "hybrid";
  o.head_joint = "Bip01 Head";
  o.any_character = true;  // the cut take is not the map's neutral take; the character is
  o.out = dir.file("full.glb");
  ASSERT_TRUE(retarget(o, nullptr).ok());
  const double bound = 0.01;
  o.max_error = bound;
  o.out = dir.file("reduced.glb");
  o.report = dir.file("r.json");
  std::vector<std::string> log;
  Status st = retarget(o, &log);
  ASSERT_TRUE(st.ok()) << st.message();
  const auto full = channels_of(dir.file("full.glb")),
             reduced = channels_of(dir.file("reduced.glb"));
  ASSERT_EQ(full.size(), reduced.size());
  ASSERT_EQ(full.size(), 3u);  // the face's weights, the jaw, the head
  size_t before = 0, after = 0;
  for (size_t c = 0; c < full.size(); ++c) {
    const Channel &f = full[c], &r = reduced[c];
    ASSERT_EQ(f.key, r.key);
    const bool rotation = f.key.find("/rotation") != std::string::npos;
    before += f.times.size();
    after += r.times.size();
    EXPECT_LT(r.times.size(), f.times.size()) << f.key;
    double worst = 0;
    for (size_t t = 0; t < f.times.size(); ++t) {
      const Eigen::VectorXd want =
          Eigen::Map<const Eigen::VectorXf>(f.values.data() + t * f.width, f.width).cast<double>();
      const Eigen::VectorXd got = play(r, f.times[t], rotation);
      if (rotation) {
        const Eigen::Quaterniond a(want[3], want[0], want[1], want[2]),
            b(got[3], got[0], got[1], got[2]);
        worst = std::max(worst, a.angularDistance(b) * 180 / 3.14159265358979);
      } else {
        worst = std::max(worst, (got - want).cwiseAbs().maxCoeff());
      }
    }
    // The bound, plus float storage (weights 1e-6; a rotation's float quaternion 1e-4 degrees).
    EXPECT_LE(worst, bound + (rotation ? 2e-4 : 1e-6)) << f.key;
  }
  const auto rep = nlohmann::json::parse(test::slurp(dir.file("r.json")));
  const auto& keys = rep["clips"][0]["keys"];
  EXPECT_EQ(keys["before"].get<size_t>(), before);
  EXPECT_EQ(keys["after"].get<size_t>(), after);
  EXPECT_LE(keys["max_weight_error"].get<double>(), bound);
  EXPECT_LE(keys["max_rotation_error_deg"].get<double>(), bound);
  bool said = false;
  for (const auto& l : log)
    said = said || l.find("largest deviation measured") != std::string::npos;
  EXPECT_TRUE(said);
}

}  // namespace
}  // namespace rigcast
