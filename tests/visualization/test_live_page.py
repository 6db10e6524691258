"""The live meshcat page, opened in headless Chromium, shows iCub (and G1) standing upright.

The frame is pushed once and the stream is idle when the screenshot is taken (screenshotting
while frames stream can hang). Chromium's virtual-time budget lets the page connect to the
server and receive the scene before the capture.
"""

import os
import shutil
import subprocess
import time

import numpy as np
import pytest

import wbc
from wbc.visualization import Viewer
from wbc.visualization.protocol import default_camera


def _browser():
    for name in ("chromium", "chromium-browser", "google-chrome"):
        if shutil.which(name):
            return shutil.which(name)
    return None


HEIGHTS = {"icub": 1.05, "g1": 1.32}
"""Robot heights [m], for the camera."""


def _capture(browser, robot, tmp_path, budget_ms):
    """A headless-Chromium screenshot of a live viewer showing ``robot`` at q0, (H, W, 3)."""
    import matplotlib.image

    with Viewer(robot) as viewer:
        viewer.display(robot.q0, 0.0, force=True)
        viewer.set_camera(*default_camera(HEIGHTS[robot.name]))
        viewer.flush()
        png = tmp_path / f"live-{budget_ms}.png"
        flags = [
            "--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
            "--disable-component-update", "--no-first-run", "--disable-sync",
            f"--user-data-dir={tmp_path / f'profile-{budget_ms}'}", f"--screenshot={png}",
            "--window-size=800,600", f"--virtual-time-budget={budget_ms}",
            "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
        ]  # fmt: skip
        subprocess.run(
            [browser, *flags, viewer.url], check=True, timeout=120, capture_output=True,
            env={**os.environ, "HOME": str(tmp_path)},
        )  # fmt: skip
    return matplotlib.image.imread(png)[..., :3]


@pytest.mark.parametrize("name", sorted(HEIGHTS))
def test_live_page_shows_the_robot_upright(name, tmp_path):
    browser = _browser()
    if browser is None:
        pytest.skip("no chromium: run .ci/install-browser (apt-get install chromium)")
    robot = wbc.load_robot(name)
    # The meshes reach the page over the websocket in real time, not in Chromium's virtual
    # time: on a loaded machine the first capture can come before them (G1's 30 STL meshes
    # arrived only in part within 30 s once, with 8 test processes on 2 cores; and in all
    # three tries of 10, 30 and 60 s once, the suite alone on 2 workers: 13.8 s of real time
    # for the three, a virtual budget buying little real time). Up to five tries, each with a
    # longer budget, a real second apart (a capture takes 2.4-4.3 s on an idle machine).
    for attempt, budget in enumerate((10000, 30000, 60000, 120000, 240000)):
        if attempt:
            time.sleep(1.0)
        image = _capture(browser, robot, tmp_path, budget)
        assert image.std() > 0.01  # the page rendered (background gradient)
        # The robot is grey on meshcat's blue background; the grid lines are grey too but thin
        # and horizontal, so only columns with many grey pixels belong to the robot.
        grey = (np.abs(image[..., 0] - image[..., 2]) < 0.12) & (image.sum(axis=2) > 0.3)
        grey[:25, 500:] = False  # the "Open Controls" bar
        cols = np.flatnonzero(grey.sum(axis=0) > 40)
        if len(cols) > 20:
            break
    assert len(cols) > 20, "the robot is not in the picture"
    rows = np.flatnonzero(grey[:, cols].sum(axis=1) > 2)
    height, width = np.ptp(rows), np.ptp(cols)
    assert height > 150, height
    assert height > 1.5 * width, (height, width)
