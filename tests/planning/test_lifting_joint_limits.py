"""Joint-angle bounds over every part of every segment of a lift (lifting.joint_limits).

Checked against dense sampling of the inverse kinematics (an independent evaluation of the same
angles): the bounds contain every sample, and for the ankle, knee and elbow, whose bounds are
exact, they are attained.
"""

from __future__ import annotations

import numpy as np
import pytest

from wbc.planning import LifterDimensions, LifterKinematics, LiftTask, LiftTrajectory
from wbc.planning.lifting.joint_limits import joint_angle_bounds
from wbc.planning.trajectories import rest_to_rest_profile

PARTS = 4


def random_lifts(kin: LifterKinematics, task: LiftTask, count: int, seed: int):
    """Random 4-segment rest-to-rest lifts that stay within reach (the bounds' domain)."""
    rng = np.random.default_rng(seed)
    legs = (abs(kin.shank - kin.thigh), kin.leg_length)
    arms = (abs(kin.upper_arm - kin.forearm), kin.arm_length)
    t = np.linspace(0.0, task.duration, 2001)
    found = 0
    while found < count:
        inner = np.sort(rng.uniform(0.05, task.duration - 0.05, 3))
        bp = np.concatenate([[0.0], inner, [task.duration]])
        body = rest_to_rest_profile(bp, rng.normal(0, 1.5, 2), task.body_start, task.body_end)
        load = rest_to_rest_profile(bp, rng.normal(0, 1.5, 2), task.load_start, task.load_end)
        y, z = body.evaluate(t)[0], body.evaluate(t)[0] - load.evaluate(t)[0]
        r = np.hypot(task.load_offset_x, z)
        margin = 0.01  # [m], away from the straight and folded chains
        if (y.min() > legs[0] + margin and y.max() < legs[1] - margin and z.min() > 0
                and r.min() > arms[0] + margin and r.max() < arms[1] - margin):  # fmt: skip
            found += 1
            yield LiftTrajectory(task, body, load, kin)


def dense(trajectory: LiftTrajectory, samples: int = 401) -> np.ndarray:
    """Joint angles on a grid of each part, ends included, shape (parts, samples, 4) [rad]."""
    bp = trajectory.breakpoints()
    edges = bp[:-1, None] + np.diff(bp)[:, None] * np.linspace(0, 1, PARTS + 1)[None, :]
    frac = np.linspace(0.0, 1.0, samples)
    t = edges[:, :-1, None] + (edges[:, 1:] - edges[:, :-1])[:, :, None] * frac
    q, _, _ = trajectory.joint_motion(t.ravel())
    return q.reshape(-1, samples, 4)


CASES = [
    # the lifter; the same with the load 0.12 m in front; a long shank (l1 > l2), whose ankle
    # angle has an interior extreme at Y = 0.4 m (cos θ = −l2/l1), inside the lift's range
    (LifterDimensions(), LiftTask()),
    (LifterDimensions(), LiftTask(load_offset_x=0.12)),
    (LifterDimensions(shank_length=0.5, thigh_length=0.3), LiftTask(body_start=0.3, body_end=0.7)),
]


@pytest.mark.parametrize(("dims", "task"), CASES)
def test_bounds_contain_the_lift_and_are_exact_where_stated(dims, task) -> None:
    kin = LifterKinematics.from_dimensions(dims)
    for lift in random_lifts(kin, task, 6, seed=5):
        lower, upper = joint_angle_bounds(lift, PARTS)
        q = dense(lift)
        # Containment: the bounds and the samples are the same arccos/atan2 expressions, so
        # 1e-12 rad is rounding (arccos next to a straight chain amplifies it by ≈ 1/sin θ).
        assert np.all(q >= lower[:, None, :] - 1e-12)
        assert np.all(q <= upper[:, None, :] + 1e-12)
        # Exactness (ankle, knee, elbow): the grid misses an interior extreme by at most
        # |q̈| h²/8 with h = part/400 ≤ 1.4e-3 s and |q̈| < 100 rad/s²: 2.5e-5 rad.
        exact = [0, 1, 3]
        np.testing.assert_allclose(q.min(axis=1)[:, exact], lower[:, exact], atol=2.5e-5)
        np.testing.assert_allclose(q.max(axis=1)[:, exact], upper[:, exact], atol=2.5e-5)
        # The shoulder's enclosure [min φ₃ − max φ₂, max φ₃ − min φ₂] is loose by at most the
        # swing of the thigh's absolute angle φ₂ = q_ankle + q_knee over the part.
        thigh = q[:, :, 0] + q[:, :, 1]
        swing = thigh.max(axis=1) - thigh.min(axis=1) + 2.5e-5
        assert np.all(q.min(axis=1)[:, 2] - lower[:, 2] <= swing)
        assert np.all(upper[:, 2] - q.max(axis=1)[:, 2] <= swing)
