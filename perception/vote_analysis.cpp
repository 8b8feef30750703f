#include "rigcast/perception/vote_analysis.h"

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <tuple>

#include "rigcast/core/atomic_file.h"
#include "rigcast/media/svg_chart.h"
#include "rigcast/perception/csv_table.h"

namespace rigcast {
namespace {

namespace fs = std::filesystem;

const char* kBlack = "\u25A0";  // ■
const char* kWhite = "\u25A1";  // □

std::string pct(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.1f", v);
  return buf;
}

std::string sci(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3g", v);
  return buf;
}

}  // namespace

Expected<std::vector<Vote>> parse_votes(std::string_view text, const std::string& source) {
  auto t = parse_csv_table(
      text, source,
      {"subject", "sentence", "target", "method", "bin", "k", "original_side", "answer"});
  if (!t.ok()) return t.status();
  const int cs = t->column("subject"), cn = t->column("sentence"), ct = t->column("target"),
            cm = t->column("method"), cb = t->column("bin"), ck = t->column("k"),
            co = t->column("original_side"), ca = t->column("answer");
  std::vector<Vote> votes;
  for (size_t r = 0; r < t->rows.size(); ++r) {
    const auto& row = t->rows[r];
    Vote v;
    v.subject = row[cs];
    v.target = row[ct];
    v.method = row[cm];
    for (int c : {cs, ct, cm})
      if (row[c].empty()) return InvalidInput(t->where(r) + t->header[c] + ": expected a value");
    auto sentence = csv_int(*t, r, cn);
    auto bin = csv_int(*t, r, cb);
    auto k = csv_int(*t, r, ck);
    for (const auto* e : {&sentence, &bin, &k})
      if (!e->ok()) return e->status();
    if (*sentence < 1 || *bin < 1 || *k < 1)
      return InvalidInput(t->where(r) + "sentence, bin and k: expected >= 1");
    if (*bin > kMaxVoteBins)
      return InvalidInput(t->where(r) + "bin: expected 1.." + std::to_string(kMaxVoteBins) +
                          ", found " + std::to_string(*bin));
    v.sentence = *sentence;
    v.bin = *bin;
    v.k = *k;
    const std::string& side = row[co];
    if (side != "left" && side != "right")
      return InvalidInput(t->where(r) + "original_side: expected left or right, found '" +
                          side.substr(0, 40) + "'");
    v.original_left = side == "left";
    const std::string& a = row[ca];
    if (a != "same" && a != "different")
      return InvalidInput(t->where(r) + "answer: expected same or different, found '" +
                          a.substr(0, 40) + "'");
    v.different = a == "different";
    if (const int src = t->column("source"); src >= 0) v.simulated = row[src] == "simulated";
    votes.push_back(std::move(v));
  }
  if (votes.empty()) return InvalidInput(source + ": expected at least one vote after the header");
  return votes;
}

Expected<std::vector<Vote>> read_votes(const std::string& path) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) return IoError(path + ": cannot open for reading");
  std::string text;
  char buf[65536];
  size_t got;
  while ((got = std::fread(buf, 1, sizeof buf, f)) > 0) text.append(buf, got);
  const bool bad = std::ferror(f) != 0;
  std::fclose(f);
  if (bad) return IoError(path + ": read error");
  return parse_votes(text, path);
}

std::string votes_csv(const std::vector<Vote>& votes) {
  const bool source =
      std::any_of(votes.begin(), votes.end(), [](const Vote& v) { return v.simulated; });
  std::string s = "subject,sentence,target,method,bin,k,original_side,answer";
  s += source ? ",source\n" : "\n";
  for (const Vote& v : votes) {
    s += v.subject + "," + std::to_string(v.sentence) + "," + v.target + "," + v.method + "," +
         std::to_string(v.bin) + "," + std::to_string(v.k) + "," +
         (v.original_left ? "left" : "right") + "," + (v.different ? "different" : "same");
    s += source ? (v.simulated ? ",simulated\n" : ",viewer\n") : "\n";
  }
  return s;
}

Expected<VoteAnalysis> vote_analysis(const std::vector<Vote>& votes, const VoteAnalysisOptions& o,
                                     const PerceptionPlan* plan) {
  if (votes.empty()) return InvalidInput("perception analyze: no votes");
  if (!(o.alpha > 0 && o.alpha < 1))
    return InvalidInput("option 'alpha': expected a number in (0, 1)");
  VoteAnalysis a;
  a.votes = static_cast<int>(votes.size());
  a.simulated_votes = static_cast<int>(
      std::count_if(votes.begin(), votes.end(), [](const Vote& v) { return v.simulated; }));
  a.alpha = o.alpha;
  a.test = o.test;
  for (const Vote& v : votes) a.bins = std::max(a.bins, v.bin);
  if (plan && a.bins > plan->bins)
    return InvalidInput("votes name bin " + std::to_string(a.bins) + " but the plan has " +
                        std::to_string(plan->bins) + " bins");
  if (plan) a.bins = plan->bins;
  if (a.bins > kMaxVoteBins)
    return InvalidInput("the plan has " + std::to_string(a.bins) + " bins, expected 1.." +
                        std::to_string(kMaxVoteBins));
  const int nb = a.bins;
  std::vector<std::string> methods;
  for (const Vote& v : votes)
    if (std::find(methods.begin(), methods.end(), v.method) == methods.end())
      methods.push_back(v.method);
  a.per_bin.resize(nb);
  for (int b = 0; b < nb; ++b) a.per_bin[b].bin = b + 1;
  std::map<std::pair<int, std::string>, BinVotes> by_method;
  // cell (target, method, sentence) -> bin -> "different" count
  std::map<std::tuple<std::string, std::string, int>, std::map<int, int>> cells;
  std::vector<int> max_k_shown(nb + 1, 0);
  for (const Vote& v : votes) {
    BinVotes& pb = a.per_bin[v.bin - 1];
    ++pb.votes;
    pb.different += v.different;
    BinVotes& bm = by_method[{v.bin, v.method}];
    bm.bin = v.bin;
    bm.method = v.method;
    ++bm.votes;
    bm.different += v.different;
    cells[{v.target, v.method, v.sentence}][v.bin] += v.different;
    max_k_shown[v.bin] = std::max(max_k_shown[v.bin], v.k);
  }
  auto percent = [](BinVotes& b) {
    b.percent_different = b.votes ? 100.0 * b.different / b.votes : 0.0;
  };
  for (auto& b : a.per_bin) percent(b);
  for (int b = 1; b <= nb; ++b)
    for (const auto& m : methods) {
      auto it = by_method.find({b, m});
      BinVotes bv = it != by_method.end() ? it->second : BinVotes{b, m, 0, 0, 0};
      percent(bv);
      a.per_bin_method.push_back(bv);
    }
  const int npairs = nb * (nb - 1) / 2;
  a.alpha_bonferroni = npairs > 0 ? o.alpha / npairs : o.alpha;
  WilcoxonPmfCache pmf_cache;  // exact null distributions, one per n (n repeats across pairs)
  for (int i = 1; i <= nb; ++i)
    for (int j = i + 1; j <= nb; ++j) {
      std::vector<double> x, y;
      for (const auto& [cell, bins] : cells) {
        auto bi = bins.find(i), bj = bins.find(j);
        if (bi == bins.end() || bj == bins.end()) continue;
        x.push_back(bi->second);
        y.push_back(bj->second);
      }
      BinPair p;
      p.bin_a = i;
      p.bin_b = j;
      p.n = static_cast<int>(x.size());
      bool any_nonzero = false;
      for (size_t t = 0; t < x.size(); ++t) any_nonzero |= x[t] != y[t];
      if (any_nonzero || (o.test.zero_method == ZeroMethod::kZsplit && !x.empty())) {
        auto w = wilcoxon(x, y, o.test, &pmf_cache);
        if (!w.ok()) return w.status();
        p.statistic = w->statistic;
        p.p_value = w->p_value;
      }
      p.significant = p.p_value < o.alpha;
      p.significant_bonferroni = p.p_value < a.alpha_bonferroni;
      a.pairs.push_back(p);
    }
  // The smallest b with no significant pair inside b..B.
  int b = nb;
  while (b > 1) {
    bool clean = true;
    for (const BinPair& p : a.pairs)
      if (p.bin_a >= b - 1 && p.significant) clean = false;
    if (!clean) break;
    --b;
  }
  a.choice.bin = b;
  if (b == 1) {
    a.choice.k = 1;
    a.choice.k_source = plan ? "plan" : "votes";
    a.choice.reason = "no two bins differ significantly (alpha " + sci(o.alpha) +
                      ", uncorrected): the smallest k, 1";
  } else {
    int kmax = 0;
    if (plan) {
      for (const auto& c : plan->conditions) kmax = std::max(kmax, c.bins[b - 2].last);
      a.choice.k_source = "plan";
    } else {
      kmax = max_k_shown[b - 1];
      a.choice.k_source = "votes";
    }
    a.choice.k = kmax + 1;
    const BinPair* witness = nullptr;
    for (const BinPair& p : a.pairs)
      if (p.bin_a == b - 1 && p.significant && (!witness || p.p_value < witness->p_value))
        witness = &p;
    a.choice.reason = "bins " + std::to_string(b) + ".." + std::to_string(nb) +
                      " show no significant difference between any two of them (alpha " +
                      sci(o.alpha) + ", uncorrected), while bin " + std::to_string(b - 1) +
                      " differs from bin " + std::to_string(witness ? witness->bin_b : 0) +
                      " (p = " + sci(witness ? witness->p_value : 1.0) + "); k = 1 + " +
                      std::to_string(kmax) + ", the largest k " +
                      (plan ? "any condition has in bin " : "shown in bin ") +
                      std::to_string(b - 1);
  }
  return a;
}

std::string table2_text(const VoteAnalysis& a) {
  std::vector<std::vector<std::string>> m(a.bins, std::vector<std::string>(a.bins, " "));
  for (int i = 0; i < a.bins; ++i) m[i][i] = "\u00B7";
  for (const BinPair& p : a.pairs) {
    const char* s = p.significant_bonferroni ? kBlack : p.significant ? kWhite : " ";
    m[p.bin_a - 1][p.bin_b - 1] = m[p.bin_b - 1][p.bin_a - 1] = s;
  }
  char buf[16];
  std::string t = "bin";
  for (int j = 1; j <= a.bins; ++j) {
    std::snprintf(buf, sizeof buf, " %2d", j);
    t += buf;
  }
  t += "\n";
  for (int i = 1; i <= a.bins; ++i) {
    std::snprintf(buf, sizeof buf, "%3d", i);
    t += buf;
    for (int j = 1; j <= a.bins; ++j) t += "  " + m[i - 1][j - 1];
    t += "\n";
  }
  t += std::string(kBlack) + " significant after Bonferroni (p < " + sci(a.alpha_bonferroni) +
       "), " + kWhite + " significant only without (p < " + sci(a.alpha) + ")\n";
  return t;
}

namespace {

std::string fig5_svg(const VoteAnalysis& a) {
  BarChart top, bottom;
  top.title = "Fig. 5 (top): \"different\" votes per bin";
  bottom.title = "Fig. 5 (bottom): \"different\" votes per bin and method";
  for (BarChart* c : {&top, &bottom}) {
    c->x_label = "bin";
    c->y_label = "different votes (%)";
    for (int b = 1; b <= a.bins; ++b) c->categories.push_back(std::to_string(b));
  }
  top.series_names = {"all votes"};
  bottom.legend_note =
      "methods: self = a basis from the target alone, all = from all speakers, heldout = from "
      "all but the target";
  top.values.emplace_back();
  for (const auto& b : a.per_bin) top.values[0].push_back(b.percent_different);
  for (const auto& bm : a.per_bin_method) {
    auto it = std::find(bottom.series_names.begin(), bottom.series_names.end(), bm.method);
    size_t s = it - bottom.series_names.begin();
    if (it == bottom.series_names.end()) {
      bottom.series_names.push_back(bm.method);
      bottom.values.emplace_back();
    }
    bottom.values[s].push_back(bm.percent_different);
  }
  const int w = top.width, h = top.height;
  // Two charts stacked in one SVG (nested <svg> elements are plain SVG 1.1).
  std::string s = "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" + std::to_string(w) +
                  "\" height=\"" + std::to_string(2 * h) + "\" viewBox=\"0 0 " + std::to_string(w) +
                  " " + std::to_string(2 * h) + "\">\n";
  std::string t = svg_bar_chart(top), b = svg_bar_chart(bottom);
  s += "<svg x=\"0\" y=\"0\"" + t.substr(4);
  s += "<svg x=\"0\" y=\"" + std::to_string(h) + "\"" + b.substr(4);
  s += "</svg>\n";
  return s;
}

std::string bin_rows_csv(const std::vector<BinVotes>& rows, bool method) {
  std::string s = method ? "bin,method,votes,different,percent_different\n"
                         : "bin,votes,different,percent_different\n";
  for (const auto& b : rows)
    s += std::to_string(b.bin) + "," + (method ? b.method + "," : "") + std::to_string(b.votes) +
         "," + std::to_string(b.different) + "," + shortest_number(b.percent_different) + "\n";
  return s;
}

std::string pairs_csv(const VoteAnalysis& a) {
  std::string s = "bin_a,bin_b,n,statistic,p_value,significant,significant_bonferroni\n";
  for (const auto& p : a.pairs)
    s += std::to_string(p.bin_a) + "," + std::to_string(p.bin_b) + "," + std::to_string(p.n) + "," +
         shortest_number(p.statistic) + "," + shortest_number(p.p_value) + "," +
         (p.significant ? "true" : "false") + "," + (p.significant_bonferroni ? "true" : "false") +
         "\n";
  return s;
}

std::string chosen_json(const VoteAnalysis& a) {
  nlohmann::ordered_json j;
  j["bin"] = a.choice.bin;
  j["k"] = a.choice.k;
  j["k_source"] = a.choice.k_source;
  j["reason"] = a.choice.reason;
  j["bins"] = a.bins;
  j["votes"] = a.votes;
  j["alpha"] = a.alpha;
  j["alpha_bonferroni"] = a.alpha_bonferroni;
  j["zero_method"] = zero_method_name(a.test.zero_method);
  j["correction"] = a.test.correction;
  j["mode"] = wilcoxon_mode_name(a.test.mode);
  int sig = 0, sigb = 0;
  for (const auto& p : a.pairs) {
    sig += p.significant;
    sigb += p.significant_bonferroni;
  }
  j["pairs"] = a.pairs.size();
  j["significant_pairs"] = sig;
  j["significant_pairs_bonferroni"] = sigb;
  return j.dump(2, ' ', false, nlohmann::json::error_handler_t::replace) + "\n";
}

std::string report_html(const VoteAnalysis& a, const std::string& fig5, const std::string& source) {
  std::string h =
      "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
      "<title>Perceptual test: votes and choice of k</title>\n<style>\n"
      "body{font-family:sans-serif;max-width:1180px;margin:1.5em auto;padding:0 1em;color:#222;"
      "line-height:1.4}\ntable{border-collapse:collapse;margin:0.6em 0 1.2em}\n"
      "th,td{border:1px solid #bbb;padding:0.2em 0.6em;text-align:right}\n"
      "th{background:#f0f0f0}\ntable.t2 td{text-align:center;padding:0.1em 0.35em}\n"
      "svg{max-width:100%;height:auto;display:block;margin:0.5em 0}\n</style>\n</head>\n<body>\n"
      "<h1>Perceptual test: votes and choice of k</h1>\n";
  if (a.simulated_votes > 0)
    h += "<p style=\"background:#fff3cd;border:1px solid #e0c060;padding:0.5em\"><b>" +
         std::string(a.simulated_votes == a.votes ? "These votes are simulated"
                                                  : "Some of these votes are simulated") +
         "</b>: " + std::to_string(a.simulated_votes) + " of the " + std::to_string(a.votes) +
         " were made by <code>rigcast perception simulate</code> (viewers modelled as noticing "
         "a difference more often the larger the reconstruction error), not given by people "
         "who watched the videos. The analysis below shows the method at work; its numbers "
         "and the chosen k are not a finding about perception.</p>\n";
  h += "<p>" + std::to_string(a.votes) + " votes from " + xml_escape(source) + ", " +
       std::to_string(a.bins) + " bins. Paired Wilcoxon signed-rank tests (zero method " +
       zero_method_name(a.test.zero_method) + ", mode " + wilcoxon_mode_name(a.test.mode) +
       (a.test.correction ? ", continuity correction" : "") + ") between the bins' numbers of " +
       "&ldquo;different&rdquo; votes per condition and sentence; alpha " + sci(a.alpha) +
       ", Bonferroni " + sci(a.alpha_bonferroni) + " over " + std::to_string(a.pairs.size()) +
       " pairs.</p>\n";
  h += "<h2>Chosen k = " + std::to_string(a.choice.k) + "</h2>\n<p>" + xml_escape(a.choice.reason) +
       ".</p>\n";
  h += "<h2>Fig. 5: votes per bin</h2>\n" + fig5;
  h += "<table>\n<tr><th>bin</th><th>votes</th><th>different</th><th>% different</th></tr>\n";
  for (const auto& b : a.per_bin)
    h += "<tr><td>" + std::to_string(b.bin) + "</td><td>" + std::to_string(b.votes) + "</td><td>" +
         std::to_string(b.different) + "</td><td>" + pct(b.percent_different) + "</td></tr>\n";
  h += "</table>\n<h2>Table 2: significant differences between bins</h2>\n"
       "<table class=\"t2\">\n<tr><th></th>";
  for (int j = 1; j <= a.bins; ++j) h += "<th>" + std::to_string(j) + "</th>";
  h += "</tr>\n";
  std::vector<std::vector<std::string>> m(a.bins, std::vector<std::string>(a.bins, ""));
  for (const BinPair& p : a.pairs) {
    const char* s = p.significant_bonferroni ? kBlack : p.significant ? kWhite : "";
    m[p.bin_a - 1][p.bin_b - 1] = m[p.bin_b - 1][p.bin_a - 1] = s;
  }
  for (int i = 1; i <= a.bins; ++i) {
    h += "<tr><th>" + std::to_string(i) + "</th>";
    for (int j = 1; j <= a.bins; ++j)
      h += "<td>" + (i == j ? std::string("&middot;") : m[i - 1][j - 1]) + "</td>";
    h += "</tr>\n";
  }
  h += "</table>\n<p>" + std::string(kBlack) + " significant after Bonferroni correction, " +
       kWhite + " significant only without. All p-values are in bin_pairs.csv.</p>\n";
  h += "</body>\n</html>\n";
  return h;
}

}  // namespace

Status write_vote_report(const VoteAnalysis& a, const std::string& dir, const std::string& source) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) return IoError(dir + ": cannot create directory: " + ec.message());
  const fs::path root(dir);
  const std::string fig5 = fig5_svg(a);
  RIGCAST_RETURN_IF_ERROR(write_text_atomic(root / "per_bin.csv", bin_rows_csv(a.per_bin, false)));
  RIGCAST_RETURN_IF_ERROR(
      write_text_atomic(root / "per_bin_method.csv", bin_rows_csv(a.per_bin_method, true)));
  RIGCAST_RETURN_IF_ERROR(write_text_atomic(root / "bin_pairs.csv", pairs_csv(a)));
  RIGCAST_RETURN_IF_ERROR(write_text_atomic(root / "table2.txt", table2_text(a)));
  RIGCAST_RETURN_IF_ERROR(write_text_atomic(root / "fig5_votes.svg", fig5));
  RIGCAST_RETURN_IF_ERROR(write_text_atomic(root / "chosen_k.json", chosen_json(a)));
  return write_text_atomic(root / "report.html", report_html(a, fig5, source));
}

}  // namespace rigcast
