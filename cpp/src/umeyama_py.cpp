// subt_scoring._umeyama: the frame aligner's Umeyama code (cpp/include/subt_scoring/umeyama.h)
// for Python, so the Python scorer and the C++ node align with the very same code.
//
//   align(src, dst, with_scale=False, flat=False, yaw_only=False) -> numpy (4, 4) float64
//   fit_fiducials(src, dst, model="full", reject_threshold=0.0) -> dict (see its doc)
//   residuals(T, src, dst) -> numpy (N,) float64
//   AlignmentError (subclass of ValueError)
//
// src and dst are (N, 3) arrays, one point a row, row i of src corresponding to row i
// of dst.
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <subt_scoring/umeyama.h>

#include <cmath>
#include <sstream>
#include <string>

namespace py = pybind11;
using subt_scoring::RigidTransform;

namespace
{

using FloatArray = py::array_t<double, py::array::c_style | py::array::forcecast>;

std::string shapeOf(const py::array& a)
{
  std::ostringstream out;
  out << "(";
  for (py::ssize_t i = 0; i < a.ndim(); ++i)
    out << (i ? ", " : "") << a.shape(i);
  out << (a.ndim() == 1 ? ",)" : ")");
  return out.str();
}

// (N, 3) array -> 3xN matrix (column i = row i).
Eigen::Matrix3Xd toPoints(const FloatArray& a, const char* name)
{
  if (a.ndim() != 2 || a.shape(1) != 3)
    throw py::value_error(std::string(name) + " must be an (N, 3) array of points, one a row; got shape " +
                          shapeOf(a));
  const auto r = a.unchecked<2>();
  Eigen::Matrix3Xd points(3, r.shape(0));
  for (py::ssize_t i = 0; i < r.shape(0); ++i)
    for (py::ssize_t k = 0; k < 3; ++k)
      points(k, i) = r(i, k);
  return points;
}

// A (4, 4) homogeneous similarity matrix -> RigidTransform (scale = cbrt(det A)).
RigidTransform toTransform(const FloatArray& a)
{
  if (a.ndim() != 2 || a.shape(0) != 4 || a.shape(1) != 4)
    throw py::value_error("T must be a (4, 4) homogeneous transform; got shape " + shapeOf(a));
  const auto r = a.unchecked<2>();
  Eigen::Matrix4d m;
  for (int i = 0; i < 4; ++i)
    for (int k = 0; k < 4; ++k)
      m(i, k) = r(i, k);
  if (!m.allFinite())
    throw py::value_error("T has a non-finite entry");
  if (m.row(3) != Eigen::RowVector4d(0, 0, 0, 1))
    throw py::value_error("T's last row must be [0, 0, 0, 1]");
  const Eigen::Matrix3d a3 = m.topLeftCorner<3, 3>();
  const double det = a3.determinant();
  if (!(det > 0.0))
    throw py::value_error("T's upper-left 3x3 block must have a positive determinant");
  RigidTransform T;
  T.scale = std::cbrt(det);
  T.rotation = a3 / T.scale;
  T.translation = m.topRightCorner<3, 1>();
  return T;
}

Eigen::Matrix4d align(const FloatArray& src, const FloatArray& dst, bool with_scale, bool flat, bool yaw_only)
{
  const Eigen::Matrix3Xd s = toPoints(src, "src");
  const Eigen::Matrix3Xd d = toPoints(dst, "dst");
  if (yaw_only && (flat || with_scale))
    throw py::value_error("yaw_only excludes flat and with_scale");
  if (yaw_only)
    return subt_scoring::yawOnly(s, d).matrix();
  RigidTransform T = subt_scoring::umeyama(s, d, with_scale);
  if (flat)
    T = subt_scoring::flatten(T, s, d);
  return T.matrix();
}

Eigen::VectorXd residuals(const FloatArray& T, const FloatArray& src, const FloatArray& dst)
{
  return subt_scoring::residuals(toTransform(T), toPoints(src, "src"), toPoints(dst, "dst"));
}

subt_scoring::AlignmentModel toModel(const std::string& name)
{
  if (name == "full")
    return subt_scoring::AlignmentModel::Full;
  if (name == "flat")
    return subt_scoring::AlignmentModel::Flat;
  if (name == "yaw")
    return subt_scoring::AlignmentModel::YawOnly;
  throw py::value_error("model must be 'full', 'flat' or 'yaw', not '" + name + "'");
}

py::dict fitFiducials(const FloatArray& src, const FloatArray& dst, const std::string& model,
                      double reject_threshold)
{
  const subt_scoring::FiducialFit f =
      subt_scoring::fitFiducials(toPoints(src, "src"), toPoints(dst, "dst"), toModel(model), reject_threshold);
  py::dict out;
  out["T"] = f.transform.matrix();
  out["used"] = f.used;
  out["rejected"] = f.rejected;
  out["residuals"] = f.residuals;
  out["leave_one_out"] = f.leave_one_out;
  out["collinearity"] = f.collinearity;
  out["planarity"] = f.planarity;
  return out;
}

}  // namespace

PYBIND11_MODULE(_umeyama, m)
{
  m.doc() = "Umeyama (1991) least-squares alignment of corresponding point sets, shared with the "
            "frame_aligner node (cpp/include/subt_scoring/umeyama.h).";
  m.attr("__version__") = SUBT_SCORING_VERSION;

  py::register_exception<subt_scoring::AlignmentError>(m, "AlignmentError", PyExc_ValueError);

  m.def("align", &align, py::arg("src"), py::arg("dst"), py::arg("with_scale") = false, py::arg("flat") = false,
        py::arg("yaw_only") = false,
        R"doc(Least-squares transform mapping src onto dst: dst[i] ~= s R src[i] + t.

src, dst: (N, 3) float arrays, one point a row, row i of src matching row i of dst.
with_scale: also estimate the scale s (otherwise s = 1).
flat: the initialize_flat option: keep only the yaw of R (zero roll and pitch) and
      re-derive t so that the centroids match, t = mean(dst) - s Rz mean(src).
yaw_only: the 4-DoF (x, y, z, yaw) least-squares fit instead (no roll, pitch, scale).

Returns a (4, 4) float64 homogeneous matrix [[s R, t], [0, 0, 0, 1]].
Raises AlignmentError (a ValueError) when the points cannot determine a transform:
sizes differ, fewer than 3 points, a non-finite coordinate, coincident or (nearly)
collinear points. Raises ValueError for arrays not shaped (N, 3).)doc");

  m.def("fit_fiducials", &fitFiducials, py::arg("src"), py::arg("dst"), py::arg("model") = "full",
        py::arg("reject_threshold") = 0.0,
        R"doc(Fiducial alignment with diagnostics (cpp/include/subt_scoring/umeyama.h fitFiducials).

model: 'full' (6-DoF), 'flat' (6-DoF with roll and pitch zeroed) or 'yaw' (4-DoF).
reject_threshold > 0: drop, one at a time while more than 3 remain, the pair whose
leave-one-out residual is largest and above it (metres), then refit.
Returns a dict: T (4, 4), used and rejected (row indices), residuals (N,) under T,
leave_one_out (N,) (NaN where undefined), collinearity (sigma2/sigma1) and planarity
(sigma3/sigma1) of the used source points.)doc");

  m.def("residuals", &residuals, py::arg("T"), py::arg("src"), py::arg("dst"),
        R"doc(Per point, |T src[i] - dst[i]|, as an (N,) float64 array.

T: (4, 4) homogeneous similarity transform (e.g. from align); src, dst: (N, 3) arrays.)doc");

  m.attr("COLLINEAR_TOLERANCE") = subt_scoring::kCollinearTolerance;
}
