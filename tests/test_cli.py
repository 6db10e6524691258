"""The command line: outputs, JSON keys, and clear errors before any work."""

import json

import pytest

from wbc.cli import main

BALANCE_KEYS = {
    "com_rms_m",
    "com_max_m",
    "joint_error_max_rad",
    "fell",
    "diverged",
    "qp_status_counts",
    "tick_median_us",
    "realtime_factor",
}


def test_balance_writes_the_summary_json(tmp_path, capsys):
    out = tmp_path / "balance.json"
    code = main(["balance", "--duration", "0.5", "--frequency", "1.0", "--json", str(out)])
    assert code == 0
    result = json.loads(out.read_text())
    assert set(result) >= BALANCE_KEYS
    assert result["bounded"] is True
    assert result["diverged"] is False and result["fell"] is False
    assert result["qp_status_counts"] == {"OK": 500}
    assert result["com_rms_m"] < 1e-3
    assert "CoM error RMS" in capsys.readouterr().out


def test_balance_talos_two_feet_rigid(tmp_path):
    out = tmp_path / "talos.json"
    code = main(
        ["balance", "--robot", "talos", "--sim", "rigid", "--duration", "0.5", "--json", str(out)]
    )
    assert code == 0
    assert json.loads(out.read_text())["qp_status_counts"] == {"OK": 500}


def test_stability_json(tmp_path):
    out = tmp_path / "stability.json"
    assert (
        main(["stability", "--contacts", "two-feet", "--law", "lemma2", "--json", str(out)]) == 0
    )
    result = json.loads(out.read_text())
    assert result["n_states"] == 34 and len(result["eigenvalues"]) == 34
    assert result["max_real"] == pytest.approx(max(re for re, _ in result["eigenvalues"]))
    assert result["max_real"] < 0


def test_stability_json_of_the_readme_command_has_the_unstable_pair(tmp_path):
    """The README's command: classical law, 2016 gains, one foot (23 joints, 46 states)."""
    out = tmp_path / "classical.json"
    argv = ["stability", "--contacts", "left-foot", "--law", "classical", "--gains", "nava2016"]
    assert main([*argv, "--json", str(out)]) == 0
    result = json.loads(out.read_text())
    assert result["n_states"] == 46
    unstable = [complex(re, im) for re, im in result["eigenvalues"] if re > 1e-3]  # not the zeros
    assert len(unstable) == 2 and unstable[0] == pytest.approx(unstable[1].conjugate())
    assert result["max_real"] == pytest.approx(unstable[0].real)


@pytest.mark.parametrize(
    "argv, message",
    [
        (["balance", "--robot", "nao", "--duration", "0.1"], "unknown robot 'nao'"),
        (["balance", "--gains", "nava2017", "--duration", "0.1"], "gains='nava2017'"),
        (["balance", "--duration", "-1"], "duration"),
        (["stability", "--robot", "icbu"], "icub"),
    ],
)
def test_bad_input_is_a_clear_error(argv, message, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("wbc: error:") and message in err


def test_unwritable_output_fails_before_the_run(tmp_path, capsys, monkeypatch):
    import wbc.experiments.balance as balance

    def boom(*args, **kwargs):
        raise AssertionError("the run must not start")

    monkeypatch.setattr(balance, "run_balance", boom)
    target = tmp_path / "missing-dir" / "out.json"
    assert main(["balance", "--json", str(target)]) == 2
    assert "wbc: error:" in capsys.readouterr().err


def test_unknown_law_is_rejected_by_argparse():
    with pytest.raises(SystemExit):
        main(["balance", "--law", "magic"])
