// Branch and bound over displacement modes; quality/search.py's module docstring explains
// the method (and passes the settings).  In short: a node restricts
// each contact to a domain (whether b = 0 is allowed, and per tangent a set of slip signs);
// its force LP, with each tangential row given the loosest constraint of the domain, bounds
// every mode of the node; a node whose optimal forces some feasible mode of it admits is a
// leaf; otherwise it splits into children that exclude those forces.  Nodes are explored
// best bound first, each warm started from its parent's basis; kinematic queries and the
// realisations are cached per grasp; the cuts of earlier LPs bound nodes before their LPs.
//
// It was built step for step against a Python twin, which went with issue 23; the tests hold
// it to the literal enumeration (tests/test_fast_vs_enumerate.py and others) and to itself
// with every LP on HiGHS (tests/test_search_compiled.py: the same answers, node counts that
// differ where degenerate LPs have other optimal vertices).
#pragma once

#include <cstdint>
#include <atomic>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <unordered_map>
#include <vector>

#include "cuts.hpp"
#include "force_lp.hpp"
#include "kinematics.hpp"

namespace cagegrasp {

// The search's tolerances and limits, passed in from quality/tolerances.py and search.py
// (those stay the one place they are defined).
struct SearchSettings {
  double lp_feasibility = 1e-9;     // LP_FEASIBILITY_TOL
  double mode_membership = 1e-7;    // MODE_MEMBERSHIP_TOL
  double upper_bound_rtol = 1e-9;   // UPPER_BOUND_RTOL
  double cut_margin = 1e-6;         // CUT_MARGIN
  long max_nodes = 200000;          // MAX_NODES
  int preferred = 8;                // _PREFERRED
  bool use_cuts = true;             // USE_CUTS
  double deadline = 0.0;            // steady-clock seconds; <= 0: none
  // set by another thread to stop the search at its next node (a batch interrupted: the
  // search then throws DeadlineReached, whose answer the caller drops); null: none
  const std::atomic<bool>* cancel = nullptr;
};

// Thrown when the deadline passed (the caller raises its own time-limit error).
struct DeadlineReached : std::runtime_error {
  DeadlineReached() : std::runtime_error("deadline reached") {}
};
// Thrown past max_nodes LPs in one search.
struct SearchGaveUp : std::runtime_error {
  explicit SearchGaveUp(const std::string& w) : std::runtime_error(w) {}
};
struct SearchOutcome {
  double value;                       // -inf: no mode feasible
  std::vector<int> states;            // empty: none
  bool has_forces = false;
  std::vector<double> forces;         // copies x M (d-1) when has_forces
};

class ModeSearch {
 public:
  // rows: the kinematic model's full rows (M d velocity rows, then in 3D M kNumSums sum rows),
  // rows x cols row-major, with its column bounds; built into a KinematicLP on first use.
  ModeSearch(int num_contacts, int dimension, int kin_rows, int kin_cols, const double* kin_full,
             const double* kin_col_lo, const double* kin_col_hi,
             const KinematicTolerances& kin_tol, const SearchSettings& settings);

  SearchOutcome maximize(ForceLP& force, WrenchCuts* cuts, double cap, double target);
  SearchOutcome reach_admitting(ForceLP& force, WrenchCuts* cuts, double cap, double target,
                                const double* t);
  SearchOutcome find_feasible(ForceLP& force, WrenchCuts* cuts);
  void prefer(const int* states);
  // The fallback solver of the kinematic LPs (simplex.hpp); empty: none (NeedsFallback).
  void set_fallback(LPFallback fallback);
  double mode_cut_bound(ForceLP& force, WrenchCuts* cuts, const int* states);
  // force codes of an exact mode: M (d-1) values
  void codes(const int* states, std::int8_t* out) const;

  long nodes = 0;
  long cut_hits = 0;
  long kinematic_lp_count() const { return kin_ ? kin_->lp_count : 0; }
  double kinematic_seconds() const { return kin_ ? kin_->solve_seconds : 0.0; }
  long kinematic_fallbacks() const { return kin_ ? kin_->fallbacks() : 0; }
  SearchSettings settings;

 private:
  struct Node {
    std::vector<std::uint8_t> b0;     // M
    std::vector<std::uint8_t> masks;  // M x nt
    std::string key() const;
  };
  struct Consistent {
    std::vector<std::uint8_t> b0_ok;  // M
    std::vector<std::uint8_t> cons;   // M x nt
  };
  struct Solved {
    double value;
    std::shared_ptr<const std::vector<double>> g;  // copies x M x nt
    std::shared_ptr<const Basis> basis;
    double scale = 1.0;  // max(1, largest |value| of the solution g came from)
  };
  using Piece = std::vector<std::int8_t>;  // width row codes

  KinematicLP& kinematic();
  bool witness(const std::vector<std::int8_t>& rows, std::vector<double>& x);
  bool mode_feasible(const std::vector<int>& states);
  void velocities(const std::vector<double>& x, std::vector<double>& out);

  std::vector<std::int8_t> contact_codes(bool b0, const std::uint8_t* masks) const;
  const std::vector<std::int8_t>& node_codes(const Node& node, const std::string& key);
  bool node_feasible(const Node& node, const std::string& key);
  double cut_bound(ForceLP& force, WrenchCuts* cuts, const Node& node, const std::string& key);
  double with_margin(double bound) const;

  Consistent consistent(const std::vector<double>& g, int copies, double eps) const;
  std::optional<std::vector<int>> realise(const Node& node, const std::string& key,
                                          const Consistent& c);
  std::optional<std::vector<int>> preferred_in(const Node& node, const Consistent& c) const;
  std::optional<std::vector<int>> realise_new(const Node& node, const Consistent& c);
  const std::vector<Piece>& pieces(const std::vector<std::uint8_t>& masks);
  std::vector<Piece> pieces_of(const std::vector<std::uint8_t>& masks) const;
  std::optional<std::vector<int>> exact_search(
      const std::vector<std::pair<int, std::vector<std::uint8_t>>>& cons_per_contact);
  std::optional<std::vector<int>> mode_from_witness(const std::vector<double>& x,
                                                    const std::vector<std::int8_t>& rows,
                                                    const std::vector<int>& sliding);
  std::vector<Node> children(const Node& node, const std::vector<double>& g, int copies,
                             const Consistent& c) const;

  std::optional<Solved> solve(ForceLP& force, WrenchCuts* cuts,
                              const std::vector<std::int8_t>& codes, double cap,
                              const std::shared_ptr<const Basis>& basis, bool keep_cut);
  // the exact optimum of a realised mode; false: none (infeasible)
  bool leaf_value(ForceLP& force, WrenchCuts* cuts, const std::vector<int>& states, double cap,
                  double bound, const std::vector<double>& g, double scale, int copies,
                  const std::shared_ptr<const Basis>& basis, double& value, bool& has_forces,
                  std::vector<double>& forces);
  SearchOutcome best_first(ForceLP& force, WrenchCuts* cuts, double cap, double target,
                           bool first_only, const Node* root, double floor);
  void check_deadline() const;

  int m_, d_, nt_, width_, num_states_;
  // kinematic model data (built on first use)
  int kin_rows_, kin_cols_;
  std::vector<double> kin_full_, kin_lo_, kin_hi_;
  KinematicTolerances kin_tol_;
  std::unique_ptr<KinematicLP> kin_;
  LPFallback fallback_;

  std::vector<std::vector<int>> state_signs_;  // per state: nt signs (empty for b = 0)
  std::vector<std::vector<std::int8_t>> state_codes_;  // per state: nt force codes
  std::unordered_map<std::string, int> state_index_;   // signs (as bytes) -> state

  std::vector<std::pair<std::vector<int>, std::vector<std::uint8_t>>> preferred_;  // states, bits
  std::unordered_map<std::string, std::vector<std::int8_t>> node_codes_;
  std::unordered_map<std::string, bool> node_ok_;
  std::unordered_map<std::string, std::vector<WrenchCuts::Word>> node_forbid_;
  std::unordered_map<std::string, std::vector<WrenchCuts::Word>> mode_forbid_;
  std::unordered_map<std::string, std::vector<Piece>> pieces_cache_;
  std::unordered_map<std::string, std::optional<std::vector<int>>> realise_cache_;
};

}  // namespace cagegrasp
