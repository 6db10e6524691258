"""YOGA++: stand on one foot, lift the other, hold yoga postures, put it back; either foot.

The sequence, after robotology's 13-state YOGA++ machine (two feet balancing, CoM transition,
one-foot balancing, yoga, preparing for switching, looking for contact, back to the initial
position; then the same on the other foot), built with :mod:`wbc.behaviors.state_machine`.
For a stance foot S and a swing foot W (``side="left"``: S the first declared contact):

==========================  ===============================================  ===================
state                       entry action                                     leaves when
==========================  ===============================================  ===================
``two_feet``                (none)                                           after ``settle``
``com_to_S``                CoM by minimum jerk over S's sole centre         after
                                                                             ``com_duration``,
                                                                             horizontal CoM
                                                                             error < 1 cm
``unload_W``                W's contact removed, force ramped to 0 over      after the ramp,
                            ``contact_transition``                           f_z(W) < 10 % m g
``lift_W``                  frame task on W, lifted by minimum jerk by       after
                            ``lift_height``                                  ``lift_duration``,
                                                                             W 5 cm up at least
``balance_S``               the swing leg's nominal posture moved to the      after ``settle``
                            lifted one (q^d's), over ``settle``
``yoga_S_<i>_<name>``       posture i by minimum jerk (``set_posture``); the  after its duration
                            swing task's target carried to where posture i    + hold
                            puts the foot (forward kinematics of q^d)
``prepare_W``               back to q^d and the foot placement of the lift    its duration, and
                                                                             swing-leg joint
                                                                             error < 5°
``touchdown_W``             swing target: minimum jerk to 1 cm above its      f_z(W) > 50 N
                            starting place, then down at 1 cm/s              (measured)
``load_W``                  the target stops (``SPEED_RAMP``), then W's       after both
                            contact is added (ramped up)
``com_to_middle_S``         task off; CoM and posture back to the start      after
                                                                             ``com_duration``,
                                                                             CoM error < 1 cm
``done``                    (final)
==========================  ===============================================  ===================

The swing foot keeps its frame task from the lift to the landing: the kinematic stack holds a
released foot that no task covers where it is, so the swing leg moves by its frame task, whose
target follows each posture (the posture's joints also go to the nominal posture, for the
torso, the arms and the redundancy).

``side="both"`` runs the left sequence then the right one (the postures mirrored with
:func:`wbc.model.mirror.mirror_posture`). Transitions read the simulator's sensors only
(:meth:`wbc.Simulator.sense`: F/T wrenches of the soles, CoM, joint angles, frame
positions), never the script's clock except for the timed states; touchdown is the measured
normal force. The controller is driven through the run-time task and contact API
(``add_task``, ``remove_task``, ``add_contact``, ``remove_contact``, ``com_reference``,
``set_posture``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from functools import partial
from typing import Any

import numpy as np
import pinocchio as pin

from ..exceptions import ChoiceError, ConfigError, InvalidParameter, JointNotFound
from ..model.mirror import mirror_posture
from ..model.registry import YogaSpec, robot_spec
from ..model.robot import Robot
from ..references import MinimumJerk, MinimumJerkPlacement
from .state_machine import State, StateMachine, Transition, above, after, below

SIDES = ("left", "right", "both")
#: Horizontal CoM error below which a CoM transition is complete [m] (robotology: 1 cm).
COM_TOLERANCE = 0.01
#: Leaving foot's f_z below this fraction of the weight ends the unloading.
UNLOAD_FRACTION = 0.1
#: The swing foot is lifted at least this much [m] before the yoga starts.
MIN_LIFT = 0.05
#: Swing-leg joint error below which the foot may be put down [rad] (robotology: 5°).
JOINT_TOLERANCE = math.radians(5.0)
#: Measured f_z of the swing foot that means touchdown [N] (robotology: 50 N).
TOUCHDOWN_FORCE = 50.0
#: The descent stops this high above the ground [m], then approaches at APPROACH_SPEED.
APPROACH_HEIGHT = 0.01
APPROACH_SPEED = 0.01
"""[m/s]"""
#: The approach speed is reached, and at touchdown left, at constant acceleration over this
#: time [s] (the foot's reference velocity stays continuous: a step of 1 cm/s in one tick is
#: a spike of 10 m/s² in q̈^d, hence in the angular momentum rate asked of the stance foot).
SPEED_RAMP = 0.05
#: After the target has stopped, the contact is added this much later [s]: the frame task's
#: reference (its critically damped filter, K_p = 100 1/s²) comes to rest too, so that the
#: foot's row added to the kinematic stack finds q^d's foot at rest (a moving one is stopped
#: in one tick: a spike in q̈^d).
ARRIVAL_SETTLE = 0.2
SWING_TASK = "swing"


@dataclass(frozen=True)
class SwingReference:
    """The swing foot's reference: a minimum-jerk placement, then (optionally) a descent.

    Attributes:
        motion: The minimum-jerk part.
        approach_speed: After ``motion`` ends, the target goes down at this speed [m/s]
            (0: it stays at ``motion.final``).
    """

    motion: MinimumJerkPlacement
    approach_speed: float = 0.0
    speed_ramp: float = SPEED_RAMP

    def sample(self, t: float) -> tuple[pin.SE3, np.ndarray, np.ndarray]:
        """(placement, velocity (6,), acceleration (6,)) at t [s], LOCAL_WORLD_ALIGNED.

        After ``motion``, the target goes down: at constant acceleration up to
        ``approach_speed`` over ``speed_ramp``, then at that speed.
        """
        if self.approach_speed <= 0 or t <= self.motion.end:
            return self.motion.sample(t)
        v, ramp, tau = self.approach_speed, self.speed_ramp, t - self.motion.end
        placement = self.motion.final.copy()
        velocity, acceleration = np.zeros(6), np.zeros(6)
        if tau < ramp:
            placement.translation[2] -= 0.5 * v * tau * tau / ramp
            velocity[2], acceleration[2] = -v * tau / ramp, -v / ramp
        else:
            placement.translation[2] -= v * (tau - 0.5 * ramp)
            velocity[2] = -v
        return placement, velocity, acceleration


@dataclass(frozen=True)
class StoppingReference:
    """A target that moves on from ``start`` at ``velocity`` and stops at constant deceleration.

    Attributes:
        start: Placement at ``t0``, world frame.
        velocity: Its linear velocity at ``t0``, LOCAL_WORLD_ALIGNED, shape (3,) [m/s].
        t0: Start time [s].
        duration: Time to rest [s] (> 0); the target then stays where it stopped.
    """

    start: pin.SE3
    velocity: np.ndarray
    t0: float
    duration: float

    def sample(self, t: float) -> tuple[pin.SE3, np.ndarray, np.ndarray]:
        """(placement, velocity (6,), acceleration (6,)) at t [s], LOCAL_WORLD_ALIGNED."""
        tau = min(max(t - self.t0, 0.0), self.duration)
        placement = self.start.copy()
        placement.translation = self.start.translation + self.velocity * (
            tau - 0.5 * tau * tau / self.duration
        )
        velocity, acceleration = np.zeros(6), np.zeros(6)
        if t - self.t0 < self.duration:
            velocity[:3] = self.velocity * (1.0 - tau / self.duration)
            acceleration[:3] = -self.velocity / self.duration
        return placement, velocity, acceleration


def yoga_postures(
    robot: Robot, spec: YogaSpec, stance: str, prefixes: tuple[str, ...] = ()
) -> list[tuple[str, dict[str, float], float, float]]:
    """The yoga postures for a stance, checked against the model: (name, joints, T, hold).

    Args:
        robot: The robot.
        spec: Its ``[yoga]`` table (declared for the stance on the first contact).
        stance: The stance contact; on the second contact the postures are mirrored.
        prefixes: (left, right) joint-name prefixes for the mirror image.

    Returns:
        Per posture: name, joint name → angle [rad], transition [s], hold [s].

    Raises:
        JointNotFound: A posture names a joint that is not actuated.
        InvalidParameter: An angle outside the joint's limits.
        ConfigError: The mirror image is needed but the robot declares no mirror_prefixes.
    """
    names = list(robot.contacts)
    mirrored = stance != names[0]
    if mirrored and not prefixes:
        raise ConfigError(
            f"{robot.name} declares no mirror_prefixes: its yoga is declared on {names[0]!r} "
            "only (use --side left)",
            robot.name,
        )
    model = robot.model
    out = []
    for posture in spec.postures:
        joints = {j: math.radians(a) for j, a in posture.joints_deg.items()}
        for joint in joints:
            if joint not in robot.actuated_joints:
                raise JointNotFound(joint, list(robot.actuated_joints))
        if mirrored:
            joints = mirror_posture(model, robot.q0, joints, prefixes)
        for joint, angle in joints.items():
            iq = model.joints[model.getJointId(joint)].idx_q
            low, high = model.lowerPositionLimit[iq], model.upperPositionLimit[iq]
            if not low <= angle <= high:
                raise InvalidParameter(
                    f"yoga posture {posture.name!r} {joint}",
                    math.degrees(angle),
                    f"outside the joint limits [{math.degrees(low):.1f}, "
                    f"{math.degrees(high):.1f}] deg",
                )
        out.append((posture.name, joints, posture.duration, posture.hold))
    return out


class YogaBehavior:
    """The YOGA++ state machine bound to a controller and a simulator; a ``wbc.run`` callback.

    Args:
        robot: The robot (the controller's model: joint names, frames, sole geometry).
        controller: A controller with the run-time task and contact API, started on two feet.
        sim: The simulator (its sensors are registered here).
        side: ``"left"`` (stand on the first contact), ``"right"`` or ``"both"``.
        spec: The yoga table (default: the robot's declared ``[yoga]``).
        mirror_prefixes: (left, right) joint-name prefixes for ``side="right"`` (default:
            the robot's declaration in the registry).
        postures: Run only the first ``postures`` postures (None: all).
        frame_task_factory: Builds the swing-foot task as ``factory(robot, frame, name)``
            (default :class:`wbc.tasks.FrameTask`).

    Attributes:
        machine: The :class:`StateMachine`.
        signals: The last signals (name → value) the machine saw.
        events: (time [s], "add" | "remove", contact, transition time [s]) of every contact
            change commanded.
        swing_error: Per tick while the swing task is active: (t, ‖p_W − p*_W‖ [m]).

    Raises:
        ChoiceError: Unknown side.
        ConfigError: The robot declares no ``[yoga]`` table, or fewer than two contacts.
    """

    def __init__(
        self,
        robot: Robot,
        controller: Any,
        sim: Any,
        side: str = "left",
        spec: YogaSpec | None = None,
        mirror_prefixes: tuple[str, ...] | None = None,
        postures: int | None = None,
        frame_task_factory: Any = None,
    ) -> None:
        if side not in SIDES:
            raise ChoiceError("side", str(side), SIDES)
        if spec is None or mirror_prefixes is None:
            declared = robot_spec(robot.name)
            spec = declared.yoga if spec is None else spec
            if mirror_prefixes is None:
                mirror_prefixes = declared.mirror_prefixes
        if spec is None:
            raise ConfigError(f"{robot.name} declares no [yoga] table", robot.name)
        names = list(robot.contacts)
        if len(names) < 2:
            raise ConfigError(f"yoga needs two declared feet; {robot.name} has {names}", "")
        if postures is not None and postures < 1:
            raise InvalidParameter("postures", postures, "must be >= 1 (or None: all)")
        self.robot, self.controller, self.sim, self.spec = robot, controller, sim, spec
        self.side = side
        prefixes = tuple(mirror_prefixes)
        self._make_task = frame_task_factory
        model, data = robot.model, robot.model.createData()
        q_start = np.array(controller.q_desired, dtype=float)
        # every joint's start (and below, lifted) value, within its limits: the standing
        # solver may leave a joint a hair outside (Talos' grippers, 3.5e-7 rad), which
        # set_posture refuses once the value differs from the nominal one
        low, high = model.lowerPositionLimit, model.upperPositionLimit
        self._clip = {
            j: (float(low[i]), float(high[i]))
            for j, i in zip(robot.actuated_joints, robot.actuated_q, strict=True)
        }
        self._home = {
            j: min(max(float(q_start[i]), self._clip[j][0]), self._clip[j][1])
            for j, i in zip(robot.actuated_joints, robot.actuated_q, strict=True)
        }
        pin.framesForwardKinematics(model, data, q_start)
        self._feet0 = {c: data.oMf[robot.contact(c).frame_id].copy() for c in names[:2]}
        self._com_home = pin.centerOfMass(model, data, q_start).copy()
        self._com_target = self._com_home.copy()
        self._com_reference = MinimumJerk(origin=tuple(self._com_home), duration=1.0)
        self._weight = robot.mass * float(np.linalg.norm(robot.gravity))
        self._swing_ref: SwingReference | StoppingReference | None = None
        self._lifted: dict[str, float] = {}
        self._lifted_body: dict[str, float] = {}
        self._lifted_foot = pin.SE3.Identity()
        self._swing, self._stance = names[1], names[0]
        self._leg_target: dict[str, float] = {}
        self.events: list[tuple[float, str, str, float]] = []
        self.swing_error: list[tuple[float, float]] = []
        self.signals: dict[str, float] = {}
        # sensors: soles' f_z and positions, the CoM, every actuated joint angle
        self._paths: dict[str, int] = {}
        for c in names[:2]:
            self._register(f"fz.{c}", f"{robot.name}.{c}.wrench.fz")
            frame = robot.contact(c).frame
            for axis in "xyz":
                self._register(f"p{axis}.{c}", f"{robot.name}.{frame}.position.{axis}")
        for axis in "xyz":
            self._register(f"com.{axis}", f"{robot.name}.com.{axis}")
        for joint in robot.actuated_joints:
            self._register(f"q.{joint}", f"{robot.name}.{joint}.angle")
        states = [State("two_feet", transitions=[Transition("", after(spec.settle))])]
        sides = ("left", "right") if side == "both" else (side,)
        for s in sides:
            stance, swing = (names[0], names[1]) if s == "left" else (names[1], names[0])
            postures_s = yoga_postures(robot, spec, stance, prefixes)[:postures]
            states += self._side_states(s, stance, swing, postures_s, prefixes)
        states.append(State("done", final=True))
        # every transition above targets "" (the next state in the list): link them
        linked = []
        for i, state in enumerate(states):
            fixed = [
                Transition(states[i + 1].name if not t.target else t.target, t.condition)
                for t in state.transitions
            ]
            linked.append(State(state.name, state.on_entry, fixed, state.final))
        self.machine = StateMachine(linked)

    # ------------------------------------------------------------------ sensors
    def _register(self, key: str, path: str) -> None:
        self._paths[key] = self.sim.sensor(path)

    def read_signals(self, t: float) -> dict[str, float]:
        """The signals at time t [s] from the simulator's sensors (see the state table).

        Keys: ``fz.<contact>`` [N], ``p{x,y,z}.<contact>`` sole positions [m], ``com.{x,y,z}``
        [m], ``q.<joint>`` [rad], ``com_error`` (horizontal ‖x_com − x_com^d(t)‖ [m]),
        ``swing_joint_error`` (max |q_j − q_j^*| over the swing leg [rad], 0 if none).
        """
        values = self.sim.sense()
        out = {k: float(values[i]) for k, i in self._paths.items()}
        x_d, _, _ = self._com_reference.sample(t)
        com = np.array([out["com.x"], out["com.y"]])
        out["com_error"] = float(np.linalg.norm(com - x_d[:2]))
        out["swing_joint_error"] = max(
            (abs(out[f"q.{j}"] - a) for j, a in self._leg_target.items()), default=0.0
        )
        return out

    def __call__(self, tick: Any) -> bool:
        """Callback of :func:`wbc.run`: step the machine, feed the references; True when done."""
        t = float(tick.sim.time)  # the next controller call is at t_{k+1}
        self.signals = self.read_signals(t)
        if not self.machine.started:
            self.machine.start(float(tick.t))
        self.machine.step(t, self.signals)
        if self._swing_ref is not None:
            self._track_swing(t)
        return self.machine.finished

    # ------------------------------------------------------------------ states
    def _side_states(
        self,
        side: str,
        stance: str,
        swing: str,
        postures: list[tuple[str, dict[str, float], float, float]],
        prefixes: tuple[str, ...],
    ) -> list[State]:
        spec = self.spec
        leg = self._swing_leg(swing, prefixes)
        unload = UNLOAD_FRACTION * self._weight
        ramp = spec.contact_transition
        states = [
            State(
                f"com_to_{side}",
                lambda t: self._move_com(t, self._sole_center(stance)),
                [Transition("", after(spec.com_duration) & below("com_error", COM_TOLERANCE))],
            ),
            State(
                f"unload_{swing}",
                lambda t: self._contact(t, "remove", swing),
                [Transition("", after(ramp) & below(f"fz.{swing}", unload))],
            ),
            State(
                f"lift_{swing}",
                lambda t: self._lift(t, swing, stance),
                [
                    Transition(
                        "",
                        after(spec.lift_duration)
                        & above(f"pz.{swing}", self._feet0[swing].translation[2] + MIN_LIFT),
                    )
                ],
            ),
            State(
                f"balance_{side}",
                lambda t: self._freeze_leg(t, leg),
                [Transition("", after(spec.settle))],
            ),
        ]
        for i, (name, joints, duration, hold) in enumerate(postures):
            states.append(
                State(
                    f"yoga_{side}_{i + 1}_{name}",
                    partial(self._posture, joints=joints, duration=duration),
                    [Transition("", after(duration + hold))],
                )
            )
        states += [
            State(
                f"prepare_{swing}",
                lambda t: self._prepare(t),
                [
                    Transition(
                        "",
                        after(spec.lift_duration) & below("swing_joint_error", JOINT_TOLERANCE),
                    )
                ],
            ),
            State(
                f"touchdown_{swing}",
                lambda t: self._descend(t, swing),
                [Transition("", above(f"fz.{swing}", TOUCHDOWN_FORCE))],
            ),
            State(
                f"load_{swing}",
                lambda t: self._load(t, swing),
                [Transition("", after(SPEED_RAMP + ARRIVAL_SETTLE + ramp))],
            ),
            State(
                f"com_to_middle_{side}",
                lambda t: self._back_to_start(t),
                [Transition("", after(spec.com_duration) & below("com_error", COM_TOLERANCE))],
            ),
        ]
        return states

    def _swing_leg(self, swing: str, prefixes: tuple[str, ...]) -> tuple[str, ...]:
        group = self.robot.contact_legs.get(swing)
        if group and group in self.robot.joint_groups:
            return tuple(self.robot.joint_groups[group])
        raise ConfigError(
            f"{self.robot.name} declares no [contact_legs] group for {swing!r} "
            "(the swing leg's joints)",
            self.robot.name,
        )

    def _sole_center(self, contact: str) -> np.ndarray:
        """Centre of a sole's rectangle at the start, world frame, shape (3,) [m]."""
        return self._feet0[contact].act(self.robot.contact(contact).center)

    def _move_com(self, t: float, target_xy: np.ndarray) -> None:
        target = self._com_target.copy()
        target[:2] = target_xy[:2]
        self._com_reference = MinimumJerk(
            displacement=tuple(target - self._com_target),
            start=t,
            duration=self.spec.com_duration,
            origin=tuple(self._com_target),
        )
        self._com_target = target
        self.controller.com_reference = self._com_reference

    def _contact(self, t: float, kind: str, contact: str) -> None:
        ramp = self.spec.contact_transition
        if kind == "remove":
            self.controller.remove_contact(contact, transition_time=ramp, t=t)
        else:
            self.controller.add_contact(contact, transition_time=ramp, t=t)
        self.events.append((t, kind, contact, ramp))

    def _placement(self, contact: str) -> pin.SE3:
        """The sole's placement now, from the sensors (position) and the robot's model."""
        model, data = self.robot.model, self.robot.model.createData()
        pin.framesForwardKinematics(model, data, self.sim.q)
        return data.oMf[self.robot.contact(contact).frame_id].copy()

    def _start_swing(self, t: float, reference: SwingReference) -> None:
        if SWING_TASK not in self.controller.tasks:
            if self._make_task is None:
                from ..tasks import FrameTask

                kp = self.spec.swing_tracking_kp
                self._make_task = partial(FrameTask, tracking_kp=kp if kp > 0.0 else None)
            frame = self.robot.contact(self._swing).frame
            task = self._make_task(self.robot, frame, name=SWING_TASK)
            placement, velocity, acceleration = reference.sample(t)
            task.set_target(placement, velocity, acceleration)
            self.controller.add_task(task, weight=1.0, priority=1)
        self._swing_ref = reference

    def _lift(self, t: float, swing: str, stance: str) -> None:
        self._swing, self._stance = swing, stance
        start = self._placement(swing)
        final = start.copy()
        final.translation[2] += self.spec.lift_height
        self._start_swing(
            t, SwingReference(MinimumJerkPlacement(start, final, t, self.spec.lift_duration))
        )

    def _descend(self, t: float, swing: str) -> None:
        self._swing = swing
        final = self._feet0[swing].copy()
        final.translation[2] += APPROACH_HEIGHT
        motion = MinimumJerkPlacement(self._placement(swing), final, t, self.spec.lift_duration)
        self._start_swing(t, SwingReference(motion, approach_speed=APPROACH_SPEED))

    def _load(self, t: float, swing: str) -> None:
        """Touchdown sensed: the foot's target stops (over SPEED_RAMP), then the contact is added.

        The target stops from where it is, not from where the foot is measured: it has gone
        on down since the sole touched (until f_z passed the threshold), q^d's foot with it,
        and the arriving contact is held where q^d has it (``add_contact``). Moving the target
        up to the measured sole stepped q^d, and the torques by 59 N·m (iCub); stopping it in
        one tick, as the contact's constraint does, spiked q̈^d (15 N·m): the contact is added
        once the target is at rest.
        """
        start = t
        if self._swing_ref is not None:
            target, velocity, _ = self._swing_ref.sample(t)
            self._swing_ref = StoppingReference(target, velocity[:3].copy(), t, SPEED_RAMP)
            start = t + SPEED_RAMP + ARRIVAL_SETTLE
        self._contact(start, "add", swing)

    def _stop_swing(self, transition_time: float) -> None:
        if SWING_TASK in self.controller.tasks:
            self.controller.remove_task(SWING_TASK, transition_time=transition_time)
        self._swing_ref = None

    def _track_swing(self, t: float) -> None:
        task = self.controller.tasks.get(SWING_TASK)
        if task is None or self._swing_ref is None:
            return
        placement, velocity, acceleration = self._swing_ref.sample(t)
        task.set_target(placement, velocity, acceleration)
        s, c = self.signals, self._swing
        p = np.array([s[f"px.{c}"], s[f"py.{c}"], s[f"pz.{c}"]])
        self.swing_error.append((t, float(np.linalg.norm(p - placement.translation))))

    def _freeze_leg(self, t: float, leg: tuple[str, ...]) -> None:
        """Record the lifted posture (the swing leg of q^d) and foot placement.

        The leg's nominal posture goes to the lifted one over ``settle`` (a step of the
        nominal posture steps q^d, and the torques with it).
        """
        q_d, _ = self.controller.posture_reference()
        index = {j: i for i, j in enumerate(self.robot.actuated_joints)}
        self._lifted_body = {
            j: min(max(float(q_d[index[j]]), low), high) for j, (low, high) in self._clip.items()
        }
        self._lifted = {j: self._lifted_body[j] for j in leg}
        if self._swing_ref is not None:
            self._lifted_foot = self._swing_ref.sample(t)[0]
        self.controller.set_posture(dict(self._lifted), duration=max(self.spec.settle, 0.1), t=t)

    def _foot_of_posture(self, joints: Mapping[str, float]) -> pin.SE3:
        """Where the swing sole goes (world frame) for the posture ``joints`` [rad].

        Forward kinematics of q^d with the posture's joints replaced, placed relative to the
        stance sole: the frame task carries the leg there.
        """
        state = self.controller.posture_reference_state()
        model, data = self.robot.model, self.robot.model.createData()
        q = np.array(state[0] if state is not None else self.sim.q, dtype=float)
        pin.framesForwardKinematics(model, data, q)
        stance_fid = self.robot.contact(self._stance).frame_id
        swing_fid = self.robot.contact(self._swing).frame_id
        stance = data.oMf[stance_fid].copy()
        for joint, angle in joints.items():
            q[model.joints[model.getJointId(joint)].idx_q] = angle
        pin.framesForwardKinematics(model, data, q)
        return stance * (data.oMf[stance_fid].inverse() * data.oMf[swing_fid])

    def _move_swing(self, t: float, final: pin.SE3, duration: float) -> None:
        """The swing foot's target from where it is now to ``final`` by minimum jerk."""
        if self._swing_ref is None:
            return
        start = self._swing_ref.sample(t)[0]
        self._swing_ref = SwingReference(MinimumJerkPlacement(start, final, t, duration))

    def _posture(self, t: float, *, joints: Mapping[str, float], duration: float) -> None:
        self.controller.set_posture(dict(joints), duration=duration, t=t)
        self._move_swing(t, self._foot_of_posture(joints), duration)

    def _prepare(self, t: float) -> None:
        """The whole body back to q^d as it was when the foot had lifted (``_freeze_leg``).

        Every joint, not the swing leg alone: the frame task holds the foot, so the swing
        leg's joints follow the pelvis, which the stance leg and the torso place; with those
        at their start values instead, q^d settled with the swing leg 5.7° off its lifted
        angles (the iCub shortened yoga never left this state).
        """
        self.controller.set_posture(dict(self._lifted_body), duration=self.spec.lift_duration, t=t)
        self._leg_target = dict(self._lifted)
        self._move_swing(t, self._lifted_foot, self.spec.lift_duration)

    def _back_to_start(self, t: float) -> None:
        """CoM and posture back to the start; the swing task leaves (the foot is a contact).

        The posture is set first: removing the task restarts the nominal posture from q^d
        towards the one set, over the same duration.
        """
        self._leg_target = {}
        self._move_com(t, self._com_home)
        self.controller.set_posture(dict(self._home), duration=self.spec.com_duration, t=t)
        self._stop_swing(self.spec.com_duration)
