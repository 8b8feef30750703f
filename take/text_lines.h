// Small, allocation-free helpers shared by the text readers (TRC, wide CSV, Motive CSV):
// line iteration, field splitting and number parsing on std::string_view, with std::from_chars
// (locale-independent, no exceptions).
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <string>
#include <string_view>
#include <vector>

#include "rigcast/core/byte_source.h"
#include "rigcast/core/status.h"
#include "rigcast/take/marker_take.h"
#include "rigcast/take/take_read_options.h"

namespace rigcast::text {

// Iterates over the lines of a buffer. A line ends at '\n'; a '\r' before it is dropped, and a
// last line without a terminator is still a line. An empty buffer has no lines.
class LineReader {
 public:
  explicit LineReader(std::string_view text) : text_(text) {}

  // Stores the next line (without its terminator) in *line; false when there is none.
  bool next(std::string_view* line);
  // 1-based number of the line last returned by next() (0 before the first call).
  int64_t line_number() const { return line_number_; }
  // Offset of the first byte not yet returned.
  size_t offset() const { return pos_; }
  // The bytes not yet returned.
  std::string_view rest() const { return text_.substr(pos_); }

 private:
  std::string_view text_;
  size_t pos_ = 0;
  int64_t line_number_ = 0;
};

// Walks the fields of one line left to right without storing them: "a,,b" gives "a", "", "b";
// an empty line gives one empty field. No quote handling (data rows hold numbers).
class FieldCursor {
 public:
  FieldCursor(std::string_view line, char delim) : rest_(line), delim_(delim) {}
  // Stores the next field in *field; false after the last one.
  bool next(std::string_view* field);

 private:
  std::string_view rest_;
  char delim_;
  bool done_ = false;
};

// Number of fields in `line` split by `delim` (delimiters + 1), without quote handling.
size_t count_fields(std::string_view line, char delim);

// Splits `line` at each `delim` into *fields (cleared first); views point into `line`.
void split_fields(std::string_view line, char delim, std::vector<std::string_view>* fields);

// As split_fields, for header rows written by spreadsheet-style tools: a delimiter inside
// double quotes does not split, and a field wholly enclosed in quotes loses them ("a,b" -> a,b;
// doubled quotes inside are kept as written). Fields are also trimmed of blanks.
void split_fields_quoted(std::string_view line, char delim, std::vector<std::string_view>* fields);

// `s` without leading and trailing spaces and tabs.
std::string_view trim(std::string_view s);

// ASCII case-insensitive equality.
bool iequals(std::string_view a, std::string_view b);

// Whether `s` ends with `suffix`, ASCII case-insensitive.
bool iends_with(std::string_view s, std::string_view suffix);

enum class NumberKind {
  kNumber,   // a finite number
  kMissing,  // empty, "NA" or a NaN spelling ("NaN", "nan", "-nan", ...)
  kInvalid,  // anything else, including infinities and trailing garbage
};

// Parses a decimal number (std::from_chars, general format, an optional leading '+') after
// trimming blanks. *out is set only for kNumber.
NumberKind parse_number(std::string_view field, double* out);

// Parses an integer (optional sign), blanks trimmed; "12.0" is accepted as 12 since some tools
// write frame numbers as reals. False for anything else, including out-of-range values.
bool parse_int(std::string_view field, int64_t* out);

// The shortest decimal text that reads back as exactly `v` (std::to_chars). NaN -> "".
// Appends to *out.
void append_number(double v, std::string* out);

// `s` quoted for an error message: 'text', cut to 40 characters, control bytes escaped.
std::string quote_for_message(std::string_view s);

// Number of '\n' in `s` (an upper bound on the number of lines minus one).
size_t count_newlines(std::string_view s);

// The one-line error every text reader returns:
// "<file>: line N: <field>: expected <expected>, found <found>". `found` is used as given
// (pass it through quote_for_message when it is file text).
Status field_error(const std::string& file, int64_t line, std::string_view field,
                   std::string_view expected, std::string_view found);

// An error unless opt.scale is finite and > 0 and opt.rate_hz is finite and >= 0.
Status check_read_options(const TakeReadOptions& opt, const std::string& file);

// The whole of a text take file, after check_read_options: every text reader's opening.
Expected<std::string> read_text(const ByteSource& src, const TakeReadOptions& opt);

// `s` without a leading UTF-8 byte-order mark (spreadsheets write one before a CSV header).
std::string_view strip_bom(std::string_view s);

// Every text writer's tail: appends the take's frames to `out` (which holds the header), one row
// "frame<sep>time<sep>x1<sep>y1<sep>z1<sep>x2..." each (time empty without a rate, missing
// samples empty), writing `out` to `f` in blocks of about 1 MiB, then flushes `f`. Write errors
// name `format` ("TRC: write failed").
Status write_rows(const MarkerTake& take, char sep, const char* format, std::string& out,
                  std::FILE* f);

// Millimetres per file unit, times opt.scale. `declared` is what the file says (empty = it says
// nothing: mm is assumed); opt.units applies where the file declares nothing or the same, and
// replaces a different declaration only with opt.override_units (else an error: a wrong --units
// would silently scale the take). *units_used receives the units applied, *source where they
// came from ("file", "assumed" or "option"). `line` and `field` place an unknown declaration in
// the error (line 0 = no line).
Expected<double> unit_factor(const TakeReadOptions& opt, std::string_view declared,
                             const std::string& file, int64_t line, std::string_view field,
                             std::string* units_used, std::string* source = nullptr);

// ---- The data block shared by the readers: one frame per line, markers as x,y,z columns ----

struct RowLayout {
  char delim = ',';
  size_t field_count = 0;             // fields every data row must have
  bool allow_trailing_empty = false;  // also accept one extra, empty, last field (TRC writers)
  int frame_col = -1;                 // 0-based column of the frame number, -1 = none
  int time_col = -1;                  // 0-based column of the time, -1 = none
  std::string frame_label = "frame";  // names used in messages
  std::string time_label = "time";
  std::string count_label = "mismatched columns";  // field and expectation of a bad field count
  std::string count_expected;                      // empty: "<field_count> fields as in the header"
  // 3M entries: the 0-based columns of x1 y1 z1 x2 ... Other columns are not parsed at all.
  std::vector<int> coord_cols;
  std::vector<std::string> names;  // M marker names, for messages
  double factor = 1.0;             // multiplies every coordinate (unit conversion x scale)
};

struct MarkerRows {
  Eigen::MatrixXd positions;   // 3M x n, scaled; a sample with any coordinate missing is all NaN
  ValidityMask valid;          // M x n
  int64_t first_frame = 1;     // frame column of the first row (1 when there is no frame column)
  int64_t frame_gap_line = 0;  // first line whose frame number is not the previous + 1; 0 = none
  double first_time = 0.0;     // time of the first and last rows; NaN when absent or missing
  double last_time = 0.0;
};

// Parses every remaining line of `lines` as a data row. Blank lines are skipped. A first pass
// checks each row's field count before anything is allocated, so the matrix is bounded by the
// input size (each row holds at least 3M - 1 delimiters). Errors name `file` and the line.
Status parse_marker_rows(LineReader lines, const RowLayout& layout, const std::string& file,
                         MarkerRows* out);

}  // namespace rigcast::text
