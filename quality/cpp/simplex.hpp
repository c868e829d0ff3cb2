// A dense bounded-variable simplex for the small LPs of the robustness measure.
//
//     minimise    c^T x
//     subject to  row_lo <= A x <= row_hi,   col_lo <= x <= col_hi
//
// A is dense, m x n (row-major), m and n up to a few hundred; bounds may be +-infinity.
// Every row gets a logical variable r_i = a_i x with the row's bounds, so the constraints
// are [A  -I] (x, r) = 0 and a basis is m of the n + m variables.  The basis inverse is kept
// explicitly (m x m) and updated by the rank-one product form at every pivot; it is
// recomputed from scratch (Gauss-Jordan with partial pivoting on the block of the basic
// structural columns and the rows whose logical is nonbasic) every kRefactorEvery pivots,
// and before an answer is given whenever the residuals of the values it gives exceed
// kResidualTol; the answer is then checked again on the recomputed values.  A change of
// several entries of one basic column (set_column_entries) is a rank-one change of B and
// updates the inverse the same way (Sherman-Morrison), counted like a pivot.
//
// Algorithms: from a dual feasible basis (the common case of a warm start after row bounds
// were tightened) the dual simplex; otherwise a composite primal phase 1 (minimise the sum
// of infeasibilities, stopping at each violated bound) then the primal simplex.  Both use
// Dantzig pricing with a two-pass (Harris) ratio test and switch to Bland's smallest-index
// rule after a run of degenerate pivots, which cannot cycle.
//
// Certificates: an infeasible LP found by the dual simplex gives the row of B^-1 of the
// leaving variable; one found by phase 1 its duals: in both cases a vector y over the rows
// with y^T A = 0 on the free columns and y . s of one sign for every s within the row
// bounds (either sign; up to the tolerances), which proves A x = s impossible when the
// columns are free or fixed.  Duals follow HiGHS's convention: col_dual = c - A^T row_dual.
//
// Fallback: an LP the simplex cannot settle (its iteration limit; a singular basis it cannot
// repair; an answer that fails its check kMaxRechecks times) ends NotSolved, unless a
// fallback solver is set (set_fallback).  That solver is given the LP as it stands (matrix(),
// cost(), lower(), upper()) and returns an LPAnswer (status, all n + m values, row duals in
// the convention above, an infeasible LP's dual ray with the meaning above); solve()
// installs it as its own answer (status, objective c^T x, values, duals, ray), counts it
// (fallbacks()) and starts the next solve from the slack basis (or a restored snapshot).
// A fallback that fails throws NeedsFallback (its own exceptions pass through unchanged).
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <stdexcept>
#include <string>
#include <vector>

// The simplex's dense loops (row updates of B^-1, y^T A, the pivot row) compiled twice, for
// AVX2 and for the baseline x86-64 (SSE2), the one to run chosen when the module loads
// (GCC's target_clones, an ifunc): a wheel runs anywhere and uses the wider vectors where the
// CPU has them.  The two give the same bits: only elementwise loops are vectorised (no sum is
// reassociated without -ffast-math), and no FMA is enabled (-ffp-contract=off in setup.py).
// (glibc only: the ifunc the clones need; musl has none).  CAGEGRASP_NO_CLONES (setup.py, from
// the environment variable of that name) builds the baseline alone: .ci/run holds the two
// builds' answers equal bit for bit (tests/test_core_clones.py).
#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__) && defined(__GLIBC__) && \
    !defined(CAGEGRASP_NO_CLONES)
#define CAGEGRASP_VECTORISED __attribute__((target_clones("avx2", "default")))
#define CAGEGRASP_HAS_CLONES 1
#else
#define CAGEGRASP_VECTORISED
#define CAGEGRASP_HAS_CLONES 0
#endif

namespace cagegrasp {

enum class LPStatus : int { Optimal = 0, Infeasible = 1, Unbounded = 2, NotSolved = 3 };

// Nonbasic variables sit at a bound (or at zero when free); basic ones are in the basis.
enum VarStatus : std::int8_t { kBasic = 0, kAtLower = 1, kAtUpper = 2, kAtZero = 3 };

struct SimplexOptions {
  double primal_tol = 1e-9;     // feasibility of a bound (absolute, in the units of the row)
  // primal_tol times max(1, the largest |value| of the current solution) instead: for LPs
  // whose values span many orders (the force LPs at the cap of zeta)
  bool relative_primal_tol = false;
  double dual_tol = 1e-9;       // optimality of a reduced cost
  double pivot_tol = 1e-9;      // smallest |alpha| accepted as a pivot
  int iteration_limit = 20000;  // per solve; past it the status is NotSolved
};

// Thrown when an LP could be settled neither by the simplex nor by its fallback solver (none
// set, or it failed, or it gave a malformed answer); the message says which.  The Python
// side raises cagegrasp.errors.SolverError with it.
struct NeedsFallback : std::runtime_error {
  NeedsFallback()
      : std::runtime_error("an LP the compiled simplex could not settle, and no fallback "
                           "solver was set") {}
  explicit NeedsFallback(const std::string& what) : std::runtime_error(what) {}
};

// A fallback solver's answer to an LP (see the header comment).
struct LPAnswer {
  LPStatus status = LPStatus::NotSolved;  // Optimal, Infeasible or Unbounded
  std::vector<double> x;         // Optimal: n + m values, the columns then the rows' a_i x
  std::vector<double> row_dual;  // Optimal: m duals y, col_dual = c - A^T y (min c^T x)
  std::vector<double> ray;       // Infeasible: m values, or empty when the solver has none
};

class DenseLP;
// Solves the LP as it stands; throws (any exception) when it cannot.
using LPFallback = std::function<LPAnswer(const DenseLP&)>;

// A snapshot of a basis with its inverse, to restart a solve of the same model from it
// without a factorisation (the inverse is reused while the matrix is unchanged since).
struct Basis {
  std::vector<std::int8_t> status;  // n + m
  std::vector<int> head;            // m
  std::vector<double> binv;         // m x m, empty if none was valid
  long matrix_version = -1;
  int since_refactor = 0;  // product-form updates in binv
};

class DenseLP {
 public:
  // The vectors of a model are taken from, and given back to, a per-thread store of the
  // vectors of the models destroyed before (their capacity kept): the measure builds several
  // models per grasp, whose 26 vectors each were else allocated and freed every grasp.
  DenseLP(int m, int n, const double* a_rowmajor, const double* cost, const double* col_lo,
          const double* col_hi, const double* row_lo, const double* row_hi);
  ~DenseLP();
  DenseLP(const DenseLP&) = default;
  DenseLP(DenseLP&&) = default;
  DenseLP& operator=(const DenseLP&) = default;
  DenseLP& operator=(DenseLP&&) = default;

  int num_rows() const { return m_; }
  int num_cols() const { return n_; }

  // -- model changes (the basis is kept; it is repaired on the next solve if need be) --
  void set_coeff(int row, int col, double value);
  // entries rows[0..count) of column col set to values[0..count): when col is basic and
  // B^-1 valid, B^-1 is updated in O(m^2) (rank one) instead of being recomputed
  void set_column_entries(int col, int count, const int* rows, const double* values);
  void set_row_bounds(int row, double lo, double hi);
  void set_col_bounds(int col, double lo, double hi);
  void set_cost(int col, double value);
  double coeff(int row, int col) const { return a_[static_cast<std::size_t>(row) * n_ + col]; }
  double cost(int col) const { return c_[col]; }
  double lower(int var) const { return lo_[var]; }  // var < n: a column, else row var - n
  double upper(int var) const { return hi_[var]; }
  const std::vector<double>& matrix() const { return a_; }  // A, m x n, row-major

  // -- the fallback solver of an LP the simplex cannot settle (see the header comment) --
  void set_fallback(LPFallback fallback) { fallback_ = std::move(fallback); }
  bool has_fallback() const { return static_cast<bool>(fallback_); }
  long fallbacks() const { return fallbacks_; }  // answers installed from it, over all solves

  // -- basis: one status per variable (columns, then rows) --
  std::vector<std::int8_t> basis() const;
  Basis snapshot() const;
  void snapshot_into(Basis& b) const;  // the same into b, reusing the capacity of its vectors
  bool restore(const Basis& b);  // as set_basis, reusing the inverse when it still holds
  // Start the next solve from this basis.  A basis of the wrong size, with the wrong number
  // of basic variables or singular is replaced by the slack basis (returns false).
  bool set_basis(const std::vector<std::int8_t>& status);
  void reset_basis();  // the slack basis: every logical basic

  // -- solving --
  LPStatus solve();
  LPStatus status() const { return status_; }
  double objective() const { return objective_; }
  const std::vector<double>& x() const { return x_; }  // all n + m variables
  std::vector<double> col_values() const;
  std::vector<double> row_duals() const;  // y, m
  std::vector<double> col_duals() const;  // c - A^T y, n
  // the same without a copy, or into out (its capacity reused)
  const std::vector<double>& row_dual_values() const { return y_; }
  void col_duals_into(std::vector<double>& out) const;
  bool has_dual_ray() const { return !ray_.empty(); }
  const std::vector<double>& dual_ray() const { return ray_; }  // over the rows, m
  int iterations() const { return iterations_; }  // of the last solve
  double value_scale() const;  // max(1, the largest finite |value| of columns and rows)
  long total_iterations() const { return total_iterations_; }
  SimplexOptions options;

 private:
  // the full matrix [A -I]: column j as a dense vector, or the product with a row vector
  void column(int j, double* out) const;
  double row_times_column(const double* y, int j) const;
  void index_column(int j);  // nz_rows_ of column j after a change
  void ftran_column(int j, double* out) const;  // B^-1 times column j of [A -I]
  bool factor();  // B^-1 from scratch; false if singular
  void compute_primal();
  void compute_duals(const std::vector<double>& cost_full);
  // compute_duals(c_) unless duals_fresh_: its y_, d_ and ya_ would be the same numbers
  void refresh_duals() {
    if (!duals_fresh_) compute_duals(c_);
  }
  void update_inverse(int r, const double* alpha);  // B^-1 after column r -> B^-1 alpha
  void pivot(int r, int q, const double* alpha_q);
  double nonbasic_value(int j) const;
  void place_nonbasic(int j);  // status and value at a bound of j
  double primal_tolerance() const;  // options.primal_tol, scaled by value_scale() if asked
  bool primal_feasible() const;
  bool dual_feasible_or_flip();  // flips boxed nonbasics of the wrong sign
  bool dual_feasible_check() const;
  bool inverse_accurate() const;  // residuals of the current values within kResidualTol
  LPStatus primal(bool phase1);
  LPStatus dual();
  LPStatus use_fallback();  // the fallback's answer installed as this LP's

  int m_, n_;
  std::vector<double> a_;     // m x n, row-major
  std::vector<double> at_;    // the same, column-major: contiguous column access
  std::vector<double> c_;     // n + m (rows cost 0)
  std::vector<double> lo_, hi_;  // n + m
  std::vector<std::int8_t> status_var_;  // n + m
  std::vector<int> head_;     // m: basic variable of each basis position
  std::vector<int> pos_;      // n + m: basis position or -1
  std::vector<double> binv_;  // m x m, row-major
  std::vector<double> x_;     // n + m
  std::vector<double> y_;     // m
  std::vector<double> d_;     // n + m reduced costs
  std::vector<double> ray_;
  LPStatus status_ = LPStatus::NotSolved;
  double objective_ = 0.0;
  int iterations_ = 0;
  long total_iterations_ = 0;
  int since_refactor_ = 0;
  bool basis_valid_ = false;  // binv_ matches head_
  long matrix_version_ = 0;   // bumped by every change of A
  // scratch, kept between calls so that no solve allocates: sizes fixed at construction
  std::vector<double> rhs_;            // m: compute_primal
  std::vector<double> ya_;             // n: y^T A of the last compute_duals
  std::vector<double> fac_;            // 2 m^2: factor's [P | I]
  std::vector<int> fac_cols_, fac_where_, fac_rows_, fac_logical_;  // m each: factor's indices
  std::vector<double> work_m2_, work_m3_;  // m: alpha (or w of a column change), rho
  std::vector<double> work_nm_;        // n + m: phase-1 costs, the dual's pivot row
  std::vector<int> cand_;              // n + m: the dual ratio test's candidates
  std::vector<int> nz_rows_;           // n x m: the nonzero rows of each column of A
  std::vector<int> nz_count_;          // n: their number
  mutable std::vector<int> nz_;        // max(m, n): nonzero positions of a dense vector
  long ya_version_ = -1;               // matrix_version_ when ya_ was computed
  // y_, d_ and ya_ are those compute_duals(c_) gives now: set by it, cleared by every change
  // of what they depend on (A, c, the basic set and B^-1: a pivot, a factorisation, a
  // restored or reset basis; a fallback's answer; phase 1's costs).  Bound changes and bound
  // flips of nonbasic variables leave them as they are: the duals do not depend on them.
  bool duals_fresh_ = false;
  LPFallback fallback_;
  long fallbacks_ = 0;
};

}  // namespace cagegrasp
