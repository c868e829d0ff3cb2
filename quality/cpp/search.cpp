// Branch and bound over displacement modes: see search.hpp and quality/search.py.
#include "search.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <functional>
#include <limits>

namespace cagegrasp {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// sign sets of one tangent, as bit masks
constexpr std::uint8_t S_POS = 1, S_NEG = 2, S_ZERO = 4, S_ALL = 7;

// convex row condition implied by a sign set (a relaxation for {+, -}); 0 never asked
std::int8_t mask_row(std::uint8_t mask) {
  switch (mask) {
    case S_POS:
      return kRowGe1;
    case S_NEG:
      return kRowLe1;
    case S_ZERO:
      return kRowZero;
    case S_POS | S_ZERO:
      return kRowGe0;
    case S_NEG | S_ZERO:
      return kRowLe0;
    default:
      return kRowFree;
  }
}

// a sign set as a union of sets with at most one strict sign, whose products are convex
std::vector<std::uint8_t> one_sided_parts(std::uint8_t mask) {
  switch (mask) {
    case 0:
      return {};
    case S_POS | S_NEG:
      return {S_POS, S_NEG};
    case S_ALL:
      return {S_POS | S_ZERO, S_NEG | S_ZERO};
    default:
      return {mask};
  }
}

// force codes as a set (bit per code) and their join (ZERO < PLUS, MINUS < FREE)
constexpr int C_ZERO = 1 << kCodeZero, C_PLUS = 1 << kCodePlus, C_MINUS = 1 << kCodeMinus,
              C_FREE = 1 << kCodeFree;

int mask_code_set(std::uint8_t mask) {
  int out = 0;
  if (mask & S_POS) out |= C_PLUS;
  if (mask & S_NEG) out |= C_MINUS;
  if (mask & S_ZERO) out |= C_FREE;
  return out;
}

std::int8_t join(int codes) {
  if ((codes & C_FREE) || ((codes & C_PLUS) && (codes & C_MINUS))) return kCodeFree;
  if (codes & C_PLUS) return kCodePlus;
  if (codes & C_MINUS) return kCodeMinus;
  return kCodeZero;
}

// whether a product of sign sets holds a nonzero sign vector (a displaced state)
bool slides(const std::uint8_t* masks, int nt) {
  bool any_strict = false;
  for (int m = 0; m < nt; ++m) {
    if (!masks[m]) return false;
    if (masks[m] & (S_POS | S_NEG)) any_strict = true;
  }
  return any_strict;
}

// the sum rows' sign pairs (SUM_SIGNS in kinematics.py)
const int kSumSigns[kNumSums][2] = {{1, 1}, {1, -1}, {-1, 1}, {-1, -1}};

// bounds on a tangential force per force code (quality/modes.py CODE_LOWER / CODE_UPPER)
const double kLower[4] = {0.0, -kInf, 0.0, -kInf};
const double kUpper[4] = {0.0, 0.0, kInf, kInf};

// the index of nt slip signs (each -1, 0, 1) among the 3^nt sign vectors
int state_code(const int* signs, int nt) {
  int code = 0;
  for (int m = 0; m < nt; ++m) code = 3 * code + (signs[m] + 1);
  return code;
}

double now_seconds() {
  using namespace std::chrono;
  return duration<double>(steady_clock::now().time_since_epoch()).count();
}

}  // namespace

ModeSearch::ModeSearch(int num_contacts, int dimension, int kin_rows, int kin_cols,
                       const double* kin_full, const double* kin_col_lo,
                       const double* kin_col_hi, const KinematicTolerances& kin_tol,
                       const SearchSettings& s)
    : settings(s),
      m_(num_contacts),
      d_(dimension),
      nt_(dimension - 1),
      width_(dimension == 3 ? 4 : dimension),
      kin_rows_(kin_rows),
      kin_cols_(kin_cols),
      kin_full_(kin_full, kin_full + static_cast<std::size_t>(kin_rows) * kin_cols),
      kin_lo_(kin_col_lo, kin_col_lo + kin_cols),
      kin_hi_(kin_col_hi, kin_col_hi + kin_cols),
      kin_tol_(kin_tol),
      nodes_(num_contacts * dimension),
      forbid_words_((2 * num_contacts * (dimension - 1) + 63) / 64),
      modes_(num_contacts),
      realise_keys_(static_cast<int>(sizeof(int)) + num_contacts * dimension) {
  // the states of one contact (quality/modes.py contact_states): b = 0, then the sign
  // vectors of product((1, -1, 0), repeat = nt) without the zero one
  // (flat, nt per state; state 0, b = 0, has zero signs and ZERO codes)
  state_signs_.assign(nt_, 0);
  state_codes_.assign(nt_, kCodeZero);
  const int vals[3] = {1, -1, 0};
  const int total = nt_ == 1 ? 3 : 9;
  state_of_signs_.assign(total, -1);
  int signs[2], count = 1;  // nt <= 2
  for (int idx = 0; idx < total; ++idx) {
    int rest = idx;
    for (int m = nt_ - 1; m >= 0; --m) {
      signs[m] = vals[rest % 3];
      rest /= 3;
    }
    if (std::all_of(signs, signs + nt_, [](int v) { return v == 0; })) continue;
    state_of_signs_[state_code(signs, nt_)] = count++;
    for (int m = 0; m < nt_; ++m) {
      state_signs_.push_back(signs[m]);
      state_codes_.push_back(signs[m] > 0 ? kCodePlus : signs[m] < 0 ? kCodeMinus : kCodeFree);
    }
  }
  num_states_ = count;
  // the piece cache by the bits of nt sign sets (3 bits each)
  pieces_cache_.resize(std::size_t{1} << (3 * nt_));
  pieces_known_.assign(pieces_cache_.size(), 0);
  // the scratch buffers at their sizes (they only ever get as large as this)
  const std::size_t per = static_cast<std::size_t>(m_) * nt_;
  cons_.b0_ok.resize(m_);
  cons_.cons.resize(per);
  key_.resize(node_width());
  child_.resize(node_width());
  kept_.resize(node_width());
  parent_.resize(node_width());
  realise_key_.resize(realise_keys_.width());
  size_.resize(m_);
  order_.resize(m_);
  rows_.resize(static_cast<std::size_t>(m_) * width_);
  relaxed_.resize(rows_.size());
  probe_rows_.resize(rows_.size());
  signs_.resize(nt_);
  found_.resize(m_);
  rn_cons_.resize(per);
  pieces_per_.resize(m_);
  leaf_codes_.resize(per);
}

int ModeSearch::state_of(const int* signs) const { return state_of_signs_[state_code(signs, nt_)]; }

int ModeSearch::intern_node(const std::uint8_t* key) {
  bool added = false;
  const int id = nodes_.intern(key, &added);
  if (added) {  // its force codes (and unknown feasibility, no forbidden mask yet)
    const std::size_t per = static_cast<std::size_t>(m_) * nt_;
    node_codes_.resize(node_codes_.size() + per);
    std::int8_t* codes = node_codes_.data() + static_cast<std::size_t>(id) * per;
    for (int l = 0; l < m_; ++l)
      contact_codes(key[l], key + m_ + static_cast<std::size_t>(l) * nt_, codes + l * nt_);
    node_ok_.push_back(-1);
    node_forbid_known_.push_back(0);
  }
  return id;
}

int ModeSearch::full_root() {
  if (full_root_ < 0) {
    std::fill(key_.begin(), key_.begin() + m_, 1);
    std::fill(key_.begin() + m_, key_.end(), S_ALL);
    full_root_ = intern_node(key_.data());
  }
  return full_root_;
}

// -- the kinematic model ---------------------------------------------------------------------

KinematicLP& ModeSearch::kinematic() {
  if (!kin_) {
    kin_ = std::make_unique<KinematicLP>(kin_rows_, kin_cols_, kin_full_.data(), kin_lo_.data(),
                                         kin_hi_.data(), m_, d_, d_ == 3 ? kNumSums : 0,
                                         kin_tol_);
    kin_->set_fallback(fallback_);
  }
  return *kin_;
}

void ModeSearch::set_fallback(LPFallback fallback) {
  fallback_ = std::move(fallback);
  if (kin_) kin_->set_fallback(fallback_);
}

bool ModeSearch::witness(const std::int8_t* rows, std::vector<double>& x) {
  KinematicLP& kin = kinematic();
  full_codes_.resize(kin.num_rows());
  kin.expand(rows, width_, full_codes_.data());
  x.assign(kin.num_cols(), 0.0);
  const auto status = kin.witness(full_codes_.data(), x.data());
  if (status == KinematicLP::Status::NotSolved) throw NeedsFallback();
  return status == KinematicLP::Status::Feasible;
}

bool ModeSearch::mode_feasible(const int* states) {
  // eq. 9 for one mode: b = 0 free; b = 1: n . u = 0 and s (t . u) >= 1 (= 0 where s = 0)
  std::vector<std::int8_t>& rows = probe_rows_;
  std::fill(rows.begin(), rows.end(), kRowFree);
  for (int l = 0; l < m_; ++l) {
    if (states[l] == 0) continue;
    const int* signs = state_signs(states[l]);
    rows[static_cast<std::size_t>(l) * width_] = kRowZero;
    for (int m = 0; m < nt_; ++m)
      rows[static_cast<std::size_t>(l) * width_ + 1 + m] =
          signs[m] > 0 ? kRowGe1 : signs[m] < 0 ? kRowLe1 : kRowZero;
  }
  return witness(rows.data(), probe_x_);
}

void ModeSearch::velocities(const std::vector<double>& x, std::vector<double>& out) {
  KinematicLP& kin = kinematic();
  vel_all_.resize(kin.num_rows());
  kin.row_values(x.data(), vel_all_.data());
  out.assign(vel_all_.begin(), vel_all_.begin() + static_cast<std::size_t>(m_) * d_);
}

// -- domains ---------------------------------------------------------------------------------

void ModeSearch::contact_codes(bool b0, const std::uint8_t* masks, std::int8_t* out) const {
  const bool sl = slides(masks, nt_);
  for (int m = 0; m < nt_; ++m) {
    int codes = sl ? mask_code_set(masks[m]) : 0;
    if (b0) codes |= C_ZERO;
    out[m] = join(codes);
  }
}

bool ModeSearch::node_feasible(int node) {
  if (node_ok_[node] >= 0) return node_ok_[node] != 0;
  // the node's necessary kinematic condition: normal velocity zero where the contact must
  // slide, the slip signs common to all its states
  const std::uint8_t* b0 = node_b0(node);
  const std::uint8_t* masks = node_masks(node);
  std::vector<std::int8_t>& rows = probe_rows_;
  std::fill(rows.begin(), rows.end(), kRowFree);
  for (int l = 0; l < m_; ++l) {
    if (b0[l]) continue;
    rows[static_cast<std::size_t>(l) * width_] = kRowZero;
    for (int m = 0; m < nt_; ++m)
      rows[static_cast<std::size_t>(l) * width_ + 1 + m] =
          mask_row(masks[static_cast<std::size_t>(l) * nt_ + m]);
  }
  const bool ok = witness(rows.data(), probe_x_);
  node_ok_[node] = ok ? 1 : 0;
  return ok;
}

void ModeSearch::codes(const int* states, std::int8_t* out) const {
  for (int l = 0; l < m_; ++l)
    for (int m = 0; m < nt_; ++m) out[l * nt_ + m] = state_codes_[states[l] * nt_ + m];
}

double ModeSearch::with_margin(double bound) const {
  return bound != kInf ? bound + settings.cut_margin * std::max(1.0, std::fabs(bound)) : bound;
}

namespace {

// the forbidden mask of force codes into the slot `id` of a per-id store of masks (words
// each), computed the first time it is asked for
const WrenchCuts::Word* forbidden_of(int id, const std::int8_t* codes, int n, int words,
                                     std::vector<WrenchCuts::Word>& store,
                                     std::vector<std::uint8_t>& known) {
  if (known.size() <= static_cast<std::size_t>(id)) known.resize(id + 1, 0);
  const std::size_t at = static_cast<std::size_t>(id) * words;
  if (!known[id]) {
    if (store.size() < at + words) store.resize(at + words, 0);
    const auto mask = WrenchCuts::forbidden(codes, n);
    std::copy(mask.begin(), mask.end(), store.begin() + at);
    known[id] = 1;
  }
  return store.data() + at;
}

}  // namespace

double ModeSearch::cut_bound(ForceLP& force, WrenchCuts* cuts, int node) {
  if (!cuts || !settings.use_cuts) return kInf;
  cuts->keeping = true;
  const int n = m_ * nt_;
  const WrenchCuts::Word* mask = forbidden_of(node, node_codes(node), n, forbid_words_,
                                              node_forbid_, node_forbid_known_);
  return with_margin(cuts->bound(force.direction_column().data(), mask, forbid_words_));
}

double ModeSearch::mode_cut_bound(ForceLP& force, WrenchCuts* cuts, const int* states) {
  if (!cuts || !settings.use_cuts) return kInf;
  const int mode = intern_mode(states);
  const int n = m_ * nt_;
  codes(states, leaf_codes_.data());
  const WrenchCuts::Word* mask = forbidden_of(mode, leaf_codes_.data(), n, forbid_words_,
                                              mode_forbid_, mode_forbid_known_);
  return with_margin(cuts->bound(force.direction_column().data(), mask, forbid_words_));
}

// -- realisation -----------------------------------------------------------------------------

void ModeSearch::consistent(const std::vector<double>& g, int copies, double eps,
                            Consistent& out) const {
  // per contact: whether b = 0 holds the forces g (copies x M x nt), and per tangent the
  // slip signs whose friction constraint holds them (out: sized M and M x nt)
  const std::size_t per_copy = static_cast<std::size_t>(m_) * nt_;
  for (int l = 0; l < m_; ++l) {
    bool all_free = true;
    for (int m = 0; m < nt_; ++m) {
      bool within = true, nonneg = true, nonpos = true;
      for (int c = 0; c < copies; ++c) {
        const double v = g[c * per_copy + static_cast<std::size_t>(l) * nt_ + m];
        within = within && (-eps <= v && v <= eps);
        nonneg = nonneg && v >= -eps;
        nonpos = nonpos && v <= eps;
      }
      std::uint8_t t;
      if (within) t = S_ALL;
      else if (copies == 1) {
        const double v = g[static_cast<std::size_t>(l) * nt_ + m];
        t = v > 0 ? (S_NEG | S_ZERO) : (S_POS | S_ZERO);
      } else if (nonneg) t = S_NEG | S_ZERO;
      else if (nonpos) t = S_POS | S_ZERO;
      else t = S_ZERO;
      out.cons[static_cast<std::size_t>(l) * nt_ + m] = t;
      all_free = all_free && t == S_ALL;
    }
    out.b0_ok[l] = all_free;
  }
}

const std::vector<ModeSearch::Piece>& ModeSearch::pieces(const std::uint8_t* cons) {
  std::size_t key = 0;  // the sign sets' bits, 3 per tangent
  for (int m = 0; m < nt_; ++m) key |= static_cast<std::size_t>(cons[m]) << (3 * m);
  if (!pieces_known_[key]) {
    pieces_cache_[key] = pieces_of(cons);
    pieces_known_[key] = 1;
  }
  return pieces_cache_[key];
}

std::vector<ModeSearch::Piece> ModeSearch::pieces_of(const std::uint8_t* masks) const {
  // convex pieces of a product of sign sets minus the origin, each as width row codes
  std::vector<Piece> out;
  if (width_ > d_) {  // 3D: closed quadrants, one piece each
    const auto p0 = one_sided_parts(masks[0]);
    const auto p1 = one_sided_parts(masks[1]);
    for (auto c0 : p0) {
      for (auto c1 : p1) {
        if (c0 == S_ZERO && c1 == S_ZERO) continue;
        const std::int8_t r0 = mask_row(c0), r1 = mask_row(c1);
        const bool strict = r0 == kRowGe1 || r0 == kRowLe1 || r1 == kRowGe1 || r1 == kRowLe1;
        std::int8_t sum = 0;
        if (!strict) {
          const int s0 = (c0 & S_NEG) ? -1 : 1, s1 = (c1 & S_NEG) ? -1 : 1;
          for (int k = 0; k < kNumSums; ++k)
            if (kSumSigns[k][0] == s0 && kSumSigns[k][1] == s1) sum = static_cast<std::int8_t>(k + 1);
        }
        out.push_back({kRowZero, r0, r1, sum});
      }
    }
    return out;
  }
  for (int first = 0; first < nt_; ++first) {  // first tangent with a nonzero sign
    bool blocked = false;
    for (int j = 0; j < first; ++j)
      if (!(masks[j] & S_ZERO)) blocked = true;
    if (blocked) break;
    for (std::uint8_t strict : {S_POS, S_NEG}) {
      if (!(masks[first] & strict)) continue;
      // the later tangents: both strict signs where the set is {+, -}, else its row
      std::vector<std::vector<std::int8_t>> rest;
      for (int j = first + 1; j < nt_; ++j) {
        if (masks[j] == (S_POS | S_NEG)) rest.push_back({kRowGe1, kRowLe1});
        else rest.push_back({mask_row(masks[j])});
      }
      Piece head = {kRowZero};
      for (int j = 0; j < first; ++j) head.push_back(kRowZero);
      head.push_back(strict == S_POS ? kRowGe1 : kRowLe1);
      std::function<void(std::size_t, Piece&)> expand = [&](std::size_t k, Piece& cur) {
        if (k == rest.size()) {
          out.push_back(cur);
          return;
        }
        for (auto r : rest[k]) {
          cur.push_back(r);
          expand(k + 1, cur);
          cur.pop_back();
        }
      };
      expand(0, head);
    }
  }
  return out;
}

void ModeSearch::prefer(const int* states) {
  const int mode = intern_mode(states);
  preferred_.erase(std::remove(preferred_.begin(), preferred_.end(), mode), preferred_.end());
  preferred_.insert(preferred_.begin(), mode);
  if (static_cast<int>(preferred_.size()) > settings.preferred) preferred_.resize(settings.preferred);
}

int ModeSearch::preferred_in(int node, const Consistent& c) const {
  // a preferred mode in the node whose friction holds the forces of the pattern
  static const std::uint8_t sign_bit[3] = {S_NEG, S_ZERO, S_POS};  // by sign + 1
  const std::uint8_t* b0 = node_b0(node);
  const std::uint8_t* masks = node_masks(node);
  for (const int mode : preferred_) {
    const int* states = modes_.key(mode);
    bool ok = true;
    for (int l = 0; l < m_ && ok; ++l) {
      if (states[l] == 0) {  // b = 0
        ok = b0[l] && c.b0_ok[l];
        continue;
      }
      const int* signs = state_signs(states[l]);
      for (int m = 0; m < nt_ && ok; ++m) {
        const std::size_t i = static_cast<std::size_t>(l) * nt_ + m;
        ok = (sign_bit[signs[m] + 1] & masks[i] & c.cons[i]) != 0;
      }
    }
    if (ok) return mode;
  }
  return -1;
}

int ModeSearch::realise(int node, const Consistent& c) {
  // cached by (node, c): the first answer stays, as the preferred modes change
  std::uint8_t* k = realise_key_.data();
  std::memcpy(k, &node, sizeof node);
  std::copy(c.b0_ok.begin(), c.b0_ok.end(), k + sizeof node);
  std::copy(c.cons.begin(), c.cons.end(), k + sizeof node + m_);
  const int known = realise_keys_.find(k);
  if (known >= 0) return realise_mode_[known];
  int hit = preferred_in(node, c);
  if (hit < 0) hit = realise_new(node, c);
  realise_keys_.intern(realise_key_.data());  // (realise_new does not use realise_key_)
  realise_mode_.push_back(hit);
  return hit;
}

int ModeSearch::realise_new(int node, const Consistent& c) {
  // the contacts that must slide (b = 0 does not hold the forces, or is not in the node),
  // each with its sign sets in the node that hold the forces, and their convex pieces
  const std::uint8_t* b0 = node_b0(node);
  const std::uint8_t* masks = node_masks(node);
  std::vector<int>& sliding = sliding_;
  sliding.clear();
  for (int l = 0; l < m_; ++l) {
    pieces_per_[l] = nullptr;
    if (b0[l] && c.b0_ok[l]) continue;  // b = 0 holds the forces and costs nothing
    std::uint8_t* cons = &rn_cons_[static_cast<std::size_t>(l) * nt_];
    for (int m = 0; m < nt_; ++m) {
      const std::size_t i = static_cast<std::size_t>(l) * nt_ + m;
      cons[m] = masks[i] & c.cons[i];
    }
    if (!slides(cons, nt_)) return -1;
    pieces_per_[l] = &pieces(cons);
    sliding.push_back(l);
  }
  if (sliding.empty()) {
    std::fill(found_.begin(), found_.end(), 0);
    return intern_mode(found_.data());
  }
  std::vector<std::int8_t>& rows = rows_;
  std::fill(rows.begin(), rows.end(), kRowFree);
  auto set_row = [&](std::vector<std::int8_t>& r, int l, const Piece& piece) {
    std::copy(piece.begin(), piece.end(), r.begin() + static_cast<std::size_t>(l) * width_);
  };
  for (int l : sliding) set_row(rows, l, (*pieces_per_[l])[0]);
  std::vector<double>& x = x_;
  bool found = witness(rows.data(), x);
  bool multi_any = false;
  for (int l : sliding) multi_any = multi_any || pieces_per_[l]->size() > 1;
  if (!found && multi_any) {
    // the contacts of several pieces relaxed to their closed sign sets (one cone each)
    std::vector<std::int8_t>& relaxed = relaxed_;
    relaxed = rows;
    for (int l : sliding) {
      if (pieces_per_[l]->size() <= 1) continue;
      const std::uint8_t* cons = &rn_cons_[static_cast<std::size_t>(l) * nt_];
      std::int8_t* piece = &relaxed[static_cast<std::size_t>(l) * width_];
      std::fill(piece, piece + width_, 0);
      piece[0] = kRowZero;
      for (int m = 0; m < nt_; ++m) piece[1 + m] = mask_row(cons[m]);
    }
    std::vector<double>& xr = xr_;
    if (!witness(relaxed.data(), xr)) return -1;  // no combination of pieces can be met
    std::vector<double>& vel = vel_;
    velocities(xr, vel);
    double big = 1.0;
    for (double v : vel) big = std::max(big, std::fabs(v));
    const double tiny = 1e-7 * big;
    bool realised = true;
    for (int l : sliding) {  // the contacts of several pieces
      if (pieces_per_[l]->size() <= 1) continue;
      const std::uint8_t* cons = &rn_cons_[static_cast<std::size_t>(l) * nt_];
      bool slipping = false;
      for (int m = 0; m < nt_ && realised; ++m) {
        const double v = vel[static_cast<std::size_t>(l) * d_ + 1 + m];
        const std::uint8_t mask = cons[m];
        if (std::fabs(v) <= tiny) {
          if (!(mask & S_ZERO)) realised = false;
        } else if (!(mask & (v > 0 ? S_POS : S_NEG))) {
          realised = false;
        } else {
          slipping = true;
        }
      }
      if (!realised || !slipping) {
        realised = false;
        break;
      }
    }
    if (realised) {
      x = xr;
      rows = relaxed;
      found = true;
    } else {
      // the piece search, depth first over the sliding contacts
      std::fill(rows.begin(), rows.end(), kRowFree);
      std::function<bool(std::size_t)> visit = [&](std::size_t k) -> bool {
        if (k == sliding.size()) return witness(rows.data(), x);
        const int l = sliding[k];
        for (const auto& piece : *pieces_per_[l]) {
          set_row(rows, l, piece);
          if (witness(rows.data(), probe_x_) && visit(k + 1)) return true;
        }
        std::fill(rows.begin() + static_cast<std::size_t>(l) * width_,
                  rows.begin() + static_cast<std::size_t>(l + 1) * width_, kRowFree);
        return false;
      };
      found = visit(0);
    }
  }
  if (!found) return -1;
  if (mode_from_witness(x, rows, sliding) || exact_search(sliding, rn_cons_.data()))
    return intern_mode(found_.data());
  return -1;
}

bool ModeSearch::mode_from_witness(const std::vector<double>& x,
                                   const std::vector<std::int8_t>& rows,
                                   const std::vector<int>& sliding) {
  std::vector<double>& vel = vel_;
  velocities(x, vel);
  double big = 1.0;
  for (double v : vel) big = std::max(big, std::fabs(v));
  const double tiny = 1e-7 * big;
  std::vector<int>& states = found_;
  std::fill(states.begin(), states.end(), 0);
  bool rounded = false;  // a sign taken from a slip below tiny: the mode must be checked
  bool exact = true;
  std::vector<int>& signs = signs_;
  for (int l : sliding) {
    std::fill(signs.begin(), signs.end(), 0);
    bool any = false;
    for (int m = 0; m < nt_; ++m) {
      const std::int8_t code = rows[static_cast<std::size_t>(l) * width_ + 1 + m];
      const double v = vel[static_cast<std::size_t>(l) * d_ + 1 + m];
      if (!(code == kRowGe1 || code == kRowLe1 || code == kRowZero)) exact = false;
      if (code == kRowGe1) signs[m] = 1;
      else if (code == kRowLe1) signs[m] = -1;
      else if (code == kRowZero || std::fabs(v) <= tiny) signs[m] = 0;
      else signs[m] = v > 0 ? 1 : -1;
      any = any || signs[m] != 0;
    }
    if (!any) {
      // every slip below tiny (relative to the witness's largest velocity): the largest
      // component the codes allow gives the sign, and eq. 9 decides below
      int best = -1;
      for (int m = 0; m < nt_; ++m) {
        if (rows[static_cast<std::size_t>(l) * width_ + 1 + m] == kRowZero) continue;
        const double v = std::fabs(vel[static_cast<std::size_t>(l) * d_ + 1 + m]);
        if (best < 0 || v > std::fabs(vel[static_cast<std::size_t>(l) * d_ + 1 + best])) best = m;
      }
      if (best < 0) return false;
      const double v = vel[static_cast<std::size_t>(l) * d_ + 1 + best];
      if (v == 0.0) return false;  // no slip at all: not a realisation of this contact
      signs[best] = v > 0 ? 1 : -1;
      rounded = true;
    }
    states[l] = state_of(signs.data());
  }
  exact = exact && !rounded;
  // with only strict or zero tangent rows the witness LP was the mode's own eq. 9
  if (exact || mode_feasible(states.data())) return true;
  return false;  // rounding of the witness failed: not realised (branch instead)
}

bool ModeSearch::exact_search(const std::vector<int>& sliding, const std::uint8_t* cons_all) {
  // a feasible mode with each sliding contact's signs in its sign sets (exact eq. 9)
  std::vector<int>& states = found_;
  std::fill(states.begin(), states.end(), 0);
  std::vector<std::pair<int, std::vector<int>>> options;
  for (const int l : sliding) {
    const std::uint8_t* cons = cons_all + static_cast<std::size_t>(l) * nt_;
    std::vector<std::vector<int>> allowed(nt_);
    for (int m = 0; m < nt_; ++m) {
      if (cons[m] & S_POS) allowed[m].push_back(1);
      if (cons[m] & S_NEG) allowed[m].push_back(-1);
      if (cons[m] & S_ZERO) allowed[m].push_back(0);
    }
    std::vector<int> choices;
    std::vector<int> sg(nt_);
    std::function<void(int)> product = [&](int m) {
      if (m == nt_) {
        if (std::any_of(sg.begin(), sg.end(), [](int v) { return v != 0; }))
          choices.push_back(state_of(sg.data()));
        return;
      }
      for (int v : allowed[m]) {
        sg[m] = v;
        product(m + 1);
      }
    };
    product(0);
    options.emplace_back(l, std::move(choices));
  }
  std::function<bool(std::size_t)> visit = [&](std::size_t k) -> bool {
    if (k == options.size()) return true;
    const int l = options[k].first;
    for (int st : options[k].second) {
      states[l] = st;
      if (mode_feasible(states.data()) && visit(k + 1)) return true;
    }
    states[l] = 0;
    return false;
  };
  return visit(0);
}

// -- branching -------------------------------------------------------------------------------

void ModeSearch::children(int node, const std::vector<double>& g, int copies,
                          const Consistent& c, std::vector<int>& out) {
  // children of an unrealisable node; each excludes the node's optimal forces g
  out.clear();
  std::vector<double>& size = size_;
  std::fill(size.begin(), size.end(), 0.0);
  const std::size_t per_copy = static_cast<std::size_t>(m_) * nt_;
  for (int cp = 0; cp < copies; ++cp)
    for (int l = 0; l < m_; ++l)
      for (int m = 0; m < nt_; ++m)
        size[l] = std::max(size[l], std::fabs(g[cp * per_copy + static_cast<std::size_t>(l) * nt_ + m]));
  // the contacts by decreasing size, ties in contact order (a stable insertion sort: no
  // buffer, and M is small)
  std::vector<int>& order = order_;
  for (int l = 0; l < m_; ++l) {
    int k = l;
    for (; k > 0 && size[order[k - 1]] < size[l]; --k) order[k] = order[k - 1];
    order[k] = l;
  }
  // the node's key copied out of nodes_ (which the children's keys may move)
  std::copy(nodes_.key(node), nodes_.key(node) + node_width(), parent_.begin());
  const std::uint8_t* node_b0 = parent_.data();
  const std::uint8_t* node_masks = parent_.data() + m_;
  std::copy(parent_.begin(), parent_.end(), kept_.begin());  // b0 (M), then masks (M x nt)
  std::uint8_t* kept_b0 = kept_.data();
  std::uint8_t* kept_masks = kept_.data() + m_;
  // a child: the kept domains, with contact l's replaced by (b0_part, masks_part)
  auto add_child = [&](int l, bool b0_part, const std::uint8_t* masks_part) {
    std::copy(kept_.begin(), kept_.end(), child_.begin());
    child_[l] = b0_part;
    std::copy(masks_part, masks_part + nt_,
              child_.begin() + m_ + static_cast<std::size_t>(l) * nt_);
    out.push_back(intern_node(child_.data()));
  };
  std::uint8_t piece[2], inside[2];  // nt <= 2
  for (int l : order) {
    const bool b0 = node_b0[l];
    const std::uint8_t* masks = &node_masks[static_cast<std::size_t>(l) * nt_];
    const std::uint8_t* cons = &c.cons[static_cast<std::size_t>(l) * nt_];
    const bool zero_force = c.b0_ok[l];
    if (b0 && !zero_force) {
      const std::uint8_t none[2] = {0, 0};
      add_child(l, true, none);
    }
    if (slides(masks, nt_)) {
      for (int m = 0; m < nt_; ++m) {
        const std::uint8_t outside = masks[m] & ~cons[m] & S_ALL;
        for (std::uint8_t sign : {S_POS, S_NEG}) {
          if (!(outside & sign)) continue;
          for (int j = 0; j < m; ++j) piece[j] = masks[j] & cons[j];
          piece[m] = sign;
          for (int j = m + 1; j < nt_; ++j) piece[j] = masks[j];
          if (slides(piece, nt_)) add_child(l, false, piece);
        }
      }
    }
    // later children keep this contact in the part that contains g
    for (int j = 0; j < nt_; ++j) inside[j] = masks[j] & cons[j];
    kept_b0[l] = b0 && zero_force;
    const bool inside_slides = slides(inside, nt_);
    for (int j = 0; j < nt_; ++j)
      kept_masks[static_cast<std::size_t>(l) * nt_ + j] = inside_slides ? inside[j] : 0;
    if (!kept_b0[l] && !inside_slides) break;  // nothing of this contact contains g
  }
}

// -- the search ------------------------------------------------------------------------------

std::optional<ModeSearch::Solved> ModeSearch::solve(ForceLP& force, WrenchCuts* cuts,
                                                    const std::int8_t* codes, double cap,
                                                    const Basis* basis, bool keep_cut) {
  force.set_codes(codes);
  if (basis) force.lp().restore(*basis);
  ++nodes;
  const LPStatus st = force.solve();
  if (st == LPStatus::NotSolved) throw NeedsFallback();
  if (st != LPStatus::Optimal) return std::nullopt;
  if (keep_cut && settings.use_cuts && cuts && cuts->keeping && force.copies() == 1) {
    force.lp().col_duals_into(col_duals_);
    cuts->add(force.lp().row_dual_values().data(), col_duals_.data() + 1,
              static_cast<int>(col_duals_.size()) - 1);
  }
  Solved out;
  out.value = force.value();
  Solution* sol;
  out.sol = solutions_->make(sol);
  force.lp().snapshot_into(sol->basis);
  const std::vector<double>& all = force.lp().x();
  std::vector<double>& x = x_col_;
  x.assign(all.begin(), all.begin() + force.lp().num_cols());
  // the scale of the LP's tolerances (simplex.hpp: relative to the largest value), which
  // the membership tests of these forces must follow: at the cap of zeta the values are
  // 1e7 and more, the LP's rounding 1e-9 of that, and an absolute test would exclude
  // forces that the children's LPs still admit, returning the same forces forever
  out.scale = force.lp().value_scale();
  if (out.value >= cap * (1.0 - settings.upper_bound_rtol)) {
    // at the cap the optimum is a whole face: its least-force point
    if (force.least_force(out.value, least_)) {
      x = least_;
      out.scale = force.lp().value_scale();
    }
  }
  sol->g.resize(static_cast<std::size_t>(force.copies()) * m_ * nt_);
  force.tangential_forces(x.data(), sol->g.data());
  return out;
}

bool ModeSearch::leaf_value(ForceLP& force, WrenchCuts* cuts, const int* states, double cap,
                            double bound, const std::vector<double>& g, double scale,
                            int copies, const Basis* basis, double& value, bool& has_forces,
                            std::vector<double>& forces) {
  std::vector<std::int8_t>& c = leaf_codes_;
  codes(states, c.data());
  const double slack = settings.lp_feasibility * scale;
  if (bound < cap * (1.0 - settings.upper_bound_rtol)) {
    // the node's optimum satisfies the mode's constraints: it is the mode's optimum too
    bool inside = true;
    const std::size_t per_copy = c.size();
    for (int cp = 0; cp < copies && inside; ++cp)
      for (std::size_t i = 0; i < per_copy && inside; ++i) {
        const double v = g[cp * per_copy + i];
        inside = v >= kLower[c[i]] - slack && v <= kUpper[c[i]] + slack;
      }
    if (inside) {
      value = bound > 0 ? bound : 0.0;
      has_forces = true;
      forces = g;
      return true;
    }
  }
  auto out = solve(force, cuts, c.data(), kInf, basis, true);
  if (!out) return false;
  value = out->value > 0 ? out->value : 0.0;  // zeta >= 0: clear -0.0 and rounding negatives
  if (value >= cap * (1.0 - settings.upper_bound_rtol)) {
    const int last = force.copies() - 1;
    const double lower = force.zeta_lower(last);
    force.set_zeta_bounds(lower, kInf, last);
    const LPStatus st = force.solve();
    force.set_zeta_bounds(lower, cap, last);
    if (st == LPStatus::NotSolved) throw NeedsFallback();
    has_forces = false;
    if (st == LPStatus::Unbounded) {
      value = kInf;
      return true;
    }
    if (st == LPStatus::Optimal) {
      value = force.value();
      return true;
    }
    return false;
  }
  has_forces = true;
  forces = out->sol->g;
  return true;
}

void ModeSearch::check_deadline() const {
  if (settings.cancel && settings.cancel->load(std::memory_order_relaxed)) throw DeadlineReached();
  if (settings.deadline > 0.0 && now_seconds() > settings.deadline) throw DeadlineReached();
}

bool ModeSearch::Key::operator>(const Key& o) const {
  if (group != o.group) return group > o.group;
  if (k1 != o.k1) return k1 > o.k1;
  if (neg_bound != o.neg_bound) return neg_bound > o.neg_bound;
  if (needs != o.needs) return needs > o.needs;
  if (k2 != o.k2) return k2 > o.k2;
  return counter > o.counter;
}

SearchOutcome ModeSearch::best_first(ForceLP& force, WrenchCuts* cuts, double cap, double target,
                                     bool first_only, int root, double floor) {
  SearchOutcome best{-kInf, {}, false, {}};
  if (root < 0) root = full_root();
  if (floor > -kInf && cut_bound(force, cuts, root) < floor) return best;
  auto first = solve(force, cuts, node_codes(root), cap, nullptr, true);
  if (!first || first->value < floor) return best;
  const int copies = force.copies();
  long counter = 0;
  auto key = [&](double bound, int needs, int depth) {
    if (bound >= target) return Key{0, depth, -bound, needs, 0, counter++};
    return Key{1, 0, -bound, needs, depth, counter++};
  };
  // the heap (smallest key on top), as std::priority_queue keeps it, in a vector kept
  // between searches
  auto cmp = [](const Entry& a, const Entry& b) { return a.key > b.key; };
  std::vector<Entry>& heap = heap_;
  heap.clear();
  auto push = [&](Entry&& e) {
    heap.push_back(std::move(e));
    std::push_heap(heap.begin(), heap.end(), cmp);
  };
  push(Entry{key(first->value, 0, 0), root, first->value, std::move(first->sol), 0, 0,
             first->scale});

  auto beats = [&](double bound) {
    if (first_only) return best.states.empty();
    if (bound < floor) return false;
    if (best.value >= target) return false;
    if (best.value == -kInf) return true;
    return bound > best.value + settings.upper_bound_rtol * std::max(1.0, std::fabs(best.value));
  };

  const long start_nodes = nodes;
  while (!heap.empty()) {
    check_deadline();
    if (nodes - start_nodes > settings.max_nodes)
      throw SearchGaveUp("mode search gave up after " + std::to_string(settings.max_nodes) +
                         " LPs (a plateau of equal bounds?)");
    std::pop_heap(heap.begin(), heap.end(), cmp);
    Entry e = std::move(heap.back());
    heap.pop_back();
    if (best.value == kInf || !beats(e.bound)) {
      if (first_only) break;
      continue;
    }
    if (e.needs_lp) {
      if (e.needs_lp == 1 && cuts) {
        const double cut = cut_bound(force, cuts, e.node);
        if (cut < e.bound) {
          ++cut_hits;
          if (!beats(cut)) continue;
          push(Entry{key(cut, 1, e.depth), e.node, cut, std::move(e.sol), 2, e.depth, 1.0});
          continue;
        }
      }
      if (!node_feasible(e.node)) continue;
      auto out = solve(force, cuts, node_codes(e.node), cap, e.basis(), true);
      if (out && beats(out->value))
        push(Entry{key(out->value, 0, e.depth), e.node, out->value, std::move(out->sol), 0,
                   e.depth, out->scale});
      continue;
    }
    const std::vector<double>& g = e.sol->g;
    consistent(g, copies, settings.mode_membership * e.scale, cons_);
    const int mode = realise(e.node, cons_);
    if (mode >= 0) {
      leaf_states_.assign(modes_.key(mode), modes_.key(mode) + m_);
      double value;
      bool has_forces;
      leaf_forces_.clear();  // (left empty when the leaf has no forces)
      if (leaf_value(force, cuts, leaf_states_.data(), cap, e.bound, g, e.scale, copies,
                     e.basis(), value, has_forces, leaf_forces_)) {
        if (value > best.value || best.states.empty()) {
          best.value = value;
          best.states = leaf_states_;
          best.has_forces = has_forces;
          best.forces = leaf_forces_;
        }
        continue;
      }
    }
    children(e.node, g, copies, cons_, children_);
    for (const int child : children_)
      push(Entry{key(e.bound, 1, e.depth - 1), child, e.bound, e.sol, 1, e.depth - 1, 1.0});
  }
  heap.clear();  // (a search stopped at its first leaf leaves entries)
  return best;
}

SearchOutcome ModeSearch::maximize(ForceLP& force, WrenchCuts* cuts, double cap, double target) {
  return best_first(force, cuts, cap, target, false, -1, -kInf);
}

SearchOutcome ModeSearch::reach_admitting(ForceLP& force, WrenchCuts* cuts, double cap,
                                          double target, const double* t) {
  // the modes whose friction constraints hold the tangential forces t, as a node
  std::vector<double> g(t, t + static_cast<std::size_t>(m_) * nt_);
  double big = 1.0;
  for (double v : g) big = std::max(big, std::fabs(v));
  consistent(g, 1, settings.lp_feasibility * big, cons_);
  std::copy(cons_.b0_ok.begin(), cons_.b0_ok.end(), key_.begin());
  std::copy(cons_.cons.begin(), cons_.cons.end(), key_.begin() + m_);
  return best_first(force, cuts, cap, target, false, intern_node(key_.data()), target);
}

SearchOutcome ModeSearch::find_feasible(ForceLP& force, WrenchCuts* cuts) {
  return best_first(force, cuts, kInf, kInf, true, -1, -kInf);
}

}  // namespace cagegrasp
