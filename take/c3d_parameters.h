// The C3D parameter section: groups of typed, multi-dimensional parameters (POINT:RATE,
// POINT:LABELS, ...). Parsing is bounds-checked against the section; building serialises a set
// of parameters for the writer.
#pragma once

#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "rigcast/core/status.h"
#include "rigcast/take/c3d_encoding.h"

namespace rigcast {

struct C3dParameter {
  std::string group;          // upper case, e.g. "POINT"
  std::string name;           // upper case, e.g. "LABELS"
  int8_t type = 0;            // -1 char, 1 byte, 2 int16, 4 float
  std::vector<int> dims;      // dims[0] varies fastest; char arrays: dims[0] = string length
  std::vector<uint8_t> data;  // raw bytes, |type| * prod(dims), in the file's encoding
  uint64_t offset = 0;        // file offset of the entry (for messages)
};

struct C3dParameters {
  C3dProcessor processor = C3dProcessor::kIntel;
  std::vector<C3dParameter> params;

  const C3dParameter* find(const std::string& group, const std::string& name) const;
  // Element `index` of a numeric parameter as a double (int16 read signed unless `as_unsigned`).
  std::optional<double> number(const std::string& group, const std::string& name, size_t index = 0,
                               bool as_unsigned = false) const;
  // Element `index` as a count: int16 read unsigned, or a float (some writers store counts as
  // floats) when it is finite, whole and in [0, 2^32). nullopt otherwise, so an absurd value
  // can never reach an integer conversion.
  std::optional<uint64_t> count(const std::string& group, const std::string& name,
                                size_t index = 0) const;
  // The strings of a char parameter (trailing blanks and NULs removed).
  std::vector<std::string> strings(const std::string& group, const std::string& name) const;
};

// Parses entries from `section` (the bytes from the section's first entry, i.e. after its
// 4-byte header, to the end of what may hold parameters). `base_offset` is the file offset
// of section[0], used in messages.
Expected<C3dParameters> parse_c3d_parameters(std::span<const uint8_t> section,
                                             C3dProcessor processor, uint64_t base_offset,
                                             const std::string& file);

// Builder for the writer. Values are encoded for `processor`.
class C3dParameterWriter {
 public:
  explicit C3dParameterWriter(C3dProcessor processor) : processor_(processor) {}
  void group(int id, const std::string& name, const std::string& description = {});
  void int16s(int group_id, const std::string& name, const std::vector<int16_t>& values,
              bool scalar = false);
  void floats(int group_id, const std::string& name, const std::vector<float>& values,
              bool scalar = false);
  // A 2-D char array: every string padded with blanks to the longest (at least 1).
  void strings(int group_id, const std::string& name, const std::vector<std::string>& values);
  void string(int group_id, const std::string& name, const std::string& value);
  // The serialised entries, terminated, without the 4-byte section header.
  std::vector<uint8_t> bytes() const;

 private:
  void entry(int group_id, const std::string& name, int8_t type, const std::vector<int>& dims,
             const std::vector<uint8_t>& data);
  C3dProcessor processor_;
  std::vector<std::vector<uint8_t>> entries_;
};

}  // namespace rigcast
