// The checked arrays of a grasp (bind_grasp_lp.cpp), shared by the bindings that build a
// grasp's LP from them: grasp_lp, and the measure's entry points (bind_measure.cpp).
#pragma once

#include <pybind11/numpy.h>

#include "grasp_lp.hpp"

namespace cagegrasp {

using GraspArray = pybind11::array_t<double, pybind11::array::c_style | pybind11::array::forcecast>;

// grasp_lp's arguments: quality.grasp.Grasp's stacked arrays (p, n, t, jacobian, tau_max,
// tau_min, known_wrench), its friction and cone edges.
struct GraspArrayArgs {
  const GraspArray& p;
  const GraspArray& n;
  const GraspArray& t;
  double friction;
  int cone_edges;
  const GraspArray& jacobian;
  const GraspArray& tau_max;
  const GraspArray& tau_min;
  const GraspArray& known_wrench;
};

// Checks the shapes (std::invalid_argument "grasp_lp: ..." otherwise) and points into the
// arrays, which must outlive the result.
GraspArrays checked_grasp_arrays(const GraspArrayArgs& a);

}  // namespace cagegrasp
