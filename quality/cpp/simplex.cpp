// The dense bounded-variable simplex: see simplex.hpp for the problem, the algorithms and
// the conventions.
#include "simplex.hpp"

#include <algorithm>
#include <new>
#include <cmath>
#include <limits>
#include <string>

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

// Whether a change of a basic column updates B^-1 in place (Sherman-Morrison) rather than
// leaving it to the next factorisation.  Off: the update's rounding (1e-14) moved ties of
// the mode search enough that one rotated grasp of tests/test_invariance.py ran into the
// search's 200,000-LP limit, where a fresh factorisation needs a few hundred LPs.
constexpr bool kRankOneColumnUpdates = false;

}  // namespace

namespace {

// The vectors of a destroyed model, kept for the next model of this thread (DenseLP's
// comment): each goes to the same member of the next model, which by then most often has the
// same size (the same grasp's shape), so that assign() reuses its capacity.
struct Slab {
  std::vector<double> doubles[15];
  std::vector<int> ints[10];
  std::vector<std::int8_t> codes;
};

// Slabs kept per thread: the models of one grasp's measure (four force models and a
// kinematic one) and a few more.
constexpr std::size_t kSlabsKept = 8;

// The largest model whose vectors are kept: at most this many entries of A (m x n), of the
// factorisation's work (2 m^2) and of the n + m vectors each (256 KB per vector, a 3D grasp
// of about 20 contacts); a larger model's allocations cost nothing next to its solves, and
// its slab would hold megabytes as long as the thread lives.
constexpr std::size_t kKeptEntries = std::size_t{1} << 15;

struct Store {
  std::vector<Slab> slabs;
};

// This thread's store, or null once its thread-local objects are being destroyed (a model
// destroyed then frees its vectors itself).
thread_local Store* tl_store = nullptr;
thread_local bool tl_store_gone = false;

struct StoreOwner {
  ~StoreOwner() {
    delete tl_store;
    tl_store = nullptr;
    tl_store_gone = true;
  }
};

Store* store() {
  if (tl_store_gone) return nullptr;
  thread_local StoreOwner owner;  // destroys the store at the thread's end
  if (!tl_store) {
    tl_store = new (std::nothrow) Store();  // called from a destructor: nothing may throw
    if (tl_store) tl_store->slabs.reserve(kSlabsKept);
  }
  return tl_store;
}

// member = the kept vector (its capacity), n copies of value
template <class T>
void fill(std::vector<T>& member, std::vector<T>& kept, std::size_t n, T value) {
  member.swap(kept);
  member.assign(n, value);
}

}  // namespace

DenseLP::DenseLP(int m, int n, const double* a, const double* cost, const double* col_lo,
                 const double* col_hi, const double* row_lo, const double* row_hi)
    : m_(m), n_(n) {
  Slab slab;
  Store* st = store();
  if (st && !st->slabs.empty()) {
    slab = std::move(st->slabs.back());
    st->slabs.pop_back();
  }
  std::vector<double>* dv = slab.doubles;
  std::vector<int>* iv = slab.ints;
  const std::size_t mn = static_cast<std::size_t>(m) * n, mm = static_cast<std::size_t>(m) * m;
  const std::size_t nm = static_cast<std::size_t>(n) + m;
  // (the values the members' constructors gave them before the store; the order of the
  // members here is the destructor's)
  fill(a_, dv[0], mn, 0.0);
  std::copy(a, a + mn, a_.begin());
  fill(at_, dv[1], mn, 0.0);
  fill(c_, dv[2], nm, 0.0);
  fill(lo_, dv[3], nm, 0.0);
  fill(hi_, dv[4], nm, 0.0);
  fill(binv_, dv[5], mm, 0.0);
  fill(x_, dv[6], nm, 0.0);
  fill(y_, dv[7], m, 0.0);
  fill(d_, dv[8], nm, 0.0);
  fill(rhs_, dv[9], m, 0.0);
  fill(ya_, dv[10], n, 0.0);
  fill(fac_, dv[11], 2 * mm, 0.0);
  fill(work_m2_, dv[12], m, 0.0);
  fill(work_m3_, dv[13], m, 0.0);
  fill(work_nm_, dv[14], nm, 0.0);
  fill(head_, iv[0], m, 0);
  fill(pos_, iv[1], nm, -1);
  fill(fac_cols_, iv[2], m, 0);
  fill(fac_where_, iv[3], m, 0);
  fill(fac_rows_, iv[4], m, 0);
  fill(fac_logical_, iv[5], m, 0);
  fill(cand_, iv[6], nm, 0);
  fill(nz_rows_, iv[7], mn, 0);
  fill(nz_count_, iv[8], n, 0);
  fill(nz_, iv[9], static_cast<std::size_t>(std::max(m, n)), 0);
  fill(status_var_, slab.codes, nm, static_cast<std::int8_t>(kAtLower));
  for (int i = 0; i < m; ++i)
    for (int j = 0; j < n; ++j)
      at_[static_cast<std::size_t>(j) * m + i] = a_[static_cast<std::size_t>(i) * n + j];
  for (int j = 0; j < n; ++j) index_column(j);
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

DenseLP::~DenseLP() {
  Store* st = store();
  if (!st || st->slabs.size() >= kSlabsKept || a_.capacity() == 0 ||  // (moved from)
      std::max({a_.capacity(), fac_.capacity(), x_.capacity()}) > kKeptEntries)
    return;
  Slab slab;
  std::vector<double>* dv = slab.doubles;
  std::vector<int>* iv = slab.ints;
  int k = 0;
  for (auto* v : {&a_, &at_, &c_, &lo_, &hi_, &binv_, &x_, &y_, &d_, &rhs_, &ya_, &fac_,
                  &work_m2_, &work_m3_, &work_nm_})
    dv[k++].swap(*v);
  k = 0;
  for (auto* v : {&head_, &pos_, &fac_cols_, &fac_where_, &fac_rows_, &fac_logical_, &cand_,
                  &nz_rows_, &nz_count_, &nz_})
    iv[k++].swap(*v);
  slab.codes.swap(status_var_);
  st->slabs.push_back(std::move(slab));  // within the reserved capacity: no allocation
}

// -- model changes ---------------------------------------------------------------------------

void DenseLP::set_coeff(int row, int col, double value) {
  a_[static_cast<std::size_t>(row) * n_ + col] = value;
  at_[static_cast<std::size_t>(col) * m_ + row] = value;
  index_column(col);
  ++matrix_version_;
  duals_fresh_ = false;
  if (pos_[col] >= 0) basis_valid_ = false;  // a column of B changed
}

void DenseLP::set_column_entries(int col, int count, const int* rows, const double* values) {
  if (count <= 0) return;
  const int m = m_;
  const int p = pos_[col];
  const bool update = p >= 0 && basis_valid_;
  // B' = B + u e_p^T with u the change of the column: w = B^-1 u from the changed rows only
  double* w = work_m2_.data();
  if (update) std::fill(w, w + m, 0.0);
  for (int t = 0; t < count; ++t) {
    const int row = rows[t];
    double& entry = a_[static_cast<std::size_t>(row) * n_ + col];
    const double du = values[t] - entry;
    entry = values[t];
    at_[static_cast<std::size_t>(col) * m + row] = values[t];
    if (update && du != 0.0) {
      for (int i = 0; i < m; ++i) w[i] += binv_[static_cast<std::size_t>(i) * m + row] * du;
    }
  }
  index_column(col);
  // a snapshot taken before holds the old inverse: it must not be restored as it is
  ++matrix_version_;
  duals_fresh_ = false;
  if (p < 0 || !basis_valid_) return;  // a nonbasic column: B is unchanged
  // Sherman-Morrison: B'^-1 = B^-1 - w (e_p^T B^-1) / (1 + w_p), which is the pivot on
  // alpha = B^-1 a'_col = e_p + w at position p.  A small 1 + w_p means B' is (nearly)
  // singular: then B^-1 is left to a fresh factorisation, which will tell.
  w[p] += 1.0;
  if (!kRankOneColumnUpdates) {
    basis_valid_ = false;
    return;
  }
  double wmax = 1.0;
  for (int i = 0; i < m; ++i) wmax = std::max(wmax, std::fabs(w[i]));
  if (!(std::fabs(w[p]) >= 1e-8 * wmax)) {  // also catches NaN
    basis_valid_ = false;
    return;
  }
  update_inverse(p, w);
  ++since_refactor_;  // drifts like a pivot: the same refactorisation count and checks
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

void DenseLP::set_cost(int col, double value) {
  c_[col] = value;
  duals_fresh_ = false;
}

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
  duals_fresh_ = false;
}

std::vector<std::int8_t> DenseLP::basis() const { return status_var_; }

Basis DenseLP::snapshot() const {
  Basis b;
  snapshot_into(b);
  return b;
}

void DenseLP::snapshot_into(Basis& b) const {
  b.status = status_var_;
  b.head = head_;
  if (basis_valid_) {
    b.binv = binv_;
    b.matrix_version = matrix_version_;
    b.since_refactor = since_refactor_;
  } else {
    b.binv.clear();
    b.matrix_version = -1;
    b.since_refactor = 0;
  }
}

bool DenseLP::restore(const Basis& b) {
  const int total = n_ + m_;
  duals_fresh_ = false;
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
  duals_fresh_ = false;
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
    std::copy_n(&at_[static_cast<std::size_t>(j) * m_], m_, out);
  } else {
    std::fill(out, out + m_, 0.0);
    out[j - n_] = -1.0;
  }
}

double DenseLP::row_times_column(const double* y, int j) const {
  if (j >= n_) return -y[j - n_];
  const double* a = &at_[static_cast<std::size_t>(j) * m_];
  double s = 0.0;
  for (int i = 0; i < m_; ++i) s += y[i] * a[i];
  return s;
}

void DenseLP::index_column(int j) {
  const double* a = &at_[static_cast<std::size_t>(j) * m_];
  int* nz = &nz_rows_[static_cast<std::size_t>(j) * m_];
  int count = 0;
  for (int i = 0; i < m_; ++i)
    if (a[i] != 0.0) nz[count++] = i;
  nz_count_[j] = count;
}

CAGEGRASP_VECTORISED
void DenseLP::ftran_column(int j, double* out) const {
  // B^-1 [A -I]_j over the nonzeros of the column only: the columns of these LPs are sparse
  // (a logical one is -e_i).  Skipping a zero term leaves every sum as it was (up to the
  // sign of an exact zero), in the same order.
  const int m = m_;
  if (j >= n_) {
    const int i = j - n_;
    for (int k = 0; k < m; ++k) out[k] = -binv_[static_cast<std::size_t>(k) * m + i];
    return;
  }
  const double* a = &at_[static_cast<std::size_t>(j) * m];
  const int* nz = &nz_rows_[static_cast<std::size_t>(j) * m];
  const int count = nz_count_[j];
  for (int k = 0; k < m; ++k) {
    const double* row = &binv_[static_cast<std::size_t>(k) * m];
    double s = 0.0;
    for (int t = 0; t < count; ++t) s += row[nz[t]] * a[nz[t]];
    out[k] = s;
  }
}

CAGEGRASP_VECTORISED
bool DenseLP::factor() {
  // With the basic columns ordered (structural S, then logicals) and the rows (those whose
  // logical is nonbasic, Rb, then the others, R), B = [[A_RbS, 0], [A_RS, -I]], so
  //     B^-1 = [[P^-1, 0], [A_RS P^-1, -I]],   P = A_RbS (k x k, k = |S|):
  // only P is inverted (Gauss-Jordan with partial pivoting on [P | I]), in O(k^3 + m k^2)
  // rather than O(m^3): the kinematic LPs have tens of rows and at most nw + L structural
  // columns in a basis, and most bases of the force LPs keep many logicals.
  const int m = m_;
  duals_fresh_ = false;  // B^-1 recomputed: the duals are computed again from it
  int* cols = fac_cols_.data();  // S: the structural basic columns
  int* where = fac_where_.data();  // their basis positions
  int* rows = fac_rows_.data();  // Rb
  int* logical = fac_logical_.data();  // per row: basis position of its logical, or -1
  int k = 0;
  for (int i = 0; i < m; ++i) logical[i] = -1;
  for (int p = 0; p < m; ++p) {
    const int j = head_[p];
    if (j < n_) {
      cols[k] = j;
      where[k++] = p;
    } else {
      logical[j - n_] = p;
    }
  }
  int kr = 0;
  for (int i = 0; i < m; ++i)
    if (logical[i] < 0) rows[kr++] = i;
  if (kr != k) {  // (cannot happen with m distinct basic variables)
    basis_valid_ = false;
    return false;
  }
  // [P | I] -> [I | P^-1], row-major k x 2k
  const int w = 2 * k;
  double* b = fac_.data();
  for (int a = 0; a < k; ++a) {
    double* row = b + static_cast<std::size_t>(a) * w;
    for (int c = 0; c < k; ++c) row[c] = at_[static_cast<std::size_t>(cols[c]) * m + rows[a]];
    for (int c = 0; c < k; ++c) row[k + c] = a == c ? 1.0 : 0.0;
  }
  for (int c = 0; c < k; ++c) {
    int piv = c;
    double best = std::fabs(b[static_cast<std::size_t>(c) * w + c]);
    double scale = best;
    for (int a = c + 1; a < k; ++a) {
      const double v = std::fabs(b[static_cast<std::size_t>(a) * w + c]);
      scale = std::max(scale, v);
      if (v > best) {
        best = v;
        piv = a;
      }
    }
    if (best <= kSingularTol * std::max(1.0, scale) || best == 0.0) {
      basis_valid_ = false;
      return false;
    }
    double* pr = b + static_cast<std::size_t>(c) * w;
    if (piv != c) std::swap_ranges(pr, pr + w, b + static_cast<std::size_t>(piv) * w);
    const double inv = 1.0 / pr[c];
    for (int t = c; t < w; ++t) pr[t] *= inv;
    for (int a = 0; a < k; ++a) {
      if (a == c) continue;
      double* ra = b + static_cast<std::size_t>(a) * w;
      const double f = ra[c];
      if (f == 0.0) continue;
      for (int t = c; t < w; ++t) ra[t] -= f * pr[t];
    }
  }
  std::fill(binv_.begin(), binv_.end(), 0.0);
  for (int s = 0; s < k; ++s) {  // the structurals' rows: P^-1 on the Rb columns
    double* out = &binv_[static_cast<std::size_t>(where[s]) * m];
    const double* pinv = b + static_cast<std::size_t>(s) * w + k;
    for (int a = 0; a < k; ++a) out[rows[a]] = pinv[a];
  }
  for (int i = 0; i < m; ++i) {  // the logicals' rows: A_iS P^-1 on Rb, -1 on their own
    const int p = logical[i];
    if (p < 0) continue;
    double* out = &binv_[static_cast<std::size_t>(p) * m];
    for (int s = 0; s < k; ++s) {
      const double f = a_[static_cast<std::size_t>(i) * n_ + cols[s]];
      if (f == 0.0) continue;
      const double* pinv = b + static_cast<std::size_t>(s) * w + k;
      for (int a = 0; a < k; ++a) out[rows[a]] += f * pinv[a];
    }
    out[i] = -1.0;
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

CAGEGRASP_VECTORISED
void DenseLP::compute_primal() {
  // [A -I] x = 0  =>  B x_B = -N x_N
  std::vector<double>& rhs = rhs_;
  std::fill(rhs.begin(), rhs.end(), 0.0);
  for (int j = 0; j < n_; ++j) {
    if (status_var_[j] == kBasic) continue;
    const double v = nonbasic_value(j);
    x_[j] = v;
    if (v == 0.0) continue;
    const double* a = &at_[static_cast<std::size_t>(j) * m_];
    const int* nz = &nz_rows_[static_cast<std::size_t>(j) * m_];
    for (int t = 0; t < nz_count_[j]; ++t) rhs[nz[t]] -= a[nz[t]] * v;
  }
  for (int i = 0; i < m_; ++i) {
    const int j = n_ + i;
    if (status_var_[j] == kBasic) continue;
    const double v = nonbasic_value(j);
    x_[j] = v;
    rhs[i] += v;
  }
  // x_B = B^-1 rhs over the nonzeros of rhs (most nonbasic values are 0 here), in the same
  // order: the same sums up to the sign of an exact zero
  int* nz = nz_.data();
  int count = 0;
  for (int i = 0; i < m_; ++i)
    if (rhs[i] != 0.0) nz[count++] = i;
  for (int k = 0; k < m_; ++k) {
    double s = 0.0;
    const double* row = &binv_[static_cast<std::size_t>(k) * m_];
    for (int t = 0; t < count; ++t) s += row[nz[t]] * rhs[nz[t]];
    x_[head_[k]] = s;
  }
}

CAGEGRASP_VECTORISED
void DenseLP::compute_duals(const std::vector<double>& cost) {
  // y^T = c_B^T B^-1, d_j = c_j - y^T a_j
  duals_fresh_ = &cost == &c_;
  std::fill(y_.begin(), y_.end(), 0.0);
  for (int k = 0; k < m_; ++k) {
    const double cb = cost[head_[k]];
    if (cb == 0.0) continue;
    const double* row = &binv_[static_cast<std::size_t>(k) * m_];
    for (int i = 0; i < m_; ++i) y_[i] += cb * row[i];
  }
  // kept in ya_: inverse_accurate and col_duals read y^T A from it
  ya_version_ = matrix_version_;
  std::vector<double>& ya = ya_;
  std::fill(ya.begin(), ya.end(), 0.0);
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

CAGEGRASP_VECTORISED
void DenseLP::update_inverse(int r, const double* alpha) {
  const int m = m_;
  const double piv = alpha[r];
  double* row_r = &binv_[static_cast<std::size_t>(r) * m];
  for (int c = 0; c < m; ++c) row_r[c] /= piv;
  for (int i = 0; i < m; ++i) {
    if (i == r) continue;
    const double f = alpha[i];
    if (f == 0.0) continue;
    double* row_i = &binv_[static_cast<std::size_t>(i) * m];
    for (int c = 0; c < m; ++c) row_i[c] -= f * row_r[c];
  }
}

void DenseLP::pivot(int r, int q, const double* alpha_q) {
  duals_fresh_ = false;
  update_inverse(r, alpha_q);
  const int p = head_[r];
  pos_[p] = -1;
  head_[r] = q;
  pos_[q] = r;
  status_var_[q] = kBasic;
  ++since_refactor_;
}

double DenseLP::value_scale() const {
  double scale = 1.0;
  for (double v : x_) {
    const double a = std::fabs(v);
    if (a > scale && a < kInf) scale = a;
  }
  return scale;
}

double DenseLP::primal_tolerance() const {
  // relative to the largest value where asked: a force LP's row of terms of 1e7 N (at the cap
  // of zeta) carries rounding of 1e-9 N, which an absolute 1e-9 would call infeasible; the
  // kinematic LPs stay absolute (their rows >= 1 normalise a slip, whatever the witness's size)
  return options.relative_primal_tol ? options.primal_tol * value_scale() : options.primal_tol;
}

bool DenseLP::primal_feasible() const {
  const double tol = primal_tolerance();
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

CAGEGRASP_VECTORISED
LPStatus DenseLP::primal(bool phase1) {
  const int total = n_ + m_;
  const double dtol = options.dual_tol, pivtol = options.pivot_tol;
  std::vector<double>& cost = work_nm_;
  std::vector<double>& alpha = work_m2_;
  std::fill(cost.begin(), cost.end(), 0.0);
  int degenerate = 0;
  for (;;) {
    if (iterations_ >= options.iteration_limit) return LPStatus::NotSolved;
    if (since_refactor_ >= kRefactorEvery) {
      if (!factor()) return LPStatus::NotSolved;
      compute_primal();
    }
    const double ptol = primal_tolerance();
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
      refresh_duals();  // (fresh when only bounds flipped since, or solve() just computed them)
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
    ftran_column(q, alpha.data());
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
    pivot(r, q, alpha.data());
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

CAGEGRASP_VECTORISED
LPStatus DenseLP::dual() {
  const int total = n_ + m_;
  const double dtol = options.dual_tol, pivtol = options.pivot_tol;
  std::vector<double>& rho = work_m3_;
  std::vector<double>& alpha_row = work_nm_;
  std::vector<double>& alpha_q = work_m2_;
  int* cand = cand_.data();
  int degenerate = 0;
  // y_ and d_ are those of compute_duals(c_): the only caller (solve) has just computed
  // them, and the bound flips of dual_feasible_or_flip change neither
  for (;;) {
    if (iterations_ >= options.iteration_limit) return LPStatus::NotSolved;
    if (since_refactor_ >= kRefactorEvery) {
      if (!factor()) return LPStatus::NotSolved;
      compute_primal();
      compute_duals(c_);
    }
    const double ptol = primal_tolerance();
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
    // (by rows of A: a vectorised sweep per nonzero rho_i costs less here than a product
    // per nonbasic column, even over its nonzeros only)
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
    // first pass over every variable; whether j is a candidate does not depend on the
    // relaxation, so the second pass runs over the candidates of the first only (in the
    // same order: the same choice)
    double tmax = kInf;
    bool ok;
    int ncand = 0;
    for (int j = 0; j < total; ++j) {
      const double t = ratio_of(j, bland ? 0.0 : dtol, ok);
      if (!ok) continue;
      tmax = std::min(tmax, t);
      cand[ncand++] = j;
    }
    if (!std::isfinite(tmax)) {
      ray_ = rho;  // no variable can move x_p back: the row of B^-1 proves infeasibility
      return LPStatus::Infeasible;
    }
    int q = -1;
    double best_alpha = 0.0, t_q = kInf;
    for (int c = 0; c < ncand; ++c) {
      const int j = cand[c];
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
    // the reduced costs, kept dual feasible against rounding on the way: a wrong sign within
    // the tolerance is set to zero (the leaving variable's below, once it is nonbasic)
    for (int j = 0; j < total; ++j) {
      const auto st = status_var_[j];
      if (st == kBasic || j == q) continue;
      double dj = d_[j] - theta_d * alpha_row[j];
      if (st == kAtLower && dj < 0.0 && dj > -dtol) dj = 0.0;
      else if (st == kAtUpper && dj > 0.0 && dj < dtol) dj = 0.0;
      d_[j] = dj;
    }
    ftran_column(q, alpha_q.data());
    const double theta_p = delta / alpha_q[r];
    for (int k = 0; k < m_; ++k) x_[head_[k]] -= theta_p * alpha_q[k];
    x_[q] += theta_p;
    pivot(r, q, alpha_q.data());
    status_var_[p] = below ? kAtLower : kAtUpper;
    x_[p] = below ? lo_[p] : hi_[p];
    d_[p] = -theta_d;
    d_[q] = 0.0;
    if (below && d_[p] < 0.0 && d_[p] > -dtol) d_[p] = 0.0;
    else if (!below && d_[p] > 0.0 && d_[p] < dtol) d_[p] = 0.0;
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

CAGEGRASP_VECTORISED
bool DenseLP::inverse_accurate() const {
  double scale = 1.0;
  for (double v : x_) scale = std::max(scale, std::fabs(v));
  // a_i x over the nonzero columns of x only (the same sums, in the same order, up to the
  // sign of an exact zero)
  int* nz = nz_.data();
  int count = 0;
  for (int j = 0; j < n_; ++j)
    if (x_[j] != 0.0) nz[count++] = j;
  for (int i = 0; i < m_; ++i) {
    const double* row = &a_[static_cast<std::size_t>(i) * n_];
    double r = -x_[n_ + i];
    for (int t = 0; t < count; ++t) r += row[nz[t]] * x_[nz[t]];
    if (std::fabs(r) > kResidualTol * scale) return false;
  }
  // c_B = B^T y on the basic columns: y^T a_j is ya_ of the compute_duals(c_) that the
  // only caller (solve) runs just before (the same sums, in the same order, as a product
  // of y with the column), and -y_i for a logical
  double dscale = 1.0;
  for (double v : c_) dscale = std::max(dscale, std::fabs(v));
  for (double v : y_) dscale = std::max(dscale, std::fabs(v));
  for (int k = 0; k < m_; ++k) {
    const int j = head_[k];
    const double ya = (j < n_) ? ya_[j] : -y_[j - n_];
    if (std::fabs(c_[j] - ya) > kResidualTol * dscale) return false;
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
    refresh_duals();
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
    // form has grown (the duals again only if a pivot or a factorisation has made them stale)
    compute_primal();
    refresh_duals();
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
  if (st == LPStatus::NotSolved && fallback_) st = use_fallback();
  status_ = st;
  total_iterations_ += iterations_;
  objective_ = 0.0;
  if (st == LPStatus::Optimal) {
    for (int j = 0; j < n_; ++j) objective_ += c_[j] * x_[j];
  }
  return st;
}

LPStatus DenseLP::use_fallback() {
  LPAnswer answer = fallback_(*this);  // its exceptions pass through
  const std::size_t m = static_cast<std::size_t>(m_), total = static_cast<std::size_t>(n_ + m_);
  auto finite = [](const std::vector<double>& v) {
    return std::all_of(v.begin(), v.end(), [](double t) { return std::isfinite(t); });
  };
  const std::string lp = "an LP of " + std::to_string(m_) + " rows and " + std::to_string(n_) +
                         " columns";
  switch (answer.status) {
    case LPStatus::Optimal:
      if (answer.x.size() != total || answer.row_dual.size() != m)
        throw NeedsFallback("the fallback solver's optimum of " + lp + " has " +
                            std::to_string(answer.x.size()) + " values and " +
                            std::to_string(answer.row_dual.size()) + " row duals (expected " +
                            std::to_string(total) + " and " + std::to_string(m) + ")");
      if (!finite(answer.x) || !finite(answer.row_dual))
        throw NeedsFallback("the fallback solver's optimum of " + lp + " is not finite");
      break;
    case LPStatus::Infeasible:
      if (!answer.ray.empty() && (answer.ray.size() != m || !finite(answer.ray)))
        throw NeedsFallback("the fallback solver's dual ray of " + lp +
                            " is not m finite values");
      break;
    case LPStatus::Unbounded:
      break;
    default:
      throw NeedsFallback("the fallback solver did not settle " + lp + " either");
  }
  ++fallbacks_;
  // the basis the simplex stopped at is not that of the answer: the next solve starts from
  // the slack basis (or from a snapshot the caller restores)
  reset_basis();
  if (answer.status == LPStatus::Infeasible) ray_ = std::move(answer.ray);
  else ray_.clear();
  duals_fresh_ = false;  // y_ is the fallback's
  if (answer.status == LPStatus::Optimal) {
    std::copy(answer.x.begin(), answer.x.end(), x_.begin());
    std::copy(answer.row_dual.begin(), answer.row_dual.end(), y_.begin());
    // y^T A, as compute_duals keeps it for col_duals
    std::fill(ya_.begin(), ya_.end(), 0.0);
    for (int i = 0; i < m_; ++i) {
      const double yi = y_[i];
      if (yi == 0.0) continue;
      const double* row = &a_[static_cast<std::size_t>(i) * n_];
      for (int j = 0; j < n_; ++j) ya_[j] += yi * row[j];
    }
    ya_version_ = matrix_version_;
  }
  return answer.status;
}

std::vector<double> DenseLP::col_values() const {
  return std::vector<double>(x_.begin(), x_.begin() + n_);
}

std::vector<double> DenseLP::row_duals() const { return y_; }

std::vector<double> DenseLP::col_duals() const {
  std::vector<double> out;
  col_duals_into(out);
  return out;
}

void DenseLP::col_duals_into(std::vector<double>& out) const {
  out.resize(n_);
  // c_j - y^T a_j for every column (basic ones: zero up to rounding): y^T A is ya_ unless
  // A changed since the duals were computed
  const bool fresh = ya_version_ == matrix_version_;
  for (int j = 0; j < n_; ++j) out[j] = c_[j] - (fresh ? ya_[j] : row_times_column(y_.data(), j));
}

}  // namespace cagegrasp
