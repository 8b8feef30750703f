// rigcast info / convert for marker takes.
#include <cctype>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>

#include "rigcast/app/take_convert.h"
#include "rigcast/app/take_summary.h"
#include "rigcast/cli/command.h"
#include "rigcast/core/printable.h"
#include "rigcast/rig/character_io.h"
#include "rigcast/take/take_io.h"

namespace rigcast::cli {
namespace {

struct InfoOptions {
  std::string file;
  bool json = false;
  TakeReadOptions read;
};

void add_read_options(CLI::App* cmd, TakeReadOptions* read) {
  cmd->add_option("--units", read->units,
                  "Units of a take that does not declare them (mm, cm, m, in)");
  cmd->add_flag(
      "--override-units", read->override_units,
      "Let --units replace the units the file declares (a file that declares them wrong)");
  cmd->add_option("--scale", read->scale, "Extra factor applied to every coordinate")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--rate", read->rate_hz, "Frame rate in Hz, overriding the file's")
      ->check(CLI::PositiveNumber);
}

int run_character_info(const InfoOptions& o) {
  auto c = load_character(o.file);
  if (!c.ok()) return report(c.status());
  const nlohmann::json j = character_summary_json(*c);
  if (o.json) {
    std::printf("%s\n", j.dump(2, ' ', false, nlohmann::json::error_handler_t::replace).c_str());
    return 0;
  }
  std::printf("%s: %s character, %zu nodes, %zu skins, %zu animations\n", o.file.c_str(),
              c->format.c_str(), c->nodes.size(), c->skins.size(), c->animations.size());
  for (const auto& m : c->meshes)
    std::printf("  mesh '%s': %lld vertices, %lld triangles, %zu morph targets\n",
                printable(m.name).c_str(), static_cast<long long>(m.neutral.cols()),
                static_cast<long long>(m.triangles.cols()), m.targets.size());
  return 0;
}

int run_info(const InfoOptions& o) {
  if (is_character_path(o.file)) return run_character_info(o);
  std::vector<std::string> warnings;
  auto take = read_take(o.file, o.read, &warnings);
  if (!take.ok()) return report(take.status());
  for (std::string& w : warnings) w = flag_names(std::move(w));
  if (o.json) {
    std::printf("%s\n", take_summary_json(*take, o.file, warnings)
                            .dump(2, ' ', false, nlohmann::json::error_handler_t::replace)
                            .c_str());
  } else {
    print_warnings(warnings);
    // Names come from the file: each line printed as valid UTF-8.
    const std::string text = take_summary_text(*take, o.file);
    for (size_t at = 0, end; at < text.size(); at = end + 1) {
      end = text.find('\n', at);
      if (end == std::string::npos) end = text.size();
      std::printf("%s\n", printable(std::string_view(text).substr(at, end - at)).c_str());
    }
  }
  return 0;
}

int run_convert(const TakeConvertOptions& o) {
  std::vector<std::string> warnings, log;
  Status s = take_convert(o, &warnings, &log);
  if (s.ok()) print_warnings(warnings);
  return print_log(s, log);
}

}  // namespace

void add_take_commands(CLI::App& app, Action* action) {
  auto info = std::make_shared<InfoOptions>();
  CLI::App* cmd = app.add_subcommand(
      "info", "Describe a marker take (C3D, TRC, CSV) or a character (glTF, FBX, OBJ folder)");
  cmd->add_option("file", info->file, "Input file")->required();
  cmd->add_flag("--json", info->json, "Print one JSON object");
  add_read_options(cmd, &info->read);
  cmd->callback([info, action] { *action = [info] { return run_info(*info); }; });

  auto conv = std::make_shared<TakeConvertOptions>();
  cmd = app.add_subcommand("convert", "Convert a marker take between C3D, TRC and CSV");
  cmd->add_option("input", conv->input, "Input take (format found from its content)")->required();
  cmd->add_option("output", conv->output, "Output take (.c3d, .trc or .csv)")->required();
  cmd->add_option("--drop", conv->drop, "Remove markers whose whole name matches this regex");
  cmd->add_option_function<std::string>(
      "--frames",
      [conv](const std::string& range) {
        const size_t colon = range.find(':');
        if (colon == std::string::npos) throw CLI::ValidationError("--frames", "expected A:B");
        try {
          conv->first = colon ? std::stoll(range.substr(0, colon)) : 0;
          conv->end = colon + 1 < range.size() ? std::stoll(range.substr(colon + 1)) : -1;
        } catch (const std::exception&) {
          throw CLI::ValidationError("--frames", "expected integers A:B, found " + range);
        }
      },
      "Keep frames A..B-1 (0-based; A: or :B open-ended)");
  add_read_options(cmd, &conv->read);
  cmd->callback([conv, action] { *action = [conv] { return run_convert(*conv); }; });
}

}  // namespace rigcast::cli
