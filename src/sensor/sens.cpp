#include "sens.hpp"

#include <climits>
#include <cmath>
#include <cstring>

#include <zlib.h>

#include "bytes.hpp"
#include "hida/core/error.hpp"
#include "hida/core/files.hpp"
#include "image_codec.hpp"
#include "sources.hpp"

namespace hida::sensor {

static_assert(sizeof(SensImu) == 128, "a .sens IMU frame is 15 doubles and a u64");

namespace {

Eigen::Matrix4f read_matrix(ByteCursor& c, const char* what) {
  Eigen::Matrix4f m;
  for (int r = 0; r < 4; ++r)
    for (int k = 0; k < 4; ++k) m(r, k) = c.f32(what);
  return m;
}

template <typename T>
void put(std::vector<uint8_t>& out, const T& v) {
  const size_t at = out.size();
  out.resize(at + sizeof(T));
  std::memcpy(out.data() + at, &v, sizeof(T));
}

void put_matrix(std::vector<uint8_t>& out, const Eigen::Matrix4f& m) {
  for (int r = 0; r < 4; ++r)
    for (int k = 0; k < 4; ++k) put(out, m(r, k));
}

}  // namespace

SensReader::SensReader(const std::string& path)
    : file_(std::make_unique<RandomAccessFile>(path)), name_(path) {
  index();
}

SensReader::SensReader(std::span<const uint8_t> bytes, std::string name)
    : file_(std::make_unique<RandomAccessFile>(bytes, name)), name_(std::move(name)) {
  index();
}

SensReader::~SensReader() = default;

namespace {
// The header is at most this long (a 4096-byte sensor name, four matrices and the codes).
constexpr size_t kMaxHeaderBytes = 8192;
// A frame record before its colour and depth bytes: pose, two timestamps, two sizes.
constexpr size_t kFrameRecordBytes = 96;
}  // namespace

// Reads the header, then each frame's 96-byte record, skipping its colour and depth bytes; the
// file's size bounds every count before anything is allocated for it.
void SensReader::index() {
  const uint64_t size = file_->size();
  std::vector<uint8_t> head;
  file_->read(0, size_t(std::min<uint64_t>(size, kMaxHeaderBytes)), head, "header");
  ByteCursor c(head, name_);
  const uint32_t version = c.u32("version");
  if (version != 4)
    fail("%s: not a ScanNet .sens version 4 file (version field %u at byte offset 0)",
         name_.c_str(), version);
  const uint64_t name_len = c.u64("sensor name length");
  if (name_len > 4096) c.fail_at("implausible sensor name length " + std::to_string(name_len));
  auto sn = c.take(size_t(name_len), "sensor name");
  header_.sensor_name.assign(sn.begin(), sn.end());
  header_.color_intrinsic = read_matrix(c, "color intrinsic");
  header_.color_extrinsic = read_matrix(c, "color extrinsic");
  header_.depth_intrinsic = read_matrix(c, "depth intrinsic");
  header_.depth_extrinsic = read_matrix(c, "depth extrinsic");
  const uint64_t codes_at = c.file_offset();
  header_.color_compression = SensColor(c.i32("color compression"));
  header_.depth_compression = SensDepth(c.i32("depth compression"));
  if (int(header_.color_compression) < -1 || int(header_.color_compression) > 2 ||
      int(header_.depth_compression) < -1 || int(header_.depth_compression) > 2)
    fail("%s: unknown compression code at byte offset %llu", name_.c_str(),
         (unsigned long long)codes_at);
  header_.color_width = c.u32("color width");
  header_.color_height = c.u32("color height");
  header_.depth_width = c.u32("depth width");
  header_.depth_height = c.u32("depth height");
  header_.depth_shift = c.f32("depth shift");
  if (header_.depth_width == 0 || header_.depth_height == 0 || header_.depth_width > 8192 ||
      header_.depth_height > 8192 || !(header_.depth_shift > 0))
    c.fail_at("implausible depth size or depth shift");
  const uint64_t count = c.u64("frame count");
  uint64_t at = c.file_offset();
  // Each frame record is at least 96 bytes: a count the file cannot hold is damage.
  if (count > (size - at) / kFrameRecordBytes)
    c.fail_at("frame count " + std::to_string(count) + " exceeds the file");
  frames_.reserve(size_t(count));
  std::vector<uint8_t> record;
  auto skip = [&](uint64_t n, const char* what) {
    if (n > size - at)
      fail("%s: truncated at byte offset %llu: need %llu bytes for %s, %llu left", name_.c_str(),
           (unsigned long long)at, (unsigned long long)n, what, (unsigned long long)(size - at));
    const uint64_t start = at;
    at += n;
    return start;
  };
  for (uint64_t i = 0; i < count; ++i) {
    SensFrame f;
    f.offset = at;
    file_->read(at, kFrameRecordBytes, record, "frame record");
    ByteCursor r(record, name_, at);
    f.camera_to_world = read_matrix(r, "frame pose");
    f.color_timestamp = r.u64("color timestamp");
    f.depth_timestamp = r.u64("depth timestamp");
    if (f.depth_timestamp > uint64_t(INT64_MAX / 1000))  // microseconds that overflow nanoseconds
      fail("%s: frame at byte offset %llu has an implausible depth timestamp %llu", name_.c_str(),
           (unsigned long long)f.offset, (unsigned long long)f.depth_timestamp);
    f.color_size = r.u64("color size");
    f.depth_size = r.u64("depth size");
    at += kFrameRecordBytes;
    f.color_offset = skip(f.color_size, "color bytes");
    f.depth_offset = skip(f.depth_size, "depth bytes");
    frames_.push_back(f);
  }
  // IMU block (absent in files that stop after the frames, as the Python writer's do).
  if (at < size) {
    file_->read(at, 8, record, "imu count");
    uint64_t n;
    std::memcpy(&n, record.data(), 8);
    at += 8;
    if (n > (size - at) / 128)
      fail("%s: imu count %llu exceeds the file at byte offset %llu", name_.c_str(),
           (unsigned long long)n, (unsigned long long)(at - 8));
    file_->read(at, size_t(n) * 128, record, "imu frames");
    imu_.resize(size_t(n));
    for (size_t k = 0; k < imu_.size(); ++k) {
      std::memcpy(&imu_[k], record.data() + k * 128, 128);
      if (imu_[k].timestamp > uint64_t(INT64_MAX / 1000))
        fail("%s: IMU frame at byte offset %llu has an implausible timestamp", name_.c_str(),
             (unsigned long long)(at + k * 128));
    }
  }
}

void SensReader::read_color(const SensFrame& f, std::vector<uint8_t>& out) const {
  file_->read(f.color_offset, size_t(f.color_size), out, "color bytes");
}

void SensReader::decode_depth(const SensFrame& f, std::vector<uint16_t>& out) const {
  const size_t n = size_t(header_.depth_width) * header_.depth_height;
  out.resize(n);
  file_->read(f.depth_offset, size_t(f.depth_size), scratch_, "depth bytes");
  const std::span<const uint8_t> depth(scratch_);
  switch (header_.depth_compression) {
    case SensDepth::raw_ushort:
      if (depth.size() != n * 2)
        fail("%s: frame at byte offset %llu has %zu raw depth bytes, expected %zu", name_.c_str(),
             (unsigned long long)f.offset, depth.size(), n * 2);
      std::memcpy(out.data(), depth.data(), n * 2);
      return;
    case SensDepth::zlib_ushort: {
      uLongf len = uLongf(n * 2);
      const int rc =
          uncompress(reinterpret_cast<Bytef*>(out.data()), &len, depth.data(), uLong(depth.size()));
      if (rc != Z_OK || len != n * 2)
        fail(
            "%s: frame at byte offset %llu: zlib depth is corrupt or the wrong size (zlib %d, %lu of %zu bytes)",
            name_.c_str(), (unsigned long long)f.offset, rc, (unsigned long)len, n * 2);
      return;
    }
    case SensDepth::occi_ushort:
      fail("%s: depth uses occi_ushort, which needs the proprietary uplink codec", name_.c_str());
    default: fail("%s: depth compression unknown (-1)", name_.c_str());
  }
}

void write_sens(const std::string& path, const SensHeader& h,
                const std::vector<SensFrameInput>& frames, const std::vector<SensImu>& imu) {
  std::vector<uint8_t> out;
  out.reserve(4096 + frames.size() * (size_t(h.depth_width) * h.depth_height * 2 +
                                      size_t(h.color_width) * h.color_height * 3 + 128));
  put(out, uint32_t(4));
  put(out, uint64_t(h.sensor_name.size()));
  out.insert(out.end(), h.sensor_name.begin(), h.sensor_name.end());
  put_matrix(out, h.color_intrinsic);
  put_matrix(out, h.color_extrinsic);
  put_matrix(out, h.depth_intrinsic);
  put_matrix(out, h.depth_extrinsic);
  put(out, int32_t(h.color_compression));
  put(out, int32_t(h.depth_compression));
  for (uint32_t v : {h.color_width, h.color_height, h.depth_width, h.depth_height}) put(out, v);
  put(out, h.depth_shift);
  put(out, uint64_t(frames.size()));
  for (const auto& f : frames) {
    std::vector<uint8_t> color, depth;
    if (!f.rgb.empty()) {
      if (h.color_compression == SensColor::raw) color = f.rgb;
      else if (h.color_compression == SensColor::png)
        color = encode_png_rgb8(f.rgb.data(), int(h.color_width), int(h.color_height));
      else fail("%s: cannot write colour compression %d", path.c_str(), int(h.color_compression));
    }
    const auto* raw = reinterpret_cast<const uint8_t*>(f.depth.data());
    if (h.depth_compression == SensDepth::raw_ushort) {
      depth.assign(raw, raw + f.depth.size() * 2);
    } else if (h.depth_compression == SensDepth::zlib_ushort) {
      uLongf len = compressBound(uLong(f.depth.size() * 2));
      depth.resize(len);
      if (compress2(depth.data(), &len, raw, uLong(f.depth.size() * 2), 6) != Z_OK)
        fail("%s: zlib compression failed", path.c_str());
      depth.resize(len);
    } else {
      fail("%s: cannot write depth compression %d", path.c_str(), int(h.depth_compression));
    }
    put_matrix(out, f.camera_to_world);
    put(out, f.color_timestamp);
    put(out, f.depth_timestamp);
    put(out, uint64_t(color.size()));
    put(out, uint64_t(depth.size()));
    out.insert(out.end(), color.begin(), color.end());
    out.insert(out.end(), depth.begin(), depth.end());
  }
  put(out, uint64_t(imu.size()));
  for (const auto& s : imu) {
    const auto* p = reinterpret_cast<const uint8_t*>(&s);
    out.insert(out.end(), p, p + sizeof(SensImu));
  }
  write_file_atomically(path, [&](std::FILE* file) {
    if (std::fwrite(out.data(), 1, out.size(), file) != out.size())
      fail("%s: write failed", path.c_str());
  });
}

namespace {

class SensSource final : public FrameSource {
 public:
  explicit SensSource(const std::string& path) : sens_(path) {
    const SensHeader& h = sens_.header();
    k_.width = int(h.depth_width);
    k_.height = int(h.depth_height);
    k_.fx = h.depth_intrinsic(0, 0);
    k_.fy = h.depth_intrinsic(1, 1);
    k_.cx = h.depth_intrinsic(0, 2);
    k_.cy = h.depth_intrinsic(1, 2);
    if (!k_.valid()) fail("%s: depth intrinsic matrix has no focal length", path.c_str());
    unit_ = 1.0f / h.depth_shift;
    const auto& fr = sens_.frames();
    if (fr.empty()) fail("%s: holds no frames", path.c_str());
    stamped_ = fr.back().depth_timestamp > fr.front().depth_timestamp;
    const double span =
        stamped_ ? (fr.back().depth_timestamp - fr.front().depth_timestamp) * 1e-6 : 0;
    fps_ = stamped_ && fr.size() > 1 ? (fr.size() - 1) / span : 30.0;
    rgb_ = h.color_width == h.depth_width && h.color_height == h.depth_height &&
           (h.color_compression == SensColor::raw || h.color_compression == SensColor::png ||
            h.color_compression == SensColor::jpeg);
    static const char* color_names[] = {"unknown", "raw", "png", "jpeg"};
    static const char* depth_names[] = {"unknown", "raw_ushort", "zlib_ushort", "occi_ushort"};
    info_.kind = "sens";
    info_.frame_count = int64_t(fr.size());
    info_.fps = fps_;
    info_.duration_s = (fr.size() - 1) / fps_ + 1.0 / fps_;
    info_.intrinsics = k_;
    info_.depth_unit = unit_;
    info_.has_rgb = rgb_;
    info_.has_imu = !sens_.imu().empty();
    info_.streams.push_back(strprintf("depth %ux%u %s, %zu frames (%s)", h.depth_width,
                                      h.depth_height, depth_names[int(h.depth_compression) + 1],
                                      fr.size(), h.sensor_name.c_str()));
    info_.streams.push_back(strprintf("color %ux%u %s%s", h.color_width, h.color_height,
                                      color_names[int(h.color_compression) + 1],
                                      rgb_ ? "" : " (not registered to depth; not delivered)"));
    if (info_.has_imu) info_.streams.push_back(strprintf("imu %zu samples", sens_.imu().size()));
  }

  SourceInfo info() const override { return info_; }
  std::string last_fault() const override { return ""; }

  ReadStatus read(DepthFrame& frame, std::vector<ImuSample>& imu,
                  std::chrono::milliseconds) override {
    const auto& fr = sens_.frames();
    if (next_ >= fr.size()) return ReadStatus::end;
    const size_t i = next_++;
    const SensFrame& f = fr[i];
    sens_.decode_depth(f, frame.depth);
    frame.width = k_.width;
    frame.height = k_.height;
    frame.timestamp_ns =
        stamped_ ? int64_t(f.depth_timestamp) * 1000 : int64_t(std::llround(i * 1e9 / fps_));
    frame.sequence = i;
    frame.depth_unit = unit_;
    frame.intrinsics = k_;
    frame.rgb.clear();
    if (rgb_ && f.color_size > 0) {
      const SensHeader& h = sens_.header();
      const std::string what = strprintf("%s (colour of frame %zu)", sens_.name().c_str(), i);
      if (h.color_compression == SensColor::raw) {
        if (f.color_size != uint64_t(k_.width) * k_.height * 3)
          fail("%s: %llu bytes, expected %d", what.c_str(), (unsigned long long)f.color_size,
               k_.width * k_.height * 3);
        sens_.read_color(f, frame.rgb);
      } else {
        sens_.read_color(f, color_);
        decode_image(color_, what, image_);
        if (image_.width != k_.width || image_.height != k_.height || image_.channels != 3 ||
            image_.bit_depth != 8)
          fail("%s: decoded image is not %dx%d RGB", what.c_str(), k_.width, k_.height);
        frame.rgb.swap(image_.pixels8);
      }
    }
    // ScanNet's IMU block (iOS CoreMotion): user acceleration and gravity in g, rates in rad/s.
    while (stamped_ && next_imu_ < sens_.imu().size() &&
           int64_t(sens_.imu()[next_imu_].timestamp) * 1000 <= frame.timestamp_ns) {
      const SensImu& s = sens_.imu()[next_imu_++];
      ImuSample out;
      out.timestamp_ns = int64_t(s.timestamp) * 1000;
      out.gyro =
          Eigen::Vector3d(s.rotation_rate[0], s.rotation_rate[1], s.rotation_rate[2]).cast<float>();
      out.accel = (9.80665 * Eigen::Vector3d(s.acceleration[0] + s.gravity[0],
                                             s.acceleration[1] + s.gravity[1],
                                             s.acceleration[2] + s.gravity[2]))
                      .cast<float>();
      imu.push_back(out);
    }
    return ReadStatus::frame;
  }

 private:
  SensReader sens_;
  CameraIntrinsics k_;
  float unit_ = 0;
  double fps_ = 30;
  bool stamped_ = false, rgb_ = false;
  SourceInfo info_;
  size_t next_ = 0, next_imu_ = 0;
  Image image_;
  std::vector<uint8_t> color_;  // one frame's compressed colour
};

}  // namespace

std::unique_ptr<FrameSource> open_sens_file(const std::string& path) {
  return std::make_unique<SensSource>(path);
}

}  // namespace hida::sensor
