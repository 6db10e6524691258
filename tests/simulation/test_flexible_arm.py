"""The shipped flexible arm in the simulator against its modal analysis."""

import itertools

import numpy as np
import pytest

from wbc.analysis import modal_analysis
from wbc.model.loading import build_robot
from wbc.resources import urdf_path
from wbc.simulation import Simulator


@pytest.fixture(scope="module")
def clamped_arm():
    """urdf/flexible_arm.urdf with the hub joint locked (clamped hub)."""
    text = urdf_path("flexible_arm.urdf").read_text()
    return build_robot(text, name="flexible_arm", floating_base=False, locked_joints=["hub"])


def _release_first_mode(robot, amplitude, duration, dt=1e-3):
    modes = modal_analysis(robot)
    shape = modes.shapes[:, 0] / np.abs(modes.shapes[:, 0]).max()
    q0 = robot.q0.copy()
    q0[robot.elastic_q] = amplitude * shape
    sim = Simulator(robot, dt=dt, contact_model="none", q0=q0)
    u = sim.actuate()
    root = np.empty(round(duration / dt))
    for i in range(len(root)):
        sim.actuate(u)
        root[i] = sim.q[robot.elastic_q[0]]
    return modes, root


def _crossings(signal, dt):
    idx = np.flatnonzero((signal[:-1] < 0) & (signal[1:] >= 0))
    return (idx + signal[idx] / (signal[idx] - signal[idx + 1])) * dt


def test_free_oscillation_has_the_modal_frequency_and_damping(clamped_arm):
    """Released along mode 1, the clamped arm rings at f1 of the modal analysis (< 1 %), and
    its logarithmic decrement gives the modal damping ratio ζ1 (< 5 %)."""
    assert clamped_arm.na == 0 and len(clamped_arm.elastic_joints) == 8
    dt = 1e-3
    modes, root = _release_first_mode(clamped_arm, 0.01, 6.0, dt)
    times = _crossings(root, dt)
    f_sim = 1.0 / np.mean(np.diff(times))
    f1, zeta1 = modes.frequencies[0], modes.damping_ratios[0]
    # semi-implicit Euler with implicit stiffness shifts ω by O((h ω)²): 1e-4 here
    assert f_sim == pytest.approx(f1 * np.sqrt(1 - zeta1**2), rel=1e-2)
    peaks = [root[int(a / dt) : int(b / dt)].max() for a, b in itertools.pairwise(times)]
    n = len(peaks) - 1
    delta = np.log(peaks[0] / peaks[-1]) / n
    zeta_sim = delta / np.sqrt(4 * np.pi**2 + delta**2)
    assert zeta1 > 0
    assert zeta_sim == pytest.approx(zeta1, rel=5e-2)
