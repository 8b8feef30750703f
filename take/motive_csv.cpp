#include "rigcast/take/motive_csv.h"

#include <array>
#include <map>
#include <string_view>

#include "rigcast/take/text_lines.h"

namespace rigcast {

using text::field_error;
using text::quote_for_message;

namespace {

// Motive writes at most Type, Name, ID, Parent, the property row and the axis row; a few more
// allow for versions that add a row, and stop a non-Motive file from being scanned to the end.
constexpr int kMaxHeaderRows = 12;

std::string_view cell(const std::vector<std::string_view>& row, size_t c) {
  return c < row.size() ? row[c] : std::string_view();
}

// The header rows after line 1, up to the axis row "Frame,Time (Seconds),X,Y,Z,...": Type,
// Name and the property row (ID and Parent rows are skipped). The views point into the file
// text, which outlives them.
struct MotiveHeader {
  std::array<std::vector<std::string_view>, 4> rows;  // type, name, property, axis
  int64_t type_line = 0, name_line = 0, axis_line = 0;
};

Expected<MotiveHeader> read_motive_header(text::LineReader& lines, const std::string& file) {
  MotiveHeader h;
  auto& [type_row, name_row, prop_row, axis_row] = h.rows;
  int64_t &type_line = h.type_line, &name_line = h.name_line, prop_line = 0,
          &axis_line = h.axis_line;
  std::string_view line;
  std::vector<std::string_view> f;
  for (int k = 0; k < kMaxHeaderRows && axis_line == 0; ++k) {
    if (!lines.next(&line))
      return field_error(file, lines.line_number() + 1, "header",
                         "the 'Frame,Time (Seconds),X,Y,Z,...' row", "the end of the file");
    if (text::trim(line).empty()) continue;
    text::split_fields_quoted(line, ',', &f);
    const std::string_view label = !f[0].empty() ? f[0] : cell(f, 1);
    const int64_t n = lines.line_number();
    if (text::iequals(f[0], "Frame")) {
      axis_row = f;
      axis_line = n;
    } else if (text::iequals(label, "Type")) {
      type_row = f;
      type_line = n;
    } else if (text::iequals(label, "Name")) {
      name_row = f;
      name_line = n;
    } else if (text::iequals(label, "ID") || text::iequals(label, "Parent")) {
      // Not needed: markers are told apart by name.
    } else if (label.empty()) {
      prop_row = f;
      prop_line = n;
    } else {
      return field_error(file, n, "header row",
                         "Type, Name, ID, Parent, the property row or 'Frame,Time (Seconds),...'",
                         quote_for_message(label));
    }
  }
  if (axis_line == 0)
    return field_error(file, lines.line_number(), "header",
                       "the 'Frame,Time (Seconds),X,Y,Z,...' row within " +
                           std::to_string(kMaxHeaderRows) + " lines",
                       "none");
  if (type_line == 0 || name_line == 0 || prop_line == 0)
    return field_error(
        file, axis_line, "header",
        "Type, Name and property (Position ...) rows before the axis row",
        type_line == 0 ? "no Type row" : (name_line == 0 ? "no Name row" : "no property row"));
  return h;
}

}  // namespace

Expected<MarkerTake> read_motive_csv(const ByteSource& src, const TakeReadOptions& opt,
                                     std::vector<std::string>* warnings) {
  const std::string& file = src.name();
  Expected<std::string> all = text::read_text(src, opt);
  if (!all.ok()) return all.status();
  text::LineReader lines(text::strip_bom(*all));
  std::string_view line;

  // Line 1: key,value pairs.
  if (!lines.next(&line))
    return field_error(file, 1, "Format Version", "'Format Version,...'", "the end of the file");
  std::vector<std::string_view> f;
  text::split_fields_quoted(line, ',', &f);
  if (!text::iequals(f[0], "Format Version"))
    return field_error(file, 1, "Format Version", "'Format Version'", quote_for_message(f[0]));
  std::map<std::string, std::string> info;
  for (size_t i = 0; i + 1 < f.size(); i += 2)
    info.emplace(std::string(f[i]), std::string(f[i + 1]));
  auto info_value = [&](const char* key) -> const std::string* {
    const auto it = info.find(key);
    return it == info.end() ? nullptr : &it->second;
  };

  auto header = read_motive_header(lines, file);
  if (!header.ok()) return header.status();
  const auto& [type_row, name_row, prop_row, axis_row] = header->rows;
  const int64_t type_line = header->type_line, name_line = header->name_line;
  const int64_t axis_line = header->axis_line;
  // The string_views in the header rows point into the file text, which outlives them.

  text::RowLayout layout;
  layout.delim = ',';
  layout.field_count = axis_row.size();
  layout.count_label = "mismatched CSV columns";
  layout.frame_col = 0;
  layout.frame_label = "Frame";
  std::vector<std::string> names;
  std::map<std::string, int> ignored;  // type -> columns
  for (size_t c = 1; c < axis_row.size(); ++c) {
    const std::string_view axis = axis_row[c];
    if (layout.time_col < 0 && text::iequals(axis.substr(0, 4), "Time") &&
        axis.find("Code") == std::string_view::npos) {
      layout.time_col = static_cast<int>(c);
      layout.time_label = std::string(axis);
      continue;
    }
    const std::string_view type = cell(type_row, c);
    const bool is_marker_position =
        text::iequals(type, "Marker") && text::iequals(cell(prop_row, c), "Position");
    if (!is_marker_position) {
      if (!type.empty()) ++ignored[std::string(type)];
      continue;
    }
    const std::string_view name = cell(name_row, c);
    const bool triple = c + 2 < axis_row.size() && text::iequals(axis, "X") &&
                        text::iequals(axis_row[c + 1], "Y") && text::iequals(axis_row[c + 2], "Z");
    bool same = triple;
    for (size_t a = 1; same && a < 3; ++a)
      same = cell(name_row, c + a) == name && text::iequals(cell(type_row, c + a), "Marker") &&
             text::iequals(cell(prop_row, c + a), "Position");
    if (!same)
      return field_error(file, axis_line, "column " + std::to_string(c + 1),
                         "X,Y,Z position columns of marker " + quote_for_message(name),
                         quote_for_message(axis) + " (a partial or misaligned triple)");
    if (name.empty())
      return field_error(file, name_line, "column " + std::to_string(c + 1), "a marker name",
                         "an empty cell");
    names.emplace_back(name);
    for (size_t a = 0; a < 3; ++a) layout.coord_cols.push_back(static_cast<int>(c + a));
    c += 2;
  }
  if (names.empty())
    return field_error(file, type_line, "Type", "at least one Marker column with Position X,Y,Z",
                       "none");

  // Units and rate from line 1.
  const std::string* length_units = info_value("Length Units");
  std::string units, units_source;
  Expected<double> factor = text::unit_factor(opt, length_units ? *length_units : "", file, 1,
                                              "Length Units", &units, &units_source);
  if (!factor.ok()) return factor.status();
  double rate = 0;
  const char* rate_key = info_value("Export Frame Rate")    ? "Export Frame Rate"
                         : info_value("Capture Frame Rate") ? "Capture Frame Rate"
                                                            : nullptr;
  if (rate_key) {
    const std::string& v = *info_value(rate_key);
    if (text::parse_number(v, &rate) != text::NumberKind::kNumber || rate < 0)
      return field_error(file, 1, rate_key, "a finite rate >= 0", quote_for_message(v));
  }
  int64_t total = -1;
  if (const std::string* v = info_value("Total Exported Frames")) {
    if (!text::parse_int(*v, &total) || total < 0)
      return field_error(file, 1, "Total Exported Frames", "an integer >= 0",
                         quote_for_message(*v));
  }

  layout.factor = *factor;
  layout.names = names;
  text::MarkerRows rows;
  RIGCAST_RETURN_IF_ERROR(text::parse_marker_rows(lines, layout, file, &rows));

  MarkerTake take;
  take.names = std::move(names);
  take.rate_hz = opt.rate_hz > 0 ? opt.rate_hz : rate;
  take.first_frame = rows.first_frame;
  take.positions = std::move(rows.positions);
  take.valid = std::move(rows.valid);
  take.metadata["source_format"] = "motive-csv";
  take.metadata["original_units"] = units;
  take.metadata["units_source"] = units_source;
  if (const std::string* v = info_value("Take Name")) take.metadata["take_name"] = *v;
  if (const std::string* v = info_value("Format Version"))
    take.metadata["motive_format_version"] = *v;

  if (warnings) {
    if (!ignored.empty()) {
      std::string list;
      for (const auto& [type, count] : ignored)
        list += (list.empty() ? "" : ", ") + quote_for_message(type) + " x" + std::to_string(count);
      warnings->push_back(file + ": line " + std::to_string(type_line) +
                          ": ignored columns that are not Marker positions: " + list);
    }
    if (total >= 0 && total != take.frame_count())
      warnings->push_back(file + ": Total Exported Frames is " + std::to_string(total) +
                          " but the file has " + std::to_string(take.frame_count()) +
                          " data rows; keeping the rows");
    if (take.rate_hz == 0) warnings->push_back(file + ": frame rate unknown; pass option 'rate'");
    if (rows.frame_gap_line > 0)
      warnings->push_back(file + ": line " + std::to_string(rows.frame_gap_line) +
                          ": Frame does not follow the previous row's; rows are kept in order");
  }
  const int renamed = make_names_unique(take.names);
  if (renamed > 0 && warnings)
    warnings->push_back(file + ": line " + std::to_string(name_line) + ": " +
                        std::to_string(renamed) +
                        " duplicate marker name(s) renamed with a _2, _3 ... suffix");
  return take;
}

}  // namespace rigcast
