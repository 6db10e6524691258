import json
import math
import os
import signal
import subprocess
import sys

import pytest

from wbc.cli import main
from wbc.exceptions import ChoiceError, ConfigError
from wbc.sweeps import (
    METRIC_FIELDS,
    TIMING_FIELDS,
    MissingDependency,
    parse_sweep,
    read_table,
    run_point,
    run_serial,
    run_sweep,
    runner,
    write_table,
)
from wbc.sweeps import cli as sweep_cli

# Two identical closed-loop runs in one process agree to round-off only: the first tick's
# torques already differ by ≈ 4e-15 (BLAS kernels depend on the alignment of the arrays), and
# the closed loop amplifies that (up to ≈ 5e-6 relative in the foot-slip metric after 0.3 s with
# sensor noise). So float metrics compare with a tolerance, verdicts, counts and text exactly.
RTOL = 1e-4

SPEC = {
    "base": {"duration": 0.2, "amplitude": 0.02, "frequency": 1.0, "seed": 1},
    "grid": {"law": ["default", "classical"], "noise_q": [0.0, 1e-3]},
}


def assert_same_rows(a, b):
    assert len(a) == len(b)
    for ra, rb in zip(a, b, strict=True):
        assert set(ra) == set(rb)
        for key in ra:
            if key in TIMING_FIELDS:
                continue
            va, vb = ra[key], rb[key]
            if isinstance(va, float) and not isinstance(va, bool):
                assert va == pytest.approx(vb, rel=RTOL, abs=1e-12), key
            else:
                assert va == vb, key


@pytest.fixture(scope="module")
def serial_rows():
    return run_serial(parse_sweep(SPEC).points())


@pytest.fixture(scope="module")
def client():
    distributed = pytest.importorskip("dask.distributed")
    cluster = distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=False, dashboard_address=None
    )
    with distributed.Client(cluster) as c:
        yield c
    cluster.close()


def test_serial_rows_are_complete_and_deterministic(serial_rows):
    assert [r["run"] for r in serial_rows] == [0, 1, 2, 3]
    for row in serial_rows:
        assert row["error"] == ""
        assert set(METRIC_FIELDS) <= set(row)
        assert row["bounded"] is (not (row["diverged"] or row["fell"] or row["joint_error_stop"]))
        counts = json.loads(row["qp_status_counts"])
        assert sum(counts.values()) == round(row["duration_s"] / 1e-3)
        assert row["qp_not_ok"] == sum(v for k, v in counts.items() if k != "OK")
    # same seeds -> same rows
    assert_same_rows(run_serial(parse_sweep(SPEC).points()[2:]), serial_rows[2:])
    # the noise changes the run
    assert serial_rows[0]["momentum_error_max"] != serial_rows[1]["momentum_error_max"]


def test_dask_matches_serial_and_reports_errors_in_rows(client, serial_rows):
    points = parse_sweep(SPEC).points()
    bad = {**points[0], "run": 4, "robot": "no_such_robot"}
    rows = runner.run_dask([*points, bad], client=client)
    assert_same_rows(rows[:4], serial_rows)
    assert rows[4]["run"] == 4 and rows[4]["robot"] == "no_such_robot"
    assert rows[4]["error"].startswith("RobotNotFound") and "icub" in rows[4]["error"]
    assert all(rows[4][k] is None for k in METRIC_FIELDS if k not in TIMING_FIELDS)


def _explode(point):
    if point["run"] == 1:
        raise RuntimeError("worker lost its mind")
    return {"run": point["run"], "value": 2 * point["x"]}


def test_a_task_that_raises_outside_run_point_is_a_row(client):
    points = [{"run": i, "x": i} for i in range(3)]
    rows = runner.run_dask(points, client=client, function=_explode)
    assert rows[0] == {"run": 0, "value": 0} and rows[2] == {"run": 2, "value": 4}
    assert rows[1]["run"] == 1 and "worker lost its mind" in rows[1]["error"]


def test_identical_points_are_all_run(client):
    """pure=False: equal points (a repeated seeded task) are not merged into one."""
    calls = [{"run": 0, "x": 1}, {"run": 0, "x": 1}]
    futures = client.map(_explode, calls, pure=False)
    assert len({f.key for f in futures}) == 2
    client.gather(futures)


def test_per_run_values_are_checked_in_the_worker():
    row = run_point({"run": 0, "law": "bogus", "duration": 0.01})
    assert row["error"].startswith("ChoiceError") and "bogus" in row["error"]
    row = run_point({"run": 0, "push_force_y": 10.0, "push_frame": "nope", "duration": 0.01})
    assert row["error"].startswith("FrameNotFound")
    assert row["bounded"] is None


def test_table_round_trip(tmp_path, serial_rows):
    rows = [*serial_rows, {**serial_rows[0], "run": 9, "error": "X: y", "com_max_m": None}]
    rows[0] = {**rows[0], "push_force": (0.0, 1.5, 0.0)}
    back = read_table(write_table(rows, tmp_path / "t.csv"))
    assert back[0]["push_force"] == [0.0, 1.5, 0.0]
    assert back[-1]["error"] == "X: y" and back[-1]["com_max_m"] is None
    for a, b in zip(rows[1:4], back[1:4], strict=True):
        for key in ("com_max_m", "bounded", "law", "qp_not_ok", "diverged_at_s"):
            assert b[key] == a[key]
    with pytest.raises(MissingDependency, match="pyarrow") if not _has("pyarrow") else _null():
        write_table(rows, tmp_path / "t.parquet")


def _has(module):
    try:
        __import__(module)
    except ImportError:
        return False
    return True


class _null:
    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False


def test_importing_sweeps_does_not_import_dask():
    code = "import sys, wbc.sweeps, wbc.sweeps.cli; print('dask' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_missing_dask_names_the_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "dask.distributed", None)
    with pytest.raises(MissingDependency, match=r"wbc\[sweep\]"):
        runner.run_dask([{"run": 0}])


def test_unknown_backend():
    with pytest.raises(ChoiceError, match="backend"):
        run_sweep(parse_sweep({}), backend="mpi")


def _parser():
    import argparse

    parser = argparse.ArgumentParser(prog="wbc")
    sweep_cli.add_sweep_parser(parser.add_subparsers(dest="command"))
    return parser


@pytest.mark.parametrize(
    ("text", "named"),
    [("[grid]\nampltude = [0.01]\n", "ampltude"), ("[grid]\namplitude = []\n", "amplitude")],
)
def test_cli_fails_before_scheduling(tmp_path, monkeypatch, text, named):
    def forbidden(*args, **kwargs):
        raise AssertionError("something was scheduled")

    monkeypatch.setattr(runner, "run_dask", forbidden)
    monkeypatch.setattr(runner, "run_serial", forbidden)
    monkeypatch.setattr(runner, "require_distributed", forbidden)
    path = tmp_path / "bad.toml"
    path.write_text(text)
    args = _parser().parse_args(["sweep", str(path), "--out", str(tmp_path / "o.csv")])
    with pytest.raises(ConfigError, match=named):
        args.func(args)
    assert not (tmp_path / "o.csv").exists()


def test_cli_serial_run_writes_table_and_plot(tmp_path, capsys):
    path = tmp_path / "one.toml"
    path.write_text(
        '[base]\nduration = 0.05\namplitude = 0.0\n[grid]\nrobot = ["icub", "nobot"]\n'
        '[plot]\nkind = "metric"\nx = "robot"\ny = "com_max_m"\n'
    )
    out, png = tmp_path / "r.csv", tmp_path / "r.png"
    args = _parser().parse_args(
        ["sweep", str(path), "--serial", "--out", str(out), "--plot", str(png)]
    )
    assert args.func(args) == 1  # one run raised
    rows = read_table(out)
    assert [r["robot"] for r in rows] == ["icub", "nobot"]
    assert rows[0]["bounded"] is True and math.isfinite(rows[0]["com_max_m"])
    assert rows[1]["error"].startswith("RobotNotFound")
    assert png.stat().st_size > 1000
    assert "1 raised" in capsys.readouterr().out
    args = _parser().parse_args(["sweep", str(path), "--dry-run"])
    assert args.func(args) == 0


# ---------------------------------------------------------------- stop and resume
RESUME_SPEC = (
    "[base]\nduration = 0.05\namplitude = 0.01\nfrequency = 1.0\nseed = 1\n"
    '[grid]\nlaw = ["default", "classical"]\nnoise_q = [0.0, 1e-3]\n'
)

KILLER = """
import os, signal, sys
import wbc.sweeps.runner as runner
from wbc.cli import main

serial = runner.run_serial

def run_or_die(point):
    if point["run"] == 2:  # a hard kill in the middle: no cleanup, no finally
        os.kill(os.getpid(), signal.SIGKILL)
    return runner.run_point(point)

runner.run_serial = lambda points, **kw: serial(points, **{**kw, "function": run_or_die})
main(["sweep", sys.argv[1], "--serial", "--no-progress", "--out", sys.argv[2]])
"""


def test_a_killed_sweep_keeps_its_rows_and_resumes_to_the_uninterrupted_table(
    tmp_path, monkeypatch, pytestconfig
):
    """A sweep SIGKILLed during run 2 keeps runs 0 and 1; --resume runs only 2 and 3.

    The merged table equals an uninterrupted run's: same rows, parameters, verdicts and
    counts exactly, float metrics to RTOL (two identical runs agree to round-off only, see
    RTOL above), timing columns excluded.
    """
    spec = tmp_path / "s.toml"
    spec.write_text(RESUME_SPEC)
    out = tmp_path / "resumed.csv"
    env = {**os.environ, "PYTHONPATH": str(pytestconfig.rootpath)}
    killed = subprocess.run(
        [sys.executable, "-c", KILLER, str(spec), str(out)], env=env, capture_output=True
    )
    assert killed.returncode == -signal.SIGKILL, killed.stderr.decode()[-2000:]
    assert [r["run"] for r in read_table(out)] == [0, 1]
    with out.open("a") as handle:  # a row cut short by a kill while it was written
        handle.write("2,default,0.")

    ran = []
    serial = runner.run_serial

    def spy(points, **kwargs):
        ran.extend(p["run"] for p in points)
        return serial(points, **kwargs)

    monkeypatch.setattr(runner, "run_serial", spy)
    argv = ["sweep", str(spec), "--serial", "--no-progress", "--out"]
    assert main([*argv, str(out), "--resume"]) == 0
    assert ran == [2, 3]
    reference = tmp_path / "reference.csv"
    assert main([*argv, str(reference)]) == 0
    assert_same_rows(read_table(out), read_table(reference))


def test_resume_refuses_the_table_of_another_sweep(tmp_path, capsys):
    spec = tmp_path / "s.toml"
    spec.write_text(RESUME_SPEC)
    out = tmp_path / "other.csv"
    out.write_text("run,law,error\n0,default,\n")
    assert main(["sweep", str(spec), "--serial", "--out", str(out), "--resume"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "another sweep" in err and str(out) in err
    text = RESUME_SPEC.replace('"classical"', '"lemma2"')
    spec.write_text(text.replace("noise_q = [0.0, 1e-3]", "noise_q = [0.0]"))
    good = tmp_path / "good.csv"
    write_table(
        [
            {**p, "error": "", **dict.fromkeys(METRIC_FIELDS)}
            for p in parse_sweep(
                {
                    "grid": {"law": ["default", "classical"], "noise_q": [0.0]},
                    "base": {"duration": 0.05, "amplitude": 0.01, "frequency": 1.0, "seed": 1},
                }
            ).points()
        ],
        good,
    )
    assert main(["sweep", str(spec), "--serial", "--out", str(good), "--resume"]) == 2
    assert "does not match" in capsys.readouterr().err


def test_a_large_sweep_needs_yes_and_shows_the_estimate_first(tmp_path, monkeypatch, capsys):
    from wbc.sweeps.spec import CONFIRM_RUNS

    spec = tmp_path / "big.toml"
    count = CONFIRM_RUNS + 1
    spec.write_text(
        f"[base]\nduration = 2.0\n[grid]\namplitude = {{ linspace = [0, 0.01, {count}] }}\n"
    )
    started = []
    monkeypatch.setattr(
        runner, "run_serial", lambda points, **kw: started.append(len(points)) or []
    )
    assert main(["sweep", str(spec), "--serial"]) == 2
    captured = capsys.readouterr()
    assert f"{count} runs" in captured.out and "estimated time" in captured.out
    assert "--yes" in captured.err and captured.err.count("\n") == 1
    assert started == []
    # the estimate: count × (2 s simulated / real-time factor 1 + 0.2 s set-up), in minutes
    minutes = round(count * (2.0 / sweep_cli.ESTIMATED_RTF + sweep_cli.SETUP_S) / 60)
    assert f"≈ {minutes} min" in captured.out
    assert main(["sweep", str(spec), "--serial", "--dry-run"]) == 0
    assert started == []
    assert main(["sweep", str(spec), "--serial", "--yes"]) == 0
    assert started == [count]


def _fake_row(point):
    return {**point, "error": "", **dict.fromkeys(METRIC_FIELDS), "com_max_m": 0.1 * point["run"]}


def test_dask_rows_stream_to_the_csv_as_they_complete(client, tmp_path):
    points = parse_sweep({"grid": {"law": ["default", "classical", "lemma2"]}}).points()
    path = tmp_path / "stream.csv"
    writer = runner.CsvRows(path, runner.row_columns(points))
    seen = []

    def on_row(row):
        writer.write(row)
        seen.append(len(read_table(path)))  # the row is in the file when the call returns

    rows = runner.run_dask(points, client=client, function=_fake_row, on_row=on_row)
    writer.close()
    assert seen == [1, 2, 3]
    done = runner.read_completed(path, points)
    assert sorted(done) == [0, 1, 2]
    assert [done[i]["com_max_m"] for i in range(3)] == [r["com_max_m"] for r in rows]


def test_sweep_over_g1_stances():
    """A sweep reaches G1 and every stance (``contacts`` includes the right foot)."""
    spec = {
        "base": {"robot": "g1", "sim": "rigid", "duration": 0.2, "amplitude": 0.01},
        "grid": {"contacts": ["two-feet", "left-foot", "right-foot"]},
    }
    rows = run_serial(parse_sweep(spec).points())
    assert [r["contacts"] for r in rows] == ["two-feet", "left-foot", "right-foot"]
    for row in rows:
        assert row["error"] == "" and row["bounded"], row
        assert json.loads(row["qp_status_counts"]) == {"OK": 200}
