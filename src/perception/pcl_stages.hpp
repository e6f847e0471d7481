// The parts of pre-processing done with PCL, kept behind this header so that PCL's templates
// are compiled in one file only.
#pragma once

#include <vector>
#include <Eigen/Core>

namespace hida::perception {

struct PlaneFit {
  bool found = false;
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();  // unit, n.p + d = 0
  double d = 0;
  size_t inliers = 0;  // among the points given
};

// RANSAC (PCL SACMODEL_PERPENDICULAR_PLANE, least-squares refined): the plane with the most
// inliers within `inlier_m` whose normal is within `max_tilt_rad` of `axis`. Deterministic.
PlaneFit fit_plane_near_axis(const std::vector<Eigen::Vector3f>& points,
                             const Eigen::Vector3d& axis, double max_tilt_rad, double inlier_m);

// What pre-processing costs with PCL's stock filters (VoxelGrid, then StatisticalOutlierRemoval
// k = 20, 1 sigma): the benchmark's baseline. Returns the number of points left.
size_t pcl_voxel_sor(const std::vector<Eigen::Vector3f>& points, float voxel_m);

}  // namespace hida::perception
