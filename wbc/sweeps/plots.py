"""Figures of a sweep (matplotlib, imported lazily: ``pip install 'wbc[plot]'``)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from .analysis import largest_bounded
from .runner import MissingDependency
from .spec import PlotSpec


def _pyplot() -> Any:
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError as err:
        raise MissingDependency("matplotlib", "plot") from err
    return plt


def _label(by: Sequence[str], key: tuple[Any, ...]) -> str:
    return ", ".join(f"{b}={v}" for b, v in zip(by, key, strict=True)) or "all runs"


def plot_sweep(
    rows: Sequence[Mapping[str, Any]], plot: PlotSpec, path: str | Path, title: str = ""
) -> Path:
    """Draw the sweep as ``plot`` says and write a PNG.

    ``kind="metric"``: ``plot.y`` against ``plot.x``, a line per ``by`` group, unbounded runs
    marked with crosses. ``kind="largest_bounded"``: the largest bounded ``plot.param``
    (:func:`~wbc.sweeps.analysis.largest_bounded`) against ``plot.x``, a line per group.

    Raises:
        MissingDependency: matplotlib is not installed.
    """
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    ok = [r for r in rows if not r.get("error")]
    by = tuple(plot.by)
    if plot.kind == "largest_bounded" and plot.param is not None and plot.x is not None:
        x, param = plot.x, plot.param
        summary = largest_bounded(ok, param, by=(*by, x))
        groups: dict[tuple[Any, ...], list[tuple[Any, Any]]] = {}
        for entry in summary:
            groups.setdefault(tuple(entry[b] for b in by), []).append(
                (entry[x], entry["largest_bounded"])
            )
        for key, pts in groups.items():
            pts.sort(key=lambda p: p[0])
            (line,) = ax.plot(
                [p[0] for p in pts],
                [float("nan") if p[1] is None else p[1] for p in pts],
                "o-",
                label=_label(by, key),
            )
            none = [p[0] for p in pts if p[1] is None]  # no value bounded: a cross on zero
            if none:
                ax.plot(none, [0.0] * len(none), "x", ms=10, color=line.get_color())
        top = ax.get_ylim()[1]
        ax.set_ylim(-0.05 * top, top)  # room for the crosses on zero
        ax.set_ylabel(f"largest bounded {param} (×: none)")
    else:
        x, y = plot.x or "run", plot.y
        series: dict[tuple[Any, ...], list[Mapping[str, Any]]] = {}
        for r in ok:
            series.setdefault(tuple(r[b] for b in by), []).append(r)
        for key, group in series.items():
            group = sorted(group, key=lambda r: r[x])
            (line,) = ax.plot(
                [r[x] for r in group], [r[y] for r in group], "o-", label=_label(by, key)
            )
            bad = [r for r in group if not r["bounded"]]
            if bad:
                ax.plot(
                    [r[x] for r in bad], [r[y] for r in bad], "x", ms=10, color=line.get_color()
                )
        ax.set_ylabel(y)
    ax.set_xlabel(x)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    if title:
        ax.set_title(title)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
