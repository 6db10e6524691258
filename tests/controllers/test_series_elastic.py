"""SeriesElasticController: the rigid robot's controller steering series-elastic ankles.

Checked against independent computations: the link-side map against the two robots'
kinematics (Pinocchio, each model on its own), the motor-side damping against the rotor
mode's damping ratio measured in free vibration, and the closed loop against the rigid
robot's as k grows. The regression numbers (30-s runs, softest k) are in
test_stability_regression.py.
"""

import itertools
import math

import numpy as np
import pinocchio as pin
import pytest

import wbc
from wbc.controllers import SeriesElasticController, momentum_balance
from wbc.exceptions import ConfigError, InvalidParameter, InvalidState
from wbc.experiments.balance import BalanceSpec, build_robot_for, run_balance
from wbc.model.elastic import FlexibleLink, SeriesElastic
from wbc.simulation.simulator import Simulator

TWO = ("l_sole", "r_sole")


@pytest.fixture(scope="module")
def rigid():
    return wbc.load_robot("icub", geometry=False)


def elastic_icub(k, damping=None):
    names = wbc.load_robot("icub", geometry=False).actuated_joints
    d = 0.02 * math.sqrt(k) if damping is None else damping
    springs = [SeriesElastic(j, stiffness=k, damping=d) for j in names if "ankle_pitch" in j]
    return wbc.load_robot("icub", elastic=springs, geometry=False)


@pytest.fixture(scope="module")
def elastic():
    return elastic_icub(5000.0)


def test_link_side_state_is_the_rigid_robots(rigid, elastic):
    """Random motor angles and deflections: every frame of the rigid robot at the mapped state
    is where (and moves as) the same frame of the elastic robot, and the CoM is the same
    (massless rotors)."""
    ctrl = SeriesElasticController(elastic, momentum_balance(rigid, TWO))
    rng = np.random.default_rng(0)
    me, mr = elastic.model, rigid.model
    de, dr = me.createData(), mr.createData()
    for _ in range(3):
        q = pin.integrate(me, elastic.q0, 0.2 * rng.standard_normal(me.nv))
        v = rng.standard_normal(me.nv)
        q_r, v_r = ctrl.rigid_state(q, v)
        pin.forwardKinematics(me, de, q, v)
        pin.updateFramePlacements(me, de)
        pin.forwardKinematics(mr, dr, q_r, v_r)
        pin.updateFramePlacements(mr, dr)
        for name in ("l_sole", "r_sole", "chest", "l_hand", "r_upper_leg"):
            fe, fr = me.getFrameId(name), mr.getFrameId(name)
            assert de.oMf[fe].isApprox(dr.oMf[fr], 1e-12), name
            ve = pin.getFrameVelocity(me, de, fe, pin.LOCAL_WORLD_ALIGNED).vector
            vr = pin.getFrameVelocity(mr, dr, fr, pin.LOCAL_WORLD_ALIGNED).vector
            np.testing.assert_allclose(ve, vr, atol=1e-12, err_msg=name)
        np.testing.assert_allclose(
            pin.centerOfMass(me, de, q), pin.centerOfMass(mr, dr, q_r), atol=1e-12
        )


def test_motor_damping_gives_the_rotor_mode_its_damping_ratio(rigid):
    """Standing on welded feet, one deflection released: the rotor rings against its spring
    (the link side does not see it: q_m + q_s stays put) and decays with the damping ratio
    ζ + d / (2 √(k J_r)) = ζ for an undamped spring, measured by the logarithmic decrement."""
    k, zeta, j_rotor = 200.0, 0.1, 0.01
    robot = elastic_icub(k, damping=0.0)
    inner = momentum_balance(rigid, TWO, welded=True)
    ctrl = SeriesElasticController(robot, inner, damping_ratio=zeta)
    np.testing.assert_allclose(ctrl.motor_damping, 2 * zeta * math.sqrt(k * j_rotor))
    dt = 2e-4  # the rotor period 2π √(J_r/k) = 44 ms, well resolved
    sim = Simulator(robot, dt=dt, contact_model="rigid", q0=ctrl.q_desired, clip_torques=False)
    spring = robot.elastic_joints[0]
    q = ctrl.q_desired.copy()
    q[spring.idx_q] += 0.01
    q[robot.model.joints[robot.model.parents[spring.joint_id]].idx_q] -= 0.01  # link side kept
    sim.set_state(q)
    x = []
    for _ in range(4000):
        sim.actuate(ctrl.compute(sim.time, sim.q, sim.v))
        x.append(sim.q[spring.idx_q])
    x = np.array(x) - x[-1]  # about the deflection that carries the ankle torque
    peaks = [i for i in range(1, 3000) if x[i - 1] < x[i] > x[i + 1] and x[i] > 1e-5]
    assert len(peaks) >= 4
    decrements = [math.log(x[a] / x[b]) for a, b in itertools.pairwise(peaks[:4])]
    measured = [d / math.sqrt(4 * math.pi**2 + d**2) for d in decrements]
    np.testing.assert_allclose(measured, zeta, rtol=0.1)
    period = np.mean(np.diff(peaks[:4])) * dt
    damped = 2 * math.pi / (math.sqrt(k / j_rotor) * math.sqrt(1 - zeta**2))
    assert period == pytest.approx(damped, rel=0.03)


def test_closed_loop_tends_to_the_rigid_one_as_k_grows(rigid):
    """Two feet, CoM sinusoid, rigid simulator, 2 s: the link-side joint trajectories approach
    the rigid robot's, and the spring deflections shrink like 1/k."""

    def spec(k):
        return BalanceSpec(
            contacts="two-feet", amplitude=0.035, frequency=0.35, duration=2.0, sim="rigid",
            elastic_ankles=k,
        )  # fmt: skip

    base = run_balance(spec(None), robot=rigid, keep_series=True).series["q"][:, 7:]
    diffs, deflections = [], []
    for k in (50.0, 500.0, 5000.0):
        robot = build_robot_for(spec(k))
        result = run_balance(spec(k), robot=robot, keep_series=True)
        assert result.bounded and set(result.qp_status_counts) == {"OK"}
        mapper = SeriesElasticController(robot, momentum_balance(rigid, TWO))
        zero = np.zeros(robot.nv)
        link = np.array([mapper.rigid_state(q, zero)[0][7:] for q in result.series["q"]])
        diffs.append(np.sqrt(np.mean((link - base) ** 2)))
        deflections.append(np.abs(result.series["q"][:, robot.elastic_q]).max())
    assert diffs[0] > diffs[1] > diffs[2]
    assert diffs[2] < 0.25 * diffs[0]
    # the springs carry the ankle torques: deflection ≈ τ/k, so ×10 in k is ≈ ÷10 in deflection
    assert 5 < deflections[0] / deflections[1] < 20
    assert 5 < deflections[1] / deflections[2] < 20


def test_steered_springs_balance_on_frictional_feet_where_passive_ones_fail():
    """k = 5000 N·m/rad, two feet, frictional simulator: the rigid-equivalent law balances
    3 s with every QP OK; the passive-joint law cannot put a moment on the feet and loses the
    QP from the first few ticks on (measured: SOFT or FAILED on ≥ 97 % of the ticks of the
    first 0.3 s, then a joint-error stop or a lost sole between 0.3 and 1.4 s). Once lost,
    the run is chaotic: round-off differences between two runs in one process (1e-13 N·m,
    from memory alignment in the BLAS kernels) grow to newtons within ten ticks, so the test
    asks only for the lost fraction, over the first 0.3 s (a lost tick costs ≈ 10 ms: the
    soft solve at its iteration cap)."""

    def spec(law, duration):
        return BalanceSpec(
            contacts="two-feet", amplitude=0.035, frequency=0.35, duration=duration,
            sim="frictional", elastic_ankles=5000.0, elastic_law=law,
        )  # fmt: skip

    steered = run_balance(spec("rigid-equivalent", 3.0), progress=False)
    assert steered.bounded
    assert set(steered.qp_status_counts) == {"OK"}
    assert steered.com_rms_m < 5e-4 and steered.foot_slip_max_m < 1e-4
    passive = run_balance(spec("passive", 0.3), progress=False)
    lost = passive.qp_status_counts.get("SOFT", 0) + passive.qp_status_counts.get("FAILED", 0)
    assert lost > 0.1 * sum(passive.qp_status_counts.values())


def test_bad_configurations(rigid, elastic):
    ctrl = momentum_balance(rigid, TWO)
    with pytest.raises(InvalidParameter):
        SeriesElasticController(elastic, ctrl, damping_ratio=-1.0)
    with pytest.raises(InvalidParameter):
        SeriesElasticController(elastic, ctrl, damping_ratio=float("nan"))
    with pytest.raises(ConfigError, match="no series-elastic"):
        SeriesElasticController(rigid, ctrl)
    with pytest.raises(ConfigError, match="rigid one"):
        SeriesElasticController(elastic, momentum_balance(elastic, TWO))
    talos = wbc.load_robot("talos", geometry=False)
    with pytest.raises(ConfigError):
        SeriesElasticController(elastic, momentum_balance(talos, tuple(talos.contacts)))
    flexible = wbc.load_robot(
        "icub", elastic=[FlexibleLink("l_upper_leg", 2, EI=80.0)], geometry=False
    )
    with pytest.raises(ConfigError, match="SeriesElastic only"):
        SeriesElasticController(flexible, ctrl)
    mapper = SeriesElasticController(elastic, ctrl)
    with pytest.raises(InvalidState):
        mapper.compute(0.0, np.full(elastic.nq, np.nan), np.zeros(elastic.nv))
    assert "damping_ratio=0.7" in repr(mapper)
