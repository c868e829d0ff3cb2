// Python bindings of the compiled core: cagegrasp.quality._core.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <stdexcept>
#include <string>

#include "py_fallback.hpp"
#include "simplex.hpp"

namespace py = pybind11;
using cagegrasp::DenseLP;

void bind_force_lp(py::module_& m);  // bind_force_lp.cpp
void bind_kinematics(py::module_& m);  // bind_kinematics.cpp
void bind_cuts(py::module_& m);  // bind_cuts.cpp
void bind_measure(py::module_& m);  // bind_measure.cpp
void bind_grasp_lp(py::module_& m);  // bind_grasp_lp.cpp

namespace {

using Array = py::array_t<double, py::array::c_style | py::array::forcecast>;
using IndexArray = py::array_t<int, py::array::c_style | py::array::forcecast>;

void require_length(const Array& a, py::ssize_t n, const char* name) {
  if (a.ndim() != 1 || a.shape(0) != n) {
    throw std::invalid_argument(std::string(name) + " must have shape (" + std::to_string(n) +
                                ",)");
  }
}

py::array_t<double> to_array(const std::vector<double>& v) {
  py::array_t<double> out(static_cast<py::ssize_t>(v.size()));
  std::copy(v.begin(), v.end(), out.mutable_data());
  return out;
}

DenseLP make_lp(const Array& a, const Array& cost, const Array& col_lo, const Array& col_hi,
                const Array& row_lo, const Array& row_hi) {
  if (a.ndim() != 2) throw std::invalid_argument("a must be a 2-D array");
  const auto m = a.shape(0), n = a.shape(1);
  require_length(cost, n, "cost");
  require_length(col_lo, n, "col_lo");
  require_length(col_hi, n, "col_hi");
  require_length(row_lo, m, "row_lo");
  require_length(row_hi, m, "row_hi");
  return DenseLP(static_cast<int>(m), static_cast<int>(n), a.data(), cost.data(), col_lo.data(),
                 col_hi.data(), row_lo.data(), row_hi.data());
}

void check_row(const DenseLP& lp, int row) {
  if (row < 0 || row >= lp.num_rows()) throw std::out_of_range("row index out of range");
}

void check_col(const DenseLP& lp, int col) {
  if (col < 0 || col >= lp.num_cols()) throw std::out_of_range("column index out of range");
}

}  // namespace

PYBIND11_MODULE(_core, m) {
  m.doc() = "The compiled core of cagegrasp.quality: a dense bounded-variable simplex.";

  py::class_<cagegrasp::Basis>(m, "Basis",
                               "A basis of a DenseLP with its inverse (DenseLP.basis()).");

  py::class_<DenseLP>(m, "DenseLP")
      .def(py::init(&make_lp), py::arg("a"), py::arg("cost"), py::arg("col_lo"),
           py::arg("col_hi"), py::arg("row_lo"), py::arg("row_hi"))
      .def_property_readonly("num_rows", &DenseLP::num_rows)
      .def_property_readonly("num_cols", &DenseLP::num_cols)
      .def(
          "set_coeff",
          [](DenseLP& lp, int row, int col, double v) {
            check_row(lp, row);
            check_col(lp, col);
            lp.set_coeff(row, col, v);
          },
          py::arg("row"), py::arg("col"), py::arg("value"))
      .def(
          "set_rows_bounds",
          [](DenseLP& lp, const IndexArray& rows, const Array& lo, const Array& hi) {
            const auto k = rows.size();
            require_length(lo, k, "lo");
            require_length(hi, k, "hi");
            auto r = rows.unchecked<1>();
            auto l = lo.unchecked<1>();
            auto h = hi.unchecked<1>();
            for (py::ssize_t i = 0; i < k; ++i) check_row(lp, r(i));
            for (py::ssize_t i = 0; i < k; ++i) lp.set_row_bounds(r(i), l(i), h(i));
          },
          py::arg("rows"), py::arg("lo"), py::arg("hi"))
      .def(
          "set_col_bounds",
          [](DenseLP& lp, int col, double lo, double hi) {
            check_col(lp, col);
            lp.set_col_bounds(col, lo, hi);
          },
          py::arg("col"), py::arg("lo"), py::arg("hi"))
      .def(
          "set_costs",
          [](DenseLP& lp, const IndexArray& cols, const Array& values) {
            const auto k = cols.size();
            require_length(values, k, "values");
            auto c = cols.unchecked<1>();
            auto v = values.unchecked<1>();
            for (py::ssize_t i = 0; i < k; ++i) check_col(lp, c(i));
            for (py::ssize_t i = 0; i < k; ++i) lp.set_cost(c(i), v(i));
          },
          py::arg("cols"), py::arg("values"))
      .def(
          "set_cost",
          [](DenseLP& lp, int col, double v) {
            check_col(lp, col);
            lp.set_cost(col, v);
          },
          py::arg("col"), py::arg("value"))
      .def("basis", &DenseLP::snapshot)
      .def("set_basis", &DenseLP::restore, py::arg("basis"))
      .def("basis_status",
           [](const DenseLP& lp) {
             auto b = lp.basis();
             return py::bytes(reinterpret_cast<const char*>(b.data()), b.size());
           })
      .def("reset_basis", &DenseLP::reset_basis)
      .def("model_arrays",
           [](const DenseLP& lp) {
             // the LP as it stands: (a, cost, col_lo, col_hi, row_lo, row_hi)
             const int m = lp.num_rows(), n = lp.num_cols();
             py::array_t<double> a({m, n});
             auto av = a.mutable_unchecked<2>();
             for (int i = 0; i < m; ++i)
               for (int j = 0; j < n; ++j) av(i, j) = lp.coeff(i, j);
             py::array_t<double> c(n), cl(n), cu(n), rl(m), ru(m);
             for (int j = 0; j < n; ++j) {
               c.mutable_at(j) = lp.cost(j);
               cl.mutable_at(j) = lp.lower(j);
               cu.mutable_at(j) = lp.upper(j);
             }
             for (int i = 0; i < m; ++i) {
               rl.mutable_at(i) = lp.lower(n + i);
               ru.mutable_at(i) = lp.upper(n + i);
             }
             return py::make_tuple(a, c, cl, cu, rl, ru);
           })
      .def("solve", [](DenseLP& lp) {
        py::gil_scoped_release release;
        return static_cast<int>(lp.solve());
      })
      .def_property_readonly("objective", &DenseLP::objective)
      .def("col_values", [](const DenseLP& lp) { return to_array(lp.col_values()); })
      .def("row_duals", [](const DenseLP& lp) { return to_array(lp.row_duals()); })
      .def("col_duals", [](const DenseLP& lp) { return to_array(lp.col_duals()); })
      .def("dual_ray",
           [](const DenseLP& lp) -> py::object {
             if (!lp.has_dual_ray()) return py::none();
             return to_array(lp.dual_ray());
           })
      .def(
          "set_fallback",
          [](DenseLP& lp, const py::object& fn) {
            lp.set_fallback(cagegrasp::python_fallback(fn));
          },
          py::arg("fallback"),
          "The solver of an LP the simplex cannot settle (quality/cpp/py_fallback.hpp); None: "
          "none (solve() then returns NOT_SOLVED).")
      .def_property_readonly("fallbacks", &DenseLP::fallbacks)
      .def_property_readonly("iterations", &DenseLP::iterations)
      .def_property_readonly("total_iterations", &DenseLP::total_iterations)
      .def_property(
          "primal_tol", [](const DenseLP& lp) { return lp.options.primal_tol; },
          [](DenseLP& lp, double v) { lp.options.primal_tol = v; })
      .def_property(
          "dual_tol", [](const DenseLP& lp) { return lp.options.dual_tol; },
          [](DenseLP& lp, double v) { lp.options.dual_tol = v; })
      .def_property(
          "iteration_limit", [](const DenseLP& lp) { return lp.options.iteration_limit; },
          [](DenseLP& lp, int v) { lp.options.iteration_limit = v; })
      .def_property(
          "relative_primal_tol", [](const DenseLP& lp) { return lp.options.relative_primal_tol; },
          [](DenseLP& lp, bool v) { lp.options.relative_primal_tol = v; });

  bind_force_lp(m);
  bind_cuts(m);
  bind_measure(m);
  bind_grasp_lp(m);

  // whether the simplex's hot loops were compiled twice (AVX2 and baseline), picked at load
  m.attr("VECTORISED_CLONES") = static_cast<bool>(CAGEGRASP_HAS_CLONES);
  m.attr("OPTIMAL") = static_cast<int>(cagegrasp::LPStatus::Optimal);
  m.attr("INFEASIBLE") = static_cast<int>(cagegrasp::LPStatus::Infeasible);
  m.attr("UNBOUNDED") = static_cast<int>(cagegrasp::LPStatus::Unbounded);
  m.attr("NOT_SOLVED") = static_cast<int>(cagegrasp::LPStatus::NotSolved);

  bind_kinematics(m);
}
