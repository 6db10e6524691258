"""``set_posture`` checks the limits of the joints it moves, and names them."""

import math

import pytest

import wbc
from wbc.exceptions import InvalidParameter


@pytest.fixture(scope="module")
def talos():
    return wbc.load_robot("talos", geometry=False)


def test_untouched_joints_a_hair_outside_their_limits_do_not_block(talos):
    """Regression: Talos' standing grippers sit 2e-5 deg above their upper limit (0), and
    set_posture refused any posture, naming the arm_*_7 joints (an index shifted by one)."""
    model = talos.model
    ctrl = wbc.momentum_balance(talos, talos.contact_set("two-feet"))
    grip = model.joints[model.getJointId("gripper_left_joint")].idx_q
    assert ctrl.q_desired[grip] > model.upperPositionLimit[grip]  # the premise
    ctrl.set_posture({"leg_right_4_joint": 0.5}, duration=1.0, t=0.0)


def test_a_moved_joint_outside_its_limits_is_refused_by_name(talos):
    ctrl = wbc.momentum_balance(talos, talos.contact_set("two-feet"))
    with pytest.raises(InvalidParameter, match="leg_right_4_joint"):
        ctrl.set_posture({"leg_right_4_joint": -math.radians(10.0)}, duration=1.0, t=0.0)
