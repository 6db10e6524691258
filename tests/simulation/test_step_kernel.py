"""The compiled control period (``ContactStepKernel``) against the Python reference path.

Both paths run the same closed loop (or the same recorded torques) side by side; q, v and the
contact wrenches must agree to round-off (rigid, none) or to the ADMM tolerance (frictional)
over 200 periods, with one and two feet, elastic joints and substeps > 1. Skipped when the
compiled extension is not importable.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import wbc
from wbc.exceptions import ChoiceError, ConfigError, InvalidParameter, SimulationDiverged
from wbc.model.elastic import SeriesElastic
from wbc.simulation import Simulator

LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


@pytest.fixture
def kernel():
    """The compiled kernels (``Simulator(backend="auto")`` then uses them)."""
    module = wbc.kernels.load()
    if module is None:
        pytest.skip("the compiled kernels are not installed")
    return module


class _StandingPD:
    """The driver of the lockstep runs: joint PD to q_ref plus gravity compensation with the
    weight shared by both soles (minimum-norm wrenches balancing the base rows of g(q)), gains
    scaled by the joint inertia (ω = 10 rad/s, ζ = 1). Defined here, not imported from
    examples/, so that editing an example cannot change what these tests guard."""

    def __init__(self, robot, q_ref, omega=10.0):
        self.robot, self.model, self.data = robot, robot.model, robot.model.createData()
        self.q_ref = q_ref[robot.actuated_q]
        inertia = np.diag(pin.crba(self.model, self.data, q_ref))[robot.actuated_v]
        self.kp, self.kd = omega**2 * inertia, 2.0 * omega * inertia
        self.frames = [robot.contact(c).frame_id for c in ("l_sole", "r_sole")]

    def compute(self, t, q, v):
        model, data, robot = self.model, self.data, self.robot
        grav = pin.computeGeneralizedGravity(model, data, q)
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        jac = np.vstack([pin.getFrameJacobian(model, data, f, LWA) for f in self.frames])
        forces = np.linalg.lstsq(jac[:, :6].T, grav[:6], rcond=None)[0]
        tau_g = (grav - jac.T @ forces)[robot.actuated_v]
        return self.kp * (self.q_ref - q[robot.actuated_q]) - self.kd * v[robot.actuated_v] + tau_g


def _pair(robot, **kwargs):
    fast = Simulator(robot, backend="kernel", **kwargs)
    slow = Simulator(robot, backend="python", **kwargs)
    assert (fast.backend, slow.backend) == ("kernel", "python")
    return fast, slow


def _close(fast, slow, q_tol, v_tol, w_tol):
    np.testing.assert_allclose(fast.q, slow.q, rtol=0, atol=q_tol)
    np.testing.assert_allclose(fast.v, slow.v, rtol=0, atol=v_tol)
    w = slow.contact_wrenches_array
    np.testing.assert_allclose(
        fast.contact_wrenches_array, w, rtol=0, atol=w_tol * max(1.0, np.abs(w).max(initial=0.0))
    )


def _closed_loop(robot, fast, slow, q_ref, steps, q_tol, v_tol, w_tol, amplitude=2.0):
    """Each simulator is driven by its own copy of the standing PD + a sinusoid."""
    controllers = [_StandingPD(robot, q_ref) for _ in range(2)]
    phase = np.linspace(0, np.pi, robot.na)
    for _ in range(steps):
        for sim, ctrl in zip((fast, slow), controllers, strict=True):
            t = sim.time
            u = ctrl.compute(t, sim.q, sim.v) + amplitude * np.sin(2 * np.pi * 2.0 * t + phase)
            sim.actuate(u)
        _close(fast, slow, q_tol, v_tol, w_tol)


@pytest.mark.parametrize("substeps", [1, 2])
def test_rigid_two_feet_matches_python(kernel, icub, substeps):
    """Rigid welds, two feet: same q, v, wrenches to round-off over 200 closed-loop periods."""
    fast, slow = _pair(icub, contact_model="rigid", substeps=substeps)
    _closed_loop(icub, fast, slow, icub.q0, 200, 1e-12, 1e-9, 1e-9)
    assert np.abs(slow.contact_wrenches_array[:, 2]).min() > 10.0  # both feet carry load


def test_rigid_one_foot_matches_python(kernel, icub):
    """Rigid weld of the left sole only, from the one-foot configuration."""
    q0 = icub.q0_left_foot
    fast, slow = _pair(icub, contact_model="rigid", q0=q0, contacts=("l_sole",), substeps=3)
    _closed_loop(icub, fast, slow, q0, 200, 1e-12, 1e-9, 1e-9)
    assert np.allclose(fast.contact_wrenches["r_sole"], 0.0)
    assert fast.weld_targets().keys() == {"l_sole"}


@pytest.mark.parametrize("substeps", [1, 2])
def test_frictional_two_feet_matches_python(kernel, icub, substeps):
    """Frictional corners, two feet: agreement within the ADMM tolerance (1e-7) scale."""
    fast, slow = _pair(icub, contact_model="frictional", substeps=substeps)
    # Each path's ADMM stops within its relative tolerance 1e-7 of the impulses (≈ m g dt =
    # 0.28 N·s), which reach the joints through M⁻¹ Jᵀ (‖·‖₂ ≈ 600 at q0): ≈ 1.7e-5 rad/s per
    # path and step, 2× for the difference. Measured 5.9e-6 (OpenBLAS Haswell kernels) and 7.3e-6
    # (Sandybridge): a fixed 1e-5 left 1.4× of margin. A contact-model bug (a wrong friction
    # cone or Delassus matrix) moves the joint rates by 1e-3 or more within a few periods.
    v_tol = 2 * 1e-7 * icub.mass * 9.81 * fast.dt * 600.0
    _closed_loop(icub, fast, slow, icub.q0, 200, 1e-7, v_tol, 1e-4)
    assert fast.iterations > 0
    total = sum(w[2] for w in slow.contact_wrenches.values())
    assert total == pytest.approx(icub.mass * 9.81, rel=0.05)


def test_frictional_one_foot_matches_python(kernel, icub):
    """Frictional corners of the left sole, one-foot stance, 3 substeps."""
    q0 = icub.q0_left_foot
    fast, slow = _pair(icub, contact_model="frictional", q0=q0, contacts=("l_sole",), substeps=3)
    _closed_loop(icub, fast, slow, q0, 200, 1e-7, 1e-5, 1e-4, amplitude=0.5)
    assert np.allclose(fast.contact_wrenches["r_sole"], 0.0)


def test_block_sliding_on_slope_matches_python(kernel, make_box):
    """A sliding cube (friction cone boundary active) on a 31° slope, 2 substeps."""
    robot, q0 = make_box(mu=0.5)
    gravity = 9.81 * np.array([np.sin(0.54), 0.0, -np.cos(0.54)])
    fast, slow = _pair(robot, contact_model="frictional", q0=q0, gravity=gravity, substeps=2)
    for _ in range(200):
        for sim in (fast, slow):
            sim.actuate(sim.actuate())
        _close(fast, slow, 1e-7, 1e-5, 1e-4)
    assert fast.q[0] > 1e-3  # it slides


def test_elastic_chain_free_motion_matches_python(kernel, make_chain):
    """Elastic (spring-damper) chain, contact model none, 4 substeps, recorded torques."""
    robot = make_chain(
        [1.0, 0.5, 0.3], [0.3, 0.25, 0.2], stiffness=[0.0, 40.0, 25.0], damping=0.05
    )
    rng = np.random.default_rng(7)
    q0 = robot.q0 + rng.uniform(-0.3, 0.3, robot.nq)
    fast, slow = _pair(robot, contact_model="none", q0=q0, substeps=4)
    torques = rng.uniform(-2.0, 2.0, (200, robot.na))
    for u in torques:
        fast.actuate(u)
        slow.actuate(u)
        _close(fast, slow, 1e-12, 1e-10, 1e-12)
    assert np.abs(fast.joint_torques()[robot.elastic_v]).max() > 1e-2  # springs are loaded


def test_series_elastic_icub_frictional_matches_python(kernel):
    """iCub with series-elastic knees, frictional contacts: springs and contacts together."""
    robot = wbc.load_robot(
        "icub",
        geometry=False,
        elastic=[SeriesElastic(j, stiffness=3000.0, damping=5.0) for j in ("l_knee", "r_knee")],
    )
    assert len(robot.elastic_joints) == 2
    fast, slow = _pair(robot, contact_model="frictional")
    _closed_loop(robot, fast, slow, robot.q0, 200, 1e-7, 1e-5, 1e-4, amplitude=0.5)


def test_push_periods_fall_back_to_python_and_agree(kernel, make_box):
    """A cube pulled up from t = 0.1 s: push periods run in Python, the rest in the kernel."""
    robot, q0 = make_box()
    fast, slow = _pair(robot, contact_model="frictional", q0=q0)
    for sim in (fast, slow):
        sim.add_push("bottom", [0, 0, 2 * robot.mass * 9.81], start=0.1, duration=0.05)
    for _ in range(250):
        for sim in (fast, slow):
            sim.actuate(sim.actuate())
        _close(fast, slow, 1e-7, 1e-5, 1e-4)
    assert fast.q[2] > q0[2] + 1e-3  # it was lifted
    assert fast.backend == "kernel"


def test_divergence_is_reported_like_python(kernel, make_chain):
    """|v| above max_velocity: same SimulationDiverged (time, joint); last good state kept."""
    robot = make_chain([1.0, 0.5], [0.3, 0.2], effort=1e4)
    fast, slow = _pair(robot, contact_model="none", max_velocity=5.0, substeps=2)
    u = np.array([500.0, -500.0])
    errors = []
    for sim in (fast, slow):
        before = None
        with pytest.raises(SimulationDiverged) as info:
            for _ in range(100):
                before = (sim.q, sim.v, sim.steps)
                sim.actuate(u)
        errors.append(info.value)
        assert before is not None
        np.testing.assert_array_equal(sim.q, before[0])
        np.testing.assert_array_equal(sim.v, before[1])
        assert sim.steps == before[2]
    assert errors[0].time == errors[1].time
    assert errors[0].joint == errors[1].joint
    assert str(errors[0]) == str(errors[1])


def test_reset_restarts_both_paths_identically(kernel, icub):
    """After reset(seed), the kernel replays the same trajectory (rigid weld re-targeted)."""
    fast, slow = _pair(icub, contact_model="rigid")
    for sim in (fast, slow):
        for _ in range(20):
            sim.actuate(np.ones(icub.na))
        sim.reset(seed=4)
    assert fast.weld_targets()["l_sole"].isApprox(slow.weld_targets()["l_sole"])
    _closed_loop(icub, fast, slow, icub.q0, 30, 1e-12, 1e-9, 1e-9)


def _corner_positions(sim, q):
    """World positions (n_corners, 3) of the frictional model's corners at q [m]."""
    contact = sim._contact
    data = sim.model.createData()
    pin.forwardKinematics(sim.model, data, q)
    out = []
    for joint, corners in zip(contact.joints, contact.local_corners, strict=True):
        oMi = data.oMi[joint]
        out.append(corners @ oMi.rotation.T + oMi.translation)
    return np.vstack(out)


def test_frictional_jacobian_and_delassus_are_independent_checks(kernel, icub):
    """The kernel's J and G at a moving, tilted state, against independent computations.

    J (corner linear velocities, world axes, from the foot joints' WORLD Jacobians) against
    central finite differences of the corner positions along pin.integrate(q, ±ε v), and
    against Pinocchio's getConstraintsJacobian of the Python model's point contacts;
    G = J M⁻¹ Jᵀ against numpy's dense solve with M from pin.crba.
    """
    sim = Simulator(icub, contact_model="frictional", backend="kernel")
    rng = np.random.default_rng(3)
    q = pin.integrate(sim.model, sim.q, rng.uniform(-0.2, 0.2, sim.model.nv))
    v = rng.uniform(-1.0, 1.0, sim.model.nv)
    out_q, out_v = np.zeros(sim.model.nq), np.zeros(sim.model.nv)
    wrenches = np.zeros(6 * len(sim.contact_names))
    sim._kernel.advance(q, v, np.zeros(icub.na), out_q, out_v, wrenches)
    jac, delassus = sim._kernel.jacobian, sim._kernel.delassus
    assert jac.shape == (24, sim.model.nv) and delassus.shape == (24, 24)
    eps = 1e-6
    plus = _corner_positions(sim, pin.integrate(sim.model, q, eps * v))
    minus = _corner_positions(sim, pin.integrate(sim.model, q, -eps * v))
    fd = ((plus - minus) / (2 * eps)).reshape(-1)
    np.testing.assert_allclose(jac @ v, fd, rtol=0, atol=1e-7)
    contact = sim._contact  # the Python reference model at the same state
    contact.step(sim.h, q, v, np.zeros(sim.model.nv))
    reference = pin.getConstraintsJacobian(sim.model, contact.data, contact.models, contact.datas)
    np.testing.assert_allclose(jac, reference, rtol=0, atol=1e-12)
    mass = pin.crba(sim.model, sim.model.createData(), q)
    mass = np.triu(mass) + np.triu(mass, 1).T
    expected = jac @ np.linalg.solve(mass, jac.T)
    np.testing.assert_allclose(delassus, expected, rtol=0, atol=1e-10 * np.abs(expected).max())
    np.testing.assert_array_equal(delassus, delassus.T)


def test_admm_rho_warm_start_is_handed_over(kernel, make_box):
    """The ADMM result (warm start of rho) goes kernel -> Python -> kernel with a push."""
    robot, q0 = make_box()
    sim = Simulator(robot, contact_model="frictional", q0=q0, backend="kernel")
    assert sim._contact.settings.warmstart_rho_with_previous_result
    for _ in range(20):
        sim.actuate(sim.actuate())
    rho = sim._kernel.result.rho
    assert sim._kernel.result.isValid() and rho > 0
    sim.add_push("bottom", [0, 0, 1.0], start=sim.time, duration=sim.dt)
    sim.actuate(sim.actuate())  # Python period: starts from the kernel's result
    python_rho = sim._contact.result.rho
    assert sim._contact.result.isValid()
    sim.actuate(sim.actuate())  # kernel again: starts from the Python result
    assert sim._kernel.result.isValid()
    assert np.isfinite([rho, python_rho, sim._kernel.result.rho]).all()


@pytest.mark.parametrize("backend", ["kernel", "python"])
def test_set_state_keeps_its_own_copy(kernel, icub, backend):
    """set_state(q, v) then stepping never writes into the caller's arrays."""
    sim = Simulator(icub, contact_model="rigid", backend=backend)
    q, v = icub.q0.copy(), np.zeros(icub.nv)
    sim.set_state(q, v)
    for _ in range(3):
        sim.actuate(np.ones(icub.na))
    np.testing.assert_array_equal(q, icub.q0)
    np.testing.assert_array_equal(v, np.zeros(icub.nv))
    assert not np.array_equal(sim.v, v)


@pytest.mark.parametrize("value", [np.inf, -np.inf, np.nan])
def test_one_non_finite_actuator_entry_raises(icub, value):
    """A single NaN/inf among finite entries is rejected, before any step."""
    sim = Simulator(icub, contact_model="rigid")
    u = np.ones(icub.na)
    u[5] = value
    with pytest.raises(InvalidParameter, match="finite"):
        sim.actuate(u)
    assert sim.steps == 0


@pytest.mark.parametrize("big", [1e200, np.finfo(float).max])
def test_huge_finite_actuator_entries_are_clipped(icub, big):
    """Huge finite |u| (up to float max) is clipped to the limits, not rejected."""
    sim = Simulator(icub, contact_model="rigid", backend="python")
    u = np.full(icub.na, big)
    u[0] = -big
    sim.actuate(u)
    assert sim.clipped.all() and sim.clip_count == 1
    expected = np.r_[-sim.torque_limits[0], sim.torque_limits[1:]]
    np.testing.assert_array_equal(sim.applied_torque, expected)


def test_backend_choices(kernel, icub):
    """ "auto" picks the kernel when importable; "python" forces the reference path."""
    assert Simulator(icub, contact_model="rigid").backend == "kernel"
    assert Simulator(icub, contact_model="rigid", backend="python").backend == "python"


def test_kernel_backend_unavailable_raises(monkeypatch, icub):
    """backend="kernel" without the extension: ConfigError; "auto" falls back to Python."""
    monkeypatch.setattr(wbc.kernels, "_module", None)
    monkeypatch.setattr(wbc.kernels, "_loaded", True)
    monkeypatch.setattr(wbc.kernels, "_reason", "disabled by WBC_KERNELS=0")
    with pytest.raises(ConfigError, match="compiled kernels are not available"):
        Simulator(icub, contact_model="rigid", backend="kernel")
    assert Simulator(icub, contact_model="rigid").backend == "python"


@pytest.mark.parametrize("bad", ["fast", "", None, 1])
def test_unknown_backend_raises(icub, bad):
    """An unknown backend lists the valid choices."""
    with pytest.raises(ChoiceError, match="auto"):
        Simulator(icub, contact_model="rigid", backend=bad)
