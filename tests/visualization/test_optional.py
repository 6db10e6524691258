"""Optional dependencies: importing wbc.visualization needs neither meshcat nor matplotlib."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

import wbc
from wbc.visualization import MissingDependency, Recorder, Viewer, plot_balance, robot_visuals
from wbc.visualization.meshes import box_mesh, inertia_box, read_collada
from wbc.visualization.scene import RobotScene


def _block(monkeypatch, *names):
    """Make ``import name`` (and its submodules) fail as if the package were not installed."""
    for mod in list(sys.modules):
        if mod.split(".")[0] in names:
            monkeypatch.delitem(sys.modules, mod)
    for name in names:  # a None entry makes the import system raise ImportError
        for sub in ("", ".geometry", ".commands", ".path", ".animation", ".servers.zmqserver",
                    ".figure", ".backends.backend_agg"):  # fmt: skip
            monkeypatch.setitem(sys.modules, name + sub, None)


def test_import_does_not_load_meshcat_or_matplotlib():
    code = (
        "import sys, wbc.visualization; "
        "print(sorted(m for m in ('meshcat', 'matplotlib', 'zmq', 'trimesh') if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_missing_meshcat_names_the_viz_extra(icub, monkeypatch):
    _block(monkeypatch, "meshcat")
    with pytest.raises(MissingDependency, match=r'pip install "wbc\[viz\]"') as err:
        Viewer(icub)
    assert err.value.extra == "viz" and err.value.package == "meshcat"
    with pytest.raises(MissingDependency, match="viz"):
        Recorder(icub).scene.objects()


def test_missing_matplotlib_names_the_plot_extra(monkeypatch):
    _block(monkeypatch, "matplotlib")
    with pytest.raises(MissingDependency, match=r'pip install "wbc\[plot\]"'):
        plot_balance({"time": np.zeros(2), "joint_error_norm": np.zeros(2)})


def test_public_names_resolve_without_meshcat_matplotlib_or_trimesh():
    """Every name of ``wbc.visualization.__all__`` is usable for import without the extras
    (meshcat, matplotlib, trimesh blocked as if not installed, in a fresh interpreter)."""
    code = (
        "import sys\n"
        "for name in ('meshcat', 'matplotlib', 'trimesh', 'zmq'): sys.modules[name] = None\n"
        "import wbc.visualization as viz\n"
        "print([n for n in viz.__all__ if n not in vars(viz)])"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "[]"


def test_meshcat_internals_the_local_server_relies_on_are_there():
    """wbc.visualization.server subclasses meshcat 0.3's ZMQWebSocketBridge and uses its
    module-level helpers: pyproject bounds meshcat to < 0.4 for them. This lists them, so a
    meshcat that moved one fails here rather than in a child process."""
    zmqserver = pytest.importorskip("meshcat.servers.zmqserver")
    for name in ("ZMQWebSocketBridge", "find_available_port", "SceneTree", "find_node",
                 "MESHCAT_COMMANDS", "StaticFileHandlerNoCache", "WebSocketHandler",
                 "VIEWER_ROOT", "VIEWER_HTML"):  # fmt: skip
        assert hasattr(zmqserver, name), name
    bridge = zmqserver.ZMQWebSocketBridge
    for method in ("setup_zmq", "handle_zmq", "forward_to_websockets", "make_app"):
        assert callable(getattr(bridge, method, None)), method


FLEX_URDF = """<robot name="flex" xmlns:wbc="https://github.com/wbc-robotics/wbc/urdf">
  <link name="base"/>
  <link name="seg1"><inertial><origin xyz="0.15 0 0"/><mass value="2"/>
    <inertia ixx="{ix}" iyy="{iy}" izz="{iz}" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="seg2"><inertial><origin xyz="0.15 0 0"/><mass value="2"/>
    <inertia ixx="{ix}" iyy="{iy}" izz="{iz}" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="seg1"/>
    <axis xyz="0 0 1"/><limit effort="10" velocity="1" lower="-3" upper="3"/></joint>
  <joint name="j2" type="revolute"><parent link="seg1"/><child link="seg2"/>
    <origin xyz="0.3 0 0"/><axis xyz="0 0 1"/><limit effort="0" velocity="1" lower="-3" upper="3"/>
  </joint>
  <wbc:elastic joint="j2" stiffness="50" damping="0.1"/>
</robot>"""


def _box_inertia(m, a, b, c):
    return m * (b * b + c * c) / 12, m * (a * a + c * c) / 12, m * (a * a + b * b) / 12


def test_flexible_segments_drawn_as_their_inertia_boxes():
    from wbc.model.loading import build_robot

    size = (0.3, 0.04, 0.02)
    ix, iy, iz = _box_inertia(2.0, *size)
    robot = build_robot(FLEX_URDF.format(ix=ix, iy=iy, iz=iz), name="flex", floating_base=False)
    visuals = robot_visuals(robot)
    assert [v.name for v in visuals] == ["j1_inertia", "j2_inertia"]
    for v in visuals:
        extent = np.ptp(v.mesh.vertices @ v.placement[:3, :3].T, axis=0)
        np.testing.assert_allclose(sorted(extent), sorted(size), rtol=1e-5)
        np.testing.assert_allclose(v.placement[:3, 3], [0.15, 0, 0])
    scene = RobotScene(robot, deflection_scale=0.1)
    q = np.zeros(robot.nq)
    q[robot.elastic_q[0]] = 0.1  # fully deflected: red
    (path,) = scene.deflection_paths["j2"]
    r, g, b, _ = scene.deflection_colors(q)[path]
    assert r == pytest.approx(1.0) and g == pytest.approx(0.0) and b == pytest.approx(0.0)
    q[robot.elastic_q[0]] = 0.0
    assert scene.deflection_colors(q)[path][:3] == pytest.approx(scene.base_rgba[path][:3])


def test_inertia_box_of_a_box_is_the_box():
    import pinocchio as pin

    inertia = pin.Inertia.FromBox(3.0, 0.5, 0.2, 0.1)
    size, _pose = inertia_box(inertia)
    np.testing.assert_allclose(sorted(size), [0.1, 0.2, 0.5], rtol=1e-9)
    assert len(box_mesh(size).faces) == 12


def test_collada_reader_rejects_bad_files(tmp_path):
    from wbc.exceptions import ResourceNotFound
    from wbc.visualization import MeshError

    with pytest.raises(ResourceNotFound):
        read_collada(tmp_path / "none.dae")
    bad = tmp_path / "bad.dae"
    bad.write_text("<COLLADA><library_geometries>")
    with pytest.raises(MeshError):
        read_collada(bad)
    empty = tmp_path / "empty.dae"
    empty.write_text('<COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema"/>')
    with pytest.raises(MeshError, match="no <triangles>"):
        read_collada(empty)


del wbc
