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

// The accelerometer between two keyframes taken one after the other (`from` at time 0, `to` at
// `dt`): integrals over the interval of the specific force f(u) and of the rotation R(u), both in
// `from`'s camera frame (R(u) = R_from^T R_world(u), from the tracked frames).
struct InertialInterval {
  int from = 0, to = 0;
  double dt = 0;
  Eigen::Vector3d Rf = Eigen::Vector3d::Zero(),
                  uRf = Eigen::Vector3d::Zero();  // int R f du, int u R f du
  Eigen::Matrix3d R = Eigen::Matrix3d::Zero(),
                  uR = Eigen::Matrix3d::Zero();  // int R du, int u R du
};

// What the intervals need solved with them: the accelerometer's bias (sensor frame) and gravity
// in the world (its tilt there is off by the bias that the first frames' mean gave "up").
struct InertialCalibration {
  Eigen::Vector3d bias = Eigen::Vector3d::Zero();
  Eigen::Vector3d gravity{0, 0, -9.80665};
};

// Moves the nodes (world_from_node; node 0 stays fixed) to minimise
//   sum_edges xi(e)^T I(e) xi(e),  xi = [ angle_axis(R(E)) ; t(E) ],  E = T_from^-1 T_to Z^-1,
// plus, with `calibration`, one term per pair of consecutive intervals a -> b -> c: the velocity
// at b seen from both sides, the camera's own acceleration a(u) = R(u) (f(u) - bias) + gravity,
//   v_b = (p_c - p_b - int_b^c (t_c - u) a du) / dt_bc = (p_b - p_a + int_a^b (u - t_a) a du) / dt_ab,
// their difference whitened by `inertial_sigma` (m/s). (The IMU's 2 cm lever from the camera
// centre is left out: its centripetal share in a slow turn is under a millimetre per term.)
// With every edge at the default information, the disagreement a loop edge exposes is spread
// evenly along the chain; an edge whose ICP was blind along some direction (a slide along a bare
// wall) carries little information there, and the loop's correction goes where it is due --
// which the accelerometer, where it is given, says.
// Returns the RMS whitened residual of the edges after solving.
double optimise_pose_graph(std::vector<Eigen::Isometry3d>& nodes,
                           const std::vector<PoseGraphEdge>& edges, int iterations = 10,
                           const std::vector<InertialInterval>& intervals = {},
                           InertialCalibration* calibration = nullptr,
                           double inertial_sigma = 0.005);

}  // namespace hida::tracking
