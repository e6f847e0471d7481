// ScanNet v2's semantic-instance evaluation (BenchmarkScripts/3d_evaluation/
// evaluate_semantic_instance.py at a3c66b48, network.md sec. 7), reproduced so that its numbers
// agree with the official script's printed digits: overlaps 0.50:0.05:0.90 plus 0.25, a
// 100-vertex minimum on both sides, void handling, greedy matching with predictions taken in
// descending confidence, the script's own precision-recall integration, NaN for classes without
// ground truth. One deliberate difference, as in PointGroup's copy: a class whose every
// prediction was ignored scores 0 where the official script crashes.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace hida::perception {

struct EvalPrediction {
  std::string id;  // unique within the scene (the mask file, for files)
  int32_t nyu40_id = 0;
  double confidence = 0;
  std::vector<uint32_t> vertices;  // ascending indices of the mask's nonzero vertices
};

struct EvalScene {
  std::string name;
  std::vector<int64_t> gt_ids;  // per vertex: NYU40 * 1000 + instance, 0 = none
  std::vector<EvalPrediction> predictions;
};

struct EvalClass {
  std::string name;
  int32_t nyu40_id;
  double ap, ap50, ap25;  // NaN: no ground truth of this class
};

struct EvalResult {
  double ap, ap50, ap25;           // nanmean over classes (AP: and the overlaps 0.50..0.90)
  std::vector<EvalClass> classes;  // the 18 instance classes in benchmark order
  int scenes = 0;
};

EvalResult evaluate_instances(const std::vector<EvalScene>& scenes);

// Ground-truth ids from a labelled cloud's per-point NYU40 + instance arrays (instance 0 -> 0).
std::vector<int64_t> gt_ids_from_labels(const std::vector<int32_t>& semantic,
                                        const std::vector<int32_t>& instance);

// Loads every prediction file DIR/<scene>.txt of a submission and its ground truth from gt_dir:
// <scene>.txt (one id per vertex), the shared .npy layout (<scene>_sem_label_all.npy +
// <scene>_ins_label_all.npy, in gt_dir or gt_dir/<scene>/), or a labelled <scene>.ply.
// Errors (hida::Error) follow the official script: a line that is not "path label score", a
// mask path outside pred_dir, a mask whose line count differs from the vertex count, a scene
// without ground truth, no prediction files at all.
std::vector<EvalScene> load_submission(const std::string& pred_dir, const std::string& gt_dir);

// The official script's table (per class, then "average"; %.3f, nan as "nan").
std::string format_eval_table(const EvalResult& result);
// {"AP":..,"AP50":..,"AP25":..,"classes":{"cabinet":{"AP":..,"AP50":..,"AP25":..},..}}; NaN
// becomes null.
std::string format_eval_json(const EvalResult& result);

}  // namespace hida::perception
