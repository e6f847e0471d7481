// Perception: from a scanned map to scored 3D instances (network.md sec. 1, 4, 5).
//
//   map --preprocess--> levelled cloud --nn::Model::forward--> per-point class + offset
//       --cluster_proposals--> PointGroup proposals (original, then shifted coordinates)
//       --nn::Model::score_clusters (or geometric_scores)--> scores
//       --select_instances--> score threshold, size threshold, NMS --> instances
//
// Every stage is public so that tests and tools can run it with other inputs (an oracle that
// feeds ground-truth classes and offsets in place of the network, a benchmark that times each
// stage). segment() runs them all.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>
#include <Eigen/Geometry>

#include "hida/core/settings.hpp"
#include "hida/core/instance.hpp"
#include "hida/core/point_cloud.hpp"

namespace hida::nn {
class Model;
}

namespace hida::perception {

// Seconds per stage, named as in the HIDA paper's table: pre-processing, backbone (+ heads),
// clustering, ScoreNet + NMS.
struct StageTiming {
  double pre_s = 0, backbone_s = 0, cluster_s = 0, score_nms_s = 0;
  double total_s() const { return pre_s + backbone_s + cluster_s + score_nms_s; }
};

struct Segmentation {
  // Pre-processed and floor-levelled (z up, floor at z = 0); semantic (NYU40) and instance
  // (1-based index into `instances`, 0 = none) filled per point. Without a model they carry
  // the input's labels when it had any, else zeros.
  PointCloud cloud;
  std::vector<Instance> instances;  // descending score; indices into `cloud`
  Eigen::Isometry3d floor_from_map = Eigen::Isometry3d::Identity();
  // For each point of the input map: the index of the `cloud` point that stands for it, or -1
  // where it was dropped (non-finite, outlier). Maps per-point results back onto the map's
  // vertices (the ScanNet benchmark scores vertices of the input mesh).
  std::vector<int32_t> cloud_index_of_map_point;
  StageTiming timing;
};

// ---- Stage 1: pre-processing ----------------------------------------------------------------

struct PreprocessOptions {
  int max_points = 200000;            // voxel-grid downsampling only when the map has more
  double voxel_m = 0.02;              // first grid tried; grown until at most max_points remain
  double outlier_cell_m = 0.10;       // radius outlier removal on a voxel hash: a point whose
  int outlier_min_neighbours = 4;     // 3x3x3 cell block holds fewer points (itself included) goes
  double floor_search_band_m = 0.30;  // the floor is looked for this far above the lowest
  double floor_inlier_m = 0.02;       // large horizontal layer; RANSAC inlier distance
  double floor_max_tilt_deg = 20.0;   // the floor's normal may be this far off the prior
  double floor_min_share = 0.02;      // a plane with fewer inliers than this is no floor
};

// The perception section of config/hida.yaml.
struct Settings {
  std::string model = "models/hida-ddunet-s.safetensors";  // resolve_data_path() finds it
  PreprocessOptions preprocess;                            // perception.max_points, voxel_m
  int threads = 0;  // the network's worker threads; 0 = one per core
};
settings::Section settings_section(Settings& s);

// Runs the whole pipeline. `model` null: geometry only (levelled cloud, no instances).
// `gravity_in_map`: the direction gravity pulls in the map frame (any length), from the IMU;
// null: the floor plane alone decides which way is up (map +z taken as the rough prior).
// Throws hida::Error for a model whose outputs do not fit the cloud.
Segmentation segment(const PointCloud& map, const nn::Model* model, const Settings& settings,
                     const Eigen::Vector3d* gravity_in_map = nullptr);

struct Preprocessed {
  PointCloud cloud;  // levelled, every optional array of the map kept
  Eigen::Isometry3d floor_from_map = Eigen::Isometry3d::Identity();
  std::vector<int32_t> cloud_index_of_map_point;  // see Segmentation
  bool floor_found = false;  // false: levelled by the prior, floor = lowest layer
};
Preprocessed preprocess(const PointCloud& map, const PreprocessOptions& options,
                        const Eigen::Vector3d* gravity_in_map = nullptr);

// ---- Stage 2: per-point predictions (the network, or a stand-in) -----------------------------

struct PointPredictions {
  std::vector<int8_t> class_index;       // argmax class in [0, 20) per point
  std::vector<Eigen::Vector3f> offsets;  // metres, point -> its instance's centre
};

// Ground truth in place of the network (the oracle): each point's class from its NYU40 label
// (-1 outside the 20), its offset to the mean of its instance's points (zero without one).
PointPredictions predictions_from_labels(const PointCloud& cloud);

// ---- Stage 3: PointGroup clustering (network.md sec. 4) --------------------------------------

struct ClusterOptions {
  // Ball query radii (strict <). On the original points PointGroup's 0.03 m is 1.5 of its 2 cm
  // voxels; segment() uses the model's 1.5 voxels (nn::Model::cluster_radius_m), as a smaller
  // ball splits objects along the holes of a map that the network saw at its coarser voxels.
  // The shifted points pile at instance centres whatever the voxel size: 0.03 m there.
  float radius_m = 0.03f;
  float shifted_radius_m = 0.03f;
  int min_points = 50;        // smaller components are dropped
  int max_neighbours = 1000;  // first neighbours in index order kept per point
  int threads = 0;            // 0 or >1: original and shifted sets in parallel
  // A third set: shifted-set proposals whose centres (means of their shifted points) chain
  // within this distance, merged and named by the majority of their points' classes -- an
  // object whose class the network splits (a desk's pedestal called cabinet) is one pile of
  // shifted points cut into per-class fragments. 0: off (PointGroup's two sets).
  float merge_centres_m = 0.05f;
};
// Proposals from the original coordinates, then from the shifted ones (xyz + offset), then the
// merged fragments. Each proposal holds point indices in BFS order (a merged one: its
// fragments' in turn, a point of its majority class first); a proposal's class is that of its
// first point, the only class of its points outside the merged set.
std::vector<std::vector<uint32_t>> cluster_proposals(const std::vector<Eigen::Vector3f>& xyz,
                                                     const PointPredictions& predictions,
                                                     const ClusterOptions& options = {});

// A score for proposals when no ScoreNet is at hand: compactness x completeness. Compactness is
// 1 / (1 + rms / 0.05 m), rms the spread of the proposal's shifted points around their mean:
// a proposal that merges two objects is spread over two piles and scores low. Completeness is
// the proposal's share of the same-class points shifted to within max(0.05 m, 2 rms) of that
// mean: a fragment of an object scores low. A whole object with good offsets scores near 1.
std::vector<float> geometric_scores(const std::vector<Eigen::Vector3f>& xyz,
                                    const PointPredictions& predictions,
                                    const std::vector<std::vector<uint32_t>>& proposals);

// ---- Stage 4: thresholds + NMS (network.md sec. 5, PointGroup's test.py) ---------------------

struct SelectOptions {
  float score_threshold = 0.09f;  // keep score >  this
  int min_points = 100;           // keep size  >  this
  float nms_iou = 0.3f;           // drop IoU   >  this against a kept, higher-scored proposal
};
// Instances in pick order (descending score; ties: the earlier proposal first).
std::vector<Instance> select_instances(const std::vector<std::vector<uint32_t>>& proposals,
                                       const std::vector<float>& scores,
                                       const PointPredictions& predictions,
                                       const SelectOptions& options = {});

// Writes per-point semantic (NYU40 of the predicted class) and instance ids (1-based, the
// highest-scored instance wins where two overlap) into `cloud`.
void label_cloud(PointCloud& cloud, const PointPredictions& predictions,
                 const std::vector<Instance>& instances);

// ---- Files ----------------------------------------------------------------------------------

// Reads a point cloud: .ply (ScanNet _vh_clean_2 and the simulator's labelled PLY), .pcd (ascii,
// binary, binary_compressed), or the shared data's .npy layout (a <scene>_vert_all.npy file, or
// a folder holding one; <scene>_sem_label_all.npy / _ins_label_all.npy beside it become
// labels). Points keep their file order (vertex i of the file is point i). Throws hida::Error
// naming the file and offset of anything malformed.
PointCloud read_cloud(const std::string& path);
// The scene name of a cloud path: file name without extension and without ScanNet's
// "_vh_clean_2" / the npy layout's "_vert_all" suffix ("scene0000_00").
std::string scene_name(const std::string& path);

// Each instance's mask over the map's vertices (through cloud_index_of_map_point), ascending.
std::vector<std::vector<uint32_t>> instance_vertices(const Segmentation& segmentation);

// ScanNet benchmark submission: DIR/<scene>.txt with lines "pred_mask/<scene>_<k>.txt <nyu40>
// <score>" and DIR/pred_mask/<scene>_<k>.txt holding one 0/1 line per map vertex.
void write_submission(const std::string& dir, const std::string& scene,
                      const Segmentation& segmentation, size_t map_vertex_count);

}  // namespace hida::perception
