"""URDF of robots made of one lumped beam: the clamped cantilever, the hub-driven flexible arm."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np

from ...exceptions import (
    InvalidParameter,
    require_number,
    require_positive,
)
from ..annotations import ElasticParams, write_annotations
from ..urdf import NUMBER_DIGITS, write_urdf
from .beam import Beam, _segment_count
from .lumping import (
    _beam_axes,
    _beam_beta,
    _Body,
    _Joint,
    _lumped_chain,
    _rod_shares,
    _segment_spans,
    _tip_share,
)


def _write(
    name: str,
    bodies: Sequence[_Body],
    joints: Sequence[_Joint],
    params: Mapping[str, ElasticParams],
    digits: int | None,
) -> str:
    """The URDF text, annotated, with ``digits`` significant digits (None: full precision)."""
    import yourdfpy

    robot = yourdfpy.Robot(
        name=name, links=[b.link() for b in bodies], joints=[j.joint() for j in joints]
    )
    return write_urdf(robot, digits=digits, annotate=lambda text: write_annotations(text, params))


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
    # in memory only, never shipped: full precision (12 digits would put the vertical plane's
    # rpy of π/2 5e-12 rad off)
    return _write(name, [_Body("clamp"), *bodies], [clamp, *joints], params, None)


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
    # shipped: NUMBER_DIGITS significant digits, compared with urdf_differences
    return _write(
        name, [_Body("base"), hub_body, *bodies], [hub, mount, *joints], params, NUMBER_DIGITS
    )
