"""Reading and writing URDF: yourdfpy holds the document, one function formats its numbers.

Every URDF that wbc writes goes through :func:`write_urdf`: a ``yourdfpy.Robot`` is serialized
by yourdfpy, wbc's own extension elements (the ``<wbc:elastic>`` annotations, which yourdfpy
does not model) are added to the text, and the result is indented. An existing URDF to edit is
read by :func:`read_urdf` into a ``yourdfpy.Robot`` (links, joints, materials; mesh file names
kept verbatim; comments, ``<gazebo>``, ``<transmission>`` and other extensions that Pinocchio
does not read are dropped).

**Numbers.** A generated file that is shipped and compared with its generator must not depend
on the last bits of the arithmetic that produced it (a damping computed through LAPACK differs
in its 16th digit from one machine to the next). :func:`write_urdf` therefore writes every
number with :data:`NUMBER_DIGITS` = 12 significant digits by default (:func:`format_number`,
the one place where that is decided): the shipped ``urdf/flexible_arm.urdf`` and
``urdf/dynamic_lifter.urdf``. Rounding can still flip the 12th digit when a value lies within a
few ulps of a rounding boundary, so such files are compared as parsed values with a relative
tolerance of two units of the 12th digit (:func:`urdf_differences`), never as text. URDF text
that only lives in memory passes ``digits=None`` and keeps full precision (``repr``, the
shortest round-trip form): an edit of a user's URDF (its numbers and a flexible link's exact
mass split) and :func:`~wbc.model.elastic.cantilever_urdf` (12 digits of an rpy angle of π/2
would tilt an axis by 5e-12 rad).
"""

from __future__ import annotations

import io
import math
import xml.etree.ElementTree as ET
from collections.abc import Callable, Mapping, Sequence
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

from ..exceptions import ConfigError, InvalidParameter
from .annotations import ElasticParams, read_annotations, write_annotations

if TYPE_CHECKING:
    import yourdfpy

NUMBER_DIGITS = 12
"""Significant digits of the numbers in the URDF files wbc generates."""

COMPARISON_RTOL = 2e-11
"""Relative tolerance for comparing two such files' numbers: one unit of the 12th significant
digit is at most 1e-11 of the value (mantissa ≥ 1), a flip at a rounding boundary is one unit,
and the parse of the decimal adds at most an ulp; 2e-11 covers that and nothing more."""

# URDF (and wbc:elastic) attributes that hold numbers, one or several separated by spaces
_NUMERIC = frozenset(
    {
        *("xyz", "rpy", "value", "ixx", "ixy", "ixz", "iyy", "iyz", "izz", "size", "radius"),
        *("length", "lower", "upper", "effort", "velocity", "rgba", "scale", "damping"),
        *("friction", "multiplier", "offset", "soft_lower_limit", "soft_upper_limit"),
        *("k_position", "k_velocity", "rising", "falling", "stiffness", "rest"),
    }
)


def format_number(value: float, digits: int | None = NUMBER_DIGITS) -> str:
    """A number as wbc writes it into URDF.

    Args:
        value: The number.
        digits: Significant digits, or None for full precision (Python's shortest round-trip
            ``repr``).

    Returns:
        The shortest decimal of ``value`` rounded to ``digits`` significant digits, e.g.
        ``0.0943731635337`` for 0.09437316353374259; ``-0.0`` is written ``0.0``.
    """
    x = float(value)
    if digits is not None and math.isfinite(x):
        x = float(f"{x:.{digits}g}")
    return repr(x + 0.0)  # + 0.0 turns −0.0 into 0.0


def transform(xyz: Any, rotation: Any = None) -> np.ndarray:
    """Homogeneous transform, shape (4, 4), from a translation (3,) [m] and a rotation (3, 3)."""
    t = np.eye(4)
    if rotation is not None:
        t[:3, :3] = rotation
    t[:3, 3] = xyz
    return t


def write_urdf(
    robot: yourdfpy.Robot,
    *,
    digits: int | None = NUMBER_DIGITS,
    annotate: Callable[[str], str] | None = None,
    comment: str | None = None,
) -> str:
    """URDF text of a yourdfpy robot.

    Args:
        robot: The robot description.
        digits: Significant digits of every number (:func:`format_number`); None for full
            precision.
        annotate: Adds extension elements to yourdfpy's text (e.g.
            ``lambda text: write_annotations(text, params)``) before the numbers are formatted.
        comment: An XML comment put after the declaration (multi-line allowed).

    Returns:
        The text, indented by two spaces, ending with a newline.
    """
    import yourdfpy

    urdf = yourdfpy.URDF(
        robot=robot,
        build_scene_graph=False,
        load_meshes=False,
        filename_handler=yourdfpy.filename_handler_null,
    )
    text = urdf.write_xml_string().decode()
    if annotate is not None:
        text = annotate(text)
    root = ET.fromstring(text)
    for element in root.iter():
        for key, value in element.attrib.items():
            if key in _NUMERIC:
                element.set(key, " ".join(_format_token(tok, digits) for tok in value.split()))
    ET.indent(root, space="  ")
    head = '<?xml version="1.0"?>\n'
    if comment is not None:
        if "--" in comment:
            raise ValueError("an XML comment cannot contain '--'")
        head += f"<!-- {comment} -->\n"
    return head + ET.tostring(root, encoding="unicode") + "\n"


def _format_token(token: str, digits: int | None) -> str:
    try:
        return format_number(float(token), digits)
    except ValueError:
        return token


def read_urdf(text: str) -> yourdfpy.Robot:
    """Parse URDF text into a ``yourdfpy.Robot`` for editing (meshes are not loaded).

    Raises:
        ConfigError: The text is not XML or not a URDF robot yourdfpy can read.
    """
    import yourdfpy

    try:
        root = ET.fromstring(text)
    except ET.ParseError as err:
        raise ConfigError(f"URDF is not valid XML: {err}") from err
    if root.tag != "robot" or "name" not in root.attrib:
        raise ConfigError(f"not a URDF robot: root element <{root.tag}> (needs <robot name=...>)")
    try:
        robot = yourdfpy.URDF.load(
            io.BytesIO(text.encode()),
            build_scene_graph=False,
            load_meshes=False,
            filename_handler=yourdfpy.filename_handler_null,
        ).robot
    except (ValueError, KeyError, TypeError, AttributeError, IndexError) as err:
        raise ConfigError(f"URDF could not be read: {err}") from err
    # yourdfpy 0.0.60 reads <texture/> without a filename and then cannot write it back
    materials = [*robot.materials, *(v.material for link in robot.links for v in link.visuals)]
    for material in materials:
        texture = None if material is None else material.texture
        if texture is not None and texture.filename is None:
            material.texture = None
    return robot


class UrdfEdit(Protocol):
    """An edit of a URDF robot, e.g. :class:`wbc.elastic.SeriesElastic`."""

    def apply(self, robot: yourdfpy.Robot) -> Mapping[str, ElasticParams]:
        """Edit ``robot`` in place; return the annotations of the passive joints it adds."""
        ...


def edit_urdf(urdf: str, edits: Sequence[UrdfEdit]) -> str:
    """Apply edits to URDF text, in order, keeping and extending its ``<wbc:elastic>`` annotations.

    The text is read by :func:`read_urdf`, each edit changes the ``yourdfpy.Robot``, and the
    result is written by :func:`write_urdf` at full precision (``digits=None``: the user's
    numbers and the edits' exact values are kept).

    Args:
        urdf: URDF XML text.
        edits: Objects with an ``apply(robot)`` method (:class:`UrdfEdit`).

    Returns:
        The new URDF text.

    Raises:
        ConfigError: The URDF is not valid XML.
        InvalidParameter: An item is not an edit.
    """
    robot = read_urdf(urdf)
    params = read_annotations(urdf)
    for edit in edits:
        if not callable(getattr(edit, "apply", None)):
            raise InvalidParameter(
                "additions", edit, "items must be wbc.elastic.SeriesElastic or FlexibleLink"
            )
        params.update(edit.apply(robot))
    return write_urdf(robot, digits=None, annotate=lambda text: write_annotations(text, params))


def urdf_differences(expected: str, actual: str, rtol: float = COMPARISON_RTOL) -> list[str]:
    """Where two URDF texts differ, numbers compared as parsed values.

    Elements are compared in document order: tags, attribute names and non-numeric values
    exactly, numbers with ``|a − b| ≤ rtol · max(|a|, |b|)``. Comments and whitespace are
    ignored.

    Args:
        expected: URDF text.
        actual: URDF text.
        rtol: Relative tolerance on numbers (:data:`COMPARISON_RTOL` for files written with
            :data:`NUMBER_DIGITS`).

    Returns:
        One line per difference (empty when the texts agree), at most 20.
    """
    a, b = list(ET.fromstring(expected).iter()), list(ET.fromstring(actual).iter())
    out = []
    if len(a) != len(b):
        out.append(f"{len(a)} elements expected, {len(b)} found")
    for i, (ea, eb) in enumerate(zip(a, b, strict=False)):
        where = f"element {i} <{ea.tag} {ea.attrib.get('name', '')}>".replace(" >", ">")
        if ea.tag != eb.tag or set(ea.attrib) != set(eb.attrib):
            out.append(f"{where}: <{eb.tag} {sorted(eb.attrib)}> found")
            continue
        for key, va in ea.attrib.items():
            vb = eb.attrib[key]
            if key in _NUMERIC:
                xa, xb = (np.array([float(t) for t in v.split()]) for v in (va, vb))
                if xa.shape != xb.shape or np.any(
                    np.abs(xa - xb) > rtol * np.maximum(np.abs(xa), np.abs(xb))
                ):
                    out.append(f"{where} {key}: {va!r} expected, {vb!r} found")
            elif va != vb:
                out.append(f"{where} {key}: {va!r} expected, {vb!r} found")
    return out[:20]
