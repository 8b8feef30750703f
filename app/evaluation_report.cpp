#include "rigcast/app/evaluation_report.h"

#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <map>
#include <set>

#include "rigcast/core/atomic_file.h"
#include "rigcast/core/subprocess.h"
#include "rigcast/media/svg_chart.h"

namespace rigcast {
namespace {

namespace fs = std::filesystem;

// One condition (target, method) with its RMSE for k = 1..d, gathered from PcaEvaluation::rmse.
struct Condition {
  std::string target, svd_speakers, label;
  int method = 0;
  std::vector<double> rmse;          // k = 1..d
  std::vector<const KBinRow*> bins;  // 1..B + 1
};

// Per-marker errors of one method, in the order of PcaEvaluation::names.
struct MethodMarkers {
  int method = 0;
  int k = 0;
  int targets = 0;
  std::vector<double> rmse;
};

struct Tables {
  std::vector<Condition> conditions;
  std::vector<MethodMarkers> methods;
  std::vector<std::string> targets;  // in input order
};

std::string shortest(double v) {
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}

std::string fixed(double v, int decimals = 3) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
  return buf;
}

// RFC 4180: quoted only when needed.
std::string csv_field(const std::string& s) {
  if (s.find_first_of(",\"\r\n") == std::string::npos) return s;
  std::string out = "\"";
  for (char c : s) {
    if (c == '"') out += '"';
    out += c;
  }
  return out + "\"";
}

const char* method_title(int method) {
  switch (method) {
    case 1:
      return "method 1 (self)";
    case 2:
      return "method 2 (all)";
    case 3:
      return "method 3 (held-out)";
    default:
      return "method ?";
  }
}

Expected<Tables> gather(const PcaEvaluation& ev) {
  const int d = ev.dimension;
  if (d < 1 || static_cast<size_t>(d) != 3 * ev.names.size())
    return InvalidInput("evaluation report: dimension " + std::to_string(d) + " does not match " +
                        std::to_string(ev.names.size()) + " markers (expected d = 3M >= 3)");
  if (ev.rmse.empty()) return InvalidInput("evaluation report: the evaluation has no RMSE rows");
  Tables t;
  std::map<std::string, size_t> by_label;
  for (const RmseRow& row : ev.rmse) {
    if (t.conditions.empty() || t.conditions.back().label != row.label) {
      if (by_label.count(row.label))
        return InvalidInput("evaluation report: RMSE rows of condition '" + row.label +
                            "' are not contiguous");
      by_label[row.label] = t.conditions.size();
      Condition c;
      c.target = row.target;
      c.svd_speakers = row.svd_speakers;
      c.label = row.label;
      c.method = row.method;
      t.conditions.push_back(std::move(c));
      if (std::find(t.targets.begin(), t.targets.end(), row.target) == t.targets.end())
        t.targets.push_back(row.target);
    }
    Condition& c = t.conditions.back();
    if (row.k != static_cast<int>(c.rmse.size()) + 1 || row.k > d)
      return InvalidInput("evaluation report: condition '" + row.label +
                          "': expected k = " + std::to_string(c.rmse.size() + 1) +
                          ", found k = " + std::to_string(row.k));
    c.rmse.push_back(row.rmse_mm);
  }
  for (const Condition& c : t.conditions)
    if (static_cast<int>(c.rmse.size()) != d)
      return InvalidInput("evaluation report: condition '" + c.label + "' has RMSE for k = 1.." +
                          std::to_string(c.rmse.size()) + ", expected 1.." + std::to_string(d));
  for (const KBinRow& b : ev.bins) {
    auto it = by_label.find(b.label);
    if (it == by_label.end())
      return InvalidInput("evaluation report: bin of unknown condition '" + b.label + "'");
    t.conditions[it->second].bins.push_back(&b);
  }
  for (const MarkerRmseRow& row : ev.per_marker) {
    if (t.methods.empty() || t.methods.back().method != row.method) {
      MethodMarkers m;
      m.method = row.method;
      m.k = row.k;
      m.targets = row.targets;
      t.methods.push_back(std::move(m));
    }
    MethodMarkers& m = t.methods.back();
    const size_t i = m.rmse.size();
    if (i >= ev.names.size() || ev.names[i] != row.marker || row.k != m.k)
      return InvalidInput("evaluation report: per-marker rows of method " +
                          std::to_string(row.method) + ": expected marker '" +
                          (i < ev.names.size() ? ev.names[i] : std::string("(none)")) +
                          "' at k = " + std::to_string(m.k) + ", found '" + row.marker +
                          "' at k = " + std::to_string(row.k));
    m.rmse.push_back(row.rmse_mm);
  }
  if (t.methods.empty())
    return InvalidInput("evaluation report: the evaluation has no per-marker rows");
  for (const MethodMarkers& m : t.methods)
    if (m.rmse.size() != ev.names.size())
      return InvalidInput("evaluation report: method " + std::to_string(m.method) + " has " +
                          std::to_string(m.rmse.size()) + " per-marker rows, expected " +
                          std::to_string(ev.names.size()));
  return t;
}

std::string rmse_csv(const PcaEvaluation& ev) {
  std::string s = "target,method,svd_speakers,k,rmse_mm\n";
  for (const RmseRow& r : ev.rmse)
    s += csv_field(r.target) + "," + evaluation_method_name(r.method) + "," +
         csv_field(r.svd_speakers) + "," + std::to_string(r.k) + "," + shortest(r.rmse_mm) + "\n";
  return s;
}

std::string per_marker_csv(const PcaEvaluation& ev) {
  std::string s = "method,marker,rmse_mm\n";
  for (const MarkerRmseRow& r : ev.per_marker)
    s += std::string(evaluation_method_name(r.method)) + "," + csv_field(r.marker) + "," +
         shortest(r.rmse_mm) + "\n";
  return s;
}

std::string bins_csv(const PcaEvaluation& ev) {
  std::string s = "target,method,bin,k_first,k_last,k_representative\n";
  for (const KBinRow& b : ev.bins)
    s += csv_field(b.target) + "," + evaluation_method_name(b.method) + "," +
         std::to_string(b.bin) + "," + std::to_string(b.range.first) + "," +
         std::to_string(b.range.last) + "," + std::to_string(b.range.middle) + "\n";
  return s;
}

std::string fig3_svg(const Tables& t) {
  LineChart chart;
  chart.title = "Fig. 3: PCA reconstruction error (RMSE) for the " +
                std::to_string(t.conditions.size()) + " conditions and varying k";
  chart.x_label = "k (kept dimensions)";
  chart.y_label = "RMSE (mm, log scale)";
  chart.markers = true;
  // The small errors at large k are what the choice of k rests on: a log axis shows them.
  chart.log_y = true;
  chart.legend_note =
      "labels: target speaker.speakers of the basis (cheeks.cheeks+eyebrows: target cheeks, a "
      "basis from both)";
  for (const Condition& c : t.conditions) {
    ChartSeries s;
    s.name = c.label;
    for (size_t k = 1; k <= c.rmse.size(); ++k) {
      s.x.push_back(static_cast<double>(k));
      s.y.push_back(c.rmse[k - 1]);
    }
    chart.series.push_back(std::move(s));
  }
  return svg_line_chart(chart);
}

std::string fig4_title(const Tables& t) {
  const MethodMarkers& m = t.methods.front();
  return "Fig. 4: RMSE per marker and SVD method, averaged across " + std::to_string(m.targets) +
         " target speaker" + (m.targets == 1 ? "" : "s") +
         " and 3D coordinates, at k = " + std::to_string(m.k);
}

std::string fig4_svg(const PcaEvaluation& ev, const Tables& t) {
  BarChart chart;
  chart.title = fig4_title(t);
  chart.x_label = "marker";
  chart.y_label = "RMSE (mm)";
  chart.categories = ev.names;
  for (const MethodMarkers& m : t.methods) {
    chart.series_names.push_back(method_title(m.method));
    chart.values.push_back(m.rmse);
  }
  return svg_bar_chart(chart);
}

// The SVG as an HTML5 inline element: the namespace declaration is implied there (and leaving
// it out keeps the page free of any URL).
std::string inline_svg(std::string svg) {
  const std::string ns = " xmlns=\"http://www.w3.org/2000/svg\"";
  const size_t at = svg.find(ns);
  if (at != std::string::npos) svg.erase(at, ns.size());
  return svg;
}

std::string k_range(int first, int last) {
  return first == last ? std::to_string(first)
                       : std::to_string(first) + "\xE2\x80\x93" + std::to_string(last);  // en dash
}

std::string report_html(const PcaEvaluation& ev, const EvaluationReportOptions& opt,
                        const Tables& t, const std::string& fig3, const std::string& fig4) {
  const int d = ev.dimension;
  std::string h;
  h += "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n";
  h += "<title>" + xml_escape(opt.title) + "</title>\n";
  h += "<style>\n"
       "body{font-family:sans-serif;max-width:1180px;margin:1.5em auto;padding:0 1em;"
       "color:#222;line-height:1.4}\n"
       "table{border-collapse:collapse;margin:0.6em 0 1.2em}\n"
       "th,td{border:1px solid #bbb;padding:0.2em 0.6em;text-align:right}\n"
       "th{background:#f0f0f0}\n"
       "td.l,th.l{text-align:left}\n"
       "svg{max-width:100%;height:auto;display:block;margin:0.5em 0}\n"
       ".bins{display:inline-block;vertical-align:top;margin-right:1.5em}\n"
       "</style>\n</head>\n<body>\n";
  h += "<h1>" + xml_escape(opt.title) + "</h1>\n";

  // Inputs.
  h += "<h2>Inputs</h2>\n<p>" + std::to_string(ev.speakers.size()) + " speaker" +
       (ev.speakers.size() == 1 ? "" : "s") + ", " + std::to_string(ev.names.size()) +
       " markers (d = " + std::to_string(d) + " coordinates), " +
       std::to_string(t.conditions.size()) + " conditions.</p>\n";
  h += "<table>\n<tr><th class=\"l\">speaker</th><th>frames used</th>"
       "<th>frames excluded (a marker missing)</th></tr>\n";
  for (const SpeakerFrames& s : ev.speakers)
    h += "<tr><td class=\"l\">" + xml_escape(s.speaker) + "</td><td>" +
         std::to_string(s.frames_used) + "</td><td>" + std::to_string(s.frames_excluded) +
         "</td></tr>\n";
  h += "</table>\n<p>Markers: ";
  for (size_t m = 0; m < ev.names.size(); ++m) h += (m ? ", " : "") + xml_escape(ev.names[m]);
  h += ".</p>\n";
  if (!opt.notes.empty()) {
    h += "<ul>\n";
    for (const std::string& n : opt.notes) h += "<li>" + xml_escape(n) + "</li>\n";
    h += "</ul>\n";
  }

  // Figures.
  h += "<h2>Reconstruction error versus k</h2>\n" + inline_svg(fig3);
  h += "<h2>Reconstruction error per marker</h2>\n" + inline_svg(fig4);

  // RMSE at a few k.
  std::vector<int> ks;
  for (int k : {1, 2, 3, 6, 10, 20, 33})
    if (k <= d) ks.push_back(k);
  if (ks.empty() || ks.back() != d) ks.push_back(d);
  h += "<h2>RMSE (mm) at selected k</h2>\n<table>\n<tr><th class=\"l\">condition</th>"
       "<th class=\"l\">method</th>";
  for (int k : ks) h += "<th>k = " + std::to_string(k) + "</th>";
  h += "</tr>\n";
  for (const Condition& c : t.conditions) {
    h += "<tr><td class=\"l\">" + xml_escape(c.label) + "</td><td class=\"l\">" +
         method_title(c.method) + "</td>";
    for (int k : ks) h += "<td>" + fixed(c.rmse[k - 1]) + "</td>";
    h += "</tr>\n";
  }
  h += "</table>\n";

  // Per marker.
  h += "<h2>RMSE (mm) per marker at k = " + std::to_string(t.methods.front().k) +
       "</h2>\n<table>\n<tr><th class=\"l\">marker</th>";
  for (const MethodMarkers& m : t.methods)
    h += "<th>" + std::string(method_title(m.method)) + "<br>mean of " + std::to_string(m.targets) +
         " target" + (m.targets == 1 ? "" : "s") + "</th>";
  h += "</tr>\n";
  for (size_t i = 0; i < ev.names.size(); ++i) {
    h += "<tr><td class=\"l\">" + xml_escape(ev.names[i]) + "</td>";
    for (const MethodMarkers& m : t.methods) h += "<td>" + fixed(m.rmse[i]) + "</td>";
    h += "</tr>\n";
  }
  h += "</table>\n";

  // Bins, one table per target speaker, one column per condition (like Table 1).
  h += "<h2>Partitioning of k into bins of equal error</h2>\n";
  for (const std::string& target : t.targets) {
    std::vector<const Condition*> cs;
    size_t rows = 0;
    for (const Condition& c : t.conditions)
      if (c.target == target) {
        cs.push_back(&c);
        rows = std::max(rows, c.bins.size());
      }
    h += "<div class=\"bins\"><table>\n<caption>target speaker " + xml_escape(target) +
         "</caption>\n<tr><th>bin</th>";
    for (const Condition* c : cs)
      h += "<th>" + std::string(method_title(c->method)) + "<br>" + xml_escape(c->label) + "</th>";
    h += "</tr>\n";
    for (size_t b = 0; b < rows; ++b) {
      h += "<tr><td>" + std::to_string(b + 1) + "</td>";
      for (const Condition* c : cs) {
        if (b >= c->bins.size()) {
          h += "<td></td>";
          continue;
        }
        const KBin& r = c->bins[b]->range;
        h += "<td>" + k_range(r.first, r.last) + " (" + std::to_string(r.middle) + ")</td>";
      }
      h += "</tr>\n";
    }
    h += "</table></div>\n";
  }
  h += "<p>Each cell gives the bin's values of k and, in parentheses, its representative (the "
       "middle value).</p>\n";

  // How to read this.
  h += "<h2>How to read this</h2>\n<p>";
  h += xml_escape(
      "This page repeats the objective evaluation of Schabus, Pucher & Hofer, \"Objective and "
      "Subjective Feature Evaluation for Speaker-Adaptive Visual Speech Synthesis\" (AVSP 2013, "
      "section 4.1). Each target speaker's frames M are projected onto the first k principal "
      "directions U_k of a basis and reconstructed with the target's own mean; the RMSE is "
      "taken over all d x n elements of the error E = M - M_rec. The basis is built from the "
      "target alone (method 1, self), from all speakers (method 2, all) or from all speakers "
      "but the target (method 3, held-out, the speaker-adaptive case). Conditions are labelled "
      "as in the paper's Fig. 3: the target before the period, the speakers of the basis after "
      "it (nke.dsc+mpu is target nke with a basis from dsc and mpu). In the paper, 6 of 99 "
      "dimensions gave an RMSE below 1 mm in all nine conditions, and held-out bases were "
      "consistently worse than the others. The per-marker figure (the paper's Fig. 4) averages "
      "each marker's error over its three coordinates and the targets; mouth, lip and jaw "
      "markers usually dominate. The bins (the paper's Table 1) split k = 1..d into ranges of "
      "about equal total error, plus a last bin {d}; their middle values are the k worth "
      "comparing perceptually. All numbers are in rmse.csv, per_marker.csv and bins.csv beside "
      "this page, at full precision.");
  h += "</p>\n</body>\n</html>\n";
  return h;
}

Status write_text(const fs::path& path, const std::string& text) {
  Status s = write_text_atomic(path.string(), text);
  if (!s.ok()) return Status(s.code(), "evaluation report: " + s.message());
  return s;
}

// rsvg-convert's full path when an executable of that name is on PATH, empty otherwise.
std::string find_rsvg_convert() {
  const char* path = std::getenv("PATH");
  if (!path) return {};
  const std::string p(path);
  size_t begin = 0;
  while (begin <= p.size()) {
    size_t end = p.find(':', begin);
    if (end == std::string::npos) end = p.size();
    const std::string dir = end > begin ? p.substr(begin, end - begin) : ".";
    const std::string exe = dir + "/rsvg-convert";
    struct stat st {};
    if (::stat(exe.c_str(), &st) == 0 && S_ISREG(st.st_mode) && ::access(exe.c_str(), X_OK) == 0)
      return exe;
    begin = end + 1;
  }
  return {};
}

// Runs `exe` -f png -o <temp> <svg>, its output discarded, then renames the temp file to
// `png`. Returns an empty string on success, else what went wrong.
std::string convert_to_png(const std::string& exe, const fs::path& svg, const fs::path& png) {
  std::string tmpl = png.string() + ".tmp.XXXXXX";
  std::vector<char> name(tmpl.begin(), tmpl.end());
  name.push_back('\0');
  const int fd = ::mkstemp(name.data());
  if (fd < 0) return "cannot create a temporary file: " + std::string(std::strerror(errno));
  ::close(fd);
  const std::string tmp(name.data());
  const std::string svg_path = svg.string();
  SpawnOptions so;
  so.search_path = false;
  auto child = spawn({exe, "-f", "png", "-o", tmp, svg_path}, so);
  std::string error;
  if (!child.ok()) {
    error = "cannot run " + exe + ": " + child.status().message();
  } else {
    const int status = wait_status(child->pid);
    if (status < 0)
      error = "waiting for " + exe + " failed: " + std::strerror(errno);
    else if (WIFSIGNALED(status))
      error = exe + " was killed by signal " + std::to_string(WTERMSIG(status));
    else if (!WIFEXITED(status) || WEXITSTATUS(status) != 0)
      error = exe + " exited with status " + std::to_string(WEXITSTATUS(status));
  }
  struct stat st {};
  if (error.empty() && (::stat(tmp.c_str(), &st) != 0 || st.st_size == 0))
    error = exe + " wrote no PNG";
  if (error.empty()) {
    const mode_t mask = ::umask(0);
    ::umask(mask);
    ::chmod(tmp.c_str(), 0666 & ~mask);
    if (std::rename(tmp.c_str(), png.string().c_str()) != 0)
      error = "cannot rename the temporary file into place: " + std::string(std::strerror(errno));
  }
  if (!error.empty()) ::unlink(tmp.c_str());
  return error;
}

}  // namespace

const char* evaluation_method_name(int method) {
  switch (method) {
    case 1:
      return "self";
    case 2:
      return "all";
    case 3:
      return "heldout";
    default:
      return "unknown";
  }
}

Status write_evaluation_report(const PcaEvaluation& ev, const EvaluationReportOptions& opt,
                               const std::string& dir, std::vector<std::string>* warnings) {
  auto tables = gather(ev);
  if (!tables.ok()) return tables.status();
  if (dir.empty()) return InvalidInput("evaluation report: no output directory given");
  const fs::path root(dir);
  std::error_code ec;
  if (fs::exists(root, ec) && !fs::is_directory(root, ec))
    return IoError(dir +
                   ": cannot write the evaluation report here: exists and is not a "
                   "directory");
  fs::create_directories(root, ec);
  if (ec) return IoError(dir + ": cannot create the evaluation report directory: " + ec.message());

  const std::string fig3 = fig3_svg(*tables);
  const std::string fig4 = fig4_svg(ev, *tables);
  RIGCAST_RETURN_IF_ERROR(write_text(root / "rmse.csv", rmse_csv(ev)));
  RIGCAST_RETURN_IF_ERROR(write_text(root / "per_marker.csv", per_marker_csv(ev)));
  RIGCAST_RETURN_IF_ERROR(write_text(root / "bins.csv", bins_csv(ev)));
  RIGCAST_RETURN_IF_ERROR(write_text(root / "fig3_rmse.svg", fig3));
  RIGCAST_RETURN_IF_ERROR(write_text(root / "fig4_per_marker.svg", fig4));
  if (opt.make_png) {
    const std::string exe = find_rsvg_convert();
    if (!exe.empty()) {
      for (const char* stem : {"fig3_rmse", "fig4_per_marker"}) {
        const fs::path svg = root / (std::string(stem) + ".svg");
        const fs::path png = root / (std::string(stem) + ".png");
        const std::string err = convert_to_png(exe, svg, png);
        if (!err.empty() && warnings)
          warnings->push_back(png.string() + ": PNG not written: " + err);
      }
    }
  }
  // Last, so a report.html on disk means the whole report is there.
  return write_text(root / "report.html", report_html(ev, opt, *tables, fig3, fig4));
}

std::vector<std::string> stabilization_notes(const std::vector<Speaker>& speakers,
                                             const StabilizeSettings& settings,
                                             const std::vector<StabilizeReport>& reports) {
  std::vector<std::string> out;
  if (settings.stable_markers.empty()) {
    out.push_back("Stabilisation: none (no stable markers given); head motion is left in.");
    return out;
  }
  std::string line = "Stabilisation: every frame rigidly fitted onto the reference shape of " +
                     std::to_string(settings.stable_markers.size()) + " stable markers (";
  for (size_t i = 0; i < settings.stable_markers.size(); ++i)
    line += (i ? ", " : "") + settings.stable_markers[i];
  out.push_back(line + ").");
  size_t takes = 0;
  for (const Speaker& s : speakers) takes += s.takes.size();
  if (takes != reports.size()) {
    out.push_back("Stabilisation: " + std::to_string(reports.size()) + " reports for " +
                  std::to_string(takes) + " takes; residuals not shown per speaker.");
    return out;
  }
  size_t at = 0;
  for (const Speaker& s : speakers) {
    double weighted = 0, max_mm = 0;
    int64_t frames = 0, excluded = 0, fitted = 0;
    for (size_t i = 0; i < s.takes.size(); ++i, ++at) {
      const StabilizeReport& r = reports[at];
      const int64_t ex = static_cast<int64_t>(r.excluded_frames.size());
      frames += r.frames;
      excluded += ex;
      fitted += r.frames - ex;
      weighted += static_cast<double>(r.frames - ex) * r.residual_rms_mm * r.residual_rms_mm;
      max_mm = std::max(max_mm, r.residual_max_mm);
    }
    std::string l = "Stabilisation residuals, " + s.name + " (" + std::to_string(s.takes.size()) +
                    (s.takes.size() == 1 ? " take, " : " takes, ") + std::to_string(frames) +
                    " frames): ";
    if (fitted > 0)
      l += "RMS " + fixed(std::sqrt(weighted / static_cast<double>(fitted))) + " mm, max " +
           fixed(max_mm) + " mm";
    else
      l += "no frame could be fitted";
    l += "; " + std::to_string(excluded) + (excluded == 1 ? " frame" : " frames") +
         " excluded (fewer than 3 valid stable markers).";
    out.push_back(l);
  }
  return out;
}

}  // namespace rigcast
