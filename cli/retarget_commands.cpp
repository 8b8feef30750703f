// rigcast retarget / map init.
#include <cmath>
#include <cstdio>
#include <memory>

#include "rigcast/app/map_init.h"
#include "rigcast/app/map_preview.h"
#include "rigcast/app/retarget_command.h"
#include "rigcast/cli/command.h"
#include "rigcast/cli/progress.h"
#include "rigcast/retarget/rig_solver.h"

namespace rigcast::cli {
namespace {

std::string solver_types() {
  std::string t;
  for (const RigSolverEntry& e : rig_solver_registry()) t += (t.empty() ? "" : ", ") + e.type;
  return t;
}

// The registered solvers and their settings, as their declarations give them.
std::string solver_settings_text() {
  std::string out;
  for (const RigSolverEntry& e : rig_solver_registry()) {
    out += "  " + e.type + ": " + e.description + "\n";
    for (const SettingSpec& s : e.settings) {
      out += "    " + s.name + " (" + setting_type_name(s.type);
      if (s.type == SettingType::kNumber) {
        char buf[128];
        std::snprintf(buf, sizeof buf, ", default %g", s.default_number);
        out += buf;
        if (std::isfinite(s.min)) std::snprintf(buf, sizeof buf, ", >= %g", s.min), out += buf;
        if (std::isfinite(s.max)) std::snprintf(buf, sizeof buf, ", <= %g", s.max), out += buf;
      }
      out += "): " + s.help + "\n";
    }
  }
  return out;
}

std::string solver_footer() {
  return "\nSolvers and the settings of a map's \"solver\" object (rigcast map schema --json):\n" +
         solver_settings_text();
}

}  // namespace

void add_retarget_commands(CLI::App& app, Action* action) {
  auto rt = std::make_shared<RetargetOptions>();
  CLI::App* cmd = app.add_subcommand(
      "retarget", "Drive a character's rig with marker takes or PCA parameters; write glTF");
  cmd->add_option("--character", rt->character,
                  "Character: .glb/.gltf, .fbx/.dae/.obj, or a folder of OBJ shapes")
      ->required();
  cmd->add_option("--neutral", rt->neutral, "OBJ folder: the neutral shape's file name");
  cmd->add_option("--map", rt->map,
                  "Correspondence map (rigcast map init writes one); optional with --weights");
  cmd->add_option("--markers", rt->takes, "Marker takes; each becomes one animation");
  cmd->add_option("--params", rt->params, "PCA parameter files (with --basis and --speaker)");
  cmd->add_option("--weights", rt->weights,
                  "ARKit curves (Live Link Face CSV) to play on the character by ARKit name");
  cmd->add_option("--basis", rt->basis, "basis.json the parameters belong to");
  cmd->add_option("--speaker", rt->speaker, "Basis speaker whose mean reconstructs the parameters");
  cmd->add_flag("--static-only", rt->static_only, "Use the static part of static + delta files");
  cmd->add_option("--solver", rt->solver,
                  "Rig solver: " + solver_types() + " (default: the map's, else blendshape)");
  cmd->footer(solver_footer());
  cmd->add_option("--head-joint", rt->head_joint,
                  "Joint the actor's head rotation drives (needs a map that stabilises)");
  cmd->add_option("--max-error", rt->max_error,
                  "Keyframe reduction: drop keys while playback stays within E of the solve at "
                  "every frame (weights; degrees; mm). glTF only; default 0: a key every frame")
      ->check(CLI::NonNegativeNumber);
  cmd->add_flag("--any-character", rt->any_character,
                "Use a map made for another character (its made_for) on this one");
  cmd->add_option("--rate", rt->read.rate_hz, "Frame rate in Hz, overriding the inputs'")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--out", rt->out,
                  "Animated character to write (.glb or .gltf), or Live Link Face CSV (.csv)")
      ->required();
  cmd->add_option("--report", rt->report,
                  "JSON report: per clip frames, fit error, jitter, time (+ R.html beside it)");
  cmd->add_option("--preview", rt->preview_dir,
                  "Folder for a contact sheet per clip (DIR/<clip>.png): the posed face at "
                  "telling frames, front and three-quarter");
  cmd->callback([rt, action] {
    *action = [rt] {
      std::vector<std::string> log;
      const Status s = with_progress("rigcast retarget", "frames", &rt->progress, &log,
                                     [&](std::vector<std::string>* l) { return retarget(*rt, l); });
      return print_log(s, log);
    };
  });

  CLI::App* map = app.add_subcommand("map", "Correspondence maps between markers and a character");
  map->require_subcommand(1);
  auto mi = std::make_shared<std::pair<std::vector<std::string>, MapInitOptions>>();
  cmd = map->add_subcommand("init", "A first map from >= 3 landmarks (similarity fit + snap)");
  cmd->add_option("--markers", mi->second.markers, "Neutral marker take")->required();
  cmd->add_option("--frame", mi->second.frame,
                  "Neutral frame (0-based, default 0; a note names a more neutral one)")
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--character", mi->second.character, "Character file or OBJ folder")->required();
  cmd->add_option("--neutral", mi->second.neutral, "OBJ folder: the neutral shape's file name");
  cmd->add_option("--mesh", mi->second.mesh,
                  "Mesh the markers sit on (default: most morph targets)");
  cmd->add_option("--landmark", mi->first, "MARKER=VERTEX (at least 3)")->required();
  cmd->add_option("--stabilize", mi->second.stabilize,
                  "Stable markers to record in the map (default: chosen from the take's rigid "
                  "upper-face markers; none: no stabilisation)")
      ->delimiter(',');
  cmd->add_option("--drop", mi->second.drop, "Leave out markers whose whole name matches");
  cmd->add_option("--out", mi->second.out, "Map to write (MAP.json)")->required();
  cmd->add_option("--preview", mi->second.preview,
                  "Also draw the map's points on the neutral face (PNG)");
  cmd->callback([mi, action] {
    *action = [mi] {
      mi->second.landmarks.clear();
      for (const auto& l : mi->first) {
        const size_t eq = l.rfind('=');
        int v = -1;
        try {
          if (eq != std::string::npos && eq > 0) v = std::stoi(l.substr(eq + 1));
        } catch (const std::exception&) {
        }
        if (v < 0) return report(InvalidInput("--landmark '" + l + "': expected MARKER=VERTEX"));
        mi->second.landmarks.emplace_back(l.substr(0, eq), v);
      }
      std::vector<std::string> log;
      return print_log(map_init(mi->second, &log), log);
    };
  });

  auto mp = std::make_shared<MapPreviewCommand>();
  cmd = map->add_subcommand("preview", "Draw a map's points on the character's neutral face");
  cmd->add_option("--character", mp->character, "Character file or OBJ folder")->required();
  cmd->add_option("--neutral", mp->neutral, "OBJ folder: the neutral shape's file name");
  cmd->add_option("--map", mp->map, "Correspondence map")->required();
  cmd->add_option("--out", mp->out, "PNG to write: front and profile, every point labelled")
      ->required();
  cmd->footer(
      "\nExample: rigcast map preview --character samples/characters/rocketbox_male_08.glb \\\n"
      "  --map samples/characters/rocketbox_male_08.map.json --out map.png");
  cmd->callback([mp, action] {
    *action = [mp] {
      std::vector<std::string> log;
      return print_log(map_preview(*mp, &log), log);
    };
  });

  auto json_out = std::make_shared<bool>(false);
  cmd = map->add_subcommand("schema",
                            "The solvers a map may name and each one's settings: type, default, "
                            "range, help");
  cmd->add_flag("--json", *json_out, "Print it as JSON (what the Blender add-on reads)");
  cmd->footer("\nExample: rigcast map schema --json > schema.json");
  cmd->callback([json_out, action] {
    *action = [json_out] {
      if (*json_out)
        std::printf("%s\n", rig_solver_schema()
                                .dump(2, ' ', false, nlohmann::json::error_handler_t::replace)
                                .c_str());
      else
        std::fputs(solver_settings_text().c_str(), stdout);
      return 0;
    };
  });
}

}  // namespace rigcast::cli
