// The matrices of a grasp's LPs, built from its stacked arrays: the compiled twin of
// forces.force_lp_matrices + forces.one_copy_lp (eq. 13) and kinematics.kinematic_rows
// (eq. 9), held equal to them by tests/test_grasp_lp_compiled.py.
//
// Built here rather than in numpy because a plan evaluates hundreds of small grasps: numpy
// spends 0.2-0.3 ms per grasp on these few-hundred-entry arrays (a dozen small-array
// operations), which was more than the compiled measure itself on Table 1.
#pragma once

#include <vector>

namespace cagegrasp {

// A grasp's stacked arrays (quality.grasp.Grasp), all row-major.
struct GraspArrays {
  int contacts = 0;     // M
  int dimension = 0;    // d, 2 or 3
  int cone_edges = 0;   // E (2 in 2D)
  int joints = 0;       // L
  const double* p = nullptr;         // (M, d) contact positions, m, COM frame
  const double* n = nullptr;         // (M, d) inward unit normals
  const double* t = nullptr;         // (M, d-1, d) unit tangents
  double friction = 0.0;             // mu
  const double* jacobian = nullptr;  // (M, d, L)
  const double* tau_max = nullptr;   // (L,) N, inf for position-controlled joints
  const double* tau_min = nullptr;   // (L,) N
  const double* known_wrench = nullptr;  // (nw,) N, N m
};

struct GraspLP {
  int nw = 0, nb = 0, nt = 0, r = 0;
  std::vector<double> edges;       // (M, E, d) unit cone edges c_lm
  std::vector<double> a1;          // (nw + nb + nt, 1 + r): one copy of eq. 13
  std::vector<double> row_lo, row_hi;  // (nw + nb + nt,)
  std::vector<double> tangential;  // (nt, r): T^T C
  std::vector<double> tau_max, tau_min;  // (nb,) of the force-limited joints
  std::vector<double> kin_full;    // (M d [+ 4 M in 3D], nw + L): eq. 9's rows
  std::vector<double> kin_lo, kin_hi;  // (nw + L,) column bounds
  int kin_rows = 0;
  double force_scale = 1.0;  // N: max(1, |Q_known|_inf, sum of the finite tau_max)
};

GraspLP build_grasp_lp(const GraspArrays& g);

}  // namespace cagegrasp
