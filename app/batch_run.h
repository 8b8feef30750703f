// The parts of one `rigcast batch` run (app/batch.h): the outputs this shard owns and their
// folders (batch_outputs.cpp), what is already up to date (batch_resume.cpp), the characters
// bound and the items solved and written (batch_solve.cpp), and the report (batch_report.cpp).
// run_batch (batch.cpp) calls them in that order. Internal to app/.
#pragma once

#include <chrono>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "rigcast/app/batch.h"
#include "rigcast/app/retarget_command.h"
#include "rigcast/core/status.h"
#include "rigcast/retarget/correspondence_map.h"

namespace rigcast::batch_detail {

using Clock = std::chrono::steady_clock;

struct CharacterData {
  Expected<CorrespondenceMap> map = InvalidInput("not loaded");
  // Rigs by head space: "" = captured takes (the map's stabilisation), else a basis file.
  std::map<std::string, Expected<RetargetRig>> rigs;
  std::shared_ptr<const Character> character;
};

// One run: the manifest and its plan, this shard's outputs, and what became of every item.
struct BatchRun {
  const BatchOptions* options = nullptr;
  const BatchManifest* manifest = nullptr;
  const BatchPlan* plan = nullptr;
  Clock::time_point start;
  std::vector<int> owned;              // this shard's outputs, in plan order
  std::string report;                  // where the JSON report goes (the HTML beside it)
  std::vector<BatchItemReport> items;  // one per plan item
  std::vector<CharacterData> chars;    // one per manifest character (maps read up front)
  int jobs = 1;                        // threads
  double prepare_seconds = 0;          // from the start until every character was bound
  int written = 0;                     // outputs written
  int reference_solves = 0;            // clips solved on shared reference rigs
};

// The sidecar beside an output: its settings hash and its items' results.
std::string sidecar_of(const std::string& output);

// Refuses outputs (the report, the sheets) that would overwrite an input, sets run.report,
// creates the output and preview folders and removes the temporaries a killed run left for this
// shard's outputs. Needs run.items' paths.
Status prepare_batch_outputs(BatchRun& run);

// The owned outputs to (re)do, in plan order; the items of the others are marked "skipped" with
// their results from the sidecar. Without --force an output is up to date when it is newer
// than all its inputs and its sidecar records this run's settings hash.
std::vector<int> resume_batch(BatchRun& run);

// Binds the characters the pending outputs need, then solves their items on run.jobs threads
// and writes each output as its last item finishes.
void solve_batch(BatchRun& run, const std::vector<int>& pending);

// Writes the JSON and HTML reports and returns the summary of this shard's items.
Expected<BatchSummary> write_batch_report(const BatchRun& run);

std::string format_duration(double seconds);  // "m:ss" or "h:mm:ss"

// The weight statistics of an item as JSON fields (NaN ones left out), and back.
void put_weight_statistics(const BatchItemReport& r, nlohmann::json& j);
void get_weight_statistics(const nlohmann::json& j, BatchItemReport& r);

}  // namespace rigcast::batch_detail
