"""What is drawn: the robot's meshes and the overlays, as meshcat objects and poses.

:class:`RobotScene` is shared by the live :class:`~wbc.visualization.Viewer` and the offline
:class:`~wbc.visualization.Recorder`: it lists the objects to create once
(:meth:`RobotScene.objects`) and, for a configuration and optional overlays, the pose of
every object in the WORLD frame (:meth:`RobotScene.poses`). Every scene path holds one object
and is a direct child of the robot's root, so a path's transform is its world pose.

Overlays (under ``<root>/overlays``):

* ``com`` (red sphere) at the centre of mass, ``com_ref`` (green) at its reference;
* per contact ``c``: ``contacts/<c>/sole`` (the sole rectangle, in the contact frame),
  ``contacts/<c>/cop`` (the centre of pressure on the sole) and ``contacts/<c>/force_shaft``
  + ``force_head`` (the contact force as an arrow from the CoP, ``force_scale`` [m/N]);
* ``support`` (live viewer only): the convex hull of the soles that carry force;
* elastic joints: the geometry of the body after each elastic joint turns red as
  |q − q_rest| grows to ``deflection_scale`` [rad].
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from ..constraints.contact_wrench import center_of_pressure
from ..exceptions import ContactNotFound, InvalidParameter, require_positive
from ._optional import import_meshcat
from .meshes import MeshData, arrow_mesh, robot_visuals, sphere_mesh

#: Scale used to hide an object without deleting it.
HIDDEN_SCALE = 1e-9
_MIN_FORCE = 1e-3  # [N] below this a contact is treated as inactive


@dataclass(frozen=True)
class Pose:
    """A scene object's pose in the WORLD frame: x = p + R diag(scale) x_local.

    Attributes:
        position: p, shape (3,) [m].
        rotation: R, shape (3, 3).
        scale: Per-axis scale, shape (3,).
    """

    position: np.ndarray
    rotation: np.ndarray
    scale: np.ndarray

    def matrix(self) -> np.ndarray:
        """The 4×4 homogeneous matrix [R diag(scale), p; 0, 1]."""
        M = np.eye(4)
        M[:3, :3] = self.rotation * self.scale
        M[:3, 3] = self.position
        return M

    def quaternion_xyzw(self) -> list[float]:
        """The rotation as a unit quaternion (x, y, z, w) (three.js order)."""
        return [float(c) for c in pin.Quaternion(self.rotation).normalized().coeffs()]


def _identity_pose(position: np.ndarray, hidden: bool = False) -> Pose:
    s = HIDDEN_SCALE if hidden else 1.0
    return Pose(np.asarray(position, dtype=float), np.eye(3), np.full(3, s))


def _rotation_z_to(direction: np.ndarray) -> np.ndarray:
    """A rotation taking +z to the unit vector ``direction``."""
    z = np.array([0.0, 0.0, 1.0])
    return np.asarray(pin.Quaternion.FromTwoVectors(z, direction).toRotationMatrix())


def _hex(rgb: Any) -> int:
    r, g, b = (round(255 * min(max(float(c), 0.0), 1.0)) for c in list(rgb)[:3])
    return (r << 16) | (g << 8) | b


def convex_hull_xy(points: np.ndarray) -> np.ndarray:
    """Convex hull of the points' (x, y), counter-clockwise from the lowest x, shape (k, 2).

    scipy's Qhull; fewer than three distinct points, or collinear ones, give the distinct
    points or the two ends of the segment.
    """
    from scipy.spatial import ConvexHull, QhullError

    pts = np.unique(np.asarray(points, dtype=float)[:, :2], axis=0)  # sorted by x, then y
    if len(pts) <= 2:
        return pts
    try:
        vertices = ConvexHull(pts).vertices  # counter-clockwise in 2D
    except QhullError:  # collinear: the hull is the segment between the extreme points
        return pts[[0, -1]]
    return pts[np.roll(vertices, -int(np.argmin(vertices)))]


def _world_center_of_pressure(wrench: np.ndarray, placement: pin.SE3) -> np.ndarray | None:
    """The CoP (:func:`wbc.constraints.center_of_pressure`) as a WORLD point, shape (3,) [m].

    None when the normal force is at most 1 mN (a contact drawn as inactive).
    """
    x, y = center_of_pressure(wrench, placement.rotation, min_normal_force=_MIN_FORCE)
    if np.isnan(x):
        return None
    return np.asarray(placement.act(np.array([x, y, 0.0])))


class RobotScene:
    """The meshcat objects of a robot and their poses for a configuration.

    Args:
        robot: A :class:`wbc.Robot`.
        root: Scene path under which everything is drawn.
        force_scale: Arrow length per newton [m/N]; default: the robot's weight ↦ 0.5 m.
        deflection_scale: Elastic deflection shown fully red [rad].
        show_com: Draw the centre of mass.
        show_contacts: Draw soles, CoPs and contact forces.
    """

    def __init__(
        self,
        robot: Any,
        *,
        root: str = "wbc",
        force_scale: float | None = None,
        deflection_scale: float = 0.1,
        show_com: bool = True,
        show_contacts: bool = True,
    ) -> None:
        self.robot = robot
        self.model = robot.model
        self.data = robot.model.createData()
        weight = float(robot.mass * np.linalg.norm(robot.gravity)) or 1.0
        self.force_scale = (
            0.5 / weight if force_scale is None else require_positive("force_scale", force_scale)
        )
        self.deflection_scale = require_positive("deflection_scale", deflection_scale)
        self.show_com = show_com
        self.show_contacts = show_contacts and bool(robot.contacts)
        self.visuals = robot_visuals(robot)
        self.root = "/" + root.strip("/") + "/" + robot.name
        self.visual_paths = [f"{self.root}/visuals/{v.name}" for v in self.visuals]
        self.overlay_root = f"{self.root}/overlays"
        # geometry paths coloured by each elastic joint's deflection
        self.deflection_paths = {
            e.name: [
                p
                for v, p in zip(self.visuals, self.visual_paths, strict=False)
                if v.parent_joint == e.joint_id
            ]
            for e in robot.elastic_joints
        }
        self._parent_joints = [v.parent_joint for v in self.visuals]
        self._placements = (
            np.stack([v.placement for v in self.visuals]) if self.visuals else np.zeros((0, 4, 4))
        )
        self._q = robot.q0
        self.base_rgba = {p: v.rgba for v, p in zip(self.visuals, self.visual_paths, strict=False)}

    # ------------------------------------------------------------------ objects
    def objects(self) -> list[tuple[str, Any]]:
        """(path, meshcat Object) for everything to create once, robot first."""
        g = import_meshcat()
        out: list[tuple[str, Any]] = []
        for visual, path in zip(self.visuals, self.visual_paths, strict=False):
            out.append((path, self._mesh_object(g, visual.mesh, visual.rgba)))
        o = self.overlay_root
        if self.show_com:
            out.append((f"{o}/com", self._mesh_object(g, sphere_mesh(0.03), (0.9, 0.1, 0.1, 1))))
            out.append(
                (f"{o}/com_ref", self._mesh_object(g, sphere_mesh(0.022), (0.1, 0.8, 0.2, 1)))
            )
        if self.show_contacts:
            shaft, head = arrow_mesh()
            for name, contact in self.robot.contacts.items():
                corners = contact.corners()
                loop = np.vstack([corners, corners[:1]])
                loop[:, 2] += 0.002
                segments = np.repeat(loop, 2, axis=0)[1:-1]  # pairs (p_i, p_{i+1})
                out.append(
                    (
                        f"{o}/contacts/{name}/sole",
                        g.LineSegments(
                            g.PointsGeometry(segments.T.astype(np.float32)),
                            g.LineBasicMaterial(color=0x2060FF, linewidth=3),
                        ),
                    )
                )
                out.append(
                    (
                        f"{o}/contacts/{name}/cop",
                        self._mesh_object(g, sphere_mesh(0.012), (1.0, 0.55, 0.0, 1)),
                    )
                )
                out.append(
                    (
                        f"{o}/contacts/{name}/force_shaft",
                        self._mesh_object(g, shaft, (1, 0.8, 0, 1)),
                    )
                )
                out.append(
                    (f"{o}/contacts/{name}/force_head", self._mesh_object(g, head, (1, 0.8, 0, 1)))
                )
        return out

    @staticmethod
    def _mesh_object(g: Any, mesh: MeshData, rgba: tuple[float, ...]) -> Any:
        colored = mesh.colors is not None
        geometry = g.TriangularMeshGeometry(mesh.vertices, mesh.faces, color=mesh.colors)
        material = g.MeshLambertMaterial(
            color=0xFFFFFF if colored else _hex(rgba),
            vertexColors=colored,
            opacity=float(rgba[3]) if len(rgba) > 3 else 1.0,
        )
        return g.Mesh(geometry, material)

    def support_polygon_object(self, hull: np.ndarray) -> Any:
        """A closed line through the WORLD hull vertices (k, 3) (the support polygon)."""
        g = import_meshcat()
        loop = np.vstack([hull, hull[:1]])
        segments = np.repeat(loop, 2, axis=0)[1:-1]
        return g.LineSegments(
            g.PointsGeometry(segments.T.astype(np.float32)),
            g.LineBasicMaterial(color=0x00C0C0, linewidth=3),
        )

    # ------------------------------------------------------------------ poses
    def poses(
        self,
        q: np.ndarray,
        *,
        com_ref: Any = None,
        contact_forces: Mapping[str, Any] | None = None,
    ) -> dict[str, Pose]:
        """WORLD pose of every object for configuration ``q``.

        Args:
            q: Configuration, shape (nq,).
            com_ref: CoM reference, shape (3,) [m] (WORLD); hidden when None.
            contact_forces: Contact name → wrench [f; τ] at the contact frame origin,
                LOCAL_WORLD_ALIGNED, shape (6,) [N, N·m]. Contacts not listed (or all when
                None) show their sole but no CoP or force.

        Raises:
            InvalidState: ``q`` has the wrong size or is not finite.
            ContactNotFound: A force names an unknown contact.
            InvalidParameter: A wrench is not 6 finite numbers.
        """
        matrices = self._visual_matrices(q)
        out = {
            path: Pose(M[:3, 3].copy(), M[:3, :3].copy(), np.ones(3))
            for path, M in zip(self.visual_paths, matrices, strict=True)
        }
        out.update(self._overlay_poses(q, com_ref, contact_forces))
        return out

    def transforms(
        self,
        q: np.ndarray,
        *,
        com_ref: Any = None,
        contact_forces: Mapping[str, Any] | None = None,
    ) -> tuple[list[str], np.ndarray]:
        """Paths and WORLD transforms (n, 4, 4) of every object (fast form of :meth:`poses`)."""
        matrices = self._visual_matrices(q)
        overlays = self._overlay_poses(q, com_ref, contact_forces)
        paths = self.visual_paths + list(overlays)
        if overlays:
            extra = np.stack([pose.matrix() for pose in overlays.values()])
            matrices = np.concatenate([matrices, extra])
        return paths, matrices

    def _visual_matrices(self, q: Any) -> np.ndarray:
        q, _ = self.robot.check_state(q)
        self._q = q
        model, data = self.model, self.data
        pin.forwardKinematics(model, data, q)
        joints = np.stack([data.oMi[j].homogeneous for j in self._parent_joints])
        return np.einsum("nij,njk->nik", joints, self._placements)

    def _overlay_poses(
        self, q: np.ndarray, com_ref: Any, contact_forces: Mapping[str, Any] | None
    ) -> dict[str, Pose]:
        """Poses of the overlays; call after :meth:`_visual_matrices` (kinematics done)."""
        q = self._q
        model, data = self.model, self.data
        out: dict[str, Pose] = {}
        o = self.overlay_root
        if self.show_com:
            com = pin.centerOfMass(model, data, q, False)
            out[f"{o}/com"] = _identity_pose(com)
            if com_ref is None:
                out[f"{o}/com_ref"] = _identity_pose(com, hidden=True)
            else:
                ref = np.asarray(com_ref, dtype=float).reshape(-1)
                if ref.shape != (3,) or not np.all(np.isfinite(ref)):
                    raise InvalidParameter("com_ref", com_ref, "must be 3 finite numbers [m]")
                out[f"{o}/com_ref"] = _identity_pose(ref)
        if self.show_contacts:
            forces = self._check_forces(contact_forces)
            for name, contact in self.robot.contacts.items():
                oMf = pin.updateFramePlacement(model, data, contact.frame_id)
                base = f"{o}/contacts/{name}"
                out[f"{base}/sole"] = Pose(oMf.translation.copy(), oMf.rotation.copy(), np.ones(3))
                wrench = forces.get(name)
                cop = None if wrench is None else _world_center_of_pressure(wrench, oMf)
                origin = oMf.translation if cop is None else cop
                out[f"{base}/cop"] = _identity_pose(origin, hidden=cop is None)
                force = np.zeros(3) if wrench is None else wrench[:3]
                length = float(np.linalg.norm(force)) * self.force_scale
                if length < 1e-4:
                    out[f"{base}/force_shaft"] = _identity_pose(origin, hidden=True)
                    out[f"{base}/force_head"] = _identity_pose(origin, hidden=True)
                else:
                    direction = force / np.linalg.norm(force)
                    R = _rotation_z_to(direction)
                    out[f"{base}/force_shaft"] = Pose(origin.copy(), R, np.array([1, 1, length]))
                    out[f"{base}/force_head"] = Pose(origin + length * direction, R, np.ones(3))
        return out

    def _check_forces(self, contact_forces: Mapping[str, Any] | None) -> dict[str, np.ndarray]:
        forces: dict[str, np.ndarray] = {}
        for name, wrench in (contact_forces or {}).items():
            if name not in self.robot.contacts:
                raise ContactNotFound(name, self.robot.contacts)
            w = np.asarray(wrench, dtype=float).reshape(-1)
            if w.shape != (6,) or not np.all(np.isfinite(w)):
                raise InvalidParameter(
                    f"contact_forces[{name!r}]", wrench, "must be 6 finite numbers [f; τ]"
                )
            forces[name] = w
        return forces

    def support_polygon(self, contact_forces: Mapping[str, Any] | None) -> np.ndarray | None:
        """WORLD vertices (k, 3) of the hull of the soles carrying force, after :meth:`poses`.

        With ``contact_forces`` None every contact counts as active. None when no sole does.
        """
        points = []
        for name, contact in self.robot.contacts.items():
            if contact_forces is not None:
                w = contact_forces.get(name)
                if w is None or float(np.asarray(w, dtype=float)[2]) <= _MIN_FORCE:
                    continue
            oMf = self.data.oMf[contact.frame_id]
            points.append(contact.corners() @ oMf.rotation.T + oMf.translation)
        if not points:
            return None
        pts = np.vstack(points)
        hull = convex_hull_xy(pts)
        z = float(pts[:, 2].mean()) + 0.003
        return np.hstack([hull, np.full((len(hull), 1), z)])

    def deflection_colors(self, q: np.ndarray) -> dict[str, tuple[float, float, float, float]]:
        """Path → RGBA of the geometry after each elastic joint, red as |q − q_rest| grows."""
        out = {}
        q = np.asarray(q, dtype=float)
        for e in self.robot.elastic_joints:
            level = min(abs(float(q[e.idx_q]) - e.rest) / self.deflection_scale, 1.0)
            level = round(level * 20) / 20  # 5 % steps: colours are sent only when they change
            for path in self.deflection_paths[e.name]:
                r, g, b, a = self.base_rgba[path]
                out[path] = (
                    r + (1.0 - r) * level,
                    g * (1 - level),
                    b * (1 - level),
                    a,
                )
        return out
