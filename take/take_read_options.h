// Overrides a caller can give every take reader.
#pragma once

#include <string>

namespace rigcast {

struct TakeReadOptions {
  // Units of a take that does not declare them ("mm", "cm", "m", "in"); empty = the file's own
  // declaration, or mm where it has none. A different declaration is an error unless
  // override_units is set, for a file known to declare the wrong units.
  std::string units;
  bool override_units = false;
  double scale = 1.0;    // extra factor after unit conversion (e.g. BlenderFace's glue-dot scale)
  double rate_hz = 0.0;  // > 0: use this frame rate instead of the file's
};

}  // namespace rigcast
