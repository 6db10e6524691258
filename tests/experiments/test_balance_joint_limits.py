"""The joint-limit rows in the balance experiment: BalanceSpec fields and wbc balance options."""

import json

import pytest

import wbc.experiments.balance as balance
from wbc.cli import main
from wbc.exceptions import InvalidParameter


def test_the_spec_passes_the_joint_limits_to_the_controller(monkeypatch):
    """Off by default; on, the controller gets them with the spec's period as its own."""
    seen = []
    real = balance.momentum_balance

    def spy(*args, **kwargs):
        seen.append(kwargs)
        return real(*args, **kwargs)

    monkeypatch.setattr(balance, "momentum_balance", spy)
    balance.run_balance(balance.BalanceSpec(duration=0.01))
    balance.run_balance(
        balance.BalanceSpec(
            duration=0.01, joint_limits=True, joint_acceleration_limit=30.0, dt=0.002
        )
    )
    assert seen[0]["joint_limits"] is False
    assert (seen[1]["joint_limits"], seen[1]["joint_acceleration_limit"]) == (True, 30.0)
    assert seen[1]["control_period"] == 0.002


@pytest.mark.parametrize("fields", [{"joint_limits": "yes"}, {"joint_acceleration_limit": 0.0}])
def test_bad_joint_limit_fields_raise(fields):
    with pytest.raises(InvalidParameter):
        balance.BalanceSpec(**fields)


def test_wbc_balance_takes_the_joint_limit_options(tmp_path):
    out = tmp_path / "run.json"
    code = main(
        ["balance", "--duration", "0.02", "--joint-limits", "on",
         "--joint-acceleration-limit", "40", "--json", str(out)]
    )  # fmt: skip
    spec = json.loads(out.read_text())["spec"]
    assert code == 0 and spec["joint_limits"] is True
    assert spec["joint_acceleration_limit"] == 40.0
