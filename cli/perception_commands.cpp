// rigcast perception plan / render / simulate / analyze / wilcoxon (the paper's section 4.2).
#include "rigcast/app/perception_commands.h"

#include <unistd.h>

#include <cstdio>
#include <memory>

#include "rigcast/cli/command.h"
#include "rigcast/cli/progress.h"

namespace rigcast::cli {
namespace {

struct TestArgs {
  std::string zero_method = "wilcox", mode = "auto";
  bool correction = false;
};

void add_test_options(CLI::App* cmd, TestArgs* a) {
  cmd->add_option("--zero-method", a->zero_method, "wilcox | pratt | zsplit (as scipy)")
      ->capture_default_str();
  cmd->add_flag("--correction", a->correction, "Continuity correction (normal approximation)");
  cmd->add_option("--mode", a->mode, "auto | exact | approx (as scipy)")->capture_default_str();
}

Status finish_test(const TestArgs& a, WilcoxonOptions* o) {
  auto zm = parse_zero_method(a.zero_method);
  if (!zm.ok()) return zm.status();
  auto mode = parse_wilcoxon_mode(a.mode);
  if (!mode.ok()) return mode.status();
  o->zero_method = *zm;
  o->mode = *mode;
  o->correction = a.correction;
  return Status::Ok();
}

}  // namespace

void add_perception_commands(CLI::App& app, Action* action) {
  CLI::App* per = app.add_subcommand(
      "perception", "The paper's perceptual test: plan, render, simulate, analyse, choose k");
  per->require_subcommand(1);

  auto plan = std::make_shared<PerceptionPlanOptions>();
  CLI::App* cmd = per->add_subcommand("plan", "Playlists per subject and an answer key");
  cmd->add_option("--eval", plan->eval_dir, "Output directory of `rigcast pca evaluate`")
      ->required();
  cmd->add_option("--sentences", plan->plan.sentences, "First N utterances of each target")
      ->required()
      ->check(CLI::PositiveNumber);
  cmd->add_option("--subjects", plan->plan.subjects, "Number of subjects")
      ->required()
      ->check(CLI::PositiveNumber);
  cmd->add_option("--seed", plan->plan.seed, "Random seed (same seed, same plan)");
  cmd->add_option("--out", plan->out_dir, "Plan directory to write")->required();
  cmd->callback([plan, action] {
    *action = [plan] {
      std::vector<std::string> log;
      return print_log(perception_plan_dir(*plan, &log), log);
    };
  });

  auto ren = std::make_shared<std::pair<PerceptionRenderOptions, std::vector<std::string>>>();
  cmd = per->add_subcommand("render", "Side-by-side videos of every comparison of a plan");
  cmd->add_option("--plan", ren->first.plan_dir, "Plan directory")->required();
  cmd->add_option("--basis", ren->first.bases,
                  "basis.json (repeat: one per set of SVD speakers; matched by its speakers)")
      ->required();
  cmd->add_option("--speaker", ren->second,
                  "NAME=FILE[,FILE...]: a target and its takes; sentence s = the s-th take")
      ->required();
  cmd->add_option("--out", ren->first.out_dir, "Video directory")->required();
  cmd->add_option("--width", ren->first.width, "Pixels per side (even)")->capture_default_str();
  cmd->add_option("--height", ren->first.height, "Pixels (even)")->capture_default_str();
  cmd->add_option("--cube-mm", ren->first.cube_mm, "Cube size")->capture_default_str();
  cmd->add_option("--up", ren->first.up, "Scene axis that is up on screen")->capture_default_str();
  cmd->add_option("--front", ren->first.front, "Scene axis pointing toward the camera")
      ->capture_default_str();
  cmd->add_flag("--png", ren->first.png, "PNG frames even when ffmpeg is installed");
  cmd->add_option("--comparisons", ren->first.comparisons, "Only these comparison ids")
      ->delimiter(',');
  cmd->add_option("--max-frames", ren->first.max_frames, "At most this many frames per video");
  cmd->add_option("--units", ren->first.read.units,
                  "Units of takes that do not declare them (mm, cm, m, in)");
  cmd->add_flag("--override-units", ren->first.read.override_units,
                "Let --units replace the units the files declare");
  cmd->callback([ren, action] {
    *action = [ren] {
      PerceptionRenderOptions& o = ren->first;
      o.speakers.clear();
      for (const auto& s : ren->second) {
        auto spec = parse_speaker_spec(s);
        if (!spec.ok()) return report(spec.status());
        o.speakers.push_back(*spec);
      }
      std::vector<std::string> log;
      Status s = Status::Ok();
      {
        ProgressMeter meter("rigcast perception render", "frames");
        o.progress = [&meter](int done, int total, int frame, int frames) {
          meter.update(frame, frames,
                       "video " + std::to_string(done + 1) + "/" + std::to_string(total));
        };
        s = perception_render(o, &log);
        o.progress = nullptr;
      }  // the bar's line ends before the log
      return print_log(s, log);
    };
  });

  auto sim = std::make_shared<PerceptionSimulateOptions>();
  cmd = per->add_subcommand("simulate", "Votes from simulated viewers (for demos and tests)");
  cmd->add_option("--plan", sim->plan_dir, "Plan directory")->required();
  cmd->add_option("--out", sim->out, "Votes CSV to write")->required();
  cmd->add_option("--seed", sim->simulation.seed, "Random seed");
  cmd->add_option("--threshold-mm", sim->simulation.threshold_mm,
                  "RMSE at which half the non-lapse answers are 'different' (0 = automatic)");
  cmd->add_option("--slope-mm", sim->simulation.slope_mm, "Logistic slope (0 = threshold / 4)");
  cmd->add_option("--lapse", sim->simulation.lapse, "Lapse rate")->capture_default_str();
  cmd->add_option("--spread", sim->simulation.spread, "Per-viewer log-threshold spread")
      ->capture_default_str();
  cmd->callback([sim, action] {
    *action = [sim] {
      std::vector<std::string> log;
      return print_log(perception_simulate(*sim, &log), log);
    };
  });

  auto an = std::make_shared<std::pair<PerceptionAnalyzeOptions, TestArgs>>();
  cmd = per->add_subcommand("analyze", "Fig. 5, Table 2 and the choice of k from votes");
  cmd->add_option("votes", an->first.votes, "Votes CSV")->required();
  cmd->add_option("--out", an->first.out_dir, "Report directory")->required();
  cmd->add_option("--plan", an->first.plan_dir, "Plan directory (bins' k ranges for the choice)");
  cmd->add_option("--alpha", an->first.analysis.alpha, "Significance level")->capture_default_str();
  add_test_options(cmd, &an->second);
  cmd->callback([an, action] {
    *action = [an] {
      if (Status s = finish_test(an->second, &an->first.analysis.test); !s.ok()) return report(s);
      std::vector<std::string> log;
      return print_log(perception_analyze(an->first, &log), log);
    };
  });

  auto wx = std::make_shared<std::pair<PerceptionWilcoxonOptions, TestArgs>>();
  cmd = per->add_subcommand("wilcoxon", "Paired Wilcoxon signed-rank test (as scipy 1.10)");
  cmd->add_option("--x", wx->first.x, "V,V,...")->required();
  cmd->add_option("--y", wx->first.y, "V,V,...")->required();
  add_test_options(cmd, &wx->second);
  cmd->add_flag("--json", wx->first.json, "Print statistic, p_value and n as JSON");
  cmd->callback([wx, action] {
    *action = [wx] {
      if (Status s = finish_test(wx->second, &wx->first.test); !s.ok()) return report(s);
      std::string out;
      Status s = perception_wilcoxon(wx->first, &out);
      if (s.ok()) std::printf("%s\n", out.c_str());
      return report(s);
    };
  });
}

}  // namespace rigcast::cli
