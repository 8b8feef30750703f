// `rigcast batch`: every line of a manifest (batch_manifest.h) onto every character it targets,
// in parallel, resumable, shardable across machines.
//
// Items and outputs. An item is one (line, character) solve. An output is one file: in
// per_character mode a character's .glb holding all its lines (in manifest order), in per_line
// mode one item's .glb. Outputs are the unit of sharding, resuming and writing, because a
// per-character file can only be written when all its lines are solved:
//  - Plan: characters in manifest order, each with its lines in manifest order; outputs in that
//    order. The plan depends on the manifest alone.
//  - Shard I/N (1-based) owns the outputs whose index in the plan is I-1 modulo N, so shards
//    never write the same file and together cover every output; nothing is coordinated.
//  - Resume: beside each output is <output>.batch.json with the output's settings hash (FNV-1a
//    of the character's and its lines' manifest settings) and each item's results. An output is
//    up to date, and skipped, when that sidecar matches the hash, records no failed item, and
//    the output is at least as new as every input (character, map, the map's neutral take,
//    takes, parameter files and their sidecars, bases). --force redoes everything.
//  - Writing: the sidecar is removed, the output written to a temporary file and renamed, then
//    the sidecar written the same way: a batch killed at any point leaves either a whole output
//    with its sidecar, or an output without one (redone next time). Temporary files a killed
//    run left (<file>.tmp.XXXXXX) are removed when a batch starts on those outputs.
//  - A failed item (missing file, wrong dimension, NaN) does not stop the batch. In per_line
//    mode its output is not written; in per_character mode the character's file is written
//    with the lines that succeeded and its sidecar records the failure, so the next run retries
//    that character. The run's status is an error when any item failed (CLI exit code 2).
// Work runs on `jobs` threads (a TBB arena, so inner parallel loops stay within it). Items are
// taken in plan order, so a few outputs are in flight at a time and memory stays bounded. Each
// character is loaded, its map bound and solver factorised once per head space (captured takes
// use the map's stabilisation; PCA lines the basis's), then shared read-only by all its items.
// Outputs do not depend on the number of threads or shards.
#pragma once

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include "rigcast/app/batch_manifest.h"
#include "rigcast/core/status.h"

namespace rigcast {

struct BatchOptions {
  std::string manifest;
  int jobs = 0;               // threads; 0 = all cores
  int shard = 1, shards = 1;  // this run does shard `shard` of `shards` (1-based)
  bool force = false;         // redo outputs that are up to date
  std::string report;         // report JSON (+ .html beside); default: in the output folder
  // Optional: a contact sheet per item, <preview>/<character>/<line>.png (retarget_preview.h),
  // shown in the HTML report. With it, an output is up to date only when its sheets are too.
  std::string preview;
  std::FILE* progress = nullptr;  // progress bar (TTY) or a line every few seconds; null = none
};

struct BatchItemReport {
  std::string line, character, output;
  std::string preview;  // the item's contact sheet (empty without --preview)
  std::string status;   // "done", "skipped" (up to date), "failed"
  std::string error;
  int frames = 0;
  double fit_rmse_mm = 0, max_error_mm = 0, jitter = 0;
  // Blendshape weights (retarget's report: rig_solver.h ClipReport); NaN without them.
  double active_per_frame = NAN, at_bound_per_frame = NAN, antagonists = NAN, compound_share = NAN;
  double seconds = 0;  // read + solve of this run (0 when skipped)
  // output.max_error: the keys kept and the deviation measured (keys_before 0 without it, and
  // for items skipped as up to date)
  int64_t keys_before = 0, keys_after = 0;
  double key_weight_error = 0, key_degrees_error = 0;
};

struct BatchSummary {
  std::vector<BatchItemReport> items;  // this shard's items, in plan order
  int done = 0, skipped = 0, failed = 0;
  int outputs_written = 0;
  int reference_solves = 0;  // semantic transfer: clips solved on reference rigs (once a line)
  double seconds = 0;
  std::string report;  // where the JSON report went
};

// One (line, character) of the plan, and one output file.
struct BatchPlanItem {
  int line = -1, character = -1, output = -1;
};
struct BatchPlanOutput {
  std::string path;
  int character = -1;
  std::vector<int> items;  // into BatchPlan::items, in line order
  std::string settings_hash;
};
struct BatchPlan {
  std::vector<BatchPlanItem> items;
  std::vector<BatchPlanOutput> outputs;
};

// The plan of a manifest; an error when two outputs would be the same file.
Expected<BatchPlan> plan_batch(const BatchManifest& manifest);

// Whether output `index` of a plan belongs to shard `shard` (1-based) of `shards`.
bool batch_shard_owns(int index, int shard, int shards);

// "I/N" with 1 <= I <= N.
Status parse_batch_shard(const std::string& text, int& shard, int& shards);

// Process-wide, for programs that run big batches (the CLI calls it): glibc then keeps freed
// memory in the heap instead of unmapping and re-faulting it for every item. Per-item buffers are
// a few hundred KB, just over glibc's mmap threshold; on virtual machines page faults are slow
// and serialise threads, so without this a batch barely gains from a second thread.
void batch_tune_allocator();

// The whole command. Item failures are in `summary` and make the status an error; manifest
// errors come back before any work.
Status run_batch(const BatchOptions& options, BatchSummary* summary, std::vector<std::string>* log);

}  // namespace rigcast
