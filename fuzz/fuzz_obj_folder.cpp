// libFuzzer entry point for the OBJ-folder character loader (OpenMesh plus rigcast's own strict
// OBJ reader, topology checks and deltas). The input is a folder packed into one buffer: files
// separated by a line "--8<--"; the first is neutral.obj, the others shape_1.obj, shape_2.obj, ...
// (at most 8 files). They are written into one scratch folder per process, then loaded.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <string_view>

#include "rigcast/rig/character_obj_folder.h"

namespace {

const std::string& scratch() {
  static const std::string dir = [] {
    std::string t = (std::filesystem::temp_directory_path() / "rigcast_fuzz_obj_XXXXXX").string();
    if (!::mkdtemp(t.data())) std::abort();
    return t;
  }();
  return dir;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  namespace fs = std::filesystem;
  const std::string& dir = scratch();
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec)) fs::remove(e.path(), ec);
  std::string_view in(reinterpret_cast<const char*>(data), size);
  constexpr std::string_view kCut = "\n--8<--\n";
  for (int file = 0; file < 8 && !in.empty(); ++file) {
    const size_t cut = in.find(kCut);
    const std::string_view part = in.substr(0, cut);
    const std::string name = file == 0 ? "neutral.obj" : "shape_" + std::to_string(file) + ".obj";
    FILE* f = std::fopen((dir + "/" + name).c_str(), "wb");
    if (!f) std::abort();
    std::fwrite(part.data(), 1, part.size(), f);
    std::fclose(f);
    in = cut == std::string_view::npos ? std::string_view() : in.substr(cut + kCut.size());
  }
  auto c = rigcast::load_obj_folder_character(dir);
  if (c.ok() && !c->Validate().ok()) __builtin_trap();  // a loader must return valid characters
  return 0;
}
