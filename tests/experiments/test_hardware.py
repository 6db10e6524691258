"""Hardware imperfections in a balancing spec: model errors, and the models reaching the
simulator; one short closed loop with all of them."""

import numpy as np
import pinocchio as pin
import pytest

import wbc
from wbc.cli import main
from wbc.exceptions import ChoiceError, FrameNotFound, InvalidParameter
from wbc.experiments.balance import BalanceSpec, controller_robot_for, run_balance
from wbc.experiments.hardware import actuator_model_for, measurement_model_for
from wbc.simulation import ActuatorModel, MeasurementModel


@pytest.fixture(scope="module")
def icub():
    return wbc.load_robot("icub", geometry=False)


def masses(model):
    return np.array([inertia.mass for inertia in model.inertias])


def test_mass_spread_scales_each_link_within_its_range_reproducibly(icub):
    spec = BalanceSpec(mass_spread=0.2, error_seed=3)
    believed = controller_robot_for(spec, icub)
    true, got = masses(icub.model), masses(believed.model)
    heavy = true > 0
    ratio = got[heavy] / true[heavy]
    assert np.all((ratio >= 0.8) & (ratio <= 1.2))
    assert ratio.std() > 0.05  # per link, not one common factor (uniform spread: 0.115)
    again = controller_robot_for(BalanceSpec(mass_spread=0.2, error_seed=3), icub)
    np.testing.assert_array_equal(masses(again.model), got)
    other = controller_robot_for(BalanceSpec(mass_spread=0.2, error_seed=4), icub)
    assert not np.array_equal(masses(other.model), got)
    np.testing.assert_array_equal(masses(icub.model), true)  # the true robot is untouched


def test_a_body_com_offset_moves_the_whole_body_com_by_its_mass_share(icub):
    """Moving body j's CoM by δ (link frame) moves the whole-body CoM by m_j R_link δ / M."""
    delta = np.array([0.01, -0.02, 0.005])
    spec = BalanceSpec(body_com_offsets=[["chest", *delta]])  # lists, as from TOML
    assert spec.body_com_offsets == (("chest", 0.01, -0.02, 0.005),)
    believed = controller_robot_for(spec, icub)
    model, data = icub.model, icub.model.createData()
    pin.framesForwardKinematics(model, data, icub.q0)
    fid = icub.frame_id("chest")
    m_j = model.inertias[model.frames[fid].parentJoint].mass
    expected = m_j * data.oMf[fid].rotation @ delta / sum(masses(model))
    c_true = pin.centerOfMass(model, model.createData(), icub.q0)
    c_model = pin.centerOfMass(believed.model, believed.model.createData(), icub.q0)
    np.testing.assert_allclose(c_model - c_true, expected, atol=1e-15)


@pytest.mark.parametrize("bodies", ["one", "every"])
def test_a_whole_body_com_error_moves_the_whole_body_com_by_itself(icub, bodies):
    """Either way of putting com_error moves the controller's whole-body CoM at q0 by exactly
    δ (Pinocchio's centerOfMass of both models; sums of a few dozen products: 1e-15 m). With
    "every", each massive body's CoM moves by δ too, so no body carries the whole error."""
    delta = np.array([0.02, -0.01, 0.0])
    believed = controller_robot_for(BalanceSpec(com_error=delta, com_error_bodies=bodies), icub)
    model = icub.model
    c_true = pin.centerOfMass(model, model.createData(), icub.q0)
    c_model = pin.centerOfMass(believed.model, believed.model.createData(), icub.q0)
    np.testing.assert_allclose(c_model - c_true, delta, atol=1e-15)
    data, data_b = model.createData(), believed.model.createData()
    pin.forwardKinematics(model, data, icub.q0)
    pin.forwardKinematics(believed.model, data_b, icub.q0)
    moves = [
        np.linalg.norm(data_b.oMi[j].act(believed.model.inertias[j].lever)
                       - data.oMi[j].act(model.inertias[j].lever))
        for j in range(1, model.njoints) if model.inertias[j].mass > 0
    ]  # fmt: skip
    if bodies == "every":
        np.testing.assert_allclose(moves, np.linalg.norm(delta), atol=1e-15)
    else:  # one body moves by δ M / m_j, the others not at all
        assert sorted(moves)[-2] < 1e-15 and max(moves) > 3 * np.linalg.norm(delta)
    with pytest.raises(ChoiceError):
        BalanceSpec(com_error=delta, com_error_bodies="all")


def test_bad_hardware_fields_raise(icub):
    for kwargs in (
        {"torque_lag": -1.0},
        {"mass_spread": 1.0},
        {"delay_ticks": 0.5},
        {"encoder_noise": float("nan")},
        {"body_com_offsets": [["chest", 0.0, 0.0]]},
        {"body_com_offsets": [["chest", "0.01", 0.0, 0.0]]},  # text is not a number
        {"body_com_offsets": [["chest", True, 0.0, 0.0]]},  # nor is a bool
        {"body_com_offsets": [[3, 0.0, 0.0, 0.0]]},
        {"body_com_offsets": "chest"},
        {"mass_spread": "0.1"},
        {"delay_ticks": True},
        {"error_seed": -1},
        {"torque_lag": True},
        {"ft_force_noise": "1"},
    ):
        with pytest.raises(InvalidParameter):
            BalanceSpec(**kwargs)
    with pytest.raises(FrameNotFound):
        controller_robot_for(BalanceSpec(body_com_offsets=[["no_such_link", 0, 0, 0]]), icub)


def test_the_spec_fields_become_the_simulator_models():
    spec = BalanceSpec(
        torque_lag=0.005, gain_spread=0.1, coulomb_friction=0.3, viscous_friction=0.01,
        encoder_noise=1e-4, velocity_noise=1e-2, ft_force_noise=1.0, ft_torque_bias=0.1,
        base_orientation_noise=1e-3, delay_ticks=2, error_seed=9,
    )  # fmt: skip
    assert actuator_model_for(spec) == ActuatorModel(
        time_constant=0.005, gain_spread=0.1, coulomb=0.3, viscous=0.01, seed=9
    )
    assert measurement_model_for(spec) == MeasurementModel(
        encoder_noise=1e-4, velocity_noise=1e-2, force_noise=1.0, torque_bias=0.1,
        base_orientation_noise=1e-3, delay_ticks=2, seed=9,
    )  # fmt: skip
    assert actuator_model_for(BalanceSpec()).ideal and measurement_model_for(BalanceSpec()).ideal


def test_a_delayed_noisy_lagging_robot_still_balances_for_a_second():
    """The issue's actuator and sensor levels together (5 ms lag, gains in [0.9, 1.1],
    0.3 N·m Coulomb, 1e-4 rad / 1e-2 rad/s noise, 1 tick of delay) on today's controller:
    bounded over 1 s (measured: ≈ 3.6 mm CoM error, 0.22 rad joint error over 2 s)."""
    spec = BalanceSpec(
        duration=1.0, torque_lag=0.005, gain_spread=0.1, coulomb_friction=0.3,
        encoder_noise=1e-4, velocity_noise=1e-2, ft_force_noise=1.0, ft_torque_noise=0.05,
        delay_ticks=1,
    )  # fmt: skip
    result = run_balance(spec, progress=False)
    assert result.bounded and set(result.qp_status_counts) == {"OK"}
    ideal = run_balance(BalanceSpec(duration=1.0), progress=False)
    assert result.com_max_m > 10 * ideal.com_max_m  # the imperfections do act


def test_wbc_balance_takes_the_hardware_options(tmp_path):
    out = tmp_path / "run.json"
    code = main(
        ["balance", "--duration", "0.2", "--delay-ticks", "1", "--torque-lag", "0.002",
         "--body-com-offset", "chest", "0.001", "0", "0", "--com-error", "0.001", "0", "0",
         "--com-error-bodies", "every", "--json", str(out)]
    )  # fmt: skip
    assert code == 0
    import json

    spec = json.loads(out.read_text())["spec"]
    assert spec["delay_ticks"] == 1 and spec["torque_lag"] == 0.002
    assert spec["body_com_offsets"] == [["chest", 0.001, 0.0, 0.0]]
    assert spec["com_error"] == [0.001, 0.0, 0.0] and spec["com_error_bodies"] == "every"


def test_the_true_com_error_is_not_shifted_by_the_model_error():
    """A 1 mm CoM-model error: the controller puts its *model's* CoM on the reference, so
    the true CoM sits ≈ 1 mm off it (measured 0.97 mm) while today's shifted metric reads
    ≈ 0.05 mm. true_com_error_max_m reports the former (over t ≥ 5 s)."""
    spec = BalanceSpec(duration=5.5, amplitude=0.0, com_error=(0.001, 0.0, 0.0))
    result = run_balance(spec, progress=False)
    assert result.bounded
    assert result.true_com_error_max_m == pytest.approx(1e-3, rel=0.1)
    # the error is horizontal (x): its horizontal part is all of it, to the CoM height's
    # tracking error (sub-micrometre standing still)
    assert result.true_com_error_xy_max_m == pytest.approx(result.true_com_error_max_m, rel=1e-2)
    assert result.com_max_m < 0.2e-3
    assert run_balance(BalanceSpec(duration=1.0), progress=False).true_com_error_max_m is None
