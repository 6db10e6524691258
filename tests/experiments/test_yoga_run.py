"""YOGA++ in closed loop (the frictional simulator, iCub): a shortened run and the example."""

import importlib.util
import json
from dataclasses import replace
from pathlib import Path

import pytest

from wbc.experiments import run_yoga
from wbc.model import robot_spec

EXAMPLE = Path(__file__).parents[2] / "examples" / "humanoid_icub_yoga.py"


def shortened_spec(**changes):
    """iCub's [yoga] with two postures and shortened timings (it completes in ≈ 12 s)."""
    base = robot_spec("icub").yoga
    postures = tuple(replace(p, duration=0.8, hold=0.2) for p in base.postures[:2])
    return replace(
        base, postures=postures, settle=0.3, lift_duration=1.0, com_duration=2.0, **changes
    )


def test_shortened_yoga_on_the_left_foot_meets_the_acceptance_limits():
    """One side, two postures, shortened timings: the sequence completes through the
    measured touchdown, with the issue's limits (no FAILED QP, SOFT on ≤ 0.1 % of the
    ticks, slip < 1 mm, CoM and swing-foot RMS < 5 mm, torque jump at switches < 2 N·m)."""
    spec = shortened_spec()
    # 20 s covers the whole shortened sequence (it completes at 11.9 s)
    result = run_yoga("icub", side="left", spec=spec, duration=20.0)
    names = [p["name"] for p in result.phases]
    assert result.completed, names
    assert names[-1] == "done" and "touchdown_r_sole" in names
    assert not result.fell
    counts = result.qp_status_counts
    assert counts.get("FAILED", 0) == 0
    assert counts.get("SOFT", 0) <= 1e-3 * sum(counts.values())
    assert result.max_stance_slip_mm < 1.0
    assert result.com_error_rms_mm < 5.0
    assert result.swing_foot_tracking_rms_mm < 5.0
    assert result.max_torque_jump_at_switch_nm < 2.0
    assert result.touchdown_peak_force_n > 50.0  # touchdown was sensed


def test_example_smoke(capsys):
    """The example runs headless: two feet held for ``settle`` (1 s), then the CoM moves
    towards the left sole following its reference (error RMS well under 1 mm in the first
    second of the transition, while the CoM is < 2 cm off the middle); not completed in
    2 s (exit status 1)."""
    spec = importlib.util.spec_from_file_location("humanoid_icub_yoga", EXAMPLE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    assert module.main(["--duration", "2.0", "--side", "left", "--postures", "1"]) == 1
    out = capsys.readouterr().out
    summary = json.loads(out[: out.index("\n}\n") + 2])
    assert not summary["completed"] and not summary["fell"]
    assert summary["com_error_rms_mm"] < 1.0
    assert summary["duration_s"] == pytest.approx(2.0, abs=1e-9)
    lines = [line.split() for line in out.splitlines() if line.startswith("  ") and ".." in line]
    assert [line[-1] for line in lines] == ["two_feet", "com_to_left"]
    assert float(lines[0][2]) == pytest.approx(1.0, abs=1e-9)  # two_feet ends after settle


def test_shortened_yoga_with_the_swing_foot_in_the_reference_only():
    """``swing_tracking_kp = 0``: the swing foot is a task of q^d only. The joints then stay
    nearer q^d (max |q − q^d| 0.35 rad measured; with the dynamic-level tracking of the test
    above, 1.25 rad, the arms at the lift) and the stance does not creep (0.05 mm), but the
    swing foot lags its fast shortened targets (16.9 mm RMS, not asserted: the trade-off of
    the README's YOGA++ section). Bounds: about twice the measured values, and the
    acceptance's slip."""
    spec = shortened_spec(swing_tracking_kp=0.0)
    result = run_yoga("icub", side="left", spec=spec, duration=20.0)
    assert result.completed and not result.fell
    assert set(result.qp_status_counts) == {"OK"}
    assert result.max_stance_slip_mm < 1.0
    assert result.joint_error_max_rad < 0.66
    assert result.swing_foot_tracking_rms_mm > 1.0  # the task was not tracked by the torques
