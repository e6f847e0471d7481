// FrameRing: lock-free SPSC hand-over of preallocated frames with drop-oldest.
//
// Slots (capacity + 2 of them) circulate between three owners: the producer (one write slot),
// the queue (up to `capacity` indices in queue_[head..tail)), and the consumer (one slot while it
// copies out), with free_ carrying copied-out slots back to the producer. Both sides take from the
// queue by a CAS on head_: the consumer to read, the producer to drop the oldest when the queue is
// full. Whoever wins the CAS owns that slot, so a frame is never read while being overwritten.
// Counting: after the producer pushes, queued <= capacity and the consumer holds <= 1, so with
// capacity + 2 slots free_ always has one for the producer's next write.
#include <climits>
#include <linux/futex.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <ctime>

#include "hida/core/error.hpp"
#include "hida/sensor/sensor.hpp"

namespace hida::sensor {

namespace {

void futex_wait(std::atomic<uint32_t>& word, uint32_t expected, std::chrono::nanoseconds timeout) {
  static_assert(sizeof(std::atomic<uint32_t>) == sizeof(uint32_t));
  timespec ts{};
  ts.tv_sec = timeout.count() / 1000000000;
  ts.tv_nsec = timeout.count() % 1000000000;
  syscall(SYS_futex, reinterpret_cast<uint32_t*>(&word), FUTEX_WAIT_PRIVATE, expected, &ts, nullptr,
          0);
}

void futex_wake(std::atomic<uint32_t>& word) {
  syscall(SYS_futex, reinterpret_cast<uint32_t*>(&word), FUTEX_WAKE_PRIVATE, INT_MAX, nullptr,
          nullptr, 0);
}

}  // namespace

const char* to_string(ReadStatus s) {
  switch (s) {
    case ReadStatus::frame: return "frame";
    case ReadStatus::timeout: return "timeout";
    case ReadStatus::end: return "end";
    case ReadStatus::fault: return "fault";
  }
  return "?";
}

FrameRing::FrameRing(size_t capacity, int width, int height, bool with_rgb, size_t imu_capacity)
    : capacity_(capacity),
      slots_(capacity + 2),
      queue_(capacity),
      free_(capacity + 2),
      imu_(std::max<size_t>(imu_capacity, 1)) {
  if (capacity < 1) fail("FrameRing: capacity must be at least 1");
  for (auto& s : slots_) s.resize(width, height, with_rgb);
  // Slot 0 is the producer's; every other slot starts on the free list.
  write_index_ = 0;
  for (uint32_t i = 1; i < slots_.size(); ++i) free_[i - 1].store(i, std::memory_order_relaxed);
  free_tail_.store(slots_.size() - 1, std::memory_order_relaxed);
}

bool FrameRing::try_take(uint32_t& slot) {
  uint64_t h = head_.load(std::memory_order_seq_cst);
  while (h != tail_.load(std::memory_order_seq_cst)) {
    const uint32_t s = queue_[h % capacity_].load(std::memory_order_relaxed);
    if (head_.compare_exchange_weak(h, h + 1, std::memory_order_seq_cst)) {
      slot = s;
      return true;
    }
  }
  return false;
}

void FrameRing::publish() {
  const uint64_t t = tail_.load(std::memory_order_relaxed);  // only this thread writes tail_
  uint32_t next = 0;
  bool have_next = false;
  while (t - head_.load(std::memory_order_seq_cst) >= capacity_) {
    // Full: drop the oldest. Losing the CAS means the consumer just made room.
    if (try_take(next)) {
      have_next = true;
      dropped_.fetch_add(1, std::memory_order_relaxed);
      break;
    }
  }
  queue_[t % capacity_].store(write_index_, std::memory_order_relaxed);
  tail_.store(t + 1, std::memory_order_seq_cst);
  published_.fetch_add(1, std::memory_order_relaxed);
  if (!have_next) {
    // Never empty here (see the counting argument at the top); the acquire pairs with the
    // consumer's release so its copy-out finished before we overwrite the slot.
    const uint64_t fh = free_head_.load(std::memory_order_relaxed);
    (void)free_tail_.load(std::memory_order_acquire);
    next = free_[fh % free_.size()].load(std::memory_order_relaxed);
    free_head_.store(fh + 1, std::memory_order_relaxed);
  }
  write_index_ = next;
  wake();
}

void FrameRing::push(const DepthFrame& frame) {
  DepthFrame& slot = write_slot();
  slot.timestamp_ns = frame.timestamp_ns;
  slot.sequence = frame.sequence;
  slot.width = frame.width;
  slot.height = frame.height;
  slot.depth_unit = frame.depth_unit;
  slot.intrinsics = frame.intrinsics;
  slot.depth.assign(frame.depth.begin(), frame.depth.end());
  slot.rgb.assign(frame.rgb.begin(), frame.rgb.end());
  publish();
}

void FrameRing::push_imu(std::span<const ImuSample> samples) {
  uint64_t t = imu_tail_.load(std::memory_order_relaxed);
  for (const ImuSample& s : samples) {
    if (t - imu_head_.load(std::memory_order_acquire) >= imu_.size()) {
      imu_dropped_.fetch_add(1, std::memory_order_relaxed);
      continue;
    }
    imu_[t % imu_.size()] = s;
    ++t;
    imu_tail_.store(t, std::memory_order_release);
  }
}

void FrameRing::close() {
  closed_.store(true, std::memory_order_seq_cst);
  wake();
}

void FrameRing::wake() {
  signal_.fetch_add(1, std::memory_order_seq_cst);
  if (waiting_.load(std::memory_order_seq_cst)) futex_wake(signal_);
}

void FrameRing::wake_producer() {
  room_signal_.fetch_add(1, std::memory_order_seq_cst);
  if (producer_waiting_.load(std::memory_order_seq_cst)) futex_wake(room_signal_);
}

// The mirror of pop()'s wait: the consumer bumps room_signal_ after taking a frame, and wakes the
// futex only when the producer said it sleeps, so lossy use pays one atomic add per frame.
bool FrameRing::wait_for_room(std::chrono::milliseconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  for (;;) {
    const uint32_t seen = room_signal_.load(std::memory_order_seq_cst);
    if (size() < capacity_) return true;
    const auto left = deadline - std::chrono::steady_clock::now();
    if (left <= std::chrono::nanoseconds::zero()) return false;
    producer_waiting_.store(true, std::memory_order_seq_cst);
    if (size() >= capacity_) futex_wait(room_signal_, seen, left);
    producer_waiting_.store(false, std::memory_order_seq_cst);
  }
}

ReadStatus FrameRing::pop(DepthFrame& out, std::vector<ImuSample>& imu,
                          std::chrono::milliseconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  uint32_t slot = 0;
  for (;;) {
    const uint32_t seen = signal_.load(std::memory_order_seq_cst);
    if (try_take(slot)) break;
    if (closed_.load(std::memory_order_seq_cst)) {
      if (try_take(slot)) break;  // a frame published just before close()
      return ReadStatus::end;
    }
    const auto left = deadline - std::chrono::steady_clock::now();
    if (left <= std::chrono::nanoseconds::zero()) return ReadStatus::timeout;
    waiting_.store(true, std::memory_order_seq_cst);
    if (head_.load(std::memory_order_seq_cst) == tail_.load(std::memory_order_seq_cst) &&
        !closed_.load(std::memory_order_seq_cst))
      futex_wait(signal_, seen, left);
    waiting_.store(false, std::memory_order_seq_cst);
  }

  const DepthFrame& f = slots_[slot];
  out.timestamp_ns = f.timestamp_ns;
  out.sequence = f.sequence;
  out.width = f.width;
  out.height = f.height;
  out.depth_unit = f.depth_unit;
  out.intrinsics = f.intrinsics;
  out.depth.assign(f.depth.begin(), f.depth.end());
  out.rgb.assign(f.rgb.begin(), f.rgb.end());
  const int64_t stamp = f.timestamp_ns;

  // Hand the slot back to the producer.
  const uint64_t ft = free_tail_.load(std::memory_order_relaxed);
  free_[ft % free_.size()].store(slot, std::memory_order_relaxed);
  free_tail_.store(ft + 1, std::memory_order_release);
  popped_.fetch_add(1, std::memory_order_relaxed);
  wake_producer();

  // IMU samples up to this frame; later ones wait for the next frame.
  uint64_t h = imu_head_.load(std::memory_order_relaxed);
  const uint64_t t = imu_tail_.load(std::memory_order_acquire);
  while (h != t && imu_[h % imu_.size()].timestamp_ns <= stamp)
    imu.push_back(imu_[h++ % imu_.size()]);
  imu_head_.store(h, std::memory_order_release);
  return ReadStatus::frame;
}

FrameRing::Stats FrameRing::stats() const {
  return {published_.load(), popped_.load(), dropped_.load(), imu_dropped_.load()};
}

size_t FrameRing::size() const {
  const uint64_t h = head_.load(), t = tail_.load();
  return t > h ? size_t(t - h) : 0;
}

}  // namespace hida::sensor
