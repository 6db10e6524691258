"""Smoke test of the standing example in both contact models (a short, headless run)."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

EXAMPLE = Path(__file__).parents[2] / "examples" / "humanoid_icub_stand.py"


@pytest.mark.parametrize("model", ["rigid", "frictional"])
def test_humanoid_icub_stand(model, capsys):
    spec = importlib.util.spec_from_file_location("humanoid_icub_stand", EXAMPLE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    result = module.main(["--duration", "0.2", "--sim", model, "--seed", "1"])
    out = capsys.readouterr().out
    assert "max CoM drift" in out and "normal force sum" in out
    assert result["com_drift"] < 0.01
    assert result["normal_force"] == pytest.approx(result["weight"], rel=0.05)


def test_humanoid_icub_stand_plot(tmp_path):
    import matplotlib.image

    spec = importlib.util.spec_from_file_location("humanoid_icub_stand", EXAMPLE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    target = tmp_path / "stand.png"
    module.main(["--duration", "0.1", "--sim", "rigid", "--plot", str(target)])
    image = matplotlib.image.imread(target)
    assert image.shape[0] > 200 and image[..., :3].std() > 0.01
