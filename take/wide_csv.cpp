#include "rigcast/take/wide_csv.h"

#include <algorithm>
#include <cmath>
#include <string_view>

#include "rigcast/take/text_lines.h"

namespace rigcast {

using text::field_error;
using text::quote_for_message;

namespace {

// Rates estimated from printed times carry rounding noise; 7 significant digits keep 59.94 and
// 120 exact while dropping it.
double round_rate(double r) {
  if (!(r > 0) || !std::isfinite(r)) return 0;
  const double s = std::pow(10.0, 6 - std::floor(std::log10(r)));
  return std::round(r * s) / s;
}

}  // namespace

Expected<MarkerTake> read_wide_csv(const ByteSource& src, const TakeReadOptions& opt,
                                   std::vector<std::string>* warnings) {
  const std::string& file = src.name();
  Expected<std::string> all = text::read_text(src, opt);
  if (!all.ok()) return all.status();
  text::LineReader lines(text::strip_bom(*all));
  std::string_view header;
  if (!lines.next(&header))
    return field_error(file, 1, "header", "frame,time,<marker>_x,<marker>_y,<marker>_z,...",
                       "the end of the file");
  const auto commas = std::count(header.begin(), header.end(), ',');
  const auto semis = std::count(header.begin(), header.end(), ';');
  const char delim = semis > commas ? ';' : ',';
  std::vector<std::string_view> h;
  text::split_fields_quoted(header, delim, &h);

  text::RowLayout layout;
  layout.delim = delim;
  layout.field_count = h.size();
  layout.count_label = "mismatched CSV columns";
  std::vector<std::string> names;
  std::vector<std::string> ignored;
  for (size_t c = 0; c < h.size(); ++c) {
    if (layout.frame_col < 0 && (text::iequals(h[c], "frame") || text::iequals(h[c], "frame#"))) {
      layout.frame_col = static_cast<int>(c);
      layout.frame_label = std::string(h[c]);
      continue;
    }
    if (layout.time_col < 0 && text::iequals(h[c], "time")) {
      layout.time_col = static_cast<int>(c);
      layout.time_label = std::string(h[c]);
      continue;
    }
    if (c + 2 < h.size() && text::iends_with(h[c], "_x") && text::iends_with(h[c + 1], "_y") &&
        text::iends_with(h[c + 2], "_z")) {
      const std::string_view name = h[c].substr(0, h[c].size() - 2);
      if (h[c + 1].substr(0, h[c + 1].size() - 2) == name &&
          h[c + 2].substr(0, h[c + 2].size() - 2) == name) {
        if (text::trim(name).empty())
          return field_error(file, lines.line_number(), "column " + std::to_string(c + 1),
                             "a marker name before _x", quote_for_message(h[c]));
        names.emplace_back(name);
        for (size_t a = 0; a < 3; ++a) layout.coord_cols.push_back(static_cast<int>(c + a));
        c += 2;
        continue;
      }
    }
    ignored.emplace_back(h[c].empty() ? "(unnamed)" : std::string(h[c]));
  }
  if (names.empty())
    return field_error(file, 1, "header", "<marker>_x,<marker>_y,<marker>_z columns",
                       "none in " + quote_for_message(header));

  std::string units, units_source;
  Expected<double> factor = text::unit_factor(opt, "", file, 0, "units", &units, &units_source);
  if (!factor.ok()) return factor.status();
  layout.factor = *factor;
  layout.names = names;
  text::MarkerRows rows;
  RIGCAST_RETURN_IF_ERROR(text::parse_marker_rows(lines, layout, file, &rows));

  MarkerTake take;
  take.names = std::move(names);
  take.first_frame = layout.frame_col >= 0 ? rows.first_frame : 1;
  take.positions = std::move(rows.positions);
  take.valid = std::move(rows.valid);
  take.metadata["source_format"] = "csv";
  take.metadata["original_units"] = units;
  take.metadata["units_source"] = units_source;
  const int n = take.frame_count();
  if (opt.rate_hz > 0) {
    take.rate_hz = opt.rate_hz;
  } else if (layout.time_col >= 0 && n >= 2 && rows.last_time > rows.first_time) {
    take.rate_hz = round_rate((n - 1) / (rows.last_time - rows.first_time));
  }
  if (warnings) {
    if (!ignored.empty()) {
      std::string list;
      for (size_t i = 0; i < ignored.size() && i < 10; ++i)
        list += (i ? ", " : "") + quote_for_message(ignored[i]);
      if (ignored.size() > 10) list += " and " + std::to_string(ignored.size() - 10) + " more";
      warnings->push_back(file + ": ignored " + std::to_string(ignored.size()) +
                          " column(s) that are not <marker>_x,_y,_z triples: " + list);
    }
    if (take.rate_hz == 0) warnings->push_back(file + ": frame rate unknown; pass option 'rate'");
    if (rows.frame_gap_line > 0)
      warnings->push_back(file + ": line " + std::to_string(rows.frame_gap_line) + ": " +
                          layout.frame_label +
                          " does not follow the previous row's; rows are kept in order");
  }
  const int renamed = make_names_unique(take.names);
  if (renamed > 0 && warnings)
    warnings->push_back(file + ": line 1: " + std::to_string(renamed) +
                        " duplicate marker name(s) renamed with a _2, _3 ... suffix");
  return take;
}

Status write_wide_csv(const MarkerTake& take, std::FILE* f) {
  RIGCAST_RETURN_IF_ERROR(take.Validate());
  for (const std::string& name : take.names)
    if (name.find_first_of(",;\"\r\n") != std::string::npos)
      return InvalidInput("CSV: marker name " + quote_for_message(name) +
                          ": expected no ',', ';', '\"' or line breaks");
  std::string out;
  out.reserve(1 << 20);
  out += "frame,time";
  for (const std::string& name : take.names) out += "," + name + "_x," + name + "_y," + name + "_z";
  out += '\n';
  return text::write_rows(take, ',', "CSV", out, f);
}

}  // namespace rigcast
