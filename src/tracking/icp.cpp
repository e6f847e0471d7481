#include "icp.hpp"

#include <numbers>
#include <algorithm>
#include <cmath>
#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

namespace hida::tracking {

namespace {

using Vector6d = Eigen::Matrix<double, 6, 1>;

struct NormalEquations {
  Matrix6d H = Matrix6d::Zero();
  Vector6d g = Vector6d::Zero();
  double sum_wr2 = 0, sum_w = 0;
  int inliers = 0, tested = 0;
};

// One Gauss-Newton linearisation of the robust point-to-plane cost
//   E(T) = sum_i rho( n_i . (T p_i - q_i) )                      (Chen & Medioni 1991)
// with q_i, n_i the target point and normal at the pixel T p_i projects to (projective
// association, Blais & Levine 1995), rho the Huber kernel handled by iterative reweighting
// w_i = min(1, delta / |r_i|). For a left perturbation T <- exp(xi) T, xi = (omega, v),
//   d r_i / d xi = [ (T p_i) x n_i ; n_i ]                     (Low 2004, eq. 7 linearised)
NormalEquations linearise(const PyramidLevel& src, const PyramidLevel& tgt,
                          const Eigen::Isometry3d& T, int stride, float gate, float huber,
                          float min_cos) {
  NormalEquations ne;
  const Eigen::Matrix3f R = T.linear().cast<float>();
  const Eigen::Vector3f t = T.translation().cast<float>();
  const float gate2 = gate * gate;
  for (int v = 0; v < src.height; v += stride)
    for (int u = 0; u < src.width; u += stride) {
      const size_t i = size_t(v) * src.width + u;
      if (!src.valid(i)) continue;
      ++ne.tested;
      const Eigen::Vector3f p = R * src.points[i] + t;
      if (!(p.z() > 0)) continue;
      const float uf = tgt.fx * p.x() / p.z() + tgt.cx + 0.5f;
      const float vf = tgt.fy * p.y() / p.z() + tgt.cy + 0.5f;
      if (!(uf >= 0 && vf >= 0 && uf < float(tgt.width) && vf < float(tgt.height))) continue;
      const size_t j = size_t(int(vf)) * tgt.width + size_t(int(uf));
      if (!tgt.valid(j)) continue;
      const Eigen::Vector3f& q = tgt.points[j];
      const Eigen::Vector3f& n = tgt.normals[j];
      const Eigen::Vector3f d = p - q;
      if (d.squaredNorm() > gate2) continue;
      if ((R * src.normals[i]).dot(n) < min_cos) continue;
      const float r = n.dot(d);
      const float w = std::abs(r) <= huber ? 1.f : huber / std::abs(r);
      Vector6d J;
      J << p.cross(n).cast<double>(), n.cast<double>();
      ne.H.selfadjointView<Eigen::Upper>().rankUpdate(J, w);
      ne.g += J * double(w * r);
      ne.sum_wr2 += double(w) * r * r;
      ne.sum_w += w;
      ++ne.inliers;
    }
  ne.H = ne.H.selfadjointView<Eigen::Upper>();
  return ne;
}

// The rotation (block 0) or translation (block 3) part of H with the other marginalised out,
// S = H_bb - H_bo H_oo^-1 H_ob: its eigenvalues compare like with like (rad^-2 or m^-2).
Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> schur_block(const Matrix6d& H, int block) {
  const int other = 3 - block;
  const Eigen::Matrix3d Hbo = H.block<3, 3>(block, other);
  return Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(
      H.block<3, 3>(block, block) -
      Hbo * H.block<3, 3>(other, other).ldlt().solve(Hbo.transpose()));
}

// exp(xi) for xi = (omega, v): rotation by the angle-axis omega, then translation v (the
// first-order SE(3) exponential; exact enough for ICP's small steps).
Eigen::Isometry3d increment(const Vector6d& xi) {
  Eigen::Isometry3d inc = Eigen::Isometry3d::Identity();
  const Eigen::Vector3d w = xi.head<3>();
  const double angle = w.norm();
  if (angle > 0) inc.linear() = Eigen::AngleAxisd(angle, w / angle).toRotationMatrix();
  inc.translation() = xi.tail<3>();
  return inc;
}

}  // namespace

IcpResult align(const Pyramid& source, const Pyramid& target, const Eigen::Isometry3d& guess,
                const Eigen::Isometry3d& anchor, const IcpOptions& o) {
  IcpResult res;
  res.target_from_source = guess;
  const int levels = int(std::min(source.levels.size(), target.levels.size()));
  if (levels == 0) return res;
  const int coarsest = std::clamp(o.coarsest_level, 0, levels - 1);
  const int finest = std::clamp(o.finest_level, 0, coarsest);
  Eigen::Isometry3d T = guess;
  for (int level = coarsest; level >= finest; --level) {
    const PyramidLevel& src = source.levels[size_t(level)];
    const PyramidLevel& tgt = target.levels[size_t(level)];
    const float scale = float(1 << level);
    const int stride = level == 0 ? std::max(1, o.finest_stride) : 1;
    for (int it = 0; it < o.iterations; ++it) {
      const NormalEquations ne =
          linearise(src, tgt, T, stride, o.gate_m * scale, o.huber_m * scale, o.min_normal_cos);
      if (ne.inliers < 60) return res;  // too little overlap to constrain six unknowns
      // Directions the geometry does not fix are held at the anchor (the motion model's
      // prediction): a bare wall and floor leave a slide along their edge free, a lone wall a
      // turn about its normal as well, and noisy normals give such a direction a little
      // spurious information, enough for noise to decide a slide of centimetres. Each block is
      // tested with the other marginalised out (its Schur complement, e.g. S_t = H_tt -
      // H_tr H_rr^-1 H_rt), whose eigenvalues compare like with like: a direction v with less
      // than `weak_ratio` of its block's largest is pinned by a stiff prior on the offset
      // d = log(T anchor^-1) along v, a constraint that holds across iterations and levels
      // ("solution remapping", Zhang, Kaess & Singh, ICRA 2016, anchored to the prediction).
      const Eigen::SelfAdjointEigenSolver<Matrix6d> eig(ne.H, Eigen::EigenvaluesOnly);
      const auto& ev = eig.eigenvalues();
      if (eig.info() != Eigen::Success || !(ev(5) > 0)) return res;
      Matrix6d H = ne.H;
      Vector6d g = ne.g;
      // The rotation's offset is log(R R_anchor^-1); the translation's is the pivot's
      // displacement x - x_anchor, whose Jacobian [x cross v ; v] couples it to the turn.
      const Eigen::AngleAxisd D_rot(T.linear() * anchor.linear().transpose());
      const Eigen::Vector3d x = T * o.pivot, offset_t = x - anchor * o.pivot;
      int pinned = 0;
      for (int block : {0, 3}) {
        const auto es = schur_block(ne.H, block);
        for (int k = 0; k < 3; ++k) {
          if (es.eigenvalues()(k) >= o.weak_ratio[size_t(block / 3)] * es.eigenvalues()(2))
            continue;
          ++pinned;
          const Eigen::Vector3d v = es.eigenvectors().col(k);
          Vector6d J = Vector6d::Zero();
          double offset = 0;
          if (block == 0) {
            J.head<3>() = v;
            offset = v.dot(D_rot.angle() * D_rot.axis());
          } else {
            J << x.cross(v), v;
            offset = v.dot(offset_t);
          }
          H += ev(5) * J * J.transpose();
          g += ev(5) * offset * J;
        }
      }
      // The height, too, when the view holds it weakly (a wall with a strip of floor): a
      // wearer's belt bobs by a centimetre, while ICP let it sink 11 cm in 20 frames there.
      if (o.vertical.squaredNorm() > 0) {
        const auto es = schur_block(ne.H, 3);
        const Eigen::Vector3d& v = o.vertical;
        const double info = v.dot(es.eigenvectors() * es.eigenvalues().asDiagonal() *
                                  es.eigenvectors().transpose() * v);
        if (info < o.vertical_ratio * es.eigenvalues()(2)) {
          ++pinned;
          Vector6d J;
          J << x.cross(v), v;
          H += ev(5) * J * J.transpose();
          g += ev(5) * v.dot(offset_t) * J;
        }
      }
      const Vector6d xi = H.ldlt().solve(-g);
      if (!xi.allFinite()) return res;
      T = increment(xi) * T;
      if (level == finest) {
        res.inliers = ne.inliers;
        res.tested = ne.tested;
        res.inlier_share = ne.tested ? float(ne.inliers) / float(ne.tested) : 0.f;
        res.residual_m = float(std::sqrt(ne.sum_wr2 / ne.sum_w));
        res.degeneracy = float(std::max(0.0, ev(0)) / ev(5));
        res.hessian = ne.H;
        res.pinned = pinned;
      }
      // Converged: the step moves a point 2 m away by less than 0.05 mm.
      if (xi.head<3>().norm() * 2.0 + xi.tail<3>().norm() < 5e-5) break;
    }
  }
  res.target_from_source = rigid(T);
  res.solved = true;
  return res;
}

ViewAgreement agreement(const PyramidLevel& frame, const PyramidLevel& view,
                        const Eigen::Vector3d& axis) {
  ViewAgreement a;
  if (frame.points.size() != view.points.size()) return a;
  const Eigen::Vector3f along = axis.normalized().cast<float>();
  for (size_t i = 0; i < frame.points.size(); ++i) {
    if (!frame.valid(i) || std::abs(frame.normals[i].dot(along)) > 0.9f) continue;
    ++a.frame_points;
    if (!view.valid(i)) continue;
    ++a.overlap;
    const float z = frame.points[i].z();
    a.agree += std::abs(z - view.points[i].z()) <= 0.04f + 0.02f * z;
  }
  return a;
}

Matrix6d measurement_information(const IcpResult& r, const std::array<double, 2>& blind_ratio) {
  using Vector3d = Eigen::Vector3d;
  Matrix6d info = Matrix6d::Zero();
  if (!r.solved) return measurement_information_blind();
  // Strongest direction of each block: what a well-textured view pins between keyframes
  // (measured on the simulated spins: under 0.1 mm and 0.05 degrees, with margin).
  constexpr double strong_sigma[2] = {0.05 * std::numbers::pi / 180, 0.001};
  const Matrix6d blind = measurement_information_blind();
  for (int b = 0; b < 2; ++b) {
    const auto es = schur_block(r.hessian, 3 * b);
    const Vector3d ev = es.eigenvalues().cwiseMax(0.0);
    for (int k = 0; k < 3; ++k) {
      const Vector3d v = es.eigenvectors().col(k);
      const double w = ev(k) >= blind_ratio[size_t(b)] * ev(2) && ev(2) > 0
                           ? ev(k) / (ev(2) * strong_sigma[b] * strong_sigma[b])
                           : blind(3 * b, 3 * b);
      info.block<3, 3>(3 * b, 3 * b) += w * v * v.transpose();
    }
  }
  return info;
}

Matrix6d measurement_information_blind() {
  // What the motion model holds between keyframes where the geometry says nothing: the gyro's
  // rotation and the standing model's translation, which a wearer's sway and shuffle beat by
  // centimetres (measured: up to 3 cm per keyframe in the simulated spins).
  constexpr double sigma_r = 0.5 * std::numbers::pi / 180, sigma_t = 0.02;
  Eigen::Matrix<double, 6, 1> d;
  d << Eigen::Vector3d::Constant(1 / (sigma_r * sigma_r)),
      Eigen::Vector3d::Constant(1 / (sigma_t * sigma_t));
  return d.asDiagonal();
}

}  // namespace hida::tracking
