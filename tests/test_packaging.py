"""The wheel carries robots/ and urdf/: an installed (non-editable) wbc loads every robot."""

import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("wheel")
    build = subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "wheel",
            "--no-deps",
            "--no-build-isolation",
            # the data layout only: compiling the kernels would take minutes here (the
            # README's install compiles them; tests/test_kernels.py checks they load)
            "--config-settings=cmake.define.WBC_BUILD_KERNELS=OFF",
            f"--config-settings=build-dir={tmp / 'build'}",  # not the checkout's build/
            "-q",
            "-w",
            str(tmp / "dist"),
            str(ROOT),
        ],
        capture_output=True,
        text=True,
        check=False,
    )
    assert build.returncode == 0, build.stderr
    wheel = next((tmp / "dist").glob("wbc-*.whl"))
    target = tmp / "site"
    subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "install",
            "-q",
            "--no-deps",
            "--target",
            str(target),
            str(wheel),
        ],
        check=True,
        capture_output=True,
    )
    return target


def test_installed_wheel_loads_every_robot_and_ships_urdf(installed, tmp_path):
    script = textwrap.dedent(
        f"""
        import sys
        # a developer's editable install hooks imports (a meta-path finder): drop it, so
        # that the wheel under test is what `import wbc` finds
        sys.meta_path = [f for f in sys.meta_path if "editable" not in repr(f).lower()]
        sys.path.insert(0, {str(installed)!r})
        import wbc, wbc.resources as res
        assert wbc.__file__.startswith({str(installed)!r}), wbc.__file__
        assert str(res.data_dir("robots")).startswith({str(installed)!r})
        for name in wbc.list_robots():
            robot = wbc.load_robot(name, geometry=False)
            print(name, robot.nv)
        shipped = sorted(p.name for p in res.data_dir("urdf").iterdir())
        print("urdf", shipped)
        """
    )
    out = subprocess.run(
        [sys.executable, "-c", script], cwd=tmp_path, capture_output=True, text=True, check=False
    )
    assert out.returncode == 0, out.stderr
    assert "icub 29" in out.stdout
    expected = sorted(p.name for p in (ROOT / "urdf").iterdir())
    assert f"urdf {expected}" in out.stdout
