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


@pytest.mark.parametrize("sim", ["rigid", "frictional"])
def test_balance_g1(tmp_path, sim):
    """G1's default run (3 cm, 0.3 Hz sinusoid, two feet), shortened to one period: every QP
    OK, CoM RMS under 1 mm (measured over the full 10 s: 0.011 mm in either simulator), feet
    still (measured: slip 0.003 mm, no lift, frictional)."""
    out = tmp_path / "g1.json"
    argv = ["balance", "--robot", "g1", "--sim", sim, "--duration", "3.4", "--json", str(out)]
    assert main(argv) == 0
    result = json.loads(out.read_text())
    assert result["qp_status_counts"] == {"OK": 3400}
    assert result["com_rms_m"] < 1e-3 and not result["fell"] and not result["diverged"]
    assert result["foot_slip_max_m"] < 1e-4 and result["foot_lift_max_m"] < 1e-4


@pytest.mark.parametrize("robot", ["icub", "g1"])
@pytest.mark.parametrize("contacts", ["left-foot", "right-foot"])
def test_stability_on_either_foot(tmp_path, robot, contacts):
    """``--contacts right-foot`` loads (it once failed: no standing configuration on
    'r_sole' alone) and the default law is stable on either foot."""
    out = tmp_path / "s.json"
    argv = ["stability", "--robot", robot, "--contacts", contacts, "--json", str(out)]
    assert main(argv) == 0
    result = json.loads(out.read_text())
    assert result["contacts"] == contacts and result["max_real"] < -0.5


def test_balance_on_the_right_foot(tmp_path):
    out = tmp_path / "right.json"
    argv = ["balance", "--contacts", "right-foot", "--sim", "rigid", "--amplitude", "0.01"]
    assert main([*argv, "--duration", "1.0", "--json", str(out)]) == 0
    result = json.loads(out.read_text())
    assert result["spec"]["contacts"] == "right-foot"
    assert result["qp_status_counts"] == {"OK": 1000} and result["com_rms_m"] < 1e-3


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


def test_stability_at_a_held_com_offset(tmp_path, capsys):
    """``--com-offsets`` sweeps static lateral CoM offsets (default law, Python tick): at 4 cm
    the closed loop is stable, the reference's per-tick iteration contracts, and plain
    Gauss–Newton's (α = 1) does not (radius 1.40 measured: the flip of issue 15)."""
    out = tmp_path / "offsets.json"
    argv = ["stability", "--contacts", "two-feet", "--com-offsets=-0.04:0.0:2"]
    assert main([*argv, "--backend", "python", "--json", str(out)]) == 0
    rows = json.loads(out.read_text())["offsets"]
    assert [r["offset_m"] for r in rows] == [-0.04, 0.0]
    for r in rows:
        assert r["max_real"] == pytest.approx(max(re for re, _ in r["eigenvalues"]))
        assert r["max_real"] < -1.0 and r["reference_radius"] < 1.0
    assert rows[0]["plain_gauss_newton_radius"] > 1.2
    assert "+0.0000" in capsys.readouterr().out


@pytest.mark.parametrize(
    "argv",
    [
        ["stability", "--com-offsets", "1:2"],
        ["stability", "--com-offsets", "a:b:3"],
        ["stability", "--com-offsets", "0:1:0"],
    ],
)
def test_stability_rejects_bad_offset_ranges(argv, capsys):
    with pytest.raises(SystemExit) as err:
        main(argv)
    assert err.value.code == 2
    assert "a:b:n" in capsys.readouterr().err


def test_stability_offset_needs_the_default_law(capsys):
    assert (
        main(["stability", "--contacts", "two-feet", "--law", "lemma2", "--com-offset", "0.01"])
        == 2
    )
    assert "default law" in capsys.readouterr().err
