#include "rigcast/take/take_prepare.h"

#include <unordered_map>

#include "rigcast/take/take_io.h"

namespace rigcast {

Status reorder_markers(MarkerTake& take, const std::vector<std::string>& names) {
  std::unordered_map<std::string, int> index;
  for (int i = 0; i < take.marker_count(); ++i) index[take.names[i]] = i;
  std::vector<int> rows;
  std::vector<std::string> missing;
  for (const auto& n : names) {
    auto it = index.find(n);
    if (it == index.end())
      missing.push_back(n);
    else
      rows.push_back(it->second);
  }
  // Every missing marker at once (up to 8 named), so one run shows the whole mismatch.
  if (!missing.empty()) {
    std::string list;
    for (size_t i = 0; i < missing.size() && i < 8; ++i)
      list += (i ? ", '" : "'") + missing[i] + "'";
    if (missing.size() > 8) list += " and " + std::to_string(missing.size() - 8) + " more";
    return InvalidInput(
        (missing.size() == 1 ? "marker " : std::to_string(missing.size()) + " markers (") + list +
        (missing.size() == 1 ? "" : ")") + ": expected in the take, not found (the take has " +
        std::to_string(take.marker_count()) + " markers)");
  }
  bool identity = rows.size() == take.names.size();
  for (size_t i = 0; identity && i < rows.size(); ++i) identity = rows[i] == static_cast<int>(i);
  if (identity) return Status::Ok();
  const Eigen::Index m = static_cast<Eigen::Index>(rows.size()), n = take.positions.cols();
  Eigen::MatrixXd pos(3 * m, n);
  ValidityMask valid(m, n);
  for (Eigen::Index j = 0; j < m; ++j) {
    pos.middleRows(3 * j, 3) = take.positions.middleRows(3 * rows[j], 3);
    valid.row(j) = take.valid.row(rows[j]);
  }
  take.positions = std::move(pos);
  take.valid = std::move(valid);
  take.names = names;
  return Status::Ok();
}

Expected<MarkerTake> prepared_take(const std::string& file, const StabilizeSettings& settings,
                                   const std::vector<std::string>& names,
                                   const TakeReadOptions& read,
                                   std::vector<std::string>* warnings) {
  auto take = read_take(file, read, warnings);
  if (!take.ok()) return take.status();
  if (!settings.stable_markers.empty()) {
    auto report = stabilize(*take, settings.stable_markers, settings.reference);
    if (!report.ok()) return InvalidInput(file + ": " + report.status().message());
  }
  if (Status s = reorder_markers(*take, names); !s.ok())
    return InvalidInput(file + ": " + s.message());
  return take;
}

}  // namespace rigcast
