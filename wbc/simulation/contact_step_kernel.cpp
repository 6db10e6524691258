// Compiled control period of wbc.Simulator: substeps, torques, contact step, integration.
//
// One call of ContactStepKernel::advance does what Simulator._advance does in Python for one
// control period dt = substeps * h, with the same physics and the same order of operations:
//
//   for each substep:
//     tau = S^T u + tau_elastic(q, v)            (tau_elastic = -k (q - q_rest) - d qdot)
//     v+  = contact step (none: ABA; rigid: constraintDynamics; frictional: ADMM NCP)
//     q+  = integrate(q, h v+)
//     stop if q+ is not finite or |v+| > max_velocity
//   wrenches = average over the substeps of the contact wrenches (LOCAL_WORLD_ALIGNED,
//              [force; torque] at each contact frame origin, zero rows for inactive contacts)
//
// The Python classes of wbc/simulation/contact_models.py stay the reference implementation;
// this file mirrors them step by step (see the comments naming the Python statements). Two
// frictional quantities are computed differently, equal to round-off: the constraint Jacobian
// (from the foot joints' WORLD Jacobians instead of the point-contact models' calc) and the
// Delassus matrix (dense, from the M = U D U^T factors, instead of the constraint Cholesky
// decomposition), given to ADMM as a DelassusOperatorDense.
// External pushes are not handled here: the simulator runs those periods in Python.
//
// Exposed by wbc_expose_contact_step() (no BOOST_PYTHON_MODULE here: the module file calls it).

#include <pinocchio/algorithm/aba.hpp>
#include <pinocchio/algorithm/cholesky.hpp>
#include <pinocchio/algorithm/constrained-dynamics.hpp>
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/delassus-operator.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/joint-configuration.hpp>
#include <pinocchio/algorithm/proximal.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/algorithm/solvers/admm-solver.hpp>
#include <pinocchio/constraints.hpp>
#include <pinocchio/multibody.hpp>

#include "../kernels.hpp"

#include <boost/python.hpp>
#include <eigenpy/eigenpy.hpp>

#include <array>
#include <chrono>
#include <cmath>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

namespace wbc
{
  namespace bp = boost::python;

  using pinocchio::Data;
  using pinocchio::Model;
  using pinocchio::SE3;
  using VectorXd = Eigen::VectorXd;
  using MatrixXd = Eigen::MatrixXd;
  using Vector3d = Eigen::Vector3d;
  using Matrix3d = Eigen::Matrix3d;
  using RefVectorXd = Eigen::Ref<Eigen::VectorXd>;
  using ConstRefVectorXd = const Eigen::Ref<const Eigen::VectorXd> &;


  using ConstraintModel = pinocchio::ConstraintModel;
  using ConstraintData = pinocchio::ConstraintData;
  using ConstraintModelVector = std::vector<ConstraintModel>;
  using ConstraintDataVector = std::vector<ConstraintData>;
  using PointContactConstraintModel = pinocchio::PointContactConstraintModel;
  using RigidConstraintModel = pinocchio::RigidConstraintModel;
  using RigidConstraintData = pinocchio::RigidConstraintData;
  using RigidConstraintModelVector = std::vector<RigidConstraintModel>;
  using RigidConstraintDataVector = std::vector<RigidConstraintData>;
  using DelassusDense = pinocchio::DelassusOperatorDenseTpl<double, 0>;
  using Matrix6x = Eigen::Matrix<double, 6, Eigen::Dynamic>;
  using ADMMSolver = pinocchio::ADMMConstraintSolverTpl<double, 0>;
  using ADMMSettings = pinocchio::ADMMSolverSettingsTpl<double>;
  using ADMMResult = pinocchio::ADMMSolverResultTpl<double, 0>;

  /// One sole of the frictional model: its 4 corners in the parent-joint frame.
  struct Sole
  {
    int row;                // row of the declared contact in the wrench array
    int joint;              // parent joint of the sole frame
    Eigen::Matrix<double, 3, 4> corners; // corner positions, parent-joint frame [m]
    Eigen::Matrix<double, 3, 4> levers;  // corner - sole origin, parent-joint frame [m]
    double friction;
  };

  /// One rigid weld: a 6-D constraint between a sole frame and a world placement.
  struct Weld
  {
    int row;
  };

  std::vector<int> to_int_vector(const bp::object & seq)
  {
    std::vector<int> out;
    const long n = bp::len(seq);
    out.reserve(static_cast<std::size_t>(n));
    for (long i = 0; i < n; ++i)
      out.push_back(bp::extract<int>(seq[i]));
    return out;
  }

  class ContactStepKernel
  {
  public:
    enum Kind
    {
      NONE = 0,
      RIGID = 1,
      FRICTIONAL = 2
    };

    /// \param model        Dynamics model (armature already holds the implicit spring terms).
    /// \param kind         "none", "rigid" or "frictional".
    /// \param h            Physics step [s].
    /// \param substeps     Physics steps per control period.
    /// \param max_velocity |v_i| above this counts as a blow-up.
    /// \param n_declared   Number of declared contacts (rows of the wrench array).
    ContactStepKernel(
      const Model & model,
      const std::string & kind,
      double h,
      int substeps,
      double max_velocity,
      int n_declared)
    : model_(model)
    , data_(model)
    , h_(h)
    , substeps_(substeps)
    , max_velocity_(max_velocity)
    , n_declared_(n_declared)
    , finalized_(false)
    , iterations_(0)
    , converged_(true)
    , kp_(0.0)
    , kd_(0.0)
    , regularization_(0.0)
    , penetration_correction_(0.0)
    , n_(0)
    {
      if (kind == "none")
        kind_ = NONE;
      else if (kind == "rigid")
        kind_ = RIGID;
      else if (kind == "frictional")
        kind_ = FRICTIONAL;
      else
        throw std::invalid_argument("kind must be 'none', 'rigid' or 'frictional', not " + kind);
      if (!(h > 0.0) || substeps < 1 || !(max_velocity > 0.0) || n_declared < 0)
        throw std::invalid_argument("h, substeps and max_velocity must be > 0");
      const Eigen::Index nv = model.nv;
      tau_ = VectorXd::Zero(nv);
      v_next_ = VectorXd::Zero(nv);
      q_next_ = VectorXd::Zero(model.nq);
      q_cur_ = VectorXd::Zero(model.nq);
      v_cur_ = VectorXd::Zero(nv);
      tmp_ = VectorXd::Zero(nv);
      wrench_ = VectorXd::Zero(6 * n_declared);
      wrench_sum_ = VectorXd::Zero(6 * n_declared);
    }

    // ------------------------------------------------------------------ configuration
    void set_actuation(const bp::object & actuated_v)
    {
      actuated_v_ = to_int_vector(actuated_v);
      for (int i : actuated_v_)
        check_v_index(i);
    }

    void set_elastic(
      const bp::object & elastic_q,
      const bp::object & elastic_v,
      const VectorXd & stiffness,
      const VectorXd & damping,
      const VectorXd & rest)
    {
      elastic_q_ = to_int_vector(elastic_q);
      elastic_v_ = to_int_vector(elastic_v);
      const std::size_t n = elastic_q_.size();
      if (
        elastic_v_.size() != n || static_cast<std::size_t>(stiffness.size()) != n
        || static_cast<std::size_t>(damping.size()) != n
        || static_cast<std::size_t>(rest.size()) != n)
        throw std::invalid_argument("elastic index and parameter vectors differ in length");
      for (int i : elastic_v_)
        check_v_index(i);
      for (int i : elastic_q_)
        if (i < 0 || i >= model_.nq)
          throw std::out_of_range("elastic q index out of range");
      stiffness_ = stiffness;
      damping_ = damping;
      rest_ = rest;
    }

    /// Rigid model: weld the frame (parent joint, placement in it) of declared contact `row`.
    void add_weld(int row, int joint, const SE3 & placement)
    {
      require_kind(RIGID, "add_weld");
      check_row(row);
      check_joint(joint);
      RigidConstraintModel cm(
        pinocchio::CONTACT_6D, model_, static_cast<pinocchio::JointIndex>(joint), placement, 0,
        SE3::Identity(), pinocchio::LOCAL_WORLD_ALIGNED);
      welds_.push_back(Weld{row});
      rigid_models_.push_back(cm);
    }

    /// Rigid model: world placement that weld k is held to.
    void set_weld_target(int k, const SE3 & target)
    {
      if (k < 0 || k >= static_cast<int>(rigid_models_.size()))
        throw std::out_of_range("weld index out of range");
      rigid_models_[static_cast<std::size_t>(k)].joint2_placement = target;
    }

    /// Frictional model: a sole of declared contact `row` with corners (4, 3) in the parent
    /// joint frame, the sole origin (3,) in that frame, and Coulomb friction `friction`.
    void add_sole(
      int row, int joint, const MatrixXd & corners, const Vector3d & origin, double friction)
    {
      require_kind(FRICTIONAL, "add_sole");
      check_row(row);
      check_joint(joint);
      if (corners.rows() != 4 || corners.cols() != 3)
        throw std::invalid_argument("corners must have shape (4, 3)");
      if (!(friction >= 0.0))
        throw std::invalid_argument("friction must be >= 0");
      Sole sole;
      sole.row = row;
      sole.joint = joint;
      sole.corners = corners.transpose();
      sole.levers = sole.corners.colwise() - origin;
      sole.friction = friction;
      soles_.push_back(sole);
      for (int c = 0; c < 4; ++c)
      {
        SE3 placement(Matrix3d::Identity(), sole.corners.col(c));
        PointContactConstraintModel pc(
          model_, 0, SE3::Identity(), static_cast<pinocchio::JointIndex>(joint), placement);
        pc.setFriction(friction);
        models_.push_back(ConstraintModel(pc));
      }
    }

    /// Allocate the solver workspaces once all contacts are added. The numerical settings
    /// come from the Python contact model (its ADMM settings, proximal settings of the rigid
    /// solve, regularization, penetration correction): one source for both implementations.
    void finalize(
      double kp,
      double kd,
      const ADMMSettings & settings,
      const pinocchio::ProximalSettingsTpl<double> & prox,
      double regularization,
      double penetration_correction)
    {
      if (finalized_)
        throw std::runtime_error("ContactStepKernel.finalize called twice");
      kp_ = kp;
      kd_ = kd;
      prox_ = prox;
      regularization_ = regularization; // kept for the API: ADMM sets G's damping itself
      penetration_correction_ = penetration_correction;
      if (kind_ == RIGID)
      {
        for (RigidConstraintModel & cm : rigid_models_)
        {
          cm.m_baumgarte_parameters.Kp = kp;
          cm.m_baumgarte_parameters.Kd = kd;
          rigid_datas_.push_back(RigidConstraintData(cm));
        }
        pinocchio::initConstraintDynamics(model_, data_, rigid_models_, rigid_datas_);
      }
      else if (kind_ == FRICTIONAL)
      {
        for (const ConstraintModel & cm : models_)
          datas_.push_back(cm.createData());
        n_ = 3 * static_cast<Eigen::Index>(models_.size());
        world_corners_.resize(3, static_cast<Eigen::Index>(models_.size()));
        world_corners_.setZero();
        solver_.reset(new ADMMSolver(static_cast<std::size_t>(n_)));
        settings_ = settings; // the Python model's ADMMSolverSettings, copied as is
        impulses_ = VectorXd::Zero(n_);
        g_ = VectorXd::Zero(n_);
        jac_ = MatrixXd::Zero(n_, model_.nv);
        jac_joint_ = Matrix6x::Zero(6, model_.nv);
        y_ = MatrixXd::Zero(model_.nv, n_);
        delassus_matrix_ = MatrixXd::Zero(n_, n_);
        delassus_.rebuild(delassus_matrix_);
        result_ = ADMMResult();
      }
      finalized_ = true;
    }

    /// Forget the warm start (frictional) and the reported wrenches.
    void reset()
    {
      impulses_.setZero();
      result_ = ADMMResult();
      wrench_.setZero();
      iterations_ = 0;
      converged_ = true;
    }

    // ------------------------------------------------------------------ stepping
    /// Advance one control period from (q, v) under the held actuator vector u.
    ///
    /// Writes the end state into q_out (nq,), v_out (nv,) and the substep-averaged wrenches into
    /// wrenches_out (6 n_declared,) (a flattened C-ordered (n_declared, 6) array).
    /// Returns -1 on success. Otherwise returns the index s of the substep whose result is not
    /// finite or exceeds max_velocity; then q_out, v_out hold that bad state and wrenches_out is
    /// left untouched.
    int advance(
      ConstRefVectorXd q,
      ConstRefVectorXd v,
      ConstRefVectorXd u,
      RefVectorXd q_out,
      RefVectorXd v_out,
      RefVectorXd wrenches_out)
    {
      if (!finalized_)
        throw std::runtime_error("ContactStepKernel.finalize was not called");
      if (q.size() != model_.nq || v.size() != model_.nv)
        throw std::invalid_argument("q or v has the wrong size");
      if (u.size() != static_cast<Eigen::Index>(actuated_v_.size()))
        throw std::invalid_argument("u has the wrong size");
      if (q_out.size() != model_.nq || v_out.size() != model_.nv)
        throw std::invalid_argument("q_out or v_out has the wrong size");
      if (wrenches_out.size() != wrench_.size())
        throw std::invalid_argument("wrenches_out has the wrong size");

      q_cur_ = q;
      v_cur_ = v;
      if (substeps_ > 1)
        wrench_sum_.setZero();
      int iterations = 0;
      for (int sub = 0; sub < substeps_; ++sub)
      {
        // tau[:] = 0; tau[actuated_v] = u; tau[elastic_v] = -k (q - rest) - d v
        tau_.setZero();
        for (std::size_t i = 0; i < actuated_v_.size(); ++i)
          tau_[actuated_v_[i]] = u[static_cast<Eigen::Index>(i)];
        for (std::size_t i = 0; i < elastic_v_.size(); ++i)
        {
          const Eigen::Index e = static_cast<Eigen::Index>(i);
          tau_[elastic_v_[i]] = -stiffness_[e] * (q_cur_[elastic_q_[i]] - rest_[e])
                                  - damping_[e] * v_cur_[elastic_v_[i]];
        }
        step(q_cur_, v_cur_, tau_, v_next_);
        tmp_ = h_ * v_next_;
        pinocchio::integrate(model_, q_cur_, tmp_, q_next_);
        iterations += iterations_;
        if (!finite_and_bounded(q_next_, v_next_))
        {
          q_out = q_next_;
          v_out = v_next_;
          iterations_ = iterations;
          return sub;
        }
        q_cur_.swap(q_next_);
        v_cur_.swap(v_next_);
        if (substeps_ > 1)
          wrench_sum_ += wrench_;
      }
      q_out = q_cur_;
      v_out = v_cur_;
      if (substeps_ > 1)
        wrenches_out = wrench_sum_ / static_cast<double>(substeps_);
      else
        wrenches_out = wrench_;
      iterations_ = iterations;
      return -1;
    }

    /// Accumulated wall time [us] per phase of the frictional step (when profiling is on):
    /// dynamics (crba, cholesky, nle, v_free), corners, jacobian + g, Delassus, ADMM,
    /// wrenches + v+.
    bp::list timings() const
    {
      bp::list out;
      for (double t : timings_)
        out.append(t);
      return out;
    }
    void set_profiling(bool on)
    {
      profiling_ = on;
      timings_.fill(0.0);
    }
    bool profiling() const
    {
      return profiling_;
    }

    int iterations() const
    {
      return iterations_;
    }
    bool converged() const
    {
      return converged_;
    }
    VectorXd impulses() const
    {
      return impulses_;
    }
    void set_impulses(const VectorXd & impulses)
    {
      if (impulses.size() != impulses_.size())
        throw std::invalid_argument("impulses has the wrong size");
      impulses_ = impulses;
    }
    /// ADMM result of the last solve (carries the warm start of rho), a copy.
    ADMMResult result() const
    {
      return result_;
    }
    void set_result(const ADMMResult & result)
    {
      result_ = result;
    }
    /// Constraint Jacobian J (3 n_corners, nv) of the last frictional step: the corners' linear
    /// velocities in world axes.
    MatrixXd jacobian() const
    {
      return jac_;
    }
    /// Undamped Delassus matrix G = J M^-1 J^T (3 n_corners, 3 n_corners) of the last step.
    MatrixXd delassus() const
    {
      return delassus_matrix_;
    }
    int nv() const
    {
      return model_.nv;
    }
    int nq() const
    {
      return model_.nq;
    }
    int substeps() const
    {
      return substeps_;
    }
    double h() const
    {
      return h_;
    }
    std::string kind() const
    {
      return kind_ == NONE ? "none" : (kind_ == RIGID ? "rigid" : "frictional");
    }

  private:
    void check_v_index(int i) const
    {
      if (i < 0 || i >= model_.nv)
        throw std::out_of_range("velocity index out of range");
    }
    void check_row(int row) const
    {
      if (row < 0 || row >= n_declared_)
        throw std::out_of_range("contact row out of range");
    }
    void check_joint(int joint) const
    {
      if (joint < 1 || joint >= model_.njoints)
        throw std::out_of_range("joint index out of range");
    }
    void require_kind(Kind kind, const char * what) const
    {
      if (kind_ != kind)
        throw std::runtime_error(std::string(what) + " does not apply to contact kind " + this->kind());
      if (finalized_)
        throw std::runtime_error(std::string(what) + " after finalize");
    }

    bool finite_and_bounded(const VectorXd & q, const VectorXd & v) const
    {
      // Python: np.isfinite(q).all() and np.abs(v).max(initial=0) <= max_velocity
      if (!q.allFinite())
        return false;
      for (Eigen::Index i = 0; i < v.size(); ++i)
        if (!(std::abs(v[i]) <= max_velocity_))
          return false;
      return true;
    }

    void step(const VectorXd & q, const VectorXd & v, const VectorXd & tau, VectorXd & v_next)
    {
      if (kind_ == NONE)
      {
        // NoContact.step: v + h ABA(q, v, tau)
        pinocchio::aba(model_, data_, cref(q), cref(v), cref(tau));
        v_next = v + h_ * data_.ddq;
        iterations_ = 0;
      }
      else if (kind_ == RIGID)
        rigid_step(q, v, tau, v_next);
      else
        frictional_step(q, v, tau, v_next);
    }

    void rigid_step(const VectorXd & q, const VectorXd & v, const VectorXd & tau, VectorXd & v_next)
    {
      // RigidContact.step
      const VectorXd & a = pinocchio::constraintDynamics(
        model_, data_, q, v, tau, rigid_models_, rigid_datas_, prox_);
      for (std::size_t k = 0; k < welds_.size(); ++k)
        wrench_.segment<6>(6 * welds_[k].row) = rigid_datas_[k].contact_force.toVector();
      v_next = v + h_ * a;
      iterations_ = 0;
    }

    void frictional_step(
      const VectorXd & q, const VectorXd & v, const VectorXd & tau, VectorXd & v_next)
    {
      // FrictionalContact.step
      tick();
      // 1. free velocity v_f = v + h M^-1 (tau - nle)
      pinocchio::crba(model_, data_, cref(q), pinocchio::Convention::WORLD);
      pinocchio::cholesky::decompose(model_, data_);
      pinocchio::nonLinearEffects(model_, data_, cref(q), cref(v));
      tmp_ = tau - data_.nle;
      pinocchio::cholesky::solve(model_, data_, tmp_);
      v_next = v + h_ * tmp_; // v_free
      iterations_ = 0;
      tock(0);
      if (n_ == 0)
        return;
      // 2. corners' current world positions (the Python model puts its anchors there; here only
      //    the gap term needs them: the anchors, joint 1 = universe, add nothing to J)
      Eigen::Index c = 0;
      for (const Sole & sole : soles_)
      {
        const SE3 & oMi = data_.oMi[static_cast<std::size_t>(sole.joint)];
        for (int k = 0; k < 4; ++k, ++c)
          world_corners_.col(c).noalias() =
            oMi.rotation() * sole.corners.col(k) + oMi.translation();
      }
      tock(1);
      // 3. J: each corner's linear velocity in world axes, from the foot joint's WORLD Jacobian
      //    (data.J, filled by crba with Convention::WORLD): J_p = J_lin - [p]x J_ang (p world).
      //    Same rows as getConstraintsJacobian of the point contacts. g = J v_f + gap term.
      c = 0;
      for (const Sole & sole : soles_)
      {
        jac_joint_.setZero();
        pinocchio::getJointJacobian(
          model_, data_, static_cast<pinocchio::JointIndex>(sole.joint), pinocchio::WORLD,
          jac_joint_);
        for (int k = 0; k < 4; ++k, ++c)
        {
          const Vector3d p = world_corners_.col(c);
          auto rows = jac_.middleRows<3>(3 * c);
          rows = jac_joint_.topRows<3>();
          // rows -= p x J_ang, column by column: (p x w) = [p]x w
          rows.row(0) -= p[1] * jac_joint_.row(5) - p[2] * jac_joint_.row(4);
          rows.row(1) -= p[2] * jac_joint_.row(3) - p[0] * jac_joint_.row(5);
          rows.row(2) -= p[0] * jac_joint_.row(4) - p[1] * jac_joint_.row(3);
        }
      }
      g_.noalias() = jac_ * v_next;
      for (Eigen::Index k = 0; k < world_corners_.cols(); ++k)
      {
        const double gap = world_corners_(2, k);
        g_[3 * k + 2] += (gap > 0.0 ? gap : penetration_correction_ * gap) / h_;
      }
      tock(2);
      // 4. dense Delassus G = J M^-1 J^T = (U^-1 J^T)^T D^-1 (U^-1 J^T) from the M = U D U^T
      //    factorization of step 1 (the Python model gets the same G, to round-off, from
      //    ConstraintCholeskyDecomposition; ADMM sets the damping itself before any use)
      y_ = jac_.transpose();
      pinocchio::cholesky::Uiv(model_, data_, y_);
      y_.array().colwise() *= data_.Dinv.array().sqrt();
      delassus_matrix_.setZero();
      delassus_matrix_.selfadjointView<Eigen::Lower>().rankUpdate(y_.transpose());
      for (Eigen::Index j = 1; j < n_; ++j)
        for (Eigen::Index i = 0; i < j; ++i)
          delassus_matrix_(i, j) = delassus_matrix_(j, i);
      delassus_.rebuild(delassus_matrix_);
      tock(3);
      // 5. ADMM NCP, warm-started from the previous impulses
      result_.setConstraintImpulseGuess(impulses_);
      converged_ = solver_->solve(delassus_, g_, models_, datas_, settings_, result_);
      iterations_ = static_cast<int>(result_.iterations);
      result_.retrieveConstraintImpulses(impulses_);
      tock(4);
      // wrenches: sum of corner forces and their moments about the sole origin, world axes
      c = 0;
      for (const Sole & sole : soles_)
      {
        const Matrix3d & rot = data_.oMi[static_cast<std::size_t>(sole.joint)].rotation();
        Vector3d force = Vector3d::Zero();
        Vector3d torque_local = Vector3d::Zero();
        for (int k = 0; k < 4; ++k, ++c)
        {
          const Vector3d f = impulses_.segment<3>(3 * c) / h_;
          force += f;
          torque_local += sole.levers.col(k).cross(rot.transpose() * f);
        }
        wrench_.segment<3>(6 * sole.row) = force;
        wrench_.segment<3>(6 * sole.row + 3) = rot * torque_local;
      }
      // 6. v+ = v_f + M^-1 J^T lambda
      tmp_.noalias() = jac_.transpose() * impulses_;
      pinocchio::cholesky::solve(model_, data_, tmp_);
      v_next += tmp_;
      tock(5);
    }

    const Model & model_;
    Data data_;
    Kind kind_;
    double h_;
    int substeps_;
    double max_velocity_;
    int n_declared_;
    bool finalized_;
    int iterations_;
    bool converged_;

    bool profiling_ = false;
    std::array<double, 6> timings_{};
    std::chrono::steady_clock::time_point tick_;
    void tick()
    {
      if (profiling_)
        tick_ = std::chrono::steady_clock::now();
    }
    void tock(int phase)
    {
      if (profiling_)
      {
        const auto now = std::chrono::steady_clock::now();
        timings_[static_cast<std::size_t>(phase)] +=
          std::chrono::duration<double, std::micro>(now - tick_).count();
        tick_ = now;
      }
    }

    std::vector<int> actuated_v_, elastic_q_, elastic_v_;
    VectorXd stiffness_, damping_, rest_;
    VectorXd tau_, v_next_, q_next_, q_cur_, v_cur_, tmp_, wrench_, wrench_sum_;

    // rigid
    double kp_, kd_;
    pinocchio::ProximalSettingsTpl<double> prox_;
    std::vector<Weld> welds_;
    RigidConstraintModelVector rigid_models_;
    RigidConstraintDataVector rigid_datas_;

    // frictional
    double regularization_, penetration_correction_;
    std::vector<Sole> soles_;
    ConstraintModelVector models_;
    ConstraintDataVector datas_;
    Eigen::Index n_;
    Eigen::Matrix<double, 3, Eigen::Dynamic> world_corners_;
    std::unique_ptr<ADMMSolver> solver_;
    ADMMSettings settings_;
    ADMMResult result_;
    VectorXd impulses_, g_;
    MatrixXd jac_;       // (n, nv) constraint Jacobian
    Matrix6x jac_joint_; // (6, nv) WORLD Jacobian of one foot joint
    MatrixXd y_;         // (nv, n) D^-1/2 U^-1 J^T
    MatrixXd delassus_matrix_;
    DelassusDense delassus_;
  };

} // namespace wbc

void wbc_expose_contact_step()
{
  namespace bp = boost::python;
  using wbc::ContactStepKernel;
  bp::class_<ContactStepKernel, boost::noncopyable>(
    "ContactStepKernel",
    "One control period of wbc.Simulator (substeps, torques, contact step, integration).",
    bp::init<const pinocchio::Model &, const std::string &, double, int, double, int>(
      bp::args("self", "model", "kind", "h", "substeps", "max_velocity", "n_declared"))
      [bp::with_custodian_and_ward<1, 2>()])
    .def("set_actuation", &ContactStepKernel::set_actuation, bp::args("self", "actuated_v"))
    .def(
      "set_elastic", &ContactStepKernel::set_elastic,
      bp::args("self", "elastic_q", "elastic_v", "stiffness", "damping", "rest"))
    .def("add_weld", &ContactStepKernel::add_weld, bp::args("self", "row", "joint", "placement"))
    .def("set_weld_target", &ContactStepKernel::set_weld_target, bp::args("self", "k", "target"))
    .def(
      "add_sole", &ContactStepKernel::add_sole,
      bp::args("self", "row", "joint", "corners", "origin", "friction"))
    .def(
      "finalize", &ContactStepKernel::finalize,
      bp::args(
        "self", "kp", "kd", "settings", "prox", "regularization",
        "penetration_correction"))
    .def("reset", &ContactStepKernel::reset, bp::arg("self"))
    .def(
      "advance", &ContactStepKernel::advance,
      bp::args("self", "q", "v", "u", "q_out", "v_out", "wrenches_out"))
    .add_property("timings", &ContactStepKernel::timings)
    .add_property("profiling", &ContactStepKernel::profiling, &ContactStepKernel::set_profiling)
    .add_property("iterations", &ContactStepKernel::iterations)
    .add_property("converged", &ContactStepKernel::converged)
    .add_property("impulses", &ContactStepKernel::impulses, &ContactStepKernel::set_impulses)
    .add_property("result", &ContactStepKernel::result, &ContactStepKernel::set_result)
    .add_property("jacobian", &ContactStepKernel::jacobian)
    .add_property("delassus", &ContactStepKernel::delassus)
    .add_property("nq", &ContactStepKernel::nq)
    .add_property("nv", &ContactStepKernel::nv)
    .add_property("substeps", &ContactStepKernel::substeps)
    .add_property("h", &ContactStepKernel::h)
    .add_property("kind", &ContactStepKernel::kind);
}
