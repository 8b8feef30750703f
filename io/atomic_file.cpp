#include "rigcast/io/atomic_file.h"

#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <vector>

namespace rigcast {

Status write_file_atomic(const std::string& path, const std::function<Status(std::FILE*)>& write) {
  std::string tmpl = path + ".tmp.XXXXXX";
  std::vector<char> name(tmpl.begin(), tmpl.end());
  name.push_back('\0');
  const int fd = ::mkstemp(name.data());
  if (fd < 0) return IoError(path + ": cannot create a temporary file: " + std::strerror(errno));
  const std::string tmp(name.data());
  std::FILE* f = ::fdopen(fd, "wb");
  if (!f) {
    ::close(fd);
    ::unlink(tmp.c_str());
    return IoError(path + ": cannot open the temporary file: " + std::strerror(errno));
  }
  // Large buffer: writers emit many small pieces.
  std::setvbuf(f, nullptr, _IOFBF, 1 << 20);
  Status s = write(f);
  if (s.ok() && std::fflush(f) != 0) s = IoError(path + ": write failed: " + std::strerror(errno));
  if (s.ok() && ::fsync(::fileno(f)) != 0 && errno != EINVAL)
    s = IoError(path + ": fsync failed: " + std::strerror(errno));
  if (std::fclose(f) != 0 && s.ok()) s = IoError(path + ": close failed: " + std::strerror(errno));
  // mkstemp makes 0600 files; outputs are ordinary files.
  if (s.ok()) {
    const mode_t mask = ::umask(0);
    ::umask(mask);
    ::chmod(tmp.c_str(), 0666 & ~mask);
  }
  if (s.ok() && std::rename(tmp.c_str(), path.c_str()) != 0)
    s = IoError(path + ": cannot rename the temporary file into place: " + std::strerror(errno));
  if (!s.ok()) ::unlink(tmp.c_str());
  return s;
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

}  // namespace rigcast
