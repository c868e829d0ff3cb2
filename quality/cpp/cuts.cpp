// WrenchCuts (cuts.hpp): the cut store of quality/cuts.py in C++.  Each step names the
// Python statement it mirrors where the order of operations matters for equal results.
#include "cuts.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

namespace cagegrasp {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

bool all_finite(const double* v, std::size_t n) {
  for (std::size_t i = 0; i < n; ++i)
    if (!std::isfinite(v[i])) return false;
  return true;
}

// max(1, max |v_i|): the scale of a dual (the Python code's max(1, max(y), -min(y)))
double dual_scale(const double* v, int n) {
  double s = 1.0;
  for (int i = 0; i < n; ++i) s = std::max(s, std::fabs(v[i]));
  return s;
}

}  // namespace

WrenchCuts::WrenchCuts(std::vector<double> known_wrench, std::vector<double> tau_max,
                       std::vector<double> tau_min, int num_tangential, int capacity,
                       const CutTolerances& tol)
    : nw_(static_cast<int>(known_wrench.size())),
      nb_(static_cast<int>(tau_max.size())),
      nt_(num_tangential),
      capacity_(capacity),
      words_((2 * std::max(num_tangential, 0) + 63) / 64),
      tol_(tol),
      q_(std::move(known_wrench)),
      tau_hi_(std::move(tau_max)),
      tau_lo_(std::move(tau_min)) {
  if (nw_ < 1) throw CutsInputError("WrenchCuts: known_wrench needs at least one value");
  if (tau_lo_.size() != tau_hi_.size())
    throw CutsInputError("WrenchCuts: tau_min must have the length of tau_max (" +
                         std::to_string(nb_) + "), got " + std::to_string(tau_lo_.size()));
  if (nt_ < 0) throw CutsInputError("WrenchCuts: num_tangential must be >= 0");
  // Half the capacity is what a drop keeps and the most taken in at once: below 2 that is
  // no cut at all.
  if (capacity_ < 2) throw CutsInputError("WrenchCuts: capacity must be >= 2");
  if (!all_finite(q_.data(), q_.size()))
    throw CutsInputError("WrenchCuts: known_wrench must be finite");
  // A joint limit may be infinite (the bound then gives no finite B where the dual uses it,
  // as in Python), never NaN.
  for (std::size_t j = 0; j < tau_hi_.size(); ++j)
    if (std::isnan(tau_hi_[j]) || std::isnan(tau_lo_[j]))
      throw CutsInputError("WrenchCuts: tau_max and tau_min must not be NaN");
  if (!(tol_.feasibility >= 0.0 && tol_.rounding >= 0.0 && tol_.min_cosine >= 0.0))
    throw CutsInputError("WrenchCuts: tolerances must be >= 0");
  // the per-cut arrays grow with the cuts taken in (take_in), up to the capacity: a grasp
  // that keeps few cuts does not clear (and allocate) room for 512 of them
  column_.assign(nw_, std::numeric_limits<double>::quiet_NaN());
}

bool WrenchCuts::add(const double* row_dual, const double* col_dual_k, int num_k) {
  const int len = row_length();
  if (!all_finite(row_dual, len) || !all_finite(col_dual_k, std::max(num_k, 0)))
    throw CutsInputError("WrenchCuts.add: the duals must be finite");
  if (num_k > 0) {
    const double scale = dual_scale(row_dual, len);
    const double least = *std::min_element(col_dual_k, col_dual_k + num_k);
    if (least < -tol_.feasibility * scale) return false;
  }
  pending_.insert(pending_.end(), row_dual, row_dual + len);
  // Only the newest half of the capacity is ever taken in at once (take_in): older pending
  // rows are dead, so they are dropped here rather than kept until the next bound.
  const std::size_t half = static_cast<std::size_t>(capacity_ / 2);
  const std::size_t rows = pending_.size() / len;
  if (rows >= 2 * half + 16) pending_.erase(pending_.begin(), pending_.end() - half * len);
  return true;
}

void WrenchCuts::take_in() {
  const int len = row_length();
  const int half = capacity_ / 2;
  int rows = static_cast<int>(pending_.size() / len);
  const double* first = pending_.data();
  if (rows > half) {  // rows[-half:]
    first += static_cast<std::size_t>(rows - half) * len;
    rows = half;
  }
  if (size_ + rows > capacity_) {
    // keep the newest half of the cuts, their ratios with them
    const int drop = size_ - half;
    const auto d = static_cast<std::size_t>(drop);
    std::copy(y_.begin() + d * nw_, y_.begin() + static_cast<std::size_t>(size_) * nw_,
              y_.begin());
    std::copy(need_.begin() + d * words_,
              need_.begin() + static_cast<std::size_t>(size_) * words_, need_.begin());
    std::copy(y_norm_.begin() + drop, y_norm_.begin() + size_, y_norm_.begin());
    std::copy(b_.begin() + drop, b_.begin() + size_, b_.begin());
    std::copy(ratio_.begin() + drop, ratio_.begin() + size_, ratio_.begin());
    rated_ = std::max(0, rated_ - drop);
    size_ = half;
  }
  if (static_cast<int>(b_.size()) < size_ + rows) {  // room for the new cuts (never read
    // beyond size_: every entry is written below or by rate() before it is read)
    const auto n = static_cast<std::size_t>(
        std::min(capacity_, std::max(size_ + rows, 2 * static_cast<int>(b_.size()))));
    y_.resize(n * nw_, 0.0);
    y_norm_.resize(n, 0.0);
    b_.resize(n, 0.0);
    need_.resize(n * words_, 0);
    ratio_.resize(n, kInf);
  }
  for (int r = 0; r < rows; ++r) {
    const double* row = first + static_cast<std::size_t>(r) * len;
    const double* y_eq = row;
    const double* y_tau = row + nw_;
    const double* y_tan = row + nw_ + nb_;
    const int i = size_ + r;
    const double tiny = tol_.rounding * dual_scale(row, len);
    Word* need = need_.data() + static_cast<std::size_t>(i) * words_;
    std::fill(need, need + words_, Word{0});
    for (int j = 0; j < nt_; ++j) {
      const Word bits = (y_tan[j] > tiny ? kNeedLower : 0) | (y_tan[j] < -tiny ? kNeedUpper : 0);
      need[j / 32] |= bits << (2 * (j % 32));
    }
    double* y = y_.data() + static_cast<std::size_t>(i) * nw_;
    double sq = 0.0, yq = 0.0;
    for (int k = 0; k < nw_; ++k) {
      y[k] = y_eq[k];
      sq += y_eq[k] * y_eq[k];
      yq += y_eq[k] * q_[k];
    }
    y_norm_[i] = std::sqrt(sq);
    // -(y_eq @ q) + min(y_tau, 0) @ tau_max + max(y_tau, 0) @ tau_min
    double lo_part = 0.0, hi_part = 0.0;
    for (int k = 0; k < nb_; ++k) {
      lo_part += std::min(y_tau[k], 0.0) * tau_hi_[k];
      hi_part += std::max(y_tau[k], 0.0) * tau_lo_[k];
    }
    b_[i] = -yq + lo_part + hi_part;
  }
  size_ += rows;
  pending_.clear();
}

void WrenchCuts::rate(const double* column) {
  double cc = 0.0;
  for (int k = 0; k < nw_; ++k) cc += column[k] * column[k];
  const double col_norm = std::sqrt(cc);
  for (int i = rated_; i < size_; ++i) {
    const double* y = y_.data() + static_cast<std::size_t>(i) * nw_;
    double ys = 0.0;
    for (int k = 0; k < nw_; ++k) ys += y[k] * column[k];
    // only cuts the direction meets at an angle: near a right angle the ratio divides the
    // LPs' rounding by a vanishing y_eq . s (CUT_MIN_COSINE)
    ratio_[i] = ys < -tol_.min_cosine * y_norm_[i] * col_norm ? b_[i] / ys : kInf;
  }
  rated_ = size_;
}

std::vector<WrenchCuts::Word> WrenchCuts::forbidden(const std::int8_t* codes, int n) {
  // what each code forbids: the complement of the bounds it leaves finite
  static constexpr Word kForbids[4] = {
      0,           // ZERO (= 0): both bounds finite
      kNeedLower,  // PLUS (<= 0): no lower bound
      kNeedUpper,  // MINUS (>= 0): no upper bound
      kNeedLower | kNeedUpper,  // FREE
  };
  std::vector<Word> out((2 * std::max(n, 0) + 63) / 64, 0);
  for (int j = 0; j < n; ++j) {
    if (codes[j] < 0 || codes[j] > 3)
      throw CutsInputError("WrenchCuts.forbidden: codes are 0..3, got " +
                           std::to_string(static_cast<int>(codes[j])));
    out[j / 32] |= kForbids[codes[j]] << (2 * (j % 32));
  }
  return out;
}

double WrenchCuts::bound(const double* column, const Word* forbidden, int words) {
  // A new direction voids every ratio; a NaN entry never equals itself, so a NaN column is
  // rated again each time (as the Python list comparison does).
  for (int k = 0; k < nw_; ++k) {
    if (!(column[k] == column_[k])) {
      std::copy(column, column + nw_, column_.begin());
      rated_ = 0;
      break;
    }
  }
  if (!pending_.empty()) take_in();
  if (rated_ < size_) rate(column_.data());
  const int w = std::min(std::max(words, 0), words_);
  double best = kInf;
  for (int i = 0; i < size_; ++i) {
    const double r = ratio_[i];
    // ratios first (most cuts are +inf or above the best), the signs only then
    if (r < best || std::isnan(r)) {
      const Word* need = need_.data() + static_cast<std::size_t>(i) * words_;
      bool ok = true;
      for (int k = 0; k < w; ++k) {
        if (need[k] & forbidden[k]) {
          ok = false;
          break;
        }
      }
      if (!ok) continue;
      if (std::isnan(r)) return r;  // numpy's minimum propagates NaN
      best = r;
    }
  }
  return best;
}

}  // namespace cagegrasp
