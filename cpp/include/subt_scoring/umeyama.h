// Least-squares rigid (or similarity) alignment of two corresponding point sets.
//
// Header-only, Eigen only (no ROS), shared by the frame_aligner node and the Python
// binding subt_scoring._umeyama.
//
// Reference (equation numbers below refer to it):
//   S. Umeyama, "Least-squares estimation of transformation parameters between two
//   point patterns", IEEE Trans. Pattern Analysis and Machine Intelligence 13(4),
//   pp. 376-380, 1991.
//
// Given corresponding points x_i (src) and y_i (dst), i = 1..n, in m = 3 dimensions,
// umeyama() finds R in SO(3), t and (optionally) c > 0 minimising
//   e^2(R, t, c) = 1/n sum_i |y_i - (c R x_i + t)|^2.
#ifndef SUBT_SCORING_UMEYAMA_H
#define SUBT_SCORING_UMEYAMA_H

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <Eigen/SVD>

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace subt_scoring
{

// Thrown for inputs the alignment cannot be computed from; what() says why.
class AlignmentError : public std::runtime_error
{
public:
  explicit AlignmentError(const std::string& what) : std::runtime_error(what) {}
};

// p -> scale * rotation * p + translation.
struct RigidTransform
{
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();
  double scale = 1.0;

  // Homogeneous 4x4 matrix; the scale is folded into the upper-left 3x3 block.
  Eigen::Matrix4d matrix() const
  {
    Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
    m.topLeftCorner<3, 3>() = scale * rotation;
    m.topRightCorner<3, 1>() = translation;
    return m;
  }

  Eigen::Vector3d apply(const Eigen::Vector3d& p) const
  {
    return scale * (rotation * p) + translation;
  }
};

// Tolerances of the degeneracy checks (all relative, so independent of units):
//
// kCoincidentTolerance: a point set is "coincident" when its RMS distance from its
//   centroid is at most this times max(1, largest absolute coordinate), i.e. all the
//   points are the same point up to rounding.
// kCollinearTolerance: a point set is "(near-)collinear" when sigma_2 / sigma_1 of its
//   centred 3xN point matrix is below this. sigma_1 measures the spread along the best
//   line, sigma_2 the spread away from it, so 3 points spread over 2 m with the middle
//   one 1 mm off the line (ratio ~6e-4) fail, while any 3 tags a couple of metres
//   apart that form a visible triangle (ratio >> 1e-2) pass. Below this ratio the
//   rotation about that line is decided by millimetre-level noise.
// kRankTolerance: rank(Sigma_xy) >= m - 1 (required by the theorem, see eq. 39-43)
//   is checked numerically as d_2 > kRankTolerance * d_1 for the singular values
//   d_1 >= d_2 >= d_3 of Sigma_xy.
constexpr double kCoincidentTolerance = 1e-9;
constexpr double kCollinearTolerance = 1e-3;
constexpr double kRankTolerance = 1e-9;

namespace detail
{

inline void checkSizes(const Eigen::Matrix3Xd& src, const Eigen::Matrix3Xd& dst)
{
  if (src.cols() != dst.cols())
  {
    std::ostringstream msg;
    msg << "source and destination point sets differ in size: " << src.cols() << " source points vs "
        << dst.cols() << " destination points";
    throw AlignmentError(msg.str());
  }
}

inline void checkFinite(const Eigen::Matrix3Xd& points, const char* which)
{
  for (Eigen::Index i = 0; i < points.cols(); ++i)
  {
    if (!points.col(i).allFinite())
    {
      std::ostringstream msg;
      msg << which << " point " << i << " has a non-finite coordinate (" << points(0, i) << ", " << points(1, i)
          << ", " << points(2, i) << ")";
      throw AlignmentError(msg.str());
    }
  }
}

// Rejects coincident and (near-)collinear point sets; see the tolerances above.
inline void checkSpread(const Eigen::Matrix3Xd& points, const char* which)
{
  const Eigen::Vector3d mean = points.rowwise().mean();
  const Eigen::Matrix3Xd centred = points.colwise() - mean;
  const double n = static_cast<double>(points.cols());
  const double magnitude = std::max(1.0, points.cwiseAbs().maxCoeff());
  const Eigen::JacobiSVD<Eigen::Matrix3Xd> svd(centred);  // singular values only
  const Eigen::Vector3d sigma = svd.singularValues();     // descending
  const double rms_spread = sigma.norm() / std::sqrt(n);
  if (rms_spread <= kCoincidentTolerance * magnitude)
  {
    std::ostringstream msg;
    msg << "the " << points.cols() << " " << which << " points are coincident (RMS distance from their centroid "
        << rms_spread << " m)";
    throw AlignmentError(msg.str());
  }
  const double ratio = sigma(1) / sigma(0);
  if (ratio < kCollinearTolerance)
  {
    std::ostringstream msg;
    msg << "the " << points.cols() << " " << which << " points are (nearly) collinear: singular value ratio "
        << "sigma2/sigma1 = " << ratio << " < " << kCollinearTolerance
        << " (RMS distance from their best-fit line " << sigma.tail<2>().norm() / std::sqrt(n) << " m)";
    throw AlignmentError(msg.str());
  }
}

}  // namespace detail

// Least-squares dst_i ~= s R src_i + t over the columns of src and dst (3xN each,
// column i of src corresponds to column i of dst). With with_scale = false, s = 1.
//
// Throws AlignmentError when the sets differ in size, have fewer than 3 points, hold
// a non-finite coordinate, either set is coincident or (near-)collinear, or
// rank(Sigma_xy) < m - 1.
inline RigidTransform umeyama(const Eigen::Matrix3Xd& src, const Eigen::Matrix3Xd& dst, bool with_scale = false)
{
  detail::checkSizes(src, dst);
  const Eigen::Index n_points = src.cols();
  if (n_points < 3)
  {
    std::ostringstream msg;
    msg << "need at least 3 point pairs to align, got " << n_points;
    throw AlignmentError(msg.str());
  }
  detail::checkFinite(src, "source");
  detail::checkFinite(dst, "destination");
  detail::checkSpread(src, "source");
  detail::checkSpread(dst, "destination");

  const double n = static_cast<double>(n_points);
  const int m = 3;

  // eq. 34, 35: mu_x = 1/n sum x_i, mu_y = 1/n sum y_i.
  const Eigen::Vector3d mu_x = src.rowwise().mean();
  const Eigen::Vector3d mu_y = dst.rowwise().mean();
  const Eigen::Matrix3Xd xc = src.colwise() - mu_x;
  const Eigen::Matrix3Xd yc = dst.colwise() - mu_y;

  // eq. 36: sigma_x^2 = 1/n sum |x_i - mu_x|^2 (needed for the scale only).
  const double sigma_x2 = xc.squaredNorm() / n;

  // eq. 38: Sigma_xy = 1/n sum (y_i - mu_y)(x_i - mu_x)^T.
  const Eigen::Matrix3d sigma_xy = yc * xc.transpose() / n;

  // SVD Sigma_xy = U D V^T, D = diag(d_i), d_1 >= d_2 >= d_3 >= 0.
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(sigma_xy, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Matrix3d& U = svd.matrixU();
  const Eigen::Matrix3d& V = svd.matrixV();
  const Eigen::Vector3d d = svd.singularValues();

  // The theorem needs rank(Sigma_xy) >= m - 1 (eq. 39 for rank m, eq. 43 for m - 1).
  if (!(d(0) > 0.0) || d(m - 2) <= kRankTolerance * d(0))
  {
    std::ostringstream msg;
    msg << "rank(Sigma_xy) < " << (m - 1) << " for " << n_points << " point pairs (singular values " << d(0) << ", "
        << d(1) << ", " << d(2) << "): the point correspondences do not determine a rotation";
    throw AlignmentError(msg.str());
  }

  // eq. 39 / 43: S = I, or S = diag(1, 1, -1) in the reflection case. eq. 39 decides
  // by det(Sigma_xy) when rank = m, eq. 43 by det(U) det(V) when rank = m - 1; the
  // sign of det(U) det(V) equals that of det(Sigma_xy) whenever the latter is non-zero,
  // so det(U) det(V) < 0 covers both: flip the last singular vector.
  Eigen::Vector3d s_diag = Eigen::Vector3d::Ones();
  if (U.determinant() * V.determinant() < 0.0)
    s_diag(m - 1) = -1.0;

  RigidTransform T;
  // eq. 40: R = U S V^T.
  T.rotation = U * s_diag.asDiagonal() * V.transpose();
  // eq. 42: c = 1/sigma_x^2 tr(D S).
  T.scale = with_scale ? d.dot(s_diag) / sigma_x2 : 1.0;
  // eq. 41: t = mu_y - c R mu_x.
  T.translation = mu_y - T.scale * T.rotation * mu_x;
  return T;
}

// The initialize_flat option: the same transform with its rotation reduced to yaw.
//
// The yaw is that of T.rotation in the Z-Y-X (yaw-pitch-roll) convention,
// yaw = atan2(R(1,0), R(0,0)); roll and pitch are set to zero, so the result's
// rotation is Rz(yaw) (ill-defined only at pitch = +-90 deg, where yaw = atan2(0, 0)).
// The scale is kept. The translation is then re-derived so that the centroids match,
//   t = mean(dst) - s Rz mean(src),
// which is the least-squares translation for the fixed s Rz (eq. 41 with R = Rz).
// src and dst are the point sets T was fitted on.
inline RigidTransform flatten(const RigidTransform& T, const Eigen::Matrix3Xd& src, const Eigen::Matrix3Xd& dst)
{
  detail::checkSizes(src, dst);
  if (src.cols() == 0)
    throw AlignmentError("cannot flatten a transform on 0 point pairs");
  detail::checkFinite(src, "source");
  detail::checkFinite(dst, "destination");
  const double yaw = std::atan2(T.rotation(1, 0), T.rotation(0, 0));
  RigidTransform flat;
  flat.scale = T.scale;
  flat.rotation = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  flat.translation = dst.rowwise().mean() - flat.scale * flat.rotation * src.rowwise().mean();
  return flat;
}

// Per point pair, |T(src_i) - dst_i| (metres when the points are in metres).
inline Eigen::VectorXd residuals(const RigidTransform& T, const Eigen::Matrix3Xd& src, const Eigen::Matrix3Xd& dst)
{
  detail::checkSizes(src, dst);
  const Eigen::Matrix3Xd mapped = (T.scale * T.rotation * src).colwise() + T.translation;
  return (mapped - dst).colwise().norm().transpose();
}


// The 4-DoF (x, y, z, yaw) least-squares alignment: dst_i ~= Rz(yaw) src_i + t, the
// rotation restricted to the z axis (gravity) and no scale. This is the exact
// minimiser of sum_i |Rz src_i + t - dst_i|^2 over yaw and t, not the full fit with
// roll and pitch zeroed afterwards (that is flatten()):
//   with centred points a_i = src_i - mean(src), b_i = dst_i - mean(dst), the z terms
//   do not depend on yaw and the xy terms are minimised by
//     yaw = atan2(sum_i (a_x b_y - a_y b_x), sum_i (a_x b_x + a_y b_y)),
//   and t = mean(dst) - Rz mean(src) (the centroid condition, as eq. 41).
// Throws AlignmentError for fewer than 3 pairs, non-finite coordinates, or source or
// destination points coincident in the xy plane (their yaw is then undetermined).
inline RigidTransform yawOnly(const Eigen::Matrix3Xd& src, const Eigen::Matrix3Xd& dst)
{
  detail::checkSizes(src, dst);
  if (src.cols() < 3)
  {
    std::ostringstream msg;
    msg << "need at least 3 point pairs to align, got " << src.cols();
    throw AlignmentError(msg.str());
  }
  detail::checkFinite(src, "source");
  detail::checkFinite(dst, "destination");
  const Eigen::Vector3d mu_x = src.rowwise().mean();
  const Eigen::Vector3d mu_y = dst.rowwise().mean();
  const Eigen::Matrix3Xd a = src.colwise() - mu_x;
  const Eigen::Matrix3Xd b = dst.colwise() - mu_y;
  const double magnitude = std::max(1.0, std::max(src.cwiseAbs().maxCoeff(), dst.cwiseAbs().maxCoeff()));
  const double n = static_cast<double>(src.cols());
  for (const auto* set : {&a, &b})
  {
    const double spread = std::sqrt(set->topRows<2>().squaredNorm() / n);
    if (spread <= kCoincidentTolerance * magnitude)
      throw AlignmentError("the points are coincident in the xy plane: a yaw-only alignment is undetermined");
  }
  const double sin_sum = (a.row(0).cwiseProduct(b.row(1)) - a.row(1).cwiseProduct(b.row(0))).sum();
  const double cos_sum = (a.row(0).cwiseProduct(b.row(0)) + a.row(1).cwiseProduct(b.row(1))).sum();
  RigidTransform T;
  T.rotation = Eigen::AngleAxisd(std::atan2(sin_sum, cos_sum), Eigen::Vector3d::UnitZ()).toRotationMatrix();
  T.translation = mu_y - T.rotation * mu_x;
  return T;
}

// Which transform a fiducial alignment fits.
enum class AlignmentModel
{
  Full,     // rigid 6-DoF, umeyama()
  Flat,     // rigid 6-DoF, then roll and pitch zeroed: flatten(), the original's initialize_flat
  YawOnly,  // 4-DoF least squares: yawOnly()
};

inline RigidTransform fit(const Eigen::Matrix3Xd& src, const Eigen::Matrix3Xd& dst, AlignmentModel model)
{
  switch (model)
  {
    case AlignmentModel::YawOnly:
      return yawOnly(src, dst);
    case AlignmentModel::Flat:
      return flatten(umeyama(src, dst, false), src, dst);
    default:
      return umeyama(src, dst, false);
  }
}

// A fiducial alignment with its diagnostics.
struct FiducialFit
{
  RigidTransform transform;
  std::vector<int> used;          // indices of the pairs in the fit
  std::vector<int> rejected;      // indices dropped as outliers, in the order they were dropped
  Eigen::VectorXd residuals;      // per pair (all of them, rejected included), under `transform`, metres
  Eigen::VectorXd leave_one_out;  // per pair: its distance under the fit of the other used pairs
                                  // (rejected pairs: under `transform`); NaN where that fit is undefined
  double collinearity = 0.0;      // sigma2/sigma1 of the used source points (0: on a line)
  double planarity = 0.0;         // sigma3/sigma1 (0: in a plane; a gate's tags are nearly planar)
};

namespace detail
{

inline Eigen::Matrix3Xd columns(const Eigen::Matrix3Xd& m, const std::vector<int>& idx)
{
  Eigen::Matrix3Xd out(3, idx.size());
  for (std::size_t k = 0; k < idx.size(); ++k)
    out.col(k) = m.col(idx[k]);
  return out;
}

// Leave-one-out residual of each pair in `idx` (NaN when the others cannot be fitted).
inline Eigen::VectorXd leaveOneOut(const Eigen::Matrix3Xd& src, const Eigen::Matrix3Xd& dst,
                                   const std::vector<int>& idx, AlignmentModel model)
{
  Eigen::VectorXd out = Eigen::VectorXd::Constant(idx.size(), std::numeric_limits<double>::quiet_NaN());
  if (idx.size() < 4)
    return out;
  for (std::size_t k = 0; k < idx.size(); ++k)
  {
    std::vector<int> others;
    for (std::size_t j = 0; j < idx.size(); ++j)
      if (j != k)
        others.push_back(idx[j]);
    try
    {
      const RigidTransform T = fit(columns(src, others), columns(dst, others), model);
      out(k) = (T.apply(src.col(idx[k])) - dst.col(idx[k])).norm();
    }
    catch (const AlignmentError&)
    {
    }
  }
  return out;
}

}  // namespace detail

// Fits `model` on every pair; with reject_threshold > 0, repeatedly drops the pair
// whose leave-one-out residual is largest and above the threshold (metres), as long as
// more than 3 pairs remain, then refits. Leave-one-out residuals say how well each
// fiducial is predicted by the others: one surveyed or observed 10 m off stands out
// even where its plain residual is shared out among the rest by the least squares.
// Throws AlignmentError as fit() does.
inline FiducialFit fitFiducials(const Eigen::Matrix3Xd& src, const Eigen::Matrix3Xd& dst, AlignmentModel model,
                                double reject_threshold = 0.0)
{
  detail::checkSizes(src, dst);
  FiducialFit out;
  for (Eigen::Index i = 0; i < src.cols(); ++i)
    out.used.push_back(static_cast<int>(i));
  while (reject_threshold > 0.0 && out.used.size() > 3)
  {
    const Eigen::VectorXd loo = detail::leaveOneOut(src, dst, out.used, model);
    Eigen::Index worst = -1;
    for (Eigen::Index k = 0; k < loo.size(); ++k)
      if (std::isfinite(loo(k)) && loo(k) > reject_threshold && (worst < 0 || loo(k) > loo(worst)))
        worst = k;
    if (worst < 0)
      break;
    out.rejected.push_back(out.used[worst]);
    out.used.erase(out.used.begin() + worst);
  }
  const Eigen::Matrix3Xd s = detail::columns(src, out.used);
  const Eigen::Matrix3Xd d = detail::columns(dst, out.used);
  out.transform = fit(s, d, model);
  out.residuals = residuals(out.transform, src, dst);
  out.leave_one_out = out.residuals;
  const Eigen::VectorXd loo = detail::leaveOneOut(src, dst, out.used, model);
  for (std::size_t k = 0; k < out.used.size(); ++k)
    out.leave_one_out(out.used[k]) = loo(k);
  const Eigen::JacobiSVD<Eigen::Matrix3Xd> svd(s.colwise() - s.rowwise().mean());
  const Eigen::Vector3d sigma = svd.singularValues();
  out.collinearity = sigma(0) > 0.0 ? sigma(1) / sigma(0) : 0.0;
  out.planarity = sigma(0) > 0.0 ? sigma(2) / sigma(0) : 0.0;
  return out;
}

}  // namespace subt_scoring

#endif  // SUBT_SCORING_UMEYAMA_H
