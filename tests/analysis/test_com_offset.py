"""The CoM held away from the middle of the feet (issue 15, "Known obstacle").

What once went wrong: on two feet, a lateral CoM sinusoid of 4 cm lost iCub at 3.9 s with
every QP OK; at a CoM offset of −3.55 cm the right ankle torque grew from 4 to 10 857 N·m
within 40 ms while the joints had hardly moved, at any dt. The closed loop itself was
stable there (its linearization at the held offset's equilibrium); the default law's
postural reference was not: one plain Gauss–Newton step per tick toward the nearest
configuration is a fixed-point iteration whose radius passes 1 at 3.4 cm (a flip), so q^d
alternated tick by tick with a growing amplitude, and its finite-difference acceleration
fed the torques. The reference now pulls toward the nominal posture with a gain α = 0.05.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import wbc
from wbc.analysis.com_offset import offset_stability
from wbc.controllers import momentum_balance
from wbc.exceptions import InvalidParameter
from wbc.references import MinimumJerk
from wbc.simulation import Simulator
from wbc.tasks.posture_reference import ComConsistentPosture


@pytest.fixture(scope="module")
def icub():
    return wbc.load_robot("icub", geometry=False)


def _polygon_offsets(robot, contacts, margin=0.01):
    """Offsets from the nominal CoM into the two soles' support polygon shrunk by ``margin``
    [m]: its four corners, the middles of its front and back edges, the sole centres and
    the points between, and the middle. The feet are yawed by ±0.7°, so the hull is a
    rectangle to 0.1 mm: its bounds are the soles' extreme ones."""
    model, data = robot.model, robot.model.createData()
    q0 = robot.standing_configuration(contacts)
    com0 = pin.centerOfMass(model, data, q0)
    pin.framesForwardKinematics(model, data, q0)
    xs, ys, centres = [], [], []
    for c in robot.contact_list(contacts):
        p = data.oMf[c.frame_id].translation
        xs.append((p[0] + c.x_range[0] + margin, p[0] + c.x_range[1] - margin))
        ys.append((p[1] + c.y_range[0] + margin, p[1] + c.y_range[1] - margin))
        centres.append(p[1] + 0.5 * sum(c.y_range) - com0[1])
    x_lo, x_hi = max(x[0] for x in xs) - com0[0], min(x[1] for x in xs) - com0[0]
    y_lo, y_hi = min(y[0] for y in ys) - com0[1], max(y[1] for y in ys) - com0[1]
    lateral = sorted([y_lo, y_hi, *centres, 0.0])
    return [(x, y) for x in (x_lo, 0.0, x_hi) for y in lateral]


def test_plain_gauss_newton_reference_flips_past_3_4_cm(icub):
    """The cause, measured two independent ways: the radius of the α = 1 tick (finite
    differences of the map) passes 1 between 3 and 4 cm, and a 1e-9 perturbation of the
    fixed point iterated 30 ticks grows by about radius³⁰ with α = 1 (alternating in sign:
    the eigenvalue is negative), and iterated 200 ticks decays with α = 0.05."""
    contacts = icub.contact_set("two-feet")
    r3 = offset_stability(
        icub, contacts, np.array([0, -0.03, 0]), posture_gain=1.0, backend="python"
    )
    r4 = offset_stability(
        icub, contacts, np.array([0, -0.04, 0]), posture_gain=1.0, backend="python"
    )
    assert r3.reference_radius < 0.9 and r4.reference_radius > 1.2
    model = icub.model
    for alpha, grows in ((1.0, True), (0.05, False)):
        ref = ComConsistentPosture(icub, r4.nominal, contacts, posture_gain=alpha)
        ref._com_task.set_target(r4.com_target)
        rng = np.random.default_rng(0)
        q = pin.integrate(model, r4.equilibrium, 1e-9 * rng.standard_normal(model.nv))
        start = np.linalg.norm(pin.difference(model, r4.equilibrium, q))
        for _ in range(30 if grows else 200):
            q = pin.integrate(model, q, ref.solver.step(q))
        ratio = np.linalg.norm(pin.difference(model, r4.equilibrium, q)) / start
        if grows:
            # the dominant mode (radius 1.40) takes over within 30 ticks: ratio ≈ 1.4³⁰ ≈ 2e4,
            # within a factor 10 either way for the random start's share of that mode
            assert r4.reference_radius**30 / 10 < ratio < 10 * r4.reference_radius**30
        else:
            assert ratio < 0.1  # radius ≈ 0.975 here: 0.975²⁰⁰ ≈ 0.006


_ICUB = wbc.load_robot("icub", geometry=False)
_GRID = _polygon_offsets(_ICUB, ("l_sole", "r_sole"))


@pytest.mark.parametrize("offset", _GRID, ids=[f"{x:+.3f},{y:+.3f}" for x, y in _GRID])
def test_the_com_can_be_held_anywhere_in_the_shrunk_polygon_on_welded_feet(icub, offset):
    """Feet welded (bilateral contacts, the rigid simulator's controller): at every held
    offset of the grid over the support polygon shrunk by 1 cm, the postural reference
    settles (radius < 1) on the target and the linearized closed loop is asymptotically
    stable. The finite-difference linearization's error is O(eps²) ≈ 1e-12 relative, far
    below the smallest margin (max Re λ ≈ −0.59); the radius's, O(1e-7), below its margin
    (0.984 at most)."""
    contacts = icub.contact_set("two-feet")
    r = offset_stability(
        icub, contacts, np.array([offset[0], offset[1], 0.0]), backend="python", welded=True
    )
    data = icub.model.createData()
    com = pin.centerOfMass(icub.model, data, r.equilibrium)
    np.testing.assert_allclose(com, r.com_target, atol=1e-9)
    assert r.reference_radius < 0.995
    assert r.max_real < -0.3


def _lateral_bound(robot, contacts, min_normal_force=10.0, cop_margin=0.005):
    """The largest lateral CoM offset [m] that unilateral feet can hold statically: all the
    weight W but f_min on one sole with its CoP at the outer edge less the CoP margin, f_min
    on the other with its CoP at its inner edge less the margin (moments about the x axis)."""
    model, data = robot.model, robot.model.createData()
    q0 = robot.standing_configuration(contacts)
    com0 = pin.centerOfMass(model, data, q0)
    pin.framesForwardKinematics(model, data, q0)
    left, right = robot.contact_list(contacts)
    y_out = data.oMf[left.frame_id].translation[1] + left.y_range[1] - cop_margin
    y_in = data.oMf[right.frame_id].translation[1] + right.y_range[1] - cop_margin
    weight = robot.mass * float(np.linalg.norm(model.gravity.linear))
    return ((weight - min_normal_force) * y_out + min_normal_force * y_in) / weight - com0[1]


def test_unilateral_feet_hold_the_com_up_to_the_wrench_bound(icub):
    """Unilateral feet (the frictional simulator's controller): the contact-wrench QP keeps
    f_z ≥ 10 N on the unloaded sole and each CoP 5 mm inside its sole, so the CoM can be
    held statically only up to a lateral bound of 12.3 cm (:func:`_lateral_bound`), inside
    the polygon shrunk by 1 cm (12.6 cm). 2 mm inside it the hard QP is solved and the loop
    is stable; 2 mm outside, the QP is infeasible (SOFT: the momentum is no longer tracked)
    and the linearization is unstable."""
    contacts = icub.contact_set("two-feet")
    bound = _lateral_bound(icub, contacts)
    assert 0.12 < bound < 0.126
    for y, holds in ((bound - 0.002, True), (bound + 0.002, False)):
        r = offset_stability(icub, contacts, np.array([0.0, y, 0.0]), backend="python")
        ctrl = momentum_balance(
            icub,
            contacts,
            com_reference=wbc.references.Constant(origin=tuple(r.com_target)),
            backend="python",
        )
        ctrl.compute(0.0, r.equilibrium, np.zeros(icub.nv))
        assert (ctrl.status.qp_status == "OK") is holds
        assert (r.max_real < -0.3) is holds


@pytest.mark.parametrize("offset", [(x, y) for x, y in _GRID if abs(y) < 0.11])
def test_unilateral_feet_hold_the_com_over_either_sole(icub, offset):
    """Unilateral feet, the grid's points up to the sole centres: stable (tolerances as on
    welded feet)."""
    contacts = icub.contact_set("two-feet")
    r = offset_stability(icub, contacts, np.array([offset[0], offset[1], 0.0]), backend="python")
    assert r.reference_radius < 0.995
    assert r.max_real < -0.3


def test_a_static_offset_needs_the_default_law(icub):
    from wbc.analysis.com_offset import static_equilibrium

    ctrl = momentum_balance(icub, icub.contact_set("two-feet"), law="lemma2", backend="python")
    with pytest.raises(InvalidParameter, match="default law"):
        static_equilibrium(ctrl)


def test_closed_loop_moves_the_com_past_the_old_obstacle(icub):
    """Rigid simulator, Python tick: the CoM moves 5 cm toward the right sole by minimum jerk
    in 1 s (past the 3.4 cm where plain Gauss–Newton flipped; with α = 1 this run diverges at
    0.73 s) and is held 0.5 s. Every QP is OK, the torques stay smooth (the largest per-tick
    change measured is 0.01 N·m; the flip's alternation grows by ≥ 7 % per tick and passes
    0.1 N·m within 100 ticks of 3.4 cm), and the CoM ends on its reference (4.5e-6 m
    measured)."""
    contacts = icub.contact_set("two-feet")
    reference = MinimumJerk(displacement=(0.0, -0.05, 0.0), duration=1.0)
    ctrl = momentum_balance(icub, contacts, com_reference=reference, welded=True, backend="python")
    sim = Simulator(
        icub, contact_model="rigid", q0=ctrl.q_desired, contacts=contacts, clip_torques=False
    )
    log = wbc.run(sim, ctrl, 1.5, progress=False)
    assert {s.qp_status for s in log.status} == {"OK"}
    assert np.abs(np.diff(log.tau, axis=0)).max() < 0.1
    assert np.linalg.norm(log.status[-1].com_error) < 1e-4


def test_frictional_feet_hold_the_com_moved_over_the_left_sole(icub):
    """Frictional simulator, Python tick: the CoM moves over the left sole's centre (10.6 cm)
    by minimum jerk in 1.5 s and is held 0.5 s. The unloading right foot keeps its place:
    0.015 mm measured; with the QP's separate pyramid, CoP and torsion rows alone (no
    ``corner_torsion``) it slid 51 mm, the four corner contacts unable to produce the wrench
    asked. Every QP is OK and the CoM ends on its reference (4e-6 m measured). With
    ``reference_limits`` every joint stays inside its URDF range (closest 0.0045 rad measured,
    the joints trailing q^d in this fast 1.5 s shift; 0.025 rad when it takes 3 s;
    the unweighted reference takes ``r_hip_roll`` 0.2 rad past its limit)."""
    contacts = icub.contact_set("two-feet")
    model, data = icub.model, icub.model.createData()
    q0 = icub.standing_configuration(contacts)
    pin.framesForwardKinematics(model, data, q0)
    left = data.oMf[icub.contact("l_sole").frame_id].translation
    centre_y = left[1] + 0.5 * sum(icub.contact("l_sole").y_range)
    dy = centre_y - pin.centerOfMass(model, data, q0)[1]
    reference = MinimumJerk(displacement=(0.0, dy, 0.0), duration=1.5)
    ctrl = momentum_balance(
        icub, contacts, com_reference=reference, backend="python", reference_limits=True
    )
    sim = Simulator(icub, contact_model="frictional", q0=ctrl.q_desired, contacts=contacts)
    log = wbc.run(sim, ctrl, 2.0, progress=False)
    lower, upper = icub.model.lowerPositionLimit, icub.model.upperPositionLimit
    joints = np.asarray(log.q)[:, icub.actuated_q]
    margin = np.minimum(joints - lower[icub.actuated_q], upper[icub.actuated_q] - joints)
    assert margin.min() > 0.0
    foot = icub.contact("r_sole").frame_id
    pin.framesForwardKinematics(model, data, log.q[0])
    start = data.oMf[foot].translation.copy()
    pin.framesForwardKinematics(model, data, log.q[-1])
    assert np.linalg.norm((data.oMf[foot].translation - start)[:2]) < 5e-4
    assert {s.qp_status for s in log.status} == {"OK"}
    assert np.linalg.norm(log.status[-1].com_error) < 1e-4
