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

std::string key_of(const std::vector<int>& v) {
  return std::string(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(int));
}

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

double max_abs(const std::vector<double>& v) {
  double out = 0.0;
  for (double x : v) out = std::max(out, std::fabs(x));
  return out;
}

// the lam in [0, 1] with t0 + lam (t1 - t0) inside [lo, hi] up to slack; from > to: none
void segment_part(const std::vector<double>& t0, const std::vector<double>& t1,
                  const std::vector<std::int8_t>& codes, double slack, double& from, double& to) {
  from = 0.0;
  to = 1.0;
  for (std::size_t i = 0; i < t0.size(); ++i) {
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
  cuts_ = std::make_unique<WrenchCuts>(d_.known_wrench, d_.tau_max, d_.tau_min, d_.nt,
                                       s_.cut_capacity, cut_tol_);
}

std::unique_ptr<ForceLP> Measure::make(int copies, bool maximize) const {
  // the LP of ForceModel: `copies` independent copies of the one-copy block (the same mode
  // in each, set by set_codes), minimising -zeta of the last copy
  const int nrow1 = d_.nw + d_.nb + d_.nt, ncol1 = 1 + d_.r;
  const int nrow = copies * nrow1, ncol = copies * ncol1;
  std::vector<double> a(static_cast<std::size_t>(nrow) * ncol, 0.0);
  for (int c = 0; c < copies; ++c)
    for (int i = 0; i < nrow1; ++i)
      for (int j = 0; j < ncol1; ++j)
        a[static_cast<std::size_t>(c * nrow1 + i) * ncol + c * ncol1 + j] =
            d_.a1[static_cast<std::size_t>(i) * ncol1 + j];
  std::vector<double> cost(ncol, 0.0), col_lo(ncol, 0.0), col_hi(ncol, kInf), row_lo, row_hi;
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
  return f;
}

ForceLP& Measure::ready(std::unique_ptr<ForceLP>& model, int copies, bool maximize) {
  if (!model) model = make(copies, maximize);
  model->set_direction(direction_);
  return *model;
}

std::vector<std::int8_t> Measure::codes(const std::vector<int>& states) const {
  std::vector<std::int8_t> out(nt_rows_);
  search.codes(states.data(), out.data());
  return out;
}

void Measure::pool_front(const std::vector<int>& states) {
  pool_.insert(pool_.begin(), states);
  if (static_cast<int>(pool_.size()) > s_.pool_size) pool_.resize(s_.pool_size);
}

void Measure::keep_at_rest(const std::vector<double>& t) {
  at_rest_.push_back(t);
  if (static_cast<int>(at_rest_.size()) > s_.at_rest_size)
    at_rest_.erase(at_rest_.begin(), at_rest_.end() - s_.at_rest_size);
}

double Measure::lower_end(const std::vector<int>& states, double cap, bool at_rest,
                          std::vector<double>* rest) {
  ForceLP& low = ready(low_, 1, false);
  low.set_zeta_bounds(0.0, cap, 0);
  low.set_codes(codes(states).data());
  const LPStatus st = low.solve();
  if (st == LPStatus::NotSolved) throw NeedsFallback();
  if (st != LPStatus::Optimal) throw MeasureError("lower end of the winning mode's interval not found");
  const double v = low.value();
  if (rest) rest->clear();
  if (at_rest && rest && v <= s_.lp_feasibility) {
    const auto x = low.lp().col_values();
    rest->assign(nt_rows_, 0.0);
    low.tangential_forces(x.data(), rest->data());
  }
  return v > 0 ? v : 0.0;
}

bool Measure::segment_covers(const SearchOutcome& out) {
  // a holding mode's solution at rest and the winner's optimum span a segment of solutions
  // of the rows that do not depend on the mode; where both modes admit a common point of it
  // their intervals of zeta join (robustness.py's docstring, step 4a)
  if (!std::isfinite(out.value)) return false;
  const std::vector<double> t1(out.forces.begin(), out.forces.begin() + nt_rows_);
  const auto w_codes = codes(out.states);
  int tried = 0;
  const int n = std::min<int>(static_cast<int>(pool_.size()), s_.pool_tries);
  for (int i = 0; i < n; ++i) {
    auto it = rest_of_.find(key_of(pool_[i]));
    if (it == rest_of_.end()) continue;
    const auto& t0 = it->second;
    const double slack = s_.lp_feasibility * std::max({1.0, max_abs(t0), max_abs(t1)});
    double w_from, w_to;
    segment_part(t0, t1, w_codes, slack, w_from, w_to);
    if (w_from <= w_to) {
      double h_from, h_to;
      segment_part(t0, t1, codes(pool_[i]), slack, h_from, h_to);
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
      if (search.mode_cut_bound(probe, cuts, pool_[i].data()) < joined) continue;
      probe.set_zeta_bounds(0.0, cap, 0);
      probe.set_codes(codes(pool_[i]).data());
      const LPStatus st = probe.solve();
      if (st == LPStatus::NotSolved) throw NeedsFallback();
      if (st == LPStatus::Optimal && cuts->keeping) {
        const auto y = probe.lp().row_duals();
        const auto z = probe.lp().col_duals();
        cuts->add(y.data(), z.data() + 1, static_cast<int>(z.size()) - 1);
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
    const auto t0 = at_rest_[at_rest_.size() - 1 - k];
    ForceLP& probe = ready(probe_, 1, true);
    probe.set_zeta_bounds(0.0, cap, 0);
    auto out = search.reach_admitting(probe, cuts, cap, joined, t0.data());
    if (!out.states.empty()) {  // a mode that holds (it admits t0) reaches lo_w
      pool_front(out.states);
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
      pool_front(out.states);
      if (out.has_forces)  // and its forces at rest (the first copy's)
        keep_at_rest(std::vector<double>(out.forces.begin(), out.forces.begin() + nt_rows_));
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
  if (found.has_forces)
    at_rest_.push_back(std::vector<double>(found.forces.begin(), found.forces.begin() + nt_rows_));
  if (result.holds && !at_rest_.empty()) rest_of_[key_of(found.states)] = at_rest_[0];
  result.holds_seconds = seconds_since(t0);
  const auto t1 = std::chrono::steady_clock::now();
  if (result.holds) {
    std::unordered_map<std::string, bool> holding;
    std::vector<std::vector<std::int8_t>> held;  // codes of the modes known to hold
    pool_.push_back(found.states);
    held.push_back(codes(found.states));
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
        result.directions.push_back(DirectionOutcome{value, out.states, value});
        result.stopped = true;
        break;
      }
      const std::string key = key_of(out.states);
      double lo_w = -1.0;  // < 0: not computed
      auto hit = holding.find(key);
      if (hit == holding.end()) {
        const auto c = codes(out.states);
        bool holds_now = false;
        // a force distribution at rest that the mode's friction rows admit
        for (const auto& t : at_rest_) {
          const double slack = s_.lp_feasibility * std::max(1.0, max_abs(t));
          bool ok = true;
          for (int j = 0; j < nt_rows_ && ok; ++j)
            ok = t[j] >= kLower[c[j]] - slack && t[j] <= kUpper[c[j]] + slack;
          if (ok) {
            holds_now = true;
            rest_of_[key] = t;
            break;
          }
        }
        if (!holds_now) {
          // friction rows looser than those of a mode that holds: the same forces at rest
          for (const auto& h : held) {
            bool looser = true;
            for (int j = 0; j < nt_rows_ && looser; ++j)
              looser = kLower[c[j]] <= kLower[h[j]] && kUpper[c[j]] >= kUpper[h[j]];
            if (looser) {
              holds_now = true;
              break;
            }
          }
        }
        if (!holds_now) {
          std::vector<double> rest;
          lo_w = lower_end(out.states, cap, true, &rest);
          holds_now = lo_w <= s_.gap_tol;
          if (!rest.empty()) {
            keep_at_rest(rest);
            rest_of_[key] = rest;
          }
        }
        hit = holding.emplace(key, holds_now).first;
        if (holds_now) held.push_back(c);
      }
      double covered;
      if (hit->second) {
        covered = value;
        search.prefer(out.states.data());
        if (std::find(pool_.begin(), pool_.end(), out.states) == pool_.end())
          pool_front(out.states);
      } else if (out.has_forces && segment_covers(out)) {
        covered = value;
      } else {
        if (lo_w < 0.0) lo_w = lower_end(out.states, cap, false, nullptr);
        covered = sweep(lo_w, value, cap);
      }
      result.directions.push_back(DirectionOutcome{value, out.states, covered});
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
