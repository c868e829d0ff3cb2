// Dual bounds of the force LP (paper eq. 13) kept from earlier LPs: cuts in scaled wrench
// space, the compiled twin of quality/cuts.py (PythonWrenchCuts), whose module docstring
// gives the maths.  In short: an optimal one-copy LP's row duals y (HiGHS's signs) give,
// for every direction's zeta column s with y_eq . s < 0 and every mode whose tangential
// row bounds allow the signs of y's tangential part,
//
//     zeta <= B(y) / (y_eq . s),   B(y) = -y_eq . Q_known + min(y_tau, 0) . tau_max
//                                                      + max(y_tau, 0) . tau_min.
//
// Row layout of a dual: nw equilibrium rows, nb joint rows, nt tangential rows (the one-copy
// LP of ForceModel, quality/forces.py).
// The class mirrors the Python one step for step (the same take-in, the same drop of the
// older half when full, the same tolerances), so that the two give the same bounds; the
// tests (tests/test_cuts_compiled.py) hold them to 1e-12 relative.
//
// Forbidden signs are a bit mask of 2 bits per tangential row (bit 2j: the row's dual may
// not be positive, i.e. the mode gives the row no finite lower bound; bit 2j + 1: not
// negative, no finite upper bound), stored as little-endian 64-bit words: bit b is bit
// b % 64 of word b / 64, which is the bit order of the Python integer masks.
#pragma once

#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

namespace cagegrasp {

// Bad input to WrenchCuts (wrong lengths, non-finite values, bad codes); the bindings turn
// it into cagegrasp.errors.InputError.
class CutsInputError : public std::invalid_argument {
 public:
  explicit CutsInputError(const std::string& what) : std::invalid_argument(what) {}
};

// The tolerances of quality/tolerances.py that the cuts use.  They have no defaults on
// purpose: tolerances.py stays the one place they are defined, and whoever builds a
// WrenchCuts (the bindings, a compiled search) passes them on from there.
struct CutTolerances {
  double feasibility;  // LP_FEASIBILITY_TOL: a reduced cost below -this * scale is infeasible
  double rounding;     // CERTIFICATE_ROUNDING: |y_i| below this * scale counts as zero
  double min_cosine;   // CUT_MIN_COSINE: least cosine of -y_eq and s for a cut to apply
};

class WrenchCuts {
 public:
  using Word = std::uint64_t;

  // Signs a tangential row's dual needs of the row's bounds (2 bits per row).
  static constexpr Word kNeedLower = 1;  // y_i > 0: a finite lower bound
  static constexpr Word kNeedUpper = 2;  // y_i < 0: a finite upper bound

  // known_wrench: nw values (the equilibrium rows are = -Q_known); tau_max, tau_min: nb
  // values (the joint rows' bounds); capacity >= 2 cuts (half of it is what a drop keeps).
  WrenchCuts(std::vector<double> known_wrench, std::vector<double> tau_max,
             std::vector<double> tau_min, int num_tangential, int capacity,
             const CutTolerances& tol);

  int num_wrench() const { return nw_; }
  int num_joints() const { return nb_; }
  int num_tangential() const { return nt_; }
  int row_length() const { return nw_ + nb_ + nt_; }
  int capacity() const { return capacity_; }
  // Words of a mask covering every tangential row.
  int mask_words() const { return words_; }
  // Cuts taken in so far (pending duals are taken in at the next bound).
  int size() const { return size_; }
  int pending() const { return static_cast<int>(pending_.size() / row_length()); }
  const CutTolerances& tolerances() const { return tol_; }

  // Keep the cut of an optimal LP's duals: row_dual has row_length() values, col_dual_k the
  // num_k reduced costs of the edge columns.  Returns false (nothing kept) when a reduced
  // cost is negative beyond the LP tolerance: the duals are not dual feasible.  Throws
  // CutsInputError on non-finite values.
  bool add(const double* row_dual, const double* col_dual_k, int num_k);

  // The mask of the signs that force codes (quality/modes.py: 0 ZERO, 1 PLUS, 2 MINUS,
  // 3 FREE) forbid, for rows 0 .. n-1 (any n); ceil(2 n / 64) words.
  static std::vector<Word> forbidden(const std::int8_t* codes, int n);

  // The least upper bound on zeta the cuts give for the zeta column `column` (nw values,
  // R^(-1/2) l) and a node's forbidden mask (`words` words; missing words count as 0, extra
  // ones are ignored); +inf when none applies.  Valid up to the LPs' tolerance: the caller
  // keeps a margin (CUT_MARGIN).
  double bound(const double* column, const Word* forbidden, int words);

  // Whether LPs' duals are being kept (set by the search when it first bounds a node).
  bool keeping = false;

 private:
  void take_in();
  void rate(const double* column);

  int nw_, nb_, nt_, capacity_, words_;
  CutTolerances tol_;
  std::vector<double> q_, tau_hi_, tau_lo_;
  std::vector<double> pending_;  // row duals not yet taken in, row_length() each
  int size_ = 0;
  std::vector<double> y_;       // size_ x nw (grown as cuts come): y_eq per cut
  std::vector<double> y_norm_;  // |y_eq|
  std::vector<double> b_;       // B(y)
  std::vector<Word> need_;      // size_ x words_ (grown as cuts come): signs needed
  std::vector<double> ratio_;   // B / (y_eq . s) where the cut applies, else +inf
  std::vector<double> column_;  // the column of the ratios (NaN: none yet)
  int rated_ = 0;               // cuts [0, rated_) have their ratio for column_
};

}  // namespace cagegrasp
