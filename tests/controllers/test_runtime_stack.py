"""Tasks, postures and contacts changed while the controller runs (wbc.controllers.runtime_stack).

Torque continuity is measured in closed loop (frictional simulator, iCub on two feet with the
CoM over the left sole, so that the right foot can leave): the largest per-tick change
max_j |τ_j(t) − τ_j(t − dt)| within a transition. The ramp changes the leaving foot's force
by 2 f_z dt / T per tick (f_z ≈ 78 N here), so the jump must scale like 1/T: jump · T is
compared between two transition times. The abrupt switch (T = 0) changes that force by f_z in
one tick: its jump must exceed the ramp's by a wide factor (≥ 20 for a removal, 56× measured
at T = 0.2 s; ≥ 10 for an arrival, whose bound ramps by m g: 17× measured).
"""

from __future__ import annotations

from collections import Counter

import numpy as np
import pinocchio as pin
import pytest

import wbc
from wbc.exceptions import (
    ConfigError,
    ContactNotFound,
    FrameNotFound,
    InvalidParameter,
    JointNotFound,
    WbcError,
)
from wbc.model.standing import compute_standing_configuration
from wbc.tasks import FrameTask

DT = 0.001


@pytest.fixture(scope="module")
def icub() -> wbc.Robot:
    return wbc.load_robot("icub")


@pytest.fixture(scope="module")
def over_left(icub: wbc.Robot) -> np.ndarray:
    """Both soles flat at z = 0, the CoM over the left sole's centre."""
    feet = icub.contact_list(("l_sole", "r_sole"))
    return compute_standing_configuration(icub.model, icub.q0, feet, [0.0, 0.0], [0])


def _remove_then_add(robot: wbc.Robot, q0: np.ndarray, duration: float) -> dict[str, object]:
    """Settle 0.1 s, remove r_sole over T, hold 0.1 s, add it back over T, hold 0.1 s."""
    ctrl = wbc.momentum_balance(robot, q_desired=q0, backend="python")
    sim = wbc.Simulator(robot, dt=DT, q0=q0)
    taus: list[np.ndarray] = []
    statuses: Counter[str] = Counter()
    contacts: list[tuple[str, ...]] = []
    soles: list[np.ndarray] = []
    data = robot.model.createData()
    right = robot.frame_id("r_sole")

    def run(n: int) -> None:
        for _ in range(n):
            tau = ctrl.compute(sim.time, sim.q, sim.v)
            sim.actuate(tau)
            taus.append(tau.copy())
            statuses[ctrl.status.qp_status] += 1
            contacts.append(ctrl.status.active_contacts)
            pin.framesForwardKinematics(robot.model, data, sim.q)
            soles.append(data.oMf[right].translation.copy())

    run(100)
    ctrl.remove_contact("r_sole", transition_time=duration)
    assert ctrl.contact_transitions["r_sole"][0] == "remove"
    n = round(duration / DT)
    run(n + 100)
    left_alone = ctrl.active_contacts
    ctrl.add_contact("r_sole", transition_time=duration)
    run(n + 100)
    jumps = np.abs(np.diff(np.array(taus), axis=0)).max(axis=1)  # jumps[k]: tick k → k + 1
    return {
        "steady": float(jumps[10:99].max()),
        "remove": float(jumps[99 : 99 + n + 20].max()),
        "add": float(jumps[199 + n : 199 + 2 * n + 20].max()),
        "statuses": statuses,
        "left_alone": left_alone,
        "final": ctrl.active_contacts,
        "contacts": contacts,
        # how far the right sole moved on the ground while it was unloaded and released
        "slip": float(np.abs(np.array(soles[: 100 + n]) - soles[99])[:, :2].max()),
    }


@pytest.fixture(scope="module")
def runs(icub: wbc.Robot, over_left: np.ndarray) -> dict[float, dict[str, object]]:
    return {t: _remove_then_add(icub, over_left, t) for t in (0.0, 0.2, 0.4)}


def test_contact_sets_follow_the_schedule(runs: dict[float, dict[str, object]]) -> None:
    for run in runs.values():
        assert run["left_alone"] == ("l_sole",)
        assert run["final"] == ("l_sole", "r_sole")
        assert set(run["statuses"]) == {"OK"}  # type: ignore[arg-type]
    # during the ramps the leaving/arriving contact stays in the QP
    contacts = runs[0.4]["contacts"]
    assert contacts[100 + 399] == ("l_sole", "r_sole")  # type: ignore[index]
    assert contacts[100 + 400] == ("l_sole",)  # type: ignore[index]


def test_torques_stay_continuous_through_a_remove_and_an_add(
    runs: dict[float, dict[str, object]],
) -> None:
    slow, fast, abrupt = runs[0.4], runs[0.2], runs[0.0]
    for kind in ("remove", "add"):
        jump_slow, jump_fast = float(slow[kind]), float(fast[kind])  # type: ignore[arg-type]
        # 1/T scaling: jump · T constant up to the smooth part of the motion (within 2×)
        ratio = (jump_fast * 0.2) / (jump_slow * 0.4)
        assert 0.5 < ratio < 2.0, (kind, jump_fast, jump_slow)
        # the abrupt switch is larger by a wide factor: the leaving foot's f_z ≈ 88 N ramps
        # over T/2 (≈ 110× smaller steps at T = 0.2 s); the arriving foot's bound rises by
        # m g = 324 N over T/2, 3.7× faster (≈ 17× measured at T = 0.2 s)
        factor = 20.0 if kind == "remove" else 10.0
        assert float(abrupt[kind]) > factor * jump_fast, (kind, abrupt[kind], jump_fast)  # type: ignore[arg-type]
        # and the ramp stays far above the steady tick-to-tick change (it is measured)
        assert jump_slow > 10 * float(slow["steady"])  # type: ignore[arg-type]


def test_leaving_sole_does_not_slip(runs: dict[float, dict[str, object]]) -> None:
    """The sole's PD hold in the map (and the tangential penalty) keep it in place.

    Without them (and without the corner-torsion rows) the sole slid 3 cm and yawed 0.2 rad
    as its load fell (T = 0.5 s); with the PD hold alone 2.4 mm, with both < 1e-8 m
    measured. The bound is the issue's stance-slip limit scaled to a leaving foot, 5 mm.
    """
    for duration in (0.2, 0.4):
        assert float(runs[duration]["slip"]) < 5e-3  # type: ignore[arg-type]


def test_bad_contact_input_raises(icub: wbc.Robot) -> None:
    ctrl = wbc.momentum_balance(icub, backend="python")
    with pytest.raises(ContactNotFound):
        ctrl.remove_contact("no_such_foot")
    with pytest.raises(ContactNotFound):
        ctrl.add_contact("no_such_foot")
    with pytest.raises(InvalidParameter):
        ctrl.remove_contact("r_sole", transition_time=-0.1)
    with pytest.raises(InvalidParameter):
        ctrl.add_contact("r_sole")  # already active
    ctrl.remove_contact("r_sole", transition_time=0.5, t=0.0)
    with pytest.raises(InvalidParameter, match="one transition"):
        ctrl.remove_contact("l_sole")
    one = wbc.momentum_balance(icub, contacts=("l_sole",), backend="python")
    with pytest.raises(InvalidParameter, match="last contact"):
        one.remove_contact("l_sole")
    welded = wbc.momentum_balance(icub, welded=True, backend="python")
    with pytest.raises(ConfigError):
        welded.remove_contact("r_sole")


def test_bad_task_and_posture_input_raises(icub: wbc.Robot) -> None:
    ctrl = wbc.momentum_balance(icub, backend="python")
    with pytest.raises(FrameNotFound):
        FrameTask(icub, "nowhere")
    with pytest.raises(ConfigError, match="set_target"):
        ctrl.add_task(FrameTask(icub, "r_hand"))
    task = FrameTask(icub, "r_hand")
    task.set_target(pin.SE3.Identity())
    with pytest.raises(InvalidParameter):
        ctrl.add_task(task, weight=-1.0)
    with pytest.raises(InvalidParameter):
        ctrl.add_task(task, priority=-1)
    ctrl.add_task(task)
    with pytest.raises(InvalidParameter, match="already"):
        ctrl.add_task(task)
    with pytest.raises(WbcError):
        ctrl.remove_task("no_such_task")
    with pytest.raises(JointNotFound):
        ctrl.set_posture({"no_such_joint": 0.1})
    with pytest.raises(InvalidParameter):
        ctrl.set_posture(np.zeros(3))
    with pytest.raises(InvalidParameter):
        ctrl.set_posture({"r_elbow": 0.5}, duration=-1.0)
    with pytest.raises(InvalidParameter, match="limits"):
        ctrl.set_posture({"r_elbow": 50.0})
    lemma2 = wbc.momentum_balance(icub, law="lemma2", backend="python")
    with pytest.raises(ConfigError, match="default law"):
        lemma2.add_task(task)
    with pytest.raises(ConfigError, match="default law"):
        lemma2.set_posture({"r_elbow": 0.5})


def test_add_retarget_remove_while_running(icub: wbc.Robot) -> None:
    """Retargeting 4 cm: q^d's hand moves continuously and reaches the new target."""
    ctrl = wbc.momentum_balance(icub)
    q, v = icub.q0, np.zeros(icub.nv)
    t = 0.0
    for _ in range(5):
        ctrl.compute(t, q, v)
        t += DT
    state = ctrl.posture_reference_state()
    assert state is not None
    data = icub.model.createData()
    fid = icub.frame_id("r_hand")

    def hand_of_reference() -> np.ndarray:
        ref = ctrl.posture_reference_state()
        assert ref is not None
        pin.framesForwardKinematics(icub.model, data, ref[0])
        return data.oMf[fid].translation.copy()

    start = hand_of_reference()
    task = FrameTask(icub, "r_hand", mask="xyz", kp=100.0, name="hand")
    goal = pin.SE3(np.eye(3), start)
    task.set_target(goal)
    tau_before = ctrl.compute(t, q, v)
    ctrl.add_task(task, weight=1.0, priority=1)
    assert ctrl.backend == "python"  # the compiled tick has a fixed stack
    t += DT
    tau_after = ctrl.compute(t, q, v)
    # target at the reference's own hand: adding the task changes nothing (GN round-off)
    assert np.abs(tau_after - tau_before).max() < 1e-6
    goal = pin.SE3(np.eye(3), start + np.array([0.04, 0.0, 0.0]))
    task.set_target(goal)  # a jump of the target: the reference joins it by the PD filter
    previous = hand_of_reference()
    steps = []
    for _ in range(1000):
        t += DT
        ctrl.compute(t, q, v)
        hand = hand_of_reference()
        steps.append(float(np.linalg.norm(hand - previous)))
        previous = hand
    # critically damped, ω_n = 10/s, from 4 cm: the speed peaks at 0.04 ω_n / e = 0.147 m/s,
    # so at most 0.15 mm per tick (no jump), and after 1 s the error is
    # 0.04 (1 + ω_n t) e^{−ω_n t} = 20 µm
    assert max(steps) < 1.6e-4
    assert np.linalg.norm(hand_of_reference() - goal.translation) < 3e-5
    ctrl.remove_task("hand", transition_time=0.5)
    assert ctrl.tasks == {}
    # the hand goes back by minimum jerk: peak speed 1.875 · 4 cm / 0.5 s = 0.15 m/s,
    # 0.15 mm per tick; after 0.5 s it is where the nominal posture has it
    steps = []
    for _ in range(600):
        t += DT
        ctrl.compute(t, q, v)
        assert ctrl.status.qp_status == "OK"
        hand = hand_of_reference()
        steps.append(float(np.linalg.norm(hand - previous)))
        previous = hand
    assert max(steps) < 1.6e-4
    assert np.linalg.norm(hand_of_reference() - start) < 1e-6


def test_set_posture_follows_minimum_jerk(icub: wbc.Robot) -> None:
    """The nominal posture moves by minimum jerk: half way at the midpoint, there at the end."""
    ctrl = wbc.momentum_balance(icub, backend="python")
    q, v = icub.q0, np.zeros(icub.nv)
    ctrl.compute(0.0, q, v)
    idx = icub.model.joints[icub.joint_id("r_elbow")].idx_q
    start = q[idx]
    ctrl.set_posture({"r_elbow": start + 0.4}, duration=1.0, t=0.0)
    runtime = ctrl._runtime
    assert runtime is not None
    ref = ctrl._posture_reference
    assert ref is not None
    ctrl.compute(0.5, q, v)
    # minimum jerk at τ = 1/2: s = 1/2 exactly
    assert ref.q_nominal[idx] == pytest.approx(start + 0.2, abs=1e-12)
    ctrl.compute(1.0, q, v)
    assert ref.q_nominal[idx] == pytest.approx(start + 0.4, abs=1e-12)
    for k in range(1, 50):
        ctrl.compute(1.0 + k * DT, q, v)
    state = ctrl.posture_reference_state()
    assert state is not None
    # the elbow is free of the feet and almost of the CoM: q^d takes most of the new angle
    assert state[0][idx] - start > 0.3


@pytest.mark.skipif(wbc.kernels.load() is None, reason="the compiled kernels are not installed")
def test_first_change_moves_the_compiled_tick_to_python_continuously(icub: wbc.Robot) -> None:
    """The Python tick continues from the compiled tick's postural reference.

    Both ticks compute the same law (tested tick by tick elsewhere to ~1e-9 relative), so the
    torque across the switch changes like a plain tick: the CoM sinusoid moves τ by ≈ 1e-3
    N·m per tick here; 1e-2 bounds it with a margin and is 1000× below the abrupt contact
    switch.
    """
    from wbc.references import Sinusoid

    ctrl = wbc.momentum_balance(
        icub, com_reference=Sinusoid(amplitude=0.01, frequency=0.5, axis="y"), backend="kernel"
    )
    assert ctrl.backend == "kernel"
    sim = wbc.Simulator(icub, dt=DT)
    taus = []
    for k in range(200):
        if k == 100:
            ctrl.set_posture(
                {"r_elbow": float(icub.q0[icub.model.joints[icub.joint_id("r_elbow")].idx_q])}
            )
            assert ctrl.backend == "python"
        tau = ctrl.compute(sim.time, sim.q, sim.v)
        sim.actuate(tau)
        taus.append(tau.copy())
    jumps = np.abs(np.diff(np.array(taus), axis=0)).max(axis=1)
    assert jumps[99] < 1e-2, jumps[95:105]


def test_readme_snippet_runs_and_prints_what_it_says() -> None:
    """The README's run-time API snippet (section "Tasks and contacts at run time")."""
    import contextlib
    import io
    import re
    from pathlib import Path

    readme = (Path(__file__).resolve().parents[2] / "README.md").read_text()
    section = readme[readme.index("## Tasks and contacts at run time") :]
    code, output = re.search(r"```python\n(.*?)```\n\n```\n(.*?)```", section, re.S).groups()  # type: ignore[union-attr]
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        exec(compile(code, "README.md", "exec"), {})
    # "python" with or without the compiled kernels: the first change moves to the Python tick
    assert out.getvalue().strip() == output.strip()


@pytest.mark.parametrize("stance", [("l_sole", "r_sole"), ("l_sole",)])
def test_a_tracked_frame_gets_its_acceleration_and_the_feet_theirs(
    icub: wbc.Robot, over_left: np.ndarray, stance: tuple[str, ...]
) -> None:
    """``FrameTask(tracking_kp=)``: the torques and the QP's wrenches give the measured frame
    ẍ = ẍ^d + K_d (ẋ^d − ẋ) + K_p (x^d ⊖ x) and the stance feet zero acceleration.

    Checked with Pinocchio's forward dynamics (ABA with the contact wrenches as external
    forces), independently of the torque map's algebra, at a moving state off the reference;
    the hand task's rows are six and iCub has 23 actuated joints, so both are exactly met
    (round-off of the damped pseudo-inverses, λ² = 1e-10 against Gram entries ≈ 1: 1e-6).
    """
    model = icub.model
    ctrl = wbc.momentum_balance(icub, stance, q_desired=over_left, backend="python")
    task = FrameTask(icub, "r_hand", mask="all", kp=100.0, tracking_kp=400.0, name="hand")
    data = model.createData()
    pin.framesForwardKinematics(model, data, over_left)
    hand = data.oMf[task.frame_id]
    task.set_target(pin.SE3(hand.rotation, hand.translation + np.array([0.03, 0.0, 0.02])))
    ctrl.compute(0.0, over_left, np.zeros(icub.nv))
    ctrl.add_task(task)
    rng = np.random.default_rng(3)
    v = np.zeros(icub.nv)
    v[6:] = 0.05 * rng.standard_normal(icub.na)
    q = pin.integrate(model, over_left, 0.01 * v)
    for k in range(1, 30):
        tau = ctrl.compute(k * DT, q, v)
    assert ctrl.status.qp_status == "OK"
    f = ctrl.status.wrenches
    # forward dynamics with the feet's wrenches (LOCAL_WORLD_ALIGNED at the sole frames)
    pin.forwardKinematics(model, data, q, v)
    pin.updateFramePlacements(model, data)
    pin.computeJointJacobians(model, data, q)
    torque = np.zeros(icub.nv)
    torque[6:] = tau
    for k, name in enumerate(stance):
        jac = pin.getFrameJacobian(model, data, icub.frame_id(name), pin.LOCAL_WORLD_ALIGNED)
        torque += jac.T @ f[6 * k : 6 * k + 6]
    a = pin.aba(model, data, q, v, torque)
    pin.forwardKinematics(model, data, q, v, a)
    pin.updateFramePlacements(model, data)

    def acceleration(fid: int) -> np.ndarray:
        return pin.getFrameClassicalAcceleration(model, data, fid, pin.LOCAL_WORLD_ALIGNED).vector

    for name in stance:
        np.testing.assert_allclose(acceleration(icub.frame_id(name)), 0.0, atol=1e-6)
    placement = data.oMf[task.frame_id]
    velocity = pin.getFrameVelocity(model, data, task.frame_id, pin.LOCAL_WORLD_ALIGNED).vector
    a_star = (
        task.reference_acceleration
        + task.tracking_kd * (task.reference_velocity - velocity)
        + task.tracking_kp * FrameTask.placement_error(task.reference, placement)
    )
    assert np.linalg.norm(a_star) > 1.0  # a real demand, not zero = zero
    np.testing.assert_allclose(
        acceleration(task.frame_id), a_star, atol=1e-6 * np.linalg.norm(a_star) + 1e-8
    )
    # the same task without tracking_kp leaves the hand to the posture: not a_star
    plain = wbc.momentum_balance(icub, stance, q_desired=over_left, backend="python")
    untracked = FrameTask(icub, "r_hand", mask="all", kp=100.0, name="hand")
    untracked.set_target(task.target)
    plain.compute(0.0, over_left, np.zeros(icub.nv))
    plain.add_task(untracked)
    for k in range(1, 30):
        tau_plain = plain.compute(k * DT, q, v)
    assert np.abs(tau_plain - tau).max() > 0.1


def test_tracking_gains_are_checked(icub: wbc.Robot) -> None:
    with pytest.raises(WbcError):
        FrameTask(icub, "r_hand", tracking_kp=-1.0)
    with pytest.raises(InvalidParameter):
        FrameTask(icub, "r_hand", tracking_kd=10.0)
    task = FrameTask(icub, "r_hand", tracking_kp=400.0)
    assert task.tracking_kd == pytest.approx(40.0)


def test_one_foot_stance_with_a_tracked_swing_foot_is_stable(icub: wbc.Robot) -> None:
    """The stability certificate with the dynamic-level task: the default law on the left
    foot, the right sole held by a tracked frame task (K_p 400) where q^d has it, linearized
    with rigid contacts (central differences, step 1e-4: truncation ~1e-8 relative, far
    below the margin). Measured: max Re λ = −2.02 1/s (−1.51 without the task); the test asks
    for < −1 (a margin of half the measured value; any positive real part is the failure)."""
    from wbc.analysis.linearization import linearize

    ctrl = wbc.momentum_balance(icub, icub.contact_set("left-foot"), backend="python")
    q0, v0 = ctrl.q_desired.copy(), np.zeros(icub.nv)
    data = icub.model.createData()
    pin.framesForwardKinematics(icub.model, data, q0)
    frame = icub.contact("r_sole").frame
    task = FrameTask(icub, frame, tracking_kp=400.0, name="swing")
    task.set_target(data.oMf[icub.frame_id(frame)].copy())
    t = 0.0
    ctrl.compute(t, q0, v0)
    ctrl.add_task(task)
    for _ in range(200):  # the reference filter and q^d at rest
        t += DT
        ctrl.compute(t, q0, v0)
    lin = linearize(ctrl, eps=1e-4, t=t)
    assert lin.eigenvalues.real.max() < -1.0, lin.eigenvalues[:3]


def test_the_angular_integral_map_is_taken_at_the_present_reference(
    icub: wbc.Robot, over_left: np.ndarray
) -> None:
    """The ``default`` law's angular integral J_G^ω (q_j − q_j^d) uses J_G^ω at the present
    q^d, for the present stance. Two feet with the CoM over the left sole, the right sole
    removed and tracked where it stands (K_p 400), then the arms-wide yoga posture: the map
    equals Pinocchio's feet-fixed centroidal map at q^d (computed afresh), and the held
    stance linearizes (rigid contacts, central differences, step 1e-4) to max Re λ = −2.14
    1/s measured. With the map of the two-feet construction posture kept (before this
    change) it is +1.06 1/s, and in YOGA++ iCub's arms left q^d by up to 4.6 rad. Asked: the
    map to 1e-9 (the reference has settled: it moves by less than that a tick), and
    max Re λ < −1."""
    from wbc.analysis.linearization import linearize
    from wbc.model import robot_spec
    from wbc.tasks.feet_fixed import feet_fixed_momentum_map

    ctrl = wbc.momentum_balance(icub, q_desired=over_left, backend="python")
    v0 = np.zeros(icub.nv)
    ctrl.compute(0.0, over_left, v0)
    ctrl.remove_contact("r_sole", transition_time=0.0, t=0.0)
    data = icub.model.createData()
    pin.framesForwardKinematics(icub.model, data, over_left)
    task = FrameTask(icub, "r_sole", tracking_kp=400.0, name="swing")
    task.set_target(data.oMf[icub.frame_id("r_sole")].copy())
    ctrl.add_task(task)
    (arms_wide,) = [p for p in robot_spec("icub").yoga.postures if p.name == "arms_wide"]
    ctrl.set_posture({j: np.deg2rad(a) for j, a in arms_wide.joints_deg.items()}, 0.2, 0.0)
    t = 0.0
    for _ in range(1000):  # q^d converges to the posture's ((1 − α)^1000 ≈ 5e-23)
        t += DT
        ctrl.compute(t, over_left, v0)
    ref = ctrl._posture_reference
    assert ctrl.contacts == ("l_sole",)
    expected = feet_fixed_momentum_map(icub, ref.q, ("l_sole",))[3:]
    np.testing.assert_allclose(ctrl.momentum_task.angular_map, expected, atol=1e-9)
    lin = linearize(ctrl, eps=1e-4, t=t, equilibrium=ref.q.copy())
    assert lin.eigenvalues.real.max() < -1.0, lin.eigenvalues[:3]
