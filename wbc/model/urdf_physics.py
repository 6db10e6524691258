"""Physical consistency of the links' masses and inertias in a URDF, checked at load.

Pinocchio's URDF parser drops a link whose mass or inertia does not parse as a finite number
(with a message on stderr) and accepts a negative mass, which then fails far away (a
standing solver that does not converge). :func:`check_link_inertias` reads every
``<inertial>`` first and refuses, naming the link:

* a mass that is not a finite number >= 0 [kg] (0 is allowed: URDFs give frame-only links,
  such as iCub's ``l_sole``, a zero mass);
* an inertia entry that is not a finite number [kg·m²];
* a rotational inertia (about the CoM, in the ``<inertial>`` frame) that is not positive
  semidefinite, or whose principal moments I₁ ≤ I₂ ≤ I₃ break the triangle inequality
  I₁ + I₂ ≥ I₃ (every rigid body has I₃ = ∫(x² + y²) dm ≤ ∫(x² + z²) + (y² + z²) dm).

Zero principal moments stay allowed (point masses, as the shipped iCub and Talos have), and so
does a rotational inertia without mass (the series-elastic rotors of :mod:`wbc.model.elastic`,
whose mass is counted in the link that carries them). The
comparisons carry a tolerance of 1e-9 of the trace plus 1e-12 kg·m², far above the
round-off of the 6-to-8-digit values URDFs are written with (the shipped models' worst
residual is 3e-20 kg·m²) and far below any real body's moments (a 1 g, 1 mm bead has 4e-10).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import numpy as np

from ..exceptions import ConfigError

_ENTRIES = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
_RELATIVE, _ABSOLUTE = 1e-9, 1e-12


def _number(text: str | None, link: str, what: str, where: str) -> float:
    try:
        value = float(text) if text is not None else 0.0
    except ValueError:
        value = math.nan
    if not math.isfinite(value):
        raise ConfigError(
            f"link {link!r}: {what} must be a finite number, got {text!r}", where, key=link
        )
    return value


def check_link_inertias(urdf: str, where: str = "") -> None:
    """Refuse a URDF with a link whose mass or inertia is not physical (module docstring).

    Args:
        urdf: URDF XML text.
        where: The robot or file, for messages.

    Raises:
        ConfigError: The XML does not parse, or a link's mass or inertia is invalid; the
            message and ``key`` name the link.
    """
    try:
        root = ET.fromstring(urdf)
    except ET.ParseError as err:
        raise ConfigError(f"the URDF is not valid XML: {err}", where) from None
    for link in root.iter("link"):
        name = link.get("name", "?")
        inertial = link.find("inertial")
        if inertial is None:
            continue
        mass_el = inertial.find("mass")
        mass = _number(None if mass_el is None else mass_el.get("value"), name, "mass", where)
        if mass < 0:
            raise ConfigError(f"link {name!r}: mass {mass:g} kg is negative", where, key=name)
        inertia_el = inertial.find("inertia")
        values = {
            k: _number(None if inertia_el is None else inertia_el.get(k), name, k, where)
            for k in _ENTRIES
        }
        matrix = np.array(
            [
                [values["ixx"], values["ixy"], values["ixz"]],
                [values["ixy"], values["iyy"], values["iyz"]],
                [values["ixz"], values["iyz"], values["izz"]],
            ]
        )
        moments = np.linalg.eigvalsh(matrix)  # ascending
        tol = _RELATIVE * abs(float(np.trace(matrix))) + _ABSOLUTE
        shown = ", ".join(f"{m:.6g}" for m in moments)
        if moments[0] < -tol:
            raise ConfigError(
                f"link {name!r}: inertia is not positive semidefinite (principal moments "
                f"{shown} kg·m²)",
                where,
                key=name,
            )
        if moments[0] + moments[1] < moments[2] - tol:
            raise ConfigError(
                f"link {name!r}: principal moments {shown} kg·m² break the triangle "
                "inequality I1 + I2 >= I3 (no rigid body has them)",
                where,
                key=name,
            )
