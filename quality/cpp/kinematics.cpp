// The kinematic model's queries: see kinematics.hpp.  Each step follows the Python reference
// in quality/kinematics.py (KinematicModel) closely enough that both give the same answers;
// the method names there are given with each step.
#include "kinematics.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace cagegrasp {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// Row bounds of each code (_ROW_LO / _ROW_HI in kinematics.py).  The conditions are
// homogeneous in x, so a strict sign is asked as ">= 1" (or "<= -1").
constexpr double kRowLo[kNumRowCodes] = {-kInf, 0.0, 0.0, -kInf, 1.0, -kInf};
constexpr double kRowHi[kNumRowCodes] = {kInf, 0.0, kInf, 0.0, kInf, -1.0};

}  // namespace

KinematicLP::KinematicLP(int rows, int cols, const double* full, const double* col_lo,
                         const double* col_hi, int num_contacts, int dimension, int num_sums,
                         const KinematicTolerances& tolerances)
    : rows_(rows),
      cols_(cols),
      contacts_(num_contacts),
      dim_(dimension),
      sums_(num_sums),
      full_(full, full + static_cast<std::size_t>(rows) * cols),
      tol_(tolerances),
      // min 0 subject to the rows, all free until a query bounds them
      lp_(rows, cols, full, std::vector<double>(cols, 0.0).data(), col_lo, col_hi,
          std::vector<double>(rows, -kInf).data(), std::vector<double>(rows, kInf).data()),
      current_(rows, kRowFree),
      cache_keys_(rows) {
  // The layout is checked after the members are built (the DenseLP only needs rows x cols);
  // an inconsistent one is a caller's bug, reported before any query.
  if (dimension != 2 && dimension != 3) throw std::invalid_argument("dimension must be 2 or 3");
  if (num_sums != 0 && !(dimension == 3 && num_sums == kNumSums)) {
    throw std::invalid_argument("num_sums must be 0, or 4 in 3D");
  }
  if (num_contacts < 0 || rows != num_contacts * (dimension + num_sums)) {
    throw std::invalid_argument("rows must be num_contacts * (dimension + num_sums)");
  }
  for (int j = 0; j < cols; ++j) {
    if (col_lo[j] < col_hi[j]) free_cols_.push_back(j);
  }
  lp_.options.primal_tol = tol_.feasibility;
  lp_.options.dual_tol = tol_.feasibility;
  lp_.options.iteration_limit = tol_.iteration_limit;
}

void KinematicLP::expand(const std::int8_t* query, int width, std::int8_t* out) const {
  // _full_codes: the first d columns are the rows n . u, t_m . u; a sum column (3D) names the
  // one sum row of the contact asked to be >= 1, or none.
  const bool with_sums = sums_ > 0 && width == dim_ + 1;
  if (width != dim_ && !with_sums) {
    throw std::invalid_argument("a query must have " + std::to_string(dim_) +
                                (sums_ ? " or " + std::to_string(dim_ + 1) : std::string()) +
                                " columns, got " + std::to_string(width));
  }
  for (int l = 0; l < contacts_; ++l) {
    const std::int8_t* q = query + static_cast<std::size_t>(l) * width;
    for (int k = 0; k < dim_; ++k) out[l * dim_ + k] = q[k];
  }
  std::int8_t* sum_rows = out + contacts_ * dim_;
  std::fill(sum_rows, sum_rows + contacts_ * sums_, kRowFree);
  if (!with_sums) return;
  for (int l = 0; l < contacts_; ++l) {
    const int k = query[static_cast<std::size_t>(l) * width + dim_];
    if (k < 0 || k > sums_) {
      throw std::invalid_argument("a sum-row code must be in 0.." + std::to_string(sums_) +
                                  ", got " + std::to_string(k));
    }
    if (k) sum_rows[l * sums_ + (k - 1)] = kRowGe1;
  }
}

void KinematicLP::check_codes(const std::int8_t* codes) const {
  for (int r = 0; r < rows_; ++r) {
    if (codes[r] < 0 || codes[r] >= kNumRowCodes) {
      throw std::invalid_argument("a row code must be in 0.." + std::to_string(kNumRowCodes - 1) +
                                  ", got " + std::to_string(codes[r]) + " on row " +
                                  std::to_string(r));
    }
  }
}

double KinematicLP::row_lower(std::int8_t code) { return kRowLo[code]; }
double KinematicLP::row_upper(std::int8_t code) { return kRowHi[code]; }

void KinematicLP::row_values(const double* x, double* out) const {
  for (int r = 0; r < rows_; ++r) {
    const double* a = full_.data() + static_cast<std::size_t>(r) * cols_;
    double v = 0.0;
    for (int j = 0; j < cols_; ++j) v += a[j] * x[j];
    out[r] = v;
  }
}

KinematicLP::Status KinematicLP::witness(const std::int8_t* codes, double* x) {
  const int hit = cache_keys_.find(codes);
  if (hit >= 0) {
    if (!cache_feasible_[hit]) return Status::Infeasible;
    const double* known = cache_x_.data() + static_cast<std::size_t>(hit) * cols_;
    std::copy(known, known + cols_, x);
    return Status::Feasible;
  }
  if (std::all_of(codes, codes + rows_, [](std::int8_t c) { return c == kRowFree; })) {
    std::fill(x, x + cols_, 0.0);  // nothing asked: x = 0 meets it
    store(codes, true, x);
    return Status::Feasible;
  }
  if (const Witness* w = earlier_witness(codes)) {
    std::copy(w->x.begin(), w->x.end(), x);
    store(codes, true, x);
    return Status::Feasible;
  }
  if (refuted_by_certificate(codes)) {
    ++refuted;
    store(codes, false, nullptr);
    return Status::Infeasible;
  }
  // only the rows whose code changed get new bounds: the basis stays a warm start
  for (int r = 0; r < rows_; ++r) {
    if (codes[r] != current_[r]) {
      lp_.set_row_bounds(r, kRowLo[codes[r]], kRowHi[codes[r]]);
      current_[r] = codes[r];
    }
  }
  ++lp_count;
  const auto t0 = std::chrono::steady_clock::now();
  const LPStatus status = lp_.solve();
  solve_seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ++solve_runs;
  switch (status) {
    case LPStatus::Optimal: {
      std::copy(lp_.x().begin(), lp_.x().begin() + cols_, x);  // (the columns come first)
      if (max_witnesses > 0) keep_witness(x);
      store(codes, true, x);
      return Status::Feasible;
    }
    case LPStatus::Infeasible:
      if (max_certificates > 0 && lp_.has_dual_ray()) keep_certificate(codes, lp_.dual_ray().data());
      store(codes, false, nullptr);
      return Status::Infeasible;
    case LPStatus::Unbounded:
      // cannot happen with cost 0; read as the Python path does (not optimal: no witness)
      store(codes, false, nullptr);
      return Status::Infeasible;
    case LPStatus::NotSolved:
    default:
      // the caller solves it elsewhere; the next solve here starts from the slack basis, as
      // CompiledModel._fallback does after HiGHS took over
      ++not_solved;
      lp_.reset_basis();
      return Status::NotSolved;
  }
}

void KinematicLP::record_feasible(const std::int8_t* codes, const double* x) {
  if (max_witnesses > 0) keep_witness(x);
  store(codes, true, x);
}

void KinematicLP::record_infeasible(const std::int8_t* codes, const double* ray) {
  if (ray != nullptr && max_certificates > 0) keep_certificate(codes, ray);
  store(codes, false, nullptr);
}

void KinematicLP::store(const std::int8_t* codes, bool feasible, const double* x) {
  bool added = false;
  cache_keys_.intern(codes, &added);
  if (!added) return;  // the first answer stays (as a map's emplace keeps it)
  cache_feasible_.push_back(feasible ? 1 : 0);
  if (feasible) cache_x_.insert(cache_x_.end(), x, x + cols_);
  else cache_x_.resize(cache_x_.size() + cols_, 0.0);
}

// _keep_witness: the witness with, per row, the codes its value meets to the LP's tolerance
// (so a later query is checked by one lookup per row), newest first, at most max_witnesses.
void KinematicLP::keep_witness(const double* x) {
  Witness w;
  w.x.assign(x, x + cols_);
  w.meets.assign(rows_, 0);
  std::vector<double> v(rows_);
  row_values(x, v.data());
  const double slack = tol_.feasibility;
  for (int r = 0; r < rows_; ++r) {
    std::uint8_t bits = 0;
    for (int c = 0; c < kNumRowCodes; ++c) {
      if (v[r] >= kRowLo[c] - slack && v[r] <= kRowHi[c] + slack) bits |= std::uint8_t(1u << c);
    }
    w.meets[r] = bits;
  }
  // as the Python slice [:, :keep]: the older ones beyond max_witnesses - 1 go
  const std::size_t keep = static_cast<std::size_t>(std::max(max_witnesses - 1, 0));
  if (witnesses_.size() > keep) witnesses_.resize(keep);
  witnesses_.insert(witnesses_.begin(), std::move(w));
}

// _earlier_witness: the newest witness meeting every row's code.
const KinematicLP::Witness* KinematicLP::earlier_witness(const std::int8_t* codes) const {
  for (const Witness& w : witnesses_) {
    bool ok = true;
    for (int r = 0; r < rows_ && ok; ++r) ok = (w.meets[r] >> codes[r]) & 1u;
    if (ok) return &w;
  }
  return nullptr;
}

double KinematicLP::bound_of(const std::vector<double>& y, const std::int8_t* codes) {
  // _bound_of: each row's least y_r s_r within its bounds; an infinite one voids the bound
  double bound = 0.0;
  for (std::size_t r = 0; r < y.size(); ++r) {
    const double yr = y[r];
    if (yr > 0.0) {
      const double lo = kRowLo[codes[r]];
      if (std::isinf(lo)) return -kInf;
      bound += yr * lo;
    } else if (yr < 0.0) {
      const double hi = kRowHi[codes[r]];
      if (std::isinf(hi)) return -kInf;
      bound += yr * hi;
    }
  }
  return bound;
}

// _refuted: y . (A x) = 0 for every x, so y . s >= L(y) > 0 over the bounds leaves no x.
bool KinematicLP::refuted_by_certificate(const std::int8_t* codes) const {
  for (const Certificate& c : certificates_) {
    if (bound_of(c.y, codes) > c.margin) return true;
  }
  return false;
}

// _keep_certificate: the ray, its rounding-level entries dropped, kept if it still cancels
// the free columns and refutes the query in one of its signs.
void KinematicLP::keep_certificate(const std::int8_t* codes, const double* ray) {
  std::vector<double> y(ray, ray + rows_);
  double largest = 0.0;
  for (double v : y) largest = std::max(largest, std::fabs(v));
  const double cut = tol_.certificate_rounding * largest;
  double size = 0.0;
  for (double& v : y) {
    if (std::fabs(v) <= cut) v = 0.0;  // on rows with an infinite bound they would void it
    size += std::fabs(v);
  }
  if (size == 0.0 || !std::isfinite(size)) return;
  for (int j : free_cols_) {
    double s = 0.0;
    for (int r = 0; r < rows_; ++r) s += y[r] * full_[static_cast<std::size_t>(r) * cols_ + j];
    // written so that a NaN residual also rejects it, as numpy's max then compare does
    if (!(std::fabs(s) <= tol_.certificate_residual * size)) return;
  }
  const double margin = tol_.certificate_margin * size;
  for (int sign : {1, -1}) {
    if (sign < 0) {
      for (double& v : y) v = -v;
    }
    if (bound_of(y, codes) > margin) {
      const std::size_t keep = static_cast<std::size_t>(std::max(max_certificates - 1, 0));
      if (certificates_.size() > keep) certificates_.resize(keep);
      certificates_.insert(certificates_.begin(), Certificate{std::move(y), margin});
      return;
    }
  }
}

}  // namespace cagegrasp
