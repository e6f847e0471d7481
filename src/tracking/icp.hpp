// Point-to-plane ICP between two pyramids with projective data association.
#pragma once

#include <array>
#include <Eigen/Geometry>

#include "pose_graph.hpp"
#include "pyramid.hpp"

namespace hida::tracking {

// `T` with its rotation re-orthonormalised. Poses here are chained (keyframe * relative,
// Isometry3d::inverse() transposes the rotation), so a rounding error in a rotation is fed
// back by every frame and grows geometrically from 1e-16 to a visible shear within seconds;
// every stored pose passes through this.
inline Eigen::Isometry3d rigid(const Eigen::Isometry3d& T) {
  Eigen::Isometry3d out = T;
  out.linear() = Eigen::Quaterniond(T.linear()).normalized().toRotationMatrix();
  return out;
}

struct IcpOptions {
  int coarsest_level = 2;  // clamped to the levels both pyramids have
  int finest_level = 0;
  int iterations = 12;          // at most, per level
  int finest_stride = 2;        // every n-th source pixel (each way) at level 0
  float gate_m = 0.04f;         // correspondence distance at level 0, doubled per level
  float huber_m = 0.01f;        // Huber kernel width at level 0, doubled per level
  float min_normal_cos = 0.8f;  // source and target normals must agree this well
  // Rotation / translation directions weaker than this share of their block's strongest stay
  // at the anchor.
  std::array<double, 2> weak_ratio = {0.03, 0.03};
  // Source-frame point that a held translation keeps where the anchor puts it: the body's
  // pivot, so that a held slide follows the turn ICP measures rather than the anchor's turn.
  Eigen::Vector3d pivot = Eigen::Vector3d::Zero();
  // Target-frame up (zero: unknown). The height is held at the anchor as well when the view
  // gives it less than `vertical_ratio` of the strongest translation's information.
  Eigen::Vector3d vertical = Eigen::Vector3d::Zero();
  double vertical_ratio = 0.1;
};

struct IcpResult {
  Eigen::Isometry3d target_from_source = Eigen::Isometry3d::Identity();
  bool solved = false;  // every level had a well-posed, finite linear system
  int inliers = 0;      // of the last iteration at the finest level
  int tested = 0;       // valid source points tried there
  float inlier_share = 0;
  float residual_m = 0;                 // sqrt(sum w r^2 / sum w) over the inliers
  float degeneracy = 0;                 // lambda_min / lambda_max of the 6x6 Hessian
  Matrix6d hessian = Matrix6d::Zero();  // of the last iteration, xi = (omega, v), target frame
  int pinned = 0;                       // directions held at the anchor there
};

// `guess`: where the iterations start; `anchor`: where directions the geometry leaves free
// are held (the motion model's prediction; by default the guess itself).
IcpResult align(const Pyramid& source, const Pyramid& target, const Eigen::Isometry3d& guess,
                const Eigen::Isometry3d& anchor, const IcpOptions& options);
inline IcpResult align(const Pyramid& source, const Pyramid& target, const Eigen::Isometry3d& guess,
                       const IcpOptions& options) {
  return align(source, target, guess, guess, options);
}

// A frame against a view of the map rendered from the frame's estimated pose (same pinhole, so
// pixel i of one faces pixel i of the other). Where both have a surface, their depths agree, or
// one sees through what the other has (the frame past a surface the map holds, or the map past
// one the frame sees): a wrong pose shows as such conflicts. Pixels the map has not seen say
// nothing either way, and neither do surfaces facing along `axis` (a floor seen from where the
// wearer turns about the vertical looks the same at every yaw).
struct ViewAgreement {
  int frame_points = 0;  // valid points of the frame, not facing along the axis
  int overlap = 0;       // ... where the view has a surface as well
  int agree = 0;         // ... at the same depth (within 4 cm + 2 % of it)
  float agree_share() const { return overlap ? float(agree) / float(overlap) : 0.f; }
  float overlap_share() const { return frame_points ? float(overlap) / float(frame_points) : 0.f; }
};
ViewAgreement agreement(const PyramidLevel& frame, const PyramidLevel& view,
                        const Eigen::Vector3d& axis);

// The pose graph's information of the relative pose `r` measured (PoseGraphEdge coordinates,
// which are ICP's own): per rotation / translation block (the other marginalised out), each
// eigen-direction weighs by its share of the block's strongest; a direction under `blind_ratio`
// of it was held by the motion model and carries the model's uncertainty instead. ICP barely
// moves along a translation under 10 % (measured on a wall-and-floor view at 3.5 %: started 1 cm
// off, it stays 1 cm off), so the translation's threshold is above the pinning one.
Matrix6d measurement_information(const IcpResult& r,
                                 const std::array<double, 2>& blind_ratio = {0.03, 0.1});
Matrix6d measurement_information_blind();  // nothing measured: the motion model alone

}  // namespace hida::tracking
