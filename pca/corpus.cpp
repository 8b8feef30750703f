#include "rigcast/pca/corpus.h"

#include <unordered_map>

#include "rigcast/take/take_io.h"
#include "rigcast/take/take_prepare.h"

namespace rigcast {

Expected<SpeakerSpec> parse_speaker_spec(const std::string& spec) {
  const size_t eq = spec.find('=');
  if (eq == std::string::npos || eq == 0 || eq + 1 >= spec.size())
    return InvalidInput("option 'speaker' '" + spec + "': expected NAME=FILE[,FILE...]");
  SpeakerSpec out;
  out.name = spec.substr(0, eq);
  size_t at = eq + 1;
  while (at <= spec.size()) {
    const size_t comma = std::min(spec.find(',', at), spec.size());
    if (comma == at)
      return InvalidInput("option 'speaker' '" + spec + "': empty file name in the list");
    out.files.push_back(spec.substr(at, comma - at));
    at = comma + 1;
  }
  return out;
}

SpeakerScatter pooled_scatter(const std::vector<SpeakerScatter>& parts,
                              const std::string& speaker) {
  SpeakerScatter out;
  out.speaker = speaker;
  if (parts.empty()) return out;
  out.names = parts[0].names;
  const Eigen::Index d = parts[0].mean.size();
  out.mean = Eigen::VectorXd::Zero(d);
  out.scatter = Eigen::MatrixXd::Zero(d, d);
  for (const auto& p : parts) {
    out.frames_used += p.frames_used;
    out.frames_excluded += p.frames_excluded;
    out.mean += static_cast<double>(p.frames_used) * p.mean;
  }
  if (out.frames_used > 0) out.mean /= static_cast<double>(out.frames_used);
  for (const auto& p : parts) {
    out.scatter += p.scatter;
    const Eigen::VectorXd delta = p.mean - out.mean;
    out.scatter.noalias() += static_cast<double>(p.frames_used) * delta * delta.transpose();
  }
  return out;
}

Expected<CorpusScatter> corpus_scatter(const CorpusOptions& o) {
  if (o.speakers.empty()) return InvalidInput("option 'speaker': expected at least one speaker");
  CorpusScatter out;
  out.stabilization = o.stabilization;
  std::vector<std::string> names;  // the first take's selected markers; every take must match
  int64_t total = 0, done = 0;
  for (const SpeakerSpec& spec : o.speakers) total += static_cast<int64_t>(spec.files.size());
  for (const SpeakerSpec& spec : o.speakers) {
    std::vector<SpeakerScatter> parts;
    for (const std::string& file : spec.files) {
      if (o.progress) o.progress(spec.name + ": " + file, done++, total);
      auto take = read_take(file, o.read, &out.warnings);
      if (!take.ok()) return take.status();
      TakeNote note{spec.name, file, take->frame_count()};
      if (!out.stabilization.stable_markers.empty()) {
        if (out.stabilization.reference.cols() == 0) {
          auto ref = stable_reference(*take, out.stabilization.stable_markers);
          if (!ref.ok()) return InvalidInput(file + ": " + ref.status().message());
          out.stabilization.reference = *ref;
        }
        auto report =
            stabilize(*take, out.stabilization.stable_markers, out.stabilization.reference);
        if (!report.ok()) return InvalidInput(file + ": " + report.status().message());
        note.stabilisation_excluded = static_cast<int>(report->excluded_frames.size());
        note.residual_rms_mm = report->residual_rms_mm;
        note.residual_max_mm = report->residual_max_mm;
      }
      if (Status s = select_markers(*take, o.selection); !s.ok())
        return InvalidInput(file + ": " + s.message());
      if (names.empty()) {
        names = take->names;
      } else if (Status s = reorder_markers(*take, names); !s.ok()) {
        return InvalidInput(file + ": " + s.message() +
                            " (every take needs the first take's markers)");
      } else if (take->marker_count() != static_cast<int>(names.size())) {
        return InvalidInput(file + ": markers: expected the first take's " +
                            std::to_string(names.size()) + ", found " +
                            std::to_string(take->marker_count()));
      }
      auto sc = frame_scatter(take->positions, take->valid);
      if (!sc.ok()) return InvalidInput(file + ": " + sc.status().message());
      sc->names = names;
      parts.push_back(std::move(*sc));
      out.takes.push_back(note);
    }
    out.speakers.push_back(pooled_scatter(parts, spec.name));
  }
  if (o.progress) o.progress("takes read", total, total);
  return out;
}

}  // namespace rigcast
