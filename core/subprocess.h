// Child processes without a shell (posix_spawn): the external tools rigcast drives when they are
// installed (ffmpeg for videos, rsvg-convert for PNG figures).
#pragma once

#include <sys/types.h>

#include <cstdio>
#include <string>
#include <vector>

#include "rigcast/core/status.h"

namespace rigcast {

struct SpawnOptions {
  bool stdin_pipe = false;        // stdin from a new pipe (Child::stdin_pipe), else /dev/null
  std::string stderr_path;        // stderr into this file (created or truncated); empty = /dev/null
  bool stdout_to_stderr = false;  // stdout where stderr goes, else /dev/null
  bool search_path = true;        // args[0] looked up on PATH (posix_spawnp), else taken as a path
};

struct Child {
  pid_t pid = -1;
  std::FILE* stdin_pipe = nullptr;  // with SpawnOptions::stdin_pipe; the caller closes it
};

// Starts args[0] with args[1..]. An error names the program and the errno.
Expected<Child> spawn(const std::vector<std::string>& args, const SpawnOptions& options);

// Waits for `pid` (retrying on EINTR); the raw wait status, or -1 when waiting failed.
int wait_status(pid_t pid);

// The exit code of a child that exited, else -1 (killed, or waiting failed).
int wait_exit(pid_t pid);

}  // namespace rigcast
