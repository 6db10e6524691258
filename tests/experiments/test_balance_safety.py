"""The safety layer in a balancing run: off by default, and an encoder spike end to end."""

import json

import numpy as np
import pytest

from wbc.cli import main
from wbc.controllers import SafetyLayer
from wbc.exceptions import InvalidParameter
from wbc.experiments.balance import BalanceSpec, run_balance
from wbc.experiments.safety import safety_layer_for

SPIKE = {"encoder_spike_size": 0.5, "encoder_spike_tick": 100, "encoder_spike_joint": "r_knee"}


def test_the_layer_is_off_by_default_and_on_with_any_of_its_fields():
    assert safety_layer_for(BalanceSpec()) is None
    assert safety_layer_for(BalanceSpec(safety=True)) == SafetyLayer()
    assert safety_layer_for(BalanceSpec(torque_rate_limit=500.0)) == SafetyLayer(
        torque_rate_limit=500.0
    )
    assert safety_layer_for(BalanceSpec(spike_threshold=0.1, max_spike_ticks=2)) == SafetyLayer(
        encoder_spike=0.1, max_spike_ticks=2
    )
    for kwargs in (
        {"safety": 1},
        {"torque_rate_limit": -1.0},
        {"spike_threshold": float("inf")},
        {"max_spike_ticks": -1},
        {"encoder_spike_size": -0.1},
        {"encoder_spike_tick": 1.0},
        {"encoder_spike_joint": 3},
    ):
        with pytest.raises(InvalidParameter):
            BalanceSpec(**kwargs)


@pytest.fixture(scope="module")
def runs():
    """0.3 s of iCub balancing on the sinusoid: spike-free, spiked, spiked behind the layer."""
    base = BalanceSpec(duration=0.3)
    return {
        name: run_balance(BalanceSpec(**{**vars(base), **extra}), keep_series=True, progress=False)
        for name, extra in (
            ("clean", {}),
            ("spiked", SPIKE),
            ("safe", {**SPIKE, "safety": True}),
        )
    }


def test_an_encoder_spike_jumps_the_torques_unless_the_layer_rejects_it(runs):
    """A 0.5 rad spike on r_knee's encoder for one period (t = 0.1 s). Without the layer the
    torques jump by X ≈ 6.7 N·m (measured, l_hip_roll). Behind it the run is the spike-free
    one within 1e-3 N·m: the tick is computed from the last good sample extrapolated, which
    differs from the true state by Δq ≈ ½ q̈ dt² and Δq̇ ≈ q̈ dt, |q̈| dt² ≤ 8e-9 rad at that
    tick on the spike-free run (measured); the momentum and posture loops turn that Δq̇ into
    3.2e-5 N·m (measured: ≈ 4 N·m·s/rad), and the 1e-3 N·m tolerance is 30 times that."""
    clean, spiked, safe = (runs[k].series["tau"] for k in ("clean", "spiked", "safe"))
    jump = np.abs(spiked[100] - clean[100]).max()
    assert 6.0 < jump < 7.5
    np.testing.assert_array_equal(spiked[:100], clean[:100])  # the fault starts at tick 100
    np.testing.assert_allclose(safe, clean, rtol=0, atol=1e-3)
    result = runs["safe"]
    assert (result.safety_spikes, result.safety_stop_reason) == (1, "")
    assert result.safety_stopped_at_s is None and result.bounded
    assert runs["clean"].safety_spikes == 0 and runs["spiked"].safety_spikes == 0


def test_wbc_balance_takes_the_safety_options_and_reports_the_stop(tmp_path, capsys):
    """Five consecutive spikes with max_spike_ticks = 2: stop at the 3rd, tick 102."""
    out = tmp_path / "run.json"
    code = main(
        ["balance", "--duration", "0.15", "--encoder-spike-size", "0.5",
         "--encoder-spike-tick", "100", "--encoder-spike-ticks", "5", "--max-spike-ticks", "2",
         "--torque-rate-limit", "5000", "--json", str(out)]
    )  # fmt: skip
    result = json.loads(out.read_text())
    assert code == 0 and result["spec"]["torque_rate_limit"] == 5000.0
    assert result["safety_stop_reason"] == "encoder_spikes" and result["safety_spikes"] == 3
    assert result["safety_stopped_at_s"] == pytest.approx(0.102, abs=1e-12)
    assert "stopped at t=0.102 s" in capsys.readouterr().out
