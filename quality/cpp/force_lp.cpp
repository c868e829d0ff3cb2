// The force LP of eq. 13 as a persistent model: see force_lp.hpp.
#include "force_lp.hpp"

#include <chrono>
#include <cmath>
#include <limits>

namespace cagegrasp {

namespace {
constexpr double kInf = std::numeric_limits<double>::infinity();
const double kCodeLower[4] = {0.0, -kInf, 0.0, -kInf};
const double kCodeUpper[4] = {0.0, 0.0, kInf, kInf};
}  // namespace

ForceLP::ForceLP(int copies, int nw, int nb, int nt, int r, const double* a, const double* cost,
                 const double* col_lo, const double* col_hi, const double* row_lo,
                 const double* row_hi, const double* scaling, const double* tangential)
    : copies_(copies),
      nw_(nw),
      nb_(nb),
      nt_(nt),
      r_(r),
      nrow1_(nw + nb + nt),
      ncol1_(1 + r),
      lp_(copies * (nw + nb + nt), copies * (1 + r), a, cost, col_lo, col_hi, row_lo, row_hi),
      scaling_(scaling, scaling + static_cast<std::size_t>(nw) * nw),
      tangential_(tangential, tangential + static_cast<std::size_t>(nt) * r),
      column_(nw, std::numeric_limits<double>::quiet_NaN()),
      codes_(nt, kCodeFree),
      zeta_lo_(copies, 0.0),
      zeta_hi_(copies, kInf),
      changed_rows_(nw),
      rows_(nw),
      changed_values_(nw) {
  // its values reach the cap of zeta (1e7 N and more): feasibility relative to them
  lp_.options.relative_primal_tol = true;
  // the tangential rows as built: every code FREE
  for (int c = 0; c < copies; ++c) {
    zeta_lo_[c] = col_lo[zeta_col(c)];
    zeta_hi_[c] = col_hi[zeta_col(c)];
  }
  sense_ = cost[zeta_col(copies - 1)] < 0.0 ? 1.0 : -1.0;
  // the nonzeros of each row of T^T C (a contact's tangents meet its own edges only)
  tangential_nz_.resize(static_cast<std::size_t>(nt) * r);
  tangential_count_.assign(nt, 0);
  for (int t = 0; t < nt; ++t) {
    const double* row = &tangential_[static_cast<std::size_t>(t) * r];
    int* nz = &tangential_nz_[static_cast<std::size_t>(t) * r];
    for (int e = 0; e < r; ++e)
      if (row[e] != 0.0) nz[tangential_count_[t]++] = e;
  }
}

void ForceLP::set_direction(const double* l) {
  // the entries that differ, then one change per copy's zeta column: a basic zeta column
  // (the usual case) then costs the simplex a rank-one update of B^-1, not a factorisation
  int count = 0;
  for (int i = 0; i < nw_; ++i) {
    double v = 0.0;
    for (int k = 0; k < nw_; ++k) v += scaling_[static_cast<std::size_t>(i) * nw_ + k] * l[k];
    if (v != column_[i]) {  // NaN at first: always set
      changed_rows_[count] = i;
      changed_values_[count] = v;
      ++count;
      column_[i] = v;
    }
  }
  if (count == 0) return;
  for (int c = 0; c < copies_; ++c) {
    for (int t = 0; t < count; ++t) rows_[t] = c * nrow1_ + changed_rows_[t];
    lp_.set_column_entries(zeta_col(c), count, rows_.data(), changed_values_.data());
  }
}

void ForceLP::set_codes(const std::int8_t* codes) {
  for (int t = 0; t < nt_; ++t) {
    const std::int8_t code = codes[t];
    if (code == codes_[t]) continue;
    const int row = nw_ + nb_ + t;
    for (int c = 0; c < copies_; ++c)
      lp_.set_row_bounds(c * nrow1_ + row, kCodeLower[code], kCodeUpper[code]);
    codes_[t] = code;
  }
}

void ForceLP::set_zeta_bounds(double lo, double hi, int copy) {
  if (lo == zeta_lo_[copy] && hi == zeta_hi_[copy]) return;
  lp_.set_col_bounds(zeta_col(copy), lo, hi);
  zeta_lo_[copy] = lo;
  zeta_hi_[copy] = hi;
}

void ForceLP::set_sense(bool maximize) {
  const double sense = maximize ? 1.0 : -1.0;
  if (sense == sense_) return;
  lp_.set_cost(zeta_col(copies_ - 1), -sense);  // minimise -zeta to maximise it
  sense_ = sense;
}

LPStatus ForceLP::solve() {
  ++lp_count;
  const auto t0 = std::chrono::steady_clock::now();
  const LPStatus st = lp_.solve();
  solve_seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return st;
}

bool ForceLP::least_force(double zeta, std::vector<double>& x) {
  const int col = zeta_col(copies_ - 1);
  const double lo = zeta_lo_[copies_ - 1], hi = zeta_hi_[copies_ - 1];
  lp_.set_col_bounds(col, zeta, zeta);
  lp_.set_cost(col, 0.0);
  for (int c = 0; c < copies_; ++c)
    for (int k = 0; k < r_; ++k) lp_.set_cost(zeta_col(c) + 1 + k, 1.0);
  auto restore = [&] {
    for (int c = 0; c < copies_; ++c)
      for (int k = 0; k < r_; ++k) lp_.set_cost(zeta_col(c) + 1 + k, 0.0);
    lp_.set_cost(col, -sense_);
    lp_.set_col_bounds(col, lo, hi);
  };
  bool ok;
  try {
    ok = solve() == LPStatus::Optimal;  // a failing fallback throws: the model is restored
  } catch (...) {
    restore();
    throw;
  }
  if (ok) x.assign(lp_.x().begin(), lp_.x().begin() + lp_.num_cols());  // (x's capacity reused)
  restore();
  return ok;
}

void ForceLP::tangential_forces(const double* x, double* out) const {
  for (int c = 0; c < copies_; ++c) {
    const double* k = x + static_cast<std::size_t>(c) * ncol1_ + 1;
    for (int t = 0; t < nt_; ++t) {
      // over the row's nonzeros only, in the same order: a skipped term is an exact zero,
      // which leaves the sum as it was (it starts at +0 and never becomes -0)
      const double* row = &tangential_[static_cast<std::size_t>(t) * r_];
      const int* nz = &tangential_nz_[static_cast<std::size_t>(t) * r_];
      const int count = tangential_count_[t];
      double s = 0.0;
      for (int i = 0; i < count; ++i) s += row[nz[i]] * k[nz[i]];
      out[static_cast<std::size_t>(c) * nt_ + t] = s;
    }
  }
}

}  // namespace cagegrasp
