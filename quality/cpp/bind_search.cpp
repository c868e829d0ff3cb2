// Python bindings of the compiled mode search (search.hpp): cagegrasp.quality._core.ModeSearch.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <stdexcept>
#include <string>

#include "search.hpp"

namespace py = pybind11;
using cagegrasp::ForceLP;
using cagegrasp::ModeSearch;
using cagegrasp::SearchOutcome;
using cagegrasp::WrenchCuts;

namespace {

using Array = py::array_t<double, py::array::c_style | py::array::forcecast>;
using Ints = py::array_t<int, py::array::c_style | py::array::forcecast>;

// (value, states or None, forces (copies, M (d-1)) or None)
py::tuple outcome(const SearchOutcome& o, int copies) {
  py::object states = py::none(), forces = py::none();
  if (!o.states.empty()) {
    py::array_t<long> s(static_cast<py::ssize_t>(o.states.size()));
    for (std::size_t i = 0; i < o.states.size(); ++i) s.mutable_at(i) = o.states[i];
    states = s;
  }
  if (o.has_forces) {
    const py::ssize_t per = static_cast<py::ssize_t>(o.forces.size()) / copies;
    py::array_t<double> f({static_cast<py::ssize_t>(copies), per});
    std::copy(o.forces.begin(), o.forces.end(), f.mutable_data());
    forces = f;
  }
  return py::make_tuple(o.value, states, forces);
}

ModeSearch make(int num_contacts, int dimension, const Array& full, const Array& col_lo,
                const Array& col_hi, const py::dict& tolerances) {
  if (dimension != 2 && dimension != 3) throw std::invalid_argument("ModeSearch: dimension 2 or 3");
  if (full.ndim() != 2) throw std::invalid_argument("ModeSearch: the kinematic rows are a 2-D array");
  const int rows = static_cast<int>(full.shape(0)), cols = static_cast<int>(full.shape(1));
  if (col_lo.size() != cols || col_hi.size() != cols)
    throw std::invalid_argument("ModeSearch: one column bound per kinematic column");
  cagegrasp::KinematicTolerances kt;
  kt.feasibility = tolerances["lp_feasibility"].cast<double>();
  kt.certificate_margin = tolerances["certificate_margin"].cast<double>();
  kt.certificate_rounding = tolerances["certificate_rounding"].cast<double>();
  kt.certificate_residual = tolerances["certificate_residual"].cast<double>();
  kt.iteration_limit = tolerances["iteration_limit"].cast<int>();
  cagegrasp::SearchSettings s;
  s.lp_feasibility = kt.feasibility;
  s.mode_membership = tolerances["mode_membership"].cast<double>();
  s.upper_bound_rtol = tolerances["upper_bound_rtol"].cast<double>();
  s.cut_margin = tolerances["cut_margin"].cast<double>();
  s.max_nodes = tolerances["max_nodes"].cast<long>();
  s.preferred = tolerances["preferred"].cast<int>();
  s.use_cuts = tolerances["use_cuts"].cast<bool>();
  s.deadline = tolerances["deadline"].cast<double>();
  return ModeSearch(num_contacts, dimension, rows, cols, full.data(), col_lo.data(),
                    col_hi.data(), kt, s);
}

}  // namespace

void bind_search(py::module_& m) {
  py::register_exception<cagegrasp::DeadlineReached>(m, "DeadlineReached");
  py::register_exception<cagegrasp::SearchGaveUp>(m, "SearchGaveUp");
  py::register_exception<cagegrasp::NeedsFallback>(m, "NeedsFallback");
  py::class_<ModeSearch>(m, "ModeSearch")
      .def(py::init(&make), py::arg("num_contacts"), py::arg("dimension"), py::arg("full"),
           py::arg("col_lo"), py::arg("col_hi"), py::arg("settings"))
      .def(
          "maximize",
          [](ModeSearch& s, ForceLP& f, WrenchCuts* cuts, double cap, double target) {
            SearchOutcome o;
            {
              py::gil_scoped_release release;
              o = s.maximize(f, cuts, cap, target);
            }
            return outcome(o, f.copies());
          },
          py::arg("force"), py::arg("cuts").none(true), py::arg("cap"), py::arg("target"))
      .def(
          "reach_admitting",
          [](ModeSearch& s, ForceLP& f, WrenchCuts* cuts, double cap, double target,
             const Array& t) {
            if (t.size() != f.num_tangential())
              throw std::invalid_argument("ModeSearch.reach_admitting: one force per tangential row");
            SearchOutcome o;
            {
              py::gil_scoped_release release;
              o = s.reach_admitting(f, cuts, cap, target, t.data());
            }
            return outcome(o, f.copies());
          },
          py::arg("force"), py::arg("cuts").none(true), py::arg("cap"), py::arg("target"),
          py::arg("t"))
      .def(
          "find_feasible",
          [](ModeSearch& s, ForceLP& f, WrenchCuts* cuts) {
            SearchOutcome o;
            {
              py::gil_scoped_release release;
              o = s.find_feasible(f, cuts);
            }
            return outcome(o, f.copies());
          },
          py::arg("force"), py::arg("cuts").none(true))
      .def("prefer", [](ModeSearch& s, const Ints& states) { s.prefer(states.data()); })
      .def("mode_cut_bound",
           [](ModeSearch& s, ForceLP& f, WrenchCuts* cuts, const Ints& states) {
             return s.mode_cut_bound(f, cuts, states.data());
           },
           py::arg("force"), py::arg("cuts").none(true), py::arg("states"))
      .def_readonly("nodes", &ModeSearch::nodes)
      .def_readonly("cut_hits", &ModeSearch::cut_hits)
      .def_property_readonly("kinematic_lp_count", &ModeSearch::kinematic_lp_count)
      .def_property_readonly("kinematic_seconds", &ModeSearch::kinematic_seconds);
}
