#include <cmath>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <sstream>

#include "rigcast/app/batch_run.h"
#include "rigcast/core/atomic_file.h"
#include "rigcast/media/svg_chart.h"

namespace rigcast::batch_detail {
namespace fs = std::filesystem;
using nlohmann::json;

std::string format_duration(double s) {
  if (!std::isfinite(s) || s < 0) s = 0;
  const long t = std::lround(s);
  char buf[32];
  if (t >= 3600)
    std::snprintf(buf, sizeof buf, "%ld:%02ld:%02ld", t / 3600, t / 60 % 60, t % 60);
  else
    std::snprintf(buf, sizeof buf, "%ld:%02ld", t / 60, t % 60);
  return buf;
}

namespace {
struct WeightField {
  const char* name;
  double BatchItemReport::*value;
};
constexpr WeightField kWeightFields[] = {
    {"active_per_frame", &BatchItemReport::active_per_frame},
    {"at_bound_per_frame", &BatchItemReport::at_bound_per_frame},
    {"antagonists", &BatchItemReport::antagonists},
    {"compound_share", &BatchItemReport::compound_share}};
}  // namespace

void put_weight_statistics(const BatchItemReport& r, json& j) {
  for (const auto& f : kWeightFields)
    if (std::isfinite(r.*f.value)) j[f.name] = r.*f.value;
}

void get_weight_statistics(const json& j, BatchItemReport& r) {
  for (const auto& f : kWeightFields)
    if (j.contains(f.name) && j[f.name].is_number()) r.*f.value = j[f.name].get<double>();
}

Expected<BatchSummary> write_batch_report(const BatchRun& run) {
  const BatchOptions& o = *run.options;
  const BatchManifest& m = *run.manifest;
  const BatchPlan& plan = *run.plan;
  const int jobs = run.jobs;
  const std::vector<BatchItemReport>& items = run.items;
  // The report: this shard's items in plan order.
  BatchSummary sum;
  for (int oi : run.owned)
    for (int i : plan.outputs[oi].items) sum.items.push_back(items[i]);
  for (const auto& r : sum.items) {
    sum.done += r.status == "done";
    sum.skipped += r.status == "skipped";
    sum.failed += r.status == "failed";
  }
  sum.outputs_written = run.written;
  sum.reference_solves = run.reference_solves;
  sum.seconds = std::chrono::duration<double>(Clock::now() - run.start).count();
  sum.report = run.report;

  json rep = {
      {"manifest", o.manifest}, {"shard", std::to_string(o.shard) + "/" + std::to_string(o.shards)},
      {"jobs", jobs},           {"items_total", sum.items.size()},
      {"done", sum.done},       {"skipped", sum.skipped},
      {"failed", sum.failed},   {"outputs_written", sum.outputs_written},
      {"seconds", sum.seconds}, {"reference_solves", sum.reference_solves},
      {"items", json::array()}};
  std::ostringstream html;
  html << "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>rigcast batch report</title>"
          "<style>body{font-family:sans-serif;margin:2em}table{border-collapse:collapse}"
          "td,th{border:1px solid #ccc;padding:2px 8px;text-align:left}td.n{text-align:right}"
          "tr.failed{background:#fdd}tr.skipped{color:#777}</style></head><body>\n"
       << "<h1>rigcast batch</h1>\n<p>" << xml_escape(o.manifest) << ", shard " << o.shard << "/"
       << o.shards << ", " << jobs << " threads: " << sum.done << " done, " << sum.skipped
       << " skipped (up to date), " << sum.failed << " failed, " << sum.outputs_written
       << " outputs written in " << format_duration(sum.seconds) << ".</p>\n"
       << "<table><tr><th>line</th><th>character</th><th>status</th><th>frames</th>"
          "<th>fit RMSE (mm)</th><th>max error (mm)</th><th>jitter</th><th>pinned / frame</th>"
          "<th>time (s)</th>"
          "<th>output</th><th>error</th>"
       << (o.preview.empty() ? "" : "<th>sheet</th>") << "</tr>\n";
  const fs::path report_dir = fs::absolute(run.report).parent_path();
  for (const auto& r : sum.items) {
    rep["items"].push_back({{"line", r.line},
                            {"character", r.character},
                            {"output", r.output},
                            {"status", r.status},
                            {"error", r.error},
                            {"frames", r.frames},
                            {"fit_rmse_mm", r.fit_rmse_mm},
                            {"max_error_mm", r.max_error_mm},
                            {"jitter", r.jitter},
                            {"seconds", r.seconds}});
    put_weight_statistics(r, rep["items"].back());
    if (r.keys_before > 0)
      rep["items"].back()["keys"] = {{"before", r.keys_before},
                                     {"after", r.keys_after},
                                     {"max_weight_error", r.key_weight_error},
                                     {"max_rotation_error_deg", r.key_degrees_error}};
    if (!o.preview.empty()) rep["items"].back()["preview"] = r.status == "failed" ? "" : r.preview;
    char pinned[32] = "";
    if (std::isfinite(r.at_bound_per_frame))
      std::snprintf(pinned, sizeof pinned, "%.2f", r.at_bound_per_frame);
    char nums[320];
    std::snprintf(nums, sizeof nums,
                  "<td class=n>%d</td><td class=n>%.3f</td><td class=n>%.3f</td>"
                  "<td class=n>%.2e</td><td class=n>%s</td><td class=n>%.3f</td>",
                  r.frames, r.fit_rmse_mm, r.max_error_mm, r.jitter, pinned, r.seconds);
    html << "<tr class=\"" << r.status << "\"><td>" << xml_escape(r.line) << "</td><td>"
         << xml_escape(r.character) << "</td><td>" << r.status << "</td>" << nums << "<td>"
         << xml_escape(fs::path(r.output).lexically_relative(m.folder).string()) << "</td><td>"
         << xml_escape(r.error) << "</td>";
    if (!o.preview.empty()) {
      // A thumbnail linking to the whole sheet; the page stays light with hundreds of items.
      html << "<td>";
      if (r.status != "failed") {
        std::error_code ec;
        const auto rel = fs::relative(fs::absolute(r.preview), report_dir, ec);
        const std::string src = xml_escape(ec ? r.preview : rel.generic_string());
        html << "<a href=\"" << src << "\"><img loading=\"lazy\" width=\"240\" src=\"" << src
             << "\" alt=\"" << xml_escape(r.line + " on " + r.character) << "\"></a>";
      }
      html << "</td>";
    }
    html << "</tr>\n";
  }
  html << "</table>\n</body></html>\n";
  RIGCAST_RETURN_IF_ERROR(write_text_atomic(
      run.report, rep.dump(2, ' ', false, nlohmann::json::error_handler_t::replace) + "\n"));
  const std::string html_path = (fs::path(run.report).replace_extension(".html")).string();
  RIGCAST_RETURN_IF_ERROR(write_text_atomic(html_path, html.str()));

  return sum;
}

}  // namespace rigcast::batch_detail
