// A tiny ROS bag v2.0 writer for fixtures: chunks (none / lz4 / bz2), per-chunk index records,
// trailing connection and chunk-info records, plus serialisers for the RealSense messages.
#pragma once

#include <cstdint>
#include <cstring>
#include <map>
#include <string>
#include <vector>

#include <bzlib.h>
#include <lz4frame.h>

namespace hida::sensor::test {

struct Bytes {
  std::vector<uint8_t> b;
  template <typename T>
  Bytes& put(T v) {
    const size_t at = b.size();
    b.resize(at + sizeof(T));
    std::memcpy(b.data() + at, &v, sizeof(T));
    return *this;
  }
  Bytes& str(const std::string& s) {
    put(uint32_t(s.size()));
    b.insert(b.end(), s.begin(), s.end());
    return *this;
  }
  Bytes& raw(const std::vector<uint8_t>& v) {
    b.insert(b.end(), v.begin(), v.end());
    return *this;
  }
  // std_msgs/Header
  Bytes& header(uint32_t seq, int64_t stamp_ns, const std::string& frame_id) {
    put(seq).put(uint32_t(stamp_ns / 1000000000)).put(uint32_t(stamp_ns % 1000000000));
    return str(frame_id);
  }
};

class BagWriter {
 public:
  explicit BagWriter(std::string compression = "lz4", size_t chunk_bytes = 4096,
                     bool write_index = true)
      : compression_(std::move(compression)), chunk_bytes_(chunk_bytes), index_(write_index) {}

  uint32_t connection(const std::string& topic, const std::string& type) {
    const uint32_t id = uint32_t(conns_.size());
    conns_.push_back({topic, type});
    return id;
  }

  void message(uint32_t conn, int64_t time_ns, const std::vector<uint8_t>& data) {
    if (!declared_in_chunk_.count(conn)) {
      chunk_.raw(connection_record(conn));
      declared_in_chunk_[conn] = true;
    }
    const uint32_t offset = uint32_t(chunk_.b.size());
    Bytes time;
    time.put(uint32_t(time_ns / 1000000000)).put(uint32_t(time_ns % 1000000000));
    chunk_.raw(
        record({field("op", {0x02}), field("conn", u32(conn)), field("time", time.b)}, data));
    chunk_index_[conn].push_back({time_ns, offset});
    if (chunk_.b.size() >= chunk_bytes_) flush();
  }

  std::vector<uint8_t> finish() {
    flush();
    Bytes tail;
    for (uint32_t c = 0; c < conns_.size(); ++c) tail.raw(connection_record(c));
    for (const auto& info : chunk_infos_) tail.raw(info);
    Bytes out;
    const std::string magic = "#ROSBAG V2.0\n";
    out.b.assign(magic.begin(), magic.end());
    // Bag header padded to 4096 bytes like rosbag does.
    const uint64_t index_pos = magic.size() + 4096 + body_.b.size();
    Bytes ip;
    ip.put(index_pos);
    auto head = record({field("op", {0x03}), field("index_pos", ip.b),
                        field("conn_count", u32(uint32_t(conns_.size()))),
                        field("chunk_count", u32(uint32_t(chunk_infos_.size())))},
                       {});
    const size_t pad = 4096 - head.size();
    head = record({field("op", {0x03}), field("index_pos", ip.b),
                   field("conn_count", u32(uint32_t(conns_.size()))),
                   field("chunk_count", u32(uint32_t(chunk_infos_.size())))},
                  std::vector<uint8_t>(pad, ' '));
    out.raw(head).raw(body_.b).raw(tail.b);
    return out.b;
  }

 private:
  static std::vector<uint8_t> u32(uint32_t v) { return Bytes().put(v).b; }
  static std::vector<uint8_t> field(const std::string& name, const std::vector<uint8_t>& value) {
    Bytes f;
    f.put(uint32_t(name.size() + 1 + value.size()));
    f.b.insert(f.b.end(), name.begin(), name.end());
    f.b.push_back('=');
    f.raw(value);
    return f.b;
  }
  static std::vector<uint8_t> record(const std::vector<std::vector<uint8_t>>& fields,
                                     const std::vector<uint8_t>& data) {
    Bytes h;
    for (const auto& f : fields) h.raw(f);
    Bytes r;
    r.put(uint32_t(h.b.size())).raw(h.b).put(uint32_t(data.size())).raw(data);
    return r.b;
  }
  std::vector<uint8_t> connection_record(uint32_t c) const {
    auto text = [](const std::string& s) { return std::vector<uint8_t>(s.begin(), s.end()); };
    Bytes data;
    data.raw(field("topic", text(conns_[c].first)))
        .raw(field("type", text(conns_[c].second)))
        .raw(field("md5sum", text("*")))
        .raw(field("message_definition", text("")));
    return record(
        {field("op", {0x07}), field("conn", u32(c)), field("topic", text(conns_[c].first))},
        data.b);
  }

  void flush() {
    if (chunk_.b.empty()) return;
    std::vector<uint8_t> packed;
    if (compression_ == "lz4") {
      packed.resize(LZ4F_compressFrameBound(chunk_.b.size(), nullptr));
      packed.resize(LZ4F_compressFrame(packed.data(), packed.size(), chunk_.b.data(),
                                       chunk_.b.size(), nullptr));
    } else if (compression_ == "bz2") {
      unsigned int n = unsigned(chunk_.b.size() + chunk_.b.size() / 100 + 600);
      packed.resize(n);
      BZ2_bzBuffToBuffCompress(reinterpret_cast<char*>(packed.data()), &n,
                               reinterpret_cast<char*>(chunk_.b.data()), unsigned(chunk_.b.size()),
                               9, 0, 30);
      packed.resize(n);
    } else {
      packed = chunk_.b;
    }
    auto text = [](const std::string& s) { return std::vector<uint8_t>(s.begin(), s.end()); };
    const uint64_t chunk_pos = 13 + 4096 + body_.b.size();
    body_.raw(record({field("op", {0x05}), field("compression", text(compression_)),
                      field("size", u32(uint32_t(chunk_.b.size())))},
                     packed));
    Bytes info_data;
    for (const auto& [conn, entries] : chunk_index_) {
      if (index_) {
        Bytes d;
        for (const auto& [t, off] : entries)
          d.put(uint32_t(t / 1000000000)).put(uint32_t(t % 1000000000)).put(off);
        body_.raw(record({field("op", {0x04}), field("ver", u32(1)), field("conn", u32(conn)),
                          field("count", u32(uint32_t(entries.size())))},
                         d.b));
      }
      info_data.put(conn).put(uint32_t(entries.size()));
    }
    Bytes pos;
    pos.put(chunk_pos);
    chunk_infos_.push_back(
        record({field("op", {0x06}), field("ver", u32(1)), field("chunk_pos", pos.b),
                field("start_time", std::vector<uint8_t>(8, 0)),
                field("end_time", std::vector<uint8_t>(8, 0)),
                field("count", u32(uint32_t(chunk_index_.size())))},
               info_data.b));
    chunk_.b.clear();
    chunk_index_.clear();
    declared_in_chunk_.clear();
  }

  std::string compression_;
  size_t chunk_bytes_;
  bool index_;
  std::vector<std::pair<std::string, std::string>> conns_;
  Bytes chunk_, body_;
  std::map<uint32_t, std::vector<std::pair<int64_t, uint32_t>>> chunk_index_;
  std::map<uint32_t, bool> declared_in_chunk_;
  std::vector<std::vector<uint8_t>> chunk_infos_;
};

// An L515 recording as rs-record writes it (sensor.md 6.2): depth + IR + confidence on
// sensor_0, colour on sensor_1, accel/gyro on sensor_2. Depth pixel (x, y) of frame i holds
// 1000 + 100 i + 10 y + x counts. `new_units`: frame_id "1" + depth_units trailer (LRS >= 2.49);
// otherwise frame_id "0" and the unit only in the "Depth Units" option topic (older bags).
struct L515Fixture {
  int width = 8, height = 6, frames = 4;
  float depth_unit = 0.00025f;
  bool new_units = true;
  std::string compression = "lz4";
  bool index = true;
  size_t chunk_bytes = 2048;

  std::vector<uint8_t> build() const {
    BagWriter w(compression, chunk_bytes, index);
    const std::string s0 = "/device_0/sensor_0/", s2 = "/device_0/sensor_2/";
    const uint32_t version = w.connection("/file_version", "std_msgs/UInt32");
    const uint32_t device = w.connection("/device_0/info", "diagnostic_msgs/KeyValue");
    const uint32_t stream = w.connection(s0 + "Depth_0/info", "realsense_msgs/StreamInfo");
    const uint32_t cinfo = w.connection(s0 + "Depth_0/info/camera_info", "sensor_msgs/CameraInfo");
    const uint32_t unit =
        w.connection(s0 + (new_units ? "option/Depth_Units/value" : "option/Depth Units/value"),
                     "std_msgs/Float32");
    const uint32_t depth = w.connection(s0 + "Depth_0/image/data", "sensor_msgs/Image");
    const uint32_t ir = w.connection(s0 + "Infrared_0/image/data", "sensor_msgs/Image");
    const uint32_t conf = w.connection(s0 + "Confidence_0/image/data", "sensor_msgs/Image");
    const uint32_t color =
        w.connection("/device_0/sensor_1/Color_0/image/data", "sensor_msgs/Image");
    const uint32_t color_info =
        w.connection("/device_0/sensor_1/Color_0/info/camera_info", "sensor_msgs/CameraInfo");
    const uint32_t color_tf =
        w.connection("/device_0/sensor_1/Color_0/tf/0", "geometry_msgs/Transform");
    const uint32_t accel = w.connection(s2 + "Accel_0/imu/data", "sensor_msgs/Imu");
    const uint32_t gyro = w.connection(s2 + "Gyro_0/imu/data", "sensor_msgs/Imu");
    w.message(version, 1, Bytes().put(uint32_t(new_units ? 4 : 3)).b);
    w.message(device, 1, Bytes().str("Name").str("Intel RealSense L515").b);
    w.message(stream, 1, Bytes().put(uint32_t(30)).str("mono16").put(uint8_t(1)).b);
    {
      Bytes ci;
      ci.header(0, 0, "0").put(uint32_t(height)).put(uint32_t(width)).str("None").put(uint32_t(5));
      for (int k = 0; k < 5; ++k) ci.put(0.0);
      const double K[9] = {7.5, 0, 3.25, 0, 7.6, 2.75, 0, 0, 1};
      for (double v : K) ci.put(v);
      for (int k = 0; k < 9 + 12; ++k) ci.put(0.0);
      ci.put(uint32_t(0))
          .put(uint32_t(0))
          .put(uint32_t(0))
          .put(uint32_t(0))
          .put(uint32_t(0))
          .put(uint32_t(0))
          .put(uint8_t(0));
      w.message(cinfo, 1, ci.b);
      w.message(color_info, 1, ci.b);  // colour shares the depth intrinsics ...
    }
    // ... and sits 1 mm to the right: identity rotation (quaternion x y z w = 0 0 0 1).
    w.message(color_tf, 1,
              Bytes().put(0.001).put(0.0).put(0.0).put(0.0).put(0.0).put(0.0).put(1.0).b);
    w.message(unit, 1, Bytes().put(depth_unit).b);
    const int64_t t0 = 5'000'000'000;   // device clock
    const int64_t kBase = 100'000'000;  // record time of the first frame (host clock)
    for (int i = 0; i < frames; ++i) {
      const int64_t t = t0 + i * 33'333'333;
      // IMU at 200 Hz ahead of each frame.
      for (int k = 0; k < 7; ++k) {
        const int64_t ti = t - 35'000'000 + (k + 1) * 5'000'000;  // the last one at t
        for (uint32_t conn : {accel, gyro}) {
          Bytes m;
          m.header(uint32_t(i * 7 + k), ti, "0");
          for (int q = 0; q < 13; ++q) m.put(0.0);
          m.put(conn == gyro ? 0.01 * k : 0.0).put(0.02).put(0.03);
          for (int q = 0; q < 9; ++q) m.put(0.0);
          m.put(0.1).put(conn == accel ? -9.8 : 0.0).put(0.2);
          for (int q = 0; q < 9; ++q) m.put(0.0);
          w.message(conn, ti - t0 + kBase, m.b);
        }
      }
      auto image = [&](const std::string& enc, int bpp, auto pixel) {
        Bytes m;
        m.header(uint32_t(i), t, new_units ? "1" : "0")
            .put(uint32_t(height))
            .put(uint32_t(width))
            .str(enc)
            .put(uint8_t(0))
            .put(uint32_t(width * bpp))
            .put(uint32_t(width * height * bpp));
        for (int y = 0; y < height; ++y)
          for (int x = 0; x < width; ++x) pixel(m, x, y);
        if (new_units && enc == "mono16") m.put(depth_unit);
        return m.b;
      };
      w.message(depth, t - t0 + kBase + 2000, image("mono16", 2, [&](Bytes& m, int x, int y) {
                  m.put(uint16_t(1000 + 100 * i + 10 * y + x));
                }));
      w.message(ir, t - t0 + kBase + 2100,
                image("8UC1", 1, [&](Bytes& m, int x, int) { m.put(uint8_t(x)); }));
      w.message(conf, t - t0 + kBase + 2200,
                image("mono8", 1, [&](Bytes& m, int, int) { m.put(uint8_t(240)); }));
      w.message(color, t - t0 + kBase - 100, image("rgb8", 3, [&](Bytes& m, int x, int y) {
                  m.put(uint8_t(10 * x)).put(uint8_t(10 * y)).put(uint8_t(i));
                }));
    }
    return w.finish();
  }
};

}  // namespace hida::sensor::test
