#include "rigcast/core/atomic_file.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <chrono>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <vector>

namespace rigcast {

namespace {

// Flushes, syncs and closes f; the first failure wins.
Status finish(std::FILE* f, const std::string& path) {
  Status s = Status::Ok();
  if (std::fflush(f) != 0) s = IoError(path + ": write failed: " + std::strerror(errno));
  if (s.ok() && ::fsync(::fileno(f)) != 0 && errno != EINVAL)
    s = IoError(path + ": fsync failed: " + std::strerror(errno));
  if (std::fclose(f) != 0 && s.ok()) s = IoError(path + ": close failed: " + std::strerror(errno));
  return s;
}

std::string directory_of(const std::string& path) {
  const auto slash = path.find_last_of('/');
  if (slash == std::string::npos) return ".";
  return slash == 0 ? "/" : path.substr(0, slash);
}

// An unnamed file in the output's directory (Linux O_TMPFILE): nothing is visible until it is
// linked, so even SIGKILL mid-write leaves no temporary file behind. -1 where unsupported.
int unnamed_file(const std::string& path) {
#ifdef O_TMPFILE
  const mode_t mask = ::umask(0);
  ::umask(mask);
  return ::open(directory_of(path).c_str(), O_TMPFILE | O_WRONLY | O_CLOEXEC, 0666 & ~mask);
#else
  (void)path;
  return -1;
#endif
}

// Gives the unnamed file `fd` the name `path`, replacing a file already there: linked under a
// temporary name first (linkat cannot replace), then renamed over the target.
Status link_into_place(int fd, const std::string& path) {
  const std::string proc = "/proc/self/fd/" + std::to_string(fd);
  if (::linkat(AT_FDCWD, proc.c_str(), AT_FDCWD, path.c_str(), AT_SYMLINK_FOLLOW) == 0)
    return Status::Ok();
  if (errno != EEXIST)
    return IoError(path + ": cannot link the output into place: " + std::strerror(errno));
  for (int attempt = 0; attempt < 100; ++attempt) {
    const std::string tmp = temporary_name(path, static_cast<unsigned>(attempt));
    if (::linkat(AT_FDCWD, proc.c_str(), AT_FDCWD, tmp.c_str(), AT_SYMLINK_FOLLOW) != 0) {
      if (errno == EEXIST) continue;
      return IoError(path + ": cannot link the output into place: " + std::strerror(errno));
    }
    if (std::rename(tmp.c_str(), path.c_str()) != 0) {
      const int e = errno;
      ::unlink(tmp.c_str());
      return IoError(path + ": cannot rename the output into place: " + std::strerror(e));
    }
    return Status::Ok();
  }
  return IoError(path + ": cannot find a free temporary name beside it");
}

// Writes a named temporary beside `path` (temporary_name's form, mkstemp), flushed and synced,
// with an ordinary file's mode; returns its name. On failure nothing is left behind.
Expected<std::string> named_temporary(const std::string& path,
                                      const std::function<Status(std::FILE*)>& write) {
  std::string tmpl = path + ".tmp.XXXXXX";  // mkstemp's form of temporary_name
  std::vector<char> name(tmpl.begin(), tmpl.end());
  name.push_back('\0');
  const int fd = ::mkstemp(name.data());
  if (fd < 0) {
    const int err = errno;
    // The usual cause is a folder that is not there: say so, and what to do.
    const std::filesystem::path folder = std::filesystem::path(path).parent_path();
    std::error_code ec;
    if (err == ENOENT && !folder.empty() && !std::filesystem::is_directory(folder, ec))
      return IoError(path + ": the folder " + folder.string() +
                     " does not exist (create it first, or write somewhere else)");
    return IoError(path + ": cannot create a temporary file: " + std::strerror(err));
  }
  const std::string tmp(name.data());
  std::FILE* f = ::fdopen(fd, "wb");
  if (!f) {
    ::close(fd);
    ::unlink(tmp.c_str());
    return IoError(path + ": cannot open the temporary file: " + std::strerror(errno));
  }
  std::setvbuf(f, nullptr, _IOFBF, 1 << 20);
  Status s = write(f);
  const Status done = finish(f, path);
  if (s.ok()) s = done;
  if (!s.ok()) {
    ::unlink(tmp.c_str());
    return s;
  }
  // mkstemp makes 0600 files; outputs are ordinary files.
  const mode_t mask = ::umask(0);
  ::umask(mask);
  ::chmod(tmp.c_str(), 0666 & ~mask);
  return tmp;
}

// `tmp` renamed to `path`; on failure `tmp` is removed.
Status rename_into_place(const std::string& tmp, const std::string& path) {
  if (std::rename(tmp.c_str(), path.c_str()) == 0) return Status::Ok();
  const Status s =
      IoError(path + ": cannot rename the temporary file into place: " + std::strerror(errno));
  ::unlink(tmp.c_str());
  return s;
}

}  // namespace

std::string temporary_name(const std::string& path, unsigned attempt) {
  static constexpr char kAlphabet[] =
      "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789";
  // splitmix64 of the process, the attempt and the clock: distinct names across processes and
  // attempts without shared state.
  uint64_t x = (static_cast<uint64_t>(::getpid()) << 32) ^ attempt ^
               static_cast<uint64_t>(std::chrono::steady_clock::now().time_since_epoch().count());
  x += 0x9e3779b97f4a7c15ull;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ull;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebull;
  x ^= x >> 31;
  std::string name = path + ".tmp.";
  for (int i = 0; i < 6; ++i, x /= 62) name += kAlphabet[x % 62];
  return name;
}

bool is_temporary_of(const std::string& name, const std::string& target) {
  if (name.size() != target.size() + 11 || name.compare(0, target.size(), target) != 0 ||
      name.compare(target.size(), 5, ".tmp.") != 0)
    return false;
  return std::all_of(name.end() - 6, name.end(),
                     [](char c) { return std::isalnum(static_cast<unsigned char>(c)) != 0; });
}

Status write_file_atomic(const std::string& path, const std::function<Status(std::FILE*)>& write) {
  if (const int ufd = unnamed_file(path); ufd >= 0) {
    // Keep a second descriptor for linkat: fclose() closes the stream's own.
    const int keep = ::dup(ufd);
    std::FILE* f = keep >= 0 ? ::fdopen(ufd, "wb") : nullptr;
    if (!f) {
      ::close(ufd);
      if (keep >= 0) ::close(keep);
      return IoError(path + ": cannot open an output file: " + std::strerror(errno));
    }
    std::setvbuf(f, nullptr, _IOFBF, 1 << 20);  // writers emit many small pieces
    Status s = write(f);
    const Status done = finish(f, path);
    if (s.ok()) s = done;
    if (s.ok()) s = link_into_place(keep, path);
    ::close(keep);  // an unlinked file vanishes with its last descriptor
    return s;
  }
  auto tmp = named_temporary(path, write);
  if (!tmp.ok()) return tmp.status();
  return rename_into_place(*tmp, path);
}

Status write_files_atomic(const std::vector<std::string>& paths,
                          const std::function<Status(size_t, std::FILE*)>& write) {
  // What would make a rename fail after others succeeded, checked before anything is written.
  for (const std::string& path : paths) {
    std::error_code ec;
    if (std::filesystem::is_directory(path, ec))
      return IoError(path + ": is a folder; expected a file name to write");
  }
  std::vector<std::string> temporaries;
  auto discard = [&temporaries] {
    for (const std::string& t : temporaries) ::unlink(t.c_str());
  };
  for (size_t i = 0; i < paths.size(); ++i) {
    auto tmp = named_temporary(paths[i], [&](std::FILE* f) { return write(i, f); });
    if (!tmp.ok()) {
      discard();
      return tmp.status();
    }
    temporaries.push_back(*tmp);
  }
  for (size_t i = 0; i < paths.size(); ++i) {
    if (Status s = rename_into_place(temporaries[i], paths[i]); !s.ok()) {
      temporaries.erase(temporaries.begin(), temporaries.begin() + static_cast<long>(i) + 1);
      discard();
      return s;
    }
  }
  return Status::Ok();
}

Status check_not_same_file(const std::string& input, const std::string& output) {
  if (input == output) return InvalidInput(output + ": output would overwrite the input");
  struct stat a {
  }, b{};
  if (::stat(input.c_str(), &a) == 0 && ::stat(output.c_str(), &b) == 0 && a.st_dev == b.st_dev &&
      a.st_ino == b.st_ino)
    return InvalidInput(output + ": output is the same file as the input " + input);
  return Status::Ok();
}

Status write_text_atomic(const std::string& path, const std::string& text) {
  return write_file_atomic(path, [&](std::FILE* f) -> Status {
    if (!text.empty() && std::fwrite(text.data(), 1, text.size(), f) != text.size())
      return IoError(path + ": write failed: " + std::strerror(errno));
    return Status::Ok();
  });
}

}  // namespace rigcast
