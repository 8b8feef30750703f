// Small comma-separated tables as the perceptual kit reads and writes them (eval bins.csv and
// rmse.csv, plan key.csv, votes CSV): one header line with known column names, then rows of
// the same number of fields. No quoting: fields never contain commas. Errors name the source,
// the 1-based line and the field.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "rigcast/core/status.h"

namespace rigcast {

struct CsvTable {
  std::string source;               // file name, for messages
  std::vector<std::string> header;  // column names
  std::vector<std::vector<std::string>> rows;
  std::vector<int> lines;  // 1-based line of each row in the source

  // Column index of `name`, or -1.
  int column(const std::string& name) const;
  // "FILE:LINE: " for row r, to prefix messages.
  std::string where(size_t r) const;
};

// Parses `text`. The header must contain every name in `required` (in any order; extra
// columns are kept). Blank lines are skipped; a row with another field count is an error.
Expected<CsvTable> parse_csv_table(std::string_view text, const std::string& source,
                                   const std::vector<std::string>& required);
// Reads `path` and parses it (IoError when it cannot be read).
Expected<CsvTable> read_csv_table(const std::string& path,
                                  const std::vector<std::string>& required);

// Field parsers with messages "FILE:LINE: FIELD: expected ..., found '...'".
Expected<int> csv_int(const CsvTable& t, size_t row, int col);
Expected<double> csv_double(const CsvTable& t, size_t row, int col);

// Shortest decimal text that reads back to the same double (std::to_chars).
std::string shortest_number(double v);

}  // namespace rigcast
