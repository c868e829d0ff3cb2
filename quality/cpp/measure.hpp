// The robustness measure of one grasp over its directions (paper eqs. 12-13) in compiled
// code: the direction loop that quality/robustness.py's module docstring describes, with its
// holding test, its gap check (the holding modes known, the segment test, the sweep) and its
// four force models, on the compiled search (search.hpp).  Built step for step against a
// Python twin that went with issue 23; the tests hold it to the literal enumeration.
#pragma once

#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "cuts.hpp"
#include "force_lp.hpp"
#include "intern.hpp"
#include "search.hpp"

namespace cagegrasp {

// The force LP of one grasp, one copy: what ForceModel (quality/forces.py) builds.
struct ForceData {
  int nw, nb, nt, r;
  std::vector<double> a1;              // (nw + nb + nt) x (1 + r), row-major
  std::vector<double> row_lo, row_hi;  // nw + nb + nt
  std::vector<double> scaling;         // nw x nw
  std::vector<double> tangential;      // nt x r
  std::vector<double> known_wrench;    // nw
  std::vector<double> tau_max, tau_min;  // nb
};

struct MeasureSettings {
  double gap_tol = 1e-7;          // GAP_TOL
  double lp_feasibility = 1e-9;   // LP_FEASIBILITY_TOL
  double cap = 0.0;               // the first cap on zeta (_CAP_FACTOR x the force scale)
  double cap_factor = 1e6;        // _CAP_FACTOR
  int segment_tries = 2;          // _SEGMENT_TRIES
  int admitting_tries = 1;        // _ADMITTING_TRIES
  int at_rest_size = 16;          // _AT_REST_SIZE
  int pool_tries = 8;             // _POOL_TRIES
  int pool_size = 16;             // _POOL_SIZE
  int cut_capacity = 512;         // WrenchCuts' capacity
  double iteration_limit = 20000; // LP_ITERATION_LIMIT
  LPFallback fallback;            // of the force LPs (simplex.hpp); empty: none
  // stop at the first direction whose value is strictly below this (-inf: never); that
  // direction's gap check is not run
  double stop_below = -std::numeric_limits<double>::infinity();
};

// Thrown for a failure of the measure itself (the Python side raises SolverError).
struct MeasureError : std::runtime_error {
  explicit MeasureError(const std::string& w) : std::runtime_error(w) {}
};

struct DirectionOutcome {
  double value;
  std::vector<int> states;
  double covered_to;
};

struct MeasureOutcome {
  bool holds = false;
  // the loop stopped at directions.back(), whose value is below stop_below (its covered_to
  // not computed); the directions after it were not evaluated
  bool stopped = false;
  std::vector<DirectionOutcome> directions;  // in the order given
  long lp_force = 0;
  long lp_fallbacks = 0;  // force and kinematic LPs answered by the fallback solver
  double lp_seconds = 0.0;  // force and kinematic LPs
  double holds_seconds = 0.0, directions_seconds = 0.0;
};

class Measure {
 public:
  Measure(ForceData data, const CutTolerances& cut_tol, ModeSearch&& search,
          const MeasureSettings& settings);

  // dirs: K x nw, in the order to visit them (the direction tour)
  MeasureOutcome run(const double* dirs, int k);
  ModeSearch search;

 private:
  std::unique_ptr<ForceLP> make(int copies, bool maximize) const;
  ForceLP& ready(std::unique_ptr<ForceLP>& model, int copies, bool maximize);
  // the force codes of a mode (M states) into out (nt_rows_ of them), returned
  const std::int8_t* codes(const int* states, std::vector<std::int8_t>& out) const;
  // the lower end of a mode's interval; at_rest: also the forces when it is at zeta = 0
  double lower_end(const int* states, double cap, bool at_rest, std::vector<double>* rest);
  bool segment_covers(const SearchOutcome& out);
  double sweep(double lo_w, double value, double& cap);
  int mode_id(const std::vector<int>& states) { return modes_.intern(states.data()); }
  void pool_front(int mode);  // insert at the front, keep pool_size
  void keep_at_rest(const double* t);  // nt_rows_ values
  void set_rest(int mode, const std::vector<double>& t);
  const std::vector<double>* rest_of(int mode) const;

  ForceData d_;
  CutTolerances cut_tol_;
  MeasureSettings s_;
  int m_, nt_rows_;
  std::unique_ptr<WrenchCuts> cuts_;
  std::unique_ptr<ForceLP> force_, low_, probe_, pair_;
  const double* direction_ = nullptr;  // the current direction (nw)
  // the modes met (M states each), interned (intern.hpp): the per-mode data below and the
  // pool refer to them by id
  InternTable<int> modes_;
  std::vector<int> pool_;                        // modes known to hold, most useful first
  std::vector<std::vector<double>> at_rest_;     // forces at zeta = 0, oldest first
  std::vector<std::vector<double>> rest_of_;     // per mode: its forces at rest, if known
  std::vector<std::uint8_t> has_rest_;           // per mode
  std::vector<std::int8_t> holding_;             // per mode: holds (1, 0), -1: not known yet
  std::vector<std::int8_t> held_;                // the codes of the modes known to hold
  // scratch
  std::vector<std::int8_t> codes_a_, codes_b_;
  std::vector<double> col_duals_, rest_;
};

}  // namespace cagegrasp
