// The force LP of the robustness measure (paper eq. 13) as one persistent model per grasp:
// the layout, the LP itself and its Python-side docstring are in quality/forces.py
// (ForceModel), which builds the matrices and hands them over.  Per copy c: column
// c (1 + r) is zeta, the next r the edge forces k; rows: nw equilibrium rows, nb joint rows,
// nt tangential rows.  A direction changes only the zeta columns (the first nw entries of
// each), a mode only the bounds of the tangential rows, so every solve is warm.
#pragma once

#include <cstdint>
#include <vector>

#include "simplex.hpp"

namespace cagegrasp {

// Force codes of a tangential row (quality/modes.py): ZERO (= 0), PLUS (<= 0), MINUS (>= 0),
// FREE (no bound).
enum ForceCode : std::int8_t { kCodeZero = 0, kCodePlus = 1, kCodeMinus = 2, kCodeFree = 3 };

class ForceLP {
 public:
  // a: (copies nrow1) x (copies ncol1) row-major, the whole LP as ForceModel builds it;
  // scaling: nw x nw, R^(-1/2); tangential: nt x r, T^T C (row l (d-1) + m is t_lm . C_l).
  ForceLP(int copies, int nw, int nb, int nt, int r, const double* a, const double* cost,
          const double* col_lo, const double* col_hi, const double* row_lo, const double* row_hi,
          const double* scaling, const double* tangential);

  int copies() const { return copies_; }
  int num_tangential() const { return nt_; }

  // zeta column R^(-1/2) l of every copy, changing only the entries that differ
  void set_direction(const double* l);
  const std::vector<double>& direction_column() const { return column_; }
  // tangential row bounds of a mode (nt codes), the same in every copy
  void set_codes(const std::int8_t* codes);
  const std::vector<std::int8_t>& codes() const { return codes_; }
  void set_zeta_bounds(double lo, double hi, int copy);
  double zeta_lower(int copy) const { return zeta_lo_[copy]; }
  double zeta_upper(int copy) const { return zeta_hi_[copy]; }
  void set_sense(bool maximize);  // of the last copy's zeta
  bool maximizing() const { return sense_ > 0.0; }

  // Solve; zeta of the last copy is value() when Optimal.
  LPStatus solve();
  double value() const { return sense_ * -lp_.objective(); }
  // Columns of a solution with the last copy's zeta held at `zeta` and the least total edge
  // force (sum k): false if that LP is not optimal.  The model is restored after.
  bool least_force(double zeta, std::vector<double>& x);
  // T^T C k of each copy for the columns x: out has copies x nt entries
  void tangential_forces(const double* x, double* out) const;

  DenseLP& lp() { return lp_; }
  const DenseLP& lp() const { return lp_; }
  long lp_count = 0;
  double solve_seconds = 0.0;  // inside the simplex, over every solve of this model

 private:
  int zeta_col(int copy) const { return copy * ncol1_; }
  int copies_, nw_, nb_, nt_, r_, nrow1_, ncol1_;
  DenseLP lp_;
  std::vector<double> scaling_, tangential_;
  std::vector<int> tangential_nz_, tangential_count_;  // per row of tangential_: its nonzeros
  std::vector<double> column_;  // current R^(-1/2) l (NaN before the first direction)
  std::vector<std::int8_t> codes_;
  std::vector<double> zeta_lo_, zeta_hi_;
  double sense_ = 1.0;  // +1: maximise zeta, -1: minimise
  std::vector<int> changed_rows_, rows_;  // set_direction's scratch, nw each
  std::vector<double> changed_values_;
};

}  // namespace cagegrasp
