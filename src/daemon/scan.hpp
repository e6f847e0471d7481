// What hidad's threads hand each other about a scan: plain data, copied or shared read-only.
#pragma once

#include <chrono>
#include <cstdint>
#include <vector>
#include <Eigen/Geometry>

#include "hida/core/point_cloud.hpp"
#include "hida/core/pose.hpp"
#include "hida/guidance/guidance.hpp"
#include "hida/perception/perception.hpp"
#include "hida/sensor/sensor.hpp"
#include "hida/tracking/tracking.hpp"

namespace hida::daemon {

using Clock = std::chrono::steady_clock;

// What the tracking thread publishes for everybody else.
struct TrackingSnapshot {
  bool active = false;
  Pose pose;
  tracking::Quality quality;
  tracking::Coverage coverage;
  uint64_t frames = 0;
  double fps = 0;
  uint64_t dropped = 0;
};

// A map handed from tracking to perception.
struct MapJob {
  PointCloud map;
  bool gravity_aligned = false;
  Eigen::Vector3d scan_origin = Eigen::Vector3d::Zero();  // map frame
  std::vector<Pose> trajectory;
  Clock::time_point scan_end;
  // The scan's raw stream, a complete TUM folder that the saved scan takes as raw/ ("": none).
  std::string raw_dir;
  sensor::RecordStats raw;
  int scan = 0;  // its number since hidad started (log::ScanScope)
};

// A finished scan as the main thread uses it. Published once complete, then never changed.
struct Scene {
  perception::Segmentation segmentation;
  guidance::SceneModel model;
  bool recognised = false;  // a model ran (else geometry only)
  int scan = 0;             // MapJob::scan
};

// Where the wearer stands when the scan ends: the last camera pose, in the floor frame.
inline guidance::WearerPose wearer_at_end(const perception::Segmentation& seg, const MapJob& job) {
  return guidance::wearer_pose_from_camera(
      seg.floor_from_map * (job.trajectory.empty() ? Eigen::Isometry3d::Identity()
                                                   : job.trajectory.back().world_from_sensor));
}

}  // namespace hida::daemon
