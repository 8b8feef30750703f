#include "rigcast/media/svg_chart.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

namespace rigcast {
namespace {

// A colour-blind-safe palette (Okabe-Ito).
const char* kColours[] = {"#0072B2", "#D55E00", "#009E73", "#CC79A7",
                          "#E69F00", "#56B4E9", "#F0E442", "#000000"};

std::string num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.2f", v);
  return buf;
}

std::string tick_label(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", std::abs(v) < 1e-12 ? 0.0 : v);
  return buf;
}

// "Nice" tick step for a range, about `target` ticks.
double nice_step(double range, int target) {
  if (!(range > 0)) return 1;
  const double raw = range / target;
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  const double f = raw / mag;
  return (f < 1.5 ? 1 : f < 3 ? 2 : f < 7 ? 5 : 10) * mag;
}

// The plot area; the legend (kLegendWidth) sits in the right margin, outside it.
constexpr double kLegendWidth = 200;
struct Frame {
  double left = 80, right = 30 + kLegendWidth, top = 50, bottom = 70;
  double w, h;
  Frame(int width, int height, bool note)
      : top(note ? 68 : 50), w(width - left - right), h(height - top - bottom) {}
};

std::string header(int width, int height, const std::string& title, const std::string& note = "") {
  std::string s = "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" + std::to_string(width) +
                  "\" height=\"" + std::to_string(height) + "\" viewBox=\"0 0 " +
                  std::to_string(width) + " " + std::to_string(height) +
                  "\" font-family=\"sans-serif\" font-size=\"13\">\n";
  s += "<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n";
  s += "<text x=\"" + num(width / 2.0) + "\" y=\"28\" text-anchor=\"middle\" font-size=\"16\">" +
       xml_escape(title) + "</text>\n";
  if (!note.empty())
    s += "<text x=\"" + num(width / 2.0) + "\" y=\"48\" text-anchor=\"middle\" font-size=\"12\" " +
         "fill=\"#444\">" + xml_escape(note) + "</text>\n";
  return s;
}

// The x title just below the tick labels (`below`: how far they reach under the plot).
std::string axis_labels(const Frame& fr, int width, double below, const std::string& xl,
                        const std::string& yl) {
  std::string s;
  s += "<text x=\"" + num(fr.left + fr.w / 2) + "\" y=\"" + num(fr.top + fr.h + below + 18) +
       "\" text-anchor=\"middle\">" + xml_escape(xl) + "</text>\n";
  s += "<text transform=\"translate(20," + num(fr.top + fr.h / 2) +
       ") rotate(-90)\" text-anchor=\"middle\">" + xml_escape(yl) + "</text>\n";
  (void)width;
  return s;
}

std::string y_axis(const Frame& fr, double y0, double y1, double& lo, double& hi) {
  const double step = nice_step(y1 - y0, 6);
  lo = std::floor(y0 / step) * step;
  hi = std::ceil(y1 / step) * step;
  if (hi <= lo) hi = lo + step;
  std::string s;
  for (double v = lo; v <= hi + step * 1e-9; v += step) {
    const double py = fr.top + fr.h * (1 - (v - lo) / (hi - lo));
    s += "<line x1=\"" + num(fr.left) + "\" y1=\"" + num(py) + "\" x2=\"" + num(fr.left + fr.w) +
         "\" y2=\"" + num(py) + "\" stroke=\"#ddd\"/>\n";
    s += "<text x=\"" + num(fr.left - 6) + "\" y=\"" + num(py + 4) + "\" text-anchor=\"end\">" +
         tick_label(v) + "</text>\n";
  }
  s += "<line x1=\"" + num(fr.left) + "\" y1=\"" + num(fr.top) + "\" x2=\"" + num(fr.left) +
       "\" y2=\"" + num(fr.top + fr.h) + "\" stroke=\"black\"/>\n";
  s += "<line x1=\"" + num(fr.left) + "\" y1=\"" + num(fr.top + fr.h) + "\" x2=\"" +
       num(fr.left + fr.w) + "\" y2=\"" + num(fr.top + fr.h) + "\" stroke=\"black\"/>\n";
  return s;
}

std::string legend(const Frame& fr, const std::vector<std::string>& names) {
  std::string s;
  const double x = fr.left + fr.w + 24;
  double y = fr.top + 4;
  s += "<rect x=\"" + num(x - 8) + "\" y=\"" + num(y - 6) + "\" width=\"" + num(kLegendWidth - 20) +
       "\" height=\"" + num(18.0 * names.size() + 8) +
       "\" fill=\"white\" fill-opacity=\"0.85\" stroke=\"#999\"/>\n";
  for (size_t i = 0; i < names.size(); ++i, y += 18) {
    const char* c = kColours[i % 8];
    s += "<rect x=\"" + num(x) + "\" y=\"" + num(y) + "\" width=\"14\" height=\"10\" fill=\"" + c +
         "\"/>\n";
    s += "<text x=\"" + num(x + 20) + "\" y=\"" + num(y + 10) + "\">" + xml_escape(names[i]) +
         "</text>\n";
  }
  return s;
}

}  // namespace

std::string xml_escape(const std::string& text) {
  std::string out;
  for (char c : text) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

std::string svg_line_chart(const LineChart& c) {
  Frame fr(c.width, c.height, !c.legend_note.empty());
  auto usable = [&](double x, double y) {
    return std::isfinite(x) && std::isfinite(y) && (!c.log_y || y > 0);
  };
  double x0 = std::numeric_limits<double>::infinity(), x1 = -x0, y0 = c.log_y ? x0 : 0, y1 = -x0;
  for (const auto& s : c.series)
    for (size_t i = 0; i < s.x.size() && i < s.y.size(); ++i) {
      if (!usable(s.x[i], s.y[i])) continue;
      x0 = std::min(x0, s.x[i]), x1 = std::max(x1, s.x[i]);
      y0 = std::min(y0, s.y[i]), y1 = std::max(y1, s.y[i]);
    }
  if (!std::isfinite(x0)) x0 = 0, x1 = 1, y0 = c.log_y ? 0.1 : 0, y1 = 1;
  if (x1 <= x0) x1 = x0 + 1;
  std::string s = header(c.width, c.height, c.title, c.legend_note);
  double lo, hi;
  if (c.log_y) {
    // Whole decades; ticks and grid at 1, 2 and 5 of each.
    // At most 4 decades below the largest value: a curve that falls to rounding noise (an
    // error of 1e-10 once k reaches the data's rank) runs into the floor instead of squashing
    // the rest.
    hi = std::pow(10.0, std::ceil(std::log10(y1)));
    lo = std::max(std::pow(10.0, std::floor(std::log10(y0))), hi * 1e-4);
    if (hi <= lo) hi = lo * 10;
    const bool label_2_5 = hi / lo <= 1e3;
    for (double d = lo; d < hi * 1.0001; d *= 10)
      for (double m : {1.0, 2.0, 5.0}) {
        const double v = d * m;
        if (v > hi * 1.0001) break;
        const double py = fr.top + fr.h * (1 - std::log10(v / lo) / std::log10(hi / lo));
        s += "<line x1=\"" + num(fr.left) + "\" y1=\"" + num(py) + "\" x2=\"" +
             num(fr.left + fr.w) + "\" y2=\"" + num(py) + "\" stroke=\"" +
             (m == 1 ? "#ccc" : "#eee") + "\"/>\n";
        if (m == 1 || label_2_5)
          s += "<text x=\"" + num(fr.left - 6) + "\" y=\"" + num(py + 4) +
               "\" text-anchor=\"end\">" + tick_label(v) + "</text>\n";
      }
    s += "<line x1=\"" + num(fr.left) + "\" y1=\"" + num(fr.top) + "\" x2=\"" + num(fr.left) +
         "\" y2=\"" + num(fr.top + fr.h) + "\" stroke=\"black\"/>\n";
    s += "<line x1=\"" + num(fr.left) + "\" y1=\"" + num(fr.top + fr.h) + "\" x2=\"" +
         num(fr.left + fr.w) + "\" y2=\"" + num(fr.top + fr.h) + "\" stroke=\"black\"/>\n";
  } else {
    s += y_axis(fr, y0, y1, lo, hi);
  }
  auto to_py = [&](double y) {
    const double f =
        c.log_y ? std::log10(std::max(y, lo) / lo) / std::log10(hi / lo) : (y - lo) / (hi - lo);
    return fr.top + fr.h * (1 - f);
  };
  const double xs = nice_step(x1 - x0, 10);
  for (double v = std::ceil(x0 / xs) * xs; v <= x1 + 1e-9; v += xs) {
    const double px = fr.left + fr.w * (v - x0) / (x1 - x0);
    s += "<line x1=\"" + num(px) + "\" y1=\"" + num(fr.top + fr.h) + "\" x2=\"" + num(px) +
         "\" y2=\"" + num(fr.top + fr.h + 5) + "\" stroke=\"black\"/>\n";
    s += "<text x=\"" + num(px) + "\" y=\"" + num(fr.top + fr.h + 20) +
         "\" text-anchor=\"middle\">" + tick_label(v) + "</text>\n";
  }
  std::vector<std::string> names;
  for (size_t k = 0; k < c.series.size(); ++k) {
    const auto& ser = c.series[k];
    names.push_back(ser.name);
    const char* col = kColours[k % 8];
    std::string pts;
    std::string dots;
    for (size_t i = 0; i < ser.x.size() && i < ser.y.size(); ++i) {
      if (!usable(ser.x[i], ser.y[i])) continue;
      const double px = fr.left + fr.w * (ser.x[i] - x0) / (x1 - x0);
      const double py = to_py(ser.y[i]);
      pts += num(px) + "," + num(py) + " ";
      if (c.markers)
        dots += "<circle cx=\"" + num(px) + "\" cy=\"" + num(py) + "\" r=\"2\" fill=\"" + col +
                "\"/>\n";
    }
    // Past the palette, lines repeat its colours dashed, so every series stays distinct.
    const std::string dash = k >= 8 ? "\" stroke-dasharray=\"6,3" : "";
    s += "<polyline fill=\"none\" stroke=\"" + std::string(col) + dash +
         "\" stroke-width=\"1.5\" points=\"" + pts + "\"><title>" + xml_escape(ser.name) +
         "</title></polyline>\n" + dots;
  }
  s += legend(fr, names);
  s += axis_labels(fr, c.width, 20, c.x_label, c.y_label);
  s += "</svg>\n";
  return s;
}

std::string svg_bar_chart(const BarChart& c) {
  Frame fr(c.width, c.height, !c.legend_note.empty());
  // Room under the plot for the category labels (rotated 60 degrees, 11 px text about 6.2 px a
  // character), then the axis title right under them.
  size_t longest = 0;
  for (const auto& cat : c.categories) longest = std::max(longest, cat.size());
  const double below = 8 + 6.2 * static_cast<double>(longest) * std::sin(M_PI / 3) + 8;
  fr.bottom = below + 30;
  fr.h = c.height - fr.top - fr.bottom;
  double y1 = 0;
  for (const auto& row : c.values)
    for (double v : row)
      if (std::isfinite(v)) y1 = std::max(y1, v);
  if (!(y1 > 0)) y1 = 1;
  std::string s = header(c.width, c.height, c.title, c.legend_note);
  double lo, hi;
  s += y_axis(fr, 0, y1, lo, hi);
  const size_t nc = c.categories.size(), ns = std::max<size_t>(1, c.series_names.size());
  const double group = nc ? fr.w / nc : fr.w;
  const double bar = group * 0.8 / ns;
  for (size_t ci = 0; ci < nc; ++ci) {
    const double gx = fr.left + ci * group + group * 0.1;
    for (size_t si = 0; si < c.values.size(); ++si) {
      const double v = ci < c.values[si].size() ? c.values[si][ci] : 0;
      if (!std::isfinite(v)) continue;
      const double bh = fr.h * (v - lo) / (hi - lo);
      s += "<rect x=\"" + num(gx + si * bar) + "\" y=\"" + num(fr.top + fr.h - bh) + "\" width=\"" +
           num(bar) + "\" height=\"" + num(bh) + "\" fill=\"" + kColours[si % 8] + "\"><title>" +
           xml_escape(c.categories[ci]) + " " +
           xml_escape(si < c.series_names.size() ? c.series_names[si] : "") + ": " + tick_label(v) +
           "</title></rect>\n";
    }
    const double tx = gx + group * 0.4, ty = fr.top + fr.h + 8;
    s += "<text transform=\"translate(" + num(tx) + "," + num(ty) +
         ") rotate(60)\" font-size=\"11\">" + xml_escape(c.categories[ci]) + "</text>\n";
  }
  s += legend(fr, c.series_names);
  s += axis_labels(fr, c.width, below, c.x_label, c.y_label);
  s += "</svg>\n";
  return s;
}

}  // namespace rigcast
