// Labelled point clouds from boxes, for hand-checked guidance tests and the guidance bench's
// doorway layouts: exact geometry whose answers can be worked out on paper.
#pragma once

#include <functional>
#include <Eigen/Core>

#include "hida/core/point_cloud.hpp"

namespace hida::guidance::synthetic {

// An upright box in the floor frame: centre and half extents in its own frame, turned by yaw.
struct Box {
  Eigen::Vector2d center = Eigen::Vector2d::Zero();
  Eigen::Vector2d half = Eigen::Vector2d(0.25, 0.25);
  double yaw = 0;
  double z0 = 0, z1 = 0.8;
  int32_t nyu40 = 5;    // chair
  int instance_id = 0;  // 0 = unclaimed geometry
};

// The footprint box of an object placed by centre, half extents and yaw (the simulator's
// sim::RoomObject), to check answers about a generated room against its ground truth.
template <typename Placed>
Box box_of(const Placed& o) {
  Box b;
  b.center = o.center.template head<2>();
  b.half = o.half_extents.template head<2>();
  b.yaw = o.yaw;
  return b;
}

// Appends the box's top and four sides sampled every `spacing` metres (labels set).
void add_box(PointCloud& cloud, const Box& box, double spacing);
// Appends floor points (z = 0, NYU40 floor, no instance) on [lo, hi] where `keep` says so.
void add_floor(PointCloud& cloud, const Eigen::Vector2d& lo, const Eigen::Vector2d& hi,
               double spacing, const std::function<bool(const Eigen::Vector2d&)>& keep = {});
// Distance from a point to the box's footprint (0 inside).
double distance_to_footprint(const Box& box, const Eigen::Vector2d& p);
// The footprint point nearest to p.
Eigen::Vector2d nearest_on_footprint(const Box& box, const Eigen::Vector2d& p);

}  // namespace hida::guidance::synthetic
