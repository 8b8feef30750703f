#include <cctype>
#include <cstdio>
#include <exception>

#include "rigcast/cli/command.h"
#include "rigcast/cli/progress.h"
#include "rigcast/core/printable.h"

namespace rigcast::cli {

std::string flag_names(std::string message) {
  static const std::string kOpen = "option '";
  for (size_t at = message.find(kOpen); at != std::string::npos; at = message.find(kOpen, at)) {
    const size_t first = at + kOpen.size();
    size_t end = first;
    while (end < message.size() &&
           (std::islower(static_cast<unsigned char>(message[end])) ||
            std::isdigit(static_cast<unsigned char>(message[end])) || message[end] == '_'))
      ++end;
    if (end == first || end >= message.size() || message[end] != '\'') {
      at = first;
      continue;
    }
    std::string flag = "--" + message.substr(first, end - first);
    for (char& c : flag)
      if (c == '_') c = '-';
    message.replace(at, end + 1 - at, flag);
    at += flag.size();
  }
  return message;
}

int report(const Status& status) {
  if (status.ok()) return 0;
  // One line of valid UTF-8, whatever bytes a damaged file put in the message.
  std::string msg = flag_names(status.message());
  for (char& c : msg)
    if (c == '\n' || c == '\r') c = ' ';
  std::fprintf(stderr, "rigcast: %s\n", printable(msg).c_str());
  return status.code() == StatusCode::kInternal ? 1 : 2;
}

void print_log_lines(const std::vector<std::string>& log) {
  for (const auto& line : log) std::fprintf(stderr, "%s\n", printable(flag_names(line)).c_str());
}

int print_log(const Status& s, const std::vector<std::string>& log) {
  if (s.ok()) print_log_lines(log);
  return report(s);
}

void print_warnings(const std::vector<std::string>& warnings) {
  for (const auto& w : warnings)
    std::fprintf(stderr, "rigcast: warning: %s\n", printable(flag_names(w)).c_str());
}

}  // namespace rigcast::cli

int main(int argc, char** argv) {
  using namespace rigcast::cli;
  CLI::App app{
      "rigcast: one speech motion model, many characters.\n"
      "Reads facial motion capture, extracts PCA features, retargets onto rigs.",
      "rigcast"};
  app.set_version_flag("--version", std::string("rigcast ") + RIGCAST_VERSION);
  app.require_subcommand(1);
  app.fallthrough();  // --quiet may follow the subcommand
  app.add_flag("--quiet,-q", quiet(), "No progress output on stderr");
  Action action;
  add_take_commands(app, &action);
  add_pca_commands(app, &action);
  add_retarget_commands(app, &action);
  add_perception_commands(app, &action);
  add_batch_commands(app, &action);
  finish_usage(app);
  // Before CLI11, which names a missing required option rather than the mistyped one.
  if (const std::string unknown = unknown_flag(app, argc, argv); !unknown.empty()) {
    std::fprintf(stderr, "%s\n", unknown.c_str());
    return 2;
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::fprintf(stderr, "rigcast: %s (see rigcast --help)\n", e.what());
    return 2;
  }
  try {
    return action ? action() : 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "rigcast: internal error: %s\n", e.what());
    return 1;
  }
}
