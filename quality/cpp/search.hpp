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
#include <vector>

#include "cuts.hpp"
#include "force_lp.hpp"
#include "intern.hpp"
#include "pool.hpp"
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
  // Movable (members in declaration order: the solutions' pool before the heap that refers to
  // it), never assigned: an assignment would free the old pool before the heap's references.
  ModeSearch(ModeSearch&&) = default;
  ModeSearch& operator=(ModeSearch&&) = delete;
  ModeSearch(const ModeSearch&) = delete;
  ModeSearch& operator=(const ModeSearch&) = delete;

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
  // A node of the search is an interned key (intern.hpp) of node_width() bytes: per contact
  // whether b = 0 is allowed (M bytes), then per contact and tangent its set of slip signs
  // (M x nt bytes); its id indexes the per-node caches below.  The realisation cache is
  // keyed by (node id, the consistent sign sets), the modes (M states) are interned too.
  struct Consistent {
    std::vector<std::uint8_t> b0_ok;  // M
    std::vector<std::uint8_t> cons;   // M x nt
  };
  // A solved node's LP: its optimal tangential forces and its basis, shared by the node's
  // heap entry (which needs g) and its children's (which start from the basis).
  struct Solution {
    std::vector<double> g;  // copies x M x nt
    Basis basis;
  };
  using SolutionRef = SharedPool<Solution>::Ref;
  struct Solved {
    double value;
    SolutionRef sol;
    double scale = 1.0;  // max(1, largest |value| of the solution g came from)
  };
  using Piece = std::vector<std::int8_t>;  // width row codes
  // The heap key: (0, depth, -bound, needs_lp, counter) for a node that may reach the
  // target, else (1, 0, -bound, needs_lp, depth, counter); compared lexicographically.
  struct Key {
    int group, k1;
    double neg_bound;
    int needs, k2;
    long counter;
    bool operator>(const Key& o) const;
  };
  struct Entry {
    Key key;
    int node;  // id in nodes_
    double bound;
    SolutionRef sol;  // its LP's (needs_lp 0), else its parent's (the basis to start from)
    int needs_lp;  // 0: its LP solved; 1: not yet; 2: not yet, the cuts bounded it
    int depth;     // minus the node's depth
    double scale;  // of g's LP's values (Solved::scale)
    const Basis* basis() const { return sol ? &sol->basis : nullptr; }
  };

  int node_width() const { return m_ * (1 + nt_); }
  const std::uint8_t* node_b0(int node) const { return nodes_.key(node); }
  const std::uint8_t* node_masks(int node) const { return nodes_.key(node) + m_; }
  // the id of a node's key (node_width() bytes, not inside nodes_), its codes computed when new
  int intern_node(const std::uint8_t* key);
  int full_root();  // every contact b = 0 or any slip
  int intern_mode(const int* states) { return modes_.intern(states); }
  int state_of(const int* signs) const;  // the state of nt slip signs (not all zero)

  KinematicLP& kinematic();
  bool witness(const std::int8_t* rows, std::vector<double>& x);
  bool mode_feasible(const int* states);
  void velocities(const std::vector<double>& x, std::vector<double>& out);

  void contact_codes(bool b0, const std::uint8_t* masks, std::int8_t* out) const;
  const std::int8_t* node_codes(int node) const {
    return node_codes_.data() + static_cast<std::size_t>(node) * m_ * nt_;
  }
  bool node_feasible(int node);
  double cut_bound(ForceLP& force, WrenchCuts* cuts, int node);
  double with_margin(double bound) const;

  void consistent(const std::vector<double>& g, int copies, double eps, Consistent& out) const;
  int realise(int node, const Consistent& c);  // a mode id, -1: none
  int preferred_in(int node, const Consistent& c) const;
  int realise_new(int node, const Consistent& c);
  const std::vector<Piece>& pieces(const std::uint8_t* cons);
  std::vector<Piece> pieces_of(const std::uint8_t* masks) const;
  // both: a mode into found_ (true), or none
  bool exact_search(const std::vector<int>& sliding, const std::uint8_t* cons);
  bool mode_from_witness(const std::vector<double>& x, const std::vector<std::int8_t>& rows,
                         const std::vector<int>& sliding);
  void children(int node, const std::vector<double>& g, int copies, const Consistent& c,
                std::vector<int>& out);

  std::optional<Solved> solve(ForceLP& force, WrenchCuts* cuts, const std::int8_t* codes,
                              double cap, const Basis* basis, bool keep_cut);
  // the exact optimum of a realised mode; false: none (infeasible)
  bool leaf_value(ForceLP& force, WrenchCuts* cuts, const int* states, double cap,
                  double bound, const std::vector<double>& g, double scale, int copies,
                  const Basis* basis, double& value, bool& has_forces,
                  std::vector<double>& forces);
  SearchOutcome best_first(ForceLP& force, WrenchCuts* cuts, double cap, double target,
                           bool first_only, int root, double floor);
  void check_deadline() const;

  int m_, d_, nt_, width_, num_states_;
  // kinematic model data (built on first use)
  int kin_rows_, kin_cols_;
  std::vector<double> kin_full_, kin_lo_, kin_hi_;
  KinematicTolerances kin_tol_;
  std::unique_ptr<KinematicLP> kin_;
  LPFallback fallback_;

  std::vector<int> state_signs_;  // per state, nt signs (state 0, b = 0: zeros)
  std::vector<std::int8_t> state_codes_;  // per state, nt force codes
  const int* state_signs(int state) const { return state_signs_.data() + state * nt_; }
  std::vector<int> state_of_signs_;  // by sum_m (sign_m + 1) 3^m: the state, -1: none

  // the caches of the grasp (every direction and search), by node or mode id
  InternTable<std::uint8_t> nodes_;
  int full_root_ = -1;
  std::vector<std::int8_t> node_codes_;  // nodes x M x nt force codes
  std::vector<std::int8_t> node_ok_;     // per node: kinematically feasible (1, 0), -1: unknown
  int forbid_words_;                     // words of a forbidden mask (WrenchCuts::forbidden)
  std::vector<WrenchCuts::Word> node_forbid_;  // nodes x forbid_words_
  std::vector<std::uint8_t> node_forbid_known_;
  InternTable<int> modes_;  // M states each
  std::vector<WrenchCuts::Word> mode_forbid_;  // modes x forbid_words_
  std::vector<std::uint8_t> mode_forbid_known_;
  InternTable<std::uint8_t> realise_keys_;  // node id (4 bytes), b0_ok (M), cons (M x nt)
  std::vector<int> realise_mode_;           // per realise key: the mode id, -1: none
  std::vector<std::vector<Piece>> pieces_cache_;  // by the sign sets' bits (nt x 3 bits)
  std::vector<std::uint8_t> pieces_known_;
  std::vector<int> preferred_;  // mode ids, the newest first

  // the solved nodes' LPs (declared before heap_, whose entries refer to them)
  std::unique_ptr<SharedPool<Solution>> solutions_ = std::make_unique<SharedPool<Solution>>();

  // scratch of one call, kept so that the search allocates nothing once it has run a while
  // (each is used only inside the function that fills it, or passed on to its callees)
  std::vector<Entry> heap_;                      // best_first's heap (std::push_heap order)
  std::vector<int> children_;                    // best_first: node ids of the children
  Consistent cons_;                              // best_first, reach_admitting
  std::vector<std::uint8_t> key_, child_, kept_;  // a node's key being built (children)
  std::vector<std::uint8_t> parent_, realise_key_;
  std::vector<double> size_;                     // children: per contact
  std::vector<int> order_;                       // children
  std::vector<std::int8_t> full_codes_;          // witness: every row's code
  std::vector<std::int8_t> rows_, relaxed_, probe_rows_;  // witness queries (M x width)
  std::vector<double> x_, xr_, probe_x_;         // witnesses
  std::vector<double> vel_all_, vel_;            // velocities
  std::vector<int> sliding_, signs_, found_;     // realise_new, mode_from_witness
  std::vector<std::uint8_t> rn_cons_;            // realise_new: M x nt sign sets
  std::vector<const std::vector<Piece>*> pieces_per_;  // realise_new: per contact
  std::vector<std::int8_t> leaf_codes_;          // leaf_value
  std::vector<int> leaf_states_;                 // best_first
  std::vector<double> leaf_forces_;              // best_first
  std::vector<double> x_col_, least_, col_duals_;  // solve
};

}  // namespace cagegrasp
