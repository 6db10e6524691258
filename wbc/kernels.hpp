// Helpers shared by the compiled kernels of wbc (see wbc/kernels.cpp and wbc/kernels.py).
#pragma once

#include <Eigen/Core>

namespace wbc
{
  /// Pinocchio's library (libpinocchio_default) holds most algorithms explicitly instantiated
  /// for Eigen::Ref<const VectorXd> arguments (a few, e.g. integrate, for VectorXd): passing
  /// exactly that type links to them instead of instantiating them again, for every joint
  /// type, in the calling translation unit (which tripled the kernels' compile time).
  inline Eigen::Ref<const Eigen::VectorXd> cref(const Eigen::VectorXd & x)
  {
    return Eigen::Ref<const Eigen::VectorXd>(x);
  }
} // namespace wbc
