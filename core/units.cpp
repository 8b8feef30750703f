#include "rigcast/core/units.h"

#include <algorithm>
#include <cctype>

namespace rigcast {

Expected<double> mm_per_unit(const std::string& unit) {
  std::string u;
  for (char c : unit)
    if (!std::isspace(static_cast<unsigned char>(c)) && c != '\0')
      u.push_back(static_cast<char>(std::tolower(static_cast<unsigned char>(c))));
  if (u == "mm" || u == "millimeter" || u == "millimeters" || u == "millimetre" ||
      u == "millimetres")
    return 1.0;
  if (u == "cm" || u == "centimeter" || u == "centimeters" || u == "centimetre" ||
      u == "centimetres")
    return 10.0;
  if (u == "m" || u == "meter" || u == "meters" || u == "metre" || u == "metres") return 1000.0;
  if (u == "in" || u == "inch" || u == "inches") return 25.4;
  return InvalidInput("units: expected mm, cm, m or in, found '" + unit + "'");
}

}  // namespace rigcast
