// Python bindings of the compiled measure (measure.hpp): cagegrasp.quality._core.measure_grasp
// and measure_batch.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <exception>
#include <limits>
#include <stdexcept>
#include <condition_variable>
#include <mutex>
#include <system_error>
#include <thread>
#include <vector>
#include <string>

#include "bind_grasp_lp.hpp"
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
void need(bool ok, const char* what) {  // (a literal: no string made unless it fails)
  if (!ok) throw std::invalid_argument(std::string("measure: ") + what);
}

// How often the thread that waits for a batch looks for signals: a Ctrl-C stops a batch
// within this, plus the time its searches take to reach their next node.
constexpr std::chrono::milliseconds kSignalPoll{50};

double steady_seconds() {
  using namespace std::chrono;
  return duration<double>(steady_clock::now().time_since_epoch()).count();
}

// A dict key made once, as an interned str (never freed: it lives as long as the module):
// the settings and the outcome are read and written without making each key's str again.
class Key {
 public:
  explicit Key(const char* name) : name_(name), obj_(PyUnicode_InternFromString(name)) {
    if (!obj_) throw py::error_already_set();
  }
  const char* name() const { return name_; }
  PyObject* ptr() const { return obj_; }

 private:
  const char* name_;
  PyObject* obj_;
};

// d[key], KeyError when it is not there (as d[name] would raise)
py::object item(const py::dict& d, const Key& key) {
  PyObject* v = PyDict_GetItemWithError(d.ptr(), key.ptr());
  if (!v) {
    if (PyErr_Occurred()) throw py::error_already_set();
    throw py::key_error(key.name());
  }
  return py::reinterpret_borrow<py::object>(v);
}

bool has(const py::dict& d, const Key& key) {
  PyObject* v = PyDict_GetItemWithError(d.ptr(), key.ptr());
  if (!v && PyErr_Occurred()) throw py::error_already_set();
  return v != nullptr;
}

void put(py::dict& d, const Key& key, const py::object& value) {
  if (PyDict_SetItem(d.ptr(), key.ptr(), value.ptr()) != 0) throw py::error_already_set();
}

// The key of a literal name, made on first use at this place (under the GIL).
#define CAGEGRASP_KEY(name) ([]() -> const Key& { static const Key key(name); return key; }())
#define SETTING(name) item(settings, CAGEGRASP_KEY(name))

// One grasp's inputs, copied out of the Python arrays (so that the measure runs without the GIL).
struct Problem {
  int num_contacts = 0, dimension = 0;
  ForceData data;
  int kin_rows = 0, kin_cols = 0;
  std::vector<double> kin_full, kin_lo, kin_hi;
  std::vector<double> dirs;
  int k = 0;
  double cap = 0.0;
  double stop_below = -std::numeric_limits<double>::infinity();
};

// One grasp's inputs from its stacked arrays (quality.grasp.Grasp's), its scaling R^(-1/2)
// (nw x nw) and its directions (K, nw) in the order to visit them: the LP that grasp_lp gives
// Python (bind_grasp_lp.cpp) built here and moved into the problem, the cap on zeta
// cap_factor x its force scale (robustness._problem's, the same product).
Problem grasp_problem(const GraspArrayArgs& arrays, const Array& scaling, const Array& dirs,
                      double cap_factor) {
  const GraspArrays g = checked_grasp_arrays(arrays);
  GraspLP lp = build_grasp_lp(g);
  const int nw = lp.nw;
  need(scaling.ndim() == 2 && scaling.shape(0) == nw && scaling.shape(1) == nw,
       "scaling nw x nw");
  need(dirs.ndim() == 2 && dirs.shape(1) == nw && dirs.shape(0) >= 1, "directions (K, nw)");
  Problem p;
  p.num_contacts = g.contacts;
  p.dimension = g.dimension;
  p.kin_rows = lp.kin_rows;
  p.kin_cols = nw + g.joints;
  p.kin_full = std::move(lp.kin_full);
  p.kin_lo = std::move(lp.kin_lo);
  p.kin_hi = std::move(lp.kin_hi);
  p.cap = cap_factor * lp.force_scale;
  p.data = ForceData{nw,
                     lp.nb,
                     lp.nt,
                     lp.r,
                     std::move(lp.a1),
                     std::move(lp.row_lo),
                     std::move(lp.row_hi),
                     vec(scaling),
                     std::move(lp.tangential),
                     std::vector<double>(g.known_wrench, g.known_wrench + nw),
                     std::move(lp.tau_max),
                     std::move(lp.tau_min)};
  p.dirs = vec(dirs);
  p.k = static_cast<int>(dirs.shape(0));
  return p;
}

// The settings that do not depend on the grasp (robustness._measure_settings and
// search.compiled_settings); the cap, stop_below and the fallback are set per grasp.
struct Common {
  KinematicTolerances kt;
  SearchSettings ss;
  CutTolerances ct{};
  MeasureSettings ms;
};

Common make_common(const py::dict& settings) {
  Common c;
  c.kt.feasibility = SETTING("lp_feasibility").cast<double>();
  c.kt.certificate_margin = SETTING("certificate_margin").cast<double>();
  c.kt.certificate_rounding = SETTING("certificate_rounding").cast<double>();
  c.kt.certificate_residual = SETTING("certificate_residual").cast<double>();
  c.kt.iteration_limit = SETTING("iteration_limit").cast<int>();
  c.ss.lp_feasibility = c.kt.feasibility;
  c.ss.mode_membership = SETTING("mode_membership").cast<double>();
  c.ss.upper_bound_rtol = SETTING("upper_bound_rtol").cast<double>();
  c.ss.cut_margin = SETTING("cut_margin").cast<double>();
  c.ss.max_nodes = SETTING("max_nodes").cast<long>();
  c.ss.preferred = SETTING("preferred").cast<int>();
  c.ss.use_cuts = SETTING("use_cuts").cast<bool>();
  if (has(settings, CAGEGRASP_KEY("deadline")))
    c.ss.deadline = SETTING("deadline").cast<double>();
  c.ct = CutTolerances{c.kt.feasibility, c.kt.certificate_rounding,
                       SETTING("cut_min_cosine").cast<double>()};
  c.ms.gap_tol = SETTING("gap_tol").cast<double>();
  c.ms.lp_feasibility = c.kt.feasibility;
  c.ms.cap_factor = SETTING("cap_factor").cast<double>();
  c.ms.segment_tries = SETTING("segment_tries").cast<int>();
  c.ms.admitting_tries = SETTING("admitting_tries").cast<int>();
  c.ms.at_rest_size = SETTING("at_rest_size").cast<int>();
  c.ms.pool_tries = SETTING("pool_tries").cast<int>();
  c.ms.pool_size = SETTING("pool_size").cast<int>();
  c.ms.cut_capacity = SETTING("cut_capacity").cast<int>();
  c.ms.iteration_limit = c.kt.iteration_limit;
  return c;
}

// What one grasp's run gave: its outcome, or the failure the single entry point raises.
enum class Failure : int { None = 0, Deadline, GaveUp, Measure, Fallback };

struct Run {
  MeasureOutcome out;
  long nodes = 0, cut_hits = 0, lp_kin = 0;
  double seconds = 0.0;  // wall time of the run (steady clock)
  Failure failure = Failure::None;
  std::string message;
};

// Run the measure of one grasp (no Python: call it without the GIL).  `deadline`: steady-clock
// seconds, <= 0 none.  The measure's own errors are caught into the Run; anything else (an
// interrupt raised by the fallback's Python call, std::bad_alloc) propagates.
Run run_problem(Problem& p, const Common& c, const LPFallback& fallback, double deadline) {
  Run run;
  const double t0 = steady_seconds();
  SearchSettings ss = c.ss;
  ss.deadline = deadline;
  MeasureSettings ms = c.ms;
  ms.cap = p.cap;
  ms.stop_below = p.stop_below;
  ms.fallback = fallback;
  try {
    ModeSearch search(p.num_contacts, p.dimension, p.kin_rows, p.kin_cols, p.kin_full.data(),
                      p.kin_lo.data(), p.kin_hi.data(), c.kt, ss);
    search.set_fallback(ms.fallback);
    Measure m(std::move(p.data), c.ct, std::move(search), ms);
    run.out = m.run(p.dirs.data(), p.k);
    run.nodes = m.search.nodes;
    run.cut_hits = m.search.cut_hits;
    run.lp_kin = m.search.kinematic_lp_count();
  } catch (const DeadlineReached& e) {
    run.failure = Failure::Deadline;
    run.message = e.what();
  } catch (const SearchGaveUp& e) {
    run.failure = Failure::GaveUp;
    run.message = e.what();
  } catch (const MeasureError& e) {
    run.failure = Failure::Measure;
    run.message = e.what();
  } catch (const NeedsFallback& e) {
    run.failure = Failure::Fallback;
    run.message = e.what();
  }
  run.seconds = steady_seconds() - t0;
  return run;
}

// The outcome as Python objects: "values" and "covered" lists of floats (covered: one per
// direction whose gap check ran, all but the last when stopped), "states" the winning state of
// each contact per direction as the bytes of a (K, M) int64 array (robustness._mode_names
// looks their names up by them), and the counts and timings.
py::dict outcome_dict(const Run& run, int num_contacts) {
  const MeasureOutcome& out = run.out;
  py::dict res;
  put(res, CAGEGRASP_KEY("holds"), py::cast(out.holds));
  put(res, CAGEGRASP_KEY("stopped"), py::cast(out.stopped));
  const std::size_t kd = out.directions.size();
  const std::size_t kc = out.stopped ? kd - 1 : kd;
  py::list values(kd), covered(kc);
  std::vector<std::int64_t> states(kd * static_cast<std::size_t>(num_contacts));
  for (std::size_t i = 0; i < kd; ++i) {
    const DirectionOutcome& d = out.directions[i];
    values[i] = py::float_(d.value);
    if (i < kc) covered[i] = py::float_(d.covered_to);
    for (int l = 0; l < num_contacts; ++l) states[i * num_contacts + l] = d.states[l];
  }
  put(res, CAGEGRASP_KEY("values"), values);
  put(res, CAGEGRASP_KEY("covered"), covered);
  res["states"] = py::bytes(reinterpret_cast<const char*>(states.data()),
                            states.size() * sizeof(std::int64_t));
  put(res, CAGEGRASP_KEY("nodes"), py::cast(run.nodes));
  put(res, CAGEGRASP_KEY("nodes_cut"), py::cast(run.cut_hits));
  put(res, CAGEGRASP_KEY("lp_force"), py::cast(out.lp_force));
  put(res, CAGEGRASP_KEY("lp_kinematic"), py::cast(run.lp_kin));
  put(res, CAGEGRASP_KEY("lp_fallbacks"), py::cast(out.lp_fallbacks));
  put(res, CAGEGRASP_KEY("lp_seconds"), py::cast(out.lp_seconds));
  put(res, CAGEGRASP_KEY("holds_seconds"), py::cast(out.holds_seconds));
  put(res, CAGEGRASP_KEY("directions_seconds"), py::cast(out.directions_seconds));
  put(res, CAGEGRASP_KEY("seconds"), py::cast(run.seconds));
  return res;
}

const char* failure_name(Failure f) {
  switch (f) {
    case Failure::Deadline: return "deadline";
    case Failure::GaveUp: return "gave_up";
    case Failure::Measure: return "measure";
    case Failure::Fallback: return "fallback";
    default: return "";
  }
}

// Run one problem without the GIL and give its outcome, or raise its failure.
py::dict measure_one(Problem& p, const py::dict& settings, const py::object& fallback) {
  const Common c = make_common(settings);
  if (has(settings, CAGEGRASP_KEY("stop_below")))
    p.stop_below = SETTING("stop_below").cast<double>();
  const LPFallback hook = python_fallback(fallback);
  Run run;
  {
    py::gil_scoped_release release;
    run = run_problem(p, c, hook, c.ss.deadline);
  }
  switch (run.failure) {
    case Failure::Deadline: throw DeadlineReached();
    case Failure::GaveUp: throw SearchGaveUp(run.message);
    case Failure::Measure: throw MeasureError(run.message);
    case Failure::Fallback: throw NeedsFallback(run.message);
    default: break;
  }
  return outcome_dict(run, p.num_contacts);
}

// The measure of one grasp given by its arrays (grasp_problem): its LP built here; the cap is
// settings["cap_factor"] x its force scale.
py::dict measure_grasp(const Array& p, const Array& n, const Array& t, double friction,
                       int cone_edges, const Array& jacobian, const Array& tau_max,
                       const Array& tau_min, const Array& known_wrench, const Array& scaling,
                       const Array& dirs, const py::dict& settings, const py::object& fallback) {
  Problem prob = grasp_problem(
      {p, n, t, friction, cone_edges, jacobian, tau_max, tau_min, known_wrench}, scaling, dirs,
      SETTING("cap_factor").cast<double>());
  return measure_one(prob, settings, fallback);
}

// Many grasps in one call: each problem a tuple of measure_grasp()'s first 11 arguments and
// its stop_below (None: none; the cap settings["cap_factor"] x its force scale).  `threads` workers (at most one per problem) take the next
// grasp in turn, without the GIL; worker t uses fallbacks[t].  `time_limit_s` is each grasp's
// own budget from the moment its run starts (<= 0: none).  Returns one dict per problem, in
// their order: measure_grasp()'s result, or {"error": kind, "message": text} for a grasp whose
// measure failed (kind "deadline", "gave_up", "measure" or "fallback").  Anything else (an
// interrupt in a fallback's Python call) stops the workers and is raised once they end.
py::list measure_batch(const py::list& problems, const py::dict& settings, double time_limit_s,
                       int threads, const py::list& fallbacks) {
  const int n = static_cast<int>(problems.size());
  need(threads >= 1, "threads >= 1");
  const int workers = std::max(1, std::min(threads, n));
  need(static_cast<int>(fallbacks.size()) >= workers, "one fallback per thread");
  const Common c = make_common(settings);
  const double cap_factor = SETTING("cap_factor").cast<double>();
  std::vector<Problem> ps;
  std::vector<int> contacts;
  ps.reserve(n);
  for (int i = 0; i < n; ++i) {
    auto t = problems[i].cast<py::tuple>();
    need(t.size() == 12, "problems[" + std::to_string(i) +
                             "]: a problem is 12 items (measure_grasp's first 11, stop_below)");
    try {
      ps.push_back(grasp_problem({t[0].cast<Array>(), t[1].cast<Array>(), t[2].cast<Array>(),
                                  t[3].cast<double>(), t[4].cast<int>(), t[5].cast<Array>(),
                                  t[6].cast<Array>(), t[7].cast<Array>(), t[8].cast<Array>()},
                                 t[9].cast<Array>(), t[10].cast<Array>(), cap_factor));
    } catch (const std::invalid_argument& e) {  // which problem: the caller's index
      throw std::invalid_argument("measure_batch: problems[" + std::to_string(i) +
                                  "]: " + e.what());
    }
    if (!t[11].is_none()) ps.back().stop_below = t[11].cast<double>();
    contacts.push_back(ps.back().num_contacts);
  }
  std::vector<LPFallback> hooks;
  for (int w = 0; w < workers; ++w) hooks.push_back(python_fallback(fallbacks[w]));
  std::vector<Run> runs(n);
  std::atomic<bool> cancel{false};
  Common common = c;
  common.ss.cancel = &cancel;
  bool interrupted = false;
  {
    py::gil_scoped_release release;
    std::atomic<int> next{0};
    std::vector<std::exception_ptr> errors(workers);
    std::mutex mu;
    std::condition_variable finished;
    int running = 0;
    auto work = [&](int w) {
      try {
        for (int i = next++; i < n && !cancel; i = next++) {
          const double deadline = time_limit_s > 0 ? steady_seconds() + time_limit_s : 0.0;
          runs[i] = run_problem(ps[i], common, hooks[w], deadline);
        }
      } catch (...) {
        errors[w] = std::current_exception();
        cancel = true;
      }
      std::lock_guard<std::mutex> lock(mu);
      --running;
      finished.notify_one();
    };
    // the workers run the grasps; this thread waits for them and looks for signals (Ctrl-C)
    // every kSignalPoll: Python runs its handlers only in the main thread, between bytecodes
    std::vector<std::thread> pool;
    for (int w = 0; w < workers; ++w) {
      try {
        {
          std::lock_guard<std::mutex> lock(mu);
          ++running;
        }
        pool.emplace_back(work, w);
      } catch (const std::system_error&) {  // no more threads (a process limit): fewer workers
        std::lock_guard<std::mutex> lock(mu);
        --running;
        break;
      }
    }
    if (pool.empty()) {
      ++running;
      work(0);  // not even one: the grasps in this thread, without the signal checks
    }
    {
      std::unique_lock<std::mutex> lock(mu);
      while (running > 0) {
        if (finished.wait_for(lock, kSignalPoll, [&] { return running == 0; })) break;
        if (interrupted) continue;  // once: the error stays set until the workers end
        lock.unlock();
        {
          py::gil_scoped_acquire gil;
          if (PyErr_CheckSignals() != 0) interrupted = true;
        }
        if (interrupted) cancel = true;  // the searches stop at their next node
        lock.lock();
      }
    }
    for (auto& th : pool) th.join();
    hooks.clear();  // the hooks drop their references under the GIL themselves
    if (!interrupted)
      for (auto& e : errors)
        if (e) std::rethrow_exception(e);
  }
  if (interrupted) throw py::error_already_set();  // KeyboardInterrupt, or a handler's error
  py::list out;
  for (int i = 0; i < n; ++i) {
    if (runs[i].failure != Failure::None) {
      py::dict d;
      d["error"] = failure_name(runs[i].failure);
      d["message"] = runs[i].message;
      d["seconds"] = runs[i].seconds;
      out.append(d);
    } else {
      out.append(outcome_dict(runs[i], contacts[i]));
    }
  }
  return out;
}

}  // namespace

void bind_measure(py::module_& m) {
  py::register_exception<MeasureError>(m, "MeasureError");
  py::register_exception<DeadlineReached>(m, "DeadlineReached");
  py::register_exception<SearchGaveUp>(m, "SearchGaveUp");
  py::register_exception<NeedsFallback>(m, "NeedsFallback");
  m.def("measure_grasp", &measure_grasp, py::arg("p"), py::arg("n"), py::arg("t"),
        py::arg("friction"), py::arg("cone_edges"), py::arg("jacobian"), py::arg("tau_max"),
        py::arg("tau_min"), py::arg("known_wrench"), py::arg("scaling"), py::arg("dirs"),
        py::arg("settings"), py::arg("fallback") = py::none(),
        "The robustness measure of one grasp given by its stacked arrays (those grasp_lp "
        "takes), its scaling R^(-1/2) (nw x nw) and its directions `dirs` (K, nw), visited in "
        "that order (quality/cpp/measure.hpp): the LP built in the core, the cap on zeta "
        "settings['cap_factor'] x its force scale; `fallback` solves an LP the dense simplex "
        "cannot settle (quality/cpp/py_fallback.hpp; None: NeedsFallback instead); "
        "settings['stop_below'] (optional): stop at the first direction whose value is below "
        "it (result['stopped']).");
  m.def("measure_batch", &measure_batch, py::arg("problems"), py::arg("settings"),
        py::arg("time_limit_s"), py::arg("threads"), py::arg("fallbacks"),
        "The measure of many grasps in one call, shared by `threads` workers without the GIL: "
        "each problem a tuple of measure_grasp()'s first 11 arguments and stop_below (None: "
        "none); `time_limit_s` per grasp from the start of its run (<= 0: none); worker t "
        "solves what its simplex cannot settle with fallbacks[t].  One dict per problem, in "
        "order: measure_grasp()'s result with 'seconds', or {'error', 'message', 'seconds'}.");
}
