// A thread's sign of life for the watchdog: the thread calls beat() each time round its loop,
// anyone reads age_s(). One atomic, no locks, so it is cheap enough for a 20 ms audio loop.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>

namespace hida {

class Heartbeat {
 public:
  Heartbeat() { beat(); }
  void beat() { ns_.store(now_ns(), std::memory_order_relaxed); }
  double age_s() const { return double(now_ns() - ns_.load(std::memory_order_relaxed)) * 1e-9; }

 private:
  static int64_t now_ns() {
    return std::chrono::duration_cast<std::chrono::nanoseconds>(
               std::chrono::steady_clock::now().time_since_epoch())
        .count();
  }
  std::atomic<int64_t> ns_{0};
};

}  // namespace hida
