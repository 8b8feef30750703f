#include "rigcast/pca/corpus.h"

#include <unordered_map>

#include "rigcast/io/take_io.h"

namespace rigcast {

Expected<SpeakerSpec> parse_speaker_spec(const std::string& spec) {
  const size_t eq = spec.find('=');
  if (eq == std::string::npos || eq == 0 || eq + 1 >= spec.size())
    return InvalidInput("--speaker '" + spec + "': expected NAME=FILE[,FILE...]");
  SpeakerSpec out;
  out.name = spec.substr(0, eq);
  size_t at = eq + 1;
  while (at <= spec.size()) {
    const size_t comma = std::min(spec.find(',', at), spec.size());
    if (comma == at) return InvalidInput("--speaker '" + spec + "': empty file name in the list");
    out.files.push_back(spec.substr(at, comma - at));
    at = comma + 1;
  }
  return out;
}

Status reorder_markers(MarkerTake& take, const std::vector<std::string>& names) {
  std::unordered_map<std::string, int> index;
  for (int i = 0; i < take.marker_count(); ++i) index[take.names[i]] = i;
  std::vector<int> rows;
  for (const auto& n : names) {
    auto it = index.find(n);
    if (it == index.end())
      return InvalidInput("marker '" + n + "': expected in the take, not found (the take has " +
                          std::to_string(take.marker_count()) + " markers)");
    rows.push_back(it->second);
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

Expected<CorpusScatter> corpus_scatter(const CorpusOptions& o) {
  if (o.speakers.empty()) return InvalidInput("--speaker: expected at least one speaker");
  CorpusScatter out;
  out.stabilization = o.stabilization;
  std::vector<std::string> names;  // the first take's selected markers; every take must match
  for (const SpeakerSpec& spec : o.speakers) {
    std::vector<SpeakerScatter> parts;
    for (const std::string& file : spec.files) {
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
  return out;
}

}  // namespace rigcast
