#include "pcl_stages.hpp"

#include <pcl/console/print.h>
#include <pcl/filters/statistical_outlier_removal.h>
#include <pcl/filters/voxel_grid.h>
#include <pcl/point_types.h>
#include <pcl/sample_consensus/method_types.h>
#include <pcl/sample_consensus/model_types.h>
#include <pcl/segmentation/sac_segmentation.h>

namespace hida::perception {
namespace {

pcl::PointCloud<pcl::PointXYZ>::Ptr to_pcl(const std::vector<Eigen::Vector3f>& points) {
  // PCL prints RANSAC's give-ups on stderr; "no floor" is reported by the caller instead.
  pcl::console::setVerbosityLevel(pcl::console::L_ALWAYS);
  auto cloud = std::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
  cloud->resize(points.size());
  for (size_t i = 0; i < points.size(); ++i)
    (*cloud)[i] = pcl::PointXYZ(points[i].x(), points[i].y(), points[i].z());
  return cloud;
}

}  // namespace

PlaneFit fit_plane_near_axis(const std::vector<Eigen::Vector3f>& points,
                             const Eigen::Vector3d& axis, double max_tilt_rad, double inlier_m) {
  PlaneFit fit;
  if (points.size() < 3) return fit;
  const auto cloud = to_pcl(points);
  pcl::SACSegmentation<pcl::PointXYZ> seg;
  seg.setOptimizeCoefficients(true);
  seg.setModelType(pcl::SACMODEL_PERPENDICULAR_PLANE);
  seg.setMethodType(pcl::SAC_RANSAC);
  seg.setAxis(axis.cast<float>());
  seg.setEpsAngle(max_tilt_rad);
  seg.setDistanceThreshold(inlier_m);
  seg.setMaxIterations(300);
  seg.setInputCloud(cloud);
  pcl::PointIndices inliers;
  pcl::ModelCoefficients coeffs;
  seg.segment(inliers, coeffs);
  if (inliers.indices.size() < 3 || coeffs.values.size() != 4) return fit;
  Eigen::Vector3d n(coeffs.values[0], coeffs.values[1], coeffs.values[2]);
  const double len = n.norm();
  if (!(len > 0) || !std::isfinite(len)) return fit;
  fit.found = true;
  fit.normal = n / len;
  fit.d = coeffs.values[3] / len;
  fit.inliers = inliers.indices.size();
  return fit;
}

size_t pcl_voxel_sor(const std::vector<Eigen::Vector3f>& points, float voxel_m) {
  const auto cloud = to_pcl(points);
  pcl::VoxelGrid<pcl::PointXYZ> grid;
  grid.setInputCloud(cloud);
  grid.setLeafSize(voxel_m, voxel_m, voxel_m);
  auto down = std::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
  grid.filter(*down);
  pcl::StatisticalOutlierRemoval<pcl::PointXYZ> sor;
  sor.setInputCloud(down);
  sor.setMeanK(20);
  sor.setStddevMulThresh(1.0);
  pcl::PointCloud<pcl::PointXYZ> kept;
  sor.filter(kept);
  return kept.size();
}

}  // namespace hida::perception
