#include "grasp_lp.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace cagegrasp {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kPi = 3.14159265358979323846;

// the sign pairs of a 3D contact's sum rows (kinematics.SUM_SIGNS, in that order)
constexpr int kSumSigns[4][2] = {{1, 1}, {1, -1}, {-1, 1}, {-1, -1}};

}  // namespace

GraspLP build_grasp_lp(const GraspArrays& g) {
  const int m = g.contacts, d = g.dimension, e = g.cone_edges, L = g.joints;
  const int nw = d == 2 ? 3 : 6;
  const int r = m * e;
  GraspLP out;
  out.nw = nw;
  out.r = r;
  out.nt = m * (d - 1);

  // friction pyramid edges (mechanics.friction_edges)
  out.edges.assign(static_cast<std::size_t>(m) * e * d, 0.0);
  for (int l = 0; l < m; ++l) {
    const double* n = g.n + l * d;
    const double* t1 = g.t + l * (d - 1) * d;
    for (int k = 0; k < e; ++k) {
      double* c = &out.edges[(static_cast<std::size_t>(l) * e + k) * d];
      if (d == 2) {
        const double s = g.friction * (k == 0 ? 1.0 : -1.0);
        for (int i = 0; i < 2; ++i) c[i] = n[i] + s * t1[i];
      } else {
        const double ang = 2.0 * kPi * k / e;
        const double ca = std::cos(ang), sa = std::sin(ang);
        const double* t2 = t1 + d;
        for (int i = 0; i < 3; ++i) c[i] = n[i] + g.friction * (ca * t1[i] + sa * t2[i]);
      }
      double norm = 0.0;
      for (int i = 0; i < d; ++i) norm += c[i] * c[i];
      norm = std::sqrt(norm);
      for (int i = 0; i < d; ++i) c[i] /= norm;
    }
  }

  // the force-limited joints
  std::vector<int> bounded;
  for (int j = 0; j < L; ++j) {
    if (std::isfinite(g.tau_max[j])) bounded.push_back(j);
  }
  const int nb = static_cast<int>(bounded.size());
  out.nb = nb;
  const int nt = out.nt;
  const int rows = nw + nb + nt, cols = 1 + r;
  out.a1.assign(static_cast<std::size_t>(rows) * cols, 0.0);
  out.tangential.assign(static_cast<std::size_t>(nt) * r, 0.0);
  auto a = [&](int i, int j) -> double& { return out.a1[static_cast<std::size_t>(i) * cols + j]; };
  for (int i = 0; i < nw; ++i) a(i, 0) = 1.0;
  for (int l = 0; l < m; ++l) {
    const double* p = g.p + l * d;
    for (int k = 0; k < e; ++k) {
      const int col = l * e + k;
      const double* c = &out.edges[static_cast<std::size_t>(col) * d];
      // W C: the wrench about the COM of the unit force c at p (mechanics.wrench_of_forces)
      if (d == 2) {
        a(0, 1 + col) = c[0];
        a(1, 1 + col) = c[1];
        a(2, 1 + col) = p[0] * c[1] - p[1] * c[0];
      } else {
        for (int i = 0; i < 3; ++i) a(i, 1 + col) = c[i];
        a(3, 1 + col) = p[1] * c[2] - p[2] * c[1];
        a(4, 1 + col) = p[2] * c[0] - p[0] * c[2];
        a(5, 1 + col) = p[0] * c[1] - p[1] * c[0];
      }
      // J_j^T C of the force-limited joints
      for (int b = 0; b < nb; ++b) {
        const int j = bounded[b];
        double s = 0.0;
        for (int i = 0; i < d; ++i) s += g.jacobian[(static_cast<std::size_t>(l) * d + i) * L + j] * c[i];
        a(nw + b, 1 + col) = s;
      }
      // T^T C: t_lm . c_lk (only contact l's own block is nonzero)
      for (int q = 0; q < d - 1; ++q) {
        const double* tq = g.t + (l * (d - 1) + q) * d;
        double s = 0.0;
        for (int i = 0; i < d; ++i) s += tq[i] * c[i];
        const int row = l * (d - 1) + q;
        out.tangential[static_cast<std::size_t>(row) * r + col] = s;
        a(nw + nb + row, 1 + col) = s;
      }
    }
  }
  out.row_lo.resize(rows);
  out.row_hi.resize(rows);
  out.tau_max.resize(nb);
  out.tau_min.resize(nb);
  for (int i = 0; i < nw; ++i) out.row_lo[i] = out.row_hi[i] = -g.known_wrench[i];
  for (int b = 0; b < nb; ++b) {
    out.tau_max[b] = g.tau_max[bounded[b]];
    out.tau_min[b] = g.tau_min[bounded[b]];
    out.row_lo[nw + b] = out.tau_min[b];
    out.row_hi[nw + b] = out.tau_max[b];
  }
  for (int i = nw + nb; i < rows; ++i) {
    out.row_lo[i] = -kInf;
    out.row_hi[i] = kInf;
  }

  // eq. 9: per contact n . u then t_m . u, u = G V - J theta_dot
  // (kinematics.relative_velocity_rows), then in 3D the sum rows
  const int kcols = nw + L;
  const int sums = d == 3 ? 4 : 0;
  out.kin_rows = m * d + m * sums;
  out.kin_full.assign(static_cast<std::size_t>(out.kin_rows) * kcols, 0.0);
  auto kin = [&](int i, int j) -> double& {
    return out.kin_full[static_cast<std::size_t>(i) * kcols + j];
  };
  for (int l = 0; l < m; ++l) {
    const double* p = g.p + l * d;
    // G_l (mechanics.point_velocity_matrix): 2D [[1, 0, -py], [0, 1, px]], 3D [I, -[p]x]
    double gm[3][6] = {};
    if (d == 2) {
      gm[0][0] = gm[1][1] = 1.0;
      gm[0][2] = -p[1];
      gm[1][2] = p[0];
    } else {
      gm[0][0] = gm[1][1] = gm[2][2] = 1.0;
      gm[0][4] = p[2];
      gm[0][5] = -p[1];
      gm[1][3] = -p[2];
      gm[1][5] = p[0];
      gm[2][3] = p[1];
      gm[2][4] = -p[0];
    }
    for (int q = 0; q < d; ++q) {
      const double* f = q == 0 ? g.n + l * d : g.t + (l * (d - 1) + q - 1) * d;
      const int row = l * d + q;
      for (int j = 0; j < nw; ++j) {
        double s = 0.0;
        for (int i = 0; i < d; ++i) s += f[i] * gm[i][j];
        kin(row, j) = s;
      }
      for (int j = 0; j < L; ++j) {
        double s = 0.0;
        for (int i = 0; i < d; ++i) s += f[i] * g.jacobian[(static_cast<std::size_t>(l) * d + i) * L + j];
        kin(row, nw + j) = -s;
      }
    }
  }
  for (int l = 0; l < m && sums; ++l) {
    for (int k = 0; k < sums; ++k) {
      const int row = m * d + l * sums + k;
      for (int j = 0; j < kcols; ++j) {
        kin(row, j) = kSumSigns[k][0] * kin(l * d + 1, j) + kSumSigns[k][1] * kin(l * d + 2, j);
      }
    }
  }
  out.kin_lo.assign(kcols, -kInf);
  out.kin_hi.assign(kcols, kInf);
  double scale = 1.0, finite_sum = 0.0;
  for (int i = 0; i < nw; ++i) scale = std::max(scale, std::abs(g.known_wrench[i]));
  for (int j = 0; j < L; ++j) {
    const bool rigid = !std::isfinite(g.tau_max[j]);
    if (!rigid) finite_sum += g.tau_max[j];
    if (rigid || g.tau_min[j] < 0) out.kin_lo[nw + j] = out.kin_hi[nw + j] = 0.0;  // held
  }
  out.force_scale = std::max(scale, finite_sum);
  return out;
}

}  // namespace cagegrasp
