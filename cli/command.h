// The thin CLI: every subcommand parses its arguments into an options struct and calls one
// library function. Exit codes: 0 ok, 2 bad input or usage, 1 internal error.
#pragma once

#include <CLI/CLI.hpp>
#include <functional>
#include <string>
#include <vector>

#include "rigcast/core/status.h"

namespace rigcast::cli {

// What a subcommand does once its arguments are parsed; returns the exit code.
using Action = std::function<int()>;

// Each add_* registers its subcommands on `app`; the chosen one stores its action in *action.
void add_take_commands(CLI::App& app, Action* action);
void add_pca_commands(CLI::App& app, Action* action);
void add_retarget_commands(CLI::App& app, Action* action);
void add_perception_commands(CLI::App& app, Action* action);
void add_batch_commands(CLI::App& app, Action* action);

// After every add_*: each subcommand's help ends with an example.
void finish_usage(CLI::App& app);
// The first --flag in argv that the subcommand it follows does not have, as a message naming
// the closest one it has ("rigcast retarget: unknown option --charcter (did you mean
// --character?); see rigcast retarget --help"); empty when every flag is known.
std::string unknown_flag(CLI::App& app, int argc, char** argv);

// A library message names a caller's option as `option 'name'` (core/status.h); the CLI shows
// it as the flag, `--name` with underscores as hyphens.
std::string flag_names(std::string message);
// Prints "rigcast: <message>" on one line to stderr and returns the exit code for it.
int report(const Status& status);
// On success prints the command's log lines (what it wrote) to stderr, which keeps stdout for
// what was asked for (--json, CSV); then report(status).
int print_log(const Status& status, const std::vector<std::string>& log);
// Prints log lines to stderr as print_log does, whatever the status (batch: done items' lines
// beside the failed ones').
void print_log_lines(const std::vector<std::string>& log);
// Prints each warning as "rigcast: warning: <text>".
void print_warnings(const std::vector<std::string>& warnings);

}  // namespace rigcast::cli
