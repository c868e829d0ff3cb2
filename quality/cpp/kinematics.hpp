// The query machinery of the kinematic model (paper eq. 9): one persistent LP per grasp whose
// queries only change row bounds, with the three shortcuts that answer most queries without
// an LP.  This is the C++ counterpart of quality/kinematics.py (KinematicModel), which
// delegates to it on the "compiled" LP backend and keeps its own Python code as the reference
// (the "highs" backend); the two must give the same answers, query for query.
//
// Rows: per contact n . u then t_m . u (M * d rows), then in 3D per contact the sum rows
// s1 (t1 . u) + s2 (t2 . u) of SUM_SIGNS (M * num_sums rows); columns x = (V, theta_dot).
// A query gives a condition code per row (ROW_*); the rows' bounds follow from the code.
//
// A query is answered, in this order, by
//   1. the cache of earlier answers, keyed by the codes of every row;
//   2. the all-free query: x = 0;
//   3. an earlier witness (newest first) meeting every row's code, by table lookup;
//   4. an earlier infeasibility certificate (a dual ray y, A^T y = 0 on the free columns)
//      whose least y . s over the new row bounds exceeds its margin;
//   5. otherwise the LP, warm started from the last basis after changing the bounds of the
//      rows whose code changed.  A witness or certificate it gives is kept for step 3 or 4.
//
// An LP the simplex cannot settle goes to the fallback solver set by set_fallback (simplex.hpp),
// whose answer, witness or dual ray, is kept like one of our own.  Without one it is not
// answered here: witness() returns Status::NotSolved (nothing cached, the basis reset) and
// the caller solves it some other way and may hand the answer back through record_feasible /
// record_infeasible, which cache it and keep its witness or certificate likewise.
//
// Not thread-safe: one object serves one search at a time.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "intern.hpp"
#include "simplex.hpp"

namespace cagegrasp {

// Condition codes of one row; the same numbers as ROW_FREE .. ROW_LE1 in kinematics.py.
enum RowCode : std::int8_t {
  kRowFree = 0,  // unbounded
  kRowZero = 1,  // = 0
  kRowGe0 = 2,   // >= 0
  kRowLe0 = 3,   // <= 0
  kRowGe1 = 4,   // >= 1
  kRowLe1 = 5,   // <= -1
};
constexpr int kNumRowCodes = 6;

// Number of sum rows per 3D contact (len(SUM_SIGNS) in kinematics.py); a query's sum column
// holds 0 (none) or k in 1..kNumSums (the k-th sum row >= 1).
constexpr int kNumSums = 4;

// Tolerances; the defaults mirror quality/tolerances.py, and the Python side passes the
// values from there (tolerances.py stays the one place they are defined).
struct KinematicTolerances {
  double feasibility = 1e-9;             // LP_FEASIBILITY_TOL: slack of a witness's rows
  double certificate_margin = 1e-6;      // CERTIFICATE_MARGIN
  double certificate_rounding = 1e-12;   // CERTIFICATE_ROUNDING
  double certificate_residual = 1e-9;    // CERTIFICATE_RESIDUAL
  int iteration_limit = 20000;           // LP_ITERATION_LIMIT
};

class KinematicLP {
 public:
  enum class Status : int { Feasible = 0, Infeasible = 1, NotSolved = 2 };

  // full: rows x cols, row-major (rows = M * d + M * num_sums); col_lo / col_hi: the column
  // bounds (free, or fixed at 0 for position-controlled joints).  num_sums is 0 (2D) or
  // kNumSums (3D).  Throws std::invalid_argument on an inconsistent layout.
  KinematicLP(int rows, int cols, const double* full, const double* col_lo, const double* col_hi,
              int num_contacts, int dimension, int num_sums,
              const KinematicTolerances& tolerances = KinematicTolerances());

  int num_rows() const { return rows_; }
  int num_cols() const { return cols_; }
  int num_contacts() const { return contacts_; }
  int dimension() const { return dim_; }
  int num_sums() const { return sums_; }

  // Codes of every row from a query of shape (M, width), row-major, width = d or (3D only)
  // d + 1 (the sum column).  Throws std::invalid_argument on a bad width or code.
  void expand(const std::int8_t* query, int width, std::int8_t* full_codes) const;
  // Throws std::invalid_argument unless every code is a ROW_* code.
  void check_codes(const std::int8_t* full_codes) const;

  // Whether the row conditions full_codes (num_rows codes, unchecked: see check_codes) can be
  // met; when Feasible, x (num_cols values) holds a witness.  See the header comment.
  Status witness(const std::int8_t* full_codes, double* x);

  // The answer to a query witness() returned NotSolved for, found elsewhere: cached, and its
  // witness x (num_cols) or its dual ray (num_rows, may be null) kept as if solved here.
  void record_feasible(const std::int8_t* full_codes, const double* x);
  void record_infeasible(const std::int8_t* full_codes, const double* ray);

  // The bounds a row code stands for (_ROW_LO / _ROW_HI in kinematics.py).
  static double row_lower(std::int8_t code);
  static double row_upper(std::int8_t code);

  // The rows' values full * x (num_rows), e.g. to check a witness.
  void row_values(const double* x, double* out) const;

  // -- counters and limits (the attributes of KinematicModel) --
  long lp_count = 0;       // LPs solved (NotSolved ones included; cache hits excluded)
  long refuted = 0;        // queries refuted by an earlier certificate
  long not_solved = 0;     // LPs the simplex could not settle (handed back to the caller)
  int max_witnesses = 32;      // _WITNESSES in kinematics.py
  int max_certificates = 32;   // _CERTIFICATES in kinematics.py
  double solve_seconds = 0.0;  // time inside DenseLP::solve
  long solve_runs = 0;

  // The simplex's iteration limit per LP (tolerances.iteration_limit at construction).
  int iteration_limit() const { return lp_.options.iteration_limit; }
  void set_iteration_limit(int limit) { lp_.options.iteration_limit = limit; }
  // The solver of an LP the simplex cannot settle (simplex.hpp): with one set, witness()
  // never returns NotSolved; fallbacks() counts the LPs it answered.
  void set_fallback(LPFallback fallback) { lp_.set_fallback(std::move(fallback)); }
  long fallbacks() const { return lp_.fallbacks(); }

  int num_witnesses() const { return static_cast<int>(witnesses_.size()); }
  int num_certificates() const { return static_cast<int>(certificates_.size()); }
  std::size_t cache_size() const { return static_cast<std::size_t>(cache_keys_.size()); }

 private:
  struct Witness {
    std::vector<double> x;            // cols_
    std::vector<std::uint8_t> meets;  // rows_: bit c set when the row meets code c
  };
  struct Certificate {
    std::vector<double> y;  // rows_, signed so that it refutes (L(y) > margin)
    double margin;          // certificate_margin * |y|_1
  };

  const Witness* earlier_witness(const std::int8_t* codes) const;
  bool refuted_by_certificate(const std::int8_t* codes) const;
  // L(y) = min y . s over s within the row bounds of codes; -inf when y meets an infinite bound
  static double bound_of(const std::vector<double>& y, const std::int8_t* codes);
  void keep_witness(const double* x);
  void keep_certificate(const std::int8_t* codes, const double* ray);
  void store(const std::int8_t* codes, bool feasible, const double* x);

  int rows_, cols_, contacts_, dim_, sums_;
  std::vector<double> full_;         // rows_ x cols_, row-major
  std::vector<int> free_cols_;       // columns with lo < hi (those a certificate must cancel)
  KinematicTolerances tol_;
  DenseLP lp_;
  std::vector<std::int8_t> current_;  // codes whose bounds the LP has now
  std::vector<Witness> witnesses_;    // newest first
  std::vector<Certificate> certificates_;  // newest first
  // the cache of answers by the codes of every row (intern.hpp: ids, full-contents
  // comparison), and per id whether feasible and its witness (cols_ values, 0 if not)
  InternTable<std::int8_t> cache_keys_;
  std::vector<std::uint8_t> cache_feasible_;
  std::vector<double> cache_x_;
};

}  // namespace cagegrasp
