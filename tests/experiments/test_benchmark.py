"""``wbc bench --quick`` runs and reports every field (timings are not asserted: benchmarks
are measured on demand, not in tests)."""

import json
import math
import sys

import pytest

from wbc.cli import main

FIELDS = {
    "tick_median_us",
    "tick_p90_us",
    "tick_max_us",
    "floor_median_us",
    "tick_over_floor",
    *(
        f"stage_{k}_{stat}_us"
        for k in ("dynamics", "assembly", "qp", "torque_map")
        for stat in ("median", "p90", "max")
    ),
    "sim_rigid_step_us",
    "sim_frictional_step_us",
    "realtime_factor",
    "linearize_s",
    "tick_python_median_us",
    "sim_rigid_step_python_us",
    "sim_frictional_step_python_us",
    "tick_frame_task_median_us",
    "tick_frame_task_over_tick",
}


@pytest.mark.parametrize("robot", ["icub", "g1"])
def test_bench_quick_reports_every_field(tmp_path, capsys, robot):
    out = tmp_path / "bench.json"
    assert main(["bench", "--robot", robot, "--quick", "--json", str(out)]) == 0
    result = json.loads(out.read_text())
    assert set(result) >= FIELDS
    for key in FIELDS:
        assert math.isfinite(result[key]) and result[key] > 0, key
    # the stages partition the tick (up to the timer calls between them)
    stages = sum(
        result[f"stage_{k}_median_us"] for k in ("dynamics", "assembly", "qp", "torque_map")
    )
    assert 0.5 * result["tick_median_us"] < stages < 1.5 * result["tick_median_us"]
    printed = capsys.readouterr().out
    assert "controller tick" in printed
    # the backends in use are reported; with the kernels installed, the C++ floor too
    assert result["backend"] in ("kernel", "python")
    assert result["sim_backend"] in ("kernel", "python")
    # the stack runs in the compiled tick too, where the plain tick does
    assert result["tick_frame_task_backend"] == result["backend"]
    if result["backend"] == "kernel":
        for key in ("floor_compiled_median_us", "floor_compiled_proxsuite_median_us"):
            assert math.isfinite(result[key]) and result[key] > 0, key
    # MuJoCo side by side (extra wbc[mujoco]): both engines timed, or a message saying why not
    if result["mujoco"].startswith("mujoco "):
        for key in ("sim_mujoco_step_us", "sim_frictional_interleaved_step_us"):
            assert math.isfinite(result[key]) and result[key] > 0, key
        assert result["sim_frictional_over_mujoco"] == (
            result["sim_frictional_interleaved_step_us"] / result["sim_mujoco_step_us"]
        )
        assert result["realtime_factor_mujoco"] > 0
    else:
        assert "wbc[mujoco]" in result["mujoco"]
        assert math.isnan(result["sim_mujoco_step_us"])
    # TSID side by side (wbc.experiments.tsid_comparison): timed, or skipped saying why
    tsid_keys = ("tsid_tick_median_us", "tsid_wbc_tick_median_us", "tsid_over_wbc")
    if result["tsid"].startswith("skipped: "):
        assert all(math.isnan(result[key]) for key in tsid_keys)
    else:
        assert result["tsid"].startswith("tsid ")
        assert all(math.isfinite(result[key]) and result[key] > 0 for key in tsid_keys)
    assert "TSID" in printed


def test_bench_without_mujoco_skips_the_side_by_side_with_a_message(monkeypatch):
    from wbc.experiments import benchmark

    monkeypatch.setitem(sys.modules, "mujoco", None)  # import mujoco now raises ImportError
    result = benchmark._engines_side_by_side(None, (), None, 10)
    assert math.isnan(result["sim_mujoco_step_us"])
    assert math.isnan(result["sim_frictional_over_mujoco"])
    (row,) = benchmark._mujoco_rows(result)
    assert row[1].startswith("skipped") and 'pip install "wbc[mujoco]"' in row[1]
