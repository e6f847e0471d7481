#include "hida/core/instance.hpp"

#include <map>
#include <unordered_map>

#include "hida/core/labels.hpp"

namespace hida {

std::vector<Instance> instances_from_labels(const PointCloud& cloud) {
  std::vector<Instance> out;
  if (!cloud.has_labels()) return out;
  std::map<int32_t, Instance> by_id;  // ordered: deterministic instance order
  std::map<int32_t, std::unordered_map<int32_t, size_t>> votes;
  for (size_t i = 0; i < cloud.size(); ++i) {
    const int32_t id = cloud.instance[i];
    if (id <= 0) continue;
    by_id[id].points.push_back(uint32_t(i));
    ++votes[id][cloud.semantic[i]];
  }
  for (auto& [id, inst] : by_id) {
    int32_t best = 0;
    size_t best_n = 0;
    for (auto [label, n] : votes[id])
      if (n > best_n || (n == best_n && label < best)) best = label, best_n = n;
    const int c = class_from_nyu40(best);
    if (c < 0 || !is_instance_class(c)) continue;
    inst.class_index = c;
    inst.score = 1.f;
    out.push_back(std::move(inst));
  }
  return out;
}

}  // namespace hida
