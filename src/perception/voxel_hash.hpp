// Integer grid cells of 3D points and a flat open-addressing map from cell to a dense id: the
// neighbour structure behind downsampling, outlier removal and the clustering ball query.
// (A std::unordered_map costs ~4x more per lookup here, on millions of lookups.)
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>
#include <Eigen/Core>

namespace hida::perception {

struct Cell {
  int32_t x, y, z;
};

// 21 bits per axis; coordinates beyond +-2^20 cells are clamped (points that far apart are
// never neighbours at the cell sizes used here, and clamping keeps the key well defined).
inline uint64_t cell_key(int32_t x, int32_t y, int32_t z) {
  static constexpr int32_t lim = (1 << 20) - 1;
  auto enc = [](int32_t v) { return uint64_t(uint32_t(std::clamp(v, -lim, lim) + (1 << 20))); };
  return enc(x) | (enc(y) << 21) | (enc(z) << 42);
}

inline Cell cell_of(const Eigen::Vector3f& p, float inv_size) {
  auto c = [&](float v) {
    const float f = std::floor(v * inv_size);
    return int32_t(std::clamp(f, -2.0e9f, 2.0e9f));  // finite input assumed; clamp guards the cast
  };
  return {c(p.x()), c(p.y()), c(p.z())};
}

class CellMap {
 public:
  explicit CellMap(size_t expected = 0) { reserve(expected); }

  void reserve(size_t n) {
    size_t cap = 16;
    while (cap < n * 2) cap <<= 1;
    if (cap <= keys_.size()) return;
    std::vector<uint64_t> old_keys = std::move(keys_);
    std::vector<int32_t> old_vals = std::move(vals_);
    keys_.assign(cap, kEmpty);
    vals_.assign(cap, -1);
    mask_ = cap - 1;
    for (size_t i = 0; i < old_keys.size(); ++i)
      if (old_keys[i] != kEmpty) insert_new(old_keys[i], old_vals[i]);
  }

  // Id of the cell (dense, in first-insertion order); inserts it with id size() if absent.
  int32_t find_or_insert(uint64_t key) {
    if ((size_ + 1) * 2 > keys_.size()) reserve(size_ + 1);
    size_t slot = hash(key) & mask_;
    while (true) {
      if (keys_[slot] == key) return vals_[slot];
      if (keys_[slot] == kEmpty) {
        keys_[slot] = key;
        vals_[slot] = int32_t(size_);
        return int32_t(size_++);
      }
      slot = (slot + 1) & mask_;
    }
  }

  int32_t find(uint64_t key) const {
    size_t slot = hash(key) & mask_;
    while (true) {
      if (keys_[slot] == key) return vals_[slot];
      if (keys_[slot] == kEmpty) return -1;
      slot = (slot + 1) & mask_;
    }
  }

  size_t size() const { return size_; }

 private:
  static constexpr uint64_t kEmpty = ~uint64_t(0);  // cell_key never produces it
  static size_t hash(uint64_t k) { return size_t((k * 0x9E3779B97F4A7C15ull) >> 20); }
  void insert_new(uint64_t key, int32_t val) {
    size_t slot = hash(key) & mask_;
    while (keys_[slot] != kEmpty) slot = (slot + 1) & mask_;
    keys_[slot] = key;
    vals_[slot] = val;
  }
  std::vector<uint64_t> keys_;
  std::vector<int32_t> vals_;
  size_t mask_ = 0, size_ = 0;
};

// Points bucketed by cell: cell id per point, and per cell its points in ascending index order.
struct CellBuckets {
  CellMap map;
  std::vector<Cell> cells;          // per cell id
  std::vector<int32_t> cell_of_point;
  std::vector<uint32_t> start;      // cells.size() + 1 offsets into `points`
  std::vector<uint32_t> points;

  // `indices`: the points to bucket (ascending); xyz indexed by them.
  void build(const std::vector<Eigen::Vector3f>& xyz, const std::vector<uint32_t>& indices, float cell_size) {
    const float inv = 1.0f / cell_size;
    map = CellMap(indices.size() / 2 + 16);
    cells.clear();
    cell_of_point.assign(indices.size(), -1);
    for (size_t k = 0; k < indices.size(); ++k) {
      const Cell c = cell_of(xyz[indices[k]], inv);
      const int32_t id = map.find_or_insert(cell_key(c.x, c.y, c.z));
      if (size_t(id) == cells.size()) cells.push_back(c);
      cell_of_point[k] = id;
    }
    start.assign(cells.size() + 1, 0);
    for (int32_t id : cell_of_point) ++start[size_t(id) + 1];
    for (size_t i = 1; i < start.size(); ++i) start[i] += start[i - 1];
    points.resize(indices.size());
    std::vector<uint32_t> fillp(start.begin(), start.end() - 1);
    for (size_t k = 0; k < indices.size(); ++k) points[fillp[size_t(cell_of_point[k])]++] = uint32_t(k);
  }
};

}  // namespace hida::perception
