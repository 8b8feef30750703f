// rigcast pca fit / project / reconstruct / evaluate.
#include "rigcast/app/pca_commands.h"

#include <cstdio>
#include <memory>

#include "rigcast/cli/command.h"
#include "rigcast/cli/progress.h"

namespace rigcast::cli {
namespace {

// Corpus arguments shared by fit and evaluate; the speaker specs are parsed after CLI11.
struct CorpusArgs {
  std::vector<std::string> speakers;
  std::vector<std::string> stabilize;
  std::string drop;
  CorpusOptions options;
};

void add_corpus_options(CLI::App* cmd, CorpusArgs* a) {
  cmd->add_option("--speaker", a->speakers,
                  "NAME=FILE[,FILE...]: a speaker and their takes (repeat for every speaker)")
      ->required();
  cmd->add_option("--stabilize", a->stabilize,
                  "Stable markers (>= 3, comma separated) to remove rigid head motion with")
      ->delimiter(',');
  cmd->add_option("--drop", a->drop,
                  "Remove markers whose whole name matches this regex (after stabilisation)");
  cmd->add_option("--units", a->options.read.units,
                  "Units of takes that do not declare them (mm, cm, m, in)");
  cmd->add_flag("--override-units", a->options.read.override_units,
                "Let --units replace the units the files declare");
}

Status finish_corpus(CorpusArgs& a) {
  a.options.speakers.clear();
  for (const auto& s : a.speakers) {
    auto spec = parse_speaker_spec(s);
    if (!spec.ok()) return spec.status();
    a.options.speakers.push_back(*spec);
  }
  a.options.stabilization.stable_markers = a.stabilize;
  a.options.selection.drop_regex = a.drop;
  return Status::Ok();
}

}  // namespace

void add_pca_commands(CLI::App& app, Action* action) {
  CLI::App* pca = app.add_subcommand("pca", "PCA features of marker motion (the paper's method)");
  pca->require_subcommand(1);

  auto fit = std::make_shared<std::pair<CorpusArgs, PcaFitOptions>>();
  CLI::App* cmd = pca->add_subcommand("fit", "Fit a PCA basis over one or more speakers");
  add_corpus_options(cmd, &fit->first);
  cmd->add_option("--out", fit->second.out, "Basis file to write (basis.json)")->required();
  cmd->callback([fit, action] {
    *action = [fit] {
      if (Status s = finish_corpus(fit->first); !s.ok()) return report(s);
      fit->second.corpus = fit->first.options;
      std::vector<std::string> log;
      const Status s =
          with_progress("rigcast pca fit", "takes", &fit->second.corpus.progress, &log,
                        [&](std::vector<std::string>* l) { return pca_fit(fit->second, l); });
      return print_log(s, log);
    };
  });

  auto proj = std::make_shared<PcaProjectOptions>();
  cmd = pca->add_subcommand("project", "Project a take onto the first k components");
  cmd->add_option("--basis", proj->basis, "basis.json")->required();
  cmd->add_option("--markers", proj->markers, "Marker take to project")->required();
  cmd->add_option("--k", proj->k, "Components to keep (default: all)")->check(CLI::PositiveNumber);
  cmd->add_option("--speaker", proj->speaker,
                  "Subtract this basis speaker's mean (default: the take's own mean)");
  cmd->add_option("--out", proj->out, "Parameter file P.f32 (raw float32; sidecar P.f32.json)")
      ->required();
  cmd->callback([proj, action] {
    *action = [proj] {
      std::vector<std::string> log;
      return print_log(pca_project(*proj, &log), log);
    };
  });

  auto rec = std::make_shared<PcaReconstructOptions>();
  cmd = pca->add_subcommand("reconstruct", "Turn PCA parameters back into marker positions");
  cmd->add_option("--basis", rec->basis, "basis.json")->required();
  cmd->add_option("--params", rec->params, "Parameter file (raw float32 frames)")->required();
  cmd->add_option("--speaker", rec->speaker, "Add this basis speaker's mean");
  cmd->add_option("--mean-from", rec->mean_from, "Add the mean of this take");
  cmd->add_option("--k", rec->k, "Static dimensions per frame (when there is no sidecar)")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--columns", rec->columns, "Values per frame: k, 2k or 3k (no sidecar)")
      ->check(CLI::PositiveNumber);
  cmd->add_flag("--static-only", rec->static_only,
                "Accept static + delta files (2k or 3k columns) and use the static part");
  cmd->add_option("--rate", rec->rate_hz, "Frame rate in Hz (default: the sidecar's)")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--out", rec->out, "Marker take to write (.c3d, .trc, .csv)")->required();
  cmd->callback([rec, action] {
    *action = [rec] {
      std::vector<std::string> log;
      return print_log(pca_reconstruct(*rec, &log), log);
    };
  });

  auto ev = std::make_shared<std::pair<CorpusArgs, PcaEvaluateOptions>>();
  cmd = pca->add_subcommand("evaluate",
                            "The paper's objective evaluation: RMSE for every k and condition, "
                            "per-marker error, k-bins, figures and report");
  add_corpus_options(cmd, &ev->first);
  cmd->add_option("--k-marker", ev->second.k_marker, "k of the per-marker table (default 6)")
      ->check(CLI::PositiveNumber);
  cmd->add_flag(
      "--no-png", [ev](int64_t) { ev->second.png = false; }, "Do not convert the figures to PNG");
  cmd->add_option("--out", ev->second.out_dir, "Output directory")->required();
  cmd->callback([ev, action] {
    *action = [ev] {
      if (Status s = finish_corpus(ev->first); !s.ok()) return report(s);
      ev->second.corpus = ev->first.options;
      std::vector<std::string> log;
      const Status s =
          with_progress("rigcast pca evaluate", "takes", &ev->second.corpus.progress, &log,
                        [&](std::vector<std::string>* l) { return pca_evaluate(ev->second, l); });
      return print_log(s, log);
    };
  });
}

}  // namespace rigcast::cli
