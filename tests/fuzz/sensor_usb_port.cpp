// libFuzzer: a USB port name as sysfs gives it ("2-1.3"): parsed, or refused, never a crash; what
// parses names a bus and a chain of 1 to 7 ports, each in range.
#include <cstdint>
#include <cstdlib>
#include <string>

#include "hida/sensor/sensor.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  if (const auto port = hida::sensor::parse_usb_port(text)) {
    if (port->bus < 0 || port->bus > 255 || port->ports.empty() || port->ports.size() > 7)
      std::abort();
    for (int p : port->ports)
      if (p < 1 || p > 255) std::abort();
  }
  return 0;
}
