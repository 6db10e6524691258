"""Smoke test: the paper-figures example runs headless and writes real PNG files."""

import subprocess
import sys
from pathlib import Path

import matplotlib.image

ROOT = Path(__file__).resolve().parents[2]


def test_paper_figures_example_writes_a_png(tmp_path):
    out = subprocess.run(
        [
            sys.executable,
            str(ROOT / "examples" / "humanoid_icub_paper_figures.py"),
            "--duration",
            "0.3",
            "--only",
            "fig3_two_feet_rest",
            "--out",
            str(tmp_path),
        ],
        capture_output=True,
        text=True,
        check=False,
    )
    assert out.returncode == 0, out.stderr
    assert "fig3_two_feet_rest classical: bounded" in out.stdout
    image = matplotlib.image.imread(tmp_path / "fig3_two_feet_rest.png")
    assert image.shape[0] > 200 and image.shape[1] > 200
    assert image[..., :3].std() > 0.01  # not a blank canvas
