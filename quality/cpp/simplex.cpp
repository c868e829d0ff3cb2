// The dense bounded-variable simplex: see simplex.hpp for the problem, the algorithms and
// the conventions.
#include "simplex.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace cagegrasp {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// Pivots between two recomputations of B^-1 from scratch: the product-form updates of a
// dense inverse lose about one digit per few tens of pivots on these LPs, and a fresh LU of
// an m of tens costs about as much as a few pivots.
constexpr int kRefactorEvery = 40;

// Degenerate pivots in a row after which the pricing and the ratio test follow Bland's
// smallest-index rule, which cannot cycle.
constexpr int kDegenerateRun = 50;

// A pivot of the LU below this times the largest entry of its column means a singular basis.
constexpr double kSingularTol = 1e-11;

// Recomputations of the answer (fresh B^-1, fresh primal and dual values) after which an
// answer that still fails its check is given up (status NotSolved: the caller's fallback).
constexpr int kMaxRechecks = 4;

// Residual of the equations ([A -I] x = 0, and c_B = B^T y) above which the final check
// recomputes B^-1 from scratch, relative to the largest value (or cost, dual) and 1: two
// orders below the feasibility tolerances (1e-9), so that the answer's values are those of
// an exact inverse to well within them.  Product-form updates of these small, well-scaled
// bases stay far below it for tens of pivots; it catches the drift after bound flips.
constexpr double kResidualTol = 1e-11;

}  // namespace

DenseLP::DenseLP(int m, int n, const double* a, const double* cost, const double* col_lo,
                 const double* col_hi, const double* row_lo, const double* row_hi)
    : m_(m),
      n_(n),
      a_(a, a + static_cast<std::size_t>(m) * n),
      c_(n + m, 0.0),
      lo_(n + m),
      hi_(n + m),
      status_var_(n + m, kAtLower),
      head_(m),
      pos_(n + m, -1),
      binv_(static_cast<std::size_t>(m) * m, 0.0),
      x_(n + m, 0.0),
      y_(m, 0.0),
      d_(n + m, 0.0) {
  for (int j = 0; j < n; ++j) {
    c_[j] = cost[j];
    lo_[j] = col_lo[j];
    hi_[j] = col_hi[j];
  }
  for (int i = 0; i < m; ++i) {
    lo_[n + i] = row_lo[i];
    hi_[n + i] = row_hi[i];
  }
  reset_basis();
}

// -- model changes ---------------------------------------------------------------------------

void DenseLP::set_coeff(int row, int col, double value) {
  a_[static_cast<std::size_t>(row) * n_ + col] = value;
  ++matrix_version_;
  if (pos_[col] >= 0) basis_valid_ = false;  // a column of B changed
}

static void fix_nonbasic_status(std::int8_t& st, double lo, double hi) {
  if (st == kBasic) return;
  bool lo_fin = std::isfinite(lo), hi_fin = std::isfinite(hi);
  if (st == kAtLower && !lo_fin) st = hi_fin ? kAtUpper : kAtZero;
  else if (st == kAtUpper && !hi_fin) st = lo_fin ? kAtLower : kAtZero;
  else if (st == kAtZero && (lo_fin || hi_fin)) st = lo_fin ? kAtLower : kAtUpper;
}

void DenseLP::set_row_bounds(int row, double lo, double hi) {
  int j = n_ + row;
  lo_[j] = lo;
  hi_[j] = hi;
  fix_nonbasic_status(status_var_[j], lo, hi);
}

void DenseLP::set_col_bounds(int col, double lo, double hi) {
  lo_[col] = lo;
  hi_[col] = hi;
  fix_nonbasic_status(status_var_[col], lo, hi);
}

void DenseLP::set_cost(int col, double value) { c_[col] = value; }

// -- basis -----------------------------------------------------------------------------------

void DenseLP::place_nonbasic(int j) {
  if (std::isfinite(lo_[j])) status_var_[j] = kAtLower;
  else if (std::isfinite(hi_[j])) status_var_[j] = kAtUpper;
  else status_var_[j] = kAtZero;
}

void DenseLP::reset_basis() {
  for (int j = 0; j < n_; ++j) {
    place_nonbasic(j);
    pos_[j] = -1;
  }
  for (int i = 0; i < m_; ++i) {
    head_[i] = n_ + i;
    pos_[n_ + i] = i;
    status_var_[n_ + i] = kBasic;
  }
  // B = -I: its inverse is -I too
  std::fill(binv_.begin(), binv_.end(), 0.0);
  for (int i = 0; i < m_; ++i) binv_[static_cast<std::size_t>(i) * m_ + i] = -1.0;
  basis_valid_ = true;
  since_refactor_ = 0;
}

std::vector<std::int8_t> DenseLP::basis() const { return status_var_; }

Basis DenseLP::snapshot() const {
  Basis b;
  b.status = status_var_;
  b.head = head_;
  if (basis_valid_) {
    b.binv = binv_;
    b.matrix_version = matrix_version_;
    b.since_refactor = since_refactor_;
  }
  return b;
}

bool DenseLP::restore(const Basis& b) {
  const int total = n_ + m_;
  if (b.matrix_version != matrix_version_ || static_cast<int>(b.status.size()) != total ||
      static_cast<int>(b.head.size()) != m_ || b.binv.size() != binv_.size()) {
    return set_basis(b.status);
  }
  status_var_ = b.status;
  for (int j = 0; j < total; ++j) {
    if (status_var_[j] != kBasic) fix_nonbasic_status(status_var_[j], lo_[j], hi_[j]);
    pos_[j] = -1;
  }
  head_ = b.head;
  for (int k = 0; k < m_; ++k) pos_[head_[k]] = k;
  binv_ = b.binv;
  basis_valid_ = true;
  since_refactor_ = b.since_refactor;
  return true;
}

bool DenseLP::set_basis(const std::vector<std::int8_t>& status) {
  const int total = n_ + m_;
  if (static_cast<int>(status.size()) != total) {
    reset_basis();
    return false;
  }
  int basic = 0;
  for (auto s : status) basic += (s == kBasic);
  if (basic != m_) {
    reset_basis();
    return false;
  }
  bool same = true;
  for (int j = 0; j < total && same; ++j) same = ((status[j] == kBasic) == (pos_[j] >= 0));
  for (int j = 0; j < total; ++j) {
    status_var_[j] = status[j];
    if (status[j] != kBasic) {
      if (status[j] < kAtLower || status[j] > kAtZero) place_nonbasic(j);
      fix_nonbasic_status(status_var_[j], lo_[j], hi_[j]);
    }
  }
  if (same && basis_valid_) return true;  // the same basic set: B^-1 still holds
  int k = 0;
  for (int j = 0; j < total; ++j) {
    pos_[j] = -1;
    if (status_var_[j] == kBasic) {
      head_[k] = j;
      pos_[j] = k++;
    }
  }
  if (!factor()) {
    reset_basis();
    return false;
  }
  return true;
}

// -- linear algebra --------------------------------------------------------------------------

void DenseLP::column(int j, double* out) const {
  if (j < n_) {
    for (int i = 0; i < m_; ++i) out[i] = a_[static_cast<std::size_t>(i) * n_ + j];
  } else {
    std::fill(out, out + m_, 0.0);
    out[j - n_] = -1.0;
  }
}

double DenseLP::row_times_column(const double* y, int j) const {
  if (j >= n_) return -y[j - n_];
  double s = 0.0;
  for (int i = 0; i < m_; ++i) s += y[i] * a_[static_cast<std::size_t>(i) * n_ + j];
  return s;
}

bool DenseLP::factor() {
  // Gauss-Jordan with partial pivoting on [B | I] -> [I | B^-1]
  const int m = m_;
  std::vector<double> b(static_cast<std::size_t>(m) * m);
  std::vector<double> col(m);
  for (int k = 0; k < m; ++k) {
    column(head_[k], col.data());
    for (int i = 0; i < m; ++i) b[static_cast<std::size_t>(i) * m + k] = col[i];
  }
  std::fill(binv_.begin(), binv_.end(), 0.0);
  for (int i = 0; i < m; ++i) binv_[static_cast<std::size_t>(i) * m + i] = 1.0;
  for (int k = 0; k < m; ++k) {
    int piv = k;
    double best = std::fabs(b[static_cast<std::size_t>(k) * m + k]);
    double scale = best;
    for (int i = k + 1; i < m; ++i) {
      double v = std::fabs(b[static_cast<std::size_t>(i) * m + k]);
      scale = std::max(scale, v);
      if (v > best) {
        best = v;
        piv = i;
      }
    }
    if (best <= kSingularTol * std::max(1.0, scale) || best == 0.0) {
      basis_valid_ = false;
      return false;
    }
    if (piv != k) {
      for (int c = 0; c < m; ++c) {
        std::swap(b[static_cast<std::size_t>(k) * m + c], b[static_cast<std::size_t>(piv) * m + c]);
        std::swap(binv_[static_cast<std::size_t>(k) * m + c], binv_[static_cast<std::size_t>(piv) * m + c]);
      }
    }
    const double inv = 1.0 / b[static_cast<std::size_t>(k) * m + k];
    for (int c = 0; c < m; ++c) {
      b[static_cast<std::size_t>(k) * m + c] *= inv;
      binv_[static_cast<std::size_t>(k) * m + c] *= inv;
    }
    for (int i = 0; i < m; ++i) {
      if (i == k) continue;
      const double f = b[static_cast<std::size_t>(i) * m + k];
      if (f == 0.0) continue;
      for (int c = 0; c < m; ++c) {
        b[static_cast<std::size_t>(i) * m + c] -= f * b[static_cast<std::size_t>(k) * m + c];
        binv_[static_cast<std::size_t>(i) * m + c] -= f * binv_[static_cast<std::size_t>(k) * m + c];
      }
    }
  }
  basis_valid_ = true;
  since_refactor_ = 0;
  return true;
}

double DenseLP::nonbasic_value(int j) const {
  switch (status_var_[j]) {
    case kAtLower:
      return lo_[j];
    case kAtUpper:
      return hi_[j];
    default:
      return 0.0;
  }
}

void DenseLP::compute_primal() {
  // [A -I] x = 0  =>  B x_B = -N x_N
  std::vector<double> rhs(m_, 0.0);
  for (int j = 0; j < n_; ++j) {
    if (status_var_[j] == kBasic) continue;
    const double v = nonbasic_value(j);
    x_[j] = v;
    if (v == 0.0) continue;
    for (int i = 0; i < m_; ++i) rhs[i] -= a_[static_cast<std::size_t>(i) * n_ + j] * v;
  }
  for (int i = 0; i < m_; ++i) {
    const int j = n_ + i;
    if (status_var_[j] == kBasic) continue;
    const double v = nonbasic_value(j);
    x_[j] = v;
    rhs[i] += v;
  }
  for (int k = 0; k < m_; ++k) {
    double s = 0.0;
    const double* row = &binv_[static_cast<std::size_t>(k) * m_];
    for (int i = 0; i < m_; ++i) s += row[i] * rhs[i];
    x_[head_[k]] = s;
  }
}

void DenseLP::compute_duals(const std::vector<double>& cost) {
  // y^T = c_B^T B^-1, d_j = c_j - y^T a_j
  std::fill(y_.begin(), y_.end(), 0.0);
  for (int k = 0; k < m_; ++k) {
    const double cb = cost[head_[k]];
    if (cb == 0.0) continue;
    const double* row = &binv_[static_cast<std::size_t>(k) * m_];
    for (int i = 0; i < m_; ++i) y_[i] += cb * row[i];
  }
  std::vector<double> ya(n_, 0.0);
  for (int i = 0; i < m_; ++i) {
    const double yi = y_[i];
    if (yi == 0.0) continue;
    const double* row = &a_[static_cast<std::size_t>(i) * n_];
    for (int j = 0; j < n_; ++j) ya[j] += yi * row[j];
  }
  for (int j = 0; j < n_; ++j) d_[j] = (status_var_[j] == kBasic) ? 0.0 : cost[j] - ya[j];
  for (int i = 0; i < m_; ++i) {
    const int j = n_ + i;
    d_[j] = (status_var_[j] == kBasic) ? 0.0 : cost[j] + y_[i];
  }
}

void DenseLP::pivot(int r, int q, const std::vector<double>& alpha_q) {
  const int m = m_;
  const double piv = alpha_q[r];
  double* row_r = &binv_[static_cast<std::size_t>(r) * m];
  for (int c = 0; c < m; ++c) row_r[c] /= piv;
  for (int i = 0; i < m; ++i) {
    if (i == r) continue;
    const double f = alpha_q[i];
    if (f == 0.0) continue;
    double* row_i = &binv_[static_cast<std::size_t>(i) * m];
    for (int c = 0; c < m; ++c) row_i[c] -= f * row_r[c];
  }
  const int p = head_[r];
  pos_[p] = -1;
  head_[r] = q;
  pos_[q] = r;
  status_var_[q] = kBasic;
  ++since_refactor_;
}

bool DenseLP::primal_feasible() const {
  const double tol = options.primal_tol;
  for (int k = 0; k < m_; ++k) {
    const int j = head_[k];
    if (x_[j] < lo_[j] - tol || x_[j] > hi_[j] + tol) return false;
  }
  return true;
}

bool DenseLP::dual_feasible_or_flip() {
  // first whether flips can make the basis dual feasible, then the flips: a basis that
  // stays dual infeasible keeps its statuses and primal values
  const double tol = options.dual_tol;
  for (int j = 0; j < n_ + m_; ++j) {
    const auto st = status_var_[j];
    if (st == kBasic || lo_[j] == hi_[j]) continue;
    const double d = d_[j];
    if (st == kAtLower && d < -tol && !std::isfinite(hi_[j])) return false;
    if (st == kAtUpper && d > tol && !std::isfinite(lo_[j])) return false;
    if (st == kAtZero && std::fabs(d) > tol) return false;
  }
  bool flipped = false;
  for (int j = 0; j < n_ + m_; ++j) {
    const auto st = status_var_[j];
    if (st == kBasic || lo_[j] == hi_[j]) continue;
    if (st == kAtLower && d_[j] < -tol) {
      status_var_[j] = kAtUpper;
      flipped = true;
    } else if (st == kAtUpper && d_[j] > tol) {
      status_var_[j] = kAtLower;
      flipped = true;
    }
  }
  if (flipped) compute_primal();
  return true;
}

// -- primal simplex --------------------------------------------------------------------------

LPStatus DenseLP::primal(bool phase1) {
  const int total = n_ + m_;
  const double ptol = options.primal_tol, dtol = options.dual_tol, pivtol = options.pivot_tol;
  std::vector<double> cost(total, 0.0), alpha(m_), col(m_);
  int degenerate = 0;
  for (;;) {
    if (iterations_ >= options.iteration_limit) return LPStatus::NotSolved;
    if (since_refactor_ >= kRefactorEvery) {
      if (!factor()) return LPStatus::NotSolved;
      compute_primal();
    }
    if (phase1) {
      std::fill(cost.begin(), cost.end(), 0.0);
      bool any = false;
      for (int k = 0; k < m_; ++k) {
        const int j = head_[k];
        if (x_[j] < lo_[j] - ptol) {
          cost[j] = -1.0;
          any = true;
        } else if (x_[j] > hi_[j] + ptol) {
          cost[j] = 1.0;
          any = true;
        }
      }
      if (!any) return LPStatus::Optimal;  // feasible: phase 1 is over
      compute_duals(cost);
    } else {
      compute_duals(c_);
    }
    const bool bland = degenerate > kDegenerateRun;
    // pricing
    int q = -1;
    double best = 0.0, dir = 0.0;
    for (int j = 0; j < total; ++j) {
      const auto st = status_var_[j];
      if (st == kBasic || lo_[j] == hi_[j]) continue;
      const double dj = d_[j];
      double score = 0.0, dj_dir = 0.0;
      if ((st == kAtLower || st == kAtZero) && dj < -dtol) {
        score = -dj;
        dj_dir = 1.0;
      } else if ((st == kAtUpper || st == kAtZero) && dj > dtol) {
        score = dj;
        dj_dir = -1.0;
      } else {
        continue;
      }
      if (bland) {
        q = j;
        dir = dj_dir;
        break;
      }
      if (score > best) {
        best = score;
        q = j;
        dir = dj_dir;
      }
    }
    if (q < 0) {
      if (!phase1) return LPStatus::Optimal;
      ray_ = y_;  // the phase-1 duals prove the bounds cannot be met
      return LPStatus::Infeasible;
    }
    column(q, col.data());
    for (int k = 0; k < m_; ++k) {
      const double* row = &binv_[static_cast<std::size_t>(k) * m_];
      double s = 0.0;
      for (int i = 0; i < m_; ++i) s += row[i] * col[i];
      alpha[k] = s;
    }
    // ratio test: basic k changes at rate -dir * alpha[k] per unit step
    const double range = hi_[q] - lo_[q];  // inf for a free or half-bounded column
    auto limit_of = [&](int k, double relax, bool& blocks) -> double {
      blocks = false;
      const double rate = -dir * alpha[k];
      if (std::fabs(rate) <= pivtol) return kInf;
      const int j = head_[k];
      const double v = x_[j];
      if (phase1 && v < lo_[j] - ptol) {  // infeasible below: a breakpoint at its lower bound
        if (rate <= 0.0) return kInf;
        blocks = true;
        return (lo_[j] - v) / rate;
      }
      if (phase1 && v > hi_[j] + ptol) {
        if (rate >= 0.0) return kInf;
        blocks = true;
        return (v - hi_[j]) / -rate;
      }
      if (rate < 0.0) {
        if (!std::isfinite(lo_[j])) return kInf;
        blocks = true;
        return std::max(0.0, v - lo_[j] + relax) / -rate;
      }
      if (!std::isfinite(hi_[j])) return kInf;
      blocks = true;
      return std::max(0.0, hi_[j] - v + relax) / rate;
    };
    double tmax = range;
    bool blocks;
    for (int k = 0; k < m_; ++k) {
      const double t = limit_of(k, bland ? 0.0 : ptol, blocks);
      if (blocks) tmax = std::min(tmax, t);
    }
    if (!std::isfinite(tmax)) {
      if (phase1) return LPStatus::NotSolved;  // cannot happen with exact arithmetic
      return LPStatus::Unbounded;
    }
    int r = -1;
    double t_r = kInf, best_alpha = 0.0;
    for (int k = 0; k < m_; ++k) {
      const double t = limit_of(k, 0.0, blocks);
      if (!blocks || t > tmax) continue;
      if (bland) {
        if (r < 0 || t < t_r - 1e-12 || (t <= t_r + 1e-12 && head_[k] < head_[r])) {
          r = k;
          t_r = t;
        }
      } else if (std::fabs(alpha[k]) > best_alpha) {
        best_alpha = std::fabs(alpha[k]);
        r = k;
        t_r = t;
      }
    }
    ++iterations_;
    if (r < 0 || range <= t_r) {  // the entering column reaches its other bound first
      for (int k = 0; k < m_; ++k) x_[head_[k]] -= dir * range * alpha[k];
      status_var_[q] = (dir > 0.0) ? kAtUpper : kAtLower;
      x_[q] = nonbasic_value(q);
      degenerate = 0;
      continue;
    }
    const double step = t_r;
    const int p = head_[r];
    // the bound the leaving variable reaches: its violated one in phase 1, else the one
    // it moves towards
    bool at_lower = -dir * alpha[r] < 0.0;
    if (phase1 && x_[p] < lo_[p] - ptol) at_lower = true;
    else if (phase1 && x_[p] > hi_[p] + ptol) at_lower = false;
    for (int k = 0; k < m_; ++k) x_[head_[k]] -= dir * step * alpha[k];
    x_[q] += dir * step;
    pivot(r, q, alpha);
    if (at_lower) {
      status_var_[p] = kAtLower;
      x_[p] = lo_[p];
    } else {
      status_var_[p] = kAtUpper;
      x_[p] = hi_[p];
    }
    if (step * best > 1e-12) degenerate = 0;
    else ++degenerate;
  }
}

// -- dual simplex ----------------------------------------------------------------------------

LPStatus DenseLP::dual() {
  const int total = n_ + m_;
  const double ptol = options.primal_tol, dtol = options.dual_tol, pivtol = options.pivot_tol;
  std::vector<double> rho(m_), alpha_row(total, 0.0), alpha_q(m_), col(m_);
  int degenerate = 0;
  compute_duals(c_);
  for (;;) {
    if (iterations_ >= options.iteration_limit) return LPStatus::NotSolved;
    if (since_refactor_ >= kRefactorEvery) {
      if (!factor()) return LPStatus::NotSolved;
      compute_primal();
      compute_duals(c_);
    }
    const bool bland = degenerate > kDegenerateRun;
    int r = -1;
    double worst = 0.0;
    for (int k = 0; k < m_; ++k) {
      const int j = head_[k];
      double infeas = 0.0;
      if (x_[j] < lo_[j] - ptol) infeas = lo_[j] - x_[j];
      else if (x_[j] > hi_[j] + ptol) infeas = x_[j] - hi_[j];
      else continue;
      if (bland) {
        if (r < 0 || j < head_[r]) r = k;
      } else if (infeas > worst) {
        worst = infeas;
        r = k;
      }
    }
    if (r < 0) return LPStatus::Optimal;
    const int p = head_[r];
    const bool below = x_[p] < lo_[p];
    const double delta = below ? x_[p] - lo_[p] : x_[p] - hi_[p];
    std::copy(&binv_[static_cast<std::size_t>(r) * m_], &binv_[static_cast<std::size_t>(r) * m_] + m_,
              rho.begin());
    // the pivot row rho^T [A -I] over the nonbasic variables
    std::fill(alpha_row.begin(), alpha_row.begin() + n_, 0.0);
    for (int i = 0; i < m_; ++i) {
      const double ri = rho[i];
      if (ri == 0.0) continue;
      const double* row = &a_[static_cast<std::size_t>(i) * n_];
      for (int j = 0; j < n_; ++j) alpha_row[j] += ri * row[j];
    }
    for (int i = 0; i < m_; ++i) alpha_row[n_ + i] = -rho[i];
    auto ratio_of = [&](int j, double relax, bool& ok) -> double {
      ok = false;
      const auto st = status_var_[j];
      if (st == kBasic || lo_[j] == hi_[j]) return kInf;
      const double a = alpha_row[j];
      if (std::fabs(a) <= pivtol) return kInf;
      // moving j must move x_p towards its violated bound
      const bool up_ok = (below ? a < 0.0 : a > 0.0);  // j increasing helps
      const double dj = d_[j];
      if (st == kAtLower) {
        if (!up_ok) return kInf;
        ok = true;
        return std::max(0.0, dj + relax) / std::fabs(a);
      }
      if (st == kAtUpper) {
        if (up_ok) return kInf;
        ok = true;
        return std::max(0.0, -dj + relax) / std::fabs(a);
      }
      ok = true;  // free: either direction, its reduced cost is zero up to the tolerance
      return std::fabs(dj) / std::fabs(a);
    };
    double tmax = kInf;
    bool ok;
    for (int j = 0; j < total; ++j) {
      const double t = ratio_of(j, bland ? 0.0 : dtol, ok);
      if (ok) tmax = std::min(tmax, t);
    }
    if (!std::isfinite(tmax)) {
      ray_ = rho;  // no variable can move x_p back: the row of B^-1 proves infeasibility
      return LPStatus::Infeasible;
    }
    int q = -1;
    double best_alpha = 0.0, t_q = kInf;
    for (int j = 0; j < total; ++j) {
      const double t = ratio_of(j, 0.0, ok);
      if (!ok || t > tmax) continue;
      if (bland) {
        if (q < 0 || t < t_q - 1e-12) {
          q = j;
          t_q = t;
        }
      } else if (std::fabs(alpha_row[j]) > best_alpha) {
        best_alpha = std::fabs(alpha_row[j]);
        q = j;
        t_q = t;
      }
    }
    ++iterations_;
    const double theta_d = d_[q] / alpha_row[q];
    for (int j = 0; j < total; ++j) {
      if (status_var_[j] == kBasic || j == q) continue;
      d_[j] -= theta_d * alpha_row[j];
    }
    column(q, col.data());
    for (int k = 0; k < m_; ++k) {
      const double* row = &binv_[static_cast<std::size_t>(k) * m_];
      double s = 0.0;
      for (int i = 0; i < m_; ++i) s += row[i] * col[i];
      alpha_q[k] = s;
    }
    const double theta_p = delta / alpha_q[r];
    for (int k = 0; k < m_; ++k) x_[head_[k]] -= theta_p * alpha_q[k];
    x_[q] += theta_p;
    pivot(r, q, alpha_q);
    status_var_[p] = below ? kAtLower : kAtUpper;
    x_[p] = below ? lo_[p] : hi_[p];
    d_[p] = -theta_d;
    d_[q] = 0.0;
    // keep the reduced costs dual feasible against rounding: a wrong sign within the
    // tolerance is set to zero
    for (int j = 0; j < total; ++j) {
      const auto st = status_var_[j];
      if (st == kAtLower && d_[j] < 0.0 && d_[j] > -dtol) d_[j] = 0.0;
      else if (st == kAtUpper && d_[j] > 0.0 && d_[j] < dtol) d_[j] = 0.0;
    }
    if (std::fabs(theta_d) * std::fabs(delta) > 1e-12) degenerate = 0;
    else ++degenerate;
  }
}

// -- the solve -------------------------------------------------------------------------------

bool DenseLP::dual_feasible_check() const {
  const double tol = options.dual_tol;
  for (int j = 0; j < n_ + m_; ++j) {
    const auto st = status_var_[j];
    if (st == kBasic || lo_[j] == hi_[j]) continue;
    const double d = d_[j];
    if (st == kAtLower && d < -tol) return false;
    if (st == kAtUpper && d > tol) return false;
    if (st == kAtZero && std::fabs(d) > tol) return false;
  }
  return true;
}

bool DenseLP::inverse_accurate() const {
  double scale = 1.0;
  for (double v : x_) scale = std::max(scale, std::fabs(v));
  for (int i = 0; i < m_; ++i) {
    const double* row = &a_[static_cast<std::size_t>(i) * n_];
    double r = -x_[n_ + i];
    for (int j = 0; j < n_; ++j) r += row[j] * x_[j];
    if (std::fabs(r) > kResidualTol * scale) return false;
  }
  double dscale = 1.0;
  for (double v : c_) dscale = std::max(dscale, std::fabs(v));
  for (double v : y_) dscale = std::max(dscale, std::fabs(v));
  for (int k = 0; k < m_; ++k) {
    const int j = head_[k];
    if (std::fabs(c_[j] - row_times_column(y_.data(), j)) > kResidualTol * dscale) return false;
  }
  return true;
}

LPStatus DenseLP::solve() {
  iterations_ = 0;
  ray_.clear();
  if (!basis_valid_ && !factor()) reset_basis();
  LPStatus st = LPStatus::NotSolved;
  for (int attempt = 0; attempt < kMaxRechecks; ++attempt) {
    if (attempt > 0 && !factor()) {
      reset_basis();
    }
    compute_primal();
    compute_duals(c_);
    ray_.clear();
    if (primal_feasible()) {
      st = primal(false);
    } else if (dual_feasible_or_flip()) {
      st = dual();
    } else {
      st = primal(true);
      if (st == LPStatus::Optimal) st = primal(false);
    }
    if (st == LPStatus::NotSolved) break;
    // the answer on freshly computed values: the basic values from the nonbasic ones (the
    // updates drift, above all after a bound flip), through a fresh B^-1 once the product
    // form has grown
    compute_primal();
    compute_duals(c_);
    if (since_refactor_ > 0 && !inverse_accurate()) {
      if (!factor()) {
        st = LPStatus::NotSolved;
        reset_basis();
        continue;
      }
      compute_primal();
      compute_duals(c_);
    }
    if (st == LPStatus::Optimal) {
      if (primal_feasible() && dual_feasible_check()) break;
    } else if (st == LPStatus::Infeasible) {
      if (!primal_feasible()) break;
    } else {  // unbounded: a primal feasible basis with an unblocked improving column
      if (primal_feasible()) break;
    }
    st = LPStatus::NotSolved;
  }
  status_ = st;
  total_iterations_ += iterations_;
  objective_ = 0.0;
  if (st == LPStatus::Optimal) {
    for (int j = 0; j < n_; ++j) objective_ += c_[j] * x_[j];
  }
  return st;
}

std::vector<double> DenseLP::col_values() const {
  return std::vector<double>(x_.begin(), x_.begin() + n_);
}

std::vector<double> DenseLP::row_duals() const { return y_; }

std::vector<double> DenseLP::col_duals() const {
  std::vector<double> out(n_);
  for (int j = 0; j < n_; ++j) {
    // c_j - y^T a_j for every column (basic ones: zero up to rounding)
    out[j] = c_[j] - row_times_column(y_.data(), j);
  }
  return out;
}

}  // namespace cagegrasp
