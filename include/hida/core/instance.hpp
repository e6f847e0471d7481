// A recognised object: what perception produces and guidance consumes.
#pragma once

#include <cstdint>
#include <vector>

#include "hida/core/point_cloud.hpp"

namespace hida {

struct Instance {
  int class_index = -1;          // index into kClasses (labels.hpp)
  float score = 0.f;             // confidence in [0, 1]
  std::vector<uint32_t> points;  // indices into the cloud the instance was found in
};

// Instances implied by a labelled cloud's per-point (semantic, instance) arrays: one per
// distinct non-zero instance id whose majority NYU40 id is an instance class (not wall/floor,
// inside the benchmark's 20), score 1. This is ground truth for tests and the oracle paths.
std::vector<Instance> instances_from_labels(const PointCloud& cloud);

}  // namespace hida
