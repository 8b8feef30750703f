// A corpus of speakers as the CLI names it ("nke=a.c3d,b.c3d"), read take by take, stabilised,
// reduced to the chosen markers and summarised as per-speaker scatter matrices. Only one take is
// in memory at a time: a paper-sized corpus (3 x 66,000 frames) never sits in RAM whole.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "rigcast/core/status.h"
#include "rigcast/pca/marker_selection.h"
#include "rigcast/pca/scatter.h"
#include "rigcast/take/marker_take.h"
#include "rigcast/take/stabilize.h"
#include "rigcast/take/take_prepare.h"
#include "rigcast/take/take_read_options.h"

namespace rigcast {

struct SpeakerSpec {
  std::string name;
  std::vector<std::string> files;  // the speaker's takes, stacked in this order
};

// "NAME=FILE[,FILE...]" -> spec; errors name the argument.
Expected<SpeakerSpec> parse_speaker_spec(const std::string& spec);

struct CorpusOptions {
  std::vector<SpeakerSpec> speakers;
  // stable_markers empty = no stabilisation; reference empty = the mean stable shape of the
  // first take of the first speaker.
  StabilizeSettings stabilization;
  MarkerSelection selection;  // applied after stabilisation
  TakeReadOptions read;
  // Called before each take is read ("cheeks: take.c3d", takes done, takes in all); optional.
  std::function<void(const std::string& stage, int64_t done, int64_t total)> progress;
};

struct TakeNote {
  std::string speaker, file;
  int frames = 0;
  int stabilisation_excluded = 0;  // frames with < 3 valid stable markers
  double residual_rms_mm = 0, residual_max_mm = 0;
};

struct CorpusScatter {
  std::vector<SpeakerScatter> speakers;  // in the order given
  StabilizeSettings stabilization;       // as applied, reference filled in
  std::vector<TakeNote> takes;
  std::vector<std::string> warnings;  // from the readers
};

Expected<CorpusScatter> corpus_scatter(const CorpusOptions& options);

// Pools per-take scatters of one speaker (parallel-axis theorem): the result equals the scatter
// of the takes' valid frames stacked.
SpeakerScatter pooled_scatter(const std::vector<SpeakerScatter>& parts, const std::string& speaker);

}  // namespace rigcast
