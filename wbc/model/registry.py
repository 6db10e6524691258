"""The robot registry: the declarations in ``robots/*.toml`` as frozen dataclasses."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..exceptions import RobotNotFound
from ..resources import data_dir, example_robot_data_dir
from ..validation import Table, read_toml

_ERD = "example-robot-data:"


@dataclass(frozen=True)
class ContactSpec:
    """A declared contact surface (see :class:`wbc.model.robot.ContactSurface`)."""

    name: str
    frame: str
    x: tuple[float, float]
    y: tuple[float, float]
    friction: float
    torsional_friction: float
    mesh: str = ""


@dataclass(frozen=True)
class FrameSpec:
    """A frame declared on a body of the URDF (e.g. a sole under an ankle link).

    Attributes:
        name: Frame name (must not exist in the URDF).
        parent: The URDF link (body) it is attached to.
        xyz: Its origin in the parent link's frame [m], shape (3,).
        rpy: Its orientation relative to the parent link, roll-pitch-yaw [rad] (URDF
            convention: R = Rz(yaw) Ry(pitch) Rx(roll)).
    """

    name: str
    parent: str
    xyz: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class YogaPosture:
    """One posture of the YOGA++ sequence (declared for the stance on the first contact).

    Attributes:
        name: Posture name (the phase ``yoga_<i>_<name>`` in the log).
        joints_deg: Joint name → angle [deg]; joints not named keep the previous posture's.
        duration: Minimum-jerk transition to it [s].
        hold: Time held once reached [s].
    """

    name: str
    joints_deg: dict[str, float] = field(hash=False, compare=False)
    duration: float = 1.5
    hold: float = 1.0


@dataclass(frozen=True)
class YogaSpec:
    """The ``[yoga]`` table: the YOGA++ sequence of :mod:`wbc.behaviors.yoga`.

    Declared for the stance on the robot's first contact (the left foot), the second leg
    swinging; the sequence on the other foot uses the mirror image (``mirror_prefixes``).

    Attributes:
        postures: The yoga postures, in order.
        lift_height: How high the swing foot is lifted [m].
        lift_duration: Minimum-jerk lift (and descent to just above the ground) [s].
        com_duration: Minimum-jerk transition of the CoM over a sole or back [s].
        contact_transition: Ramp of a contact's maximum normal force when it leaves or
            arrives [s].
        settle: Time spent in the two-feet and one-foot balancing states [s].
        swing_tracking_kp: K_p [1/s²] of the swing foot's tracking at the dynamic level too
            (``FrameTask(tracking_kp=)``, K_d critically damped); 0: the swing foot is a task
            of the kinematic reference q^d only, which the joints follow (iCub's shortened
            yoga of the tests: swing-foot RMS 0.09 mm with 400, 16.9 mm with 0; the lift
            moves the arms 1.25 rad off q^d with 400, 0.35 rad with 0).
    """

    postures: tuple[YogaPosture, ...] = ()
    lift_height: float = 0.06
    lift_duration: float = 1.5
    com_duration: float = 3.0
    contact_transition: float = 0.5
    settle: float = 1.0
    swing_tracking_kp: float = 400.0


@dataclass(frozen=True)
class RobotSpec:
    """One robot as declared in ``robots/<name>.toml``.

    Attributes:
        name: Registry name.
        description: One line for humans.
        urdf: URDF location: ``example-robot-data:<path>`` or a file name in ``urdf/``.
        srdf: SRDF location (same syntax), or "".
        standing_state: SRDF group state used as the standing configuration.
        floating_base: Whether to add a free-flyer root joint.
        locked_joints: Joints locked at their standing value.
        contacts: Declared contact surfaces.
        swing_foot_lift: Height of the lifted foot in the one-foot configuration [m], with
            both soles held flat (when no ``one_foot_posture_deg`` is declared).
        one_foot_posture_deg: Reference posture of the one-foot configuration (standing on
            the first contact), joint name → angle [deg]; joints not named keep their
            two-feet standing values. The swing foot then goes where the posture puts it.
        gains: Gain presets declared for the robot (see :mod:`wbc.controllers.gains`).
        joint_groups: Named groups of joints used by the gain presets.
        contact_legs: The joint group (leg) that carries each contact.
        frames: Frames added to the URDF's bodies (``[frames.<name>]``: parent, xyz, rpy).
        standing_posture_deg: Reference posture of the two-feet standing configuration,
            joint name → angle [deg], over the SRDF state (or the neutral configuration);
            the standing solver makes it exact (soles flat, CoM over the support).
        mirror_prefixes: (left, right) joint-name prefixes, e.g. ("l_", "r_"): the standing
            posture on the second contact is the mirror image of ``one_foot_posture_deg``
            (see :func:`wbc.model.mirror.mirror_posture`); empty: no mirror declared.
        yoga: The YOGA++ sequence (``[yoga]``), or None when not declared.
        file: The TOML file this was read from.
    """

    name: str
    description: str
    urdf: str
    srdf: str
    standing_state: str
    floating_base: bool
    locked_joints: tuple[str, ...]
    contacts: tuple[ContactSpec, ...]
    swing_foot_lift: float = 0.03
    one_foot_posture_deg: dict[str, float] = field(default_factory=dict, hash=False, compare=False)
    gains: dict[str, Any] = field(default_factory=dict, hash=False, compare=False)
    joint_groups: dict[str, tuple[str, ...]] = field(
        default_factory=dict, hash=False, compare=False
    )
    contact_legs: dict[str, str] = field(default_factory=dict, hash=False, compare=False)
    frames: tuple[FrameSpec, ...] = ()
    standing_posture_deg: dict[str, float] = field(default_factory=dict, hash=False, compare=False)
    mirror_prefixes: tuple[str, ...] = ()
    yoga: YogaSpec | None = field(default=None, hash=False, compare=False)
    file: str = ""

    def resolve(self, location: str) -> Path:
        """Turn a declared location (``urdf``, ``srdf``, ``mesh``) into a path."""
        if location.startswith(_ERD):
            return example_robot_data_dir() / location[len(_ERD) :]
        return data_dir("urdf") / location

    @property
    def urdf_path(self) -> Path:
        """Path of the URDF file."""
        return self.resolve(self.urdf)

    @property
    def srdf_path(self) -> Path | None:
        """Path of the SRDF file, or None."""
        return self.resolve(self.srdf) if self.srdf else None

    @property
    def package_dirs(self) -> tuple[str, ...]:
        """Folders against which ``package://`` URIs resolve."""
        if self.urdf.startswith(_ERD):
            return (str(example_robot_data_dir().parent),)
        return (str(data_dir("urdf")),)


_KEYS = (
    "name",
    "description",
    "urdf",
    "srdf",
    "standing_state",
    "floating_base",
    "locked_joints",
    "contacts",
    "swing_foot_lift",
    "one_foot_posture_deg",
    "gains",
    "joint_groups",
    "contact_legs",
    "frames",
    "standing_posture_deg",
    "mirror_prefixes",
    "yoga",
)
_YOGA_KEYS = (
    "postures",
    "lift_height",
    "lift_duration",
    "com_duration",
    "contact_transition",
    "settle",
    "swing_tracking_kp",
)
_YOGA_POSTURE_KEYS = ("name", "joints_deg", "duration", "hold")
_CONTACT_KEYS = ("frame", "x", "y", "friction", "torsional_friction", "mesh")
_FRAME_KEYS = ("parent", "xyz", "rpy")


def list_robots() -> list[str]:
    """Names of all robots declared in ``robots/``, sorted."""
    return sorted(p.stem for p in data_dir("robots").glob("*.toml"))


def robot_spec(name: str) -> RobotSpec:
    """Read the declaration of the registry robot ``name``.

    A name is a registry key (``"icub"``), never a path: to read a declaration from a file
    elsewhere, use :func:`read_robot_spec` (``load_robot(path=...)``, ``--robot-file``).

    Raises:
        RobotNotFound: ``name`` is not a declared robot (a path is not one either); the
            message lists the declared robots.
        ConfigError: The file is malformed, has an unknown key or a value of the wrong type.
    """
    names = list_robots()
    if not isinstance(name, str) or name not in names:
        raise RobotNotFound(str(name), names)
    return read_robot_spec(data_dir("robots") / f"{name}.toml")


def read_robot_spec(path: str | Path) -> RobotSpec:
    """Read a robot declaration (the ``robots/*.toml`` format) from the file ``path``.

    The declared ``urdf`` and ``srdf`` resolve as in the registry (``example-robot-data:``
    or a file name in ``urdf/``). The robot's name is its ``name`` key, else the file's stem.

    Raises:
        ConfigError: Unreadable, not UTF-8, not TOML, an unknown or missing key, or a value
            of the wrong type (naming the file, line and key).
    """
    doc = read_toml(path)
    doc.check_keys(_KEYS, required=("urdf",))
    contacts = []
    declared = doc.table("contacts")
    for cname in declared:
        table = declared.table(cname)
        table.check_keys(_CONTACT_KEYS, required=("x", "y", "friction"))
        x = table.numbers("x", length=2)
        y = table.numbers("y", length=2)
        contacts.append(
            ContactSpec(
                name=cname,
                frame=table.string("frame", cname),
                x=(x[0], x[1]),
                y=(y[0], y[1]),
                friction=table.number("friction", low=0.0, strict=True),
                torsional_friction=table.number("torsional_friction", 0.0, low=0.0),
                mesh=table.string("mesh", ""),
            )
        )
    if "one_foot_posture_deg" in doc and "swing_foot_lift" in doc:
        raise doc.fail(
            "swing_foot_lift",
            "declare either one_foot_posture_deg (the swing foot goes where the posture puts "
            "it) or swing_foot_lift (both soles flat), not both",
        )
    one_foot = _posture_table(doc, "one_foot_posture_deg")
    standing = _posture_table(doc, "standing_posture_deg")
    declared_frames = doc.table("frames")
    frames = tuple(_frame_spec(declared_frames, n) for n in declared_frames)
    mirror = doc.strings("mirror_prefixes", ())
    if len(mirror) not in (0, 2) or not all(mirror) or len(set(mirror)) != len(mirror):
        raise doc.error(
            "mirror_prefixes",
            'two different non-empty strings (left, right), e.g. ["l_", "r_"]',
            list(mirror),
        )
    groups = doc.table("joint_groups")
    legs = doc.table("contact_legs")
    doc.table("gains")  # its content is checked by wbc.controllers.gains
    path = Path(path)
    return RobotSpec(
        name=doc.string("name", path.stem),
        description=doc.string("description", ""),
        urdf=doc.string("urdf"),
        srdf=doc.string("srdf", ""),
        standing_state=doc.string("standing_state", ""),
        floating_base=doc.boolean("floating_base", True),
        locked_joints=doc.strings("locked_joints", ()),
        contacts=tuple(contacts),
        swing_foot_lift=doc.number("swing_foot_lift", 0.03, low=0.0),
        one_foot_posture_deg=one_foot,
        gains=dict(doc.raw("gains", {})),
        joint_groups={k: groups.strings(k) for k in groups},
        contact_legs={k: legs.string(k) for k in legs},
        frames=frames,
        standing_posture_deg=standing,
        mirror_prefixes=mirror,
        yoga=_yoga_spec(doc) if "yoga" in doc else None,
        file=str(path),
    )


def _yoga_spec(doc: Table) -> YogaSpec:
    """The ``[yoga]`` table and its ``[[yoga.postures]]`` (at least one, unique names)."""
    table = doc.table("yoga")
    table.check_keys(_YOGA_KEYS, required=("postures",))
    postures: list[YogaPosture] = []
    for entry in table.tables("postures"):
        entry.check_keys(_YOGA_POSTURE_KEYS, required=("name", "joints_deg"))
        name = entry.string("name")
        if not name or any(p.name == name for p in postures):
            raise entry.error("name", "a non-empty name used once", name)
        joints = _posture_table(entry, "joints_deg")
        if not joints:
            raise entry.error("joints_deg", "at least one joint = angle [deg]", {})
        postures.append(
            YogaPosture(
                name=name,
                joints_deg=joints,
                duration=entry.number("duration", 1.5, low=0.0, strict=True),
                hold=entry.number("hold", 1.0, low=0.0),
            )
        )
    if not postures:
        raise table.error("postures", "at least one [[yoga.postures]]", [])
    return YogaSpec(
        postures=tuple(postures),
        lift_height=table.number("lift_height", 0.06, low=0.0, strict=True, high=0.5),
        lift_duration=table.number("lift_duration", 1.5, low=0.0, strict=True),
        com_duration=table.number("com_duration", 3.0, low=0.0, strict=True),
        contact_transition=table.number("contact_transition", 0.5, low=0.0, strict=True),
        settle=table.number("settle", 1.0, low=0.0),
        swing_tracking_kp=table.number("swing_tracking_kp", 400.0, low=0.0),
    )


def _posture_table(doc: Table, key: str) -> dict[str, float]:
    """A ``joint = angle [deg]`` table, every angle a finite number."""
    posture = doc.table(key)
    return {joint: posture.number(joint) for joint in posture}


def _frame_spec(frames: Table, name: str) -> FrameSpec:
    """The ``[frames.<name>]`` table: parent link, xyz [m], rpy [rad]."""
    table = frames.table(name)
    table.check_keys(_FRAME_KEYS, required=("parent",))
    xyz = table.numbers("xyz", (0.0, 0.0, 0.0), length=3)
    rpy = table.numbers("rpy", (0.0, 0.0, 0.0), length=3)
    return FrameSpec(
        name=name,
        parent=table.string("parent"),
        xyz=(xyz[0], xyz[1], xyz[2]),
        rpy=(rpy[0], rpy[1], rpy[2]),
    )
