// A small blocking queue with a fixed capacity, for events between threads. Full: push() either
// drops the oldest item (events where the newest matters, counted) or refuses the new one.
// pop() waits with a timeout; close() wakes every waiter for shutdown. No busy waiting.
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <mutex>
#include <optional>

namespace hida {

template <typename T>
class BoundedQueue {
 public:
  enum class WhenFull { drop_oldest, refuse };

  explicit BoundedQueue(size_t capacity, WhenFull when_full = WhenFull::drop_oldest)
      : capacity_(capacity ? capacity : 1), when_full_(when_full) {}

  // Returns false if the item was refused (full in refuse mode, or closed).
  bool push(T item) {
    {
      std::lock_guard lock(mutex_);
      if (closed_) return false;
      if (items_.size() >= capacity_) {
        ++dropped_;
        if (when_full_ == WhenFull::refuse) return false;
        items_.pop_front();
      }
      items_.push_back(std::move(item));
    }
    ready_.notify_one();
    return true;
  }

  // Waits up to `timeout` for an item; nullopt on timeout or when closed and empty.
  std::optional<T> pop(std::chrono::milliseconds timeout) {
    std::unique_lock lock(mutex_);
    if (!ready_.wait_for(lock, timeout, [&] { return !items_.empty() || closed_; }))
      return std::nullopt;
    if (items_.empty()) return std::nullopt;
    T item = std::move(items_.front());
    items_.pop_front();
    return item;
  }

  std::optional<T> try_pop() { return pop(std::chrono::milliseconds(0)); }

  void close() {
    {
      std::lock_guard lock(mutex_);
      closed_ = true;
    }
    ready_.notify_all();
  }

  bool closed() const {
    std::lock_guard lock(mutex_);
    return closed_;
  }
  size_t size() const {
    std::lock_guard lock(mutex_);
    return items_.size();
  }
  uint64_t dropped() const {
    std::lock_guard lock(mutex_);
    return dropped_;
  }

 private:
  mutable std::mutex mutex_;
  std::condition_variable ready_;
  std::deque<T> items_;
  const size_t capacity_;
  const WhenFull when_full_;
  uint64_t dropped_ = 0;
  bool closed_ = false;
};

}  // namespace hida
