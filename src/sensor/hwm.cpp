// HWM, the RealSense vendor-command channel (sensor.md section 3), and the calibration tables the
// driver reads over it. Pure functions over bytes: the driver and the fuzzer call the same code.
#include "hwm.hpp"

#include <zlib.h>

#include <cmath>
#include <cstring>

#include "hida/core/error.hpp"

namespace hida::sensor {

namespace {

void put32(uint8_t* p, uint32_t v) { std::memcpy(p, &v, 4); }
uint32_t get32(const uint8_t* p) {
  uint32_t v;
  std::memcpy(&v, p, 4);
  return v;
}
float getf(const uint8_t* p) {
  float v;
  std::memcpy(&v, p, 4);
  return v;
}

}  // namespace

std::vector<uint8_t> hwm_request(uint32_t opcode, uint32_t p1, uint32_t p2, uint32_t p3,
                                 uint32_t p4, std::span<const uint8_t> data) {
  if (data.size() > 1000)
    fail("HWM command 0x%X: %zu data bytes, at most 1000 fit", opcode, data.size());
  std::vector<uint8_t> pkt(kHwmPacket, 0);
  const uint16_t length = uint16_t(24 + data.size() - 4);  // total request length - 4
  const uint16_t magic = 0xCDAB;
  std::memcpy(pkt.data(), &length, 2);
  std::memcpy(pkt.data() + 2, &magic, 2);
  put32(pkt.data() + 4, opcode);
  put32(pkt.data() + 8, p1);
  put32(pkt.data() + 12, p2);
  put32(pkt.data() + 16, p3);
  put32(pkt.data() + 20, p4);
  if (!data.empty()) std::memcpy(pkt.data() + 24, data.data(), data.size());
  return pkt;
}

const char* hwm_error_name(int32_t code) {
  switch (code) {
    case -1: return "WrongCommand";
    case -6: return "WrongParameter";
    case -7: return "HWNotReady";
    case -21: return "NoDataToReturn";
    case -25: return "TableIsEmpty";
    case -27: return "CommandIsLocked";
    case -32: return "Timeout";
    case -38: return "IllegalHwState";
    default: return "unknown error";
  }
}

std::span<const uint8_t> hwm_payload(std::span<const uint8_t> reply, uint32_t opcode) {
  if (reply.size() != kHwmPacket)
    fail("HWM reply to 0x%X: %zu bytes, expected exactly %zu", opcode, reply.size(), kHwmPacket);
  // Valid reply = the first length + 4 bytes: the opcode echo, then `length` payload bytes.
  const uint32_t length = get32(reply.data() + 1020);
  if (uint64_t(length) + 4 > 1020)
    fail("HWM reply to 0x%X: length field %u (byte offset 1020) is outside 0..1016", opcode,
         length);
  const uint32_t echo = get32(reply.data());
  if (echo != opcode) {
    const int32_t code = int32_t(echo);
    fail("HWM command 0x%X failed: device answered %d (%s)", opcode, code, hwm_error_name(code));
  }
  return reply.subspan(4, length);
}

DepthCalibration parse_depth_intrinsics(std::span<const uint8_t> p, int width, int height) {
  if (p.size() < 16) fail("depth intrinsics table: %zu bytes, need at least 16", p.size());
  const int n = p[15];
  if (n < 1 || n > 5)
    fail("depth intrinsics table: %d resolutions (byte offset 15), expected 1..5", n);
  if (p.size() < size_t(16 + n * 112))
    fail("depth intrinsics table: %zu bytes for %d resolutions, need %d", p.size(), n,
         16 + n * 112);
  struct Model {
    uint32_t w, h;
    float fx, fy, ppx, ppy, k[5], zo[2], znorm;
  };
  auto model = [&](int i, bool world) {
    const uint8_t* m = p.data() + 16 + i * 112 + (world ? 56 : 0);
    Model r{get32(m), get32(m + 4), getf(m + 8), getf(m + 12), getf(m + 16), getf(m + 20), {}, {},
            0};
    for (int k = 0; k < 5; ++k) r.k[k] = getf(m + 24 + 4 * k);
    r.zo[0] = getf(m + 44);
    r.zo[1] = getf(m + 48);
    r.znorm = getf(m + 52);
    return r;
  };
  DepthCalibration cal;
  const float znorm = model(0, true).znorm;
  if (!(znorm > 0))
    fail("depth intrinsics table: znorm %g of the first resolution is not positive", znorm);
  cal.depth_unit = 0.001f / znorm;
  // LRS: the first entry whose world size matches, else whose raw size matches; a portrait match
  // is turned into the landscape image by the same anti-transpose as the pixels.
  for (bool world : {true, false})
    for (bool portrait : {false, true})
      for (int i = 0; i < n; ++i) {
        const Model m = model(i, world);
        const bool hit = portrait ? (int(m.w) == height && int(m.h) == width)
                                  : (int(m.w) == width && int(m.h) == height);
        if (!hit) continue;
        CameraIntrinsics& k = cal.intrinsics;
        k.width = width;
        k.height = height;
        if (!portrait) {
          k.fx = m.fx;
          k.fy = m.fy;
          k.cx = m.ppx;
          k.cy = m.ppy;
        } else {  // output x <-> raw row W-1-x, output y <-> raw column H-1-y
          k.fx = m.fy;
          k.fy = m.fx;
          k.cx = width - 1 - m.ppy;
          k.cy = height - 1 - m.ppx;
        }
        // Depth is reported undistorted (LRS get_intrinsics: distortion NONE).
        if (!k.valid()) fail("depth intrinsics table: resolution %d has no focal length", i);
        return cal;
      }
  fail("depth intrinsics table has no entry for %dx%d", width, height);
}

std::string firmware_version(std::span<const uint8_t> gvd) {
  if (gvd.size() < 16) fail("GVD reply: %zu bytes, the firmware version is at 12..15", gvd.size());
  return strprintf("%u.%u.%u.%u", gvd[15], gvd[14], gvd[13], gvd[12]);
}

namespace {

// librealsense's ds_rect_resolutions: the index of each resolution's rectified parameters in the
// coefficients table (10 and 11 are reserved).
struct RectResolution {
  int index, width, height;
};
constexpr RectResolution kRectResolutions[] = {
    {0, 1920, 1080}, {1, 1280, 720}, {2, 640, 480},  {3, 848, 480},   {4, 640, 360},
    {5, 424, 240},   {6, 320, 240},  {7, 480, 270},  {8, 1280, 800},  {9, 960, 540},
    {12, 640, 400},  {13, 576, 576}, {14, 720, 720}, {15, 1152, 1152}};

// The coefficients table (librealsense d400_coefficients_table, packed): a 16-byte header
// (version, type, size, param, CRC-32 of everything after the header), four 3x3 matrices, the
// baseline in mm, the distortion model, 88 reserved bytes, 16 x {fx, fy, ppx, ppy}, 64 reserved.
constexpr size_t kHeaderBytes = 16, kCrcAt = 12, kBaselineAt = 16 + 4 * 36, kRectAt = 256,
                 kRectEntries = 16, kCoefficientsBytes = kRectAt + kRectEntries * 16 + 64;

}  // namespace

D400Calibration parse_d400_coefficients(std::span<const uint8_t> t, int width, int height) {
  if (t.size() < kCoefficientsBytes)
    fail("D400 coefficients table: %zu bytes, need %zu", t.size(), kCoefficientsBytes);
  if (width <= 0 || height <= 0) fail("D400 coefficients table: no size %dx%d", width, height);
  // The standard CRC-32 (zlib's, as librealsense's calc_crc32) over the table after its header.
  const uint32_t stored = get32(t.data() + kCrcAt);
  const uint32_t computed =
      uint32_t(crc32(0L, t.data() + kHeaderBytes, uInt(t.size() - kHeaderBytes)));
  if (stored != computed)
    fail("D400 coefficients table: CRC-32 %08x, the bytes give %08x", stored, computed);

  const RectResolution* entry = &kRectResolutions[0];  // 1920x1080: scaled for other sizes
  for (const RectResolution& r : kRectResolutions)
    if (r.width == width && r.height == height) entry = &r;
  const uint8_t* p = t.data() + kRectAt + size_t(entry->index) * 16;
  float fx = getf(p), fy = getf(p + 4), px = getf(p + 8), py = getf(p + 12);
  // DS5U units leave the table unset (fx == fy and ppx == ppy); librealsense then assumes an
  // ideal camera of focal length 1.5 widths, centred, before any scaling (so a size not in the
  // table is scaled twice, as it is there).
  if (fx == fy && px == py) {
    fx = fy = 1.5f * float(width);
    px = 0.5f * float(width);
    py = 0.5f * float(height);
  }
  D400Calibration cal;
  CameraIntrinsics& k = cal.intrinsics;
  k.width = width;
  k.height = height;
  // An entry of the asked size scales by exactly 1.
  const double sx = double(width) / entry->width, sy = double(height) / entry->height;
  k.fx = fx * sx;
  k.fy = fy * sy;
  k.cx = px * sx;
  k.cy = py * sy;
  if (!k.valid() || !std::isfinite(k.fx) || !std::isfinite(k.fy) || !std::isfinite(k.cx) ||
      !std::isfinite(k.cy))
    fail("D400 coefficients table: no usable intrinsics for %dx%d (fx %g, fy %g)", width, height,
         k.fx, k.fy);
  cal.baseline_mm = std::fabs(getf(t.data() + kBaselineAt));
  return cal;
}

}  // namespace hida::sensor
