// RealSense .bag replay (sensor.md section 6): the rs-record topic layout on a ROS bag v2.
// Depth from /device_0/sensor_K/Depth_0/image/data (mono16), intrinsics from its
// info/camera_info, units from the Image trailer (frame_id "1", LRS >= 2.49) or the
// "Depth Units"/"Depth_Units" option topic, IMU from Accel_0/Gyro_0 imu/data.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <optional>
#include <regex>

#include <Eigen/Geometry>

#include "bytes.hpp"
#include "image_codec.hpp"
#include "hida/core/error.hpp"
#include "hida/core/log.hpp"
#include "rosbag.hpp"
#include "sources.hpp"

namespace hida::sensor {

namespace {

struct RosHeader {
  uint32_t seq = 0;
  int64_t stamp_ns = 0;
  std::string frame_id;
};

RosHeader read_header(ByteCursor& c) {
  RosHeader h;
  h.seq = c.u32("header.seq");
  const uint32_t sec = c.u32("header.stamp"), nsec = c.u32("header.stamp");
  h.stamp_ns = int64_t(sec) * 1000000000 + nsec;
  h.frame_id = c.ros_string("header.frame_id");
  return h;
}

struct RosImage {
  RosHeader header;
  uint32_t height = 0, width = 0, step = 0;
  std::string encoding;
  bool big_endian = false;
  std::span<const uint8_t> data;
  float depth_units = 0;  // LRS trailer, 0 = absent
};

RosImage read_image(ByteCursor& c) {
  RosImage m;
  m.header = read_header(c);
  m.height = c.u32("image height");
  m.width = c.u32("image width");
  m.encoding = c.ros_string("image encoding");
  m.big_endian = c.u8("image is_bigendian") != 0;
  m.step = c.u32("image step");
  const uint32_t n = c.u32("image data length");
  m.data = c.take(n, "image data");
  if (m.header.frame_id == "1" && c.left() >= 4) m.depth_units = c.f32("depth_units trailer");
  return m;
}

CameraIntrinsics read_camera_info(ByteCursor& c) {
  read_header(c);
  CameraIntrinsics k;
  k.height = int(c.u32("camera_info height"));
  k.width = int(c.u32("camera_info width"));
  const std::string model = c.ros_string("camera_info distortion_model");
  const uint32_t nd = c.u32("camera_info D length");
  for (uint32_t i = 0; i < nd; ++i) {
    const double v = c.f64("camera_info D");
    if (i < 5) k.coeffs[i] = v;
  }
  double K[9];
  for (double& v : K) v = c.f64("camera_info K");
  k.fx = K[0];
  k.fy = K[4];
  k.cx = K[2];
  k.cy = K[5];
  const bool any = std::any_of(k.coeffs.begin(), k.coeffs.end(), [](double v) { return v != 0; });
  if (any && model.find("Inverse") != std::string::npos)
    k.distortion = CameraIntrinsics::Distortion::inverse_brown_conrady;
  else if (any && model.find("Brown") != std::string::npos)
    k.distortion = CameraIntrinsics::Distortion::brown_conrady;
  return k;
}

// geometry_msgs/Transform: translation (3 f64) then rotation quaternion x y z w (4 f64).
// RealSense writes depth -> stream extrinsics: p_stream = R p_depth + t (sensor.md 6.3).
Eigen::Isometry3d read_transform(ByteCursor& c) {
  double v[7];
  for (double& x : v) x = c.f64("transform");
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = Eigen::Vector3d(v[0], v[1], v[2]);
  const Eigen::Quaterniond q(v[6], v[3], v[4], v[5]);
  if (std::abs(q.norm() - 1.0) > 1e-3) c.fail_at("transform rotation is not a unit quaternion");
  T.linear() = q.normalized().toRotationMatrix();
  return T;
}

// A colour Image as packed RGB (rgb8, bgr8, rgba8, bgra8, yuv422 = UYVY).
bool to_rgb(const RosImage& img, std::vector<uint8_t>& out) {
  const size_t w = img.width, h = img.height;
  const std::string& e = img.encoding;
  const int bpp = (e == "rgb8" || e == "bgr8")     ? 3
                  : (e == "rgba8" || e == "bgra8") ? 4
                  : e == "yuv422"                  ? 2
                                                   : 0;
  if (!bpp || img.step < w * bpp || uint64_t(img.step) * h > img.data.size()) return false;
  out.resize(w * h * 3);
  for (size_t y = 0; y < h; ++y) {
    const uint8_t* row = img.data.data() + y * img.step;
    uint8_t* o = out.data() + y * w * 3;
    for (size_t x = 0; x < w; ++x, o += 3) {
      if (bpp == 2) {  // UYVY: U Y0 V Y1 per pixel pair
        const uint8_t* q = row + (x & ~size_t(1)) * 2;
        const double Y = q[(x & 1) ? 3 : 1], U = q[0] - 128.0, V = q[2] - 128.0;
        auto clamp = [](double v) {
          return uint8_t(std::min(255.0, std::max(0.0, std::round(v))));
        };
        o[0] = clamp(Y + 1.402 * V);
        o[1] = clamp(Y - 0.344136 * U - 0.714136 * V);
        o[2] = clamp(Y + 1.772 * U);
        continue;
      }
      const uint8_t* p = row + x * bpp;
      const bool bgr = e[0] == 'b';
      o[0] = p[bgr ? 2 : 0];
      o[1] = p[1];
      o[2] = p[bgr ? 0 : 2];
    }
  }
  return true;
}

struct Topic {
  int sensor = -1;
  std::string stream;  // "Depth", "Color", "Accel", ...
  int index = 0;
  std::string rest;  // "image/data", "info/camera_info", "option/Depth Units/value", ...
};

std::optional<Topic> parse_topic(const std::string& t) {
  static const std::regex stream_re(R"(^/device_\d+/sensor_(\d+)/([A-Za-z]+)_(\d+)/(.+)$)");
  static const std::regex option_re(R"(^/device_\d+/sensor_(\d+)/(option/.+)$)");
  std::smatch m;
  if (std::regex_match(t, m, stream_re)) return Topic{std::stoi(m[1]), m[2], std::stoi(m[3]), m[4]};
  if (std::regex_match(t, m, option_re)) return Topic{std::stoi(m[1]), "", 0, m[2]};
  return std::nullopt;
}

class BagSource final : public FrameSource {
 public:
  explicit BagSource(const std::string& path) : bag_(path) {
    // Classify connections by topic.
    std::map<uint32_t, Topic> topics;
    std::optional<uint32_t> depth_conn, depth_info, depth_stream_info, units_conn, device_info,
        color_info, color_tf;
    int depth_sensor = -1;
    std::vector<std::string> other_streams;
    for (const auto& [id, c] : bag_.connections()) {
      if (c.topic == "/device_0/info") device_info = id;
      auto t = parse_topic(c.topic);
      if (!t) continue;
      topics[id] = *t;
      if (t->stream == "Depth" && t->rest == "image/data" && !depth_conn) {
        depth_conn = id;
        depth_sensor = t->sensor;
      }
    }
    if (!depth_conn)
      fail("%s: no depth stream (no /device_0/sensor_K/Depth_N/image/data topic)", path.c_str());
    depth_conn_ = *depth_conn;
    const Topic& dt = topics[depth_conn_];
    for (const auto& [id, t] : topics) {
      if (t.stream == dt.stream && t.index == dt.index && t.sensor == dt.sensor) {
        if (t.rest == "info/camera_info") depth_info = id;
        if (t.rest == "info") depth_stream_info = id;
      }
      if (t.stream.empty() && t.sensor == depth_sensor &&
          (t.rest == "option/Depth Units/value" || t.rest == "option/Depth_Units/value"))
        units_conn = id;
      if (t.stream == "Color" && t.index == 0) {
        if (t.rest == "image/data") color_conn_ = id;
        if (t.rest == "info/camera_info") color_info = id;
        if (t.rest.rfind("tf/", 0) == 0) color_tf = id;
      }
      if (t.rest == "imu/data" && t.stream == "Accel") accel_conn_ = id;
      if (t.rest == "imu/data" && t.stream == "Gyro") gyro_conn_ = id;
    }

    std::map<uint32_t, size_t> per_conn;
    for (size_t i = 0; i < bag_.messages().size(); ++i) {
      const BagMessage& m = bag_.messages()[i];
      ++per_conn[m.conn];
      if (m.conn == depth_conn_) depth_messages_.push_back(i);
    }
    if (depth_messages_.empty()) fail("%s: the depth stream holds no frames", path.c_str());

    auto first_of = [&](uint32_t conn) -> std::optional<std::span<const uint8_t>> {
      for (const BagMessage& m : bag_.messages())
        if (m.conn == conn) return bag_.read(m);
      return std::nullopt;
    };
    std::string device_name;
    if (device_info) {
      for (const BagMessage& m : bag_.messages()) {
        if (m.conn != *device_info) continue;
        ByteCursor c(bag_.read(m), path);
        const std::string key = c.ros_string("KeyValue key"),
                          value = c.ros_string("KeyValue value");
        if (key == "Name") device_name = value;
      }
    }
    if (depth_info)
      if (auto b = first_of(*depth_info)) {
        ByteCursor c(*b, path);
        intrinsics_ = read_camera_info(c);
      }
    if (depth_stream_info)
      if (auto b = first_of(*depth_stream_info)) {
        ByteCursor c(*b, path);
        fps_ = c.u32("StreamInfo fps");
      }
    if (units_conn)
      if (auto b = first_of(*units_conn)) {
        ByteCursor c(*b, path);
        unit_ = c.f32("Depth Units value");
      }
    // Colour is delivered registered to the depth pixels, which needs its intrinsics and the
    // depth -> colour extrinsics; without them the colour stream is listed but not delivered.
    if (color_conn_ && color_info && color_tf) {
      if (auto b = first_of(*color_info)) {
        ByteCursor c(*b, path);
        color_k_ = read_camera_info(c);
      }
      if (auto b = first_of(*color_tf)) {
        ByteCursor c(*b, path);
        depth_to_color_ = read_transform(c);
      }
      if (!color_k_.valid()) color_conn_.reset();
    } else {
      color_conn_.reset();
    }
    // The first frame settles what the file does not say elsewhere.
    {
      ByteCursor c(bag_.read(bag_.messages()[depth_messages_.front()]), path);
      const RosImage img = read_image(c);
      if (img.depth_units > 0) unit_ = img.depth_units;
      if (!intrinsics_.valid()) {
        log::warn("%s: no depth camera_info; using a nominal 90 degree field of view",
                  path.c_str());
        intrinsics_.width = int(img.width);
        intrinsics_.height = int(img.height);
        intrinsics_.fx = intrinsics_.fy = img.width / 2.0;
        intrinsics_.cx = (img.width - 1) / 2.0;
        intrinsics_.cy = (img.height - 1) / 2.0;
      }
      encoding_ = img.encoding;
    }
    // Readers size their frame buffers by this: a damaged size must not exhaust memory unnamed.
    if (intrinsics_.width < 1 || intrinsics_.height < 1 || intrinsics_.width > kMaxImageSide ||
        intrinsics_.height > kMaxImageSide)
      fail("%s: depth image size %dx%d outside 1..%d", path.c_str(), intrinsics_.width,
           intrinsics_.height, kMaxImageSide);
    const bool l500 = device_name.find("L5") != std::string::npos;
    if (!(unit_ > 0)) unit_ = l500 ? 0.00025f : 0.001f;  // LRS defaults (sensor.md 2.5, 8)

    const auto& msgs = bag_.messages();
    const double span =
        (msgs[depth_messages_.back()].time_ns - msgs[depth_messages_.front()].time_ns) * 1e-9;
    if (!(fps_ > 0))
      fps_ = depth_messages_.size() > 1 && span > 0 ? (depth_messages_.size() - 1) / span : 30.0;
    info_.kind = "bag";
    info_.frame_count = int64_t(depth_messages_.size());
    info_.fps = fps_;
    info_.duration_s = span + 1.0 / fps_;
    info_.intrinsics = intrinsics_;
    info_.depth_unit = unit_;
    info_.has_imu = accel_conn_ || gyro_conn_;
    info_.has_rgb = color_conn_.has_value();
    info_.streams.push_back(strprintf("depth %dx%d %s, %zu frames (%s%s)", intrinsics_.width,
                                      intrinsics_.height, encoding_.c_str(), depth_messages_.size(),
                                      device_name.empty() ? "unknown device" : device_name.c_str(),
                                      units_conn ? ", Depth Units option" : ""));
    for (const auto& [id, t] : topics) {
      if (id == depth_conn_ || t.rest != "image/data") continue;
      if (id == color_conn_)
        info_.streams.push_back(
            strprintf("%s_%d %dx%d, %zu frames, registered to depth through its extrinsics",
                      t.stream.c_str(), t.index, color_k_.width, color_k_.height, per_conn[id]));
      else
        info_.streams.push_back(
            strprintf("%s_%d %zu frames (not delivered)", t.stream.c_str(), t.index, per_conn[id]));
    }
    if (accel_conn_)
      info_.streams.push_back(strprintf("accel %zu samples", per_conn[*accel_conn_]));
    if (gyro_conn_) info_.streams.push_back(strprintf("gyro %zu samples", per_conn[*gyro_conn_]));
  }

  SourceInfo info() const override { return info_; }
  std::string last_fault() const override { return ""; }

  ReadStatus read(DepthFrame& frame, std::vector<ImuSample>& imu,
                  std::chrono::milliseconds) override {
    const auto& msgs = bag_.messages();
    while (next_ < msgs.size()) {
      const BagMessage& m = msgs[next_++];
      if (m.conn == accel_conn_ || m.conn == gyro_conn_) {
        take_imu(m, imu);
        continue;
      }
      if (m.conn == color_conn_) {
        ByteCursor c(bag_.read(m), bag_.name());
        const RosImage img = read_image(c);
        if (int(img.width) == color_k_.width && int(img.height) == color_k_.height &&
            to_rgb(img, color_))
          have_color_ = true;
        continue;
      }
      if (m.conn != depth_conn_) continue;
      ByteCursor c(bag_.read(m), bag_.name());
      const RosImage img = read_image(c);
      if (img.encoding != "mono16" && img.encoding != "16UC1")
        fail("%s: depth frame %u has encoding '%s', expected mono16", bag_.name().c_str(),
             img.header.seq, img.encoding.c_str());
      if (int(img.width) != intrinsics_.width || int(img.height) != intrinsics_.height ||
          img.step < img.width * 2 || uint64_t(img.step) * img.height > img.data.size())
        fail("%s: depth frame %u is %ux%u (step %u, %zu bytes), camera_info says %dx%d",
             bag_.name().c_str(), img.header.seq, img.width, img.height, img.step, img.data.size(),
             intrinsics_.width, intrinsics_.height);
      frame.width = int(img.width);
      frame.height = int(img.height);
      frame.depth.resize(size_t(img.width) * img.height);
      for (uint32_t y = 0; y < img.height; ++y)
        std::memcpy(frame.depth.data() + size_t(y) * img.width,
                    img.data.data() + size_t(y) * img.step, size_t(img.width) * 2);
      if (img.big_endian)
        for (auto& d : frame.depth) d = uint16_t((d >> 8) | (d << 8));
      frame.rgb.clear();
      frame.depth_unit = img.depth_units > 0 ? img.depth_units : unit_;
      if (have_color_) register_color(frame);
      frame.timestamp_ns = img.header.stamp_ns;
      frame.sequence = img.header.seq;
      frame.intrinsics = intrinsics_;
      return ReadStatus::frame;
    }
    return ReadStatus::end;
  }

 private:
  // sensor_msgs/Imu: header, orientation (4 f64) + covariance (9), angular_velocity (3) + cov,
  // linear_acceleration (3) + cov. RealSense fills one vector per topic; one sample per gyro
  // message carries the latest accel (per accel message when there is no gyro stream).
  void take_imu(const BagMessage& m, std::vector<ImuSample>& out) {
    ByteCursor c(bag_.read(m), bag_.name());
    const RosHeader h = read_header(c);
    c.take(13 * 8, "imu orientation");
    double g[3], a[3];
    for (double& v : g) v = c.f64("imu angular_velocity");
    c.take(9 * 8, "imu angular_velocity_covariance");
    for (double& v : a) v = c.f64("imu linear_acceleration");
    if (m.conn == accel_conn_) {
      latest_accel_ = Eigen::Vector3f(float(a[0]), float(a[1]), float(a[2]));
      if (gyro_conn_) return;
    } else {
      latest_gyro_ = Eigen::Vector3f(float(g[0]), float(g[1]), float(g[2]));
    }
    ImuSample s;
    s.timestamp_ns = h.stamp_ns;
    s.gyro = latest_gyro_;
    s.accel = latest_accel_;
    out.push_back(s);
  }

  // The latest colour frame sampled at each depth pixel's 3-D point (nearest colour pixel);
  // pixels without depth or outside the colour image stay black.
  void register_color(DepthFrame& frame) {
    const int w = frame.width, h = frame.height;
    if (rays_.size() != size_t(w) * h) {
      rays_.resize(size_t(w) * h);
      for (int v = 0; v < h; ++v)
        for (int u = 0; u < w; ++u) rays_[size_t(v) * w + u] = intrinsics_.back_project(u, v, 1.0);
    }
    frame.rgb.assign(size_t(w) * h * 3, 0);
    const Eigen::Matrix3d R = depth_to_color_.linear();
    const Eigen::Vector3d t = depth_to_color_.translation();
    for (size_t i = 0; i < rays_.size(); ++i) {
      if (!frame.depth[i]) continue;
      const Eigen::Vector3d q = R * (rays_[i] * (frame.depth[i] * double(frame.depth_unit))) + t;
      if (q.z() <= 0) continue;
      const Eigen::Vector2d px = color_k_.project(q);
      const long cu = std::lround(px.x()), cv = std::lround(px.y());
      if (cu < 0 || cv < 0 || cu >= color_k_.width || cv >= color_k_.height) continue;
      std::memcpy(&frame.rgb[3 * i], &color_[3 * (size_t(cv) * color_k_.width + size_t(cu))], 3);
    }
  }

  BagReader bag_;
  std::optional<uint32_t> color_conn_;
  CameraIntrinsics color_k_;
  Eigen::Isometry3d depth_to_color_ = Eigen::Isometry3d::Identity();
  std::vector<uint8_t> color_;
  bool have_color_ = false;
  std::vector<Eigen::Vector3d> rays_;
  uint32_t depth_conn_ = 0;
  std::optional<uint32_t> accel_conn_, gyro_conn_;
  std::vector<size_t> depth_messages_;
  CameraIntrinsics intrinsics_;
  float unit_ = 0;
  double fps_ = 0;
  std::string encoding_;
  SourceInfo info_;
  size_t next_ = 0;
  Eigen::Vector3f latest_accel_ = Eigen::Vector3f::Zero(), latest_gyro_ = Eigen::Vector3f::Zero();
};

}  // namespace

std::unique_ptr<FrameSource> open_bag_file(const std::string& path) {
  return std::make_unique<BagSource>(path);
}

}  // namespace hida::sensor
