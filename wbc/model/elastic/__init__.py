"""Virtual elastic joints: lumped-mass flexible links and series-elastic joints (``wbc.elastic``).

A :class:`Beam` is the material of a flexible link; :class:`FlexibleLink` cuts a link of an
existing URDF into N lumped segments joined by passive spring-damper joints (the midpoint rule,
:mod:`.lumping`), :class:`SeriesElastic` puts a passive spring after a revolute joint, and
:func:`add_elasticity` applies them to URDF text. :func:`cantilever_urdf` and
:func:`flexible_arm_urdf` write robots made of one beam, :func:`cantilever` builds one. The
spring-damper parameters travel in the URDF as ``<wbc:elastic>`` annotations
(:mod:`wbc.model.annotations`, :func:`read_annotations`, :func:`write_annotations`).

Modules: :mod:`.beam`, :mod:`.additions`, :mod:`.lumping`, :mod:`.beam_urdf`, :mod:`.editing`,
:mod:`.robots`. The annotations and the URDF reader/writer (:mod:`wbc.model.urdf`, yourdfpy)
sit below this package, so the loader, which reads the annotations and applies additions
through :func:`wbc.model.urdf.edit_urdf`, never imports it: :func:`cantilever` builds through
the loader without an import cycle.
"""

from __future__ import annotations

from ..annotations import WBC_URDF_NAMESPACE, ElasticParams, read_annotations, write_annotations
from .additions import FlexibleLink, SeriesElastic
from .beam import Beam
from .beam_urdf import cantilever_urdf, flexible_arm_urdf
from .editing import add_elasticity
from .robots import cantilever

__all__ = [
    "WBC_URDF_NAMESPACE",
    "Beam",
    "ElasticParams",
    "FlexibleLink",
    "SeriesElastic",
    "add_elasticity",
    "cantilever",
    "cantilever_urdf",
    "flexible_arm_urdf",
    "read_annotations",
    "write_annotations",
]
