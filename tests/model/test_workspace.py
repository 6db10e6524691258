"""Objects that keep a pinocchio.Data survive pickling and deep copies (wbc.model.workspace)."""

import copy
import pickle

import numpy as np
import pinocchio as pin
import pytest

import wbc
from wbc.model.centroidal import CentroidalState
from wbc.tasks import FrameTask


@pytest.fixture(scope="module")
def icub():
    return wbc.load_robot("icub", geometry=False)


def test_a_copied_centroidal_state_gets_a_fresh_data_and_the_same_dynamics(icub):
    """An unpickled pinocchio.Data crashes pinocchio.cholesky.decompose (pin 4.1.0); the
    copies get model.createData() instead and compute the same M⁻¹ (same algorithm, same
    inputs: bit-identical)."""
    state = CentroidalState(icub, ["l_sole", "r_sole"])
    rng = np.random.default_rng(0)
    q = pin.integrate(icub.model, icub.q0, 0.1 * rng.standard_normal(icub.nv))
    state.update(q, np.zeros(icub.nv))
    expected = state.mass_matrix_inverse().copy()
    for clone in (pickle.loads(pickle.dumps(state)), copy.deepcopy(state)):
        assert isinstance(clone.data, pin.Data) and clone.data is not state.data
        clone.update(q, np.zeros(icub.nv))
        np.testing.assert_array_equal(clone.mass_matrix_inverse(), expected)


def test_a_python_tick_controller_with_a_frame_task_goes_on_after_a_copy(icub):
    """The Python tick after a copy (which crashed the process before): the copy carries the
    controller's state (integrals, references) and its QP starts cold, so its torques are
    the original's to the QP's tolerance (eps_abs 1e-9 on the wrenches; τ = Φ f + t₀ with
    ‖Φ‖ ≈ 1 m: 1e-6 N·m is a wide margin)."""
    ctrl = wbc.momentum_balance(icub, backend="python")
    hand = FrameTask(icub, "r_hand", mask="xyz", tracking_kp=100.0)
    hand.set_target(pin.SE3(np.eye(3), np.array([0.15, -0.15, 0.55])))
    ctrl.add_task(hand, weight=1.0, priority=1)
    q, v = icub.q0.copy(), np.zeros(icub.nv)
    for k in range(3):
        ctrl.compute(k * 1e-3, q, v)
    clones = [pickle.loads(pickle.dumps(ctrl)), copy.deepcopy(ctrl)]
    expected = ctrl.compute(3e-3, q, v)
    for clone in clones:
        np.testing.assert_allclose(clone.compute(3e-3, q, v), expected, atol=1e-6)
