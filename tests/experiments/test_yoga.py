"""``wbc yoga``: bad input stopped at the door."""

import pytest

from wbc.cli import main


@pytest.mark.parametrize(
    "argv,match",
    [
        (["--sim", "rigid"], "welds both soles"),
        (["--robot", "talos", "--side", "right"], "mirror_prefixes"),
        (["--duration", "-1"], "duration"),
        (["--postures", "0"], "postures"),
    ],
)
def test_yoga_refuses_bad_input_with_exit_2(argv, match, capsys):
    assert main(["yoga", *argv]) == 2
    assert match in capsys.readouterr().err
