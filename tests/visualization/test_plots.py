"""Figures: the plotted lines hold the input data, files are real images of the right size."""

from __future__ import annotations

import numpy as np
import pytest

from wbc.exceptions import InvalidParameter
from wbc.visualization import (
    OutputNotWritable,
    plot_balance,
    plot_com_offset_stability,
    plot_comparison,
)


def _log(seed=0, n=50, na=4):
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, 2.0, n)
    return {
        "time": t,
        "com": rng.normal(size=(n, 3)),
        "com_ref": rng.normal(size=(n, 3)),
        "joint_error_norm": np.abs(rng.normal(size=n)),
        "momentum_error_norm": np.abs(rng.normal(size=n)),
        "tau": rng.normal(size=(n, na)),
        "contact_forces": {"l_sole": rng.normal(size=(n, 6)), "r_sole": rng.normal(size=(n, 6))},
        "cop": {"l_sole": rng.normal(size=(n, 2)), "r_sole": rng.normal(size=(n, 2))},
    }


def test_balance_figure_holds_the_data_and_writes_a_png(tmp_path):
    import matplotlib.image

    log = _log()
    fig = plot_balance(log, tmp_path / "balance.png")
    axes = fig.axes
    assert len(axes) == 3 + 1 + 1 + 1 + 2 + 1
    for k in range(3):  # CoM x, y, z: measured and reference
        (com, ref) = axes[k].get_lines()
        np.testing.assert_array_equal(com.get_xdata(), log["time"])
        np.testing.assert_array_equal(com.get_ydata(), log["com"][:, k])
        np.testing.assert_array_equal(ref.get_ydata(), log["com_ref"][:, k])
    np.testing.assert_array_equal(axes[3].get_lines()[0].get_ydata(), log["joint_error_norm"])
    np.testing.assert_array_equal(axes[4].get_lines()[0].get_ydata(), log["momentum_error_norm"])
    forces = {line.get_label(): line.get_ydata() for line in axes[5].get_lines()}
    for name, f in log["contact_forces"].items():
        np.testing.assert_array_equal(forces[name], f[:, 2])
    for k in (0, 1):
        cops = {line.get_label(): line.get_ydata() for line in axes[6 + k].get_lines()}
        np.testing.assert_array_equal(cops["l_sole"], log["cop"]["l_sole"][:, k])
    torques = np.array([line.get_ydata() for line in axes[8].get_lines()])
    np.testing.assert_array_equal(torques, log["tau"].T)
    image = matplotlib.image.imread(tmp_path / "balance.png")
    assert image.shape[:2] == (int(2.2 * 9 * 100), 800)
    assert image[..., :3].std() > 0.05  # not a blank page


def test_balance_skips_missing_keys_and_rejects_bad_shapes():
    log = _log()
    fig = plot_balance({"time": log["time"], "joint_error_norm": log["joint_error_norm"]})
    assert len(fig.axes) == 1
    with pytest.raises(InvalidParameter):
        plot_balance({"time": log["time"], "com": log["com"][:-1]})
    with pytest.raises(InvalidParameter):
        plot_balance({"com": log["com"]})  # no time
    with pytest.raises(InvalidParameter):
        plot_balance({"time": log["time"]})  # nothing to plot


def test_comparison_one_line_per_law_and_log_scale(tmp_path):
    logs = {"classical": _log(1), "default": _log(2)}
    fig = plot_comparison(logs, tmp_path / "cmp.pdf", log_scale=True)
    assert (tmp_path / "cmp.pdf").read_bytes().startswith(b"%PDF")
    assert len(fig.axes) == 2
    for ax, key in zip(fig.axes, ("joint_error_norm", "momentum_error_norm"), strict=True):
        assert ax.get_yscale() == "log"
        lines = {line.get_label(): line.get_ydata() for line in ax.get_lines()}
        for law, log in logs.items():
            np.testing.assert_array_equal(lines[law], log[key])
    with pytest.raises(InvalidParameter):
        plot_comparison({"a": {"time": [0.0, 1.0]}})
    with pytest.raises(InvalidParameter):
        plot_comparison({})


def test_non_writable_path_fails_before_any_work(tmp_path):
    blocker = tmp_path / "f"
    blocker.write_text("")
    # a bad log would raise InvalidParameter: OutputNotWritable first proves the early check
    for bad in (blocker / "x.png", tmp_path / "nope" / "x.png", tmp_path):
        with pytest.raises(OutputNotWritable):
            plot_balance({}, bad)
        with pytest.raises(OutputNotWritable):
            plot_comparison({}, bad)


def test_com_offset_figure_holds_the_data_and_rejects_bad_lengths(tmp_path):
    import matplotlib.image

    offsets = np.linspace(-0.1, 0.1, 5)
    max_real = -1.0 - offsets**2
    radii = {"a": np.full(5, 0.9), "b": 1.0 + 100 * offsets**2}
    fig = plot_com_offset_stability(offsets, max_real, radii, tmp_path / "offsets.png")
    top, bottom = fig.axes
    line = top.get_lines()[0]
    np.testing.assert_array_equal(line.get_xdata(), 100 * offsets)  # [cm]
    np.testing.assert_array_equal(line.get_ydata(), max_real)
    curves = {ln.get_label(): ln.get_ydata() for ln in bottom.get_lines()}
    np.testing.assert_array_equal(curves["b"], radii["b"])
    image = matplotlib.image.imread(tmp_path / "offsets.png")
    assert image.shape[:2] == (int(2.6 * 2 * 100), 800)
    with pytest.raises(InvalidParameter, match="one value per offset"):
        plot_com_offset_stability(offsets, max_real[:4], radii)
    with pytest.raises(InvalidParameter, match="radii"):
        plot_com_offset_stability(offsets, max_real, {"a": np.ones(3)})
