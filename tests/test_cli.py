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


def test_balance_with_the_disturbance_observer(tmp_path):
    """--disturbance-observer on: a 10 % gain spread that stops today's law at 0.70 s (same
    robot in tests/controllers/test_disturbance_observer.py) is held through 1 s."""
    out = tmp_path / "dist.json"
    argv = ["balance", "--duration", "1.0", "--gain-spread", "0.1", "--error-seed", "740963"]
    options = ["--disturbance-observer", "on", "--observer", "on", "--reference-limits", "on"]
    code = main([*argv, *options, "--json", str(out)])
    assert code == 0
    result = json.loads(out.read_text())
    assert result["spec"]["disturbance_observer"] is True and result["spec"]["observer"]
    assert result["spec"]["reference_limits"] is True
    assert result["bounded"] is True and result["joint_error_max_rad"] < 0.3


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


# ---------------------------------------------------------------- every class: exit 2, one line
BAD_FILES = {
    "gains-type.toml": '[momentum]\nkp_linear = "fast"\nki_linear = 1\nkp_angular = 1\n'
    "[two_feet]\nposture_kp = 1\nposture_kd = 1\n",
    "gains-ragged.toml": "[momentum]\nkp_linear = [[1, 0], [0]]\nki_linear = 1\nkp_angular = 1\n"
    "[two_feet]\nposture_kp = 1\nposture_kd = 1\n",
    "gains-table.toml": "momentum = 5\n[two_feet]\nposture_kp = 1\nposture_kd = 1\n",
    "sweep-nan.toml": "[grid]\namplitude = { range = [0, nan, 0.01] }\n",
    "sweep-linspace.toml": '[grid]\namplitude = { linspace = ["a", 0.03, 3] }\n',
    "sweep-count.toml": "[grid]\namplitude = { linspace = [0, 0.03, 1000000000000] }\n",
    "sweep-by.toml": "[grid]\namplitude = [0.01]\n[plot]\nby = 5\n",
    "sweep-integers.toml": "[random]\nn = 2\nseed_run = { integers = [0, 1e30] }\n",
    "robot-bad.toml": 'name = "x"\nurdf = "x.urdf"\nfloating_base = "yes"\n',
}


@pytest.mark.parametrize(
    ("argv", "named"),
    [
        (["balance", "--gains", "@gains-type.toml"], "kp_linear"),
        (["balance", "--gains", "@gains-ragged.toml"], "kp_linear"),
        (["balance", "--gains", "@gains-table.toml"], "momentum"),
        (["balance", "--gains", "@latin1.toml"], "UTF-8"),
        (["stability", "--contacts", "two-feet", "--gains", "@gains-type.toml"], "kp_linear"),
        (["sweep", "@sweep-nan.toml", "--dry-run"], "amplitude"),
        (["sweep", "@sweep-linspace.toml", "--dry-run"], "amplitude"),
        (["sweep", "@sweep-count.toml", "--dry-run"], "amplitude"),
        (["sweep", "@sweep-by.toml", "--dry-run"], "by"),
        (["sweep", "@sweep-integers.toml"], "seed_run"),
        (["balance", "--elastic-ankles", "-5"], "elastic_ankles"),
        (["balance", "--frequency", "1e-308"], "frequency"),
        (["balance", "--seed", "-1"], "seed"),
        (["balance", "--amplitude", "nan"], "amplitude"),
        (["balance", "--duration", "inf"], "duration"),
        (["balance", "--body-com-offset", "chest", "x", "0", "0"], "--body-com-offset"),
        (["balance", "--body-com-offset", "chest", "nan", "0", "0"], "body_com_offsets"),
        (["balance", "--mass-spread", "1"], "mass_spread"),
        (["balance", "--delay-ticks", "-1"], "delay_ticks"),
        (["balance", "--torque-lag", "-0.1"], "torque_lag"),
        (["balance", "--robot", "../robots/icub"], "unknown robot"),
        (["info", "../robots/icub"], "unknown robot"),
        (["stability", "--robot", "robots/icub.toml"], "unknown robot"),
        (["info", "--robot-file", "@robot-bad.toml"], "floating_base"),
        (["balance", "--robot-file", "@robot-bad.toml"], "floating_base"),
        (["balance", "--json", "@missing-dir/out.json"], "cannot write"),
        (["stability", "--json", "@tmp"], "directory"),
        (["sweep", "@sweep-nan.toml", "--out", "@missing-dir/o.csv"], "amplitude"),
    ],
)
def test_every_bad_input_class_exits_2_with_one_line(tmp_path, capsys, monkeypatch, argv, named):
    """Bad gains are found when the controller is built, before the closed loop: those runs
    are bounded to 10 ticks; every other case must fail before ``run_balance`` is called.
    ``@NAME`` in argv is the file NAME in tmp_path (``@tmp``: tmp_path itself)."""
    import wbc.experiments.balance as balance

    def forbidden(*args, **kwargs):
        raise AssertionError("the run must not start")

    if "--gains" in argv:
        argv = [*argv, "--duration", "0.01"] if argv[0] == "balance" else argv
    else:
        monkeypatch.setattr(balance, "run_balance", forbidden)
    for name, text in BAD_FILES.items():
        (tmp_path / name).write_text(text)
    (tmp_path / "latin1.toml").write_bytes(b"# r\xe9glage\n")
    argv = [
        (str(tmp_path) if a == "@tmp" else str(tmp_path / a[1:])) if a.startswith("@") else a
        for a in argv
    ]
    assert main(argv) == 2
    captured = capsys.readouterr()
    assert captured.err.startswith("wbc: error:") and captured.err.count("\n") == 1
    assert named in captured.err and "Traceback" not in captured.err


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
