#include "rigcast/pca/marker_selection.h"

#include <algorithm>

namespace rigcast {
namespace {

// A regular expression matching exactly `name`.
std::string escape_regex(const std::string& name) {
  static const std::string kSpecial = "\\^$.|?*+()[]{}";
  std::string out;
  for (char c : name) {
    if (kSpecial.find(c) != std::string::npos) out += '\\';
    out += c;
  }
  return out;
}

}  // namespace

Status select_markers(MarkerTake& take, const MarkerSelection& selection) {
  std::string names_regex;
  for (const std::string& name : selection.drop_names) {
    if (std::find(take.names.begin(), take.names.end(), name) == take.names.end())
      return InvalidInput("drop: no marker named '" + name + "' in the take");
    if (!names_regex.empty()) names_regex += '|';
    names_regex += escape_regex(name);
  }
  if (!names_regex.empty()) RIGCAST_RETURN_IF_ERROR(drop_markers(take, names_regex));
  if (!selection.drop_regex.empty())
    RIGCAST_RETURN_IF_ERROR(drop_markers(take, selection.drop_regex));
  if (take.marker_count() == 0) return InvalidInput("drop: no marker is left");
  return Status::Ok();
}

Status select_markers(std::vector<Speaker>& speakers, const MarkerSelection& selection) {
  for (Speaker& speaker : speakers) {
    for (size_t t = 0; t < speaker.takes.size(); ++t) {
      Status s = select_markers(speaker.takes[t], selection);
      if (!s.ok())
        return {s.code(),
                "speaker '" + speaker.name + "' take " + std::to_string(t) + ": " + s.message()};
    }
  }
  return Status::Ok();
}

}  // namespace rigcast
