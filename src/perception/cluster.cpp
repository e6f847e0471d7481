// PointGroup's clustering (network.md sec. 4) and test-time selection (sec. 5).
#include <algorithm>
#include <array>
#include <cmath>
#include <thread>
#include <unordered_map>

#include "hida/core/error.hpp"
#include "hida/core/labels.hpp"
#include "hida/core/voxel_hash.hpp"
#include "hida/perception/perception.hpp"

namespace hida::perception {
namespace {

// Ball query + same-class BFS on one coordinate set. Candidates are the points whose class is
// not wall/floor, in ascending index order. Each candidate's neighbours are the candidates
// within radius (strict), the first max_neighbours of them in index order (PointGroup's cap,
// which matters on the shifted set where points pile up at the centres).
std::vector<std::vector<uint32_t>> cluster_set(const std::vector<Eigen::Vector3f>& pts,
                                               const std::vector<int8_t>& cls, float radius_m,
                                               const ClusterOptions& opt) {
  std::vector<uint32_t> cand;  // candidate k -> point index
  for (size_t i = 0; i < pts.size(); ++i)
    if (cls[i] >= 0 && is_instance_class(cls[i])) cand.push_back(uint32_t(i));
  std::vector<std::vector<uint32_t>> clusters;
  if (cand.empty()) return clusters;

  // Cells of twice the radius: a ball of the radius meets at most 2 cells per axis, picked by
  // which half of its cell the point lies in, so 8 cells are searched instead of 27.
  const float r = radius_m, r2 = r * r, cell = 2 * r, inv = 1.0f / cell;
  const size_t n = cand.size();
  std::vector<Eigen::Vector3f> cp(n);
  for (size_t k = 0; k < n; ++k) cp[k] = pts[cand[k]];
  std::vector<uint32_t> local(n);
  for (size_t k = 0; k < n; ++k) local[k] = uint32_t(k);
  CellBuckets b;
  b.build(cp, local, cell);
  // What a query reads, per slot of b.points (cell by cell, ascending candidate within a cell):
  // scanning a cell then reads memory in sequence instead of jumping through the cloud, which
  // is most of the cost of a query.
  std::vector<Eigen::Vector3f> slot_xyz(n);
  std::vector<int8_t> slot_label(n), label_of(n);
  std::vector<uint32_t> slot_of(n);
  for (size_t s = 0; s < n; ++s) {
    const uint32_t k = b.points[s];
    slot_xyz[s] = cp[k];
    slot_label[s] = label_of[k] = cls[cand[k]];
    slot_of[k] = uint32_t(s);
  }
  // BFS state. A query that cannot hit the cap needs only the unvisited points of its class, so
  // each cell keeps its unvisited slots at the front of its part of `live` (a visit swaps its
  // slot out to the back), and such a query reads those alone.
  std::vector<uint8_t> visited(n, 0);
  std::vector<uint32_t> live(n), live_pos(n), unvisited_in_cell(b.cells.size());
  for (size_t s = 0; s < n; ++s) live[s] = live_pos[s] = uint32_t(s);
  for (size_t id = 0; id < b.cells.size(); ++id)
    unvisited_in_cell[id] = b.start[id + 1] - b.start[id];
  auto visit = [&](uint32_t k) {
    visited[k] = 1;
    const size_t id = size_t(b.cell_of_point[k]);
    const uint32_t s = slot_of[k], last = b.start[id] + --unvisited_in_cell[id];
    const uint32_t at = live_pos[s], other = live[last];
    live[at] = other;
    live_pos[other] = at;
    live[last] = s;
    live_pos[s] = last;
  };

  const size_t cap = size_t(std::max(1, opt.max_neighbours));
  // A query's hits are written without a branch (store, then advance by the test's outcome):
  // whether a point is a hit is unpredictable, and mispredicted branches cost more than tests.
  std::vector<uint32_t> hits(n + 1);  // room for every candidate
  size_t n_hits = 0;
  struct Range {
    uint32_t begin, end;
    int32_t cell;
  };  // slots [begin, end) of one cell
  Range ranges[8];
  // A dense query's hits, remembered when every point it tested lay within the radius: the next
  // query of the same class that selects the same cells, and whose ball holds the box of those
  // points, gets exactly the same hits -- all visited already, so it can add nothing. This is
  // what makes a pile (thousands of shifted points at one centre) linear instead of
  // cap x pile size, without changing PointGroup's result.
  struct DenseMemo {
    bool valid = false;
    int8_t label = -1;
    int n_ranges = 0;
    uint32_t begins[8];
    Eigen::Vector3f lo, hi;
  } memo;
  // The 8 cells a query searches depend only on its own cell and on which half of it the point
  // lies in per axis, so each (cell, octant)'s cells are looked up in the map once, when first
  // needed: the lookups cost more than the scans where the cells hold few points.
  constexpr int32_t kNotLookedUp = -2;
  std::vector<std::array<int32_t, 8>> search_cells(b.cells.size() * 8);
  for (auto& ids : search_cells) ids[0] = kNotLookedUp;
  auto keep_lowest_cap = [&] {  // PointGroup's first `cap` neighbours in index order
    if (n_hits <= cap) return;
    std::nth_element(hits.begin(), hits.begin() + std::ptrdiff_t(cap),
                     hits.begin() + std::ptrdiff_t(n_hits));
    n_hits = cap;
  };
  auto neighbours = [&](uint32_t k, int8_t label) {
    n_hits = 0;
    const Eigen::Vector3f p = cp[k];
    const int32_t own = b.cell_of_point[k];
    int octant = 0;
    for (int a = 0; a < 3; ++a) octant |= (p[a] * inv - std::floor(p[a] * inv)) < 0.5f ? 0 : 1 << a;
    std::array<int32_t, 8>& ids = search_cells[size_t(own) * 8 + size_t(octant)];
    if (ids[0] == kNotLookedUp) {
      const Cell& c = b.cells[size_t(own)];
      int step[3];
      for (int a = 0; a < 3; ++a) step[a] = octant & (1 << a) ? 1 : -1;
      for (int m = 0; m < 8; ++m)
        ids[size_t(m)] =
            b.map.find(cell_key(c.x + ((m & 1) ? step[0] : 0), c.y + ((m & 2) ? step[1] : 0),
                                c.z + ((m & 4) ? step[2] : 0)));
    }
    int n_ranges = 0;
    size_t total = 0;
    for (const int32_t id : ids) {
      if (id < 0) continue;
      ranges[n_ranges++] = {b.start[size_t(id)], b.start[size_t(id) + 1], id};
      total += b.start[size_t(id) + 1] - b.start[size_t(id)];
    }
    auto within = [&](uint32_t s) { return (slot_xyz[s] - p).squaredNorm() < r2; };
    if (total <= cap) {
      // No cap to apply: the hits that matter are the ones the BFS takes.
      for (int m = 0; m < n_ranges; ++m) {
        const uint32_t* unvisited = live.data() + ranges[m].begin;
        for (uint32_t u = 0, count = unvisited_in_cell[size_t(ranges[m].cell)]; u != count; ++u) {
          const uint32_t s = unvisited[u];
          hits[n_hits] = b.points[s];
          n_hits += (slot_label[s] == label) & within(s);
        }
      }
      return;
    }
    if (total <= cap + cap / 2) {
      for (int m = 0; m < n_ranges; ++m)
        for (uint32_t s = ranges[m].begin; s != ranges[m].end; ++s) {
          hits[n_hits] = b.points[s];
          n_hits += within(s);
        }
      keep_lowest_cap();
      return;
    }
    // Dense pile (shifted points crowd at instance centres): only the lowest indices can be
    // among the first `cap` hits. Each cell list is sorted, so scan all the lists together in
    // blocks of ascending index, and stop after the block that brings the hits to `cap`: every
    // hit of a block precedes every hit of the next, so the lowest `cap` hits are the answer.
    if (memo.valid && memo.label == label && memo.n_ranges == n_ranges) {
      bool same = true;
      for (int m = 0; m < n_ranges && same; ++m) same = memo.begins[m] == ranges[m].begin;
      // Farthest corner of the box from p, per axis.
      const Eigen::Vector3f far = (p - memo.lo).cwiseAbs().cwiseMax((p - memo.hi).cwiseAbs());
      if (same && far.squaredNorm() < r2) return;  // no hits that are new
    }
    uint32_t lo_all = UINT32_MAX, hi_all = 0, cursor[8];
    for (int m = 0; m < n_ranges; ++m) {
      lo_all = std::min(lo_all, b.points[ranges[m].begin]);
      hi_all = std::max(hi_all, b.points[ranges[m].end - 1]);
      cursor[m] = ranges[m].begin;
    }
    // Block ends are guessed from the points' spread over the index span and the share of the
    // tested points that were within the radius; a wrong guess costs time, not exactness.
    const double points_per_index = double(total) / (double(hi_all - lo_all) + 1);
    size_t tested = 0;
    double bound = lo_all;
    while (n_hits < cap && tested < total) {
      const double rate = tested ? std::max(0.05, double(n_hits) / double(tested)) : 1.0;
      const double want = double(cap - n_hits) / rate * 1.125 + 32;
      bound = std::min(double(hi_all) + 1, bound + std::ceil(want / points_per_index));
      const uint32_t end = uint32_t(bound);
      for (int m = 0; m < n_ranges; ++m) {
        uint32_t s = cursor[m];
        for (; s != ranges[m].end && b.points[s] < end; ++s) {
          hits[n_hits] = b.points[s];
          n_hits += within(s);
        }
        tested += s - cursor[m];
        cursor[m] = s;
      }
    }
    memo.valid = n_hits == tested;  // every tested point within the radius
    if (memo.valid) {
      memo.label = label;
      memo.n_ranges = n_ranges;
      memo.lo = memo.hi = cp[hits[0]];
      for (size_t h = 0; h < n_hits; ++h) {
        const uint32_t j = hits[h];
        memo.lo = memo.lo.cwiseMin(cp[j]);
        memo.hi = memo.hi.cwiseMax(cp[j]);
      }
      for (int m = 0; m < n_ranges; ++m) memo.begins[m] = ranges[m].begin;
    }
    keep_lowest_cap();
  };

  std::vector<uint32_t> queue;
  for (uint32_t start = 0; start < n; ++start) {
    if (visited[start]) continue;
    visit(start);
    queue.assign(1, start);
    for (size_t head = 0; head < queue.size(); ++head) {
      const uint32_t k = queue[head];
      const int8_t label = label_of[k];
      neighbours(k, label);
      for (size_t h = 0; h < n_hits; ++h)
        if (const uint32_t j = hits[h]; !visited[j] && label_of[j] == label) {
          visit(j);
          queue.push_back(j);
        }
    }
    if (queue.size() >= size_t(opt.min_points)) {
      std::vector<uint32_t> cluster(queue.size());
      for (size_t q = 0; q < queue.size(); ++q) cluster[q] = cand[queue[q]];
      clusters.push_back(std::move(cluster));
    }
  }
  return clusters;
}

// Groups of two or more shifted-set proposals whose centres (means of their shifted points)
// chain within `centre_distance_m`, each group one proposal, with a point of its majority class
// (ties: the lower class index) moved to its front, where a proposal's class is read.
// Why: the offsets pile an object's points at its centre even where the network splits its
// class -- a desk whose drawer pedestal it calls cabinet, a bathtub's rim it calls bed -- and
// the per-class BFS then cuts the pile into fragments of two classes, none of them the object.
// Linking the shifted points across classes instead (class-agnostic BFS) also bridges
// neighbouring objects through their stray points; centres lie apart unless the fragments
// belong together. Measured in MODEL_CARD.md, "Merged fragments".
std::vector<std::vector<uint32_t>> merged_fragments(
    const std::vector<std::vector<uint32_t>>& shifted_set,
    const std::vector<Eigen::Vector3f>& shifted, const PointPredictions& pred,
    float centre_distance_m) {
  const size_t m = shifted_set.size();
  std::vector<Eigen::Vector3f> centre(m, Eigen::Vector3f::Zero());
  for (size_t k = 0; k < m; ++k) {
    for (uint32_t i : shifted_set[k]) centre[k] += shifted[i];
    centre[k] /= float(shifted_set[k].size());
  }
  std::vector<size_t> root_of(m);  // union-find over the proposals
  for (size_t k = 0; k < m; ++k) root_of[k] = k;
  auto root = [&](size_t k) {
    while (root_of[k] != k) k = root_of[k] = root_of[root_of[k]];
    return k;
  };
  const float d2 = centre_distance_m * centre_distance_m;
  for (size_t a = 0; a < m; ++a)  // a few hundred proposals: all pairs cost less than a grid
    for (size_t b = a + 1; b < m; ++b)
      if ((centre[a] - centre[b]).squaredNorm() < d2) root_of[root(a)] = root(b);
  std::vector<int> fragments(m, 0);
  for (size_t k = 0; k < m; ++k) ++fragments[root(k)];
  std::vector<std::vector<uint32_t>> group(m);  // only the groups that merge copy their points
  for (size_t k = 0; k < m; ++k)
    if (fragments[root(k)] >= 2)
      group[root(k)].insert(group[root(k)].end(), shifted_set[k].begin(), shifted_set[k].end());
  std::vector<std::vector<uint32_t>> merged;
  for (size_t k = 0; k < m; ++k) {
    if (fragments[k] < 2) continue;
    std::array<uint32_t, kNumClasses> votes{};
    for (uint32_t i : group[k]) ++votes[size_t(pred.class_index[i])];
    const auto winner = int8_t(std::max_element(votes.begin(), votes.end()) - votes.begin());
    auto& g = group[k];
    std::swap(g.front(), *std::find_if(g.begin(), g.end(),
                                       [&](uint32_t i) { return pred.class_index[i] == winner; }));
    merged.push_back(std::move(g));
  }
  return merged;
}

void check_predictions(size_t n, const PointPredictions& pred) {
  if (pred.class_index.size() != n || pred.offsets.size() != n)
    fail("perception: %zu classes and %zu offsets for %zu points", pred.class_index.size(),
         pred.offsets.size(), n);
  for (size_t i = 0; i < n; ++i) {
    if (pred.class_index[i] >= kNumClasses)
      fail("perception: class %d at point %zu is out of range", pred.class_index[i], i);
    if (!pred.offsets[i].allFinite()) fail("perception: non-finite offset at point %zu", i);
  }
}

}  // namespace

std::vector<std::vector<uint32_t>> cluster_proposals(const std::vector<Eigen::Vector3f>& xyz,
                                                     const PointPredictions& pred,
                                                     const ClusterOptions& opt) {
  check_predictions(xyz.size(), pred);
  for (const auto& p : xyz)
    if (!p.allFinite()) fail("perception: non-finite coordinate in the clustering input");
  std::vector<Eigen::Vector3f> shifted(xyz.size());
  for (size_t i = 0; i < xyz.size(); ++i) shifted[i] = xyz[i] + pred.offsets[i];

  std::vector<std::vector<uint32_t>> original, moved;
  const bool parallel = opt.threads != 1 && std::thread::hardware_concurrency() > 1;
  if (parallel) {
    std::thread worker(
        [&] { moved = cluster_set(shifted, pred.class_index, opt.shifted_radius_m, opt); });
    original = cluster_set(xyz, pred.class_index, opt.radius_m, opt);
    worker.join();
  } else {
    original = cluster_set(xyz, pred.class_index, opt.radius_m, opt);
    moved = cluster_set(shifted, pred.class_index, opt.shifted_radius_m, opt);
  }
  std::vector<std::vector<uint32_t>> merged;
  if (opt.merge_centres_m > 0) merged = merged_fragments(moved, shifted, pred, opt.merge_centres_m);
  for (auto* set : {&moved, &merged})
    for (auto& c : *set) original.push_back(std::move(c));
  return original;
}

std::vector<float> geometric_scores(const std::vector<Eigen::Vector3f>& xyz,
                                    const PointPredictions& pred,
                                    const std::vector<std::vector<uint32_t>>& proposals) {
  check_predictions(xyz.size(), pred);
  // Shifted points per class, to count how many of a proposal's class pile up where it does.
  std::array<std::vector<Eigen::Vector3f>, kNumClasses> shifted_by_class;
  for (size_t i = 0; i < xyz.size(); ++i)
    if (pred.class_index[i] >= 0)
      shifted_by_class[size_t(pred.class_index[i])].push_back(xyz[i] + pred.offsets[i]);
  std::vector<float> scores;
  scores.reserve(proposals.size());
  for (const auto& prop : proposals) {
    if (prop.empty() || prop.front() >= xyz.size()) {
      scores.push_back(0.f);
      continue;
    }
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    double sq = 0;
    for (uint32_t i : prop) {
      const Eigen::Vector3d q = (xyz[i] + pred.offsets[i]).cast<double>();
      sum += q;
      sq += q.squaredNorm();
    }
    const double n = double(prop.size());
    const Eigen::Vector3d mean = sum / n;
    const double rms = std::sqrt(std::max(0.0, sq / n - mean.squaredNorm()));
    const double compactness = 1.0 / (1.0 + rms / 0.05);
    // Completeness: the proposal's share of its class's points that shifted into its pile.
    const float r = float(std::max(0.05, 2 * rms)), r2 = r * r;
    const Eigen::Vector3f m = mean.cast<float>();
    size_t in_pile = 0;
    const int8_t c = pred.class_index[prop.front()];
    if (c >= 0)
      for (const auto& q : shifted_by_class[size_t(c)]) in_pile += (q - m).squaredNorm() < r2;
    const double completeness = std::min(1.0, n / double(std::max<size_t>(in_pile, 1)));
    scores.push_back(float(compactness * completeness));
  }
  return scores;
}

std::vector<Instance> select_instances(const std::vector<std::vector<uint32_t>>& proposals,
                                       const std::vector<float>& scores,
                                       const PointPredictions& pred, const SelectOptions& opt) {
  if (scores.size() != proposals.size())
    fail("perception: %zu scores for %zu proposals", scores.size(), proposals.size());
  std::vector<uint32_t> order;
  for (size_t p = 0; p < proposals.size(); ++p) {
    if (proposals[p].empty()) continue;
    if (proposals[p].front() >= pred.class_index.size())
      fail("perception: proposal %zu points past the cloud", p);
    if (!(scores[p] > opt.score_threshold)) continue;  // NaN scores fail too
    if (!(proposals[p].size() > size_t(opt.min_points))) continue;
    order.push_back(uint32_t(p));
  }
  std::stable_sort(order.begin(), order.end(),
                   [&](uint32_t a, uint32_t b) { return scores[a] > scores[b]; });

  // Intersections of every overlapping pair, from the point side: proposals of one coordinate
  // set are disjoint, so a point lies in few proposals and this is linear in the points.
  const size_t n = pred.class_index.size();
  std::vector<int32_t> head(n, -1), next;  // per point: linked list of (entry -> proposal)
  std::vector<uint32_t> entry_proposal;
  std::vector<uint64_t> pairs;  // (lower proposal << 32 | higher), once per shared point
  for (uint32_t p : order)
    for (uint32_t i : proposals[p]) {
      if (i >= n) fail("perception: proposal %u holds point %u of a %zu-point cloud", p, i, n);
      for (int32_t e = head[i]; e >= 0; e = next[size_t(e)]) {
        const uint32_t q = entry_proposal[size_t(e)];
        pairs.push_back((uint64_t(std::min(p, q)) << 32) | std::max(p, q));
      }
      entry_proposal.push_back(p);
      next.push_back(head[i]);
      head[i] = int32_t(next.size() - 1);
    }
  std::sort(pairs.begin(), pairs.end());
  std::vector<std::vector<std::pair<uint32_t, uint32_t>>> partners(
      proposals.size());  // (other, intersection)
  for (size_t a = 0; a < pairs.size();) {
    size_t b = a;
    while (b < pairs.size() && pairs[b] == pairs[a]) ++b;
    const uint32_t x = uint32_t(pairs[a] >> 32), y = uint32_t(pairs[a]), count = uint32_t(b - a);
    partners[x].push_back({y, count});
    partners[y].push_back({x, count});
    a = b;
  }

  std::vector<uint8_t> removed(proposals.size(), 0);
  std::vector<Instance> out;
  for (uint32_t p : order) {
    if (removed[p]) continue;
    Instance inst;
    inst.class_index = pred.class_index[proposals[p].front()];
    inst.score = scores[p];
    inst.points = proposals[p];
    std::sort(inst.points.begin(), inst.points.end());
    out.push_back(std::move(inst));
    for (const auto& [q, shared] : partners[p]) {
      if (removed[q]) continue;
      // float32, as PointGroup's torch tensors compute it.
      const float in = float(shared);
      const float iou = in / (float(proposals[p].size()) + float(proposals[q].size()) - in);
      if (iou > opt.nms_iou) removed[q] = 1;
    }
    removed[p] = 1;
  }
  return out;
}

PointPredictions predictions_from_labels(const PointCloud& c) {
  if (!c.has_labels())
    fail("perception: the oracle needs a cloud with semantic and instance labels");
  PointPredictions p;
  p.class_index.resize(c.size());
  p.offsets.assign(c.size(), Eigen::Vector3f::Zero());
  std::unordered_map<int32_t, std::pair<Eigen::Vector3d, size_t>> centre;
  for (size_t i = 0; i < c.size(); ++i) {
    p.class_index[i] = int8_t(class_from_nyu40(c.semantic[i]));
    if (c.instance[i] > 0) {
      auto& e = centre.try_emplace(c.instance[i], Eigen::Vector3d::Zero(), 0).first->second;
      e.first += c.xyz[i].cast<double>();
      ++e.second;
    }
  }
  for (size_t i = 0; i < c.size(); ++i)
    if (c.instance[i] > 0) {
      const auto& e = centre[c.instance[i]];
      p.offsets[i] = (e.first / double(e.second)).cast<float>() - c.xyz[i];
    }
  return p;
}

void label_cloud(PointCloud& cloud, const PointPredictions& pred,
                 const std::vector<Instance>& instances) {
  const size_t n = cloud.size();
  if (pred.class_index.size() != n)
    fail("perception: %zu classes for %zu points", pred.class_index.size(), n);
  cloud.semantic.assign(n, 0);
  cloud.instance.assign(n, 0);
  for (size_t i = 0; i < n; ++i) {
    const int c = pred.class_index[i];
    cloud.semantic[i] = c >= 0 && c < kNumClasses ? kClasses[c].nyu40_id : 0;
  }
  for (size_t k = instances.size(); k-- > 0;)  // lowest score first, so the highest wins
    for (uint32_t i : instances[k].points)
      if (i < n) cloud.instance[i] = int32_t(k + 1);
}

}  // namespace hida::perception
