"""Balancing in MuJoCo: ``wbc balance --sim mujoco``, sweep specs with ``sim = "mujoco"``, and the
classical law's one-foot instability, which must show in a second engine too."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

from wbc.cli import main
from wbc.experiments.balance import BalanceSpec, run_balance
from wbc.sweeps import parse_sweep, run_point

pytest.importorskip("mujoco")


def test_cli_balance_in_mujoco_with_json_and_replay(tmp_path: Path) -> None:
    out, replay = tmp_path / "m.json", tmp_path / "m.html"
    argv = ["balance", "--sim", "mujoco", "--duration", "0.5", "--json", str(out)]
    assert main([*argv, "--record", str(replay)]) == 0
    result = json.loads(out.read_text())
    assert result["spec"]["sim"] == "mujoco"
    assert result["qp_status_counts"] == {"OK": 500}
    assert not result["fell"] and not result["diverged"]
    assert result["com_rms_m"] < 1e-4  # the embedded simulator: 0.011 mm over 10 s
    # the replay animates the run that MuJoCo simulated: 0.5 s at 30 fps
    sys.path.insert(0, str(Path(__file__).parents[1] / "visualization"))
    from viz_helpers import replay_commands

    commands = replay_commands(replay.read_text())
    (animation,) = [c for c in commands if c["type"] == "set_animation"]
    clip = animation["animations"][0]["clip"]
    keys = {t["name"]: t for t in clip["tracks"]}[".position"]["keys"]
    assert len(keys) == 15  # frames at 0, 1/30, ..., 14/30 s (the last sample is at 0.499 s)


def test_g1_balances_in_mujoco() -> None:
    """The G1's declared soles (boxes from its foot spheres) carry it in MuJoCo too: 2 s of the
    default sinusoid, every QP OK (measured over 3 s: CoM RMS 0.014 mm, slip 0.075 mm; the
    embedded frictional simulator gives 0.011 mm and 0.003 mm over 10 s)."""
    result = run_balance(BalanceSpec(robot="g1", sim="mujoco", duration=2.0), progress=False)
    assert result.bounded and result.qp_status_counts == {"OK": 2000}
    assert result.com_rms_m < 1e-4 and result.foot_slip_max_m < 5e-4


def test_sweep_spec_with_the_mujoco_simulator() -> None:
    sweep = parse_sweep(
        {
            "base": {"duration": 0.3, "amplitude": 0.01, "frequency": 1.0},
            "grid": {"sim": ["frictional", "mujoco"]},
        }
    )
    rows = [run_point(point) for point in sweep.points()]
    assert [row["sim"] for row in rows] == ["frictional", "mujoco"]
    for row in rows:
        assert row["error"] == "" and row["bounded"] and row["qp_not_ok"] == 0


def test_classical_one_foot_instability_shows_in_mujoco_and_the_default_law_holds() -> None:
    """iCub on the left foot in the authors' posture, started at rest, CoM held.

    The classical law with the 2016 gains has a complex pair at Re λ = +3.82 1/s (see the
    stability suite): in MuJoCo the robot's settling into its soft contacts (≈ 0.05 mm) is
    the seed, and the robot is lost within a second or two (measured: 1.3 s; the embedded
    frictional simulator, seeded by round-off only: 4.6 s). The default law, in exactly the
    same setting, holds for the whole 15 s with a small joint error (measured: 0.005 rad,
    the soft contact's compliance; 0.05 rad would mean a slow drift).
    """

    def spec(law: str, gains: str | None) -> BalanceSpec:
        return BalanceSpec(
            contacts="left-foot", law=law, gains=gains, amplitude=0.0, duration=15.0, sim="mujoco"
        )

    classical = run_balance(spec("classical", "nava2016"), progress=False)
    # lost: a fall or the 1 rad joint-error stop (wbc.experiments.outcomes), within 15 s
    lost_at = classical.fell_at_s if classical.fell else classical.joint_error_stop_at_s
    assert not classical.bounded and lost_at is not None
    assert lost_at < 15.0
    default = run_balance(spec("default", "nava2016"), progress=False)
    assert default.bounded
    assert default.duration_s == pytest.approx(15.0)
    assert default.qp_status_counts == {"OK": 15000}
    assert default.joint_error_max_rad < 0.05
    assert np.isfinite(default.com_rms_m) and default.com_rms_m < 1e-4


def test_series_elastic_ankles_balance_in_mujoco() -> None:
    """k = 100 N·m/rad series-elastic ankle pitch, steered (rigid-equivalent), two feet, the
    35 mm 0.35 Hz sinusoid, 3 s. The springs are MuJoCo joint springs here; the CoM RMS is
    0.089 mm (embedded: 0.090 mm over the same 3 s, 0.08 mm over 30 s). 0.2 mm would mean
    the springs or the rotors differ between the two engines."""
    spec = BalanceSpec(
        amplitude=0.035, frequency=0.35, duration=3.0, sim="mujoco", elastic_ankles=100.0
    )
    result = run_balance(spec, progress=False)
    assert result.bounded
    assert result.qp_status_counts == {"OK": 3000}
    assert result.com_rms_m < 2e-4
