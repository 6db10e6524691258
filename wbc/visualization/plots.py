"""matplotlib figures of a balance run (extra ``plot``), drawn without pyplot's global state.

A *log* is a mapping of numpy arrays; every key but ``"time"`` is optional and panels whose
data is missing are left out:

=======================  ===========  ====================================================
key                      shape        meaning
=======================  ===========  ====================================================
``time``                 (T,)         simulated time [s]
``com``                  (T, 3)       centre of mass, WORLD [m]
``com_ref``              (T, 3)       its reference, WORLD [m]
``joint_error_norm``     (T,)         ‖q_j − q_j^d‖ [rad]
``momentum_error_norm``  (T,)         ‖H̃‖, centroidal momentum error [kg·m/s, kg·m²/s]
``tau``                  (T, na)      joint torques [N·m]
``contact_forces``       name → (T,6) wrench [f; τ] at the contact frame, LOCAL_WORLD_ALIGNED
``cop``                  name → (T,2) centre of pressure (x, y), WORLD [m]
=======================  ===========  ====================================================
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from ..exceptions import InvalidParameter
from ._optional import import_optional
from .output import check_writable

COMPARISON_KEYS = ("joint_error_norm", "momentum_error_norm")
_LABELS = {
    "joint_error_norm": "‖q_j − q_j^d‖ [rad]",
    "momentum_error_norm": "‖H̃‖ [kg·m²/s]",
}


def _new_figure(rows: int, width: float = 8.0, row_height: float = 2.2) -> Any:
    figure_mod = import_optional("matplotlib.figure", package="matplotlib", extra="plot")
    backend = import_optional(
        "matplotlib.backends.backend_agg", package="matplotlib", extra="plot"
    )
    figure = figure_mod.Figure(figsize=(width, row_height * rows), layout="constrained")
    backend.FigureCanvasAgg(figure)
    return figure


def _series(log: Mapping[str, Any], key: str, n: int, width: int | None) -> np.ndarray | None:
    if key not in log or log[key] is None:
        return None
    arr = np.asarray(log[key], dtype=float)
    expected = (n,) if width is None else (n, width)
    if width == -1:
        if arr.ndim != 2 or arr.shape[0] != n:
            raise InvalidParameter(key, arr.shape, f"must have shape ({n}, k)")
        return arr
    if arr.shape != expected:
        raise InvalidParameter(key, arr.shape, f"must have shape {expected}")
    return arr


def _time(log: Mapping[str, Any]) -> np.ndarray:
    if "time" not in log:
        raise InvalidParameter("log", sorted(log), "must hold a 'time' array (T,)")
    t = np.asarray(log["time"], dtype=float)
    if t.ndim != 1 or t.size == 0:
        raise InvalidParameter("time", t.shape, "must have shape (T,) with T > 0")
    return t


def plot_balance(log: Mapping[str, Any], path: str | os.PathLike[str] | None = None) -> Any:
    """Figure of a balance run: CoM vs reference, ‖q̃‖ and ‖H̃‖, contact forces, CoP, torques.

    Panels (present data only, in order): CoM x, y, z (solid) with reference (dashed);
    ‖q_j − q_j^d‖; ‖H̃‖; contact normal force f_z per contact; CoP x and y per contact;
    torques.

    Args:
        log: See the module docstring.
        path: Image file to write (format from the suffix: .png, .pdf, .svg); None: no file.

    Returns:
        The :class:`matplotlib.figure.Figure` (its axes hold the plotted lines).

    Raises:
        OutputNotWritable: ``path`` cannot be written (checked before any work).
        InvalidParameter: No ``time``, or an array of the wrong shape.
        MissingDependency: matplotlib is not installed (extra ``plot``).
    """
    target = None if path is None else check_writable(path)
    t = _time(log)
    n = len(t)
    com = _series(log, "com", n, 3)
    com_ref = _series(log, "com_ref", n, 3)
    joint = _series(log, "joint_error_norm", n, None)
    momentum = _series(log, "momentum_error_norm", n, None)
    tau = _series(log, "tau", n, -1)
    forces = {k: _series({k: v}, k, n, 6) for k, v in (log.get("contact_forces") or {}).items()}
    cops = {k: _series({k: v}, k, n, 2) for k, v in (log.get("cop") or {}).items()}

    panels: list[tuple[str, Any]] = []
    if com is not None or com_ref is not None:
        for axis, name in enumerate("xyz"):
            panels.append((f"CoM {name} [m]", ("com", axis)))
    if joint is not None:
        panels.append((_LABELS["joint_error_norm"], ("joint", None)))
    if momentum is not None:
        panels.append((_LABELS["momentum_error_norm"], ("momentum", None)))
    if forces:
        panels.append(("normal force f_z [N]", ("forces", None)))
    if cops:
        panels.append(("CoP x [m]", ("cop", 0)))
        panels.append(("CoP y [m]", ("cop", 1)))
    if tau is not None:
        panels.append(("torque [N·m]", ("tau", None)))
    if not panels:
        raise InvalidParameter("log", sorted(log), "holds nothing to plot besides 'time'")

    figure = _new_figure(len(panels))
    axes = figure.subplots(len(panels), 1, sharex=True, squeeze=False)[:, 0]
    for ax, (label, (kind, index)) in zip(axes, panels, strict=False):
        ax.set_ylabel(label, fontsize=8)
        ax.grid(True, alpha=0.3)
        if kind == "com":
            if com is not None:
                ax.plot(t, com[:, index], label="CoM")
            if com_ref is not None:
                ax.plot(t, com_ref[:, index], "--", label="reference")
            ax.legend(fontsize=7, loc="best")
        elif kind == "joint":
            ax.plot(t, joint)
        elif kind == "momentum":
            ax.plot(t, momentum)
        elif kind == "forces":
            for name, f in forces.items():
                if f is not None:
                    ax.plot(t, f[:, 2], label=name)
            ax.legend(fontsize=7, loc="best")
        elif kind == "cop":
            for name, c in cops.items():
                if c is not None:
                    ax.plot(t, c[:, index], label=name)
            ax.legend(fontsize=7, loc="best")
        elif kind == "tau" and tau is not None:
            for j in range(tau.shape[1]):
                ax.plot(t, tau[:, j], linewidth=0.8)
    axes[-1].set_xlabel("time [s]")
    if target is not None:
        figure.savefig(target, dpi=100)
    return figure


def plot_comparison(
    logs: Mapping[str, Mapping[str, Any]],
    path: str | os.PathLike[str] | None = None,
    *,
    keys: Sequence[str] = COMPARISON_KEYS,
    log_scale: bool = False,
) -> Any:
    """One panel per key with one line per control law (e.g. "classical" vs "default").

    Args:
        logs: Law name → log (module docstring); each needs ``time`` and every key.
        path: Image file to write; None: no file.
        keys: Scalar series to compare, default ‖q_j − q_j^d‖ and ‖H̃‖.
        log_scale: Logarithmic y-axis (non-positive values are masked).

    Returns:
        The :class:`matplotlib.figure.Figure`.

    Raises:
        OutputNotWritable: ``path`` cannot be written (checked before any work).
        InvalidParameter: No logs, no keys, or a log without a key.
    """
    target = None if path is None else check_writable(path)
    if not logs:
        raise InvalidParameter("logs", logs, "must name at least one log")
    keys = list(keys)
    if not keys:
        raise InvalidParameter("keys", keys, "must name at least one series")
    data = {}
    for law, log in logs.items():
        t = _time(log)
        for key in keys:
            if key not in log:
                raise InvalidParameter(f"logs[{law!r}]", sorted(log), f"has no {key!r}")
            data[law, key] = (t, _series(log, key, len(t), None))
    figure = _new_figure(len(keys), row_height=2.6)
    axes = figure.subplots(len(keys), 1, sharex=True, squeeze=False)[:, 0]
    for ax, key in zip(axes, keys, strict=False):
        for law in logs:
            t, y = data[law, key]
            ax.plot(t, y, label=law)
        if log_scale:
            ax.set_yscale("log", nonpositive="mask")
        ax.set_ylabel(_LABELS.get(key, key), fontsize=8)
        ax.grid(True, alpha=0.3, which="both")
        ax.legend(fontsize=8, loc="best")
    axes[-1].set_xlabel("time [s]")
    if target is not None:
        figure.savefig(target, dpi=100)
    return figure


def plot_com_offset_stability(
    offsets: Sequence[float],
    max_real: Sequence[float],
    radii: Mapping[str, Sequence[float]],
    path: str | os.PathLike[str] | None = None,
    *,
    title: str = "",
) -> Any:
    """Closed loop max Re λ and postural reference radius against a static CoM offset.

    Args:
        offsets: Static CoM offsets, shape (n,) [m].
        max_real: max Re λ of the linearized closed loop at each, shape (n,) [1/s].
        radii: Label → spectral radius of the reference's per-tick iteration at each offset,
            shape (n,) [-] (e.g. one curve per posture gain α).
        path: Image file to write; None: no file.
        title: Figure title.

    Returns:
        The :class:`matplotlib.figure.Figure`.

    Raises:
        OutputNotWritable: ``path`` cannot be written (checked before any work).
        InvalidParameter: Series of different lengths, or none.
    """
    target = None if path is None else check_writable(path)
    x = 100.0 * np.asarray(offsets, dtype=float)
    y = np.asarray(max_real, dtype=float)
    if x.ndim != 1 or x.size == 0 or y.shape != x.shape:
        raise InvalidParameter("max_real", y.shape, f"needs one value per offset ({x.size})")
    series = {k: np.asarray(v, dtype=float) for k, v in radii.items()}
    for label, r in series.items():
        if r.shape != x.shape:
            raise InvalidParameter(f"radii[{label!r}]", r.shape, f"must have shape {x.shape}")
    figure = _new_figure(2, row_height=2.6)
    top, bottom = figure.subplots(2, 1, sharex=True)
    top.plot(x, y, "o-", ms=3)
    top.axhline(0.0, color="k", lw=0.8)
    top.set_ylabel("closed loop: max Re λ [1/s]", fontsize=8)
    for label, r in series.items():
        bottom.plot(x, r, "o-", ms=3, label=label)
    bottom.axhline(1.0, color="k", lw=0.8)
    bottom.set_ylim(bottom=0.0)
    bottom.set_ylabel("reference: per-tick radius [-]", fontsize=8)
    bottom.set_xlabel("CoM offset, lateral (y) [cm]")
    bottom.legend(fontsize=8, loc="best")
    for ax in (top, bottom):
        ax.grid(True, alpha=0.3, which="both")
    if title:
        figure.suptitle(title, fontsize=9)
    if target is not None:
        figure.savefig(target, dpi=100)
    return figure
