"""TSID beside wbc (``wbc.experiments.tsid_comparison``): skipped with a reason when TSID is
not importable (CI), and, where it is, a comparison on the same states whose torques keep the
feet's wrenches admissible. The wrench check itself is checked against wbc's QP here."""

import copy
import math
import sys
import types
from importlib import metadata

import numpy as np
import pinocchio as pin
import pytest

from wbc import load_robot
from wbc.controllers.momentum_balance_controller import momentum_balance
from wbc.exceptions import InvalidParameter
from wbc.experiments import benchmark
from wbc.experiments.tsid_comparison import (
    compare_with_tsid,
    cone_violation,
    induced_contact_wrenches,
)
from wbc.references.com_trajectories import Sinusoid
from wbc.simulation.simulator import Simulator

FEET = ("l_sole", "r_sole")


@pytest.fixture(scope="module")
def icub():
    return load_robot("icub", geometry=False)


@pytest.fixture(scope="module")
def recorded(icub):
    """50 states of the benchmark's closed loop (frictional simulator, CoM sinusoid)."""
    controller = momentum_balance(icub, FEET, com_reference=Sinusoid(), welded=False)
    sim = Simulator(icub, contact_model="frictional", q0=controller.q_desired, contacts=FEET)
    states, torques, wrenches = [], [], []
    for _ in range(50):
        states.append((sim.time, sim.q.copy(), sim.v.copy()))
        torques.append(controller.compute(sim.time, sim.q, sim.v).copy())
        wrenches.append(controller.status.wrenches.copy())
        sim.actuate(torques[-1])
    return controller, states, torques, wrenches


def _assert_skipped(result):
    assert result["tsid"].startswith("skipped: ")
    numbers = [k for k in result if k != "tsid"]
    assert numbers and all(math.isnan(result[k]) for k in numbers)
    (row,) = benchmark._tsid_rows(result)
    assert row[1] == result["tsid"]


def test_without_tsid_the_comparison_is_skipped_with_the_reason(monkeypatch, icub, recorded):
    monkeypatch.setitem(sys.modules, "tsid", None)  # import tsid now raises ImportError
    result = compare_with_tsid(icub, FEET, recorded[1], Sinusoid())
    _assert_skipped(result)
    assert "not importable (ModuleNotFoundError: import of tsid halted" in result["tsid"]


def test_a_tsid_that_cannot_build_the_formulation_is_skipped_too(monkeypatch, icub, recorded):
    def refuse(*args):
        raise RuntimeError("bindings built against another Pinocchio")

    broken = types.SimpleNamespace(RobotWrapper=refuse, FLOATING_BASE_SYSTEM=1)
    monkeypatch.setitem(sys.modules, "tsid", broken)
    result = compare_with_tsid(icub, FEET, recorded[1], Sinusoid())
    _assert_skipped(result)
    assert "could not be built or solved (RuntimeError: bindings built against" in result["tsid"]


def test_no_states_or_no_block_is_refused(icub, recorded):
    with pytest.raises(InvalidParameter, match="states"):
        compare_with_tsid(icub, FEET, [], Sinusoid())
    with pytest.raises(InvalidParameter, match="block"):
        compare_with_tsid(icub, FEET, recorded[1], Sinusoid(), block=0)


def test_induced_wrenches_are_the_wrenches_wbc_chose(icub, recorded):
    """The check's second algorithm (rigid-contact dynamics from τ) against wbc's QP.

    wbc's torque map τ = Λ⁺(J M⁻¹(h − Jᵀf) − J̇ν) + N_Λ τ₀ makes the rigid feet exert exactly
    f (Λ has full row rank), so the two agree to rounding: measured 4e-13 N on ‖f‖ ≈ 140 N;
    a bound is κ(J M⁻¹ Jᵀ) ε ‖f‖ ≈ 1e4 · 2e-16 · 140 ≈ 3e-10 N plus Λ⁺'s damping 1e-10
    against Λ Λᵀ's entries ≥ 10 (≈ 1e-9 relative): 1e-8 N.
    """
    controller, states, torques, wrenches = recorded
    for (_, q, v), tau, f in zip(states[::10], torques[::10], wrenches[::10], strict=True):
        induced = induced_contact_wrenches(icub, FEET, q, v, tau)
        np.testing.assert_allclose(induced, f, rtol=0, atol=1e-8)
    # the recorded feet barely move (J̇ν ≈ 0): a state whose joints move at ≈ 1 rad/s with the
    # feet still (ν in the null space of J) checks the drift term and the velocity terms of h
    t, q, _ = states[-1]
    data = icub.model.createData()
    pin.computeJointJacobians(icub.model, data, q)
    pin.updateFramePlacements(icub.model, data)
    J = np.vstack(
        [pin.getFrameJacobian(icub.model, data, icub.contact(c).frame_id, pin.LOCAL) for c in FEET]
    )
    null = np.linalg.svd(J)[2][J.shape[0] :].T
    v = null @ np.random.default_rng(0).standard_normal(null.shape[1])
    v /= np.abs(v).max()
    controller = copy.deepcopy(controller)
    tau = controller.compute(t, q, v)
    induced = induced_contact_wrenches(icub, FEET, q, v, tau)
    np.testing.assert_allclose(induced, controller.status.wrenches, rtol=0, atol=1e-8)


def test_cone_violation_is_positive_exactly_outside_the_cone(icub, recorded):
    controller, states, _, wrenches = recorded
    _, q, _ = states[-1]
    # wbc's own wrenches satisfy its rows to the QP's tolerance (proxsuite eps_abs 1e-9 on
    # rows of size ≈ 300 N: 1e-6 covers it)
    assert cone_violation(controller, q, wrenches[-1]) < 1e-6
    sliding = wrenches[-1].copy()
    sliding[0] += 2 * sliding[2]  # f_x beyond μ' f_z (μ' < 1) on the left sole
    assert cone_violation(controller, q, sliding) > 1.0


def test_tsid_on_the_same_states_balances_within_the_cone(icub, recorded):
    """With TSID importable (/work/venv_tsid, or ../shared/scripts/build-tsid): finite
    numbers, and TSID's torques induce admissible wrenches on the sampled states."""
    pytest.importorskip("tsid")
    _, states, _, _ = recorded
    result = compare_with_tsid(icub, FEET, states, Sinusoid(), block=10)
    assert result["tsid"].startswith(f"tsid {metadata.version('tsid')} "), result["tsid"]
    assert "not optimal" not in result["tsid"]
    for key in ("tsid_tick_median_us", "tsid_wbc_tick_median_us", "tsid_over_wbc"):
        assert math.isfinite(result[key]) and result[key] > 0, key
    assert result["tsid_over_wbc"] == (
        result["tsid_tick_median_us"] / result["tsid_wbc_tick_median_us"]
    )
    # different costs, same job: the torques differ, but not by more than their size
    assert 0 < result["tsid_torque_relative_difference"] < 1
    # ... while the CoM accelerations they induce agree: wbc's momentum task is hard, TSID's
    # CoM task yields to the posture by its weight 1e-3 (measured 5e-4 to 4e-3 g over the
    # benchmark's 2 s; halving TSID's torques gives 0.14 g)
    assert result["tsid_com_acceleration_difference"] < 0.01
    # TSID's corner forces in its pyramid make wbc's rows except torsion |τ_z| ≤ μ_t f_z
    # (module docstring), which a quasi-static stance does not load; the QP solves to ~1e-9
    assert result["tsid_cone_violation"] < 1e-6
    assert result["tsid_wbc_cone_violation"] < 1e-6
