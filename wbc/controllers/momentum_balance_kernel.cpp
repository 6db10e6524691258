// The momentum-balancing tick of wbc.controllers.MomentumBalanceController, compiled.
//
// The formulas, notation and order of operations are those of the Python tick
// (momentum_balance_controller.py, tasks/, qp/contact_wrench_qp.py), which stays the
// reference implementation; tests/controllers/test_momentum_balance_kernel.py compares the two.
// What changes is the cost: one call per tick, no allocation, Pinocchio's algorithms on their
// own Data, M^-1 never formed (Pinocchio's sparse Cholesky solves M Y = [J^T, h]), the
// standard CoM references sampled here (references/com_trajectories.hpp), and the
// contact-wrench QP solved inside the call: on the last solution's active set when its KKT
// conditions still hold (qp/active_set.hpp), else by proxsuite's dense solver, warm-started.
//
// Scope: a floating base whose joints are all actuated (no elastic joint); the Python tick
// handles the rest. The hard QP is solved and checked here; when it is not found (infeasible,
// iteration cap, residual, non-finite), compute() says so and the Python side solves the soft
// problem from the data exposed by problem() / torque_map().

#include <pinocchio/algorithm/center-of-mass.hpp>
#include <pinocchio/algorithm/centroidal.hpp>
#include <pinocchio/algorithm/cholesky.hpp>
#include <pinocchio/algorithm/compute-all-terms.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/joint-configuration.hpp>
#include <pinocchio/algorithm/kinematics.hpp>
#include <pinocchio/multibody.hpp>
#include <pinocchio/spatial.hpp>

#include <proxsuite/proxqp/dense/dense.hpp>

#include "../kernels.hpp"
#include "../qp/active_set.hpp"
#include "../references/com_trajectories.hpp"

#include <boost/python.hpp>
#include <eigenpy/eigenpy.hpp>

#include <Eigen/Eigenvalues>
#include <Eigen/SVD>

#include <chrono>
#include <cmath>
#include <memory>
#include <stdexcept>
#include <vector>

namespace bp = boost::python;

namespace wbc
{
  using Model = pinocchio::Model;
  using Data = pinocchio::Data;
  using Eigen::MatrixXd;
  using Eigen::VectorXd;
  using Eigen::VectorXi;
  using Clock = std::chrono::steady_clock;

  constexpr pinocchio::ReferenceFrame kLWA = pinocchio::LOCAL_WORLD_ALIGNED;


  enum Law
  {
    kClassical = 0,
    kLemma2 = 1,
    kDefault = 2
  };

  // Result codes of compute(), exported to Python as _wbc_kernels.Code (the one source).
  enum Code
  {
    kOk = 0,        // hard QP found, torques finite
    kNotFound = 1,  // hard QP not found: the caller solves the soft problem
    kBadData = 2,   // non-finite QP data or l > u: the caller raises (Problem.check)
    kNonFinite = 3, // the QP was found but tau = Phi f + t0 is not finite
    kBadState = 4,  // q, v or the CoM reference not finite: nothing computed, the caller raises
  };

  inline double seconds(Clock::time_point a, Clock::time_point b)
  {
    return std::chrono::duration<double>(b - a).count();
  }

  using Vector6 = Eigen::Matrix<double, 6, 1>;

  /// A frame task of the reference's kinematic stack (wbc.tasks.frame_task.FrameTask): the
  /// selected rows of [p - p^d; log3(R R^d^T)] (LOCAL_WORLD_ALIGNED) and the PD filter of its
  /// reference x^d toward the target x* (FrameTask.advance, the same formulas and order).
  struct StackTask
  {
    int frame_id = 0, priority = 1, dim = 6;
    double sqrt_weight = 1.0, kp = 0.0, kd = 0.0;
    Eigen::Matrix<int, 6, 1> rows = Eigen::Matrix<int, 6, 1>::Zero(); // selected rows, first dim
    pinocchio::SE3 target = pinocchio::SE3::Identity(), reference = pinocchio::SE3::Identity();
    pinocchio::SE3 last_x = pinocchio::SE3::Identity();
    Vector6 target_v = Vector6::Zero(), target_a = Vector6::Zero();
    Vector6 ref_v = Vector6::Zero(), ref_a = Vector6::Zero();
    Vector6 e = Vector6::Zero(), de = Vector6::Zero();
    Vector6 last_v = Vector6::Zero(), last_a = Vector6::Zero();

    static Vector6 placement_error(const pinocchio::SE3 & a, const pinocchio::SE3 & b)
    {
      Vector6 out;
      out.head<3>() = a.translation() - b.translation();
      out.tail<3>() = pinocchio::log3(Eigen::Matrix3d(a.rotation() * b.rotation().transpose()));
      return out;
    }

    /// FrameTask.advance: the reference moved by dt [s] toward the target now set.
    void advance(double dt)
    {
      if (!(dt > 0.0))
        return;
      const double h2 = 0.5 * dt * dt;
      const Eigen::Vector3d turn = dt * last_v.tail<3>() + h2 * last_a.tail<3>();
      const pinocchio::SE3 predicted(
        Eigen::Matrix3d(pinocchio::exp3(turn) * last_x.rotation()),
        last_x.translation() + dt * last_v.head<3>() + h2 * last_a.head<3>());
      const Vector6 dde = -kd * de - kp * e;
      de += dt * dde;
      e += placement_error(target, predicted) + dt * de;
      de += target_v - (last_v + dt * last_a);
      reference.translation(target.translation() - e.head<3>());
      reference.rotation(Eigen::Matrix3d(pinocchio::exp3(Eigen::Vector3d(-e.tail<3>())) * target.rotation()));
      ref_v = target_v - de;
      ref_a = target_a - dde;
      last_x = target;
      last_v = target_v;
      last_a = target_a;
    }
  };

  /// One priority level of the stack: its rows of the stacked residual, and the pieces of
  /// the hierarchy GaussNewtonIK.direction keeps per level (a = J_i P_{i-1} and a^+).
  struct StackLevel
  {
    int offset = 0, rows = 0;
    MatrixXd a, pinv, gram, cross, cross_t;
    VectorXd r, y;
    bool chol = false;
    Eigen::JacobiSVD<MatrixXd> svd;
    Eigen::SelfAdjointEigenSolver<MatrixXd> eig;
    Eigen::LLT<MatrixXd> llt;
  };

  /// q^d(t) nearest the nominal posture whose CoM is the target, feet fixed
  /// (wbc.tasks.posture_reference.ComConsistentPosture, all coordinates free), and, once
  /// configure() gave it frame tasks, the run-time stack's reference
  /// (wbc.controllers.runtime_stack): the feet, the CoM and the priority-0 tasks as level 0,
  /// the other tasks in levels by priority (GaussNewtonIK's hierarchy).
  struct PostureReference
  {
    const Model * model;
    Data data;
    VectorXd q, q_nominal, velocity, acceleration, q_prev, q_next, vel, dq, pull, err, rhs, y;
    VectorXd z, rhs_level;
    MatrixXd jac, gram;
    Eigen::Matrix<double, 6, Eigen::Dynamic> frame_jac;
    std::vector<int> frame_ids;
    std::vector<pinocchio::SE3> feet;
    std::vector<StackTask> tasks;   // in row order: the priority-0 ones first
    std::vector<StackLevel> levels; // empty: one level, the damped step below
    Eigen::LLT<MatrixXd> llt;
    Eigen::Vector3d target;
    bool has_target = false, has_t = false;
    double t = 0.0, residual = std::numeric_limits<double>::infinity();
    // Gauss-Newton damping and the residual below which a repeated target is not re-solved:
    // wbc.tasks.posture_reference.GN_DAMPING / GN_CONVERGED, given by set_numerics().
    double damping = 0.0, converged_residual = 0.0;
    // alpha of the pull toward the nominal posture, dq = alpha p + J+ (-e - alpha J p)
    // (wbc.tasks.posture_reference.POSTURE_GAIN: plain Gauss-Newton, alpha = 1, flips past a
    // 3.4 cm lateral CoM offset on two feet), given by set_numerics().
    double posture_gain = 1.0;
    int iterations = 1, calls = 0;
    // The tasks' correction weighted away from the joints near their limits (GaussNewtonIK's
    // limit_margin, limit_zone, LIMIT_SCALE_FLOOR; wbc.tasks.posture_reference), given by
    // set_reference_limits(): the configuration and velocity index of each limited joint.
    Eigen::VectorXi limit_q, limit_v;
    VectorXd limit_lower, limit_upper, scale;
    MatrixXd jac_scaled;
    double limit_margin = 0.0, limit_zone = 1.0, limit_floor = 1.0;
    double limit_rate = 1.0, limit_snap = 0.0;
    VectorXd scale_state;  // the filtered S (limit_rate < 1), active when scale_active
    bool scale_active = false;
    // The run-time stack (configure()): the SVD cut-off of the hierarchy (GaussNewtonIK's
    // rcond) and J_G^omega with the feet fixed at the q^d each tick starts from
    // (RuntimeStack._angular_map, wbc.tasks.feet_fixed with BASE_DAMPING).
    double rcond = 1e-10, base_damping = 0.0, mass = 0.0;
    bool angular_at_reference = false, data_at_q = false;
    MatrixXd angular_map, base_map;
    Eigen::Matrix<double, 6, 6> base_gram;

    /// scale = diag(S) at q (1 on the unweighted coordinates); false where S = I.
    bool target_scales()
    {
      if (!(limit_margin > 0.0) || limit_q.size() == 0)
        return false;
      bool weighted = false;
      scale.setOnes(model->nv);
      for (Eigen::Index k = 0; k < limit_q.size(); ++k)
      {
        const double value = q[limit_q[k]];
        const double distance = std::min(value - limit_lower[k], limit_upper[k] - value);
        const double x = std::clamp((distance - limit_margin) / limit_zone, 0.0, 1.0);
        const double s = std::max(x * x * (3.0 - 2.0 * x), limit_floor);
        if (s != 1.0)
          weighted = true;
        scale[limit_v[k]] = s;
      }
      return weighted;
    }

    /// The scales of this step, in ``scale``: S(q), or its filter S += rate (S(q) - S)
    /// (GaussNewtonIK's limit_rate; reset to I within limit_snap of it); false where I.
    bool column_scales()
    {
      const bool weighted = target_scales();
      if (!(limit_rate < 1.0))
        return weighted;
      if (!scale_active)
      {
        if (!weighted)
          return false;
        scale_state.setOnes(model->nv);
        scale_active = true;
      }
      if (!weighted)
      {
        scale_state.array() += limit_rate * (1.0 - scale_state.array());
        if ((1.0 - scale_state.array()).abs().maxCoeff() < limit_snap)
        {
          scale_active = false;
          return false;
        }
      }
      else
        scale_state.array() += limit_rate * (scale.array() - scale_state.array());
      scale = scale_state;
      return true;
    }

    PostureReference(const Model & m, const VectorXd & q0, const std::vector<int> & ids, int iters)
    : model(&m)
    , data(m)
    , frame_ids(ids)
    , iterations(iters)
    {
      const int nv = m.nv;
      q = q0;
      q_nominal = q0;
      q_prev = q0;
      q_next = q0;
      vel.setZero(nv);
      velocity.setZero(nv);
      acceleration.setZero(nv);
      dq.setZero(nv);
      pull.setZero(nv);
      z.setZero(nv);
      frame_jac.setZero(6, nv);
      mass = pinocchio::computeTotalMass(m);
      pinocchio::framesForwardKinematics(m, data, q0);
      for (int fid : ids)
        feet.push_back(data.oMf[fid]);
      allocate();
    }

    /// Size the buffers for the feet and tasks now held, and group the rows in levels.
    void allocate()
    {
      const int nv = model->nv;
      int rows = 6 * static_cast<int>(frame_ids.size()) + 3;
      int level0 = rows;
      for (const StackTask & task : tasks)
      {
        if (task.priority == 0)
          level0 += task.dim;
        rows += task.dim;
      }
      err.setZero(rows);
      rhs.setZero(rows);
      y.setZero(rows);
      jac.setZero(rows, nv);
      gram.setZero(rows, rows);
      llt = Eigen::LLT<MatrixXd>(rows);
      levels.clear();
      if (level0 == rows)
        return; // one level: the damped step
      levels.emplace_back();
      levels.back().rows = level0;
      int offset = level0;
      for (size_t k = 0; k < tasks.size(); ++k)
      {
        if (tasks[k].priority == 0)
          continue;
        if (k == 0 || tasks[k].priority != tasks[k - 1].priority || levels.size() == 1)
        {
          levels.emplace_back();
          levels.back().offset = offset;
        }
        levels.back().rows += tasks[k].dim;
        offset += tasks[k].dim;
      }
      for (StackLevel & level : levels)
      {
        level.a.setZero(level.rows, nv);
        level.pinv.setZero(nv, level.rows);
        level.r.setZero(level.rows);
        level.y.setZero(level.rows);
        level.gram.setZero(level.rows, level.rows);
        level.llt = Eigen::LLT<MatrixXd>(level.rows);
        level.svd = Eigen::JacobiSVD<MatrixXd>(level.rows, nv, Eigen::ComputeThinU | Eigen::ComputeThinV);
        level.eig = Eigen::SelfAdjointEigenSolver<MatrixXd>(level.rows);
      }
    }

    /// A task's rows of err and jac, from data's kinematics (FrameTask.compute, times sqrt(w)).
    void task_rows(const StackTask & task, int offset)
    {
      const Model & m = *model;
      const pinocchio::SE3 & placement = data.oMf[task.frame_id];
      const Vector6 e = StackTask::placement_error(placement, task.reference);
      frame_jac.setZero();
      pinocchio::getFrameJacobian(m, data, task.frame_id, kLWA, frame_jac);
      for (int r = 0; r < task.dim; ++r)
      {
        err[offset + r] = task.sqrt_weight * e[task.rows[r]];
        jac.row(offset + r) = task.sqrt_weight * frame_jac.row(task.rows[r]);
      }
    }

    /// J_G^omega with the feet fixed (wbc.tasks.feet_fixed.feet_fixed_momentum_map's angular
    /// rows) from data's centroidal map and the feet rows of jac, both at q.
    void update_angular_map()
    {
      const int nf = 6 * static_cast<int>(frame_ids.size()), na = model->nv - 6;
      auto jb = jac.topLeftCorner(nf, 6);
      base_gram.noalias() = jb.transpose() * jb;
      base_gram.diagonal().array() += base_damping * base_damping;
      base_map.noalias() = jb.transpose() * jac.topRightCorner(nf, na);
      base_map = base_gram.llt().solve(base_map);
      angular_map = data.Ag.bottomRightCorner(3, na);
      angular_map.noalias() -= data.Ag.bottomLeftCorner<3, 6>() * base_map;
    }

    /// data's kinematics and centroidal map at q (computeCentroidalMap: the joint
    /// placements and Jacobians, the CoM and A_G), unless they are there already: the tick
    /// computes them at the q^d it ends with (for L_d), where the next step starts.
    void kinematics()
    {
      if (!data_at_q)
        pinocchio::computeCentroidalMap(*model, data, cref(q));
      data_at_q = true;
    }

    void linearize(const Eigen::Vector3d & com_target, bool map)
    {
      const Model & m = *model;
      const int nf = 6 * static_cast<int>(frame_ids.size());
      kinematics();
      jac.middleRows<3>(nf) = data.Ag.topRows<3>() / mass; // A_G's linear rows: m J_com
      pinocchio::updateFramePlacements(m, data);
      for (size_t k = 0; k < frame_ids.size(); ++k)
      {
        const int r6 = 6 * static_cast<int>(k);
        const pinocchio::SE3 & placement = data.oMf[frame_ids[k]];
        err.segment<3>(r6) = placement.translation() - feet[k].translation();
        err.segment<3>(r6 + 3) =
          pinocchio::log3(Eigen::Matrix3d(placement.rotation() * feet[k].rotation().transpose()));
        frame_jac.setZero();
        pinocchio::getFrameJacobian(m, data, frame_ids[k], kLWA, frame_jac);
        jac.middleRows<6>(r6) = frame_jac;
      }
      err.segment<3>(nf) = data.com[0] - com_target;
      int offset = nf + 3;
      for (const StackTask & task : tasks)
      {
        task_rows(task, offset);
        offset += task.dim;
      }
      if (map)
        update_angular_map();
    }

    /// a^+ = a^T (a a^T)^-1 by Cholesky when a a^T is well conditioned: its smallest
    /// eigenvalue (estimated from LLT's reciprocal condition number, within a factor of a
    /// few) above kWellPosed times ``floor``. There the pseudo-inverse by SVD, which keeps
    /// every singular value above a cut-off of 1e-10 (squared: 1e-20), is the same to
    /// round-off. The factor is kept (level.chol), a^+ is never formed. False: use the SVD.
    static constexpr double kWellPosed = 1e-12;
    bool cholesky_pinv(StackLevel & level, double floor)
    {
      level.gram.noalias() = level.a * level.a.transpose();
      level.llt.compute(level.gram);
      level.chol = false;
      if (level.llt.info() != Eigen::Success)
        return false;
      const double norm = level.gram.cwiseAbs().colwise().sum().maxCoeff();
      level.chol = level.llt.rcond() * norm > kWellPosed * floor;
      return level.chol;
    }

    /// a^+ by SVD, singular values at or below ``cutoff`` dropped (level.pinv).
    void svd_pinv(StackLevel & level, double cutoff)
    {
      const VectorXd & s = level.svd.singularValues();
      level.pinv.setZero();
      for (Eigen::Index k = 0; k < s.size(); ++k)
        if (s[k] > cutoff)
          level.pinv.noalias() +=
            level.svd.matrixV().col(k) * (level.svd.matrixU().col(k).transpose() / s[k]);
    }

    /// a^+ of the first level: numpy's pinv(J, rcond) (GaussNewtonIK.direction), by
    /// Cholesky where J has full row rank (the feet and the CoM away from singular postures).
    void first_pinv(StackLevel & level)
    {
      if (cholesky_pinv(level, level.a.rowwise().squaredNorm().maxCoeff()))
        return;
      level.svd.compute(level.a, Eigen::ComputeThinU | Eigen::ComputeThinV);
      const VectorXd & s = level.svd.singularValues();
      svd_pinv(level, s.size() ? rcond * s[0] : 0.0);
    }

    /// a^+ of a level below the first: the truncated SVD of GaussNewtonIK._projected_pinv
    /// (singular values at or below rcond sigma_max(J_i) dropped), by Cholesky where a
    /// keeps every direction of J_i well (a level not in conflict with the ones above).
    void projected_pinv(StackLevel & level, const Eigen::Ref<const MatrixXd> & ji)
    {
      if (cholesky_pinv(level, ji.rowwise().squaredNorm().maxCoeff()))
        return;
      level.eig.compute(ji * ji.transpose(), Eigen::EigenvaluesOnly);
      const double top = std::sqrt(std::max(level.eig.eigenvalues().maxCoeff(), 0.0));
      level.svd.compute(level.a, Eigen::ComputeThinU | Eigen::ComputeThinV);
      svd_pinv(level, rcond * top);
    }

    /// z += a^+ r for a solved level.
    void add_pinv(StackLevel & level, const VectorXd & r)
    {
      if (level.chol)
      {
        level.y = level.llt.solve(r);
        z.noalias() += level.a.transpose() * level.y;
      }
      else
        z.noalias() += level.pinv * r;
    }

    /// x a_k^+ for the rows x of a lower level (m_i x m_k), into level k's ``cross``.
    void right_pinv(StackLevel & level, const Eigen::Ref<const MatrixXd> & x)
    {
      if (level.chol)
      {
        level.cross_t.noalias() = level.a * x.transpose();
        level.llt.solveInPlace(level.cross_t);
        level.cross = level.cross_t.transpose();
      }
      else
        level.cross.noalias() = x * level.pinv;
    }

    /// The step of the levels (GaussNewtonIK.direction with several levels), into dq;
    /// pull and the scales are set.
    void hierarchy_step(bool weighted)
    {
      if (weighted)
      {
        jac_scaled.noalias() = jac * scale.asDiagonal();
        z = pull.cwiseQuotient(scale);
      }
      else
        z = pull;
      const MatrixXd & a_all = weighted ? jac_scaled : jac;
      for (size_t i = 0; i < levels.size(); ++i)
      {
        StackLevel & level = levels[i];
        const auto ji = a_all.middleRows(level.offset, level.rows);
        level.r.noalias() = ji * z;
        level.r += err.segment(level.offset, level.rows);
        level.r = -level.r;
        level.a = ji;
        if (i == 0)
          first_pinv(level);
        else
        {
          // a = J_i P_{i-1}, P_{i-1} = I - sum_k a_k^+ a_k (never formed)
          for (size_t k = 0; k < i; ++k)
          {
            right_pinv(levels[k], ji);
            level.a.noalias() -= levels[k].cross * levels[k].a;
          }
          projected_pinv(level, ji);
        }
        add_pinv(level, level.r);
      }
      if (weighted)
        dq = z.cwiseProduct(scale);
      else
        dq = z;
    }

    const VectorXd & update(double time, const Eigen::Vector3d & com)
    {
      const Model & m = *model;
      q_prev = q;
      bool converged = has_target && (com.array() == target.array()).all();
      if (!tasks.empty())
      {
        const double step_dt = has_t ? std::max(time - t, 0.0) : 0.0;
        for (StackTask & task : tasks)
          task.advance(step_dt);
        converged = false;
      }
      const int steps = (converged && residual < converged_residual) ? 0 : iterations;
      if (steps == 0 && angular_at_reference)
        linearize(com, true); // the map at q^d, no step
      for (int i = 0; i < steps; ++i)
      {
        linearize(com, angular_at_reference && i == 0);
        pinocchio::difference(m, q, q_nominal, pull);
        pull *= posture_gain;
        // dq = alpha p + S (J S)^+ (-e - alpha J p); S = I (no scaling) away from the limits
        const bool weighted = column_scales();
        if (!levels.empty())
          hierarchy_step(weighted);
        else
        {
          if (weighted)
            jac_scaled.noalias() = jac * scale.asDiagonal();
          const MatrixXd & a = weighted ? jac_scaled : jac;
          gram.noalias() = a * a.transpose();
          gram.diagonal().array() += damping;
          rhs.noalias() = jac * pull;
          rhs += err;
          rhs = -rhs;
          llt.compute(gram);
          if (llt.info() == Eigen::Success)
            y = llt.solve(rhs);
          else
            y = gram.partialPivLu().solve(rhs);
          dq = pull;
          if (weighted)
            dq.array() += scale.array() * (a.transpose() * y).array();
          else
            dq.noalias() += jac.transpose() * y;
        }
        pinocchio::integrate(m, q, dq, q_next);
        q.swap(q_next);
        data_at_q = false;
        residual = dq.cwiseAbs().maxCoeff();
      }
      target = com;
      has_target = true;
      if (has_t && time > t)
      {
        const double dt = time - t;
        pinocchio::difference(m, q_prev, q, vel);
        vel /= dt;
        if (calls >= 1)
          acceleration = (vel - velocity) / dt;
        else
          acceleration.setZero();
        velocity = vel;
        ++calls;
      }
      t = has_t ? std::max(t, time) : time;
      has_t = true;
      return q;
    }
  };

  class MomentumBalanceKernel
  {
  public:
    /// Args: model (floating base, every joint actuated); contact frame ids; law (0
    /// classical, 1 lemma2, 2 default); welded (no wrench inequality rows).
    MomentumBalanceKernel(const Model & model, const VectorXi & frame_ids, int law, bool welded)
    : model_(model)
    , data_(model)
    , law_(law)
    , welded_(welded)
    {
      if (law < 0 || law > 2)
        throw std::invalid_argument("law must be 0 (classical), 1 (lemma2) or 2 (default)");
      if (model.njoints < 2 || model.joints[1].nv() != 6)
        throw std::invalid_argument("the kernel needs a free-flyer base");
      for (int i = 0; i < frame_ids.size(); ++i)
      {
        if (frame_ids[i] < 0 || frame_ids[i] >= static_cast<int>(model.nframes))
          throw std::invalid_argument("contact frame id out of range");
        frame_ids_.push_back(frame_ids[i]);
      }
      nc_ = static_cast<int>(frame_ids_.size());
      if (nc_ < 1 || nc_ > 2)
        throw std::invalid_argument("one or two contacts");
      nv_ = model.nv;
      nq_ = model.nq;
      na_ = nv_ - 6;
      if (nq_ != na_ + 7)
        throw std::invalid_argument("the kernel needs one configuration coordinate per joint");
      n_ = 6 * nc_;
      mass_ = pinocchio::computeTotalMass(model);
      gravity_wrench_.setZero();
      gravity_wrench_.head<3>() = mass_ * model.gravity.linear();

      zero_.setZero(nv_);
      J_.setZero(n_, nv_);
      frame_jac_.setZero(6, nv_);
      Jdot_v_.setZero(n_);
      rotations_.resize(nc_);
      wrench_map_.setZero(6, n_);
      for (int k = 0; k < nc_; ++k)
        wrench_map_.block<6, 6>(0, 6 * k).setIdentity();
      M_.setZero(nv_, nv_);
      h_.setZero(nv_);
      momentum_.setZero();
      y_.setZero(nv_, n_ + 1);
      jmjh_.setZero(n_, n_ + 1);
      lam_.setZero(n_, na_);
      base_rhs_.setZero(6, na_ + 1);
      bar_.setZero(na_, na_ + 1);
      m_bar_.setZero(na_, na_);
      h_bar_.setZero(na_);
      j_bar_.setZero(n_, na_);
      lw_.setZero(n_, na_);
      gram_.setZero(n_, n_);
      lam_pinv_.setZero(na_, n_);
      lam_rhs_.setZero(n_, n_ + 1);
      post_.setZero(na_, n_ + 1);
      phi_t0_.setZero(na_, n_ + 1);
      qe_.setZero(na_);
      ve_.setZero(na_);
      feedback_.setZero(na_);
      wq_.setZero(na_);
      wv_.setZero(na_);
      wa_.setZero(na_);
      tmp_n_.setZero(n_);
      qa_d_.setZero(na_);
      dqa_d_.setZero(na_);
      ddqa_d_.setZero(na_);
      angular_map_.setZero(3, na_);
      kp_.setZero();
      ki_.setZero();
      posture_kp_.setZero(na_, na_);
      posture_kd_.setZero(na_, na_);
      rates_.setZero(nv_, 2);
      H_.setZero(n_, n_);
      g_.setZero(n_);
      b_.setZero(6);
      f_.setZero(n_);
      tau_.setZero(na_);
    }

    // ------------------------------------------------------------ configuration
    void set_momentum_gains(const MatrixXd & kp, const MatrixXd & ki)
    {
      check_shape(kp, 6, 6, "kp");
      check_shape(ki, 6, 6, "ki");
      kp_ = kp;
      ki_ = ki;
    }

    void set_posture_gains(const MatrixXd & kp, const MatrixXd & kd)
    {
      check_shape(kp, na_, na_, "posture kp");
      check_shape(kd, na_, na_, "posture kd");
      posture_kp_ = kp;
      posture_kd_ = kd;
    }

    /// q^d (nq), and J_G^omega at q^d with the feet fixed (3 x na).
    void set_desired(const VectorXd & q_desired, const MatrixXd & angular_map)
    {
      if (q_desired.size() != nq_)
        throw std::invalid_argument("q_desired must have size nq");
      check_shape(angular_map, 3, na_, "angular map");
      qa_d_ = q_desired.tail(na_);
      angular_map_ = angular_map;
      if (law_ == kDefault)
      {
        reference_ = std::make_unique<PostureReference>(model_, q_desired, frame_ids_, 1);
        configure_reference();
      }
    }

    /// The numerical constants of the Python implementation, its one source: the damping of
    /// the dynamically consistent pseudo-inverse (momentum_balance_controller.PINV_DAMPING),
    /// the QP's "no bound" value (wbc.qp.problem.INFINITY) and the posture reference's
    /// Gauss-Newton damping, convergence residual and posture gain (wbc.tasks.posture_reference,
    /// the controller's own ComConsistentPosture). Call before set_qp().
    void set_numerics(
      double pinv_damping,
      double infinity,
      double gn_damping,
      double gn_converged,
      double posture_gain)
    {
      if (!(pinv_damping >= 0.0) || !(infinity > 0.0) || !(gn_damping >= 0.0)
          || !(gn_converged >= 0.0) || !(posture_gain > 0.0 && posture_gain <= 1.0))
        throw std::invalid_argument(
          "set_numerics: dampings >= 0, infinity > 0, 0 < posture_gain <= 1");
      pinv_damping_ = pinv_damping;
      infinity_ = infinity;
      gn_damping_ = gn_damping;
      gn_converged_ = gn_converged;
      posture_gain_ = posture_gain;
      numerics_set_ = true;
      configure_reference();
    }

    /// The posture reference's joint-limit weighting (GaussNewtonIK's limit_margin and
    /// limit_zone, inverse_kinematics.LIMIT_SCALE_FLOOR): the configuration and velocity
    /// indices of the limited joints, their limits; margin 0 switches it off.
    void set_reference_limits(
      const Eigen::VectorXi & q_index,
      const Eigen::VectorXi & v_index,
      const VectorXd & lower,
      const VectorXd & upper,
      double margin,
      double zone,
      double floor,
      double rate,
      double snap)
    {
      const Eigen::Index n = q_index.size();
      if (v_index.size() != n || lower.size() != n || upper.size() != n)
        throw std::invalid_argument("set_reference_limits: indices and limits of one size");
      for (Eigen::Index k = 0; k < n; ++k)
        if (q_index[k] < 0 || q_index[k] >= model_.nq || v_index[k] < 0
            || v_index[k] >= model_.nv || !(upper[k] > lower[k]))
          throw std::invalid_argument("set_reference_limits: an index or a range is invalid");
      if (!(margin >= 0.0) || !(zone > 0.0) || !(floor > 0.0 && floor <= 1.0)
          || !(rate > 0.0 && rate <= 1.0) || !(snap >= 0.0))
        throw std::invalid_argument(
          "set_reference_limits: margin >= 0, zone > 0, 0 < floor <= 1, 0 < rate <= 1, snap >= 0");
      limit_q_ = q_index;
      limit_v_ = v_index;
      limit_lower_ = lower;
      limit_upper_ = upper;
      limit_margin_ = margin;
      limit_zone_ = zone;
      limit_floor_ = floor;
      limit_rate_ = rate;
      limit_snap_ = snap;
      configure_reference();
    }

    /// BAD_STATE for a base quaternion whose norm is further than this from 1
    /// (wbc.model.robot.QUATERNION_TOLERANCE; the default, infinity, checks nothing).
    void set_quaternion_tolerance(double tolerance)
    {
      if (!(tolerance > 0.0))
        throw std::invalid_argument("set_quaternion_tolerance: tolerance > 0");
      quaternion_tolerance_ = tolerance;
    }

    /// The run-time stack of wbc.controllers.runtime_stack: the feet held (one world
    /// placement per contact of the kernel, in its order), the frame tasks as (frame id,
    /// selected rows of [lin; ang] (ascending), weight, priority, kp, kd), sorted by
    /// priority, GaussNewtonIK's SVD cut-off rcond and wbc.tasks.feet_fixed.BASE_DAMPING.
    /// From then on the angular integral's J_G^omega is taken with the feet fixed at the q^d
    /// each tick starts from (RuntimeStack._angular_map). The tasks' targets and filter
    /// states: set_task_target, set_task_state.
    void set_stack(const bp::list & feet, const bp::list & tasks, double rcond, double base_damping)
    {
      if (!reference_)
        throw std::runtime_error("set_stack needs the default law's reference (set_desired)");
      if (static_cast<int>(bp::len(feet)) != nc_)
        throw std::invalid_argument("set_stack: one foot placement per contact of the kernel");
      if (!(rcond > 0.0) || !(base_damping >= 0.0))
        throw std::invalid_argument("set_stack: rcond > 0, base_damping >= 0");
      std::vector<pinocchio::SE3> placements;
      for (int k = 0; k < nc_; ++k)
        placements.push_back(bp::extract<pinocchio::SE3>(feet[k]));
      std::vector<StackTask> stack;
      int previous = 0;
      for (int k = 0; k < static_cast<int>(bp::len(tasks)); ++k)
      {
        bp::tuple item = bp::extract<bp::tuple>(tasks[k]);
        StackTask task;
        task.frame_id = bp::extract<int>(item[0]);
        const Eigen::VectorXi rows = bp::extract<Eigen::VectorXi>(item[1]);
        const double weight = bp::extract<double>(item[2]);
        task.priority = bp::extract<int>(item[3]);
        task.kp = bp::extract<double>(item[4]);
        task.kd = bp::extract<double>(item[5]);
        bool valid = task.frame_id >= 0 && task.frame_id < static_cast<int>(model_.nframes)
                     && rows.size() >= 1 && rows.size() <= 6 && weight > 0.0
                     && task.priority >= previous && task.kp >= 0.0 && task.kd >= 0.0;
        for (Eigen::Index r = 0; valid && r < rows.size(); ++r)
          valid = rows[r] >= 0 && rows[r] <= 5 && (r == 0 || rows[r] > rows[r - 1]);
        if (!valid)
          throw std::invalid_argument(
            "set_stack: a task needs a frame id in range, 1-6 ascending rows in 0..5, weight > 0, "
            "priorities sorted and >= 0, kp, kd >= 0");
        task.dim = static_cast<int>(rows.size());
        task.rows.head(task.dim) = rows;
        task.sqrt_weight = std::sqrt(weight);
        previous = task.priority;
        stack.push_back(task);
      }
      reference_->feet = placements;
      reference_->tasks = stack;
      reference_->rcond = rcond;
      reference_->base_damping = base_damping;
      reference_->angular_at_reference = true;
      reference_->residual = std::numeric_limits<double>::infinity();
      reference_->allocate();
    }

    /// Task k's target x* (world) and its feed-forward velocity and acceleration (6, LWA).
    void set_task_target(int k, const pinocchio::SE3 & target, const VectorXd & v, const VectorXd & a)
    {
      StackTask & task = stack_task(k);
      if (v.size() != 6 || a.size() != 6 || !v.allFinite() || !a.allFinite())
        throw std::invalid_argument("set_task_target: 6 finite numbers each");
      task.target = target;
      task.target_v = v;
      task.target_a = a;
    }

    /// Task k's filter state (FrameTask: reference, reference_velocity,
    /// reference_acceleration, _error, _error_rate, _last).
    void set_task_state(int k, const pinocchio::SE3 & reference, const VectorXd & ref_v,
                        const VectorXd & ref_a, const VectorXd & e, const VectorXd & de,
                        const pinocchio::SE3 & last_x, const VectorXd & last_v,
                        const VectorXd & last_a)
    {
      StackTask & task = stack_task(k);
      for (const VectorXd * x : {&ref_v, &ref_a, &e, &de, &last_v, &last_a})
        if (x->size() != 6)
          throw std::invalid_argument("set_task_state: vectors of 6");
      task.reference = reference;
      task.ref_v = ref_v;
      task.ref_a = ref_a;
      task.e = e;
      task.de = de;
      task.last_x = last_x;
      task.last_v = last_v;
      task.last_a = last_a;
    }

    /// Task k's filter state, in set_task_state's order.
    bp::tuple task_state(int k)
    {
      const StackTask & task = stack_task(k);
      return bp::make_tuple(task.reference, VectorXd(task.ref_v), VectorXd(task.ref_a),
                            VectorXd(task.e), VectorXd(task.de), task.last_x,
                            VectorXd(task.last_v), VectorXd(task.last_a));
    }

    /// The nominal posture the reference is pulled toward (nq).
    void set_nominal(const VectorXd & q_nominal)
    {
      if (!reference_ || q_nominal.size() != nq_ || !q_nominal.allFinite())
        throw std::invalid_argument("set_nominal: the default law's reference and nq finite numbers");
      reference_->q_nominal = q_nominal;
      reference_->residual = std::numeric_limits<double>::infinity();
    }

    /// The reference's whole state (ComConsistentPosture: q, velocity, acceleration, _t,
    /// _calls, _residual, _target; GaussNewtonIK.scale_state): t or the target NaN when
    /// unset, scales empty where the step is unweighted.
    void set_reference_state(const VectorXd & q, const VectorXd & v, const VectorXd & a, double t,
                             int calls, double residual, const VectorXd & target,
                             const VectorXd & scales)
    {
      if (!reference_ || q.size() != nq_ || v.size() != nv_ || a.size() != nv_
          || target.size() != 3 || (scales.size() != 0 && scales.size() != nv_))
        throw std::invalid_argument("set_reference_state: sizes nq, nv, nv, 3 and nv or 0");
      PostureReference & ref = *reference_;
      ref.q = q;
      ref.data_at_q = false;
      ref.velocity = v;
      ref.acceleration = a;
      ref.has_t = std::isfinite(t);
      ref.t = ref.has_t ? t : 0.0;
      ref.calls = calls;
      ref.residual = residual;
      ref.has_target = target.allFinite();
      if (ref.has_target)
        ref.target = target;
      ref.scale_active = scales.size() == nv_;
      if (ref.scale_active)
        ref.scale_state = scales;
    }

    /// (t, calls, residual, target) of the reference (NaN where unset).
    bp::tuple reference_clock() const
    {
      if (!reference_)
        return bp::make_tuple();
      const double nan = std::numeric_limits<double>::quiet_NaN();
      const PostureReference & ref = *reference_;
      const Eigen::Vector3d target = ref.has_target ? ref.target : Eigen::Vector3d::Constant(nan);
      return bp::make_tuple(ref.has_t ? ref.t : nan, ref.calls, ref.residual, VectorXd(target));
    }

    /// J_G^omega the angular integral used at the last tick (3 x na).
    MatrixXd angular_map() const
    {
      return angular_map_;
    }

    /// Per contact: G_local (r x 6) and its upper bounds (r); the optional torque limits (na
    /// or empty); the QP settings of ContactWrenchQP / ProxQPSolver (max_iter caps proxsuite's
    /// outer loop, max_iter_in its inner loop per outer iteration; eps_infeasible is
    /// proxsuite's eps_primal_inf, see wbc.qp.proxqp_solver.EPS_INFEASIBLE).
    void set_qp(
      const bp::list & g_local,
      const bp::list & upper,
      const VectorXd & torque_limits,
      double regularization,
      int max_iter,
      int max_iter_in,
      double eps_abs,
      double eps_infeasible,
      double tolerance)
    {
      if (!numerics_set_)
        throw std::runtime_error("set_numerics() must be called before set_qp()");
      const int count = static_cast<int>(bp::len(g_local));
      g_local_.clear();
      upper_.clear();
      if (!welded_ && count != nc_)
        throw std::invalid_argument("give one constraint matrix per contact");
      int rows = 0;
      for (int k = 0; k < count && !welded_; ++k)
      {
        MatrixXd g = bp::extract<MatrixXd>(g_local[k]);
        VectorXd u = bp::extract<VectorXd>(upper[k]);
        if (g.cols() != 6 || u.size() != g.rows())
          throw std::invalid_argument("G_local must be (r, 6) with r upper bounds");
        g_local_.push_back(g);
        upper_.push_back(u);
        rows += static_cast<int>(g.rows());
      }
      limits_ = torque_limits.size() > 0;
      if (limits_ && torque_limits.size() != na_)
        throw std::invalid_argument("torque limits must have size na");
      torque_limits_ = torque_limits;
      n_in_ = rows + (limits_ ? na_ : 0);
      active_set_.resize(n_, 6, n_in_, active_set_pivot_);
      regularization_ = regularization;
      max_iter_ = max_iter;
      max_iter_in_ = max_iter_in;
      eps_abs_ = eps_abs;
      eps_infeasible_ = eps_infeasible;
      tolerance_ = tolerance;
      C_.setZero(n_in_, n_);
      cx_.setZero(n_in_);
      l_.setConstant(n_in_, -infinity_);
      u_.setZero(n_in_);
      int offset = 0;
      for (size_t k = 0; k < upper_.size(); ++k)
      {
        u_.segment(offset, upper_[k].size()) = upper_[k];
        offset += static_cast<int>(upper_[k].size());
      }
      reset_qp();
    }

    void reset_qp()
    {
      qp_ = std::make_unique<proxsuite::proxqp::dense::QP<double>>(n_, 6, n_in_);
      qp_->settings.eps_abs = eps_abs_;
      qp_->settings.eps_rel = 0.0;
      qp_->settings.eps_primal_inf = eps_infeasible_;
      qp_->settings.max_iter = max_iter_;
      qp_->settings.max_iter_in = max_iter_in_;
      qp_->settings.verbose = false;
      qp_->settings.compute_timings = false;
      qp_initialized_ = false;
      active_set_.clear();
    }

    /// Try the last solution's active set before proxsuite (ProxQPSolver's active_set;
    /// wbc.qp.active_set.PIVOT_RATIO_MIN). Off until called. Call after set_qp().
    void set_active_set(bool enabled, double pivot_ratio_min)
    {
      if (!(pivot_ratio_min > 0.0 && pivot_ratio_min < 1.0))
        throw std::invalid_argument("pivot_ratio_min must be in (0, 1)");
      active_set_enabled_ = enabled;
      active_set_pivot_ = pivot_ratio_min;
      active_set_.resize(n_, 6, n_in_, pivot_ratio_min);
    }

    /// The CoM reference sampled by compute_sampled() (ComSampler::set; ComReference's
    /// _compiled()): kind "none" leaves the sampling to the caller.
    void set_com_reference(const std::string & kind, const Eigen::Vector3d & origin,
                           const VectorXd & parameters)
    {
      com_sampler_.set(kind, origin, parameters);
    }

    /// (x_d, dx_d, ddx_d) of the reference given to set_com_reference() at t (for tests).
    bp::tuple sample_com(double t) const
    {
      Eigen::Vector3d x, dx, ddx;
      com_sampler_.sample(t, x, dx, ddx);
      return bp::make_tuple(x, dx, ddx);
    }

    /// compute() with the CoM reference sampled here at t (set_com_reference()).
    int compute_sampled(double t, const VectorXd & q, const VectorXd & v, Eigen::Ref<VectorXd> out)
    {
      if (!com_sampler_.active())
        throw std::runtime_error("set_com_reference() has not given a reference to sample");
      com_sampler_.sample(t, sampled_[0], sampled_[1], sampled_[2]);
      return compute(t, q, v, sampled_[0], sampled_[1], sampled_[2], out);
    }

    // ------------------------------------------------------------ the tick
    /// One tick at (t, q, v) with the CoM reference (x_d, dx_d, ddx_d); writes `out`:
    /// [tau (na), f (6 nc), hdot* (6), hdot achieved (6), H~ (6), com (3), com error (3),
    ///  joint error (na), q_a^d (na), dq_a^d (na), solve time, iterations, residual,
    ///  stage times (4)]. Returns a Code.
    int compute(
      double t,
      const VectorXd & q,
      const VectorXd & v,
      const Eigen::Vector3d & x_d,
      const Eigen::Vector3d & dx_d,
      const Eigen::Vector3d & ddx_d,
      Eigen::Ref<VectorXd> out)
    {
      if (q.size() != nq_ || v.size() != nv_ || out.size() != output_size())
        throw std::invalid_argument("wrong q, v or output size");
      if (!qp_)
        throw std::runtime_error("set_qp() was not called");
      if (!q.allFinite() || !v.allFinite() || !x_d.allFinite() || !dx_d.allFinite()
          || !ddx_d.allFinite() || std::abs(q.segment<4>(3).norm() - 1.0) > quaternion_tolerance_)
        return kBadState;
      const auto start = Clock::now();
      x_d_ = x_d;
      update_state(q, v);
      const auto t_dynamics = Clock::now();

      // ---- momentum task (and the default law's postural reference)
      Eigen::Matrix<double, 6, 1> h_d, dh_d, integral;
      h_d.head<3>() = mass_ * dx_d;
      dh_d.head<3>() = mass_ * ddx_d;
      h_d.tail<3>().setZero();
      dh_d.tail<3>().setZero();
      if (reference_)
      {
        const VectorXd & q_d = reference_->update(t, x_d);
        qa_d_ = q_d.tail(na_);
        dqa_d_ = reference_->velocity.tail(na_);
        ddqa_d_ = reference_->acceleration.tail(na_);
        if (reference_->angular_at_reference)
          angular_map_ = reference_->angular_map;
        reference_->kinematics(); // A_G at q^d, in the reference's data
        const auto & ag = reference_->data.Ag;
        rates_.col(0) = reference_->velocity;
        rates_.col(1) = reference_->acceleration;
        Eigen::Matrix<double, 3, 2> angular = ag.bottomRows<3>() * rates_;
        h_d.tail<3>() = angular.col(0);
        dh_d.tail<3>() = angular.col(1);
      }
      error_ = momentum_ - h_d;
      integral.head<3>() = mass_ * (com_ - x_d);
      if (law_ == kClassical)
        integral.tail<3>().setZero();
      else
        integral.tail<3>().noalias() = angular_map_ * (q.tail(na_) - qa_d_);
      hdot_star_ = dh_d - kp_ * error_ - ki_ * integral;

      // ---- J M^-1 [J^T, h] by Pinocchio's sparse Cholesky: Y = M^-1 [J^T, h]
      pinocchio::cholesky::decompose(model_, data_);
      y_.leftCols(n_) = J_.transpose();
      y_.col(n_) = h_;
      pinocchio::cholesky::solve(model_, data_, y_);
      jmjh_.noalias() = J_ * y_;
      lam_ = y_.block(6, 0, na_, n_).transpose(); // Lambda = J M^-1 B, (6 nc, na)

      // ---- Lemma 1: M_bar, h_bar, J_bar
      base_rhs_.leftCols(na_) = M_.topRightCorner(6, na_);
      base_rhs_.col(na_) = h_.head<6>();
      llt6_.compute(M_.topLeftCorner<6, 6>());
      base_rhs_ = llt6_.solve(base_rhs_);
      bar_.leftCols(na_) = M_.bottomRightCorner(na_, na_);
      bar_.col(na_) = h_.tail(na_);
      bar_.noalias() -= M_.topRightCorner(6, na_).transpose() * base_rhs_;
      m_bar_ = bar_.leftCols(na_);
      h_bar_ = bar_.col(na_);
      j_bar_ = J_.rightCols(na_);
      j_bar_.noalias() -= J_.leftCols<6>() * base_rhs_.leftCols(na_);

      // ---- Lambda^+ (M_bar-weighted for the default law), N_Lambda
      // Lambda M_bar = J_bar: with every joint actuated, M^-1 B = [-M_bb^-1 M_ba; I] M_bar^-1
      // (the block inverse of M, M_bar its Schur complement), so Lambda = J M^-1 B =
      // J_bar M_bar^-1. The Python tick forms Lambda M_bar (it also serves passive joints).
      if (law_ == kDefault)
        lw_ = j_bar_;
      else
        lw_ = lam_;
      gram_.noalias() = lw_ * lam_.transpose();
      gram_.diagonal().array() += pinv_damping_;
      llt_gram_.compute(gram_);
      if (llt_gram_.info() == Eigen::Success)
        lam_pinv_ = llt_gram_.solve(lw_).transpose();
      else
        lam_pinv_ = gram_.partialPivLu().solve(lw_).transpose();
      // N_Lambda = I - Lambda^+ Lambda is applied, never formed: N x = x - Lambda^+ (Lambda x).

      // ---- postural task tau0 = c + Psi f
      qe_ = q.tail(na_) - qa_d_;
      ve_ = v.tail(na_) - dqa_d_;
      if (law_ == kClassical)
      {
        feedback_.noalias() = posture_kp_ * qe_;
        feedback_.noalias() += posture_kd_ * ve_;
      }
      else
      {
        // K_p N M_bar qe + K_d N M_bar ve - N M_bar ddq^d
        wq_.noalias() = m_bar_ * qe_;
        wv_.noalias() = m_bar_ * ve_;
        if (reference_)
          wa_.noalias() = m_bar_ * ddqa_d_;
        project(wq_);
        project(wv_);
        feedback_.noalias() = posture_kp_ * wq_;
        feedback_.noalias() += posture_kd_ * wv_;
        if (reference_)
        {
          project(wa_);
          feedback_ -= wa_;
        }
      }
      // [Phi, t0] = Lambda^+ [-J M^-1 J^T, J M^-1 h - Jdot v] + N [Psi, c]
      //           = Lambda^+ ([-J M^-1 J^T, J M^-1 h - Jdot v] - Lambda [Psi, c]) + [Psi, c]
      post_.leftCols(n_) = -j_bar_.transpose();
      post_.col(n_) = h_bar_ - feedback_;
      lam_rhs_.leftCols(n_) = -jmjh_.leftCols(n_);
      lam_rhs_.col(n_) = jmjh_.col(n_) - Jdot_v_;
      lam_rhs_.noalias() -= lam_ * post_;
      phi_t0_ = post_;
      phi_t0_.noalias() += lam_pinv_ * lam_rhs_;
      const auto t_assembly = Clock::now();

      // ---- the contact-wrench QP
      auto phi = phi_t0_.leftCols(n_);
      auto t0 = phi_t0_.col(n_);
      H_.noalias() = 2.0 * phi.transpose() * phi;
      H_.diagonal().array() += 2.0 * regularization_;
      g_.noalias() = 2.0 * phi.transpose() * t0;
      int offset = 0;
      for (size_t k = 0; k < g_local_.size(); ++k)
      {
        const MatrixXd & g = g_local_[k];
        const int r = static_cast<int>(g.rows());
        const Eigen::Matrix3d rt = rotations_[k].transpose();
        C_.block(offset, 6 * k, r, 3).noalias() = g.leftCols<3>() * rt;
        C_.block(offset, 6 * k + 3, r, 3).noalias() = g.rightCols<3>() * rt;
        offset += r;
      }
      if (limits_)
      {
        C_.bottomRows(na_) = phi;
        l_.tail(na_) = -torque_limits_ - t0;
        u_.tail(na_) = torque_limits_ - t0;
      }
      b_ = hdot_star_ - gravity_wrench_;
      if (!problem_is_valid())
      {
        write(out, start, t_dynamics, t_assembly, Clock::now(), 0.0, 0, 0.0);
        return kBadData;
      }
      const auto qp_start = Clock::now();
      double residual = 0.0;
      const bool shortcut = solve_qp(residual);
      const double solve_time = seconds(qp_start, Clock::now());
      const int iterations = shortcut ? 0 : static_cast<int>(qp_->results.info.iter);
      const bool found =
        f_.allFinite()
        && (shortcut
            || (qp_->results.info.status == proxsuite::proxqp::QPSolverOutput::PROXQP_SOLVED
                && residual <= tolerance_));
      if (found && !shortcut && active_set_enabled_)
        active_set_.guess(qp_->results.z, eps_abs_);
      const auto t_qp = Clock::now();
      int code = kOk;
      if (!found)
      {
        status_name_ = f_.allFinite() ? solver_status_name() : "NON_FINITE";
        reset_qp();
        code = kNotFound;
      }
      else
      {
        tau_ = t0;
        tau_.noalias() += phi * f_;
        if (!tau_.allFinite())
          code = kNonFinite;
      }
      write(out, start, t_dynamics, t_assembly, t_qp, solve_time, iterations, residual);
      return code;
    }

    /// The irreducible C++ work of a tick, for benchmarks: computeAllTerms, the feet
    /// kinematics (Jacobians, drifts, placements) and a warm re-solve of the last tick's QP,
    /// as the tick solves it (active_set: the last active set first, proxsuite when it
    /// fails) or by proxsuite alone (the floor as issues #7 and #15 defined it). Leaves the
    /// controller's state changed: time it on a kernel of its own.
    void floor_work(const VectorXd & q, const VectorXd & v, bool active_set)
    {
      if (q.size() != nq_ || v.size() != nv_ || !qp_initialized_)
        throw std::invalid_argument("floor_work needs q, v of the right size after a tick");
      update_state(q, v);
      if (active_set)
      {
        double residual = 0.0;
        solve_qp(residual);
      }
      else
      {
        qp_->update(H_, g_, wrench_map_, b_, C_, l_, u_);
        qp_->solve();
      }
    }

    /// The hard QP of the data in place, warm: the last solution's active set first
    /// (wbc/qp/active_set.py; ProxQPSolver.solve), proxsuite when the check fails. f_ and
    /// the primal residual are set; true when the active set gave the answer (proxsuite's
    /// status is then not this tick's).
    bool solve_qp(double & residual)
    {
      residual = std::numeric_limits<double>::infinity();
      bool shortcut = false;
      if (active_set_.check(H_, g_, wrench_map_, b_, C_, l_, u_, eps_abs_))
      {
        residual = primal_residual(active_set_.x);
        shortcut = residual <= tolerance_;
      }
      if (shortcut)
      {
        f_ = active_set_.x;
        qp_->results.x = active_set_.x; // proxsuite's next warm start
        qp_->results.y = active_set_.y;
        qp_->results.z = active_set_.z;
        active_set_.guess(active_set_.z, eps_abs_);
        return true;
      }
      if (!qp_initialized_)
      {
        qp_->settings.initial_guess = proxsuite::proxqp::InitialGuessStatus::NO_INITIAL_GUESS;
        qp_->init(H_, g_, wrench_map_, b_, C_, l_, u_);
        qp_initialized_ = true;
        qp_->solve();
        qp_->settings.initial_guess =
          proxsuite::proxqp::InitialGuessStatus::WARM_START_WITH_PREVIOUS_RESULT;
      }
      else
      {
        qp_->update(H_, g_, wrench_map_, b_, C_, l_, u_);
        qp_->solve();
      }
      f_ = qp_->results.x;
      if (f_.allFinite())
        residual = primal_residual(f_);
      return false;
    }

    // ------------------------------------------------------------ inspection
    int output_size() const
    {
      return na_ + n_ + 6 + 6 + 6 + 3 + 3 + na_ + na_ + na_ + 3 + 4;
    }

    /// (H, g, A, b, C, l, u) of the last tick's hard problem (copies).
    bp::tuple problem() const
    {
      return bp::make_tuple(H_, g_, MatrixXd(wrench_map_), b_, C_, l_, u_);
    }

    /// (Phi, t0) of the last tick: tau = Phi f + t0.
    bp::tuple torque_map() const
    {
      return bp::make_tuple(MatrixXd(phi_t0_.leftCols(n_)), VectorXd(phi_t0_.col(n_)));
    }

    /// (q^d, nu^d, dnu^d) of the default law's postural reference, or None.
    bp::object posture_reference() const
    {
      if (!reference_)
        return bp::object();
      return bp::make_tuple(reference_->q, reference_->velocity, reference_->acceleration);
    }

    /// The reference's filtered limit weights (GaussNewtonIK.scale_state, nv), or None
    /// where the step is unweighted.
    bp::object reference_scales() const
    {
      if (!reference_ || !reference_->scale_active)
        return bp::object();
      return bp::object(reference_->scale_state);
    }

    /// X (6 x 6 nc): hdot = X f + (m g, 0) at the last tick.
    MatrixXd wrench_map() const
    {
      return wrench_map_;
    }

    std::string status_name() const
    {
      return status_name_;
    }

    /// Change the iteration cap (resets the warm start).
    void set_qp_max_iter(int max_iter)
    {
      max_iter_ = max_iter;
      reset_qp();
    }

  private:
    StackTask & stack_task(int k)
    {
      if (!reference_ || k < 0 || k >= static_cast<int>(reference_->tasks.size()))
        throw std::out_of_range("no stack task of that index");
      return reference_->tasks[static_cast<size_t>(k)];
    }

    /// Give the posture reference (rebuilt by set_desired) the numerics of set_numerics.
    void configure_reference()
    {
      if (!reference_)
        return;
      reference_->damping = gn_damping_;
      reference_->converged_residual = gn_converged_;
      reference_->posture_gain = posture_gain_;
      reference_->limit_q = limit_q_;
      reference_->limit_v = limit_v_;
      reference_->limit_lower = limit_lower_;
      reference_->limit_upper = limit_upper_;
      reference_->limit_margin = limit_margin_;
      reference_->limit_zone = limit_zone_;
      reference_->limit_floor = limit_floor_;
      reference_->limit_rate = limit_rate_;
      reference_->limit_snap = limit_snap_;
    }

    /// x <- N_Lambda x = x - Lambda^+ (Lambda x).
    void project(VectorXd & x)
    {
      tmp_n_.noalias() = lam_ * x;
      x.noalias() -= lam_pinv_ * tmp_n_;
    }

    static void check_shape(const MatrixXd & m, Eigen::Index r, Eigen::Index c, const char * what)
    {
      if (m.rows() != r || m.cols() != c)
        throw std::invalid_argument(std::string(what) + " has the wrong shape");
    }

    void update_state(const VectorXd & q, const VectorXd & v)
    {
      // computeAllTerms leaves data_.a at a(q, v, 0) (its RNEA pass for nle runs with zero
      // acceleration), which the feet's classical accelerations J̇ν need: no second
      // kinematic pass (the Python tick makes one: ControllerState.update; the kernel's
      // lockstep tests compare the two)
      pinocchio::computeAllTerms(model_, data_, cref(q), cref(v));
      pinocchio::updateFramePlacements(model_, data_);
      M_ = data_.M;
      M_.triangularView<Eigen::StrictlyLower>() = M_.transpose();
      h_ = data_.nle;
      com_ = data_.com[0];
      momentum_.noalias() = data_.Ag * v;
      for (int k = 0; k < nc_; ++k)
      {
        const int fid = frame_ids_[k], r6 = 6 * k;
        frame_jac_.setZero();
        pinocchio::getFrameJacobian(model_, data_, fid, kLWA, frame_jac_);
        J_.middleRows<6>(r6) = frame_jac_;
        Jdot_v_.segment<6>(r6) =
          pinocchio::getFrameClassicalAcceleration(model_, data_, fid, kLWA).toVector();
        const pinocchio::SE3 & placement = data_.oMf[fid];
        rotations_[k] = placement.rotation();
        const Eigen::Vector3d r = placement.translation() - com_;
        auto s = wrench_map_.block<3, 3>(3, r6);
        s << 0.0, -r.z(), r.y(), r.z(), 0.0, -r.x(), -r.y(), r.x(), 0.0;
      }
    }

    bool problem_is_valid() const
    {
      const double total = H_.sum() + g_.sum() + b_.sum() + C_.sum() + wrench_map_.sum();
      if (!std::isfinite(total))
        return false;
      return (l_.array() <= u_.array()).all();
    }

    std::string solver_status_name() const
    {
      using proxsuite::proxqp::QPSolverOutput;
      switch (qp_->results.info.status)
      {
      case QPSolverOutput::PROXQP_SOLVED:
        return "RESIDUAL_TOO_LARGE";
      case QPSolverOutput::PROXQP_MAX_ITER_REACHED:
        return "PROXQP_MAX_ITER_REACHED";
      case QPSolverOutput::PROXQP_PRIMAL_INFEASIBLE:
        return "PROXQP_PRIMAL_INFEASIBLE";
      case QPSolverOutput::PROXQP_DUAL_INFEASIBLE:
        return "PROXQP_DUAL_INFEASIBLE";
      default:
        return "PROXQP_NOT_SOLVED";
      }
    }

    /// Largest |A f - b| or violation of l <= C f <= u (Problem.equality_residual and
    /// inequality_violation).
    double primal_residual(const VectorXd & f)
    {
      double residual = (wrench_map_ * f - b_).cwiseAbs().maxCoeff();
      if (n_in_ > 0)
      {
        cx_.noalias() = C_ * f;
        residual = std::max(residual, std::max(0.0, (l_ - cx_).maxCoeff()));
        residual = std::max(residual, std::max(0.0, (cx_ - u_).maxCoeff()));
      }
      return residual;
    }

    void write(
      Eigen::Ref<VectorXd> out,
      Clock::time_point start,
      Clock::time_point t_dynamics,
      Clock::time_point t_assembly,
      Clock::time_point t_qp,
      double solve_time,
      int iterations,
      double residual)
    {
      Eigen::Index i = 0;
      auto put = [&](const auto & x) {
        out.segment(i, x.size()) = x;
        i += x.size();
      };
      put(tau_);
      put(f_);
      put(hdot_star_);
      Eigen::Matrix<double, 6, 1> achieved = wrench_map_ * f_ + gravity_wrench_;
      put(achieved);
      put(error_);
      put(com_);
      put(Eigen::Vector3d(com_ - x_d_));
      put(qe_);
      put(qa_d_);
      put(dqa_d_);
      out[i++] = solve_time;
      out[i++] = iterations;
      out[i++] = residual;
      const auto end = Clock::now();
      out[i++] = seconds(start, t_dynamics);
      out[i++] = seconds(t_dynamics, t_assembly);
      out[i++] = seconds(t_assembly, t_qp);
      out[i++] = seconds(t_qp, end);
    }

    const Model & model_;
    Data data_;
    int law_;
    bool welded_;
    std::vector<int> frame_ids_;
    int nc_ = 0, nv_ = 0, nq_ = 0, na_ = 0, n_ = 0;
    double mass_ = 0.0;
    Eigen::Matrix<double, 6, 1> gravity_wrench_, momentum_, error_, hdot_star_, b_;
    Eigen::Vector3d com_, x_d_ = Eigen::Vector3d::Zero();
    VectorXd zero_, Jdot_v_, h_, h_bar_, qe_, ve_, wq_, wv_, wa_, tmp_n_, feedback_, qa_d_, dqa_d_, ddqa_d_;
    VectorXd g_, f_, tau_, l_, u_;
    VectorXd torque_limits_, cx_;
    MatrixXd J_, M_, y_, jmjh_, lam_, base_rhs_, bar_, m_bar_, j_bar_, lw_, gram_, lam_pinv_;
    MatrixXd lam_rhs_, post_, phi_t0_, angular_map_, posture_kp_, posture_kd_;
    MatrixXd rates_, H_, C_, wrench_map_;
    Eigen::Matrix<double, 6, Eigen::Dynamic> frame_jac_;
    std::vector<Eigen::Matrix3d> rotations_;
    Eigen::Matrix<double, 6, 6> kp_, ki_;
    Eigen::LLT<Eigen::Matrix<double, 6, 6>> llt6_;
    Eigen::LLT<MatrixXd> llt_gram_;
    std::unique_ptr<PostureReference> reference_;
    std::vector<MatrixXd> g_local_;
    std::vector<VectorXd> upper_;
    int n_in_ = 0, max_iter_ = 0, max_iter_in_ = 0;
    bool numerics_set_ = false;
    double pinv_damping_ = 0.0, infinity_ = 0.0;
    double quaternion_tolerance_ = std::numeric_limits<double>::infinity();
    double gn_damping_ = 0.0, gn_converged_ = 0.0, posture_gain_ = 1.0;
    Eigen::VectorXi limit_q_, limit_v_;
    VectorXd limit_lower_, limit_upper_;
    double limit_margin_ = 0.0, limit_zone_ = 1.0, limit_floor_ = 1.0;
    double limit_rate_ = 1.0, limit_snap_ = 0.0;
    bool limits_ = false, qp_initialized_ = false;
    double regularization_ = 0.0, eps_abs_ = 0.0, eps_infeasible_ = 0.0, tolerance_ = 0.0;
    std::unique_ptr<proxsuite::proxqp::dense::QP<double>> qp_;
    ActiveSetCheck active_set_;
    ComSampler com_sampler_;
    Eigen::Vector3d sampled_[3];
    bool active_set_enabled_ = false;
    // PIVOT_RATIO_MIN, from set_active_set(), which alone enables the guesses that use it
    double active_set_pivot_ = 0.0;
    std::string status_name_ = "PROXQP_SOLVED";
  };

} // namespace wbc

void wbc_expose_momentum_balance()
{
  using wbc::MomentumBalanceKernel;
  // The codes Python reads (wbc.controllers.momentum_balance_controller): defined here only.
  bp::enum_<wbc::Code>("Code")
    .value("OK", wbc::kOk)
    .value("NOT_FOUND", wbc::kNotFound)
    .value("BAD_DATA", wbc::kBadData)
    .value("NON_FINITE", wbc::kNonFinite)
    .value("BAD_STATE", wbc::kBadState);
  bp::enum_<wbc::Law>("Law")
    .value("classical", wbc::kClassical)
    .value("lemma2", wbc::kLemma2)
    .value("default", wbc::kDefault);
  bp::class_<MomentumBalanceKernel, boost::noncopyable>(
    "MomentumBalanceKernel",
    "The compiled momentum-balancing tick (see wbc/controllers/momentum_balance_kernel.cpp).",
    bp::init<const pinocchio::Model &, const Eigen::VectorXi &, int, bool>(
      bp::args("self", "model", "frame_ids", "law", "welded"))[bp::with_custodian_and_ward<1, 2>()])
    .def("set_momentum_gains", &MomentumBalanceKernel::set_momentum_gains)
    .def("set_posture_gains", &MomentumBalanceKernel::set_posture_gains)
    .def("set_desired", &MomentumBalanceKernel::set_desired)
    .def("set_numerics", &MomentumBalanceKernel::set_numerics)
    .def("set_reference_limits", &MomentumBalanceKernel::set_reference_limits)
    .def("set_qp", &MomentumBalanceKernel::set_qp)
    .def("set_active_set", &MomentumBalanceKernel::set_active_set)
    .def("reset_qp", &MomentumBalanceKernel::reset_qp)
    .def("set_qp_max_iter", &MomentumBalanceKernel::set_qp_max_iter)
    .def("compute", &MomentumBalanceKernel::compute)
    .def("compute_sampled", &MomentumBalanceKernel::compute_sampled)
    .def("set_com_reference", &MomentumBalanceKernel::set_com_reference)
    .def("sample_com", &MomentumBalanceKernel::sample_com)
    .def("floor_work", &MomentumBalanceKernel::floor_work)
    .def("output_size", &MomentumBalanceKernel::output_size)
    .def("problem", &MomentumBalanceKernel::problem)
    .def("torque_map", &MomentumBalanceKernel::torque_map)
    .def("posture_reference", &MomentumBalanceKernel::posture_reference)
    .def("reference_scales", &MomentumBalanceKernel::reference_scales)
    .def("wrench_map", &MomentumBalanceKernel::wrench_map)
    .def("set_quaternion_tolerance", &MomentumBalanceKernel::set_quaternion_tolerance)
    .def("set_stack", &MomentumBalanceKernel::set_stack)
    .def("set_task_target", &MomentumBalanceKernel::set_task_target)
    .def("set_task_state", &MomentumBalanceKernel::set_task_state)
    .def("task_state", &MomentumBalanceKernel::task_state)
    .def("set_nominal", &MomentumBalanceKernel::set_nominal)
    .def("set_reference_state", &MomentumBalanceKernel::set_reference_state)
    .def("reference_clock", &MomentumBalanceKernel::reference_clock)
    .def("angular_map", &MomentumBalanceKernel::angular_map)
    .def("status_name", &MomentumBalanceKernel::status_name);
}
