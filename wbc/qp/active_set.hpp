// A QP's solution on the last solution's active set, verified by the optimality conditions:
// the compiled twin of wbc/qp/active_set.py (its docstring has the math; that module is the
// tested reference, and gives the tolerance and PIVOT_RATIO_MIN to this one).
//
//   min 1/2 x^T H x + g^T x  s.t.  A x = b,  l <= C x <= u,
//
// with the guessed active rows W (side +1: upper bound, -1: lower bound), E = [A; C_W]:
//   (E H^-1 E^T) lambda = -E H^-1 g - d,  x = -H^-1 (g + E^T lambda),
// accepted when every row outside W holds within eps and the multipliers of W have their
// side's sign within eps.
#pragma once

#include <Eigen/Cholesky>
#include <Eigen/Core>

#include <algorithm>
#include <vector>

namespace wbc
{

  class ActiveSetCheck
  {
  public:
    using MatrixXd = Eigen::MatrixXd;
    using VectorXd = Eigen::VectorXd;
    using ConstMatrix = Eigen::Ref<const MatrixXd>;
    using ConstVector = Eigen::Ref<const VectorXd>;

    /// Sizes of the QP, the conditioning guard (PIVOT_RATIO_MIN); forgets the guess.
    void resize(int n, int n_eq, int n_in, double pivot_ratio_min)
    {
      n_ = n;
      n_eq_ = n_eq;
      n_in_ = n_in;
      pivot_ratio_min_ = pivot_ratio_min;
      E_.resize(n_eq + n_in, n);
      d_.resize(n_eq + n_in);
      half_.resize(n, n_eq + n_in + 1);
      x.resize(n);
      y.resize(n_eq);
      z.setZero(n_in);
      cx_.resize(n_in);
      sides_.assign(n_in, 0);
      has_guess_ = false;
    }

    /// Forget the guess (the next check() fails without trying).
    void clear()
    {
      has_guess_ = false;
    }

    bool has_guess() const
    {
      return has_guess_;
    }

    /// The guess from a solution's inequality multipliers (active_sides()).
    void guess(const ConstVector & multipliers, double eps)
    {
      for (int i = 0; i < n_in_; ++i)
        sides_[i] = multipliers[i] > eps ? 1 : (multipliers[i] < -eps ? -1 : 0);
      has_guess_ = true;
    }

    /// solve_on_active_set(): true with (x, y, z) the solution and its multipliers when the
    /// guess is the active set; false otherwise (x, y, z then meaningless).
    bool check(
      const ConstMatrix & H,
      const ConstVector & g,
      const ConstMatrix & A,
      const ConstVector & b,
      const ConstMatrix & C,
      const ConstVector & l,
      const ConstVector & u,
      double eps)
    {
      if (!has_guess_)
        return false;
      rows_.clear();
      for (int i = 0; i < n_in_; ++i)
        if (sides_[i] != 0)
          rows_.push_back(i);
      const int m = n_eq_ + static_cast<int>(rows_.size());
      if (m > n_)
        return false; // more rows than variables: E H^-1 E^T is singular
      E_.topRows(n_eq_) = A;
      d_.head(n_eq_) = b;
      for (size_t k = 0; k < rows_.size(); ++k)
      {
        const int i = rows_[k];
        E_.row(n_eq_ + k) = C.row(i);
        d_[n_eq_ + k] = sides_[i] > 0 ? u[i] : l[i];
      }
      llt_h_.compute(H);
      if (!well_posed(llt_h_))
        return false;
      // L^-1 [E^T, g] with H = L L^T (active_set.py: H^-1 [E^T, g], the same products)
      auto half = half_.leftCols(m + 1);
      half.leftCols(m) = E_.topRows(m).transpose();
      half.col(m) = g;
      llt_h_.matrixL().solveInPlace(half);
      if (m > 0)
      {
        schur_.noalias() = half.leftCols(m).transpose() * half.leftCols(m); // E H^-1 E^T
        llt_k_.compute(schur_);
        if (!well_posed(llt_k_))
          return false;
        lambda_.noalias() = -(half.leftCols(m).transpose() * half.col(m));
        lambda_ -= d_.head(m);
        llt_k_.solveInPlace(lambda_);
        x = half.col(m);
        x.noalias() += half.leftCols(m) * lambda_;
      }
      else
      {
        lambda_.resize(0);
        x = half.col(m);
      }
      llt_h_.matrixU().solveInPlace(x);
      x = -x;
      if (!x.allFinite())
        return false;
      y = lambda_.head(n_eq_);
      z.setZero();
      for (size_t k = 0; k < rows_.size(); ++k)
      {
        const int i = rows_[k];
        z[i] = lambda_[n_eq_ + k];
        if (sides_[i] * z[i] < -eps)
          return false; // a row of W pulls the wrong way: it should leave the set
      }
      cx_.noalias() = C * x;
      for (int i = 0; i < n_in_; ++i)
        if (sides_[i] == 0 && std::max(cx_[i] - u[i], l[i] - cx_[i]) > eps)
          return false; // a row outside W is violated: it should join the set
      return true;
    }

    VectorXd x, y, z;

  private:
    /// PIVOT_RATIO_MIN on the factor's diagonal (active_set._well_posed).
    bool well_posed(const Eigen::LLT<MatrixXd> & llt) const
    {
      if (llt.info() != Eigen::Success)
        return false;
      const auto diagonal = llt.matrixLLT().diagonal().cwiseAbs();
      return diagonal.size() == 0 || diagonal.minCoeff() >= pivot_ratio_min_ * diagonal.maxCoeff();
    }

    int n_ = 0, n_eq_ = 0, n_in_ = 0;
    double pivot_ratio_min_ = 0.0; // resize() gives active_set.PIVOT_RATIO_MIN
    bool has_guess_ = false;
    std::vector<signed char> sides_;
    std::vector<int> rows_;
    MatrixXd E_, half_, schur_;
    VectorXd d_, lambda_, cx_;
    Eigen::LLT<MatrixXd> llt_h_, llt_k_;
  };

} // namespace wbc
