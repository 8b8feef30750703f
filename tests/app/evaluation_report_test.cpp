#include "rigcast/app/evaluation_report.h"

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <charconv>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include "pca/pca_test_util.h"
#include "test_util.h"

namespace rigcast {
namespace {

namespace fs = std::filesystem;

// A speaker: own mean, 4 strong directions, noise, some missing samples.
Speaker synthetic_speaker(std::mt19937_64& rng, const std::string& name,
                          const std::vector<std::string>& names, int frames, int missing) {
  const int d = 3 * static_cast<int>(names.size());
  const Eigen::VectorXd mean = test::gaussian(rng, d, 1, 30.0);
  const Eigen::MatrixXd mix = test::gaussian(rng, d, 4, 3.0);
  Eigen::MatrixXd pos = (mix * test::gaussian(rng, 4, frames)).colwise() + mean;
  pos += test::gaussian(rng, d, frames, 0.3);
  MarkerTake take = test::take_from(names, pos);
  std::uniform_int_distribution<int> fm(0, frames - 1), mm(0, static_cast<int>(names.size()) - 1);
  for (int i = 0; i < missing; ++i) set_missing(take, mm(rng), fm(rng));
  return {name, {take}};
}

PcaEvaluation make_evaluation(int speakers = 3, std::vector<std::string> names = {}) {
  std::mt19937_64 rng(77);
  if (names.empty()) names = test::marker_names(7, "Lip");
  const char* spk[] = {"dsc", "mpu", "nke"};
  std::vector<Speaker> corpus;
  for (int s = 0; s < speakers; ++s)
    corpus.push_back(synthetic_speaker(rng, spk[s], names, 200 + 40 * s, s == 2 ? 15 : 0));
  EvaluationOptions options;
  options.per_marker_k = 6;
  options.bins = 8;
  auto ev = pca_evaluation(corpus, options);
  EXPECT_TRUE(ev.ok()) << ev.status().message();
  return *ev;
}

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// RFC 4180 rows (quoted fields with doubled quotes), no trailing empty row.
std::vector<std::vector<std::string>> parse_csv(const std::string& text) {
  std::vector<std::vector<std::string>> rows;
  std::vector<std::string> row;
  std::string field;
  bool quoted = false, any = false;
  for (size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    any = true;
    if (quoted) {
      if (c == '"' && i + 1 < text.size() && text[i + 1] == '"') {
        field += '"';
        ++i;
      } else if (c == '"') {
        quoted = false;
      } else {
        field += c;
      }
    } else if (c == '"') {
      quoted = true;
    } else if (c == ',') {
      row.push_back(field);
      field.clear();
    } else if (c == '\n') {
      row.push_back(field);
      rows.push_back(row);
      row.clear();
      field.clear();
      any = false;
    } else {
      field += c;
    }
  }
  if (any) {
    row.push_back(field);
    rows.push_back(row);
  }
  return rows;
}

double parse_double(const std::string& s) {
  double v = std::nan("");
  const auto r = std::from_chars(s.data(), s.data() + s.size(), v);
  EXPECT_TRUE(r.ec == std::errc() && r.ptr == s.data() + s.size()) << "not a number: " << s;
  return v;
}

int parse_int(const std::string& s) { return static_cast<int>(parse_double(s)); }

// A small XML well-formedness check: tags nest and close, attributes are quoted, '&' starts an
// entity, text has no raw '<'.
bool well_formed(const std::string& xml, std::string* why) {
  std::vector<std::string> stack;
  size_t i = 0;
  while (i < xml.size()) {
    const char c = xml[i];
    if (c == '&') {
      const size_t semi = xml.find(';', i);
      const std::string ent = semi == std::string::npos ? "" : xml.substr(i, semi - i + 1);
      if (ent != "&amp;" && ent != "&lt;" && ent != "&gt;" && ent != "&quot;" && ent != "&apos;" &&
          ent.rfind("&#", 0) != 0) {
        *why = "bad entity at " + std::to_string(i);
        return false;
      }
      i = semi + 1;
      continue;
    }
    if (c == '>') {
      *why = "stray '>' at " + std::to_string(i);
      return false;
    }
    if (c != '<') {
      ++i;
      continue;
    }
    // A tag: find its end outside quoted attribute values.
    size_t j = i + 1;
    char quote = 0;
    while (j < xml.size() && (quote || xml[j] != '>')) {
      if (quote && xml[j] == quote)
        quote = 0;
      else if (!quote && (xml[j] == '"' || xml[j] == '\''))
        quote = xml[j];
      else if (!quote && xml[j] == '<') {
        *why = "'<' inside a tag at " + std::to_string(j);
        return false;
      }
      ++j;
    }
    if (j >= xml.size()) {
      *why = "unterminated tag at " + std::to_string(i);
      return false;
    }
    std::string tag = xml.substr(i + 1, j - i - 1);
    i = j + 1;
    if (tag.empty()) {
      *why = "empty tag";
      return false;
    }
    if (tag[0] == '?' || tag[0] == '!') continue;
    if (tag[0] == '/') {
      const std::string name = tag.substr(1);
      if (stack.empty() || stack.back() != name) {
        *why = "closing </" + name + "> does not match <" +
               (stack.empty() ? std::string("(none)") : stack.back()) + ">";
        return false;
      }
      stack.pop_back();
      continue;
    }
    const bool self_closing = tag.back() == '/';
    const std::string name = tag.substr(0, tag.find_first_of(" \t\n/"));
    if (!self_closing) stack.push_back(name);
  }
  if (!stack.empty()) {
    *why = "unclosed <" + stack.back() + ">";
    return false;
  }
  return true;
}

std::vector<std::string> condition_labels(const PcaEvaluation& ev) {
  std::vector<std::string> labels;
  for (const RmseRow& r : ev.rmse)
    if (labels.empty() || labels.back() != r.label) labels.push_back(r.label);
  return labels;
}

// Sets PATH for the lifetime of the object.
class ScopedPath {
 public:
  explicit ScopedPath(const std::string& path) {
    const char* old = std::getenv("PATH");
    had_ = old != nullptr;
    if (old) old_ = old;
    ::setenv("PATH", path.c_str(), 1);
  }
  ~ScopedPath() {
    if (had_)
      ::setenv("PATH", old_.c_str(), 1);
    else
      ::unsetenv("PATH");
  }

 private:
  bool had_ = false;
  std::string old_;
};

void write_script(const fs::path& p, const std::string& body) {
  std::ofstream(p) << "#!/bin/sh\n" << body;
  fs::permissions(p, fs::perms::owner_all | fs::perms::group_read | fs::perms::group_exec);
}

std::vector<std::string> listing(const fs::path& dir) {
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(dir)) names.push_back(e.path().filename().string());
  std::sort(names.begin(), names.end());
  return names;
}

EvaluationReportOptions no_png_options() {
  EvaluationReportOptions opt;
  opt.title = "Test report";
  opt.notes = {"stabilisation residual RMS 0.1 mm", "3 frames excluded"};
  opt.make_png = false;
  return opt;
}

TEST(EvaluationReport, MethodNames) {
  EXPECT_STREQ(evaluation_method_name(1), "self");
  EXPECT_STREQ(evaluation_method_name(2), "all");
  EXPECT_STREQ(evaluation_method_name(3), "heldout");
  EXPECT_STREQ(evaluation_method_name(7), "unknown");
}

TEST(EvaluationReport, CsvsEqualTheEvaluationExactly) {
  const PcaEvaluation ev = make_evaluation();
  const int d = ev.dimension;
  ASSERT_EQ(d, 21);
  test::TempDir tmp;
  const fs::path dir = tmp.path() / "nested" / "report";  // created with parents
  std::vector<std::string> warnings;
  ASSERT_TRUE(write_evaluation_report(ev, no_png_options(), dir.string(), &warnings).ok());
  EXPECT_TRUE(warnings.empty());

  const auto rmse = parse_csv(slurp(dir / "rmse.csv"));
  ASSERT_FALSE(rmse.empty());
  const std::string header = "target,method,svd_speakers,k,rmse_mm\n";
  EXPECT_EQ(slurp(dir / "rmse.csv").substr(0, header.size()), header);
  ASSERT_EQ(rmse.size(), 1u + 9u * d);  // header + conditions x d
  ASSERT_EQ(rmse.size() - 1, ev.rmse.size());
  for (size_t i = 0; i < ev.rmse.size(); ++i) {
    const auto& row = rmse[i + 1];
    const RmseRow& want = ev.rmse[i];
    ASSERT_EQ(row.size(), 5u) << "row " << i;
    EXPECT_EQ(row[0], want.target);
    EXPECT_EQ(row[1], evaluation_method_name(want.method));
    EXPECT_EQ(row[2], want.svd_speakers);
    EXPECT_EQ(parse_int(row[3]), want.k);
    EXPECT_EQ(parse_double(row[4]), want.rmse_mm) << "row " << i << ": " << row[4];  // bit-exact
  }
  EXPECT_EQ(rmse[1][1], "self");
  EXPECT_EQ(rmse[1 + d][1], "all");
  EXPECT_EQ(rmse[1 + 2 * d][1], "heldout");
  EXPECT_EQ(rmse[1 + 2 * d][2], "mpu+nke");  // target dsc, held out

  const auto pm = parse_csv(slurp(dir / "per_marker.csv"));
  ASSERT_FALSE(pm.empty());
  EXPECT_EQ(pm[0], (std::vector<std::string>{"method", "marker", "rmse_mm"}));
  ASSERT_EQ(pm.size(), 1u + 3u * ev.names.size());
  for (size_t i = 0; i < ev.per_marker.size(); ++i) {
    const auto& row = pm[i + 1];
    ASSERT_EQ(row.size(), 3u);
    EXPECT_EQ(row[0], evaluation_method_name(ev.per_marker[i].method));
    EXPECT_EQ(row[1], ev.per_marker[i].marker);
    EXPECT_EQ(parse_double(row[2]), ev.per_marker[i].rmse_mm);
  }

  const auto bins = parse_csv(slurp(dir / "bins.csv"));
  ASSERT_FALSE(bins.empty());
  EXPECT_EQ(bins[0], (std::vector<std::string>{"target", "method", "bin", "k_first", "k_last",
                                               "k_representative"}));
  ASSERT_EQ(bins.size(), 1u + ev.bins.size());
  ASSERT_EQ(ev.bins.size(), 9u * (8 + 1));
  for (size_t i = 0; i < ev.bins.size(); ++i) {
    const auto& row = bins[i + 1];
    const KBinRow& want = ev.bins[i];
    ASSERT_EQ(row.size(), 6u);
    EXPECT_EQ(row[0], want.target);
    EXPECT_EQ(row[1], evaluation_method_name(want.method));
    EXPECT_EQ(parse_int(row[2]), want.bin);
    EXPECT_EQ(parse_int(row[3]), want.range.first);
    EXPECT_EQ(parse_int(row[4]), want.range.last);
    EXPECT_EQ(parse_int(row[5]), want.range.middle);
  }
}

TEST(EvaluationReport, SvgsAreWellFormedAndLabelled) {
  const PcaEvaluation ev = make_evaluation();
  test::TempDir tmp;
  ASSERT_TRUE(write_evaluation_report(ev, no_png_options(), tmp.path().string()).ok());
  const std::string fig3 = slurp(tmp.path() / "fig3_rmse.svg");
  const std::string fig4 = slurp(tmp.path() / "fig4_per_marker.svg");
  for (const std::string* svg : {&fig3, &fig4}) {
    EXPECT_EQ(svg->rfind("<svg", 0), 0u);
    EXPECT_NE(svg->find("</svg>"), std::string::npos);
    std::string why;
    EXPECT_TRUE(well_formed(*svg, &why)) << why;
    EXPECT_NE(svg->find("RMSE (mm"), std::string::npos);
  }
  EXPECT_NE(fig3.find("k (kept dimensions)"), std::string::npos);
  // Fig. 3 on a log axis (the small errors at large k legible) and its labels explained.
  EXPECT_NE(fig3.find("RMSE (mm, log scale)"), std::string::npos);
  EXPECT_NE(fig3.find("labels: target speaker.speakers of the basis"), std::string::npos);
  const auto labels = condition_labels(ev);
  ASSERT_EQ(labels.size(), 9u);
  EXPECT_NE(std::find(labels.begin(), labels.end(), "nke.dsc+mpu"), labels.end());
  for (const std::string& l : labels) EXPECT_NE(fig3.find(">" + l + "<"), std::string::npos) << l;
  EXPECT_NE(fig4.find("at k = 6"), std::string::npos);
  for (const std::string& m : ev.names) EXPECT_NE(fig4.find(">" + m + "<"), std::string::npos);
  for (const char* method : {"self", "all", "held-out"})
    EXPECT_NE(fig4.find(method), std::string::npos) << method;
}

TEST(EvaluationReport, HtmlIsSelfContainedAndComplete) {
  const PcaEvaluation ev = make_evaluation();
  test::TempDir tmp;
  ASSERT_TRUE(write_evaluation_report(ev, no_png_options(), tmp.path().string()).ok());
  const std::string html = slurp(tmp.path() / "report.html");
  EXPECT_EQ(html.rfind("<!DOCTYPE html>", 0), 0u);
  EXPECT_NE(html.find("<title>Test report</title>"), std::string::npos);
  for (const std::string& l : condition_labels(ev))
    EXPECT_NE(html.find(">" + l + "<"), std::string::npos) << l;
  for (const std::string& m : ev.names) EXPECT_NE(html.find(">" + m + "<"), std::string::npos);
  for (const SpeakerFrames& s : ev.speakers) {
    EXPECT_NE(html.find(">" + s.speaker + "<"), std::string::npos);
    EXPECT_NE(html.find(">" + std::to_string(s.frames_used) + "<"), std::string::npos);
  }
  EXPECT_GT(ev.speakers[2].frames_excluded, 0);
  EXPECT_NE(html.find(">" + std::to_string(ev.speakers[2].frames_excluded) + "<"),
            std::string::npos);
  for (const std::string& n : no_png_options().notes) EXPECT_NE(html.find(n), std::string::npos);
  // Both figures inline, no external anything.
  size_t svgs = 0;
  for (size_t at = html.find("<svg"); at != std::string::npos; at = html.find("<svg", at + 1))
    ++svgs;
  EXPECT_EQ(svgs, 2u);
  for (const char* bad :
       {"http:", "https:", "src=", "href=", "url(", "@import", "<link", "<script"})
    EXPECT_EQ(html.find(bad), std::string::npos) << bad;
  // RMSE table columns: the listed k up to d = 21, then d.
  for (int k : {1, 2, 3, 6, 10, 20, 21})
    EXPECT_NE(html.find("<th>k = " + std::to_string(k) + "</th>"), std::string::npos) << k;
  EXPECT_EQ(html.find("<th>k = 33</th>"), std::string::npos);
  // One bins table per target, citation present.
  for (const char* t : {"dsc", "mpu", "nke"})
    EXPECT_NE(html.find("<caption>target speaker " + std::string(t) + "</caption>"),
              std::string::npos);
  EXPECT_NE(html.find("Schabus, Pucher &amp; Hofer"), std::string::npos);
  EXPECT_NE(html.find("AVSP 2013"), std::string::npos);
}

TEST(EvaluationReport, EscapesNamesEverywhere) {
  const PcaEvaluation ev = make_evaluation(2, {"A<b>&\"c\"", "Lip,Up", "Jaw", "Nose"});
  test::TempDir tmp;
  EvaluationReportOptions opt = no_png_options();
  opt.title = "R&D <report>";
  opt.notes = {"a < b & c"};
  ASSERT_TRUE(write_evaluation_report(ev, opt, tmp.path().string()).ok());
  const std::string html = slurp(tmp.path() / "report.html");
  EXPECT_EQ(html.find("A<b>"), std::string::npos);
  EXPECT_NE(html.find("A&lt;b&gt;&amp;&quot;c&quot;"), std::string::npos);
  EXPECT_NE(html.find("<h1>R&amp;D &lt;report&gt;</h1>"), std::string::npos);
  EXPECT_NE(html.find("a &lt; b &amp; c"), std::string::npos);
  for (const char* f : {"fig3_rmse.svg", "fig4_per_marker.svg"}) {
    std::string why;
    EXPECT_TRUE(well_formed(slurp(tmp.path() / f), &why)) << f << ": " << why;
  }
  // Quoted CSV fields read back to the names.
  const auto pm = parse_csv(slurp(tmp.path() / "per_marker.csv"));
  ASSERT_EQ(pm.size(), 1u + 3u * 4u);
  EXPECT_EQ(pm[1][1], "A<b>&\"c\"");
  EXPECT_EQ(pm[2][1], "Lip,Up");
  for (size_t i = 1; i < pm.size(); ++i) EXPECT_EQ(pm[i].size(), 3u);
}

TEST(EvaluationReport, SingleSpeakerHasOnlyMethodOne) {
  const PcaEvaluation ev = make_evaluation(1);
  test::TempDir tmp;
  ASSERT_TRUE(write_evaluation_report(ev, no_png_options(), tmp.path().string()).ok());
  const auto rmse = parse_csv(slurp(tmp.path() / "rmse.csv"));
  ASSERT_EQ(rmse.size(), 1u + static_cast<size_t>(ev.dimension));
  for (size_t i = 1; i < rmse.size(); ++i) EXPECT_EQ(rmse[i][1], "self");
  EXPECT_NE(slurp(tmp.path() / "fig3_rmse.svg").find(">dsc.dsc<"), std::string::npos);
}

TEST(EvaluationReport, DeterministicBytes) {
  const PcaEvaluation ev = make_evaluation();
  test::TempDir a, b;
  ASSERT_TRUE(write_evaluation_report(ev, no_png_options(), a.path().string()).ok());
  ASSERT_TRUE(write_evaluation_report(ev, no_png_options(), b.path().string()).ok());
  const auto files = listing(a.path());
  EXPECT_EQ(files, (std::vector<std::string>{"bins.csv", "fig3_rmse.svg", "fig4_per_marker.svg",
                                             "per_marker.csv", "report.html", "rmse.csv"}));
  EXPECT_EQ(listing(b.path()), files);
  std::map<std::string, std::string> first;
  for (const std::string& f : files) {
    first[f] = slurp(a.path() / f);
    EXPECT_EQ(first[f], slurp(b.path() / f)) << f;
  }
  // Writing again over the same directory gives the same bytes and no leftovers.
  ASSERT_TRUE(write_evaluation_report(ev, no_png_options(), a.path().string()).ok());
  EXPECT_EQ(listing(a.path()), files);
  for (const std::string& f : files) EXPECT_EQ(first[f], slurp(a.path() / f)) << f;
}

TEST(EvaluationReport, UnwritableDirectoryIsAClearError) {
  const PcaEvaluation ev = make_evaluation(2);
  test::TempDir tmp;
  const fs::path file = tmp.path() / "plain_file";
  std::ofstream(file) << "x";
  // A directory below a regular file cannot be created.
  const std::string below = (file / "report").string();
  Status s = write_evaluation_report(ev, no_png_options(), below);
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.code(), StatusCode::kIoError);
  EXPECT_NE(s.message().find(below), std::string::npos) << s.message();
  // The directory is a regular file.
  s = write_evaluation_report(ev, no_png_options(), file.string());
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.code(), StatusCode::kIoError);
  EXPECT_NE(s.message().find(file.string()), std::string::npos) << s.message();
  EXPECT_NE(s.message().find("not a directory"), std::string::npos) << s.message();
  EXPECT_EQ(slurp(file), "x");
  // Empty path.
  EXPECT_FALSE(write_evaluation_report(ev, no_png_options(), "").ok());
  // A read-only directory (permissions do not stop root, so only checked for other users).
  if (::geteuid() != 0) {
    const fs::path ro = tmp.path() / "ro";
    fs::create_directory(ro);
    ::chmod(ro.c_str(), 0555);
    s = write_evaluation_report(ev, no_png_options(), ro.string());
    ::chmod(ro.c_str(), 0755);
    ASSERT_FALSE(s.ok());
    EXPECT_EQ(s.code(), StatusCode::kIoError);
    EXPECT_NE(s.message().find((ro / "rmse.csv").string()), std::string::npos) << s.message();
    EXPECT_TRUE(listing(ro).empty());
  }
}

TEST(EvaluationReport, RejectsIncompleteEvaluation) {
  test::TempDir tmp;
  Status s = write_evaluation_report(PcaEvaluation{}, no_png_options(), tmp.path().string());
  EXPECT_EQ(s.code(), StatusCode::kInvalidInput);
  PcaEvaluation ev = make_evaluation(2);
  ev.rmse.erase(ev.rmse.begin() + 5);  // condition dsc.dsc loses k = 6
  s = write_evaluation_report(ev, no_png_options(), tmp.path().string());
  EXPECT_EQ(s.code(), StatusCode::kInvalidInput);
  EXPECT_NE(s.message().find("dsc.dsc"), std::string::npos) << s.message();
  EXPECT_TRUE(listing(tmp.path()).empty());  // nothing written
}

TEST(EvaluationReport, PngsViaRsvgConvertOnPath) {
  const PcaEvaluation ev = make_evaluation(2);
  test::TempDir tools, out;
  // A stand-in for rsvg-convert: writes its SVG argument's first bytes to the -o file.
  write_script(tools.path() / "rsvg-convert",
               "out=\"\"; svg=\"\"\n"
               "while [ $# -gt 0 ]; do case \"$1\" in -o) out=\"$2\"; shift 2;; -f) shift 2;; "
               "*) svg=\"$1\"; shift;; esac; done\n"
               "printf 'PNG:' > \"$out\"; head -c 4 \"$svg\" >> \"$out\"\n");
  EvaluationReportOptions opt = no_png_options();
  opt.make_png = true;
  std::vector<std::string> warnings;
  {
    ScopedPath path(tools.path().string() + ":/usr/bin:/bin");
    ASSERT_TRUE(write_evaluation_report(ev, opt, out.path().string(), &warnings).ok());
  }
  EXPECT_TRUE(warnings.empty()) << warnings.front();
  EXPECT_EQ(slurp(out.path() / "fig3_rmse.png"), "PNG:<svg");
  EXPECT_EQ(slurp(out.path() / "fig4_per_marker.png"), "PNG:<svg");
  EXPECT_EQ(listing(out.path()).size(), 8u);  // 6 files + 2 PNGs, no temporaries

  // make_png = false: no conversion even when the tool is there.
  test::TempDir out2;
  {
    ScopedPath path(tools.path().string() + ":/usr/bin:/bin");
    ASSERT_TRUE(write_evaluation_report(ev, no_png_options(), out2.path().string()).ok());
  }
  EXPECT_EQ(listing(out2.path()).size(), 6u);
}

// With the real rsvg-convert (librsvg2-bin) installed, the PNGs are real PNGs.
TEST(EvaluationReport, RealRsvgConvertWritesPngs) {
  if (::access("/usr/bin/rsvg-convert", X_OK) != 0) GTEST_SKIP() << "rsvg-convert not installed";
  const PcaEvaluation ev = make_evaluation(2);
  test::TempDir out;
  EvaluationReportOptions opt = no_png_options();
  opt.make_png = true;
  std::vector<std::string> warnings;
  {
    ScopedPath path("/usr/bin:/bin");
    ASSERT_TRUE(write_evaluation_report(ev, opt, out.path().string(), &warnings).ok());
  }
  EXPECT_TRUE(warnings.empty()) << warnings.front();
  for (const char* f : {"fig3_rmse.png", "fig4_per_marker.png"})
    EXPECT_EQ(slurp(out.path() / f).substr(0, 8), "\x89PNG\r\n\x1a\n") << f;
  EXPECT_EQ(listing(out.path()).size(), 8u);
}

TEST(EvaluationReport, FailingPngConversionIsAWarning) {
  const PcaEvaluation ev = make_evaluation(2);
  test::TempDir tools, out;
  write_script(tools.path() / "rsvg-convert", "echo broken >&2\nexit 3\n");
  EvaluationReportOptions opt = no_png_options();
  opt.make_png = true;
  std::vector<std::string> warnings;
  {
    ScopedPath path(tools.path().string() + ":/usr/bin:/bin");
    ASSERT_TRUE(write_evaluation_report(ev, opt, out.path().string(), &warnings).ok());
  }
  ASSERT_EQ(warnings.size(), 2u);
  EXPECT_NE(warnings[0].find("fig3_rmse.png"), std::string::npos) << warnings[0];
  EXPECT_NE(warnings[0].find("status 3"), std::string::npos) << warnings[0];
  EXPECT_EQ(listing(out.path()).size(), 6u);  // no PNG, no temporaries
  // Without the tool on PATH: skipped silently.
  test::TempDir empty_tools, out2;
  warnings.clear();
  {
    ScopedPath path(empty_tools.path().string());
    ASSERT_TRUE(write_evaluation_report(ev, opt, out2.path().string(), &warnings).ok());
  }
  EXPECT_TRUE(warnings.empty());
  EXPECT_EQ(listing(out2.path()).size(), 6u);
}

TEST(EvaluationReport, StabilizationNotes) {
  std::vector<Speaker> speakers(2);
  speakers[0].name = "dsc";
  speakers[0].takes.resize(2);
  speakers[1].name = "mpu";
  speakers[1].takes.resize(1);
  StabilizeSettings settings;
  settings.stable_markers = {"Head1", "Head2", "Nose"};
  std::vector<StabilizeReport> reports(3);
  reports[0].frames = 100;
  reports[0].residual_rms_mm = 0.3;
  reports[0].residual_max_mm = 0.9;
  reports[1].frames = 300;
  reports[1].residual_rms_mm = 0.1;
  reports[1].residual_max_mm = 0.4;
  reports[1].excluded_frames = std::vector<int>(100, 0);  // 200 frames fitted
  reports[2].frames = 50;
  reports[2].residual_rms_mm = 0.25;
  reports[2].residual_max_mm = 0.5;
  const auto lines = stabilization_notes(speakers, settings, reports);
  ASSERT_EQ(lines.size(), 3u);
  EXPECT_NE(lines[0].find("Head1, Head2, Nose"), std::string::npos) << lines[0];
  // sqrt((100 * 0.09 + 200 * 0.01) / 300) = 0.191
  EXPECT_NE(lines[1].find("dsc (2 takes, 400 frames): RMS 0.191 mm, max 0.900 mm; 100 frames"),
            std::string::npos)
      << lines[1];
  EXPECT_NE(lines[2].find("mpu (1 take, 50 frames): RMS 0.250 mm, max 0.500 mm; 0 frames"),
            std::string::npos)
      << lines[2];
  EXPECT_EQ(stabilization_notes(speakers, {}, {}).size(), 1u);
}

}  // namespace
}  // namespace rigcast
