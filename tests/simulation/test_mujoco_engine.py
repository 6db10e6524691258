"""``Simulator(engine="mujoco")`` behaves as the embedded simulator through the same API."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import wbc
from wbc.exceptions import PathNotFound

pytest.importorskip("mujoco")


@pytest.fixture(scope="module")
def icub() -> wbc.Robot:
    return wbc.load_robot("icub", geometry=False)


def test_sensor_and_actuator_paths_are_the_embedded_ones(icub: wbc.Robot) -> None:
    embedded = wbc.Simulator(icub)
    sim = wbc.Simulator(icub, engine="mujoco")
    assert sim.backend == "mujoco" and "engine='mujoco'" in repr(sim)
    assert sim.actuator_paths == embedded.actuator_paths
    paths = [
        "icub.l_knee.angle",
        "icub.l_knee.anglerate",
        "icub.l_knee.torque",
        "icub.com.z",
        "icub.l_sole.wrench.fz",
        "icub.r_sole.wrench.ty",
        "icub.root_link.position.z",
        "icub.root_link.orientation.w",
        "icub.l_sole.y@icub.r_sole",
    ]
    index = [sim.sensor(p) for p in paths]
    assert index == list(range(len(paths)))
    with pytest.raises(PathNotFound):
        sim.sensor("icub.l_knee.angel")
    u = sim.actuate()
    u[sim.actuator("icub.l_knee.torque")] = 1.5
    for _ in range(5):  # the soles, at z = 0 exactly, touch from the second step on
        sim.actuate(u)
    y = sim.sense()
    # every reading is the simulator's state read through Pinocchio, as in the embedded one
    model, data = icub.model, icub.model.createData()
    q = sim.q
    pin.framesForwardKinematics(model, data, q)
    assert y[0] == q[icub.actuated_q[list(icub.actuated_joints).index("l_knee")]]
    assert y[2] == 1.5
    assert y[3] == pytest.approx(pin.centerOfMass(model, data, q)[2], abs=1e-15)
    assert y[4] == sim.contact_wrenches["l_sole"][2] > 0.0
    assert y[6] == pytest.approx(data.oMf[icub.frame_id("root_link")].translation[2], abs=1e-15)


def test_reset_seed_and_set_state(icub: wbc.Robot) -> None:
    sim = wbc.Simulator(icub, engine="mujoco")
    zero = sim.actuate()
    runs = []
    for _ in range(2):
        sim.reset(seed=4)
        assert sim.time == 0.0
        start = sim.q
        for _ in range(20):
            sim.actuate(zero)
        runs.append((start, sim.q))
    assert not np.array_equal(runs[0][0], icub.q0)  # perturbed
    assert np.array_equal(runs[0][0], runs[1][0])
    assert np.array_equal(runs[0][1], runs[1][1])  # MuJoCo is deterministic after reset
    q, v = icub.q0.copy(), np.zeros(icub.nv)
    v[6] = 0.3
    sim.set_state(q, v)
    assert np.array_equal(sim.q, q) and np.array_equal(sim.v, v)
    sim.actuate(zero)
    assert sim.q[icub.model.joints[2].idx_q] != q[icub.model.joints[2].idx_q]  # it moved


@pytest.mark.parametrize("engine", ["wbc", "mujoco"])
def test_push_impulse_changes_the_momentum(icub: wbc.Robot, engine: str) -> None:
    """In free fall without gravity a push changes P by F·T and L_O by ∫ (p × F + τ) dt.

    Semi-implicit Euler conserves momentum of a spinning multibody only to O(h): measured
    0.4 % (linear) and 0.3 % (angular, MuJoCo) after this 50 ms push, hence the 1 %. A push
    applied at the body's CoM instead of the frame origin would be 10 % off in L_O.
    """
    model, data = icub.model, icub.model.createData()
    force, torque, duration = np.array([0.0, 30.0, 5.0]), np.array([1.0, 0.0, 0.5]), 0.05
    sim = wbc.Simulator(icub, contact_model="none", gravity=[0, 0, 0], engine=engine)
    sim.add_push("chest", force=force, torque=torque, start=0.0, duration=duration)

    def momentum(q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        h = pin.computeCentroidalMomentum(model, data, q, v)
        return h.linear.copy(), h.angular + np.cross(data.com[0], h.linear)

    p0, l0 = momentum(sim.q, sim.v)
    expected_l = np.zeros(3)
    chest = icub.frame_id("chest")
    zero = sim.actuate()
    for k in range(100):
        if k < 50:
            pin.framesForwardKinematics(model, data, sim.q)
            expected_l += sim.dt * (np.cross(data.oMf[chest].translation, force) + torque)
        sim.actuate(zero)
    p1, l1 = momentum(sim.q, sim.v)
    assert np.linalg.norm(p1 - p0 - force * duration) <= 0.01 * np.linalg.norm(force * duration)
    assert np.linalg.norm(l1 - l0 - expected_l) <= 0.01 * np.linalg.norm(expected_l)


def test_blow_up_raises(icub: wbc.Robot, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)  # MuJoCo writes its warnings to ./MUJOCO_LOG.TXT
    sim = wbc.Simulator(icub, contact_model="none", clip_torques=False, engine="mujoco")
    u = np.full(icub.na, 1e9)
    with pytest.raises(wbc.SimulationDiverged):
        for _ in range(10):
            sim.actuate(u)
    assert np.isfinite(sim.q).all()  # the last good state is kept


def test_balances_with_the_default_law_and_the_soles_do_not_creep(icub: wbc.Robot) -> None:
    """Two feet, a 35 mm 0.35 Hz sinusoid, 3 s: the controller tracks the CoM in MuJoCo.

    The embedded simulator gives 0.017 mm RMS (over 30 s); MuJoCo about the same. Regression:
    with MuJoCo's own friction settings (no noslip pass, solref 0.02 s, pyramidal cone) the
    soles crept apart under the stance's internal forces, 7 mm in these 3 s (and 28 mm in
    the 10-s ``wbc balance`` run), within the friction cone; now they stay within 0.05 mm
    (measured), and 0.1 mm is the bound.
    """
    from wbc.references import Sinusoid

    feet = tuple(icub.contacts)
    controller = wbc.momentum_balance(
        icub, feet, com_reference=Sinusoid(amplitude=0.035, frequency=0.35)
    )
    sim = wbc.Simulator(icub, q0=controller.q_desired, contacts=feet, engine="mujoco")
    model, data = icub.model, icub.model.createData()

    def soles() -> np.ndarray:
        pin.framesForwardKinematics(model, data, sim.q)
        return np.array([data.oMf[icub.contact(f).frame_id].translation for f in feet])

    start = soles()
    slip = 0.0

    def watch(_: wbc.Simulator) -> None:
        nonlocal slip
        if sim.steps % 50 == 0:
            slip = max(slip, float(np.abs(soles() - start)[:, :2].max()))

    log = wbc.run(sim, controller, duration=3.0, callbacks=[watch])
    errors = np.array([np.linalg.norm(s.com_error) for s in log.status[500:]])
    assert {s.qp_status for s in log.status} == {"OK"}
    assert np.sqrt(np.mean(errors**2)) < 5e-5
    assert slip < 1e-4
    fz = sum(w[:, 2] for w in log.wrenches.values())
    assert np.all(np.abs(fz[500:] / (icub.mass * 9.81) - 1.0) < 0.05)  # the CoM accelerates
