// Random-access, bounds-checked input: a file (read with pread, never mapped whole) or a
// memory buffer (tests, fuzzers). Readers ask for exact ranges, so a count in a header can
// never make them read or allocate past what the input holds.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>
#include <string>

#include "rigcast/core/status.h"

namespace rigcast {

class ByteSource {
 public:
  virtual ~ByteSource() = default;
  virtual uint64_t size() const = 0;
  // Copies [offset, offset + n) into dst; an error if the range is not inside the input.
  virtual Status read(uint64_t offset, size_t n, void* dst) const = 0;
  // The name used in messages (the path).
  const std::string& name() const { return name_; }

 protected:
  explicit ByteSource(std::string name) : name_(std::move(name)) {}

 private:
  std::string name_;
};

// Opens `path` for reading. Errors name the path and the system's reason.
Expected<std::unique_ptr<ByteSource>> open_file_source(const std::string& path);

// Wraps caller-owned bytes; they must outlive the source.
std::unique_ptr<ByteSource> memory_source(std::span<const uint8_t> bytes, std::string name);

// Reads the whole input into a string (text formats).
Expected<std::string> read_all(const ByteSource& src);

}  // namespace rigcast
