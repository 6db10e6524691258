"""The fixed-step simulator: contacts, passive elastic joints, sensors and actuators.

Every control period dt the actuator vector u (na,) is sampled once (zero-order hold), clipped
to the torque limits, and the physics advances ``substeps`` steps of h = dt / substeps with
semi-implicit (symplectic) Euler on the configuration manifold::

    v_{n+1} = v_n + h a(q_n, v_n),        q_{n+1} = pin.integrate(q_n, h v_{n+1})

where a solves the contact model's dynamics (see :mod:`wbc.simulation.contact_models`) under
the generalized force τ = Sᵀ u + τ_elastic + τ_push.

Elastic joints (τ = −k (q − q_rest) − d q̇) are integrated implicitly in stiffness and
damping: the dynamics use a copy of the model whose armature has h·d + h²·k added on the
elastic velocity indices, while the spring-damper force is applied at the current state. For
an undamped joint this is symplectic Euler on a system whose inertia is M + h² K, stable for
any stiffness (h² λ_max((M + h²K)⁻¹ K) < 1 < 4), with a frequency error
ω_h = ω / √(1 + h²ω²) = ω (1 − O(h²ω²)) and no artificial damping.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, overload

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from .. import kernels
from ..exceptions import (
    ChoiceError,
    InvalidParameter,
    PathNotFound,
    SimulationDiverged,
    _has_bool,
    require_finite,
    require_positive,
    require_seed,
)
from ..model.robot import Robot
from .actuation import Actuator, ActuatorModel
from .contact_models import (
    CONTACT_MODELS,
    FrictionalContact,
    NoContact,
    RigidContact,
)
from .disturbances import Push, make_push, push_generalized_force
from .measurement import Measured, MeasurementModel, Sensors
from .sensors import SENSOR_PATTERNS, SensorSet, actuator_paths

#: Physics engines: "wbc" (the embedded one, default) or "mujoco" (extra ``wbc[mujoco]``).
ENGINES = ("wbc", "mujoco")


class Simulator:
    """Fixed-step rigid-body simulator of a :class:`~wbc.model.robot.Robot`.

    Args:
        robot: The robot (treated as read-only; the simulator works on a copy of its model).
        dt: Control period [s]: the actuator input is held constant over it.
        substeps: Number of physics steps per control period (h = dt / substeps).
        contact_model: "none" (free motion), "rigid" (soles welded to their placement at
            reset) or "frictional" (unilateral Coulomb contacts at the sole corners).
        q0: Initial configuration, shape (nq,); default ``robot.q0``.
        v0: Initial velocity, shape (nv,); default zero.
        contacts: Names of the active contacts, default all declared contacts, e.g.
            ``("l_sole",)`` with ``q0=robot.q0_left_foot``. Ignored for "none".
        gravity: Gravity vector [m/s²], shape (3,), world frame; default the model's. Tilt it
            to simulate a slope.
        max_velocity: Any |v_i| above this [rad/s or m/s] counts as a blow-up.
        clip_torques: Clip the commanded torques to the URDF limits (off for idealized
            studies, e.g. the paper's one-foot setting whose ankle torques exceed them).
        backend: "python" steps with the Python contact models (the reference); "kernel"
            runs each control period in the compiled ``ContactStepKernel`` of the
            ``_wbc_kernels`` extension (same physics and order of operations, results equal
            to round-off and ADMM tolerance); "auto" (default) uses the kernel when it is
            importable. Periods during which a push is active always run in Python.
            :attr:`backend` says which one is in use. Ignored with ``engine="mujoco"``.
        actuator: Torque-loop lag, gain errors and joint friction
            (:mod:`wbc.simulation.actuation`), applied in :meth:`actuate` above the engine;
            None (default): ideal torque sources.
        measurement: Sensor noise, quantization, biases and delay
            (:mod:`wbc.simulation.measurement`), applied by :meth:`measure`; None
            (default): :meth:`measure` returns the true state.
        engine: "wbc" (default): the embedded physics above; "mujoco": MuJoCo steps each
            control period (:mod:`wbc.simulation.mujoco_engine`: the model built from the
            robot's URDF by MuJoCo's importer, its soft contacts for "frictional", "none"
            for free motion; "rigid" is not offered). Sensors, actuators, clipping and
            pushes behave the same; the state stays in Pinocchio's conventions.
        engine_options: Options of the engine: for "mujoco" a
            :class:`~wbc.simulation.mujoco_model.MujocoOptions` or a dict of its fields
            (contact solref/solimp, friction, cone, integrator, solver, noslip); None: defaults.

    Raises:
        InvalidParameter: robot not a Robot; dt, substeps or max_velocity not positive numbers
            (a bool is not a number), gravity not (3,) finite.
        ChoiceError: Unknown contact model, backend or engine.
        MissingDependency: engine="mujoco" without ``mujoco`` installed.
        ConfigError: backend="kernel" but the compiled kernels are not available.
        ContactNotFound: An unknown contact name.
        InvalidState: q0 or v0 of the wrong size or non-finite.
    """

    #: Half-widths of the uniform random perturbation applied by ``reset(seed=...)`` to the
    #: 1-DoF joint positions [rad] and velocities [rad/s] (the base is not perturbed).
    perturbation = (0.01, 0.01)

    def __init__(
        self,
        robot: Robot,
        dt: float = 1e-3,
        substeps: int = 1,
        contact_model: str = "frictional",
        q0: ArrayLike | None = None,
        v0: ArrayLike | None = None,
        contacts: Sequence[str] | None = None,
        gravity: ArrayLike | None = None,
        max_velocity: float = 1e3,
        clip_torques: bool = True,
        backend: str = "auto",
        actuator: ActuatorModel | None = None,
        measurement: MeasurementModel | None = None,
        engine: str = "wbc",
        engine_options: Any = None,
    ) -> None:
        if not isinstance(robot, Robot):
            raise InvalidParameter("robot", robot, "must be a wbc Robot (see wbc.load_robot)")
        self.robot = robot
        self.dt = require_positive("dt", dt)
        if isinstance(substeps, bool) or not isinstance(substeps, (int, np.integer)):
            raise InvalidParameter("substeps", substeps, "must be a positive integer")
        if substeps < 1:
            raise InvalidParameter("substeps", substeps, "must be a positive integer")
        self.substeps = int(substeps)
        self.h = self.dt / self.substeps
        self.max_velocity = require_positive("max_velocity", max_velocity)
        if not isinstance(contact_model, str) or contact_model not in CONTACT_MODELS:
            raise ChoiceError("contact_model", str(contact_model), CONTACT_MODELS)
        if not isinstance(backend, str) or backend not in kernels.BACKENDS:
            raise ChoiceError("backend", str(backend), kernels.BACKENDS)
        if not isinstance(engine, str) or engine not in ENGINES:
            raise ChoiceError("engine", str(engine), ENGINES)
        self.contact_model = contact_model
        self.engine = engine

        declared = list(robot.contacts.values())
        self.contact_names: tuple[str, ...] = tuple(c.name for c in declared)
        robot.contact_list(self.contact_names if contacts is None else contacts)  # checks names
        names = self.contact_names if contacts is None else tuple(contacts)
        self.active_contacts: tuple[str, ...] = () if contact_model == "none" else names
        active = [self.contact_names.index(n) for n in self.active_contacts]

        # Dynamics model: implicit springs as armature, optional gravity override.
        model = pin.Model(robot.model)
        if len(robot.elastic_joints):
            armature = np.array(model.armature)
            armature[robot.elastic_v] += self.h * robot.damping + self.h**2 * robot.stiffness
            model.armature = armature
        if gravity is not None:
            require_finite("gravity", gravity)
            g = np.asarray(gravity, dtype=float).reshape(-1)
            if g.shape != (3,):
                raise InvalidParameter("gravity", gravity, "must be a finite vector of shape (3,)")
            model.gravity = pin.Motion(g, np.zeros(3))
        self.model = model
        self.data = model.createData()
        self.gravity = np.array(model.gravity.linear)

        self._contact: NoContact | RigidContact | FrictionalContact
        if contact_model == "none" or engine != "wbc":  # MuJoCo computes its own contacts
            self._contact = NoContact(model, len(declared))
        elif contact_model == "rigid":
            self._contact = RigidContact(model, declared, active, self.h)
        else:
            self._contact = FrictionalContact(model, declared, active)

        limits = np.asarray(robot.torque_limits, dtype=float).copy()
        limits[~np.isfinite(limits) | (limits <= 0)] = np.inf
        if not clip_torques:
            limits[:] = np.inf
        self.torque_limits = limits
        self._actuated_v = np.asarray(robot.actuated_v, dtype=int)
        self._actuator_paths = actuator_paths(robot.name, robot.actuated_joints)
        self._actuator_index = {p: i for i, p in enumerate(self._actuator_paths)}
        self._v_joint = self._velocity_owners()

        self.q_init, self.v_init = robot.check_state(robot.q0 if q0 is None else q0, v0)
        self.pushes: list[Push] = []
        self.sensors = SensorSet(self)
        self._tau = np.zeros(model.nv)
        self._engine: Any = None
        if engine == "mujoco":
            from .mujoco_engine import MujocoEngine  # imports mujoco (optional) only here

            self._engine = MujocoEngine(
                robot,
                h=self.h,
                substeps=self.substeps,
                contact_model=contact_model,
                contact_names=self.contact_names,
                active_contacts=self.active_contacts,
                gravity=self.gravity,
                torque_limits=self.torque_limits,
                options=engine_options,
            )
        elif engine_options is not None:
            raise InvalidParameter("engine_options", engine_options, "only for engine='mujoco'")
        self._kernel: Any = None if self._engine is not None else self._make_kernel(backend)
        #: "kernel", "python" or "mujoco": which implementation steps the physics.
        self.backend = (
            engine if engine != "wbc" else "python" if self._kernel is None else "kernel"
        )
        self._q_out = np.zeros(model.nq)
        self._v_out = np.zeros(model.nv)
        self._wrench_flat = self._contact.wrenches.reshape(-1)
        self._kernel_synced = False
        #: The actuator model's state (None: ideal torque sources).
        self.actuation = (
            None if actuator is None or actuator.ideal else Actuator(actuator, robot.na, self.dt)
        )
        #: The measurement model's state (None: perfect sensors).
        self.measurement = (
            None
            if measurement is None or measurement.ideal
            else Sensors(measurement, robot, len(declared))
        )
        self._measured: Measured | None = None
        self._measured_step = -1
        self._minv_data = model.createData()
        self.reset()

    def _make_kernel(self, backend: str) -> Any:
        module = kernels.resolve(backend, True, "Simulator")
        if module is None:
            return None
        robot = self.robot
        elastic = None
        if len(robot.elastic_joints):
            elastic = (
                robot.elastic_q,
                robot.elastic_v,
                robot.stiffness,
                robot.damping,
                robot.rest,
            )
        return self._contact.make_kernel(
            module,
            h=self.h,
            substeps=self.substeps,
            max_velocity=self.max_velocity,
            actuated_v=self._actuated_v,
            elastic=elastic,
        )

    # ------------------------------------------------------------------ state
    def reset(self, seed: int | None = None) -> None:
        """Go back to the initial state at t = 0.

        Args:
            seed: If given, perturb the 1-DoF joint positions and velocities by uniform noise
                of half-width :attr:`perturbation` (0.01 rad, 0.01 rad/s), reproducibly.
                The rigid welds are re-targeted to the perturbed sole placements.

        Raises:
            InvalidParameter: ``seed`` is not None or an integer >= 0.
        """
        seed = require_seed("seed", seed)
        q, v = self.q_init.copy(), self.v_init.copy()
        if seed is not None:
            rng = np.random.default_rng(seed)
            model = self.robot.model
            first = 2 if self.robot.floating_base else 1
            iq = [model.joints[j].idx_q for j in range(first, model.njoints)]
            iv = [model.joints[j].idx_v for j in range(first, model.njoints)]
            q[iq] += rng.uniform(-self.perturbation[0], self.perturbation[0], len(iq))
            v[iv] += rng.uniform(-self.perturbation[1], self.perturbation[1], len(iv))
        self._q, self._v = q, v
        self._steps = 0
        self._u = np.zeros(self.robot.na)
        self.clipped = np.zeros(self.robot.na, dtype=bool)
        self.clip_count = 0
        #: Contact-solver iterations of the last period (ADMM, frictional model; summed
        #: over the substeps).
        self.iterations = 0
        #: False when the frictional model's ADMM did not meet its tolerances within its
        #: iteration cap in the last period (the wrenches are then approximate).
        #: Python backend: every substep's solve converged; compiled backend: the last
        #: substep's (the kernel keeps only that flag). Always True for "rigid" and "none".
        self.contact_converged = True
        self._contact.reset(q)
        self._wrenches = self._contact.wrenches
        if self.actuation is not None:
            self.actuation.reset()
        if self.measurement is not None:
            self.measurement.reset()
        self._measured = None
        if self._engine is not None:
            self._engine.reset()
        if self._kernel is not None:
            self._kernel.reset()
            self._contact.sync_kernel(self._kernel)
            self._kernel_synced = True

    def set_state(self, q: ArrayLike, v: ArrayLike | None = None) -> None:
        """Overwrite the state (time, weld targets and pushes are kept).

        Raises:
            InvalidState: Wrong size or non-finite.
        """
        q, v = self.robot.check_state(q, v)
        # own copies: the kernel path writes the next state into the previous state's buffers
        self._q, self._v = q.copy(), v.copy()
        self._measured = None  # this period's measurement is of the old state

    @property
    def q(self) -> np.ndarray:
        """Configuration, shape (nq,) (a copy)."""
        return self._q.copy()

    @property
    def v(self) -> np.ndarray:
        """Generalized velocity, shape (nv,) (a copy; base part in the LOCAL frame)."""
        return self._v.copy()

    @property
    def time(self) -> float:
        """Simulated time [s] (step count × dt, so it does not accumulate round-off)."""
        return self._steps * self.dt

    @property
    def steps(self) -> int:
        """Number of control periods simulated since reset."""
        return self._steps

    @property
    def na(self) -> int:
        """Actuator vector size."""
        return self.robot.na

    @property
    def applied_torque(self) -> np.ndarray:
        """Actuator torques applied over the last period (after clipping), shape (na,) [N·m]."""
        return self._u.copy()

    @property
    def contact_wrenches_array(self) -> np.ndarray:
        """Contact wrenches of the last period, shape (n_declared, 6), LOCAL_WORLD_ALIGNED.

        Rows follow :attr:`contact_names`; each is [force; torque] [N, N·m] at the contact
        frame origin, averaged over the substeps; zero rows for inactive contacts.
        """
        return self._wrenches

    @property
    def contact_wrenches(self) -> dict[str, np.ndarray]:
        """Contact wrench by name, each shape (6,) (see :attr:`contact_wrenches_array`)."""
        w = self.contact_wrenches_array
        return {name: w[i].copy() for i, name in enumerate(self.contact_names)}

    def weld_targets(self) -> dict[str, pin.SE3]:
        """World placements the rigid model welds the active soles to (rigid model only)."""
        if not isinstance(self._contact, RigidContact):
            return {}
        return dict(zip(self.active_contacts, self._contact.targets(), strict=True))

    def joint_torques(self) -> np.ndarray:
        """Torque acting on each velocity index from motors and springs, shape (nv,) [N·m].

        Actuated joints: the clipped motor torque of the last period. Elastic joints: the
        spring-damper torque −k (q − q_rest) − d q̇ at the current state.
        """
        tau = self.robot.elastic_torque(self._q, self._v)
        tau[self._actuated_v] = self._u
        return tau

    # ------------------------------------------------------------------ paths
    def sensor(self, path: str) -> int:
        """Register a sensor path and return its index in :meth:`sense`'s vector.

        Registering the same path twice returns the same index. See
        :mod:`wbc.simulation.sensors` for the path grammar.

        Raises:
            PathNotFound: Unknown path, with the valid choices.
        """
        return self.sensors.register(path)

    def actuator(self, path: str) -> int:
        """Index of the actuator ``<robot>.<joint>.torque`` in the actuator vector (na,).

        Raises:
            PathNotFound: Not an actuated joint's torque path (the valid ones are listed).
        """
        try:
            return self._actuator_index[path]
        except (KeyError, TypeError):
            raise PathNotFound(str(path), self._actuator_paths) from None

    @property
    def sensor_paths(self) -> list[str]:
        """Registered sensor paths in sensor-vector order."""
        return self.sensors.paths

    @property
    def actuator_paths(self) -> list[str]:
        """Actuator paths in actuator-vector order."""
        return list(self._actuator_paths)

    @staticmethod
    def sensor_patterns() -> tuple[str, ...]:
        """The sensor path patterns."""
        return SENSOR_PATTERNS

    def sense(self) -> np.ndarray:
        """Values of the registered sensors at the current state, in registration order.

        With a measurement model, what the sensors report (:meth:`measure`: noise,
        quantization, biases, delay); joint torques stay the applied ones.
        """
        if self.measurement is None:
            return self.sensors.read()
        return self.sensors.read(measured=self.measure())

    def measure(self) -> Measured:
        """What the robot's sensors report this control period (a copy).

        Without a measurement model, the true state and wrenches. With one, the noisy,
        quantized, biased sample taken ``delay_ticks`` periods ago. Repeated calls within one
        period return the same sample (the delay line advances once per period).
        """
        if self._measured is not None and self._measured_step == self._steps:
            m = self._measured
        elif self.measurement is None:
            m = Measured(self.q, self.v, self._wrenches.copy(), self.time)
        else:
            sample = self.measurement.sample(self._q, self._v, self._wrenches, self.time)
            m = self.measurement.push(sample)
        self._measured, self._measured_step = m, self._steps
        return Measured(m.q.copy(), m.v.copy(), m.wrenches.copy(), m.time)

    def read(self, path: str) -> float:
        """Value of one sensor path at the current state (without registering it)."""
        return float(self.sensors.read([self.sensors.parse(path)])[0])

    # ------------------------------------------------------------------ disturbances
    def add_push(
        self,
        frame: str,
        force: ArrayLike,
        torque: ArrayLike | None = None,
        start: float = 0.0,
        duration: float = 0.1,
    ) -> Push:
        """Apply an external wrench on ``frame`` over [start, start + duration).

        Args:
            frame: Frame name.
            force: Force [N], shape (3,), world axes, at the frame origin.
            torque: Torque [N·m], shape (3,), world axes; default zero.
            start: Start time [s].
            duration: Duration [s].

        Raises:
            FrameNotFound: Unknown frame.
            InvalidParameter: Bad vector, start or duration.
        """
        push = make_push(frame, self.robot.frame_id(frame), force, torque, start, duration)
        self.pushes.append(push)
        return push

    def clear_pushes(self) -> None:
        """Remove every push."""
        self.pushes.clear()

    # ------------------------------------------------------------------ stepping
    @overload
    def actuate(self) -> np.ndarray: ...

    @overload
    def actuate(self, u: ArrayLike) -> None: ...

    def actuate(self, u: ArrayLike | None = None) -> np.ndarray | None:
        """Without argument, a zero actuator vector (na,); with ``u``, apply it for one dt.

        ``u`` [N·m], shape (na,) in :attr:`actuator_paths` order, is clipped to the torque
        limits (:attr:`clipped` says which entries were clipped this period,
        :attr:`clip_count` counts the periods with clipping since reset) and held while the
        physics advances ``substeps`` steps.

        Raises:
            InvalidParameter: ``u`` of the wrong length or non-finite.
            SimulationDiverged: The state became non-finite or |v| exceeded max_velocity;
                the simulator keeps the last good state.
        """
        if u is None:
            return np.zeros(self.robot.na)
        if isinstance(u, str | bytes) or _has_bool(u):
            raise InvalidParameter("u", u, "must be an array of numbers [N·m]")
        try:
            cmd = np.asarray(u, dtype=float).reshape(-1)
        except (TypeError, ValueError, OverflowError) as err:
            raise InvalidParameter("u", u, "must be an array of numbers [N·m]") from err
        if cmd.shape != (self.robot.na,):
            raise InvalidParameter("u", u, f"must have shape ({self.robot.na},)")
        if not np.isfinite(cmd).all():
            raise InvalidParameter("u", u, "must be finite (no NaN or inf)")
        lim = self.torque_limits
        actuator = self.actuation
        if actuator is not None:
            cmd = actuator.motor_torque(cmd)
        applied = np.minimum(np.maximum(cmd, -lim), lim)  # = np.clip, without its overhead
        self.clipped = applied != cmd
        if np.count_nonzero(self.clipped):
            self.clip_count += 1
        self._u = applied
        if actuator is not None and actuator.model.has_friction:
            pin.computeMinverse(self.model, self._minv_data, self._q)
            mobility = np.diag(self._minv_data.Minv)[self._actuated_v]
            v_joint = self._v[self._actuated_v]
            applied = applied + actuator.friction_torque(v_joint, applied, mobility)
        self._advance(applied)
        return None

    def step(self, u: ArrayLike) -> None:
        """Alias of :meth:`actuate` with an input: apply ``u`` for one dt."""
        self.actuate(u)

    def _advance(self, u: np.ndarray) -> None:
        if self._engine is not None:
            q, v, self._wrenches, self.iterations = self._engine.advance(
                self._q, self._v, u, self.pushes, self.time
            )
            self._check(q, v, self.dt)
            self._q, self._v = q, v
            self._steps += 1
            return
        if self._kernel is not None:
            if not self.pushes or not self._push_active():
                self._advance_kernel(u)
                return
            if self._kernel_synced:
                self._contact.sync_from_kernel(self._kernel)
                self._kernel_synced = False
        self._advance_python(u)

    def _push_active(self) -> bool:
        t0, h = self.time, self.h
        return any(p.active(t0 + sub * h) for p in self.pushes for sub in range(self.substeps))

    def _advance_kernel(self, u: np.ndarray) -> None:
        kernel = self._kernel
        if not self._kernel_synced:
            self._contact.sync_kernel(kernel)
            self._kernel_synced = True
        if self.substeps == 1:
            wrenches = self._contact.wrenches
            failed = kernel.advance(
                self._q, self._v, u, self._q_out, self._v_out, self._wrench_flat
            )
        else:
            wrenches = np.empty_like(self._contact.wrenches)
            failed = kernel.advance(
                self._q, self._v, u, self._q_out, self._v_out, wrenches.reshape(-1)
            )
        if failed >= 0:
            self._check(self._q_out, self._v_out, (failed + 1) * self.h)
        self._q, self._q_out = self._q_out, self._q
        self._v, self._v_out = self._v_out, self._v
        self._wrenches = wrenches
        self._steps += 1
        self.iterations = kernel.iterations
        # the kernel keeps the flag of its last contact solve only (the last substep)
        self.contact_converged = bool(kernel.converged)

    def _advance_python(self, u: np.ndarray) -> None:
        robot, model, h = self.robot, self.model, self.h
        q, v = self._q, self._v
        tau = self._tau
        contact = self._contact
        wrench_sum = None if self.substeps == 1 else np.zeros_like(contact.wrenches)
        iterations = 0
        converged = True
        elastic = len(robot.elastic_joints) > 0
        for sub in range(self.substeps):
            tau[:] = 0.0
            tau[self._actuated_v] = u
            if elastic:
                tau[robot.elastic_v] = -robot.stiffness * (q[robot.elastic_q] - robot.rest) - (
                    robot.damping * v[robot.elastic_v]
                )
            if self.pushes:
                t = self.time + sub * h
                extra = push_generalized_force(model, self.data, q, self.pushes, t)
                if extra is not None:
                    tau += extra
            v_next = contact.step(h, q, v, tau)
            q_next = pin.integrate(model, q, h * v_next)
            self._check(q_next, v_next, (sub + 1) * h)
            q, v = q_next, v_next
            iterations += contact.iterations
            converged = converged and contact.converged
            if wrench_sum is not None:
                wrench_sum += contact.wrenches
        self._q, self._v = q, v
        self._steps += 1
        self.iterations = iterations
        self.contact_converged = converged
        if wrench_sum is not None:
            self._wrenches = wrench_sum / self.substeps

    def _check(self, q: np.ndarray, v: np.ndarray, elapsed: float) -> None:
        vmax = self.max_velocity
        if np.isfinite(q).all() and float(np.abs(v).max(initial=0.0)) <= vmax:
            return
        t = self.time + elapsed
        bad_v = np.flatnonzero(~np.isfinite(v) | (np.abs(v) > vmax))
        if bad_v.size:
            i = int(bad_v[0])
            raise SimulationDiverged(t, self._v_joint[i], f"v[{i}]={v[i]:.3g}, limit {vmax:g}")
        bad_q = int(np.flatnonzero(~np.isfinite(q))[0])
        joint = self._q_joint(bad_q)
        raise SimulationDiverged(t, joint, f"q[{bad_q}] is not finite")

    def _velocity_owners(self) -> list[str]:
        model = self.robot.model
        owners = [""] * model.nv
        for jid in range(1, model.njoints):
            j = model.joints[jid]
            for k in range(j.idx_v, j.idx_v + j.nv):
                owners[k] = model.names[jid]
        return owners

    def _q_joint(self, iq: int) -> str:
        model = self.robot.model
        for jid in range(1, model.njoints):
            j = model.joints[jid]
            if j.idx_q <= iq < j.idx_q + j.nq:
                return str(model.names[jid])
        return "?"

    def __repr__(self) -> str:
        return (
            f"Simulator(robot={self.robot.name!r}, dt={self.dt:g}, substeps={self.substeps}, "
            f"contact_model={self.contact_model!r}, contacts={list(self.active_contacts)}, "
            + (f"engine={self.engine!r}, " if self.engine != "wbc" else "")
            + f"t={self.time:.4f})"
        )
