// Python bindings of KinematicLP (kinematics.hpp): cagegrasp.quality._core.KinematicLP.
//
// Errors in the arguments raise ValueError (std::invalid_argument); the Python side
// (quality/kinematics.py) turns them into the project's InputError.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <stdexcept>
#include <string>
#include <vector>

#include "kinematics.hpp"
#include "py_fallback.hpp"

namespace py = pybind11;
using cagegrasp::KinematicLP;

namespace {

using Array = py::array_t<double, py::array::c_style | py::array::forcecast>;
using CodeArray = py::array_t<std::int8_t, py::array::c_style | py::array::forcecast>;

std::vector<double> vector_of(const Array& a, py::ssize_t n, const char* name) {
  if (a.ndim() != 1 || a.shape(0) != n) {
    throw std::invalid_argument(std::string(name) + " must have shape (" + std::to_string(n) +
                                ",)");
  }
  return std::vector<double>(a.data(), a.data() + n);
}

KinematicLP make(const Array& full, const Array& col_lo, const Array& col_hi, int num_contacts,
                 int dimension, int num_sums, double feasibility, double certificate_margin,
                 double certificate_rounding, double certificate_residual, int iteration_limit) {
  if (full.ndim() != 2) throw std::invalid_argument("full must be a 2-D array");
  const auto rows = full.shape(0), cols = full.shape(1);
  const auto lo = vector_of(col_lo, cols, "col_lo");
  const auto hi = vector_of(col_hi, cols, "col_hi");
  cagegrasp::KinematicTolerances tol;
  tol.feasibility = feasibility;
  tol.certificate_margin = certificate_margin;
  tol.certificate_rounding = certificate_rounding;
  tol.certificate_residual = certificate_residual;
  tol.iteration_limit = iteration_limit;
  return KinematicLP(static_cast<int>(rows), static_cast<int>(cols), full.data(), lo.data(),
                     hi.data(), num_contacts, dimension, num_sums, tol);
}

// The codes of every row from a query: (M, d) / (M, d + 1) as a query, or (rows,) as
// the codes of every row already.  Checked: a bad one raises before anything is solved.
std::vector<std::int8_t> full_codes(const KinematicLP& k, const CodeArray& codes) {
  std::vector<std::int8_t> out(static_cast<std::size_t>(k.num_rows()));
  if (codes.ndim() == 1 && codes.shape(0) == k.num_rows()) {
    std::copy(codes.data(), codes.data() + k.num_rows(), out.begin());
  } else if (codes.ndim() == 2 && codes.shape(0) == k.num_contacts()) {
    k.expand(codes.data(), static_cast<int>(codes.shape(1)), out.data());
  } else {
    throw std::invalid_argument(
        "codes must have shape (" + std::to_string(k.num_contacts()) + ", " +
        std::to_string(k.dimension()) + (k.num_sums() ? " or " + std::to_string(k.dimension() + 1)
                                                      : std::string()) +
        ") or (" + std::to_string(k.num_rows()) + ",)");
  }
  k.check_codes(out.data());
  return out;
}

}  // namespace

void bind_kinematics(py::module_& m) {
  py::class_<KinematicLP>(m, "KinematicLP",
                          "The queries of one grasp's kinematic LP (eq. 9), answered from the "
                          "cache, earlier witnesses and certificates, or a warm-started solve.")
      .def(py::init(&make), py::arg("full"), py::arg("col_lo"), py::arg("col_hi"),
           py::arg("num_contacts"), py::arg("dimension"), py::arg("num_sums"),
           py::arg("feasibility"), py::arg("certificate_margin"),
           py::arg("certificate_rounding"), py::arg("certificate_residual"),
           py::arg("iteration_limit"))
      .def(
          "witness",
          [](KinematicLP& k, const CodeArray& codes) {
            // (status, x): x the witness when feasible, else None; status as STATUS_*
            auto full = full_codes(k, codes);
            std::vector<double> x(static_cast<std::size_t>(k.num_cols()));
            KinematicLP::Status status;
            {
              py::gil_scoped_release release;  // only C++ data from here on
              status = k.witness(full.data(), x.data());
            }
            py::object out = py::none();
            if (status == KinematicLP::Status::Feasible) {
              py::array_t<double> a(static_cast<py::ssize_t>(x.size()));
              std::copy(x.begin(), x.end(), a.mutable_data());
              out = std::move(a);
            }
            return py::make_tuple(static_cast<int>(status), out);
          },
          py::arg("codes"))
      .def(
          "set_fallback",
          [](KinematicLP& k, const py::object& fn) {
            k.set_fallback(cagegrasp::python_fallback(fn));
          },
          py::arg("fallback"),
          "The solver of an LP the simplex cannot settle (quality/cpp/py_fallback.hpp); None: "
          "none (witness() then returns KIN_NOT_SOLVED for it).")
      .def_property_readonly("fallbacks", &KinematicLP::fallbacks)
      .def(
          "full_codes",
          [](const KinematicLP& k, const CodeArray& codes) {
            auto full = full_codes(k, codes);
            py::array_t<std::int8_t> a(static_cast<py::ssize_t>(full.size()));
            std::copy(full.begin(), full.end(), a.mutable_data());
            return a;
          },
          py::arg("codes"))
      .def(
          "record",
          [](KinematicLP& k, const CodeArray& codes, const py::object& x, const py::object& ray) {
            // the answer to a NOT_SOLVED query found elsewhere: a witness x, or infeasible with
            // an optional dual ray
            auto full = full_codes(k, codes);
            if (!x.is_none()) {
              Array a = x.cast<Array>();
              auto v = vector_of(a, k.num_cols(), "x");
              k.record_feasible(full.data(), v.data());
            } else if (!ray.is_none()) {
              Array a = ray.cast<Array>();
              auto v = vector_of(a, k.num_rows(), "ray");
              k.record_infeasible(full.data(), v.data());
            } else {
              k.record_infeasible(full.data(), nullptr);
            }
          },
          py::arg("codes"), py::arg("x"), py::arg("ray"))
      .def(
          "row_bounds",
          [](const KinematicLP& k, const CodeArray& codes) {
            // (lo, hi) of every row for a query, as the LP poses them
            auto full = full_codes(k, codes);
            py::array_t<double> lo(k.num_rows()), hi(k.num_rows());
            for (int r = 0; r < k.num_rows(); ++r) {
              lo.mutable_at(r) = KinematicLP::row_lower(full[r]);
              hi.mutable_at(r) = KinematicLP::row_upper(full[r]);
            }
            return py::make_tuple(lo, hi);
          },
          py::arg("codes"))
      .def_property_readonly("num_rows", &KinematicLP::num_rows)
      .def_property_readonly("num_cols", &KinematicLP::num_cols)
      .def_property_readonly("num_witnesses", &KinematicLP::num_witnesses)
      .def_property_readonly("num_certificates", &KinematicLP::num_certificates)
      .def_property_readonly("cache_size", &KinematicLP::cache_size)
      .def_readonly("lp_count", &KinematicLP::lp_count)
      .def_readonly("refuted", &KinematicLP::refuted)
      .def_readonly("not_solved", &KinematicLP::not_solved)
      .def_readonly("solve_seconds", &KinematicLP::solve_seconds)
      .def_readonly("solve_runs", &KinematicLP::solve_runs)
      .def_property(
          "iteration_limit", &KinematicLP::iteration_limit,
          [](KinematicLP& k, int v) {
            if (v < 0) throw std::invalid_argument("iteration_limit must be >= 0");
            k.set_iteration_limit(v);
          })
      .def_property(
          "max_witnesses", [](const KinematicLP& k) { return k.max_witnesses; },
          [](KinematicLP& k, int v) {
            if (v < 0) throw std::invalid_argument("max_witnesses must be >= 0");
            k.max_witnesses = v;
          })
      .def_property(
          "max_certificates", [](const KinematicLP& k) { return k.max_certificates; },
          [](KinematicLP& k, int v) {
            if (v < 0) throw std::invalid_argument("max_certificates must be >= 0");
            k.max_certificates = v;
          });

  m.attr("KIN_FEASIBLE") = static_cast<int>(KinematicLP::Status::Feasible);
  m.attr("KIN_INFEASIBLE") = static_cast<int>(KinematicLP::Status::Infeasible);
  m.attr("KIN_NOT_SOLVED") = static_cast<int>(KinematicLP::Status::NotSolved);
}
