// The top-view picture (the only OpenCV user in guidance): floor plan, objects, the wearer, the
// 12 sectors within range and the suggested way.
#include <algorithm>
#include <cmath>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <png.h>

#include "hida/core/error.hpp"
#include "hida/core/files.hpp"
#include "hida/core/labels.hpp"
#include "hida/guidance/guidance.hpp"
#include "guidance/geometry.hpp"

namespace hida::guidance {

namespace {

constexpr int kMaxImagePx = 1600;

cv::Scalar class_colour(int c) {
  // Distinct, readable hues on white; stable per class.
  static const cv::Scalar kPalette[] = {
      {60, 60, 200}, {40, 160, 40},  {200, 120, 30}, {160, 40, 160}, {30, 150, 200},
      {120, 80, 40}, {200, 60, 120}, {80, 160, 160}, {60, 100, 220}, {140, 140, 40}};
  return c < 0 ? cv::Scalar(90, 90, 90) : kPalette[c % 10];
}

}  // namespace

void write_top_view(const std::string& png_path, const SceneModel& scene, const WearerPose& pose,
                    const ObstacleReport* obstacles, const FindReport* found) {
  const OccupancyGrid& g = scene.grid;
  if (g.width <= 0 || g.height <= 0)
    fail("guidance: cannot draw an empty scene to %s", png_path.c_str());
  const int px = std::max(1, std::min(5, kMaxImagePx / std::max(g.width, g.height)));  // per cell
  cv::Mat img(g.height * px, g.width * px, CV_8UC3, cv::Scalar(200, 200, 200));
  auto to_px = [&](const Eigen::Vector2d& floor_xy) {
    const Eigen::Vector2d c = (floor_xy - g.origin) / kCellM * px;
    return cv::Point(static_cast<int>(std::lround(c.x())),
                     static_cast<int>(std::lround(g.height * px - c.y())));
  };
  auto fill_cell = [&](int cx, int cy, const cv::Scalar& colour) {
    const int row = (g.height - 1 - cy) * px;
    img(cv::Rect(cx * px, row, px, px)).setTo(colour);
  };
  for (int cy = 0; cy < g.height; ++cy)
    for (int cx = 0; cx < g.width; ++cx) {
      const uint8_t f = g.flags[g.index(cx, cy)];
      if (f & OccupancyGrid::kUnclaimed) fill_cell(cx, cy, cv::Scalar(40, 40, 40));
      else if (f & OccupancyGrid::kObserved) fill_cell(cx, cy, cv::Scalar(255, 255, 255));
    }
  for (const SceneObject& o : scene.objects)
    for (const Eigen::Vector2f& f : o.footprint) {
      const Eigen::Vector2i c = g.cell_of(f.cast<double>());
      if (g.contains(c.x(), c.y())) fill_cell(c.x(), c.y(), class_colour(o.class_index));
    }

  const WearerFrame frame(pose);
  const cv::Point at = to_px({pose.x, pose.y});
  const double range = obstacles ? obstacles->range_m : scene.config.range_m;
  const int range_px = static_cast<int>(range / kCellM * px);
  if (obstacles) {
    // Shade blocked (red) and unscanned (yellow) sectors on a copy, then blend.
    cv::Mat overlay = img.clone();
    for (int s = 0; s < kSectors; ++s) {
      if (!obstacles->blocked[s] && !obstacles->unscanned[s]) continue;
      std::vector<cv::Point> fan{at};
      for (int i = 0; i <= 10; ++i) {
        const double b = bearing_of_sector(s) + kSectorRad * (0.5 - i / 10.0);
        fan.push_back(to_px(frame.to_floor(range * Eigen::Vector2d(std::cos(b), std::sin(b)))));
      }
      cv::fillConvexPoly(
          overlay, fan, obstacles->blocked[s] ? cv::Scalar(80, 80, 255) : cv::Scalar(80, 230, 230));
    }
    cv::addWeighted(overlay, 0.35, img, 0.65, 0, img);
  }
  cv::circle(img, at, range_px, cv::Scalar(120, 120, 120), 1, cv::LINE_AA);
  for (int s = 0; s < kSectors; ++s) {
    const double b = bearing_of_sector(s) + kSectorRad / 2;
    cv::line(img, at, to_px(frame.to_floor(range * Eigen::Vector2d(std::cos(b), std::sin(b)))),
             cv::Scalar(150, 150, 150), 1, cv::LINE_AA);
  }
  if (obstacles && !obstacles->free.empty()) {
    const double b = obstacles->free.front().bearing_rad;
    cv::arrowedLine(img, at,
                    to_px(frame.to_floor(range * Eigen::Vector2d(std::cos(b), std::sin(b)))),
                    cv::Scalar(0, 170, 0), 3, cv::LINE_AA, 0, 0.08);
  }
  if (found && found->object >= 0) {
    std::vector<cv::Point> line;
    for (const Eigen::Vector2d& p : found->path) line.push_back(to_px(p));
    if (line.size() > 1) cv::polylines(img, line, false, cv::Scalar(220, 80, 0), 2, cv::LINE_AA);
    cv::circle(img, to_px(frame.to_floor(found->view.nearest)), 6, cv::Scalar(220, 80, 0), 2,
               cv::LINE_AA);
  }
  // The wearer: a dot and a heading tick.
  cv::circle(img, at, 7, cv::Scalar(0, 0, 0), cv::FILLED, cv::LINE_AA);
  cv::arrowedLine(img, at, to_px(frame.to_floor({0.5, 0.0})), cv::Scalar(0, 0, 0), 2, cv::LINE_AA,
                  0, 0.3);

  for (size_t k = 0; k < scene.objects.size(); ++k) {
    const SceneObject& o = scene.objects[k];
    if (o.footprint.empty()) continue;
    const std::string name = o.class_index >= 0 && o.class_index < kNumClasses
                                 ? std::string(kClasses[o.class_index].name)
                                 : "object";
    const cv::Point c = to_px(o.centroid.cast<double>());
    const std::string text = name + " " + std::to_string(k);
    cv::putText(img, text, c, cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(255, 255, 255), 3,
                cv::LINE_AA);
    cv::putText(img, text, c, cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  }

  // libpng directly: OpenCV's imgcodecs would load GDAL and some 150 libraries into the daemon.
  png_image image{};
  image.version = PNG_IMAGE_VERSION;
  image.width = static_cast<png_uint_32>(img.cols);
  image.height = static_cast<png_uint_32>(img.rows);
  image.format = PNG_FORMAT_BGR;
  png_alloc_size_t size = 0;
  const auto stride = static_cast<png_int_32>(img.step[0]);
  if (!png_image_write_to_memory(&image, nullptr, &size, 0, img.data, stride, nullptr))
    fail("guidance: could not encode the top view for %s: %s", png_path.c_str(), image.message);
  std::vector<uchar> png(size);
  if (!png_image_write_to_memory(&image, png.data(), &size, 0, img.data, stride, nullptr))
    fail("guidance: could not encode the top view for %s: %s", png_path.c_str(), image.message);
  png.resize(size);
  write_file_atomically(png_path, [&](std::FILE* f) {
    if (std::fwrite(png.data(), 1, png.size(), f) != png.size())
      fail("guidance: short write to %s", png_path.c_str());
  });
}

}  // namespace hida::guidance
