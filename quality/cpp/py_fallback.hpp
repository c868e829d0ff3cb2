// A Python callable as the fallback solver of the dense simplex (simplex.hpp, LPFallback):
// cagegrasp.quality.lp.HighsFallback, which re-solves the LP with HiGHS.
//
// The callable is called as fn(a, cost, col_lo, col_hi, row_lo, row_hi) with the LP as it
// stands (min cost^T x, row_lo <= a x <= row_hi, col_lo <= x <= col_hi; a of shape (m, n);
// infinite bounds as +-inf) and returns (status, x, row_dual, ray): status one of _core's
// OPTIMAL, INFEASIBLE, UNBOUNDED; x the n + m values of the columns and the rows' a x and
// row_dual the m row duals (for an optimum, else None); ray the m entries of a dual ray (for
// an infeasible LP, or None).
//
// The hook takes the GIL for the call (the measure runs without it), so it may be called
// from any thread; it holds its own reference to the callable, released under the GIL.
// Whatever the callable raises (or a malformed answer) becomes one NeedsFallback with a
// one-line message naming the LP's size and the Python exception.
#pragma once

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <memory>
#include <string>
#include <vector>

#include "simplex.hpp"

namespace cagegrasp {

namespace py_fallback_detail {

namespace py = pybind11;

inline std::string one_line(std::string s) {
  for (char& c : s)
    if (c == '\n' || c == '\r') c = ' ';
  return s;
}

inline std::vector<double> values_of(const py::handle& h, const char* what) {
  if (h.is_none()) return {};
  auto a = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(h);
  if (!a || a.ndim() != 1) throw std::invalid_argument(std::string(what) + " is not a 1-D array");
  return std::vector<double>(a.data(), a.data() + a.size());
}

inline py::array_t<double> array_of(const double* v, py::ssize_t n) {
  py::array_t<double> out(n);
  std::copy(v, v + n, out.mutable_data());
  return out;
}

inline LPAnswer call(const py::object& fn, const DenseLP& lp) {
  py::gil_scoped_acquire gil;
  const int m = lp.num_rows(), n = lp.num_cols();
  std::string failure;
  try {
    py::array_t<double> a({static_cast<py::ssize_t>(m), static_cast<py::ssize_t>(n)});
    std::copy(lp.matrix().begin(), lp.matrix().end(), a.mutable_data());
    std::vector<double> cost(n), lo(n + m), hi(n + m);
    for (int j = 0; j < n; ++j) cost[j] = lp.cost(j);
    for (int j = 0; j < n + m; ++j) {
      lo[j] = lp.lower(j);
      hi[j] = lp.upper(j);
    }
    py::object out = fn(a, array_of(cost.data(), n), array_of(lo.data(), n),
                        array_of(hi.data(), n), array_of(lo.data() + n, m),
                        array_of(hi.data() + n, m));
    if (!py::isinstance<py::tuple>(out) || py::len(out) != 4)
      throw std::invalid_argument("it did not return (status, x, row_dual, ray)");
    auto t = py::reinterpret_borrow<py::tuple>(out);
    LPAnswer answer;
    const int status = t[0].cast<int>();
    if (status != static_cast<int>(LPStatus::Optimal) &&
        status != static_cast<int>(LPStatus::Infeasible) &&
        status != static_cast<int>(LPStatus::Unbounded))
      throw std::invalid_argument("it returned the status " + std::to_string(status));
    answer.status = static_cast<LPStatus>(status);
    answer.x = values_of(t[1], "x");
    answer.row_dual = values_of(t[2], "row_dual");
    answer.ray = values_of(t[3], "ray");
    return answer;
  } catch (py::error_already_set& e) {
    // KeyboardInterrupt, SystemExit and the like are no failure of the solver: they go on
    // to the caller as they are (pybind11 restores them when the call returns)
    if (!e.matches(PyExc_Exception)) throw;
    // the message while the GIL is held; the Python error is dropped with e, here
    std::string type = "Exception";
    try {
      type = py::str(e.type().attr("__name__"));
    } catch (...) {
    }
    failure = type + ": " + std::string(py::str(e.value()));
  } catch (const std::exception& e) {
    failure = e.what();
  }
  throw NeedsFallback(one_line("the fallback solver failed on an LP of " + std::to_string(m) +
                               " rows and " + std::to_string(n) + " columns: " + failure));
}

}  // namespace py_fallback_detail

// The hook for a Python callable (None: an empty hook, no fallback).  Call with the GIL held.
inline LPFallback python_fallback(const pybind11::object& fn) {
  namespace py = pybind11;
  if (fn.is_none()) return {};
  // copies of the hook share one reference, dropped under the GIL by the last of them
  std::shared_ptr<py::object> held(new py::object(fn), [](py::object* p) {
    py::gil_scoped_acquire gil;
    delete p;
  });
  return [held](const DenseLP& lp) { return py_fallback_detail::call(*held, lp); };
}

}  // namespace cagegrasp
