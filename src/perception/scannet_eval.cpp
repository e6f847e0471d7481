// ScanNet semantic-instance evaluation, following evaluate_semantic_instance.py (a3c66b48) step
// by step; the comments name the script's behaviour where it is not the obvious one.
#include "hida/perception/scannet_eval.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>

#include "hida/core/error.hpp"
#include "hida/core/files.hpp"
#include "hida/core/labels.hpp"
#include "hida/perception/perception.hpp"
#include "npy.hpp"

namespace fs = std::filesystem;

namespace hida::perception {
namespace {

constexpr int kNumEvalClasses = 18;  // kClasses without wall and floor
constexpr int kMinRegionSize = 100;
constexpr int kNumOverlaps = 10;  // 0.50, 0.55, ..., 0.90, then 0.25
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

int eval_class_of_nyu40(int64_t nyu40) {
  if (nyu40 < 0 || nyu40 > std::numeric_limits<int32_t>::max()) return -1;
  const int c = class_from_nyu40(int32_t(nyu40));
  return is_instance_class(c) ? c - 2 : -1;
}

// Python's floor division (the script's id // 1000 on int64).
int64_t floor_div_1000(int64_t v) { return v >= 0 ? v / 1000 : -((-v + 999) / 1000); }

// np.append(np.arange(0.5, 0.95, 0.05), 0.25): numpy fills start + i * (x1 - x0), which is not
// always the double nearest to 0.5 + 0.05 i (0.6 comes out as 0x1.3333333333334p-1).
std::array<double, kNumOverlaps> overlaps() {
  std::array<double, kNumOverlaps> o{};
  const double start = 0.5, delta = (0.5 + 0.05) - 0.5;
  for (int i = 0; i < 9; ++i) o[i] = start + i * delta;
  o[9] = 0.25;
  return o;
}

// numpy's pairwise summation (what np.sum / np.mean / np.nanmean use on a contiguous float64
// array), so that averages round exactly as the script's.
double numpy_sum(const double* a, size_t n) {
  if (n < 8) {
    double s = 0.;
    for (size_t i = 0; i < n; ++i) s += a[i];
    return s;
  }
  if (n <= 128) {
    double r[8];
    for (int j = 0; j < 8; ++j) r[j] = a[j];
    size_t i = 8;
    for (; i < n - (n % 8); i += 8)
      for (int j = 0; j < 8; ++j) r[j] += a[i + j];
    double s = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]));
    for (; i < n; ++i) s += a[i];
    return s;
  }
  size_t n2 = n / 2;
  n2 -= n2 % 8;
  return numpy_sum(a, n2) + numpy_sum(a + n2, n - n2);
}

double nanmean(std::vector<double> v) {
  size_t count = 0;
  for (double& x : v) {
    if (std::isnan(x)) x = 0;
    else ++count;
  }
  return count ? numpy_sum(v.data(), v.size()) / double(count) : kNaN;
}

double mean(const std::vector<double>& v) {
  return numpy_sum(v.data(), v.size()) / double(v.size());
}

struct GtInstance {
  int64_t id;
  int vert_count;
  std::vector<std::pair<int, int>> matched_pred;  // (prediction index, intersection), pred order
};

struct PredInstance {
  int global_id;  // over all scenes: the script's pred_visited key
  double confidence;
  int vert_count;
  int void_intersection;
  std::vector<std::pair<int, int>> matched_gt;  // (gt index, intersection), gt order
};

struct SceneMatches {
  std::array<std::vector<GtInstance>, kNumEvalClasses> gt;
  std::array<std::vector<PredInstance>, kNumEvalClasses> pred;
};

SceneMatches assign_instances(const EvalScene& scene, int& next_global_id) {
  SceneMatches m;
  const auto& ids = scene.gt_ids;
  // get_instances: unique nonzero ids, ascending, whose id // 1000 is an instance class.
  std::map<int64_t, int> counts;
  for (int64_t id : ids)
    if (id != 0) ++counts[id];
  // Per vertex: (class, index in m.gt[class]) of its instance, or class -1.
  std::map<int64_t, std::pair<int, int>> slot;
  for (const auto& [id, n] : counts) {
    const int c = eval_class_of_nyu40(floor_div_1000(id));
    if (c < 0) continue;
    slot[id] = {c, int(m.gt[c].size())};
    m.gt[c].push_back({id, n, {}});
  }
  std::vector<int32_t> vertex_class(ids.size(), -1), vertex_gt(ids.size(), -1);
  std::vector<uint8_t> is_void(ids.size());
  for (size_t v = 0; v < ids.size(); ++v) {
    is_void[v] = eval_class_of_nyu40(floor_div_1000(ids[v])) < 0;
    if (auto it = slot.find(ids[v]); it != slot.end()) {
      vertex_class[v] = it->second.first;
      vertex_gt[v] = it->second.second;
    }
  }

  // Predictions in descending confidence (PointGroup's order; the Python 2 script iterates a
  // dict). Ties keep file order.
  std::vector<int> order(scene.predictions.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = int(i);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) {
    return scene.predictions[a].confidence > scene.predictions[b].confidence;
  });
  std::vector<int> inter;  // per gt index of the prediction's class
  for (int pi : order) {
    const EvalPrediction& p = scene.predictions[pi];
    const int c = eval_class_of_nyu40(p.nyu40_id);
    if (c < 0) continue;
    if (int(p.vertices.size()) < kMinRegionSize) continue;
    PredInstance inst{next_global_id, p.confidence, int(p.vertices.size()), 0, {}};
    inter.assign(m.gt[c].size(), 0);
    for (uint32_t v : p.vertices) {
      if (v >= ids.size())
        fail("prediction %s: vertex %u beyond the %zu ground-truth vertices", p.id.c_str(), v,
             ids.size());
      inst.void_intersection += is_void[v];
      if (vertex_class[v] == c) ++inter[vertex_gt[v]];
    }
    const int pred_index = int(m.pred[c].size());
    for (size_t g = 0; g < inter.size(); ++g) {
      if (inter[g] == 0) continue;
      inst.matched_gt.push_back({int(g), inter[g]});
      m.gt[c][g].matched_pred.push_back({pred_index, inter[g]});
    }
    m.pred[c].push_back(std::move(inst));
    ++next_global_id;
  }
  return m;
}

// The script's precision-recall integration over (score, is_true) entries.
double average_precision(std::vector<std::pair<double, int>> entries, int hard_false_negatives) {
  if (entries.empty()) return 0.0;  // PointGroup's guard; the official script crashes here
  std::sort(entries.begin(), entries.end(),
            [](const auto& a, const auto& b) { return a.first < b.first; });
  const size_t n = entries.size();
  std::vector<double> cumsum(n + 1);  // cumsum[n] = 0 stands for the script's cumsum[-1]
  double run = 0;
  for (size_t i = 0; i < n; ++i) cumsum[i] = (run += entries[i].second);
  cumsum[n] = 0;
  const double num_true = cumsum[n - 1];
  std::vector<double> precision, recall;
  for (size_t i = 0; i < n; ++i) {
    if (i > 0 && entries[i].first == entries[i - 1].first) continue;  // first index per score
    const double cs = i == 0 ? cumsum[n] : cumsum[i - 1];
    const double tp = num_true - cs;
    const double fp = double(n - i) - tp;
    const double fn = cs + hard_false_negatives;
    precision.push_back(tp / (tp + fp));
    recall.push_back(tp / (tp + fn));
  }
  precision.push_back(1.0);
  recall.push_back(0.0);
  // np.convolve(padded recall, [-0.5, 0, 0.5], 'valid') then np.dot.
  double ap = 0;
  for (size_t i = 0; i < precision.size(); ++i) {
    const double prev = i == 0 ? recall[0] : recall[i - 1];
    const double next = i + 1 < recall.size() ? recall[i + 1] : 0.0;
    ap += precision[i] * (0.5 * prev - 0.5 * next);
  }
  return ap;
}

}  // namespace

EvalResult evaluate_instances(const std::vector<EvalScene>& scenes) {
  std::vector<SceneMatches> matches;
  int num_preds = 0;
  for (const EvalScene& s : scenes) matches.push_back(assign_instances(s, num_preds));

  const auto ovl = overlaps();
  double ap[kNumEvalClasses][kNumOverlaps];
  for (int oi = 0; oi < kNumOverlaps; ++oi) {
    const double th = ovl[oi];
    std::vector<uint8_t> visited(num_preds, 0);
    for (int c = 0; c < kNumEvalClasses; ++c) {
      std::vector<std::pair<double, int>> entries;
      int hard_fn = 0;
      bool has_gt = false, has_pred = false;
      for (const SceneMatches& m : matches) {
        const auto& preds = m.pred[c];
        std::vector<const GtInstance*> gts;
        for (const GtInstance& g : m.gt[c])
          if (g.id >= 1000 && g.vert_count >= kMinRegionSize) gts.push_back(&g);
        has_gt |= !gts.empty();
        has_pred |= !preds.empty();
        // Greedy: each ground truth takes its first unclaimed prediction above the overlap; any
        // further one above it adds a false positive carrying the lower score (and is not
        // claimed, so a later ground truth may still take it).
        for (const GtInstance* g : gts) {
          bool matched = false;
          double score = -std::numeric_limits<double>::infinity();
          for (const auto& [pi, in] : g->matched_pred) {
            const PredInstance& p = preds[pi];
            if (visited[p.global_id]) continue;
            const double overlap = double(in) / double(g->vert_count + p.vert_count - in);
            if (!(overlap > th)) continue;
            if (matched) {
              entries.push_back({std::min(score, p.confidence), 0});
              score = std::max(score, p.confidence);
            } else {
              matched = true;
              score = p.confidence;
              visited[p.global_id] = 1;
            }
          }
          if (matched) entries.push_back({score, 1});
          else ++hard_fn;
        }
        // Predictions above the overlap with no same-class ground truth are false positives,
        // unless mostly void / small ground truth.
        for (const PredInstance& p : preds) {
          bool found = false;
          for (const auto& [gi, in] : p.matched_gt) {
            const GtInstance& g = m.gt[c][gi];
            if (double(in) / double(g.vert_count + p.vert_count - in) > th) {
              found = true;
              break;
            }
          }
          if (found) continue;
          int64_t ignore = p.void_intersection;
          for (const auto& [gi, in] : p.matched_gt) {
            const GtInstance& g = m.gt[c][gi];
            if (g.id < 1000) ignore += in;
            if (g.vert_count < kMinRegionSize) ignore += in;
          }
          if (double(ignore) / double(p.vert_count) <= th) entries.push_back({p.confidence, 0});
        }
      }
      if (has_gt && has_pred) ap[c][oi] = average_precision(std::move(entries), hard_fn);
      else if (has_gt) ap[c][oi] = 0.0;
      else ap[c][oi] = kNaN;
    }
  }

  EvalResult r;
  r.scenes = int(scenes.size());
  std::vector<double> all_but_25, at50, at25;
  for (int oi = 0; oi < 9; ++oi)  // (overlap, class) order, as numpy lays out aps[0, :, o]
    for (int c = 0; c < kNumEvalClasses; ++c) all_but_25.push_back(ap[c][oi]);
  for (int c = 0; c < kNumEvalClasses; ++c) {
    at50.push_back(ap[c][0]);
    at25.push_back(ap[c][9]);
  }
  r.ap = nanmean(all_but_25);
  r.ap50 = nanmean(at50);
  r.ap25 = nanmean(at25);
  for (int c = 0; c < kNumEvalClasses; ++c) {
    std::vector<double> per(ap[c], ap[c] + 9);  // np.average: NaN stays NaN
    r.classes.push_back({std::string(kClasses[c + 2].name), kClasses[c + 2].nyu40_id, mean(per),
                         ap[c][0], ap[c][9]});
  }
  return r;
}

std::vector<int64_t> gt_ids_from_labels(const std::vector<int32_t>& semantic,
                                        const std::vector<int32_t>& instance) {
  if (semantic.size() != instance.size())
    fail("ground truth: %zu semantic labels but %zu instance ids", semantic.size(),
         instance.size());
  std::vector<int64_t> ids(semantic.size());
  for (size_t i = 0; i < ids.size(); ++i)
    ids[i] = instance[i] > 0 ? int64_t(semantic[i]) * 1000 + instance[i] : 0;
  return ids;
}

// ---- Files ----------------------------------------------------------------------------------

namespace {

// Python int() of a line: optional surrounding whitespace, optional sign, digits.
bool parse_int_line(std::string_view s, int64_t& out) {
  auto is_space = [](char ch) {
    return ch == ' ' || ch == '\t' || ch == '\r' || ch == '\f' || ch == '\v';
  };
  while (!s.empty() && is_space(s.front())) s.remove_prefix(1);
  while (!s.empty() && is_space(s.back())) s.remove_suffix(1);
  if (s.empty()) return false;
  bool neg = false;
  if (s[0] == '+' || s[0] == '-') {
    neg = s[0] == '-';
    s.remove_prefix(1);
  }
  if (s.empty()) return false;
  int64_t v = 0;
  for (char ch : s) {
    if (ch < '0' || ch > '9') return false;
    if (v > (std::numeric_limits<int64_t>::max() - (ch - '0')) / 10) return false;
    v = v * 10 + (ch - '0');
  }
  out = neg ? -v : v;
  return true;
}

// Lines as Python's str.splitlines() gives them for \n and \r\n files.
std::vector<std::string_view> split_lines(const std::string& text) {
  std::vector<std::string_view> lines;
  size_t start = 0;
  while (start < text.size()) {
    size_t end = text.find('\n', start);
    if (end == std::string::npos) end = text.size();
    std::string_view line(text.data() + start, end - start);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    lines.push_back(line);
    start = end + 1;
  }
  return lines;
}

std::vector<int64_t> load_ids(const std::string& path) {
  const std::string text = read_text_file(path);
  std::vector<int64_t> ids;
  int line_no = 0;
  for (std::string_view line : split_lines(text)) {
    ++line_no;
    int64_t v;
    if (!parse_int_line(line, v))
      fail("%s:%d: expected one integer per line, got '%.*s'", path.c_str(), line_no,
           int(std::min<size_t>(line.size(), 40)), line.data());
    ids.push_back(v);
  }
  return ids;
}

bool is_file(const fs::path& p) { return fs::is_regular_file(p); }

std::vector<int64_t> load_ground_truth(const fs::path& gt_dir, const std::string& scene) {
  if (is_file(gt_dir / (scene + ".txt"))) return load_ids((gt_dir / (scene + ".txt")).string());
  for (const fs::path& dir : {gt_dir, gt_dir / scene}) {
    const fs::path sem = dir / (scene + "_sem_label_all.npy"),
                   ins = dir / (scene + "_ins_label_all.npy");
    if (is_file(sem) && is_file(ins))
      return gt_ids_from_labels(read_npy_labels(sem.string()), read_npy_labels(ins.string()));
  }
  if (is_file(gt_dir / (scene + ".ply"))) {
    const PointCloud cloud = read_cloud((gt_dir / (scene + ".ply")).string());
    if (!cloud.has_labels())
      fail("%s: no semantic/instance labels", (gt_dir / (scene + ".ply")).c_str());
    return gt_ids_from_labels(cloud.semantic, cloud.instance);
  }
  fail(
      "result file %s.txt does not match any ground truth in %s (looked for %s.txt, %s_sem_label_all.npy + "
      "_ins_label_all.npy, %s.ply)",
      scene.c_str(), gt_dir.c_str(), scene.c_str(), scene.c_str(), scene.c_str());
}

}  // namespace

std::vector<EvalScene> load_submission(const std::string& pred_dir, const std::string& gt_dir) {
  if (!fs::is_directory(pred_dir)) fail("%s: not a directory", pred_dir.c_str());
  if (!fs::is_directory(gt_dir)) fail("%s: not a directory", gt_dir.c_str());
  // os.path.abspath: absolute and lexically normal, without a trailing separator.
  auto abspath = [](const fs::path& p) {
    std::string s = fs::absolute(p).lexically_normal().string();
    while (s.size() > 1 && s.back() == '/') s.pop_back();
    return s;
  };
  const std::string root = abspath(pred_dir);
  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(pred_dir)) {
    const std::string name = e.path().filename().string();
    if (e.is_regular_file() && name.size() > 4 && name.ends_with(".txt") &&
        name != "semantic_instance_evaluation.txt")
      files.push_back(e.path());
  }
  std::sort(files.begin(), files.end());
  if (files.empty()) fail("%s: no result files (<scene>.txt) found", pred_dir.c_str());

  std::vector<EvalScene> scenes;
  for (const fs::path& file : files) {
    EvalScene scene;
    scene.name = file.stem().string();
    scene.gt_ids = load_ground_truth(gt_dir, scene.name);
    const std::string text = read_text_file(file.string());
    std::map<std::string, size_t> by_mask;  // the script keys predictions by mask file
    int line_no = 0;
    for (std::string_view line : split_lines(text)) {
      ++line_no;
      std::vector<std::string> parts;
      size_t start = 0;
      while (true) {  // str.split(' '): every single space separates
        const size_t sp = line.find(' ', start);
        parts.emplace_back(
            line.substr(start, sp == std::string_view::npos ? std::string_view::npos : sp - start));
        if (sp == std::string_view::npos) break;
        start = sp + 1;
      }
      if (parts.size() != 3)
        fail(
            "%s:%d: invalid instance prediction file; expected per line: [rel path prediction] [label id] [confidence]",
            file.c_str(), line_no);
      if (fs::path(parts[0]).is_absolute())
        fail("%s:%d: the mask path must be relative", file.c_str(), line_no);
      const std::string mask_s = abspath(file.parent_path() / parts[0]);
      if (mask_s.compare(0, root.size(), root) != 0)
        fail("%s:%d: predicted mask %s points outside of the prediction path", file.c_str(),
             line_no, mask_s.c_str());
      char* end = nullptr;
      const double label = std::strtod(parts[1].c_str(), &end);
      if (parts[1].empty() || *end || !std::isfinite(label))
        fail("%s:%d: bad label id '%s'", file.c_str(), line_no, parts[1].c_str());
      const double conf = std::strtod(parts[2].c_str(), &end);
      if (parts[2].empty() || *end || std::isnan(conf))
        fail("%s:%d: bad confidence '%s'", file.c_str(), line_no, parts[2].c_str());
      EvalPrediction p;
      p.id = mask_s;
      p.nyu40_id = std::fabs(label) < 2e9 ? int32_t(label) : -1;  // int(float(x)) truncates
      p.confidence = conf;
      if (auto it = by_mask.find(mask_s); it != by_mask.end()) {
        scene.predictions[it->second].nyu40_id = p.nyu40_id;
        scene.predictions[it->second].confidence = p.confidence;
        continue;
      }
      by_mask[mask_s] = scene.predictions.size();
      scene.predictions.push_back(std::move(p));
    }
    for (EvalPrediction& p : scene.predictions) {
      if (eval_class_of_nyu40(p.nyu40_id) < 0) continue;  // never read, as in the script
      const std::vector<int64_t> mask = load_ids(p.id);
      if (mask.size() != scene.gt_ids.size())
        fail("wrong number of lines in %s (%zu) vs #mesh vertices (%zu)", p.id.c_str(), mask.size(),
             scene.gt_ids.size());
      for (size_t v = 0; v < mask.size(); ++v)
        if (mask[v] != 0) p.vertices.push_back(uint32_t(v));
    }
    scenes.push_back(std::move(scene));
  }
  return scenes;
}

std::string format_eval_table(const EvalResult& r) {
  auto num = [](double v) {
    return std::isnan(v) ? strprintf("%15s", "nan") : strprintf("%15.3f", v);
  };
  const std::string hashes(64, '#');
  std::string out = "\n" + hashes + "\n";
  out += strprintf("%-15s:%15s%15s%15s\n", "what", "AP", "AP_50%", "AP_25%");
  out += hashes + "\n";
  for (const EvalClass& c : r.classes)
    out += strprintf("%-15s:", c.name.c_str()) + num(c.ap) + num(c.ap50) + num(c.ap25) + "\n";
  out += std::string(64, '-') + "\n";
  out += strprintf("%-15s:", "average") + num(r.ap) + num(r.ap50) + num(r.ap25) + "\n\n";
  return out;
}

std::string format_eval_json(const EvalResult& r) {
  auto val = [](double v) { return std::isnan(v) ? nlohmann::json() : nlohmann::json(v); };
  nlohmann::json j;
  j["AP"] = val(r.ap);
  j["AP50"] = val(r.ap50);
  j["AP25"] = val(r.ap25);
  j["scenes"] = r.scenes;
  nlohmann::json classes = nlohmann::json::object();
  for (const EvalClass& c : r.classes)
    classes[c.name] = {
        {"nyu40_id", c.nyu40_id}, {"AP", val(c.ap)}, {"AP50", val(c.ap50)}, {"AP25", val(c.ap25)}};
  j["classes"] = classes;
  return j.dump();
}

}  // namespace hida::perception
