// Python bindings of ForceLP (force_lp.hpp): cagegrasp.quality._core.ForceLP.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <stdexcept>
#include <string>

#include "force_lp.hpp"

namespace py = pybind11;
using cagegrasp::ForceLP;

namespace {

using Array = py::array_t<double, py::array::c_style | py::array::forcecast>;
using Codes = py::array_t<std::int8_t, py::array::c_style | py::array::forcecast>;

void need(bool ok, const std::string& what) {
  if (!ok) throw std::invalid_argument(what);
}

ForceLP make(int copies, int nw, int nb, int nt, int r, const Array& a, const Array& cost,
             const Array& col_lo, const Array& col_hi, const Array& row_lo, const Array& row_hi,
             const Array& scaling, const Array& tangential) {
  need(copies >= 1 && nw >= 1 && nb >= 0 && nt >= 0 && r >= 0, "ForceLP: bad sizes");
  const py::ssize_t m = static_cast<py::ssize_t>(copies) * (nw + nb + nt);
  const py::ssize_t n = static_cast<py::ssize_t>(copies) * (1 + r);
  need(a.ndim() == 2 && a.shape(0) == m && a.shape(1) == n, "ForceLP: a must have shape (" +
                                                                std::to_string(m) + ", " +
                                                                std::to_string(n) + ")");
  need(cost.size() == n && col_lo.size() == n && col_hi.size() == n,
       "ForceLP: cost and column bounds need one value per column");
  need(row_lo.size() == m && row_hi.size() == m, "ForceLP: row bounds need one value per row");
  need(scaling.size() == static_cast<py::ssize_t>(nw) * nw, "ForceLP: scaling must be nw x nw");
  need(tangential.size() == static_cast<py::ssize_t>(nt) * r,
       "ForceLP: tangential must be nt x r");
  return ForceLP(copies, nw, nb, nt, r, a.data(), cost.data(), col_lo.data(), col_hi.data(),
                 row_lo.data(), row_hi.data(), scaling.data(), tangential.data());
}

py::array_t<double> to_array(const std::vector<double>& v) {
  py::array_t<double> out(static_cast<py::ssize_t>(v.size()));
  std::copy(v.begin(), v.end(), out.mutable_data());
  return out;
}

}  // namespace

void bind_force_lp(py::module_& m) {
  py::class_<ForceLP>(m, "ForceLP")
      .def(py::init(&make), py::arg("copies"), py::arg("nw"), py::arg("nb"), py::arg("nt"),
           py::arg("r"), py::arg("a"), py::arg("cost"), py::arg("col_lo"), py::arg("col_hi"),
           py::arg("row_lo"), py::arg("row_hi"), py::arg("scaling"), py::arg("tangential"))
      .def("set_direction",
           [](ForceLP& f, const Array& l) {
             need(l.ndim() == 1 && l.size() == static_cast<py::ssize_t>(f.direction_column().size()),
                  "ForceLP.set_direction: a direction of nw values");
             f.set_direction(l.data());
           })
      .def("direction_list",
           [](const ForceLP& f) {
             py::list out;
             for (double v : f.direction_column()) out.append(v);
             return out;
           })
      .def("set_codes",
           [](ForceLP& f, const Codes& codes) {
             need(codes.size() == f.num_tangential(), "ForceLP.set_codes: one code per tangential row");
             const std::int8_t* c = codes.data();
             for (py::ssize_t i = 0; i < codes.size(); ++i)
               need(c[i] >= 0 && c[i] <= 3, "ForceLP.set_codes: codes are 0..3");
             f.set_codes(c);
           })
      .def("set_zeta_bounds",
           [](ForceLP& f, double lo, double hi, int copy) {
             need(copy >= 0 && copy < f.copies(), "ForceLP.set_zeta_bounds: no such copy");
             f.set_zeta_bounds(lo, hi, copy);
           })
      .def("zeta_bounds",
           [](const ForceLP& f, int copy) {
             return py::make_tuple(f.zeta_lower(copy), f.zeta_upper(copy));
           })
      .def("set_sense", &ForceLP::set_sense)
      .def("solve",
           [](ForceLP& f) {
             py::gil_scoped_release release;
             return static_cast<int>(f.solve());
           })
      .def_property_readonly("value", &ForceLP::value)
      .def("col_values", [](const ForceLP& f) { return to_array(f.lp().col_values()); })
      .def("row_duals", [](const ForceLP& f) { return to_array(f.lp().row_duals()); })
      .def("col_duals", [](const ForceLP& f) { return to_array(f.lp().col_duals()); })
      .def("basis", [](const ForceLP& f) { return f.lp().snapshot(); })
      .def("set_basis", [](ForceLP& f, const cagegrasp::Basis& b) { return f.lp().restore(b); })
      .def("reset_basis", [](ForceLP& f) { f.lp().reset_basis(); })
      .def("least_force",
           [](ForceLP& f, double zeta) -> py::object {
             std::vector<double> x;
             bool ok;
             {
               py::gil_scoped_release release;
               ok = f.least_force(zeta, x);
             }
             if (!ok) return py::none();
             return to_array(x);
           })
      .def("tangential_forces",
           [](const ForceLP& f, const Array& x) {
             need(x.size() == f.lp().num_cols(), "ForceLP.tangential_forces: one value per column");
             py::array_t<double> out({f.copies(), f.num_tangential()});
             f.tangential_forces(x.data(), out.mutable_data());
             return out;
           })
      .def_property_readonly(
          "lp", [](ForceLP& f) -> cagegrasp::DenseLP& { return f.lp(); },
          py::return_value_policy::reference_internal)
      .def_readwrite("lp_count", &ForceLP::lp_count)
      .def_readonly("solve_seconds", &ForceLP::solve_seconds)
      .def_property(
          "primal_tol", [](const ForceLP& f) { return f.lp().options.primal_tol; },
          [](ForceLP& f, double v) { f.lp().options.primal_tol = v; })
      .def_property(
          "dual_tol", [](const ForceLP& f) { return f.lp().options.dual_tol; },
          [](ForceLP& f, double v) { f.lp().options.dual_tol = v; })
      .def_property(
          "iteration_limit", [](const ForceLP& f) { return f.lp().options.iteration_limit; },
          [](ForceLP& f, int v) { f.lp().options.iteration_limit = v; });
}
