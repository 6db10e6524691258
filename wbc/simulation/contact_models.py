"""Contact models of the simulator: none, rigid 6-D welds, frictional corner contacts.

Each model advances the generalized velocity over one physics step of length h with the
semi-implicit (symplectic) Euler scheme of :class:`wbc.Simulator`::

    v⁺ = v + h a(q, v),        q⁺ = integrate(q, h v⁺)

and reports the contact wrench of each *declared* contact (zero for inactive ones) at the
contact frame origin, expressed LOCAL_WORLD_ALIGNED, ``[force; torque]`` [N, N·m].

* :class:`NoContact` — forward dynamics by ABA.
* :class:`RigidContact` — bilateral 6-D constraints welding the soles to the placement they had
  at reset (Pinocchio ``RigidConstraintModel`` + ``constraintDynamics``, with a Baumgarte
  corrector so that the weld does not drift).
* :class:`FrictionalContact` — unilateral point contacts with Coulomb friction at the four
  corners of each sole, against the ground plane z = 0 (world), solved as a nonlinear
  complementarity problem by Pinocchio's ``ADMMConstraintSolver`` at the impulse level.
"""

from __future__ import annotations

from collections.abc import Sequence
from types import ModuleType
from typing import Any

import numpy as np
import pinocchio as pin

from ..model.robot import ContactSurface

CONTACT_MODELS = ("frictional", "none", "rigid")


def _new_kernel(
    module: ModuleType,
    model: pin.Model,
    kind: str,
    h: float,
    substeps: int,
    max_velocity: float,
    n_declared: int,
    actuated_v: np.ndarray,
    elastic: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None,
) -> Any:
    kernel = module.ContactStepKernel(model, kind, h, substeps, max_velocity, n_declared)
    kernel.set_actuation([int(i) for i in actuated_v])
    if elastic is not None:
        eq, ev, k, d, rest = elastic
        kernel.set_elastic(
            [int(i) for i in eq], [int(i) for i in ev],
            np.asarray(k, dtype=float), np.asarray(d, dtype=float), np.asarray(rest, dtype=float),
        )  # fmt: skip
    return kernel


class NoContact:
    """No contact: the robot moves freely (falls, for a floating base).

    Args:
        model: The Pinocchio model used for the dynamics (armature may include the implicit
            spring terms).
        n_declared: Number of declared contacts (rows of :attr:`wrenches`).
    """

    name = "none"

    def __init__(self, model: pin.Model, n_declared: int) -> None:
        self.model = model
        self.data = model.createData()
        self.wrenches = np.zeros((n_declared, 6))
        self.iterations = 0
        self.converged = True  # nothing to solve

    def reset(self, q: np.ndarray) -> None:
        """Forget any state carried from the previous step (nothing here)."""
        self.wrenches[:] = 0.0

    def step(self, h: float, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """Return v⁺ = v + h ABA(q, v, τ), shape (nv,).

        Args:
            h: Step length [s].
            q: Configuration, shape (nq,).
            v: Velocity, shape (nv,).
            tau: Total generalized force (actuation + springs + pushes), shape (nv,).
        """
        return v + h * pin.aba(self.model, self.data, q, v, tau)

    def make_kernel(self, module: ModuleType, **common: Any) -> Any:
        """A compiled ``ContactStepKernel`` doing :meth:`step` (see :class:`wbc.Simulator`)."""
        kernel = _new_kernel(module, self.model, "none", n_declared=len(self.wrenches), **common)
        kernel.finalize(0.0, 0.0, pin.ADMMSolverSettings(), 0.0, 0.0)
        return kernel

    def sync_kernel(self, kernel: Any) -> None:
        """Copy the state carried between steps into ``kernel`` (nothing here)."""

    def sync_from_kernel(self, kernel: Any) -> None:
        """Copy the state carried between steps from ``kernel`` (nothing here)."""


class RigidContact:
    """Bilateral 6-D welds of the active soles to their placement at reset.

    Solves M a + h(q, v) = τ + Σ Jᵢᵀ fᵢ with Jᵢ a = −γᵢ − Kp eᵢ − Kd ėᵢ (Baumgarte), by
    Pinocchio's ``constraintDynamics`` (``RigidConstraintModel`` of type CONTACT_6D between
    the sole frame and a fixed world placement, expressed LOCAL_WORLD_ALIGNED, so that
    ``contact_force`` is already the wrench at the sole origin in world axes).

    The Baumgarte gains are chosen for the discrete scheme: with ω_b = 1/(5 h) the weld error
    is driven to zero in a few tens of steps, and Kd = 2 ω_b (critical damping).

    Args:
        model: Model used for the dynamics.
        surfaces: All declared contacts (defines the rows of :attr:`wrenches`).
        active: Indices of the active contacts in ``surfaces``.
        h: Physics step [s] (sets the Baumgarte gains).
    """

    name = "rigid"

    def __init__(
        self,
        model: pin.Model,
        surfaces: Sequence[ContactSurface],
        active: Sequence[int],
        h: float,
    ) -> None:
        self.model = model
        self.data = model.createData()
        self.surfaces = list(surfaces)
        self.active = list(active)
        self.wrenches = np.zeros((len(surfaces), 6))
        self.iterations = 0
        self.converged = True  # a direct (proximal) solve: no convergence flag
        omega = 1.0 / (5.0 * h)
        self.kp = omega * omega
        self.kd = 2.0 * omega
        self.prox = pin.ProximalSettings(1e-12, 1e-12, 0.0, 1)
        self.models = pin.StdVec_RigidConstraintModel()
        self.datas = pin.StdVec_RigidConstraintData()
        for i in self.active:
            frame = model.frames[self.surfaces[i].frame_id]
            cm = pin.RigidConstraintModel(
                pin.ContactType.CONTACT_6D,
                model,
                frame.parentJoint,
                frame.placement,
                0,
                pin.SE3.Identity(),
                pin.LOCAL_WORLD_ALIGNED,
            )
            cm.name = self.surfaces[i].name
            cm.m_baumgarte_parameters.Kp = self.kp
            cm.m_baumgarte_parameters.Kd = self.kd
            self.models.append(cm)
            self.datas.append(cm.createData())
        pin.initConstraintDynamics(model, self.data, self.models, self.datas)

    def reset(self, q: np.ndarray) -> None:
        """Set the weld targets to the sole placements at ``q``."""
        pin.framesForwardKinematics(self.model, self.data, q)
        for cm, i in zip(self.models, self.active, strict=True):
            cm.joint2_placement = self.data.oMf[self.surfaces[i].frame_id].copy()
        self.wrenches[:] = 0.0

    def targets(self) -> list[pin.SE3]:
        """Weld targets: world placements of the active soles at reset."""
        return [cm.joint2_placement.copy() for cm in self.models]

    def step(self, h: float, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """Return v⁺ = v + h a with a from ``constraintDynamics``, shape (nv,)."""
        a = pin.constraintDynamics(
            self.model, self.data, q, v, tau, self.models, self.datas, self.prox
        )
        for row, cd in zip(self.active, self.datas, strict=True):
            self.wrenches[row] = cd.contact_force.vector
        return v + h * a

    def make_kernel(self, module: ModuleType, **common: Any) -> Any:
        """A compiled ``ContactStepKernel`` doing :meth:`step` with the same welds and gains."""
        kernel = _new_kernel(module, self.model, "rigid", n_declared=len(self.wrenches), **common)
        for row, cm in zip(self.active, self.models, strict=True):
            kernel.add_weld(row, int(cm.joint1_id), cm.joint1_placement)
        kernel.finalize(self.kp, self.kd, pin.ADMMSolverSettings(), 0.0, 0.0)
        self.sync_kernel(kernel)
        return kernel

    def sync_kernel(self, kernel: Any) -> None:
        """Give ``kernel`` the current weld targets."""
        for k, cm in enumerate(self.models):
            kernel.set_weld_target(k, cm.joint2_placement)

    def sync_from_kernel(self, kernel: Any) -> None:
        """Copy the state carried between steps from ``kernel`` (nothing: welds are fixed)."""


class FrictionalContact:
    """Unilateral Coulomb point contacts at the sole corners against the plane z = 0.

    Every physics step, for the 4 corners of each active sole (all kept in the problem, so
    its size never changes and the solver is warm-started from the previous impulses):

    1. free velocity v_f = v + h M⁻¹(τ − h(q, v)) (CRBA + sparse Cholesky of M, no inverse);
    2. one ``PointContactConstraintModel`` per corner between a world anchor (joint 1 =
       universe, placed at the corner's current world position, axes = world, so the
       normal is +z_world) and the foot joint (joint 2). Its Jacobian row block is the corner's
       linear velocity in world axes;
    3. Delassus operator G = J M⁻¹ Jᵀ from Pinocchio's ``ConstraintCholeskyDecomposition``
       (``getDelassusOperatorCholeskyExpression``), never formed by inverting M (the compiled
       kernel forms the same G densely, (U⁻¹Jᵀ)ᵀ D⁻¹ (U⁻¹Jᵀ) from the M = U D Uᵀ factors of
       step 1, and builds J from the foot joints' WORLD Jacobians: equal to round-off);
    4. g = J v_f, plus a gap term on the normal rows: φ/h for a corner at height φ > 0 above
       the ground (so that it may approach up to the plane in this step but not cross it) and
       β φ/h with β = 0.2 for a penetration φ < 0 (soft position correction);
    5. ``ADMMConstraintSolver`` solves the NCP: impulses λᵢ in the Coulomb cone
       ‖λ_t‖ ≤ μ λ_n, σ = G λ + g in the dual cone (De Saxcé correction, ``solve_ncp``),
       complementary; warm-started from the previous step's impulses and ADMM penalty ρ;
    6. v⁺ = v_f + M⁻¹ Jᵀ λ. The contact force of corner i is λᵢ / h [N], in world axes.

    A corner whose gap term makes σ_n > 0 without impulse simply gets λᵢ = 0: contacts are
    made and broken as corners touch and leave the plane. Only the soles collide.

    Args:
        model: Model used for the dynamics.
        surfaces: All declared contacts (rows of :attr:`wrenches`).
        active: Indices of the contacts that can touch the ground.
        tolerance: Absolute and relative feasibility/complementarity tolerance of ADMM.
        max_iterations: ADMM iteration cap.
    """

    name = "frictional"
    penetration_correction = 0.2
    regularization = 1e-10

    def __init__(
        self,
        model: pin.Model,
        surfaces: Sequence[ContactSurface],
        active: Sequence[int],
        tolerance: float = 1e-7,
        max_iterations: int = 500,
    ) -> None:
        self.model = model
        self.data = model.createData()
        self.surfaces = list(surfaces)
        self.active = list(active)
        self.wrenches = np.zeros((len(surfaces), 6))
        self.iterations = 0
        self.converged = True
        self.models = pin.StdVec_ConstraintModel()
        self.joints: list[int] = []
        self.local_corners: list[np.ndarray] = []  # (4, 3) in the parent joint frame
        self._lever_maps: list[np.ndarray] = []  # (3, 12): Σ r_i × f_i in the joint frame
        for i in self.active:
            s = self.surfaces[i]
            frame = model.frames[s.frame_id]
            jMf = frame.placement
            corners = (jMf.rotation @ s.corners().T).T + jMf.translation
            self.joints.append(int(frame.parentJoint))
            self.local_corners.append(corners)
            self._lever_maps.append(np.hstack([pin.skew(p - jMf.translation) for p in corners]))
            for p in corners:
                pc = pin.PointContactConstraintModel(
                    model, 0, pin.SE3.Identity(), frame.parentJoint, pin.SE3(np.eye(3), p)
                )
                pc.setFriction(float(s.friction))
                self.models.append(pin.ConstraintModel(pc))
        self.datas = pin.StdVec_ConstraintData()
        for cm in self.models:
            self.datas.append(cm.createData())
        self._anchors = [cm.extract() for cm in self.models]
        self.n = 3 * len(self.models)
        self.world_corners = np.zeros((len(self.models), 3))
        self.chol = pin.ConstraintCholeskyDecomposition(model, self.data, self.models, self.datas)
        self.delassus = self.chol.getDelassusOperatorCholeskyExpression()
        self.solver = pin.ADMMConstraintSolver(self.n)
        self.settings = pin.ADMMSolverSettings()
        self.settings.absolute_feasibility_tol = tolerance
        self.settings.relative_feasibility_tol = tolerance
        self.settings.absolute_complementarity_tol = tolerance
        self.settings.relative_complementarity_tol = tolerance
        self.settings.max_iterations = int(max_iterations)
        self.settings.solve_ncp = True
        # start each solve from the previous step's ADMM penalty rho (the problem changes little
        # between steps): about half the iterations, and no Lanczos estimate of the largest
        # eigenvalue of G for the initial rho
        self.settings.warmstart_rho_with_previous_result = True
        self.result = pin.ADMMSolverResult()
        self.impulses = np.zeros(self.n)
        self._normal = np.arange(2, self.n, 3)

    def reset(self, q: np.ndarray) -> None:
        """Clear the warm start and the reported wrenches."""
        self.impulses[:] = 0.0
        self.result = pin.ADMMSolverResult()
        self.wrenches[:] = 0.0
        self.converged = True

    def step(self, h: float, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """Solve the contact NCP over one step and return v⁺, shape (nv,)."""
        model, data = self.model, self.data
        pin.crba(model, data, q, pin.Convention.WORLD)
        pin.cholesky.decompose(model, data)
        nle = pin.nonLinearEffects(model, data, q, v)
        v_free = v + h * pin.cholesky.solve(model, data, tau - nle)
        if self.n == 0:
            return v_free
        rotations = []
        for k, (joint, corners) in enumerate(zip(self.joints, self.local_corners, strict=True)):
            oMi = data.oMi[joint]
            rot = oMi.rotation
            rotations.append(rot)
            self.world_corners[4 * k : 4 * k + 4] = corners @ rot.T + oMi.translation
        for anchor, p, cm, cd in zip(
            self._anchors, self.world_corners, self.models, self.datas, strict=True
        ):
            anchor.joint1_placement.translation = p
            cm.calc(model, data, cd)
        self.chol.compute(model, data, self.models, self.datas, self.regularization)
        jac = pin.getConstraintsJacobian(model, data, self.models, self.datas)
        g = jac @ v_free
        gap = self.world_corners[:, 2]
        g[self._normal] += np.where(gap > 0.0, gap, self.penetration_correction * gap) / h
        self.result.setConstraintImpulseGuess(self.impulses)
        self.converged = bool(
            self.solver.solve(
                self.delassus, g, self.models, self.datas, self.settings, self.result
            )
        )
        self.iterations = int(self.result.iterations)
        self.impulses[:] = self.result.retrieveConstraintImpulses()
        forces = (self.impulses / h).reshape(-1, 3)
        for k, (row, rot, lever_map) in enumerate(
            zip(self.active, rotations, self._lever_maps, strict=True)
        ):
            f = forces[4 * k : 4 * k + 4]
            self.wrenches[row, :3] = f.sum(axis=0)
            # Σ (R r_i) × f_i = R Σ r_i × (Rᵀ f_i), r_i = corner − sole origin (joint frame)
            self.wrenches[row, 3:] = rot @ (lever_map @ (f @ rot).reshape(-1))
        return v_free + pin.cholesky.solve(model, data, jac.T @ self.impulses)

    def make_kernel(self, module: ModuleType, **common: Any) -> Any:
        """A compiled ``ContactStepKernel`` doing :meth:`step` with the same corners and friction.

        The ADMM settings are copied from :attr:`settings` now: later edits are not seen.
        """
        kernel = _new_kernel(
            module, self.model, "frictional", n_declared=len(self.wrenches), **common
        )
        for k, row in enumerate(self.active):
            s = self.surfaces[row]
            origin = self.model.frames[s.frame_id].placement.translation
            kernel.add_sole(
                row, self.joints[k], self.local_corners[k], np.array(origin), float(s.friction)
            )
        kernel.finalize(0.0, 0.0, self.settings, self.regularization, self.penetration_correction)
        return kernel

    def sync_kernel(self, kernel: Any) -> None:
        """Give ``kernel`` the warm start (impulses and ADMM result, rho, of the last step)."""
        kernel.impulses = self.impulses
        kernel.result = self.result

    def sync_from_kernel(self, kernel: Any) -> None:
        """Take the warm start (impulses and ADMM result of the last step) from ``kernel``."""
        self.impulses[:] = kernel.impulses
        self.result = kernel.result
