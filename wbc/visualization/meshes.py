"""Triangle meshes of a robot's visual geometry, ready to send to a browser.

meshcat 0.3.2 forwards Collada files to three.js, which keeps only the first mesh of a file
and ignores ``<up_axis>``: the iCub meshes of example-robot-data (Y-up files with up to three
meshes each) then render half missing and misoriented. This module reads the meshes itself,
so the browser receives plain triangles:

* ``.dae``: a small Collada reader (``xml.etree``): the ``<float_array>`` positions and the
  ``<triangles>``/``<polylist>`` indices of every mesh instanced in the visual scene, node
  transforms, the diffuse colour of each material, and the ``<up_axis>`` / ``<unit>``
  conversion to a Z-up metre frame (Y_UP: (x, y, z) → (x, −z, y), a +90° rotation about x);
* ``.stl``, ``.obj``, ``.ply``: trimesh;
* coal primitives (``Box``, ``Cylinder``, ``Sphere``, ``Capsule``): generated here.

Why a reader of our own (``tests/visualization/test_meshes.py`` checks each point): the meshes
coal already loads for Pinocchio (``GeometryObject.geometry``, a BVHModel read by assimp)
come out rotated for these Y-up files (iCub's foot lies along world y, across its sole
rectangle, up to 0.21 m from the reader's vertices) and carry no material colours;
trimesh + pycollada ignore ``<up_axis>`` (the files stay Y-up) and would add pycollada to the
``viz`` extra. The reader is ≈ 200 lines of ``xml.etree`` with no dependency.

Files are cached per path (:func:`load_mesh_file`), so a second viewer of the same robot does
not read them again. Bodies without any visual geometry (the segments of a flexible link)
get a box with the body's inertia (:func:`inertia_box`).
"""

from __future__ import annotations

import functools
import xml.etree.ElementTree as ET
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from ..exceptions import ResourceNotFound, WbcError
from ._optional import import_trimesh

#: Colour of geometry that has none of its own (RGBA in [0, 1]).
DEFAULT_RGBA = (0.75, 0.75, 0.78, 1.0)

# Collada axis conventions → Z-up. A point (x, y, z) of the file maps to ROTATION @ (x, y, z).
_UP_AXIS_ROTATION = {
    "Z_UP": np.eye(3),
    "Y_UP": np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]]),
    "X_UP": np.array([[0.0, -1.0, 0.0], [0.0, 0.0, -1.0], [1.0, 0.0, 0.0]]),
}


class MeshError(WbcError, ValueError):
    """A mesh file cannot be read (malformed, or a format wbc does not handle).

    Attributes:
        path: The file.
    """

    def __init__(self, path: Any, reason: str) -> None:
        self.path = str(path)
        super().__init__(f"cannot read mesh {self.path}: {reason}")


@dataclass(frozen=True)
class MeshData:
    """An indexed triangle mesh.

    Attributes:
        vertices: Vertex positions in the mesh frame (Z-up), shape (n, 3) [m], float32.
        faces: Vertex indices of each triangle, shape (m, 3), uint32.
        colors: Per-vertex RGB colours in [0, 1], shape (n, 3), or None (use one colour).
    """

    vertices: np.ndarray
    faces: np.ndarray
    colors: np.ndarray | None = None

    def __post_init__(self) -> None:
        for array in (self.vertices, self.faces, self.colors):
            if array is not None:
                array.setflags(write=False)

    def scaled(self, scale: np.ndarray) -> MeshData:
        """The mesh with vertex coordinates multiplied by ``scale`` (3,) (URDF ``scale``)."""
        scale = np.asarray(scale, dtype=np.float64).reshape(3)
        if np.allclose(scale, 1.0):
            return self
        vertices = (self.vertices * scale).astype(np.float32)
        faces = self.faces
        if np.prod(np.sign(scale)) < 0:  # a mirror flips the winding
            faces = np.ascontiguousarray(faces[:, ::-1])
        return MeshData(vertices, faces, self.colors)


@dataclass(frozen=True)
class VisualGeometry:
    """One visual element of a robot, attached to a joint.

    Attributes:
        name: Unique name (the Pinocchio GeometryObject name, or ``"<body>_inertia"``).
        parent_joint: Pinocchio joint index the geometry moves with.
        placement: Pose of the mesh frame in the joint frame, shape (4, 4).
        mesh: The triangles, already scaled (mesh frame, Z-up) [m].
        rgba: Colour used when ``mesh.colors`` is None, in [0, 1].
        geometry_index: Index in ``robot.visual_model``, or -1 for generated geometry.
    """

    name: str
    parent_joint: int
    placement: np.ndarray
    mesh: MeshData
    rgba: tuple[float, float, float, float]
    geometry_index: int = -1


# --------------------------------------------------------------------------- Collada


def _local(tag: str) -> str:
    return tag.rsplit("}", 1)[-1]


def _children(element: ET.Element, name: str) -> Iterator[ET.Element]:
    for child in element:
        if _local(child.tag) == name:
            yield child


def _child(element: ET.Element, name: str) -> ET.Element | None:
    return next(_children(element, name), None)


def _descendants(element: ET.Element, name: str) -> Iterator[ET.Element]:
    for child in element.iter():
        if _local(child.tag) == name:
            yield child


def _floats(text: str | None) -> np.ndarray:
    return np.array((text or "").split(), dtype=np.float64)


def _node_matrix(node: ET.Element) -> np.ndarray:
    """The 4×4 transform of a Collada ``<node>`` (its transform children, in order)."""
    M = np.eye(4)
    for child in node:
        kind = _local(child.tag)
        values = _floats(child.text)
        T = np.eye(4)
        if kind == "matrix" and values.size == 16:
            T = values.reshape(4, 4)
        elif kind == "translate" and values.size == 3:
            T[:3, 3] = values
        elif kind == "scale" and values.size == 3:
            T[:3, :3] = np.diag(values)
        elif kind == "rotate" and values.size == 4:
            axis = values[:3] / max(np.linalg.norm(values[:3]), 1e-12)
            T[:3, :3] = pin.AngleAxis(np.deg2rad(values[3]), axis).toRotationMatrix()
        else:
            continue
        M = M @ T
    return M


def _effect_colors(root: ET.Element) -> dict[str, tuple[float, float, float]]:
    """Material id → diffuse RGB (materials whose diffuse is a texture are left out)."""
    effects: dict[str, tuple[float, float, float]] = {}
    for effect in _descendants(root, "effect"):
        for diffuse in _descendants(effect, "diffuse"):
            color = _child(diffuse, "color")
            if color is not None:
                rgb = _floats(color.text)
                if rgb.size >= 3:
                    effects[effect.get("id", "")] = (float(rgb[0]), float(rgb[1]), float(rgb[2]))
            break
    materials: dict[str, tuple[float, float, float]] = {}
    for material in _descendants(root, "material"):
        instance = _child(material, "instance_effect")
        if instance is not None:
            url = instance.get("url", "").lstrip("#")
            if url in effects:
                materials[material.get("id", "")] = effects[url]
    return materials


def _geometry_primitives(
    geometry: ET.Element, path: Path
) -> list[tuple[np.ndarray, np.ndarray, str]]:
    """(positions (n, 3), triangles (m, 3), material symbol) for each primitive group."""
    mesh = _child(geometry, "mesh")
    if mesh is None:
        return []
    sources = {}
    for source in _children(mesh, "source"):
        array = _child(source, "float_array")
        if array is None:
            continue
        values = _floats(array.text)
        stride = 3
        accessor = next(_descendants(source, "accessor"), None)
        if accessor is not None:
            stride = int(accessor.get("stride", "3"))
        if stride >= 3 and values.size % stride == 0:  # texture coordinates have stride 2
            sources[source.get("id", "")] = values.reshape(-1, stride)[:, :3]
    vertices_map = {}
    for vertices in _children(mesh, "vertices"):
        for inp in _children(vertices, "input"):
            if inp.get("semantic") == "POSITION":
                vertices_map[vertices.get("id", "")] = inp.get("source", "").lstrip("#")
    out = []
    for prim in mesh:
        kind = _local(prim.tag)
        if kind not in ("triangles", "polylist"):
            continue
        inputs = list(_children(prim, "input"))
        if not inputs:
            continue
        stride = 1 + max(int(i.get("offset", "0")) for i in inputs)
        vertex_input = next((i for i in inputs if i.get("semantic") == "VERTEX"), None)
        if vertex_input is None:
            raise MeshError(path, f"<{kind}> without a VERTEX input")
        source_id = vertices_map.get(vertex_input.get("source", "").lstrip("#"), "")
        if source_id not in sources:
            raise MeshError(path, f"<{kind}> refers to a missing position source")
        positions = sources[source_id]
        p = _child(prim, "p")
        indices = np.array(((p.text or "") if p is not None else "").split(), dtype=np.int64)
        if indices.size % stride:
            raise MeshError(path, f"<{kind}> index count is not a multiple of {stride}")
        corners = indices.reshape(-1, stride)[:, int(vertex_input.get("offset", "0"))]
        if kind == "triangles":
            if corners.size % 3:
                raise MeshError(path, "<triangles> index count is not a multiple of 3")
            triangles = corners.reshape(-1, 3)
        else:
            vcount_el = _child(prim, "vcount")
            vcount = np.array(
                ((vcount_el.text or "") if vcount_el is not None else "").split(), dtype=np.int64
            )
            if vcount.sum() != corners.size:
                raise MeshError(path, "<polylist> vcount does not match its indices")
            starts = np.concatenate([[0], np.cumsum(vcount)[:-1]])
            if np.all(vcount == 3):
                triangles = corners.reshape(-1, 3)
            else:  # fan-triangulate each polygon
                tris = [
                    (corners[s], corners[s + k], corners[s + k + 1])
                    for s, n in zip(starts, vcount, strict=False)
                    for k in range(1, n - 1)
                ]
                triangles = np.array(tris, dtype=np.int64).reshape(-1, 3)
        if triangles.size and (triangles.max() >= len(positions) or triangles.min() < 0):
            raise MeshError(path, f"<{kind}> index out of range")
        out.append((positions, triangles, prim.get("material", "")))
    return out


def read_collada(path: str | Path) -> MeshData:
    """Read every mesh instanced in a Collada file's visual scene as one Z-up mesh [m].

    Applies node transforms, ``<unit meter=...>`` and the ``<up_axis>`` rotation; colours
    each vertex with the diffuse colour of its material (None when no material has one).

    Raises:
        ResourceNotFound: The file does not exist.
        MeshError: The file is not Collada or holds no triangles.
    """
    path = Path(path)
    if not path.is_file():
        raise ResourceNotFound(path)
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as err:
        raise MeshError(path, f"not valid XML ({err})") from err
    if _local(root.tag) != "COLLADA":
        raise MeshError(path, "not a COLLADA document")
    asset = _child(root, "asset")
    up_axis, unit = "Y_UP", 1.0
    if asset is not None:
        up = _child(asset, "up_axis")
        if up is not None and up.text:
            up_axis = up.text.strip().upper()
        unit_el = _child(asset, "unit")
        if unit_el is not None:
            unit = float(unit_el.get("meter", "1"))
    if up_axis not in _UP_AXIS_ROTATION:
        raise MeshError(path, f"unknown <up_axis> {up_axis!r}")
    colors = _effect_colors(root)
    geometries = {g.get("id", ""): g for g in _descendants(root, "geometry")}

    # (geometry id, node transform, symbol → material id) for each instance
    instances: list[tuple[str, np.ndarray, dict[str, str]]] = []

    def walk(node: ET.Element, parent: np.ndarray) -> None:
        M = parent @ _node_matrix(node)
        for inst in _children(node, "instance_geometry"):
            binding = {
                im.get("symbol", ""): im.get("target", "").lstrip("#")
                for im in _descendants(inst, "instance_material")
            }
            instances.append((inst.get("url", "").lstrip("#"), M, binding))
        for child in _children(node, "node"):
            walk(child, M)

    scenes = list(_descendants(root, "visual_scene"))
    for scene in scenes:
        for node in _children(scene, "node"):
            walk(node, np.eye(4))
    if not scenes:
        instances = [(gid, np.eye(4), {}) for gid in geometries]

    R_up = _UP_AXIS_ROTATION[up_axis] * unit
    all_vertices, all_faces, all_colors = [], [], []
    any_color = False
    offset = 0
    for gid, M, binding in instances:
        if gid not in geometries:
            raise MeshError(path, f"instance of unknown geometry {gid!r}")
        for positions, triangles, symbol in _geometry_primitives(geometries[gid], path):
            used, local = np.unique(triangles, return_inverse=True)
            verts = positions[used] @ M[:3, :3].T + M[:3, 3]
            if np.linalg.det(M[:3, :3]) < 0:
                local = local.reshape(-1, 3)[:, ::-1]
            rgb = colors.get(binding.get(symbol, symbol))
            any_color = any_color or rgb is not None
            all_vertices.append(verts @ R_up.T)
            all_faces.append(local.reshape(-1, 3) + offset)
            shade = rgb if rgb is not None else DEFAULT_RGBA[:3]
            all_colors.append(np.tile(shade, (len(verts), 1)))
            offset += len(verts)
    if not all_vertices:
        raise MeshError(path, "no <triangles> or <polylist> in the visual scene")
    return MeshData(
        np.concatenate(all_vertices).astype(np.float32),
        np.concatenate(all_faces).astype(np.uint32),
        np.concatenate(all_colors).astype(np.float32) if any_color else None,
    )


# --------------------------------------------------------------------------- files and shapes


@functools.lru_cache(maxsize=512)
def _load_cached(path: str, mtime_ns: int) -> MeshData:
    suffix = Path(path).suffix.lower()
    if suffix == ".dae":
        return read_collada(path)
    if suffix not in (".stl", ".obj", ".ply", ".off", ".glb", ".gltf"):
        raise MeshError(path, f"unsupported mesh format {suffix!r}")
    trimesh = import_trimesh()
    try:
        mesh = trimesh.load(path, force="mesh")
    except Exception as err:  # trimesh raises many types on bad files
        raise MeshError(path, str(err)) from err
    vertices = np.asarray(mesh.vertices, dtype=np.float32)
    faces = np.asarray(mesh.faces, dtype=np.uint32)
    if vertices.size == 0 or faces.size == 0:
        raise MeshError(path, "no triangles")
    return MeshData(vertices, faces)


def load_mesh_file(path: str | Path) -> MeshData:
    """Load a mesh file (cached per path and modification time).

    Args:
        path: ``.dae`` (read here, Z-up) or ``.stl``/``.obj``/``.ply`` (trimesh).

    Raises:
        ResourceNotFound: The file does not exist.
        MeshError: The file cannot be parsed.
        MissingDependency: trimesh is needed and missing (extra ``viz``).
    """
    p = Path(path)
    try:
        mtime = p.stat().st_mtime_ns
    except OSError as err:
        raise ResourceNotFound(p) from err
    return _load_cached(str(p.resolve()), mtime)


def clear_mesh_cache() -> None:
    """Forget the meshes loaded by :func:`load_mesh_file`."""
    _load_cached.cache_clear()


def box_mesh(size: np.ndarray) -> MeshData:
    """A box of edge lengths ``size`` (3,) [m] centred at the origin (12 triangles)."""
    half = np.asarray(size, dtype=np.float64).reshape(3) / 2
    corners = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]) * half
    faces = np.array(
        [
            [0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5],  # x = -, +
            [0, 4, 5], [0, 5, 1], [2, 3, 7], [2, 7, 6],  # y = -, +
            [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3],  # z = -, +
        ]
    )  # fmt: skip
    return MeshData(corners.astype(np.float32), faces.astype(np.uint32))


def cylinder_mesh(radius: float, length: float, sections: int = 24) -> MeshData:
    """A closed cylinder along z, centred at the origin [m]."""
    angles = np.linspace(0.0, 2 * np.pi, sections, endpoint=False)
    ring = np.stack([radius * np.cos(angles), radius * np.sin(angles)], axis=1)
    bottom = np.hstack([ring, np.full((sections, 1), -length / 2)])
    top = np.hstack([ring, np.full((sections, 1), length / 2)])
    caps = np.array([[0.0, 0.0, -length / 2], [0.0, 0.0, length / 2]])
    vertices: np.ndarray = np.vstack([bottom, top, caps])
    i = np.arange(sections)
    j = (i + 1) % sections
    cb, ct = 2 * sections, 2 * sections + 1
    faces = np.vstack(
        [
            np.stack([i, j, j + sections], 1),
            np.stack([i, j + sections, i + sections], 1),
            np.stack([np.full(sections, cb), j, i], 1),
            np.stack([np.full(sections, ct), i + sections, j + sections], 1),
        ]
    )
    return MeshData(vertices.astype(np.float32), faces.astype(np.uint32))


def cone_mesh(radius: float, length: float, sections: int = 24) -> MeshData:
    """A cone along +z with its base disc at z = 0 and its apex at z = ``length`` [m]."""
    angles = np.linspace(0.0, 2 * np.pi, sections, endpoint=False)
    ring = np.stack([radius * np.cos(angles), radius * np.sin(angles), np.zeros(sections)], 1)
    tips = np.array([[0.0, 0.0, length], [0.0, 0.0, 0.0]])
    vertices: np.ndarray = np.vstack([ring, tips])
    i = np.arange(sections)
    j = (i + 1) % sections
    apex, center = np.full(sections, sections), np.full(sections, sections + 1)
    faces = np.vstack([np.stack([i, j, apex], 1), np.stack([j, i, center], 1)])
    return MeshData(vertices.astype(np.float32), faces.astype(np.uint32))


def sphere_mesh(radius: float, rings: int = 12, sections: int = 24) -> MeshData:
    """A UV sphere centred at the origin [m]."""
    theta = np.linspace(0.0, np.pi, rings + 1)
    phi = np.linspace(0.0, 2 * np.pi, sections, endpoint=False)
    t, p = np.meshgrid(theta, phi, indexing="ij")
    vertices = radius * np.stack([np.sin(t) * np.cos(p), np.sin(t) * np.sin(p), np.cos(t)], -1)
    vertices = vertices.reshape(-1, 3)
    faces = []
    for r in range(rings):
        for s in range(sections):
            a, b = r * sections + s, r * sections + (s + 1) % sections
            c, d = a + sections, b + sections
            faces += [[a, c, b], [b, c, d]]
    return MeshData(vertices.astype(np.float32), np.array(faces, dtype=np.uint32))


def _merge(*meshes: MeshData) -> MeshData:
    offsets = np.cumsum([0] + [len(m.vertices) for m in meshes[:-1]])
    return MeshData(
        np.vstack([m.vertices for m in meshes]).astype(np.float32),
        np.vstack([m.faces + o for m, o in zip(meshes, offsets, strict=False)]).astype(np.uint32),
    )


def arrow_mesh(
    shaft_radius: float = 0.008, head_radius: float = 0.02
) -> tuple[MeshData, MeshData]:
    """Shaft (unit length along +z from z = 0) and head (cone of length 0.05 m) of an arrow."""
    shaft = cylinder_mesh(shaft_radius, 1.0, 12)
    shaft = MeshData(shaft.vertices + np.array([0, 0, 0.5], dtype=np.float32), shaft.faces)
    return shaft, cone_mesh(head_radius, 0.05, 16)


def primitive_mesh(shape: Any) -> MeshData | None:
    """Triangulate a coal (hpp-fcl) primitive: Box, Cylinder, Sphere, Capsule; else None."""
    kind = type(shape).__name__
    if kind == "Box":
        return box_mesh(2 * np.asarray(shape.halfSide))
    if kind == "Cylinder":
        return cylinder_mesh(float(shape.radius), 2 * float(shape.halfLength))
    if kind == "Sphere":
        return sphere_mesh(float(shape.radius))
    if kind == "Capsule":
        r, h = float(shape.radius), 2 * float(shape.halfLength)
        cap = sphere_mesh(r)
        top = MeshData(cap.vertices + np.array([0, 0, h / 2], dtype=np.float32), cap.faces)
        bottom = MeshData(cap.vertices - np.array([0, 0, h / 2], dtype=np.float32), cap.faces)
        return _merge(cylinder_mesh(r, h), top, bottom)
    return None


def inertia_box(inertia: pin.Inertia, min_size: float = 0.01) -> tuple[np.ndarray, np.ndarray]:
    """The uniform box with the same mass, centre of mass and rotational inertia.

    For principal moments (I₁, I₂, I₃) of a box of mass m, the edge along axis 1 is
    a₁ = √(6 (I₂ + I₃ − I₁) / m) (and cyclically).

    Args:
        inertia: Spatial inertia of the body (LOCAL frame of its joint).
        min_size: Smallest edge drawn [m] (a point mass gives a small cube).

    Returns:
        (size (3,) [m], pose of the box in the joint frame (4, 4)).
    """
    mass = float(inertia.mass)
    moments, axes = np.linalg.eigh(np.asarray(inertia.inertia))
    if np.linalg.det(axes) < 0:
        axes[:, 0] *= -1
    if mass > 0:
        total = moments.sum()
        size = np.sqrt(np.clip(6.0 * (total - 2.0 * moments) / mass, 0.0, None))
    else:
        size = np.zeros(3)
    pose = np.eye(4)
    pose[:3, :3] = axes
    pose[:3, 3] = np.asarray(inertia.lever)
    return np.maximum(size, min_size), pose


def robot_visuals(robot: Any) -> list[VisualGeometry]:
    """Every visual element of ``robot``, meshes loaded, scaled and Z-up.

    Colour: the mesh file's own material colours when it has any (Collada), else the URDF
    ``<material>`` colour (``GeometryObject.meshColor``) unless it is the unset (0, 0, 0, *),
    else :data:`DEFAULT_RGBA`. Each body with mass but no visual geometry that belongs to an
    elastic chain (the segments of a flexible link: its joint or a child joint is elastic), or
    every body when the robot has no (or an empty) visual model, gets an inertia-equivalent box
    (:func:`inertia_box`).

    Args:
        robot: A :class:`wbc.Robot` (``visual_model`` may be None: all bodies become boxes).

    Raises:
        ResourceNotFound: A mesh file is missing.
        MeshError: A mesh file cannot be read.
    """
    model = robot.model
    visuals: list[VisualGeometry] = []
    covered = set()
    gmodel = robot.visual_model
    if gmodel is not None:
        for index, gobj in enumerate(gmodel.geometryObjects):
            mesh = primitive_mesh(gobj.geometry)
            if mesh is None:
                mesh = load_mesh_file(gobj.meshPath).scaled(np.asarray(gobj.meshScale))
            color = np.asarray(gobj.meshColor, dtype=float)
            has_color = color.size == 4 and np.any(color[:3] > 0)
            rgba = tuple(float(c) for c in color) if has_color else DEFAULT_RGBA
            visuals.append(
                VisualGeometry(
                    name=gobj.name,
                    parent_joint=int(gobj.parentJoint),
                    placement=np.asarray(gobj.placement.homogeneous),
                    mesh=mesh,
                    rgba=rgba,  # type: ignore[arg-type]
                    geometry_index=index,
                )
            )
            covered.add(int(gobj.parentJoint))
    elastic = {int(e.joint_id) for e in getattr(robot, "elastic_joints", ())}
    for jid in range(1, model.njoints):
        inertia = model.inertias[jid]
        if jid in covered or inertia.mass <= 0:
            continue
        in_elastic_chain = jid in elastic or any(int(model.parents[k]) == jid for k in elastic)
        if gmodel is not None and gmodel.ngeoms > 0 and not in_elastic_chain:
            continue  # a rigid body drawn by its neighbours' meshes (e.g. iCub's torso_roll)
        size, pose = inertia_box(inertia)
        visuals.append(
            VisualGeometry(
                name=f"{model.names[jid]}_inertia",
                parent_joint=jid,
                placement=pose,
                mesh=box_mesh(size),
                rgba=DEFAULT_RGBA,
            )
        )
    return visuals
