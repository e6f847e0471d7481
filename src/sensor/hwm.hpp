// HWM, the vendor-command channel of RealSense cameras (sensor.md section 3): 1024-byte packets
// over the depth node's UVC extension unit, and the calibration tables read over it. Pure
// functions over bytes; every malformed reply is a hida::Error naming what is wrong.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "hida/core/intrinsics.hpp"

namespace hida::sensor {

constexpr size_t kHwmPacket = 1024;
// GVD (device details, both families), L515 DPT_INTRINSICS_FULL_GET and free-fall detection, and
// D400 GETINTCAL (read a calibration table, parameter 1 = the table id).
constexpr uint32_t kHwmGvd = 0x10, kHwmDepthIntrinsics = 0x7F, kHwmFallDetect = 0x9D,
                   kHwmGetCalibrationTable = 0x15;
constexpr uint32_t kD400CoefficientsTable = 25;  // the depth (left imager, rectified) table

std::vector<uint8_t> hwm_request(uint32_t opcode, uint32_t p1 = 0, uint32_t p2 = 0, uint32_t p3 = 0,
                                 uint32_t p4 = 0, std::span<const uint8_t> data = {});
// Validates a 1024-byte GET_CUR reply to `opcode` and returns its payload (after the echo).
// Throws hida::Error on a length past the packet, a short reply, or an error code.
std::span<const uint8_t> hwm_payload(std::span<const uint8_t> reply, uint32_t opcode);
const char* hwm_error_name(int32_t code);

// "major.minor.patch.build" from a GVD payload (bytes 12-15, most significant last, as both the
// L500 and D400 layouts place it).
std::string firmware_version(std::span<const uint8_t> gvd_payload);

// L515 depth calibration from DPT_INTRINSICS_FULL_GET (0x7F) for an output of `width`x`height`.
struct DepthCalibration {
  CameraIntrinsics intrinsics;
  float depth_unit = 0;  // 0.001 / znorm of the first resolution's world model
};
DepthCalibration parse_depth_intrinsics(std::span<const uint8_t> payload, int width, int height);

// D400 depth intrinsics from the coefficients table (GETINTCAL 25), as librealsense derives them:
// the rectified fx, fy, ppx, ppy stored for `width`x`height`, or those of 1920x1080 scaled when
// the table has no entry for it; no distortion (rectified depth defines the camera). The table's
// CRC-32 must match. `baseline_mm` is the stereo baseline, for the log.
struct D400Calibration {
  CameraIntrinsics intrinsics;
  float baseline_mm = 0;
};
D400Calibration parse_d400_coefficients(std::span<const uint8_t> table, int width, int height);

}  // namespace hida::sensor
