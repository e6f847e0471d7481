#include "pose_graph.hpp"

#include <cmath>
#include <Eigen/Cholesky>
#include <Eigen/Sparse>
#include <Eigen/SparseCholesky>

namespace hida::tracking {

namespace {

using Vector6d = Eigen::Matrix<double, 6, 1>;

constexpr double kSigmaT = 0.005;              // metres
constexpr double kSigmaR = 0.25 * M_PI / 180;  // radians

// Whitened residual: `sqrt_info` (upper triangular, U^T U = information) times xi(E).
Vector6d residual(const Eigen::Isometry3d& Ti, const Eigen::Isometry3d& Tj, const Eigen::Isometry3d& Z,
                  const Matrix6d& sqrt_info) {
  const Eigen::Isometry3d E = Ti.inverse() * Tj * Z.inverse();
  const Eigen::AngleAxisd aa(E.linear());
  Vector6d xi;
  xi << aa.angle() * aa.axis(), E.translation();
  return sqrt_info * xi;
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

Matrix6d default_edge_information() {
  Vector6d d;
  d << Eigen::Vector3d::Constant(1 / (kSigmaR * kSigmaR)), Eigen::Vector3d::Constant(1 / (kSigmaT * kSigmaT));
  return d.asDiagonal();
}

double optimise_pose_graph(std::vector<Eigen::Isometry3d>& nodes, const std::vector<PoseGraphEdge>& edges,
                           int iterations) {
  const int n = int(nodes.size());
  if (n < 2 || edges.empty()) return 0;
  const int dim = 6 * (n - 1);  // node 0 is the gauge
  std::vector<Matrix6d> sqrt_info;
  for (const PoseGraphEdge& e : edges) {
    const Eigen::LLT<Matrix6d> llt(e.information);
    sqrt_info.push_back(llt.info() == Eigen::Success ? Matrix6d(llt.matrixU())
                                                     : Matrix6d(default_edge_information().cwiseSqrt()));
  }
  for (int it = 0; it < iterations; ++it) {
    std::vector<Eigen::Triplet<double>> triplets;
    Eigen::VectorXd b = Eigen::VectorXd::Zero(dim);
    for (size_t ei = 0; ei < edges.size(); ++ei) {
      const PoseGraphEdge& e = edges[ei];
      const Matrix6d& W = sqrt_info[ei];
      const Vector6d r = residual(nodes[size_t(e.from)], nodes[size_t(e.to)], e.from_T_to, W);
      // Jacobians by central differences: 12 residual evaluations per edge, negligible for
      // a graph of tens of keyframes, and no adjoint algebra to get wrong.
      Eigen::Matrix<double, 6, 6> Ji, Jj;
      constexpr double h = 1e-6;
      for (int k = 0; k < 6; ++k) {
        Vector6d d = Vector6d::Zero();
        d(k) = h;
        Ji.col(k) = (residual(perturb(nodes[size_t(e.from)], d), nodes[size_t(e.to)], e.from_T_to, W) -
                     residual(perturb(nodes[size_t(e.from)], -d), nodes[size_t(e.to)], e.from_T_to, W)) / (2 * h);
        Jj.col(k) = (residual(nodes[size_t(e.from)], perturb(nodes[size_t(e.to)], d), e.from_T_to, W) -
                     residual(nodes[size_t(e.from)], perturb(nodes[size_t(e.to)], -d), e.from_T_to, W)) / (2 * h);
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
  for (size_t ei = 0; ei < edges.size(); ++ei)
    cost += residual(nodes[size_t(edges[ei].from)], nodes[size_t(edges[ei].to)], edges[ei].from_T_to, sqrt_info[ei])
                .squaredNorm();
  return std::sqrt(cost / double(edges.size()));
}

}  // namespace hida::tracking
