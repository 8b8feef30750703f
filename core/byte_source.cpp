#include "rigcast/core/byte_source.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

namespace rigcast {
namespace {

class FileSource final : public ByteSource {
 public:
  FileSource(std::string path, int fd, uint64_t size)
      : ByteSource(std::move(path)), fd_(fd), size_(size) {}
  ~FileSource() override { ::close(fd_); }
  uint64_t size() const override { return size_; }
  Status read(uint64_t offset, size_t n, void* dst) const override {
    if (offset > size_ || n > size_ - offset)
      return InvalidInput(name() + ": offset " + std::to_string(offset) + ": expected " +
                          std::to_string(n) + " more bytes, the file has " +
                          std::to_string(offset > size_ ? 0 : size_ - offset));
    auto* out = static_cast<char*>(dst);
    while (n > 0) {
      const ssize_t got = ::pread(fd_, out, n, static_cast<off_t>(offset));
      if (got < 0 && errno == EINTR) continue;
      if (got <= 0)
        return IoError(name() + ": offset " + std::to_string(offset) +
                       ": read failed: " + (got < 0 ? std::strerror(errno) : "unexpected end"));
      out += got;
      offset += static_cast<uint64_t>(got);
      n -= static_cast<size_t>(got);
    }
    return Status::Ok();
  }

 private:
  int fd_;
  uint64_t size_;
};

class MemorySource final : public ByteSource {
 public:
  MemorySource(std::span<const uint8_t> bytes, std::string name)
      : ByteSource(std::move(name)), bytes_(bytes) {}
  uint64_t size() const override { return bytes_.size(); }
  Status read(uint64_t offset, size_t n, void* dst) const override {
    if (offset > bytes_.size() || n > bytes_.size() - offset)
      return InvalidInput(name() + ": offset " + std::to_string(offset) + ": expected " +
                          std::to_string(n) + " more bytes, the input has " +
                          std::to_string(offset > bytes_.size() ? 0 : bytes_.size() - offset));
    if (n) std::memcpy(dst, bytes_.data() + offset, n);
    return Status::Ok();
  }

 private:
  std::span<const uint8_t> bytes_;
};

}  // namespace

Expected<std::unique_ptr<ByteSource>> open_file_source(const std::string& path) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return IoError(path + ": cannot open: " + std::strerror(errno));
  struct stat st {};
  if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    ::close(fd);
    return IoError(path + ": not a regular file");
  }
  return std::unique_ptr<ByteSource>(new FileSource(path, fd, static_cast<uint64_t>(st.st_size)));
}

std::unique_ptr<ByteSource> memory_source(std::span<const uint8_t> bytes, std::string name) {
  return std::make_unique<MemorySource>(bytes, std::move(name));
}

Expected<std::string> read_all(const ByteSource& src) {
  std::string text(static_cast<size_t>(src.size()), '\0');
  RIGCAST_RETURN_IF_ERROR(src.read(0, text.size(), text.data()));
  return text;
}

}  // namespace rigcast
