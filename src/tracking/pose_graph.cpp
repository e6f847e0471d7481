#include "pose_graph.hpp"

#include <cmath>
#include <Eigen/Sparse>
#include <Eigen/SparseCholesky>

namespace hida::tracking {

namespace {

using Vector6d = Eigen::Matrix<double, 6, 1>;
using Matrix6d = Eigen::Matrix<double, 6, 6>;

constexpr double kSigmaT = 0.005;           // metres
constexpr double kSigmaR = 0.25 * M_PI / 180;  // radians

Vector6d residual(const Eigen::Isometry3d& Ti, const Eigen::Isometry3d& Tj, const Eigen::Isometry3d& Z) {
  const Eigen::Isometry3d E = Z.inverse() * Ti.inverse() * Tj;
  const Eigen::AngleAxisd aa(E.linear());
  Vector6d r;
  r << E.translation() / kSigmaT, aa.angle() * aa.axis() / kSigmaR;
  return r;
}

// Right perturbation T exp(delta), delta = (v, omega).
Eigen::Isometry3d perturb(const Eigen::Isometry3d& T, const Vector6d& d) {
  Eigen::Isometry3d inc = Eigen::Isometry3d::Identity();
  const Eigen::Vector3d w = d.tail<3>();
  if (w.norm() > 0) inc.linear() = Eigen::AngleAxisd(w.norm(), w.normalized()).toRotationMatrix();
  inc.translation() = d.head<3>();
  return T * inc;
}

}  // namespace

double optimise_pose_graph(std::vector<Eigen::Isometry3d>& nodes, const std::vector<PoseGraphEdge>& edges,
                           int iterations) {
  const int n = int(nodes.size());
  if (n < 2 || edges.empty()) return 0;
  const int dim = 6 * (n - 1);  // node 0 is the gauge
  for (int it = 0; it < iterations; ++it) {
    std::vector<Eigen::Triplet<double>> triplets;
    Eigen::VectorXd b = Eigen::VectorXd::Zero(dim);
    for (const PoseGraphEdge& e : edges) {
      const Vector6d r = residual(nodes[size_t(e.from)], nodes[size_t(e.to)], e.from_T_to);
      // Jacobians by central differences: 12 residual evaluations per edge, negligible for
      // a graph of tens of keyframes, and no adjoint algebra to get wrong.
      Eigen::Matrix<double, 6, 6> Ji, Jj;
      constexpr double h = 1e-6;
      for (int k = 0; k < 6; ++k) {
        Vector6d d = Vector6d::Zero();
        d(k) = h;
        Ji.col(k) = (residual(perturb(nodes[size_t(e.from)], d), nodes[size_t(e.to)], e.from_T_to) -
                     residual(perturb(nodes[size_t(e.from)], -d), nodes[size_t(e.to)], e.from_T_to)) / (2 * h);
        Jj.col(k) = (residual(nodes[size_t(e.from)], perturb(nodes[size_t(e.to)], d), e.from_T_to) -
                     residual(nodes[size_t(e.from)], perturb(nodes[size_t(e.to)], -d), e.from_T_to)) / (2 * h);
      }
      const int blocks[2] = {e.from, e.to};
      const Matrix6d* J[2] = {&Ji, &Jj};
      for (int a = 0; a < 2; ++a) {
        if (blocks[a] == 0) continue;
        const int ra = 6 * (blocks[a] - 1);
        b.segment<6>(ra) -= J[a]->transpose() * r;
        for (int c = 0; c < 2; ++c) {
          if (blocks[c] == 0) continue;
          const int rc = 6 * (blocks[c] - 1);
          const Matrix6d Hac = J[a]->transpose() * *J[c];
          for (int x = 0; x < 6; ++x)
            for (int y = 0; y < 6; ++y) triplets.emplace_back(ra + x, rc + y, Hac(x, y));
        }
      }
    }
    Eigen::SparseMatrix<double> H(dim, dim);
    H.setFromTriplets(triplets.begin(), triplets.end());  // sums duplicates
    // A node no edge reaches would make H singular; a tiny damping keeps it where it is.
    for (int k = 0; k < dim; ++k) H.coeffRef(k, k) += 1e-9;
    const Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> solver(H);
    if (solver.info() != Eigen::Success) break;
    const Eigen::VectorXd dx = solver.solve(b);
    if (!dx.allFinite()) break;
    for (int k = 1; k < n; ++k) nodes[size_t(k)] = perturb(nodes[size_t(k)], dx.segment<6>(6 * (k - 1)));
    if (dx.lpNorm<Eigen::Infinity>() < 1e-9) break;
  }
  double cost = 0;
  for (const PoseGraphEdge& e : edges)
    cost += residual(nodes[size_t(e.from)], nodes[size_t(e.to)], e.from_T_to).squaredNorm();
  return std::sqrt(cost / double(edges.size()));
}

}  // namespace hida::tracking
