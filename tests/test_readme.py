"""The README's Python examples run and print what the README says."""

import contextlib
import io
import re
from pathlib import Path

README = (Path(__file__).resolve().parents[1] / "README.md").read_text()


def _blocks(lang):
    return re.findall(rf"```{lang}\n(.*?)```", README, flags=re.S)


def test_python_example_prints_the_documented_output():
    code, output = re.search(r"```python\n(.*?)```\n\n```\n(.*?)```", README, flags=re.S).groups()
    documented = output.strip().splitlines()  # the output block right after the example
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        exec(compile(code, "README.md", "exec"), {})
    printed = out.getvalue().strip().splitlines()
    assert printed[0] == documented[0]  # the robot's repr
    assert printed[1].split()[0] == documented[1].split()[0] == "OK"
    assert printed[2] == documented[2]  # normal force sum equals m g (to 0.1 N)


def test_simulator_api_snippet_does_what_its_comments_say():
    import numpy as np
    import pinocchio as pin

    import wbc

    code = _blocks("python")[1]
    robot = wbc.load_robot("icub", geometry=False)
    ns = {"wbc": wbc, "robot": robot}
    exec(compile(code, "README.md", "exec"), ns)
    sim, u, y = ns["sim"], ns["u"], ns["y"]
    # the torque vector: zeros but the left knee's 1 N·m
    knee_torque = sim.actuator("icub.l_knee.torque")
    assert u.shape == (robot.na,) and u[knee_torque] == 1.0 and np.count_nonzero(u) == 1
    # three sensors registered, in the order asked, read after one period
    assert y.shape == (3,) and (ns["knee"], ns["fz"], ns["com_z"]) == (0, 1, 2)
    # reset: back at t = 0, perturbed reproducibly, the readings those of the new state
    assert sim.time == 0.0
    again = wbc.Simulator(robot, dt=1e-3, substeps=1, contact_model="rigid")
    again.reset(seed=0)
    np.testing.assert_array_equal(sim.q, again.q)
    assert not np.array_equal(sim.q, robot.q0)
    reading = sim.sense()
    knee_q = robot.model.joints[robot.model.getJointId("l_knee")].idx_q
    assert reading[ns["knee"]] == sim.q[knee_q]
    com = pin.centerOfMass(robot.model, robot.model.createData(), sim.q)
    assert abs(reading[ns["com_z"]] - com[2]) < 1e-12
    # the push is registered for t in [1.0, 1.1) s
    (push,) = sim.pushes
    assert push.active(1.05) and not push.active(0.9) and not push.active(1.2)
    np.testing.assert_array_equal(push.force, [0, 30, 0])
