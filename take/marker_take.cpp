#include "rigcast/take/marker_take.h"

#include <cmath>
#include <limits>
#include <regex>
#include <unordered_set>

#include "rigcast/core/huge_pages.h"

namespace rigcast {

int64_t MarkerTake::missing_count() const {
  return static_cast<int64_t>(valid.size()) - static_cast<int64_t>((valid != 0).count());
}

Status MarkerTake::Validate() const {
  const Eigen::Index m = static_cast<Eigen::Index>(names.size());
  std::unordered_set<std::string> seen;
  for (size_t i = 0; i < names.size(); ++i) {
    if (names[i].empty()) return InvalidInput("marker " + std::to_string(i) + ": empty name");
    if (!seen.insert(names[i]).second)
      return InvalidInput("marker " + std::to_string(i) + ": duplicate name '" + names[i] + "'");
  }
  if (positions.rows() != 3 * m)
    return InvalidInput("positions: expected " + std::to_string(3 * m) + " rows, found " +
                        std::to_string(positions.rows()));
  if (valid.rows() != m || valid.cols() != positions.cols())
    return InvalidInput("valid: expected " + std::to_string(m) + " x " +
                        std::to_string(positions.cols()) + ", found " +
                        std::to_string(valid.rows()) + " x " + std::to_string(valid.cols()));
  if (!std::isfinite(rate_hz) || rate_hz < 0)
    return InvalidInput("rate_hz: expected finite >= 0, found " + std::to_string(rate_hz));
  for (Eigen::Index f = 0; f < positions.cols(); ++f) {
    for (Eigen::Index i = 0; i < m; ++i) {
      const bool finite = std::isfinite(positions(3 * i, f)) &&
                          std::isfinite(positions(3 * i + 1, f)) &&
                          std::isfinite(positions(3 * i + 2, f));
      if (finite != (valid(i, f) != 0))
        return InvalidInput("marker '" + names[i] + "' frame " + std::to_string(f) +
                            ": validity flag disagrees with the coordinates");
    }
  }
  return Status::Ok();
}

MarkerTake make_empty_take(std::vector<std::string> names, int frames) {
  MarkerTake take;
  const Eigen::Index m = static_cast<Eigen::Index>(names.size());
  take.names = std::move(names);
  take.positions.resize(3 * m, frames);
  advise_huge_pages(take.positions);
  take.positions.setConstant(std::numeric_limits<double>::quiet_NaN());
  take.valid.setZero(m, frames);
  return take;
}

void set_missing(MarkerTake& take, int marker, int frame) {
  take.positions.block<3, 1>(3 * marker, frame)
      .setConstant(std::numeric_limits<double>::quiet_NaN());
  take.valid(marker, frame) = 0;
}

void update_validity(MarkerTake& take) {
  const Eigen::Index m = take.marker_count();
  take.valid.resize(m, take.positions.cols());
  for (Eigen::Index f = 0; f < take.positions.cols(); ++f) {
    const double* col = take.positions.col(f).data();
    for (Eigen::Index i = 0; i < m; ++i) {
      const bool ok = std::isfinite(col[3 * i]) && std::isfinite(col[3 * i + 1]) &&
                      std::isfinite(col[3 * i + 2]);
      take.valid(i, f) = ok ? 1 : 0;
      if (!ok)
        take.positions.block<3, 1>(3 * i, f).setConstant(std::numeric_limits<double>::quiet_NaN());
    }
  }
}

int make_names_unique(std::vector<std::string>& names) {
  std::unordered_set<std::string> taken(names.begin(), names.end());
  std::unordered_set<std::string> used;
  int changed = 0;
  for (auto& name : names) {
    if (used.insert(name).second) continue;
    for (int k = 2;; ++k) {
      std::string candidate = name + "_" + std::to_string(k);
      if (!taken.count(candidate) && !used.count(candidate)) {
        name = candidate;
        used.insert(name);
        taken.insert(name);
        ++changed;
        break;
      }
    }
  }
  return changed;
}

Status drop_markers(MarkerTake& take, const std::string& regex) {
  std::regex re;
  try {
    re = std::regex(regex, std::regex::ECMAScript);
  } catch (const std::regex_error& e) {
    return InvalidInput("option 'drop' '" + regex + "': not a valid regular expression (" +
                        e.what() + ")");
  }
  std::vector<int> keep;
  for (int i = 0; i < take.marker_count(); ++i)
    if (!std::regex_match(take.names[i], re)) keep.push_back(i);
  if (static_cast<int>(keep.size()) == take.marker_count()) return Status::Ok();
  MarkerTake out;
  out.rate_hz = take.rate_hz;
  out.first_frame = take.first_frame;
  out.metadata = std::move(take.metadata);
  out.positions.resize(3 * static_cast<Eigen::Index>(keep.size()), take.positions.cols());
  out.valid.resize(static_cast<Eigen::Index>(keep.size()), take.positions.cols());
  for (size_t j = 0; j < keep.size(); ++j) {
    out.names.push_back(take.names[keep[j]]);
    out.positions.middleRows(3 * j, 3) = take.positions.middleRows(3 * keep[j], 3);
    out.valid.row(j) = take.valid.row(keep[j]);
  }
  take = std::move(out);
  return Status::Ok();
}

}  // namespace rigcast
