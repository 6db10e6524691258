"""Elastic additions to an existing robot: a flexible link, a series-elastic joint."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ...exceptions import (
    InvalidParameter,
    require_number,
    require_positive,
)
from ..annotations import ElasticParams
from .beam import Beam, _bending, _segment_count
from .editing import apply_flexible_link, apply_series_elastic

if TYPE_CHECKING:
    import yourdfpy


@dataclass(frozen=True)
class FlexibleLink:
    """Split a link of an existing URDF into N lumped segments (:mod:`.lumping`).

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

    def apply(self, robot: yourdfpy.Robot) -> dict[str, ElasticParams]:
        """Edit a URDF robot in place (:func:`wbc.model.urdf.edit_urdf`).

        Returns:
            The annotations of the added passive joints.

        Raises:
            LinkNotFound: ``link`` is not in the robot.
            InvalidParameter: The link does not fit (no single movable child, no length, no
                mass without a beam, a beam of another length, names already taken).
        """
        return apply_flexible_link(robot, self)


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

    def apply(self, robot: yourdfpy.Robot) -> dict[str, ElasticParams]:
        """Edit a URDF robot in place (:func:`wbc.model.urdf.edit_urdf`).

        Returns:
            The annotation of the added passive joint.

        Raises:
            JointNotFound: ``joint`` is not in the robot.
            InvalidParameter: It is not revolute, or already series-elastic.
        """
        return apply_series_elastic(robot, self)
