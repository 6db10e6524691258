"""MuJoCo as a second physics engine behind :class:`wbc.Simulator` (``engine="mujoco"``).

The simulator keeps its API, sensor paths, torque clipping and state (in Pinocchio's
conventions); :class:`MujocoEngine` does the physics of each control period: it writes the
state into MuJoCo's ``qpos``/``qvel`` (:class:`~wbc.simulation.mujoco_model.StateMap`), holds
the clipped torques on the motors, runs ``substeps`` calls of ``mj_step`` and maps the state
back. The model, what is stripped from the URDF, the conventions and what differs from the
embedded simulator by design are in :mod:`wbc.simulation.mujoco_model`.

Contact wrenches are MuJoCo's contact forces on each sole box (the ``cfrc_ext`` of its body),
moved to the sole frame origin, in world axes (LOCAL_WORLD_ALIGNED), averaged over the
substeps, like the embedded simulator's. Pushes become ``xfrc_applied`` (world axes, at the
body's CoM) on the body carrying the pushed frame, with the moment of the force about that
CoM added, for each substep whose start lies in the push's window.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import pinocchio as pin

from ..model.robot import Robot
from .disturbances import Push
from .mujoco_model import MujocoOptions, StateMap, build_model, frame_anchor, import_mujoco


class MujocoEngine:
    """One MuJoCo model and data stepping a :class:`~wbc.Simulator`'s control periods.

    Args:
        robot: The robot.
        h: Physics step [s] (MuJoCo's timestep).
        substeps: Physics steps per control period.
        contact_model: "frictional" (MuJoCo's soft contacts with the ground z = 0) or "none".
        contact_names: Every declared contact, in the simulator's order (wrench rows).
        active_contacts: The contacts whose sole collides with the ground.
        gravity: Gravity [m/s²], shape (3,), world frame.
        torque_limits: Motor limits [N·m], shape (na,), inf where unlimited.
        options: :class:`MujocoOptions`, a dict of its fields, or None (defaults).

    Raises:
        MissingDependency: ``mujoco`` is not installed.
        ChoiceError: A contact model MuJoCo does not offer here ("rigid").
        ConfigError: MuJoCo cannot import or compile the model (its message included).
    """

    def __init__(
        self,
        robot: Robot,
        *,
        h: float,
        substeps: int,
        contact_model: str,
        contact_names: Sequence[str],
        active_contacts: Sequence[str],
        gravity: np.ndarray,
        torque_limits: np.ndarray,
        options: MujocoOptions | Mapping[str, Any] | None = None,
    ) -> None:
        mj = import_mujoco()
        self._mj = mj
        self.robot = robot
        self.options = MujocoOptions.coerce(options)
        self.h, self.substeps = float(h), int(substeps)
        self.contact_names = tuple(contact_names)
        self.model = build_model(
            mj,
            robot,
            h=self.h,
            contact_model=contact_model,
            contact_names=self.contact_names,
            active_contacts=active_contacts,
            gravity=gravity,
            torque_limits=torque_limits,
            options=self.options,
        )
        self.data = mj.MjData(self.model)
        self._probe = mj.MjData(self.model)
        self.state_map = StateMap(robot, mj, self.model)
        self._anchors: dict[int, tuple[int, pin.SE3]] = {}
        soles = [self.anchor(robot.contact(name).frame_id) for name in self.contact_names]
        #: (body id, kinematic tree root id, sole origin in the body) of each declared contact
        self._sole_info = [
            (body, int(self.model.body_rootid[body]), tuple(p.translation.tolist()))
            for body, p in soles
        ]
        self._pushing = False

    def anchor(self, frame_id: int) -> tuple[int, pin.SE3]:
        """(MuJoCo body id, placement of the Pinocchio frame ``frame_id`` in it), cached."""
        if frame_id not in self._anchors:
            self._anchors[frame_id] = frame_anchor(self._mj, self.model, self.robot, frame_id)
        return self._anchors[frame_id]

    # ------------------------------------------------------------------ stepping
    def reset(self) -> None:
        """Forget the solver's warm start and any applied force (the state comes with advance)."""
        self._mj.mj_resetData(self.model, self.data)
        self._pushing = False

    def advance(
        self, q: np.ndarray, v: np.ndarray, u: np.ndarray, pushes: Sequence[Push], t0: float
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
        """Advance one control period from (q, v) under the motor torques ``u``.

        Args:
            q: Configuration (Pinocchio), shape (nq,).
            v: Velocity (Pinocchio, base LOCAL), shape (nv,).
            u: Motor torques [N·m], shape (na,), already clipped by the simulator.
            pushes: The simulator's pushes (each applied while active at a substep's start).
            t0: Simulated time at the start of the period [s].

        Returns:
            (q, v) at the end of the period (Pinocchio conventions), the contact wrenches
            averaged over the substeps, shape (n_declared, 6), LOCAL_WORLD_ALIGNED at each
            contact frame origin, and the constraint solver's iterations summed over them.
        """
        mj, model, data = self._mj, self.model, self.data
        self.state_map.to_mujoco(q, v, data.qpos, data.qvel)
        data.ctrl[:] = u
        wrenches = np.zeros((len(self.contact_names), 6))
        iterations = 0
        for sub in range(self.substeps):
            if pushes or self._pushing:
                self._apply_pushes(pushes, t0 + sub * self.h)
            mj.mj_step(model, data)
            self._add_wrenches(wrenches)
            iterations += int(data.solver_niter[0])
        if self.substeps > 1:
            wrenches /= self.substeps
        q_next, v_next = self.state_map.from_mujoco(data.qpos, data.qvel)
        return q_next, v_next, wrenches, iterations

    def _apply_pushes(self, pushes: Sequence[Push], t: float) -> None:
        """Set ``xfrc_applied`` (world axes, at each body's CoM) from the pushes active at t."""
        mj, data = self._mj, self.data
        data.xfrc_applied[:] = 0.0
        active = [p for p in pushes if p.active(t)]
        self._pushing = bool(active)
        if not active:
            return
        mj.mj_kinematics(self.model, data)
        for push in active:
            body, placement = self.anchor(push.frame_id)
            point = data.xpos[body] + data.xmat[body].reshape(3, 3) @ placement.translation
            data.xfrc_applied[body, :3] += push.force
            arm = point - data.xipos[body]
            data.xfrc_applied[body, 3:] += push.torque + _cross3(arm, push.force)

    def _add_wrenches(self, out: np.ndarray) -> None:
        """Add each sole's contact wrench of the last step (world axes, at the sole origin).

        MuJoCo's ``cfrc_ext`` of the body carrying a sole box is the total external wrench on
        it, [torque; force] about the CoM of its kinematic tree, world axes: the sole's
        contact forces, plus ``xfrc_applied`` when a push acts on that very body (taken out).
        """
        model, data = self.model, self.data
        if data.ncon == 0:
            return
        self._mj.mj_rnePostConstraint(model, data)  # cfrc_ext from the step's contact forces
        ext, com, xpos, xmat = data.cfrc_ext, data.subtree_com, data.xpos, data.xmat
        # a few 3-vectors per sole: plain floats cost less than numpy calls on tiny arrays
        for k, (body, root, (ox, oy, oz)) in enumerate(self._sole_info):
            tx, ty, tz, fx, fy, fz = ext[body].tolist()
            cx, cy, cz = com[root].tolist()
            if self._pushing:  # [force; torque] at the body's CoM, not a contact force
                px, py, pz, qx, qy, qz = data.xfrc_applied[body].tolist()
                ix, iy, iz = (data.xipos[body] - com[root]).tolist()
                fx, fy, fz = fx - px, fy - py, fz - pz
                tx -= qx + iy * pz - iz * py
                ty -= qy + iz * px - ix * pz
                tz -= qz + ix * py - iy * px
            r = xmat[body].tolist()
            x, y, z = xpos[body].tolist()
            ax = cx - (x + r[0] * ox + r[1] * oy + r[2] * oz)  # centre − sole origin
            ay = cy - (y + r[3] * ox + r[4] * oy + r[5] * oz)
            az = cz - (z + r[6] * ox + r[7] * oy + r[8] * oz)
            out[k] += (
                fx,
                fy,
                fz,
                tx + ay * fz - az * fy,
                ty + az * fx - ax * fz,
                tz + ax * fy - ay * fx,
            )

    # ------------------------------------------------------------------ probes
    def _at(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray | None = None) -> Any:
        """The probe data with forward dynamics at (q, v) under the generalized force τ."""
        data = self._probe
        data.qfrc_applied[:] = 0.0
        data.ctrl[:] = 0.0
        self.state_map.to_mujoco(q, v, data.qpos, data.qvel)
        if tau is not None:
            data.qfrc_applied[:] = self.state_map.velocity_map(data.qpos) @ tau
        self._mj.mj_forward(self.model, data)
        return data

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """MuJoCo's joint-space inertia in Pinocchio's coordinates, M = Tᵀ M_mj T, (nv, nv)."""
        data = self._at(q, np.zeros(self.robot.nv))
        full = np.zeros((self.model.nv, self.model.nv))
        self._mj.mj_fullM(self.model, data, full)
        t = self.state_map.velocity_map(data.qpos)
        return t.T @ full @ t

    def bias_forces(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """MuJoCo's C(q, v) v + g(q) in Pinocchio's coordinates, shape (nv,) [N, N·m].

        h = Tᵀ (b_mj + M_mj Ṫ v): the term M_mj Ṫ v is the part of MuJoCo's acceleration that
        only comes from expressing the base velocity in the world frame.
        """
        data = self._at(q, v)
        full = np.zeros((self.model.nv, self.model.nv))
        self._mj.mj_fullM(self.model, data, full)
        t = self.state_map.velocity_map(data.qpos)
        drift = self.state_map.velocity_map_drift(data.qpos, v)
        return t.T @ (data.qfrc_bias + full @ drift)

    def forward_dynamics(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """MuJoCo's unconstrained acceleration under τ (nv,), Pinocchio coordinates, (nv,).

        a = Tᵀ (qacc_smooth − Ṫ v); passive forces (the elastic joints' springs) included.
        """
        data = self._at(q, v, tau)
        t = self.state_map.velocity_map(data.qpos)
        drift = self.state_map.velocity_map_drift(data.qpos, v)
        return t.T @ (data.qacc_smooth - drift)

    def center_of_mass(self, q: np.ndarray) -> np.ndarray:
        """MuJoCo's whole-body CoM in the world frame, shape (3,) [m]."""
        return self._at(q, np.zeros(self.robot.nv)).subtree_com[0].copy()

    def frame_placement(self, q: np.ndarray, frame_id: int) -> pin.SE3:
        """World placement of a Pinocchio frame, from MuJoCo's kinematics."""
        data = self._at(q, np.zeros(self.robot.nv))
        body, placement = self.anchor(frame_id)
        world = pin.SE3(data.xmat[body].reshape(3, 3).copy(), data.xpos[body].copy())
        return world * placement


def _cross3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The cross product a × b of two 3-vectors (cheaper than numpy's ``cross`` on these)."""
    (ax, ay, az), (bx, by, bz) = a.tolist(), b.tolist()
    return np.array([ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx])
