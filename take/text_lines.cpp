#include "rigcast/take/text_lines.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <system_error>

#include "rigcast/core/huge_pages.h"
#include "rigcast/core/printable.h"
#include "rigcast/core/units.h"

namespace rigcast::text {

bool LineReader::next(std::string_view* line) {
  if (pos_ >= text_.size()) return false;
  const char* begin = text_.data() + pos_;
  const size_t left = text_.size() - pos_;
  const void* nl = std::memchr(begin, '\n', left);
  size_t len = nl ? static_cast<size_t>(static_cast<const char*>(nl) - begin) : left;
  pos_ += nl ? len + 1 : len;
  if (len > 0 && begin[len - 1] == '\r') --len;
  *line = std::string_view(begin, len);
  ++line_number_;
  return true;
}

bool FieldCursor::next(std::string_view* field) {
  if (done_) return false;
  const void* d = std::memchr(rest_.data(), delim_, rest_.size());
  if (!d) {
    *field = rest_;
    done_ = true;
    return true;
  }
  const size_t len = static_cast<size_t>(static_cast<const char*>(d) - rest_.data());
  *field = rest_.substr(0, len);
  rest_.remove_prefix(len + 1);
  return true;
}

size_t count_fields(std::string_view line, char delim) {
  return static_cast<size_t>(std::count(line.begin(), line.end(), delim)) + 1;
}

void split_fields(std::string_view line, char delim, std::vector<std::string_view>* fields) {
  fields->clear();
  FieldCursor cur(line, delim);
  std::string_view f;
  while (cur.next(&f)) fields->push_back(f);
}

void split_fields_quoted(std::string_view line, char delim, std::vector<std::string_view>* fields) {
  fields->clear();
  size_t start = 0;
  bool in_quotes = false;
  for (size_t i = 0; i <= line.size(); ++i) {
    if (i < line.size() && line[i] == '"') in_quotes = !in_quotes;
    if (i == line.size() || (line[i] == delim && !in_quotes)) {
      std::string_view f = trim(line.substr(start, i - start));
      if (f.size() >= 2 && f.front() == '"' && f.back() == '"') f = f.substr(1, f.size() - 2);
      fields->push_back(f);
      start = i + 1;
    }
  }
}

std::string_view trim(std::string_view s) {
  size_t b = 0, e = s.size();
  while (b < e && (s[b] == ' ' || s[b] == '\t')) ++b;
  while (e > b && (s[e - 1] == ' ' || s[e - 1] == '\t')) --e;
  return s.substr(b, e - b);
}

static char lower(char c) { return (c >= 'A' && c <= 'Z') ? static_cast<char>(c + 32) : c; }

bool iequals(std::string_view a, std::string_view b) {
  if (a.size() != b.size()) return false;
  for (size_t i = 0; i < a.size(); ++i)
    if (lower(a[i]) != lower(b[i])) return false;
  return true;
}

bool iends_with(std::string_view s, std::string_view suffix) {
  return s.size() >= suffix.size() && iequals(s.substr(s.size() - suffix.size()), suffix);
}

NumberKind parse_number(std::string_view field, double* out) {
  // Fast path: data fields are almost never padded, so trim only when needed.
  if (!field.empty() && (field.front() == ' ' || field.front() == '\t' || field.back() == ' ' ||
                         field.back() == '\t'))
    field = trim(field);
  if (field.empty()) return NumberKind::kMissing;
  const char* b = field.data();
  const char* e = b + field.size();
  if (*b == '+' && field.size() > 1 && b[1] != '-' && b[1] != '+') ++b;
  double v = 0;
  const auto [ptr, ec] = std::from_chars(b, e, v, std::chars_format::general);
  if (ec == std::errc() && ptr == e) {
    if (std::isfinite(v)) {
      *out = v;
      return NumberKind::kNumber;
    }
    return std::isnan(v) ? NumberKind::kMissing : NumberKind::kInvalid;
  }
  if (iequals(field, "NA")) return NumberKind::kMissing;
  // from_chars reports out-of-range (1e999) as an error; that is not a position either.
  return NumberKind::kInvalid;
}

bool parse_int(std::string_view field, int64_t* out) {
  field = trim(field);
  if (field.empty()) return false;
  const char* b = field.data();
  const char* e = b + field.size();
  if (*b == '+' && field.size() > 1 && b[1] != '-') ++b;
  int64_t v = 0;
  auto [ptr, ec] = std::from_chars(b, e, v);
  if (ec == std::errc() && ptr == e) {
    *out = v;
    return true;
  }
  double d = 0;
  if (parse_number(field, &d) != NumberKind::kNumber) return false;
  // 2^62 keeps the conversion exact and far from overflow.
  if (d != std::floor(d) || std::fabs(d) > 4.6e18) return false;
  *out = static_cast<int64_t>(d);
  return true;
}

void append_number(double v, std::string* out) {
  if (std::isnan(v)) return;
  char buf[32];
  const auto [ptr, ec] = std::to_chars(buf, buf + sizeof buf, v);
  if (ec == std::errc()) out->append(buf, ptr);
}

std::string quote_for_message(std::string_view s) { return quoted(s); }

size_t count_newlines(std::string_view s) {
  return static_cast<size_t>(std::count(s.begin(), s.end(), '\n'));
}

Status field_error(const std::string& file, int64_t line, std::string_view field,
                   std::string_view expected, std::string_view found) {
  std::string m = file;
  m += ": line ";
  m += std::to_string(line);
  m += ": ";
  m += field;
  m += ": expected ";
  m += expected;
  m += ", found ";
  m += found;
  return InvalidInput(std::move(m));
}

Status check_read_options(const TakeReadOptions& opt, const std::string& file) {
  if (!std::isfinite(opt.scale) || opt.scale <= 0)
    return InvalidInput(file + ": scale option: expected a finite number > 0, found " +
                        std::to_string(opt.scale));
  if (!std::isfinite(opt.rate_hz) || opt.rate_hz < 0)
    return InvalidInput(file + ": rate option: expected a finite number >= 0, found " +
                        std::to_string(opt.rate_hz));
  return Status::Ok();
}

Expected<std::string> read_text(const ByteSource& src, const TakeReadOptions& opt) {
  RIGCAST_RETURN_IF_ERROR(check_read_options(opt, src.name()));
  return read_all(src);
}

std::string_view strip_bom(std::string_view s) {
  if (s.size() >= 3 && s.substr(0, 3) == "\xEF\xBB\xBF") s.remove_prefix(3);
  return s;
}

Status write_rows(const MarkerTake& take, char sep, const char* format, std::string& out,
                  std::FILE* f) {
  const int m = take.marker_count();
  const int n = take.frame_count();
  auto flush = [&]() -> Status {
    if (!out.empty() && std::fwrite(out.data(), 1, out.size(), f) != out.size())
      return IoError(std::string(format) + ": write failed");
    out.clear();
    return Status::Ok();
  };
  for (int j = 0; j < n; ++j) {
    out += std::to_string(take.first_frame + j);
    out += sep;
    if (take.rate_hz > 0) append_number(j / take.rate_hz, &out);
    const double* col = take.positions.col(j).data();
    for (int i = 0; i < m; ++i) {
      const bool ok = take.valid(i, j) != 0;
      for (int a = 0; a < 3; ++a) {
        out += sep;
        if (ok) append_number(col[3 * i + a], &out);
      }
    }
    out += '\n';
    if (out.size() > (1 << 20)) RIGCAST_RETURN_IF_ERROR(flush());
  }
  RIGCAST_RETURN_IF_ERROR(flush());
  if (std::fflush(f) != 0 || std::ferror(f)) return IoError(std::string(format) + ": write failed");
  return Status::Ok();
}

Expected<double> unit_factor(const TakeReadOptions& opt, std::string_view declared,
                             const std::string& file, int64_t line, std::string_view field,
                             std::string* units_used, std::string* source) {
  const std::string where =
      line > 0 ? file + ": line " + std::to_string(line) + ": " + std::string(field)
               : file + ": " + std::string(field);
  Expected<double> file_mm = 1.0;
  if (!declared.empty()) {
    file_mm = mm_per_unit(std::string(declared));
    if (!file_mm.ok() && (opt.units.empty() || !opt.override_units))
      return line > 0
                 ? field_error(file, line, field, "mm, cm, m or in", quote_for_message(declared))
                 : InvalidInput(where + ": expected mm, cm, m or in, found " +
                                quote_for_message(declared));
  }
  std::string units = declared.empty() ? "mm" : std::string(declared);
  std::string from = declared.empty() ? "assumed" : "file";
  double mm = file_mm.ok() ? *file_mm : 1.0;
  if (!opt.units.empty()) {
    Expected<double> given = mm_per_unit(opt.units);
    if (!given.ok())
      return InvalidInput(file + ": option 'units': expected mm, cm, m or in, found " +
                          quote_for_message(opt.units));
    if (!declared.empty() && file_mm.ok() && *given != *file_mm && !opt.override_units) {
      char ratio[32];
      std::snprintf(ratio, sizeof ratio, "%g", *given / *file_mm);
      return InvalidInput(where + ": the file declares " + quote_for_message(declared) +
                          "; option 'units' " + quote_for_message(opt.units) +
                          " would scale it by " + ratio +
                          " (drop option 'units', or add option 'override_units' if the "
                          "declaration is wrong)");
    }
    if (declared.empty() || *given != mm) from = "option";
    units = opt.units;
    mm = *given;
  }
  if (units_used) *units_used = units;
  if (source) *source = from;
  return mm * opt.scale;
}

namespace {

// What a column of a data row feeds.
constexpr int32_t kIgnore = -1;
constexpr int32_t kFrame = -2;
constexpr int32_t kTime = -3;

std::string coord_label(const RowLayout& layout, int32_t k) {
  static const char* kAxis[] = {"x", "y", "z"};
  const size_t m = static_cast<size_t>(k / 3);
  std::string name = m < layout.names.size() ? layout.names[m] : std::to_string(m + 1);
  return "marker '" + name + "' " + kAxis[k % 3] + " (column " +
         std::to_string(layout.coord_cols[static_cast<size_t>(k)] + 1) + ")";
}

}  // namespace

Status parse_marker_rows(LineReader lines, const RowLayout& layout, const std::string& file,
                         MarkerRows* out) {
  const size_t nc = layout.coord_cols.size();
  if (nc == 0 || nc % 3 != 0 || layout.field_count == 0)
    return Internal(file + ": parse_marker_rows: bad layout");
  std::vector<int32_t> action(layout.field_count, kIgnore);
  for (size_t k = 0; k < nc; ++k) {
    const int c = layout.coord_cols[k];
    if (c < 0 || static_cast<size_t>(c) >= layout.field_count)
      return Internal(file + ": parse_marker_rows: column out of range");
    action[static_cast<size_t>(c)] = static_cast<int32_t>(k);
  }
  if (layout.frame_col >= 0 && static_cast<size_t>(layout.frame_col) < layout.field_count)
    action[static_cast<size_t>(layout.frame_col)] = kFrame;
  if (layout.time_col >= 0 && static_cast<size_t>(layout.time_col) < layout.field_count)
    action[static_cast<size_t>(layout.time_col)] = kTime;

  // Pass 1: field counts only. Rows that pass hold >= 3M - 1 delimiters, so `rows` x 3M doubles
  // is a small multiple of the input size and safe to allocate.
  Eigen::Index rows = 0;
  {
    LineReader scan = lines;
    std::string_view line;
    while (scan.next(&line)) {
      if (line.empty()) continue;
      const size_t n = count_fields(line, layout.delim);
      const bool ok =
          n == layout.field_count || (layout.allow_trailing_empty && n == layout.field_count + 1 &&
                                      line.back() == layout.delim);
      if (!ok)
        return field_error(file, scan.line_number(), layout.count_label,
                           layout.count_expected.empty()
                               ? std::to_string(layout.field_count) + " fields as in the header"
                               : layout.count_expected,
                           std::to_string(n));
      ++rows;
    }
  }

  const Eigen::Index m = static_cast<Eigen::Index>(nc / 3);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  out->positions.resize(static_cast<Eigen::Index>(nc), rows);
  out->valid.resize(m, rows);
  advise_huge_pages(out->positions);
  out->first_frame = 1;
  out->frame_gap_line = 0;
  out->first_time = nan;
  out->last_time = nan;

  // Pass 2: parse. Only mapped columns are looked at, so text columns can be ignored.
  std::string_view line, field;
  Eigen::Index f = 0;
  int64_t prev_frame = 0;
  while (lines.next(&line)) {
    if (line.empty()) continue;
    double* col = out->positions.col(f).data();
    double time = nan;
    FieldCursor cur(line, layout.delim);
    for (size_t c = 0; c < layout.field_count && cur.next(&field); ++c) {
      const int32_t a = action[c];
      if (a == kIgnore) continue;
      if (a >= 0) {
        double v;
        const NumberKind kind = parse_number(field, &v);
        if (kind == NumberKind::kNumber) {
          col[a] = v * layout.factor;
          // 1e308 m overflows in mm: report it rather than turn it into a gap.
          if (!std::isfinite(col[a]))
            return field_error(file, lines.line_number(), coord_label(layout, a),
                               "a number within range after unit conversion",
                               quote_for_message(field));
        } else if (kind == NumberKind::kMissing) {
          col[a] = nan;
        } else {
          return field_error(file, lines.line_number(), coord_label(layout, a), "a number",
                             quote_for_message(field));
        }
      } else if (a == kFrame) {
        int64_t frame;
        if (!parse_int(field, &frame))
          return field_error(file, lines.line_number(), layout.frame_label,
                             "an integer frame number", quote_for_message(field));
        if (f == 0) {
          out->first_frame = frame;
        } else if (out->frame_gap_line == 0 &&
                   (prev_frame == std::numeric_limits<int64_t>::max() || frame != prev_frame + 1)) {
          out->frame_gap_line = lines.line_number();
        }
        prev_frame = frame;
      } else {  // kTime
        double t;
        const NumberKind kind = parse_number(field, &t);
        if (kind == NumberKind::kInvalid)
          return field_error(file, lines.line_number(), layout.time_label, "a number",
                             quote_for_message(field));
        if (kind == NumberKind::kNumber) time = t;
      }
    }
    if (f == 0) out->first_time = time;
    out->last_time = time;
    for (Eigen::Index i = 0; i < m; ++i) {
      double* p = col + 3 * i;
      const bool ok = std::isfinite(p[0]) && std::isfinite(p[1]) && std::isfinite(p[2]);
      if (!ok) p[0] = p[1] = p[2] = nan;
      out->valid(i, f) = ok ? 1 : 0;
    }
    ++f;
  }
  return Status::Ok();
}

}  // namespace rigcast::text
