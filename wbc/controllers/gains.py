"""Gains of the momentum-based balancing controller, their presets and validation.

A preset is declared per robot in ``robots/<name>.toml`` under ``[gains.<preset>]`` with a
``momentum`` table (``kp_linear``, ``ki_linear``, ``kp_angular``, ``ki_angular``: scalars or
3×3 matrices) and, per contact mode ``one_foot`` / ``two_feet``, ``posture_kp`` and
``posture_kd``: a number for every joint, or a table from joint group (``robot.joint_groups``,
plus ``stance_leg`` / ``swing_leg`` in one-foot mode) or joint name to a number or a list.
The same layout loads from a standalone TOML file with :func:`load_gains`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..exceptions import ChoiceError, ConfigError, InvalidGain, InvalidParameter
from ..model.robot import Robot
from ..resources import data_dir
from ..validation import Table, check_array, read_toml

_MOMENTUM_KEYS = ("kp_linear", "ki_linear", "kp_angular", "ki_angular")
_MODE_KEYS = ("posture_kp", "posture_kd")


def _matrix(name: str, value: Any, size: int | None, *, definite: bool) -> np.ndarray:
    """A gain as a symmetric (size, size) matrix, checked positive (semi)definite.

    ``size=None``: any square matrix (a scalar or a vector is then refused).
    """
    if isinstance(value, bool) or (isinstance(value, np.ndarray) and value.dtype == bool):
        raise InvalidGain(name, value, "must be numbers, not booleans")
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError, OverflowError) as err:
        raise InvalidGain(
            name, value, "must be a number or a rectangular array of numbers"
        ) from err
    if size is None:
        if arr.ndim != 2 or arr.shape[0] != arr.shape[1]:
            raise InvalidGain(name, value, "must be a square matrix")
        size = arr.shape[0]
    if arr.ndim == 0:
        arr = arr * np.eye(size)
    elif arr.shape == (size,):
        arr = np.diag(arr)
    if arr.shape != (size, size):
        raise InvalidGain(name, value, f"must be a scalar, ({size},) or ({size}, {size})")
    if not np.all(np.isfinite(arr)):
        raise InvalidGain(name, value, "must be finite")
    if not np.allclose(arr, arr.T, rtol=0, atol=1e-12 * max(1.0, float(np.abs(arr).max()))):
        raise InvalidGain(name, value, "must be symmetric")
    low = float(np.linalg.eigvalsh(arr).min())
    if definite and low <= 0:
        raise InvalidGain(name, value, f"must be positive definite (smallest eigenvalue {low:g})")
    if not definite and low < -1e-12:
        raise InvalidGain(
            name, value, f"must be positive semidefinite (smallest eigenvalue {low:g})"
        )
    return arr


@dataclass(frozen=True)
class MomentumGains:
    """Gains of Ḣ* = Ḣ_d − K_p H̃ − K_i I_H̃, split in linear and angular parts.

    Attributes:
        kp_linear: K_p^L, shape (3, 3) [1/s], positive definite.
        ki_linear: K_i^L, shape (3, 3) [1/s²], positive definite.
        kp_angular: K_p^ω, shape (3, 3) [1/s], positive definite.
        ki_angular: K_i^ω, shape (3, 3) [1/s²], positive semidefinite (zero in the
            classical law, which has no angular integral feedback).
    """

    kp_linear: np.ndarray
    ki_linear: np.ndarray
    kp_angular: np.ndarray
    ki_angular: np.ndarray

    def __post_init__(self) -> None:
        """Validate (and convert) every gain, however the object was built.

        Raises:
            InvalidGain: A gain of the wrong shape, not symmetric or not positive.
        """
        for name in _MOMENTUM_KEYS:
            value = _matrix(name, getattr(self, name), 3, definite=name != "ki_angular")
            object.__setattr__(self, name, value)

    @classmethod
    def from_values(
        cls, kp_linear: Any, ki_linear: Any, kp_angular: Any, ki_angular: Any = 0.0
    ) -> MomentumGains:
        """Build and validate from scalars, diagonals or matrices.

        Raises:
            InvalidGain: A gain of the wrong shape, not symmetric or not positive.
        """
        return cls(kp_linear, ki_linear, kp_angular, ki_angular)

    @property
    def kp(self) -> np.ndarray:
        """blkdiag(K_p^L, K_p^ω), shape (6, 6)."""
        out = np.zeros((6, 6))
        out[:3, :3], out[3:, 3:] = self.kp_linear, self.kp_angular
        return out

    @property
    def ki(self) -> np.ndarray:
        """blkdiag(K_i^L, K_i^ω), shape (6, 6)."""
        out = np.zeros((6, 6))
        out[:3, :3], out[3:, 3:] = self.ki_linear, self.ki_angular
        return out


@dataclass(frozen=True)
class BalanceGains:
    """All gains of the two-layer stack.

    Attributes:
        momentum: The momentum-task gains.
        posture_kp: Postural stiffness K_p^j over the actuated joints, shape (na, na)
            [N·m/rad] (for the Lemma 2 posture, the K̂_p that multiplies N_Λ M̄_j [1/s²]).
        posture_kd: Postural damping K_d^j, shape (na, na) [N·m·s/rad] (K̂_d [1/s]).
        name: Preset name, for display.
    """

    momentum: MomentumGains
    posture_kp: np.ndarray
    posture_kd: np.ndarray
    name: str = "custom"

    def __post_init__(self) -> None:
        """Validate the gains, however the object was built (a hand-built one included).

        Raises:
            InvalidGain: ``momentum`` not a :class:`MomentumGains`; a postural gain not a
                square, symmetric, positive definite matrix, or of different sizes.
        """
        if not isinstance(self.momentum, MomentumGains):
            raise InvalidGain("momentum", self.momentum, "must be a MomentumGains")
        kp = _matrix("posture_kp", self.posture_kp, None, definite=True)
        kd = _matrix("posture_kd", self.posture_kd, None, definite=True)
        if kd.shape != kp.shape:
            raise InvalidGain(
                "posture_kd", kd.shape, f"must have the shape of posture_kp {kp.shape}"
            )
        object.__setattr__(self, "posture_kp", kp)
        object.__setattr__(self, "posture_kd", kd)
        object.__setattr__(self, "name", str(self.name))

    def __repr__(self) -> str:
        kp = np.diag(self.posture_kp)
        return (
            f"BalanceGains({self.name!r}, kp_linear={np.diag(self.momentum.kp_linear)[0]:.3g}, "
            f"ki_linear={np.diag(self.momentum.ki_linear)[0]:.3g}, "
            f"kp_angular={np.diag(self.momentum.kp_angular)[0]:.3g}, "
            f"ki_angular={np.diag(self.momentum.ki_angular)[0]:.3g}, "
            f"posture_kp∈[{kp.min():.3g}, {kp.max():.3g}], "
            f"posture_kd={np.diag(self.posture_kd).mean():.3g})"
        )


def contact_mode(contacts: Sequence[str]) -> str:
    """``"one_foot"`` or ``"two_feet"`` for a contact set of size 1 or 2."""
    if len(contacts) == 1:
        return "one_foot"
    if len(contacts) == 2:
        return "two_feet"
    raise InvalidGain("contacts", tuple(contacts), "gain presets exist for one or two feet")


def _posture_vector(robot: Robot, source: Table, contacts: Sequence[str], key: str) -> np.ndarray:
    na = robot.na
    if not isinstance(source.raw(key), Mapping):
        arr = source.array(key)
        if arr.ndim == 0:
            return np.full(na, float(arr))
        if arr.shape != (na,):
            raise InvalidGain(key, source.raw(key), f"needs {na} values (one per actuated joint)")
        return arr
    table = source.table(key)
    groups = dict(robot.joint_groups)
    if len(contacts) == 1:
        stance = robot.contact_legs.get(contacts[0])
        legs = [g for g in set(robot.contact_legs.values())]
        if stance is not None:
            groups["stance_leg"] = groups[stance]
            swing = [g for g in legs if g != stance]
            if swing:
                groups["swing_leg"] = groups[swing[0]]
    index = {name: i for i, name in enumerate(robot.actuated_joints)}
    out = np.full(na, np.nan)
    for group, value in table.items():
        if group in groups:
            joints = list(groups[group])
        elif group in index:
            joints = [group]
        else:
            raise ChoiceError(f"{key} group", group, [*groups, *index])
        arr = check_array(value, table, group)
        if arr.ndim > 1 or arr.size not in (1, len(joints)):
            raise InvalidGain(
                key, value, f"group {group!r} needs 1 or {len(joints)} values ({joints})"
            )
        values = np.broadcast_to(arr.reshape(-1) if arr.size > 1 else arr, (len(joints),))
        for joint, val in zip(joints, values, strict=True):
            if joint in index:
                out[index[joint]] = val
    missing = [robot.actuated_joints[i] for i in np.flatnonzero(np.isnan(out))]
    if missing:
        raise InvalidGain(key, dict(table.data), f"no value for joints {missing}")
    return out


def gains_from_table(
    robot: Robot,
    table: Mapping[str, Any] | Table,
    contacts: Sequence[str],
    name: str = "custom",
) -> BalanceGains:
    """Build :class:`BalanceGains` from a preset table (the TOML layout above).

    Args:
        robot: The robot.
        table: The preset: a mapping, or a :class:`~wbc.validation.Table` that knows its file.
        contacts: The contacts in use (one or two).
        name: Preset name.

    Raises:
        ConfigError: A key of the table is missing, unknown, or of the wrong type (a string,
            a boolean, a ragged matrix), naming the key (and the file, for a Table).
        InvalidGain: A gain has the wrong shape, sign or is not definite.
    """
    mode = contact_mode(contacts)
    source = table if isinstance(table, Table) else Table(table, path=("gains", name))
    source.check_keys(("momentum", "one_foot", "two_feet"))
    for required in ("momentum", mode):
        if required not in source:
            raise source.fail(required, f"gain preset {name!r} has no {required!r} table")
    mom = source.table("momentum")
    mom.check_keys(_MOMENTUM_KEYS, required=_MOMENTUM_KEYS[:3])
    posture = source.table(mode)
    posture.check_keys(_MODE_KEYS, required=_MODE_KEYS)
    momentum = MomentumGains.from_values(
        mom.array("kp_linear"),
        mom.array("ki_linear"),
        mom.array("kp_angular"),
        mom.array("ki_angular", 0.0),
    )
    kp = _posture_vector(robot, posture, contacts, "posture_kp")
    kd = _posture_vector(robot, posture, contacts, "posture_kd")
    return BalanceGains(
        momentum=momentum,
        posture_kp=_matrix("posture_kp", kp, robot.na, definite=True),
        posture_kd=_matrix("posture_kd", kd, robot.na, definite=True),
        name=name,
    )


def preset_gains(robot: Robot, preset: str | None, contacts: Sequence[str]) -> BalanceGains:
    """The robot's gain preset ``preset`` (None: the robot's declared default).

    Raises:
        ChoiceError: Unknown preset (the message lists the robot's presets).
    """
    presets = {k: v for k, v in robot.gain_presets.items() if isinstance(v, Mapping)}
    if preset is None:
        preset = str(robot.gain_presets.get("default", ""))
    if preset not in presets:
        raise ChoiceError("gains", str(preset), presets)
    registry_file = data_dir("robots") / f"{robot.name}.toml"
    source = Table(
        presets[preset],
        file=str(registry_file) if registry_file.is_file() else "",
        path=("gains", preset),
    )
    return gains_from_table(robot, source, contacts, name=preset)


def load_gains(path: str | Path, robot: Robot, contacts: Sequence[str]) -> BalanceGains:
    """Read gains from a TOML file with a ``momentum`` table and mode tables.

    Raises:
        ConfigError: The file cannot be read, is not UTF-8 or not TOML, or a gain in it is
            missing, of the wrong type, shape or sign: every error names the file and the key.
    """
    doc = read_toml(path)
    try:
        return gains_from_table(robot, doc, contacts, name=Path(path).stem)
    except (InvalidGain, ChoiceError) as err:
        key = getattr(err, "name", "") if isinstance(err, InvalidGain) else err.option
        raise ConfigError(str(err), where=str(path), key=str(key)) from err


def resolve_gains(
    robot: Robot, gains: BalanceGains | str | Path | None, contacts: Sequence[str]
) -> BalanceGains:
    """Gains from an object, a preset name, a TOML path, or None (robot default)."""
    if isinstance(gains, BalanceGains):
        for name in ("posture_kp", "posture_kd"):
            shape = getattr(gains, name).shape
            if shape != (robot.na, robot.na):
                raise InvalidGain(name, shape, f"must have shape ({robot.na}, {robot.na})")
        return gains
    if isinstance(gains, Path) or (isinstance(gains, str) and gains.endswith(".toml")):
        return load_gains(gains, robot, contacts)
    return preset_gains(robot, gains, contacts)


def with_stiffness_floor(
    gains: BalanceGains, m_bar_diagonal: np.ndarray, floor: float
) -> BalanceGains:
    """The gains with a joint-space stiffness floor on the M̄-weighted posture.

    The Lemma 2 posture's stiffness on joint j is about K̂_jj M̄_jj [N·m/rad] (M̄_j the
    centroidal joint inertia, Lemma 1): tiny on the light joints (the arms), which then absorb
    any torque error of the model by drifting away. The floor raises K̂_jj to
    max(K̂_jj, k_min / M̄_jj) so that every joint has at least k_min of stiffness at the
    desired posture. K̂ stays diagonal and positive definite, so Lemma 2's structure (and its
    guarantee at rest) is unchanged; only the gains differ.

    Args:
        gains: The M̄-weighted (``lemma2``/``default``) gains.
        m_bar_diagonal: diag M̄_j over the actuated joints at the desired posture, shape
            (na,) [kg·m²].
        floor: k_min [N·m/rad] (0: the gains unchanged).

    Raises:
        InvalidParameter: ``floor`` not finite and >= 0, or M̄'s diagonal not positive.
    """
    if not (isinstance(floor, int | float) and np.isfinite(floor) and floor >= 0):
        raise InvalidParameter("posture_stiffness_floor", floor, "must be a finite number >= 0")
    if floor == 0:
        return gains
    diagonal = np.asarray(m_bar_diagonal, dtype=float)
    if diagonal.shape != (gains.posture_kp.shape[0],) or not (diagonal > 0).all():
        raise InvalidParameter("m_bar_diagonal", diagonal, "must be positive, shape (na,)")
    kp = gains.posture_kp.copy()
    idx = np.diag_indices_from(kp)
    kp[idx] = np.maximum(kp[idx], floor / diagonal)
    return BalanceGains(gains.momentum, kp, gains.posture_kd, f"{gains.name}+floor({floor:g})")
