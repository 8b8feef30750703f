// rigcast batch.
#include <cstdio>
#include <memory>

#include "rigcast/app/batch.h"
#include "rigcast/cli/command.h"

namespace rigcast::cli {

void add_batch_commands(CLI::App& app, Action* action) {
  struct Args {
    BatchOptions batch;
    std::string shard;
  };
  auto a = std::make_shared<Args>();
  CLI::App* cmd = app.add_subcommand(
      "batch", "Retarget a manifest's lines onto its characters: parallel, resumable, shardable");
  cmd->add_option("manifest", a->batch.manifest, "Batch manifest (JSON; see the README)")
      ->required();
  cmd->add_option("--jobs", a->batch.jobs, "Threads (default: every core this process may use)")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--shard", a->shard,
                  "I/N: do only shard I of N (1-based; e.g. ${SLURM_ARRAY_TASK_ID}/8)");
  cmd->add_flag("--force", a->batch.force, "Redo outputs that are up to date");
  cmd->add_option("--report", a->batch.report,
                  "Report JSON (+ .html beside; default: report.json in the output folder)");
  cmd->add_option("--preview", a->batch.preview,
                  "Folder for a contact sheet per item (DIR/<character>/<line>.png), shown in the "
                  "HTML report");
  cmd->callback([a, action] {
    *action = [a] {
      if (!a->shard.empty()) {
        Status s = parse_batch_shard(a->shard, a->batch.shard, a->batch.shards);
        if (!s.ok()) return report(s);
      }
      a->batch.progress = stderr;
      batch_tune_allocator();
      std::vector<std::string> log;
      Status s = run_batch(a->batch, nullptr, &log);
      print_log_lines(log);
      return report(s);
    };
  });
}

}  // namespace rigcast::cli
