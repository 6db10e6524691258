"""Robots made of one lumped beam, built: :func:`cantilever` (a fixed-base beam)."""

from __future__ import annotations

from ..loading import build_robot
from ..robot import Robot
from .beam import Beam
from .beam_urdf import cantilever_urdf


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
    urdf = cantilever_urdf(beam, segments, plane=plane, name=name)
    return build_robot(urdf, name=name, floating_base=False, geometry=geometry)
