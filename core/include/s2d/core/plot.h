#pragma once
// A small line-plot utility (OpenCV drawing) for training curves and
// accuracy-vs-samples figures, written as PNG.
#include <string>
#include <vector>

#include <opencv2/core.hpp>

namespace s2d {

struct PlotSeries {
  std::string label;
  std::vector<double> x, y;  // same length; non-finite points are skipped
};

struct PlotOptions {
  std::string title;
  std::string x_label, y_label;
  int width = 900;      // px
  int height = 560;     // px
  bool log_x = false;   // log10 x axis (x <= 0 points are skipped)
  bool markers = true;  // dots at points when a series has few of them
};

// Draws the series with axes, ticks, labels and a legend; CV_8UC3 in BGR order.
cv::Mat DrawPlot(const std::vector<PlotSeries>& series, const PlotOptions& options);
// DrawPlot written atomically (format from the extension, e.g. .png).
void WritePlot(const std::string& path, const std::vector<PlotSeries>& series,
               const PlotOptions& options);

}  // namespace s2d
