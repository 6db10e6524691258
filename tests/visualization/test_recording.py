"""Offline HTML replays: content, no network references, and a real headless-browser render."""

from __future__ import annotations

import os
import re
import shutil
import subprocess

import numpy as np
import pinocchio as pin
import pytest
from viz_helpers import object_vertices, replay_commands, scene_state

from wbc.exceptions import InvalidParameter
from wbc.visualization import OutputNotWritable, Recorder, record_html
from wbc.visualization.protocol import default_camera


def _run(robot, n=31, duration=1.0):
    times = np.linspace(0.0, duration, n)
    qs = np.tile(robot.q0, (n, 1))
    qs[:, 2] += 0.02 * np.sin(2 * np.pi * times)  # the base bobs up and down
    return times, qs


def test_replay_is_self_contained_and_animates_every_object(icub, tmp_path):
    times, qs = _run(icub)
    path = record_html(icub, times, qs, tmp_path / "run.html", fps=10)
    html = path.read_text()
    # no external resource: the only URLs are the XHTML namespace inside three.js and the
    # websocket default of meshcat's connect(), which a replay never calls
    urls = set(re.findall(r"(?:https?|wss?)://[^\s\"'`)<>]+", html))
    assert urls <= {"http://www.w3.org/1999/xhtml", "ws://${location.host}"}, urls
    assert "viewer.connect(" not in html
    assert not re.search(r"<(script|link|img)[^>]+(src|href)=", html)
    commands = replay_commands(html)
    _transforms, objects, _props = scene_state(commands)
    root = f"/wbc/{icub.name}"
    for g in icub.visual_model.geometryObjects:
        assert len(object_vertices(objects[f"{root}/visuals/{g.name}"])) > 0
    (animation,) = [c for c in commands if c["type"] == "set_animation"]
    clips = {a["path"]: a["clip"] for a in animation["animations"]}
    # 1 s at 10 fps from 31 samples every 1/30 s: frames at 0, 0.1, ..., 1.0
    base = clips[f"{root}/visuals/root_link_0"]
    assert base["fps"] == 10
    positions = {t["name"]: t for t in base["tracks"]}[".position"]["keys"]
    assert [k["time"] for k in positions] == list(range(11))
    data = icub.model.createData()
    gdata = pin.GeometryData(icub.visual_model)
    gid = icub.visual_model.getGeometryId("root_link_0")
    for k, key in enumerate(positions):
        pin.forwardKinematics(icub.model, data, qs[3 * k])
        pin.updateGeometryPlacements(icub.model, data, icub.visual_model, gdata)
        np.testing.assert_allclose(key["value"], gdata.oMg[gid].translation, atol=1e-9)


def test_recorder_samples_at_fps_and_rejects_bad_input(icub, tmp_path):
    rec = Recorder(icub, fps=20)
    kept = [rec.add(t, icub.q0) for t in np.arange(0.0, 0.5, 0.01)]
    assert sum(kept) == 10
    with pytest.raises(InvalidParameter):
        rec.add(0.1, icub.q0)  # backwards
    with pytest.raises(InvalidParameter):
        Recorder(icub).html()  # nothing recorded
    with pytest.raises(InvalidParameter):
        record_html(icub, [0.0, 1.0], [icub.q0], tmp_path / "x.html")
    with pytest.raises(InvalidParameter):
        record_html(icub, [0.0], [icub.q0], tmp_path / "x.html", overlays={"comref": [[0, 0, 0]]})


def test_non_writable_output_fails_before_any_work(icub, tmp_path, monkeypatch):
    blocker = tmp_path / "file.txt"
    blocker.write_text("")
    calls = []
    monkeypatch.setattr(Recorder, "add", lambda *a, **k: calls.append(a))
    for bad in (blocker / "run.html", tmp_path / "missing" / "run.html", tmp_path):
        with pytest.raises(OutputNotWritable):
            record_html(icub, [0.0], [icub.q0], bad)
    assert calls == []


def _browser() -> str | None:
    for name in ("chromium", "chromium-browser", "google-chrome"):
        found = shutil.which(name)
        if found:
            return found
    return None


def _screenshot(browser, html_path, png_path, profile):
    flags = [
        "--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
        "--disable-component-update", "--no-first-run", "--disable-sync",
        f"--user-data-dir={profile}", f"--screenshot={png_path}", "--window-size=800,600",
        "--virtual-time-budget=5000", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
    ]  # fmt: skip
    subprocess.run(
        [browser, *flags, html_path.as_uri()],
        check=True, timeout=90, capture_output=True,
        env={**os.environ, "HOME": str(profile)},
    )  # fmt: skip
    import matplotlib.image

    return matplotlib.image.imread(png_path)[..., :3]


def _balancing(robot, duration=0.2):
    """Times and configurations of a short recorded balancing run (rigid simulator)."""
    from wbc.experiments.balance import BalanceSpec, run_balance

    spec = BalanceSpec(robot=robot.name, duration=duration, sim="rigid", amplitude=0.03)
    series = run_balance(spec, robot=robot, keep_series=True, progress=False).series
    return series["time"], series["q"]


# robot, height [m] for the camera, recorded frames
REPLAYS = {"icub": (1.05, lambda r: _run(r, n=2)), "g1": (1.32, _balancing)}


@pytest.mark.parametrize("name", sorted(REPLAYS))
def test_replay_renders_an_upright_robot_in_headless_chromium(name, request, tmp_path):
    browser = _browser()
    if browser is None:
        pytest.skip("no chromium: run .ci/install-browser (apt-get install chromium)")
    shown = request.getfixturevalue(name)  # iCub, or G1 after a recorded balancing run
    height_m, frames = REPLAYS[name]
    camera = default_camera(height_m)
    robot_html = record_html(shown, *frames(shown), tmp_path / "robot.html", camera=camera)
    empty = Recorder(shown, show_com=False, show_contacts=False)
    empty.add(0.0, shown.q0)
    for container in (empty.scene.visuals, empty.scene.visual_paths, empty._first, empty._tracks):
        container.clear()  # same page, camera and grid, no robot
    empty_html = empty.save(tmp_path / "empty.html", camera=camera)
    robot = _screenshot(browser, robot_html, tmp_path / "robot.png", tmp_path / "p1")
    blank = _screenshot(browser, empty_html, tmp_path / "empty.png", tmp_path / "p2")
    assert robot.shape == blank.shape == (600, 800, 3)
    assert blank.std() > 0.01  # the background gradient rendered: WebGL works
    diff = np.abs(robot - blank).sum(axis=2) > 0.15
    rows = np.flatnonzero(diff.sum(axis=1) > 2)
    cols = np.flatnonzero(diff.sum(axis=0) > 2)
    assert diff.sum() > 2000, "the robot is not in the picture"
    height, width = np.ptp(rows), np.ptp(cols)
    assert height > 150, height  # a 1 m robot or more fills a good part of the 600 px
    assert height > 1.5 * width, (height, width)  # standing humanoid seen from the front
    assert rows.min() > 20 and rows.max() < 580  # head and feet inside the frame
    with open(os.environ.get("WBC_SCREENSHOT_LOG", os.devnull), "a") as log:
        log.write(f"{tmp_path / 'robot.png'}\n")
