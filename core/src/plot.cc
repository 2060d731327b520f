#include "s2d/core/plot.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include <opencv2/imgproc.hpp>

#include "s2d/core/image_io.h"

namespace s2d {
namespace {

// Tab10-like colours, BGR.
const cv::Scalar kColors[] = {{180, 119, 31}, {14, 127, 255}, {44, 160, 44},  {40, 39, 214},
                              {189, 103, 148}, {75, 86, 140}, {194, 119, 227}, {127, 127, 127},
                              {34, 189, 188}, {207, 190, 23}};

// About 5 "nice" tick values covering [lo, hi].
std::vector<double> NiceTicks(double lo, double hi) {
  const double span = hi - lo;
  const double raw = span / 5;
  const double mag = std::pow(10, std::floor(std::log10(raw)));
  double step = mag;
  for (double m : {1.0, 2.0, 2.5, 5.0, 10.0}) {
    step = m * mag;
    if (step >= raw) break;
  }
  std::vector<double> ticks;
  for (double t = std::ceil(lo / step - 1e-9) * step; t <= hi + 1e-9 * span; t += step)
    ticks.push_back(std::abs(t) < 1e-12 * step ? 0 : t);
  return ticks;
}

std::string FormatTick(double v) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%g", v);
  return buf;
}

}  // namespace

cv::Mat DrawPlot(const std::vector<PlotSeries>& series, const PlotOptions& options) {
  cv::Mat img(options.height, options.width, CV_8UC3, cv::Scalar(255, 255, 255));
  const int left = 80, right = 20, top = 40, bottom = 60;
  const cv::Rect area(left, top, options.width - left - right, options.height - top - bottom);
  const auto font = cv::FONT_HERSHEY_SIMPLEX;
  auto tx = [&](double x) { return options.log_x ? std::log10(x) : x; };
  auto usable = [&](double x, double y) {
    return std::isfinite(x) && std::isfinite(y) && (!options.log_x || x > 0);
  };
  double x0 = std::numeric_limits<double>::infinity(), x1 = -x0, y0 = x0, y1 = -x0;
  for (const PlotSeries& s : series) {
    for (size_t i = 0; i < std::min(s.x.size(), s.y.size()); ++i) {
      if (!usable(s.x[i], s.y[i])) continue;
      x0 = std::min(x0, tx(s.x[i]));
      x1 = std::max(x1, tx(s.x[i]));
      y0 = std::min(y0, s.y[i]);
      y1 = std::max(y1, s.y[i]);
    }
  }
  // Title centred over the plot area (the y label sits at the top left).
  int baseline = 0;
  const cv::Size title_size = cv::getTextSize(options.title, font, 0.6, 1, &baseline);
  const int title_x = std::max(left + 90, area.x + (area.width - title_size.width) / 2);
  cv::putText(img, options.title, {title_x, 22}, font, 0.6, {0, 0, 0}, 1, cv::LINE_AA);
  if (!std::isfinite(x0)) {
    cv::putText(img, "(no data)", {area.x + area.width / 2 - 40, area.y + area.height / 2}, font,
                0.6, {0, 0, 0}, 1, cv::LINE_AA);
    return img;
  }
  if (x1 - x0 < 1e-12) { x0 -= 0.5; x1 += 0.5; }
  if (y1 - y0 < 1e-12) { y0 -= 0.5 * std::max(1e-3, std::abs(y0)); y1 += 0.5 * std::max(1e-3, std::abs(y1)); }
  const double ypad = 0.05 * (y1 - y0);
  y0 -= ypad;
  y1 += ypad;
  if (y0 < 0 && y0 + ypad >= 0) y0 = std::min(0.0, y0 + ypad);  // don't dip below 0 for >= 0 data
  auto px = [&](double x) {
    return area.x + static_cast<int>(std::lround((tx(x) - x0) / (x1 - x0) * area.width));
  };
  auto py = [&](double y) {
    return area.y + area.height - static_cast<int>(std::lround((y - y0) / (y1 - y0) * area.height));
  };
  // Grid and ticks.
  for (double t : NiceTicks(y0, y1)) {
    const int y = py(t);
    cv::line(img, {area.x, y}, {area.x + area.width, y}, {230, 230, 230}, 1);
    cv::putText(img, FormatTick(t), {6, y + 5}, font, 0.45, {60, 60, 60}, 1, cv::LINE_AA);
  }
  std::vector<double> xticks;
  if (options.log_x) {
    for (int e = static_cast<int>(std::floor(x0)); e <= static_cast<int>(std::ceil(x1)); ++e)
      if (e >= x0 - 1e-9 && e <= x1 + 1e-9) xticks.push_back(std::pow(10, e));
    for (const PlotSeries& s : series)  // label the data's own x values (e.g. sample counts)
      for (double x : s.x)
        if (usable(x, 0) && xticks.size() < 12 &&
            std::find(xticks.begin(), xticks.end(), x) == xticks.end())
          xticks.push_back(x);
  } else {
    xticks = NiceTicks(x0, x1);
  }
  for (double t : xticks) {
    const int x = px(t);
    cv::line(img, {x, area.y}, {x, area.y + area.height}, {230, 230, 230}, 1);
    const std::string label = FormatTick(t);
    cv::putText(img, label, {x - 4 * static_cast<int>(label.size()), area.y + area.height + 20},
                font, 0.45, {60, 60, 60}, 1, cv::LINE_AA);
  }
  cv::rectangle(img, area, {0, 0, 0}, 1);
  cv::putText(img, options.x_label, {area.x + area.width / 2 - 40, options.height - 12}, font,
              0.5, {0, 0, 0}, 1, cv::LINE_AA);
  cv::putText(img, options.y_label, {6, top - 8}, font, 0.45, {0, 0, 0}, 1, cv::LINE_AA);
  // Series and legend.
  for (size_t k = 0; k < series.size(); ++k) {
    const PlotSeries& s = series[k];
    const cv::Scalar color = kColors[k % 10];
    std::vector<cv::Point> points;
    for (size_t i = 0; i < std::min(s.x.size(), s.y.size()); ++i)
      if (usable(s.x[i], s.y[i])) points.push_back({px(s.x[i]), py(s.y[i])});
    if (points.size() > 1) cv::polylines(img, points, false, color, 2, cv::LINE_AA);
    if (options.markers && points.size() <= 60)
      for (const cv::Point& p : points) cv::circle(img, p, 4, color, cv::FILLED, cv::LINE_AA);
    const int ly = area.y + 18 + 20 * static_cast<int>(k);
    const int lx = area.x + area.width - 220;
    cv::line(img, {lx, ly - 4}, {lx + 24, ly - 4}, color, 3);
    cv::putText(img, s.label, {lx + 30, ly}, font, 0.45, {0, 0, 0}, 1, cv::LINE_AA);
  }
  return img;
}

void WritePlot(const std::string& path, const std::vector<PlotSeries>& series,
               const PlotOptions& options) {
  WriteImage(path, DrawPlot(series, options), /*rgb_order=*/false);
}

}  // namespace s2d
