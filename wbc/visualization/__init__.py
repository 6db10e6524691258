"""Visualization: live meshcat viewer, offline HTML replays and matplotlib figures.

The only part of ``wbc`` that uses meshcat (extra ``viz``) or matplotlib (extra ``plot``);
both are imported when a function needs them, so ``import wbc.visualization`` is cheap and
works without them.
"""

from ._optional import MissingDependency
from .meshes import MeshData, MeshError, load_mesh_file, read_collada, robot_visuals
from .output import OutputNotWritable, check_writable
from .plots import plot_balance, plot_com_offset_stability, plot_comparison
from .recording import Recorder, record_html
from .scene import RobotScene
from .server import ViewerError, start_server
from .viewer import Viewer

__all__ = [
    "MeshData",
    "MeshError",
    "MissingDependency",
    "OutputNotWritable",
    "Recorder",
    "RobotScene",
    "Viewer",
    "ViewerError",
    "check_writable",
    "load_mesh_file",
    "plot_balance",
    "plot_com_offset_stability",
    "plot_comparison",
    "read_collada",
    "record_html",
    "robot_visuals",
    "start_server",
]
