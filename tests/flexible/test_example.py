"""Smoke test of examples/arm_flexible_vibration.py (short, headless)."""

from __future__ import annotations

import importlib.util
import json
import math
from pathlib import Path

EXAMPLE = Path(__file__).parents[2] / "examples" / "arm_flexible_vibration.py"
KEYS = {
    "residual_rigid_rad",
    "residual_flatness_rad",
    "residual_damped_rad",
    "settling_flatness_s",
    "settling_damped_s",
    "tracking_rms_rigid_rad",
    "tracking_rms_flatness_rad",
}


def test_arm_flexible_vibration_example(tmp_path, capsys):
    spec = importlib.util.spec_from_file_location("arm_flexible_vibration", EXAMPLE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    out_json, out_png = tmp_path / "arm.json", tmp_path / "arm.png"
    argv = ["--duration", "2.5", "--seed", "1", "--json", str(out_json), "--plot", str(out_png)]
    result = module.main(argv)
    printed = capsys.readouterr().out
    assert "residual rigid / flatness" in printed
    data = json.loads(out_json.read_text())
    assert set(data) >= KEYS
    assert all(math.isfinite(data[k]) for k in data)
    assert data == result
    assert data["residual_rigid_rad"] > 20 * data["residual_flatness_rad"]
    assert out_png.stat().st_size > 10_000
    assert module.__doc__.strip().count("\n") == 0
