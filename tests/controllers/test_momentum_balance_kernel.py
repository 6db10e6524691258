"""The compiled tick (wbc/controllers/momentum_balance_kernel.cpp) against the Python tick.

Both controllers see the same states, in lockstep along a closed-loop run driven by the Python
one, so their internal states (warm starts, the default law's postural reference and its
finite-difference rates) evolve from the same inputs. Compared at every tick: the QP status,
the QP each posed (to round-off), the torques (to the QP tolerance: both solve with proxsuite
at eps_abs = 1e-9, from their own warm starts), and the status fields.
"""

import dataclasses

import numpy as np
import pytest

import wbc
from wbc.controllers import momentum_balance
from wbc.exceptions import ChoiceError, ConfigError
from wbc.model.elastic import SeriesElastic
from wbc.references import Constant, MinimumJerk, Sinusoid
from wbc.simulation.simulator import Simulator

pytestmark = pytest.mark.skipif(
    wbc.kernels.load() is None, reason="the compiled kernels are not installed"
)

ONE, TWO = ("l_sole",), ("l_sole", "r_sole")
DATA_TOLERANCE = 1e-9  # QP data, relative to the largest entry
TORQUE_TOLERANCE = 1e-7  # torques, relative to max |τ| (QP tolerance-limited)
# Measured along the runs below (worst case 2-default-frictional), as a fraction of these:
# data 0.03, torques 0.19 with OpenBLAS's Haswell kernels and proxsuite's AVX2 build in the
# Python tick; 0.007 and 0.12 with Sandybridge's kernels and proxsuite's SSE2 build (the
# compiled tick embeds proxsuite built for x86-64, whatever the CPU), when both ticks solved
# their QPs by proxsuite, stopped at eps_abs = 1e-9 from different warm starts. Both now
# solve on the last active set (wbc.qp.active_set: exact to round-off) while it holds, every
# tick of these runs: torques within 1e-10 (0.001 of the tolerance). The tolerance stays at
# proxsuite's level, which either tick falls back to when the active set changes; the rest
# is the default law's postural rates (below) and data assembled in two orders (numpy/BLAS,
# Eigen).


@pytest.fixture(scope="module")
def icub():
    return wbc.load_robot("icub", geometry=False)


def relative(a, b):
    return np.abs(a - b).max(initial=0.0) / max(np.abs(b).max(initial=0.0), 1.0)


CASES = [
    (TWO, "default", "frictional", {}),
    (TWO, "classical", "frictional", {}),
    (TWO, "lemma2", "rigid", {}),
    (ONE, "default", "rigid", {}),
    (ONE, "classical", "frictional", {}),
    (TWO, "default", "frictional", {"torque_limits": True, "facets": 6, "cop_margin": 0.01}),
]


@pytest.mark.parametrize(
    ("contacts", "law", "contact_model", "options"),
    CASES,
    ids=[f"{len(c)}-{law}-{m}{'-opts' if o else ''}" for c, law, m, o in CASES],
)
def test_compiled_tick_matches_the_python_tick(icub, contacts, law, contact_model, options):
    welded = contact_model == "rigid"
    # (one foot carries only a small CoM motion: its CoP would leave the sole)
    amplitude = 0.03 if len(contacts) == 2 else 0.01
    reference = Sinusoid(amplitude=amplitude, frequency=0.5, axis="y", ramp_periods=0.25)
    # the default law's data carry ν̇^d, a second difference of q^d: its round-off (below)
    data_tolerance = DATA_TOLERANCE * (10 if law == "default" else 1)
    make = lambda backend: momentum_balance(  # noqa: E731
        icub, contacts, law, com_reference=reference, welded=welded, backend=backend, **options
    )
    fast, plain = make("kernel"), make("python")
    assert (fast.backend, plain.backend) == ("kernel", "python")
    sim = Simulator(
        icub, contact_model=contact_model, q0=plain.q_desired, contacts=contacts,
        clip_torques=not welded,
    )  # fmt: skip
    for i in range(300):
        t, q, v = sim.time, sim.q, sim.v
        tau_fast = fast.compute(t, q, v)
        tau_plain = plain.compute(t, q, v)
        a, b = fast.status, plain.status
        assert a.qp_status == b.qp_status == "OK", i
        scale = max(np.abs(tau_plain).max(), 1.0)
        assert np.abs(tau_fast - tau_plain).max() / scale < TORQUE_TOLERANCE, i
        wrench_scale = max(1.0, np.abs(b.wrenches).max())
        np.testing.assert_allclose(a.wrenches, b.wrenches, atol=1e-6 * wrench_scale)
        for name in ("com", "com_error", "joint_error", "momentum_error"):
            np.testing.assert_allclose(getattr(a, name), getattr(b, name), atol=1e-9, err_msg=name)
        # Ḣ* holds L̇_d = J_G^ω ν̇^d, a second finite difference of the postural reference:
        # round-off in q^d (1e-15..1e-14 rad) shows there as 4 δq / dt² ≈ 1e-9..4e-8, times
        # ‖J_G^ω‖ (see test_reference_implementation); measured ≤ 1.1e-7 (Haswell), 6.9e-8
        # (Sandybridge)
        np.testing.assert_allclose(a.momentum_rate_desired, b.momentum_rate_desired, atol=1e-6)
        np.testing.assert_allclose(a.momentum_rate_achieved, b.momentum_rate_achieved, atol=1e-5)
        if i % 50 == 49:
            pa, pb = fast.last_problem, plain.last_problem
            for key in "HgAbClu":
                assert relative(getattr(pa, key), getattr(pb, key)) < data_tolerance, (i, key)
            for x, y in zip(fast.posture_reference(), plain.posture_reference(), strict=True):
                np.testing.assert_allclose(x, y, atol=1e-9)
        assert len(a.stage_times) == 4 and a.tick_time >= sum(a.stage_times[:3])
        sim.actuate(tau_plain)
    state_fast, state_plain = fast.posture_reference_state(), plain.posture_reference_state()
    assert (state_fast is None) == (state_plain is None) == (law != "default")
    if state_fast is not None:
        # (q^d, ν^d, ν̇^d) after 300 warm-started Gauss–Newton steps: δq ≈ 1e-14 rad, so ν̇^d
        # is within 4 δq / dt² ≈ 4e-8 rad/s²; measured 2.0e-8 (Haswell), 5e-9 (Sandybridge)
        for x, y in zip(state_fast, state_plain, strict=True):
            np.testing.assert_allclose(x, y, atol=1e-7)


def _into_the_limit_band(icub):
    """(compiled, Python) controllers with reference_limits on a 6 cm lateral sinusoid."""
    reference = Sinusoid(amplitude=0.06, frequency=0.5, axis="y", ramp_periods=0.25)
    return tuple(
        momentum_balance(
            icub, TWO, "default", com_reference=reference, backend=b, reference_limits=True
        )
        for b in ("kernel", "python")
    )


def test_both_ticks_weight_the_reference_away_from_the_joint_limits(icub):
    # a 6 cm lateral CoM sinusoid: the default law's reference enters the joint-limit band
    # (GaussNewtonIK's limit_margin); both ticks' references stay equal tick by tick. The
    # state is held at the nominal posture: the reference is open-loop in t.
    fast, plain = _into_the_limit_band(icub)
    q, v = plain.q_desired, np.zeros(icub.nv)
    weighted = 0
    for i in range(700):
        fast.compute(i * 1e-3, q, v)
        plain.compute(i * 1e-3, q, v)
        q_d = plain._posture_reference.q
        weighted += plain._posture_reference.solver.column_scales(q_d) is not None
        if i % 100 == 99:
            state_fast, state_plain = (
                fast.posture_reference_state(),
                plain.posture_reference_state(),
            )
            # q^d to round-off (δq ≈ 1e-14 rad over the steps), ν̇^d within 4 δq / dt²;
            # measured 1.1e-13, 1.1e-10 and 1.8e-7 over the run
            for x, y, tol in zip(state_fast, state_plain, (1e-11, 1e-8, 1e-5), strict=True):
                np.testing.assert_allclose(x, y, atol=tol, err_msg=str(i))
    assert weighted > 100  # the band was entered


def test_soft_fallback_is_the_same_in_both(icub):
    """A fast base motion on one foot is infeasible: both go SOFT with the same wrenches."""
    rng = np.random.default_rng(1)
    q = icub.q0_left_foot.copy()
    v = 0.2 * rng.standard_normal(icub.nv)
    fast = momentum_balance(icub, ONE, "lemma2", backend="kernel")
    plain = momentum_balance(icub, ONE, "lemma2", backend="python")
    tau_fast, tau_plain = fast.compute(0.0, q, v), plain.compute(0.0, q, v)
    assert fast.status.qp_status == plain.status.qp_status == "SOFT"
    np.testing.assert_allclose(fast.status.wrenches, plain.status.wrenches, atol=1e-6)
    np.testing.assert_allclose(tau_fast, tau_plain, atol=1e-6 * np.abs(tau_plain).max())
    np.testing.assert_allclose(
        fast.status.momentum_rate_achieved, plain.status.momentum_rate_achieved, atol=1e-6
    )
    # and the next, feasible tick is OK again from a fresh warm start
    q0 = icub.q0_left_foot
    fast.compute(0.001, q0, np.zeros(icub.nv))
    plain.compute(0.001, q0, np.zeros(icub.nv))
    assert fast.status.qp_status == plain.status.qp_status == "OK"


def test_before_the_first_tick_both_report_the_nominal_posture(icub):
    fast = momentum_balance(icub, TWO, backend="kernel")
    plain = momentum_balance(icub, TWO, backend="python")
    assert fast.last_problem is None and plain.last_problem is None
    for x, y in zip(fast.posture_reference(), plain.posture_reference(), strict=True):
        np.testing.assert_array_equal(x, y)
    np.testing.assert_array_equal(fast.posture_reference()[0], icub.q0[icub.actuated_q])


def test_backend_choice(icub):
    assert momentum_balance(icub, TWO).backend == "kernel"
    assert momentum_balance(icub, TWO, backend="python").backend == "python"
    assert "backend='kernel'" in repr(momentum_balance(icub, TWO))
    with pytest.raises(ChoiceError):
        momentum_balance(icub, TWO, backend="gpu")
    names = icub.actuated_joints
    elastic = wbc.load_robot(
        "icub",
        elastic=[SeriesElastic(j, stiffness=5000.0) for j in names if "ankle_pitch" in j],
        geometry=False,
    )
    # elastic joints: the Python tick (auto), a clear error when the kernel is demanded
    assert momentum_balance(elastic, TWO).backend == "python"
    with pytest.raises(ConfigError, match="elastic"):
        momentum_balance(elastic, TWO, backend="kernel")


def test_state_given_as_lists_is_converted(icub):
    ctrl = momentum_balance(icub, TWO, "classical", backend="kernel")
    tau = ctrl.compute(0.0, icub.q0.tolist(), [0.0] * icub.nv)
    expected = momentum_balance(icub, TWO, "classical", backend="python").compute(
        0.0, icub.q0, np.zeros(icub.nv)
    )
    np.testing.assert_allclose(tau, expected, atol=1e-7 * np.abs(expected).max())


def test_a_pickled_controller_rebuilds_its_kernel(icub):
    """Pickling (e.g. to a worker process) and deep copies keep the configuration: the copy
    runs the compiled tick and, from its first tick, computes what a new controller does."""
    import copy
    import pickle

    reference = Sinusoid(amplitude=0.02, frequency=0.5, axis="y")
    ctrl = momentum_balance(icub, TWO, "default", com_reference=reference)
    q, v = icub.q0.copy(), np.zeros(icub.nv)
    ctrl.compute(0.0, q, v)
    for clone in (pickle.loads(pickle.dumps(ctrl)), copy.deepcopy(ctrl)):
        assert clone.backend == "kernel" and clone._kernel is not ctrl._kernel
        fresh = momentum_balance(icub, TWO, "default", com_reference=reference)
        for t in (0.0, 0.001, 0.002):
            np.testing.assert_allclose(clone.compute(t, q, v), fresh.compute(t, q, v), atol=1e-12)
    # the original is untouched by its copies
    assert ctrl.backend == "kernel" and ctrl.status.qp_status == "OK"


def test_the_switch_to_the_python_tick_keeps_the_filtered_limit_weights(icub):
    # the 6 cm sinusoid with reference_limits: both ticks' references in the joint-limit
    # band, then a frame task is added (the compiled tick has a fixed stack: the Python tick
    # takes over, continuing from its reference, filtered limit weights included). The
    # references stay equal to those of a controller on the Python tick from the start
    # (the tolerances of the test above); with the weights restarted from I at the switch
    # they do not (0.04 apart within 0.1 s, measured).
    import pinocchio as pin

    from wbc.tasks import FrameTask

    fast, plain = _into_the_limit_band(icub)
    q, v = plain.q_desired, np.zeros(icub.nv)
    for i in range(500):
        fast.compute(i * 1e-3, q, v)
        plain.compute(i * 1e-3, q, v)
    assert fast._kernel.reference_scales() is not None  # in the band
    np.testing.assert_allclose(
        fast._kernel.reference_scales(), plain._posture_reference.solver.scale_state, atol=1e-12
    )
    data = icub.model.createData()
    pin.framesForwardKinematics(icub.model, data, plain._posture_reference.q)
    for ctrl in (fast, plain):
        task = FrameTask(icub, "r_hand", mask="xyz", name="hand")
        task.set_target(data.oMf[icub.frame_id("r_hand")].copy())
        ctrl.add_task(task)
    assert fast.backend == "python"
    for i in range(500, 600):
        fast.compute(i * 1e-3, q, v)
        plain.compute(i * 1e-3, q, v)
    states = fast.posture_reference_state(), plain.posture_reference_state()
    for x, y, tol in zip(*states, (1e-11, 1e-8, 1e-5), strict=True):
        np.testing.assert_allclose(x, y, atol=tol)


# ---------------------------------------------------------------- the run-time stack, compiled


def _head_frame(icub):
    return next(f.name for f in icub.model.frames if "head" in f.name)


def _stack_tasks(icub, case, q_desired):
    """FrameTasks (name, task, weight, priority) of a stack case, targets where q^d has them."""
    import pinocchio as pin

    from wbc.tasks import FrameTask

    data = icub.model.createData()
    pin.framesForwardKinematics(icub.model, data, q_desired)
    # (the chest's orientation, not its whole placement: iCub's "head" frame is on torso_yaw,
    # and with the chest held in 6-D only the light arms can move the CoM, σ_min(J P) =
    # 0.005 here, so that q^d runs away under a 2 cm CoM sinusoid, in both ticks alike)
    spec = {
        "head": [(_head_frame(icub), "rpy", 1.0, 1)],
        "levels": [("r_hand", "xyz", 2.0, 0), (_head_frame(icub), "rpy", 1.0, 1),
                   ("l_hand", "xyz", 1.0, 2)],
        # a task on a stance foot: in the range of level 0 (J P = 0 to round-off), so the
        # truncated SVD drops it (the kernel's SVD path)
        "conflict": [("r_sole", "all", 1.0, 1), ("r_hand", "xyz", 1.0, 1)],
        "limits": [(_head_frame(icub), "rpy", 1.0, 1)],
    }[case]  # fmt: skip
    tasks = []
    for frame, mask, weight, priority in spec:
        task = FrameTask(icub, frame, mask, kp=100.0, name=frame)
        task.set_target(data.oMf[icub.frame_id(frame)].copy())
        tasks.append((task, weight, priority))
    return tasks


STACK_CASES = ["head", "levels", "conflict", "limits"]


@pytest.mark.parametrize("case", STACK_CASES)
def test_compiled_stack_matches_the_python_stack(icub, case):
    """Frame tasks in the compiled tick: the same reference, tasks' filters and torques.

    The chest's target turns (5 mrad about x at 0.5 Hz, with its feed-forward), so the
    filters, the retargets and the hierarchy all run every tick. Tolerances as for the plain
    tick (module docstring): the reference's hierarchy is solved by Cholesky in the kernel
    where the levels are well posed and by SVD in Python, the same pseudo-inverses to
    round-off (1e-15 rad on q^d).
    """
    import pinocchio as pin

    reference = Sinusoid(amplitude=0.02, frequency=0.5, axis="y", ramp_periods=0.25)
    make = lambda backend: momentum_balance(  # noqa: E731
        icub, TWO, com_reference=reference, backend=backend, reference_limits=case == "limits"
    )
    fast, plain = make("kernel"), make("python")
    stacks = []
    for ctrl in (fast, plain):
        tasks = _stack_tasks(icub, case, ctrl.q_desired)
        for task, weight, priority in tasks:
            ctrl.add_task(task, weight=weight, priority=priority)
        stacks.append([task for task, _, _ in tasks])
    head = _head_frame(icub)
    start = {id(t): t.target for t in stacks[0] + stacks[1]}
    sim = Simulator(icub, contact_model="frictional", q0=plain.q_desired, contacts=TWO)
    w = 2.0 * np.pi * 0.5
    for i in range(300):
        t, q, v = sim.time, sim.q, sim.v
        for tasks in stacks:
            for task in tasks:
                if task.frame == head:
                    goal = start[id(task)].copy()
                    turn = pin.exp3(np.array([0.005 * np.sin(w * t), 0.0, 0.0]))
                    goal.rotation = turn @ goal.rotation
                    task.set_target(
                        goal, [0, 0, 0, 0.005 * w * np.cos(w * t), 0, 0],
                        [0, 0, 0, -0.005 * w * w * np.sin(w * t), 0, 0],
                    )  # fmt: skip
        tau_fast = fast.compute(t, q, v)
        tau_plain = plain.compute(t, q, v)
        assert fast.backend == "kernel" and plain.backend == "python", i
        assert fast.status.qp_status == plain.status.qp_status == "OK", i
        scale = max(np.abs(tau_plain).max(), 1.0)
        assert np.abs(tau_fast - tau_plain).max() / scale < TORQUE_TOLERANCE, i
        if i % 50 == 49:
            for x, y in zip(
                fast.posture_reference_state(), plain.posture_reference_state(), strict=True
            ):
                np.testing.assert_allclose(x, y, atol=1e-7)  # ν̇^d: as the plain tick's
            for a, b in zip(*stacks, strict=True):
                np.testing.assert_allclose(
                    a.reference.homogeneous, b.reference.homogeneous, atol=1e-12
                )
                np.testing.assert_allclose(a.reference_velocity, b.reference_velocity, atol=1e-9)
        sim.actuate(tau_plain)
    # the tasks are met by q^d: the head's reference within the step's round-off
    data = icub.model.createData()
    pin.framesForwardKinematics(icub.model, data, fast.posture_reference_state()[0])
    for task in stacks[0]:
        if task.frame != "r_sole":
            err = task.placement_error(data.oMf[task.frame_id], task.reference)[task.mask]
            # one warm-started step a tick behind a target moving 3 cm/s (head) and the
            # CoM's 9 cm/s: the lag is the step's second-order remainder, < 1e-5 m
            assert np.abs(err).max() < 1e-5, (task.name, err)


def test_compiled_stack_takes_the_angular_map_at_the_reference(icub):
    """J_G^ω of the compiled stack is feet_fixed_momentum_map's at the q^d the tick starts
    from (RuntimeStack._angular_map): to round-off of the centroidal map, 1e-12."""
    from wbc.tasks.feet_fixed import feet_fixed_momentum_map

    ctrl = momentum_balance(icub, TWO, com_reference=Sinusoid(amplitude=0.03), backend="kernel")
    (task, _, _), = _stack_tasks(icub, "head", ctrl.q_desired)  # fmt: skip
    ctrl.add_task(task)
    q, v = ctrl.q_desired, np.zeros(icub.nv)
    for k in range(20):
        before = ctrl.posture_reference_state()[0]
        ctrl.compute(0.3 + 0.001 * k, q, v)
        assert ctrl.backend == "kernel"
        expected = feet_fixed_momentum_map(icub, before, TWO)[3:]
        np.testing.assert_allclose(ctrl._kernel.angular_map(), expected, atol=1e-12)


def test_contact_changes_hand_over_between_the_ticks(icub):
    """A removal and an arrival with a frame task: the compiled tick runs both stances and
    the Python tick the transitions, continuing from each other's state.

    Driven by states of a Python run (the CoM over the left sole, r_sole leaving and coming
    back in 0.2 s); the other controller, on ``"kernel"``, sees the same states and calls.
    Torques agree to the QP's tolerance (module docstring) at every tick, across the eight
    hand-overs, although each first compiled tick of a stance starts its QP cold.
    """
    from wbc.model.standing import compute_standing_configuration

    feet = icub.contact_list(TWO)
    over_left = compute_standing_configuration(icub.model, icub.q0, feet, [0.0, 0.0], [0])
    fast, plain = (
        momentum_balance(icub, q_desired=over_left, backend=b) for b in ("kernel", "python")
    )
    for ctrl in (fast, plain):
        (task, _, _), = _stack_tasks(icub, "head", over_left)  # fmt: skip
        ctrl.add_task(task)
    sim = Simulator(icub, q0=over_left)
    backends = []
    for i in range(800):
        if i == 100:
            for ctrl in (fast, plain):
                ctrl.remove_contact("r_sole", transition_time=0.2)
        if i == 450:
            for ctrl in (fast, plain):
                ctrl.add_contact("r_sole", transition_time=0.2)
        t, q, v = sim.time, sim.q, sim.v
        tau_fast = fast.compute(t, q, v)
        tau_plain = plain.compute(t, q, v)
        backends.append(fast.backend)
        assert fast.status.qp_status == plain.status.qp_status, i
        scale = max(np.abs(tau_plain).max(), 1.0)
        assert np.abs(tau_fast - tau_plain).max() / scale < TORQUE_TOLERANCE, i
        sim.actuate(tau_plain)
    assert backends[:100].count("kernel") == 100
    assert backends[100:300] == ["python"] * 200  # the removal (0.2 s)
    assert backends[310:450].count("kernel") == 140  # on the left foot
    assert backends[450:650] == ["python"] * 200  # the arrival
    assert backends[660:].count("kernel") == 140
    assert set(fast._runtime._kernels) == {TWO, ONE}


def test_a_copy_of_a_compiled_stack_continues_alike(icub):
    """deepcopy while the compiled stack runs: the copy (kernel made again, its QP cold)
    continues as the original does, to the QP's tolerance."""
    import copy

    ctrl = momentum_balance(icub, TWO, com_reference=Sinusoid(amplitude=0.02), backend="kernel")
    (task, _, _), = _stack_tasks(icub, "head", ctrl.q_desired)  # fmt: skip
    ctrl.add_task(task)
    sim = Simulator(icub, q0=ctrl.q_desired, contacts=TWO)
    for _ in range(50):
        sim.actuate(ctrl.compute(sim.time, sim.q, sim.v))
    twin = copy.deepcopy(ctrl)
    assert twin.tasks["bench" if "bench" in twin.tasks else task.name].reference is not None
    for _ in range(50):
        t, q, v = sim.time, sim.q, sim.v
        tau, tau_twin = ctrl.compute(t, q, v), twin.compute(t, q, v)
        assert twin.backend == ctrl.backend == "kernel"
        assert np.abs(tau - tau_twin).max() / max(np.abs(tau).max(), 1.0) < TORQUE_TOLERANCE
        sim.actuate(tau)


@pytest.mark.parametrize("contacts", [TWO, ONE])
def test_the_compiled_tick_solves_its_qp_on_the_active_set(icub, contacts):
    """The kernel's shortcut: no proxsuite iteration on a swaying tick, the KKT solution."""
    robot = icub
    controller = momentum_balance(
        robot, contacts, com_reference=Sinusoid(amplitude=0.01), welded=False, backend="kernel"
    )
    q, v = controller.q_desired.copy(), np.zeros(robot.nv)
    iterations = []
    for k in range(5):
        tau = controller.compute(0.01 * k, q, v)
        iterations.append(controller.status.iterations)
    assert iterations[0] > 0 and iterations[1:] == [0] * 4
    H, g, A, b, C, lower, u = controller._kernel.problem()
    cx = C @ controller.status.wrenches
    assert np.all(cx <= u + 1e-9) and np.all(cx >= lower - 1e-9)
    active = np.flatnonzero(np.isclose(cx, u, rtol=0, atol=1e-9))
    E = np.vstack((A, C[active]))
    m = E.shape[0]
    kkt = np.block([[H, E.T], [E, np.zeros((m, m))]])
    solution = np.linalg.solve(kkt, np.r_[-g, b, u[active]])[: len(g)]
    # cond(KKT) of the contact QP ≈ 1e8 (forces ~ 1e2 N against torques ~ 1e-1 N·m rows):
    # two backward-stable solves agree to ≈ 1e-8 relative
    scale = np.abs(solution).max()
    np.testing.assert_allclose(controller.status.wrenches, solution, atol=1e-7 * scale)
    assert np.isfinite(tau).all()


@pytest.mark.parametrize(
    "reference",
    [
        Constant(origin=(0.01, -0.02, 0.5)),
        Sinusoid(amplitude=0.04, frequency=0.3, axis="x", origin=(0.0, 0.0, 0.5)),
        Sinusoid(amplitude=0.02, frequency=1.7, axis="z", ramp_periods=0.0, origin=(0, 0, 0.5)),
        MinimumJerk(displacement=(0.03, -0.05, 0.01), start=0.4, duration=1.3, origin=(0, 0, 1)),
    ],
    ids=["constant", "sinusoid-ramped", "sinusoid-plain", "minimum-jerk"],
)
def test_the_kernel_samples_the_standard_com_references_as_python_does(icub, reference):
    """com_trajectories.hpp against ComReference.sample: the same formulas in the same order.

    Times before, during and after the ramps and transitions. The arithmetic is the same
    (libm's sin, cos and pow in both), so the samples agree to a few ulps; 1e-14 of the
    values' scale bounds that.
    """
    ctrl = momentum_balance(icub, TWO, com_reference=reference, backend="kernel")
    kind, parameters = reference._compiled()
    kernel = ctrl._kernel
    kernel.set_com_reference(kind, np.asarray(reference.origin, float), np.array(parameters))
    for t in np.r_[-0.5, np.linspace(0.0, 5.0, 101), 7.3]:
        for got, expected in zip(kernel.sample_com(t), reference.sample(t), strict=True):
            scale = max(1.0, np.abs(expected).max())
            np.testing.assert_allclose(got, expected, rtol=0, atol=1e-14 * scale)


def test_the_compiled_tick_follows_a_new_com_reference(icub):
    """Assigning ``com_reference`` while running switches the kernel's sampler (or hands the
    sampling to Python for a reference it cannot sample), in lockstep with the Python tick."""

    @dataclasses.dataclass(frozen=True)
    class Shifted(Sinusoid):  # an offset() of its own: sampled in Python
        def offset(self, t):
            x, dx, ddx = super().offset(t)
            return x + np.array([0.0, 0.002, 0.0]), dx, ddx

    make = lambda backend: momentum_balance(  # noqa: E731
        icub, TWO, com_reference=Sinusoid(amplitude=0.01), backend=backend
    )
    fast, plain = make("kernel"), make("python")
    q, v = fast.q_desired.copy(), np.zeros(icub.nv)
    origin = fast.com_reference.origin
    switches = {
        5: MinimumJerk(displacement=(0.0, 0.01, 0.0), start=0.05, duration=0.1, origin=origin),
        10: Shifted(amplitude=0.01, origin=origin),
    }
    sampled = []
    for k in range(15):
        if k in switches:
            fast.com_reference = plain.com_reference = switches[k]
        t = 0.01 * k
        tau_fast, tau_plain = fast.compute(t, q, v), plain.compute(t, q, v)
        sampled.append(fast._sampled[2])
        assert relative(tau_fast, tau_plain) < TORQUE_TOLERANCE
        np.testing.assert_allclose(fast.status.com_error, plain.status.com_error, atol=1e-12)
    assert sampled == [True] * 10 + [False] * 5
