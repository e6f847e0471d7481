// A small SE(3) pose graph over keyframes, solved by Gauss-Newton.
#pragma once

#include <vector>
#include <Eigen/Geometry>

namespace hida::tracking {

struct PoseGraphEdge {
  int from = 0, to = 0;
  Eigen::Isometry3d from_T_to = Eigen::Isometry3d::Identity();  // measured pose of `to` in `from`
};

// Moves the nodes (world_from_node; node 0 stays fixed) to minimise
//   sum_edges | r(e) |^2,  r = W [ t(E) ; angle_axis(R(E)) ],  E = Z^-1 T_from^-1 T_to,
// W = diag(1/sigma_t, 1/sigma_r): every edge the same weight, so the disagreement a loop edge
// exposes is spread evenly along the chain. Returns the RMS weighted residual after solving.
double optimise_pose_graph(std::vector<Eigen::Isometry3d>& nodes, const std::vector<PoseGraphEdge>& edges,
                           int iterations = 10);

}  // namespace hida::tracking
