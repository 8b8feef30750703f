// Shared test helpers: where the conformance data lives, and temporary directories.
#pragma once

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>

namespace rigcast::test {

// ../shared/data (or $RIGCAST_SHARED_DATA); empty when absent.
inline std::string shared_data() {
  const char* env = std::getenv("RIGCAST_SHARED_DATA");
  std::string dir = env && *env ? env : RIGCAST_SHARED_DATA_DEFAULT;
  return std::filesystem::is_directory(dir) ? dir : std::string();
}

// The whole file as bytes ("" when it cannot be read).
inline std::string slurp(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

// Whether `s` is valid UTF-8 by its byte structure (as a terminal or a log parser needs it).
inline bool valid_utf8(const std::string& s) {
  for (size_t i = 0; i < s.size();) {
    const auto c = static_cast<unsigned char>(s[i]);
    const size_t n = c < 0x80 ? 1 : (c >> 5) == 6 ? 2 : (c >> 4) == 14 ? 3 : (c >> 3) == 30 ? 4 : 0;
    if (n == 0 || i + n > s.size()) return false;
    for (size_t k = 1; k < n; ++k)
      if ((static_cast<unsigned char>(s[i + k]) & 0xc0) != 0x80) return false;
    i += n;
  }
  return true;
}

// A fresh, empty directory under the system temp dir, removed when the object dies.
class TempDir {
 public:
  TempDir() {
    std::random_device rd;
    path_ = std::filesystem::temp_directory_path() /
            ("rigcast_test_" + std::to_string(rd()) + std::to_string(rd()));
    std::filesystem::create_directories(path_);
  }
  ~TempDir() {
    keep_gltf();
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  std::string file(const std::string& name) const { return (path_ / name).string(); }
  const std::filesystem::path& path() const { return path_; }

 private:
  // With $RIGCAST_KEEP_GLTF set, every .glb/.gltf (and the .bin files beside it) left here is
  // copied to KEEP/<suite>.<test>/ first, so that the three.js test plays every glTF the suite
  // writes (tests/three).
  void keep_gltf() const {
    const char* keep = std::getenv("RIGCAST_KEEP_GLTF");
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    if (!keep || !*keep || !info) return;
    namespace fs = std::filesystem;
    std::error_code ec;
    const fs::path to =
        fs::path(keep) / (std::string(info->test_suite_name()) + "." + info->name());
    for (fs::recursive_directory_iterator it(path_, ec), end; !ec && it != end; it.increment(ec)) {
      const std::string ext = it->path().extension().string();
      if (!it->is_regular_file() || (ext != ".glb" && ext != ".gltf" && ext != ".bin")) continue;
      const fs::path dest = to / fs::relative(it->path(), path_, ec);
      fs::create_directories(dest.parent_path(), ec);
      fs::copy_file(it->path(), dest, fs::copy_options::overwrite_existing, ec);
    }
  }

  std::filesystem::path path_;
};

}  // namespace rigcast::test

// Conformance tests need ../shared/data; without it they say so once and stop.
#define RIGCAST_REQUIRE_SHARED_DATA()                        \
  const std::string shared = ::rigcast::test::shared_data(); \
  if (shared.empty()) GTEST_SKIP() << "skipped: no shared data"
