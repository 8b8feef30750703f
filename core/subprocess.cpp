#include "rigcast/core/subprocess.h"

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>

extern char** environ;

namespace rigcast {

Expected<Child> spawn(const std::vector<std::string>& args, const SpawnOptions& o) {
  if (args.empty()) return Internal("spawn: no program given");
  int fds[2] = {-1, -1};
  if (o.stdin_pipe && pipe(fds) != 0) return IoError(args[0] + ": cannot create a pipe");
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  if (o.stdin_pipe) {
    posix_spawn_file_actions_adddup2(&fa, fds[0], 0);
    posix_spawn_file_actions_addclose(&fa, fds[1]);
    posix_spawn_file_actions_addclose(&fa, fds[0]);
  } else {
    posix_spawn_file_actions_addopen(&fa, 0, "/dev/null", O_RDONLY, 0);
  }
  if (o.stderr_path.empty())
    posix_spawn_file_actions_addopen(&fa, 2, "/dev/null", O_WRONLY, 0);
  else
    posix_spawn_file_actions_addopen(&fa, 2, o.stderr_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC,
                                     0644);
  if (o.stdout_to_stderr)
    posix_spawn_file_actions_adddup2(&fa, 2, 1);
  else
    posix_spawn_file_actions_addopen(&fa, 1, "/dev/null", O_WRONLY, 0);
  std::vector<char*> argv;
  for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  pid_t pid = -1;
  const int rc = o.search_path ? posix_spawnp(&pid, argv[0], &fa, nullptr, argv.data(), environ)
                               : posix_spawn(&pid, argv[0], &fa, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  if (o.stdin_pipe) close(fds[0]);
  if (rc != 0) {
    if (o.stdin_pipe) close(fds[1]);
    return IoError(args[0] + ": cannot start (" + std::to_string(rc) + ")");
  }
  Child c;
  c.pid = pid;
  if (o.stdin_pipe) c.stdin_pipe = fdopen(fds[1], "wb");
  return c;
}

int wait_status(pid_t pid) {
  int status = 0;
  while (waitpid(pid, &status, 0) < 0)
    if (errno != EINTR) return -1;
  return status;
}

int wait_exit(pid_t pid) {
  const int status = wait_status(pid);
  return status >= 0 && WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

}  // namespace rigcast
