"""Live viewer against a real meshcat server: what the server holds must match Pinocchio."""

from __future__ import annotations

import socket
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from viz_helpers import decode_commands, free_port, object_faces, object_vertices, scene_state

from wbc.exceptions import ContactNotFound, InvalidParameter, InvalidState
from wbc.visualization import Viewer, start_server
from wbc.visualization.meshes import _UP_AXIS_ROTATION


class FakeClock:
    def __init__(self) -> None:
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


@pytest.fixture(scope="module")
def clock():
    return FakeClock()


@pytest.fixture(scope="module")
def viewer(icub, clock):
    # budget=1: the adaptive rate limit stays at max_fps unless a frame costs > 1/60 s
    v = Viewer(icub, port=free_port(), zmq_port=free_port(), clock=clock, budget=1.0)
    yield v
    v.close()


def server_scene(viewer):
    return scene_state(decode_commands(viewer.scene_html()))


def geometry_placements(robot, q):
    data = robot.model.createData()
    gdata = pin.GeometryData(robot.visual_model)
    pin.forwardKinematics(robot.model, data, q)
    pin.updateGeometryPlacements(robot.model, data, robot.visual_model, gdata)
    return {
        g.name: gdata.oMg[i].homogeneous for i, g in enumerate(robot.visual_model.geometryObjects)
    }


def test_server_holds_one_mesh_per_geometry_at_pinocchio_placements(viewer, icub):
    rng = np.random.default_rng(3)
    q = icub.q0.copy()
    q[7:] += rng.uniform(-0.3, 0.3, icub.nq - 7)
    q[:3] += [0.1, -0.05, 0.02]
    assert viewer.display(q, force=True)
    transforms, objects, _ = server_scene(viewer)
    root = viewer.scene.root
    expected = geometry_placements(icub, q)
    paths = {p for p in objects if p.startswith(f"{root}/visuals/")}
    assert paths == {f"{root}/visuals/{name}" for name in expected}
    for name, oMg in expected.items():
        np.testing.assert_allclose(transforms[f"{root}/visuals/{name}"], oMg, atol=1e-9)


def test_icub_meshes_complete_and_feet_on_ground(viewer, icub):
    """Every Collada mesh of every file arrives, and the Y-up fix puts the soles on z = 0."""
    collada = pytest.importorskip("collada")
    assert viewer.display(icub.q0, force=True)
    transforms, objects, _ = server_scene(viewer)
    root = viewer.scene.root
    for g in icub.visual_model.geometryObjects:
        obj = objects[f"{root}/visuals/{g.name}"]
        # an independent reader (pycollada) counts the triangles of every mesh in the file
        doc = collada.Collada(g.meshPath)
        triangles = sum(
            len(p.vertex_index.reshape(-1, 3)) if p.vertex_index.ndim > 1 else len(p)
            for geom in doc.scene.objects("geometry")
            for p in geom.primitives()
            if hasattr(p, "triangleset")
            for p in [p.triangleset()]
        )
        assert len(object_faces(obj)) == triangles, g.name
        assert len(object_vertices(obj)) > 0
    # the render position is the shift of the robot root (camera target) times the object's
    shift = transforms[root]
    np.testing.assert_allclose(shift[:3, :3], np.eye(3))
    np.testing.assert_allclose(transforms["/Grid"], shift)  # ground grid moves with the robot
    data = icub.model.createData()
    pin.framesForwardKinematics(icub.model, data, icub.q0)
    for foot, sole in (("l_foot_0", "l_sole"), ("r_foot_0", "r_sole")):
        M = transforms[f"{root}/visuals/{foot}"]
        v = object_vertices(objects[f"{root}/visuals/{foot}"])
        contact = icub.contacts[sole]
        fMw = data.oMf[contact.frame_id].inverse().homogeneous
        for label, verts, ok in (
            ("fixed", v, True),
            ("raw", v @ _UP_AXIS_ROTATION["Y_UP"], False),
        ):
            world = verts @ M[:3, :3].T + M[:3, 3]
            assert abs(world[:, 2].min()) < 2e-3, (foot, label)  # lowest point on the ground
            in_sole = world @ fMw[:3, :3].T + fMw[:3, 3]
            bottom = in_sole[in_sole[:, 2] < 3e-3]
            # the part touching the ground covers the declared sole rectangle (≥ 80 % of it);
            # without the Y-up rotation the foot lies on its side: only an edge touches
            length = bottom[:, 0].max() - bottom[:, 0].min() if len(bottom) else 0.0
            width = bottom[:, 1].max() - bottom[:, 1].min() if len(bottom) else 0.0
            covers = length > 0.8 * np.ptp(contact.x_range) and width > 0.8 * np.ptp(
                contact.y_range
            )
            assert covers == ok, (foot, label, length, width)


def test_talos_every_geometry_has_vertices(talos):
    v = Viewer(talos, port=free_port(), zmq_port=free_port(), show_contacts=False)
    try:
        transforms, objects, _ = server_scene(v)
    finally:
        v.close()
    expected = geometry_placements(talos, talos.q0)
    for name, oMg in expected.items():
        path = f"{v.scene.root}/visuals/{name}"
        assert len(object_vertices(objects[path])) >= 8, name
        np.testing.assert_allclose(transforms[path], oMg, atol=1e-9)


def test_overlays_match_independent_wrench_geometry(viewer, icub):
    """CoP from τ = p × f built here; arrow length = |f| · force_scale; hull ⊇ all corners."""
    data = icub.model.createData()
    pin.framesForwardKinematics(icub.model, data, icub.q0)
    forces, cops = {}, {}
    for k, (name, c) in enumerate(icub.contacts.items()):
        oMf = data.oMf[c.frame_id]
        p_local = np.array([0.02 + 0.01 * k, -0.01, 0.0])
        f = np.array([5.0, -3.0, 150.0 + 20 * k])
        lever = oMf.rotation @ p_local
        forces[name] = np.concatenate([f, np.cross(lever, f)])
        cops[name] = oMf.act(p_local)
    com_ref = np.array([0.01, 0.0, 0.5])
    viewer.display(icub.q0, force=True, com_ref=com_ref, contact_forces=forces)
    transforms, objects, _ = server_scene(viewer)
    o = viewer.scene.overlay_root
    np.testing.assert_allclose(transforms[f"{o}/com_ref"][:3, 3], com_ref)
    com = pin.centerOfMass(icub.model, icub.model.createData(), icub.q0)
    np.testing.assert_allclose(transforms[f"{o}/com"][:3, 3], com, atol=1e-12)
    for name, f in forces.items():
        np.testing.assert_allclose(
            transforms[f"{o}/contacts/{name}/cop"][:3, 3], cops[name], atol=1e-9
        )
        shaft = transforms[f"{o}/contacts/{name}/force_shaft"]
        axis = shaft[:3, 2]  # the shaft's local z column: direction × length
        np.testing.assert_allclose(axis, f[:3] * viewer.scene.force_scale, atol=1e-9)
    hull = object_vertices(objects[f"{o}/support"])
    corners = np.vstack(
        [
            c.corners() @ data.oMf[c.frame_id].rotation.T + data.oMf[c.frame_id].translation
            for c in icub.contacts.values()
        ]
    )
    ring = hull[::2, :2]  # segment starts, counter-clockwise
    for p in corners[:, :2]:
        for a, b in zip(ring, np.roll(ring, -1, axis=0), strict=True):
            assert (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0]) >= -1e-6


def test_rate_limit_on_wall_clock_and_simulated_time(viewer, icub, clock):
    q = icub.q0
    clock.now += 1.0
    assert viewer.display(q, 0.0)
    clock.now += 0.001
    assert not viewer.display(q, 0.1)  # wall clock too early
    clock.now += 0.05
    assert not viewer.display(q, 0.005)  # simulated time too early
    assert viewer.display(q, 0.2)
    clock.now += 0.05
    assert viewer.display(q, 0.0)  # time went backwards: a new run
    clock.now += 0.05
    assert viewer.display(q)  # no simulated time: wall clock only
    # the wall-clock period adapts to the measured cost of a frame (CPU share = budget)
    cost = viewer.draw_seconds + viewer._sender.frame_seconds
    assert viewer.draw_seconds > 0
    assert viewer.period == pytest.approx(max(1 / 60, cost / viewer.budget))


def test_display_rejects_bad_input(viewer, icub):
    with pytest.raises(InvalidState):
        viewer.display(np.zeros(3), force=True)
    with pytest.raises(ContactNotFound):
        viewer.display(icub.q0, force=True, contact_forces={"nose": np.zeros(6)})
    with pytest.raises(InvalidParameter):
        viewer.display(icub.q0, force=True, contact_forces={"l_sole": np.zeros(5)})
    with pytest.raises(InvalidParameter):
        viewer.set_camera([1, 2, 3], [1, 2, 3])


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc/net/tcp")
def test_server_listens_on_localhost_only_and_skips_busy_port():
    busy = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    busy.bind(("127.0.0.1", 0))
    busy.listen(1)
    port = busy.getsockname()[1]
    server = start_server(web_port=port, zmq_port=free_port())
    try:
        assert server.web_port > port
        listening = {}
        for line in Path("/proc/net/tcp").read_text().splitlines()[1:]:
            local, state = line.split()[1], line.split()[3]
            address, hexport = local.split(":")
            if state == "0A":
                listening.setdefault(int(hexport, 16), set()).add(address)
        for p in (server.web_port, server.zmq_port):
            assert listening.get(p) == {"0100007F"}, (p, listening.get(p))
        assert server.web_url.startswith("http://127.0.0.1:")
    finally:
        server.stop()
        busy.close()


def test_transform_packing_matches_umsgpack():
    import umsgpack
    from meshcat.commands import SetTransform
    from meshcat.path import Path as MPath

    from wbc.visualization.protocol import pack_set_transform, pack_transforms

    rng = np.random.default_rng(0)
    M = rng.normal(size=(2, 4, 4))
    paths = ["/wbc/a/visuals/x", "/" + "/".join(["long_name"] * 30)]  # fixstr and str8
    for path, m in zip(paths, M, strict=True):
        reference = umsgpack.packb(
            SetTransform(m, MPath(tuple(path.strip("/").split("/")))).lower()
        )
        assert pack_set_transform(path, m) == reference
    assert pack_transforms(paths, M) == [
        pack_set_transform(p, m) for p, m in zip(paths, M, strict=True)
    ]


def _stl_triangles(path: str) -> int:
    """Triangle count of an STL file, read independently (binary header or ASCII facets)."""
    raw = Path(path).read_bytes()
    if raw[:5].lower() == b"solid" and b"facet" in raw[:1000]:
        return raw.count(b"facet normal")
    return int(np.frombuffer(raw[80:84], dtype="<u4")[0])


def test_g1_stl_meshes_complete_at_pinocchio_placements_feet_on_ground(g1):
    """Every STL of G1 arrives whole, placed where Pinocchio puts it, and each foot's visual
    mesh rests on the ground: its bottom is 0.4 mm below z = 0, the sole plane that the
    collision spheres (not this mesh) give."""
    v = Viewer(g1, port=free_port(), zmq_port=free_port(), show_contacts=False)
    try:
        assert v.display(g1.q0, force=True)
        transforms, objects, _ = server_scene(v)
    finally:
        v.close()
    root = v.scene.root
    for name, oMg in geometry_placements(g1, g1.q0).items():
        np.testing.assert_allclose(transforms[f"{root}/visuals/{name}"], oMg, atol=1e-9)
    for g in g1.visual_model.geometryObjects:
        assert g.meshPath.lower().endswith(".stl"), g.meshPath
        obj = objects[f"{root}/visuals/{g.name}"]
        assert len(object_faces(obj)) == _stl_triangles(g.meshPath), g.name
    for foot in ("left_ankle_roll_link_0", "right_ankle_roll_link_0"):
        M = transforms[f"{root}/visuals/{foot}"]  # world placement (the root shift aside)
        verts = object_vertices(objects[f"{root}/visuals/{foot}"])
        world = verts @ M[:3, :3].T + M[:3, 3]
        assert abs(world[:, 2].min()) < 1e-3, (foot, world[:, 2].min())
