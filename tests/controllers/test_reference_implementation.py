"""The controller's tick against a plain reference implementation written from the formulas.

The controller is optimized (preallocated buffers, one factorization per quantity, Pinocchio's
C++ algebra); this file keeps a slow, readable tick written from the module docstring of
:mod:`wbc.controllers.momentum_balance_controller` and the README's "The controller":

* the state from ``pin.crba`` / ``pin.rnea`` / frame Jacobians / ``computeCentroidalMap`` in a
  data of its own; M̄, h̄, J̄ from Lemma 1's Schur complement;
* Λ = J M⁻¹ B, its inverse (plain damped Λᵀ (Λ Λᵀ + λ² I)⁻¹ for ``classical`` / ``lemma2``,
  M̄_a-weighted for ``default``, truncated SVD with elastic joints), N_Λ = I − Λ⁺ Λ;
* the posture τ₀ = c + Ψ f of each law; the ``default`` law's CoM-consistent postural
  reference is re-implemented (one Gauss–Newton step per tick, finite-difference rates) and
  compared on its own (see POSTURE_Q_TOLERANCE), the tick being computed from the
  controller's reference;
* Φ = −Λ⁺ J M⁻¹ Jᵀ + N_Λ Ψ and t₀ = Λ⁺ (J M⁻¹ h − J̇ν) + N_Λ c;
* the QP solved here: a cold proxsuite solve at tight tolerance gives the active set, then
  the KKT system of the equalities and active rows is solved exactly (numpy).

States are recorded along closed-loop runs (simulator, CoM sinusoid). Compared on each:

1. the affine torque map at the controller's own wrenches: τ_ctrl = Φ_ref f_ctrl + t₀_ref to
   1e-9 relative to max |τ| (this is where the optimizations live; it does not depend on the
   QP tolerance);
2. the QP the controller posed (H, g, A, b, C, l, u) against the reference's, to 1e-9;
3. the torques themselves, τ_ctrl against τ_ref = Φ_ref f_ref + t₀_ref with the reference's
   exact QP solution, to 1e-9 relative. This one is bounded by the controller's QP tolerance
   (proxsuite stops at eps_abs = 1e-9 on the KKT residuals, and the cost has curvature only
   2ε = 2e-5 along some wrench directions): we measured ≤ 1.5e-10 on these runs, but up to
   5e-8 on a run that drifts towards divergence (large, fast-changing wrenches). Checks 1 and
   2 (≈ 1e-13 measured) are the ones that do not depend on the solver's tolerance.

Across OpenBLAS's Haswell and Sandybridge kernels and proxsuite's AVX2 and SSE2 builds the
worst ratios to these tolerances stayed put (two feet, default and classical laws, 500 ticks):
check 1 6e-4, check 2 6e-4, check 3 0.076, the postural reference 0.07–0.09.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin
import proxsuite
import pytest

import wbc
from wbc.controllers import momentum_balance
from wbc.model.elastic import SeriesElastic
from wbc.references import Sinusoid
from wbc.simulation.simulator import Simulator
from wbc.tasks.posture_reference import POSTURE_GAIN

LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
PINV_DAMPING = 1e-10  # λ² of the damped inverses (module docstring of the controller)
BASE_DAMPING = 1e-6  # λ of the feet-fixed base velocity map (wbc.tasks.feet_fixed)
MAP_TOLERANCE = 1e-9  # affine map and QP data, relative
QP_TOLERANCE = 1e-9  # torques with the QP solved independently, relative
DT = 1e-3  # the simulator's time step [s]
POSTURE_Q_TOLERANCE = 1e-12
"""On q^d [rad]. The reference is iterated (one Gauss–Newton step per tick, warm-started), so
round-off accumulates along the run: two implementations differ by ≈ 3e-14 rad after 500
ticks. Its rates are finite differences over dt, ν^d to tolerance/dt and ν̇^d to tolerance/dt²
(≈ 1e-7 rad/s² measured): the second difference turns round-off in q^d into ≈ 1e-9 of the
torques, so the tick is compared at the controller's own (q^d, ν^d, ν̇^d)."""
ONE, TWO = ("l_sole",), ("l_sole", "r_sole")


@pytest.fixture(scope="module")
def icub():
    return wbc.load_robot("icub", geometry=False)


@pytest.fixture(scope="module")
def icub_elastic():
    names = [j for j in wbc.load_robot("icub", geometry=False).actuated_joints]
    pitch = [j for j in names if "ankle_pitch" in j]
    return wbc.load_robot(
        "icub",
        elastic=[SeriesElastic(j, stiffness=5000.0, damping=0.02 * 5000.0**0.5) for j in pitch],
        geometry=False,
    )


# --------------------------------------------------------------------------- reference
def plain_state(robot, contacts, q, v):
    """Everything one tick needs at (q, ν), from Pinocchio's basic algorithms."""
    model, data = robot.model, robot.model.createData()
    nv, zero = robot.nv, np.zeros(robot.nv)
    mass = pin.crba(model, data, q)
    mass = np.triu(mass) + np.triu(mass, 1).T
    bias = pin.rnea(model, data, q, v, zero) - robot.elastic_torque(q, v)
    pin.forwardKinematics(model, data, q, v, zero)
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    ids = [robot.frame_id(c) for c in contacts]
    jac = np.vstack([pin.getFrameJacobian(model, data, i, LWA) for i in ids])
    drift = np.concatenate(
        [pin.getFrameClassicalAcceleration(model, data, i, LWA).vector for i in ids]
    )
    positions = [data.oMf[i].translation.copy() for i in ids]
    rotations = [data.oMf[i].rotation.copy() for i in ids]
    com = pin.centerOfMass(model, robot.model.createData(), q)
    ag = pin.computeCentroidalMap(model, robot.model.createData(), q)
    wrench_map = np.zeros((6, 6 * len(contacts)))
    for k, p in enumerate(positions):
        wrench_map[:, 6 * k : 6 * k + 6] = np.eye(6)
        wrench_map[3:, 6 * k : 6 * k + 3] = pin.skew(p - com)
    assert mass.shape == (nv, nv)
    return {
        "M": mass,
        "h": bias,
        "J": jac,
        "Jdot_v": drift,
        "com": com,
        "momentum": ag @ v,
        "X": wrench_map,
        "rotations": rotations,
    }


def feet_fixed_angular_map(robot, contacts, q):
    """J_G^ω with the base moving as the damped least-squares solution of the feet rows."""
    st = plain_state(robot, contacts, q, np.zeros(robot.nv))
    ag = pin.computeCentroidalMap(robot.model, robot.model.createData(), q)
    jb, jj = st["J"][:, :6], st["J"][:, 6:]
    base = -np.linalg.solve(jb.T @ jb + BASE_DAMPING**2 * np.eye(6), jb.T @ jj)
    return (ag[:, 6:] + ag[:, :6] @ base)[3:]


class PlainPostureReference:
    """q^d(t) nearest the nominal posture with the feet in place and the CoM at the target."""

    def __init__(self, robot, q_nominal, contacts):
        self.robot, self.contacts = robot, contacts
        self.q_nominal = q_nominal.copy()
        self.q = q_nominal.copy()
        data = robot.model.createData()
        pin.framesForwardKinematics(robot.model, data, q_nominal)
        self.feet = [data.oMf[robot.frame_id(c)].copy() for c in contacts]
        self.free = np.setdiff1d(np.arange(robot.nv), robot.elastic_v)
        self.velocity = np.zeros(robot.nv)
        self.acceleration = np.zeros(robot.nv)
        self.t = None
        self.target = None
        self.residual = np.inf
        self.rates = 0

    def update(self, t, target):
        model, data = self.robot.model, self.robot.model.createData()
        q_prev = self.q.copy()
        converged = self.target is not None and np.array_equal(target, self.target)
        if not (converged and self.residual < 1e-12):
            pin.computeJointJacobians(model, data, self.q)
            pin.updateFramePlacements(model, data)
            err, rows = [], []
            for c, foot in zip(self.contacts, self.feet, strict=True):
                fid = self.robot.frame_id(c)
                placement = data.oMf[fid]
                err += [placement.translation - foot.translation]
                err += [pin.log3(placement.rotation @ foot.rotation.T)]
                rows.append(pin.getFrameJacobian(model, data, fid, LWA))
            err.append(pin.centerOfMass(model, data, self.q) - target)
            rows.append(pin.jacobianCenterOfMass(model, data, self.q))
            jac = np.vstack(rows)[:, self.free]
            e = np.concatenate(err)
            # the pull toward the nominal posture, with its gain α (plain Gauss–Newton flips
            # past a 3.4 cm CoM offset on two feet: wbc.tasks.posture_reference.POSTURE_GAIN)
            pull = POSTURE_GAIN * pin.difference(model, self.q, self.q_nominal)[self.free]
            gram = jac @ jac.T + 1e-12 * np.eye(jac.shape[0])
            dq = np.zeros(self.robot.nv)
            dq[self.free] = pull + jac.T @ np.linalg.solve(gram, -e - jac @ pull)
            self.q = pin.integrate(model, self.q, dq)
            self.residual = np.abs(dq).max()
        self.target = target.copy()
        if self.t is not None and t > self.t:
            dt = t - self.t
            velocity = pin.difference(model, q_prev, self.q) / dt
            self.acceleration = (
                (velocity - self.velocity) / dt if self.rates >= 1 else 0 * velocity
            )
            self.velocity = velocity
            self.rates += 1
        self.t = t if self.t is None else max(self.t, t)
        return self.q


@dataclass
class PlainTick:
    tau_map: tuple[np.ndarray, np.ndarray]  # (Φ, t₀)
    qp: dict[str, np.ndarray]


class PlainController:
    """One tick of the momentum-based balancing controller, written from the formulas.

    Configuration (gains, references, contact constraints) is read from the controller under
    test; every computation on the state is done here.
    """

    def __init__(self, ctrl):
        self.ctrl, self.robot, self.law = ctrl, ctrl.robot, ctrl.law
        robot = self.robot
        self.contacts = ctrl.contacts
        self.act = robot.actuated_v
        self.joints_q = np.array(
            [robot.model.joints[j].idx_q for j in range(2, robot.model.njoints)]
        )
        self.q_desired = ctrl.q_desired
        self.angular_map = feet_fixed_angular_map(robot, self.contacts, self.q_desired)
        self.passive = min(len(robot.elastic_joints), 6 * len(self.contacts))

    def momentum_rate_desired(self, st, t, q, posture):
        ctrl, m = self.ctrl, self.robot.mass
        x_d, dx_d, ddx_d = ctrl.com_reference.sample(t)
        h_d = np.r_[m * dx_d, np.zeros(3)]
        dh_d = np.r_[m * ddx_d, np.zeros(3)]
        qj_d = self.q_desired[self.joints_q]
        if self.law == "default":
            q_d, dq_d, ddq_d = posture
            qj_d = q_d[self.joints_q]
            ag = pin.computeCentroidalMap(self.robot.model, self.robot.model.createData(), q_d)
            h_d[3:], dh_d[3:] = ag[3:] @ dq_d, ag[3:] @ ddq_d
            qa_d, dqa_d = q_d[self.robot.actuated_q], dq_d[self.act]
            ddqa_d = ddq_d[self.act]
        else:
            qa_d, dqa_d, ddqa_d = (
                self.q_desired[self.robot.actuated_q],
                np.zeros(self.robot.na),
                None,
            )
        integral = np.r_[m * (st["com"] - x_d), np.zeros(3)]
        if self.law != "classical":
            integral[3:] = self.angular_map @ (q[self.joints_q] - qj_d)
        task = ctrl.momentum_task
        hdot = dh_d - task.kp @ (st["momentum"] - h_d) - task.ki @ integral
        return hdot, qa_d, dqa_d, ddqa_d

    def tick(self, t, q, v, posture=None):
        """Φ, t₀ and the QP at (t, q, ν); ``posture``: (q^d, ν^d, ν̇^d) for ``default``."""
        robot, ctrl, act = self.robot, self.ctrl, self.act
        st = plain_state(robot, self.contacts, q, v)
        hdot, qa_d, dqa_d, ddqa_d = self.momentum_rate_desired(st, t, q, posture)
        mass, bias, jac = st["M"], st["h"], st["J"]
        m_inv = np.linalg.inv(mass)
        lam = (jac @ m_inv)[:, act]  # Λ = J M⁻¹ B
        # Lemma 1: M̄ = M_jj − M_jb M_bb⁻¹ M_bj, h̄, J̄ likewise, over the actuated joints
        aj = act - 6
        m_bb, m_bj = mass[:6, :6], mass[:6, 6:]
        m_bar = (mass[6:, 6:] - m_bj.T @ np.linalg.inv(m_bb) @ m_bj)[np.ix_(aj, aj)]
        h_bar = (bias[6:] - m_bj.T @ np.linalg.inv(m_bb) @ bias[:6])[aj]
        j_bar = (jac[:, 6:] - jac[:, :6] @ np.linalg.inv(m_bb) @ m_bj)[:, aj]
        na, nf = robot.na, jac.shape[0]
        weight = m_bar if self.law == "default" else np.eye(na)
        consistency = None
        if self.passive:
            chol = np.linalg.cholesky(weight)
            u, s, vt = np.linalg.svd(lam @ chol)
            r = nf - self.passive
            lam_pinv = chol @ vt[:r].T @ np.diag(1 / s[:r]) @ u[:, :r].T
            # wrenches only the passive joints could produce are excluded:
            # P_⊥ (J M⁻¹ (h − Jᵀ f) − J̇ν) = 0, P_⊥ = I − U_r U_rᵀ (unique, unlike U_⊥)
            p_perp = np.eye(nf) - u[:, :r] @ u[:, :r].T
            consistency = (
                p_perp @ jac @ m_inv @ jac.T,
                p_perp @ (jac @ m_inv @ bias - st["Jdot_v"]),
            )
        else:
            lam_pinv = (
                weight @ lam.T @ np.linalg.inv(lam @ weight @ lam.T + PINV_DAMPING * np.eye(nf))
            )
        null = np.eye(na) - lam_pinv @ lam
        q_err = q[robot.actuated_q] - qa_d
        v_err = v[act] - dqa_d
        posture = ctrl.posture_task
        if self.law == "classical":
            u0 = -posture.kp @ q_err - posture.kd @ v_err
        else:
            u0 = -posture.kp @ null @ m_bar @ q_err - posture.kd @ null @ m_bar @ v_err
            if ddqa_d is not None:
                u0 = u0 + null @ m_bar @ ddqa_d
        c, psi = h_bar + u0, -j_bar.T
        phi = -lam_pinv @ jac @ m_inv @ jac.T + null @ psi
        t0 = lam_pinv @ (jac @ m_inv @ bias - st["Jdot_v"]) + null @ c
        return PlainTick((phi, t0), self.qp_data(phi, t0, st, hdot, consistency))

    def qp_data(self, phi, t0, st, hdot, consistency):
        """min ‖Φ f + t₀‖² + ε ‖f‖² s.t. X f = Ḣ* − (m g, 0), G_k blkdiag(Rᵀ, Rᵀ) f_k ≤ h_k."""
        ctrl, nf = self.ctrl, phi.shape[1]
        eps = ctrl.qp.regularization
        gravity = np.r_[self.robot.mass * self.robot.gravity, np.zeros(3)]
        rows, upper = [], []
        for k, cons in enumerate(ctrl.qp.constraints):
            rt = st["rotations"][k].T
            block = np.zeros((cons.n_rows, nf))
            block[:, 6 * k : 6 * k + 6] = cons.G_local @ np.kron(np.eye(2), rt)
            rows.append(block)
            upper.append(cons.upper)
        return {
            "H": 2 * phi.T @ phi + 2 * eps * np.eye(nf),
            "g": 2 * phi.T @ t0,
            "A": st["X"],
            "b": hdot - gravity,
            "C": np.vstack(rows) if rows else np.zeros((0, nf)),
            "u": np.concatenate(upper) if upper else np.zeros(0),
            "E": consistency,
        }


def solve_exactly(qp):
    """The QP's solution: proxsuite (cold, tight) for the active set, then the exact KKT solve."""
    a, b = qp["A"], qp["b"]
    if qp["E"] is not None:
        # the projected rows U_⊥ U_⊥ᵀ (…) have rank n_passive: keep an orthonormal basis
        e_mat, e_vec = qp["E"]
        u, s, _ = np.linalg.svd(e_mat)
        basis = u[:, s > 1e-8 * s[0]].T
        a, b = np.vstack([a, basis @ e_mat]), np.r_[b, basis @ e_vec]
    h, g, c, upper = qp["H"], qp["g"], qp["C"], qp["u"]
    n = h.shape[0]
    solver = proxsuite.proxqp.dense.QP(n, a.shape[0], c.shape[0])
    solver.settings.eps_abs = 1e-12
    solver.settings.eps_rel = 0.0
    solver.settings.max_iter = 10_000
    solver.settings.verbose = False
    solver.init(h, g, a, b, c, np.full(c.shape[0], -1e20), upper)
    solver.solve()
    x = np.array(solver.results.x)
    active = np.abs(c @ x - upper) < 1e-6 * (1 + np.abs(upper))
    eq, rhs = np.vstack([a, c[active]]), np.r_[b, upper[active]]
    kkt = np.block([[h, eq.T], [eq, np.zeros((eq.shape[0], eq.shape[0]))]])
    sol = np.linalg.lstsq(kkt, np.r_[-g, rhs], rcond=None)[0]
    f = sol[:n]
    assert np.all(c @ f <= upper + 1e-6), "the active set from proxsuite is wrong"
    return f


# --------------------------------------------------------------------------- recording
@dataclass
class Record:
    t: float
    q: np.ndarray
    v: np.ndarray
    tau: np.ndarray
    f: np.ndarray
    status: str
    problem: object
    posture: tuple[np.ndarray, np.ndarray, np.ndarray] | None  # the controller's (q^d, ν^d, ν̇^d)


def closed_loop(robot, contacts, law, steps, every, contact_model="frictional", backend="auto"):
    """Run the controller in the simulator; record every tick's state, torques and QP."""
    ctrl = momentum_balance(
        robot,
        contacts,
        law,
        com_reference=Sinusoid(amplitude=0.03, frequency=0.4, axis="y", ramp_periods=0.5),
        welded=contact_model == "rigid",
        backend=backend,
    )
    sim = Simulator(
        robot,
        contact_model=contact_model,
        q0=ctrl.q_desired,
        contacts=contacts,
        clip_torques=contact_model != "rigid",
    )
    out = []
    for i in range(steps):
        t, q, v = sim.time, sim.q.copy(), sim.v.copy()
        tau = ctrl.compute(t, q, v).copy()
        posture = ctrl.posture_reference_state()
        keep = i % every == every - 1
        p = ctrl.last_problem if keep else None
        out.append(
            Record(
                t,
                q,
                v,
                tau,
                ctrl.status.wrenches.copy(),
                ctrl.status.qp_status,
                None if not keep else {k: getattr(p, k).copy() for k in "HgAbClu"},
                posture,
            )
        )
        sim.actuate(tau)
    return ctrl, out


# The default backend (the compiled tick where it is installed) on every case, and the Python
# tick on two (tests/controllers/test_momentum_balance_kernel.py compares the two everywhere).
CASES = [
    (TWO, "default", "frictional", "auto"),
    (TWO, "classical", "frictional", "auto"),
    (TWO, "lemma2", "frictional", "auto"),
    (ONE, "default", "frictional", "auto"),
    (TWO, "default", "rigid", "auto"),
    (TWO, "default", "frictional", "python"),
    (TWO, "lemma2", "rigid", "python"),
]


def relative(a, b):
    return np.abs(a - b).max(initial=0.0) / max(np.abs(b).max(initial=0.0), 1.0)


@pytest.mark.parametrize(
    ("contacts", "law", "contact_model", "backend"),
    CASES,
    ids=[f"{len(c)}-{law}-{m}-{b}" for c, law, m, b in CASES],
)
def test_tick_matches_plain_reference(icub, contacts, law, contact_model, backend):
    ctrl, records = closed_loop(icub, contacts, law, 500, 10, contact_model, backend)
    check_against_reference(ctrl, records)


def test_tick_matches_plain_reference_with_elastic_ankles(icub_elastic):
    """Passive joints: truncated SVD inverse and the wrench-consistency rows E f = e."""
    ctrl, records = closed_loop(
        icub_elastic, TWO, "default", steps=300, every=10, contact_model="rigid"
    )
    check_against_reference(ctrl, records)


def check_against_reference(ctrl, records):
    plain = PlainController(ctrl)
    posture = (
        PlainPostureReference(ctrl.robot, ctrl.q_desired, ctrl.contacts)
        if ctrl.law == "default"
        else None
    )
    compared = 0
    for rec in records:
        if posture is not None:
            # 0. the postural reference, re-run here along the same CoM reference
            q_d = posture.update(rec.t, ctrl.com_reference.sample(rec.t)[0])
            q_c, dq_c, ddq_c = rec.posture
            assert np.abs(pin.difference(ctrl.robot.model, q_d, q_c)).max() < POSTURE_Q_TOLERANCE
            assert np.abs(dq_c - posture.velocity).max() < POSTURE_Q_TOLERANCE / DT
            assert np.abs(ddq_c - posture.acceleration).max() < POSTURE_Q_TOLERANCE / DT**2
        if rec.problem is None:
            continue
        assert rec.status == "OK"
        # the tick from the controller's own postural reference (see POSTURE_Q_TOLERANCE)
        ref = plain.tick(rec.t, rec.q, rec.v, rec.posture)
        phi, t0 = ref.tau_map
        scale = max(np.abs(rec.tau).max(), 1.0)
        # 1. the affine torque map at the controller's wrenches
        assert np.abs(phi @ rec.f + t0 - rec.tau).max() / scale < MAP_TOLERANCE
        # 2. the QP the controller posed
        p = rec.problem
        for key in "HgC":
            assert relative(p[key], ref.qp[key]) < MAP_TOLERANCE, key
        assert relative(p["A"][:6], ref.qp["A"]) < MAP_TOLERANCE
        assert relative(p["b"][:6], ref.qp["b"]) < MAP_TOLERANCE
        assert relative(p["u"], ref.qp["u"]) < MAP_TOLERANCE
        assert np.all(p["l"] <= -1e19)
        if ref.qp["E"] is not None:
            # the controller's rows E_c = −U_⊥ᵀ K, e_c = −U_⊥ᵀ k (U_⊥ any orthonormal basis)
            # against ours P_⊥ K, P_⊥ k: their Gram matrices are basis-free
            e_mat, e_vec = ref.qp["E"]
            a_c, b_c = p["A"][6:], p["b"][6:]
            assert a_c.shape[0] == ctrl.qp.n_consistency
            assert relative(a_c.T @ a_c, e_mat.T @ e_mat) < MAP_TOLERANCE
            assert relative(a_c.T @ b_c, e_mat.T @ e_vec) < MAP_TOLERANCE
            assert relative(b_c @ b_c, e_vec @ e_vec) < MAP_TOLERANCE
        else:
            assert p["A"].shape[0] == 6
        # 3. the torques, with the QP solved independently
        f_ref = solve_exactly(ref.qp)
        assert np.abs(phi @ f_ref + t0 - rec.tau).max() / scale < QP_TOLERANCE
        compared += 1
    assert compared == len(records) // 10
