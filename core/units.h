// Length units as capture files declare them.
#pragma once

#include <string>

#include "rigcast/core/status.h"

namespace rigcast {

// Millimetres per unit for "mm", "cm", "m", "in" and their long spellings ("Millimeters",
// "centimetres", ...), case-insensitive, surrounding blanks ignored. Unknown -> error.
Expected<double> mm_per_unit(const std::string& unit);

}  // namespace rigcast
