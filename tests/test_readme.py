"""The README's Python examples run and print what the README says."""

import contextlib
import io
import re
from pathlib import Path

README = (Path(__file__).resolve().parents[1] / "README.md").read_text()


def _blocks(lang):
    return re.findall(rf"```{lang}\n(.*?)```", README, flags=re.S)


def test_python_example_prints_the_documented_output():
    code, output = re.search(r"```python\n(.*?)```\n\n```\n(.*?)```", README, flags=re.S).groups()
    documented = output.strip().splitlines()  # the output block right after the example
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        exec(compile(code, "README.md", "exec"), {})
    printed = out.getvalue().strip().splitlines()
    assert printed[0] == documented[0]  # the robot's repr
    assert printed[1].split()[0] == documented[1].split()[0] == "OK"
    assert printed[2] == documented[2]  # normal force sum equals m g (to 0.1 N)


def test_simulator_api_snippet_runs():
    import wbc

    code = _blocks("python")[1]
    robot = wbc.load_robot("icub", geometry=False)
    exec(compile(code, "README.md", "exec"), {"wbc": wbc, "robot": robot})
