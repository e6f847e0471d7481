// UsbWatch: the USB side of a live RealSense camera, over libusb. Hot-plug events replace
// polling for video nodes, so a camera plugged back in is reopened at once instead of after the
// read loop's back-off; libusb_reset_device is the recovery for a camera that stopped streaming
// (as librealsense does it), since reopening V4L2 alone does not wake a wedged L515 or D400.
#include <libusb.h>

#include <algorithm>
#include <charconv>
#include <condition_variable>
#include <mutex>
#include <thread>

#include "hida/core/log.hpp"
#include "hida/sensor/sensor.hpp"
#include "v4l2.hpp"

namespace hida::sensor {

namespace {

constexpr int kIntelVendor = 0x8086;

// Whole text as a decimal number in [lo, hi].
std::optional<int> parse_int(std::string_view text, int lo, int hi) {
  int v = 0;
  const auto [end, err] = std::from_chars(text.data(), text.data() + text.size(), v);
  if (err != std::errc{} || end != text.data() + text.size() || v < lo || v > hi)
    return std::nullopt;
  return v;
}

}  // namespace

std::optional<UsbPort> parse_usb_port(const std::string& text) {
  const size_t dash = text.find('-');
  if (dash == std::string::npos) return std::nullopt;
  UsbPort port;
  const auto bus = parse_int(std::string_view(text).substr(0, dash), 0, 255);
  if (!bus) return std::nullopt;
  port.bus = *bus;
  std::string_view rest = std::string_view(text).substr(dash + 1);
  // USB 3 allows a chain of at most 7 hubs (libusb_get_port_numbers' limit).
  while (port.ports.size() < 7) {
    const size_t dot = rest.find('.');
    const auto p = parse_int(rest.substr(0, dot), 1, 255);
    if (!p) return std::nullopt;
    port.ports.push_back(*p);
    if (dot == std::string_view::npos) return port;
    rest = rest.substr(dot + 1);
  }
  return std::nullopt;
}

struct UsbWatch::Impl {
  libusb_context* context = nullptr;
  libusb_hotplug_callback_handle callback{};
  bool hotplug = false;
  std::mutex mutex;
  std::condition_variable_any changed;
  uint64_t changes = 0;  // guarded by mutex
  std::jthread events;   // runs libusb's event handling, which calls on_hotplug

  static int LIBUSB_CALL on_hotplug(libusb_context*, libusb_device* device,
                                    libusb_hotplug_event event, void* user) {
    libusb_device_descriptor d{};
    if (libusb_get_device_descriptor(device, &d) != 0 || !camera_family(d.idProduct)) return 0;
    auto* self = static_cast<Impl*>(user);
    log::notice("usb: %s %04x:%04x on bus %d",
                event == LIBUSB_HOTPLUG_EVENT_DEVICE_ARRIVED ? "camera arrived" : "camera left",
                d.idVendor, d.idProduct, libusb_get_bus_number(device));
    {
      std::lock_guard lock(self->mutex);
      ++self->changes;
    }
    self->changed.notify_all();
    return 0;  // stay registered
  }
};

UsbWatch::UsbWatch() : impl_(std::make_unique<Impl>()) {
  if (const int rc = libusb_init(&impl_->context); rc != 0) {
    log::notice("usb: no hot-plug events (%s); reconnects back off", libusb_strerror(rc));
    impl_->context = nullptr;
    return;
  }
  if (!libusb_has_capability(LIBUSB_CAP_HAS_HOTPLUG)) {
    log::notice("usb: this libusb has no hot-plug support; reconnects back off");
    return;
  }
  const int rc = libusb_hotplug_register_callback(
      impl_->context,
      libusb_hotplug_event(LIBUSB_HOTPLUG_EVENT_DEVICE_ARRIVED | LIBUSB_HOTPLUG_EVENT_DEVICE_LEFT),
      LIBUSB_HOTPLUG_NO_FLAGS, kIntelVendor, LIBUSB_HOTPLUG_MATCH_ANY, LIBUSB_HOTPLUG_MATCH_ANY,
      &Impl::on_hotplug, impl_.get(), &impl_->callback);
  if (rc != LIBUSB_SUCCESS) {
    log::notice("usb: no hot-plug events (%s); reconnects back off", libusb_strerror(rc));
    return;
  }
  impl_->hotplug = true;
  impl_->events = std::jthread([impl = impl_.get()](std::stop_token stop) {
    // Each call returns within the timeout, so the stop request is seen within 0.2 s.
    timeval timeout{0, 200'000};
    while (!stop.stop_requested())
      libusb_handle_events_timeout_completed(impl->context, &timeout, nullptr);
  });
}

UsbWatch::~UsbWatch() {
  if (impl_->hotplug) {
    impl_->events.request_stop();
    impl_->events.join();
    libusb_hotplug_deregister_callback(impl_->context, impl_->callback);
  }
  if (impl_->context) libusb_exit(impl_->context);
}

bool UsbWatch::available() const { return impl_->hotplug; }

uint64_t UsbWatch::changes() const {
  std::lock_guard lock(impl_->mutex);
  return impl_->changes;
}

bool UsbWatch::wait_for_change(std::stop_token& stop, uint64_t since,
                               std::chrono::milliseconds timeout) {
  std::unique_lock lock(impl_->mutex);
  return impl_->changed.wait_for(lock, stop, timeout, [&] { return impl_->changes != since; });
}

bool UsbWatch::reset(const std::string& usb_port) {
  const auto want = parse_usb_port(usb_port);
  if (!want) {
    log::warn("usb: cannot reset '%s': not a USB port name", usb_port.c_str());
    return false;
  }
  if (!impl_->context) {
    log::warn("usb: cannot reset %s: libusb is unavailable", usb_port.c_str());
    return false;
  }
  libusb_device** list = nullptr;
  const ssize_t n = libusb_get_device_list(impl_->context, &list);
  if (n < 0) {
    log::warn("usb: cannot reset %s: %s", usb_port.c_str(), libusb_strerror(int(n)));
    return false;
  }
  bool done = false;
  std::string why = "no such device";
  for (ssize_t i = 0; i < n && !done; ++i) {
    uint8_t ports[7];
    const int depth = libusb_get_port_numbers(list[i], ports, sizeof ports);
    if (libusb_get_bus_number(list[i]) != want->bus || depth != int(want->ports.size()) ||
        !std::equal(want->ports.begin(), want->ports.end(), ports))
      continue;
    libusb_device_handle* handle = nullptr;
    if (const int rc = libusb_open(list[i], &handle); rc != 0) {
      why = libusb_strerror(rc);
      break;
    }
    // NOT_FOUND after a reset means the device re-enumerated: that is the point of it.
    const int rc = libusb_reset_device(handle);
    done = rc == 0 || rc == LIBUSB_ERROR_NOT_FOUND;
    if (!done) why = libusb_strerror(rc);
    libusb_close(handle);
  }
  libusb_free_device_list(list, 1);
  if (!done) log::warn("usb: cannot reset %s: %s", usb_port.c_str(), why.c_str());
  return done;
}

}  // namespace hida::sensor
