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

// Legends sit right of the plot, never over it; `legend_note` (optional) is a line under the
// title that says what the legend's labels mean.
struct LineChart {
  std::string title, x_label, y_label, legend_note;
  std::vector<ChartSeries> series;
  bool markers = true;  // draw a dot at every point
  // A logarithmic y axis (decades, with 2 and 5 between; at most 4 decades below the largest
  // value, smaller ones drawn on the floor), for curves that span orders of magnitude; values
  // <= 0 are left out.
  bool log_y = false;
  int width = 900, height = 520;
};

// One bar group per category, one bar per series within it (values[s][c]).
struct BarChart {
  std::string title, x_label, y_label, legend_note;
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
