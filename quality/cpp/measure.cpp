// The measure of one grasp over its directions: see measure.hpp and quality/robustness.py.
#include "measure.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

namespace cagegrasp {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
const double kLower[4] = {0.0, -kInf, 0.0, -kInf};
const double kUpper[4] = {0.0, 0.0, kInf, kInf};

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

double max_abs(const double* v, int n) {
  double out = 0.0;
  for (int i = 0; i < n; ++i) out = std::max(out, std::fabs(v[i]));
  return out;
}

// the lam in [0, 1] with t0 + lam (t1 - t0) inside [lo, hi] up to slack (n values each);
// from > to: none
void segment_part(const double* t0, const double* t1, int n, const std::int8_t* codes,
                  double slack, double& from, double& to) {
  from = 0.0;
  to = 1.0;
  for (int i = 0; i < n; ++i) {
    const double a = t0[i], d = t1[i] - a;
    const double below = kLower[codes[i]] - slack - a, above = kUpper[codes[i]] + slack - a;
    if (d > 0) {
      from = std::max(from, below / d);
      to = std::min(to, above / d);
    } else if (d < 0) {
      from = std::max(from, above / d);
      to = std::min(to, below / d);
    } else if (below > 0 || above < 0) {
      from = 1.0;
      to = 0.0;
      return;
    }
    if (from > to) return;
  }
}

}  // namespace

Measure::Measure(ForceData data, const CutTolerances& cut_tol, ModeSearch&& s,
                 const MeasureSettings& settings)
    : search(std::move(s)), d_(std::move(data)), cut_tol_(cut_tol), s_(settings) {
  nt_rows_ = d_.nt;
  const int dim = d_.nw == 3 ? 2 : 3;
  m_ = nt_rows_ / (dim - 1);
  modes_ = InternTable<int>(m_);
  cuts_ = std::make_unique<WrenchCuts>(d_.known_wrench, d_.tau_max, d_.tau_min, d_.nt,
                                       s_.cut_capacity, cut_tol_);
}

std::unique_ptr<ForceLP> Measure::make(int copies, bool maximize) const {
  // the LP of ForceModel: `copies` independent copies of the one-copy block (the same mode
  // in each, set by set_codes), minimising -zeta of the last copy
  const int nrow1 = d_.nw + d_.nb + d_.nt, ncol1 = 1 + d_.r;
  const int nrow = copies * nrow1, ncol = copies * ncol1;
  // the model's arrays, copied by ForceLP: built in this thread's scratch (its capacity kept
  // from the models built before; make calls nothing that makes another model)
  thread_local std::vector<double> a, cost, col_lo, col_hi, row_lo, row_hi;
  a.assign(static_cast<std::size_t>(nrow) * ncol, 0.0);
  for (int c = 0; c < copies; ++c)
    for (int i = 0; i < nrow1; ++i)
      for (int j = 0; j < ncol1; ++j)
        a[static_cast<std::size_t>(c * nrow1 + i) * ncol + c * ncol1 + j] =
            d_.a1[static_cast<std::size_t>(i) * ncol1 + j];
  cost.assign(ncol, 0.0);
  col_lo.assign(ncol, 0.0);
  col_hi.assign(ncol, kInf);
  row_lo.clear();
  row_hi.clear();
  cost[(copies - 1) * ncol1] = -1.0;
  for (int c = 0; c < copies; ++c) {
    row_lo.insert(row_lo.end(), d_.row_lo.begin(), d_.row_lo.end());
    row_hi.insert(row_hi.end(), d_.row_hi.begin(), d_.row_hi.end());
  }
  auto f = std::make_unique<ForceLP>(copies, d_.nw, d_.nb, d_.nt, d_.r, a.data(), cost.data(),
                                     col_lo.data(), col_hi.data(), row_lo.data(), row_hi.data(),
                                     d_.scaling.data(), d_.tangential.data());
  f->lp().options.primal_tol = s_.lp_feasibility;
  f->lp().options.dual_tol = s_.lp_feasibility;
  f->lp().options.iteration_limit = static_cast<int>(s_.iteration_limit);
  f->lp().set_fallback(s_.fallback);
  if (!maximize) f->set_sense(false);
  // a large model's scratch is not kept: it would hold megabytes as long as the thread lives
  constexpr std::size_t kKept = std::size_t{1} << 15;  // entries, as the LP's own vectors
  if (a.capacity() > kKept) {
    for (auto* v : {&a, &cost, &col_lo, &col_hi, &row_lo, &row_hi}) std::vector<double>().swap(*v);
  }
  return f;
}

ForceLP& Measure::ready(std::unique_ptr<ForceLP>& model, int copies, bool maximize) {
  if (!model) model = make(copies, maximize);
  model->set_direction(direction_);
  return *model;
}

const std::int8_t* Measure::codes(const int* states, std::vector<std::int8_t>& out) const {
  out.resize(nt_rows_);
  search.codes(states, out.data());
  return out.data();
}

void Measure::pool_front(int mode) {
  pool_.insert(pool_.begin(), mode);
  if (static_cast<int>(pool_.size()) > s_.pool_size) pool_.resize(s_.pool_size);
}

void Measure::keep_at_rest(const double* t) {
  at_rest_.emplace_back(t, t + nt_rows_);
  if (static_cast<int>(at_rest_.size()) > s_.at_rest_size)
    at_rest_.erase(at_rest_.begin(), at_rest_.end() - s_.at_rest_size);
}

void Measure::set_rest(int mode, const std::vector<double>& t) {
  if (rest_of_.size() <= static_cast<std::size_t>(mode)) {
    rest_of_.resize(mode + 1);
    has_rest_.resize(mode + 1, 0);
  }
  rest_of_[mode] = t;
  has_rest_[mode] = 1;
}

const std::vector<double>* Measure::rest_of(int mode) const {
  if (has_rest_.size() <= static_cast<std::size_t>(mode) || !has_rest_[mode]) return nullptr;
  return &rest_of_[mode];
}

double Measure::lower_end(const int* states, double cap, bool at_rest,
                          std::vector<double>* rest) {
  ForceLP& low = ready(low_, 1, false);
  low.set_zeta_bounds(0.0, cap, 0);
  low.set_codes(codes(states, codes_a_));
  const LPStatus st = low.solve();
  if (st == LPStatus::NotSolved) throw NeedsFallback();
  if (st != LPStatus::Optimal) throw MeasureError("lower end of the winning mode's interval not found");
  const double v = low.value();
  if (rest) rest->clear();
  if (at_rest && rest && v <= s_.lp_feasibility) {
    rest->assign(nt_rows_, 0.0);
    low.tangential_forces(low.lp().x().data(), rest->data());  // (the columns come first)
  }
  return v > 0 ? v : 0.0;
}

bool Measure::segment_covers(const SearchOutcome& out) {
  // a holding mode's solution at rest and the winner's optimum span a segment of solutions
  // of the rows that do not depend on the mode; where both modes admit a common point of it
  // their intervals of zeta join (robustness.py's docstring, step 4a)
  if (!std::isfinite(out.value)) return false;
  const int n_t = nt_rows_;
  const double* t1 = out.forces.data();  // (the first copy's)
  const std::int8_t* w_codes = codes(out.states.data(), codes_a_);
  int tried = 0;
  const int n = std::min<int>(static_cast<int>(pool_.size()), s_.pool_tries);
  for (int i = 0; i < n; ++i) {
    const std::vector<double>* rest = rest_of(pool_[i]);
    if (!rest) continue;
    const double* t0 = rest->data();
    const double slack =
        s_.lp_feasibility * std::max({1.0, max_abs(t0, n_t), max_abs(t1, n_t)});
    double w_from, w_to;
    segment_part(t0, t1, n_t, w_codes, slack, w_from, w_to);
    if (w_from <= w_to) {
      double h_from, h_to;
      segment_part(t0, t1, n_t, codes(modes_.key(pool_[i]), codes_b_), slack, h_from, h_to);
      if (std::max(h_from, w_from) <= std::min(h_to, w_to)) {
        auto mode = pool_[i];
        pool_.erase(pool_.begin() + i);
        pool_.insert(pool_.begin(), mode);
        return true;
      }
    }
    if (++tried == s_.segment_tries) break;
  }
  return false;
}

double Measure::sweep(double lo_w, double value, double& cap) {
  // how far from 0 the modes' intervals reach without a gap (robustness.py's docstring,
  // steps 4b-4d)
  const double joined = lo_w - s_.gap_tol * std::max(1.0, std::fabs(lo_w));
  WrenchCuts* cuts = cuts_.get();
  if (!pool_.empty()) {
    ForceLP& probe = ready(probe_, 1, true);
    const int n = std::min<int>(static_cast<int>(pool_.size()), s_.pool_tries);
    for (int i = 0; i < n; ++i) {
      if (search.mode_cut_bound(probe, cuts, modes_.key(pool_[i])) < joined) continue;
      probe.set_zeta_bounds(0.0, cap, 0);
      probe.set_codes(codes(modes_.key(pool_[i]), codes_a_));
      const LPStatus st = probe.solve();
      if (st == LPStatus::NotSolved) throw NeedsFallback();
      if (st == LPStatus::Optimal && cuts->keeping) {
        probe.lp().col_duals_into(col_duals_);
        cuts->add(probe.lp().row_dual_values().data(), col_duals_.data() + 1,
                  static_cast<int>(col_duals_.size()) - 1);
      }
      if (st == LPStatus::Unbounded || (st == LPStatus::Optimal && probe.value() >= joined)) {
        auto mode = pool_[i];
        pool_.erase(pool_.begin() + i);
        pool_.insert(pool_.begin(), mode);
        return value;
      }
    }
  }
  const int tries = std::min<int>(static_cast<int>(at_rest_.size()), s_.admitting_tries);
  for (int k = 0; k < tries; ++k) {  // the newest first
    const std::vector<double>& t0 = at_rest_[at_rest_.size() - 1 - k];
    ForceLP& probe = ready(probe_, 1, true);
    probe.set_zeta_bounds(0.0, cap, 0);
    auto out = search.reach_admitting(probe, cuts, cap, joined, t0.data());
    if (!out.states.empty()) {  // a mode that holds (it admits t0) reaches lo_w
      pool_front(mode_id(out.states));
      return value;
    }
  }
  ForceLP& pair = ready(pair_, 2, true);
  double c = 0.0;
  for (;;) {
    pair.set_zeta_bounds(c, c, 0);
    pair.set_zeta_bounds(0.0, cap, 1);
    auto out = search.maximize(pair, cuts, cap, lo_w);
    const double reach = out.value;
    if (c == 0.0 && !out.states.empty()) {  // a mode that holds: worth trying again
      pool_front(mode_id(out.states));
      if (out.has_forces) keep_at_rest(out.forces.data());  // and its forces at rest (copy 0)
    }
    if (reach >= joined) return value;
    if (reach <= c + s_.gap_tol * std::max(1.0, std::fabs(c))) return c;
    c = reach;
  }
}

MeasureOutcome Measure::run(const double* dirs, int k) {
  const auto t0 = std::chrono::steady_clock::now();
  MeasureOutcome result;
  WrenchCuts* cuts = cuts_.get();
  const int nw = d_.nw;
  direction_ = dirs;
  ForceLP& force = ready(force_, 1, true);
  force.set_zeta_bounds(0.0, 0.0, 0);
  SearchOutcome found = search.find_feasible(force, cuts);
  result.holds = !found.states.empty();
  if (found.has_forces) at_rest_.emplace_back(found.forces.begin(), found.forces.begin() + nt_rows_);
  if (result.holds && !at_rest_.empty()) set_rest(mode_id(found.states), at_rest_[0]);
  result.holds_seconds = seconds_since(t0);
  const auto t1 = std::chrono::steady_clock::now();
  if (result.holds) {
    holding_.clear();  // per mode id: whether it holds, -1 not known yet
    held_.clear();     // codes of the modes known to hold, nt_rows_ each
    pool_.push_back(mode_id(found.states));
    codes(found.states.data(), codes_a_);
    held_.insert(held_.end(), codes_a_.begin(), codes_a_.end());
    result.directions.reserve(k);
    double cap = s_.cap;
    for (int i = 0; i < k; ++i) {
      direction_ = dirs + static_cast<std::size_t>(i) * nw;
      force.set_direction(direction_);
      SearchOutcome out;
      for (;;) {  // _maximize: a finite optimum at the cap is searched again above it
        force.set_zeta_bounds(0.0, cap, 0);
        out = search.maximize(force, cuts, cap, kInf);
        if (out.value == kInf || out.value < cap) break;
        cap *= s_.cap_factor;
      }
      if (out.value == -kInf)
        throw MeasureError("no mode feasible for a direction although the grasp holds");
      const double value = out.value;
      if (value < s_.stop_below) {  // the grasp's min is below it: no gap check, no more
        result.directions.push_back(DirectionOutcome{value, std::move(out.states), value});
        result.stopped = true;
        break;
      }
      const int mode = mode_id(out.states);
      if (holding_.size() <= static_cast<std::size_t>(mode)) holding_.resize(mode + 1, -1);
      double lo_w = -1.0;  // < 0: not computed
      if (holding_[mode] < 0) {
        const std::int8_t* c = codes(out.states.data(), codes_b_);
        bool holds_now = false;
        // a force distribution at rest that the mode's friction rows admit
        for (const auto& t : at_rest_) {
          const double slack = s_.lp_feasibility * std::max(1.0, max_abs(t.data(), nt_rows_));
          bool ok = true;
          for (int j = 0; j < nt_rows_ && ok; ++j)
            ok = t[j] >= kLower[c[j]] - slack && t[j] <= kUpper[c[j]] + slack;
          if (ok) {
            holds_now = true;
            set_rest(mode, t);
            break;
          }
        }
        if (!holds_now) {
          // friction rows looser than those of a mode that holds: the same forces at rest
          for (std::size_t h = 0; h < held_.size(); h += nt_rows_) {
            bool looser = true;
            for (int j = 0; j < nt_rows_ && looser; ++j)
              looser = kLower[c[j]] <= kLower[held_[h + j]] && kUpper[c[j]] >= kUpper[held_[h + j]];
            if (looser) {
              holds_now = true;
              break;
            }
          }
        }
        if (!holds_now) {
          std::vector<double>& rest = rest_;
          lo_w = lower_end(out.states.data(), cap, true, &rest);
          holds_now = lo_w <= s_.gap_tol;
          if (!rest.empty()) {
            keep_at_rest(rest.data());
            set_rest(mode, rest);
          }
        }
        holding_[mode] = holds_now ? 1 : 0;
        if (holds_now) held_.insert(held_.end(), c, c + nt_rows_);
      }
      double covered;
      if (holding_[mode]) {
        covered = value;
        search.prefer(out.states.data());
        if (std::find(pool_.begin(), pool_.end(), mode) == pool_.end()) pool_front(mode);
      } else if (out.has_forces && segment_covers(out)) {
        covered = value;
      } else {
        if (lo_w < 0.0) lo_w = lower_end(out.states.data(), cap, false, nullptr);
        covered = sweep(lo_w, value, cap);
      }
      result.directions.push_back(DirectionOutcome{value, std::move(out.states), covered});
    }
  }
  result.directions_seconds = seconds_since(t1);
  for (auto* model : {force_.get(), low_.get(), probe_.get(), pair_.get()}) {
    if (!model) continue;
    result.lp_force += model->lp_count;
    result.lp_seconds += model->solve_seconds;
    result.lp_fallbacks += model->lp().fallbacks();
  }
  result.lp_seconds += search.kinematic_seconds();
  result.lp_fallbacks += search.kinematic_fallbacks();
  return result;
}

}  // namespace cagegrasp
