// Python binding of grasp_lp.hpp: cagegrasp.quality._core.grasp_lp.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <cmath>
#include <stdexcept>
#include <string>

#include "bind_grasp_lp.hpp"

namespace py = pybind11;
using namespace cagegrasp;

namespace {

using Array = py::array_t<double, py::array::c_style | py::array::forcecast>;

void need(bool ok, const char* what) {  // (a literal: no string made unless it fails)
  if (!ok) throw std::invalid_argument(std::string("grasp_lp: ") + what);
}

// quality.limits.MAX_CONE_EDGES: the most edges of a friction pyramid (the Grasp's own
// bound; it also keeps the LP's int index sums far from overflow)
constexpr int kMaxConeEdges = 64;

bool all_finite(const Array& a) {
  const double* x = a.data();
  for (py::ssize_t i = 0; i < a.size(); ++i)
    if (!std::isfinite(x[i])) return false;
  return true;
}

py::array_t<double> matrix(const std::vector<double>& v, py::ssize_t rows, py::ssize_t cols) {
  py::array_t<double> out({rows, cols});
  std::copy(v.begin(), v.end(), out.mutable_data());
  return out;
}

py::array_t<double> vector(const std::vector<double>& v) {
  py::array_t<double> out(static_cast<py::ssize_t>(v.size()));
  std::copy(v.begin(), v.end(), out.mutable_data());
  return out;
}

}  // namespace

namespace cagegrasp {

// The checks of grasp_lp's arrays and the GraspArrays that point into them (valid while the
// arrays live): shared with the measure's entry points that take a grasp's arrays
// (bind_measure.cpp), which build the LP without handing it to Python and back.
GraspArrays checked_grasp_arrays(const GraspArrayArgs& a) {
  const Array& p = a.p;
  const Array& n = a.n;
  const Array& t = a.t;
  const Array& jacobian = a.jacobian;
  const Array& tau_max = a.tau_max;
  const Array& tau_min = a.tau_min;
  const Array& known_wrench = a.known_wrench;
  const double friction = a.friction;
  const int cone_edges = a.cone_edges;
  need(p.ndim() == 2 && (p.shape(1) == 2 || p.shape(1) == 3) && p.shape(0) >= 1,
       "p has shape (M, d), d 2 or 3");
  const int m = static_cast<int>(p.shape(0)), d = static_cast<int>(p.shape(1));
  need(n.ndim() == 2 && n.shape(0) == m && n.shape(1) == d, "n has shape (M, d)");
  need(t.ndim() == 3 && t.shape(0) == m && t.shape(1) == d - 1 && t.shape(2) == d,
       "t has shape (M, d - 1, d)");
  need(jacobian.ndim() == 3 && jacobian.shape(0) == m && jacobian.shape(1) == d,
       "jacobian has shape (M, d, L)");
  const int L = static_cast<int>(jacobian.shape(2));
  need(tau_max.ndim() == 1 && tau_max.shape(0) == L && tau_min.ndim() == 1 &&
           tau_min.shape(0) == L,
       "tau_max and tau_min have shape (L,)");
  need(known_wrench.ndim() == 1 && known_wrench.shape(0) == (d == 2 ? 3 : 6),
       "known_wrench has shape (nw,)");
  if (!(d == 3 ? (cone_edges >= 3 && cone_edges <= kMaxConeEdges) : cone_edges == 2))
    need(false, ("cone_edges: 2 in 2D, 3-" + std::to_string(kMaxConeEdges) + " in 3D").c_str());
  // the values quality.grasp.Grasp guarantees (a NaN would build a NaN LP, a NaN tau_max
  // pass for position control): checked here too, since these arrays come from Python
  need(all_finite(p) && all_finite(n) && all_finite(t) && all_finite(jacobian) &&
           all_finite(known_wrench),
       "p, n, t, jacobian and known_wrench must be finite");
  need(std::isfinite(friction) && friction >= 0.0, "friction must be finite and >= 0");
  for (int j = 0; j < L; ++j) {
    need(tau_max.data()[j] >= 0.0, "tau_max must be >= 0 (inf: position control)");
    need(std::isfinite(tau_min.data()[j]) && tau_min.data()[j] <= 0.0,
         "tau_min must be finite and <= 0");
  }
  GraspArrays g;
  g.contacts = m;
  g.dimension = d;
  g.cone_edges = cone_edges;
  g.joints = L;
  g.p = p.data();
  g.n = n.data();
  g.t = t.data();
  g.friction = friction;
  g.jacobian = jacobian.data();
  g.tau_max = tau_max.data();
  g.tau_min = tau_min.data();
  g.known_wrench = known_wrench.data();
  return g;
}

}  // namespace cagegrasp

namespace {

py::dict grasp_lp(const Array& p, const Array& n, const Array& t, double friction,
                  int cone_edges, const Array& jacobian, const Array& tau_max,
                  const Array& tau_min, const Array& known_wrench) {
  const GraspArrays g =
      checked_grasp_arrays({p, n, t, friction, cone_edges, jacobian, tau_max, tau_min, known_wrench});
  const int m = g.contacts, d = g.dimension, L = g.joints;
  GraspLP lp = build_grasp_lp(g);
  py::dict out;
  out["edges"] = matrix(lp.edges, static_cast<py::ssize_t>(m) * cone_edges, d)
                     .attr("reshape")(m, cone_edges, d);
  out["a1"] = matrix(lp.a1, lp.nw + lp.nb + lp.nt, 1 + lp.r);
  out["row_lo"] = vector(lp.row_lo);
  out["row_hi"] = vector(lp.row_hi);
  out["tangential"] = matrix(lp.tangential, lp.nt, lp.r);
  out["tau_max"] = vector(lp.tau_max);
  out["tau_min"] = vector(lp.tau_min);
  out["kin_full"] = matrix(lp.kin_full, lp.kin_rows, lp.nw + L);
  out["kin_lo"] = vector(lp.kin_lo);
  out["kin_hi"] = vector(lp.kin_hi);
  out["force_scale"] = lp.force_scale;
  return out;
}

}  // namespace

void bind_grasp_lp(py::module_& m) {
  m.def("grasp_lp", &grasp_lp, py::arg("p"), py::arg("n"), py::arg("t"), py::arg("friction"),
        py::arg("cone_edges"), py::arg("jacobian"), py::arg("tau_max"), py::arg("tau_min"),
        py::arg("known_wrench"),
        "The matrices of a grasp's LPs (forces.force_lp_matrices, forces.one_copy_lp, "
        "kinematics.kinematic_rows) in one call: a dict of arrays and the force scale.");
}
