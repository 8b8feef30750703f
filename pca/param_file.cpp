#include "rigcast/pca/param_file.h"

#include <bit>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <nlohmann/json.hpp>
#include <vector>

#include "rigcast/core/atomic_file.h"
#include "rigcast/core/byte_source.h"

namespace rigcast {

static_assert(std::endian::native == std::endian::little, "param files are little-endian");

Status write_param_file(const std::string& path, const Eigen::MatrixXd& params,
                        const ParamFileInfo& info) {
  if (params.rows() != info.columns || params.cols() != info.frames)
    return Internal(path + ": params: expected " + std::to_string(info.columns) + " x " +
                    std::to_string(info.frames) + ", found " + std::to_string(params.rows()) +
                    " x " + std::to_string(params.cols()));
  Status s = write_file_atomic(path, [&](std::FILE* f) -> Status {
    std::vector<float> row(static_cast<size_t>(params.rows()));
    for (Eigen::Index t = 0; t < params.cols(); ++t) {
      for (Eigen::Index c = 0; c < params.rows(); ++c) row[c] = static_cast<float>(params(c, t));
      if (std::fwrite(row.data(), sizeof(float), row.size(), f) != row.size())
        return IoError(path + ": write failed");
    }
    return Status::Ok();
  });
  if (!s.ok()) return s;
  nlohmann::json j;
  j["format"] = "rigcast-pca-params";
  j["version"] = 1;
  j["encoding"] = "float32 little-endian, one frame per row";
  j["k"] = info.k;
  j["columns"] = info.columns;
  j["frames"] = info.frames;
  j["first_frame"] = info.first_frame;
  j["rate_hz"] = info.rate_hz;
  j["speaker"] = info.speaker;
  j["basis_hash"] = info.basis_hash;
  j["source"] = info.source;
  const std::string text = j.dump(2, ' ', false, nlohmann::json::error_handler_t::replace) + "\n";
  return write_file_atomic(path + ".json", [&](std::FILE* f) -> Status {
    return std::fwrite(text.data(), 1, text.size(), f) == text.size()
               ? Status::Ok()
               : IoError(path + ".json: write failed");
  });
}

Expected<Eigen::MatrixXd> read_param_file(const std::string& path, int columns) {
  if (columns < 1)
    return InvalidInput(path + ": columns: expected >= 1, found " + std::to_string(columns));
  auto src = open_file_source(path);
  if (!src.ok()) return src.status();
  const uint64_t size = (*src)->size();
  const uint64_t row = 4ull * static_cast<uint64_t>(columns);
  if (size == 0 || size % row != 0)
    return InvalidInput(path + ": size: expected a whole number of frames of " +
                        std::to_string(columns) + " float32 values (" + std::to_string(row) +
                        " bytes each), found " + std::to_string(size) + " bytes");
  const uint64_t frames = size / row;
  if (frames > static_cast<uint64_t>(std::numeric_limits<int>::max()))
    return InvalidInput(path + ": frames: too many (" + std::to_string(frames) + ")");
  std::vector<float> raw(static_cast<size_t>(size / 4));
  RIGCAST_RETURN_IF_ERROR((*src)->read(0, size, raw.data()));
  Eigen::MatrixXd out(columns, static_cast<Eigen::Index>(frames));
  for (uint64_t t = 0; t < frames; ++t)
    for (int c = 0; c < columns; ++c) {
      const float v = raw[t * columns + c];
      if (!std::isfinite(v))
        return InvalidInput(path + ": frame " + std::to_string(t) + " column " + std::to_string(c) +
                            ": expected a finite number, found " + std::to_string(v));
      out(c, static_cast<Eigen::Index>(t)) = v;
    }
  return out;
}

Expected<ParamFileInfo> read_param_sidecar(const std::string& param_path) {
  const std::string path = param_path + ".json";
  auto src = open_file_source(path);
  if (!src.ok()) return src.status();
  auto text = read_all(**src);
  if (!text.ok()) return text.status();
  nlohmann::json j = nlohmann::json::parse(*text, nullptr, false);
  if (j.is_discarded() || !j.is_object())
    return InvalidInput(path + ": expected a JSON object (rigcast-pca-params sidecar)");
  ParamFileInfo info;
  auto integer = [&](const char* key, auto& dst, bool required) -> Status {
    if (!j.contains(key)) {
      return required ? InvalidInput(path + ": " + key + ": expected an integer, missing")
                      : Status::Ok();
    }
    if (!j[key].is_number_integer())
      return InvalidInput(path + ": " + key + ": expected an integer, found " + j[key].dump());
    dst = j[key].get<std::remove_reference_t<decltype(dst)>>();
    return Status::Ok();
  };
  RIGCAST_RETURN_IF_ERROR(integer("k", info.k, true));
  RIGCAST_RETURN_IF_ERROR(integer("columns", info.columns, true));
  RIGCAST_RETURN_IF_ERROR(integer("frames", info.frames, false));
  RIGCAST_RETURN_IF_ERROR(integer("first_frame", info.first_frame, false));
  if (info.k < 1 ||
      (info.columns != info.k && info.columns != 2 * info.k && info.columns != 3 * info.k))
    return InvalidInput(path + ": columns: expected k, 2k or 3k for k = " + std::to_string(info.k) +
                        ", found " + std::to_string(info.columns));
  if (j.contains("rate_hz")) {
    if (!j["rate_hz"].is_number() || !(j["rate_hz"].get<double>() >= 0))
      return InvalidInput(path + ": rate_hz: expected a number >= 0, found " + j["rate_hz"].dump());
    info.rate_hz = j["rate_hz"].get<double>();
  }
  for (auto [key, dst] : {std::pair{"speaker", &info.speaker},
                          {"basis_hash", &info.basis_hash},
                          {"source", &info.source}}) {
    if (!j.contains(key)) continue;
    if (!j[key].is_string())
      return InvalidInput(path + ": " + key + ": expected a string, found " + j[key].dump());
    *dst = j[key].get<std::string>();
  }
  return info;
}

Expected<std::string> basis_hash(const std::string& basis_path) {
  auto src = open_file_source(basis_path);
  if (!src.ok()) return src.status();
  auto text = read_all(**src);
  if (!text.ok()) return text.status();
  uint64_t h = 1469598103934665603ull;
  for (unsigned char c : *text) h = (h ^ c) * 1099511628211ull;
  char buf[40];
  std::snprintf(buf, sizeof buf, "fnv1a64:%016llx", static_cast<unsigned long long>(h));
  return std::string(buf);
}

}  // namespace rigcast
