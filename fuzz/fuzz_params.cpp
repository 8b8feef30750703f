// libFuzzer entry point for PCA parameter files and their sidecars (`--params`): the input is
// split at the first NUL byte into the sidecar JSON and the raw float32 payload, written to a
// private temp folder (the readers take paths, as the CLI does); both must give a value or an
// error, never a crash, a hang or an allocation the input does not justify.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

#include "rigcast/pca/param_file.h"

namespace {
const std::string& dir() {
  static const std::string d = [] {
    char tmpl[] = "/tmp/rigcast_fuzz_params_XXXXXX";
    const char* made = mkdtemp(tmpl);
    if (!made) std::abort();
    return std::string(made);
  }();
  return d;
}

void write(const std::string& path, const uint8_t* p, size_t n) {
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) std::abort();
  if (n && std::fwrite(p, 1, n, f) != n) std::abort();
  std::fclose(f);
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const uint8_t* nul = static_cast<const uint8_t*>(std::memchr(data, 0, size));
  const size_t side = nul ? static_cast<size_t>(nul - data) : size;
  const std::string path = dir() + "/p.f32";
  write(path + ".json", data, side);
  write(path, nul ? nul + 1 : data + size, nul ? size - side - 1 : 0);
  auto info = rigcast::read_param_sidecar(path);
  const int columns = info.ok() ? info->columns : 1 + static_cast<int>(size % 7);
  (void)rigcast::read_param_file(path, columns);
  return 0;
}
