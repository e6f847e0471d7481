// Keyframe odometry and mapping for a belt-worn depth camera that mostly turns on the spot.
//
// Depth-only: each frame is back-projected into a coarse-to-fine pyramid of organised points and
// normals and aligned to the current keyframe by point-to-plane ICP with a Huber kernel,
// starting from the gyro's rotation (when the source has an IMU) or constant velocity. Keyframes
// are taken by motion and overlap; when the camera comes back to a direction it has seen (the end
// of a 360-degree spin, or walking back into the scanned area), the frame is registered to that
// old keyframe as well, which adds a loop edge to a small SE(3) pose graph over the keyframes.
// Where the source has an accelerometer, the graph also takes what it measured between
// consecutive keyframes (its bias and gravity's tilt solved with the poses): that, not depth,
// says how far the wearer shuffled while the camera saw only a bare wall.
// A failed frame (no depth, few inliers) is reported as lost at once, and every following frame
// is relocalised from where the wearer stands (the last good pose, or the gyro's, plus yaw
// hypotheses): against the stored keyframes, or, for any yaw, against views of the fused map
// rendered from there; each answer must agree in depth with the map where both see something
// -- nobody has to walk back to a keyframe.
// The fused 2 cm voxel map (points, normals, colour) is what perception segments.
#pragma once

#include <array>
#include <memory>
#include <span>
#include <vector>

#include "hida/core/settings.hpp"
#include "hida/core/frame.hpp"
#include "hida/core/point_cloud.hpp"
#include "hida/core/pose.hpp"

namespace hida::tracking {

// The tracker's parameters; settings_section() lists those config/hida.yaml sets (tracking:).
struct Settings {
  int pyramid_levels = 3;   // level l has the resolution of the input / 2^l
  int icp_iterations = 12;  // at most, per level (stops earlier when converged)
  double min_depth_m = 0.2;
  double max_depth_m = 6.0;  // farther returns are too noisy to track on
  double keyframe_translation_m = 0.10;
  double keyframe_rotation_deg = 12.0;
  double keyframe_min_inlier_share = 0.65;  // less overlap than this with the keyframe: new one
  double map_voxel_m = 0.02;
  double loss_timeout_s = 0.5;            // loss is reported on the first failed frame, well within
  double lost_inlier_share = 0.25;        // a frame with fewer inliers than this has failed
  double lost_residual_m = 0.02;          // ... or a larger robust RMS point-to-plane residual
  double relocalise_inlier_share = 0.35;  // a relocalisation must reach this to be trusted
  double relocalise_yaw_range_deg = 90;   // yaw hypotheses around the prior, each side
  int max_cached_keyframes = 6;           // keyframe pyramids kept in memory (others rebuilt)
};
settings::Section settings_section(Settings& s);

struct Quality {
  float inlier_share = 0;  // inlier correspondences / valid points of the frame, last ICP level
  float residual_m = 0;    // robust RMS point-to-plane residual of the inliers
  float degeneracy = 0;    // smallest / largest eigenvalue of the 6x6 ICP Hessian (0 = degenerate)
  bool lost = true;        // this frame's pose is a prediction, not a measurement
};

// Which of the 12 clock directions around the wearer the camera's optical axis has pointed to
// (its yaw, projected on the floor). Sector 0 = 12 o'clock = the heading of the first frame,
// sector 3 = 3 o'clock = 90 degrees to the right.
struct Coverage {
  std::array<bool, 12> seen{};
  int current = -1;  // sector the camera points to now, -1 before the first frame

  int count() const;
  std::vector<int> missing() const;  // ascending sector numbers not yet seen
};

class Tracker {
 public:
  explicit Tracker(const Settings& config = {});
  ~Tracker();
  Tracker(const Tracker&) = delete;
  Tracker& operator=(const Tracker&) = delete;

  // Pose of this frame (world_from_camera). `imu`: the samples since the previous frame (gyro in
  // the camera's optical frame). World = the first frame's gravity-aligned frame when the first
  // call brings accelerometer samples (origin at the first camera centre, x = its heading,
  // z up), else the first camera frame. Never throws on bad data: a frame without usable depth
  // comes back with quality().lost set and a predicted pose.
  Pose track(const DepthFrame& frame, std::span<const ImuSample> imu = {});
  Quality quality() const;
  Coverage coverage() const;
  // At the end of the scan: looks for a loop between the last and the first keyframes if none
  // was found while tracking, optimises the keyframe pose graph and refuses the map.
  void close_loop();
  PointCloud map() const;  // fused voxel map, world frame, normals (zero where unknown) + rgb
  std::vector<Pose> trajectory() const;  // every tracked frame, with the latest corrections
  bool gravity_aligned() const;
  int keyframe_count() const;
  int loop_closures() const;    // loop edges in the pose graph
  size_t memory_bytes() const;  // keyframes, cached pyramids and the voxel map

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Trajectory accuracy against ground truth (TUM conventions). Estimate poses are paired with
// ground-truth poses by timestamp (ground truth interpolated, pairs farther than `max_dt_s` from
// a ground-truth sample are dropped).
struct TrajectoryError {
  int pairs = 0;
  double ate_rmse_m = 0;           // after the best rigid alignment of the positions (Horn)
  double rpe_trans_m = 0;          // RMS translational error of consecutive relative poses
  double rpe_rot_deg = 0;          // RMS rotational error of consecutive relative poses
  double final_rot_error_deg = 0;  // rotation error of last-relative-to-first (drift)
  double final_yaw_error_deg = 0;  // ... its component about the ground truth's z axis
};
TrajectoryError evaluate_trajectory(const std::vector<Pose>& estimate,
                                    const std::vector<Pose>& groundtruth, double max_dt_s = 0.02);

}  // namespace hida::tracking
