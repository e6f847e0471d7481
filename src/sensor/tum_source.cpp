// Folder recordings: the TUM RGB-D layout (also what `hida sim` writes) and the Open3D/Redwood
// layout of ICL-NUIM. Depth PNGs are 16-bit; TUM stores metres x 5000, Redwood metres x 1000.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>

#include <nlohmann/json.hpp>

#include "hida/core/error.hpp"
#include "hida/core/files.hpp"
#include "hida/core/log.hpp"
#include "image_codec.hpp"
#include "sources.hpp"

namespace fs = std::filesystem;

namespace hida::sensor {

CameraIntrinsics tum_intrinsics(int freiburg_id) {
  // ORB-SLAM2's TUM1/2/3.yaml; the OpenNI default for anything else (sensor.md 7.1).
  CameraIntrinsics k;
  k.width = 640;
  k.height = 480;
  switch (freiburg_id) {
    case 1:
      k.fx = 517.306408;
      k.fy = 516.469215;
      k.cx = 318.643040;
      k.cy = 255.313989;
      k.distortion = CameraIntrinsics::Distortion::brown_conrady;
      k.coeffs = {0.262383, -0.953104, -0.005358, 0.002628, 1.163314};
      break;
    case 2:
      k.fx = 520.908620;
      k.fy = 521.007327;
      k.cx = 325.141442;
      k.cy = 249.701764;
      k.distortion = CameraIntrinsics::Distortion::brown_conrady;
      k.coeffs = {0.231222, -0.784899, -0.003257, -0.000105, 0.917205};
      break;
    case 3:
      k.fx = 535.4;
      k.fy = 539.2;
      k.cx = 320.1;
      k.cy = 247.6;
      break;
    default:
      k.fx = 525.0;
      k.fy = 525.0;
      k.cx = 319.5;
      k.cy = 239.5;
  }
  return k;
}

namespace {

struct Stamped {
  double t;          // seconds, for association
  int64_t ns;        // exact: a double cannot hold Unix time to the microsecond
  std::string path;  // absolute
};

// "1305031102.160407" -> 1305031102160407000 without going through a double.
bool parse_stamp_ns(const std::string& text, int64_t& ns) {
  const auto dot = text.find('.');
  const std::string whole = text.substr(0, dot);
  std::string frac = dot == std::string::npos ? "" : text.substr(dot + 1);
  if (whole.empty() || whole.size() > 11 || frac.size() > 9 ||
      whole.find_first_not_of("0123456789") != std::string::npos ||
      frac.find_first_not_of("0123456789") != std::string::npos)
    return false;
  frac.resize(9, '0');
  const long long seconds = std::stoll(whole);
  if (seconds > 9'000'000'000LL) return false;  // would overflow int64 nanoseconds
  ns = seconds * 1000000000 + std::stoll(frac);
  return true;
}

// `timestamp path` lines; '#' comments, commas and tabs as separators (TUM associate.py).
std::vector<Stamped> read_list(const fs::path& file) {
  std::vector<Stamped> out;
  std::istringstream in(read_text_file(file.string()));
  std::string line;
  int line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    std::replace(line.begin(), line.end(), ',', ' ');
    std::replace(line.begin(), line.end(), '\t', ' ');
    const auto first = line.find_first_not_of(' ');
    if (first == std::string::npos || line[first] == '#') continue;
    std::istringstream ls(line);
    Stamped s;
    std::string stamp, rel;
    if (!(ls >> stamp >> rel) || !parse_stamp_ns(stamp, s.ns))
      fail("%s:%d: expected 'timestamp filename', got '%s'", file.c_str(), line_no, line.c_str());
    s.t = double(s.ns) * 1e-9;
    s.path = (file.parent_path() / rel).string();
    out.push_back(std::move(s));
  }
  return out;
}

// Greedy closest-first pairing, each stamp used once, |dt| < max_dt (TUM associate.py).
std::vector<int> associate(const std::vector<Stamped>& depth, const std::vector<Stamped>& rgb,
                           double max_dt) {
  struct Cand {
    double d;
    int i, j;
  };
  std::vector<Cand> cands;
  for (int i = 0; i < int(depth.size()); ++i) {
    // rgb lists are sorted: only neighbours within max_dt can pair.
    auto lo = std::lower_bound(rgb.begin(), rgb.end(), depth[i].t - max_dt,
                               [](const Stamped& s, double t) { return s.t < t; });
    for (auto it = lo; it != rgb.end() && it->t < depth[i].t + max_dt; ++it)
      cands.push_back({std::abs(it->t - depth[i].t), i, int(it - rgb.begin())});
  }
  std::sort(cands.begin(), cands.end(), [](const Cand& a, const Cand& b) { return a.d < b.d; });
  std::vector<int> match(depth.size(), -1);
  std::vector<bool> used(rgb.size(), false);
  for (const Cand& c : cands)
    if (match[c.i] < 0 && !used[c.j]) {
      match[c.i] = c.j;
      used[c.j] = true;
    }
  return match;
}

int freiburg_id_of(const fs::path& dir) {
  static const std::regex re(R"((freiburg|fr)([123]))", std::regex::icase);
  std::smatch m;
  std::string name = fs::absolute(dir).lexically_normal().string();
  if (std::regex_search(name, m, re)) return m[2].str()[0] - '0';
  const fs::path list = dir / "depth.txt";
  if (fs::exists(list)) {
    const std::string text = read_text_file(list.string());
    const std::string head = text.substr(0, std::min<size_t>(text.size(), 512));
    if (std::regex_search(head, m, re)) return m[2].str()[0] - '0';
  }
  return 0;
}

// intrinsics.json as `hida sim` writes it; keys may sit at the top level or under "depth".
void read_intrinsics_json(const fs::path& file, CameraIntrinsics& k, float& unit) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(read_text_file(file.string()));
  } catch (const nlohmann::json::exception& e) { fail("%s: %s", file.c_str(), e.what()); }
  if (j.contains("depth") && j["depth"].is_object()) j = j["depth"];
  auto num = [&](const char* key) -> double {
    if (!j.contains(key) || !j[key].is_number()) fail("%s: missing number '%s'", file.c_str(), key);
    return j[key].get<double>();
  };
  k = {};
  k.width = int(num("width"));
  k.height = int(num("height"));
  k.fx = num("fx");
  k.fy = num("fy");
  k.cx = num("cx");
  k.cy = num("cy");
  if (j.contains("coeffs") && j["coeffs"].is_array() && j["coeffs"].size() == 5) {
    for (int i = 0; i < 5; ++i) k.coeffs[i] = j["coeffs"][i].get<double>();
    const std::string model = j.value("distortion", std::string("brown_conrady"));
    if (model == "brown_conrady") k.distortion = CameraIntrinsics::Distortion::brown_conrady;
    else if (model == "inverse_brown_conrady")
      k.distortion = CameraIntrinsics::Distortion::inverse_brown_conrady;
    else if (model != "none") fail("%s: unknown distortion '%s'", file.c_str(), model.c_str());
  }
  // Images larger than any depth camera's would only exhaust memory later, unnamed.
  if (k.width < 1 || k.height < 1 || k.width > kMaxImageSide || k.height > kMaxImageSide)
    fail("%s: image size %dx%d outside 1..%d", file.c_str(), k.width, k.height, kMaxImageSide);
  if (j.contains("depth_unit")) unit = float(num("depth_unit"));
  else if (j.contains("depth_scale")) {
    const double scale = num("depth_scale");
    if (!(scale > 0) || !std::isfinite(scale))
      fail("%s: depth_scale must be a positive number of counts per metre, got %g", file.c_str(),
           scale);
    unit = float(1.0 / scale);
  }
  if (!(unit > 0) || !std::isfinite(unit))
    fail("%s: depth unit must be a positive number of metres", file.c_str());
  if (!k.valid()) fail("%s: invalid intrinsics", file.c_str());
}

// imu.txt: `timestamp gx gy gz ax ay az` (rad/s, m/s^2); '#' comments.
std::vector<ImuSample> read_imu(const fs::path& file) {
  std::vector<ImuSample> out;
  std::istringstream in(read_text_file(file.string()));
  std::string line;
  int line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    const auto first = line.find_first_not_of(" \t");
    if (first == std::string::npos || line[first] == '#') continue;
    std::istringstream ls(line);
    std::string stamp;
    double g[3], a[3];
    ImuSample s;
    if (!(ls >> stamp >> g[0] >> g[1] >> g[2] >> a[0] >> a[1] >> a[2]) ||
        !parse_stamp_ns(stamp, s.timestamp_ns))
      fail("%s:%d: expected 'timestamp gx gy gz ax ay az'", file.c_str(), line_no);
    s.gyro = Eigen::Vector3f(float(g[0]), float(g[1]), float(g[2]));
    s.accel = Eigen::Vector3f(float(a[0]), float(a[1]), float(a[2]));
    out.push_back(s);
  }
  return out;
}

std::vector<std::string> list_images(const fs::path& dir) {
  std::vector<std::string> out;
  if (!fs::is_directory(dir)) return out;
  for (const auto& e : fs::directory_iterator(dir)) {
    const std::string ext = e.path().extension().string();
    if (ext == ".png" || ext == ".jpg" || ext == ".jpeg") out.push_back(e.path().string());
  }
  std::sort(out.begin(), out.end());
  return out;
}

// Whether a frame's file is there; a file that cannot even be looked at (a folder the daemon may
// not read) is an error naming it, not an exception from std::filesystem.
bool frame_exists(const std::string& path) {
  std::error_code ec;
  const bool there = fs::exists(path, ec);
  if (ec) fail("%s: cannot read: %s", path.c_str(), ec.message().c_str());
  return there;
}

class FolderSource final : public FrameSource {
 public:
  explicit FolderSource(const fs::path& dir) {
    if (!fs::is_directory(dir)) fail("%s: not a folder", dir.c_str());
    int freiburg = 0;
    if (fs::exists(dir / "depth.txt")) {
      layout_ = "tum";
      depth_ = read_list(dir / "depth.txt");
      std::vector<Stamped> rgb;
      if (fs::exists(dir / "rgb.txt")) rgb = read_list(dir / "rgb.txt");
      std::sort(depth_.begin(), depth_.end(), [](auto& a, auto& b) { return a.t < b.t; });
      std::sort(rgb.begin(), rgb.end(), [](auto& a, auto& b) { return a.t < b.t; });
      for (int j : associate(depth_, rgb, 0.02)) rgb_.push_back(j < 0 ? "" : rgb[j].path);
      freiburg = freiburg_id_of(dir);
      intrinsics_ = tum_intrinsics(freiburg);
      unit_ = 1.0f / 5000.0f;
    } else {
      // Redwood / ICL-NUIM: depth/NNNNN.png paired with color|image|rgb/NNNNN.*, at 30 Hz.
      layout_ = "redwood";
      std::vector<std::string> depth, color;
      if (fs::exists(dir / "rgbd.match")) {
        std::istringstream in(read_text_file((dir / "rgbd.match").string()));
        std::string d, c;
        while (in >> d >> c) {
          depth.push_back((dir / d).string());
          color.push_back((dir / c).string());
        }
      } else {
        depth = list_images(dir / "depth");
        for (const char* sub : {"color", "image", "rgb"})
          if (color.empty()) color = list_images(dir / sub);
        if (!color.empty() && color.size() != depth.size()) {
          log::warn("%s: %zu depth and %zu colour images; colour ignored", dir.c_str(),
                    depth.size(), color.size());
          color.clear();
        }
      }
      for (size_t i = 0; i < depth.size(); ++i) {
        depth_.push_back({double(i) / 30.0, int64_t(std::llround(i * 1e9 / 30.0)), depth[i]});
        rgb_.push_back(color.empty() ? "" : color[i]);
      }
      intrinsics_ = tum_intrinsics(0);
      unit_ = 1.0f / 1000.0f;
    }
    if (depth_.empty())
      fail("%s: no depth images (expected depth.txt or depth/*.png)", dir.c_str());
    if (fs::exists(dir / "intrinsics.json"))
      read_intrinsics_json(dir / "intrinsics.json", intrinsics_, unit_);
    if (fs::exists(dir / "imu.txt")) imu_ = read_imu(dir / "imu.txt");

    info_.kind = layout_ == "tum" ? "tum" : "redwood";
    info_.frame_count = int64_t(depth_.size());
    const double span = depth_.back().t - depth_.front().t;
    info_.fps = depth_.size() > 1 && span > 0 ? double(depth_.size() - 1) / span : 30.0;
    info_.duration_s = span + 1.0 / info_.fps;
    info_.intrinsics = intrinsics_;
    info_.depth_unit = unit_;
    const size_t with_rgb =
        size_t(std::count_if(rgb_.begin(), rgb_.end(), [](auto& s) { return !s.empty(); }));
    info_.has_rgb = with_rgb > 0;
    info_.has_imu = !imu_.empty();
    info_.streams.push_back(
        strprintf("depth %dx%d png16, %lld frames, unit %.6g m%s", intrinsics_.width,
                  intrinsics_.height, (long long)depth_.size(), unit_,
                  freiburg ? strprintf(" (freiburg%d intrinsics)", freiburg).c_str() : ""));
    if (info_.has_rgb)
      info_.streams.push_back(strprintf("rgb %zu frames, associated to depth", with_rgb));
    if (info_.has_imu) info_.streams.push_back(strprintf("imu %zu samples", imu_.size()));
  }

  SourceInfo info() const override { return info_; }
  std::string last_fault() const override { return fault_; }

  ReadStatus read(DepthFrame& frame, std::vector<ImuSample>& imu,
                  std::chrono::milliseconds) override {
    if (next_ >= depth_.size()) return ReadStatus::end;
    // A frame that vanished (the drive holding the recording was unplugged) is a fault the
    // sensor thread recovers from by reopening, like an unplugged camera; a frame that is
    // there but damaged is an error.
    // One frame missing from a folder that is still there is skipped (and said once): a fault
    // would reopen the recording at frame 0 and meet the same gap again, for ever.
    std::error_code ec;
    while (next_ < depth_.size() && !frame_exists(depth_[next_].path) &&
           fs::is_directory(fs::path(depth_[next_].path).parent_path(), ec)) {
      if (!warned_missing_)
        log::warn("%s: missing, frame %zu skipped", depth_[next_].path.c_str(), next_);
      warned_missing_ = true;
      ++next_;
    }
    if (next_ >= depth_.size()) return ReadStatus::end;
    if (!frame_exists(depth_[next_].path)) {
      fault_ = "recording unavailable";
      return ReadStatus::fault;
    }
    const size_t i = next_++;
    const std::string& path = depth_[i].path;
    // Read into a buffer (bounded, regular files only), not mapped: a file cut short while it is
    // read is an error, not SIGBUS.
    decode_png(read_binary_file(path, kMaxImageBytes), path, image_);
    if (image_.bit_depth != 16 || image_.channels != 1)
      fail("%s: depth PNG must be 16-bit grey, got %d-bit with %d channels", path.c_str(),
           image_.bit_depth, image_.channels);
    if (image_.width != intrinsics_.width || image_.height != intrinsics_.height)
      fail("%s: depth image is %dx%d but the intrinsics are for %dx%d", path.c_str(), image_.width,
           image_.height, intrinsics_.width, intrinsics_.height);
    frame.width = image_.width;
    frame.height = image_.height;
    frame.depth.swap(image_.pixels16);  // the image keeps the old buffer for the next decode
    frame.rgb.clear();
    if (!rgb_[i].empty()) load_rgb(rgb_[i], frame);
    frame.timestamp_ns = depth_[i].ns;
    frame.sequence = i;
    frame.depth_unit = unit_;
    frame.intrinsics = intrinsics_;
    while (next_imu_ < imu_.size() && imu_[next_imu_].timestamp_ns <= frame.timestamp_ns)
      imu.push_back(imu_[next_imu_++]);
    return ReadStatus::frame;
  }

 private:
  void load_rgb(const std::string& path, DepthFrame& frame) {
    decode_image(read_binary_file(path, kMaxImageBytes), path, rgb_image_);
    if (rgb_image_.width != frame.width || rgb_image_.height != frame.height ||
        rgb_image_.bit_depth != 8) {
      if (!warned_rgb_)
        log::warn("%s: colour %dx%d does not match depth %dx%d; colour skipped", path.c_str(),
                  rgb_image_.width, rgb_image_.height, frame.width, frame.height);
      warned_rgb_ = true;
      return;
    }
    if (rgb_image_.channels == 3) {
      frame.rgb.swap(rgb_image_.pixels8);
    } else {
      frame.rgb.resize(size_t(frame.width) * frame.height * 3);
      for (size_t p = 0; p < rgb_image_.pixels8.size(); ++p)
        frame.rgb[3 * p] = frame.rgb[3 * p + 1] = frame.rgb[3 * p + 2] = rgb_image_.pixels8[p];
    }
  }

  std::string layout_;
  std::vector<Stamped> depth_;
  std::vector<std::string> rgb_;  // per depth frame, "" = no colour
  std::vector<ImuSample> imu_;
  CameraIntrinsics intrinsics_;
  float unit_ = 0;
  SourceInfo info_;
  size_t next_ = 0, next_imu_ = 0;
  Image image_, rgb_image_;
  bool warned_rgb_ = false, warned_missing_ = false;
  std::string fault_;
};

}  // namespace

std::unique_ptr<FrameSource> open_tum_folder(const std::string& dir) {
  return std::make_unique<FolderSource>(fs::path(dir));
}

}  // namespace hida::sensor
