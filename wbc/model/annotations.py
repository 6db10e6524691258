"""The ``<wbc:elastic>`` URDF annotations: spring-damper parameters of passive joints.

URDF has no stiffness field, so wbc stores spring-damper parameters in extension elements of
its own namespace, one per passive joint, which plain Pinocchio and urdfdom ignore::

    <robot name="arm" xmlns:wbc="https://github.com/wbc-robotics/wbc/urdf">
      ...
      <wbc:elastic joint="link_seg1" stiffness="12.5" damping="0.0125" rest="0"/>
    </robot>

Units: stiffness [N·m/rad], damping [N·m·s/rad], rest [rad]. :func:`read_annotations` and
:func:`write_annotations` round-trip them.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Mapping
from dataclasses import dataclass

from ..exceptions import (
    ConfigError,
)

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
