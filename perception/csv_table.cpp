#include "rigcast/perception/csv_table.h"

#include <charconv>
#include <cmath>
#include <fstream>
#include <sstream>

namespace rigcast {
namespace {

std::vector<std::string> split(std::string_view line) {
  std::vector<std::string> out;
  size_t at = 0;
  while (true) {
    const size_t c = line.find(',', at);
    out.emplace_back(line.substr(at, c == std::string_view::npos ? line.npos : c - at));
    if (c == std::string_view::npos) break;
    at = c + 1;
  }
  return out;
}

std::string shown(const std::string& s) {
  return s.size() > 40 ? "'" + s.substr(0, 40) + "...'" : "'" + s + "'";
}

}  // namespace

int CsvTable::column(const std::string& name) const {
  for (size_t i = 0; i < header.size(); ++i)
    if (header[i] == name) return static_cast<int>(i);
  return -1;
}

std::string CsvTable::where(size_t r) const {
  return source + ":" + std::to_string(r < lines.size() ? lines[r] : 0) + ": ";
}

Expected<CsvTable> parse_csv_table(std::string_view text, const std::string& source,
                                   const std::vector<std::string>& required) {
  CsvTable t;
  t.source = source;
  int line_no = 0;
  size_t at = 0;
  bool have_header = false;
  while (at < text.size()) {
    size_t nl = text.find('\n', at);
    if (nl == std::string_view::npos) nl = text.size();
    std::string_view line = text.substr(at, nl - at);
    at = nl + 1;
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    if (line.find('\0') != std::string_view::npos)
      return InvalidInput(source + ":" + std::to_string(line_no) + ": unexpected NUL byte");
    if (line.empty()) continue;
    if (!have_header) {
      if (line.size() >= 3 && static_cast<unsigned char>(line[0]) == 0xEF &&
          static_cast<unsigned char>(line[1]) == 0xBB &&
          static_cast<unsigned char>(line[2]) == 0xBF)
        line.remove_prefix(3);  // UTF-8 byte order mark from spreadsheet exports
      t.header = split(line);
      have_header = true;
      for (const auto& name : required)
        if (t.column(name) < 0) {
          std::string expected;
          for (const auto& r : required) expected += (expected.empty() ? "" : ",") + r;
          return InvalidInput(source + ":" + std::to_string(line_no) + ": header: expected " +
                              "columns " + expected + ", found " + shown(std::string(line)) +
                              " (no column '" + name + "')");
        }
      continue;
    }
    auto fields = split(line);
    if (fields.size() != t.header.size())
      return InvalidInput(source + ":" + std::to_string(line_no) + ": expected " +
                          std::to_string(t.header.size()) + " fields, found " +
                          std::to_string(fields.size()));
    t.rows.push_back(std::move(fields));
    t.lines.push_back(line_no);
  }
  if (!have_header) return InvalidInput(source + ": empty file: expected a header line");
  return t;
}

Expected<CsvTable> read_csv_table(const std::string& path,
                                  const std::vector<std::string>& required) {
  std::ifstream f(path, std::ios::binary);
  if (!f) return IoError(path + ": cannot open for reading");
  std::stringstream ss;
  ss << f.rdbuf();
  if (f.bad()) return IoError(path + ": read error");
  return parse_csv_table(ss.str(), path, required);
}

Expected<int> csv_int(const CsvTable& t, size_t row, int col) {
  const std::string& s = t.rows[row][col];
  int v = 0;
  auto [p, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (ec != std::errc() || p != s.data() + s.size() || s.empty())
    return InvalidInput(t.where(row) + t.header[col] + ": expected an integer, found " + shown(s));
  return v;
}

Expected<double> csv_double(const CsvTable& t, size_t row, int col) {
  const std::string& s = t.rows[row][col];
  double v = 0;
  auto [p, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (ec != std::errc() || p != s.data() + s.size() || s.empty() || !std::isfinite(v))
    return InvalidInput(t.where(row) + t.header[col] + ": expected a finite number, found " +
                        shown(s));
  return v;
}

std::string shortest_number(double v) {
  char buf[64];
  auto [p, ec] = std::to_chars(buf, buf + sizeof buf, v);
  return ec == std::errc() ? std::string(buf, p) : std::string("nan");
}

}  // namespace rigcast
