// A small SE(3) pose graph over keyframes, solved by Gauss-Newton.
#pragma once

#include <vector>
#include <Eigen/Geometry>

namespace hida::tracking {

using Matrix6d = Eigen::Matrix<double, 6, 6>;

// Information of a relative-pose measurement in the coordinates xi = (omega, v) of its error
// E = T_from^-1 T_to Z^-1 ~ exp(xi): a rotation (angle-axis) and a translation in the `from`
// frame, ICP's own increment coordinates. The default: 5 mm and 0.25 degrees in every direction.
Matrix6d default_edge_information();

struct PoseGraphEdge {
  int from = 0, to = 0;
  Eigen::Isometry3d from_T_to = Eigen::Isometry3d::Identity();  // measured pose of `to` in `from`
  Matrix6d information = default_edge_information();
};

// Moves the nodes (world_from_node; node 0 stays fixed) to minimise
//   sum_edges xi(e)^T I(e) xi(e),  xi = [ angle_axis(R(E)) ; t(E) ],  E = T_from^-1 T_to Z^-1.
// With every edge at the default information, the disagreement a loop edge exposes is spread
// evenly along the chain; an edge whose ICP was blind along some direction (a slide along a bare
// wall) carries little information there, and the loop's correction goes where it is due.
// Returns the RMS whitened residual after solving.
double optimise_pose_graph(std::vector<Eigen::Isometry3d>& nodes, const std::vector<PoseGraphEdge>& edges,
                           int iterations = 10);

}  // namespace hida::tracking
