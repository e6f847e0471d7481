// libFuzzer: a camera's HWM reply with a calibration table in it. The reply is validated, then the
// payload parsed as the L515 depth intrinsics table and as a D400 coefficients table, at a size
// taken from the input. Each is parsed or refused with hida::Error, never a crash or a read past
// the reply; what parses has positive, finite focal lengths. Every second input gets its D400 CRC
// made right first, so the fuzzer reaches past the checksum.
#include <zlib.h>

#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <vector>

#include "hida/core/error.hpp"
#include "sensor/hwm.hpp"

namespace {

void check(const hida::CameraIntrinsics& k) {
  if (!(k.fx > 0) || !(k.fy > 0) || !std::isfinite(k.fx) || !std::isfinite(k.fy)) std::abort();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace hida::sensor;
  if (size < 3) return 0;
  const int width = data[0] * 8, height = data[1] * 6;  // 640x480 at 80, 80
  const bool seal = data[2] & 1;
  // The rest is a reply packet: the opcode echo, the payload, the length at byte 1020.
  std::vector<uint8_t> reply(data + 3, data + size);
  reply.resize(kHwmPacket, 0);
  for (uint32_t opcode : {kHwmDepthIntrinsics, kHwmGetCalibrationTable}) {
    std::memcpy(reply.data(), &opcode, 4);
    try {
      const auto payload = hwm_payload(reply, opcode);
      if (opcode == kHwmDepthIntrinsics) {
        const DepthCalibration cal = parse_depth_intrinsics(payload, width, height);
        check(cal.intrinsics);
        if (!(cal.depth_unit > 0)) std::abort();
      } else {
        std::vector<uint8_t> table(payload.begin(), payload.end());
        if (seal && table.size() >= 16) {
          const uint32_t crc = uint32_t(crc32(0L, table.data() + 16, uInt(table.size() - 16)));
          std::memcpy(table.data() + 12, &crc, 4);
        }
        check(parse_d400_coefficients(table, width, height).intrinsics);
      }
    } catch (const hida::Error&) {}
  }
  return 0;
}
