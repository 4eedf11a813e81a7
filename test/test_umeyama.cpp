// Tests of cpp/include/subt_scoring/umeyama.h.
#include <gtest/gtest.h>

#include <subt_scoring/umeyama.h>

#include <Eigen/Geometry>

#include <cmath>
#include <limits>
#include <random>
#include <string>

using subt_scoring::AlignmentError;
using subt_scoring::RigidTransform;

namespace
{

Eigen::Matrix3d randomRotation(std::mt19937& rng)
{
  std::normal_distribution<double> g(0.0, 1.0);
  Eigen::Quaterniond q(g(rng), g(rng), g(rng), g(rng));
  q.normalize();
  return q.toRotationMatrix();
}

Eigen::Matrix3Xd randomPoints(std::mt19937& rng, int n, double half_width)
{
  std::uniform_real_distribution<double> u(-half_width, half_width);
  while (true)
  {
    Eigen::Matrix3Xd p(3, n);
    for (int i = 0; i < n; ++i)
      p.col(i) = Eigen::Vector3d(u(rng), u(rng), u(rng));
    // Keep well-spread sets only, far from the degeneracy tolerances.
    const Eigen::Matrix3Xd c = p.colwise() - p.rowwise().mean();
    const Eigen::Vector3d s = Eigen::JacobiSVD<Eigen::Matrix3Xd>(c).singularValues();
    if (s(1) / s(0) > 0.05)
      return p;
  }
}

Eigen::Matrix3Xd transformed(const RigidTransform& T, const Eigen::Matrix3Xd& p)
{
  Eigen::Matrix3Xd out(3, p.cols());
  for (int i = 0; i < p.cols(); ++i)
    out.col(i) = T.apply(p.col(i));
  return out;
}

Eigen::Matrix3d rpy(double roll, double pitch, double yaw)
{
  return (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX()))
      .toRotationMatrix();
}

// Expects umeyama to throw an AlignmentError whose message contains `needle`.
void expectAlignmentError(const Eigen::Matrix3Xd& src, const Eigen::Matrix3Xd& dst, const std::string& needle)
{
  try
  {
    subt_scoring::umeyama(src, dst);
    FAIL() << "no AlignmentError; expected one mentioning '" << needle << "'";
  }
  catch (const AlignmentError& e)
  {
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << "message: " << e.what();
  }
}

// Three tags about 2 m apart, like the fiducials at a tunnel entrance.
Eigen::Matrix3Xd entranceTags()
{
  Eigen::Matrix3Xd p(3, 3);
  p.col(0) << 0.5821, 1.6848, 0.501;
  p.col(1) << 0.5821, -1.6848, 0.501;
  p.col(2) << -0.4, 0.1, 2.3;
  return p;
}

}  // namespace

TEST(Umeyama, RecoversRandomRigidTransforms)
{
  std::mt19937 rng(20191);
  std::uniform_int_distribution<int> count(3, 40);
  std::uniform_real_distribution<double> offset(-100.0, 100.0);
  for (int trial = 0; trial < 2000; ++trial)
  {
    RigidTransform truth;
    truth.rotation = randomRotation(rng);
    truth.translation = Eigen::Vector3d(offset(rng), offset(rng), offset(rng));
    const Eigen::Matrix3Xd src = randomPoints(rng, count(rng), 20.0);
    const Eigen::Matrix3Xd dst = transformed(truth, src);

    const RigidTransform fit = subt_scoring::umeyama(src, dst);
    ASSERT_LT((fit.rotation - truth.rotation).cwiseAbs().maxCoeff(), 1e-9) << "trial " << trial;
    ASSERT_LT((fit.translation - truth.translation).cwiseAbs().maxCoeff(), 1e-9) << "trial " << trial;
    ASSERT_EQ(fit.scale, 1.0);
    ASSERT_NEAR(fit.rotation.determinant(), 1.0, 1e-12);
    ASSERT_LT(subt_scoring::residuals(fit, src, dst).maxCoeff(), 1e-9) << "trial " << trial;
  }
}

TEST(Umeyama, RecoversRandomSimilarityTransforms)
{
  std::mt19937 rng(7);
  std::uniform_int_distribution<int> count(3, 40);
  std::uniform_real_distribution<double> offset(-100.0, 100.0);
  std::uniform_real_distribution<double> log_scale(std::log(0.1), std::log(10.0));
  for (int trial = 0; trial < 2000; ++trial)
  {
    RigidTransform truth;
    truth.rotation = randomRotation(rng);
    truth.translation = Eigen::Vector3d(offset(rng), offset(rng), offset(rng));
    truth.scale = std::exp(log_scale(rng));
    const Eigen::Matrix3Xd src = randomPoints(rng, count(rng), 20.0);
    const Eigen::Matrix3Xd dst = transformed(truth, src);

    const RigidTransform fit = subt_scoring::umeyama(src, dst, true);
    ASSERT_NEAR(fit.scale, truth.scale, 1e-9 * truth.scale) << "trial " << trial;
    ASSERT_LT((fit.rotation - truth.rotation).cwiseAbs().maxCoeff(), 1e-9) << "trial " << trial;
    ASSERT_LT((fit.translation - truth.translation).cwiseAbs().maxCoeff(), 1e-9) << "trial " << trial;
    ASSERT_LT(subt_scoring::residuals(fit, src, dst).maxCoeff(), 1e-9) << "trial " << trial;
  }
}

TEST(Umeyama, WithoutScaleIgnoresAScaledDestination)
{
  std::mt19937 rng(3);
  const Eigen::Matrix3Xd src = randomPoints(rng, 10, 5.0);
  const Eigen::Matrix3Xd dst = 2.0 * src;
  const RigidTransform fit = subt_scoring::umeyama(src, dst, false);
  EXPECT_EQ(fit.scale, 1.0);
  EXPECT_LT((fit.rotation - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(Umeyama, ExactWithThreePointsAndNoisyFitIsLeastSquares)
{
  const Eigen::Matrix3Xd src = entranceTags();
  RigidTransform truth;
  truth.rotation = rpy(0.01, -0.02, 1.2);
  truth.translation << 12.0, -3.0, 0.4;
  const RigidTransform fit = subt_scoring::umeyama(src, transformed(truth, src));
  EXPECT_LT((fit.rotation - truth.rotation).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT((fit.translation - truth.translation).cwiseAbs().maxCoeff(), 1e-12);

  // With noise, the fit beats the truth (and small perturbations of the fit).
  std::mt19937 rng(11);
  std::normal_distribution<double> noise(0.0, 0.05);
  const Eigen::Matrix3Xd many = randomPoints(rng, 12, 10.0);
  Eigen::Matrix3Xd dst = transformed(truth, many);
  for (int i = 0; i < dst.cols(); ++i)
    dst.col(i) += Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
  const RigidTransform noisy = subt_scoring::umeyama(many, dst);
  const double best = subt_scoring::residuals(noisy, many, dst).squaredNorm();
  EXPECT_LE(best, subt_scoring::residuals(truth, many, dst).squaredNorm());
  for (int k = 0; k < 3; ++k)
  {
    RigidTransform nudged = noisy;
    nudged.rotation = Eigen::AngleAxisd(1e-4, Eigen::Vector3d::Unit(k)).toRotationMatrix() * noisy.rotation;
    EXPECT_LT(best, subt_scoring::residuals(nudged, many, dst).squaredNorm());
    nudged = noisy;
    nudged.translation(k) += 1e-4;
    EXPECT_LT(best, subt_scoring::residuals(nudged, many, dst).squaredNorm());
  }
}

TEST(Umeyama, MirrorImageGivesAProperRotation)
{
  std::mt19937 rng(5);
  const Eigen::Matrix3d mirror = Eigen::Vector3d(1.0, 1.0, -1.0).asDiagonal();
  for (int trial = 0; trial < 200; ++trial)
  {
    const Eigen::Matrix3Xd src = randomPoints(rng, 8, 10.0);
    const Eigen::Matrix3d R = randomRotation(rng);
    const Eigen::Matrix3Xd dst = R * mirror * src;  // a reflection: no rotation fits exactly
    const RigidTransform fit = subt_scoring::umeyama(src, dst);
    ASSERT_NEAR(fit.rotation.determinant(), 1.0, 1e-9) << "trial " << trial;
    ASSERT_LT((fit.rotation.transpose() * fit.rotation - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff(), 1e-9);
    // The fit is still the best proper rotation: no worse than R itself or R * Rz(pi).
    const double best = subt_scoring::residuals(fit, src, dst).squaredNorm();
    RigidTransform plain;
    plain.rotation = R;
    plain.translation = dst.rowwise().mean() - R * src.rowwise().mean();
    ASSERT_LE(best, subt_scoring::residuals(plain, src, dst).squaredNorm() + 1e-9);
  }
}

TEST(Umeyama, MirroredPlanarPointsAreFitExactlyByAProperRotation)
{
  // Points in the z = 0 plane, mirrored x -> -x: rank(Sigma_xy) = 2 = m - 1 and
  // det(U) det(V) = -1 (eq. 43). A half turn about y maps the plane onto its mirror image.
  Eigen::Matrix3Xd src(3, 4);
  src << 0.0, 2.0, 0.0, 3.0,  //
      0.0, 0.0, 2.0, 1.5,     //
      0.0, 0.0, 0.0, 0.0;
  Eigen::Matrix3Xd dst = src;
  dst.row(0) *= -1.0;
  const RigidTransform fit = subt_scoring::umeyama(src, dst);
  EXPECT_NEAR(fit.rotation.determinant(), 1.0, 1e-12);
  EXPECT_LT((fit.rotation - Eigen::Matrix3d(Eigen::Vector3d(-1.0, 1.0, -1.0).asDiagonal())).cwiseAbs().maxCoeff(),
            1e-12);
  EXPECT_LT(subt_scoring::residuals(fit, src, dst).maxCoeff(), 1e-12);
}

TEST(Umeyama, RejectsTooFewPoints)
{
  expectAlignmentError(Eigen::Matrix3Xd(3, 0), Eigen::Matrix3Xd(3, 0), "got 0");
  expectAlignmentError(Eigen::Matrix3Xd::Zero(3, 1), Eigen::Matrix3Xd::Zero(3, 1), "got 1");
  Eigen::Matrix3Xd two(3, 2);
  two << 0, 1, 0, 0, 0, 0;
  expectAlignmentError(two, two, "at least 3 point pairs to align, got 2");
}

TEST(Umeyama, RejectsMismatchedSizes)
{
  std::mt19937 rng(1);
  expectAlignmentError(randomPoints(rng, 4, 1.0), randomPoints(rng, 5, 1.0), "4 source points vs 5 destination");
}

TEST(Umeyama, RejectsCollinearAndNearlyCollinearPoints)
{
  Eigen::Matrix3Xd line(3, 4);
  line << 0, 1, 2, 3, 0, 2, 4, 6, 1, 1, 1, 1;
  std::mt19937 rng(2);
  const Eigen::Matrix3Xd good = randomPoints(rng, 4, 2.0);
  expectAlignmentError(line, good, "4 source points are (nearly) collinear");
  expectAlignmentError(good, line, "4 destination points are (nearly) collinear");

  // Three points spread over 2 m with the middle one 1 mm off the line.
  Eigen::Matrix3Xd near_line(3, 3);
  near_line << 0.0, 1.0, 2.0, 0.0, 0.001, 0.0, 0.5, 0.5, 0.5;
  expectAlignmentError(near_line, entranceTags(), "collinear");

  // ... but three tags a couple of metres apart are fine, even with 10 cm "off line".
  EXPECT_NO_THROW(subt_scoring::umeyama(entranceTags(), entranceTags()));
  Eigen::Matrix3Xd shallow(3, 3);
  shallow << 0.0, 1.0, 2.0, 0.0, 0.1, 0.0, 0.5, 0.5, 0.5;
  EXPECT_NO_THROW(subt_scoring::umeyama(shallow, entranceTags()));
}

TEST(Umeyama, RejectsCoincidentPoints)
{
  const Eigen::Matrix3Xd same = Eigen::Vector3d(1.0, 2.0, 3.0).replicate(1, 5);
  expectAlignmentError(same, entranceTags().replicate(1, 2).leftCols(5), "5 source points are coincident");
  expectAlignmentError(entranceTags(), Eigen::Matrix3Xd::Zero(3, 3), "3 destination points are coincident");
}

TEST(Umeyama, RejectsNonFiniteCoordinates)
{
  Eigen::Matrix3Xd bad = entranceTags();
  bad(1, 2) = std::numeric_limits<double>::quiet_NaN();
  expectAlignmentError(bad, entranceTags(), "source point 2 has a non-finite coordinate");
  expectAlignmentError(entranceTags(), bad, "destination point 2 has a non-finite coordinate");
  bad(1, 2) = std::numeric_limits<double>::infinity();
  expectAlignmentError(bad, entranceTags(), "non-finite");
}

TEST(Umeyama, RejectsRankDeficientCorrespondences)
{
  // Source spread along x and y, destination along x and z, with the y and z spreads
  // uncorrelated over the point order: Sigma_xy has rank 1.
  Eigen::Matrix3Xd src(3, 4), dst(3, 4);
  src << 1, -1, 1, -1,  //
      1, 1, -1, -1,     //
      0, 0, 0, 0;
  dst << 1, -1, 1, -1,  //
      0, 0, 0, 0,       //
      1, -1, -1, 1;
  expectAlignmentError(src, dst, "rank(Sigma_xy) < 2");
}

TEST(Umeyama, MatrixAndApplyAgree)
{
  RigidTransform T;
  T.rotation = rpy(0.3, -0.2, 2.0);
  T.translation << 1.0, -2.0, 3.0;
  T.scale = 1.5;
  const Eigen::Matrix4d m = T.matrix();
  const Eigen::Vector3d p(0.7, -1.1, 4.0);
  EXPECT_LT((m.topLeftCorner<3, 3>() - 1.5 * T.rotation).cwiseAbs().maxCoeff(), 1e-15);
  EXPECT_EQ(m.row(3), Eigen::RowVector4d(0, 0, 0, 1));
  EXPECT_LT(((m * p.homogeneous()).head<3>() - T.apply(p)).norm(), 1e-12);
  EXPECT_LT((T.apply(p) - (1.5 * T.rotation * p + T.translation)).norm(), 1e-12);
}

TEST(Flatten, RecoversAYawOnlyTruthExactly)
{
  std::mt19937 rng(9);
  std::uniform_real_distribution<double> angle(-M_PI, M_PI);
  for (int trial = 0; trial < 200; ++trial)
  {
    RigidTransform truth;
    truth.rotation = rpy(0.0, 0.0, angle(rng));
    truth.translation << 3.0, -40.0, 1.5;
    const Eigen::Matrix3Xd src = randomPoints(rng, 5, 10.0);
    const Eigen::Matrix3Xd dst = transformed(truth, src);
    const RigidTransform flat = subt_scoring::flatten(subt_scoring::umeyama(src, dst), src, dst);
    ASSERT_LT((flat.rotation - truth.rotation).cwiseAbs().maxCoeff(), 1e-9) << "trial " << trial;
    ASSERT_LT((flat.translation - truth.translation).cwiseAbs().maxCoeff(), 1e-9) << "trial " << trial;
    ASSERT_LT(subt_scoring::residuals(flat, src, dst).maxCoeff(), 1e-9);
  }
}

TEST(Flatten, ZeroesRollAndPitchOfATiltedFit)
{
  std::mt19937 rng(10);
  RigidTransform truth;
  truth.rotation = rpy(0.15, -0.1, 0.8);
  truth.translation << -2.0, 5.0, 0.3;
  const Eigen::Matrix3Xd src = randomPoints(rng, 6, 10.0);
  const Eigen::Matrix3Xd dst = transformed(truth, src);
  const RigidTransform fit = subt_scoring::umeyama(src, dst);
  const RigidTransform flat = subt_scoring::flatten(fit, src, dst);

  EXPECT_NEAR(flat.rotation(2, 2), 1.0, 1e-15);
  EXPECT_NEAR(flat.rotation(0, 2), 0.0, 1e-15);
  EXPECT_NEAR(flat.rotation(1, 2), 0.0, 1e-15);
  EXPECT_NEAR(flat.rotation(2, 0), 0.0, 1e-15);
  EXPECT_NEAR(flat.rotation(2, 1), 0.0, 1e-15);
  EXPECT_NEAR(std::atan2(flat.rotation(1, 0), flat.rotation(0, 0)), 0.8, 1e-9);  // the yaw is kept
  EXPECT_NEAR(flat.rotation.determinant(), 1.0, 1e-12);
  EXPECT_EQ(flat.scale, fit.scale);
  // Centroids match: t = mean(dst) - s Rz mean(src).
  EXPECT_LT((flat.apply(src.rowwise().mean()) - dst.rowwise().mean()).norm(), 1e-9);
  // Now residuals are not zero: the tilt is gone.
  EXPECT_GT(subt_scoring::residuals(flat, src, dst).maxCoeff(), 0.1);
}

TEST(Flatten, KeepsTheScale)
{
  std::mt19937 rng(12);
  RigidTransform truth;
  truth.rotation = rpy(0.0, 0.0, -2.5);
  truth.translation << 1.0, 2.0, 3.0;
  truth.scale = 0.5;
  const Eigen::Matrix3Xd src = randomPoints(rng, 6, 10.0);
  const Eigen::Matrix3Xd dst = transformed(truth, src);
  const RigidTransform flat = subt_scoring::flatten(subt_scoring::umeyama(src, dst, true), src, dst);
  EXPECT_NEAR(flat.scale, 0.5, 1e-12);
  EXPECT_LT((flat.translation - truth.translation).norm(), 1e-9);
}

TEST(Residuals, AreDistancesPerPoint)
{
  const Eigen::Matrix3Xd src = entranceTags();
  Eigen::Matrix3Xd dst = src;
  dst.col(0) += Eigen::Vector3d(0.3, 0.0, 0.4);  // 0.5 m
  dst.col(2) += Eigen::Vector3d(0.0, -0.1, 0.0);  // 0.1 m
  const Eigen::VectorXd r = subt_scoring::residuals(RigidTransform(), src, dst);
  ASSERT_EQ(r.size(), 3);
  EXPECT_NEAR(r(0), 0.5, 1e-15);
  EXPECT_NEAR(r(1), 0.0, 1e-15);
  EXPECT_NEAR(r(2), 0.1, 1e-15);

  RigidTransform shift;
  shift.translation << 1.0, 0.0, 0.0;
  const Eigen::VectorXd moved = subt_scoring::residuals(shift, src, src);
  EXPECT_NEAR(moved.maxCoeff(), 1.0, 1e-15);
  EXPECT_NEAR(moved.minCoeff(), 1.0, 1e-15);

  EXPECT_EQ(subt_scoring::residuals(shift, Eigen::Matrix3Xd(3, 0), Eigen::Matrix3Xd(3, 0)).size(), 0);
  EXPECT_THROW(subt_scoring::residuals(shift, src, src.leftCols(2)), AlignmentError);
}

int main(int argc, char** argv)
{
  testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}

TEST(YawOnly, RecoversAYawOnlyTruthExactly)
{
  std::mt19937 rng(11);
  for (int trial = 0; trial < 100; ++trial)
  {
    RigidTransform truth;
    truth.rotation = rpy(0.0, 0.0, std::uniform_real_distribution<double>(-M_PI, M_PI)(rng));
    truth.translation = Eigen::Vector3d(5.0, -3.0, 1.5) * std::uniform_real_distribution<double>(-4, 4)(rng);
    const Eigen::Matrix3Xd src = randomPoints(rng, 3 + trial % 5, 10.0);
    const RigidTransform T = subt_scoring::yawOnly(src, transformed(truth, src));
    EXPECT_TRUE(T.rotation.isApprox(truth.rotation, 1e-9));
    EXPECT_TRUE((T.translation - truth.translation).norm() < 1e-9);
  }
}

TEST(YawOnly, IsTheLeastSquaresYawNotTheFlattenedFit)
{
  // A tilted truth: the 4-DoF optimum has a lower error than zeroing the full fit's
  // roll and pitch, and no yaw on a fine grid around it does better.
  std::mt19937 rng(5);
  RigidTransform truth;
  truth.rotation = rpy(0.15, -0.1, 0.7);
  truth.translation = Eigen::Vector3d(2, 1, 0.5);
  const Eigen::Matrix3Xd src = randomPoints(rng, 8, 10.0);
  const Eigen::Matrix3Xd dst = transformed(truth, src);
  const RigidTransform yaw = subt_scoring::yawOnly(src, dst);
  const RigidTransform flat = subt_scoring::flatten(subt_scoring::umeyama(src, dst), src, dst);
  const double e_yaw = subt_scoring::residuals(yaw, src, dst).squaredNorm();
  EXPECT_LE(e_yaw, subt_scoring::residuals(flat, src, dst).squaredNorm() + 1e-12);
  const double best = std::atan2(yaw.rotation(1, 0), yaw.rotation(0, 0));
  for (double d = -0.05; d <= 0.05; d += 0.001)
  {
    RigidTransform probe;
    probe.rotation = rpy(0, 0, best + d);
    probe.translation = dst.rowwise().mean() - probe.rotation * src.rowwise().mean();
    EXPECT_GE(subt_scoring::residuals(probe, src, dst).squaredNorm(), e_yaw - 1e-9);
  }
}

TEST(YawOnly, RejectsTooFewAndXyCoincidentPoints)
{
  Eigen::Matrix3Xd two(3, 2);
  two << 0, 1, 0, 0, 0, 0;
  EXPECT_THROW(subt_scoring::yawOnly(two, two), AlignmentError);
  Eigen::Matrix3Xd column(3, 3);
  column << 1, 1, 1, 2, 2, 2, 0, 1, 2;  // one vertical line: no yaw information
  EXPECT_THROW(subt_scoring::yawOnly(column, column), AlignmentError);
}

TEST(FitFiducials, LeaveOneOutFlagsAndRejectsA10mOutlier)
{
  std::mt19937 rng(3);
  RigidTransform truth;
  truth.rotation = randomRotation(rng);
  truth.translation = Eigen::Vector3d(-7, 2, 0.3);
  const Eigen::Matrix3Xd src = randomPoints(rng, 6, 15.0);
  Eigen::Matrix3Xd dst = transformed(truth, src);
  dst.col(4) += Eigen::Vector3d(10.0, 0.0, 0.0);
  const subt_scoring::FiducialFit all = subt_scoring::fitFiducials(src, dst, subt_scoring::AlignmentModel::Full);
  EXPECT_EQ(all.used.size(), 6u);
  EXPECT_TRUE(all.rejected.empty());
  int worst = 0;
  all.leave_one_out.maxCoeff(&worst);
  EXPECT_EQ(worst, 4);
  EXPECT_NEAR(all.leave_one_out(4), 10.0, 1e-9);  // the others fit exactly, so it is 10 m off them
  const subt_scoring::FiducialFit cleaned =
      subt_scoring::fitFiducials(src, dst, subt_scoring::AlignmentModel::Full, 1.0);
  ASSERT_EQ(cleaned.rejected, std::vector<int>({4}));
  EXPECT_TRUE(cleaned.transform.rotation.isApprox(truth.rotation, 1e-9));
  EXPECT_NEAR(cleaned.residuals(4), 10.0, 1e-9);
  EXPECT_LT(cleaned.residuals.head<4>().maxCoeff(), 1e-9);
  EXPECT_GT(cleaned.collinearity, 0.05);
}

TEST(FitFiducials, NeverRejectsBelowThreePointsAndLeaveOneOutNeedsFour)
{
  std::mt19937 rng(8);
  const Eigen::Matrix3Xd src = randomPoints(rng, 3, 5.0);
  Eigen::Matrix3Xd dst = src;
  dst.col(0) += Eigen::Vector3d(3, 0, 0);
  const subt_scoring::FiducialFit f = subt_scoring::fitFiducials(src, dst, subt_scoring::AlignmentModel::Full, 0.1);
  EXPECT_EQ(f.used.size(), 3u);
  EXPECT_TRUE(std::isnan(f.leave_one_out(0)));
}

TEST(FitFiducials, PlanarityOfAGateIsSmall)
{
  Eigen::Matrix3Xd gate(3, 3);  // the SR entrance tags 4, 5, 6 (x, y, z columns)
  gate << 0.5821, 0.5746, 0.5829, 1.6848, 0.2644, -1.674, 0.501, 2.5562, 0.9853;
  const subt_scoring::FiducialFit f = subt_scoring::fitFiducials(gate, gate, subt_scoring::AlignmentModel::Full);
  EXPECT_LT(f.planarity, 1e-6);  // three points always span a plane
  EXPECT_GT(f.collinearity, 0.3);
}
