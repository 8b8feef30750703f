// Overrides a caller can give every take reader.
#pragma once

#include <string>

namespace rigcast {

struct TakeReadOptions {
  // Units of text formats that do not declare them ("mm", "cm", "m"); empty = the file's own
  // declaration, or mm where it has none. Overrides a declaration when set.
  std::string units;
  double scale = 1.0;    // extra factor after unit conversion (e.g. BlenderFace's glue-dot scale)
  double rate_hz = 0.0;  // > 0: use this frame rate instead of the file's
};

}  // namespace rigcast
