// Outputs appear whole or not at all: written to an unnamed file in the target's directory
// (O_TMPFILE), flushed and synced, then linked into place (renamed over an existing target). A
// crash, SIGKILL or an error leaves neither a partial output nor a temporary file behind. Where
// O_TMPFILE is unsupported, a named temporary file beside the target is renamed instead.
#pragma once

#include <cstdio>
#include <functional>
#include <string>
#include <vector>

#include "rigcast/core/status.h"

namespace rigcast {

// Calls write(FILE*) on a temporary file in the directory of `path`, then renames it to `path`.
// On any failure (including write() returning an error) the temporary file is removed.
Status write_file_atomic(const std::string& path, const std::function<Status(std::FILE*)>& write);

// Several outputs that belong together (one per clip): each written by write(i, FILE*) to a
// named temporary beside paths[i]; only when all are written are they renamed into place, so a
// failure leaves every path as it was and no temporary behind.
Status write_files_atomic(const std::vector<std::string>& paths,
                          const std::function<Status(size_t, std::FILE*)>& write);

// `text` written to `path` through write_file_atomic; an error names the path.
Status write_text_atomic(const std::string& path, const std::string& text);

// A name for a temporary file beside `path`: `<path>.tmp.` and six letters or digits, as mkstemp
// makes them, different for each `attempt` and process. Every temporary rigcast names has this
// form, so one rule (is_temporary_of) finds what a killed run left.
std::string temporary_name(const std::string& path, unsigned attempt);

// Whether the file name `name` (no folder) is a temporary of the file named `target` (no folder):
// `target` + `.tmp.` + six letters or digits.
bool is_temporary_of(const std::string& name, const std::string& target);

// An error when `output` names the same file as `input` (same path or same inode), so a
// command never overwrites what it reads.
Status check_not_same_file(const std::string& input, const std::string& output);

}  // namespace rigcast
