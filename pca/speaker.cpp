#include "rigcast/pca/speaker.h"

#include <set>

namespace rigcast {

Status check_speakers(const std::vector<Speaker>& speakers) {
  if (speakers.empty()) return InvalidInput("speakers: none given");
  std::set<std::string> seen;
  for (size_t s = 0; s < speakers.size(); ++s) {
    const Speaker& sp = speakers[s];
    const std::string where = "speaker " + std::to_string(s) + " '" + sp.name + "'";
    if (sp.name.empty()) return InvalidInput("speaker " + std::to_string(s) + ": empty name");
    if (sp.name.find_first_of(".+") != std::string::npos)
      return InvalidInput(where + ": name must not contain '.' or '+'");
    if (!seen.insert(sp.name).second) return InvalidInput(where + ": duplicate speaker name");
    if (sp.takes.empty()) return InvalidInput(where + ": no takes");
    for (size_t t = 0; t < sp.takes.size(); ++t) {
      if (sp.takes[t].names != speakers.front().takes.front().names)
        return InvalidInput(where + " take " + std::to_string(t) +
                            ": marker names differ from the first take of speaker '" +
                            speakers.front().name + "' (" +
                            std::to_string(sp.takes[t].marker_count()) + " vs " +
                            std::to_string(speakers.front().takes.front().marker_count()) +
                            " markers, or another order)");
    }
  }
  return Status::Ok();
}

Expected<std::vector<StabilizeReport>> stabilize_speakers(std::vector<Speaker>& speakers,
                                                          StabilizeSettings& settings) {
  std::vector<StabilizeReport> reports;
  if (settings.stable_markers.empty()) return reports;
  if (speakers.empty() || speakers.front().takes.empty())
    return InvalidInput("stabilise: no take to stabilise");
  if (settings.reference.cols() == 0) {
    auto ref = stable_reference(speakers.front().takes.front(), settings.stable_markers);
    if (!ref.ok())
      return Status(ref.status().code(),
                    "speaker '" + speakers.front().name + "' take 0: " + ref.status().message());
    settings.reference = *ref;
  }
  for (Speaker& speaker : speakers) {
    for (size_t t = 0; t < speaker.takes.size(); ++t) {
      auto report = stabilize(speaker.takes[t], settings.stable_markers, settings.reference);
      if (!report.ok())
        return Status(report.status().code(), "speaker '" + speaker.name + "' take " +
                                                  std::to_string(t) + ": " +
                                                  report.status().message());
      reports.push_back(std::move(*report));
    }
  }
  return reports;
}

}  // namespace rigcast
