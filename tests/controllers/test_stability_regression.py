"""Stability-regression suite: the laws' eigenvalues and closed-loop behaviour on iCub-23.

Golden numbers live in ``golden_stability.json`` beside this file; a change that moves them
beyond their tolerance fails loudly. Regenerate them deliberately with
``WBC_UPDATE_GOLDEN=1 pytest tests/controllers/test_stability_regression.py``.
"""

import json
import math
import os
from pathlib import Path

import numpy as np
import pytest

import wbc
from wbc.analysis.linearization import RigidClosedLoop, linearize
from wbc.controllers import momentum_balance
from wbc.experiments.balance import BalanceSpec, run_balance
from wbc.simulation import Simulator
from wbc.tasks.feet_fixed import feet_fixed_momentum_map

GOLDEN_FILE = Path(__file__).with_name("golden_stability.json")
UPDATE = os.environ.get("WBC_UPDATE_GOLDEN") == "1"
_golden = json.loads(GOLDEN_FILE.read_text()) if GOLDEN_FILE.exists() else {}
_measured: dict = {}

LEFT, BOTH = ("l_sole",), ("l_sole", "r_sole")


def golden(key, value, rel=0.05, abs_=1e-6):
    """Compare ``value`` with the stored golden number (or record it when updating).

    When updating, the value must still be a finite float (a NaN or inf golden would make
    every later comparison meaningless), and the file written must read back as measured.

    The tolerances are set by what a regression moves, far above what the arithmetic moves.
    Eigenvalues: those of a finite-difference Jacobian (FD_STEP) through LAPACK's eig; across
    OpenBLAS kernels (Haswell, Sandybridge, Katmai) they moved by ≤ 1.5e-8 1/s, and they are
    within 1.1e-4 (relative) of the golden file, written on another machine with linearize's
    step 1e-6; 5 % (2 % for the unstable pair) is a 10 % (4 %) gain change, the eigenvalues
    going as K_d or √K_p. Closed-loop metrics: see each test.
    """
    _measured[key] = value
    if UPDATE:
        assert isinstance(value, float) and math.isfinite(value), (key, value)
        return
    assert key in _golden, f"no golden value for {key}: run with WBC_UPDATE_GOLDEN=1"
    assert value == pytest.approx(_golden[key], rel=rel, abs=abs_), key


@pytest.fixture(scope="module", autouse=True)
def _write_golden():
    yield
    if UPDATE:  # re-read: other pytest-xdist workers may have written their keys meanwhile
        current = json.loads(GOLDEN_FILE.read_text()) if GOLDEN_FILE.exists() else {}
        merged = {**current, **_measured}
        GOLDEN_FILE.write_text(json.dumps(merged, indent=2, sort_keys=True) + "\n")
        written = json.loads(GOLDEN_FILE.read_text())
        assert {key: written.get(key) for key in _measured} == _measured


@pytest.fixture(scope="module")
def icub():
    return wbc.load_robot("icub", geometry=False)


FD_STEP = 1e-4
"""Finite-difference step of the linearization [rad, rad/s]: its error is round-off ∝ 1/step
at linearize's default 1e-6 (1.7e-5 of max |A|; 6.5e-8 at 1e-4, truncation appearing at 1e-3,
see tests/analysis/test_linearization_analytic.py), and the round-off is what moves the three
zero eigenvalues of the classical law off zero: ≤ 1.4e-4 at 1e-6, ≤ 3e-6 at 1e-4."""


def spectrum(robot, contacts, law, gains):
    controller = momentum_balance(robot, contacts, law=law, gains=gains)
    return linearize(controller, eps=FD_STEP).eigenvalues


# ---------------------------------------------------------------- linearization
def _split_zeros(ev):
    """The three eigenvalues nearest zero, and the others."""
    order = np.argsort(np.abs(ev))
    return ev[order[:3]], ev[order[3:]]


@pytest.mark.parametrize("contacts", [LEFT, BOTH], ids=["one-foot", "two-feet"])
def test_classical_law_with_uniform_gains_is_marginal(icub, contacts):
    """The classical law never feeds the angular-momentum integral back: three eigenvalues sit
    at zero (the robot's orientation about the stance foot drifts freely); with uniform
    postural stiffness all others are stable."""
    zeros, rest = _split_zeros(spectrum(icub, contacts, "classical", "uniform"))
    # the analytic model's zeros are 2e-13 (test_linearization_analytic), these are the FD's
    # round-off (FD_STEP); a feedback on the integrals would move them to the others' scale
    assert np.abs(zeros).max() < 1e-3
    assert rest.real.max() < -0.1
    key = "one_foot" if len(contacts) == 1 else "two_feet"
    golden(f"classical_uniform_{key}_max_real_excluding_zeros", float(rest.real.max()))


def test_classical_law_with_the_2016_gains_has_an_unstable_pair(icub):
    """The paper's result: with the 2016 postural stiffnesses (non-uniform: the stance leg
    stiffer), the classical law's zero dynamics have a complex pair in the right half-plane,
    besides the three zero eigenvalues; every other eigenvalue is stable."""
    zeros, rest = _split_zeros(spectrum(icub, LEFT, "classical", "nava2016"))
    assert np.abs(zeros).max() < 1e-3
    unstable = rest[rest.real > 0]
    assert len(unstable) == 2 and unstable[0] == pytest.approx(np.conj(unstable[1]))
    assert unstable[0].real > 1.0 and abs(unstable[0].imag) > 1.0
    assert rest[rest.real <= 0].real.max() < -0.1
    golden("classical_nava2016_one_foot_max_real", float(unstable[0].real), rel=0.02)
    golden("classical_nava2016_one_foot_unstable_frequency", float(abs(unstable[0].imag)), 0.02)


@pytest.mark.parametrize("contacts", [LEFT, BOTH], ids=["one-foot", "two-feet"])
@pytest.mark.parametrize("gains", ["nava2016", "uniform"])
def test_lemma2_law_is_asymptotically_stable(icub, contacts, gains):
    ev = spectrum(icub, contacts, "lemma2", gains)
    assert ev.real.max() < -0.1
    golden(f"lemma2_{gains}_{len(contacts)}_feet_max_real", float(ev.real.max()))


@pytest.mark.parametrize("contacts", [LEFT, BOTH], ids=["one-foot", "two-feet"])
def test_default_law_is_asymptotically_stable_and_well_damped(icub, contacts):
    ev = spectrum(icub, contacts, "default", None)
    assert ev.real.max() < -1.0
    golden(f"default_{len(contacts)}_feet_max_real", float(ev.real.max()))


# ---------------------------------------------------------------- closed loop at rest
def _perturbed_run(robot, contacts, law, gains, scale, duration, seed=3):
    """Start from a small perturbation in minimal coordinates (feet at their welds)."""
    controller = momentum_balance(robot, contacts, law=law, gains=gains, welded=True)
    loop = RigidClosedLoop(controller)
    rng = np.random.default_rng(seed)
    q0 = loop.configuration(scale * rng.standard_normal(loop.ns))
    sim = Simulator(robot, contact_model="rigid", q0=q0, contacts=contacts, clip_torques=False)
    q_err, h_err = [], []
    for _ in range(round(duration / sim.dt)):
        sim.actuate(controller.compute(sim.time, sim.q, sim.v))
        q_err.append(np.linalg.norm(controller.status.joint_error))
        h_err.append(np.linalg.norm(controller.status.momentum_error))
    return np.array(q_err), np.array(h_err)


@pytest.mark.parametrize("contacts", [LEFT, BOTH], ids=["one-foot", "two-feet"])
@pytest.mark.parametrize("gains", ["nava2016", "uniform"])
def test_lemma2_perturbed_start_converges(icub, contacts, gains):
    """A 1e-4 rad start converges, slowly: the postural modes decay as exp(−K̂_d t / 2) with
    the preset's K̂_d = 0.5 1/s, after a transient growth (×4–32 in the Euclidean joint norm:
    the M̄_j-weighted posture is soft on light joints). Larger starts (1e-2 rad) leave the
    linear range during that transient and diverge."""
    q_err, h_err = _perturbed_run(icub, contacts, "lemma2", gains, 1e-4, 8.0)
    # measured: the last second's peak 0.11–0.43 of the run's, the final ‖H̃‖ 1e-7–3e-6 of its
    # peak. A stable loop does not amplify round-off: across OpenBLAS kernels, threads and
    # proxsuite builds the final error moved by ≤ 2e-4 relative (nava2016, two feet; ≤ 1e-10
    # on one foot), and by 2.5e-4 from the golden file. 20 % is a 10 % change of K̂_d (the error
    # decays as exp(−K̂_d t / 2): e^∓0.2 at t = 8 s).
    assert q_err[-1000:].max() < 0.6 * q_err.max()
    assert h_err[-1] < 0.1 * h_err.max()
    key = f"lemma2_{gains}_perturbed_{len(contacts)}_feet_final_joint_error"
    golden(key, float(q_err[-1]), 0.2)


def test_classical_zero_dynamics_do_not_converge(icub):
    """Classical law, uniform gains, one foot: the momentum error vanishes while the posture
    does not come back (the marginal modes): H̃ → 0 does not imply q̃ → 0."""
    q_err, h_err = _perturbed_run(icub, LEFT, "classical", "uniform", 1e-4, 8.0)
    # measured: final ‖H̃‖ 2e-9 of its peak; the final ‖q̃‖ equal to 1e-12 relative across
    # OpenBLAS kernels, threads and proxsuite builds (the marginal modes only hold what the
    # start gave them: no growth, no amplification of round-off)
    assert h_err[-1] < 0.05 * h_err.max()
    assert q_err[-1000:].min() > 0.5 * q_err.max()
    golden("classical_uniform_perturbed_one_foot_final_joint_error", float(q_err[-1]), 0.2)


def test_classical_law_at_rest_shows_the_papers_unstable_zero_dynamics(icub):
    """The paper's figure: classical law, 2016 gains, one foot, started exactly at the
    equilibrium (no perturbation but round-off). The joint error grows exponentially at the
    linearization's rate (fitted on the envelope, one oscillation period per sample) while the
    momentum error stays near zero: the motion lives in the zero dynamics, until the robot is
    lost. The run stops once ‖q̃‖ passes 1e-2 rad, where the linear range ends."""
    ev = spectrum(icub, LEFT, "classical", "nava2016")
    lam = ev[np.argmax(ev.real)]
    controller = momentum_balance(icub, LEFT, "classical", gains="nava2016", welded=True)
    sim = Simulator(
        icub, contact_model="rigid", q0=controller.q_desired, contacts=LEFT, clip_torques=False
    )
    q_err, h_err = [], []
    while sim.time < 12.0 and (not q_err or q_err[-1] < 1e-2):
        sim.actuate(controller.compute(sim.time, sim.q, sim.v))
        q_err.append(np.linalg.norm(controller.status.joint_error))
        h_err.append(np.linalg.norm(controller.status.momentum_error))
    q_e, h_e = np.array(q_err), np.array(h_err)
    assert q_e[-1] >= 1e-2  # it does leave the equilibrium
    window = round(2 * np.pi / abs(lam.imag) / sim.dt)
    n = len(q_e) // window * window
    envelope = q_e[:n].reshape(-1, window).max(axis=1)
    h_envelope = h_e[:n].reshape(-1, window).max(axis=1)
    t = (np.arange(len(envelope)) + 0.5) * window * sim.dt
    grown = (envelope > 1e3 * envelope[0]) & (envelope < 1e-3)  # above the round-off floor
    # The start is round-off, so its bits differ between machines: the first windows' peak was
    # 2.511e-13 (OpenBLAS Haswell) and 2.514e-13 (Sandybridge, Katmai), the exit 6.034 s or
    # 6.035 s. Only the floor's magnitude matters: the fitted span is ln(1e-6 / floor) / λ ≈ 4 s,
    # more than 1 s for any floor below 1e-9. The rate is the linearization's whatever the seed:
    # the fit is 7e-4 (relative) from λ, 5 % is 70 times that.
    assert t[grown][-1] - t[grown][0] > 1.0
    rate = np.polyfit(t[grown], np.log(envelope[grown]), 1)[0]
    assert rate == pytest.approx(lam.real, rel=0.05)
    # H̃ = J_G q̇ would reach ‖J_G‖ |λ| ‖q̃‖ for a generic joint motion of this size
    j_g = feet_fixed_momentum_map(icub, controller.q_desired, LEFT)
    generic = np.linalg.norm(j_g, 2) * abs(lam) * envelope[grown]
    assert np.all(h_envelope[grown] < 1e-2 * generic)
    golden("classical_nava2016_one_foot_growth_rate", float(rate), rel=0.05)


# ---------------------------------------------------------------- CoM sinusoids
def _sinusoid(contacts, amplitude, frequency, sim, law="default", duration=30.0):
    return run_balance(
        BalanceSpec(
            contacts=contacts,
            law=law,
            amplitude=amplitude,
            frequency=frequency,
            duration=duration,
            sim=sim,
        )
    )


def test_literal_lemma2_loses_its_equilibrium_under_a_small_lateral_sinusoid():
    """Regression for what we found: lemma2 with q_j^d fixed cannot follow even a 5 mm,
    0.3 Hz lateral CoM sinusoid on one foot (its equilibrium disappears beyond about a
    millimetre of lateral offset). This must keep failing with the literal law..."""
    result = _sinusoid("left-foot", 0.005, 0.3, "rigid", law="lemma2", duration=8.0)
    assert result.joint_error_stop and not result.bounded


def test_default_law_follows_the_same_small_sinusoid():
    """... and keep passing with the default law, in the same setting."""
    result = _sinusoid("left-foot", 0.005, 0.3, "rigid", duration=8.0)
    assert result.bounded and result.com_rms_m < 5e-4


CASES = [
    ("left-foot", 0.05, 0.3, "rigid"),
    ("left-foot", 0.01, 0.3, "frictional"),
    ("two-feet", 0.035, 0.35, "rigid"),
    ("two-feet", 0.035, 0.35, "frictional"),
]


@pytest.mark.slow
@pytest.mark.parametrize("contacts,amplitude,frequency,sim", CASES)
def test_default_law_tracks_com_sinusoids_for_30_s(contacts, amplitude, frequency, sim):
    r = _sinusoid(contacts, amplitude, frequency, sim)
    assert r.bounded
    assert r.duration_s == pytest.approx(30.0)
    assert r.com_rms_m < 5e-3
    assert r.joint_error_max_rad < 0.2
    assert set(r.qp_status_counts) == {"OK"}
    if sim == "frictional":
        assert r.foot_slip_max_m < 1e-3 and r.foot_lift_max_m < 1e-3
    key = f"default_{contacts}_{sim}_{amplitude}"
    # 30 s of tracking by a stable loop: round-off stays round-off. With OpenBLAS's Haswell vs
    # Sandybridge kernels and proxsuite's AVX2 vs SSE2 build these moved by ≤ 5.2e-6 relative
    # (the frictional one-foot joint error; the others ≤ 1.4e-8), and they are within 4e-6 of
    # the golden file. 30 % is for the physics (a gain, the contact model, the law).
    golden(f"{key}_com_rms_m", r.com_rms_m, rel=0.3, abs_=1e-6)
    golden(f"{key}_joint_error_max_rad", r.joint_error_max_rad, rel=0.3, abs_=1e-4)


# ---------------------------------------------------------------- elastic ankles
def elastic_run(k, sim, law="rigid-equivalent", duration=30.0):
    spec = BalanceSpec(
        contacts="two-feet", amplitude=0.035, frequency=0.35, duration=duration, sim=sim,
        elastic_ankles=k, elastic_law=law,
    )  # fmt: skip
    return run_balance(spec, progress=False)


def assert_balances(result):
    # the golden com_rms of these runs moved by ≤ 6e-8 relative between OpenBLAS kernels and
    # proxsuite builds (softest springs, k = 10), and is within 1.2e-7 of the golden file
    assert result.bounded
    assert set(result.qp_status_counts) == {"OK"}
    assert result.com_rms_m < 5e-3
    assert result.foot_slip_max_m < 1e-3 and result.foot_lift_max_m < 1e-3


@pytest.mark.slow
@pytest.mark.parametrize("sim", ["rigid", "frictional"])
def test_series_elastic_ankles_balance_the_two_feet_sinusoid(sim):
    """Series-elastic ankle pitch, k = 5000 N·m/rad, lightly damped (d = 0.02 √k), 30 s of
    the 0.035 m, 0.35 Hz sinusoid, with the springs steered by the rigid-equivalent law
    (wbc.controllers.SeriesElasticController). The convergence to the rigid robot as k
    grows is in test_series_elastic.py."""
    result = elastic_run(5000.0, sim)
    assert_balances(result)
    golden(f"elastic_5000_{sim}_com_rms_m", result.com_rms_m, rel=0.3, abs_=1e-6)


@pytest.mark.slow
def test_softest_series_elastic_ankles_that_balance_on_frictional_feet():
    """The README's softest k: 10 N·m/rad still balances 30 s on frictional feet (the ankle
    springs deflect by up to ≈ 0.4 rad); 8 N·m/rad diverged within 1 s when measured."""
    result = elastic_run(10.0, "frictional")
    assert_balances(result)
    golden("elastic_10_frictional_com_rms_m", result.com_rms_m, rel=0.3, abs_=1e-6)


@pytest.mark.slow
def test_passive_series_elastic_ankles_balance_only_on_welded_feet():
    """The passive-joint law keeps each spring's torque at its current value: with the feet
    welded it balances (the internal wrenches take the ankle moments), on frictional feet it
    cannot put a moment on the soles and loses the robot (see test_series_elastic.py).

    12 s (4 periods), not 30: this law runs the Python tick (unactuated joints), 3.5× the
    compiled one's cost, and its CoM RMS over 12 s is within 2 % of the 30 s golden value
    (measured), so the periodic regime is reached and the golden check still applies."""
    result = elastic_run(5000.0, "rigid", law="passive", duration=12.0)
    assert_balances(result)
    golden("elastic_5000_com_rms_m", result.com_rms_m, rel=0.3, abs_=1e-6)
