// Python bindings of the compiled measure (measure.hpp): cagegrasp.quality._core.measure.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <stdexcept>
#include <string>

#include "measure.hpp"
#include "py_fallback.hpp"

namespace py = pybind11;
using namespace cagegrasp;

namespace {

using Array = py::array_t<double, py::array::c_style | py::array::forcecast>;

std::vector<double> vec(const Array& a) { return std::vector<double>(a.data(), a.data() + a.size()); }

void need(bool ok, const std::string& what) {
  if (!ok) throw std::invalid_argument("measure: " + what);
}

py::dict measure(int num_contacts, int dimension, const Array& a1, const Array& row_lo,
                 const Array& row_hi, const Array& scaling, const Array& tangential,
                 const Array& known_wrench, const Array& tau_max, const Array& tau_min,
                 const Array& kin_full, const Array& kin_lo, const Array& kin_hi,
                 const Array& dirs, const py::dict& settings, const py::object& fallback) {
  need(dimension == 2 || dimension == 3, "dimension 2 or 3");
  const int nw = dimension == 2 ? 3 : 6;
  const int nt = num_contacts * (dimension - 1);
  const int nb = static_cast<int>(tau_max.size());
  need(a1.ndim() == 2 && a1.shape(0) == nw + nb + nt, "a1 has one row per LP row");
  const int r = static_cast<int>(a1.shape(1)) - 1;
  need(row_lo.size() == a1.shape(0) && row_hi.size() == a1.shape(0), "one bound per LP row");
  need(scaling.size() == nw * nw && tangential.size() == static_cast<py::ssize_t>(nt) * r,
       "scaling nw x nw and tangential nt x r");
  need(known_wrench.size() == nw && tau_min.size() == nb, "known wrench nw, tau_min nb");
  need(kin_full.ndim() == 2 && kin_lo.size() == kin_full.shape(1) &&
           kin_hi.size() == kin_full.shape(1),
       "kinematic rows and their column bounds");
  need(dirs.ndim() == 2 && dirs.shape(1) == nw && dirs.shape(0) >= 1, "directions (K, nw)");

  ForceData data{nw, nb, nt, r, vec(a1), vec(row_lo), vec(row_hi), vec(scaling),
                 vec(tangential), vec(known_wrench), vec(tau_max), vec(tau_min)};
  KinematicTolerances kt;
  kt.feasibility = settings["lp_feasibility"].cast<double>();
  kt.certificate_margin = settings["certificate_margin"].cast<double>();
  kt.certificate_rounding = settings["certificate_rounding"].cast<double>();
  kt.certificate_residual = settings["certificate_residual"].cast<double>();
  kt.iteration_limit = settings["iteration_limit"].cast<int>();
  SearchSettings ss;
  ss.lp_feasibility = kt.feasibility;
  ss.mode_membership = settings["mode_membership"].cast<double>();
  ss.upper_bound_rtol = settings["upper_bound_rtol"].cast<double>();
  ss.cut_margin = settings["cut_margin"].cast<double>();
  ss.max_nodes = settings["max_nodes"].cast<long>();
  ss.preferred = settings["preferred"].cast<int>();
  ss.use_cuts = settings["use_cuts"].cast<bool>();
  ss.deadline = settings["deadline"].cast<double>();
  CutTolerances ct{kt.feasibility, kt.certificate_rounding, settings["cut_min_cosine"].cast<double>()};
  MeasureSettings ms;
  ms.gap_tol = settings["gap_tol"].cast<double>();
  ms.lp_feasibility = kt.feasibility;
  ms.cap = settings["cap"].cast<double>();
  ms.cap_factor = settings["cap_factor"].cast<double>();
  ms.segment_tries = settings["segment_tries"].cast<int>();
  ms.admitting_tries = settings["admitting_tries"].cast<int>();
  ms.at_rest_size = settings["at_rest_size"].cast<int>();
  ms.pool_tries = settings["pool_tries"].cast<int>();
  ms.pool_size = settings["pool_size"].cast<int>();
  ms.cut_capacity = settings["cut_capacity"].cast<int>();
  ms.iteration_limit = kt.iteration_limit;
  ms.fallback = python_fallback(fallback);
  if (settings.contains("stop_below")) ms.stop_below = settings["stop_below"].cast<double>();

  ModeSearch search(num_contacts, dimension, static_cast<int>(kin_full.shape(0)),
                    static_cast<int>(kin_full.shape(1)), kin_full.data(), kin_lo.data(),
                    kin_hi.data(), kt, ss);
  search.set_fallback(ms.fallback);
  const int k = static_cast<int>(dirs.shape(0));
  MeasureOutcome out;
  long nodes, cut_hits, lp_kin;
  {
    py::gil_scoped_release release;
    Measure m(std::move(data), ct, std::move(search), ms);
    out = m.run(dirs.data(), k);
    nodes = m.search.nodes;
    cut_hits = m.search.cut_hits;
    lp_kin = m.search.kinematic_lp_count();
  }
  py::dict res;
  res["holds"] = out.holds;
  res["stopped"] = out.stopped;
  const py::ssize_t kd = static_cast<py::ssize_t>(out.directions.size());
  // covered: one per direction whose gap check ran (all but the last when stopped)
  const py::ssize_t kc = out.stopped ? kd - 1 : kd;
  py::array_t<double> values(kd), covered(kc);
  py::array_t<long> states({kd, static_cast<py::ssize_t>(num_contacts)});
  for (py::ssize_t i = 0; i < kd; ++i) {
    values.mutable_at(i) = out.directions[i].value;
    if (i < kc) covered.mutable_at(i) = out.directions[i].covered_to;
    for (int l = 0; l < num_contacts; ++l) states.mutable_at(i, l) = out.directions[i].states[l];
  }
  res["values"] = values;
  res["covered"] = covered;
  res["states"] = states;
  res["nodes"] = nodes;
  res["nodes_cut"] = cut_hits;
  res["lp_force"] = out.lp_force;
  res["lp_kinematic"] = lp_kin;
  res["lp_fallbacks"] = out.lp_fallbacks;
  res["lp_seconds"] = out.lp_seconds;
  res["holds_seconds"] = out.holds_seconds;
  res["directions_seconds"] = out.directions_seconds;
  return res;
}

}  // namespace

void bind_measure(py::module_& m) {
  py::register_exception<MeasureError>(m, "MeasureError");
  py::register_exception<DeadlineReached>(m, "DeadlineReached");
  py::register_exception<SearchGaveUp>(m, "SearchGaveUp");
  py::register_exception<NeedsFallback>(m, "NeedsFallback");
  m.def("measure", &measure, py::arg("num_contacts"), py::arg("dimension"), py::arg("a1"),
        py::arg("row_lo"), py::arg("row_hi"), py::arg("scaling"), py::arg("tangential"),
        py::arg("known_wrench"), py::arg("tau_max"), py::arg("tau_min"), py::arg("kin_full"),
        py::arg("kin_lo"), py::arg("kin_hi"), py::arg("dirs"), py::arg("settings"),
        py::arg("fallback") = py::none(),
        "The robustness measure of one grasp over the directions `dirs` (K, nw), visited in "
        "that order (quality/cpp/measure.hpp); `fallback` solves an LP the dense simplex "
        "cannot settle (quality/cpp/py_fallback.hpp; None: NeedsFallback instead); "
        "settings['stop_below'] (optional): stop at the first direction whose value is below "
        "it (result['stopped']).");
}
