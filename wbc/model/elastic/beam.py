"""The material of a flexible link: a uniform Euler–Bernoulli beam, and its input checks."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ...exceptions import (
    InvalidParameter,
    require_number,
    require_positive,
)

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
