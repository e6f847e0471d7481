// The top-view picture (the only OpenCV user in guidance), for the helper who looks over ssh:
// floor plan, objects (uncertain ones faded), the wearer, the 12 sectors within range with their
// hours, the suggested way or route, labels that do not overlap, a scale bar and a legend.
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
#include "guidance/topview.hpp"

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

// What the helper sees of an object: its class colour when certain, faded to 40 % when maybe,
// light grey when it is only an obstacle.
cv::Scalar object_colour(const SceneObject& o) {
  if (o.certainty == Certainty::unnamed) return {175, 175, 175};
  const cv::Scalar c = class_colour(o.class_index);
  if (o.certainty == Certainty::certain) return c;
  return 0.4 * c + 0.6 * cv::Scalar(255, 255, 255);
}

std::string object_label(const SceneObject& o, size_t index) {
  const bool named =
      o.certainty != Certainty::unnamed && o.class_index >= 0 && o.class_index < kNumClasses;
  const std::string name = named ? std::string(kClasses[o.class_index].name) : "obstacle";
  return name + (o.certainty == Certainty::maybe ? "?" : "") + " " + std::to_string(index);
}

bool overlaps(const LabelBox& a, const LabelBox& b) {
  return a.x < b.x + b.w && b.x < a.x + a.w && a.y < b.y + b.h && b.y < a.y + a.h;
}

void text_with_halo(cv::Mat& img, const std::string& text, cv::Point at, double scale) {
  cv::putText(img, text, at, cv::FONT_HERSHEY_SIMPLEX, scale, cv::Scalar(255, 255, 255), 3,
              cv::LINE_AA);
  cv::putText(img, text, at, cv::FONT_HERSHEY_SIMPLEX, scale, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
}

constexpr double kLabelScale = 0.45;
// BGR. Sector shading is blended at 35 % over the plan.
const cv::Scalar kBlocked{80, 80, 255}, kUnscanned{80, 230, 230}, kFreeWay{0, 170, 0},
    kRoute{220, 80, 0};

}  // namespace

std::vector<std::optional<LabelBox>> place_labels(const std::vector<LabelBox>& wanted, int width,
                                                  int height) {
  // Candidates around the anchor, nearest first: in place, below, above, right, left, then the
  // diagonals, in rings one label height apart.
  std::vector<LabelBox> placed;
  std::vector<std::optional<LabelBox>> out;
  for (const LabelBox& want : wanted) {
    std::optional<LabelBox> chosen;
    for (int ring = 0; ring <= 4 && !chosen; ++ring) {
      const int dy = ring * want.h, dx = ring * want.w / 2;
      const int offsets[][2] = {{0, 0},   {0, dy},   {0, -dy},  {dx, 0},   {-dx, 0},
                                {dx, dy}, {-dx, dy}, {dx, -dy}, {-dx, -dy}};
      for (const auto& [ox, oy] : offsets) {
        LabelBox b{want.x + ox, want.y + oy, want.w, want.h};
        b.x = std::clamp(b.x, 0, std::max(0, width - b.w));
        b.y = std::clamp(b.y, 0, std::max(0, height - b.h));
        if (std::none_of(placed.begin(), placed.end(),
                         [&](const LabelBox& p) { return overlaps(p, b); })) {
          chosen = b;
          break;
        }
        if (ring == 0) break;  // ring 0 has one candidate
      }
    }
    if (chosen) placed.push_back(*chosen);
    out.push_back(chosen);
  }
  return out;
}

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
      if (g.contains(c.x(), c.y())) fill_cell(c.x(), c.y(), object_colour(o));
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
      cv::fillConvexPoly(overlay, fan, obstacles->blocked[s] ? kBlocked : kUnscanned);
    }
    cv::addWeighted(overlay, 0.35, img, 0.65, 0, img);
  }
  cv::circle(img, at, range_px, cv::Scalar(120, 120, 120), 1, cv::LINE_AA);
  for (int s = 0; s < kSectors; ++s) {
    const double b = bearing_of_sector(s) + kSectorRad / 2;
    cv::line(img, at, to_px(frame.to_floor(range * Eigen::Vector2d(std::cos(b), std::sin(b)))),
             cv::Scalar(150, 150, 150), 1, cv::LINE_AA);
  }
  // The hours of the clock-face directions, just outside the range circle.
  for (int s = 0; s < kSectors; ++s) {
    const double b = bearing_of_sector(s);
    const double r = range + 14.0 * kCellM / px;
    const cv::Point c = to_px(frame.to_floor(r * Eigen::Vector2d(std::cos(b), std::sin(b))));
    const std::string hour = std::to_string(s == 0 ? 12 : s);
    int base = 0;
    const cv::Size size = cv::getTextSize(hour, cv::FONT_HERSHEY_SIMPLEX, 0.4, 1, &base);
    text_with_halo(img, hour, {c.x - size.width / 2, c.y + size.height / 2}, 0.4);
  }
  if (obstacles && !obstacles->free.empty()) {
    const double b = obstacles->free.front().bearing_rad;
    cv::arrowedLine(img, at,
                    to_px(frame.to_floor(range * Eigen::Vector2d(std::cos(b), std::sin(b)))),
                    kFreeWay, 3, cv::LINE_AA, 0, 0.08);
  }
  if (found && found->object >= 0) {
    std::vector<cv::Point> line;
    for (const Eigen::Vector2d& p : found->path) line.push_back(to_px(p));
    if (line.size() > 1) cv::polylines(img, line, false, kRoute, 2, cv::LINE_AA);
    cv::circle(img, to_px(frame.to_floor(found->view.nearest)), 6, kRoute, 2, cv::LINE_AA);
  }
  // The wearer: a dot and a heading tick.
  cv::circle(img, at, 7, cv::Scalar(0, 0, 0), cv::FILLED, cv::LINE_AA);
  cv::arrowedLine(img, at, to_px(frame.to_floor({0.5, 0.0})), cv::Scalar(0, 0, 0), 2, cv::LINE_AA,
                  0, 0.3);

  // Labels, certain objects first so that theirs get the free places; none overlaps another.
  std::vector<size_t> order;
  for (size_t k = 0; k < scene.objects.size(); ++k)
    if (!scene.objects[k].footprint.empty()) order.push_back(k);
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) {
    return scene.objects[a].certainty > scene.objects[b].certainty;
  });
  std::vector<LabelBox> wanted;
  std::vector<std::string> texts;
  for (size_t k : order) {
    texts.push_back(object_label(scene.objects[k], k));
    int base = 0;
    const cv::Size size =
        cv::getTextSize(texts.back(), cv::FONT_HERSHEY_SIMPLEX, kLabelScale, 1, &base);
    const cv::Point c = to_px(scene.objects[k].centroid.cast<double>());
    wanted.push_back({c.x - size.width / 2, c.y - size.height, size.width, size.height + base + 2});
  }
  const auto boxes = place_labels(wanted, img.cols, img.rows);
  int unlabelled = 0;
  for (size_t i = 0; i < boxes.size(); ++i) {
    if (!boxes[i]) {
      ++unlabelled;
      continue;
    }
    text_with_halo(img, texts[i], {boxes[i]->x, boxes[i]->y + wanted[i].h - 4}, kLabelScale);
  }

  // Below the plan: a scale bar, the symbols, and the classes drawn.
  std::vector<int> classes;
  for (const SceneObject& o : scene.objects)
    if (o.certainty != Certainty::unnamed && o.class_index >= 0 && o.class_index < kNumClasses &&
        std::find(classes.begin(), classes.end(), o.class_index) == classes.end())
      classes.push_back(o.class_index);
  std::sort(classes.begin(), classes.end());
  const int row_h = 18, sheet_w = std::max(img.cols, 620), columns = sheet_w / 124;
  const int legend_rows = 3 + int(classes.size() + size_t(columns) - 1) / columns;
  cv::Mat sheet(img.rows + 10 + row_h * legend_rows, sheet_w, CV_8UC3, cv::Scalar(255, 255, 255));
  img.copyTo(sheet(cv::Rect(0, 0, img.cols, img.rows)));
  const double px_per_m = px / kCellM;
  double bar_m = 0.5;
  for (double m : {1.0, 2.0, 5.0})
    if (bar_m * px_per_m < 60) bar_m = m;
  const int bar_px = int(std::lround(bar_m * px_per_m)), y0 = img.rows + 8;
  cv::line(sheet, {8, y0 + 8}, {8 + bar_px, y0 + 8}, cv::Scalar(0, 0, 0), 2);
  for (int x : {8, 8 + bar_px}) cv::line(sheet, {x, y0 + 2}, {x, y0 + 14}, cv::Scalar(0, 0, 0), 1);
  char bar_text[32];
  std::snprintf(bar_text, sizeof bar_text, "%g m", bar_m);
  text_with_halo(sheet, bar_text, {14 + bar_px, y0 + 13}, 0.4);
  auto swatch = [&](int column, int row, const cv::Scalar& colour, const std::string& text) {
    const int x = 8 + column * 124, y = y0 + row * row_h;
    sheet(cv::Rect(x, y + 3, 12, 12)).setTo(colour);
    cv::rectangle(sheet, cv::Rect(x, y + 3, 12, 12), cv::Scalar(0, 0, 0), 1);
    text_with_halo(sheet, text, {x + 18, y + 14}, 0.4);
  };
  // The symbols, with one class colour as the example of certain and maybe.
  swatch(0, 1, class_colour(1), "certain");
  swatch(1, 1, 0.4 * class_colour(1) + 0.6 * cv::Scalar(255, 255, 255), "maybe (faded)");
  swatch(2, 1, {175, 175, 175}, "obstacle");
  swatch(3, 1, 0.35 * kBlocked + 0.65 * cv::Scalar(255, 255, 255), "blocked");
  swatch(4, 1, 0.35 * kUnscanned + 0.65 * cv::Scalar(255, 255, 255), "unscanned");
  const int y2 = y0 + 2 * row_h + 9;
  cv::circle(sheet, {14, y2}, 5, cv::Scalar(0, 0, 0), cv::FILLED, cv::LINE_AA);
  text_with_halo(sheet, "you", {26, y2 + 5}, 0.4);
  cv::line(sheet, {132, y2}, {152, y2}, kRoute, 2, cv::LINE_AA);
  text_with_halo(sheet, "route", {158, y2 + 5}, 0.4);
  cv::line(sheet, {256, y2}, {276, y2}, kFreeWay, 3, cv::LINE_AA);
  text_with_halo(sheet, "free way", {282, y2 + 5}, 0.4);
  if (unlabelled)
    text_with_halo(sheet, std::to_string(unlabelled) + " labels left out (no room)", {380, y2 + 5},
                   0.4);
  for (size_t i = 0; i < classes.size(); ++i)
    swatch(int(i % size_t(columns)), 3 + int(i / size_t(columns)), class_colour(classes[i]),
           std::string(kClasses[classes[i]].name));
  img = sheet;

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
