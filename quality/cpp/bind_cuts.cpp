// Python bindings of WrenchCuts (cuts.hpp): cagegrasp.quality._core.WrenchCuts, which
// quality/cuts.py (WrenchCuts) delegates to with the compiled LP backend.
//
// The search calls add() once per LP and bound() once per node, with Python lists (the LPs'
// duals, ForceModel.direction_list) and a Python integer mask (2 bits per tangential row,
// the format of PythonWrenchCuts.forbidden, so the search's shifting and caching of masks
// is the same for both).  Lists are read item by item, not through numpy, because at these
// sizes (tens of values) building an array costs more than the bound itself.
#include <Python.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <limits>
#include <string>
#include <vector>

#include "cuts.hpp"

namespace py = pybind11;
using cagegrasp::CutsInputError;
using cagegrasp::CutTolerances;
using cagegrasp::WrenchCuts;

namespace {

using Array = py::array_t<double, py::array::c_style | py::array::forcecast>;
using Codes = py::array_t<std::int8_t, py::array::c_style | py::array::forcecast>;
using Word = WrenchCuts::Word;

// Values of a list, a tuple or anything numpy reads as a 1-D float array, into `out`.
void read_doubles(py::handle obj, std::vector<double>& out, const char* what) {
  PyObject* p = obj.ptr();
  if (PyList_Check(p) || PyTuple_Check(p)) {
    const Py_ssize_t n = PySequence_Fast_GET_SIZE(p);
    PyObject** items = PySequence_Fast_ITEMS(p);
    out.resize(static_cast<std::size_t>(n));
    for (Py_ssize_t i = 0; i < n; ++i) {
      const double v = PyFloat_AsDouble(items[i]);
      if (v == -1.0 && PyErr_Occurred()) {
        PyErr_Clear();
        throw CutsInputError(std::string(what) + ": entry " + std::to_string(i) +
                             " is not a number");
      }
      out[static_cast<std::size_t>(i)] = v;
    }
    return;
  }
  Array a;
  try {
    a = Array::ensure(obj);
  } catch (const py::error_already_set&) {
    a = Array();
  }
  if (!a || a.ndim() != 1)
    throw CutsInputError(std::string(what) + " must be a 1-D sequence of numbers");
  out.assign(a.data(), a.data() + a.size());
}

void need_length(const std::vector<double>& v, int n, const char* what) {
  if (static_cast<int>(v.size()) != n)
    throw CutsInputError(std::string(what) + " must have " + std::to_string(n) +
                         " values, got " + std::to_string(v.size()));
}

// A Python integer mask into `words` 64-bit words (bit b in word b / 64).
void read_mask(py::handle obj, std::vector<Word>& out, int words) {
  py::object held;  // an integer-like mask (numpy's) as a Python int
  PyObject* p = obj.ptr();
  if (!PyLong_Check(p)) {
    PyObject* as_int = PyNumber_Index(p);
    if (!as_int) {
      PyErr_Clear();
      throw CutsInputError("WrenchCuts.bound: the mask must be an int");
    }
    held = py::reinterpret_steal<py::object>(as_int);
    p = as_int;
    obj = held;
  }
  out.assign(static_cast<std::size_t>(std::max(words, 1)), 0);
  // the common case (up to 32 tangential rows) in one call
  const unsigned long long one = PyLong_AsUnsignedLongLong(p);
  if (!(one == static_cast<unsigned long long>(-1) && PyErr_Occurred())) {
    out[0] = one;
    return;
  }
  PyErr_Clear();
  py::int_ rest = py::reinterpret_borrow<py::int_>(obj);
  if (rest < py::int_(0)) throw CutsInputError("WrenchCuts.bound: the mask must be >= 0");
  const py::int_ shift(64);
  for (int k = 0; k < words; ++k) {
    out[static_cast<std::size_t>(k)] = PyLong_AsUnsignedLongLongMask(rest.ptr());
    rest = py::reinterpret_steal<py::int_>(PyNumber_Rshift(rest.ptr(), shift.ptr()));
    if (!rest) throw py::error_already_set();
  }
}

py::int_ to_int(const std::vector<Word>& words) {
  py::object out = py::int_(0);
  for (auto it = words.rbegin(); it != words.rend(); ++it)
    out = (out << py::int_(64)) | py::int_(static_cast<unsigned long long>(*it));
  return py::reinterpret_borrow<py::int_>(out);
}

WrenchCuts make(py::handle known_wrench, py::handle tau_max, int num_tangential, int capacity,
                py::handle tau_min, double feasibility_tol, double rounding,
                double min_cosine) {
  std::vector<double> q, hi, lo;
  read_doubles(known_wrench, q, "WrenchCuts: known_wrench");
  read_doubles(tau_max, hi, "WrenchCuts: tau_max");
  if (tau_min.is_none())
    lo.assign(hi.size(), 0.0);
  else
    read_doubles(tau_min, lo, "WrenchCuts: tau_min");
  return WrenchCuts(std::move(q), std::move(hi), std::move(lo), num_tangential, capacity,
                    CutTolerances{feasibility_tol, rounding, min_cosine});
}

}  // namespace

void bind_cuts(py::module_& m) {
  // CutsInputError -> cagegrasp.errors.InputError (looked up when first raised, so that
  // importing _core does not import the package)
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const CutsInputError& e) {
      py::object cls = py::module_::import("cagegrasp.errors").attr("InputError");
      PyErr_SetString(cls.ptr(), e.what());
    }
  });

  py::class_<WrenchCuts>(m, "WrenchCuts",
                         "The cut store of quality/cuts.py in C++ (see "
                         "cagegrasp.quality.cuts.WrenchCuts for the semantics).")
      .def(py::init(&make), py::arg("known_wrench"), py::arg("tau_max"),
           py::arg("num_tangential"), py::arg("capacity"), py::arg("tau_min"),
           py::arg("feasibility_tol"), py::arg("rounding"), py::arg("min_cosine"))
      .def("__len__", &WrenchCuts::size)
      .def_property_readonly("capacity", &WrenchCuts::capacity)
      .def_property_readonly("pending", &WrenchCuts::pending)
      .def_property_readonly("num_tangential", &WrenchCuts::num_tangential)
      .def_readwrite("keeping", &WrenchCuts::keeping)
      .def(
          "add",
          [](WrenchCuts& c, py::handle row_dual, py::handle col_dual_k) {
            // one buffer pair per process: add is called once per LP with the GIL held
            static std::vector<double> row, k;
            read_doubles(row_dual, row, "WrenchCuts.add: row_dual");
            need_length(row, c.row_length(), "WrenchCuts.add: row_dual");
            read_doubles(col_dual_k, k, "WrenchCuts.add: col_dual_k");
            return c.add(row.data(), k.data(), static_cast<int>(k.size()));
          },
          py::arg("row_dual"), py::arg("col_dual_k"))
      .def_static(
          "forbidden",
          [](const Codes& codes) {
            if (codes.ndim() != 1)
              throw CutsInputError("WrenchCuts.forbidden: codes must be 1-D");
            return to_int(
                WrenchCuts::forbidden(codes.data(), static_cast<int>(codes.size())));
          },
          py::arg("codes"))
      .def(
          "bound",
          [](WrenchCuts& c, py::handle column, py::handle forbidden) {
            static std::vector<double> col;
            static std::vector<Word> mask;
            read_doubles(column, col, "WrenchCuts.bound: column");
            need_length(col, c.num_wrench(), "WrenchCuts.bound: column");
            read_mask(forbidden, mask, c.mask_words());
            return c.bound(col.data(), mask.data(), static_cast<int>(mask.size()));
          },
          py::arg("column"), py::arg("forbidden"));
}
