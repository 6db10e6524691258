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

#include <boost/python.hpp>
#include <eigenpy/eigenpy.hpp>

#include <array>
#include <chrono>
#include <cmath>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

namespace wbc_kernels
{
  namespace bp = boost::python;

  using pinocchio::Data;
  using pinocchio::Model;
  using pinocchio::SE3;
  typedef Eigen::VectorXd VectorXd;
  typedef Eigen::MatrixXd MatrixXd;
  typedef Eigen::Vector3d Vector3d;
  typedef Eigen::Matrix3d Matrix3d;
  typedef Eigen::Ref<Eigen::VectorXd> RefVectorXd;
  typedef const Eigen::Ref<const Eigen::VectorXd> & ConstRefVectorXd;

  /// Pinocchio's library (libpinocchio_default) holds its algorithms explicitly instantiated
  /// for Eigen::Ref<const VectorXd> arguments: passing exactly that type links to them instead
  /// of instantiating them (every joint type, both conventions) in this translation unit.
  inline Eigen::Ref<const Eigen::VectorXd> cref(const Eigen::VectorXd & x)
  {
    return Eigen::Ref<const Eigen::VectorXd>(x);
  }

  typedef pinocchio::ConstraintModel ConstraintModel;
  typedef pinocchio::ConstraintData ConstraintData;
  typedef std::vector<ConstraintModel> ConstraintModelVector;
  typedef std::vector<ConstraintData> ConstraintDataVector;
  typedef pinocchio::PointContactConstraintModel PointContactConstraintModel;
  typedef pinocchio::RigidConstraintModel RigidConstraintModel;
  typedef pinocchio::RigidConstraintData RigidConstraintData;
  typedef std::vector<RigidConstraintModel> RigidConstraintModelVector;
  typedef std::vector<RigidConstraintData> RigidConstraintDataVector;
  typedef pinocchio::DelassusOperatorDenseTpl<double, 0> DelassusDense;
  typedef Eigen::Matrix<double, 6, Eigen::Dynamic> Matrix6x;
  typedef pinocchio::ADMMConstraintSolverTpl<double, 0> ADMMSolver;
  typedef pinocchio::ADMMSolverSettingsTpl<double> ADMMSettings;
  typedef pinocchio::ADMMSolverResultTpl<double, 0> ADMMResult;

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
    : m_model(model)
    , m_data(model)
    , m_h(h)
    , m_substeps(substeps)
    , m_max_velocity(max_velocity)
    , m_n_declared(n_declared)
    , m_finalized(false)
    , m_iterations(0)
    , m_converged(true)
    , m_kp(0.0)
    , m_kd(0.0)
    , m_prox(1e-12, 1e-12, 0.0, 1)
    , m_regularization(1e-10)
    , m_penetration_correction(0.2)
    , m_n(0)
    {
      if (kind == "none")
        m_kind = NONE;
      else if (kind == "rigid")
        m_kind = RIGID;
      else if (kind == "frictional")
        m_kind = FRICTIONAL;
      else
        throw std::invalid_argument("kind must be 'none', 'rigid' or 'frictional', not " + kind);
      if (!(h > 0.0) || substeps < 1 || !(max_velocity > 0.0) || n_declared < 0)
        throw std::invalid_argument("h, substeps and max_velocity must be > 0");
      const Eigen::Index nv = model.nv;
      m_tau = VectorXd::Zero(nv);
      m_v_next = VectorXd::Zero(nv);
      m_q_next = VectorXd::Zero(model.nq);
      m_q_cur = VectorXd::Zero(model.nq);
      m_v_cur = VectorXd::Zero(nv);
      m_tmp = VectorXd::Zero(nv);
      m_wrench = VectorXd::Zero(6 * n_declared);
      m_wrench_sum = VectorXd::Zero(6 * n_declared);
    }

    // ------------------------------------------------------------------ configuration
    void set_actuation(const bp::object & actuated_v)
    {
      m_actuated_v = to_int_vector(actuated_v);
      for (int i : m_actuated_v)
        check_v_index(i);
    }

    void set_elastic(
      const bp::object & elastic_q,
      const bp::object & elastic_v,
      const VectorXd & stiffness,
      const VectorXd & damping,
      const VectorXd & rest)
    {
      m_elastic_q = to_int_vector(elastic_q);
      m_elastic_v = to_int_vector(elastic_v);
      const std::size_t n = m_elastic_q.size();
      if (
        m_elastic_v.size() != n || static_cast<std::size_t>(stiffness.size()) != n
        || static_cast<std::size_t>(damping.size()) != n
        || static_cast<std::size_t>(rest.size()) != n)
        throw std::invalid_argument("elastic index and parameter vectors differ in length");
      for (int i : m_elastic_v)
        check_v_index(i);
      for (int i : m_elastic_q)
        if (i < 0 || i >= m_model.nq)
          throw std::out_of_range("elastic q index out of range");
      m_stiffness = stiffness;
      m_damping = damping;
      m_rest = rest;
    }

    /// Rigid model: weld the frame (parent joint, placement in it) of declared contact `row`.
    void add_weld(int row, int joint, const SE3 & placement)
    {
      require_kind(RIGID, "add_weld");
      check_row(row);
      check_joint(joint);
      RigidConstraintModel cm(
        pinocchio::CONTACT_6D, m_model, static_cast<pinocchio::JointIndex>(joint), placement, 0,
        SE3::Identity(), pinocchio::LOCAL_WORLD_ALIGNED);
      m_welds.push_back(Weld{row});
      m_rigid_models.push_back(cm);
    }

    /// Rigid model: world placement that weld k is held to.
    void set_weld_target(int k, const SE3 & target)
    {
      if (k < 0 || k >= static_cast<int>(m_rigid_models.size()))
        throw std::out_of_range("weld index out of range");
      m_rigid_models[static_cast<std::size_t>(k)].joint2_placement = target;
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
      m_soles.push_back(sole);
      for (int c = 0; c < 4; ++c)
      {
        SE3 placement(Matrix3d::Identity(), sole.corners.col(c));
        PointContactConstraintModel pc(
          m_model, 0, SE3::Identity(), static_cast<pinocchio::JointIndex>(joint), placement);
        pc.setFriction(friction);
        m_models.push_back(ConstraintModel(pc));
      }
    }

    /// Allocate the solver workspaces once all contacts are added.
    void finalize(
      double kp,
      double kd,
      const ADMMSettings & settings,
      double regularization,
      double penetration_correction)
    {
      if (m_finalized)
        throw std::runtime_error("ContactStepKernel.finalize called twice");
      m_kp = kp;
      m_kd = kd;
      m_regularization = regularization; // kept for the API: ADMM sets G's damping itself
      m_penetration_correction = penetration_correction;
      if (m_kind == RIGID)
      {
        for (RigidConstraintModel & cm : m_rigid_models)
        {
          cm.m_baumgarte_parameters.Kp = kp;
          cm.m_baumgarte_parameters.Kd = kd;
          m_rigid_datas.push_back(RigidConstraintData(cm));
        }
        pinocchio::initConstraintDynamics(m_model, m_data, m_rigid_models, m_rigid_datas);
      }
      else if (m_kind == FRICTIONAL)
      {
        for (const ConstraintModel & cm : m_models)
          m_datas.push_back(cm.createData());
        m_n = 3 * static_cast<Eigen::Index>(m_models.size());
        m_world_corners.resize(3, static_cast<Eigen::Index>(m_models.size()));
        m_world_corners.setZero();
        m_solver.reset(new ADMMSolver(static_cast<std::size_t>(m_n)));
        m_settings = settings; // the Python model's ADMMSolverSettings, copied as is
        m_impulses = VectorXd::Zero(m_n);
        m_g = VectorXd::Zero(m_n);
        m_jac = MatrixXd::Zero(m_n, m_model.nv);
        m_jac_joint = Matrix6x::Zero(6, m_model.nv);
        m_y = MatrixXd::Zero(m_model.nv, m_n);
        m_delassus_matrix = MatrixXd::Zero(m_n, m_n);
        m_delassus.rebuild(m_delassus_matrix);
        m_result = ADMMResult();
      }
      m_finalized = true;
    }

    /// Forget the warm start (frictional) and the reported wrenches.
    void reset()
    {
      m_impulses.setZero();
      m_result = ADMMResult();
      m_wrench.setZero();
      m_iterations = 0;
      m_converged = true;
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
      if (!m_finalized)
        throw std::runtime_error("ContactStepKernel.finalize was not called");
      if (q.size() != m_model.nq || v.size() != m_model.nv)
        throw std::invalid_argument("q or v has the wrong size");
      if (u.size() != static_cast<Eigen::Index>(m_actuated_v.size()))
        throw std::invalid_argument("u has the wrong size");
      if (q_out.size() != m_model.nq || v_out.size() != m_model.nv)
        throw std::invalid_argument("q_out or v_out has the wrong size");
      if (wrenches_out.size() != m_wrench.size())
        throw std::invalid_argument("wrenches_out has the wrong size");

      m_q_cur = q;
      m_v_cur = v;
      if (m_substeps > 1)
        m_wrench_sum.setZero();
      int iterations = 0;
      for (int sub = 0; sub < m_substeps; ++sub)
      {
        // tau[:] = 0; tau[actuated_v] = u; tau[elastic_v] = -k (q - rest) - d v
        m_tau.setZero();
        for (std::size_t i = 0; i < m_actuated_v.size(); ++i)
          m_tau[m_actuated_v[i]] = u[static_cast<Eigen::Index>(i)];
        for (std::size_t i = 0; i < m_elastic_v.size(); ++i)
        {
          const Eigen::Index e = static_cast<Eigen::Index>(i);
          m_tau[m_elastic_v[i]] = -m_stiffness[e] * (m_q_cur[m_elastic_q[i]] - m_rest[e])
                                  - m_damping[e] * m_v_cur[m_elastic_v[i]];
        }
        step(m_q_cur, m_v_cur, m_tau, m_v_next);
        m_tmp = m_h * m_v_next;
        pinocchio::integrate(m_model, m_q_cur, m_tmp, m_q_next);
        iterations += m_iterations;
        if (!finite_and_bounded(m_q_next, m_v_next))
        {
          q_out = m_q_next;
          v_out = m_v_next;
          m_iterations = iterations;
          return sub;
        }
        m_q_cur.swap(m_q_next);
        m_v_cur.swap(m_v_next);
        if (m_substeps > 1)
          m_wrench_sum += m_wrench;
      }
      q_out = m_q_cur;
      v_out = m_v_cur;
      if (m_substeps > 1)
        wrenches_out = m_wrench_sum / static_cast<double>(m_substeps);
      else
        wrenches_out = m_wrench;
      m_iterations = iterations;
      return -1;
    }

    /// Accumulated wall time [us] per phase of the frictional step (when profiling is on):
    /// dynamics (crba, cholesky, nle, v_free), corners, jacobian + g, Delassus, ADMM,
    /// wrenches + v+.
    bp::list timings() const
    {
      bp::list out;
      for (double t : m_timings)
        out.append(t);
      return out;
    }
    void set_profiling(bool on)
    {
      m_profiling = on;
      m_timings.fill(0.0);
    }
    bool profiling() const
    {
      return m_profiling;
    }

    int iterations() const
    {
      return m_iterations;
    }
    bool converged() const
    {
      return m_converged;
    }
    VectorXd impulses() const
    {
      return m_impulses;
    }
    void set_impulses(const VectorXd & impulses)
    {
      if (impulses.size() != m_impulses.size())
        throw std::invalid_argument("impulses has the wrong size");
      m_impulses = impulses;
    }
    /// ADMM result of the last solve (carries the warm start of rho), a copy.
    ADMMResult result() const
    {
      return m_result;
    }
    void set_result(const ADMMResult & result)
    {
      m_result = result;
    }
    /// Constraint Jacobian J (3 n_corners, nv) of the last frictional step: the corners' linear
    /// velocities in world axes.
    MatrixXd jacobian() const
    {
      return m_jac;
    }
    /// Undamped Delassus matrix G = J M^-1 J^T (3 n_corners, 3 n_corners) of the last step.
    MatrixXd delassus() const
    {
      return m_delassus_matrix;
    }
    int nv() const
    {
      return m_model.nv;
    }
    int nq() const
    {
      return m_model.nq;
    }
    int substeps() const
    {
      return m_substeps;
    }
    double h() const
    {
      return m_h;
    }
    std::string kind() const
    {
      return m_kind == NONE ? "none" : (m_kind == RIGID ? "rigid" : "frictional");
    }

  private:
    void check_v_index(int i) const
    {
      if (i < 0 || i >= m_model.nv)
        throw std::out_of_range("velocity index out of range");
    }
    void check_row(int row) const
    {
      if (row < 0 || row >= m_n_declared)
        throw std::out_of_range("contact row out of range");
    }
    void check_joint(int joint) const
    {
      if (joint < 1 || joint >= m_model.njoints)
        throw std::out_of_range("joint index out of range");
    }
    void require_kind(Kind kind, const char * what) const
    {
      if (m_kind != kind)
        throw std::runtime_error(std::string(what) + " does not apply to contact kind " + this->kind());
      if (m_finalized)
        throw std::runtime_error(std::string(what) + " after finalize");
    }

    bool finite_and_bounded(const VectorXd & q, const VectorXd & v) const
    {
      // Python: np.isfinite(q).all() and np.abs(v).max(initial=0) <= max_velocity
      if (!q.allFinite())
        return false;
      for (Eigen::Index i = 0; i < v.size(); ++i)
        if (!(std::abs(v[i]) <= m_max_velocity))
          return false;
      return true;
    }

    void step(const VectorXd & q, const VectorXd & v, const VectorXd & tau, VectorXd & v_next)
    {
      if (m_kind == NONE)
      {
        // NoContact.step: v + h ABA(q, v, tau)
        pinocchio::aba(m_model, m_data, cref(q), cref(v), cref(tau));
        v_next = v + m_h * m_data.ddq;
        m_iterations = 0;
      }
      else if (m_kind == RIGID)
        rigid_step(q, v, tau, v_next);
      else
        frictional_step(q, v, tau, v_next);
    }

    void rigid_step(const VectorXd & q, const VectorXd & v, const VectorXd & tau, VectorXd & v_next)
    {
      // RigidContact.step
      const VectorXd & a = pinocchio::constraintDynamics(
        m_model, m_data, q, v, tau, m_rigid_models, m_rigid_datas, m_prox);
      for (std::size_t k = 0; k < m_welds.size(); ++k)
        m_wrench.segment<6>(6 * m_welds[k].row) = m_rigid_datas[k].contact_force.toVector();
      v_next = v + m_h * a;
      m_iterations = 0;
    }

    void frictional_step(
      const VectorXd & q, const VectorXd & v, const VectorXd & tau, VectorXd & v_next)
    {
      // FrictionalContact.step
      tick();
      // 1. free velocity v_f = v + h M^-1 (tau - nle)
      pinocchio::crba(m_model, m_data, cref(q), pinocchio::Convention::WORLD);
      pinocchio::cholesky::decompose(m_model, m_data);
      pinocchio::nonLinearEffects(m_model, m_data, cref(q), cref(v));
      m_tmp = tau - m_data.nle;
      pinocchio::cholesky::solve(m_model, m_data, m_tmp);
      v_next = v + m_h * m_tmp; // v_free
      m_iterations = 0;
      tock(0);
      if (m_n == 0)
        return;
      // 2. corners' current world positions (the Python model puts its anchors there; here only
      //    the gap term needs them: the anchors, joint 1 = universe, add nothing to J)
      Eigen::Index c = 0;
      for (const Sole & sole : m_soles)
      {
        const SE3 & oMi = m_data.oMi[static_cast<std::size_t>(sole.joint)];
        for (int k = 0; k < 4; ++k, ++c)
          m_world_corners.col(c).noalias() =
            oMi.rotation() * sole.corners.col(k) + oMi.translation();
      }
      tock(1);
      // 3. J: each corner's linear velocity in world axes, from the foot joint's WORLD Jacobian
      //    (data.J, filled by crba with Convention::WORLD): J_p = J_lin - [p]x J_ang (p world).
      //    Same rows as getConstraintsJacobian of the point contacts. g = J v_f + gap term.
      c = 0;
      for (const Sole & sole : m_soles)
      {
        m_jac_joint.setZero();
        pinocchio::getJointJacobian(
          m_model, m_data, static_cast<pinocchio::JointIndex>(sole.joint), pinocchio::WORLD,
          m_jac_joint);
        for (int k = 0; k < 4; ++k, ++c)
        {
          const Vector3d p = m_world_corners.col(c);
          auto rows = m_jac.middleRows<3>(3 * c);
          rows = m_jac_joint.topRows<3>();
          // rows -= p x J_ang, column by column: (p x w) = [p]x w
          rows.row(0) -= p[1] * m_jac_joint.row(5) - p[2] * m_jac_joint.row(4);
          rows.row(1) -= p[2] * m_jac_joint.row(3) - p[0] * m_jac_joint.row(5);
          rows.row(2) -= p[0] * m_jac_joint.row(4) - p[1] * m_jac_joint.row(3);
        }
      }
      m_g.noalias() = m_jac * v_next;
      for (Eigen::Index k = 0; k < m_world_corners.cols(); ++k)
      {
        const double gap = m_world_corners(2, k);
        m_g[3 * k + 2] += (gap > 0.0 ? gap : m_penetration_correction * gap) / m_h;
      }
      tock(2);
      // 4. dense Delassus G = J M^-1 J^T = (U^-1 J^T)^T D^-1 (U^-1 J^T) from the M = U D U^T
      //    factorization of step 1 (the Python model gets the same G, to round-off, from
      //    ConstraintCholeskyDecomposition; ADMM sets the damping itself before any use)
      m_y = m_jac.transpose();
      pinocchio::cholesky::Uiv(m_model, m_data, m_y);
      m_y.array().colwise() *= m_data.Dinv.array().sqrt();
      m_delassus_matrix.setZero();
      m_delassus_matrix.selfadjointView<Eigen::Lower>().rankUpdate(m_y.transpose());
      for (Eigen::Index j = 1; j < m_n; ++j)
        for (Eigen::Index i = 0; i < j; ++i)
          m_delassus_matrix(i, j) = m_delassus_matrix(j, i);
      m_delassus.rebuild(m_delassus_matrix);
      tock(3);
      // 5. ADMM NCP, warm-started from the previous impulses
      m_result.setConstraintImpulseGuess(m_impulses);
      m_converged = m_solver->solve(m_delassus, m_g, m_models, m_datas, m_settings, m_result);
      m_iterations = static_cast<int>(m_result.iterations);
      m_result.retrieveConstraintImpulses(m_impulses);
      tock(4);
      // wrenches: sum of corner forces and their moments about the sole origin, world axes
      c = 0;
      for (const Sole & sole : m_soles)
      {
        const Matrix3d & rot = m_data.oMi[static_cast<std::size_t>(sole.joint)].rotation();
        Vector3d force = Vector3d::Zero();
        Vector3d torque_local = Vector3d::Zero();
        for (int k = 0; k < 4; ++k, ++c)
        {
          const Vector3d f = m_impulses.segment<3>(3 * c) / m_h;
          force += f;
          torque_local += sole.levers.col(k).cross(rot.transpose() * f);
        }
        m_wrench.segment<3>(6 * sole.row) = force;
        m_wrench.segment<3>(6 * sole.row + 3) = rot * torque_local;
      }
      // 6. v+ = v_f + M^-1 J^T lambda
      m_tmp.noalias() = m_jac.transpose() * m_impulses;
      pinocchio::cholesky::solve(m_model, m_data, m_tmp);
      v_next += m_tmp;
      tock(5);
    }

    const Model & m_model;
    Data m_data;
    Kind m_kind;
    double m_h;
    int m_substeps;
    double m_max_velocity;
    int m_n_declared;
    bool m_finalized;
    int m_iterations;
    bool m_converged;

    bool m_profiling = false;
    std::array<double, 6> m_timings{};
    std::chrono::steady_clock::time_point m_tick;
    void tick()
    {
      if (m_profiling)
        m_tick = std::chrono::steady_clock::now();
    }
    void tock(int phase)
    {
      if (m_profiling)
      {
        const auto now = std::chrono::steady_clock::now();
        m_timings[static_cast<std::size_t>(phase)] +=
          std::chrono::duration<double, std::micro>(now - m_tick).count();
        m_tick = now;
      }
    }

    std::vector<int> m_actuated_v, m_elastic_q, m_elastic_v;
    VectorXd m_stiffness, m_damping, m_rest;
    VectorXd m_tau, m_v_next, m_q_next, m_q_cur, m_v_cur, m_tmp, m_wrench, m_wrench_sum;

    // rigid
    double m_kp, m_kd;
    pinocchio::ProximalSettingsTpl<double> m_prox;
    std::vector<Weld> m_welds;
    RigidConstraintModelVector m_rigid_models;
    RigidConstraintDataVector m_rigid_datas;

    // frictional
    double m_regularization, m_penetration_correction;
    std::vector<Sole> m_soles;
    ConstraintModelVector m_models;
    ConstraintDataVector m_datas;
    Eigen::Index m_n;
    Eigen::Matrix<double, 3, Eigen::Dynamic> m_world_corners;
    std::unique_ptr<ADMMSolver> m_solver;
    ADMMSettings m_settings;
    ADMMResult m_result;
    VectorXd m_impulses, m_g;
    MatrixXd m_jac;       // (n, nv) constraint Jacobian
    Matrix6x m_jac_joint; // (6, nv) WORLD Jacobian of one foot joint
    MatrixXd m_y;         // (nv, n) D^-1/2 U^-1 J^T
    MatrixXd m_delassus_matrix;
    DelassusDense m_delassus;
  };

} // namespace wbc_kernels

void wbc_expose_contact_step()
{
  namespace bp = boost::python;
  using wbc_kernels::ContactStepKernel;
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
        "self", "kp", "kd", "settings", "regularization",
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
