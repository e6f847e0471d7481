// Integer grid cells of 3D points and a flat open-addressing map from cell to a dense id: the
// neighbour structure behind perception's downsampling, outlier removal and clustering ball
// query, the tracker's voxel map and the training tool's label transfer.
// (A std::unordered_map costs ~4x more per lookup here, on millions of lookups.)
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>
#include <Eigen/Core>

namespace hida {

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
    if (cap <= slots_.size()) return;
    std::vector<Slot> old = std::move(slots_);
    slots_.assign(cap, Slot{kEmpty, -1});
    shift_ = 64 - __builtin_ctzll(cap);
    for (const Slot& s : old)
      if (s.key != kEmpty) slots_[probe_free(s.key)] = s;
  }

  // Id of the cell (dense, in first-insertion order); inserts it with id size() if absent.
  int32_t find_or_insert(uint64_t key) {
    if ((size_ + 1) * 2 > slots_.size()) reserve(size_ + 1);
    const size_t mask = slots_.size() - 1;
    for (size_t i = hash(key);; i = (i + 1) & mask) {
      Slot& s = slots_[i];
      if (s.key == key) return s.id;
      if (s.key == kEmpty) {
        s = Slot{key, int32_t(size_)};
        return int32_t(size_++);
      }
    }
  }

  int32_t find(uint64_t key) const {
    const size_t mask = slots_.size() - 1;
    for (size_t i = hash(key);; i = (i + 1) & mask) {
      const Slot& s = slots_[i];
      if (s.key == key) return s.id;
      if (s.key == kEmpty) return -1;
    }
  }

  size_t size() const { return size_; }

 private:
  struct Slot {  // key and id side by side: one cache line per probe
    uint64_t key;
    int32_t id;
  };
  static constexpr uint64_t kEmpty = ~uint64_t(0);  // cell_key never produces it
  size_t hash(uint64_t k) const { return size_t((k * 0x9E3779B97F4A7C15ull) >> shift_); }
  size_t probe_free(uint64_t key) const {
    const size_t mask = slots_.size() - 1;
    size_t i = hash(key);
    while (slots_[i].key != kEmpty) i = (i + 1) & mask;
    return i;
  }
  std::vector<Slot> slots_;
  int shift_ = 60;
  size_t size_ = 0;
};

// Points bucketed by cell: cell id per point, and per cell its points in ascending index order.
struct CellBuckets {
  CellMap map;
  std::vector<Cell> cells;  // per cell id
  std::vector<int32_t> cell_of_point;
  std::vector<uint32_t> start;  // cells.size() + 1 offsets into `points`
  std::vector<uint32_t> points;

  // `indices`: the points to bucket (ascending); xyz indexed by them.
  void build(const std::vector<Eigen::Vector3f>& xyz, const std::vector<uint32_t>& indices,
             float cell_size) {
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
    for (size_t k = 0; k < indices.size(); ++k)
      points[fillp[size_t(cell_of_point[k])]++] = uint32_t(k);
  }
};

}  // namespace hida
