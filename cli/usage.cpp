// What every subcommand's help shows beyond its options (an example), and the check that names
// a mistyped flag before CLI11's own errors (which report a missing required option first).
#include <algorithm>
#include <map>
#include <set>

#include "rigcast/cli/command.h"
#include "rigcast/core/closest_name.h"

namespace rigcast::cli {
namespace {

// One example per runnable subcommand, from the repository's root (the demo's files).
const std::map<std::string, std::string>& examples() {
  static const std::map<std::string, std::string> kExamples = {
      {"info", "rigcast info samples/animface_cheeks.c3d"},
      {"convert",
       "rigcast convert samples/animface_cheeks.c3d cheeks.trc --drop 'Leye_.*|Reye_.*'"},
      {"pca fit",
       "rigcast pca fit --speaker cheeks=samples/animface_cheeks.c3d \\\n"
       "  --speaker eyebrows=samples/animface_eyebrows.c3d --drop 'Leye_.*|Reye_.*' "
       "--out basis.json"},
      {"pca project",
       "rigcast pca project --basis basis.json --markers samples/animface_cheeks.c3d --k 33 \\\n"
       "  --out cheeks_k33.f32"},
      {"pca reconstruct",
       "rigcast pca reconstruct --basis basis.json --params cheeks_k33.f32 \\\n"
       "  --mean-from samples/animface_cheeks.c3d --out cheeks_k33.c3d"},
      {"pca evaluate",
       "rigcast pca evaluate --speaker cheeks=samples/animface_cheeks.c3d \\\n"
       "  --speaker eyebrows=samples/animface_eyebrows.c3d --drop 'Leye_.*|Reye_.*' "
       "--out evaluation"},
      {"perception plan",
       "rigcast perception plan --eval evaluation --sentences 1 --subjects 40 --seed 1 "
       "--out plan"},
      {"perception render",
       "rigcast perception render --plan plan --basis basis.json \\\n"
       "  --speaker cheeks=samples/animface_cheeks.c3d --comparisons 21,40 --out videos"},
      {"perception simulate", "rigcast perception simulate --plan plan --out votes.csv --seed 1"},
      {"perception analyze", "rigcast perception analyze votes.csv --plan plan --out analysis"},
      {"perception wilcoxon", "rigcast perception wilcoxon --x 1,2,3,4,5 --y 2,2,4,6,7 --json"},
      {"retarget",
       "rigcast retarget --character samples/characters/rocketbox_male_08.glb \\\n"
       "  --map samples/characters/rocketbox_male_08.map.json \\\n"
       "  --markers samples/animface_cheeks.c3d --out animated.glb --report report.json "
       "--preview sheets"},
      {"map init",
       "rigcast map init --markers samples/animface_cheeks.c3d \\\n"
       "  --character samples/characters/rocketbox_male_08.glb --landmark ForeHead_M=3423 \\\n"
       "  --landmark Chin=3441 --landmark Mouth_Lend=3874 --landmark Mouth_Rend=3406 \\\n"
       "  --landmark NoseHead=3418 --drop 'Leye_.*|Reye_.*' --out map.json --preview map.png"},
      {"map preview",
       "rigcast map preview --character samples/characters/rocketbox_male_08.glb \\\n"
       "  --map samples/characters/rocketbox_male_08.map.json --out map.png"},
      {"map schema", "rigcast map schema --json > schema.json"},
      {"batch", "RIGCAST_DEMO_OUT=$PWD/out/demo rigcast batch samples/batch.json --jobs 2"},
  };
  return kExamples;
}

void add_examples(CLI::App& app, const std::string& path) {
  for (CLI::App* sub : app.get_subcommands({})) {
    const std::string p = path.empty() ? sub->get_name() : path + " " + sub->get_name();
    if (auto it = examples().find(p); it != examples().end()) {
      std::string footer = sub->get_footer();
      if (footer.find("Example") != std::string::npos) {
        const size_t at = footer.find("\nExample");
        footer = at == std::string::npos ? "" : footer.substr(0, at);
      }
      std::string example = it->second;
      for (size_t at = example.find('\n'); at != std::string::npos; at = example.find('\n', at + 1))
        example.insert(at + 1, "  ");
      sub->footer(footer + "\nExample:\n  " + example);
    }
    add_examples(*sub, p);
  }
}

}  // namespace

void finish_usage(CLI::App& app) { add_examples(app, ""); }

std::string unknown_flag(CLI::App& app, int argc, char** argv) {
  CLI::App* cmd = &app;
  std::string where = "rigcast";
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "--") break;
    if (arg.rfind("--", 0) != 0) {
      // A subcommand name descends; anything else is a value or positional.
      for (CLI::App* sub : cmd->get_subcommands({}))
        if (sub->get_name() == arg) {
          cmd = sub;
          where += " " + arg;
          break;
        }
      continue;
    }
    const std::string name = arg.substr(2, arg.find('=') - 2);
    std::vector<std::string> known;  // the subcommand's and its parents' (--quiet falls through)
    for (CLI::App* at = cmd; at; at = at->get_parent())
      for (const CLI::Option* opt : at->get_options())
        for (const std::string& l : opt->get_lnames()) known.push_back(l);
    if (name.empty() || std::find(known.begin(), known.end(), name) != known.end()) continue;
    const std::string near = closest_name(name, known);
    return where + ": unknown option --" + name +
           (near.empty() ? "" : " (did you mean --" + near + "?)") + "; see " + where + " --help";
  }
  return {};
}

}  // namespace rigcast::cli
