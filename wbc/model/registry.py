"""The robot registry: the declarations in ``robots/*.toml`` as frozen dataclasses."""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..exceptions import ConfigError, RobotNotFound
from ..resources import data_dir, example_robot_data_dir

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - exercised on 3.10 only
    import tomli as tomllib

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


_KEYS = {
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
}
_CONTACT_KEYS = {"frame", "x", "y", "friction", "torsional_friction", "mesh"}
_FRAME_KEYS = {"parent", "xyz", "rpy"}


def list_robots() -> list[str]:
    """Names of all robots declared in ``robots/``, sorted."""
    return sorted(p.stem for p in data_dir("robots").glob("*.toml"))


def robot_spec(name: str) -> RobotSpec:
    """Read the declaration of robot ``name``.

    Raises:
        RobotNotFound: No ``robots/<name>.toml``; the message lists the declared robots.
        ConfigError: The file is malformed or has an unknown key.
    """
    path = data_dir("robots") / f"{name}.toml"
    if not isinstance(name, str) or not path.is_file():
        raise RobotNotFound(str(name), list_robots())
    try:
        raw = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as err:
        raise ConfigError(str(err), where=str(path)) from err
    unknown = set(raw) - _KEYS
    if unknown:
        raise ConfigError(f"unknown keys {sorted(unknown)}; valid: {sorted(_KEYS)}", str(path))
    contacts = []
    for cname, table in raw.get("contacts", {}).items():
        bad = set(table) - _CONTACT_KEYS
        if bad:
            raise ConfigError(
                f"contact {cname!r}: unknown keys {sorted(bad)}; valid: {sorted(_CONTACT_KEYS)}",
                str(path),
            )
        try:
            contacts.append(
                ContactSpec(
                    name=cname,
                    frame=str(table.get("frame", cname)),
                    x=(float(table["x"][0]), float(table["x"][1])),
                    y=(float(table["y"][0]), float(table["y"][1])),
                    friction=float(table["friction"]),
                    torsional_friction=float(table.get("torsional_friction", 0.0)),
                    mesh=str(table.get("mesh", "")),
                )
            )
        except (KeyError, IndexError, TypeError, ValueError) as err:
            raise ConfigError(f"contact {cname!r}: {err!r}", str(path)) from err
    if "one_foot_posture_deg" in raw and "swing_foot_lift" in raw:
        raise ConfigError(
            "declare either one_foot_posture_deg (the swing foot goes where the posture puts "
            "it) or swing_foot_lift (both soles flat), not both",
            str(path),
        )
    try:
        one_foot = {str(k): float(v) for k, v in raw.get("one_foot_posture_deg", {}).items()}
    except (AttributeError, TypeError, ValueError) as err:
        raise ConfigError(
            f"one_foot_posture_deg: {err!r} (joint = angle [deg])", str(path)
        ) from err
    bad_angles = sorted(j for j, a in one_foot.items() if not math.isfinite(a))
    if bad_angles:
        raise ConfigError(f"one_foot_posture_deg: non-finite angles for {bad_angles}", str(path))
    standing = _posture_table(raw, "standing_posture_deg", str(path))
    frames = tuple(_frame_spec(n, t, str(path)) for n, t in raw.get("frames", {}).items())
    mirror = raw.get("mirror_prefixes", [])
    if not (
        isinstance(mirror, list)
        and len(mirror) in (0, 2)
        and all(isinstance(m, str) and m for m in mirror)
        and len(set(mirror)) == len(mirror)
    ):
        raise ConfigError(
            f"mirror_prefixes = {mirror!r}: two different non-empty strings (left, right), "
            'e.g. ["l_", "r_"]',
            str(path),
        )
    try:
        return RobotSpec(
            name=str(raw.get("name", name)),
            description=str(raw.get("description", "")),
            urdf=str(raw["urdf"]),
            srdf=str(raw.get("srdf", "")),
            standing_state=str(raw.get("standing_state", "")),
            floating_base=bool(raw.get("floating_base", True)),
            locked_joints=tuple(str(j) for j in raw.get("locked_joints", ())),
            contacts=tuple(contacts),
            swing_foot_lift=float(raw.get("swing_foot_lift", 0.03)),
            one_foot_posture_deg=one_foot,
            gains=dict(raw.get("gains", {})),
            joint_groups={k: tuple(v) for k, v in raw.get("joint_groups", {}).items()},
            contact_legs={str(k): str(v) for k, v in raw.get("contact_legs", {}).items()},
            frames=frames,
            standing_posture_deg=standing,
            mirror_prefixes=tuple(mirror),
            file=str(path),
        )
    except KeyError as err:
        raise ConfigError(f"missing key {err}", str(path)) from err


def _posture_table(raw: dict[str, Any], key: str, where: str) -> dict[str, float]:
    """A ``joint = angle [deg]`` table, every angle a finite number."""
    try:
        table = {str(k): float(v) for k, v in raw.get(key, {}).items()}
    except (AttributeError, TypeError, ValueError) as err:
        raise ConfigError(f"{key}: {err!r} (joint = angle [deg])", where) from err
    bad = sorted(j for j, a in table.items() if not math.isfinite(a))
    if bad:
        raise ConfigError(f"{key}: non-finite angles for {bad}", where)
    return table


def _frame_spec(name: str, table: Any, where: str) -> FrameSpec:
    """A ``[frames.<name>]`` table: parent link, xyz [m], rpy [rad]."""
    if not isinstance(table, dict):
        raise ConfigError(f"frame {name!r}: a table with keys {sorted(_FRAME_KEYS)}", where)
    bad = set(table) - _FRAME_KEYS
    if bad:
        raise ConfigError(
            f"frame {name!r}: unknown keys {sorted(bad)}; valid: {sorted(_FRAME_KEYS)}", where
        )
    if "parent" not in table:
        raise ConfigError(f"frame {name!r}: missing key 'parent' (a URDF link)", where)
    vectors = []
    for key in ("xyz", "rpy"):
        value = table.get(key, [0.0, 0.0, 0.0])
        try:
            vec = tuple(float(x) for x in value)
        except (TypeError, ValueError) as err:
            raise ConfigError(f"frame {name!r}: {key} = {value!r}: 3 numbers", where) from err
        if len(vec) != 3 or not all(math.isfinite(x) for x in vec):
            raise ConfigError(f"frame {name!r}: {key} = {value!r}: 3 finite numbers", where)
        vectors.append(vec)
    return FrameSpec(name=name, parent=str(table["parent"]), xyz=vectors[0], rpy=vectors[1])
