// A speaker of a PCA corpus: a name and the takes (utterances) recorded from that speaker.
#pragma once

#include <string>
#include <vector>

#include "rigcast/core/status.h"
#include "rigcast/take/marker_take.h"
#include "rigcast/take/stabilize.h"

namespace rigcast {

struct Speaker {
  std::string name;               // short label used in condition labels ("nke", "dsc", ...)
  std::vector<MarkerTake> takes;  // the speaker's utterances, stacked in this order
};

// Rules for a corpus: at least one speaker; names non-empty, unique and free of '.' and '+'
// (the separators of condition labels "target.a+b"); every speaker has at least one take; every
// take has the same marker names in the same order as the first take of the first speaker.
// Returns the first rule broken, naming speaker and take.
Status check_speakers(const std::vector<Speaker>& speakers);

// Stabilises every take of every speaker onto one reference. When settings.reference is empty
// it is first set to stable_reference() of the first take of the first speaker, so the caller
// can record it (PcaBasis::stabilization). No stable markers = nothing to do (no reports).
// Returns one report per take, speakers and takes in order.
Expected<std::vector<StabilizeReport>> stabilize_speakers(std::vector<Speaker>& speakers,
                                                          StabilizeSettings& settings);

}  // namespace rigcast
