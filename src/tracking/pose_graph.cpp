#include "pose_graph.hpp"

#include <numbers>
#include <cmath>
#include <Eigen/Cholesky>
#include <Eigen/Sparse>
#include <Eigen/SparseCholesky>

namespace hida::tracking {

namespace {

using Vector6d = Eigen::Matrix<double, 6, 1>;

constexpr double kSigmaT = 0.005;                          // metres
constexpr double kSigmaR = 0.25 * std::numbers::pi / 180;  // radians

// Whitened residual: `sqrt_info` (upper triangular, U^T U = information) times xi(E).
Vector6d residual(const Eigen::Isometry3d& Ti, const Eigen::Isometry3d& Tj,
                  const Eigen::Isometry3d& Z, const Matrix6d& sqrt_info) {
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

// The unknowns: nodes 1..n-1 (node 0 is the gauge) and, when given, the inertial calibration,
// each a block of 6 in the Gauss-Newton system.
class GraphProblem {
 public:
  GraphProblem(std::vector<Eigen::Isometry3d>& nodes, InertialCalibration* calibration)
      : nodes_(nodes), calibration_(calibration), n_(int(nodes.size())) {}

  int calibration_block() const { return n_; }
  int dim() const { return 6 * (n_ - 1) + (calibration_ ? 6 : 0); }

  // Adds J^T J and -J^T r of one term over `blocks`; `residual()` reads the current state.
  // Jacobians by central differences: a dozen evaluations per block, negligible for a graph of
  // tens of keyframes, and no adjoint algebra to get wrong.
  template <class Residual>
  void add(std::initializer_list<int> blocks, Residual residual,
           std::vector<Eigen::Triplet<double>>& H, Eigen::VectorXd& b) {
    const Eigen::VectorXd r = residual();
    std::vector<std::pair<int, Eigen::MatrixXd>> J;
    for (int block : blocks) {
      if (block == 0) continue;
      Eigen::MatrixXd Jb(r.size(), 6);
      constexpr double h = 1e-6;
      for (int k = 0; k < 6; ++k) {
        Vector6d d = Vector6d::Zero();
        d(k) = h;
        Jb.col(k) =
            (evaluate_perturbed(block, d, residual) - evaluate_perturbed(block, -d, residual)) /
            (2 * h);
      }
      J.emplace_back(6 * (block - 1), std::move(Jb));
    }
    for (const auto& [ra, Ja] : J) {
      b.segment<6>(ra) -= Ja.transpose() * r;
      for (const auto& [rc, Jc] : J) {
        const Matrix6d Hac = Ja.transpose() * Jc;
        for (int x = 0; x < 6; ++x)
          for (int y = 0; y < 6; ++y) H.emplace_back(ra + x, rc + y, Hac(x, y));
      }
    }
  }

  void step(const Eigen::VectorXd& dx) {
    for (int k = 1; k < n_; ++k) apply(k, dx.segment<6>(6 * (k - 1)));
    if (calibration_) apply(calibration_block(), dx.segment<6>(6 * (n_ - 1)));
  }

 private:
  void apply(int block, const Vector6d& d) {
    if (block < n_) {
      nodes_[size_t(block)] = perturb(nodes_[size_t(block)], d);
    } else {
      calibration_->bias += d.head<3>();
      calibration_->gravity += d.tail<3>();
    }
  }

  // The residual with one block moved by d; the block is put back afterwards.
  template <class Residual>
  Eigen::VectorXd evaluate_perturbed(int block, const Vector6d& d, Residual& residual) {
    if (block < n_) {
      const Eigen::Isometry3d saved = nodes_[size_t(block)];
      apply(block, d);
      Eigen::VectorXd r = residual();
      nodes_[size_t(block)] = saved;
      return r;
    }
    const InertialCalibration saved = *calibration_;
    apply(block, d);
    Eigen::VectorXd r = residual();
    *calibration_ = saved;
    return r;
  }

  std::vector<Eigen::Isometry3d>& nodes_;
  InertialCalibration* calibration_;
  int n_;
};

// The difference of the two velocity estimates at the shared keyframe (see the header).
Eigen::Vector3d velocity_mismatch(const std::vector<Eigen::Isometry3d>& nodes,
                                  const InertialInterval& ab, const InertialInterval& bc,
                                  const InertialCalibration& cal) {
  const Eigen::Isometry3d &Ta = nodes[size_t(ab.from)], &Tb = nodes[size_t(ab.to)],
                          &Tc = nodes[size_t(bc.to)];
  // int_a^b (u - t_a) a(u) du and int_b^c (t_c - u) a(u) du, a = R (f - bias) + gravity.
  const Eigen::Vector3d before =
      Ta.linear() * (ab.uRf - ab.uR * cal.bias) + cal.gravity * (0.5 * ab.dt * ab.dt);
  const Eigen::Vector3d after =
      Tb.linear() * (bc.dt * bc.Rf - bc.uRf - (bc.dt * bc.R - bc.uR) * cal.bias) +
      cal.gravity * (0.5 * bc.dt * bc.dt);
  const Eigen::Vector3d pa = Ta.translation(), pb = Tb.translation(), pc = Tc.translation();
  return (pc - pb - after) / bc.dt - (pb - pa + before) / ab.dt;
}

}  // namespace

Matrix6d default_edge_information() {
  Vector6d d;
  d << Eigen::Vector3d::Constant(1 / (kSigmaR * kSigmaR)),
      Eigen::Vector3d::Constant(1 / (kSigmaT * kSigmaT));
  return d.asDiagonal();
}

double optimise_pose_graph(std::vector<Eigen::Isometry3d>& nodes,
                           const std::vector<PoseGraphEdge>& edges, int iterations,
                           const std::vector<InertialInterval>& intervals,
                           InertialCalibration* calibration, double inertial_sigma) {
  const int n = int(nodes.size());
  if (n < 2 || edges.empty()) return 0;
  std::vector<Matrix6d> sqrt_info;
  for (const PoseGraphEdge& e : edges) {
    const Eigen::LLT<Matrix6d> llt(e.information);
    sqrt_info.push_back(llt.info() == Eigen::Success
                            ? Matrix6d(llt.matrixU())
                            : Matrix6d(default_edge_information().cwiseSqrt()));
  }
  // Consecutive interval pairs a -> b -> c.
  std::vector<std::pair<size_t, size_t>> pairs;
  if (calibration)
    for (size_t i = 0; i + 1 < intervals.size(); ++i)
      if (intervals[i].to == intervals[i + 1].from && intervals[i].dt > 0 &&
          intervals[i + 1].dt > 0 && intervals[i + 1].to < n)
        pairs.emplace_back(i, i + 1);
  if (pairs.empty()) calibration = nullptr;
  GraphProblem problem(nodes, calibration);
  const InertialCalibration prior = calibration ? *calibration : InertialCalibration{};
  for (int it = 0; it < iterations; ++it) {
    std::vector<Eigen::Triplet<double>> triplets;
    Eigen::VectorXd b = Eigen::VectorXd::Zero(problem.dim());
    for (size_t ei = 0; ei < edges.size(); ++ei) {
      const PoseGraphEdge& e = edges[ei];
      problem.add(
          {e.from, e.to},
          [&] {
            return Eigen::VectorXd(
                residual(nodes[size_t(e.from)], nodes[size_t(e.to)], e.from_T_to, sqrt_info[ei]));
          },
          triplets, b);
    }
    for (const auto& [i, j] : pairs) {
      const InertialInterval &ab = intervals[i], &bc = intervals[j];
      problem.add(
          {ab.from, ab.to, bc.to, problem.calibration_block()},
          [&] {
            return Eigen::VectorXd(velocity_mismatch(nodes, ab, bc, *calibration) / inertial_sigma);
          },
          triplets, b);
    }
    if (calibration) {
      // A weak prior (0.1 m/s^2 each) keeps bias and gravity apart where the turn does not.
      problem.add(
          {problem.calibration_block()},
          [&] {
            Vector6d r;
            r << calibration->bias - prior.bias, calibration->gravity - prior.gravity;
            return Eigen::VectorXd(r / 0.1);
          },
          triplets, b);
    }
    Eigen::SparseMatrix<double> H(problem.dim(), problem.dim());
    H.setFromTriplets(triplets.begin(), triplets.end());  // sums duplicates
    // A node no edge reaches would make H singular; a tiny damping keeps it where it is.
    for (int k = 0; k < problem.dim(); ++k) H.coeffRef(k, k) += 1e-9;
    const Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> solver(H);
    if (solver.info() != Eigen::Success) break;
    const Eigen::VectorXd dx = solver.solve(b);
    if (!dx.allFinite()) break;
    problem.step(dx);
    if (dx.lpNorm<Eigen::Infinity>() < 1e-9) break;
  }
  double cost = 0;
  for (size_t ei = 0; ei < edges.size(); ++ei)
    cost += residual(nodes[size_t(edges[ei].from)], nodes[size_t(edges[ei].to)],
                     edges[ei].from_T_to, sqrt_info[ei])
                .squaredNorm();
  return std::sqrt(cost / double(edges.size()));
}

}  // namespace hida::tracking
