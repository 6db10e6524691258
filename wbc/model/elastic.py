"""Virtual elastic joints: lumped-mass flexible links and series-elastic joints.

URDF has no stiffness field, so wbc stores spring-damper parameters in extension elements of
its own namespace, one per passive joint, which plain Pinocchio and urdfdom ignore::

    <robot name="arm" xmlns:wbc="https://github.com/wbc-robotics/wbc/urdf">
      ...
      <wbc:elastic joint="link_seg1" stiffness="12.5" damping="0.0125" rest="0"/>
    </robot>

Units: stiffness [N·m/rad], damping [N·m·s/rad], rest [rad]. :func:`read_annotations` and
:func:`write_annotations` round-trip them.

Lumped-mass flexible links (Khalil & Gautier; Feliu)
----------------------------------------------------
A flexible link of length L is cut into N equal segments ``[(i−1)L/N, iL/N]``. A passive
revolute joint about each bending axis (and, optionally, the beam axis for torsion) sits at the
*midpoint* ``s_i = (i − ½) L/N`` of segment i, with stiffness ``k = N·EI/L`` (torsion:
``N·GJ/L``). The rigid bodies are the pieces of beam between consecutive joints: the first half
segment ``[0, s_1]`` stays rigidly attached to the root, body i spans ``[s_i, s_{i+1}]`` and the
last one ``[s_N, L]``; each carries exactly the mass and rotational inertia of the beam material
it spans (a slender rod: ``ρA·l`` at the centre of the span, ``ρA·l³/12`` about the transverse
axes, ``ρI_p·l`` about the beam axis), the last one the tip mass and inertia as well.

This is the midpoint rule for the beam's compliance: the static tip deflection under a tip
force F is ``F L³/(3EI) · (1 − 1/(4N²))`` and the natural frequencies converge to the
Euler–Bernoulli clamped–free ones at second order (measured: slope −2.0 over N = 4…32, first
frequency 0.36 % off at N = 8). Putting the first joint at the clamp with the same k is only
first order (≈ 10 % off at N = 8) and is not used. The rotary inertia of the cross-section is
neglected (Euler–Bernoulli), and so is the geometric stiffening by gravity.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from ..exceptions import (
    ConfigError,
    InvalidParameter,
    JointNotFound,
    LinkNotFound,
    require_number,
    require_positive,
)

if TYPE_CHECKING:
    from .robot import Robot

WBC_URDF_NAMESPACE = "https://github.com/wbc-robotics/wbc/urdf"


@dataclass(frozen=True)
class ElasticParams:
    """Spring-damper parameters of one passive joint.

    Attributes:
        stiffness: k [N·m/rad].
        damping: d [N·m·s/rad].
        rest: Rest angle [rad].
    """

    stiffness: float
    damping: float = 0.0
    rest: float = 0.0


def read_annotations(urdf: str) -> dict[str, ElasticParams]:
    """Read the ``<wbc:elastic>`` elements of a URDF.

    Args:
        urdf: URDF XML text.

    Returns:
        Parameters by joint name, in document order.

    Raises:
        ConfigError: An element misses ``joint`` or ``stiffness``, or has a non-numeric or
            negative value.
    """
    if "elastic" not in urdf:
        return {}
    try:
        root = ET.fromstring(urdf)
    except ET.ParseError as err:
        raise ConfigError(f"URDF is not valid XML: {err}") from err
    out: dict[str, ElasticParams] = {}
    for element in root.iter(f"{{{WBC_URDF_NAMESPACE}}}elastic"):
        joint = element.get("joint")
        if not joint:
            raise ConfigError("<wbc:elastic> without a joint attribute")
        try:
            params = ElasticParams(
                stiffness=float(element.attrib["stiffness"]),
                damping=float(element.get("damping", 0.0)),
                rest=float(element.get("rest", 0.0)),
            )
        except (KeyError, ValueError) as err:
            raise ConfigError(f"<wbc:elastic joint={joint!r}>: bad or missing {err}") from err
        if not (params.stiffness >= 0 and params.damping >= 0):
            raise ConfigError(f"<wbc:elastic joint={joint!r}>: stiffness and damping must be >= 0")
        out[joint] = params
    return out


def write_annotations(urdf: str, params: Mapping[str, ElasticParams]) -> str:
    """Return ``urdf`` with one ``<wbc:elastic>`` element per entry of ``params`` added.

    Existing annotations of the same joints are replaced.
    """
    ET.register_namespace("wbc", WBC_URDF_NAMESPACE)
    root = ET.fromstring(urdf)
    tag = f"{{{WBC_URDF_NAMESPACE}}}elastic"
    for element in list(root.iter(tag)):
        if element.get("joint") in params:
            root.remove(element)
    for joint, p in params.items():
        ET.SubElement(
            root,
            tag,
            {
                "joint": joint,
                "stiffness": repr(float(p.stiffness)),
                "damping": repr(float(p.damping)),
                "rest": repr(float(p.rest)),
            },
        )
    return ET.tostring(root, encoding="unicode")


# ------------------------------------------------------------------------------------ inputs


def _segment_count(value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        raise InvalidParameter("segments", value, "must be an integer >= 1")
    return int(value)


def _bending(name: str, value: Any) -> float | tuple[float, float]:
    """A scalar E·I (one bending axis) or a pair (two bending axes), each > 0."""
    if isinstance(value, (str, bytes)):
        raise InvalidParameter(name, value, "must be a number or a pair of numbers")
    if isinstance(value, (Sequence, np.ndarray)):
        values = list(value)
        if len(values) != 2:
            raise InvalidParameter(name, value, "must be a number or a pair of numbers")
        require_number(name, values[0]), require_number(name, values[1])
        return (require_positive(name, values[0]), require_positive(name, values[1]))
    require_number(name, value)
    return require_positive(name, value)


@dataclass(frozen=True)
class Beam:
    """A uniform Euler–Bernoulli beam, the material of a flexible link.

    The beam lies along its local x axis. A scalar ``EI`` bends it about its local z axis; a pair
    ``(EI_z, EI_y)`` bends it about local z and local y. ``GJ`` adds a torsion joint about local
    x per segment, which needs the axial mass moment ``polar_inertia_per_length``.

    Damping is stiffness-proportional (Rayleigh β): every joint gets ``d = β k``. Give either
    ``rayleigh_beta`` or ``damping_ratio`` ζ of the first mode; ζ is turned into
    ``β = 2ζ/ω₁`` with ω₁ the lowest natural frequency of the *discretized* clamped beam
    (its N segments, its own mass and the tip mass, nothing outboard), so that the model's first
    mode has exactly damping ratio ζ. Higher modes get ``ζ_i = β ω_i / 2``.

    Attributes:
        length: L [m].
        EI: Bending stiffness E·I [N·m²], scalar or pair (about local z, about local y).
        mass_per_length: ρA [kg/m].
        tip_mass: Point mass at the free end [kg].
        tip_inertia: Moment of inertia of the tip body about its centre, the same about every
            axis [kg·m²].
        GJ: Torsional stiffness G·J [N·m²], or None for no torsion joints.
        polar_inertia_per_length: ρ·I_p, mass moment of inertia per length about the beam axis
            [kg·m] (required with ``GJ``; used for the bodies' axial inertia otherwise too).
        rayleigh_beta: β [s], or None.
        damping_ratio: ζ of the first mode [-], or None.
        section: (width along local z, thickness along local y) [m], for visuals only.

    Raises:
        InvalidParameter: A non-positive length, stiffness or mass per length, a negative tip
            mass/inertia or damping, NaN/inf anywhere, both damping forms, or ``GJ`` without
            ``polar_inertia_per_length``; the message names the field.
    """

    length: float
    EI: float | tuple[float, float]
    mass_per_length: float
    tip_mass: float = 0.0
    tip_inertia: float = 0.0
    GJ: float | None = None
    polar_inertia_per_length: float | None = None
    rayleigh_beta: float | None = None
    damping_ratio: float | None = None
    section: tuple[float, float] | None = None

    def __post_init__(self) -> None:
        def put(name: str, value: Any) -> None:
            object.__setattr__(self, name, value)

        put("length", require_positive("length", require_number("length", self.length)))
        put("EI", _bending("EI", self.EI))
        put("mass_per_length", require_positive("mass_per_length", self.mass_per_length))
        for name in ("tip_mass", "tip_inertia"):
            put(
                name,
                require_positive(name, require_number(name, getattr(self, name)), allow_zero=True),
            )
        if self.GJ is not None:
            put("GJ", require_positive("GJ", require_number("GJ", self.GJ)))
        if self.polar_inertia_per_length is not None:
            value = require_number("polar_inertia_per_length", self.polar_inertia_per_length)
            put("polar_inertia_per_length", require_positive("polar_inertia_per_length", value))
        elif self.GJ is not None:
            raise InvalidParameter(
                "polar_inertia_per_length",
                None,
                "is required when GJ is given (the torsion joints need the axial inertia)",
            )
        for name in ("rayleigh_beta", "damping_ratio"):
            value = getattr(self, name)
            if value is not None:
                put(name, require_positive(name, require_number(name, value), allow_zero=True))
        if self.rayleigh_beta is not None and self.damping_ratio is not None:
            raise InvalidParameter(
                "damping_ratio",
                self.damping_ratio,
                "give rayleigh_beta or damping_ratio, not both",
            )
        if self.section is not None:
            if len(self.section) != 2:
                raise InvalidParameter("section", self.section, "must be (width, thickness)")
            put("section", tuple(require_positive("section", s) for s in self.section))

    @property
    def bending_stiffness(self) -> tuple[float, ...]:
        """E·I per bending axis (local z first, then local y) [N·m²]."""
        return self.EI if isinstance(self.EI, tuple) else (float(self.EI),)

    @property
    def mass(self) -> float:
        """Total mass ρA·L + tip mass [kg]."""
        return self.mass_per_length * self.length + self.tip_mass

    @classmethod
    def rectangular(
        cls,
        length: float,
        width: float,
        thickness: float,
        youngs_modulus: float,
        density: float,
        *,
        shear_modulus: float | None = None,
        both_axes: bool = False,
        tip_mass: float = 0.0,
        tip_inertia: float = 0.0,
        rayleigh_beta: float | None = None,
        damping_ratio: float | None = None,
    ) -> Beam:
        """A strip of rectangular cross-section: thickness along local y, width along local z.

        Bending about local z uses the weak axis, ``EI = E·w·t³/12``; with ``both_axes`` the
        strong axis ``E·t·w³/12`` (about local y) is added. ``shear_modulus`` adds torsion with
        ``J = w t³ (1/3 − 0.21 (t/w)(1 − (t/w)⁴/12))`` (Roark, t ≤ w) and
        ``ρI_p = ρ (w t³ + t w³)/12``.

        Args:
            length: L [m].
            width: w [m].
            thickness: t [m].
            youngs_modulus: E [Pa].
            density: ρ [kg/m³].
            shear_modulus: G [Pa], or None for no torsion.
            both_axes: Model bending about both transverse axes.
            tip_mass: See :class:`Beam` [kg].
            tip_inertia: See :class:`Beam` [kg·m²].
            rayleigh_beta: See :class:`Beam` [s].
            damping_ratio: See :class:`Beam` [-].
        """
        w = require_positive("width", require_number("width", width))
        t = require_positive("thickness", require_number("thickness", thickness))
        e = require_positive("youngs_modulus", require_number("youngs_modulus", youngs_modulus))
        rho = require_positive("density", require_number("density", density))
        weak = e * w * t**3 / 12.0
        ei: float | tuple[float, float] = (weak, e * t * w**3 / 12.0) if both_axes else weak
        gj = None
        if shear_modulus is not None:
            g = require_positive("shear_modulus", require_number("shear_modulus", shear_modulus))
            a, b = min(w, t), max(w, t)
            gj = g * b * a**3 * (1.0 / 3.0 - 0.21 * (a / b) * (1.0 - (a / b) ** 4 / 12.0))
        return cls(
            length=length,
            EI=ei,
            mass_per_length=rho * w * t,
            tip_mass=tip_mass,
            tip_inertia=tip_inertia,
            GJ=gj,
            polar_inertia_per_length=rho * (w * t**3 + t * w**3) / 12.0,
            rayleigh_beta=rayleigh_beta,
            damping_ratio=damping_ratio,
            section=(w, t),
        )


@dataclass(frozen=True)
class FlexibleLink:
    """Split a link of an existing URDF into N lumped segments (see the module docstring).

    The beam axis runs from the link origin to the origin of its single movable child joint;
    the link length L is that distance. The original link keeps the first half segment (and its
    visuals, collisions and the fixed child frames that lie on it); the child joint and the
    fixed frames further out are moved onto the segment that carries them.

    Mass: with a ``beam``, the link's own inertial is replaced by the beam's (ρA·L spread
    along the axis plus the tip mass at the child joint). Without one, the link's own mass m is
    spread uniformly along a line parallel to the axis through its centre of mass, so that the
    total mass and the centre of mass are kept exactly; each segment also gets its share of the
    link's rotational inertia, reduced by the spread's transverse inertia as far as it stays
    positive semi-definite (for a slender link the composite rigid-body inertia is then exact
    as well).

    Attributes:
        link: Name of the link to split.
        segments: N >= 1.
        EI: Bending stiffness [N·m²]: scalar (one bending axis, ``axis``) or pair (``axis`` and
            u × ``axis``). Exclusive with ``beam``.
        beam: Beam giving EI, GJ, mass and damping (its length must equal the link length).
        GJ: Torsional stiffness [N·m²] (adds a torsion joint about the link axis per segment).
        rayleigh_beta: Joint damping factor β [s]: d = β k.
        axis: First bending axis in the link frame, perpendicular to the link axis. Default: the
            child joint's axis made perpendicular to the link axis (bending in the plane the
            child joint moves in), or the link-frame axis closest to perpendicular.

    Raises:
        InvalidParameter: Bad segment count, both or neither of ``EI`` and ``beam``, or a bad
            number.
    """

    link: str
    segments: int
    EI: float | tuple[float, float] | None = None
    beam: Beam | None = None
    GJ: float | None = None
    rayleigh_beta: float = 0.0
    axis: tuple[float, float, float] | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.link, str):
            raise InvalidParameter("link", self.link, "must be a link name")
        object.__setattr__(self, "segments", _segment_count(self.segments))
        if (self.EI is None) == (self.beam is None):
            raise InvalidParameter("EI", self.EI, "give exactly one of EI and beam")
        if self.beam is not None:
            if not isinstance(self.beam, Beam):
                raise InvalidParameter("beam", self.beam, "must be a wbc.elastic.Beam")
            if self.GJ is not None or self.rayleigh_beta:
                raise InvalidParameter(
                    "beam", self.beam, "takes GJ and damping from the beam: give beam alone"
                )
        else:
            object.__setattr__(self, "EI", _bending("EI", self.EI))
        if self.GJ is not None:
            object.__setattr__(self, "GJ", require_positive("GJ", require_number("GJ", self.GJ)))
        beta = require_number("rayleigh_beta", self.rayleigh_beta)
        object.__setattr__(
            self, "rayleigh_beta", require_positive("rayleigh_beta", beta, allow_zero=True)
        )
        if self.axis is not None:
            a = np.asarray(self.axis, dtype=float).reshape(-1)
            if a.shape != (3,) or not np.all(np.isfinite(a)) or np.linalg.norm(a) < 1e-12:
                raise InvalidParameter("axis", self.axis, "must be a finite non-zero 3-vector")


@dataclass(frozen=True)
class SeriesElastic:
    """Make a revolute joint series-elastic (a flexible-joint model, Spong 1987).

    The named joint becomes the motor side: it now moves a rotor body ``<joint>_rotor`` (no
    mass, moment of inertia ``rotor_inertia`` about every axis, so that the mass matrix stays
    positive definite), and a passive revolute joint ``<joint>_elastic`` with the same axis
    joins the rotor to the original child link (the link side). Pinocchio 4.1's URDF parser
    reads no armature, hence the body.

    Attributes:
        joint: Name of a revolute or continuous joint.
        stiffness: k [N·m/rad].
        damping: d [N·m·s/rad].
        rotor_inertia: Reflected rotor inertia about the joint axis [kg·m²].

    Raises:
        InvalidParameter: Non-positive stiffness or rotor inertia, negative damping, NaN.
    """

    joint: str
    stiffness: float
    damping: float = 0.0
    rotor_inertia: float = 0.01

    def __post_init__(self) -> None:
        if not isinstance(self.joint, str):
            raise InvalidParameter("joint", self.joint, "must be a joint name")
        object.__setattr__(
            self,
            "stiffness",
            require_positive("stiffness", require_number("stiffness", self.stiffness)),
        )
        object.__setattr__(
            self,
            "damping",
            require_positive("damping", require_number("damping", self.damping), allow_zero=True),
        )
        value = require_number("rotor_inertia", self.rotor_inertia)
        object.__setattr__(self, "rotor_inertia", require_positive("rotor_inertia", value))

    @property
    def elastic_joint(self) -> str:
        """Name of the added passive joint."""
        return f"{self.joint}_elastic"


# ------------------------------------------------------------------------------- lumped chain
@dataclass
class _Body:
    name: str
    mass: float = 0.0
    com: np.ndarray = field(default_factory=lambda: np.zeros(3))  # body frame [m]
    inertia: np.ndarray = field(default_factory=lambda: np.zeros((3, 3)))  # about the CoM
    box: tuple[np.ndarray, np.ndarray] | None = None  # visual (size, centre) [m]


@dataclass
class _Joint:
    name: str
    type: str
    parent: str
    child: str
    xyz: np.ndarray
    rotation: np.ndarray = field(default_factory=lambda: np.eye(3))
    axis: np.ndarray | None = None
    limit: tuple[float, float, float, float] | None = None  # lower, upper, effort, velocity


_PASSIVE_LIMIT = (-math.pi, math.pi, 0.0, 100.0)
_Share = tuple[float, np.ndarray, np.ndarray]  # mass, CoM, inertia about the CoM


def _segment_spans(length: float, n: int) -> tuple[np.ndarray, list[tuple[float, float]]]:
    """Joint positions s_i = (i − ½)L/N and the spans of the N + 1 rigid pieces."""
    s = (np.arange(n) + 0.5) * (length / n)
    ends = [0.0, *s.tolist(), length]
    return s, [(ends[i], ends[i + 1]) for i in range(n + 1)]


def _combine(a: _Share, b: _Share) -> _Share:
    """Mass, CoM and inertia about the CoM of two rigid pieces expressed in one frame."""
    (m1, c1, i1), (m2, c2, i2) = a, b
    m = m1 + m2
    if m <= 0.0:
        return 0.0, np.zeros(3), i1 + i2
    c = (m1 * c1 + m2 * c2) / m
    total = i1 + i2
    for mi, ci in ((m1, c1), (m2, c2)):
        d = ci - c
        total = total + mi * (float(d @ d) * np.eye(3) - np.outer(d, d))
    return m, c, total


def _rod_shares(
    u: np.ndarray, mass_per_length: float, polar: float
) -> Callable[[list[tuple[float, float]]], list[_Share]]:
    """Pieces of a uniform slender rod along u, in the frame of the rod's root."""
    axial = np.outer(u, u)

    def shares(spans: list[tuple[float, float]]) -> list[_Share]:
        out = []
        for a, b in spans:
            length = b - a
            m = mass_per_length * length
            inertia = polar * length * axial + m * length**2 / 12.0 * (np.eye(3) - axial)
            out.append((m, 0.5 * (a + b) * u, inertia))
        return out

    return shares


def _spread_shares(
    u: np.ndarray, length: float, mass: float, com: np.ndarray, inertia: np.ndarray
) -> Callable[[list[tuple[float, float]]], list[_Share]]:
    """A rigid link's mass spread uniformly along the line through its CoM parallel to u."""

    def shares(spans: list[tuple[float, float]]) -> list[_Share]:
        w = np.array([(b - a) / length for a, b in spans])
        offset = np.array([0.5 * (a + b) for a, b in spans]) - 0.5 * length
        variance = float(w @ offset**2)
        transverse = mass * variance * (np.eye(3) - np.outer(u, u))
        scale = 1.0
        if np.linalg.eigvalsh(inertia - transverse).min() < -1e-12 * np.trace(inertia):
            lo, hi = 0.0, 1.0  # the largest reduction that keeps the inertia PSD
            for _ in range(50):
                mid = 0.5 * (lo + hi)
                ok = np.linalg.eigvalsh(inertia - mid * transverse).min() >= 0.0
                lo, hi = (mid, hi) if ok else (lo, mid)
            scale = lo
        reduced = inertia - scale * transverse
        return [(wi * mass, com + oi * u, wi * reduced) for wi, oi in zip(w, offset, strict=True)]

    return shares


def _lumped_chain(
    prefix: str,
    root: str,
    u: np.ndarray,
    length: float,
    segments: int,
    axes: Sequence[tuple[str, np.ndarray, float]],
    beta: float,
    shares: Callable[[list[tuple[float, float]]], list[_Share]],
    tip: _Share | None = None,
    section: tuple[float, float] | None = None,
) -> tuple[_Share, list[_Body], list[_Joint], dict[str, ElasticParams], str, float]:
    """The bodies and passive joints of a lumped flexible link hanging from ``root``.

    Every body frame is parallel to the root frame and sits at its joint, s_i·u. Joint i has one
    revolute joint per entry of ``axes`` (tag, axis in the root frame, E·I or G·J), chained
    through massless links at the same point.

    Returns:
        The root's piece, the new bodies and joints, their spring parameters, the name of the
        last body and the arc length s_N of its frame.
    """
    s, spans = _segment_spans(length, segments)
    pieces = shares(spans)
    bodies: list[_Body] = []
    joints: list[_Joint] = []
    params: dict[str, ElasticParams] = {}
    parent, parent_s = root, 0.0
    for i in range(1, segments + 1):
        body = f"{prefix}_seg{i}"
        for a, (tag, axis, modulus) in enumerate(axes):
            name = f"{prefix}_flex{i}_{tag}"
            child = body if a == len(axes) - 1 else f"{name}_link"
            xyz = (s[i - 1] - parent_s) * u if a == 0 else np.zeros(3)
            joints.append(_Joint(name, "revolute", parent, child, xyz, np.eye(3), axis))
            joints[-1].limit = _PASSIVE_LIMIT
            if child != body:
                bodies.append(_Body(child))
            k = segments * modulus / length
            params[name] = ElasticParams(stiffness=k, damping=beta * k, rest=0.0)
            parent = child
        parent_s = float(s[i - 1])
        piece = pieces[i]
        if i == segments and tip is not None:
            piece = _combine(piece, tip)
        m, com, inertia = piece
        box = None
        if section is not None:
            lo, hi = spans[i]
            box = (np.array([hi - lo, section[1], section[0]]), (0.5 * (lo + hi) - s[i - 1]) * u)
        bodies.append(_Body(body, m, com - parent_s * u, inertia, box))
    return pieces[0], bodies, joints, params, f"{prefix}_seg{segments}", parent_s


def _first_mode_rate(beam: Beam, segments: int) -> float:
    """ω₁ [rad/s] of the beam's discretized clamped-free model (straight, so axes decouple)."""
    s, spans = _segment_spans(beam.length, segments)
    rho_a = beam.mass_per_length
    polar = beam.polar_inertia_per_length or 0.0
    pieces = []  # (mass, centre, transverse inertia, axial inertia) of bodies 1..N
    for i, (a, b) in enumerate(spans[1:], start=1):
        length = b - a
        parts = [(rho_a * length, 0.5 * (a + b), rho_a * length**3 / 12.0, polar * length)]
        if i == segments:
            parts.append((beam.tip_mass, beam.length, beam.tip_inertia, beam.tip_inertia))
        pieces.append(parts)
    moduli = [(ei, False) for ei in beam.bending_stiffness]
    if beam.GJ is not None:
        moduli.append((beam.GJ, True))
    rates = []
    for modulus, torsion in moduli:
        mass_matrix = np.zeros((segments, segments))
        for j, parts in enumerate(pieces):
            for m, x, i_t, i_a in parts:
                if torsion:
                    mass_matrix[: j + 1, : j + 1] += i_a
                else:
                    r = x - s[: j + 1]
                    mass_matrix[: j + 1, : j + 1] += m * np.outer(r, r) + i_t
        chol = np.linalg.cholesky(mass_matrix)
        inv = np.linalg.inv(chol)
        k = segments * modulus / beam.length
        rates.append(math.sqrt(float(np.linalg.eigvalsh(k * inv @ inv.T).min())))
    return min(rates)


def _beam_beta(beam: Beam, segments: int) -> float:
    if beam.rayleigh_beta is not None:
        return float(beam.rayleigh_beta)
    if beam.damping_ratio is not None:
        return 2.0 * float(beam.damping_ratio) / _first_mode_rate(beam, segments)
    return 0.0


def _beam_axes(beam: Beam, axes: Sequence[np.ndarray], u: np.ndarray) -> list:
    moduli = beam.bending_stiffness
    out = [(("bend", "bend2")[i], axes[i], ei) for i, ei in enumerate(moduli)]
    if beam.GJ is not None:
        out.append(("twist", u, float(beam.GJ)))
    return out


def _tip_share(beam: Beam, u: np.ndarray) -> _Share | None:
    if beam.tip_mass == 0.0 and beam.tip_inertia == 0.0:
        return None
    return beam.tip_mass, beam.length * u, beam.tip_inertia * np.eye(3)


# ----------------------------------------------------------------------------- URDF writing
def _fmt(values: Any) -> str:
    return " ".join(repr(float(v)) for v in np.asarray(values, dtype=float).reshape(-1))


def _transform(xyz: np.ndarray, rotation: np.ndarray | None = None) -> np.ndarray:
    t = np.eye(4)
    if rotation is not None:
        t[:3, :3] = rotation
    t[:3, 3] = xyz
    return t


def _to_yourdfpy(name: str, bodies: Sequence[_Body], joints: Sequence[_Joint]) -> str:
    """Serialize with yourdfpy (which drops the ``wbc:`` annotations, added afterwards)."""
    import yourdfpy

    steel = yourdfpy.Material(
        name="steel", color=yourdfpy.Color(rgba=np.array([0.6, 0.6, 0.65, 1]))
    )
    links = []
    for b in bodies:
        inertial = None
        if b.mass > 0.0 or np.any(b.inertia):
            inertial = yourdfpy.Inertial(
                origin=_transform(b.com), mass=float(b.mass), inertia=np.array(b.inertia)
            )
        visuals = []
        if b.box is not None:
            size, centre = b.box
            visuals.append(
                yourdfpy.Visual(
                    name=f"{b.name}_visual",
                    origin=_transform(centre),
                    geometry=yourdfpy.Geometry(box=yourdfpy.Box(size=np.array(size))),
                    material=steel,
                )
            )
        links.append(yourdfpy.Link(name=b.name, inertial=inertial, visuals=visuals))
    out = []
    for j in joints:
        limit = None
        if j.limit is not None:
            lower, upper, effort, velocity = j.limit
            limit = yourdfpy.Limit(effort=effort, velocity=velocity, lower=lower, upper=upper)
        out.append(
            yourdfpy.Joint(
                name=j.name,
                type=j.type,
                parent=j.parent,
                child=j.child,
                origin=_transform(j.xyz, j.rotation),
                axis=None if j.axis is None else np.array(j.axis, dtype=float),
                limit=limit,
            )
        )
    robot = yourdfpy.Robot(name=name, links=links, joints=out)
    urdf = yourdfpy.URDF(robot=robot, build_scene_graph=False, load_meshes=False)
    return urdf.write_xml_string().decode()


def _finish(urdf: str, params: Mapping[str, ElasticParams]) -> str:
    """Add the annotations and indent, deterministically (so the shipped file can be compared)."""
    root = ET.fromstring(write_annotations(urdf, params))
    ET.indent(root, space="  ")
    return '<?xml version="1.0"?>\n' + ET.tostring(root, encoding="unicode") + "\n"


_PLANES = {
    # beam-frame rotation in the world: its local z (the first bending axis) is world z for
    # "horizontal" (gravity does not load the joints) and world y for "vertical".
    "horizontal": np.eye(3),
    "vertical": np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]]),
}


def _beam_parts(
    beam: Beam, segments: int, prefix: str, root: str
) -> tuple[list[_Body], list[_Joint], dict[str, ElasticParams], str, float]:
    ex, ey, ez = np.eye(3)
    s, _ = _segment_spans(beam.length, segments)
    piece0, bodies, joints, params, last, last_s = _lumped_chain(
        prefix,
        root,
        ex,
        beam.length,
        segments,
        _beam_axes(beam, [ez, ey], ex),
        _beam_beta(beam, segments),
        _rod_shares(ex, beam.mass_per_length, beam.polar_inertia_per_length or 0.0),
        _tip_share(beam, ex),
        beam.section,
    )
    m, com, inertia = piece0
    box = None
    if beam.section is not None:
        box = (np.array([s[0], beam.section[1], beam.section[0]]), 0.5 * s[0] * ex)
    root_body = _Body(root, m, com, inertia, box)
    tip = f"{prefix}_tip"
    bodies = [root_body, *bodies, _Body(tip)]
    joints.append(_Joint(f"{tip}_joint", "fixed", last, tip, (beam.length - last_s) * ex))
    return bodies, joints, params, last, last_s


def cantilever_urdf(
    beam: Beam, segments: int, *, plane: str = "horizontal", name: str = "cantilever"
) -> str:
    """URDF text of a beam clamped at the world origin, along world x.

    Links: ``clamp`` (the fixed root), ``beam_seg0`` (the clamped half segment, merged into
    the root by Pinocchio), ``beam_seg1`` … ``beam_segN``, and the frame ``beam_tip`` at the
    free end. Joints ``beam_flex<i>_bend`` (``_bend2``, ``_twist``) carry the annotations.

    Args:
        beam: The beam.
        segments: N >= 1.
        plane: ``"horizontal"``: the first bending axis is world z, so gravity does not load the
            joints; ``"vertical"``: it is world y (the beam sags under gravity).
        name: Robot name.

    Raises:
        InvalidParameter: Bad ``beam``, ``segments`` or ``plane``.
    """
    if not isinstance(beam, Beam):
        raise InvalidParameter("beam", beam, "must be a wbc.elastic.Beam")
    segments = _segment_count(segments)
    if plane not in _PLANES:
        raise InvalidParameter("plane", plane, f"must be one of {sorted(_PLANES)}")
    bodies, joints, params, _, _ = _beam_parts(beam, segments, "beam", "beam_seg0")
    clamp = _Joint("clamp_joint", "fixed", "clamp", "beam_seg0", np.zeros(3), _PLANES[plane])
    text = _to_yourdfpy(name, [_Body("clamp"), *bodies], [clamp, *joints])
    return _finish(text, params)


def cantilever(
    beam: Beam,
    segments: int,
    *,
    plane: str = "horizontal",
    name: str = "cantilever",
    geometry: bool = False,
) -> Robot:
    """A fixed-base robot made of one clamped lumped beam (see :func:`cantilever_urdf`).

    All its joints are elastic (``robot.na == 0``); ``robot.q0`` is the straight beam. The
    clamped half segment belongs to the root, so ``robot.mass`` (Pinocchio's total mass of
    the moving bodies) is ``beam.mass − ρA·L/(2N)``.

    Args:
        beam: The beam.
        segments: N >= 1.
        plane: ``"horizontal"`` (default, bending about world z) or ``"vertical"``.
        name: Robot name.
        geometry: Build the (box) visual and collision models.
    """
    from .loading import build_robot

    urdf = cantilever_urdf(beam, segments, plane=plane, name=name)
    return build_robot(urdf, name=name, floating_base=False, geometry=geometry)


def flexible_arm_urdf(
    *,
    length: float = 1.0,
    width: float = 0.02,
    thickness: float = 0.002,
    youngs_modulus: float = 210e9,
    density: float = 7850.0,
    tip_mass: float = 0.3,
    segments: int = 8,
    hub_inertia: float = 0.05,
    hub_mass: float = 1.0,
    hub_effort: float = 10.0,
    hub_velocity: float = 10.0,
    damping_ratio: float = 0.01,
    name: str = "flexible_arm",
) -> str:
    """URDF text of a hub-driven single flexible link (the shipped ``urdf/flexible_arm.urdf``).

    A steel strip (default 1 m × 20 mm × 2 mm, E = 210 GPa, ρ = 7850 kg/m³) is clamped to a hub
    that turns about world z (joint ``hub``, actuated, ±π rad, effort ``hub_effort``). The strip
    stands on edge: its 2 mm thickness is horizontal (local y) and its 20 mm width vertical
    (local z), so it bends about z, in the horizontal plane, on its weak axis
    (EI = E·w·t³/12 = 2.8 N·m²), while gravity acts on the strong axis (100× stiffer), which
    is modelled rigid. Its N segments give joints ``arm_flex<i>_bend``; the tip mass sits at the
    free end, frame ``arm_tip``. The hub body: ``hub_mass`` on the axis with inertia
    diag(I/2, I/2, I) about its centre, I = ``hub_inertia`` (0.05 kg·m²: a 1 kg disc of radius
    0.32 m, an eighth of the strip's and tip's inertia about the hub axis, 0.105 + 0.3 kg·m²).
    Damping: ζ = ``damping_ratio`` on the first clamped-beam mode (Rayleigh β, see
    :class:`Beam`).

    Returns:
        URDF text with ``<wbc:elastic>`` annotations.
    """
    beam = Beam.rectangular(
        length, width, thickness, youngs_modulus, density,
        tip_mass=tip_mass, damping_ratio=damping_ratio,
    )  # fmt: skip
    segments = _segment_count(segments)
    i_hub = require_positive("hub_inertia", require_number("hub_inertia", hub_inertia))
    m_hub = require_positive("hub_mass", require_number("hub_mass", hub_mass), allow_zero=True)
    effort = require_positive("hub_effort", require_number("hub_effort", hub_effort))
    velocity = require_positive("hub_velocity", require_number("hub_velocity", hub_velocity))
    bodies, joints, params, _, _ = _beam_parts(beam, segments, "arm", "arm_seg0")
    hub_body = _Body("hub_link", m_hub, np.zeros(3), np.diag([i_hub / 2, i_hub / 2, i_hub]))
    hub = _Joint("hub", "revolute", "base", "hub_link", np.zeros(3), axis=np.array([0, 0, 1.0]))
    hub.limit = (-math.pi, math.pi, effort, velocity)
    mount = _Joint("arm_mount", "fixed", "hub_link", "arm_seg0", np.zeros(3))
    text = _to_yourdfpy(name, [_Body("base"), hub_body, *bodies], [hub, mount, *joints])
    return _finish(text, params)


# ------------------------------------------------------------------ editing an existing URDF
def _rpy_matrix(rpy: np.ndarray) -> np.ndarray:
    """URDF fixed-axis roll-pitch-yaw: R = Rz(y) Ry(p) Rx(r)."""
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = (math.cos(r), math.sin(r), math.cos(p), math.sin(p),
                              math.cos(y), math.sin(y))  # fmt: skip
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def _vector(element: ET.Element | None, attribute: str, default: str) -> np.ndarray:
    text = default if element is None else element.get(attribute, default)
    try:
        values = np.array([float(x) for x in text.split()])
    except ValueError as err:
        raise ConfigError(
            f"bad {attribute}={text!r} in <{element.tag if element is not None else ''}>"
        ) from err
    if values.shape != (3,):
        raise ConfigError(f"{attribute}={text!r} must have three numbers")
    return values


def _origin(joint: ET.Element) -> tuple[np.ndarray, np.ndarray]:
    origin = joint.find("origin")
    return _vector(origin, "xyz", "0 0 0"), _vector(origin, "rpy", "0 0 0")


def _set_xyz(joint: ET.Element, xyz: np.ndarray) -> None:
    origin = joint.find("origin")
    if origin is None:
        origin = ET.SubElement(joint, "origin", {"rpy": "0 0 0"})
    origin.set("xyz", _fmt(xyz))


def _link_element(body: _Body) -> ET.Element:
    link = ET.Element("link", {"name": body.name})
    if body.mass > 0.0 or np.any(body.inertia):
        inertial = ET.SubElement(link, "inertial")
        ET.SubElement(inertial, "origin", {"xyz": _fmt(body.com), "rpy": "0 0 0"})
        ET.SubElement(inertial, "mass", {"value": repr(float(body.mass))})
        i = body.inertia
        ET.SubElement(
            inertial,
            "inertia",
            {
                key: repr(float(i[r, c]))
                for key, (r, c) in {
                    "ixx": (0, 0), "ixy": (0, 1), "ixz": (0, 2),
                    "iyy": (1, 1), "iyz": (1, 2), "izz": (2, 2),
                }.items()
            },
        )  # fmt: skip
    return link


def _joint_element(joint: _Joint) -> ET.Element:
    element = ET.Element("joint", {"name": joint.name, "type": joint.type})
    ET.SubElement(element, "origin", {"xyz": _fmt(joint.xyz), "rpy": "0 0 0"})
    ET.SubElement(element, "parent", {"link": joint.parent})
    ET.SubElement(element, "child", {"link": joint.child})
    if joint.axis is not None:
        ET.SubElement(element, "axis", {"xyz": _fmt(joint.axis)})
    if joint.limit is not None:
        lower, upper, effort, velocity = joint.limit
        ET.SubElement(
            element,
            "limit",
            {"lower": repr(lower), "upper": repr(upper), "effort": repr(effort),
             "velocity": repr(velocity)},
        )  # fmt: skip
    return element


def _parent_of(joint: ET.Element) -> str:
    parent = joint.find("parent")
    return "" if parent is None else parent.get("link", "")


def _link_inertial(link: ET.Element) -> _Share:
    """Mass, CoM and inertia about the CoM of a URDF link, in the link frame."""
    inertial = link.find("inertial")
    if inertial is None:
        return 0.0, np.zeros(3), np.zeros((3, 3))
    mass_el = inertial.find("mass")
    mass = float(mass_el.get("value", "0")) if mass_el is not None else 0.0
    origin = inertial.find("origin")
    com = _vector(origin, "xyz", "0 0 0")
    rotation = _rpy_matrix(_vector(origin, "rpy", "0 0 0"))
    i = inertial.find("inertia")
    get = (lambda k: float(i.get(k, "0"))) if i is not None else (lambda k: 0.0)
    tensor = np.array(
        [
            [get("ixx"), get("ixy"), get("ixz")],
            [get("ixy"), get("iyy"), get("iyz")],
            [get("ixz"), get("iyz"), get("izz")],
        ]
    )
    return mass, com, rotation @ tensor @ rotation.T


def _set_inertial(link: ET.Element, share: _Share) -> None:
    old = link.find("inertial")
    if old is not None:
        link.remove(old)
    new = _link_element(_Body(link.get("name", ""), *share)).find("inertial")
    if new is not None:
        link.insert(0, new)


def _apply_series_elastic(root: ET.Element, add: SeriesElastic) -> dict[str, ElasticParams]:
    joints = {j.get("name", ""): j for j in root.findall("joint")}
    links = {link.get("name", "") for link in root.findall("link")}
    element = joints.get(add.joint)
    if element is None:
        raise JointNotFound(add.joint, joints)
    kind = element.get("type")
    if kind not in ("revolute", "continuous"):
        raise InvalidParameter(
            "joint", add.joint, f"is a {kind} joint; series elasticity needs a revolute one"
        )
    rotor, passive = f"{add.joint}_rotor", add.elastic_joint
    if passive in joints or rotor in links:
        raise InvalidParameter("joint", add.joint, "already has a series-elastic joint")
    child = element.find("child")
    if child is None:
        raise ConfigError(f"joint {add.joint!r} has no <child>")
    link_side = child.get("link", "")
    child.set("link", rotor)
    axis = _vector(element.find("axis"), "xyz", "1 0 0")
    root.append(_link_element(_Body(rotor, 0.0, np.zeros(3), add.rotor_inertia * np.eye(3))))
    new = _Joint(passive, "revolute", rotor, link_side, np.zeros(3), axis=axis)
    new.limit = _PASSIVE_LIMIT
    root.append(_joint_element(new))
    return {passive: ElasticParams(add.stiffness, add.damping, 0.0)}


def _bending_axes(add: FlexibleLink, u: np.ndarray, child_axis: np.ndarray) -> list[np.ndarray]:
    if add.axis is not None:
        first = np.asarray(add.axis, dtype=float)
        first = first / np.linalg.norm(first)
        if abs(float(first @ u)) > 1e-6:
            raise InvalidParameter(
                "axis", add.axis, f"must be perpendicular to the link axis {u.round(6).tolist()}"
            )
    else:
        first = child_axis - float(child_axis @ u) * u
        if np.linalg.norm(first) < 1e-6:
            first = np.eye(3)[int(np.argmin(np.abs(u)))]
            first = first - float(first @ u) * u
        first = first / np.linalg.norm(first)
    return [first, np.cross(u, first)]


def _apply_flexible_link(root: ET.Element, add: FlexibleLink) -> dict[str, ElasticParams]:
    links = {link.get("name", ""): link for link in root.findall("link")}
    link = links.get(add.link)
    if link is None:
        raise LinkNotFound(add.link, links)
    children = [j for j in root.findall("joint") if _parent_of(j) == add.link]
    movable = [j for j in children if j.get("type") != "fixed"]
    if len(movable) != 1:
        names = [j.get("name") for j in movable]
        raise InvalidParameter(
            "link", add.link, f"must have exactly one movable child joint; it has {names}"
        )
    child = movable[0]
    xyz, rpy = _origin(child)
    length = float(np.linalg.norm(xyz))
    if length < 1e-9:
        raise InvalidParameter(
            "link", add.link, "its child joint sits at the link origin: no length to split"
        )
    u = xyz / length
    child_axis = _rpy_matrix(rpy) @ _vector(child.find("axis"), "xyz", "1 0 0")
    bend = _bending_axes(add, u, child_axis)
    n = add.segments
    if add.beam is not None:
        beam = add.beam
        if abs(beam.length - length) > 1e-6 * max(1.0, length):
            raise InvalidParameter(
                "beam.length", beam.length, f"must equal the length of {add.link!r}, {length!r} m"
            )
        axes = _beam_axes(beam, bend, u)
        beta = _beam_beta(beam, n)
        shares = _rod_shares(u, beam.mass_per_length, beam.polar_inertia_per_length or 0.0)
        tip = _tip_share(beam, u)
    else:
        ei = add.EI if isinstance(add.EI, tuple) else (float(add.EI or 0.0),)
        axes = [(("bend", "bend2")[i], bend[i], e) for i, e in enumerate(ei)]
        if add.GJ is not None:
            axes.append(("twist", u, float(add.GJ)))
        beta = float(add.rayleigh_beta)
        mass, com, inertia = _link_inertial(link)
        if mass <= 0.0:
            raise InvalidParameter("link", add.link, "has no mass to spread: give a beam")
        shares = _spread_shares(u, length, mass, com, inertia)
        tip = None
    prefix = add.link
    taken = set(links) | {j.get("name", "") for j in root.findall("joint")}
    piece0, bodies, joints, params, _, _ = _lumped_chain(
        prefix, add.link, u, length, n, axes, beta, shares, tip
    )
    clash = sorted(taken & ({b.name for b in bodies} | {j.name for j in joints}))
    if clash:
        raise InvalidParameter("link", add.link, f"the new names {clash} are already used")
    _set_inertial(link, piece0)
    for body in bodies:
        root.append(_link_element(body))
    for joint in joints:
        root.append(_joint_element(joint))
    s, _ = _segment_spans(length, n)
    body_names = [add.link, *(f"{prefix}_seg{i}" for i in range(1, n + 1))]
    body_s = [0.0, *s.tolist()]
    for joint_el in children:  # re-hang the child joint and the fixed frames further out
        xyz_j, _ = _origin(joint_el)
        if joint_el is child:
            index = n
        else:
            along = float(xyz_j @ u)
            index = max(i for i, si in enumerate(body_s) if si <= along + 1e-12)
        if index == 0:
            continue
        parent = joint_el.find("parent")
        if parent is not None:
            parent.set("link", body_names[index])
        _set_xyz(joint_el, xyz_j - body_s[index] * u)
    return params


def add_elasticity(urdf: str, additions: Sequence[SeriesElastic | FlexibleLink]) -> str:
    """Apply elastic additions (series-elastic joints, flexible links) to URDF text.

    Each addition edits the XML in turn (with :mod:`xml.etree`, so meshes, sensors and Gazebo
    tags survive) and annotates its passive joints with ``<wbc:elastic>``, so that
    :func:`wbc.model.loading.build_robot` marks them passive.

    Args:
        urdf: URDF XML text.
        additions: :class:`SeriesElastic` and :class:`FlexibleLink` items.

    Returns:
        The new URDF text.

    Raises:
        JointNotFound: A :class:`SeriesElastic` names a joint not in the URDF.
        LinkNotFound: A :class:`FlexibleLink` names a link not in the URDF.
        InvalidParameter: An addition is of an unknown type, or does not fit the link/joint.
        ConfigError: The URDF is not valid XML.
    """
    ET.register_namespace("wbc", WBC_URDF_NAMESPACE)
    try:
        root = ET.fromstring(urdf)
    except ET.ParseError as err:
        raise ConfigError(f"URDF is not valid XML: {err}") from err
    params: dict[str, ElasticParams] = {}
    for add in additions:
        if isinstance(add, SeriesElastic):
            params.update(_apply_series_elastic(root, add))
        elif isinstance(add, FlexibleLink):
            params.update(_apply_flexible_link(root, add))
        else:
            raise InvalidParameter(
                "additions", add, "items must be wbc.elastic.SeriesElastic or FlexibleLink"
            )
    return write_annotations(ET.tostring(root, encoding="unicode"), params)
