// Outputs appear whole or not at all: written to a temporary file beside the target, flushed,
// then renamed over it. A crash or an error leaves no partial file behind.
#pragma once

#include <cstdio>
#include <functional>
#include <string>

#include "rigcast/io/status.h"

namespace rigcast {

// Calls write(FILE*) on a temporary file in the directory of `path`, then renames it to `path`.
// On any failure (including write() returning an error) the temporary file is removed.
Status write_file_atomic(const std::string& path, const std::function<Status(std::FILE*)>& write);

// An error when `output` names the same file as `input` (same path or same inode), so a
// command never overwrites what it reads.
Status check_not_same_file(const std::string& input, const std::string& output);

}  // namespace rigcast
