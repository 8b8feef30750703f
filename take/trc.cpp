#include "rigcast/take/trc.h"

#include <cmath>
#include <string_view>

#include "rigcast/take/text_lines.h"

namespace rigcast {

using text::field_error;
using text::quote_for_message;

namespace {

constexpr const char* kEof = "the end of the file";

// Index of the last non-empty field + 1 (writers pad header rows with tabs).
size_t used_fields(const std::vector<std::string_view>& fields) {
  size_t n = fields.size();
  while (n > 0 && text::trim(fields[n - 1]).empty()) --n;
  return n;
}

}  // namespace

Expected<MarkerTake> read_trc(const ByteSource& src, const TakeReadOptions& opt,
                              std::vector<std::string>* warnings) {
  const std::string& file = src.name();
  Expected<std::string> all = text::read_text(src, opt);
  if (!all.ok()) return all.status();
  const std::string_view content = *all;
  text::LineReader lines(content);
  std::string_view line;
  std::vector<std::string_view> f;

  // Line 1: PathFileType 4 (X/Y/Z) <name>
  if (!lines.next(&line)) return field_error(file, 1, "PathFileType", "'PathFileType 4'", kEof);
  text::split_fields(line, '\t', &f);
  if (!text::iequals(text::trim(f[0]), "PathFileType"))
    return field_error(file, 1, "PathFileType", "'PathFileType'", quote_for_message(f[0]));
  if (f.size() < 2 || text::trim(f[1]) != "4")
    return field_error(file, 1, "PathFileType", "4",
                       f.size() < 2 ? "nothing" : quote_for_message(f[1]));
  const std::string take_name = f.size() >= 4 ? std::string(text::trim(f[3])) : std::string();

  // Lines 2 and 3: keys and values.
  std::vector<std::string_view> keys, values;
  if (!lines.next(&line)) return field_error(file, 2, "header keys", "DataRate ... Units", kEof);
  text::split_fields(line, '\t', &keys);
  if (!lines.next(&line)) return field_error(file, 3, "header values", "numbers", kEof);
  text::split_fields(line, '\t', &values);
  auto value_of = [&](std::string_view key, std::string_view* v) -> Status {
    for (size_t i = 0; i < keys.size(); ++i) {
      if (!text::iequals(text::trim(keys[i]), key)) continue;
      if (i >= values.size())
        return field_error(file, 3, key, "a value under the key on line 2", "nothing");
      *v = text::trim(values[i]);
      return Status::Ok();
    }
    return field_error(file, 2, key, "the key " + std::string(key), "no such key");
  };
  std::string_view v;
  RIGCAST_RETURN_IF_ERROR(value_of("DataRate", &v));
  double data_rate = 0;
  if (text::parse_number(v, &data_rate) != text::NumberKind::kNumber || data_rate < 0)
    return field_error(file, 3, "DataRate", "a finite rate >= 0", quote_for_message(v));
  RIGCAST_RETURN_IF_ERROR(value_of("NumFrames", &v));
  int64_t num_frames = 0;
  if (!text::parse_int(v, &num_frames) || num_frames < 0)
    return field_error(file, 3, "NumFrames", "an integer >= 0", quote_for_message(v));
  RIGCAST_RETURN_IF_ERROR(value_of("NumMarkers", &v));
  int64_t num_markers = 0;
  if (!text::parse_int(v, &num_markers) || num_markers < 0)
    return field_error(file, 3, "NumMarkers", "an integer >= 0", quote_for_message(v));
  RIGCAST_RETURN_IF_ERROR(value_of("Units", &v));
  std::string units, units_source;
  Expected<double> factor = text::unit_factor(opt, v, file, 3, "Units", &units, &units_source);
  if (!factor.ok()) return factor.status();

  // Line 4: Frame# Time M1 <empty> <empty> M2 ... The names row bounds M, not NumMarkers.
  if (!lines.next(&line)) return field_error(file, 4, "Frame#", "the marker names row", kEof);
  text::split_fields(line, '\t', &f);
  if (!text::iequals(text::trim(f[0]), "Frame#"))
    return field_error(file, 4, "Frame#", "'Frame#'", quote_for_message(f[0]));
  const size_t used = used_fields(f);
  const size_t m = used > 2 ? (used - 2 + 2) / 3 : 0;
  std::vector<std::string> names;
  names.reserve(m);
  for (size_t k = 0; k < m; ++k) {
    const size_t c = 2 + 3 * k;
    const std::string_view name = text::trim(f[c]);
    if (name.empty())
      return field_error(
          file, 4,
          "marker " + std::to_string(k + 1) + " name (column " + std::to_string(c + 1) + ")",
          "a name", "an empty field");
    for (size_t j = c + 1; j < c + 3 && j < used; ++j)
      if (!text::trim(f[j]).empty())
        return field_error(file, 4, "column " + std::to_string(j + 1),
                           "an empty field after marker name " + quote_for_message(name),
                           quote_for_message(f[j]));
    names.emplace_back(name);
  }
  if (m == 0) return field_error(file, 4, "marker names", "at least one name", "none");
  if (static_cast<uint64_t>(num_markers) != m)
    return field_error(file, 3, "NumMarkers", std::to_string(m) + " (the names on line 4)",
                       std::to_string(num_markers));

  // Line 5: <empty> <empty> X1 Y1 Z1 ...
  if (!lines.next(&line)) return field_error(file, 5, "coordinate labels", "X1 Y1 Z1 ...", kEof);
  text::split_fields(line, '\t', &f);
  if (used_fields(f) != 2 + 3 * m)
    return field_error(file, 5, "coordinate labels",
                       std::to_string(3 * m) + " labels after two empty fields (" +
                           std::to_string(m) + " markers)",
                       std::to_string(used_fields(f) > 2 ? used_fields(f) - 2 : 0));

  text::RowLayout layout;
  layout.delim = '\t';
  layout.field_count = 2 + 3 * m;
  layout.allow_trailing_empty = true;
  layout.frame_col = 0;
  layout.time_col = 1;
  layout.frame_label = "Frame#";
  layout.time_label = "Time";
  layout.count_label = "data row";
  layout.count_expected = std::to_string(2 + 3 * m) + " fields (Frame#, Time and 3 x " +
                          std::to_string(m) + " coordinates)";
  layout.coord_cols.resize(3 * m);
  for (size_t k = 0; k < 3 * m; ++k) layout.coord_cols[k] = static_cast<int>(2 + k);
  layout.names = names;
  layout.factor = *factor;
  text::MarkerRows rows;
  RIGCAST_RETURN_IF_ERROR(text::parse_marker_rows(lines, layout, file, &rows));

  MarkerTake take;
  take.names = std::move(names);
  take.rate_hz = opt.rate_hz > 0 ? opt.rate_hz : data_rate;
  take.first_frame = rows.first_frame;
  take.positions = std::move(rows.positions);
  take.valid = std::move(rows.valid);
  take.metadata["source_format"] = "trc";
  take.metadata["original_units"] = units;
  take.metadata["units_source"] = units_source;
  if (!take_name.empty()) take.metadata["take_name"] = take_name;

  if (warnings) {
    if (num_frames != take.frame_count())
      warnings->push_back(file + ": NumFrames is " + std::to_string(num_frames) +
                          " but the file has " + std::to_string(take.frame_count()) +
                          " data rows; keeping the rows");
    if (rows.frame_gap_line > 0)
      warnings->push_back(file + ": line " + std::to_string(rows.frame_gap_line) +
                          ": Frame# does not follow the previous row's; rows are kept in order");
    if (data_rate == 0 && opt.rate_hz <= 0)
      warnings->push_back(file + ": DataRate is 0; frame rate unknown; pass option 'rate'");
  }
  const int renamed = make_names_unique(take.names);
  if (renamed > 0 && warnings)
    warnings->push_back(file + ": line 4: " + std::to_string(renamed) +
                        " duplicate marker name(s) renamed with a _2, _3 ... suffix");
  return take;
}

Status write_trc(const MarkerTake& take, std::FILE* f) {
  RIGCAST_RETURN_IF_ERROR(take.Validate());
  for (const std::string& name : take.names)
    if (name.find_first_of("\t\r\n") != std::string::npos)
      return InvalidInput("TRC: marker name " + quote_for_message(name) +
                          ": expected no tabs or line breaks");
  const auto it = take.metadata.find("take_name");
  std::string name = it != take.metadata.end() ? it->second : "rigcast";
  for (char& c : name)
    if (c == '\t' || c == '\r' || c == '\n') c = ' ';

  const int m = take.marker_count();
  const int n = take.frame_count();
  std::string rate;
  text::append_number(take.rate_hz, &rate);
  std::string out;
  out.reserve(1 << 20);
  out += "PathFileType\t4\t(X/Y/Z)\t" + name + "\n";
  out +=
      "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\t"
      "OrigNumFrames\n";
  out += rate + "\t" + rate + "\t" + std::to_string(n) + "\t" + std::to_string(m) + "\tmm\t" +
         rate + "\t" + std::to_string(take.first_frame) + "\t" + std::to_string(n) + "\n";
  out += "Frame#\tTime";
  for (int i = 0; i < m; ++i) out += "\t" + take.names[i] + "\t\t";
  out += "\n\t";
  for (int i = 1; i <= m; ++i) {
    const std::string k = std::to_string(i);
    out += "\tX" + k + "\tY" + k + "\tZ" + k;
  }
  out += "\n\n";

  return text::write_rows(take, '\t', "TRC", out, f);
}

}  // namespace rigcast
