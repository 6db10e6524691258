"""Stability of the default law in every stance and at a held posture (issue #15, item 5).

The held posture's configuration is checked against forward kinematics (stance sole flat at
z = 0, CoM over its centre: the standing solver's own tolerance, 1e-12 on the residual); the
eigenvalues come from the finite-difference linearization (``wbc stability``'s default).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import wbc
from wbc.analysis.linearization import linearize
from wbc.cli import main
from wbc.exceptions import JointNotFound
from wbc.model.standing import held_posture_configuration

POSTURE_DEG = {"r_hip_pitch": 40.0, "r_knee": -50.0, "l_shoulder_roll": 40.0}


@pytest.fixture(scope="module")
def icub() -> wbc.Robot:
    return wbc.load_robot("icub")


@pytest.mark.parametrize("stance", ["two-feet", "left-foot", "right-foot"])
def test_default_law_is_stable_in_every_stance(icub: wbc.Robot, stance: str) -> None:
    ctrl = wbc.momentum_balance(icub, icub.contact_set(stance), backend="python")
    assert linearize(ctrl).max_real < -0.5


def test_held_posture_stands_and_is_stable(icub: wbc.Robot) -> None:
    contacts = icub.contact_set("left-foot")
    posture = {j: float(np.deg2rad(a)) for j, a in POSTURE_DEG.items()}
    q = held_posture_configuration(icub, contacts, posture)
    data = icub.model.createData()
    pin.framesForwardKinematics(icub.model, data, q)
    sole = icub.contact(contacts[0])
    placement = data.oMf[sole.frame_id]
    assert abs(placement.translation[2]) < 1e-9
    assert abs(placement.rotation[2, 2] - 1.0) < 1e-9  # flat
    centre = placement.act(np.array([np.mean(sole.x_range), np.mean(sole.y_range), 0.0]))
    com = pin.centerOfMass(icub.model, data, q)
    np.testing.assert_allclose(com[:2], centre[:2], atol=1e-9)
    # the swing knee is where it was asked (the solver moves the stance leg and the base)
    knee = icub.model.joints[icub.joint_id("r_knee")].idx_q
    assert abs(q[knee] - posture["r_knee"]) < np.deg2rad(5.0)
    held = wbc.momentum_balance(icub, contacts, q_desired=q, backend="python")
    plain = wbc.momentum_balance(icub, contacts, backend="python")
    held_max, plain_max = linearize(held).max_real, linearize(plain).max_real
    assert held_max < -0.5
    assert abs(held_max - plain_max) > 0.05  # the posture changed the closed loop


def test_cli_posture_option(tmp_path: Path, icub: wbc.Robot) -> None:
    posture = tmp_path / "posture.toml"
    posture.write_text("".join(f"{j} = {a}\n" for j, a in POSTURE_DEG.items()))
    out = tmp_path / "out.json"
    args = ["stability", "--contacts", "left-foot", "--posture", str(posture)]
    assert main([*args, "--show", "0", "--json", str(out)]) == 0
    cli_max = json.loads(out.read_text())["max_real"]
    q = held_posture_configuration(
        icub, ("l_sole",), {j: float(np.deg2rad(a)) for j, a in POSTURE_DEG.items()}
    )
    ctrl = wbc.momentum_balance(icub, ("l_sole",), q_desired=q)
    assert cli_max == pytest.approx(linearize(ctrl).max_real, abs=1e-9)
    bad = tmp_path / "bad.toml"
    bad.write_text("no_such_joint = 3.0\n")
    assert main(["stability", "--posture", str(bad)]) == 2
    assert main(["stability", "--posture", str(tmp_path / "missing.toml")]) == 2
    text = tmp_path / "text.json"
    text.write_text('{"r_knee": "bent"}')
    assert main(["stability", "--posture", str(text)]) == 2
    with pytest.raises(JointNotFound):
        held_posture_configuration(icub, ("l_sole",), {"no_such_joint": 0.0})


def _yoga_posture_names() -> list[str]:
    from wbc.model import robot_spec

    yoga = robot_spec("icub").yoga
    return [p.name for p in yoga.postures] if yoga is not None else []


@pytest.mark.parametrize("name", _yoga_posture_names())
def test_every_yoga_posture_is_stable_with_the_tracked_swing_sole(
    icub: wbc.Robot, name: str
) -> None:
    """Each of iCub's declared yoga postures held on the left foot as YOGA++ holds it: the
    right sole a ``FrameTask`` tracked at the dynamic level (K_p 400, as ``[yoga]``
    declares) where q^d has it. Measured max Re λ from −2.15 to −1.70 1/s over the nine
    (−1.82 to −1.28 with the sole a task of q^d only); asked: < −1 (central differences,
    step 1e-4: truncation ~1e-8 relative)."""
    from wbc.model import robot_spec
    from wbc.tasks import FrameTask

    spec = robot_spec("icub").yoga
    assert spec is not None
    (posture,) = [p for p in spec.postures if p.name == name]
    contacts = icub.contact_set("left-foot")
    angles = {j: float(np.deg2rad(a)) for j, a in posture.joints_deg.items()}
    q_held = held_posture_configuration(icub, contacts, angles)
    ctrl = wbc.momentum_balance(icub, contacts, q_desired=q_held, backend="python")
    v0 = np.zeros(icub.nv)
    data = icub.model.createData()
    pin.framesForwardKinematics(icub.model, data, q_held)
    t = 0.0
    ctrl.compute(t, q_held, v0)
    task = FrameTask(icub, "r_sole", tracking_kp=spec.swing_tracking_kp, name="swing")
    task.set_target(data.oMf[icub.frame_id("r_sole")].copy())
    ctrl.add_task(task)
    for _ in range(200):  # the task's reference filter and q^d at rest
        t += 1e-3
        ctrl.compute(t, q_held, v0)
    assert linearize(ctrl, eps=1e-4, t=t).max_real < -1.0
