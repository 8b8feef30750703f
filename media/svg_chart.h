// Small, dependency-free SVG charts for rigcast's reports (the paper's Fig. 3, 4 and 5):
// labelled axes with ticks, a legend, deterministic output (same data, same bytes).
#pragma once

#include <string>
#include <vector>

namespace rigcast {

struct ChartSeries {
  std::string name;
  std::vector<double> x;  // same length as y
  std::vector<double> y;
};

struct LineChart {
  std::string title, x_label, y_label;
  std::vector<ChartSeries> series;
  bool markers = true;  // draw a dot at every point
  int width = 900, height = 520;
};

// One bar group per category, one bar per series within it (values[s][c]).
struct BarChart {
  std::string title, x_label, y_label;
  std::vector<std::string> categories;
  std::vector<std::string> series_names;
  std::vector<std::vector<double>> values;
  int width = 1100, height = 520;
};

std::string svg_line_chart(const LineChart& chart);
std::string svg_bar_chart(const BarChart& chart);

// Escapes &, <, >, " for XML/HTML text.
std::string xml_escape(const std::string& text);

}  // namespace rigcast
